//! Render targets of one view: the float eye buffer (rebuilt on resize, or grown for shared render
//! passes) and the light textures of a shadow plan (kept while they serve the next frame's plan).

use crate::caps::{EyeFormat, LightFormat};
use crate::gpu::GpuContext;
use crate::plan::{self, ShadowLayout, ShadowPlan};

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
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Self {
        Self::with_canvas(ctx, width, height, [width, height])
    }

    pub fn with_canvas(ctx: &GpuContext, width: u32, height: u32, canvas: [u32; 2]) -> Self {
        // The policy is `DeviceCaps::eye_format`.
        let format = eye_texture_format(ctx.caps.eye_format());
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

/// The texture format of an eye buffer of this format.
pub fn eye_texture_format(f: EyeFormat) -> wgpu::TextureFormat {
    match f {
        EyeFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
        EyeFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
    }
}

/// The texture format of light buffers of this precision with 1 or 4 channels.
pub fn light_texture_format(f: LightFormat, channels: u32) -> wgpu::TextureFormat {
    use wgpu::TextureFormat as F;
    match (f, channels) {
        (LightFormat::Unorm8, 1) => F::R8Unorm,
        (LightFormat::Unorm8, _) => F::Rgba8Unorm,
        (LightFormat::Float16, 1) => F::R16Float,
        (LightFormat::Float16, _) => F::Rgba16Float,
        (LightFormat::Float32, 1) => F::R32Float,
        (LightFormat::Float32, _) => F::Rgba32Float,
    }
}

/// A stack of light buffers: one 2D-array texture, its layers from `first_attached` on the
/// attachments of the light pass, and all of them one binding of the eye pass.
pub struct LightSet {
    pub texture: wgpu::Texture,
    pub attachments: Vec<wgpu::TextureView>,
    pub array: wgpu::TextureView,
    pub bytes: u64,
    pub label: &'static str,
}

impl LightSet {
    pub fn new(
        ctx: &GpuContext,
        label: &'static str,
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
        let attachments = (first_attached..layers)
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
            attachments,
            array,
            bytes: texel_bytes(format) * size[0] as u64 * size[1] as u64 * layers as u64,
            label,
        }
    }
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

/// What a set of light textures was made for: equal keys, interchangeable textures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ShadowKey {
    layout: ShadowLayout,
    layers: u32,
    format: LightFormat,
    /// Soft shadows' scratch buffer is the last set.
    scratch: bool,
}

/// The light textures of a shadow plan and the bind groups that read them. The sets are the
/// plan's (`ShadowPlan::sets`): half-angle the one light buffer; prefix A and B, ping-ponged by
/// pass parity; paper the light buffers and the two attenuation buffers; with soft shadows, a
/// scratch buffer last (half of each blur).
pub struct ShadowTargets {
    key: ShadowKey,
    /// Light-buffer texels in use (this frame's), from the origin.
    pub size: [u32; 2],
    /// The textures' size.
    pub canvas: [u32; 2],
    pub sets: Vec<LightSet>,
    /// `groups[cur * sets + prev]` binds set `cur` as `cur` and set `prev` as `prev`.
    groups: Vec<wgpu::BindGroup>,
}

impl ShadowTargets {
    pub fn new(
        ctx: &GpuContext,
        bgl: &wgpu::BindGroupLayout,
        plan: &ShadowPlan,
        m: u32,
        canvas: [u32; 2],
    ) -> Self {
        let layout = plan.layout;
        let format = light_texture_format(plan.format, layout.channels());
        let (layers, first) = (layout.layers(m), layout.first_attached());
        let set = |label, fmt, layers, first| LightSet::new(ctx, label, fmt, canvas, layers, first);
        let sets = match layout {
            ShadowLayout::HalfAngle => vec![set("light buffer", format, 1, 0)],
            ShadowLayout::PrefixLayered { .. } | ShadowLayout::PrefixPacked => vec![
                set("light prefix A", format, layers, first),
                set("light prefix B", format, layers, first),
            ],
            ShadowLayout::Paper { .. } => {
                // The attenuation buffer holds one value at the light buffers' precision.
                let att = light_texture_format(plan.format, 1);
                vec![
                    set("light buffers", format, layers, 0),
                    set("attenuation 0", att, 1, 0),
                    set("attenuation 1", att, 1, 0),
                ]
            }
        };
        let mut sets = sets;
        if plan.scratch().is_some() {
            sets.push(set("blur scratch", light_texture_format(plan.format, 1), 1, 0));
        }
        debug_assert_eq!(sets.len(), plan.sets());
        let mut groups = Vec::with_capacity(sets.len() * sets.len());
        for cur in &sets {
            for prev in &sets {
                let label = format!("lights ({} | {})", cur.label, prev.label);
                groups.push(light_bind_group(ctx, bgl, &label, &cur.array, &prev.array));
            }
        }
        ShadowTargets {
            key: ShadowKey {
                layout,
                layers,
                format: plan.format,
                scratch: plan.scratch().is_some(),
            },
            size: plan.size,
            canvas,
            sets,
            groups,
        }
    }

    /// Whether these textures serve `plan` at `m` slices per pass on textures of `canvas`
    /// (see [`plan::keeps`]).
    pub fn serves(&self, plan: &ShadowPlan, m: u32, canvas: [u32; 2]) -> bool {
        let key = ShadowKey {
            layout: plan.layout,
            layers: plan.layout.layers(m),
            format: plan.format,
            scratch: plan.scratch().is_some(),
        };
        key == self.key && plan::keeps(self.canvas, canvas, plan.layout.shared())
    }

    /// The bind group that reads sets `(cur, prev)`.
    pub fn group(&self, (cur, prev): (usize, usize)) -> &wgpu::BindGroup {
        &self.groups[cur * self.sets.len() + prev]
    }

    pub fn bytes(&self) -> Vec<(String, u64)> {
        self.sets
            .iter()
            .map(|s| (s.label.to_string(), s.bytes))
            .collect()
    }
}
