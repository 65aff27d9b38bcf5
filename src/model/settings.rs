//! What a frame is asked to draw: the settings' vocabulary (method, slices, slices per pass,
//! light storage, empty-space skipping, integration), the one check of settings against a device,
//! and the one rule of whether a frame is lit. Plans and renderers read these; nothing here
//! plans a pass.

use crate::model::caps::{DeviceCaps, LightFormat};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Most slices a stack may have: far past where more slices stop paying (see docs/results.md),
/// and small enough that geometry stays a few MB.
pub const MAX_SLICES: u32 = 8192;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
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

    /// The name stats, CSV rows and charts give the method drawn with `variant` (MSPP's paper
    /// variant has its own).
    pub fn label(self, variant: MsppVariant) -> &'static str {
        match (self, variant) {
            (Method::Mspp, MsppVariant::Paper) => "mspp-paper",
            (m, _) => m.name(),
        }
    }

    /// Whether the method has light passes: all but view-aligned slicing, whose slices face the
    /// eye and so cannot carry the light from slice to slice.
    pub fn draws_light(self) -> bool {
        self != Method::ViewAligned
    }

    /// Whether the method draws several slices per pass (`RenderSettings::spp` applies).
    pub fn groups_slices(self) -> bool {
        matches!(self, Method::Mspp | Method::Floor)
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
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

/// Storage of the light buffers, as asked for; [`LightPrecision::format`] settles it for a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightPrecision {
    /// f32 where the adapter blends and filters it, else f16.
    Auto,
    Unorm8,
    #[serde(rename = "f16")]
    Float16,
    #[serde(rename = "f32")]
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

impl LightPrecision {
    /// `Auto` made concrete, or an error for f32 where the device cannot blend and filter it.
    /// Measured (tests/gpu_shadows.rs, docs/results.md): through a faint medium at 1024 slices
    /// each slice's transmittance is within 1/2000 of 1, which f16 rounds to 1 or to 1 - 2^-11
    /// and 8 bits to 1: both bias the shadow (45 and 52 dB against the truth where f32 reaches
    /// 64 dB). So `Auto` is f32 where the device allows it.
    pub fn format(self, caps: &DeviceCaps) -> Result<LightFormat> {
        Ok(match self {
            LightPrecision::Auto if caps.float32_light() => LightFormat::Float32,
            LightPrecision::Auto => LightFormat::Float16,
            LightPrecision::Unorm8 => LightFormat::Unorm8,
            LightPrecision::Float16 => LightFormat::Float16,
            LightPrecision::Float32 if caps.float32_light() => LightFormat::Float32,
            LightPrecision::Float32 => return Err(Error::Gpu(
                "f32 light buffers need float32 blending and filtering, which this adapter lacks"
                    .into(),
            )),
        })
    }

    /// Most slices per pass this device allows at this precision.
    pub fn max_spp(self, caps: &DeviceCaps) -> Result<u32> {
        Ok(caps.max_spp_at(self.format(caps)?))
    }
}

/// Slice count: fixed, or chosen for the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum SliceCount {
    /// Where more slices stop paying for this volume, TF, view and method: the smallest N (a
    /// power of two from 32) whose picture lies within one 8-bit level RMS of 2N's, found by
    /// small probe renders (`render::auto`), at most `Nyquist`'s count.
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

impl From<SliceCount> for String {
    fn from(s: SliceCount) -> String {
        s.to_string()
    }
}

impl TryFrom<String> for SliceCount {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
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

/// How a frame keeps to the cut's clip planes. Both draw the same picture (an exact test either
/// way; the crop box always cuts the geometry, a box cut of a box); `Fragments` is kept to
/// measure what cutting the slice polygons saves (docs/results.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CutBy {
    /// Slice polygons cut by the planes on the CPU: no fragment outside the kept region.
    Geometry,
    /// Whole polygons; fragments outside a plane are dropped by the shaders.
    Fragments,
}

impl std::str::FromStr for CutBy {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "geometry" => Ok(CutBy::Geometry),
            "fragments" => Ok(CutBy::Fragments),
            _ => Err(Error::Parse(format!(
                "unknown cut mode '{s}' (geometry, fragments)"
            ))),
        }
    }
}

/// Where local shading's gradient comes from. Both give the model's central differences
/// (the texture's are exact a voxel inside the box and the cut, where the shader takes them;
/// nearer, it takes the six samples).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Gradient {
    /// Six volume samples per shaded fragment.
    #[serde(rename = "fly")]
    OnTheFly,
    /// One lookup of a precomputed RGBA f16 texture of central differences (8 bytes a voxel).
    #[serde(rename = "texture")]
    Texture,
}

impl std::str::FromStr for Gradient {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "fly" | "on-the-fly" => Ok(Gradient::OnTheFly),
            "texture" => Ok(Gradient::Texture),
            _ => Err(Error::Parse(format!(
                "unknown gradient '{s}' (fly, texture)"
            ))),
        }
    }
}

/// What one frame is asked to draw.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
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
    pub cut_by: CutBy,
    pub gradient: Gradient,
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
            cut_by: CutBy::Geometry,
            gradient: Gradient::OnTheFly,
        }
    }
}

impl RenderSettings {
    /// Whether a frame is lit (has light passes and shadows): shadows asked for, by a method
    /// that draws light. The one rule: planning, frame setup, the distributed renderer and the
    /// command line all ask this.
    pub fn lit(&self, shadows: bool) -> bool {
        shadows && self.method.draws_light()
    }

    /// The settings against the device, before anything is decided or drawn: the slice count,
    /// slices per pass, light precision and light-buffer size. Every bad setting is refused here
    /// and nowhere else.
    pub fn check(&self, caps: &DeviceCaps) -> Result<()> {
        if let SliceCount::Fixed(n) = self.slices {
            if n == 0 || n > MAX_SLICES {
                return Err(Error::SliceCount(n, MAX_SLICES));
            }
        }
        let max_spp = self.light_precision.max_spp(caps)?;
        if self.method.groups_slices() && (self.spp == 0 || self.spp > max_spp) {
            return Err(Error::SlicesPerPass(self.spp, max_spp));
        }
        if let Some(r) = self.light_res {
            if r == 0 || r > caps.max_texture_2d {
                return Err(Error::LightRes(r, caps.max_texture_2d));
            }
        }
        Ok(())
    }
}
