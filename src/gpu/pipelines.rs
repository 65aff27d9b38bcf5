//! Pipelines and bind-group layouts, owned apart from per-frame inputs and built once per variant.

use std::collections::HashMap;

use crate::error::Result;
use crate::gpu::geometry::GpuGeometry;
use crate::gpu::shaders;
use crate::gpu::GpuContext;

pub use crate::gpu::uniforms::Variant;
use crate::plan::BlendOrder;

/// The light attachments (count, format) that follow the eye buffer in a render pass shared by an
/// eye pass and a light pass.
pub type Fused = (u32, wgpu::TextureFormat);

/// The termination mask: 1 where a pixel still takes slices, 0 where it is opaque.
pub const MASK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// How a pipeline meets the termination mask of its render pass: none attached, tested (eye
/// slices: a fragment passes where its depth is at most the mask's 1, never against 0), or
/// attached but ignored (the light draws of a pass shared with an eye pass).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mask {
    None,
    Test,
    Ignore,
}

impl Mask {
    fn state(self) -> Option<wgpu::DepthStencilState> {
        let compare = match self {
            Mask::None => return None,
            Mask::Test => wgpu::CompareFunction::LessEqual,
            Mask::Ignore => wgpu::CompareFunction::Always,
        };
        Some(wgpu::DepthStencilState {
            format: MASK_FORMAT,
            depth_write_enabled: Some(false),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        })
    }
}

/// A target the pipeline leaves as it is (the other pass's, in a shared render pass).
fn untouched(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::empty(),
    })
}

/// An eye pipeline: blend order, eye format, shared pass, mask, specialisation.
type EyeKey = (
    BlendOrder,
    wgpu::TextureFormat,
    Option<Fused>,
    Mask,
    Variant,
);
/// A light pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LightKey {
    /// Colour attachments (light layers) it writes.
    pub attachments: u32,
    pub format: wgpu::TextureFormat,
    /// The full-screen seeding draw, not slices.
    pub seed: bool,
    /// The full-screen draw of the incoming light map (`Pass::Seed`).
    pub incoming: bool,
    /// The full-screen draw of soft shadows' blurred light (`Pass::Seed` after a blur).
    pub blurred: bool,
    /// The eye buffer's format, in a render pass shared with an eye pass.
    pub eye: Option<wgpu::TextureFormat>,
    pub mask: Mask,
    pub variant: Variant,
}

/// The halves of soft shadows' blur: along the light buffer's rows, then its columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    Rows,
    Cols,
}

/// What [`Pipelines::pipeline`] builds.
struct PipelineDesc<'a> {
    label: String,
    layout: &'a wgpu::PipelineLayout,
    module: &'a wgpu::ShaderModule,
    /// Vertex and fragment entry points.
    entry: (&'a str, &'a str),
    targets: &'a [Option<wgpu::ColorTargetState>],
    /// Draws slices from the vertex buffer (else a full-screen triangle).
    vertices: bool,
    mask: Mask,
    variant: Option<Variant>,
}

/// Every pipeline the renderer draws with, created lazily and kept.
pub struct Pipelines {
    /// Group 0: a view's frame uniforms.
    pub frame_layout: wgpu::BindGroupLayout,
    /// Group 1: the shared volume, TF table and samplers.
    pub volume_layout: wgpu::BindGroupLayout,
    /// Group 2: two light-array views and soft shadows' blurred light.
    pub light_layout: wgpu::BindGroupLayout,
    /// Group 2 of the blur: a light set, the blur's input and output buffers.
    pub blur_layout: wgpu::BindGroupLayout,
    blur_pipeline_layout: wgpu::PipelineLayout,
    blur_module: wgpu::ShaderModule,
    pub display_layout: wgpu::BindGroupLayout,
    slice_layout: wgpu::PipelineLayout,
    display_pipeline_layout: wgpu::PipelineLayout,
    eye_module: wgpu::ShaderModule,
    fold_module: wgpu::ShaderModule,
    display_module: wgpu::ShaderModule,
    light_modules: HashMap<(u32, bool), wgpu::ShaderModule>,
    terminate_module: wgpu::ShaderModule,
    terminate: Option<wgpu::RenderPipeline>,
    eye: HashMap<EyeKey, wgpu::RenderPipeline>,
    light: HashMap<LightKey, wgpu::RenderPipeline>,
    fold: HashMap<(bool, wgpu::TextureFormat, Variant), wgpu::RenderPipeline>,
    /// The blur's halves (rows or columns) by the light sets' channels.
    blur: HashMap<(Axis, u32), wgpu::ComputePipeline>,
    display: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    /// The light-volume method's builds.
    pub light_volume: crate::gpu::light_volume::BuildPipelines,
    /// Its ray-cast eye, by eye format and specialisation.
    rays_module: wgpu::ShaderModule,
    rays: HashMap<(wgpu::TextureFormat, Variant), wgpu::RenderPipeline>,
}

pub(crate) fn tex_entry(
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

pub(crate) fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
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

fn storage_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    read_only: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

pub(crate) fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

/// A pipeline that draws one full-screen triangle (no vertex buffer, no depth) into one target
/// of `format`, overwriting it: the display resolve, the window's blit, the slice views.
pub(crate) fn fullscreen_pipeline(
    ctx: &GpuContext,
    label: &str,
    (layout, module): (&wgpu::PipelineLayout, &wgpu::ShaderModule),
    entry: (&str, &str),
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let t = [Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    Pipelines::pipeline(
        ctx,
        PipelineDesc {
            label: label.into(),
            layout,
            module,
            entry,
            targets: &t,
            vertices: false,
            mask: Mask::None,
            variant: None,
        },
    )
}

pub(crate) fn module(ctx: &GpuContext, label: &str, src: String) -> wgpu::ShaderModule {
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
            // The frame's uniforms are the blur's too (a compute pass).
            let all = wgpu::ShaderStages::VERTEX
                | wgpu::ShaderStages::FRAGMENT
                | wgpu::ShaderStages::COMPUTE;
            let frame_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("frame bind group layout"),
                entries: &[
                    uniform_entry(0, all),
                    tex_entry(1, wgpu::TextureViewDimension::D2, true),
                    // The light-volume method's light (a 1x1x1 stand-in elsewhere).
                    tex_entry(2, wgpu::TextureViewDimension::D3, true),
                ],
            });
            // Volumes are R8Unorm, or f32 only where the device filters f32 (else f16).
            // Seen by the light volume's build (a compute pass) too.
            let volume_entries = [
                tex_entry(0, wgpu::TextureViewDimension::D3, true),
                sampler_entry(1),
                tex_entry(2, wgpu::TextureViewDimension::D1, false),
                sampler_entry(3),
                tex_entry(4, wgpu::TextureViewDimension::D1, false),
                tex_entry(5, wgpu::TextureViewDimension::D3, true),
                // The layers (`gpu::layer_textures`): three textures, their TF rows, uniforms.
                tex_entry(6, wgpu::TextureViewDimension::D3, true),
                tex_entry(7, wgpu::TextureViewDimension::D3, true),
                tex_entry(8, wgpu::TextureViewDimension::D3, true),
                tex_entry(9, wgpu::TextureViewDimension::D2, false),
                uniform_entry(
                    10,
                    wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ),
                // The visible bricks, a texel each (the light volume's rays skip empty ones).
                tex_entry(11, wgpu::TextureViewDimension::D3, true),
            ]
            .map(|e| wgpu::BindGroupLayoutEntry {
                visibility: e.visibility | wgpu::ShaderStages::COMPUTE,
                ..e
            });
            let volume_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("volume bind group layout"),
                entries: &volume_entries,
            });
            let light_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("light buffers bind group layout"),
                entries: &[
                    tex_entry(0, wgpu::TextureViewDimension::D2Array, true),
                    tex_entry(1, wgpu::TextureViewDimension::D2Array, true),
                    storage_entry(2, wgpu::ShaderStages::FRAGMENT, true),
                ],
            });
            let blur_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("blur bind group layout"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        visibility: wgpu::ShaderStages::COMPUTE,
                        ..tex_entry(0, wgpu::TextureViewDimension::D2Array, true)
                    },
                    storage_entry(1, wgpu::ShaderStages::COMPUTE, true),
                    storage_entry(2, wgpu::ShaderStages::COMPUTE, false),
                ],
            });
            // Group 1 (the volume) unused: the blur reads only the frame and light.
            let blur_pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("blur pipeline layout"),
                bind_group_layouts: &[Some(&frame_layout), None, Some(&blur_layout)],
                immediate_size: 0,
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
            let light_volume =
                crate::gpu::light_volume::BuildPipelines::new(ctx, &frame_layout, &volume_layout);
            Ok(Pipelines {
                light_volume,
                rays_module: module(ctx, "rays.wgsl", shaders::rays_source()),
                rays: HashMap::new(),
                eye_module: module(ctx, "eye.wgsl", shaders::eye_source()),
                fold_module: module(ctx, "fold.wgsl", shaders::fold_source()),
                blur_module: module(ctx, "blur.wgsl", shaders::blur_source()),
                display_module: module(ctx, "display.wgsl", shaders::display_source()),
                terminate_module: module(ctx, "terminate.wgsl", shaders::terminate_source()),
                terminate: None,
                frame_layout,
                volume_layout,
                light_layout,
                blur_layout,
                blur_pipeline_layout,
                display_layout,
                slice_layout,
                display_pipeline_layout,
                light_modules: HashMap::new(),
                eye: HashMap::new(),
                light: HashMap::new(),
                fold: HashMap::new(),
                blur: HashMap::new(),
                display: HashMap::new(),
            })
        })
    }

    /// A triangle-list pipeline without culling: slices (with the slice vertex buffer) or a
    /// full-screen triangle; `variant`: the specialisation constants (modules with common.wgsl).
    fn pipeline(ctx: &GpuContext, d: PipelineDesc) -> wgpu::RenderPipeline {
        let buffers = [Some(GpuGeometry::layout())];
        let constants = d.variant.map(|v| v.constants());
        let options = wgpu::PipelineCompilationOptions {
            constants: constants.as_ref().map_or(&[], |c| c.as_slice()),
            ..Default::default()
        };
        ctx.device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(&d.label),
                layout: Some(d.layout),
                vertex: wgpu::VertexState {
                    module: d.module,
                    entry_point: Some(d.entry.0),
                    compilation_options: options.clone(),
                    buffers: if d.vertices { &buffers } else { &[] },
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: d.mask.state(),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: d.module,
                    entry_point: Some(d.entry.1),
                    compilation_options: options,
                    targets: d.targets,
                }),
                multiview_mask: None,
                cache: None,
            })
    }

    /// The light volume's ray-cast eye: a full-screen triangle writing the eye buffer whole.
    pub fn rays(
        &mut self,
        ctx: &GpuContext,
        format: wgpu::TextureFormat,
        variant: Variant,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.slice_layout, &self.rays_module);
        self.rays.entry((format, variant)).or_insert_with(|| {
            let t = [Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })];
            Self::pipeline(
                ctx,
                PipelineDesc {
                    label: format!("rays pass {variant:?}"),
                    layout,
                    module,
                    entry: ("vs_fullscreen_uv", "fs_rays"),
                    targets: &t,
                    vertices: false,
                    mask: Mask::None,
                    variant: Some(variant),
                },
            )
        })
    }

    /// The eye pass; `fused`: in a render pass shared with the next group's light pass; `mask`:
    /// tests the termination mask or not.
    pub fn eye(
        &mut self,
        ctx: &GpuContext,
        order: BlendOrder,
        format: wgpu::TextureFormat,
        fused: Option<Fused>,
        mask: Mask,
        variant: Variant,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.slice_layout, &self.eye_module);
        let key = (order, format, fused, mask, variant);
        self.eye.entry(key).or_insert_with(|| {
            let mut t = vec![Some(wgpu::ColorTargetState {
                format,
                blend: Some(eye_blend(order)),
                write_mask: wgpu::ColorWrites::ALL,
            })];
            if let Some((k, light_format)) = fused {
                t.extend((0..k).map(|_| untouched(light_format)));
            }
            let shared = if fused.is_some() { " (shared)" } else { "" };
            Self::pipeline(
                ctx,
                PipelineDesc {
                    label: format!("eye pass {order:?}{shared} {variant:?} mask {mask:?}"),
                    layout,
                    module,
                    entry: ("vs_eye", "fs_eye"),
                    targets: &t,
                    vertices: true,
                    mask,
                    variant: Some(variant),
                },
            )
        })
    }

    /// The light pass for `attachments` targets; `seed` picks the full-screen seeding entry point;
    /// `eye`: the eye buffer (of this format) comes first, in a render pass shared with an eye pass.
    pub fn light(&mut self, ctx: &GpuContext, key: LightKey) -> &wgpu::RenderPipeline {
        let LightKey {
            attachments,
            format,
            seed,
            incoming,
            blurred,
            eye,
            mask,
            variant,
        } = key;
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
        self.light.entry(key).or_insert_with(|| {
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
            let (vs, fs, label) = if incoming {
                (
                    "vs_fullscreen",
                    "fs_incoming",
                    format!("light seed from the incoming map x{attachments}"),
                )
            } else if blurred {
                (
                    "vs_fullscreen",
                    "fs_seed_blur",
                    format!("light seed blurred along y x{attachments}"),
                )
            } else if seed {
                (
                    "vs_fullscreen",
                    "fs_seed",
                    format!("light seed x{attachments}"),
                )
            } else {
                ("vs_light", "fs_light", format!("light pass x{attachments}"))
            };
            let label = if fused { label + " (shared)" } else { label };
            Self::pipeline(
                ctx,
                PipelineDesc {
                    label: format!("{label} {variant:?}"),
                    layout,
                    module,
                    entry: (vs, fs),
                    targets: &t,
                    vertices: !(seed || incoming || blurred),
                    mask,
                    variant: Some(variant),
                },
            )
        })
    }

    /// paper variant's fold; `first` folds without an earlier attenuation to carry.
    pub fn fold(
        &mut self,
        ctx: &GpuContext,
        first: bool,
        format: wgpu::TextureFormat,
        variant: Variant,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.slice_layout, &self.fold_module);
        self.fold
            .entry((first, format, variant))
            .or_insert_with(|| {
                let t = [Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })];
                let fs = if first { "fs_fold" } else { "fs_fold_carry" };
                Self::pipeline(
                    ctx,
                    PipelineDesc {
                        label: format!("fold pass {variant:?}"),
                        layout,
                        module,
                        entry: ("vs_fullscreen", fs),
                        targets: &t,
                        vertices: false,
                        mask: Mask::None,
                        variant: Some(variant),
                    },
                )
            })
    }

    /// One half of soft shadows' blur (`shaders/blur.wgsl`) for light sets of `channels`.
    pub fn blur(&mut self, ctx: &GpuContext, axis: Axis, channels: u32) -> &wgpu::ComputePipeline {
        let (layout, module) = (&self.blur_pipeline_layout, &self.blur_module);
        self.blur.entry((axis, channels)).or_insert_with(|| {
            let entry = match axis {
                Axis::Rows => "blur_rows",
                Axis::Cols => "blur_cols",
            };
            let constants = [("CHANNELS", channels as f64)];
            ctx.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!("light {entry} x{channels}")),
                    layout: Some(layout),
                    module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
        })
    }

    pub fn display(
        &mut self,
        ctx: &GpuContext,
        format: wgpu::TextureFormat,
    ) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.display_pipeline_layout, &self.display_module);
        self.display.entry(format).or_insert_with(|| {
            fullscreen_pipeline(
                ctx,
                "display resolve",
                (layout, module),
                ("vs_display", "fs_display"),
                format,
            )
        })
    }

    /// Writes 0 into the termination mask where the eye buffer's opacity reached
    /// `plan::TERMINATE_ALPHA` (reads the eye buffer through the display bind group).
    pub fn terminate(&mut self, ctx: &GpuContext) -> &wgpu::RenderPipeline {
        let (layout, module) = (&self.display_pipeline_layout, &self.terminate_module);
        self.terminate.get_or_insert_with(|| {
            ctx.device
                .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some("termination mask"),
                    layout: Some(layout),
                    vertex: wgpu::VertexState {
                        module,
                        entry_point: Some("vs_mask"),
                        compilation_options: Default::default(),
                        buffers: &[],
                    },
                    primitive: wgpu::PrimitiveState::default(),
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: MASK_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Always),
                        stencil: Default::default(),
                        bias: Default::default(),
                    }),
                    multisample: wgpu::MultisampleState::default(),
                    fragment: Some(wgpu::FragmentState {
                        module,
                        entry_point: Some("fs_mask"),
                        compilation_options: Default::default(),
                        targets: &[],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
        })
    }
}
