//! Volumes in memory: normalised voxel values, spacing and the world box they fill (scene model, "Volume" and "World").

mod facts;
pub mod formats;
pub mod labels;
pub mod orient;
pub mod placement;
pub mod slab;
pub mod synthetic;

use crate::error::{Error, Result};

/// Most voxels a volume may have: 2^30 (4 GiB as f32) keeps every index in range and fails early
/// instead of exhausting memory on a typo in `--dims`.
pub const MAX_VOXELS: u64 = 1 << 30;

/// Storage type of a file's voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum VoxelType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl VoxelType {
    pub const ALL: [VoxelType; 10] = [
        VoxelType::U8,
        VoxelType::I8,
        VoxelType::U16,
        VoxelType::I16,
        VoxelType::U32,
        VoxelType::I32,
        VoxelType::U64,
        VoxelType::I64,
        VoxelType::F32,
        VoxelType::F64,
    ];

    pub fn bytes(self) -> usize {
        match self {
            VoxelType::U8 | VoxelType::I8 => 1,
            VoxelType::U16 | VoxelType::I16 => 2,
            VoxelType::U32 | VoxelType::I32 | VoxelType::F32 => 4,
            VoxelType::U64 | VoxelType::I64 | VoxelType::F64 => 8,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            VoxelType::U8 => "uint8",
            VoxelType::I8 => "int8",
            VoxelType::U16 => "uint16",
            VoxelType::I16 => "int16",
            VoxelType::U32 => "uint32",
            VoxelType::I32 => "int32",
            VoxelType::U64 => "uint64",
            VoxelType::I64 => "int64",
            VoxelType::F32 => "float32",
            VoxelType::F64 => "float64",
        }
    }

    /// Decodes packed voxels of this type (`bytes.len()` a multiple of [`VoxelType::bytes`]) into
    /// `out`, as `slope * v + intercept` (f64 arithmetic, then f32: 16-bit data and HU stay exact).
    pub fn decode_into(
        self,
        bytes: &[u8],
        big_endian: bool,
        (slope, intercept): (f64, f64),
        out: &mut Vec<f32>,
    ) {
        macro_rules! each {
            ($t:ty, $n:expr) => {
                out.extend(bytes.chunks_exact($n).map(|c| {
                    let a: [u8; $n] = c.try_into().expect("chunk of the type's size");
                    let v = if big_endian {
                        <$t>::from_be_bytes(a)
                    } else {
                        <$t>::from_le_bytes(a)
                    };
                    (v as f64 * slope + intercept) as f32
                }))
            };
        }
        match self {
            VoxelType::U8 => each!(u8, 1),
            VoxelType::I8 => each!(i8, 1),
            VoxelType::U16 => each!(u16, 2),
            VoxelType::I16 => each!(i16, 2),
            VoxelType::U32 => each!(u32, 4),
            VoxelType::I32 => each!(i32, 4),
            VoxelType::U64 => each!(u64, 8),
            VoxelType::I64 => each!(i64, 8),
            VoxelType::F32 => each!(f32, 4),
            VoxelType::F64 => each!(f64, 8),
        }
    }
}

impl std::str::FromStr for VoxelType {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let t = match s.to_ascii_lowercase().as_str() {
            "u8" | "uint8" => VoxelType::U8,
            "i8" | "int8" => VoxelType::I8,
            "u16" | "uint16" => VoxelType::U16,
            "i16" | "int16" => VoxelType::I16,
            "u32" | "uint32" => VoxelType::U32,
            "i32" | "int32" => VoxelType::I32,
            "u64" | "uint64" => VoxelType::U64,
            "i64" | "int64" => VoxelType::I64,
            "f32" | "float32" | "float" => VoxelType::F32,
            "f64" | "float64" | "double" => VoxelType::F64,
            _ => return Err(Error::UnknownType(s.to_string())),
        };
        Ok(t)
    }
}

/// What a file said about its volume beyond the voxels: shown by `mspp info` and the viewer;
/// voxels keep the file's index order (first axis fastest) unless `--orient anatomical` permutes
/// them by the directions (exactly, never resampled).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Meta {
    /// `raw`, `NRRD`, `MetaImage`, `NIfTI-1`, `NIfTI-2`, `DICOM`, `TIFF`, or empty (built in).
    pub format: String,
    /// The stored type as the file names it, e.g. `int16` (before rescaling).
    pub stored: String,
    /// How the voxels were stored: `none`, `gzip`, `JPEG 2000`, ...
    pub compression: String,
    /// Least and greatest stored value, and after the file's rescale (physical units).
    pub stored_range: Option<(f64, f64)>,
    pub physical_range: Option<(f64, f64)>,
    /// The file's rescale `physical = slope * stored + intercept`, where it has one.
    pub rescale: Option<(f64, f64)>,
    /// World directions of the index axes (unit vectors, rows) and the first voxel's position,
    /// where the file gives them; with the space they are in (e.g. `LPS`, `RAS`).
    pub directions: Option<[[f64; 3]; 3]>,
    pub origin: Option<[f64; 3]>,
    pub space: String,
    /// Physical values are Hounsfield units (a DICOM CT, or `--hu`).
    pub hounsfield: bool,
    /// What the physical values measure where the file says and it is not HU (an RT Dose
    /// grid's `Gy`); empty where it does not say.
    pub units: String,
    /// DICOM: the series shown, and how many others the folder holds.
    pub series: Option<String>,
    pub other_series: usize,
    /// Facts a person should hear once (a 4-D file's first volume, a dropped axis ...).
    pub notes: Vec<String>,
    /// A camera direction (azimuth, elevation, degrees) that shows what the volume is, where one
    /// is known: the viewer opens and resets there (the embedded head: its face, three-quarter).
    pub home: Option<(f64, f64)>,
    /// The file says its voxels are labels, not measurements: NIfTI's intent code 1002
    /// (NIFTI_INTENT_LABEL), or a 3D Slicer segmentation (`.seg.nrrd`, or a NRRD whose
    /// key/values name segments). A label layer reads its integers back exactly by loading
    /// with `range: Some((0.0, 16777216.0))` (`value * 2^24`: every integer below 2^24 is exact
    /// in f32). Defaults (as the two below) so that sessions saved before it still load.
    #[serde(default)]
    pub holds_labels: bool,
    /// The table a segmentation carries (Slicer's segments' names and colours by label value,
    /// alpha 1, shown); None where the file carries none.
    #[serde(default)]
    pub label_table: Option<labels::LabelTable>,
    /// What the file's patient coordinates are relative to, as a string two files' can be
    /// compared by: `DICOM frame <FrameOfReferenceUID>`, or the NIfTI code placement used, e.g.
    /// `NIfTI sform code 4 (MNI 152)`; None where the file does not say (NRRD, MetaImage, raw,
    /// TIFF, NIfTI with both codes 0).
    #[serde(default)]
    pub frame_of_reference: Option<String>,
}

/// What a volume's values measure, as far as its source says: it picks the default TF.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Modality {
    /// Computed tomography (X-ray attenuation).
    Ct,
    /// Magnetic resonance.
    Mri,
    /// One of the built-in synthetic volumes.
    Synthetic,
    /// Nothing says.
    Unknown,
}

/// A volume ready to render: values already normalised to `v = clamp((raw - lo)/(hi - lo), 0, 1)`
/// per voxel, so the GPU texture and the CPU ground truth interpolate the very same numbers.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Volume {
    pub name: String,
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    /// The storage type it came from; decides the GPU texture format (8 bits stay 8 bits).
    pub source_type: VoxelType,
    pub modality: Modality,
    /// The raw range `lo..hi` that maps to `0..1`.
    pub range: (f64, f64),
    /// Normalised values, x fastest: `index = x + nx*(y + ny*z)`. Not serialised: a web page's
    /// loader worker sends them apart, as a transferred buffer.
    #[serde(skip)]
    pub values: Vec<f32>,
    /// What its file said about it.
    pub meta: Meta,
    /// Which slab of a larger volume this is (None: the whole); `dims` are the slab's.
    pub part: Option<slab::Slab>,
}

/// Checks dims for zero and overflow; returns the voxel count.
pub fn check_dims(dims: [u32; 3]) -> Result<u64> {
    let [nx, ny, nz] = dims;
    if nx == 0 || ny == 0 || nz == 0 {
        return Err(Error::ZeroDims(nx, ny, nz));
    }
    // Saturating: three u32 can pass u64 (found by fuzzing), and a wrapped count would pass.
    let n = (nx as u64)
        .saturating_mul(ny as u64)
        .saturating_mul(nz as u64);
    if n > MAX_VOXELS {
        return Err(Error::HugeDims(nx, ny, nz, n, MAX_VOXELS));
    }
    Ok(n)
}

pub fn check_spacing(s: [f64; 3]) -> Result<()> {
    if s.iter().all(|v| v.is_finite() && *v > 0.0) {
        Ok(())
    } else {
        Err(Error::BadSpacing(s[0], s[1], s[2]))
    }
}

impl Volume {
    /// Builds a volume from already normalised values (synthetic volumes, tests).
    pub fn from_normalized(
        name: impl Into<String>,
        dims: [u32; 3],
        spacing: [f64; 3],
        values: Vec<f32>,
    ) -> Result<Self> {
        let n = check_dims(dims)?;
        check_spacing(spacing)?;
        assert_eq!(n as usize, values.len(), "values must match dims");
        let v = Volume {
            name: name.into(),
            dims,
            spacing,
            source_type: VoxelType::F32,
            modality: Modality::Unknown,
            range: (0.0, 1.0),
            values,
            meta: Meta::default(),
            part: None,
        };
        v.check_finite()?;
        Ok(v)
    }

    /// Builds a volume from raw voxel values (as f32, which holds u8 and u16 exactly),
    /// applying the scene model's default range rules unless `range` is given.
    pub fn from_raw(
        name: impl Into<String>,
        dims: [u32; 3],
        spacing: [f64; 3],
        source_type: VoxelType,
        raw: Vec<f32>,
        range: Option<(f64, f64)>,
    ) -> Result<Self> {
        let n = check_dims(dims)?;
        check_spacing(spacing)?;
        assert_eq!(n as usize, raw.len(), "values must match dims");
        let mut v = Volume {
            name: name.into(),
            dims,
            spacing,
            source_type,
            modality: Modality::Unknown,
            range: (0.0, 1.0),
            values: raw,
            meta: Meta::default(),
            part: None,
        };
        v.check_finite()?;
        let (lo, hi) = match range {
            Some(r) => r,
            None => match source_type {
                VoxelType::U8 => (0.0, 255.0),
                _ => {
                    let (mn, mx) = v
                        .values
                        .iter()
                        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
                    // A constant volume has no range of its own: map it to 0 rather than divide by 0.
                    if mx > mn {
                        (mn as f64, mx as f64)
                    } else {
                        (mn as f64, mn as f64 + 1.0)
                    }
                }
            },
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(Error::BadRange(lo, hi));
        }
        let scale = 1.0 / (hi - lo);
        for x in v.values.iter_mut() {
            *x = ((*x as f64 - lo) * scale).clamp(0.0, 1.0) as f32;
        }
        v.range = (lo, hi);
        Ok(v)
    }

    fn check_finite(&self) -> Result<()> {
        if let Some(i) = self.values.iter().position(|x| !x.is_finite()) {
            let [nx, ny, _] = self.dims;
            let (nx, ny) = (nx as usize, ny as usize);
            return Err(Error::NonFinite {
                index: i,
                x: (i % nx) as u32,
                y: ((i / nx) % ny) as u32,
                z: (i / (nx * ny)) as u32,
                value: self.values[i],
            });
        }
        Ok(())
    }

    /// Normalises the values again, as if by the default rule over physical extremes `(lo, hi)`
    /// (a slab normalised by its own extremes, given the whole volume's): 8-bit data on its own
    /// scale keeps 0..255, anything else maps lo..hi (lo..lo + 1 when constant) to 0..1.
    pub fn renormalize_from_physical(&mut self, (lo, hi): (f64, f64)) -> Result<()> {
        if self.source_type == VoxelType::U8 && self.range == (0.0, 255.0) {
            return Ok(());
        }
        let to = if hi > lo { (lo, hi) } else { (lo, lo + 1.0) };
        if !(to.0.is_finite() && to.1.is_finite()) {
            return Err(Error::BadRange(to.0, to.1));
        }
        if to == self.range {
            return Ok(());
        }
        let (a, b) = self.range;
        let scale = 1.0 / (to.1 - to.0);
        for v in self.values.iter_mut() {
            let raw = a + *v as f64 * (b - a);
            *v = ((raw - to.0) * scale).clamp(0.0, 1.0) as f32;
        }
        self.range = to;
        Ok(())
    }

    /// The whole volume's dims (a slab's are its own).
    pub fn whole_dims(&self) -> [u32; 3] {
        self.part.map_or(self.dims, |p| p.whole)
    }

    /// Slab k of K of this (whole) volume, cut in memory.
    pub fn slab(&self, k: u32, parts: u32) -> Result<Volume> {
        let s = slab::Slab::part(self.dims, k, parts)?;
        let values = slab::crop(self.values.clone(), self.dims, s.first, s.count)?;
        Ok(Volume {
            name: self.name.clone(),
            dims: s.dims(),
            spacing: self.spacing,
            source_type: self.source_type,
            modality: self.modality,
            range: self.range,
            values,
            meta: self.meta.clone(),
            part: Some(s),
        })
    }

    /// The world box is `[-e/2, e/2]`, longest side 1: the whole volume's box for a slab.
    pub fn extent(&self) -> [f64; 3] {
        let d = self.whole_dims();
        let p = [
            d[0] as f64 * self.spacing[0],
            d[1] as f64 * self.spacing[1],
            d[2] as f64 * self.spacing[2],
        ];
        let m = p[0].max(p[1]).max(p[2]);
        [p[0] / m, p[1] / m, p[2] / m]
    }

    /// World size of the smallest voxel side: the finest detail the data can hold.
    pub fn min_voxel_size(&self) -> f64 {
        let e = self.extent();
        (0..3)
            .map(|i| e[i] / self.dims[i] as f64)
            .fold(f64::MAX, f64::min)
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize, z: usize) -> f32 {
        let [nx, ny, _] = self.dims;
        self.values[x + nx as usize * (y + ny as usize * z)]
    }

    /// Trilinear sample at texture coordinate `t` in `[0,1]^3`, clamped to the edge voxels: what a
    /// GPU linear filter with clamp-to-edge does.
    pub fn sample(&self, t: [f64; 3]) -> f64 {
        let mut i0 = [0usize; 3];
        let mut i1 = [0usize; 3];
        let mut f = [0f64; 3];
        for a in 0..3 {
            let n = self.dims[a] as usize;
            let x = (t[a] * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
            // x >= 0: truncation is its floor, without a call into libm (the ground truth
            // samples billions of times).
            i0[a] = x as usize;
            let xf = i0[a] as f64;
            i1[a] = (i0[a] + 1).min(n - 1);
            f[a] = x - xf;
        }
        let c = |x: usize, y: usize, z: usize| self.at(x, y, z) as f64;
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let c00 = lerp(c(i0[0], i0[1], i0[2]), c(i1[0], i0[1], i0[2]), f[0]);
        let c10 = lerp(c(i0[0], i1[1], i0[2]), c(i1[0], i1[1], i0[2]), f[0]);
        let c01 = lerp(c(i0[0], i0[1], i1[2]), c(i1[0], i0[1], i1[2]), f[0]);
        let c11 = lerp(c(i0[0], i1[1], i1[2]), c(i1[0], i1[1], i1[2]), f[0]);
        lerp(lerp(c00, c10, f[1]), lerp(c01, c11, f[1]), f[2])
    }

    /// Averages `n x n x n` blocks (partial blocks at the far edges average what they have);
    /// spacing grows by `n` so the world box stays the same.
    pub fn downsample(&self, n: u32) -> Result<Volume> {
        if n == 0 {
            return Err(Error::BadDownsample(0));
        }
        if n == 1 {
            return Ok(self.clone());
        }
        let [nx, ny, nz] = self.dims;
        let d = [nx.div_ceil(n), ny.div_ceil(n), nz.div_ceil(n)];
        let mut out = vec![0f32; d[0] as usize * d[1] as usize * d[2] as usize];
        let n = n as usize;
        for z in 0..d[2] as usize {
            for y in 0..d[1] as usize {
                for x in 0..d[0] as usize {
                    let mut sum = 0f64;
                    let mut cnt = 0usize;
                    for zz in z * n..((z + 1) * n).min(nz as usize) {
                        for yy in y * n..((y + 1) * n).min(ny as usize) {
                            for xx in x * n..((x + 1) * n).min(nx as usize) {
                                sum += self.at(xx, yy, zz) as f64;
                                cnt += 1;
                            }
                        }
                    }
                    out[x + d[0] as usize * (y + d[1] as usize * z)] = (sum / cnt as f64) as f32;
                }
            }
        }
        // Spacing scales by the real block size along each axis so the box keeps its shape.
        let spacing = [
            self.spacing[0] * nx as f64 / d[0] as f64,
            self.spacing[1] * ny as f64 / d[1] as f64,
            self.spacing[2] * nz as f64 / d[2] as f64,
        ];
        Ok(Volume {
            name: self.name.clone(),
            dims: d,
            spacing,
            source_type: self.source_type,
            modality: self.modality,
            range: self.range,
            values: out,
            meta: self.meta.clone(),
            part: None,
        })
    }

    /// Mirrors the volume along one index axis (0 = x, 1 = y, 2 = z), e.g. to show a head upright.
    pub fn flip(&mut self, axis: usize) {
        let [nx, ny, nz] = self.dims.map(|d| d as usize);
        let old = self.values.clone();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let (sx, sy, sz) = match axis {
                        0 => (nx - 1 - x, y, z),
                        1 => (x, ny - 1 - y, z),
                        _ => (x, y, nz - 1 - z),
                    };
                    self.values[x + nx * (y + ny * z)] = old[sx + nx * (sy + ny * sz)];
                }
            }
        }
    }

    /// The volume with its index axes permuted and mirrored: new axis k is old axis
    /// `axes[k].0`, reversed where `axes[k].1` (exact, no resampling). The file's directions
    /// follow, so the anatomy stays true; a slab's part does not survive (whole volumes only).
    pub fn reoriented(&self, axes: [(usize, bool); 3]) -> Volume {
        let old = self.dims.map(|d| d as usize);
        let dims: [u32; 3] = axes.map(|(a, _)| self.dims[a]);
        let n = dims.map(|d| d as usize);
        let mut values = Vec::with_capacity(self.values.len());
        let mut src = [0usize; 3];
        for z in 0..n[2] {
            for y in 0..n[1] {
                for x in 0..n[0] {
                    for (k, c) in [x, y, z].into_iter().enumerate() {
                        let (a, flip) = axes[k];
                        src[a] = if flip { old[a] - 1 - c } else { c };
                    }
                    values.push(self.values[src[0] + old[0] * (src[1] + old[1] * src[2])]);
                }
            }
        }
        let mut meta = self.meta.clone();
        if let Some(d) = meta.directions {
            meta.directions = Some(axes.map(|(a, flip)| d[a].map(|c| if flip { -c } else { c })));
            // The first voxel moves to the far end of each mirrored axis.
            if let Some(o) = meta.origin.as_mut() {
                for &(a, _) in axes.iter().filter(|x| x.1) {
                    let far = (old[a] - 1) as f64 * self.spacing[a];
                    (0..3).for_each(|k| o[k] += far * d[a][k]);
                }
            }
        }
        Volume {
            name: self.name.clone(),
            dims,
            spacing: axes.map(|(a, _)| self.spacing[a]),
            source_type: self.source_type,
            modality: self.modality,
            range: self.range,
            values,
            meta,
            part: None,
        }
    }

    /// Histogram of normalised values in `bins` equal bins over [0, 1].
    pub fn histogram(&self, bins: usize) -> Vec<u64> {
        let mut h = vec![0u64; bins.max(1)];
        let (n, last) = (h.len() as f32, h.len() - 1);
        for &v in &self.values {
            h[((v * n) as usize).min(last)] += 1;
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session saved before the layers' fields (issue 30) still loads: they default.
    #[test]
    fn meta_without_the_layers_fields_still_loads() {
        let mut json = serde_json::to_value(Meta::default()).unwrap();
        let fields = json.as_object_mut().unwrap();
        for k in ["holds_labels", "label_table", "frame_of_reference"] {
            assert!(fields.remove(k).is_some(), "{k}");
        }
        let m: Meta = serde_json::from_value(json).unwrap();
        assert_eq!(m, Meta::default());
        let labelled = Meta {
            holds_labels: true,
            label_table: Some(labels::LabelTable::palette([0, 3, 9])),
            frame_of_reference: Some("DICOM frame 1.2.3".into()),
            ..Meta::default()
        };
        let back: Meta = serde_json::from_str(&serde_json::to_string(&labelled).unwrap()).unwrap();
        assert_eq!(back, labelled);
    }
}
