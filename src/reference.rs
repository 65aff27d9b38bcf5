//! CPU ground truth: the scene model's emission-absorption integral with single-scattered shadow, in float64.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::DVec3;
use rayon::prelude::*;

use crate::cut::Region;
use crate::scene::Scene;
use crate::transfer::TransferFunction;
use crate::volume::Volume;

/// Eye and light steps are this fraction of the smallest voxel side (the model asks for <= 1/4).
pub const STEP_FRACTION: f64 = 0.25;

/// An image in linear float RGB, row 0 at the top.
#[derive(Clone, Debug)]
pub struct FloatImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f64; 3]>,
}

impl FloatImage {
    /// `round(255 * clamp(pixel, 0, 1))`, the scene model's 8-bit conversion.
    pub fn to_rgb8(&self) -> image::RgbImage {
        let mut img = image::RgbImage::new(self.width, self.height);
        for (i, px) in img.pixels_mut().enumerate() {
            let c = self.rgb[i];
            *px = image::Rgb(c.map(crate::metrics::level));
        }
        img
    }
}

/// The volume, TF, box and kept region with the lookups both integrals need.
struct Field<'a> {
    vol: &'a Volume,
    tf: &'a TransferFunction,
    e: DVec3,
    /// Outside it nothing absorbs or emits, for the eye and for the light (the scene's cut).
    kept: Region,
}

impl Field<'_> {
    fn tex(&self, p: DVec3) -> [f64; 3] {
        [
            p.x / self.e.x + 0.5,
            p.y / self.e.y + 0.5,
            p.z / self.e.z + 0.5,
        ]
    }

    /// `(rgb, sigma)` at world point p.
    fn at(&self, p: DVec3) -> ([f64; 3], f64) {
        let s = self.tf.eval(self.vol.sample(self.tex(p)));
        (s.rgb, s.sigma())
    }

    /// Optical depth along the ray from p toward the light, over the part of it in the kept
    /// region (p itself may lie outside it: a table node beyond the cut).
    fn optical_depth(&self, p: DVec3, l: DVec3, h: f64) -> f64 {
        let Some((s0, s1)) = self.kept.ray(p, l) else {
            return 0.0;
        };
        let n = ((s1 - s0) / h).ceil().max(1.0) as usize;
        let step = (s1 - s0) / n as f64;
        (0..n)
            .map(|k| self.at(p + l * (s0 + (k as f64 + 0.5) * step)).1)
            .sum::<f64>()
            * step
    }
}

/// Light transmittance tabulated on the grid of voxel corners (n + 1 nodes per axis, so it
/// covers the whole box), interpolated trilinearly: as fine as the voxels, as the model allows.
struct LightTable {
    n: [usize; 3],
    t: Vec<f64>,
}

impl LightTable {
    fn new(f: &Field, l: DVec3, h: f64, job: &Job) -> Self {
        let n = f.vol.dims.map(|d| d as usize + 1);
        let t: Vec<f64> = (0..n[0] * n[1] * n[2])
            .into_par_iter()
            .map(|i| {
                if job.cancelled() {
                    return 0.0;
                }
                let (x, y, z) = (i % n[0], (i / n[0]) % n[1], i / (n[0] * n[1]));
                let tex = DVec3::new(
                    x as f64 / (n[0] - 1) as f64,
                    y as f64 / (n[1] - 1) as f64,
                    z as f64 / (n[2] - 1) as f64,
                );
                let p = (tex - 0.5) * f.e;
                (-f.optical_depth(p, l, h)).exp()
            })
            .collect();
        LightTable { n, t }
    }

    fn sample(&self, tex: [f64; 3]) -> f64 {
        let mut i0 = [0usize; 3];
        let mut fr = [0f64; 3];
        for a in 0..3 {
            let x = (tex[a] * (self.n[a] - 1) as f64).clamp(0.0, (self.n[a] - 1) as f64);
            i0[a] = (x.floor() as usize).min(self.n[a] - 2);
            fr[a] = x - i0[a] as f64;
        }
        let at = |x, y, z| self.t[x + self.n[0] * (y + self.n[1] * z)];
        let mut acc = 0.0;
        for c in 0..8 {
            let (dx, dy, dz) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
            let w = (if dx == 1 { fr[0] } else { 1.0 - fr[0] })
                * (if dy == 1 { fr[1] } else { 1.0 - fr[1] })
                * (if dz == 1 { fr[2] } else { 1.0 - fr[2] });
            acc += w * at(i0[0] + dx, i0[1] + dy, i0[2] + dz);
        }
        acc
    }
}

/// How a ground truth running elsewhere reports and is stopped: finished pixels are counted into
/// `done` (for a progress bar), and setting `cancel` ends the render early, without a picture.
#[derive(Clone, Copy, Debug, Default)]
pub struct Job<'a> {
    pub done: Option<&'a AtomicUsize>,
    pub cancel: Option<&'a AtomicBool>,
}

impl Job<'_> {
    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Renders the ground truth at `width x height`.
pub fn render(
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    width: u32,
    height: u32,
) -> FloatImage {
    render_job(vol, tf, scene, width, height, &Job::default()).expect("nothing cancels it")
}

/// [`render`] as a [`Job`]: None when it was cancelled.
pub fn render_job(
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    width: u32,
    height: u32,
    job: &Job,
) -> Option<FloatImage> {
    let e = DVec3::from_array(vol.extent());
    let f = Field {
        vol,
        tf,
        e,
        kept: scene.cut.region(e),
    };
    let h = vol.min_voxel_size() * STEP_FRACTION;
    let l = scene.light.dir();
    // A table of 2+ nodes per axis needs dims >= 1, which volumes guarantee.
    let table = scene.shadows.then(|| LightTable::new(&f, l, h, job));
    let cam = scene.camera;
    let eye = cam.eye();
    let a = scene.ambient;
    let bg = DVec3::from_array(scene.background);
    let rgb: Vec<[f64; 3]> = (0..width * height)
        .into_par_iter()
        .map(|i| {
            if job.cancelled() {
                return [0.0; 3];
            }
            let (x, y) = (i % width, i / width);
            let d = cam.ray_dir(x, y, width, height);
            let mut c = DVec3::ZERO;
            let mut te = 1.0f64;
            if let Some((s0, s1)) = f.kept.ray(eye, d) {
                let n = ((s1 - s0) / h).ceil().max(1.0) as usize;
                let step = (s1 - s0) / n as f64;
                for k in 0..n {
                    let p = eye + d * (s0 + (k as f64 + 0.5) * step);
                    let (col, sigma) = f.at(p);
                    if sigma <= 0.0 {
                        continue;
                    }
                    let alpha = 1.0 - (-sigma * step).exp();
                    let light = match &table {
                        Some(t) => a + (1.0 - a) * t.sample(f.tex(p)),
                        None => 1.0,
                    };
                    c += DVec3::from_array(col) * (light * alpha * te);
                    te *= 1.0 - alpha;
                    if te < 1e-7 {
                        break; // what is left cannot move an 8-bit level
                    }
                }
            }
            if let Some(p) = job.done {
                p.fetch_add(1, Ordering::Relaxed);
            }
            (c + bg * te).to_array()
        })
        .collect();
    (!job.cancelled()).then_some(FloatImage { width, height, rgb })
}
