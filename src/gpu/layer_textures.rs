//! Layers -> GPU: each layer's 3D texture (a label layer's voxels pre-classified to RGBA8, a
//! scalar layer's values as the base's are stored), one 2D table of the scalar layers' TFs (a
//! row each) and the layers' uniforms, all in group 1 beside the base volume. Stand-ins (a
//! 1x1x1 texture) fill the bindings of layers a scene does not have, so one bind group layout
//! serves every scene and a scene without layers binds and draws as before.

use wgpu::util::DeviceExt;

use super::uniforms::LayerUniforms;
use super::volume_texture::{self, VolumeTexture};
use super::GpuContext;
use crate::error::Result;
use crate::model::layers::{Content, Layer, MAX_LAYERS};
use crate::model::transfer::LUT_SIZE;

/// The layers on the GPU.
pub struct LayerTextures {
    /// One per binding; a layer's own or the stand-in.
    pub textures: Vec<VolumeTexture>,
    /// Row k: layer k's TF table (`LUT_SIZE` RGBA f32); zero rows for label layers.
    pub tf: wgpu::Texture,
    pub tf_view: wgpu::TextureView,
    pub uniforms: wgpu::Buffer,
    /// Layers drawn (the first `count` bindings are theirs).
    pub count: u32,
}

impl LayerTextures {
    /// No layers: the stand-ins.
    pub fn none(ctx: &GpuContext) -> Result<Self> {
        Self::new(ctx, &[])
    }

    /// Uploads `layers` (at most [`MAX_LAYERS`]).
    pub fn new(ctx: &GpuContext, layers: &[Layer]) -> Result<Self> {
        let mut textures = Vec::with_capacity(MAX_LAYERS);
        for (k, l) in layers.iter().take(MAX_LAYERS).enumerate() {
            textures.push(layer_texture(ctx, k, l)?);
        }
        while textures.len() < MAX_LAYERS {
            textures.push(volume_texture::texture_3d(
                ctx,
                "no layer",
                [1, 1, 1],
                wgpu::TextureFormat::Rgba8Unorm,
                &[0; 4],
            )?);
        }
        let mut table = vec![[0f32; 4]; LUT_SIZE * MAX_LAYERS];
        for (k, l) in layers.iter().take(MAX_LAYERS).enumerate() {
            if let Content::Scalar { tf } = &l.content {
                table[k * LUT_SIZE..(k + 1) * LUT_SIZE].copy_from_slice(&tf.bake());
            }
        }
        let tf = ctx.device.create_texture_with_data(
            &ctx.queue,
            &wgpu::TextureDescriptor {
                label: Some("layer transfer function tables"),
                size: wgpu::Extent3d {
                    width: LUT_SIZE as u32,
                    height: MAX_LAYERS as u32,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&table),
        );
        let tf_view = tf.create_view(&wgpu::TextureViewDescriptor {
            label: Some("layer transfer function tables view"),
            ..Default::default()
        });
        let uniforms = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("layer uniforms"),
                contents: bytemuck::bytes_of(&LayerUniforms::new(layers)),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
        Ok(LayerTextures {
            textures,
            tf,
            tf_view,
            uniforms,
            count: layers.len().min(MAX_LAYERS) as u32,
        })
    }

    /// New opacities, shown flags or cut flags: the uniforms alone (no texture is uploaded).
    pub fn set_uniforms(&self, ctx: &GpuContext, layers: &[Layer]) {
        ctx.queue.write_buffer(
            &self.uniforms,
            0,
            bytemuck::bytes_of(&LayerUniforms::new(layers)),
        );
    }

    /// Bytes each layer's texture takes, by name, and the TF rows they share (`--stats`'s and
    /// `mspp bench`'s memory lines); nothing without layers.
    pub fn bytes(&self, layers: &[Layer]) -> Vec<(String, u64)> {
        let mut v: Vec<(String, u64)> = layers
            .iter()
            .zip(&self.textures)
            .map(|(l, t)| (format!("layer {}", l.name()), t.bytes))
            .collect();
        if !layers.is_empty() {
            v.push((
                "layer TF tables".into(),
                (LUT_SIZE * MAX_LAYERS * 16) as u64,
            ));
        }
        v
    }
}

/// Layer k's texture: labels pre-classified (alpha-weighted colour and alpha, RGBA8), values as
/// the base's would be stored.
fn layer_texture(ctx: &GpuContext, k: usize, l: &Layer) -> Result<VolumeTexture> {
    let label = format!("layer {k} ({})", l.name());
    // A layer is read whole: past the device's 3D limit it is refused, naming the layer (the
    // base's --downsample does not apply to it).
    let dims = l.volume.dims;
    let limit = ctx.caps.max_texture_3d;
    if dims.iter().any(|&d| d > limit) {
        return Err(crate::error::Error::Parse(format!(
            "layer {}: {}x{}x{} voxels are past this device's 3D textures of {limit}",
            l.name(),
            dims[0],
            dims[1],
            dims[2]
        )));
    }
    match l.classified() {
        Some(texels) => volume_texture::texture_3d(
            ctx,
            &label,
            l.volume.dims,
            wgpu::TextureFormat::Rgba8Unorm,
            bytemuck::cast_slice(&texels),
        ),
        None => VolumeTexture::labelled(ctx, &l.volume, &label),
    }
}
