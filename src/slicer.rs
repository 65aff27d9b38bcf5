//! CPU slicer (the paper's Algorithm 1): planes perpendicular to an axis cut the volume box into convex polygons.

use glam::DVec3;

use crate::scene::box_corners;

/// One vertex of slice geometry: world position plus the index of the slice it belongs to
/// (the tag MSPP uses to pick a light-buffer attachment). Mirrors `SliceVertex` in `shaders/common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SliceVertex {
    pub pos: [f32; 3],
    pub slice: u32,
}
const _: () = assert!(std::mem::size_of::<SliceVertex>() == 16);

/// All slices of one stack, triangulated, ordered along the sweep direction (first slice has
/// the smallest `sweep . p`), with the vertex range of every slice so any run of consecutive
/// slices (a "geometry node") is one contiguous draw.
#[derive(Clone, Debug)]
pub struct SliceStack {
    /// Unit direction the slices advance along.
    pub sweep: DVec3,
    /// Slices kept (non-empty), tagged `0..count` in the vertices.
    pub count: u32,
    /// Slices asked for across the whole box, and how many leading ones were empty and dropped.
    pub requested: u32,
    pub skipped: u32,
    /// Distance between consecutive slices along `sweep`.
    pub spacing: f64,
    /// Position (`sweep . p`) of the first slice.
    pub first: f64,
    /// Triangle-list vertices of every slice, slice after slice.
    pub vertices: Vec<SliceVertex>,
    /// `slice_start[i]..slice_start[i + 1]` are slice i's vertices; length `count + 1`.
    pub slice_start: Vec<u32>,
    /// The convex polygon of every slice (3 to 6 corners, counter-clockwise around `sweep`).
    pub polygons: Vec<Vec<DVec3>>,
}

/// Box edges as pairs of corner indices (corners as in [`box_corners`]).
const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7), // along x
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7), // along y
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7), // along z
];

/// The polygon where the plane `n . p = t` cuts the box `[-e/2, e/2]`, corners ordered
/// counter-clockwise seen from `+n`. Empty when the plane misses the box.
pub fn cut_box(e: DVec3, n: DVec3, t: f64) -> Vec<DVec3> {
    cut_aabb(-0.5 * e, 0.5 * e, n, t)
}

/// [`cut_box`] for any axis-aligned box `[lo, hi]`.
pub fn cut_aabb(lo: DVec3, hi: DVec3, n: DVec3, t: f64) -> Vec<DVec3> {
    let c: [DVec3; 8] = box_corners(hi - lo).map(|p| p + 0.5 * (lo + hi));
    let mut pts: Vec<DVec3> = Vec::with_capacity(6);
    for (a, b) in EDGES {
        let (da, db) = (n.dot(c[a]) - t, n.dot(c[b]) - t);
        if (da <= 0.0 && db >= 0.0) || (da >= 0.0 && db <= 0.0) {
            if da == db {
                continue; // edge lies in the plane: its ends come from the neighbouring edges
            }
            let lambda = da / (da - db);
            let p = c[a] + (c[b] - c[a]) * lambda;
            // A plane through a corner meets three edges there: keep the point once.
            if !pts.iter().any(|q| q.distance_squared(p) < 1e-20) {
                pts.push(p);
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    let centre = pts.iter().copied().sum::<DVec3>() / pts.len() as f64;
    let u = (pts[0] - centre).normalize();
    let v = n.cross(u);
    pts.sort_by(|p, q| {
        let ap = (p - centre).dot(v).atan2((p - centre).dot(u));
        let aq = (q - centre).dot(v).atan2((q - centre).dot(u));
        ap.total_cmp(&aq)
    });
    pts
}

impl SliceStack {
    /// `count` slices perpendicular to `sweep` spanning the box's extent along it, each at the
    /// centre of its own slab of thickness `spacing` (midpoint rule).
    pub fn new(e: DVec3, sweep: DVec3, count: u32) -> SliceStack {
        let mut stack = SliceStack {
            sweep: sweep.normalize(),
            count: 0,
            requested: 0,
            skipped: 0,
            spacing: 0.0,
            first: 0.0,
            vertices: Vec::new(),
            slice_start: vec![0],
            polygons: Vec::new(),
        };
        stack.rebuild(e, sweep, count);
        stack
    }

    /// Recomputes in place, reusing the allocations (the viewer rebuilds whenever the axis moves).
    pub fn rebuild(&mut self, e: DVec3, sweep: DVec3, count: u32) {
        self.rebuild_clipped(e, (-0.5 * e, 0.5 * e), sweep, count);
    }

    /// Like [`SliceStack::rebuild`], but each slice is cut from the sub-box `clip` only, and the
    /// empty slices before and after it are dropped: the planes stay where the whole box puts
    /// them (same spacing, same picture), and empty space costs nothing. `skipped` tells how
    /// many leading slices were dropped; `count` is then the slices left.
    pub fn rebuild_clipped(&mut self, e: DVec3, clip: (DVec3, DVec3), sweep: DVec3, count: u32) {
        let s = sweep.normalize();
        let count = count.max(1);
        let (lo, hi) = box_corners(e)
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), c| {
                (lo.min(s.dot(*c)), hi.max(s.dot(*c)))
            });
        let d = (hi - lo) / count as f64;
        self.sweep = s;
        self.count = count;
        self.spacing = d;
        self.first = lo + 0.5 * d;
        self.vertices.clear();
        self.slice_start.clear();
        self.slice_start.push(0);
        self.polygons.clear();
        self.requested = count;
        self.skipped = 0;
        let mut kept = 0u32;
        for i in 0..count {
            let poly = cut_aabb(clip.0, clip.1, s, lo + (i as f64 + 0.5) * d);
            if poly.is_empty() {
                if kept == 0 {
                    self.skipped += 1;
                    continue;
                }
                break; // a convex box: once slices stop hitting it, the rest miss it too
            }
            for k in 1..poly.len() - 1 {
                for p in [poly[0], poly[k], poly[k + 1]] {
                    self.vertices.push(SliceVertex {
                        pos: p.as_vec3().to_array(),
                        slice: kept,
                    });
                }
            }
            self.polygons.push(poly);
            self.slice_start.push(self.vertices.len() as u32);
            kept += 1;
        }
        self.count = kept;
        self.first = lo + (self.skipped as f64 + 0.5) * d;
    }

    /// Vertex range of slices `a..b` (a geometry node).
    pub fn vertex_range(&self, a: u32, b: u32) -> std::ops::Range<u32> {
        self.slice_start[a as usize]..self.slice_start[b.min(self.count) as usize]
    }

    /// The geometry nodes for `m` slices per pass: `[0, m), [m, 2m), ...`, the last one short.
    pub fn groups(&self, m: u32) -> impl Iterator<Item = (u32, u32)> + '_ {
        let m = m.max(1);
        (0..self.count.div_ceil(m)).map(move |g| (g * m, ((g + 1) * m).min(self.count)))
    }

    /// Area of slice i's polygon.
    pub fn area(&self, i: usize) -> f64 {
        let p = &self.polygons[i];
        let mut a = DVec3::ZERO;
        for k in 0..p.len() {
            a += p[k].cross(p[(k + 1) % p.len()]);
        }
        0.5 * a.dot(self.sweep).abs()
    }
}
