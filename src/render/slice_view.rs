//! The 2D slice views' GPU side: one plane of the uploaded volume texture drawn in grey through a
//! window, into a picture the viewer shows. Reads the volume the 3D views read (no second
//! upload); one pipeline for every view, a uniform buffer each. The layers over the base are
//! drawn over the grey where a view's layer uniform has them ([`SliceLayerUniforms`]; zero, as
//! a new target's buffer is, draws the grey alone).

use super::shared::Shared;
use super::slice_layers::SliceLayerUniforms;
use super::view::uniform_buffer;
use crate::error::{Error, Result};
use crate::gpu::pipelines::{fullscreen_pipeline, module, uniform_entry};
use crate::gpu::targets;
use crate::gpu::uniforms::SliceViewUniforms;
use crate::gpu::GpuContext;

/// The slice pipeline (built once, for one picture format).
pub struct SlicePainter {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    /// Label layers are read voxel by voxel (a label is never a blend of two).
    nearest: wgpu::Sampler,
}

/// One slice view's inputs on the GPU.
pub struct SliceTarget {
    uniforms: wgpu::Buffer,
    layers: wgpu::Buffer,
    group: wgpu::BindGroup,
}

impl SlicePainter {
    pub fn new(shared: &Shared, format: wgpu::TextureFormat) -> SlicePainter {
        let ctx = shared.context();
        let d = &ctx.device;
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("slice view bind group layout"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                uniform_entry(1, wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::NonFiltering),
                    count: None,
                },
            ],
        });
        let nearest = d.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("slice view nearest sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Nearest,
            min_filter: wgpu::FilterMode::Nearest,
            ..Default::default()
        });
        let pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("slice view pipeline layout"),
            bind_group_layouts: &[Some(&layout), Some(&shared.pipelines.volume_layout)],
            immediate_size: 0,
        });
        let m = module(
            ctx,
            "slice view shader",
            crate::gpu::shaders::slice_source(),
        );
        let pipeline = fullscreen_pipeline(
            ctx,
            "slice view pipeline",
            (&pipeline_layout, &m),
            ("vs_fullscreen_uv", "fs_slice"),
            format,
        );
        SlicePainter {
            pipeline,
            layout,
            nearest,
        }
    }

    /// A view's uniform buffers (its plane and window, its layers: none until
    /// [`SlicePainter::set_layers`]) and its bind group.
    pub fn target(&self, ctx: &GpuContext, label: &str) -> SliceTarget {
        let uniforms = uniform_buffer(ctx, label, std::mem::size_of::<SliceViewUniforms>());
        let layers = uniform_buffer(
            ctx,
            &format!("{label} layers"),
            std::mem::size_of::<SliceLayerUniforms>(),
        );
        let group = ctx.bind_group(
            label,
            &self.layout,
            &[
                uniforms.as_entire_binding(),
                layers.as_entire_binding(),
                wgpu::BindingResource::Sampler(&self.nearest),
            ],
        );
        SliceTarget {
            uniforms,
            layers,
            group,
        }
    }

    /// The layers view `target` draws next over its grey (the textures are the shared
    /// volume group's: `l` must be for the layers uploaded there).
    pub fn set_layers(&self, ctx: &GpuContext, target: &SliceTarget, l: &SliceLayerUniforms) {
        ctx.queue
            .write_buffer(&target.layers, 0, bytemuck::bytes_of(l));
    }

    /// Draws `u` into `picture` (submitted; not waited for).
    pub fn draw(
        &self,
        shared: &Shared,
        target: &SliceTarget,
        picture: &wgpu::TextureView,
        u: &SliceViewUniforms,
    ) -> Result<()> {
        let ctx = shared.context();
        let volume = shared
            .volume
            .as_ref()
            .ok_or_else(|| Error::Gpu("no volume to draw a slice of".into()))?;
        ctx.queue
            .write_buffer(&target.uniforms, 0, bytemuck::bytes_of(u));
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("slice view"),
            });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("slice view pass"),
                color_attachments: &[Some(targets::attachment(
                    picture,
                    wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                ))],
                ..Default::default()
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &target.group, &[]);
            pass.set_bind_group(1, &volume.group, &[]);
            pass.draw(0..3, 0..1);
        }
        ctx.queue.submit([enc.finish()]);
        Ok(())
    }
}

impl SlicePainter {
    /// Draws `u` at `w` x `h` and reads it back as grey (tests, benches; the viewer shows its
    /// pictures without reading them). The painter must be for `Rgba8Unorm`.
    pub fn picture(
        &self,
        shared: &Shared,
        target: &SliceTarget,
        u: &SliceViewUniforms,
        (w, h): (u32, u32),
    ) -> Result<image::GrayImage> {
        let rgba = self.picture_rgba(shared, target, u, (w, h))?;
        let grey = rgba.pixels().map(|p| p[0]).collect();
        Ok(image::GrayImage::from_raw(w, h, grey).expect("one grey a pixel"))
    }

    /// [`SlicePainter::picture`] in colour (the layers drawn over the grey).
    pub fn picture_rgba(
        &self,
        shared: &Shared,
        target: &SliceTarget,
        u: &SliceViewUniforms,
        (w, h): (u32, u32),
    ) -> Result<image::RgbaImage> {
        let ctx = shared.context();
        let (texture, view) = targets::texture_2d(
            ctx,
            "slice view picture",
            [w, h],
            wgpu::TextureFormat::Rgba8Unorm,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        self.draw(shared, target, &view, u)?;
        let bytes = crate::gpu::readback::read_texture(ctx, &texture, 0, w, h)?;
        Ok(image::RgbaImage::from_raw(w, h, bytes).expect("four bytes a pixel"))
    }
}
