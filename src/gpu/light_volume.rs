//! The light-volume method on the GPU: the 3D texture its light lives in (written by a compute
//! pass, read by the eye through a linear filter), the build's uniforms and bind group, and its
//! compute pipelines (one per specialisation, as the slice pipelines). A view owns its light
//! volume; frame setup decides its grid and whether it is stale (`render::frame`).

use std::collections::HashMap;

use crate::gpu::pipelines::{module, uniform_entry, Variant};
use crate::gpu::GpuContext;
use crate::render::light_grid::LightGrid;

/// The light's texel format: f32, filtered by the eye's sampler (the method asks for
/// filterable f32, `DeviceCaps::float32_filterable`).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

/// The side of a build workgroup (columns of the grid across the light).
pub const GROUP: u32 = 8;

/// The build's uniforms. Mirrors `struct LightGrid` in `shaders/light_volume.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightGridUniforms {
    pub world_from_texel: [[f32; 4]; 4],
    pub dims: [u32; 4],
    /// x: world length between nodes, y: march steps per node.
    pub step: [f32; 4],
}
const _: () = assert!(
    std::mem::size_of::<LightGridUniforms>() == 96,
    "LightGridUniforms mirrors struct LightGrid in light_volume.wgsl"
);

impl LightGridUniforms {
    pub fn new(g: &LightGrid, steps: u32) -> Self {
        LightGridUniforms {
            world_from_texel: g.world_from_texel.as_mat4().to_cols_array_2d(),
            dims: [g.dims[0], g.dims[1], g.dims[2], 0],
            step: [g.spacing as f32, steps as f32, 0.0, 0.0],
        }
    }
}

/// The build's layout and its pipelines, by specialisation.
pub struct BuildPipelines {
    /// Group 2 of the build: the light texture (storage) and the grid's uniforms.
    pub layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
    pipelines: HashMap<Variant, wgpu::ComputePipeline>,
}

impl BuildPipelines {
    pub fn new(
        ctx: &GpuContext,
        frame: &wgpu::BindGroupLayout,
        volume: &wgpu::BindGroupLayout,
    ) -> Self {
        let d = &ctx.device;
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
                uniform_entry(1, wgpu::ShaderStages::COMPUTE),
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
            module: module(
                ctx,
                "light_volume.wgsl",
                crate::gpu::shaders::light_volume_source(),
            ),
            pipelines: HashMap::new(),
        }
    }

    /// The build for `variant` (its cut, layers and their kinds).
    pub fn get(&mut self, ctx: &GpuContext, variant: Variant) -> &wgpu::ComputePipeline {
        let (layout, module) = (&self.pipeline_layout, &self.module);
        self.pipelines.entry(variant).or_insert_with(|| {
            let constants = variant.constants();
            ctx.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&format!("light volume build {variant:?}")),
                    layout: Some(layout),
                    module,
                    entry_point: Some("build"),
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
    /// What its light was built for (`render::frame::light_key`); None: never built.
    pub key: Option<u64>,
}

impl LightVolume {
    /// A light volume of `dims` texels (unbuilt).
    pub fn new(ctx: &GpuContext, layout: &wgpu::BindGroupLayout, dims: [u32; 3]) -> Self {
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
        let build_group = ctx.bind_group(
            "light volume build bind group",
            layout,
            &[
                wgpu::BindingResource::TextureView(&storage),
                uniforms.as_entire_binding(),
            ],
        );
        LightVolume {
            texture,
            view,
            uniforms,
            build_group,
            dims,
            key: None,
        }
    }

    /// The grid the next build writes.
    pub fn set_grid(&self, ctx: &GpuContext, grid: &LightGrid, steps: u32) {
        ctx.queue.write_buffer(
            &self.uniforms,
            0,
            bytemuck::bytes_of(&LightGridUniforms::new(grid, steps)),
        );
    }

    /// Bytes its texture takes.
    pub fn bytes(&self) -> u64 {
        4 * self.dims.iter().map(|&d| d as u64).product::<u64>()
    }
}

/// A 1x1x1 light volume of full light, bound where a view has none (and while one is built).
pub fn stand_in(ctx: &GpuContext) -> wgpu::Texture {
    use wgpu::util::DeviceExt;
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
            format: FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::bytes_of(&0.0f32),
    )
}
