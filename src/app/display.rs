//! Pictures the viewer shows: GPU textures the renderer resolves into, which the window draws
//! straight into its surface ([`Blitter`]), and CPU images as egui textures.

use crate::gpu::GpuContext;

/// The format the volume picture is resolved to: linear unorm, as the scene model says (no gamma
/// curve), shown as is.
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// An offscreen picture the window shows.
pub struct Display {
    texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub size: [u32; 2],
}

impl Display {
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// Makes `slot` a display texture of `size`; true when it was (re)made.
    pub fn ensure(slot: &mut Option<Display>, size: [u32; 2], ctx: &GpuContext) -> bool {
        if slot.as_ref().map(|d| d.size) == Some(size) {
            return false;
        }
        let (texture, view) = crate::gpu::targets::texture_2d(
            ctx,
            "viewer display",
            size,
            DISPLAY_FORMAT,
            // Copied out only by tests (the viewer shows it where it is).
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
        );
        *slot = Some(Display {
            texture,
            view,
            size,
        });
        true
    }
}

/// An image as a texture egui can show; `smooth`: filtered when scaled (pictures), else nearest
/// (differences, whose pixels should stay visible).
pub fn to_texture(
    ctx: &egui::Context,
    name: &str,
    img: &image::DynamicImage,
    smooth: bool,
) -> egui::TextureHandle {
    let rgba = img.to_rgba8();
    let ci = egui::ColorImage::from_rgba_unmultiplied(
        [rgba.width() as usize, rgba.height() as usize],
        rgba.as_raw(),
    );
    let opts = if smooth {
        egui::TextureOptions::LINEAR
    } else {
        egui::TextureOptions::NEAREST
    };
    ctx.load_texture(name, ci, opts)
}

/// PSNR of two pictures and their difference (x8) as a texture to show.
pub fn difference(
    ctx: &egui::Context,
    name: &str,
    a: &image::RgbImage,
    b: &image::RgbImage,
) -> (f64, egui::TextureHandle) {
    let d = image::DynamicImage::ImageRgb8(crate::metrics::diff_image(a, b, 8.0));
    (crate::metrics::psnr(a, b), to_texture(ctx, name, &d, false))
}

/// Draws pictures straight into rectangles of a window's surface (before egui paints over the
/// rest): one pipeline per surface format, a bind group per picture texture.
pub struct Blitter {
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    sampler: wgpu::Sampler,
    pipelines: std::collections::HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
}

impl Blitter {
    pub fn new(ctx: &GpuContext) -> Self {
        use crate::gpu::pipelines::{module, sampler_entry, tex_entry};
        let d = &ctx.device;
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit bind group layout"),
            entries: &[
                tex_entry(0, wgpu::TextureViewDimension::D2, true),
                sampler_entry(1),
            ],
        });
        let pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = module(ctx, "blit.wgsl", crate::gpu::shaders::blit_source());
        let sampler = d.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Blitter {
            layout,
            pipeline_layout,
            module,
            sampler,
            pipelines: Default::default(),
        }
    }

    /// Draws `picture` scaled into `rect` (physical pixels) of the pass's target of `format`.
    pub fn draw(
        &mut self,
        ctx: &GpuContext,
        pass: &mut wgpu::RenderPass<'_>,
        format: wgpu::TextureFormat,
        picture: &wgpu::TextureView,
        rect: [f32; 4],
    ) {
        let (layout, module) = (&self.pipeline_layout, &self.module);
        let pipe = self.pipelines.entry(format).or_insert_with(|| {
            crate::gpu::pipelines::fullscreen_pipeline(
                ctx,
                "blit",
                (layout, module),
                ("vs_fullscreen_uv", "fs_blit"),
                format,
            )
        });
        let group = ctx.bind_group(
            "blit bind group",
            &self.layout,
            &[
                wgpu::BindingResource::TextureView(picture),
                wgpu::BindingResource::Sampler(&self.sampler),
            ],
        );
        let [x, y, w, h] = rect;
        if w < 1.0 || h < 1.0 {
            return;
        }
        pass.set_viewport(x, y, w, h, 0.0, 1.0);
        pass.set_pipeline(pipe);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
}
