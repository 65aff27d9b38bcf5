//! What a frame is asked to draw: the settings' vocabulary (method, slices, slices per pass,
//! light storage, empty-space skipping, integration, the cut's and the gradient's ways), each
//! setting defined once; the one check of settings against a device, which gives the checked
//! settings that frame setup, the plan and the renderer take; and the one rule of whether a frame
//! is lit. Plans and renderers read these; nothing here plans a pass.
//!
//! One definition per setting: a field of [`RenderSettings`] carries its command-line flag, help
//! text (its doc comment) and default (clap's attributes); its session key and a link's parameter
//! are the field's name (the clap id), so a session is merged with the flags given by that name;
//! an enum's names and aliases are its clap `ValueEnum` names, which its serde form, `FromStr`,
//! `Display` and `name()` read (`named_values!`). `RenderSettings::default()` is what the flags
//! default to.

use std::sync::OnceLock;

use clap::{ArgAction, Args, FromArgMatches, ValueEnum};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::caps::{DeviceCaps, LightFormat};

/// Most slices a stack may have: far past where more slices stop paying (see docs/results.md),
/// and small enough that geometry stays a few MB.
pub const MAX_SLICES: u32 = 8192;

/// Longest side of a picture the model draws (rendered, recorded, sliced or saved in a session):
/// 268 M pixels, past any screen or print. A device may allow less (its caps' `max_texture_2d`,
/// which the renderer checks).
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// A picture `w` x `h` within the model's sizes: 1..=[`MAX_IMAGE_SIDE`] a side.
pub fn check_image_size(w: u32, h: u32) -> Result<()> {
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(Error::Parse(format!(
            "image size {w}x{h} is out of range (1..={MAX_IMAGE_SIDE} per side)"
        )));
    }
    Ok(())
}

/// `on` or `off` (also `true`/`false`, `1`/`0`): a switch's value on the command line or in a link.
pub fn on_off(s: &str) -> Result<bool> {
    match s {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        _ => Err(Error::Parse(format!("expected on|off, got '{s}'"))),
    }
}

/// Gives each settings enum its text forms from its clap `ValueEnum` names, so a name is written
/// once: `name()` and `Display` (the first name), `FromStr` (any name or alias, else one error
/// listing the names), serde as that text (sessions), and `all()`. `$what` names the setting in
/// errors.
macro_rules! named_values {
    ($($t:ty => $what:literal),* $(,)?) => {$(
        impl $t {
            /// This value's name, as flags, sessions, links and the panel write it.
            pub fn name(self) -> &'static str {
                // clap hands names back borrowed from a temporary; kept once per type.
                static NAMES: OnceLock<Vec<&'static str>> = OnceLock::new();
                let names = NAMES.get_or_init(|| {
                    <$t>::value_variants()
                        .iter()
                        .map(|v| {
                            let p = v.to_possible_value().expect("no value is skipped");
                            &*Box::leak(p.get_name().to_owned().into_boxed_str())
                        })
                        .collect()
                });
                let i = <$t>::value_variants()
                    .iter()
                    .position(|v| *v == self)
                    .expect("a value of its own type");
                names[i]
            }

            /// Every value, in the order they are declared (and listed).
            pub fn all() -> &'static [$t] {
                <$t>::value_variants()
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $t {
            type Err = Error;
            fn from_str(s: &str) -> Result<Self> {
                <$t as ValueEnum>::from_str(s, false).map_err(|_| {
                    let names: Vec<&str> = <$t>::all().iter().map(|v| v.name()).collect();
                    Error::Parse(format!("unknown {} '{s}' ({})", $what, names.join(", ")))
                })
            }
        }

        impl Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
                let s = String::deserialize(d)?;
                s.parse().map_err(serde::de::Error::custom)
            }
        }
    )*};
}

/// How a frame is drawn. The default is MSPP, the paper's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, ValueEnum)]
pub enum Method {
    /// View-aligned 3D-texture slicing: one pass, no shadows (Fig. 1 (3)).
    #[value(alias = "view")]
    ViewAligned,
    /// Half-angle slicing (Kniss 2002): 2N passes with shadows, N without.
    #[value(alias = "has")]
    HalfAngle,
    /// Multi-slice per pass (the paper's Algorithm 2).
    #[default]
    Mspp,
    /// Benchmark only: MSPP's fragments with no pass overhead, all slices in one light pass and
    /// one eye pass. Its shadows are wrong; its time bounds what saving passes can win.
    Floor,
    /// The light kept in a 3D texture on a grid that follows the light, built on the GPU and
    /// reused while only the camera moves; the eye draws view-aligned slices that read it.
    #[value(name = "light-volume", alias = "lv")]
    LightVolume,
}

impl Method {
    /// The methods a person picks from in the viewer (the floor is the bench's alone).
    pub const PICTURES: [Method; 4] = [
        Method::ViewAligned,
        Method::HalfAngle,
        Method::Mspp,
        Method::LightVolume,
    ];

    /// The name stats, CSV rows and charts give the method drawn with `variant` (MSPP's paper
    /// variant has its own).
    pub fn label(self, variant: MsppVariant) -> &'static str {
        match (self, variant) {
            (Method::Mspp, MsppVariant::Paper) => "mspp-paper",
            (m, _) => m.name(),
        }
    }

    /// Whether the method draws shadows: all but view-aligned slicing, whose slices face the
    /// eye and so cannot carry the light from slice to slice.
    pub fn draws_light(self) -> bool {
        self != Method::ViewAligned
    }

    /// Whether the method carries the light in light buffers from slice to slice (half-angle,
    /// MSPP, the floor): light passes, a light buffer, blurs between them. The light volume
    /// keeps its light in a 3D texture instead.
    pub fn slices_light(self) -> bool {
        self.draws_light() && self != Method::LightVolume
    }

    /// Whether the method draws several slices per pass (`RenderSettings::spp` applies).
    pub fn groups_slices(self) -> bool {
        matches!(self, Method::Mspp | Method::Floor)
    }

    /// Whether a frame draws what the picture needs beyond its slices' fragments: light blurs
    /// and termination masks. All but the bench's floor, which measures fragments alone (the one
    /// place its special case is decided; the plan asks this).
    pub fn draws_extras(self) -> bool {
        self != Method::Floor
    }
}

/// How MSPP carries light through a pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum MsppVariant {
    /// Running products in the light pass: an eye fragment reads one texel; 2 passes per group,
    /// or 1 where a group's eye pass shares a render pass with the next group's light pass.
    Prefix,
    /// Algorithm 2 as written: per-slice light buffers, an attenuation buffer and a fold pass;
    /// 3 passes per group, and slice j's eye fragment reads j + 1 texels.
    Paper,
}

/// Light reaching an eye sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum ShadowEstimator {
    /// The light buffer after the earlier slices, as the paper does.
    Plain,
    /// Also attenuate by half of the sample's own light segment (it sits in its middle).
    Midpoint,
}

/// Storage of the light buffers, as asked for; [`LightPrecision::format`] settles it for a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum LightPrecision {
    /// f32 where the adapter blends and filters it, else f16.
    Auto,
    #[value(alias = "8")]
    Unorm8,
    #[value(name = "f16", alias = "16", alias = "float16")]
    Float16,
    #[value(name = "f32", alias = "32", alias = "float32")]
    Float32,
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum EmptySpace {
    /// The visible bricks (8^3 voxels each).
    Bricks,
    /// One box around everything visible.
    #[value(alias = "box")]
    Bounds,
}

/// How a slice's sample stands for the slab of volume around it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum Integration {
    /// One sample at the slice, the slab it stands for (half a spacing either side, cut at the
    /// box) taken as uniform (the paper's, but for the cut).
    Point,
    /// The slab half a spacing either side of the slice, cut at the box, integrated exactly over
    /// the TF assuming the value runs linearly between its two ends (Engel, Kraus and Ertl 2001;
    /// 1D tables, Lum et al. 2004): two samples a fragment, no wood grain from thin features.
    #[value(alias = "pre")]
    Preintegrated,
}

/// The light-volume method's eye: both sample the kept light; N slices and N samples across the
/// box are equal work (the samples of a ray sit at the centres of equal segments of its part
/// inside the visible box and the cut, segments about the slices' spacing long).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum LightVolumeEye {
    /// View-aligned slices, composited by blending (early termination, brick skipping).
    Slices,
    /// A ray a pixel, front to back in one full-screen pass, stepping over empty bricks,
    /// ending where it is opaque.
    Rays,
}

/// How a frame keeps to the cut's clip planes. Both draw the same picture (an exact test either
/// way; the crop box always cuts the geometry, a box cut of a box); `Fragments` is kept to
/// measure what cutting the slice polygons saves (docs/results.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum CutBy {
    /// Slice polygons cut by the planes on the CPU: no fragment outside the kept region.
    Geometry,
    /// Whole polygons; fragments outside a plane are dropped by the shaders.
    Fragments,
}

/// Where local shading's gradient comes from. Both give the model's central differences
/// (the texture's are exact a voxel inside the box and the cut, where the shader takes them;
/// nearer, it takes the six samples).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, ValueEnum)]
pub enum Gradient {
    /// Six volume samples per shaded fragment.
    #[value(name = "fly", alias = "on-the-fly")]
    OnTheFly,
    /// One lookup of a precomputed RGBA f16 texture of central differences (8 bytes a voxel).
    Texture,
}

named_values! {
    Method => "method",
    MsppVariant => "MSPP variant",
    ShadowEstimator => "shadow estimator",
    LightPrecision => "light precision",
    EmptySpace => "empty-space skipping",
    Integration => "integration",
    CutBy => "cut mode",
    Gradient => "gradient",
    LightVolumeEye => "light-volume eye",
}

/// What one frame is asked to draw. Each field is one setting, defined here once: its flag and
/// help text (clap), its default (clap's `default_value_t`, which `Default` reads), its session
/// key (the field's name). The method's flag is the command line's (`--method` also names the
/// CPU ground truth, which is no setting of a frame); its default is `Method`'s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Args)]
#[serde(default, deny_unknown_fields)]
pub struct RenderSettings {
    #[arg(skip)]
    pub method: Method,
    /// Slice count; `auto`: where more slices stop paying (the smallest count within one 8-bit
    /// level RMS of its doubling, found by small probe renders, at most `nyquist`); `nyquist`: two
    /// slices per voxel crossed along the slicing axis.
    #[arg(long, default_value_t = SliceCount::Auto)]
    pub slices: SliceCount,
    /// MSPP slices per pass.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// MSPP variant: prefix (fastest) or paper (Algorithm 2 as written).
    #[arg(long = "mspp-variant", default_value_t = MsppVariant::Prefix)]
    pub variant: MsppVariant,
    /// midpoint | plain (the paper's).
    #[arg(long = "shadow-estimator", default_value_t = ShadowEstimator::Midpoint)]
    pub estimator: ShadowEstimator,
    /// Longest side of the light buffers in texels (default: one texel per voxel).
    #[arg(long)]
    pub light_res: Option<u32>,
    /// Light-volume method: its grid's texels across the light, along the longest side of the
    /// visible part's shadow (default: two texels per voxel, across and along the light).
    #[arg(long)]
    pub light_volume_res: Option<u32>,
    /// Light-volume method: march steps per texel along the light (each its midpoint sample).
    #[arg(long, default_value_t = 2)]
    pub light_volume_steps: u32,
    /// Light-volume method: its eye, rays (a pass a pixel, the faster at equal error: 1.25x on
    /// the CT at 800x600, 2.9x on the MRI at 128x128) or slices (view-aligned, blended; takes
    /// pre-integrated slabs).
    #[arg(long, default_value_t = LightVolumeEye::Rays)]
    pub light_volume_eye: LightVolumeEye,
    /// Light-buffer precision: auto (f32 where the GPU blends it, else f16), f16, unorm8, f32.
    #[arg(long, default_value_t = LightPrecision::Auto)]
    pub light_precision: LightPrecision,
    /// What slices are cut from: bricks (the 8^3-voxel bricks the TF shows) or bounds (one box
    /// around them); the same picture, bricks draw fewer fragments.
    #[arg(long, default_value_t = EmptySpace::Bricks)]
    pub empty_space: EmptySpace,
    /// Early ray termination, on | off: front-to-back frames stop shading pixels whose opacity
    /// reached 1 - 2^-10 (at most a quarter of an 8-bit level off).
    #[arg(long = "early-termination", value_name = "on|off", default_value = "on",
          value_parser = on_off, action = ArgAction::Set)]
    pub terminate: bool,
    /// How a slice stands for its slab: point (one sample, the paper's) or preintegrated (the
    /// slab integrated over the TF between its two ends; two samples, no wood grain).
    #[arg(long, default_value_t = Integration::Point)]
    pub integration: Integration,
    /// How the cut's clip planes are kept: geometry (slice polygons cut on the CPU) or fragments
    /// (whole polygons, fragments outside dropped); the same picture, kept to compare costs.
    #[arg(long, default_value_t = CutBy::Geometry)]
    pub cut_by: CutBy,
    /// Where --shading takes its gradients: fly (six volume samples a fragment) or texture (a
    /// precomputed texture of central differences, 8 bytes a voxel); the same picture.
    #[arg(long, default_value_t = Gradient::OnTheFly)]
    pub gradient: Gradient,
}

impl Default for RenderSettings {
    /// The flags' defaults: the settings of a command line that gives none.
    fn default() -> Self {
        static DEFAULT: OnceLock<RenderSettings> = OnceLock::new();
        *DEFAULT.get_or_init(|| {
            let cmd = RenderSettings::augment_args(clap::Command::new("defaults"));
            let m = cmd
                .try_get_matches_from(["defaults"])
                .expect("every setting has a default");
            RenderSettings::from_arg_matches(&m).expect("the defaults parse")
        })
    }
}

impl RenderSettings {
    /// Whether a frame is lit (has light passes and shadows): shadows asked for, by a method
    /// that draws light. The one rule: planning, frame setup, the distributed renderer, the
    /// viewer and the command line all ask this.
    pub fn lit(&self, shadows: bool) -> bool {
        shadows && self.method.draws_light()
    }

    /// The settings against the device, before anything is decided or drawn: the slice count,
    /// slices per pass, light precision and light-buffer size. Every bad setting is refused here
    /// and nowhere else; what passes is the checked settings frame setup, the plan and the
    /// renderer take.
    pub fn check(&self, caps: &DeviceCaps) -> Result<CheckedSettings> {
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
        if let Some(r) = self.light_volume_res {
            if r < 2 || r > caps.max_texture_3d {
                return Err(Error::Parse(format!(
                    "--light-volume-res {r}: the light volume's grid takes 2..={} texels across",
                    caps.max_texture_3d
                )));
            }
        }
        if !(1..=16).contains(&self.light_volume_steps) {
            return Err(Error::Parse(format!(
                "--light-volume-steps {}: 1 to 16 march steps per texel",
                self.light_volume_steps
            )));
        }
        Ok(CheckedSettings(*self))
    }

    /// `self` with every setting `given` says the command line gave taken from `flags`: a
    /// session's settings under the flags over them. A setting is named by its session key, which
    /// is its flag's clap id (the unit test `session_keys_are_clap_ids` holds them equal), so no
    /// setting is listed here.
    pub fn with_given(&self, flags: &RenderSettings, given: impl Fn(&str) -> bool) -> Self {
        crate::model::with_given(self, flags, given)
    }
}

/// Settings that passed [`RenderSettings::check`] against a device: the only form frame setup,
/// the plan and the renderer's frame take, so a frame is checked once and an unchecked setting
/// cannot reach the GPU. Read through `Deref`; made only by the check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckedSettings(RenderSettings);

impl std::ops::Deref for CheckedSettings {
    type Target = RenderSettings;
    fn deref(&self) -> &RenderSettings {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every setting's session key is its flag's clap id, which [`RenderSettings::with_given`]
    /// relies on; the method's flag lives with the command line under the id "method".
    #[test]
    fn session_keys_are_clap_ids() {
        let cmd = RenderSettings::augment_args(clap::Command::new("t"));
        let ids: Vec<String> = cmd
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .collect();
        let json = serde_json::to_value(RenderSettings::default()).unwrap();
        for key in json.as_object().unwrap().keys() {
            assert!(
                key == "method" || ids.contains(key),
                "{key} has no flag of that id: {ids:?}"
            );
        }
        assert_eq!(ids.len() + 1, json.as_object().unwrap().len());
    }

    /// Names read back as their values, aliases too, and in serde as in flags.
    #[test]
    fn names_round_trip() {
        for m in Method::all() {
            assert_eq!(m.name().parse::<Method>().unwrap(), *m);
            let j = serde_json::to_string(m).unwrap();
            assert_eq!(j, format!("\"{}\"", m.name()));
            assert_eq!(serde_json::from_str::<Method>(&j).unwrap(), *m);
        }
        assert_eq!(
            "f16".parse::<LightPrecision>().unwrap(),
            LightPrecision::Float16
        );
        assert_eq!(
            "16".parse::<LightPrecision>().unwrap(),
            LightPrecision::Float16
        );
        assert_eq!(Gradient::OnTheFly.name(), "fly");
        let e = "nope".parse::<Method>().unwrap_err().to_string();
        assert!(
            e.contains(
                "unknown method 'nope' (view-aligned, half-angle, mspp, floor, light-volume)"
            ),
            "{e}"
        );
    }

    /// The defaults are the flags' (as documented before the schema: MSPP, auto slices, m = 4,
    /// prefix, midpoint, early termination on).
    #[test]
    fn defaults() {
        let d = RenderSettings::default();
        assert_eq!(d.method, Method::Mspp);
        assert_eq!(d.slices, SliceCount::Auto);
        assert_eq!(d.spp, 4);
        assert_eq!(d.variant, MsppVariant::Prefix);
        assert_eq!(d.estimator, ShadowEstimator::Midpoint);
        assert_eq!(d.light_res, None);
        assert!(d.terminate);
        assert_eq!(d.gradient, Gradient::OnTheFly);
    }
}
