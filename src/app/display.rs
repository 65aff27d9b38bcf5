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
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer display"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DISPLAY_FORMAT,
            // Copied out only by tests (the viewer shows it where it is).
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("viewer display view"),
            ..Default::default()
        });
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
        let d = &ctx.device;
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::gpu::shaders::BLIT.into()),
        });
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
            ctx.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("blit"),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module,
                        entry_point: Some("vs_blit"),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    primitive: Default::default(),
                    depth_stencil: None,
                    multisample: Default::default(),
                    fragment: Some(wgpu::FragmentState {
                        module,
                        entry_point: Some("fs_blit"),
                        compilation_options: Default::default(),
                        targets: &[Some(wgpu::ColorTargetState {
                            format,
                            blend: None,
                            write_mask: wgpu::ColorWrites::ALL,
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        });
        let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit bind group"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(picture),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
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
