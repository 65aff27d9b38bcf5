//! A hard shadow's read of the light: the stored planes around a point read across the light
//! (bilinearly, or by 4-point Lagrange for soft shadows' smooth reads) with their error
//! estimates, and carried to the point along its own light line.

use glam::DVec3;

use super::{LightField, READ_TOLERANCE};

impl LightField<'_> {
    /// The light reaching world point p (inside the kept region). The two planes around the
    /// depth one plane's spacing behind p (toward the light) are read at p's place across the
    /// light and carried to p along its own light line through the matter between (exactly, in
    /// the march's steps), blended linearly in depth. So the matter just before p shadows it as
    /// finely as the steps, whatever the grid's spacing: a dense surface's light, falling
    /// within a voxel, is not smeared across nodes.
    ///
    /// Where a read would err by more than [`READ_TOLERANCE`] (the nodes straddle a shadow's
    /// edge or a dense surface's entry: their second differences say), earlier planes are
    /// read instead, as far back as need be (all the way to where the light enters, where the
    /// light is all ones): the edge is then marched exactly along p's own line.
    ///
    /// Soft shadows read otherwise: see [`LightField::within`].
    pub fn at(&self, p: DVec3) -> f64 {
        self.within(p, READ_TOLERANCE)
    }

    /// [`LightField::at`] with reads allowed to err by `tol` (an eye sample behind much matter
    /// matters less: see `Eye::ray`).
    ///
    /// Soft shadows: carried along p's line alone, the light would miss what the blur moves
    /// between lines on the way (light drawn off sideways into dense matter, a shadow's edge
    /// widening), a first-order error in the way. Where the planes around p read smoothly
    /// (4-point interpolation across the light, linear along it, each within its estimated
    /// error) `-ln I` is read from them; elsewhere (a dense surface's entry, an edge sharper than
    /// the nodes resolve) from [`LightField::patch`]: the march itself from the latest plane
    /// that reads smoothly at p (as far back as [`SOFT_REACH_VARIANCE`] allows), on the grid
    /// moved so that p's line is one of its nodes. Nothing is interpolated then but a smooth
    /// plane.
    ///
    /// [`SOFT_REACH_VARIANCE`]: super::soft::SOFT_REACH_VARIANCE
    pub fn within(&self, p: DVec3, tol: f64) -> f64 {
        let fr = &self.frame;
        if self.planes.len() < 2 {
            return 1.0;
        }
        if let Some(soft) = &self.soft {
            return self.soft_within(soft, p, tol);
        }
        let (x, y, u) = (fr.a.dot(p), fr.b.dot(p), fr.f.dot(p));
        let s = (u - fr.dp - fr.u0) / fr.dp;
        if s <= 0.0 {
            return self.carried(0, 1.0, p, u);
        }
        let k = (s.floor() as usize).min(self.planes.len() - 2);
        let t = (s - k as f64).min(1.0);
        let (ra, ea) = self.read(k, x, y);
        let (rb, eb) = self.read(k + 1, x, y);
        if eb > tol && ea <= tol {
            return self.carried(k, ra, p, u);
        }
        if ea > tol {
            // Back in strides that grow (what casts an edge is often several planes back; a
            // read costs a few steps of march).
            let (mut j, mut stride) = (k, 1);
            while j > 0 {
                j = j.saturating_sub(stride);
                stride += stride / 2 + 1;
                let (r, e) = if j == 0 {
                    (1.0, 0.0)
                } else {
                    self.read(j, x, y)
                };
                if e <= tol {
                    return self.carried(j, r, p, u);
                }
            }
        }
        let ub = fr.u0 + (k + 1) as f64 * fr.dp;
        // From the later plane to p, then from the earlier plane to the later one.
        let near = self.field.optical_depth(p, self.l, u - ub, fr.h);
        let far = self
            .field
            .optical_depth(p + self.l * (u - ub), self.l, fr.dp, fr.h);
        let ia = ra * (-(near + far)).exp();
        let ib = rb * (-near).exp();
        ((1.0 - t) * ia + t * ib).clamp(0.0, 1.0)
    }

    /// Where `(x, y)` across the light falls among plane k's nodes: the cell's first node
    /// `(i, j)` and the fractions `(tx, ty)` within it; None beyond the plane's nodes.
    fn locate(&self, k: usize, x: f64, y: f64) -> Option<(isize, f64, isize, f64)> {
        let p = self.planes[k];
        let fr = &self.frame;
        let (gx, gy) = (
            (x - fr.x0) / fr.dx - p.i0 as f64,
            (y - fr.y0) / fr.dx - p.j0 as f64,
        );
        let outside = |g: f64, n: usize| g < 0.0 || g > (n - 1) as f64;
        if outside(gx, p.w) || outside(gy, p.h) {
            return None;
        }
        let cell = |g: f64, n: usize| {
            let i = (g.floor() as usize).min(n.saturating_sub(2));
            (i as isize, (g - i as f64).min(1.0))
        };
        let (i, tx) = cell(gx, p.w);
        let (j, ty) = cell(gy, p.h);
        Some((i, tx, j, ty))
    }

    /// Plane k's stored value at node `(a, b)`, the nearest of its nodes beyond them.
    fn node(&self, k: usize, a: isize, b: isize) -> f64 {
        let p = self.planes[k];
        let a = a.clamp(0, p.w as isize - 1) as usize;
        let b = b.clamp(0, p.h as isize - 1) as usize;
        self.store.get(p.offset + a + p.w * b)
    }

    /// Plane k's `-ln I` at `(x, y)` across the light by 4-point Lagrange interpolation along
    /// each axis (exact for cubics), held within the 4 x 4 nodes' range, and an estimate of its
    /// error: along each axis `|w(t)| / 24` times the largest fourth difference there, `w(t) =
    /// (t + 1) t (t - 1) (t - 2)` the interpolation's own error factor.
    pub(super) fn read_cubic(&self, k: usize, x: f64, y: f64) -> (f64, f64) {
        let Some((i, tx, j, ty)) = self.locate(k, x, y) else {
            return (0.0, 0.0);
        };
        let at = |a: isize, b: isize| self.node(k, a, b);
        let lagrange = |t: f64| {
            [
                -t * (t - 1.0) * (t - 2.0) / 6.0,
                (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
                -(t + 1.0) * t * (t - 2.0) / 2.0,
                (t + 1.0) * t * (t - 1.0) / 6.0,
            ]
        };
        let (wx, wy) = (lagrange(tx), lagrange(ty));
        let (mut v, mut lo, mut hi) = (0.0, f64::MAX, f64::MIN);
        for (b, wb) in wy.iter().enumerate() {
            let mut row = 0.0;
            for (a, wa) in wx.iter().enumerate() {
                let c = at(i - 1 + a as isize, j - 1 + b as isize);
                lo = lo.min(c);
                hi = hi.max(c);
                row += wa * c;
            }
            v += wb * row;
        }
        let d4 = |f: &dyn Fn(isize) -> f64, c: isize| {
            (f(c - 2) - 4.0 * f(c - 1) + 6.0 * f(c) - 4.0 * f(c + 1) + f(c + 2)).abs()
        };
        let (mut ex, mut ey): (f64, f64) = (0.0, 0.0);
        for o in -1..=2 {
            let row = |a: isize| at(a, j + o);
            let col = |b: isize| at(i + o, b);
            ex = ex.max(d4(&row, i)).max(d4(&row, i + 1));
            ey = ey.max(d4(&col, j)).max(d4(&col, j + 1));
        }
        let omega = |t: f64| ((t + 1.0) * t * (t - 1.0) * (t - 2.0)).abs() / 24.0;
        (v.clamp(lo, hi).max(0.0), omega(tx) * ex + omega(ty) * ey)
    }

    /// Plane k's light `r` at p's line carried to p (depth u) through the matter between.
    fn carried(&self, k: usize, r: f64, p: DVec3, u: f64) -> f64 {
        let fr = &self.frame;
        let uk = fr.u0 + k as f64 * fr.dp;
        r * (-self.field.optical_depth(p, self.l, u - uk, fr.h)).exp()
    }

    /// Plane k at `(x, y)` across the light: `-ln I` read bilinearly (exact where the light
    /// falls exponentially across, as it does into a dense surface), and an estimate of the
    /// read's error in light: the largest second difference at the cell's corners along x or
    /// y, over 4, times I (a bilinear read's error for a smooth field is an eighth of the two
    /// axes' second differences together). A plane holds the nodes around the kept bounds'
    /// part near it, two more on every side: a point read beyond them is a light line that has
    /// not yet met the kept bounds there (they are convex, and it meets them later, at the
    /// point that reads), whose light is still 1.
    fn read(&self, k: usize, x: f64, y: f64) -> (f64, f64) {
        let Some((i, tx, j, ty)) = self.locate(k, x, y) else {
            return (1.0, 0.0);
        };
        let at = |a: isize, b: isize| self.node(k, a, b);
        let mut curv: f64 = 0.0;
        for (a, b) in [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)] {
            let c = at(a, b);
            curv = curv
                .max((at(a - 1, b) - 2.0 * c + at(a + 1, b)).abs())
                .max((at(a, b - 1) - 2.0 * c + at(a, b + 1)).abs());
        }
        let r0 = at(i, j) + (at(i + 1, j) - at(i, j)) * tx;
        let r1 = at(i, j + 1) + (at(i + 1, j + 1) - at(i, j + 1)) * tx;
        let v = (-(r0 + (r1 - r0) * ty)).exp();
        (v, v * curv / 4.0)
    }
}
