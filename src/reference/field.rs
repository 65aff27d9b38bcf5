//! The volume under its TF within the cut, as the ground truth reads it: extinction and colour at
//! a world point, optical depth along a segment, and which bricks the TF leaves clear (skipped
//! without sampling: there the extinction is exactly zero, so the integrals do not change).

use glam::DVec3;

use crate::model::cut::{Cut, Region};
use crate::model::layers::{Emission, Layer, LayerSampler};
use crate::model::transfer::TransferFunction;
use crate::volume::Volume;

/// Sample cells per brick side of the clear-brick map: small enough to follow a skull's shell,
/// large enough that the map is a few thousand flags.
const CLEAR_BRICK: usize = 8;

/// The volume, TF, box and kept region with the lookups every integral of the truth needs.
pub struct Field<'a> {
    pub vol: &'a Volume,
    pub tf: &'a TransferFunction,
    /// The box is `[-e/2, e/2]`.
    pub e: DVec3,
    /// Outside it nothing absorbs or emits, for the eye and for the light (the scene's cut).
    pub kept: Region,
    clear: ClearBricks,
    /// The scene's layers over the base (scene model, "Layers"): the sum every integral takes.
    pub layers: Vec<LayerSampler<'a>>,
    /// Where a layer is left uncut, `kept` is the whole box and this the scene's cut, which
    /// the base and the cut layers test sample by sample.
    pub cut_test: Option<Region>,
}

impl<'a> Field<'a> {
    pub fn new(vol: &'a Volume, tf: &'a TransferFunction, cut: &Cut) -> Self {
        Self::with_layers(vol, tf, &[], cut)
    }

    /// The base and its layers, each drawn where the cut keeps it.
    pub fn with_layers(
        vol: &'a Volume,
        tf: &'a TransferFunction,
        layers: &'a [Layer],
        cut: &Cut,
    ) -> Self {
        let e = DVec3::from_array(vol.extent());
        let layers: Vec<LayerSampler> = layers
            .iter()
            .filter(|l| l.opacity() > 0.0)
            .map(Layer::sampler)
            .collect();
        let region = cut.region(e);
        let uncut = !region.is_whole() && layers.iter().any(|l| !l.layer.spec.cut);
        let (kept, cut_test) = match uncut {
            true => (Region::whole(e), Some(region)),
            false => (region, None),
        };
        Field {
            vol,
            tf,
            e,
            kept,
            clear: ClearBricks::new(vol, tf),
            layers,
            cut_test,
        }
    }

    /// Whether the scene's cut keeps p for a part the cut applies to (`cut`: the base, a cut
    /// layer), p inside `kept`.
    pub fn keeps(&self, p: DVec3, cut: bool) -> bool {
        !cut || self.cut_test.as_ref().is_none_or(|r| r.contains(p))
    }

    /// The world size of the smallest voxel side of the base and of every layer drawn (the
    /// model's step rule: steps of at most a quarter of it).
    pub fn min_voxel_size(&self) -> f64 {
        self.layers
            .iter()
            .map(|l| l.layer.min_voxel_size())
            .fold(self.vol.min_voxel_size(), f64::min)
    }

    /// The base's part of the sum at p: `(sigma rgb, sigma)`.
    pub fn base_at(&self, p: DVec3) -> Emission {
        if !self.keeps(p, true) {
            return ([0.0; 3], 0.0);
        }
        let t = self.tex(p);
        if self.clear.is_clear(self.vol, t) {
            return ([0.0; 3], 0.0);
        }
        let s = self.tf.eval(self.vol.sample(t));
        let sigma = s.sigma();
        (s.rgb.map(|c| c * sigma), sigma)
    }

    /// Texture coordinate of world point p (`t = p / e + 0.5`).
    pub fn tex(&self, p: DVec3) -> [f64; 3] {
        [
            p.x / self.e.x + 0.5,
            p.y / self.e.y + 0.5,
            p.z / self.e.z + 0.5,
        ]
    }

    /// `(rgb, sigma)` at world point p, inside the kept region (the caller's care).
    /// With layers, the scene's sum: `sigma = sum sigma_l`, `rgb = sum sigma_l rgb_l / sigma`.
    pub fn at(&self, p: DVec3) -> ([f64; 3], f64) {
        if self.layers.is_empty() {
            let t = self.tex(p);
            if self.clear.is_clear(self.vol, t) {
                return ([0.0; 3], 0.0);
            }
            let s = self.tf.eval(self.vol.sample(t));
            return (s.rgb, s.sigma());
        }
        let (mut c, mut sigma) = self.base_at(p);
        for l in self
            .layers
            .iter()
            .filter(|l| self.keeps(p, l.layer.spec.cut))
        {
            let (lc, ls) = l.at(p);
            (0..3).for_each(|k| c[k] += lc[k]);
            sigma += ls;
        }
        if sigma <= 0.0 {
            return ([0.0; 3], 0.0);
        }
        (c.map(|x| x / sigma), sigma)
    }

    /// Extinction at world point p, inside the kept region (the caller's care): the TF's
    /// alpha alone, as [`TransferFunction::eval`] computes it, and no logarithm where it is 0.
    pub fn sigma(&self, p: DVec3) -> f64 {
        let layers: f64 = self
            .layers
            .iter()
            .filter(|l| self.keeps(p, l.layer.spec.cut))
            .map(|l| l.at(p).1)
            .sum();
        match self.keeps(p, true) {
            true => layers + self.base_sigma(p),
            false => layers,
        }
    }

    /// The base's extinction at p.
    fn base_sigma(&self, p: DVec3) -> f64 {
        let t = self.tex(p);
        if self.clear.is_clear(self.vol, t) {
            return 0.0;
        }
        let alpha = alpha_at(&self.tf.points, self.vol.sample(t));
        if alpha <= 0.0 {
            return 0.0;
        }
        crate::model::transfer::Sample {
            rgb: [0.0; 3],
            alpha,
        }
        .sigma()
    }

    /// The largest extinction any sample can take (world units): the TF's alpha over the range
    /// of the volume's values, at its ends and at the TF's points within it.
    pub fn sigma_max(&self) -> f64 {
        let layers: f64 = self.layers.iter().map(|l| l.sigma_max()).sum();
        layers + self.sigma_max_within(self.vol.values.iter().copied())
    }

    /// The largest extinction where matter meets a face of the kept region, where light can
    /// enter it through a discontinuity (world units): over the range of the volume's outermost
    /// voxels' values, as [`Field::sigma_max`] (a face's samples blend its voxels). None under a
    /// cut, whose faces may pass through any matter (take [`Field::sigma_max`]).
    pub fn sigma_max_at_faces(&self) -> Option<f64> {
        // A layer's box may end anywhere inside the base's: its faces are not the base's.
        if !self.kept.is_whole() || !self.layers.is_empty() {
            return None;
        }
        let [nx, ny, nz] = self.vol.dims.map(|d| d as usize);
        // Whole x rows on the y and z faces, the two ends of every other row.
        let faces = (0..nz).flat_map(move |z| {
            (0..ny).flat_map(move |y| {
                let whole = y == 0 || z == 0 || y + 1 == ny || z + 1 == nz;
                let xs = if whole { 0..nx } else { 0..0 };
                xs.chain([0, nx - 1]).map(move |x| (x, y, z))
            })
        });
        Some(self.sigma_max_within(faces.map(|(x, y, z)| self.vol.at(x, y, z))))
    }

    /// The TF's largest extinction over the range of `values`.
    fn sigma_max_within(&self, values: impl Iterator<Item = f32>) -> f64 {
        let (lo, hi) = values.fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (lo, hi) = (lo as f64, hi as f64);
        let alpha = self
            .tf
            .points
            .iter()
            .filter(|p| p[0] >= lo && p[0] <= hi)
            .map(|p| p[4])
            .chain([alpha_at(&self.tf.points, lo), alpha_at(&self.tf.points, hi)])
            .fold(0.0f64, f64::max);
        crate::model::transfer::Sample {
            rgb: [0.0; 3],
            alpha,
        }
        .sigma()
    }

    /// Optical depth along `o + s dir` for `s` in `[0, len]`, over the part of it in the kept
    /// region, by the midpoint rule in steps of at most `h`.
    pub fn optical_depth(&self, o: DVec3, dir: DVec3, len: f64, h: f64) -> f64 {
        if len <= 0.0 {
            return 0.0;
        }
        let Some((s0, s1)) = self.kept.ray(o, dir) else {
            return 0.0;
        };
        let (s0, s1) = (s0.max(0.0), s1.min(len));
        if s1 <= s0 {
            return 0.0;
        }
        let n = ((s1 - s0) / h).ceil().max(1.0) as usize;
        let step = (s1 - s0) / n as f64;
        (0..n)
            .map(|k| self.sigma(o + dir * (s0 + (k as f64 + 0.5) * step)))
            .sum::<f64>()
            * step
    }
}

/// The TF's alpha at v, the arithmetic of [`TransferFunction::eval`] without the colours.
fn alpha_at(p: &[[f64; 5]], v: f64) -> f64 {
    let last = p.len() - 1;
    if v <= p[0][0] {
        return p[0][4];
    }
    if v >= p[last][0] {
        return p[last][4];
    }
    let i = p.partition_point(|q| q[0] <= v);
    let (a, b) = (&p[i - 1], &p[i]);
    let t = if b[0] > a[0] {
        (v - a[0]) / (b[0] - a[0])
    } else {
        1.0
    };
    a[4] + (b[4] - a[4]) * t
}

/// Bricks of trilinear sample cells in which the TF's alpha is zero for every value the cell's
/// samples can take: a sample there has extinction exactly 0.
struct ClearBricks {
    grid: [usize; 3],
    clear: Vec<bool>,
}

impl ClearBricks {
    fn new(vol: &Volume, tf: &TransferFunction) -> Self {
        let n = vol.dims.map(|d| d as usize);
        let grid = n.map(|d| d.div_ceil(CLEAR_BRICK));
        let mut clear = Vec::with_capacity(grid[0] * grid[1] * grid[2]);
        for bz in 0..grid[2] {
            for by in 0..grid[1] {
                for bx in 0..grid[0] {
                    // A sample whose lower voxel is i reads voxels i and i + 1 (clamped): a
                    // brick of lower voxels [b B, (b + 1) B) reads b B ..= (b + 1) B.
                    let span = |b: usize, a: usize| {
                        b * CLEAR_BRICK..=((b + 1) * CLEAR_BRICK).min(n[a] - 1)
                    };
                    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
                    for z in span(bz, 2) {
                        for y in span(by, 1) {
                            for x in span(bx, 0) {
                                let v = vol.at(x, y, z);
                                lo = lo.min(v);
                                hi = hi.max(v);
                            }
                        }
                    }
                    clear.push(transparent(tf, lo as f64, hi as f64));
                }
            }
        }
        ClearBricks { grid, clear }
    }

    /// Whether the trilinear sample at texture coordinate t lies in a clear brick (the lower
    /// voxel found as [`Volume::sample`] finds it).
    fn is_clear(&self, vol: &Volume, t: [f64; 3]) -> bool {
        let mut b = [0usize; 3];
        for a in 0..3 {
            let n = vol.dims[a] as usize;
            let x = (t[a] * n as f64 - 0.5).clamp(0.0, (n - 1) as f64);
            b[a] = x as usize / CLEAR_BRICK;
        }
        self.clear[b[0] + self.grid[0] * (b[1] + self.grid[1] * b[2])]
    }
}

/// Whether alpha is zero over all of `[lo, hi]`: piecewise linear and never negative, it is
/// greatest at the ends or at a control point between them.
fn transparent(tf: &TransferFunction, lo: f64, hi: f64) -> bool {
    tf.eval(lo).alpha <= 0.0
        && tf.eval(hi).alpha <= 0.0
        && !tf
            .points
            .iter()
            .any(|p| p[0] >= lo && p[0] <= hi && p[4] > 0.0)
}
