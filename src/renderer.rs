//! Rendering a scene: [`Shared`] GPU resources (device, pipelines, the volume texture, the TF table,
//! samplers) built once, and any number of [`View`]s, each with its own eye buffer, light
//! textures, slice geometry, uniforms, timer and display resolve. A [`Renderer`] is one of each:
//! what the tests, the CLI and the bench drive; the viewer adds a second view to compare methods.

use std::sync::Arc;

use glam::{DMat4, DVec3};

use crate::error::{Error, Result};
use crate::gpu::encoder::{Recorded, Recorder};
use crate::gpu::geometry::GpuGeometry;
use crate::gpu::pipelines::Pipelines;
use crate::gpu::pipelines::Variant;
use crate::gpu::readback::{decode_floats, read_buffer, read_texture};
use crate::gpu::targets::{self, EyeTarget, LightSet, ShadowTargets};
use crate::gpu::uniforms::{DisplayUniforms, FrameUniforms};
use crate::gpu::volume_texture::{TfTexture, VolumeTexture};
use crate::gpu::GpuContext;
use crate::methods::{
    EmptySpace, FrameStats, Integration, LightPrecision, Method, RenderSettings, ShadowEstimator,
    SliceCount, MAX_SLICES,
};
use crate::occupancy::Bricks;
use crate::plan::{self, BlendOrder, FramePlan, Pass, PlanInput, Step};
use crate::scene::{light_projection_aabb, Scene};
use crate::slicer::BoxSet;
use crate::transfer::{TransferFunction, DREF, LUT_SIZE};
use crate::volume::Volume;

/// The volume on the GPU and what is known of it.
struct VolumeResources {
    volume: Arc<Volume>,
    texture: VolumeTexture,
    /// Group 1 of every slice pass: volume, TF table, samplers.
    group: wgpu::BindGroup,
    /// Which bricks the TF makes visible; slices are cut from them.
    bricks: Bricks,
    /// The visible bricks' boxes, and the visible bounds as one box (what the light buffers
    /// fit, and what slices are cut from with `EmptySpace::Bounds`).
    brick_boxes: BoxSet,
    bounds_box: BoxSet,
    /// For pre-integrated slabs, which reach `dist` beyond their slice: (dist, the boxes within
    /// dist of a visible brick, the bounds grown by dist), made when first needed for this TF.
    around: Vec<(f64, BoxSet, BoxSet)>,
    /// A slab's boxes cut to voxel layers (its light-only frames), made when first needed.
    layered: Vec<((u32, u32), EmptySpace, BoxSet)>,
}

impl VolumeResources {
    /// The boxes slices are cut from, cut to voxel layers `[lo, hi)` along z: a light-only
    /// frame of a slab rasterises only what it keeps.
    fn in_layers(&mut self, layers: (u32, u32), es: EmptySpace) -> &BoxSet {
        let k = match self.layered.iter().position(|l| l.0 == layers && l.1 == es) {
            Some(k) => k,
            None => {
                let (a, b) = self.bricks.layer_box(layers.0, layers.1);
                let from = match es {
                    EmptySpace::Bricks => &self.brick_boxes,
                    EmptySpace::Bounds => &self.bounds_box,
                };
                let boxes = from
                    .boxes
                    .iter()
                    .map(|&(lo, hi)| (lo.max(a), hi.min(b)))
                    .filter(|(lo, hi)| lo.z < hi.z)
                    .collect();
                if self.layered.len() >= 4 {
                    self.layered.remove(0);
                }
                self.layered.push((layers, es, BoxSet::new(boxes)));
                self.layered.len() - 1
            }
        };
        &self.layered[k].2
    }

    /// The visible set for a new TF.
    fn set_tf(&mut self, tf: &TransferFunction) {
        self.bricks.set_tf(&self.volume, tf);
        self.cut_boxes();
    }

    /// The boxes slices are cut from, for the bricks' visible set and bounds; a slab's bounds
    /// box is cut to the slab (its bricks lie in it already).
    fn cut_boxes(&mut self) {
        self.brick_boxes = BoxSet::new(self.bricks.boxes());
        let own = self
            .volume
            .part
            .map(|p| self.bricks.layer_box(p.lit.0, p.lit.1));
        let bounds = self.bricks.bounds().and_then(|(lo, hi)| match own {
            Some((a, b)) => {
                let (lo, hi) = (lo.max(a), hi.min(b));
                (lo.z < hi.z).then_some((lo, hi))
            }
            None => Some((lo, hi)),
        });
        self.bounds_box = BoxSet::new(bounds.into_iter().collect());
        self.around.clear();
        self.layered.clear();
    }

    /// The visible bricks and bounds grown by `dist` (a few kept for the next frames: the
    /// viewer's preview and still frames differ in slices, so in reach).
    fn around(&mut self, dist: f64) -> (&BoxSet, &BoxSet) {
        let k = match self.around.iter().position(|a| a.0 == dist) {
            Some(k) => k,
            None => {
                if self.around.len() >= 4 {
                    self.around.remove(0);
                }
                let bricks = BoxSet::new(self.bricks.boxes_within(dist));
                let bounds = BoxSet::new(self.bricks.bounds_within(dist).into_iter().collect());
                self.around.push((dist, bricks, bounds));
                self.around.len() - 1
            }
        };
        let a = &self.around[k];
        (&a.1, &a.2)
    }
}

/// GPU resources every view shares: built once, uploaded once.
pub struct Shared {
    ctx: GpuContext,
    pipelines: Pipelines,
    tf: TfTexture,
    /// The TF's integrals for pre-integrated slabs.
    preint: TfTexture,
    tf_cpu: TransferFunction,
    volume_sampler: wgpu::Sampler,
    light_sampler: wgpu::Sampler,
    volume: Option<VolumeResources>,
    /// Bound as group 2 where a pass reads no light buffers.
    no_light_group: wgpu::BindGroup,
    _no_light: LightSet,
    /// Counts the volumes uploaded (what a cached result was computed for).
    generation: u64,
    /// A 1x1 light map of 1: the incoming light of a view that is not a slab behind others.
    white: wgpu::Texture,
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
        let no_light_group = targets::light_bind_group(
            &ctx,
            &pipelines.light_layout,
            "no light buffers",
            &no_light.array,
            &no_light.array,
        );
        let white = light_map_texture(&ctx, &[1.0], [1, 1]);
        Ok(Shared {
            ctx,
            pipelines,
            tf,
            preint,
            tf_cpu,
            volume_sampler,
            light_sampler,
            volume: None,
            no_light_group,
            _no_light: no_light,
            generation: 0,
            white,
        })
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Uploads a volume for every view (the CPU copy is shared, not cloned).
    pub fn set_volume(&mut self, vol: Arc<Volume>) -> Result<()> {
        let texture = VolumeTexture::new(&self.ctx, &vol)?;
        let entry = |binding, resource| wgpu::BindGroupEntry { binding, resource };
        let group = self
            .ctx
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("volume bind group"),
                layout: &self.pipelines.volume_layout,
                entries: &[
                    entry(0, wgpu::BindingResource::TextureView(&texture.view)),
                    entry(1, wgpu::BindingResource::Sampler(&self.volume_sampler)),
                    entry(2, wgpu::BindingResource::TextureView(&self.tf.view)),
                    entry(3, wgpu::BindingResource::Sampler(&self.light_sampler)),
                    entry(4, wgpu::BindingResource::TextureView(&self.preint.view)),
                ],
            });
        let mut v = VolumeResources {
            bricks: Bricks::new(&vol),
            volume: vol,
            texture,
            group,
            brick_boxes: BoxSet::new(Vec::new()),
            bounds_box: BoxSet::new(Vec::new()),
            around: Vec::new(),
            layered: Vec::new(),
        };
        v.set_tf(&self.tf_cpu);
        self.volume = Some(v);
        self.generation += 1;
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
        if let Some(v) = self.volume.as_mut() {
            v.set_tf(tf);
        }
    }

    pub fn transfer_function(&self) -> &TransferFunction {
        &self.tf_cpu
    }

    /// The smallest box holding every visible point of the volume (of a slab: of its own
    /// part, until [`Shared::set_visible_bounds`] gives it the whole's).
    pub fn visible_bounds(&self) -> Option<(DVec3, DVec3)> {
        self.volume.as_ref().and_then(|v| v.bricks.bounds())
    }

    /// Gives a slab the whole volume's visible bounds (the union of every slab's), so its
    /// slices are cut and its light buffers framed as the whole volume's are: every slab of a
    /// distributed render then addresses the same light texels. Again after each new TF.
    pub fn set_visible_bounds(&mut self, bounds: Option<(DVec3, DVec3)>) {
        if let Some(v) = self.volume.as_mut() {
            v.bricks.set_bounds(bounds);
            v.cut_boxes();
        }
    }

    /// Most slices per pass this device allows at this light precision.
    pub fn max_spp(&self, precision: LightPrecision) -> Result<u32> {
        self.ctx.caps.max_spp(precision)
    }

    /// Checks what a frame asks for against the device, before anything is drawn.
    fn check(&self, s: &RenderSettings) -> Result<()> {
        if let crate::methods::SliceCount::Fixed(n) = s.slices {
            if n == 0 || n > MAX_SLICES {
                return Err(Error::SliceCount(n, MAX_SLICES));
            }
        }
        let max_spp = self.max_spp(s.light_precision)?;
        if matches!(s.method, Method::Mspp | Method::Floor) && (s.spp == 0 || s.spp > max_spp) {
            return Err(Error::SlicesPerPass(s.spp, max_spp));
        }
        Ok(())
    }

    /// The textures and buffers every view reads, with their sizes.
    pub fn bytes(&self) -> Vec<(String, u64)> {
        let mut v = Vec::new();
        if let Some(vol) = &self.volume {
            v.push(("volume texture".to_string(), vol.texture.bytes));
        }
        v.push(("transfer function".to_string(), self.tf.bytes));
        v.push(("pre-integration table".to_string(), self.preint.bytes));
        v
    }
}

/// Two timestamps per frame and the buffers that bring them back.
struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
}

/// One pipeline-statistics query per draw (fragment shader invocations) and the buffers that
/// bring them back; grown to the largest plan counted.
struct FragmentCounter {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    capacity: u32,
}

impl FragmentCounter {
    fn new(d: &wgpu::Device, capacity: u32) -> Self {
        let bytes = capacity as u64 * 8;
        let buffer = |label, usage| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        FragmentCounter {
            queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("fragment counts"),
                ty: wgpu::QueryType::PipelineStatistics(
                    wgpu::PipelineStatisticsTypes::FRAGMENT_SHADER_INVOCATIONS,
                ),
                count: capacity,
            }),
            resolve: buffer(
                "fragment count resolve",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            read: buffer(
                "fragment count readback",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            capacity,
        }
    }
}

/// A frame decided and partly (or not yet) recorded: see [`View::begin`].
pub struct PendingFrame {
    plan: FramePlan,
    requested: u32,
    order: BlendOrder,
    variant: Variant,
    background: [f64; 3],
    /// The next step to record, and what was recorded so far.
    next: usize,
    recorded: Recorded,
    /// Which of its view's frames this is.
    frame: u64,
    /// The light-only geometry it draws (cut to these layers), else the view's.
    geometry: Option<(u32, u32)>,
}

impl PendingFrame {
    /// The plan being drawn.
    pub fn plan(&self) -> &FramePlan {
        &self.plan
    }
}

/// One view of the shared volume: its own image, light textures, geometry and uniforms.
pub struct View {
    eye: EyeTarget,
    shadows: Option<ShadowTargets>,
    /// Depends only on the box, the visible part, the axis and the count, never on the voxels.
    geometry: GpuGeometry,
    /// A slab's light-only frames' geometry, cut to the layers they keep (by those layers).
    light_geometry: Vec<((u32, u32), GpuGeometry)>,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    /// The light entering the volume, texel for texel of the light buffers' used part (a slab
    /// of a distributed render: what the slabs nearer the light let through); None: all of it.
    incoming: Option<IncomingLight>,
    timer: Option<GpuTimer>,
    /// Counts whole frames' fragments where set ([`View::set_fragment_counting`]).
    counting: bool,
    counter: Option<FragmentCounter>,
    /// The last frame's plan (where its final light sits, what it drew).
    plan: Option<FramePlan>,
    background: [f64; 3],
    display_uniforms: wgpu::Buffer,
    /// Reads the eye buffer: made again only when the eye buffer is.
    display_group: Option<wgpu::BindGroup>,
    /// Early ray termination's mask (a depth texture at the eye buffer's size), once needed.
    mask: Option<(wgpu::Texture, wgpu::TextureView, [u32; 2])>,
    shadow_rebuilds: u64,
    /// A small view that probes how many slices a frame needs (`SliceCount::Auto`), and what it
    /// found for recent frames.
    probe: Option<Box<View>>,
    converged: Vec<(AutoKey, u32)>,
    /// Frames begun (a pending frame of an earlier one is stale).
    frames: u64,
}

/// A light map bound as group 0's `incoming` texture.
struct IncomingLight {
    _texture: wgpu::Texture,
    size: [u32; 2],
}

/// Premultiplied pixels as the scene model's 8-bit image: `round(255 * clamp(C + (1 - A) bg))`.
pub fn to_rgb8(px: &[[f32; 4]], size: [u32; 2], background: [f64; 3]) -> image::RgbImage {
    let mut img = image::RgbImage::new(size[0], size[1]);
    for (p, c) in img.pixels_mut().zip(px) {
        for k in 0..3 {
            let v = c[k] as f64 + (1.0 - c[3] as f64) * background[k];
            p[k] = (255.0 * v.clamp(0.0, 1.0)).round() as u8;
        }
    }
    img
}

/// A transmittance map as a texture group 0 can bind.
fn light_map_texture(ctx: &GpuContext, values: &[f32], size: [u32; 2]) -> wgpu::Texture {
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
fn frame_bind_group(
    shared: &Shared,
    buffer: &wgpu::Buffer,
    incoming: &wgpu::Texture,
) -> wgpu::BindGroup {
    let view = incoming.create_view(&wgpu::TextureViewDescriptor {
        label: Some("incoming light view"),
        ..Default::default()
    });
    shared
        .ctx
        .device
        .create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame bind group"),
            layout: &shared.pipelines.frame_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
            ],
        })
}

/// What `SliceCount::Auto` found depends on: the volume, the TF, the scene, the settings but the
/// slice count, the image's size.
#[derive(Clone, Debug, PartialEq)]
struct AutoKey {
    volume: u64,
    tf: TransferFunction,
    scene: Scene,
    settings: RenderSettings,
    image: (u32, u32),
}

/// The probe renders' longest side: enough pixels to see wood grain and shadow steps, few enough
/// that probing up to the Nyquist count costs a fraction of one full frame.
const PROBE_SIDE: u32 = 160;

/// RMS difference in 8-bit levels of two pictures, over the whole image as PSNR takes it (1 level
/// RMS is 48.1 dB).
fn rms_levels(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    let se: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum();
    (se / a.as_raw().len().max(1) as f64).sqrt()
}

fn check_size(ctx: &GpuContext, w: u32, h: u32) -> Result<()> {
    let max = ctx.caps.max_texture_2d;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(Error::ImageSize(w, h, max));
    }
    Ok(())
}

impl View {
    pub fn new(shared: &Shared, width: u32, height: u32) -> Result<Self> {
        let ctx = &shared.ctx;
        check_size(ctx, width, height)?;
        let buffer = |label, size| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let frame_buffer = buffer(
            "frame uniforms",
            std::mem::size_of::<FrameUniforms>() as u64,
        );
        let frame_group = frame_bind_group(shared, &frame_buffer, &shared.white);
        Ok(View {
            eye: EyeTarget::new(ctx, width, height),
            shadows: None,
            geometry: GpuGeometry::new(ctx),
            light_geometry: Vec::new(),
            frame_buffer,
            frame_group,
            incoming: None,
            timer: None,
            counting: false,
            counter: None,
            plan: None,
            background: [0.0; 3],
            display_uniforms: buffer(
                "display uniforms",
                std::mem::size_of::<DisplayUniforms>() as u64,
            ),
            display_group: None,
            mask: None,
            shadow_rebuilds: 0,
            probe: None,
            converged: Vec::new(),
            frames: 0,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        (self.eye.width, self.eye.height)
    }

    /// Rebuilds only the size-dependent eye target.
    pub fn resize(&mut self, shared: &Shared, width: u32, height: u32) -> Result<()> {
        check_size(&shared.ctx, width, height)?;
        if (width, height) != self.size() {
            self.eye = EyeTarget::new(&shared.ctx, width, height);
            self.display_group = None;
        }
        Ok(())
    }

    /// Whether frames measure their GPU time with timestamp queries (`FrameStats::gpu_ms`); this
    /// waits for each frame to finish. Returns false where the adapter has no timestamps.
    pub fn set_gpu_timing(&mut self, shared: &Shared, on: bool) -> bool {
        if !on || !shared.ctx.caps.timestamps {
            self.timer = None;
            return false;
        }
        if self.timer.is_none() {
            let d = &shared.ctx.device;
            let buffer = |label, usage| {
                d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: 16,
                    usage,
                    mapped_at_creation: false,
                })
            };
            self.timer = Some(GpuTimer {
                queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("frame timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                }),
                resolve: buffer(
                    "timestamp resolve",
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                read: buffer(
                    "timestamp readback",
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
            });
        }
        true
    }

    /// Whether whole frames count the fragments they shade (`FrameStats::fragments`), one
    /// pipeline-statistics query per draw. Returns false where the adapter has no such queries.
    pub fn set_fragment_counting(&mut self, shared: &Shared, on: bool) -> bool {
        self.counting = on
            && shared
                .ctx
                .features
                .contains(wgpu::Features::PIPELINE_STATISTICS_QUERY);
        if !self.counting {
            self.counter = None;
        }
        self.counting
    }

    /// Draws one frame into the eye target; returns what it cost. Any wgpu error becomes `Err`.
    pub fn render(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
    ) -> Result<FrameStats> {
        let mut f = self.begin(shared, scene, settings)?;
        Ok(self
            .advance(shared, &mut f, u32::MAX)?
            .expect("a frame with no slice budget ends in one piece"))
    }

    /// Starts a frame to be drawn in pieces ([`View::advance`]): decides it (geometry, plan,
    /// targets, uniforms) and records nothing yet. A later `begin` or `render` on this view
    /// makes it stale.
    pub fn begin(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
    ) -> Result<PendingFrame> {
        shared.check(settings)?;
        let ctx = shared.ctx.clone();
        ctx.scoped(|| self.begin_inner(shared, scene, settings))
    }

    /// Records and submits the frame's next steps, about `slices` eye slices of them (at least
    /// one step); returns its stats once the frame is complete. GPU time is measured only for a
    /// frame drawn in one piece (the gaps between pieces belong to others).
    pub fn advance(
        &mut self,
        shared: &mut Shared,
        f: &mut PendingFrame,
        slices: u32,
    ) -> Result<Option<FrameStats>> {
        if f.frame != self.frames {
            return Err(Error::Gpu("a newer frame replaced this one".into()));
        }
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            let start = f.next;
            let (mut end, mut eye) = (start, 0u32);
            while end < f.plan.steps.len() && (end == start || eye < slices) {
                eye += match &f.plan.steps[end] {
                    Step::Pass(Pass::Eye { slices, .. }) => slices.len() as u32,
                    Step::Pass(Pass::EyeAndLight { eye, .. }) => eye.len() as u32,
                    _ => 0,
                };
                end += 1;
            }
            let done = end == f.plan.steps.len();
            let whole = start == 0 && done;
            let vol = shared
                .volume
                .as_ref()
                .expect("a pending frame has a volume");
            let count = whole && self.counting;
            if count {
                let need = f.plan.draw_count().max(1);
                if self.counter.as_ref().is_none_or(|c| c.capacity < need) {
                    // wgpu caps a query set at 4096 queries.
                    self.counter = Some(FragmentCounter::new(&ctx.device, need.min(4096)));
                }
            }
            let counter = self
                .counter
                .as_ref()
                .filter(|c| count && c.capacity >= f.plan.draw_count());
            let geometry = f
                .geometry
                .and_then(|k| self.light_geometry.iter().find(|g| g.0 == k))
                .map_or(&self.geometry, |g| &g.1);
            let (mut enc, recorded) = Recorder {
                ctx: &ctx,
                pipelines: &mut shared.pipelines,
                frame_group: &self.frame_group,
                volume_group: &vol.group,
                no_light_group: &shared.no_light_group,
                vertices: &geometry.buffer,
                stack: &geometry.stack,
                eye: &self.eye,
                order: f.order,
                variant: f.variant,
                shadows: f.plan.shadow.and(self.shadows.as_ref()),
                timestamps: self.timer.as_ref().filter(|_| whole).map(|t| &t.queries),
                statistics: counter.map(|c| &c.queries),
                footprint: f.plan.footprint,
                mask: match (&self.mask, &self.display_group) {
                    (Some(m), Some(g)) if f.plan.terminate => Some((&m.1, g)),
                    _ => None,
                },
            }
            .record(&f.plan, start..end, f.recorded.passes);
            f.recorded.passes += recorded.passes;
            f.recorded.draws += recorded.draws;
            f.next = end;
            let timer = self.timer.as_ref().filter(|_| whole);
            if let Some(t) = timer {
                enc.resolve_query_set(&t.queries, 0..2, &t.resolve, 0);
                enc.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, 16);
            }
            if let Some(c) = counter.filter(|_| recorded.draws > 0) {
                enc.resolve_query_set(&c.queries, 0..recorded.draws, &c.resolve, 0);
                let bytes = recorded.draws as u64 * 8;
                enc.copy_buffer_to_buffer(&c.resolve, 0, &c.read, 0, bytes);
            }
            ctx.queue.submit([enc.finish()]);
            if !done {
                return Ok(None);
            }
            let gpu_ms = match timer {
                Some(t) => {
                    let stamps: [u64; 2] =
                        bytemuck::pod_read_unaligned(&read_buffer(&ctx, &t.read)?);
                    let period = ctx.queue.get_timestamp_period() as f64;
                    Some(stamps[1].wrapping_sub(stamps[0]) as f64 * period / 1e6)
                }
                None => None,
            };
            let fragments = match counter {
                Some(c) => {
                    let counts = read_buffer(&ctx, &c.read)?;
                    let n = recorded.draws as usize * 8;
                    Some(
                        counts[..n]
                            .chunks_exact(8)
                            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
                            .sum(),
                    )
                }
                None => None,
            };
            self.background = f.background;
            let mut stats = self.stats(shared, &f.plan, f.requested, f.order, f.recorded, gpu_ms);
            stats.fragments = fragments;
            self.plan = Some(f.plan.clone());
            Ok(Some(stats))
        })
    }

    /// Draws only the frame's light passes ([`FramePlan::light_only`]): the light this view's
    /// volume lets through, for [`View::read_light_map`]; of a slab, through its voxel faces
    /// `light_layers` (`[lo, hi)` along z) where given, else through its own part. The eye
    /// buffer is left as it was.
    pub fn render_light(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
        light_layers: Option<(u32, u32)>,
    ) -> Result<FrameStats> {
        shared.check(settings)?;
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            let mut f = self.begin_with(shared, scene, settings, light_layers)?;
            f.plan = f.plan.light_only();
            Ok(self.advance(shared, &mut f, u32::MAX)?.expect("one piece"))
        })
    }

    /// Sets the light entering this view's volume, texel for texel of the light buffers' used
    /// part (row 0 first), or back to full light: what the slabs nearer the light let through
    /// in a distributed render. Frames whose light buffer is another size are refused.
    pub fn set_incoming_light(&mut self, shared: &Shared, map: Option<(&[f32], [u32; 2])>) {
        let texture = match map {
            Some((values, size)) => {
                let t = light_map_texture(&shared.ctx, values, size);
                self.frame_group = frame_bind_group(shared, &self.frame_buffer, &t);
                Some(IncomingLight { _texture: t, size })
            }
            None => {
                self.frame_group = frame_bind_group(shared, &self.frame_buffer, &shared.white);
                None
            }
        };
        self.incoming = texture;
    }

    /// The light the last frame's slices let through, as f32 texels of the light buffers' used
    /// part (row 0 first), without the incoming light; None where the frame had no shadows.
    pub fn read_light_map(&self, shared: &Shared) -> Result<Option<(Vec<f32>, [u32; 2])>> {
        let Some(t) = &self.shadows else {
            return Ok(None);
        };
        let Some(plan) = self.plan.as_ref().filter(|p| p.shadow.is_some()) else {
            return Ok(None);
        };
        let [w, h] = plan.shadow.expect("checked").size;
        let Some(fl) = plan.final_light else {
            return Ok(Some((vec![1.0; (w * h) as usize], [w, h])));
        };
        let set = &t.sets[fl.set];
        let fmt = set.texture.format();
        let comps = fmt.components() as usize;
        let bytes = read_texture(&shared.ctx, &set.texture, fl.layer, w, h)?;
        let v = decode_floats(fmt, &bytes)?;
        let map = (0..(w * h) as usize)
            .map(|i| v[i * comps + fl.component as usize])
            .collect();
        Ok(Some((map, [w, h])))
    }

    fn render_inner(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        s: &RenderSettings,
    ) -> Result<FrameStats> {
        let mut f = self.begin_inner(shared, scene, s)?;
        Ok(self.advance(shared, &mut f, u32::MAX)?.expect("one piece"))
    }

    fn begin_inner(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        s: &RenderSettings,
    ) -> Result<PendingFrame> {
        self.begin_with(shared, scene, s, None)
    }

    /// [`View::begin_inner`]; a slab's light samples kept to voxel faces `light_layers` where
    /// given (else its own part and margins).
    fn begin_with(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        s: &RenderSettings,
        light_layers: Option<(u32, u32)>,
    ) -> Result<PendingFrame> {
        let ctx = shared.ctx.clone();
        let vol = shared
            .volume
            .as_ref()
            .ok_or_else(|| Error::Gpu("no volume loaded".into()))?;
        let e = DVec3::from_array(vol.volume.extent());
        // A slab is drawn as its part of the whole: the whole's planes, box and light frame.
        let dims = vol.volume.whole_dims();
        let part = vol.volume.part;
        let l = scene.light.dir();
        let (sweep, order) = plan::slicing(s.method, &scene.camera, l);
        let nyquist = plan::nyquist_slices(sweep, dims);
        let requested = match s.slices {
            SliceCount::Fixed(n) => n,
            SliceCount::Nyquist => nyquist,
            SliceCount::Auto => self.converged_slices(shared, scene, s, nyquist)?,
        };
        let vol = shared.volume.as_mut().expect("checked above");
        // A pre-integrated slab reaches half a segment either side of its slice (a segment is the
        // spacing over |s.dir| or |s.l|; half again for the perspective's spread): slices must
        // be cut from wherever such a slab can meet what is visible.
        let reach = match s.integration {
            Integration::Point => 0.0,
            Integration::Preintegrated => {
                let d = plan::sweep_extent(e, sweep) / requested.max(1) as f64;
                let (forward, _, _) = scene.camera.basis();
                // Light slabs only where there are light passes.
                let lit = scene.shadows && s.method != Method::ViewAligned;
                let cos_l = if lit { sweep.dot(l).abs() } else { 1.0 };
                let cos = sweep.dot(forward).abs().min(cos_l).max(0.1);
                // Rounded up to a 64th of a voxel, so frames that differ little share the boxes.
                let voxel = (0..3)
                    .map(|a| e[a] / dims[a] as f64)
                    .fold(f64::MAX, f64::min);
                ((0.75 * d / cos / voxel * 64.0).ceil() / 64.0 * voxel).min(e.max_element())
            }
        };
        let (cut_from, clip) = if let (Some(layers), Some(_), 0.0) = (light_layers, part, reach) {
            let clip = vol.bricks.bounds();
            (vol.in_layers(layers, s.empty_space), clip)
        } else if reach == 0.0 {
            let cut = match s.empty_space {
                EmptySpace::Bricks => &vol.brick_boxes,
                EmptySpace::Bounds => &vol.bounds_box,
            };
            (cut, vol.bricks.bounds())
        } else if part.is_some() {
            return Err(Error::Distributed(
                "pre-integrated slabs reach past a slab's halo: use --integration point".into(),
            ));
        } else {
            let clip = vol.bricks.bounds_within(reach);
            let (bricks, bounds) = vol.around(reach);
            let cut = match s.empty_space {
                EmptySpace::Bricks => bricks,
                EmptySpace::Bounds => bounds,
            };
            (cut, clip)
        };
        // Nothing visible: an empty clip box gives no slices and the frame is just cleared.
        let clip = clip.unwrap_or((DVec3::ZERO, DVec3::ZERO));
        let frac = (clip.1 - clip.0) / e;
        let voxels = [0, 1, 2].map(|i| dims[i] as f64 * frac[i]);
        let geometry = match light_layers {
            Some(layers) => {
                let k = match self.light_geometry.iter().position(|g| g.0 == layers) {
                    Some(k) => k,
                    None => {
                        if self.light_geometry.len() >= 2 {
                            self.light_geometry.remove(0);
                        }
                        self.light_geometry.push((layers, GpuGeometry::new(&ctx)));
                        self.light_geometry.len() - 1
                    }
                };
                &mut self.light_geometry[k].1
            }
            None => &mut self.geometry,
        };
        geometry.update(&ctx, e, cut_from, sweep, requested);
        let spacing = geometry.stack.spacing;
        let drawn = geometry.stack.count;
        let shadows = scene.shadows && s.method != Method::ViewAligned;
        let light = light_projection_aabb(l, clip.0, clip.1);
        let light_px = if shadows {
            plan::light_size(&light, voxels, s.light_res, ctx.caps.max_texture_2d)?
        } else {
            [1, 1]
        };
        let image = [self.eye.width, self.eye.height];
        let clip_from_world = scene
            .camera
            .clip_from_world(image[0] as f64 / image[1] as f64);
        let plan = FramePlan::new(
            &ctx.caps,
            &PlanInput {
                method: s.method,
                variant: s.variant,
                shadows,
                spp: s.spp,
                slices: drawn,
                precision: s.light_precision,
                image,
                light: light_px,
                front_to_back: order == BlendOrder::FrontToBack,
                terminate: s.terminate,
                footprint: plan::footprint(clip_from_world, clip.0, clip.1, image),
                seeded: self.incoming.is_some(),
            },
        )?;
        self.prepare_targets(shared, &plan);
        if plan.terminate {
            self.ensure_mask(shared);
            self.eye_group(shared);
        }

        let layout = plan.shadow.map(|p| p.layout);
        // Texture coordinates: the whole box onto the whole texture, or a slab's layers.
        let (mut tex_scale, mut tex_offset) = (1.0 / e, DVec3::splat(0.5));
        if let Some(p) = part {
            let (nz, count) = (p.whole[2] as f64, p.count as f64);
            tex_scale.z = nz / (e.z * count);
            tex_offset.z = (0.5 * nz - p.first as f64) / count;
        }
        // What a slab keeps: eye samples in its own part, light samples there and in the
        // margins beside (or the layers asked for). The margins must reach as far as the light
        // texels an eye sample filters: sqrt(2) texels across, over |s.l| on its plane.
        let mut clip_z = [-f32::MAX, f32::MAX, -f32::MAX, f32::MAX];
        if let Some(p) = part {
            let (nz, ez) = (p.whole[2], e.z);
            let b = |i| crate::volume::slab::face_bound(i, nz, ez) as f32;
            let lit = light_layers.unwrap_or(p.lit);
            clip_z = [b(p.own.0), b(p.own.1), b(lit.0), b(lit.1)];
            if layout.is_some() {
                let m = light.light_from_world;
                let texel = (2.0 / (m.row(0).truncate().length() * light_px[0] as f64))
                    .max(2.0 / (m.row(1).truncate().length() * light_px[1] as f64));
                let need = 2f64.sqrt() * texel / sweep.dot(l).abs().max(1e-6);
                let have = crate::volume::slab::LIGHT_MARGIN as f64 * ez / nz as f64;
                if need > have {
                    return Err(Error::Distributed(format!(
                        "light texels of {texel:.4} need slab margins of {need:.4}, over the \
                         {have:.4} held: raise --light-res"
                    )));
                }
            }
        }
        let seeded = match (&self.incoming, layout) {
            (Some(inc), Some(_)) => {
                if inc.size != light_px {
                    return Err(Error::Distributed(format!(
                        "an incoming light map of {}x{} texels for a light buffer of {}x{}",
                        inc.size[0], inc.size[1], light_px[0], light_px[1]
                    )));
                }
                true
            }
            _ => false,
        };
        let (light_faces, light_inv) =
            FrameUniforms::light_box(l.as_vec3().to_array(), e.as_vec3().to_array());
        let u = FrameUniforms {
            clip_from_world: mat(clip_from_world),
            light_from_world: mat(light.light_from_world),
            eye_pos: v4(scene.camera.eye(), 1.0),
            box_extent: v4(e, 0.0),
            sweep: v4(sweep, spacing),
            light_dir: v4(l, spacing / sweep.dot(l).abs().max(1e-6)),
            params: [
                scene.ambient as f32,
                (1.0 / DREF) as f32,
                (LUT_SIZE - 1) as f32,
                0.0,
            ],
            volume_scale: v4(tex_scale, 0.0),
            volume_offset: v4(tex_offset, 0.0),
            clip_z,
            group: [plan.m, 0, 0, 0],
            light_rect: match (&plan.shadow, &self.shadows) {
                (Some(_), Some(t)) => {
                    let ([w, h], [cw, ch]) = (t.size, t.canvas);
                    [w as f32, h as f32, cw as f32, ch as f32]
                }
                _ => [1.0; 4],
            },
            light_faces,
            light_inv,
        };
        ctx.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&u));

        self.frames += 1;
        Ok(PendingFrame {
            variant: Variant {
                shadows: layout.is_some(),
                midpoint: s.estimator == ShadowEstimator::Midpoint,
                layout,
                preintegrated: s.integration == Integration::Preintegrated,
                seeded,
                clipped: part.is_some(),
            },
            plan,
            requested,
            order,
            background: scene.background,
            next: 0,
            recorded: Recorded::default(),
            frame: self.frames,
            geometry: light_layers,
        })
    }

    /// `SliceCount::Auto`: the smallest of 32, 64, ... slices whose picture lies within
    /// [`plan::AUTO_RMS_LEVELS`] RMS of its doubling's, rendered small by a probe view with the
    /// frame's settings; `nyquist` where none converges before it. Cached per frame key.
    fn converged_slices(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        s: &RenderSettings,
        nyquist: u32,
    ) -> Result<u32> {
        let key = AutoKey {
            volume: shared.generation,
            tf: shared.tf_cpu.clone(),
            scene: *scene,
            settings: RenderSettings {
                slices: SliceCount::Fixed(0),
                ..*s
            },
            image: self.size(),
        };
        if let Some((_, n)) = self.converged.iter().find(|(k, _)| *k == key) {
            return Ok(*n);
        }
        let (w, h) = self.size();
        let scale = (PROBE_SIDE as f64 / w.max(h) as f64).min(1.0);
        let size = [w, h].map(|x| ((x as f64 * scale).round() as u32).max(8));
        let probe = match &mut self.probe {
            Some(p) => p,
            None => self
                .probe
                .insert(Box::new(View::new(shared, size[0], size[1])?)),
        };
        probe.resize(shared, size[0], size[1])?;
        // Every count of the ladder is drawn at most once and held against its doubling, two
        // rungs on, from the top down: a count that fails takes the one above it (a count below
        // a failing one fails too), so a volume that never converges costs two probes.
        let ladder = plan::auto_ladder(nyquist);
        let mut drawn: Vec<Option<image::RgbImage>> = vec![None; ladder.len()];
        let mut chosen = nyquist;
        for k in (0..ladder.len().saturating_sub(2)).rev() {
            for j in [k + 2, k] {
                if drawn[j].is_none() {
                    // One box, not bricks: at the probe's few pixels the bricks' many
                    // triangles cost more than the fragments they save (same picture). The
                    // light buffer shrinks with the image, or it would cost more than it.
                    let fixed = RenderSettings {
                        slices: SliceCount::Fixed(ladder[j]),
                        empty_space: EmptySpace::Bounds,
                        light_res: Some(PROBE_SIDE),
                        ..*s
                    };
                    probe.render_inner(shared, scene, &fixed)?;
                    drawn[j] = Some(probe.read_rgb8(shared)?);
                }
            }
            let (a, b) = (drawn[k].as_ref().unwrap(), drawn[k + 2].as_ref().unwrap());
            if rms_levels(a, b) > plan::AUTO_RMS_LEVELS {
                break;
            }
            chosen = ladder[k];
        }
        chosen = chosen.min(nyquist);
        // A handful of recent frames (the viewer's still frames, a bench's configurations).
        if self.converged.len() >= 8 {
            self.converged.remove(0);
        }
        self.converged.push((key, chosen));
        Ok(chosen)
    }

    /// Makes the eye buffer and the light textures what `plan` needs, keeping what still serves.
    fn prepare_targets(&mut self, shared: &Shared, plan: &FramePlan) {
        let Some(sp) = &plan.shadow else {
            return;
        };
        let ctx = &shared.ctx;
        let mut canvas = plan::light_canvas(sp.size, ctx.caps.max_texture_2d);
        if sp.layout.shared() {
            // Attachments of one render pass share a size. The eye buffer only grows here (back
            // to the image size on resize), so a light orbit does not reallocate it frame after
            // frame.
            canvas = [0, 1].map(|i| self.eye.canvas[i].max(canvas[i]));
            if canvas != self.eye.canvas {
                self.eye = EyeTarget::with_canvas(ctx, self.eye.width, self.eye.height, canvas);
                self.display_group = None;
            }
        }
        match self
            .shadows
            .as_mut()
            .filter(|t| t.serves(sp, plan.m, canvas))
        {
            Some(t) => t.size = sp.size,
            None => {
                self.shadows = Some(ShadowTargets::new(
                    ctx,
                    &shared.pipelines.light_layout,
                    sp,
                    plan.m,
                    canvas,
                ));
                self.shadow_rebuilds += 1;
            }
        }
    }

    fn stats(
        &self,
        shared: &Shared,
        plan: &FramePlan,
        requested: u32,
        order: BlendOrder,
        recorded: Recorded,
        gpu_ms: Option<f64>,
    ) -> FrameStats {
        let mut buffers = shared.bytes();
        buffers.extend(self.bytes(plan.shadow.is_some()));
        FrameStats {
            method: plan.method_name().into(),
            slices: requested,
            drawn_slices: plan.slices,
            spp: plan.m,
            passes: plan.pass_count(),
            draw_calls: plan.draw_count(),
            recorded_passes: recorded.passes,
            recorded_draws: recorded.draws,
            fused: plan.shadow.is_some_and(|s| s.layout.shared()),
            front_to_back: order == BlendOrder::FrontToBack,
            gpu_ms,
            fragments: None,
            light_size: plan.shadow.map(|s| s.size),
            buffers,
        }
    }

    /// This view's own textures and buffers (the light textures where `shadows`).
    pub fn bytes(&self, shadows: bool) -> Vec<(String, u64)> {
        let mut v = vec![
            ("eye buffer".to_string(), self.eye.bytes()),
            (
                "slice vertices".to_string(),
                self.geometry.bytes()
                    + self.light_geometry.iter().map(|g| g.1.bytes()).sum::<u64>(),
            ),
            ("frame uniforms".to_string(), self.frame_buffer.size()),
        ];
        if let (true, Some(t)) = (shadows, &self.shadows) {
            v.extend(t.bytes());
        }
        v
    }

    /// The last frame's plan.
    pub fn plan(&self) -> Option<&FramePlan> {
        self.plan.as_ref()
    }

    /// The eye buffer's premultiplied RGBA, row 0 at the top; an error where a pixel is not
    /// finite (a NaN must never reach a picture unseen).
    pub fn read_eye(&self, shared: &Shared) -> Result<Vec<[f32; 4]>> {
        let (w, h) = self.size();
        let bytes = read_texture(&shared.ctx, &self.eye.texture, 0, w, h)?;
        let px = decode_floats(self.eye.format, &bytes)?;
        if let Some(i) = px.iter().position(|v| !v.is_finite()) {
            let p = i / 4;
            return Err(Error::Gpu(format!(
                "the frame has a non-finite pixel at ({}, {}): {}",
                p as u32 % w,
                p as u32 / w,
                px[i]
            )));
        }
        Ok(px
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect())
    }

    /// The eye buffer as the scene model's 8-bit image: `round(255 * clamp(C + (1 - A) bg))`.
    pub fn read_rgb8(&self, shared: &Shared) -> Result<image::RgbImage> {
        let (w, h) = self.size();
        Ok(to_rgb8(&self.read_eye(shared)?, [w, h], self.background))
    }

    /// The light left after the last slice, as seen from the light (the paper's Fig. 7 insets).
    pub fn read_attenuation(&self, shared: &Shared) -> Result<Option<image::GrayImage>> {
        let Some((v, [w, h])) = self.read_light_map(shared)? else {
            return Ok(None);
        };
        Ok(Some(image::GrayImage::from_fn(w, h, |x, y| {
            let t = v[(y * w + x) as usize];
            image::Luma([(255.0 * t.clamp(0.0, 1.0)).round() as u8])
        })))
    }

    /// Resolves the eye buffer (`C + (1 - A) background`) into a displayable unorm target of the
    /// same size, e.g. a texture a GUI shows.
    pub fn resolve(
        &mut self,
        shared: &mut Shared,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            let bg = self.background;
            let u = DisplayUniforms {
                background: [bg[0] as f32, bg[1] as f32, bg[2] as f32, 1.0],
            };
            ctx.queue
                .write_buffer(&self.display_uniforms, 0, bytemuck::bytes_of(&u));
            let group = self.eye_group(shared);
            let pipe = shared.pipelines.display(&ctx, format).clone();
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("display encoder"),
                });
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("display pass"),
                    color_attachments: &[Some(targets::attachment(
                        target,
                        wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    ))],
                    ..Default::default()
                });
                pass.set_pipeline(&pipe);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..3, 0..1);
            }
            ctx.queue.submit([enc.finish()]);
            Ok(())
        })
    }

    /// The bind group that reads the eye buffer (the display resolve and the termination mask);
    /// made again only when the eye buffer is.
    fn eye_group(&mut self, shared: &Shared) -> &wgpu::BindGroup {
        let (eye, uniforms) = (&self.eye.view, &self.display_uniforms);
        self.display_group.get_or_insert_with(|| {
            shared
                .ctx
                .device
                .create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("eye buffer bind group"),
                    layout: &shared.pipelines.display_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(eye),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: uniforms.as_entire_binding(),
                        },
                    ],
                })
        })
    }

    /// The termination mask at the eye buffer's size.
    fn ensure_mask(&mut self, shared: &Shared) {
        if self.mask.as_ref().is_some_and(|m| m.2 == self.eye.canvas) {
            return;
        }
        let [w, h] = self.eye.canvas;
        let texture = shared.ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("termination mask"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: crate::gpu::pipelines::MASK_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("termination mask view"),
            ..Default::default()
        });
        self.mask = Some((texture, view, self.eye.canvas));
    }

    /// How often the light textures were allocated (layout changes, or a light footprint that
    /// outgrew them).
    pub fn shadow_target_rebuilds(&self) -> u64 {
        self.shadow_rebuilds
    }

    /// Slice polygons of the current stack (for wireframe debug views).
    pub fn slice_stack(&self) -> &crate::slicer::SliceStack {
        &self.geometry.stack
    }
}

/// One volume and one view of it: what tests, the CLI and the bench drive.
pub struct Renderer {
    shared: Shared,
    view: View,
}

impl Renderer {
    pub fn new(ctx: GpuContext, width: u32, height: u32) -> Result<Self> {
        check_size(&ctx, width, height)?;
        let shared = Shared::new(ctx)?;
        let view = View::new(&shared, width, height)?;
        Ok(Renderer { shared, view })
    }

    pub fn context(&self) -> &GpuContext {
        &self.shared.ctx
    }

    pub fn shared(&self) -> &Shared {
        &self.shared
    }

    pub fn view(&self) -> &View {
        &self.view
    }

    /// The shared resources and the view, to draw further views beside this one.
    pub fn parts(&mut self) -> (&mut Shared, &mut View) {
        (&mut self.shared, &mut self.view)
    }

    pub fn size(&self) -> (u32, u32) {
        self.view.size()
    }

    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        self.view.resize(&self.shared, width, height)
    }

    /// Uploads a copy of `vol` (see [`Shared::set_volume`] to share one).
    pub fn set_volume(&mut self, vol: &Volume) -> Result<()> {
        self.shared.set_volume(Arc::new(vol.clone()))
    }

    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        self.shared.set_transfer_function(tf)
    }

    pub fn set_gpu_timing(&mut self, on: bool) -> bool {
        self.view.set_gpu_timing(&self.shared, on)
    }

    pub fn set_fragment_counting(&mut self, on: bool) -> bool {
        self.view.set_fragment_counting(&self.shared, on)
    }

    pub fn max_spp(&self, precision: LightPrecision) -> Result<u32> {
        self.shared.max_spp(precision)
    }

    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<FrameStats> {
        self.view.render(&mut self.shared, scene, settings)
    }

    pub fn read_rgb8(&self) -> Result<image::RgbImage> {
        self.view.read_rgb8(&self.shared)
    }

    pub fn read_attenuation(&self) -> Result<Option<image::GrayImage>> {
        self.view.read_attenuation(&self.shared)
    }

    pub fn resolve(
        &mut self,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        self.view.resolve(&mut self.shared, target, format)
    }

    pub fn shadow_target_rebuilds(&self) -> u64 {
        self.view.shadow_target_rebuilds()
    }

    pub fn slice_stack(&self) -> &crate::slicer::SliceStack {
        self.view.slice_stack()
    }
}

fn mat(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

fn v4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}
