//! CPU slicer (the paper's Algorithm 1): planes perpendicular to an axis cut the volume box into convex polygons.

use glam::DVec3;

use rayon::prelude::*;

use crate::model::cut::Region;
use crate::model::scene::box_corners;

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
/// slices (a "geometry node") is one contiguous draw. A slice is one convex polygon cut from a
/// box, or several (one per visible brick) that meet edge to edge.
#[derive(Clone, Debug)]
pub struct SliceStack {
    /// Unit direction the slices advance along.
    pub sweep: DVec3,
    /// Slices kept (from the first non-empty one to the last), tagged `0..count` in the vertices.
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
    /// Corners of every convex piece (3 to 6, counter-clockwise around `sweep`), piece after piece.
    corners: Vec<DVec3>,
    /// `piece_end[k]`: where piece k's corners end in `corners`.
    piece_end: Vec<u32>,
    /// `slice_pieces[i]..slice_pieces[i + 1]` are slice i's pieces; length `count + 1`.
    slice_pieces: Vec<u32>,
}

/// Disjoint boxes to cut slices from (the visible bricks, or one box), with an id that changes
/// whenever they do, so geometry built from them can tell it is still right.
#[derive(Clone, Debug)]
pub struct BoxSet {
    pub id: u64,
    pub boxes: Vec<(DVec3, DVec3)>,
}

impl BoxSet {
    pub fn new(boxes: Vec<(DVec3, DVec3)>) -> Self {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        BoxSet {
            id: NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            boxes,
        }
    }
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

/// Least and greatest `s . p` over the box `[lo, hi]`.
fn box_range(lo: DVec3, hi: DVec3, s: DVec3) -> (f64, f64) {
    let (mut mn, mut mx) = (0.0, 0.0);
    for a in 0..3 {
        let (p, q) = (s[a] * lo[a], s[a] * hi[a]);
        mn += p.min(q);
        mx += p.max(q);
    }
    (mn, mx)
}

/// The corners of `[lo, hi]` in [`box_corners`]' order, each coordinate taken as it is from `lo`
/// or `hi` (not recomputed), so boxes that share a face share its corners to the last bit.
fn exact_corners(lo: DVec3, hi: DVec3) -> [DVec3; 8] {
    std::array::from_fn(|i| {
        DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// [`cut_box`] for any axis-aligned box `[lo, hi]`. Each point is found on a box edge walked
/// from its low corner to its high one, so boxes that share an edge find the same point there.
pub fn cut_aabb(lo: DVec3, hi: DVec3, n: DVec3, t: f64) -> Vec<DVec3> {
    let c = exact_corners(lo, hi);
    let mut pts: Vec<DVec3> = Vec::with_capacity(6);
    for (a, b) in EDGES {
        let (da, db) = (n.dot(c[a]) - t, n.dot(c[b]) - t);
        if (da <= 0.0 && db >= 0.0) || (da >= 0.0 && db <= 0.0) {
            if da == db {
                continue; // edge lies in the plane: its ends come from the neighbouring edges
            }
            let lambda = da / (da - db);
            let p = c[a] + (c[b] - c[a]) * lambda;
            // A plane through a corner meets three edges there: keep the point once. Only exact
            // repeats are merged: merging near ones would pick one of them by edge order, and a
            // neighbouring box, which walks its edges in another order, might pick another.
            if !pts.contains(&p) {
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
            corners: Vec::new(),
            piece_end: Vec::new(),
            slice_pieces: vec![0],
        };
        stack.rebuild(e, sweep, count);
        stack
    }

    /// Recomputes in place, reusing the allocations (the viewer rebuilds whenever the axis moves).
    pub fn rebuild(&mut self, e: DVec3, sweep: DVec3, count: u32) {
        self.rebuild_boxes(e, &[(-0.5 * e, 0.5 * e)], &[], sweep, count);
    }

    /// Like [`SliceStack::rebuild`], but each slice is cut from the sub-box `clip` only, and the
    /// empty slices before and after it are dropped: the planes stay where the whole box puts
    /// them (same spacing, same picture), and empty space costs nothing. `skipped` tells how
    /// many leading slices were dropped; `count` is then the slices left.
    pub fn rebuild_clipped(&mut self, e: DVec3, clip: (DVec3, DVec3), sweep: DVec3, count: u32) {
        self.rebuild_boxes(e, &[clip], &[], sweep, count);
    }

    /// Like [`SliceStack::rebuild_clipped`] for a set of disjoint boxes (the visible bricks): a
    /// slice is the pieces cut from every box it meets. Boxes that touch must share their faces
    /// to the last bit: the pieces then share their edges' vertices, and the rasteriser covers
    /// every pixel of the slice once. A plane through a shared face belongs to the box above it.
    /// Each piece is then cut by the clip half-spaces `planes` (`n . p >= d`, see
    /// [`Region::clip_polygon`]), and slices left without a piece at either end are dropped.
    pub fn rebuild_boxes(
        &mut self,
        e: DVec3,
        boxes: &[(DVec3, DVec3)],
        planes: &[(DVec3, f64)],
        sweep: DVec3,
        count: u32,
    ) {
        let s = sweep.normalize();
        let count = count.max(1);
        let (lo, hi) = box_corners(e)
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), c| {
                (lo.min(s.dot(*c)), hi.max(s.dot(*c)))
            });
        let d = (hi - lo) / count as f64;
        self.sweep = s;
        self.spacing = d;
        self.requested = count;
        let plane = |i: u32| lo + (i as f64 + 0.5) * d;
        // Which planes meet each box: those with t in [min, max) of the box along s.
        let mut by_slice: Vec<Vec<u32>> = vec![Vec::new(); count as usize];
        for (k, (blo, bhi)) in boxes.iter().enumerate() {
            let (mn, mx) = box_range(*blo, *bhi, s);
            let first = (((mn - lo) / d - 0.5).ceil().max(0.0)) as u32;
            for i in first..count {
                let t = plane(i);
                if t >= mx {
                    break;
                }
                if t >= mn {
                    by_slice[i as usize].push(k as u32);
                }
            }
        }
        let first = by_slice.iter().position(|b| !b.is_empty());
        let last = by_slice.iter().rposition(|b| !b.is_empty());
        let (first, last) = match (first, last) {
            (Some(f), Some(l)) => (f as u32, l as u32),
            _ => (count, count - 1),
        };
        let clip = Region {
            lo: DVec3::splat(f64::MIN),
            hi: DVec3::splat(f64::MAX),
            planes: planes.to_vec(),
            cropped: false,
        };
        // Cut the slices in parallel, then lay them out in order.
        let mut cut: Vec<(Vec<DVec3>, Vec<u32>)> = (first..=last)
            .into_par_iter()
            .map(|i| {
                let t = plane(i);
                let (mut corners, mut ends) = (Vec::new(), Vec::new());
                for &k in &by_slice[i as usize] {
                    let (blo, bhi) = boxes[k as usize];
                    let mut poly = cut_aabb(blo, bhi, s, t);
                    if !planes.is_empty() {
                        poly = clip.clip_polygon(&poly);
                    }
                    if poly.len() >= 3 {
                        corners.extend(poly);
                        ends.push(corners.len() as u32);
                    }
                }
                (corners, ends)
            })
            .collect();
        // A plane may leave the first or last slices with nothing: they are not drawn.
        let mut first = first;
        if !planes.is_empty() {
            let lead = cut.iter().take_while(|c| c.1.is_empty()).count();
            cut.drain(..lead);
            while cut.last().is_some_and(|c| c.1.is_empty()) {
                cut.pop();
            }
            first += lead as u32;
        }
        self.vertices.clear();
        self.slice_start.clear();
        self.slice_start.push(0);
        self.corners.clear();
        self.piece_end.clear();
        self.slice_pieces.clear();
        self.slice_pieces.push(0);
        for (j, (corners, ends)) in cut.iter().enumerate() {
            let mut start = 0usize;
            for &end in ends {
                let poly = &corners[start..end as usize];
                for k in 1..poly.len() - 1 {
                    for p in [poly[0], poly[k], poly[k + 1]] {
                        self.vertices.push(SliceVertex {
                            pos: p.as_vec3().to_array(),
                            slice: j as u32,
                        });
                    }
                }
                self.corners.extend_from_slice(poly);
                self.piece_end.push(self.corners.len() as u32);
                start = end as usize;
            }
            self.slice_start.push(self.vertices.len() as u32);
            self.slice_pieces.push(self.piece_end.len() as u32);
        }
        self.count = cut.len() as u32;
        self.skipped = first.min(count);
        self.first = lo + (self.skipped as f64 + 0.5) * d;
    }

    /// The convex pieces of slice i.
    pub fn pieces(&self, i: usize) -> impl Iterator<Item = &[DVec3]> + '_ {
        let (a, b) = (
            self.slice_pieces[i] as usize,
            self.slice_pieces[i + 1] as usize,
        );
        (a..b).map(move |k| {
            let start = if k == 0 {
                0
            } else {
                self.piece_end[k - 1] as usize
            };
            &self.corners[start..self.piece_end[k] as usize]
        })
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

    /// Area of slice i (all its pieces).
    pub fn area(&self, i: usize) -> f64 {
        self.pieces(i)
            .map(|p| {
                let mut a = DVec3::ZERO;
                for k in 0..p.len() {
                    a += p[k].cross(p[(k + 1) % p.len()]);
                }
                0.5 * a.dot(self.sweep).abs()
            })
            .sum()
    }
}

/// Bit patterns of what a stack was built from: box, sweep, count, box set id, clip planes.
type StackKey = ([u64; 3], [u64; 3], u32, u64, Vec<u64>);

/// A slice stack kept while what it was built from stays: the box, the sweep, the count and the
/// box set (by id). Frame setup updates it; the GPU copy is uploaded only when `version` moves.
#[derive(Clone, Debug)]
pub struct KeptStack {
    pub stack: SliceStack,
    key: Option<StackKey>,
    /// Counts the rebuilds.
    pub version: u64,
}

impl Default for KeptStack {
    fn default() -> Self {
        KeptStack {
            stack: SliceStack::new(DVec3::ONE, DVec3::Z, 1),
            key: None,
            version: 0,
        }
    }
}

impl KeptStack {
    /// Makes the stack hold `count` slices of the box `e` along `sweep`, cut from the boxes of
    /// `visible` and by `region`'s planes; nothing is done when those are what it was built from
    /// (bit for bit).
    pub fn update(
        &mut self,
        e: DVec3,
        visible: &BoxSet,
        region: &Region,
        sweep: DVec3,
        count: u32,
    ) {
        let bits = |v: DVec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let planes = region
            .planes
            .iter()
            .flat_map(|(n, d)| bits(*n).into_iter().chain([d.to_bits()]))
            .collect();
        let key = (bits(e), bits(sweep), count, visible.id, planes);
        if self.key.as_ref() != Some(&key) {
            self.stack
                .rebuild_boxes(e, &visible.boxes, &region.planes, sweep, count);
            self.key = Some(key);
            self.version += 1;
        }
    }
}
