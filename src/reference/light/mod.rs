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

//!
//! The pieces: the light's frame, its stored planes and the box's sections across the light
//! (`frame`); the march through the volume (`march`); the blurs and their kernel (`blur`); a
//! hard shadow's reads of the planes (`read`); a soft shadow's reads and the patch march they
//! fall back on (`soft`). Here: the solver's fineness constants, the grid it marches on, and
//! [`LightField::new`], which sizes the grid and runs the march.

pub mod blur;
mod frame;
mod march;
mod read;
mod soft;

use glam::DVec3;

use super::{Field, Fineness, Job};
use crate::model::scene::box_corners;
use frame::{plane_rects, section, Frame, Plane, Store};
use march::March;
use soft::Soft;

/// Stored planes above this many bytes as f32 are kept as f16 instead (relative error 2^-11,
/// an eighth of an 8-bit level at full light): a 301x370x316 volume's field stays a few
/// hundred MB.
const F32_STORE_LIMIT: usize = 256 << 20;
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
        let vox = field.min_voxel_size();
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
}
