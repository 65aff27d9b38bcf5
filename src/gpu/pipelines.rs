//! Pipelines and bind-group layouts, owned apart from per-frame inputs and built once per variant.

use std::collections::HashMap;

use crate::error::Result;
use crate::gpu::geometry::GpuGeometry;
use crate::gpu::shaders;
use crate::gpu::GpuContext;

pub use crate::plan::BlendOrder;

/// The light attachments (count, format) that follow the eye buffer in a render pass shared by an
/// eye pass and a light pass.
pub type Fused = (u32, wgpu::TextureFormat);

/// A target the pipeline leaves as it is (the other pass's, in a shared render pass).
fn untouched(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::empty(),
    })
}

/// Every pipeline the renderer draws with, created lazily and kept.
pub struct Pipelines {
    /// Group 0: a view's frame uniforms.
    pub frame_layout: wgpu::BindGroupLayout,
    /// Group 1: the shared volume, TF table and samplers.
    pub volume_layout: wgpu::BindGroupLayout,
    /// Group 2: two light-array views.
    pub light_layout: wgpu::BindGroupLayout,
    pub display_layout: wgpu::BindGroupLayout,
    slice_layout: wgpu::PipelineLayout,
    display_pipeline_layout: wgpu::PipelineLayout,
    eye_module: wgpu::ShaderModule,
    fold_module: wgpu::ShaderModule,
    display_module: wgpu::ShaderModule,
    light_modules: HashMap<(u32, bool), wgpu::ShaderModule>,
    eye: HashMap<(BlendOrder, wgpu::TextureFormat, Option<Fused>), wgpu::RenderPipeline>,
    light: HashMap<
        (u32, wgpu::TextureFormat, bool, Option<wgpu::TextureFormat>),
        wgpu::RenderPipeline,
    >,
    fold: HashMap<(bool, wgpu::TextureFormat), wgpu::RenderPipeline>,
    display: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
}

fn tex_entry(
    binding: u32,
    dim: wgpu::TextureViewDimension,
    filterable: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: dim,
            multisampled: false,
        },
        count: None,
    }
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

fn module(ctx: &GpuContext, label: &str, src: String) -> wgpu::ShaderModule {
    ctx.device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(src.into()),
        })
}

/// `dst = src * (1 - dst.a) + dst` (front to back, Eq. 4) or `dst = src + (1 - src.a) dst` (Eq. 5).
fn eye_blend(order: BlendOrder) -> wgpu::BlendState {
    let c = match order {
        BlendOrder::FrontToBack => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        },
        BlendOrder::BackToFront => wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
    };
    wgpu::BlendState { color: c, alpha: c }
}

/// `dst = dst * src`: light buffers multiply transmittances.
const MULTIPLY: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::Src,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::SrcAlpha,
        operation: wgpu::BlendOperation::Add,
    },
};

impl Pipelines {
    pub fn new(ctx: &GpuContext) -> Result<Self> {
        ctx.scoped(|| {
            let d = &ctx.device;
            let vs_fs = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
            let frame_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("frame bind group layout"),
                entries: &[uniform_entry(0, vs_fs)],
            });
            // Volumes are R8Unorm, or f32 only where the device filters f32 (else f16).
            let volume_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("volume bind group layout"),
                entries: &[
                    tex_entry(0, wgpu::TextureViewDimension::D3, true),
                    sampler_entry(1),
                    tex_entry(2, wgpu::TextureViewDimension::D1, false),
                    sampler_entry(3),
                ],
            });
            let light_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("light buffers bind group layout"),
                entries: &[
                    tex_entry(0, wgpu::TextureViewDimension::D2Array, true),
                    tex_entry(1, wgpu::TextureViewDimension::D2Array, true),
                ],
            });
            let display_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("display bind group layout"),
                entries: &[
                    tex_entry(0, wgpu::TextureViewDimension::D2, false),
                    uniform_entry(1, wgpu::ShaderStages::FRAGMENT),
                ],
            });
            let slice_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("slice pipeline layout"),
                bind_group_layouts: &[
                    Some(&frame_layout),
                    Some(&volume_layout),
                    Some(&light_layout),
                ],
                immediate_size: 0,
            });
            let display_pipeline_layout =
                d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("display pipeline layout"),
                    bind_group_layouts: &[Some(&display_layout)],
                    immediate_size: 0,
                });
            Ok(Pipelines {
                eye_module: module(ctx, "eye.wgsl", shaders::eye_source()),
                fold_module: module(ctx, "fold.wgsl", shaders::fold_source()),
                display_module: module(ctx, "display.wgsl", shaders::display_source()),
                frame_layout,
                volume_layout,
                light_layout,
                display_layout,
                slice_layout,
                display_pipeline_layout,
                light_modules: HashMap::new(),
                eye: HashMap::new(),
                light: HashMap::new(),
                fold: HashMap::new(),
                display: HashMap::new(),
            })
        })
    }

    fn slice_pipeline(
        ctx: &GpuContext,
        label: &str,
        layout: &wgpu::PipelineLayout,
        module: &wgpu::ShaderModule,
        (vs, fs): (&str, &str),
        targets: &[Option<wgpu::ColorTargetState>],
        with_vertices: bool,
    ) -> wgpu::RenderPipeline {
        let buffers = [Some(GpuGeometry::layout())];
        ctx.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: if with_vertices { &buffers } else { &[] },
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
    }

    /// The eye pass; `fused`: in a render pass shared with the next group's light pass.
    pub fn eye(
        &mut self,
        ctx: &GpuContext,
        order: BlendOrder,
        format: wgpu::TextureFormat,
        fused: Option<Fused>,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.slice_layout, &self.eye_module);
        self.eye.entry((order, format, fused)).or_insert_with(|| {
            let mut t = vec![Some(wgpu::ColorTargetState {
                format,
                blend: Some(eye_blend(order)),
                write_mask: wgpu::ColorWrites::ALL,
            })];
            if let Some((k, light_format)) = fused {
                t.extend((0..k).map(|_| untouched(light_format)));
            }
            let shared = if fused.is_some() { " (shared)" } else { "" };
            Self::slice_pipeline(
                ctx,
                &format!("eye pass {order:?}{shared}"),
                layout,
                module,
                ("vs_eye", "fs_eye"),
                &t,
                true,
            )
        })
    }

    /// The light pass for `attachments` targets; `seed` picks the full-screen seeding entry point;
    /// `eye`: the eye buffer (of this format) comes first, in a render pass shared with an eye pass.
    pub fn light(
        &mut self,
        ctx: &GpuContext,
        attachments: u32,
        format: wgpu::TextureFormat,
        seed: bool,
        eye: Option<wgpu::TextureFormat>,
    ) -> &wgpu::RenderPipeline {
        let fused = eye.is_some();
        let module = self
            .light_modules
            .entry((attachments, fused))
            .or_insert_with(|| {
                module(
                    ctx,
                    &format!(
                        "light{attachments}{}.wgsl",
                        if fused { "-fused" } else { "" }
                    ),
                    shaders::light_source(attachments, fused),
                )
            });
        let layout = &self.slice_layout;
        self.light
            .entry((attachments, format, seed, eye))
            .or_insert_with(|| {
                let t: Vec<_> = eye
                    .map(untouched)
                    .into_iter()
                    .chain((0..attachments).map(|_| {
                        Some(wgpu::ColorTargetState {
                            format,
                            blend: Some(MULTIPLY),
                            write_mask: wgpu::ColorWrites::ALL,
                        })
                    }))
                    .collect();
                let (vs, fs, label) = if seed {
                    (
                        "vs_fullscreen",
                        "fs_seed",
                        format!("light seed x{attachments}"),
                    )
                } else {
                    ("vs_light", "fs_light", format!("light pass x{attachments}"))
                };
                let label = if fused { label + " (shared)" } else { label };
                Self::slice_pipeline(ctx, &label, layout, module, (vs, fs), &t, !seed)
            })
    }

    /// paper variant's fold; `first` folds without an earlier attenuation to carry.
    pub fn fold(
        &mut self,
        ctx: &GpuContext,
        first: bool,
        format: wgpu::TextureFormat,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.slice_layout, &self.fold_module);
        self.fold.entry((first, format)).or_insert_with(|| {
            let t = [Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })];
            let fs = if first { "fs_fold" } else { "fs_fold_carry" };
            Self::slice_pipeline(
                ctx,
                "fold pass",
                layout,
                module,
                ("vs_fullscreen", fs),
                &t,
                false,
            )
        })
    }

    pub fn display(
        &mut self,
        ctx: &GpuContext,
        format: wgpu::TextureFormat,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.display_pipeline_layout, &self.display_module);
        self.display.entry(format).or_insert_with(|| {
            let t = [Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })];
            Self::slice_pipeline(
                ctx,
                "display resolve",
                layout,
                module,
                ("vs_display", "fs_display"),
                &t,
                false,
            )
        })
    }
}
