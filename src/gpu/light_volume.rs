//! The light-volume method on the GPU: the 3D texture its light lives in (written by a compute
//! pass, read by the eye through a linear filter), the build's uniforms and bind group, and its
//! compute pipelines (one per specialisation, as the slice pipelines). A view owns its light
//! volume; frame setup decides its grid and whether it is stale (`render::frame`).

use std::collections::HashMap;

use crate::gpu::uniforms::Variant;
use crate::gpu::GpuContext;
use crate::plan::LightVolumePlan;

/// The light's texel format: f32, filtered by the eye's sampler (the method asks for
/// filterable f32, `DeviceCaps::float32_filterable`).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

pub use crate::gpu::shaders::{LIGHT_VOLUME_GROUP as GROUP, LIGHT_VOLUME_LINES as SOFT_GROUP};

/// The build's uniforms. Mirrors `struct LightGrid` in `shaders/light_volume.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightGridUniforms {
    pub world_from_texel: [[f32; 4]; 4],
    pub dims: [u32; 4],
    /// x: world length between nodes, y: march steps per node.
    pub step: [f32; 4],
    /// Soft shadows' blur a step (`plan::LightVolumeBlur`): three-tap weights (x rows,
    /// y columns), recursive filters, and (xy) pads and (zw) the line buffers' strides.
    pub blur: [f32; 4],
    pub iir: [[f32; 4]; 2],
    pub pad: [u32; 4],
}
const _: () = assert!(
    std::mem::size_of::<LightGridUniforms>() == 160,
    "LightGridUniforms mirrors struct LightGrid in light_volume.wgsl"
);

/// A step's index, one a dynamic offset apart. Mirrors `struct StepIndex`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StepIndex {
    pub k: [u32; 4],
}
const _: () = assert!(
    std::mem::size_of::<StepIndex>() == 16,
    "StepIndex mirrors struct StepIndex in light_volume.wgsl"
);

impl LightGridUniforms {
    pub fn new(p: &LightVolumePlan) -> Self {
        let g = &p.grid;
        let b = p.blur;
        let stride = |a: usize| g.dims[a] + b.map_or(0, |b| b.pad[a]);
        LightGridUniforms {
            world_from_texel: g.world_from_texel.as_mat4().to_cols_array_2d(),
            dims: [g.dims[0], g.dims[1], g.dims[2], 0],
            step: [g.spacing as f32, p.steps as f32, 0.0, 0.0],
            blur: b.map_or([0.0; 4], |b| [b.taps, b.taps, 0.0, 0.0]),
            iir: b.map_or([[0.0; 4]; 2], |b| [b.iir, b.iir]),
            pad: b.map_or([0; 4], |b| [b.pad[0], b.pad[1], stride(0), stride(1)]),
        }
    }
}

/// The build's entry points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Entry {
    /// Hard shadows: a column an invocation, marched through every depth.
    Build,
    /// Soft shadows: node 0, then each step's blur along rows and along columns.
    SoftStart,
    SoftRows,
    SoftCols,
}

impl Entry {
    fn name(self) -> &'static str {
        match self {
            Entry::Build => "build",
            Entry::SoftStart => "soft_start",
            Entry::SoftRows => "soft_rows",
            Entry::SoftCols => "soft_cols",
        }
    }
}

/// The build's layout and its pipelines, by specialisation.
pub struct BuildPipelines {
    /// Group 2 of the build: the light texture (storage) and the grid's uniforms.
    pub layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    pipelines: HashMap<(Variant, Entry), wgpu::ComputePipeline>,
}

impl BuildPipelines {
    pub fn new(
        ctx: &GpuContext,
        frame: &wgpu::BindGroupLayout,
        volume: &wgpu::BindGroupLayout,
    ) -> Self {
        let d = &ctx.device;
        let storage = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: false },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("light volume build bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::WriteOnly,
                        format: FORMAT,
                        view_dimension: wgpu::TextureViewDimension::D3,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(3),
                storage(4),
                storage(5),
            ],
        });
        let pipeline_layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("light volume build pipeline layout"),
            bind_group_layouts: &[Some(frame), Some(volume), Some(&layout)],
            immediate_size: 0,
        });
        BuildPipelines {
            layout,
            pipeline_layout,
            module: d.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("light_volume.wgsl"),
                source: wgpu::ShaderSource::Wgsl(crate::gpu::shaders::light_volume_source().into()),
            }),
            pipelines: HashMap::new(),
        }
    }

    /// The build's `entry` for `variant` (its cut, layers and their kinds).
    pub fn get(
        &mut self,
        ctx: &GpuContext,
        variant: Variant,
        entry: Entry,
    ) -> &wgpu::ComputePipeline {
        let (layout, module) = (&self.pipeline_layout, &self.module);
        self.pipelines.entry((variant, entry)).or_insert_with(|| {
            let constants = variant.constants();
            ctx.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!("light volume {} {variant:?}", entry.name())),
                    layout: Some(layout),
                    module,
                    entry_point: Some(entry.name()),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
        })
    }
}

/// A view's light volume: its texture, what the eye reads, and what the build writes.
pub struct LightVolume {
    pub texture: wgpu::Texture,
    /// The sampled view (group 0 of the eye).
    pub view: wgpu::TextureView,
    uniforms: wgpu::Buffer,
    /// Group 2 of the build.
    pub build_group: wgpu::BindGroup,
    pub dims: [u32; 3],
    /// The soft build's buffers (the light at one depth, two halves' lines, the steps'
    /// indices) and their bytes; 4-byte stand-ins for hard shadows.
    buffers: Vec<wgpu::Buffer>,
    /// Bytes between two steps' indices (the device's uniform offset alignment).
    pub step_stride: u32,
    /// Whether it was made for soft shadows (its buffers hold a whole depth, and pads).
    pub soft: Option<[u32; 2]>,
    /// What its light was built for (its grid, and the key of what else it depends on); None:
    /// not built yet.
    pub built: Option<LightVolumePlan>,
}

impl LightVolume {
    /// A light volume of `dims` texels (unbuilt); `soft`: its blur's pads (rows, columns), for
    /// soft shadows.
    pub fn new(
        ctx: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        dims: [u32; 3],
        soft: Option<[u32; 2]>,
    ) -> Self {
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("light volume"),
            size: wgpu::Extent3d {
                width: dims[0],
                height: dims[1],
                depth_or_array_layers: dims[2],
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format: FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("light volume view"),
            ..Default::default()
        });
        let storage = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("light volume storage view"),
            ..Default::default()
        });
        let uniforms = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("light volume grid uniforms"),
            size: std::mem::size_of::<LightGridUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let step_stride = ctx
            .device
            .limits()
            .min_uniform_buffer_offset_alignment
            .max(16);
        let [nu, nv, nw] = dims.map(|d| d as u64);
        let sizes = match soft {
            Some([pu, pv]) => [
                4 * nu * nv,
                4 * nv * (nu + pu as u64),
                4 * nu * (nv + pv as u64),
                step_stride as u64 * nw,
            ],
            None => [4, 4, 4, 16],
        };
        let names = [
            "light volume depth",
            "light volume rows",
            "light volume columns",
        ];
        let mut buffers: Vec<wgpu::Buffer> = names
            .iter()
            .zip(sizes)
            .map(|(name, size)| {
                ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(name),
                    size,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                })
            })
            .collect();
        // Each step's index at its own offset, written once.
        let mut steps = vec![0u8; sizes[3] as usize];
        if soft.is_some() {
            for k in 0..dims[2] {
                let at = (k * step_stride) as usize;
                steps[at..at + 16]
                    .copy_from_slice(bytemuck::bytes_of(&StepIndex { k: [k, 0, 0, 0] }));
            }
        }
        buffers.push({
            use wgpu::util::DeviceExt;
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("light volume step indices"),
                    contents: &steps,
                    usage: wgpu::BufferUsages::UNIFORM,
                })
        });
        let build_group = ctx.bind_group(
            "light volume build bind group",
            layout,
            &[
                wgpu::BindingResource::TextureView(&storage),
                uniforms.as_entire_binding(),
                wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffers[3],
                    offset: 0,
                    size: std::num::NonZeroU64::new(16),
                }),
                buffers[0].as_entire_binding(),
                buffers[1].as_entire_binding(),
                buffers[2].as_entire_binding(),
            ],
        );
        LightVolume {
            texture,
            view,
            uniforms,
            build_group,
            dims,
            buffers,
            step_stride,
            soft,
            built: None,
        }
    }

    /// The grid the next build writes.
    pub fn set_grid(&self, ctx: &GpuContext, plan: &LightVolumePlan) {
        ctx.queue.write_buffer(
            &self.uniforms,
            0,
            bytemuck::bytes_of(&LightGridUniforms::new(plan)),
        );
    }

    /// Bytes it takes: its texture and the soft build's buffers.
    pub fn bytes(&self) -> u64 {
        4 * self.dims.iter().map(|&d| d as u64).product::<u64>()
            + self.buffers.iter().map(|b| b.size()).sum::<u64>()
    }
}

/// A 1x1x1 light volume of full light (optical depth 0), bound where a view has none: f32
/// where the device filters it, else f16 (group 0's binding is a filterable float whatever the
/// method, so every view binds it).
pub fn stand_in(ctx: &GpuContext) -> wgpu::Texture {
    use wgpu::util::DeviceExt;
    let format = crate::gpu::volume_texture::filterable_float(&ctx.caps);
    let zero = vec![0u8; format.block_copy_size(None).unwrap_or(4) as usize];
    ctx.device.create_texture_with_data(
        &ctx.queue,
        &wgpu::TextureDescriptor {
            label: Some("no light volume"),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &zero,
    )
}
