//! Transfer function: control points `(v, r, g, b, alpha)`, JSON files, presets, and the baked table the GPU reads.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::cut::Cut;
use crate::error::{Error, Result};
use crate::volume::{Modality, Volume};

/// Thickness (world units) of the slab whose opacity a control point's alpha is (scene model).
pub const DREF: f64 = 1.0 / 256.0;
/// Alphas are capped here before becoming extinction, so a fully opaque TF stays finite.
pub const ALPHA_MAX: f64 = 0.999;
/// Entries of the baked table. The shader interpolates linearly between entries, so the table
/// differs from the exact piecewise-linear alpha only inside the few cells that hold a control
/// point, by at most |slope change| / (4 * 4095): far below an 8-bit level.
pub const LUT_SIZE: usize = 4096;

/// Piecewise-linear TF in normalised value, constant beyond the first and last point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransferFunction {
    pub points: Vec<[f64; 5]>,
}

/// Colour and extinction at one value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub rgb: [f64; 3],
    pub alpha: f64,
}

impl Sample {
    /// Extinction `sigma = -ln(1 - min(alpha, 0.999)) / dref` (per world unit).
    pub fn sigma(&self) -> f64 {
        -(1.0 - self.alpha.min(ALPHA_MAX)).ln() / DREF
    }
}

/// The integrals of extinction and of colour times extinction over value, for pre-integrated slabs
/// ([`TransferFunction::preintegration`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PreintTable {
    /// `(Y_r, Y_g, Y_b, S)` at `v = i / (LUT_SIZE - 1)`.
    pub entries: Vec<[f64; 4]>,
}

impl PreintTable {
    /// The integrals at value v, linear between entries (as the shader reads them).
    pub fn at(&self, v: f64) -> [f64; 4] {
        let x = v.clamp(0.0, 1.0) * (LUT_SIZE - 1) as f64;
        let i = (x.floor() as usize).min(LUT_SIZE - 2);
        let t = x - i as f64;
        let (a, b) = (self.entries[i], self.entries[i + 1]);
        std::array::from_fn(|c| a[c] + (b[c] - a[c]) * t)
    }

    /// A slab of length `len` over which the value runs linearly from `a` to `b`: its
    /// extinction-weighted colour and its optical depth. Where a and b are closer than a table
    /// step the difference of the integrals is all rounding: the TF at the mean value instead.
    pub fn slab(&self, tf: &TransferFunction, a: f64, b: f64, len: f64) -> ([f64; 3], f64) {
        if (b - a).abs() < PREINT_MIN_DV {
            let s = tf.eval(0.5 * (a + b));
            return (s.rgb, s.sigma() * len);
        }
        let (ia, ib) = (self.at(a), self.at(b));
        let d: [f64; 4] = std::array::from_fn(|c| ib[c] - ia[c]);
        let tau = (d[3] / (b - a) * len).max(0.0);
        let rgb = if d[3].abs() > 1e-12 {
            [d[0] / d[3], d[1] / d[3], d[2] / d[3]]
        } else {
            [0.0; 3]
        };
        (rgb, tau)
    }

    /// The table the shaders read (f32).
    pub fn bake(&self) -> Vec<[f32; 4]> {
        self.entries.iter().map(|e| e.map(|x| x as f32)).collect()
    }
}

/// Below this difference of the two values of a slab, the slab is taken at its mean value (a table
/// step: finer differences of f32 integrals are rounding).
pub const PREINT_MIN_DV: f64 = 1.0 / (LUT_SIZE - 1) as f64;

/// Named presets fitted to the shared data and the synthetic volumes.
pub const PRESETS: &[&str] = &[
    "synthetic",
    "ct-bone",
    "ct-skin",
    "mri",
    "gray",
    "opaque",
    "wash",
];

/// The HU range of the head CT the CT presets were drawn on (stored as HU + 1024, 0..4010): on
/// data that says nothing of its units they spread over its 0..1 as over this range.
pub const CT_REFERENCE_HU: (f64, f64) = (-1024.0, 2986.0);

/// The CT presets, values in Hounsfield units.
fn ct_preset_hu(name: &str) -> Option<Vec<[f64; 5]>> {
    Some(match name {
        // Bone from about 200 HU, brightening and denser to the densest cortical bone.
        "ct-bone" => vec![
            [-1024.0, 0.0, 0.0, 0.0, 0.0],
            [219.1, 0.9, 0.8, 0.7, 0.0],
            [459.7, 1.0, 0.93, 0.82, 0.12],
            [1382.0, 1.0, 1.0, 0.95, 0.35],
            [2986.0, 1.0, 1.0, 1.0, 0.5],
        ],
        // Soft tissue (HU -100..180) faint and reddish, bone opaque.
        "ct-skin" => vec![
            [-1024.0, 0.0, 0.0, 0.0, 0.0],
            [-181.9, 0.8, 0.5, 0.4, 0.0],
            [-41.55, 0.9, 0.6, 0.5, 0.015],
            [179.0, 0.9, 0.6, 0.5, 0.015],
            [419.6, 1.0, 0.95, 0.85, 0.2],
            [2986.0, 1.0, 1.0, 1.0, 0.5],
        ],
        _ => return None,
    })
}

impl TransferFunction {
    pub fn new(points: Vec<[f64; 5]>) -> Result<Self> {
        let tf = TransferFunction { points };
        tf.validate()?;
        Ok(tf)
    }

    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::TransferFunction(m));
        if self.points.is_empty() {
            return bad("needs at least one control point".into());
        }
        for (i, p) in self.points.iter().enumerate() {
            if p.iter().any(|x| !x.is_finite() || *x < 0.0 || *x > 1.0) {
                return bad(format!("point {i} {p:?}: every entry must lie in [0, 1]"));
            }
            if i > 0 && p[0] < self.points[i - 1][0] {
                return bad(format!("point {i}: values v must ascend"));
            }
        }
        Ok(())
    }

    /// A preset on data that says nothing of its units: the CT presets as drawn on the head CT
    /// ([`CT_REFERENCE_HU`] spread over 0..1); see [`TransferFunction::preset_for`].
    pub fn preset(name: &str) -> Result<Self> {
        if let Some(p) = ct_preset_hu(name) {
            return Self::from_physical(&p, CT_REFERENCE_HU);
        }
        let p: Vec<[f64; 5]> = match name {
            // The floor at 0.5 (grey, a narrow band), blob cores up to 1.0 (orange, dense).
            "synthetic" => vec![
                [0.0, 0.0, 0.0, 0.0, 0.0],
                [0.4, 0.9, 0.9, 0.88, 0.0],
                [0.5, 0.9, 0.9, 0.88, 0.3],
                [0.6, 1.0, 0.6, 0.25, 0.0],
                [1.0, 1.0, 0.5, 0.1, 0.25],
            ],
            // T1 MRI heads (u8): background below 0.1, tissue brighter with value.
            "mri" => vec![
                [0.0, 0.0, 0.0, 0.0, 0.0],
                [0.12, 0.7, 0.45, 0.35, 0.0],
                [0.25, 0.9, 0.7, 0.6, 0.04],
                [0.5, 1.0, 0.9, 0.8, 0.12],
                [1.0, 1.0, 1.0, 1.0, 0.3],
            ],
            "gray" => vec![[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0, 0.1]],
            // Anything above the noise floor is as opaque as the model allows.
            "opaque" => vec![
                [0.0, 1.0, 1.0, 1.0, 0.0],
                [0.01, 1.0, 1.0, 1.0, 1.0],
                [1.0, 1.0, 1.0, 1.0, 1.0],
            ],
            // A scalar layer's colour wash (a dose, PET): clear in its lowest tenth, then blue,
            // green, yellow and red with rising alpha, light enough to see the anatomy through.
            "wash" => vec![
                [0.0, 0.0, 0.0, 1.0, 0.0],
                [0.1, 0.0, 0.0, 1.0, 0.0],
                [0.3, 0.0, 0.6, 1.0, 0.01],
                [0.5, 0.0, 1.0, 0.2, 0.02],
                [0.75, 1.0, 1.0, 0.0, 0.04],
                [1.0, 1.0, 0.0, 0.0, 0.08],
            ],
            _ => return Err(Error::UnknownPreset(name.to_string(), PRESETS.join(", "))),
        };
        TransferFunction::new(p)
    }

    /// A preset for a volume: on Hounsfield units (a DICOM CT, or `--hu`) the CT presets place
    /// their points in HU over the volume's own range, so a CT stored as -2048..3071 and one
    /// stored as 0..4095 show the same bone; elsewhere as [`TransferFunction::preset`].
    pub fn preset_for(name: &str, vol: &Volume) -> Result<Self> {
        match ct_preset_hu(name) {
            Some(p) if vol.meta.hounsfield => Self::from_physical(&p, vol.range),
            _ => Self::preset(name),
        }
    }

    /// The TF a volume starts with: `arg` (a preset, placed by [`TransferFunction::preset_for`],
    /// or a JSON file), else its modality's preset.
    pub fn for_volume(arg: Option<&str>, vol: &Volume) -> Result<Self> {
        match arg {
            Some(a) if PRESETS.contains(&a) => Self::preset_for(a, vol),
            Some(a) => Self::from_arg(a),
            None => Self::preset_for(Self::default_name(vol.modality), vol),
        }
    }

    /// The preset name that suits a modality (MRI's where nothing says).
    pub fn default_name(modality: Modality) -> &'static str {
        match modality {
            Modality::Ct => "ct-bone",
            Modality::Synthetic => "synthetic",
            Modality::Mri | Modality::Unknown => "mri",
        }
    }

    /// Points whose values are physical (e.g. HU) placed on a volume mapping `lo..hi` to 0..1:
    /// the part outside 0..1 is cut there (the TF is constant outside its points, so what lies
    /// past the range is the TF at the cut).
    pub fn from_physical(points: &[[f64; 5]], (lo, hi): (f64, f64)) -> Result<Self> {
        let mapped: Vec<[f64; 5]> = points
            .iter()
            .map(|p| [(p[0] - lo) / (hi - lo), p[1], p[2], p[3], p[4]])
            .collect();
        let unclipped = TransferFunction { points: mapped };
        let mut out: Vec<[f64; 5]> = Vec::new();
        let at = |v: f64| {
            let s = unclipped.eval(v);
            [v, s.rgb[0], s.rgb[1], s.rgb[2], s.alpha]
        };
        if unclipped.points[0][0] < 0.0 {
            out.push(at(0.0));
        }
        out.extend(
            unclipped
                .points
                .iter()
                .filter(|p| (0.0..=1.0).contains(&p[0])),
        );
        if unclipped.points.last().unwrap()[0] > 1.0 {
            out.push(at(1.0));
        }
        if out.is_empty() {
            out.push(at(0.0));
        }
        TransferFunction::new(out)
    }

    /// The preset that suits a volume of this modality (MRI's where nothing says), on data
    /// that says nothing of its units.
    pub fn default_for(modality: Modality) -> Self {
        let preset = match modality {
            Modality::Ct => "ct-bone",
            Modality::Synthetic => "synthetic",
            Modality::Mri | Modality::Unknown => "mri",
        };
        Self::preset(preset).expect("presets are valid")
    }

    /// Whether a `--tf` argument names a TF file (else a preset, or nothing known).
    pub fn names_file(arg: &str) -> bool {
        let path = Path::new(arg);
        !PRESETS.contains(&arg) && (path.extension().is_some_and(|e| e == "json") || path.exists())
    }

    /// A preset name or a path to a JSON file `{"points": [[v, r, g, b, alpha], ...]}`.
    pub fn from_arg(arg: &str) -> Result<Self> {
        if PRESETS.contains(&arg) {
            return Self::preset(arg);
        }
        if Self::names_file(arg) {
            return Self::load(Path::new(arg));
        }
        Err(Error::UnknownPreset(arg.to_string(), PRESETS.join(", ")))
    }

    /// The points of a TF file (its cut, if any, is [`TfFile`]'s).
    pub fn load(path: &Path) -> Result<Self> {
        Ok(TfFile::read(path)?.tf)
    }

    pub fn from_json(s: &str) -> Result<Self> {
        let tf: TransferFunction =
            serde_json::from_str(s).map_err(|e| Error::TransferFunction(e.to_string()))?;
        tf.validate()?;
        Ok(tf)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a TF always serialises")
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.to_json()).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Exact evaluation: linear in each channel and in alpha between points.
    pub fn eval(&self, v: f64) -> Sample {
        let p = &self.points;
        let mk = |q: &[f64; 5]| Sample {
            rgb: [q[1], q[2], q[3]],
            alpha: q[4],
        };
        if v <= p[0][0] {
            return mk(&p[0]);
        }
        let last = p.len() - 1;
        if v >= p[last][0] {
            return mk(&p[last]);
        }
        let i = p.partition_point(|q| q[0] <= v); // p[i-1].v <= v < p[i].v
        let (a, b) = (&p[i - 1], &p[i]);
        let t = if b[0] > a[0] {
            (v - a[0]) / (b[0] - a[0])
        } else {
            1.0
        };
        let l = |k: usize| a[k] + (b[k] - a[k]) * t;
        Sample {
            rgb: [l(1), l(2), l(3)],
            alpha: l(4),
        }
    }

    /// The table the shaders read: `LUT_SIZE` RGBA entries at `v = i / (LUT_SIZE - 1)`.
    pub fn bake(&self) -> Vec<[f32; 4]> {
        (0..LUT_SIZE)
            .map(|i| {
                let s = self.eval(i as f64 / (LUT_SIZE - 1) as f64);
                [
                    s.rgb[0] as f32,
                    s.rgb[1] as f32,
                    s.rgb[2] as f32,
                    s.alpha as f32,
                ]
            })
            .collect()
    }

    /// The pre-integration table (Engel, Kraus and Ertl 2001, in the 1D form of Lum et al. 2004):
    /// `LUT_SIZE` entries at `v = i / (LUT_SIZE - 1)` of `(Y_r, Y_g, Y_b, S)`, where
    /// `S(v) = integral_0^v sigma(u) du` and `Y(v) = integral_0^v rgb(u) sigma(u) du` (sigma per
    /// world unit, as the scene model defines it from alpha). A slab over which the value runs
    /// linearly from a to b has optical depth `len * (S(b) - S(a)) / (b - a)` and the
    /// extinction-weighted colour `(Y(b) - Y(a)) / (S(b) - S(a))` ([`PreintTable::slab`]).
    /// Integrated in f64 with 5-point Gauss-Legendre between the table's entries and the TF's
    /// control points (the kinks of alpha).
    pub fn preintegration(&self) -> PreintTable {
        let n = LUT_SIZE;
        let h = 1.0 / (n - 1) as f64;
        // Gauss-Legendre nodes and weights on [-1, 1].
        const X: [f64; 5] = [
            0.0,
            -0.538_469_310_105_683,
            0.538_469_310_105_683,
            -0.906_179_845_938_664,
            0.906_179_845_938_664,
        ];
        const W: [f64; 5] = [
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
            0.236_926_885_056_189,
        ];
        let integrate = |a: f64, b: f64| {
            let (m, r) = (0.5 * (a + b), 0.5 * (b - a));
            let mut acc = [0.0f64; 4];
            for (x, w) in X.iter().zip(W) {
                let s = self.eval(m + r * x);
                let ws = w * r * s.sigma();
                for (a, c) in acc.iter_mut().zip(s.rgb) {
                    *a += ws * c;
                }
                acc[3] += ws;
            }
            acc
        };
        let mut entries = Vec::with_capacity(n);
        let mut sum = [0.0f64; 4];
        entries.push(sum);
        for i in 0..n - 1 {
            let (a, b) = (i as f64 * h, (i + 1) as f64 * h);
            let mut cuts = vec![a];
            cuts.extend(self.points.iter().map(|p| p[0]).filter(|&v| v > a && v < b));
            cuts.push(b);
            for w in cuts.windows(2) {
                let d = integrate(w[0], w[1]);
                for (s, d) in sum.iter_mut().zip(d) {
                    *s += d;
                }
            }
            entries.push(sum);
        }
        PreintTable { entries }
    }
}

/// A transfer function's file: its control points and, where the viewer saved one, the cut
/// beside them (`"cut"`). Read one way for every reader (the command line's `--tf`, the viewer's
/// "load TF", a page's fetched `tf=`): through the file store, so a page's mounted file reads as a
/// disk's; a bad cut is an error like bad points.
/// What a TF file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct TfFile {
    pub tf: TransferFunction,
    /// The cut the viewer saved beside the points; None where the file has none.
    pub cut: Option<Cut>,
}

impl TfFile {
    /// Reads `path` (the disk, or a file mounted in memory).
    pub fn read(path: &Path) -> Result<TfFile> {
        let text = crate::files::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text)
            .map_err(|e| Error::TransferFunction(format!("{}: {e}", path.display())))
    }

    /// The points and the cut of a TF file's text.
    pub fn from_json(text: &str) -> Result<TfFile> {
        let tf = TransferFunction::from_json(text)?;
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| Error::Parse(format!("cut: {e}")))?;
        let cut = match v.get("cut") {
            None => None,
            Some(c) => Some(
                serde_json::from_value(c.clone()).map_err(|e| Error::Parse(format!("cut: {e}")))?,
            ),
        };
        Ok(TfFile { tf, cut })
    }

    /// The file's text: the points, and the cut beside them where one is given and keeps less
    /// than the whole volume (a TF reader takes the points and leaves the cut).
    pub fn to_json(tf: &TransferFunction, cut: Option<&Cut>) -> String {
        let mut v = serde_json::to_value(tf).expect("a TF always serialises");
        if let Some(cut) = cut.filter(|c| !c.is_whole()) {
            v["cut"] = serde_json::to_value(cut).expect("a cut always serialises");
        }
        serde_json::to_string_pretty(&v).expect("a JSON value always prints")
    }
}
