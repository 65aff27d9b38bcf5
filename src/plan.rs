//! The frame plan: a pure function of the device's capabilities, the settings, the slice stack and
//! the image and light sizes, returning every pass of a frame in order. The GPU encoder records
//! what the plan says; stats, timestamps and the attenuation readback read it. Nothing here
//! touches the GPU, so the pass structure is unit-tested on the CPU.

use std::ops::Range;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::methods::{
    half_angle, mspp, view_aligned, LightPrecision, Method, MsppVariant, MAX_SLICES,
};
use crate::scene::{half_angle_axis, voxels_along, Camera, LightProjection};

/// Most colour attachments any light pass uses (the WebGPU limit and lavapipe's). The light
/// shaders are generated for 1..=this many.
pub const MAX_LIGHT_ATTACHMENTS: u32 = 8;

/// Light textures are allocated this many texels past what a frame needs per axis (rounded up to
/// a multiple), so an orbiting light's footprint changes do not reallocate them frame after frame.
pub const LIGHT_CANVAS_STEP: u32 = 16;

/// A texture may be this many times larger (in area) than what uses it: the bound for keeping
/// light textures that grew for an earlier frame, and for growing the eye buffer and the light
/// textures to a shared size so an eye pass and a light pass share a render pass.
pub const MAX_AREA_SLACK: u64 = 4;

/// Storage precision of the light buffers, once `LightPrecision::Auto` is settled for a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LightFormat {
    Unorm8,
    Float16,
    Float32,
}

impl LightFormat {
    /// Bytes of one texel with `channels` (1 or 4) channels.
    pub fn texel_bytes(self, channels: u32) -> u32 {
        let per = match self {
            LightFormat::Unorm8 => 1,
            LightFormat::Float16 => 2,
            LightFormat::Float32 => 4,
        };
        per * channels
    }
}

/// What the device can do, as far as planning a frame is concerned: read once from the adapter
/// (`GpuContext::caps`), so every policy below is decided in one place and testable without one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceCaps {
    pub max_color_attachments: u32,
    pub max_color_attachment_bytes_per_sample: u32,
    pub max_texture_2d: u32,
    pub max_texture_3d: u32,
    /// f32 colour targets blend (the eye buffer and f32 light buffers need it).
    pub float32_blendable: bool,
    /// f32 textures filter (f32 volumes and light buffers need it).
    pub float32_filterable: bool,
    pub timestamps: bool,
}

impl DeviceCaps {
    /// Bytes per texel of the eye buffer: RGBA f32 where it blends (no drift over a thousand
    /// slices), else RGBA f16.
    pub fn eye_texel_bytes(&self) -> u32 {
        if self.float32_blendable {
            16
        } else {
            8
        }
    }

    /// Light buffers hold f32 only where the device both blends and filters it.
    pub fn float32_light(&self) -> bool {
        self.float32_blendable && self.float32_filterable
    }

    /// `Auto` made concrete, or an error for f32 where the device cannot blend and filter it.
    /// Measured (tests/gpu_shadows.rs, docs/results.md): through a faint medium at 1024 slices
    /// each slice's transmittance is within 1/2000 of 1, which f16 rounds to 1 or to 1 - 2^-11
    /// and 8 bits to 1: both bias the shadow (45 and 52 dB against the truth where f32 reaches
    /// 64 dB). So `Auto` is f32 where the device allows it.
    pub fn light_format(&self, p: LightPrecision) -> Result<LightFormat> {
        Ok(match p {
            LightPrecision::Auto if self.float32_light() => LightFormat::Float32,
            LightPrecision::Auto => LightFormat::Float16,
            LightPrecision::Unorm8 => LightFormat::Unorm8,
            LightPrecision::Float16 => LightFormat::Float16,
            LightPrecision::Float32 if self.float32_light() => LightFormat::Float32,
            LightPrecision::Float32 => return Err(Error::Gpu(
                "f32 light buffers need float32 blending and filtering, which this adapter lacks"
                    .into(),
            )),
        })
    }

    /// Colour attachments of `texel_bytes` each that one light pass may use on this device.
    pub fn light_attachments(&self, texel_bytes: u32) -> u32 {
        self.max_color_attachments
            .min(MAX_LIGHT_ATTACHMENTS)
            .min(self.max_color_attachment_bytes_per_sample / texel_bytes.max(1))
            .max(1)
    }

    /// Most slices per pass: 4 slices per RGBA attachment, as many attachments as the device
    /// takes at this precision.
    pub fn max_spp(&self, p: LightPrecision) -> Result<u32> {
        let f = self.light_format(p)?;
        Ok(self.light_attachments(f.texel_bytes(4)) * 4)
    }

    /// Whether the eye buffer fits beside `m` light attachments of `texel_bytes` in one render pass.
    pub fn eye_fits_beside(&self, m: u32, texel_bytes: u32) -> bool {
        m < self.max_color_attachments.min(MAX_LIGHT_ATTACHMENTS)
            && self.eye_texel_bytes() as u64 + m as u64 * texel_bytes as u64
                <= self.max_color_attachment_bytes_per_sample as u64
    }
}

fn area(s: [u32; 2]) -> u64 {
    s[0] as u64 * s[1] as u64
}

/// Whether prefix MSPP puts a group's eye pass and the next group's light pass in one render pass
/// (half the passes). They must then share a size, so the light textures grow to the eye
/// buffer's and the eye buffer to theirs: worth it while neither grows more than
/// [`MAX_AREA_SLACK`]-fold (more memory to clear and hold than the passes saved are worth where
/// the image is much larger).
pub fn fuse_passes(image: [u32; 2], light: [u32; 2], light_attachments: u32, fits: bool) -> bool {
    let canvas = [image[0].max(light[0]), image[1].max(light[1])];
    fits && light_attachments >= 1 && area(canvas) <= MAX_AREA_SLACK * area(image).min(area(light))
}

/// The light-texture size for a light buffer of `size` texels: a little larger, so the
/// textures survive small changes of the footprint (see [`keeps`]).
pub fn light_canvas(size: [u32; 2], max_texture_2d: u32) -> [u32; 2] {
    size.map(|x| x.next_multiple_of(LIGHT_CANVAS_STEP).min(max_texture_2d))
}

/// Whether textures of `have` texels can serve a frame that needs `need`: they hold it and are not
/// too large for it; `exact` when they must match (attachments of a shared render pass).
pub fn keeps(have: [u32; 2], need: [u32; 2], exact: bool) -> bool {
    let holds = have[0] >= need[0] && have[1] >= need[1];
    holds && (!exact || have == need) && area(have) <= MAX_AREA_SLACK * area(need)
}

/// Light-buffer size: one texel per voxel the footprint spans as seen from the light, or that
/// shape scaled so its longest side is `res`.
pub fn light_size(
    proj: &LightProjection,
    voxels: [f64; 3],
    res: Option<u32>,
    max_texture_2d: u32,
) -> Result<[u32; 2]> {
    let max = max_texture_2d;
    let (w, h) = proj.voxels_across(voxels);
    // The projection adds a rim; one texel more per side keeps a texel per voxel.
    let (w, h) = (w + 2.0, h + 2.0);
    let scale = match res {
        Some(r) if r == 0 || r > max => return Err(Error::LightRes(r, max)),
        Some(r) => r as f64 / w.max(h),
        None => 1.0,
    };
    Ok([
        ((w * scale).ceil() as u32).clamp(1, max),
        ((h * scale).ceil() as u32).clamp(1, max),
    ])
}

/// The box `[-e/2, e/2]`'s extent along the unit direction s (what N slices divide).
pub fn sweep_extent(e: DVec3, s: DVec3) -> f64 {
    (0..3).map(|a| e[a] * s[a].abs()).sum()
}

/// Two slices per voxel crossed along the slicing direction: Nyquist for trilinearly
/// reconstructed data (one per voxel leaves visible wood grain on dense TFs, 21 vs 32 dB on the
/// blobs at 64 vs 256 slices). `SliceCount::Nyquist`, and the most `SliceCount::Auto` takes.
pub fn nyquist_slices(sweep: DVec3, dims: [u32; 3]) -> u32 {
    ((2.0 * voxels_along(sweep, dims)).ceil() as u32).clamp(1, MAX_SLICES)
}

/// The first slice count `SliceCount::Auto` tries, and how close a count's picture must come to
/// its doubling's (RMS over 8-bit channels) to be taken.
pub const AUTO_FIRST: u32 = 32;
pub const AUTO_RMS_LEVELS: f64 = 1.0;

/// The counts `SliceCount::Auto` may draw: 32, 45, 64, 90, 128, ... (steps of about sqrt 2, so
/// every other rung doubles exactly), up to the first at or past `nyquist`. Rung k is held against
/// rung k + 2, its doubling.
pub fn auto_ladder(nyquist: u32) -> Vec<u32> {
    let mut v = Vec::new();
    let mut even = AUTO_FIRST;
    let mut odd = (AUTO_FIRST as f64 * std::f64::consts::SQRT_2).round() as u32;
    loop {
        for n in [even, odd] {
            v.push(n);
            if n >= nyquist.max(4 * AUTO_FIRST) {
                return v;
            }
        }
        even *= 2;
        odd *= 2;
    }
}

/// The pixels of a `size` image that the box `[lo, hi]` can cover through `clip_from_world`,
/// `[x0, y0, x1, y1)`, a pixel wider on each side; the whole image when a corner lies behind the
/// eye.
pub fn footprint(clip_from_world: glam::DMat4, lo: DVec3, hi: DVec3, size: [u32; 2]) -> [u32; 4] {
    let (mut a, mut b) = (glam::DVec2::splat(f64::MAX), glam::DVec2::splat(f64::MIN));
    for c in crate::scene::box_corners(hi - lo) {
        let q = clip_from_world * (c + 0.5 * (lo + hi)).extend(1.0);
        if q.w <= 1e-9 {
            return [0, 0, size[0], size[1]];
        }
        let ndc = q.truncate().truncate() / q.w;
        a = a.min(ndc);
        b = b.max(ndc);
    }
    let (w, h) = (size[0] as f64, size[1] as f64);
    // NDC y is up, pixel rows go down.
    let x0 = ((a.x * 0.5 + 0.5) * w - 1.0).floor().clamp(0.0, w) as u32;
    let x1 = ((b.x * 0.5 + 0.5) * w + 1.0).ceil().clamp(0.0, w) as u32;
    let y0 = ((0.5 - b.y * 0.5) * h - 1.0).floor().clamp(0.0, h) as u32;
    let y1 = ((0.5 - a.y * 0.5) * h + 1.0).ceil().clamp(0.0, h) as u32;
    [x0, y0, x1.max(x0), y1.max(y0)]
}

/// Eye compositing order, Eq. (4) or Eq. (5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BlendOrder {
    FrontToBack,
    BackToFront,
}

/// The direction the slices advance along and the eye's compositing order. View-aligned slices
/// face the eye; the others lie across the half vector, Eq. (1), and are drawn starting from the
/// light's side.
pub fn slicing(method: Method, camera: &Camera, l: DVec3) -> (DVec3, BlendOrder) {
    let (forward, _, _) = camera.basis();
    match method {
        Method::ViewAligned => (forward, BlendOrder::FrontToBack),
        _ => {
            let (axis, ftb) = half_angle_axis(-forward, l);
            let order = if ftb {
                BlendOrder::FrontToBack
            } else {
                BlendOrder::BackToFront
            };
            (-axis, order)
        }
    }
}

/// How the light buffers of a shadowed frame are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadowLayout {
    /// Half-angle slicing: one light buffer, read by every eye pass, multiplied by every light pass.
    HalfAngle,
    /// prefix MSPP with one slice per layer: a set has m + 1 layers, layer c the light reaching
    /// slice c of the pass. Layer 0 (the light entering it, filled by copies) is no attachment,
    /// so an eye pass reads only its own group's set; `shared`: a group's eye pass and the next
    /// group's light pass share a render pass.
    PrefixLayered { shared: bool },
    /// prefix MSPP with four slices per RGBA texel (m beyond the attachments): channel c holds the
    /// light after slices 0..=c of the pass; each pass is seeded by a full-screen draw.
    PrefixPacked,
    /// The paper's Algorithm 2: per-slice light buffers (`channels` slices per texel) and an
    /// attenuation ping-pong that a fold pass carries from group to group.
    Paper { channels: u32 },
}

impl ShadowLayout {
    /// Light channels per texel.
    pub fn channels(self) -> u32 {
        match self {
            ShadowLayout::HalfAngle | ShadowLayout::PrefixLayered { .. } => 1,
            ShadowLayout::PrefixPacked => 4,
            ShadowLayout::Paper { channels } => channels,
        }
    }

    /// Texture layers of the light buffers (set 0, and both prefix sets) for `m` slices per pass.
    pub fn layers(self, m: u32) -> u32 {
        match self {
            ShadowLayout::HalfAngle => 1,
            ShadowLayout::PrefixLayered { .. } => m + 1,
            _ => m.div_ceil(self.channels()),
        }
    }

    /// Layers that are no attachment of the light pass (the seed layer).
    pub fn first_attached(self) -> u32 {
        matches!(self, ShadowLayout::PrefixLayered { .. }) as u32
    }

    /// Colour attachments of the light pass.
    pub fn attachments(self, m: u32) -> u32 {
        self.layers(m) - self.first_attached()
    }

    /// Whether layer 0 holds the light entering the pass.
    pub fn seed_layer(self) -> bool {
        matches!(self, ShadowLayout::PrefixLayered { .. })
    }

    /// Eye and light passes share render passes.
    pub fn shared(self) -> bool {
        matches!(self, ShadowLayout::PrefixLayered { shared: true })
    }
}

/// A layer of one of the light textures: `set` indexes the frame's light sets (half-angle: the one
/// buffer; prefix: A and B; paper: the light buffers and the two attenuation buffers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerRef {
    pub set: usize,
    pub layer: u32,
}

/// Where one light value sits: a layer and a component of its texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightRef {
    pub set: usize,
    pub layer: u32,
    pub component: u32,
}

/// The light sets a pass samples (`cur` and `prev` in the shaders); `None` where it reads none.
pub type Reads = Option<(usize, usize)>;

/// One render pass of a frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Nothing to draw: the eye buffer is only cleared.
    Clear,
    /// Slices seen from the camera, shaded with the light they read; `clear`: the frame's first
    /// pass into the eye buffer clears it.
    Eye {
        slices: Range<u32>,
        reads: Reads,
        clear: bool,
    },
    /// Slices seen from the light, multiplied into every attached layer of set `into`; cleared
    /// to full light first, or seeded by one full-screen draw from the set it reads.
    Light {
        into: usize,
        reads: Reads,
        clear: bool,
        seed_draw: bool,
        slices: Range<u32>,
    },
    /// An eye pass and a light pass (into a set the eye pass does not read) in one render pass.
    EyeAndLight {
        eye: Range<u32>,
        eye_reads: Reads,
        clear_eye: bool,
        light_into: usize,
        light_reads: Reads,
        light: Range<u32>,
    },
    /// Marks the pixels whose opacity reached [`TERMINATE_ALPHA`] in the termination mask, so
    /// later eye passes skip them.
    Terminate,
    /// paper: the attenuation so far times this group's light buffers, into set `into`.
    Fold {
        into: usize,
        reads: Reads,
        first: bool,
    },
    /// Every layer of set `into` set to the light entering the volume (one full-screen draw):
    /// a slab behind others in a distributed render starts its light from theirs.
    Seed { into: usize },
}

impl Pass {
    /// Draw calls the pass makes.
    pub fn draws(&self) -> u32 {
        let n = |r: &Range<u32>| !r.is_empty() as u32;
        match self {
            Pass::Clear => 0,
            Pass::Terminate => 1,
            Pass::Eye { slices, .. } => n(slices),
            Pass::Light {
                seed_draw, slices, ..
            } => *seed_draw as u32 + n(slices),
            Pass::EyeAndLight { eye, light, .. } => n(eye) + n(light),
            Pass::Fold { .. } | Pass::Seed { .. } => 1,
        }
    }
}

/// One step of a frame: a render pass, or a copy between light layers (no pass, no draw).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Step {
    Pass(Pass),
    /// Copies the used part of one light layer into another (seeds a pass without a draw).
    Copy {
        from: LayerRef,
        to: LayerRef,
    },
}

/// The light side of a shadowed frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShadowPlan {
    pub layout: ShadowLayout,
    pub format: LightFormat,
    /// Light-buffer texels in use, from the origin.
    pub size: [u32; 2],
}

impl ShadowPlan {
    /// Light sets the layout uses.
    pub fn sets(&self) -> usize {
        match self.layout {
            ShadowLayout::HalfAngle => 1,
            ShadowLayout::PrefixLayered { .. } | ShadowLayout::PrefixPacked => 2,
            ShadowLayout::Paper { .. } => 3,
        }
    }
}

/// What a frame asks of the planner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanInput {
    pub method: Method,
    pub variant: MsppVariant,
    /// Shadows asked for (view-aligned draws none either way).
    pub shadows: bool,
    /// Slices per pass asked for (MSPP and the floor).
    pub spp: u32,
    /// Slices drawn (those that cut what the TF shows).
    pub slices: u32,
    pub precision: LightPrecision,
    /// The image's size in pixels.
    pub image: [u32; 2],
    /// The light buffer's size in texels (see [`light_size`]).
    pub light: [u32; 2],
    /// The eye composites front to back (Eq. 4), so a pixel that is opaque stays so.
    pub front_to_back: bool,
    /// Stop shading pixels that are opaque (early ray termination), where the order allows.
    pub terminate: bool,
    /// The pixels the visible volume can cover, `[x0, y0, x1, y1)` (see [`footprint`]).
    pub footprint: [u32; 4],
    /// The light entering the volume is a map, not 1: the light sets start from it
    /// (`Pass::Seed`) instead of being cleared.
    pub seeded: bool,
}

/// A pixel whose accumulated opacity reaches this is not shaded again (early ray termination).
/// What it leaves out adds at most `1 - TERMINATE_ALPHA` = 2^-10 to each channel of C (a slice's
/// colour times the light is at most 1) and to A, so a pixel moves by at most 2^-10 (1 + the
/// background), a quarter of an 8-bit level on black: never more than one level after rounding.
pub const TERMINATE_ALPHA: f32 = 1.0 - 1.0 / 1024.0;

/// Slices drawn between two updates of the termination mask: each update is a pass over the
/// volume's footprint, so it pays only when it culls more than it costs. Measured on lavapipe
/// (docs/results.md): 16, 32 and 64 alike on an opaque scene (0.77-0.83 s against 1.0-1.1 s
/// without), 32 the least loss where few pixels turn opaque (the head CT under bone).
pub const TERMINATE_EVERY: u32 = 32;

/// Every pass of one frame, in order, and what they need.
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    pub method: Method,
    pub variant: MsppVariant,
    /// Slices drawn.
    pub slices: u32,
    /// Slices per pass (1 for the single-slice methods).
    pub m: u32,
    /// None: no shadows (view-aligned, shadows off, or nothing to draw).
    pub shadow: Option<ShadowPlan>,
    pub steps: Vec<Step>,
    /// Where the light that left the volume after the last slice sits.
    pub final_light: Option<LightRef>,
    /// Eye passes test a termination mask (a depth attachment) that `Pass::Terminate` writes.
    pub terminate: bool,
    /// The pixels the visible volume can cover, `[x0, y0, x1, y1)`: mask updates touch only these.
    pub footprint: [u32; 4],
}

impl FramePlan {
    pub fn new(caps: &DeviceCaps, i: &PlanInput) -> Result<FramePlan> {
        let n = i.slices;
        let m = match i.method {
            Method::Mspp | Method::Floor => i.spp.clamp(1, n.max(1)),
            _ => 1,
        };
        let shadows = i.shadows && i.method != Method::ViewAligned && n > 0;
        let shadow = if shadows {
            let format = caps.light_format(i.precision)?;
            Some(ShadowPlan {
                layout: layout(caps, i, m, format),
                format,
                size: i.light,
            })
        } else {
            None
        };
        let layout = shadow.map(|s| s.layout);
        let mut steps = if n == 0 {
            vec![Step::Pass(Pass::Clear)]
        } else {
            match i.method {
                Method::ViewAligned => view_aligned::steps(n),
                Method::HalfAngle => half_angle::steps(n, layout),
                Method::Mspp => mspp::steps(n, m, i.variant, layout),
                Method::Floor => mspp::floor_steps(n, layout),
            }
        };
        // The floor measures fragments without pass overhead: no masks for it.
        let terminate =
            i.terminate && i.front_to_back && i.method != Method::Floor && n > TERMINATE_EVERY;
        if terminate {
            steps = with_termination(steps);
        }
        if let (true, Some(l)) = (i.seeded, layout) {
            steps = seeded(steps, l);
        }
        mark_first_eye_clear(&mut steps);
        let final_light = shadow.map(|s| final_light(s.layout, i.method, n, m));
        Ok(FramePlan {
            method: i.method,
            variant: i.variant,
            slices: n,
            m,
            shadow,
            steps,
            final_light,
            terminate,
            footprint: i.footprint,
        })
    }

    pub fn passes(&self) -> impl Iterator<Item = &Pass> {
        self.steps.iter().filter_map(|s| match s {
            Step::Pass(p) => Some(p),
            Step::Copy { .. } => None,
        })
    }

    pub fn pass_count(&self) -> u32 {
        self.passes().count() as u32
    }

    pub fn draw_count(&self) -> u32 {
        self.passes().map(Pass::draws).sum()
    }

    pub fn copy_count(&self) -> u32 {
        self.steps.len() as u32 - self.pass_count()
    }

    /// The frame's light passes alone (and the copies and folds between them): what a slab of
    /// a distributed render draws to learn the light it lets through, before any eye pass. Its
    /// final light sits where this plan's does.
    pub fn light_only(&self) -> FramePlan {
        let mut steps: Vec<Step> = self
            .steps
            .iter()
            .filter_map(|s| match s {
                Step::Pass(Pass::Eye { .. } | Pass::Terminate | Pass::Clear) => None,
                Step::Pass(Pass::EyeAndLight {
                    light_into,
                    light_reads,
                    light,
                    ..
                }) => Some(Step::light(
                    *light_into,
                    *light_reads,
                    false,
                    false,
                    light.clone(),
                )),
                other => Some(other.clone()),
            })
            .collect();
        if steps.is_empty() {
            steps.push(Step::Pass(Pass::Clear));
        }
        FramePlan {
            steps,
            terminate: false,
            ..self.clone()
        }
    }

    /// The name the stats give the method.
    pub fn method_name(&self) -> &'static str {
        match (self.method, self.variant) {
            (Method::Mspp, MsppVariant::Paper) => "mspp-paper",
            (m, _) => m.name(),
        }
    }
}

/// The light layout for a shadowed frame. One channel per light buffer while the slices fit the
/// attachments (the paper's layout; prefix then seeds by copying a layer), else four slices
/// packed per RGBA texel.
fn layout(caps: &DeviceCaps, i: &PlanInput, m: u32, format: LightFormat) -> ShadowLayout {
    let one = m <= caps.light_attachments(format.texel_bytes(1));
    match (i.method, i.variant) {
        (Method::HalfAngle, _) => ShadowLayout::HalfAngle,
        (Method::Mspp, MsppVariant::Paper) => ShadowLayout::Paper {
            channels: if one { 1 } else { 4 },
        },
        (_, _) if !one => ShadowLayout::PrefixPacked,
        (method, _) => {
            let fits = caps.eye_fits_beside(m, format.texel_bytes(1));
            ShadowLayout::PrefixLayered {
                shared: method == Method::Mspp && fuse_passes(i.image, i.light, m, fits),
            }
        }
    }
}

/// Adds a termination-mask update after every [`TERMINATE_EVERY`] slices of eye passes (not after
/// the last), splitting eye passes longer than that (view-aligned draws all slices in one).
fn with_termination(steps: Vec<Step>) -> Vec<Step> {
    let eye_slices = |s: &Step| match s {
        Step::Pass(Pass::Eye { slices, .. }) => Some(slices.clone()),
        Step::Pass(Pass::EyeAndLight { eye, .. }) => Some(eye.clone()),
        _ => None,
    };
    let last_eye = steps.iter().rposition(|s| eye_slices(s).is_some());
    let mut out = Vec::with_capacity(steps.len() + steps.len() / 4);
    let mut since = 0;
    for (k, step) in steps.into_iter().enumerate() {
        match step {
            Step::Pass(Pass::Eye {
                slices,
                reads,
                clear,
            }) if slices.len() as u32 > TERMINATE_EVERY => {
                let mut a = slices.start;
                while a < slices.end {
                    let b = (a + TERMINATE_EVERY).min(slices.end);
                    out.push(Step::Pass(Pass::Eye {
                        slices: a..b,
                        reads,
                        clear: clear && a == slices.start,
                    }));
                    if b < slices.end || Some(k) != last_eye {
                        out.push(Step::Pass(Pass::Terminate));
                    }
                    a = b;
                }
                since = 0;
            }
            step => {
                let eye = eye_slices(&step);
                out.push(step);
                if let Some(r) = eye {
                    since += r.len() as u32;
                    if since >= TERMINATE_EVERY && Some(k) != last_eye {
                        out.push(Step::Pass(Pass::Terminate));
                        since = 0;
                    }
                }
            }
        }
    }
    out
}

/// The frame's first pass into the eye buffer clears it, whichever kind it is.
fn mark_first_eye_clear(steps: &mut [Step]) {
    for s in steps {
        match s {
            Step::Pass(Pass::Eye { clear, .. })
            | Step::Pass(Pass::EyeAndLight {
                clear_eye: clear, ..
            }) => {
                *clear = true;
                return;
            }
            Step::Pass(Pass::Clear) => return,
            _ => {}
        }
    }
}

/// A frame whose light starts from the incoming map: the sets its first passes read are
/// seeded with it, and what cleared them to full light (the first light pass's clear, the first
/// fold's start from 1) builds on the seed instead. Packed prefix reads the other set for a
/// pass's first slice, paper its attenuation set 1: those are seeded too. A seed pass writes a
/// set's attachments; a layered set's seed layer 0 (never attached) takes a copy.
fn seeded(steps: Vec<Step>, layout: ShadowLayout) -> Vec<Step> {
    let sets: &[usize] = match layout {
        ShadowLayout::HalfAngle | ShadowLayout::PrefixLayered { .. } => &[0],
        ShadowLayout::PrefixPacked => &[0, 1],
        ShadowLayout::Paper { .. } => &[1],
    };
    let mut out: Vec<Step> = Vec::new();
    for &into in sets {
        out.push(Step::Pass(Pass::Seed { into }));
        // Layers below the first attached one (the seed layer of a layered set, which copies
        // fill) take the seed by a copy.
        for layer in 0..layout.first_attached() {
            out.push(Step::Copy {
                from: LayerRef {
                    set: into,
                    layer: layout.first_attached(),
                },
                to: LayerRef { set: into, layer },
            });
        }
    }
    let mut first_light = true;
    for mut st in steps {
        match &mut st {
            Step::Pass(Pass::Light { clear, .. }) if first_light => {
                // Paper's per-slice light buffers (set 0) are cleared every pass, as before.
                if !matches!(layout, ShadowLayout::Paper { .. }) {
                    *clear = false;
                }
                first_light = false;
            }
            Step::Pass(Pass::Fold { first, .. }) => *first = false,
            _ => {}
        }
        out.push(st);
    }
    out
}

/// Where the light after the last slice sits, for `n > 0` slices in groups of `m`.
fn final_light(layout: ShadowLayout, method: Method, n: u32, m: u32) -> LightRef {
    let groups = n.div_ceil(m);
    // Slices in the last pass (the floor draws them all in one pass, by their index within m).
    let (set, last) = match method {
        Method::Floor => (0, m),
        _ => (((groups - 1) % 2) as usize, n - (groups - 1) * m),
    };
    let channel = |c: u32| {
        let cpa = layout.channels();
        (c / cpa, c % cpa)
    };
    let (set, (layer, component)) = match layout {
        ShadowLayout::HalfAngle => (0, (0, 0)),
        // Layer r of a seed-layer set is the light after the pass's first r slices.
        ShadowLayout::PrefixLayered { .. } => (set, (last, 0)),
        ShadowLayout::PrefixPacked => (set, channel(last - 1)),
        // The fold of group g writes attenuation set 1 + (1 - g % 2).
        ShadowLayout::Paper { .. } => (1 + (groups % 2) as usize, (0, 0)),
    };
    LightRef {
        set,
        layer,
        component,
    }
}

impl Step {
    /// An eye pass over `slices` reading `reads` (whether it clears is decided for the frame).
    pub fn eye(slices: Range<u32>, reads: Reads) -> Step {
        Step::Pass(Pass::Eye {
            slices,
            reads,
            clear: false,
        })
    }

    /// A light pass over `slices` into set `into`.
    pub fn light(
        into: usize,
        reads: Reads,
        clear: bool,
        seed_draw: bool,
        slices: Range<u32>,
    ) -> Step {
        Step::Pass(Pass::Light {
            into,
            reads,
            clear,
            seed_draw,
            slices,
        })
    }
}
