//! Local shading as the scene model defines it: the gradient of the cut volume's normalised
//! value by central differences one voxel apart, its edge strength and normal, and the received
//! light and highlight they give (Blinn-Phong, blended in by edge strength). Its constants are
//! the model's own (`model::scene::shading`), the ones the shaders are written with.

use glam::DVec3;

use super::Field;
use crate::model::scene::shading::{KD, KS, Q0, SHININESS};

// The truth raises the highlight to the model's exponent exactly, as an integer power (powi):
// the exponent must be whole for that to be the model's.
const _: () = assert!(SHININESS as i32 as f64 == SHININESS);

/// The gradient (per world unit) of the normalised value at world point p: central differences
/// one voxel apart along each axis, each value trilinear (clamped at the edges) and 0 outside
/// the kept region.
pub fn gradient(f: &Field, p: DVec3) -> DVec3 {
    let mut g = DVec3::ZERO;
    for a in 0..3 {
        let mut d = DVec3::ZERO;
        d[a] = f.e[a] / f.vol.dims[a] as f64;
        let v = |q: DVec3| {
            if f.kept.contains(q) && f.keeps(q, true) {
                f.vol.sample(f.tex(q))
            } else {
                0.0
            }
        };
        g[a] = (v(p + d) - v(p - d)) / (2.0 * d[a]);
    }
    g
}

/// The gradient (per world unit) of layer `k`'s shading field at world point p (scene model,
/// "Layers"): central differences one of its own voxels apart along its own axes, 0 outside
/// its box or outside the kept region, taken into world units by the chain rule.
pub fn layer_gradient(f: &Field, k: usize, p: DVec3) -> DVec3 {
    let l = &f.layers[k];
    let axes = l.layer.voxel_axes();
    let m = glam::DMat3::from_mat4(l.layer.world_to_tex);
    let n = l.layer.volume.dims;
    let v = |q: DVec3| {
        if f.kept.contains(q) && f.keeps(q, l.layer.spec.cut) {
            l.shading_value(q)
        } else {
            0.0
        }
    };
    // d value / d t_i over a step of 1 / n_i either way; world = M^T (d value / d t).
    let gt =
        DVec3::from_array([0, 1, 2].map(|i| (v(p + axes[i]) - v(p - axes[i])) * n[i] as f64 / 2.0));
    m.transpose() * gt
}

/// The received light and highlight at one sample, given the light I reaching it.
#[derive(Clone, Copy, Debug)]
pub struct Shading {
    /// Ambient `a`, shading amount `S`, the unit vector toward the light, and the smallest
    /// voxel side (edge strength is the change over it).
    pub ambient: f64,
    pub amount: f64,
    pub l: DVec3,
    pub voxel: f64,
}

impl Shading {
    /// `(L, Hs)` at world point p seen along `dir`, with light `i` reaching it: without shading
    /// (S = 0) `L = a + (1 - a) I` and no highlight, no gradient taken.
    pub fn at(&self, f: &Field, p: DVec3, dir: DVec3, i: f64) -> (f64, f64) {
        if self.amount <= 0.0 {
            return (self.ambient + (1.0 - self.ambient) * i, 0.0);
        }
        self.by_gradient(gradient(f, p), self.voxel, dir, i)
    }

    /// `(L, Hs)` from a gradient `g` (world units) whose edge strength is its change over
    /// `voxel` (a layer's own smallest voxel side).
    pub fn by_gradient(&self, g: DVec3, voxel: f64, dir: DVec3, i: f64) -> (f64, f64) {
        let (a, lit) = (self.ambient, (1.0 - self.ambient) * i);
        if self.amount <= 0.0 {
            return (a + lit, 0.0);
        }
        let len = g.length();
        let w = self.amount * (len * voxel / Q0).min(1.0);
        if w <= 0.0 {
            return (a + lit, 0.0);
        }
        let n = -g / len;
        let diffuse = KD * n.dot(self.l).max(0.0);
        let hv = (self.l - dir).normalize_or_zero();
        let spec = KS * n.dot(hv).max(0.0).powi(SHININESS as i32);
        (a + lit * ((1.0 - w) + w * diffuse), lit * w * spec)
    }
}
