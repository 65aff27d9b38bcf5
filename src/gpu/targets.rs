//! Render targets of one view: the float eye buffer (rebuilt on resize, or grown for shared render
//! passes) and the light textures of a shadow plan (kept while they serve the next frame's plan).

use crate::gpu::pipelines::Pipelines;
use crate::gpu::GpuContext;
use crate::model::caps::{EyeFormat, LightFormat};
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
        let (texture, view) = texture_2d(
            ctx,
            "eye buffer",
            canvas,
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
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

/// A plain 2D texture of one layer and mip and its whole view, labelled `label` and
/// `"{label} view"`: what pictures, the eye buffer and the termination mask are made of.
pub fn texture_2d(
    ctx: &GpuContext,
    label: &str,
    [width, height]: [u32; 2],
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some(&format!("{label} view")),
        ..Default::default()
    });
    (texture, view)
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

/// Bind group of two light-array views (`cur`, `prev` in the shaders) and soft shadows' blurred
/// light (`blurred_light`: the blur's column buffer, or any storage buffer where nothing blurs).
pub fn light_bind_group(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    label: &str,
    (cur, prev): (&wgpu::TextureView, &wgpu::TextureView),
    blurred: &wgpu::Buffer,
) -> wgpu::BindGroup {
    ctx.bind_group(
        label,
        layout,
        &[
            wgpu::BindingResource::TextureView(cur),
            wgpu::BindingResource::TextureView(prev),
            blurred.as_entire_binding(),
        ],
    )
}

/// A storage buffer of `floats` f32s (soft shadows' blur buffers; 1 float where a binding needs
/// one and nothing blurs).
pub fn float_buffer(ctx: &GpuContext, label: &str, floats: u64) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: 4 * floats.max(1),
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    })
}

/// Soft shadows' blur buffers: the light blurred along rows (row-major, each row with the
/// recursive filter's slack), then along columns (column-major), which the blurred seed reads.
/// `groups[set]` blurs the rows of light set `set`; `cols` the columns.
pub struct BlurBuffers {
    rows: wgpu::Buffer,
    cols: wgpu::Buffer,
    groups: Vec<wgpu::BindGroup>,
    cols_group: wgpu::BindGroup,
    /// The light group of the blurred seed: the column buffer, and a 1x1 set for the light views
    /// (the seed writes a light set, so it can bind none).
    pub seed_group: wgpu::BindGroup,
    _seed_views: LightSet,
}

impl BlurBuffers {
    fn new(ctx: &GpuContext, pipelines: &Pipelines, sets: &[LightSet], canvas: [u32; 2]) -> Self {
        let layout = &pipelines.blur_layout;
        let [row, col] = plan::blur_strides(canvas).map(u64::from);
        let rows = float_buffer(ctx, "blur rows", row * canvas[1] as u64);
        let cols = float_buffer(ctx, "blur columns", col * canvas[0] as u64);
        let group = |label: &str, src: &wgpu::TextureView, input: &wgpu::Buffer, out| {
            ctx.bind_group(
                label,
                layout,
                &[
                    wgpu::BindingResource::TextureView(src),
                    input.as_entire_binding(),
                    wgpu::BindingResource::Buffer(out),
                ],
            )
        };
        // Rows read the light set (their buffer input unused: the column buffer stands in).
        let groups = sets
            .iter()
            .map(|s| {
                let label = format!("blur rows of {}", s.label);
                group(&label, &s.array, &cols, rows.as_entire_buffer_binding())
            })
            .collect();
        let cols_group = group(
            "blur columns",
            &sets[0].array,
            &rows,
            cols.as_entire_buffer_binding(),
        );
        let format = sets[0].texture.format();
        let views = LightSet::new(ctx, "blurred seed's views", format, [1, 1], 1, 0);
        let seed_group = light_bind_group(
            ctx,
            &pipelines.light_layout,
            "blurred light",
            (&views.array, &views.array),
            &cols,
        );
        BlurBuffers {
            rows,
            cols,
            groups,
            cols_group,
            seed_group,
            _seed_views: views,
        }
    }

    /// The bind groups of the two halves of a blur of set `from`: rows, then columns.
    pub fn groups(&self, from: usize) -> [&wgpu::BindGroup; 2] {
        [&self.groups[from], &self.cols_group]
    }

    fn bytes(&self) -> [(String, u64); 2] {
        [
            ("blur rows".to_string(), self.rows.size()),
            ("blur columns".to_string(), self.cols.size()),
        ]
    }
}

/// What a set of light textures was made for: equal keys, interchangeable textures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ShadowKey {
    layout: ShadowLayout,
    layers: u32,
    format: LightFormat,
    /// Soft shadows' blur buffers.
    blurred: bool,
}

/// The light textures of a shadow plan and the bind groups that read them. The sets are the
/// plan's (`ShadowPlan::sets`): half-angle the one light buffer; prefix A and B, ping-ponged by
/// pass parity; paper the light buffers and the two attenuation buffers; with soft shadows, the
/// blur's buffers beside them.
pub struct ShadowTargets {
    key: ShadowKey,
    /// Light-buffer texels in use (this frame's), from the origin.
    pub size: [u32; 2],
    /// The textures' size.
    pub canvas: [u32; 2],
    pub sets: Vec<LightSet>,
    /// `groups[cur * sets + prev]` binds set `cur` as `cur` and set `prev` as `prev`.
    groups: Vec<wgpu::BindGroup>,
    pub blur: Option<BlurBuffers>,
    /// What the light groups bind as blurred light where nothing blurs.
    _no_blur: Option<wgpu::Buffer>,
}

impl ShadowTargets {
    pub fn new(
        ctx: &GpuContext,
        pipelines: &Pipelines,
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
        debug_assert_eq!(sets.len(), plan.sets());
        let blur = plan
            .blurred
            .then(|| BlurBuffers::new(ctx, pipelines, &sets, canvas));
        let no_blur = blur
            .is_none()
            .then(|| float_buffer(ctx, "no blurred light", 1));
        let blurred = blur
            .as_ref()
            .map_or_else(|| no_blur.as_ref().unwrap(), |b| &b.cols);
        let mut groups = Vec::with_capacity(sets.len() * sets.len());
        for cur in &sets {
            for prev in &sets {
                let label = format!("lights ({} | {})", cur.label, prev.label);
                let views = (&cur.array, &prev.array);
                let bgl = &pipelines.light_layout;
                groups.push(light_bind_group(ctx, bgl, &label, views, blurred));
            }
        }
        ShadowTargets {
            key: ShadowKey {
                layout,
                layers,
                format: plan.format,
                blurred: plan.blurred,
            },
            size: plan.size,
            canvas,
            sets,
            groups,
            blur,
            _no_blur: no_blur,
        }
    }

    /// Whether these textures serve `plan` at `m` slices per pass on textures of `canvas`
    /// (see [`plan::keeps`]).
    pub fn serves(&self, plan: &ShadowPlan, m: u32, canvas: [u32; 2]) -> bool {
        let key = ShadowKey {
            layout: plan.layout,
            layers: plan.layout.layers(m),
            format: plan.format,
            blurred: plan.blurred,
        };
        key == self.key && plan::keeps(self.canvas, canvas, plan.layout.shared())
    }

    /// The bind group that reads sets `(cur, prev)`.
    pub fn group(&self, (cur, prev): (usize, usize)) -> &wgpu::BindGroup {
        &self.groups[cur * self.sets.len() + prev]
    }

    pub fn bytes(&self) -> Vec<(String, u64)> {
        let sets = self.sets.iter().map(|s| (s.label.to_string(), s.bytes));
        sets.chain(self.blur.iter().flat_map(|b| b.bytes()))
            .collect()
    }
}
