//! The three slicing methods and what a frame is asked to do: settings in, the passes each method
//! plans (its module), pass and memory counts out.

pub mod half_angle;
pub mod mspp;
pub mod view_aligned;

use crate::error::{Error, Result};

/// Most slices a stack may have: far past where more slices stop paying (see docs/results.md),
/// and small enough that geometry stays a few MB.
pub const MAX_SLICES: u32 = 8192;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// View-aligned 3D-texture slicing: one pass, no shadows (Fig. 1 (3)).
    ViewAligned,
    /// Half-angle slicing (Kniss 2002): 2N passes with shadows, N without.
    HalfAngle,
    /// Multi-slice per pass (the paper's Algorithm 2).
    Mspp,
    /// Benchmark only: MSPP's fragments with no pass overhead, all slices in one light pass and
    /// one eye pass. Its shadows are wrong; its time bounds what saving passes can win.
    Floor,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::ViewAligned => "view-aligned",
            Method::HalfAngle => "half-angle",
            Method::Mspp => "mspp",
            Method::Floor => "floor",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "view-aligned" | "view" => Ok(Method::ViewAligned),
            "half-angle" | "has" => Ok(Method::HalfAngle),
            "mspp" => Ok(Method::Mspp),
            "floor" => Ok(Method::Floor),
            _ => Err(Error::Parse(format!(
                "unknown method '{s}' (view-aligned, half-angle, mspp, floor)"
            ))),
        }
    }
}

/// How MSPP carries light through a pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MsppVariant {
    /// Running products in the light pass: an eye fragment reads one texel; 2 passes per group,
    /// or 1 where a group's eye pass shares a render pass with the next group's light pass.
    Prefix,
    /// Algorithm 2 as written: per-slice light buffers, an attenuation buffer and a fold pass;
    /// 3 passes per group, and slice j's eye fragment reads j + 1 texels.
    Paper,
}

impl std::str::FromStr for MsppVariant {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "prefix" => Ok(MsppVariant::Prefix),
            "paper" => Ok(MsppVariant::Paper),
            _ => Err(Error::Parse(format!(
                "unknown MSPP variant '{s}' (prefix, paper)"
            ))),
        }
    }
}

/// Light reaching an eye sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadowEstimator {
    /// The light buffer after the earlier slices, as the paper does.
    Plain,
    /// Also attenuate by half of the sample's own light segment (it sits in its middle).
    Midpoint,
}

impl ShadowEstimator {
    pub fn name(self) -> &'static str {
        match self {
            ShadowEstimator::Plain => "plain",
            ShadowEstimator::Midpoint => "midpoint",
        }
    }
}

impl std::str::FromStr for ShadowEstimator {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "plain" => Ok(ShadowEstimator::Plain),
            "midpoint" => Ok(ShadowEstimator::Midpoint),
            _ => Err(Error::Parse(format!(
                "unknown shadow estimator '{s}' (plain, midpoint)"
            ))),
        }
    }
}

/// Storage of the light buffers, as asked for; `DeviceCaps::light_format` settles it for a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LightPrecision {
    /// f32 where the adapter blends and filters it, else f16.
    Auto,
    Unorm8,
    Float16,
    Float32,
}

impl std::str::FromStr for LightPrecision {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "8" | "unorm8" => Ok(LightPrecision::Unorm8),
            "16" | "f16" | "float16" => Ok(LightPrecision::Float16),
            "32" | "f32" | "float32" => Ok(LightPrecision::Float32),
            "auto" => Ok(LightPrecision::Auto),
            _ => Err(Error::Parse(format!(
                "unknown light precision '{s}' (auto, unorm8, f16, f32)"
            ))),
        }
    }
}

/// Slice count: fixed, or chosen for the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SliceCount {
    /// Where more slices stop paying for this volume, TF, view and method: the smallest N (a
    /// power of two from 32) whose picture lies within one 8-bit level RMS of 2N's, found by
    /// small probe renders (`renderer::converged_slices`), at most `Nyquist`'s count.
    Auto,
    /// Two slices per voxel crossed along the slicing axis (Nyquist for trilinear data).
    Nyquist,
    Fixed(u32),
}

impl std::fmt::Display for SliceCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SliceCount::Auto => write!(f, "auto"),
            SliceCount::Nyquist => write!(f, "nyquist"),
            SliceCount::Fixed(n) => write!(f, "{n}"),
        }
    }
}

impl std::str::FromStr for SliceCount {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => return Ok(SliceCount::Auto),
            "nyquist" => return Ok(SliceCount::Nyquist),
            _ => {}
        }
        s.parse().map(SliceCount::Fixed).map_err(|_| {
            Error::Parse(format!(
                "slices '{s}' must be a whole number, 'auto' or 'nyquist'"
            ))
        })
    }
}

/// What slices are cut from: what the TF can make visible, at two grains. Both give the same
/// picture (only fragments the TF makes transparent are left out); `Bounds` is kept to measure what
/// the bricks save.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EmptySpace {
    /// The visible bricks (8^3 voxels each).
    Bricks,
    /// One box around everything visible.
    Bounds,
}

impl std::str::FromStr for EmptySpace {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "bricks" => Ok(EmptySpace::Bricks),
            "bounds" | "box" => Ok(EmptySpace::Bounds),
            _ => Err(Error::Parse(format!(
                "unknown empty-space skipping '{s}' (bricks, bounds)"
            ))),
        }
    }
}

/// How a slice's sample stands for the slab of volume around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Integration {
    /// One sample at the slice, the slab it stands for (half a spacing either side, cut at the
    /// box) taken as uniform (the paper's, but for the cut).
    Point,
    /// The slab half a spacing either side of the slice, cut at the box, integrated exactly over
    /// the TF assuming the value runs linearly between its two ends (Engel, Kraus and Ertl 2001;
    /// 1D tables, Lum et al. 2004): two samples a fragment, no wood grain from thin features.
    Preintegrated,
}

impl Integration {
    pub fn name(self) -> &'static str {
        match self {
            Integration::Point => "point",
            Integration::Preintegrated => "preintegrated",
        }
    }
}

impl std::str::FromStr for Integration {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "point" => Ok(Integration::Point),
            "preintegrated" | "pre" => Ok(Integration::Preintegrated),
            _ => Err(Error::Parse(format!(
                "unknown integration '{s}' (point, preintegrated)"
            ))),
        }
    }
}

/// What one frame is asked to draw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    pub method: Method,
    pub slices: SliceCount,
    /// Slices per pass m (MSPP only).
    pub spp: u32,
    pub variant: MsppVariant,
    pub estimator: ShadowEstimator,
    /// Longest side of the light buffers; None = from the volume's resolution.
    pub light_res: Option<u32>,
    pub light_precision: LightPrecision,
    pub empty_space: EmptySpace,
    /// Early ray termination: opaque pixels are not shaded again (front-to-back frames only).
    pub terminate: bool,
    pub integration: Integration,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            method: Method::Mspp,
            slices: SliceCount::Auto,
            spp: 4,
            variant: MsppVariant::Prefix,
            estimator: ShadowEstimator::Midpoint,
            light_res: None,
            light_precision: LightPrecision::Auto,
            empty_space: EmptySpace::Bricks,
            terminate: true,
            integration: Integration::Point,
        }
    }
}

/// What a frame cost: the counts the algorithms predict and every GPU allocation it used.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    pub method: String,
    /// Slices asked for across the whole box.
    pub slices: u32,
    /// Slices drawn: those that cut what the TF makes visible.
    pub drawn_slices: u32,
    pub spp: u32,
    /// Render passes and draw calls the frame's plan has.
    pub passes: u32,
    pub draw_calls: u32,
    /// What the GPU encoder recorded (tests hold it against the plan).
    pub recorded_passes: u32,
    pub recorded_draws: u32,
    /// prefix MSPP drew each group's eye pass and the next group's light pass in one render pass.
    pub fused: bool,
    pub front_to_back: bool,
    /// GPU time from the first pass's start to the last pass's end, when timing is on.
    pub gpu_ms: Option<f64>,
    /// Fragment shader invocations of the whole frame, when counting is on.
    pub fragments: Option<u64>,
    pub light_size: Option<[u32; 2]>,
    /// `(what, bytes)` of every texture and buffer the frame touched.
    pub buffers: Vec<(String, u64)>,
}

impl FrameStats {
    pub fn gpu_bytes(&self) -> u64 {
        self.buffers.iter().map(|b| b.1).sum()
    }
}
