//! The march: every node's light stepped along the light through the volume (half a blur, the
//! step's attenuation, half a blur), on the nodes the light can still change, its state stored
//! into the planes every few steps.

use glam::DVec3;
use rayon::prelude::*;

use super::blur::{blur_rect, discrete_gaussian};
use super::frame::{section, Frame};
use super::{Grid, LightField};
use crate::reference::{Field, Job};

/// The march's state: I on every node, each node's kept depths, the blur kernels.
pub(super) struct March {
    frame: Frame,
    lo: DVec3,
    hi: DVec3,
    margin: f64,
    /// Soft shadows' spread, the kept bounds' footprint across the light, where the march
    /// ends, and the nodes a stored plane holds beyond the kept bounds (see [`plane_rects`]).
    ///
    /// [`plane_rects`]: super::frame::plane_rects
    spread: f64,
    foot: [f64; 4],
    u_end: f64,
    hold: usize,
    /// Per node, the depths `[u_in, u_out]` where its light line is in the kept region (empty
    /// where it misses it): a step attenuates only over its part inside.
    kept: Vec<(f64, f64)>,
    /// Half a step's blur and a whole step's (two halves merged where no plane is stored
    /// between them: the discrete kernels compose exactly); empty without blur.
    half: Vec<f64>,
    full: Vec<f64>,
}

impl March {
    pub(super) fn new(field: &Field, g: &Grid, spread: f64) -> Self {
        let fr = g.frame;
        let start = fr.u0 - 1.0;
        let kept = (0..fr.nx * fr.ny)
            .into_par_iter()
            .map(|n| {
                let (x, y) = node_xy(&fr, n);
                match field.kept.ray(fr.world(x, y, start), fr.f) {
                    Some((s0, s1)) => (start + s0, start + s1),
                    None => (f64::MAX, f64::MIN),
                }
            })
            .collect();
        // Diffusing for a time tau spreads a Gaussian of variance R^2 tau; in nodes squared.
        let t = spread * spread * 0.5 * fr.h / (fr.dx * fr.dx);
        let blur = spread > 0.0;
        March {
            frame: fr,
            lo: g.lo,
            hi: g.hi,
            margin: g.margin,
            spread,
            foot: g.foot,
            u_end: fr.u0 + g.steps as f64 * fr.h,
            hold: g.soft.as_ref().map_or(0, |s| s.radius) + 2,
            kept,
            half: if blur {
                discrete_gaussian(t)
            } else {
                Vec::new()
            },
            full: if blur {
                discrete_gaussian(2.0 * t)
            } else {
                Vec::new()
            },
        }
    }

    /// Steps through the volume, storing every `dp / h`-th state (as it is: soft shadows' reads
    /// march on from a plane themselves, see [`LightField::patch`]); None when cancelled.
    pub(super) fn run(&self, lf: &mut LightField, job: &Job) -> Option<()> {
        let fr = self.frame;
        let k = (fr.dp / fr.h).round() as usize;
        let blur = !self.half.is_empty();
        let mut state = vec![1.0f64; fr.nx * fr.ny];
        let mut scratch = vec![1.0f64; fr.nx * fr.ny];
        store_plane(lf, 0, &state);
        for m in 0..lf.stats.steps {
            if job.cancelled() {
                return None;
            }
            let (um, un) = (fr.u0 + m as f64 * fr.h, fr.u0 + (m + 1) as f64 * fr.h);
            let active = self.active(un);
            if blur {
                let kern = if m % k == 0 { &self.half } else { &self.full };
                blur_rect(&mut state, &mut scratch, fr.nx, active, kern);
            }
            self.attenuate(lf.field, &mut state, active, um, un);
            if (m + 1) % k == 0 {
                if blur {
                    blur_rect(&mut state, &mut scratch, fr.nx, active, &self.half);
                }
                store_plane(lf, (m + 1) / k, &state);
            }
        }
        Some(())
    }

    /// The nodes a step to depth `un` updates. Everything beyond what the light has crossed by
    /// the spread it has had the way to reach (4 R sqrt(u - u0), the model's margin at the end)
    /// is still 1. And with soft shadows, nodes farther from the kept bounds' footprint than the
    /// spread left to the march can carry back (4 R sqrt(u_end - u)), and than a stored plane
    /// holds for the reads, no longer change what is read: they are left as they are, a
    /// boundary the blur takes as 1 that closes in as the way left shrinks. What a light deficit
    /// beyond it could have sent back is the chance that a path of the diffusion ever crosses
    /// such a boundary, about 2e-4 of it per side (worked out from the diffusion's equation; an
    /// 8-bit level is 4e-3). Late in the march this skips most of the margin, which is most of
    /// the grid at wide spreads.
    fn active(&self, un: f64) -> [usize; 4] {
        let fr = &self.frame;
        let so_far = section(fr, self.lo, self.hi, fr.u0, un).expect("the march is in the box");
        let grow = |r: [f64; 4], by: f64| [r[0] - by, r[1] + by, r[2] - by, r[3] + by];
        let spread_by = |u: f64| 4.0 * self.spread * u.max(0.0).sqrt() + 2.0 * fr.dx;
        let out = fr.nodes(grow(so_far, spread_by(un - fr.u0).min(self.margin)), 0);
        if self.spread <= 0.0 {
            return out;
        }
        let back = fr.nodes(
            grow(self.foot, spread_by(self.u_end - un).min(self.margin)),
            self.hold,
        );
        [
            out[0].max(back[0]),
            out[1].min(back[1]),
            out[2].max(back[2]),
            out[3].min(back[3]),
        ]
    }

    /// One step's attenuation `exp(-sigma len)` on every active node, over the part of the
    /// step `[um, un]` where its line is kept (sigma at that part's middle).
    fn attenuate(&self, field: &Field, state: &mut [f64], r: [usize; 4], um: f64, un: f64) {
        let fr = &self.frame;
        let nx = fr.nx;
        state[r[2] * nx..r[3] * nx]
            .par_chunks_mut(nx)
            .enumerate()
            .for_each(|(jj, row)| {
                let j = r[2] + jj;
                for (i, v) in row.iter_mut().enumerate().take(r[1]).skip(r[0]) {
                    let (uin, uout) = self.kept[i + nx * j];
                    let (a, b) = (um.max(uin), un.min(uout));
                    if b <= a {
                        continue;
                    }
                    let p = fr.world(
                        fr.x0 + i as f64 * fr.dx,
                        fr.y0 + j as f64 * fr.dx,
                        0.5 * (a + b),
                    );
                    let sigma = field.sigma(p);
                    if sigma > 0.0 {
                        *v *= (-sigma * (b - a)).exp();
                    }
                }
            });
    }
}

fn node_xy(fr: &Frame, n: usize) -> (f64, f64) {
    let (i, j) = (n % fr.nx, n / fr.nx);
    (fr.x0 + i as f64 * fr.dx, fr.y0 + j as f64 * fr.dx)
}

fn store_plane(lf: &mut LightField, k: usize, state: &[f64]) {
    let p = lf.planes[k];
    for j in p.j0..p.j0 + p.h {
        let row = lf.frame.nx * j;
        lf.store.put(&state[row + p.i0..row + p.i0 + p.w]);
    }
}
