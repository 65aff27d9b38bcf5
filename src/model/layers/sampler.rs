//! A layer's lookups on the CPU ([`LayerSampler`]): what the ground truth samples — the scene
//! model's trilinear sample of a scalar layer through its TF, a label layer's interpolated alpha
//! and alpha-weighted colour (never a label as a number), its shading field and its largest
//! extinction.

use glam::DVec3;

use super::{Content, Emission, Layer};
use crate::model::transfer::Sample;

/// A layer's lookups for the CPU: what the ground truth samples.
pub struct LayerSampler<'a> {
    pub layer: &'a Layer,
    pub(super) lut: Vec<[f64; 4]>,
    pub(super) opacity: f64,
}

impl LayerSampler<'_> {
    /// Texture coordinates of a world point, and whether they lie in the layer's box.
    pub fn tex(&self, p: DVec3) -> Option<[f64; 3]> {
        let t = self.layer.world_to_tex.transform_point3(p);
        (t.cmpge(DVec3::ZERO).all() && t.cmple(DVec3::ONE).all()).then_some(t.to_array())
    }

    /// `(sigma rgb, sigma)` at texture coordinate t inside the box (scene model: a scalar layer
    /// through its TF, a label layer's interpolated alpha and alpha-weighted colour; the
    /// layer's opacity scales alpha before the conversion).
    pub fn at_tex(&self, t: [f64; 3]) -> Emission {
        let (rgb, alpha) = match &self.layer.content {
            Content::Scalar { tf } => {
                let s = tf.eval(self.layer.volume.sample(t));
                (s.rgb, s.alpha)
            }
            Content::Labels { slots, .. } => {
                let mut acc = [0.0f64; 4];
                self.trilinear(t, |i, w| {
                    let c = self.lut[slots[i] as usize];
                    let a = w * c[3];
                    acc[0] += a * c[0];
                    acc[1] += a * c[1];
                    acc[2] += a * c[2];
                    acc[3] += a;
                });
                if acc[3] <= 0.0 {
                    return ([0.0; 3], 0.0);
                }
                ([acc[0] / acc[3], acc[1] / acc[3], acc[2] / acc[3]], acc[3])
            }
        };
        let alpha = alpha * self.opacity;
        if alpha <= 0.0 {
            return ([0.0; 3], 0.0);
        }
        let sigma = Sample { rgb, alpha }.sigma();
        (rgb.map(|c| c * sigma), sigma)
    }

    /// `(sigma rgb, sigma)` at world point p: nothing outside the layer's box.
    pub fn at(&self, p: DVec3) -> Emission {
        self.tex(p).map_or(([0.0; 3], 0.0), |t| self.at_tex(t))
    }

    /// The field whose gradient shades the layer (scene model): a scalar layer's normalised
    /// value, a label layer's `f a_l`; 0 outside its box.
    pub fn shading_value(&self, p: DVec3) -> f64 {
        let Some(t) = self.tex(p) else {
            return 0.0;
        };
        match &self.layer.content {
            Content::Scalar { .. } => self.layer.volume.sample(t),
            Content::Labels { slots, .. } => {
                let mut a = 0.0;
                self.trilinear(t, |i, w| a += w * self.lut[slots[i] as usize][3]);
                a * self.opacity
            }
        }
    }

    /// The largest extinction any of its samples can take (world units).
    pub fn sigma_max(&self) -> f64 {
        let alpha = match &self.layer.content {
            Content::Labels { .. } => self.lut.iter().map(|c| c[3]).fold(0.0, f64::max),
            Content::Scalar { tf } => {
                let (lo, hi) = self
                    .layer
                    .volume
                    .values
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                tf.points
                    .iter()
                    .filter(|q| q[0] >= lo as f64 && q[0] <= hi as f64)
                    .map(|q| q[4])
                    .chain([tf.eval(lo as f64).alpha, tf.eval(hi as f64).alpha])
                    .fold(0.0, f64::max)
            }
        };
        Sample {
            rgb: [0.0; 3],
            alpha: alpha * self.opacity,
        }
        .sigma()
    }

    /// A label slot's alpha as drawn: its table's, 0 where hidden or not in the table.
    pub fn slot_alpha(&self, slot: u16) -> f64 {
        self.lut.get(slot as usize).map_or(0.0, |c| c[3])
    }

    /// Calls `f(voxel index, weight)` for the 8 voxels of a trilinear sample at t, clamped to
    /// the edge voxels (as [`Volume::sample`] and a GPU's linear filter).
    pub fn trilinear(&self, t: [f64; 3], mut f: impl FnMut(usize, f64)) {
        let n = self.layer.volume.dims.map(|d| d as usize);
        let mut i0 = [0usize; 3];
        let mut i1 = [0usize; 3];
        let mut w = [0f64; 3];
        for a in 0..3 {
            let x = (t[a] * n[a] as f64 - 0.5).clamp(0.0, (n[a] - 1) as f64);
            i0[a] = x as usize;
            i1[a] = (i0[a] + 1).min(n[a] - 1);
            w[a] = x - i0[a] as f64;
        }
        for k in 0..8 {
            let pick = |a: usize| {
                if k >> a & 1 == 0 {
                    (i0[a], 1.0 - w[a])
                } else {
                    (i1[a], w[a])
                }
            };
            let ((x, wx), (y, wy), (z, wz)) = (pick(0), pick(1), pick(2));
            let weight = wx * wy * wz;
            if weight > 0.0 {
                f(x + n[0] * (y + n[1] * z), weight);
            }
        }
    }
}
