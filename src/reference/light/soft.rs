//! A soft shadow's read of the light: the planes where they read smoothly, elsewhere the march
//! itself run from an earlier plane on a small patch of the grid moved so that the point's own
//! line is a node; what such a read needs (the spread, the patch's kernels and reach).

use glam::DVec3;

use super::blur::{blur_clamped, discrete_gaussian};
use super::frame::Frame;
use super::LightField;

/// Soft shadows: a read starts its patch (see [`LightField::patch`]) at most as far back as the
/// blur over the way spreads a node's light over this many nodes squared (variance): by then
/// what a plane's interpolation missed between its nodes is spread over them (measured: 1
/// loses the blobs' convergence, 4 costs the MRI twice the time for nothing).
const SOFT_REACH_VARIANCE: f64 = 2.0;
/// A patch reaches this many standard deviations of the blur over its way, and a node more.
const PATCH_SPAN: f64 = 3.5;
/// Entries of [`Kernels::part`] per step.
const PART_TABLE: usize = 32;

/// What a soft shadow's read needs: the spread, the blurs of a step and of parts of a step,
/// and how far back a read may start its patch.
pub(super) struct Soft {
    spread: f64,
    kernels: Kernels,
    /// How far behind p a patch may start (world units), and the patch's largest radius in
    /// nodes (what the stored planes hold beyond the kept bounds' part).
    pub(super) reach: f64,
    pub(super) radius: usize,
}

impl Soft {
    /// For spread R on the grid `fr`, the light crossing `depth` of the kept bounds.
    pub(super) fn new(spread: f64, fr: &Frame, depth: f64) -> Self {
        let r2 = spread * spread;
        let reach = (SOFT_REACH_VARIANCE * fr.dx * fr.dx / r2).min(depth + fr.dp);
        // A patch starts at most a plane's spacing before the reach.
        let var = r2 * (reach + fr.dp) / (fr.dx * fr.dx);
        Soft {
            spread,
            kernels: Kernels::new(r2 * 0.5 * fr.h / (fr.dx * fr.dx)),
            reach,
            radius: (PATCH_SPAN * var.sqrt()).ceil() as usize + 1,
        }
    }
}

/// A patch's blurs: half a step's and a whole step's (`t` and `2 t`, nodes squared), and half
/// the blur of `f` of a step for `f = i / PART_TABLE`, all as long as the last.
struct Kernels {
    half: Vec<f64>,
    full: Vec<f64>,
    part: Vec<Vec<f64>>,
}

impl Kernels {
    fn new(t: f64) -> Self {
        let mut part: Vec<Vec<f64>> = (0..=PART_TABLE)
            .map(|i| discrete_gaussian(t * i as f64 / PART_TABLE as f64))
            .collect();
        let len = part[PART_TABLE].len();
        for k in &mut part {
            let pad = (len - k.len()) / 2;
            let mut p = vec![0.0; pad];
            p.extend_from_slice(k);
            p.resize(len, 0.0);
            *k = p;
        }
        Kernels {
            half: discrete_gaussian(t),
            full: discrete_gaussian(2.0 * t),
            part,
        }
    }

    /// Half the blur of `f` of a step (`0 <= f <= 1`): the table's two kernels around it,
    /// blended (so its variance is exactly `f` times half a step's).
    fn partial(&self, f: f64) -> Vec<f64> {
        let x = f.clamp(0.0, 1.0) * PART_TABLE as f64;
        let i = (x.floor() as usize).min(PART_TABLE - 1);
        let w = x - i as f64;
        self.part[i]
            .iter()
            .zip(&self.part[i + 1])
            .map(|(a, b)| a + (b - a) * w)
            .collect()
    }
}

/// A patch's buffers, one set per thread.
#[derive(Default)]
struct Patch {
    v: Vec<f64>,
    tmp: Vec<f64>,
    kept: Vec<(f64, f64)>,
}

thread_local! {
    static PATCH: std::cell::RefCell<Patch> = std::cell::RefCell::new(Patch::default());
}

impl LightField<'_> {
    pub(super) fn soft_within(&self, soft: &Soft, p: DVec3, tol: f64) -> f64 {
        let fr = &self.frame;
        let (x, y, u) = (fr.a.dot(p), fr.b.dot(p), fr.f.dot(p));
        let n = self.planes.len();
        let s = ((u - fr.u0) / fr.dp).max(0.0);
        let k = (s.floor() as usize).min(n - 2);
        let t = (s - k as f64).min(1.0);
        let (lk, ek) = self.read_cubic(k, x, y);
        let (lk1, ek1) = self.read_cubic(k + 1, x, y);
        let v = (-((1.0 - t) * lk + t * lk1)).exp();
        // Linear along the light: at most an eighth of the second difference off. Before plane
        // 0 the light is 1; beyond the last plane it is taken as going on straight.
        let before = if k == 0 {
            0.0
        } else {
            self.read_cubic(k - 1, x, y).0
        };
        let after = if k + 2 < n {
            self.read_cubic(k + 2, x, y).0
        } else {
            2.0 * lk1 - lk
        };
        let along = (lk1 - 2.0 * lk + before)
            .abs()
            .max((after - 2.0 * lk1 + lk).abs());
        if v * (ek.max(ek1) + along / 8.0) <= tol {
            return v.clamp(0.0, 1.0);
        }
        let mut j = k;
        if v * ek > tol {
            // Back in strides that grow, as for hard shadows.
            let mut stride = 1;
            while j > 0 {
                let next = j.saturating_sub(stride);
                if u - (fr.u0 + next as f64 * fr.dp) > soft.reach {
                    break;
                }
                j = next;
                stride += stride / 2 + 1;
                if j == 0 {
                    break;
                }
                let (lj, ej) = self.read_cubic(j, x, y);
                if (-lj).exp() * ej <= tol {
                    break;
                }
            }
        }
        self.patch(soft, j, p, u - (fr.u0 + j as f64 * fr.dp))
            .clamp(0.0, 1.0)
    }

    /// The march itself from plane j to p (`len` behind it along the light) on a patch of the
    /// grid moved across the light so that p's line is a node: the patch's nodes start with
    /// plane j read at them ([`LightField::read_cubic`]), then take the march's steps (aligned
    /// with its own: planes lie on step boundaries, the blur and attenuation as
    /// [`March::run`]'s) and a last part of a step to p's depth. The patch reaches
    /// [`PATCH_SPAN`] standard deviations of the blur over `len` and a node more; beyond its
    /// edge the edge's values are taken (what lies that far from p moves its light by a few
    /// parts in 10^4 of the difference).
    ///
    /// [`March::run`]: super::march::March::run
    fn patch(&self, soft: &Soft, j: usize, p: DVec3, len: f64) -> f64 {
        let fr = &self.frame;
        let (x, y) = (fr.a.dot(p), fr.b.dot(p));
        let var = soft.spread * soft.spread * len / (fr.dx * fr.dx);
        let r = ((PATCH_SPAN * var.sqrt()).ceil() as usize + 1).min(soft.radius);
        let side = 2 * r + 1;
        let offset = |i: usize| (i as f64 - r as f64) * fr.dx;
        let ks = &soft.kernels;
        PATCH.with(|cell| {
            let mut buf = cell.borrow_mut();
            let Patch { v, tmp, kept } = &mut *buf;
            v.clear();
            kept.clear();
            for jj in 0..side {
                for ii in 0..side {
                    let (ox, oy) = (offset(ii), offset(jj));
                    v.push(if j == 0 {
                        1.0
                    } else {
                        (-self.read_cubic(j, x + ox, y + oy).0).exp()
                    });
                    // Where the node's line is kept, as distances from its point at p's depth
                    // toward the light.
                    let q = p + fr.a * ox + fr.b * oy;
                    kept.push(
                        self.field
                            .kept
                            .ray(q, self.l)
                            .unwrap_or((f64::MAX, f64::MIN)),
                    );
                }
            }
            tmp.resize(side * side, 0.0);
            if len <= 0.0 {
                return v[r * side + r];
            }
            let whole = ((len / fr.h) * (1.0 + 1e-12)).floor() as usize;
            let f = len / fr.h - whole as f64;
            let f = if f < 1e-9 { 0.0 } else { f };
            let steps = whole + usize::from(f > 0.0);
            let partial = ks.partial(f);
            for m in 0..steps {
                // The step's distances back from p's depth: [sb, sa].
                let sa = len - m as f64 * fr.h;
                let sb = (sa - fr.h).max(0.0);
                if m == whole {
                    // The last part of a step: the whole step before it closes with its half.
                    if m > 0 {
                        blur_clamped(v, tmp, side, &ks.half);
                    }
                    blur_clamped(v, tmp, side, &partial);
                } else if m == 0 {
                    blur_clamped(v, tmp, side, &ks.half);
                } else {
                    blur_clamped(v, tmp, side, &ks.full);
                }
                for (node, val) in v.iter_mut().enumerate() {
                    let (s0, s1) = kept[node];
                    let (a, b) = (sb.max(s0), sa.min(s1));
                    if b <= a {
                        continue;
                    }
                    let q = p
                        + fr.a * offset(node % side)
                        + fr.b * offset(node / side)
                        + self.l * (0.5 * (a + b));
                    let sigma = self.field.sigma(q);
                    if sigma > 0.0 {
                        *val *= (-sigma * (b - a)).exp();
                    }
                }
            }
            blur_clamped(v, tmp, side, if f > 0.0 { &partial } else { &ks.half });
            v[r * side + r]
        })
    }
}
