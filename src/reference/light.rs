//! The ground truth's light: one solver for hard and soft shadows. It marches once through the
//! volume along the light on a grid that follows it (nodes across the light, steps along `-l`),
//! solving the scene model's `dI/du = -sigma I + (R^2 / 2) laplacian_across(I)` by a symmetric
//! split per step (half a blur, the step's attenuation, half a blur: second order in the step).
//! R = 0 leaves the blur out: I is then the hard shadows' transmittance `Tl`. Planes of I across
//! the light are stored every few steps. A hard shadow's eye sample reads the two planes around
//! it, interpolated bilinearly across the light, and carries each to itself along its own light
//! line through the matter between (see [`LightField::at`]). A soft shadow's sample reads them
//! where they are smooth enough to interpolate, and elsewhere runs the march itself from an
//! earlier plane on a small patch of the grid moved so that its own line is a node (see
//! [`LightField::within`]); its grid is finer across and its steps shorter where the matter is
//! dense (see [`SOFT_DEPTH_ACROSS`]).

use glam::DVec3;
use half::f16;
use rayon::prelude::*;

use super::{Field, Fineness, Job};
use crate::model::scene::box_corners;

/// Stored planes above this many bytes as f32 are kept as f16 instead (relative error 2^-11,
/// an eighth of an 8-bit level at full light): a 301x370x316 volume's field stays a few
/// hundred MB.
const F32_STORE_LIMIT: usize = 256 << 20;
/// Kernel taps below this weight are dropped (and the rest renormalised, so a field of ones
/// stays ones): far below what thousands of steps could raise to an 8-bit level.
const KERNEL_CUTOFF: f64 = 1e-10;
/// The largest error a hard shadow's read of a plane may have (in light, 1 the unshadowed):
/// a quarter of an 8-bit level.
pub const READ_TOLERANCE: f64 = 1.0 / 256.0;
/// Soft shadows: the grid across the light is made finer than `Fineness::across`, down to
/// [`SOFT_FINEST`] of it, by what brings the densest matter's optical depth across a voxel to
/// this (at the default fineness: across a node spacing). Light entering dense matter
/// obliquely is drawn off sideways into it by the blur, in a layer `(R^2 / 2) sin^2(t) /
/// cos(t)` thick (t the angle between the light and the surface's normal: a twentieth to a
/// tenth of a voxel at R = 0.05 on 64^3, t 45 to 60 degrees); a grid too coarse for the layer
/// draws off too little, by a fraction of about half the optical depth a spacing spans, which
/// halves with the spacing.
pub const SOFT_DEPTH_ACROSS: f64 = 0.5;
/// Soft shadows: where dense matter meets a face of the kept region (the volume's box, or a
/// cut), light enters it through a discontinuity, and the layer drawn off sideways converges at
/// first order in the spacing: there the densest optical depth across a voxel at the faces is
/// brought to this instead of [`SOFT_DEPTH_ACROSS`]. Measured on the blobs, whose floor reaches
/// the box's sides (1.43 a voxel there), R 0.05, steps of 1/8 voxel: halving moved 2 levels at
/// 0.35 voxel across (what SOFT_DEPTH_ACROSS gives them), 1 at 0.245 (this). The head CT has
/// bone at its top and bottom faces: 0.51 voxel across here, 0.72 by SOFT_DEPTH_ACROSS (its
/// soft truth at 128x128 11 s and 35 s at R 0.05 and 0.2, 7 and 26 s before).
pub const SOFT_DEPTH_AT_FACE: f64 = 0.35;
/// Soft shadows: the steps along the light are made shorter than `Fineness::step`, down to
/// [`SOFT_FINEST_STEP`] of it, by what brings the densest matter's optical depth over a step at
/// the default fineness to this. The split (half a blur, the step's attenuation, half a blur) is
/// second order in the step only while a step's attenuation is mild; where one step takes a
/// sixth of the light or more, the blur and the attenuation no longer commute to that order.
/// Measured on the blobs (optical depth 1.43 a voxel, so 0.36 a quarter-voxel step), R 0.05,
/// halving moved 2 levels at steps of 1/4 voxel with any spacing across, 1 at 1/8; the MRI head
/// (0.13 a step) and the head CT (0.17) keep their steps.
pub const SOFT_DEPTH_STEP: f64 = 0.18;
/// The finest the soft-shadow grid is made across, as a fraction of `Fineness::across` (the
/// store grows as its inverse square, the march's time too).
pub const SOFT_FINEST: f64 = 0.25;
/// The shortest the soft-shadow steps are made, as a fraction of `Fineness::step` (what the
/// blobs need: an opaque TF would otherwise take 4 times the steps for what no test has shown).
pub const SOFT_FINEST_STEP: f64 = 0.5;
/// Soft shadows: bytes (as f16) the stored planes may take before the refinement above is given
/// back, across and along alike: dense TFs at their finest would take 32 times the default
/// grid's store (the head CT at R 0.2 stores 197 MB under its bone TF; under an opaque TF it
/// would take several GB, and takes 554 MB and 120 s at 64x64 with the budget).
pub const SOFT_STORE_BUDGET: usize = 512 << 20;
/// Soft shadows: a read starts its patch (see [`LightField::patch`]) at most as far back as the
/// blur over the way spreads a node's light over this many nodes squared (variance): by then
/// what a plane's interpolation missed between its nodes is spread over them (measured: 1
/// loses the blobs' convergence, 4 costs the MRI twice the time for nothing).
const SOFT_REACH_VARIANCE: f64 = 2.0;
/// A patch reaches this many standard deviations of the blur over its way, and a node more.
const PATCH_SPAN: f64 = 3.5;
/// Entries of [`Kernels::part`] per step.
const PART_TABLE: usize = 32;

/// The light's frame: `x = a.p`, `y = b.p` across the light, depth `u = f.p` along its travel
/// (`f = -l`), and the grid's nodes at `(x0 + i dx, y0 + j dx)`.
#[derive(Clone, Copy, Debug)]
struct Frame {
    a: DVec3,
    b: DVec3,
    f: DVec3,
    x0: f64,
    y0: f64,
    dx: f64,
    nx: usize,
    ny: usize,
    /// Where the light enters the kept region's bounds, the step, and the planes' spacing.
    u0: f64,
    h: f64,
    dp: f64,
}

impl Frame {
    /// The frame toward `l` (unit), nodes `dx` apart, steps of `h`, a plane every `k`; its
    /// origin, size and entry depth are the grid's to set.
    fn across(l: DVec3, dx: f64, h: f64, k: usize) -> Self {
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

    fn world(&self, x: f64, y: f64, u: f64) -> DVec3 {
        self.a * x + self.b * y + self.f * u
    }

    /// Nodes `[i0, i1) x [j0, j1)` holding the rectangle `[xa, xb] x [ya, yb]` and `extra`
    /// nodes beyond it on every side, within the grid.
    fn nodes(&self, r: [f64; 4], extra: usize) -> [usize; 4] {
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
struct Plane {
    i0: usize,
    j0: usize,
    w: usize,
    h: usize,
    offset: usize,
}

/// The stored planes' values.
enum Store {
    F32(Vec<f32>),
    F16(Vec<f16>),
}

impl Store {
    fn get(&self, i: usize) -> f64 {
        match self {
            Store::F32(v) => v[i] as f64,
            Store::F16(v) => v[i].to_f64(),
        }
    }

    fn put(&mut self, src: &[f64]) {
        match self {
            Store::F32(v) => v.extend(src.iter().map(|&x| optical(x) as f32)),
            Store::F16(v) => v.extend(src.iter().map(|&x| f16::from_f64(optical(x)))),
        }
    }
}

/// What the solver built, for reports: the grid, the steps and the store.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightStats {
    /// Nodes across the light, per axis, and the node spacing (world units).
    pub nodes: [usize; 2],
    pub dx: f64,
    /// Steps along the light, and their length.
    pub steps: usize,
    pub h: f64,
    pub planes: usize,
    /// Bytes the stored planes take, and whether they are f16 (else f32).
    pub bytes: usize,
    pub f16: bool,
}

/// The light reaching each point, `I(p)` of the scene model (`Tl(p)` when R = 0), solved once.
pub struct LightField<'f> {
    field: &'f Field<'f>,
    l: DVec3,
    frame: Frame,
    planes: Vec<Plane>,
    store: Store,
    stats: LightStats,
    /// Soft shadows' reads (None for hard shadows).
    soft: Option<Soft>,
}

/// The march's grid for one light and fineness: the frame, the kept bounds it covers, their
/// footprint across the light and the margin past it, the steps, a soft read's needs and the
/// stored planes' layout.
struct Grid {
    frame: Frame,
    lo: DVec3,
    hi: DVec3,
    foot: [f64; 4],
    margin: f64,
    steps: usize,
    soft: Option<Soft>,
    planes: Vec<Plane>,
    /// Nodes the stored planes hold in all.
    total: usize,
}

impl Grid {
    /// Nodes `dx` apart across the light, steps of `h`, a plane every `k` steps; None where
    /// nothing is kept.
    fn new(field: &Field, l: DVec3, spread: f64, dx: f64, h: f64, k: usize) -> Option<Self> {
        let mut frame = Frame::across(l, dx, h, k);
        let f = frame.f;
        let (lo, hi) = field.kept.bounds_within(-0.5 * field.e, 0.5 * field.e)?;
        let (mut ulo, mut uhi) = (f64::MAX, f64::MIN);
        for c in box_corners(hi - lo) {
            let u = f.dot(c + 0.5 * (lo + hi));
            ulo = ulo.min(u);
            uhi = uhi.max(u);
        }
        frame.u0 = ulo;
        let foot = section(&frame, lo, hi, ulo, uhi).expect("the box meets its own depth range");
        // The model's reach past the footprint, two nodes for the bilinear reads beside it.
        let margin = 4.0 * spread * (uhi - ulo).sqrt() + 2.0 * dx;
        frame.x0 = foot[0] - margin;
        frame.y0 = foot[2] - margin;
        frame.nx = ((foot[1] - foot[0] + 2.0 * margin) / dx).ceil() as usize + 1;
        frame.ny = ((foot[3] - foot[2] + 2.0 * margin) / dx).ceil() as usize + 1;
        let steps = (((uhi - ulo) / h).ceil().max(1.0) as usize).div_ceil(k) * k;
        let soft = (spread > 0.0).then(|| Soft::new(spread, &frame, uhi - ulo));
        let planes = plane_rects(
            &frame,
            lo,
            hi,
            steps / k + 1,
            soft.as_ref().map_or((0.0, 0), |s| (s.reach, s.radius)),
        );
        let total = planes.iter().map(|p| p.w * p.h).sum();
        Some(Grid {
            frame,
            lo,
            hi,
            foot,
            margin,
            steps,
            soft,
            planes,
            total,
        })
    }
}

/// What a soft shadow's read needs: the spread, the blurs of a step and of parts of a step,
/// and how far back a read may start its patch.
struct Soft {
    spread: f64,
    kernels: Kernels,
    /// How far behind p a patch may start (world units), and the patch's largest radius in
    /// nodes (what the stored planes hold beyond the kept bounds' part).
    reach: f64,
    radius: usize,
}

impl<'f> LightField<'f> {
    /// Solves the light toward `l` (normalised here) with soft-shadow spread `spread` (R, world
    /// units; 0: hard shadows) at `fine`ness; None when the job was cancelled.
    pub fn new(
        field: &'f Field<'f>,
        l: DVec3,
        spread: f64,
        fine: Fineness,
        job: &Job,
    ) -> Option<Self> {
        let l = l.normalize();
        let vox = field.vol.min_voxel_size();
        let (coarse_dx, coarse_h) = (fine.across * vox, fine.step * vox);
        let (mut dx, mut h) = (coarse_dx, coarse_h);
        if spread > 0.0 {
            // Finer by what brings the densest matter's optical depth across a voxel to
            // SOFT_DEPTH_ACROSS (SOFT_DEPTH_AT_FACE at the kept region's faces) and over a
            // default step to SOFT_DEPTH_STEP (factors that do not depend on the fineness, so
            // that halving halves both).
            let sigma = field.sigma_max();
            let depth = sigma.max(1e-300) * vox;
            let face = field.sigma_max_at_faces().unwrap_or(sigma).max(1e-300) * vox;
            dx *= (SOFT_DEPTH_ACROSS / depth)
                .min(SOFT_DEPTH_AT_FACE / face)
                .clamp(SOFT_FINEST, 1.0);
            h *=
                (SOFT_DEPTH_STEP / (depth * Fineness::default().step)).clamp(SOFT_FINEST_STEP, 1.0);
        }
        let k = fine.steps_per_plane.max(1) as usize;
        let mut grid = Grid::new(field, l, spread, dx, h, k);
        if let Some(g) = &grid {
            // Refinement past the store's budget is given back, across and along alike (the
            // store grows as the inverse of dx^2 h), never coarser than the fineness asked.
            let over = (g.total * 2) as f64 / SOFT_STORE_BUDGET as f64;
            if spread > 0.0 && over > 1.0 && (dx < coarse_dx || h < coarse_h) {
                let c = over.cbrt();
                grid = Grid::new(
                    field,
                    l,
                    spread,
                    (dx * c).min(coarse_dx),
                    (h * c).min(coarse_h),
                    k,
                );
            }
        }
        let Some(g) = grid else {
            // Nothing is kept: nothing casts a shadow, and nothing is seen.
            return Some(Self::empty(field, l, Frame::across(l, dx, h, k)));
        };
        let store = if g.total * 4 <= F32_STORE_LIMIT {
            Store::F32(Vec::with_capacity(g.total))
        } else {
            Store::F16(Vec::with_capacity(g.total))
        };
        let stats = LightStats {
            nodes: [g.frame.nx, g.frame.ny],
            dx: g.frame.dx,
            steps: g.steps,
            h: g.frame.h,
            planes: g.planes.len(),
            bytes: g.total * if matches!(store, Store::F32(_)) { 4 } else { 2 },
            f16: matches!(store, Store::F16(_)),
        };
        let march = March::new(field, &g, spread);
        let mut lf = LightField {
            field,
            l,
            frame: g.frame,
            planes: g.planes,
            store,
            stats,
            soft: g.soft,
        };
        march.run(&mut lf, job)?;
        Some(lf)
    }

    fn empty(field: &'f Field<'f>, l: DVec3, frame: Frame) -> Self {
        LightField {
            field,
            l,
            frame,
            planes: Vec::new(),
            store: Store::F32(Vec::new()),
            stats: LightStats {
                nodes: [0, 0],
                dx: frame.dx,
                steps: 0,
                h: frame.h,
                planes: 0,
                bytes: 0,
                f16: false,
            },
            soft: None,
        }
    }

    pub fn stats(&self) -> LightStats {
        self.stats
    }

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

    fn soft_within(&self, soft: &Soft, p: DVec3, tol: f64) -> f64 {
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
    fn read_cubic(&self, k: usize, x: f64, y: f64) -> (f64, f64) {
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

/// `-ln I`, what the planes hold (I is never 0 in the march; the floor only guards the log).
fn optical(x: f64) -> f64 {
    -x.max(1e-300).ln()
}

/// The bounds across the light (`[x0, x1, y0, y1]`) of the part of the box `[lo, hi]` at depths
/// `ua..ub`: its corners there and where its edges cross the two depths. None where the depths
/// miss the box.
fn section(fr: &Frame, lo: DVec3, hi: DVec3, ua: f64, ub: f64) -> Option<[f64; 4]> {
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
fn plane_rects(fr: &Frame, lo: DVec3, hi: DVec3, count: usize, soft: (f64, usize)) -> Vec<Plane> {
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

/// The march's state: I on every node, each node's kept depths, the blur kernels.
struct March {
    frame: Frame,
    lo: DVec3,
    hi: DVec3,
    margin: f64,
    /// Soft shadows' spread, the kept bounds' footprint across the light, where the march
    /// ends, and the nodes a stored plane holds beyond the kept bounds (see [`plane_rects`]).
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
    fn new(field: &Field, g: &Grid, spread: f64) -> Self {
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
    fn run(&self, lf: &mut LightField, job: &Job) -> Option<()> {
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

impl Soft {
    /// For spread R on the grid `fr`, the light crossing `depth` of the kept bounds.
    fn new(spread: f64, fr: &Frame, depth: f64) -> Self {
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

/// Blurs the square `side x side` field `v` by `kern` along both axes, the edge's values taken
/// beyond it.
fn blur_clamped(v: &mut [f64], tmp: &mut [f64], side: usize, kern: &[f64]) {
    if kern.len() == 1 {
        return;
    }
    let rad = kern.len() / 2;
    let at = |i: usize, k: usize| (i + k).saturating_sub(rad).min(side - 1);
    for j in 0..side {
        let row = &v[j * side..(j + 1) * side];
        for i in 0..side {
            tmp[j * side + i] = kern
                .iter()
                .enumerate()
                .map(|(k, w)| w * row[at(i, k)])
                .sum();
        }
    }
    for j in 0..side {
        for i in 0..side {
            v[j * side + i] = kern
                .iter()
                .enumerate()
                .map(|(k, w)| w * tmp[at(j, k) * side + i])
                .sum();
        }
    }
}

/// The discrete Gaussian `e^-t I_n(t)` (I_n the modified Bessel function): the exact solution,
/// after a time t in nodes squared, of diffusion with the Laplacian's central differences, so
/// its variance is exactly t at any t, small or large. Taps `-r..=r`, centre at index r.
pub fn discrete_gaussian(t: f64) -> Vec<f64> {
    if t <= 0.0 {
        return vec![1.0];
    }
    let ln_half = (0.5 * t).ln();
    let tap = |n: usize| {
        // Sum over k of (t/2)^(2k+n) / (k! (k+n)!) e^-t, each term from the last in logs.
        let mut ln_term = n as f64 * ln_half - (1..=n).map(|i| (i as f64).ln()).sum::<f64>() - t;
        let mut sum = 0.0;
        for k in 0.. {
            let term = ln_term.exp();
            sum += term;
            if k as f64 > 0.5 * t && term < 1e-17 * sum.max(1e-300) {
                break;
            }
            ln_term += 2.0 * ln_half - ((k + 1) as f64).ln() - ((k + 1 + n) as f64).ln();
        }
        sum
    };
    let mut side = vec![tap(0)];
    loop {
        let w = tap(side.len());
        if w < KERNEL_CUTOFF || side.len() > 100_000 {
            break;
        }
        side.push(w);
    }
    let mut k: Vec<f64> = side.iter().rev().chain(&side[1..]).copied().collect();
    let total: f64 = k.iter().sum();
    k.iter_mut().for_each(|w| *w /= total);
    k
}

/// Blurs the nodes `[i0, i1) x [j0, j1)` of the row-major field `v` (rows of `nx`) by the
/// kernel along x, then along y, reading 1 beyond the rectangle (the light far from the box).
fn blur_rect(v: &mut [f64], scratch: &mut [f64], nx: usize, r: [usize; 4], kern: &[f64]) {
    let [i0, i1, j0, j1] = r;
    if i1 <= i0 || j1 <= j0 {
        return;
    }
    let rad = kern.len() / 2;
    let w = i1 - i0;
    // The kernel is symmetric: each pair of taps adds its weight times the two values it
    // takes, whole rows at a time.
    v[j0 * nx..j1 * nx].par_chunks_mut(nx).for_each_init(
        || vec![1.0f64; w + 2 * rad],
        |line, row| {
            line[rad..rad + w].copy_from_slice(&row[i0..i1]);
            let out = &mut row[i0..i1];
            let mid = kern[rad];
            out.iter_mut()
                .zip(&line[rad..rad + w])
                .for_each(|(o, x)| *o = mid * x);
            for (t, &kw) in kern.iter().enumerate().take(rad) {
                let (a, b) = (&line[t..t + w], &line[2 * rad - t..2 * rad - t + w]);
                out.iter_mut()
                    .zip(a.iter().zip(b))
                    .for_each(|(o, (x, y))| *o += kw * (x + y));
            }
        },
    );
    scratch[j0 * nx..j1 * nx].copy_from_slice(&v[j0 * nx..j1 * nx]);
    let src = &*scratch;
    let row_of = |jr: isize| -> Option<&[f64]> {
        (jr >= j0 as isize && jr < j1 as isize)
            .then(|| &src[jr as usize * nx + i0..jr as usize * nx + i1])
    };
    v[j0 * nx..j1 * nx]
        .par_chunks_mut(nx)
        .enumerate()
        .for_each(|(jj, row)| {
            let j = (j0 + jj) as isize;
            let out = &mut row[i0..i1];
            let mid = kern[rad];
            let centre = row_of(j).expect("the row itself is inside");
            out.iter_mut().zip(centre).for_each(|(o, x)| *o = mid * x);
            for (t, &kw) in kern.iter().enumerate().take(rad) {
                let off = (rad - t) as isize;
                match (row_of(j - off), row_of(j + off)) {
                    (Some(a), Some(b)) => out
                        .iter_mut()
                        .zip(a.iter().zip(b))
                        .for_each(|(o, (x, y))| *o += kw * (x + y)),
                    (Some(a), None) | (None, Some(a)) => out
                        .iter_mut()
                        .zip(a)
                        .for_each(|(o, x)| *o += kw * (x + 1.0)),
                    (None, None) => out.iter_mut().for_each(|o| *o += 2.0 * kw),
                }
            }
        });
}
