//! CPU ground truth: the scene model's emission-absorption integral with single-scattered light
//! (hard or soft shadows, local shading, the cut), in float64. `field` reads the volume under
//! its TF within the cut, `light` solves the light once for the whole volume, `shading` gives
//! each sample its received light; here the eye rays integrate them.

mod field;
pub mod light;
pub mod shading;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use glam::DVec3;
use rayon::prelude::*;

pub use field::Field;
use light::LightField;
use shading::Shading;

use crate::model::layers::Layer;
use crate::model::scene::CheckedScene;
use crate::model::transfer::TransferFunction;
use crate::volume::Volume;

/// Eye steps are this fraction of the smallest voxel side (the model asks for <= 1/4).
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
            *px = image::Rgb(c.map(crate::model::image::level));
        }
        img
    }
}

/// The truth's revision: caches of its pictures (`bench::cached_truth`) carry it in their key,
/// so a change to what it draws is never answered from an older build's cache. Raise it with
/// any change to the pictures. 4: soft shadows' finer steps and faces (issue 21).
pub const REVISION: u32 = 4;

/// How finely the light is solved, in units of the smallest voxel side: the spacing of the
/// grid's nodes across the light and the step along it (soft shadows make both finer where the
/// matter is dense, down to a quarter: see [`light::SOFT_DEPTH_ACROSS`],
/// [`light::SOFT_DEPTH_AT_FACE`], [`light::SOFT_DEPTH_STEP`]), and how many steps apart its
/// planes are stored. Halving the spacing and the steps moves no pixel of the 8-bit truth by
/// more than one level, with hard shadows and with soft ones, on the blobs (their floor meets
/// the box's sides: light enters dense matter through a sharp face) and the halved MRI head
/// (tests/reference.rs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fineness {
    pub across: f64,
    pub step: f64,
    pub steps_per_plane: u32,
}

impl Default for Fineness {
    fn default() -> Self {
        Fineness {
            across: 1.0,
            step: 0.25,
            steps_per_plane: 4,
        }
    }
}

impl Fineness {
    /// Half the spacing across and half the step (planes as many steps apart, so half as far).
    pub fn halved(self) -> Self {
        Fineness {
            across: self.across / 2.0,
            step: self.step / 2.0,
            ..self
        }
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

/// Renders the ground truth at `width x height`, of a scene that passed the model's check (the
/// one every renderer's scene passes).
pub fn render(
    vol: &Volume,
    tf: &TransferFunction,
    scene: &CheckedScene,
    width: u32,
    height: u32,
) -> FloatImage {
    render_job(vol, tf, scene, width, height, &Job::default()).expect("nothing cancels it")
}

/// [`render`] as a [`Job`]: None when it was cancelled.
pub fn render_job(
    vol: &Volume,
    tf: &TransferFunction,
    scene: &CheckedScene,
    width: u32,
    height: u32,
    job: &Job,
) -> Option<FloatImage> {
    render_with(vol, tf, scene, width, height, Fineness::default(), job)
}

/// [`render_job`] with the light solved at `fine`ness (the convergence tests halve it).
pub fn render_with(
    vol: &Volume,
    tf: &TransferFunction,
    scene: &CheckedScene,
    width: u32,
    height: u32,
    fine: Fineness,
    job: &Job,
) -> Option<FloatImage> {
    render_layers(vol, tf, &[], scene, (width, height), fine, job)
}

/// The truth of a scene with layers over its base: one sum for the eye and the light, steps of
/// at most a quarter of the smallest voxel side of the base and of every layer drawn.
pub fn render_layers(
    vol: &Volume,
    tf: &TransferFunction,
    layers: &[Layer],
    scene: &CheckedScene,
    (width, height): (u32, u32),
    fine: Fineness,
    job: &Job,
) -> Option<FloatImage> {
    let field = Field::with_layers(vol, tf, layers, &scene.cut);
    let light = match scene.shadows {
        true => Some(LightField::new(
            &field,
            scene.light.dir(),
            scene.soft_shadows,
            fine,
            job,
        )?),
        false => None,
    };
    let eye = Eye {
        field: &field,
        light: light.as_ref(),
        shading: Shading {
            ambient: scene.ambient,
            amount: scene.shading,
            l: scene.light.dir(),
            voxel: vol.min_voxel_size(),
        },
        from: scene.camera.eye(),
        h: field.min_voxel_size() * STEP_FRACTION,
        background: DVec3::from_array(scene.background),
    };
    let cam = scene.camera;
    let rows: Vec<Vec<[f64; 3]>> = (0..height)
        .into_par_iter()
        .map(|y| {
            if job.cancelled() {
                return Vec::new();
            }
            let row = (0..width)
                .map(|x| eye.ray(cam.ray_dir(x, y, width, height)))
                .collect();
            if let Some(p) = job.done {
                p.fetch_add(width as usize, Ordering::Relaxed);
            }
            row
        })
        .collect();
    if job.cancelled() {
        return None;
    }
    Some(FloatImage {
        width,
        height,
        rgb: rows.into_iter().flatten().collect(),
    })
}

/// What an eye ray integrates: the field, the light reaching each sample, its shading.
struct Eye<'a> {
    field: &'a Field<'a>,
    light: Option<&'a LightField<'a>>,
    shading: Shading,
    from: DVec3,
    h: f64,
    background: DVec3,
}

impl Eye<'_> {
    /// With layers and local shading, each part shades by its own gradient (scene model):
    /// `sum_l (rgb_l L_l + Hs_l) sigma_l / sigma`.
    fn shaded_layers(&self, p: DVec3, d: DVec3, i: f64, sigma: f64) -> DVec3 {
        let f = self.field;
        let mut sum = DVec3::ZERO;
        let (c, s) = f.base_at(p);
        if s > 0.0 {
            let (l, hs) = self.shading.at(f, p, d, i);
            sum += DVec3::from_array(c) * l + DVec3::splat(hs * s);
        }
        for (k, layer) in f.layers.iter().enumerate() {
            if !f.keeps(p, layer.layer.spec.cut) {
                continue;
            }
            let (c, s) = layer.at(p);
            if s > 0.0 {
                let g = shading::layer_gradient(f, k, p);
                let voxel = layer.layer.min_voxel_size();
                let (l, hs) = self.shading.by_gradient(g, voxel, d, i);
                sum += DVec3::from_array(c) * l + DVec3::splat(hs * s);
            }
        }
        sum / sigma
    }

    /// `C + Te background` along the ray from the eye along `d`, inside the kept region: each
    /// step's opacity `1 - exp(-sigma h)`, its colour `(rgb L + Hs) alpha Te`.
    fn ray(&self, d: DVec3) -> [f64; 3] {
        let tolerance = light::READ_TOLERANCE / 2.0;
        let mut c = DVec3::ZERO;
        let mut te = 1.0f64;
        if let Some((s0, s1)) = self.field.kept.ray(self.from, d) {
            let n = ((s1 - s0) / self.h).ceil().max(1.0) as usize;
            let step = (s1 - s0) / n as f64;
            for k in 0..n {
                let p = self.from + d * (s0 + (k as f64 + 0.5) * step);
                let (col, sigma) = self.field.at(p);
                if sigma <= 0.0 {
                    continue;
                }
                let alpha = 1.0 - (-sigma * step).exp();
                // A read's error counts in the pixel as much as alpha Te; allowed to grow as
                // 1 / sqrt(Te), the errors sum to at most twice the tolerance
                // (sum of alpha sqrt(Te) <= integral of sigma e^(-tau / 2) = 2).
                let i = self
                    .light
                    .map_or(1.0, |l| l.within(p, tolerance / te.sqrt()));
                let emitted = match self.field.layers.is_empty() || self.shading.amount <= 0.0 {
                    true => {
                        let (l, hs) = self.shading.at(self.field, p, d, i);
                        DVec3::from_array(col) * l + DVec3::splat(hs)
                    }
                    false => self.shaded_layers(p, d, i, sigma),
                };
                c += emitted * (alpha * te);
                te *= 1.0 - alpha;
                if te < 1e-7 {
                    break; // what is left cannot move an 8-bit level
                }
            }
        }
        (c + self.background * te).to_array()
    }
}
