//! The light's frame (the axes across the light and along it, the grid's nodes and steps),
//! where each stored plane's nodes lie and the store that holds them, and the kept bounds'
//! section across the light at a range of depths, which sizes both.

use glam::DVec3;
use half::f16;

use crate::model::scene::box_corners;

/// The light's frame: `x = a.p`, `y = b.p` across the light, depth `u = f.p` along its travel
/// (`f = -l`), and the grid's nodes at `(x0 + i dx, y0 + j dx)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Frame {
    pub(super) a: DVec3,
    pub(super) b: DVec3,
    pub(super) f: DVec3,
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) dx: f64,
    pub(super) nx: usize,
    pub(super) ny: usize,
    /// Where the light enters the kept region's bounds, the step, and the planes' spacing.
    pub(super) u0: f64,
    pub(super) h: f64,
    pub(super) dp: f64,
}

impl Frame {
    /// The frame toward `l` (unit), nodes `dx` apart, steps of `h`, a plane every `k`; its
    /// origin, size and entry depth are the grid's to set.
    pub(super) fn across(l: DVec3, dx: f64, h: f64, k: usize) -> Self {
        let f = -l;
        // Any pair across the light works; start from the world axis least along it.
        let seed = if f.y.abs() < 0.9 { DVec3::Y } else { DVec3::Z };
        let a = seed.cross(f).normalize();
        Frame {
            a,
            b: f.cross(a),
            f,
            x0: 0.0,
            y0: 0.0,
            dx,
            nx: 0,
            ny: 0,
            u0: 0.0,
            h,
            dp: h * k as f64,
        }
    }

    pub(super) fn world(&self, x: f64, y: f64, u: f64) -> DVec3 {
        self.a * x + self.b * y + self.f * u
    }

    /// Nodes `[i0, i1) x [j0, j1)` holding the rectangle `[xa, xb] x [ya, yb]` and `extra`
    /// nodes beyond it on every side, within the grid.
    pub(super) fn nodes(&self, r: [f64; 4], extra: usize) -> [usize; 4] {
        let lo =
            |v: f64, o: f64| (((v - o) / self.dx).floor().max(0.0) as usize).saturating_sub(extra);
        let hi = |v: f64, o: f64, n: usize| {
            (((v - o) / self.dx).ceil().max(0.0) as usize + 1 + extra).min(n)
        };
        [
            lo(r[0], self.x0),
            hi(r[1], self.x0, self.nx),
            lo(r[2], self.y0),
            hi(r[3], self.y0, self.ny),
        ]
    }
}

/// Where one stored plane's nodes lie in the grid, and where they start in the store.
#[derive(Clone, Copy, Debug)]
pub(super) struct Plane {
    pub(super) i0: usize,
    pub(super) j0: usize,
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) offset: usize,
}

/// The stored planes' values.
pub(super) enum Store {
    F32(Vec<f32>),
    F16(Vec<f16>),
}

impl Store {
    pub(super) fn get(&self, i: usize) -> f64 {
        match self {
            Store::F32(v) => v[i] as f64,
            Store::F16(v) => v[i].to_f64(),
        }
    }

    pub(super) fn put(&mut self, src: &[f64]) {
        match self {
            Store::F32(v) => v.extend(src.iter().map(|&x| optical(x) as f32)),
            Store::F16(v) => v.extend(src.iter().map(|&x| f16::from_f64(optical(x)))),
        }
    }
}

/// `-ln I`, what the planes hold (I is never 0 in the march; the floor only guards the log).
fn optical(x: f64) -> f64 {
    -x.max(1e-300).ln()
}

/// The bounds across the light (`[x0, x1, y0, y1]`) of the part of the box `[lo, hi]` at depths
/// `ua..ub`: its corners there and where its edges cross the two depths. None where the depths
/// miss the box.
pub(super) fn section(fr: &Frame, lo: DVec3, hi: DVec3, ua: f64, ub: f64) -> Option<[f64; 4]> {
    let c = box_corners(hi - lo).map(|p| p + 0.5 * (lo + hi));
    let u = c.map(|p| fr.f.dot(p));
    let mut r = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
    let mut any = false;
    let mut add = |p: DVec3| {
        let (x, y) = (fr.a.dot(p), fr.b.dot(p));
        r = [r[0].min(x), r[1].max(x), r[2].min(y), r[3].max(y)];
        any = true;
    };
    for i in 0..8 {
        if (ua..=ub).contains(&u[i]) {
            add(c[i]);
        }
        for bit in [1, 2, 4] {
            let j = i | bit;
            if j == i {
                continue;
            }
            for w in [ua, ub] {
                if (u[i] - w) * (u[j] - w) < 0.0 {
                    add(c[i] + (c[j] - c[i]) * ((w - u[i]) / (u[j] - u[i])));
                }
            }
        }
    }
    any.then_some(r)
}

/// Each stored plane's nodes: those around the kept bounds' part that reads it (depths from a
/// plane's spacing before it to two after), two nodes more on every side (the read's check);
/// for soft shadows also as far on as a patch may start back (`soft.0`), as many nodes more
/// as a patch reaches (`soft.1`).
pub(super) fn plane_rects(
    fr: &Frame,
    lo: DVec3,
    hi: DVec3,
    count: usize,
    soft: (f64, usize),
) -> Vec<Plane> {
    let mut offset = 0;
    (0..count)
        .map(|k| {
            let u = fr.u0 + k as f64 * fr.dp;
            let sec = section(fr, lo, hi, u - fr.dp, u + 2.0 * fr.dp + soft.0);
            let [i0, i1, j0, j1] = match sec {
                Some(r) => fr.nodes(r, 2 + soft.1),
                None => [0, 2.min(fr.nx), 0, 2.min(fr.ny)],
            };
            let p = Plane {
                i0,
                j0,
                w: i1 - i0,
                h: j1 - j0,
                offset,
            };
            offset += p.w * p.h;
            p
        })
        .collect()
}
