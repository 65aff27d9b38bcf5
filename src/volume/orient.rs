//! Where a volume's index axes point in the patient, and the one layout of a 2D slice on screen
//! (which voxel axis runs across and down, mirrored or not, and the edge labels) that the
//! `slice` command and the viewer's slice views both read.

use crate::error::{Error, Result};
use crate::volume::{Meta, Volume};

/// The patient axes in DICOM's LPS order: +x toward the patient's Left, +y Posterior, +z
/// Superior.
pub const LPS_LETTERS: [[char; 2]; 3] = [['R', 'L'], ['A', 'P'], ['I', 'S']];

/// One index axis's place in the patient: the LPS axis it runs along most (0 L-R, 1 A-P, 2 I-S)
/// and whether increasing index goes toward L, P or S (`true`) or R, A or I (`false`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PatientAxis {
    pub lps: usize,
    pub positive: bool,
}

impl PatientAxis {
    /// The letter of the side increasing index goes toward.
    pub fn toward(self) -> char {
        LPS_LETTERS[self.lps][self.positive as usize]
    }
    /// The letter of the side index 0 lies on.
    pub fn from(self) -> char {
        LPS_LETTERS[self.lps][!self.positive as usize]
    }
}

/// The anatomical meaning of a volume's three index axes, where its file gives directions in a
/// patient space: each index axis snapped to the nearest patient axis, the three distinct.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Anatomy {
    pub axes: [PatientAxis; 3],
}

/// Signs that take a space's coordinates to LPS, for the spaces files name; None where the
/// space is not a patient's (scanner coordinates, none given).
pub(crate) fn to_lps(meta: &Meta) -> Option<[f64; 3]> {
    let s = meta.space.to_ascii_lowercase();
    let s = s.split_whitespace().next().unwrap_or("");
    // ITK writes a MetaImage's TransformMatrix in LPS whatever AnatomicalOrientation says
    // (that names the voxel order, not the matrix's space).
    if meta.format == "MetaImage" {
        return (!s.is_empty()).then_some([1.0, 1.0, 1.0]);
    }
    match s {
        "lps" | "left-posterior-superior" => Some([1.0, 1.0, 1.0]),
        "ras" | "right-anterior-superior" => Some([-1.0, -1.0, 1.0]),
        "las" | "left-anterior-superior" => Some([1.0, -1.0, 1.0]),
        _ => None,
    }
}

impl Anatomy {
    /// The anatomy `meta` gives, or None where its file says nothing a patient could be read from.
    pub fn of(meta: &Meta) -> Option<Anatomy> {
        let d = meta.directions?;
        let sign = to_lps(meta)?;
        let mut axes = [PatientAxis {
            lps: 0,
            positive: true,
        }; 3];
        let mut used = [false; 3];
        for (i, row) in d.iter().enumerate() {
            let v: [f64; 3] = std::array::from_fn(|k| row[k] * sign[k]);
            let k = (0..3).max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))?;
            // Oblique rows tie; a degenerate or repeated axis means nothing anatomical.
            if used[k] || v[k].abs() < 1e-6 {
                return None;
            }
            used[k] = true;
            axes[i] = PatientAxis {
                lps: k,
                positive: v[k] > 0.0,
            };
        }
        Some(Anatomy { axes })
    }

    /// The index axis running along patient axis `lps`.
    pub fn index_axis(&self, lps: usize) -> usize {
        (0..3).find(|&i| self.axes[i].lps == lps).unwrap_or(lps)
    }

    /// The file's orientation as radiologists name it, e.g. `LPS` for an axial DICOM series:
    /// the side each index axis runs toward.
    pub fn code(&self) -> String {
        self.axes.iter().map(|a| a.toward()).collect()
    }

    /// Whether the index axes already run as [`Anatomy::display_axes`] puts them (toward the
    /// patient's Left, Superior, Anterior): the volume is shown as a radiologist expects.
    pub fn is_display(&self) -> bool {
        self.display_axes() == [(0, false), (1, false), (2, false)]
    }

    /// The signed permutation that shows this volume as a radiologist expects in the scene
    /// model's world (+Y up, the eye at az = 0 on +Z): new index axes toward the patient's
    /// Left, Superior and Anterior. Entry k: the old axis for new axis k, and whether it flips.
    pub fn display_axes(&self) -> [(usize, bool); 3] {
        // (LPS axis, the LPS sign the new axis runs toward): L = +x, S = +z, A = -y.
        let want = [(0usize, true), (2, true), (1, false)];
        want.map(|(lps, positive)| {
            let i = self.index_axis(lps);
            (i, self.axes[i].positive != positive)
        })
    }
}

/// Which slice a 2D view or `mspp slice` shows: across an index axis, or an anatomical plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SliceAxis {
    /// Perpendicular to index axis 0, 1 or 2.
    Index(usize),
    /// Perpendicular to inferior-superior (the index z axis where nothing is known).
    Axial,
    /// Perpendicular to anterior-posterior (index y where nothing is known).
    Coronal,
    /// Perpendicular to left-right (index x where nothing is known).
    Sagittal,
}

impl SliceAxis {
    pub const ANATOMICAL: [SliceAxis; 3] =
        [SliceAxis::Axial, SliceAxis::Coronal, SliceAxis::Sagittal];

    pub fn name(self) -> &'static str {
        match self {
            SliceAxis::Index(0) => "x",
            SliceAxis::Index(1) => "y",
            SliceAxis::Index(_) => "z",
            SliceAxis::Axial => "axial",
            SliceAxis::Coronal => "coronal",
            SliceAxis::Sagittal => "sagittal",
        }
    }

    /// The patient axis the plane is perpendicular to (LPS index), for anatomical planes.
    fn lps_normal(self) -> Option<usize> {
        match self {
            SliceAxis::Axial => Some(2),
            SliceAxis::Coronal => Some(1),
            SliceAxis::Sagittal => Some(0),
            SliceAxis::Index(_) => None,
        }
    }
}

impl std::str::FromStr for SliceAxis {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "x" => SliceAxis::Index(0),
            "y" => SliceAxis::Index(1),
            "z" => SliceAxis::Index(2),
            "axial" => SliceAxis::Axial,
            "coronal" => SliceAxis::Coronal,
            "sagittal" => SliceAxis::Sagittal,
            _ => {
                return Err(Error::Parse(format!(
                    "unknown slice axis '{s}' (x, y, z, axial, coronal, sagittal)"
                )))
            }
        })
    }
}

/// One in-plane direction of a slice image: the index axis it steps along and whether image
/// coordinates run against the index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageAxis {
    pub axis: usize,
    pub flip: bool,
}

/// How a slice lies on screen: the index axis across it (`normal`), the index axes along its
/// columns (`across`, left to right) and rows (`down`, top to bottom), and the letters at its
/// left, right, top and bottom edges where the anatomy is known.
#[derive(Clone, Debug, PartialEq)]
pub struct SliceLayout {
    pub axis: SliceAxis,
    pub normal: usize,
    pub across: ImageAxis,
    pub down: ImageAxis,
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    /// Left, right, top, bottom.
    pub labels: Option<[char; 4]>,
}

impl SliceLayout {
    /// The layout of `axis` for a volume of `dims` and `spacing` with `anatomy`. Anatomical planes
    /// follow radiological convention: axial seen from the feet (the patient's right on the
    /// left, anterior up), coronal seen from the front (right on the left, superior up),
    /// sagittal seen from the patient's left (anterior on the left, superior up). Without an
    /// anatomy they fall back to the index axes z, y, x; an index plane is shown as the 3D view
    /// sees it from that axis's positive side (z: +x right, +y up; y: +x right, +z down; x: -z
    /// right, +y up).
    pub fn new(
        axis: SliceAxis,
        dims: [u32; 3],
        spacing: [f64; 3],
        anatomy: Option<&Anatomy>,
    ) -> SliceLayout {
        // An index plane as the 3D view shows it from the axis's positive side (world +Y up,
        // the eye at azimuth 0 on +Z): z with +x right and +y up, y from above with +x right
        // and +z down, x with -z right and +y up.
        let index_layout = |n: usize| {
            let ((a, fa), (b, fb)) = match n {
                0 => ((2, true), (1, true)),
                1 => ((0, false), (2, false)),
                _ => ((0, false), (1, true)),
            };
            (
                n,
                ImageAxis { axis: a, flip: fa },
                ImageAxis { axis: b, flip: fb },
            )
        };
        let (normal, across, down, labels) = match (axis.lps_normal(), anatomy) {
            (Some(lps), Some(an)) => {
                // (LPS axis, the side the image coordinate runs toward) across and down.
                let (a, d) = match lps {
                    2 => ((0, true), (1, true)),  // axial: toward L, toward P
                    1 => ((0, true), (2, false)), // coronal: toward L, toward I
                    _ => ((1, true), (2, false)), // sagittal: toward P, toward I
                };
                let img = |(l, toward_positive): (usize, bool)| {
                    let i = an.index_axis(l);
                    ImageAxis {
                        axis: i,
                        flip: an.axes[i].positive != toward_positive,
                    }
                };
                let letter = |(l, toward_positive): (usize, bool), end: bool| {
                    LPS_LETTERS[l][(toward_positive == end) as usize]
                };
                (
                    an.index_axis(lps),
                    img(a),
                    img(d),
                    Some([
                        letter(a, false),
                        letter(a, true),
                        letter(d, false),
                        letter(d, true),
                    ]),
                )
            }
            (Some(lps), None) => {
                let (n, a, d) = index_layout(lps);
                (n, a, d, None)
            }
            (None, _) => {
                let SliceAxis::Index(n) = axis else {
                    unreachable!("anatomical planes have a normal")
                };
                let (n, a, d) = index_layout(n.min(2));
                (n, a, d, None)
            }
        };
        SliceLayout {
            axis,
            normal,
            across,
            down,
            dims,
            spacing,
            labels,
        }
    }

    /// The layout for `vol`, from what its file says of the patient.
    pub fn of(axis: SliceAxis, vol: &Volume) -> SliceLayout {
        SliceLayout::new(axis, vol.dims, vol.spacing, Anatomy::of(&vol.meta).as_ref())
    }

    /// Slices along the normal.
    pub fn count(&self) -> u32 {
        self.dims[self.normal]
    }

    /// Image width and height in voxels.
    pub fn size(&self) -> (u32, u32) {
        (self.dims[self.across.axis], self.dims[self.down.axis])
    }

    /// Physical width over height of one image pixel (its voxel's sides).
    pub fn pixel_aspect(&self) -> f64 {
        self.spacing[self.across.axis] / self.spacing[self.down.axis]
    }

    /// The voxel behind image pixel (col, row) of slice `index`.
    pub fn voxel(&self, index: u32, col: u32, row: u32) -> [u32; 3] {
        let mut v = [0u32; 3];
        v[self.normal] = index;
        let put = |v: &mut [u32; 3], a: ImageAxis, c: u32| {
            v[a.axis] = if a.flip { self.dims[a.axis] - 1 - c } else { c };
        };
        put(&mut v, self.across, col);
        put(&mut v, self.down, row);
        v
    }

    /// Image pixel (col, row) of a voxel, and the slice index it lies on: the inverse of
    /// [`SliceLayout::voxel`] (the crosshair of the linked views).
    pub fn pixel(&self, voxel: [u32; 3]) -> (u32, u32, u32) {
        let get = |a: ImageAxis| {
            let c = voxel[a.axis].min(self.dims[a.axis] - 1);
            if a.flip {
                self.dims[a.axis] - 1 - c
            } else {
                c
            }
        };
        (get(self.across), get(self.down), voxel[self.normal])
    }

    /// The normalised values of slice `index`, row by row from the top: one value a voxel.
    pub fn values(&self, vol: &Volume, index: u32) -> Result<Vec<f32>> {
        if index >= self.count() {
            return Err(Error::Parse(format!(
                "slice index {index} is out of range: the {} axis has {} slices (0..={})",
                self.axis.name(),
                self.count(),
                self.count() - 1
            )));
        }
        let (w, h) = self.size();
        let mut out = Vec::with_capacity(w as usize * h as usize);
        for row in 0..h {
            for col in 0..w {
                let [x, y, z] = self.voxel(index, col, row);
                out.push(vol.at(x as usize, y as usize, z as usize));
            }
        }
        Ok(out)
    }
}

/// A grey window in physical units (HU for a CT): values at `lo` or below black, at `hi` or
/// above white, linear between.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub lo: f64,
    pub hi: f64,
}

impl Window {
    /// CT presets (width, level in HU) as radiology uses them.
    pub const PRESETS: [(&'static str, f64, f64); 3] = [
        ("bone", 2000.0, 500.0),
        ("brain", 80.0, 40.0),
        ("lung", 1500.0, -600.0),
    ];

    pub fn new(lo: f64, hi: f64) -> Result<Window> {
        if lo.is_finite() && hi.is_finite() && lo < hi {
            Ok(Window { lo, hi })
        } else {
            Err(Error::Parse(format!(
                "window {lo},{hi}: need finite LO < HI (physical units)"
            )))
        }
    }

    pub fn from_width_level(width: f64, level: f64) -> Result<Window> {
        Window::new(level - width / 2.0, level + width / 2.0)
    }

    /// A named preset (its values in HU), or None.
    pub fn preset(name: &str) -> Option<Window> {
        Window::PRESETS
            .iter()
            .find(|p| p.0 == name)
            .map(|&(_, w, l)| Window {
                lo: l - w / 2.0,
                hi: l + w / 2.0,
            })
    }

    /// The volume's whole physical range: its values as loaded, 0..255.
    pub fn full(vol: &Volume) -> Window {
        Window {
            lo: vol.range.0,
            hi: vol.range.1,
        }
    }

    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
    pub fn level(&self) -> f64 {
        (self.lo + self.hi) / 2.0
    }

    /// The 8-bit grey of a normalised value of `vol` (whose range gives its physical value):
    /// `round(255 (p - lo) / (hi - lo))`, clamped.
    pub fn grey(&self, vol: &Volume, v: f32) -> u8 {
        let (a, b) = vol.range;
        let p = a + v as f64 * (b - a);
        (255.0 * (p - self.lo) / (self.hi - self.lo))
            .round()
            .clamp(0.0, 255.0) as u8
    }

    /// The window as an affine map of normalised values to 0..1 grey: `grey = v * scale + offset`
    /// (what the GPU slice views apply).
    pub fn affine(&self, vol: &Volume) -> (f64, f64) {
        let (a, b) = vol.range;
        let scale = (b - a) / (self.hi - self.lo);
        (scale, (a - self.lo) / (self.hi - self.lo))
    }
}
