//! GPU resources every view shares, built or uploaded once: device, pipelines, the volume
//! texture and its bind group, the TF tables, samplers, and the CPU boxes slices are cut from.
//! Views ([`super::view::View`]) read them; the viewer's compare view shares one upload.

use std::sync::Arc;

use glam::DVec3;

use super::boxes::Boxes;
use crate::error::Result;
use crate::gpu::layer_textures::LayerTextures;
use crate::gpu::pipelines::Pipelines;
use crate::gpu::targets::{self, LightSet};
use crate::gpu::volume_texture::{TfTexture, VolumeTexture};
use crate::gpu::GpuContext;
use crate::model::layers::Layer;
use crate::model::transfer::TransferFunction;
use crate::volume::Volume;

/// The volume on the GPU and what is known of it.
pub(super) struct VolumeResources {
    pub volume: Arc<Volume>,
    pub texture: VolumeTexture,
    /// Its central differences, made when a frame first shades by them (`Gradient::Texture`).
    pub gradient: Option<VolumeTexture>,
    /// Group 1 of every slice pass: volume, TF table, samplers.
    pub group: wgpu::BindGroup,
    /// What slices are cut from, for the current TF.
    pub boxes: Boxes,
    /// Its visible bricks, a texel each (the rays skip the empty ones), kept with `boxes`.
    pub occupancy: VolumeTexture,
}

/// GPU resources every view shares: built once, uploaded once.
pub struct Shared {
    pub(super) ctx: GpuContext,
    pub(super) pipelines: Pipelines,
    tf: TfTexture,
    /// The TF's integrals for pre-integrated slabs.
    preint: TfTexture,
    tf_cpu: TransferFunction,
    volume_sampler: wgpu::Sampler,
    light_sampler: wgpu::Sampler,
    pub(super) volume: Option<VolumeResources>,
    /// Bound as group 2 where a pass reads no light buffers.
    pub(super) no_light_group: wgpu::BindGroup,
    _no_light: (LightSet, wgpu::Buffer),
    /// Counts the volumes uploaded (what a cached result was computed for).
    pub(super) generation: u64,
    /// A 1x1 light map of 1: the incoming light of a view that is not a slab behind others.
    pub(super) white: wgpu::Texture,
    /// A 1x1x1 light volume of 1, bound where a view reads none.
    pub(super) no_light_volume: wgpu::Texture,
    /// Counts the changes of what the light depends on beyond the scene (the volume, its TF,
    /// the layers): a light volume built for an older count is stale.
    pub(super) light_inputs: u64,
    /// A 1x1x1 gradient bound where the volume has none made.
    no_gradient: VolumeTexture,
    /// The scene's layers over the volume, on the GPU and as read (the plan, the uniforms and
    /// empty-space skipping read them).
    layer_textures: LayerTextures,
    pub(super) layers: Arc<Vec<Layer>>,
}

impl Shared {
    pub fn new(ctx: GpuContext) -> Result<Self> {
        let pipelines = Pipelines::new(&ctx)?;
        let tf = TfTexture::new(&ctx, "transfer function table");
        let preint = TfTexture::new(&ctx, "pre-integration table");
        let tf_cpu = TransferFunction::preset("gray")?;
        tf.upload(&ctx, &tf_cpu);
        preint.upload_table(&ctx, &tf_cpu.preintegration().bake());
        let linear = |label| {
            ctx.device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                address_mode_w: wgpu::AddressMode::ClampToEdge,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        let volume_sampler = linear("volume sampler");
        let light_sampler = linear("light sampler");
        let no_light = LightSet::new(
            &ctx,
            "no light",
            wgpu::TextureFormat::Rgba16Float,
            [1, 1],
            1,
            0,
        );
        let no_blur = targets::float_buffer(&ctx, "no blurred light", 1);
        let no_light_group = targets::light_bind_group(
            &ctx,
            &pipelines.light_layout,
            "no light buffers",
            (&no_light.array, &no_light.array),
            &no_blur,
        );
        let white = light_map_texture(&ctx, &[1.0], [1, 1]);
        let no_gradient = crate::gpu::volume_texture::texture_3d(
            &ctx,
            "no gradient",
            [1, 1, 1],
            wgpu::TextureFormat::Rgba16Float,
            &[0; 8],
        )?;
        Ok(Shared {
            pipelines,
            tf,
            preint,
            tf_cpu,
            volume_sampler,
            light_sampler,
            volume: None,
            no_light_group,
            _no_light: (no_light, no_blur),
            generation: 0,
            no_light_volume: crate::gpu::light_volume::stand_in(&ctx),
            light_inputs: 0,
            white,
            no_gradient,
            layer_textures: LayerTextures::none(&ctx)?,
            layers: Arc::new(Vec::new()),
            ctx,
        })
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Uploads a volume for every view (the CPU copy is shared, not cloned).
    pub fn set_volume(&mut self, vol: Arc<Volume>) -> Result<()> {
        let texture = VolumeTexture::new(&self.ctx, &vol)?;
        let boxes = Boxes::new(&vol, &self.tf_cpu);
        let b = boxes.bricks();
        let occupancy = crate::gpu::volume_texture::texture_3d(
            &self.ctx,
            "visible bricks",
            b.grid,
            wgpu::TextureFormat::R8Unorm,
            &b.visible_mask(),
        )?;
        let group = self.volume_group(&texture, &self.no_gradient, &occupancy);
        // Layers were placed on the volume before: a new one starts without them.
        self.layers = Arc::new(Vec::new());
        self.layer_textures = LayerTextures::none(&self.ctx)?;
        self.volume = Some(VolumeResources {
            boxes,
            volume: vol,
            texture,
            gradient: None,
            group,
            occupancy,
        });
        self.generation += 1;
        self.light_inputs += 1;
        Ok(())
    }

    /// Group 1 for a volume texture and its gradient.
    fn volume_group(
        &self,
        texture: &VolumeTexture,
        gradient: &VolumeTexture,
        occupancy: &VolumeTexture,
    ) -> wgpu::BindGroup {
        self.ctx.bind_group(
            "volume bind group",
            &self.pipelines.volume_layout,
            &[
                wgpu::BindingResource::TextureView(&texture.view),
                wgpu::BindingResource::Sampler(&self.volume_sampler),
                wgpu::BindingResource::TextureView(&self.tf.view),
                wgpu::BindingResource::Sampler(&self.light_sampler),
                wgpu::BindingResource::TextureView(&self.preint.view),
                wgpu::BindingResource::TextureView(&gradient.view),
                wgpu::BindingResource::TextureView(&self.layer_textures.textures[0].view),
                wgpu::BindingResource::TextureView(&self.layer_textures.textures[1].view),
                wgpu::BindingResource::TextureView(&self.layer_textures.textures[2].view),
                wgpu::BindingResource::TextureView(&self.layer_textures.tf_view),
                self.layer_textures.uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(&occupancy.view),
            ],
        )
    }

    /// The visible bricks again on the GPU (after a new TF or new layers).
    fn upload_occupancy(&self) {
        if let Some(v) = self.volume.as_ref() {
            let b = v.boxes.bricks();
            let [x, y, z] = b.grid;
            self.ctx.queue.write_texture(
                v.occupancy.texture.as_image_copy(),
                &b.visible_mask(),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(x),
                    rows_per_image: Some(y),
                },
                wgpu::Extent3d {
                    width: x,
                    height: y,
                    depth_or_array_layers: z,
                },
            );
        }
    }

    /// Layers over the volume (placed on it, [`Layer::load`]): uploaded once; every view draws
    /// their sum with the volume. Empty: none. Call [`Shared::set_layer_uniforms`] for a new
    /// opacity or shown flag (no upload).
    pub fn set_layers(&mut self, layers: Vec<Layer>) -> Result<()> {
        self.layer_textures = LayerTextures::new(&self.ctx, &layers)?;
        self.layers = Arc::new(layers);
        self.generation += 1;
        self.light_inputs += 1;
        self.rebind_volume();
        self.layers_visible();
        Ok(())
    }

    /// New opacities, shown or cut flags of the layers set (their files and tables unchanged).
    pub fn set_layer_uniforms(&mut self, layers: &[Layer]) {
        // What empty-space skipping keeps depends on which layers are drawn, not how opaque:
        // an opacity slider's drag re-derives nothing from the voxels.
        let drawn = |ls: &[Layer]| ls.iter().map(|l| l.opacity() > 0.0).collect::<Vec<_>>();
        // The light reads each layer's opacity and cut flag, not what only the slice views
        // draw (iso levels).
        let lit = |ls: &[Layer]| {
            ls.iter()
                .map(|l| (l.opacity(), l.spec.cut))
                .collect::<Vec<_>>()
        };
        let (before, lit_before) = (drawn(&self.layers), lit(&self.layers));
        for (mine, new) in Arc::make_mut(&mut self.layers).iter_mut().zip(layers) {
            mine.spec = new.spec.clone();
        }
        self.layer_textures.set_uniforms(&self.ctx, &self.layers);
        self.generation += 1;
        if lit(&self.layers) != lit_before {
            self.light_inputs += 1;
        }
        if drawn(&self.layers) != before {
            self.layers_visible();
        }
    }

    /// The layers every view draws.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Group 1 again, after its layers changed.
    fn rebind_volume(&mut self) {
        if let Some(v) = self.volume.as_ref() {
            let gradient = v.gradient.as_ref().unwrap_or(&self.no_gradient);
            let group = self.volume_group(&v.texture, gradient, &v.occupancy);
            self.volume.as_mut().expect("checked above").group = group;
        }
    }

    /// Empty-space skipping keeps what the layers show.
    fn layers_visible(&mut self) {
        let boxes: Vec<(DVec3, DVec3)> =
            self.layers.iter().flat_map(|l| l.visible_boxes()).collect();
        if let Some(v) = self.volume.as_mut() {
            v.boxes.set_layers(&v.volume, &self.tf_cpu, &boxes);
        }
        self.upload_occupancy();
    }

    /// Makes the volume's gradient texture where a frame shades by it (one upload, kept).
    pub(super) fn ensure_gradient(&mut self) -> Result<()> {
        let Some(v) = self.volume.as_ref().filter(|v| v.gradient.is_none()) else {
            return Ok(());
        };
        let gradient = crate::gpu::volume_texture::gradient_texture(&self.ctx, &v.volume)?;
        let group = self.volume_group(&v.texture, &gradient, &v.occupancy);
        let v = self.volume.as_mut().expect("checked above");
        v.gradient = Some(gradient);
        v.group = group;
        Ok(())
    }

    /// The volume every view draws.
    pub fn volume(&self) -> Option<&Arc<Volume>> {
        self.volume.as_ref().map(|v| &v.volume)
    }

    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        self.tf.upload(&self.ctx, tf);
        self.preint
            .upload_table(&self.ctx, &tf.preintegration().bake());
        self.tf_cpu = tf.clone();
        self.light_inputs += 1;
        if let Some(v) = self.volume.as_mut() {
            v.boxes.set_tf(&v.volume, tf);
        }
        self.upload_occupancy();
    }

    pub fn transfer_function(&self) -> &TransferFunction {
        &self.tf_cpu
    }

    /// The smallest box holding every visible point of the volume (of a slab: of its own
    /// part, until [`Shared::set_visible_bounds`] gives it the whole's).
    pub fn visible_bounds(&self) -> Option<(DVec3, DVec3)> {
        self.volume.as_ref().and_then(|v| v.boxes.bounds())
    }

    /// World boxes of the bricks the current TF shows (empty before a volume, or where the TF
    /// shows nothing).
    pub fn visible_bricks(&self) -> Vec<(DVec3, DVec3)> {
        self.volume
            .as_ref()
            .map_or_else(Vec::new, |v| v.boxes.visible_bricks())
    }

    /// Gives a slab the whole volume's visible bounds (the union of every slab's), so its
    /// slices are cut and its light buffers framed as the whole volume's are: every slab of a
    /// distributed render then addresses the same light texels. Again after each new TF.
    pub fn set_visible_bounds(&mut self, bounds: Option<(DVec3, DVec3)>) {
        if let Some(v) = self.volume.as_mut() {
            v.boxes.set_bounds(bounds);
        }
    }

    /// The textures and buffers every view reads, with their sizes.
    pub fn bytes(&self) -> Vec<(String, u64)> {
        let mut v = Vec::new();
        if let Some(vol) = &self.volume {
            v.push(("volume texture".to_string(), vol.texture.bytes));
            if let Some(g) = &vol.gradient {
                v.push(("volume gradient".to_string(), g.bytes));
            }
        }
        v.extend(self.layer_textures.bytes(&self.layers));
        v.push(("transfer function".to_string(), self.tf.bytes));
        v.push(("pre-integration table".to_string(), self.preint.bytes));
        v
    }
}

/// A transmittance map as a texture group 0 can bind.
pub(super) fn light_map_texture(ctx: &GpuContext, values: &[f32], size: [u32; 2]) -> wgpu::Texture {
    use wgpu::util::DeviceExt;
    // f32 where it filters, else f16 (a thousandth: a quarter of an 8-bit level).
    let format = crate::gpu::volume_texture::filterable_float(&ctx.caps);
    let bytes: Vec<u8> = match format {
        wgpu::TextureFormat::R32Float => bytemuck::cast_slice(values).to_vec(),
        _ => values
            .iter()
            .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
            .collect(),
    };
    ctx.device.create_texture_with_data(
        &ctx.queue,
        &wgpu::TextureDescriptor {
            label: Some("incoming light"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &bytes,
    )
}

/// Group 0: the frame's uniforms and the incoming light.
/// Group 0 of a view: its frame uniforms, the light entering it and its light volume (the
/// stand-in of full light where None: other methods, and the light volume's own build).
pub(super) fn frame_bind_group(
    shared: &Shared,
    buffer: &wgpu::Buffer,
    incoming: &wgpu::Texture,
    light_volume: Option<&wgpu::TextureView>,
) -> wgpu::BindGroup {
    let view = incoming.create_view(&wgpu::TextureViewDescriptor {
        label: Some("incoming light view"),
        ..Default::default()
    });
    let stand_in = shared
        .no_light_volume
        .create_view(&wgpu::TextureViewDescriptor {
            label: Some("no light volume view"),
            ..Default::default()
        });
    shared.ctx.bind_group(
        "frame bind group",
        &shared.pipelines.frame_layout,
        &[
            buffer.as_entire_binding(),
            wgpu::BindingResource::TextureView(&view),
            wgpu::BindingResource::TextureView(light_volume.unwrap_or(&stand_in)),
        ],
    )
}
