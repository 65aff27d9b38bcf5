//! Render targets: the float eye buffer (rebuilt on resize only), the layered light buffers and
//! attenuation ping-pong (rebuilt when the shadow layout or light size changes), and readback.

use crate::error::{Error, Result};
use crate::gpu::GpuContext;

/// The eye buffer: premultiplied colour C and opacity A, blended in float, never sRGB. The image
/// is its `width x height` corner; the texture is larger (`canvas`) only when it shares render
/// passes with light buffers that are taller or wider than the image.
pub struct EyeTarget {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub format: wgpu::TextureFormat,
    pub width: u32,
    pub height: u32,
    pub canvas: [u32; 2],
}

impl EyeTarget {
    /// f32 where the adapter can blend it (no drift over a thousand slices), else f16.
    pub fn format_for(ctx: &GpuContext) -> wgpu::TextureFormat {
        if ctx.features.contains(wgpu::Features::FLOAT32_BLENDABLE) {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        }
    }

    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Self {
        Self::with_canvas(ctx, width, height, [width, height])
    }

    pub fn with_canvas(ctx: &GpuContext, width: u32, height: u32, canvas: [u32; 2]) -> Self {
        let format = Self::format_for(ctx);
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("eye buffer"),
            size: wgpu::Extent3d {
                width: canvas[0],
                height: canvas[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("eye buffer view"),
            ..Default::default()
        });
        EyeTarget {
            texture,
            view,
            format,
            width,
            height,
            canvas,
        }
    }

    pub fn bytes(&self) -> u64 {
        texel_bytes(self.format) * self.canvas[0] as u64 * self.canvas[1] as u64
    }
}

/// A colour attachment that stores what the pass draws, loading or clearing first.
pub fn attachment(
    view: &wgpu::TextureView,
    load: wgpu::LoadOp<wgpu::Color>,
) -> wgpu::RenderPassColorAttachment<'_> {
    wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target: None,
        ops: wgpu::Operations {
            load,
            store: wgpu::StoreOp::Store,
        },
    }
}

pub fn texel_bytes(f: wgpu::TextureFormat) -> u64 {
    f.block_copy_size(None).unwrap_or(4) as u64
}

/// A stack of light buffers: one 2D-array texture, its layers from `first_attached` on the
/// attachments of the light pass, and all of them one binding of the eye pass.
pub struct LightSet {
    pub texture: wgpu::Texture,
    pub attachments: Vec<wgpu::TextureView>,
    pub array: wgpu::TextureView,
    pub bytes: u64,
    pub texture_label: String,
}

impl LightSet {
    pub fn new(
        ctx: &GpuContext,
        label: &str,
        format: wgpu::TextureFormat,
        size: [u32; 2],
        layers: u32,
        first_attached: u32,
    ) -> Self {
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: layers,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let layer_views = (first_attached..layers)
            .map(|i| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some(&format!("{label} layer {i}")),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: i,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let array = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} array")),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        LightSet {
            texture,
            attachments: layer_views,
            array,
            bytes: texel_bytes(format) * size[0] as u64 * size[1] as u64 * layers as u64,
            texture_label: label.to_string(),
        }
    }
}

/// Copies a texture layer to the CPU as tightly packed rows (wgpu wants 256-byte rows).
pub fn read_texture(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    layer: u32,
    width: u32,
    height: u32,
) -> Result<Vec<u8>> {
    let bpp = texel_bytes(texture.format()) as u32;
    let unpadded = width * bpp;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback encoder"),
        });
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d {
                x: 0,
                y: 0,
                z: layer,
            },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    ctx.queue.submit([enc.finish()]);
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait_idle()?;
    rx.recv()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let mut out = Vec::with_capacity((unpadded * height) as usize);
    for row in 0..height as usize {
        let start = row * padded as usize;
        out.extend_from_slice(&data[start..start + unpadded as usize]);
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}

/// Decodes float texels (f32 or f16, `channels` per texel) to f32.
pub fn decode_floats(format: wgpu::TextureFormat, bytes: &[u8]) -> Vec<f32> {
    match format {
        wgpu::TextureFormat::Rgba32Float | wgpu::TextureFormat::R32Float => {
            bytemuck::pod_collect_to_vec::<u8, f32>(bytes)
        }
        wgpu::TextureFormat::Rgba16Float | wgpu::TextureFormat::R16Float => {
            bytemuck::pod_collect_to_vec::<u8, half::f16>(bytes)
                .into_iter()
                .map(f32::from)
                .collect()
        }
        wgpu::TextureFormat::R8Unorm | wgpu::TextureFormat::Rgba8Unorm => {
            bytes.iter().map(|&b| b as f32 / 255.0).collect()
        }
        f => panic!("decode_floats: unsupported format {f:?}"),
    }
}

/// How the light buffers of a shadowed frame are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ShadowLayout {
    /// `uniforms::MODE_*`.
    pub mode: u32,
    /// Texture layers per light set.
    pub layers: u32,
    /// Light channels per texel: 1, or 4 when slices are packed into RGBA channels.
    pub channels: u32,
    /// prefix with one slice per layer: layer c holds the light reaching slice c of the pass,
    /// so layer 0 (the light entering it, filled by a copy) is no attachment, and an eye pass
    /// reads only this pass's set.
    pub seed_layer: bool,
    /// The eye pass of one group and the light pass of the next share a render pass.
    pub fused: bool,
    pub format: wgpu::TextureFormat,
    /// Light-buffer texels in use, from the origin.
    pub size: [u32; 2],
    /// The light textures' size: `size`, or the eye canvas when `fused`.
    pub canvas: [u32; 2],
}

/// Whether prefix MSPP puts a group's eye pass and the next group's light pass in one render pass
/// (half the passes). They must then share a size, so the light textures grow to the eye
/// buffer's and the eye buffer to theirs: worth it while neither grows more than 4-fold (more
/// memory to clear and hold than the passes saved are worth where the image is much larger).
pub fn fuse_passes(image: [u32; 2], light: [u32; 2], light_attachments: u32, fits: bool) -> bool {
    let area = |s: [u32; 2]| s[0] as u64 * s[1] as u64;
    let canvas = [image[0].max(light[0]), image[1].max(light[1])];
    fits && light_attachments >= 1 && area(canvas) <= 4 * area(image).min(area(light))
}

/// The light-side targets of one layout and the bind groups that read them.
/// half-angle: `sets = [light]`. prefix: `sets = [A, B]` ping-ponged by pass parity.
/// paper: `sets = [light buffers, attenuation 0, attenuation 1]`.
pub struct ShadowTargets {
    pub layout: ShadowLayout,
    pub sets: Vec<LightSet>,
    /// Eye (and fold) bind group for pass parity p.
    pub eye_groups: Vec<wgpu::BindGroup>,
    /// Light-pass bind group for pass parity p (never binds the set being drawn into).
    pub light_groups: Vec<wgpu::BindGroup>,
}

/// Bind group of two light-array views (`cur`, `prev` in the shaders).
pub fn light_bind_group(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    label: &str,
    cur: &wgpu::TextureView,
    prev: &wgpu::TextureView,
) -> wgpu::BindGroup {
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(cur),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(prev),
            },
        ],
    })
}

impl ShadowTargets {
    pub fn new(
        ctx: &GpuContext,
        bgl: &wgpu::BindGroupLayout,
        dummy: &wgpu::BindGroup,
        layout: ShadowLayout,
    ) -> Self {
        use crate::gpu::uniforms::{MODE_HALF_ANGLE, MODE_PAPER, MODE_PREFIX};
        let first = layout.seed_layer as u32;
        let set = |label: &str, fmt, layers, first| {
            LightSet::new(ctx, label, fmt, layout.canvas, layers, first)
        };
        let bg = |label: &str, a: &LightSet, b: &LightSet| {
            light_bind_group(ctx, bgl, label, &a.array, &b.array)
        };
        let (sets, eye_groups, light_groups) = match layout.mode {
            MODE_HALF_ANGLE => {
                let s = vec![set("light buffer", layout.format, 1, 0)];
                let e = vec![bg("half-angle eye", &s[0], &s[0])];
                (s, e, vec![dummy.clone()])
            }
            MODE_PREFIX => {
                let s = vec![
                    set("light prefix A", layout.format, layout.layers, first),
                    set("light prefix B", layout.format, layout.layers, first),
                ];
                // With a seed layer the eye reads its own pass's set only, which leaves the
                // other free to be the next light pass's attachments in the same render pass.
                let prev = |p: usize| if layout.seed_layer { p } else { 1 - p };
                let e = vec![
                    bg("prefix eye even", &s[0], &s[prev(0)]),
                    bg("prefix eye odd", &s[1], &s[prev(1)]),
                ];
                let l = vec![
                    bg("prefix seed even", &s[1], &s[1]),
                    bg("prefix seed odd", &s[0], &s[0]),
                ];
                (s, e, l)
            }
            MODE_PAPER => {
                // The attenuation buffer holds one value; its precision follows the light buffers'.
                let att = match layout.format {
                    wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::R8Unorm => {
                        wgpu::TextureFormat::R8Unorm
                    }
                    wgpu::TextureFormat::Rgba32Float | wgpu::TextureFormat::R32Float => {
                        wgpu::TextureFormat::R32Float
                    }
                    _ => wgpu::TextureFormat::R16Float,
                };
                let s = vec![
                    set("light buffers", layout.format, layout.layers, 0),
                    set("attenuation 0", att, 1, 0),
                    set("attenuation 1", att, 1, 0),
                ];
                let e = vec![
                    bg("paper eye even", &s[0], &s[1]),
                    bg("paper eye odd", &s[0], &s[2]),
                ];
                (s, e, vec![dummy.clone()])
            }
            m => panic!("unknown shadow mode {m}"),
        };
        ShadowTargets {
            layout,
            sets,
            eye_groups,
            light_groups,
        }
    }

    pub fn bytes(&self) -> Vec<(String, u64)> {
        self.sets
            .iter()
            .map(|s| (s.texture_label.clone(), s.bytes))
            .collect()
    }
}
