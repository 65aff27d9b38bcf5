//! TF-aware empty-space skipping: which bricks of the volume the TF can make visible, and the
//! smallest box outside which it makes the volume invisible.

use glam::DVec3;
use rayon::prelude::*;

use crate::model::transfer::TransferFunction;
use crate::volume::slab::BRICK;
use crate::volume::Volume;

const BINS: usize = 1024;

/// Which value ranges the TF makes visible, for interval queries: `prefix[k]` counts visible
/// bins below k. A bin is visible when alpha > 0 anywhere in it (alpha is piecewise linear, so
/// checking its ends and the control points inside is exact).
struct VisibleBins {
    prefix: Vec<u32>,
}

impl VisibleBins {
    fn new(tf: &TransferFunction) -> Self {
        let mut prefix = vec![0u32; BINS + 1];
        for k in 0..BINS {
            let (a, b) = (k as f64 / BINS as f64, (k + 1) as f64 / BINS as f64);
            let inside = tf
                .points
                .iter()
                .any(|p| p[0] >= a && p[0] <= b && p[4] > 0.0);
            let vis = inside || tf.eval(a).alpha > 0.0 || tf.eval(b).alpha > 0.0;
            prefix[k + 1] = prefix[k] + vis as u32;
        }
        VisibleBins { prefix }
    }

    /// Whether any value in `[lo, hi]` is visible.
    fn any(&self, lo: f32, hi: f32) -> bool {
        let bin = |v: f32| ((v.clamp(0.0, 1.0) * BINS as f32) as usize).min(BINS - 1);
        self.prefix[bin(hi) + 1] > self.prefix[bin(lo)]
    }
}

/// The volume cut into bricks of [`BRICK`]^3 voxels, each with the range of values its points can
/// take, and the set a TF makes visible. The ranges are computed once per volume; a new TF only
/// tests them, so the visible set follows a TF point as it is dragged.
#[derive(Clone, Debug)]
pub struct Bricks {
    dims: [u32; 3],
    extent: DVec3,
    /// Bricks per axis.
    pub grid: [u32; 3],
    /// Least and greatest value any point of each brick can take (trilinear interpolation of the
    /// voxels around it), x fastest.
    ranges: Vec<(f32, f32)>,
    /// Visible under the current TF, by brick index.
    visible: Vec<bool>,
    /// The smallest box holding every visible point (None: nothing is visible).
    bounds: Option<(DVec3, DVec3)>,
    /// Bricks the scene's layers show, whatever the base's TF (empty: no layers), and the box
    /// around what they show: empty-space skipping keeps the union of what every layer shows.
    layer_marks: Vec<bool>,
    layer_bounds: Option<(DVec3, DVec3)>,
}

impl Bricks {
    /// The bricks of a volume; of a slab, the whole volume's grid with only the slab's own
    /// bricks possibly visible (its cuts lie on brick faces, so they are the whole's bricks).
    pub fn new(vol: &Volume) -> Self {
        let dims = vol.whole_dims();
        let grid = dims.map(|d| d.div_ceil(BRICK));
        let [gx, gy, gz] = grid.map(|g| g as usize);
        // A slab's bricks: those its light passes reach (its own and the margins beside), each
        // ranged over the layers held (the part beyond is never drawn).
        let (first, lit, held) = vol.part.map_or((0, (0, dims[2]), dims[2]), |p| {
            (p.first, p.lit, p.first + p.count)
        });
        let ranges = (0..gx * gy * gz)
            .into_par_iter()
            .map(|b| {
                let g = [b % gx, (b / gx) % gy, b / (gx * gy)];
                let z0 = g[2] as u32 * BRICK;
                if z0 + BRICK <= lit.0 || z0 >= lit.1 {
                    // Another slab's: never visible here.
                    return (f32::MAX, f32::MIN);
                }
                // A point of brick [i0, i1) (voxel faces) interpolates the voxel centres from
                // i0 - 1 to i1 (clamped to the volume).
                let span = |a: usize| {
                    let mut i0 = (g[a] as u32 * BRICK).saturating_sub(1);
                    let mut i1 = ((g[a] as u32 + 1) * BRICK).min(dims[a] - 1);
                    if a == 2 {
                        (i0, i1) = (i0.max(first), i1.min(held - 1));
                    }
                    i0 as usize..=i1 as usize
                };
                let (mut mn, mut mx) = (f32::MAX, f32::MIN);
                for z in span(2) {
                    for y in span(1) {
                        for x in span(0) {
                            let v = vol.at(x, y, z - first as usize);
                            mn = mn.min(v);
                            mx = mx.max(v);
                        }
                    }
                }
                (mn, mx)
            })
            .collect::<Vec<_>>();
        let n = ranges.len();
        Bricks {
            dims,
            extent: DVec3::from_array(vol.extent()),
            grid,
            ranges,
            visible: vec![false; n],
            bounds: None,
            layer_marks: Vec::new(),
            layer_bounds: None,
        }
    }

    /// What the layers show, as world boxes (`Layer::visible_boxes`): the bricks they meet stay
    /// visible under any TF of the base, and the bounds hold them. Then the TF's set again.
    pub fn set_layers(&mut self, vol: &Volume, tf: &TransferFunction, boxes: &[(DVec3, DVec3)]) {
        let h = 0.5 * self.extent;
        let mut marks = vec![false; self.visible.len()];
        let mut bounds: Option<(DVec3, DVec3)> = None;
        let [gx, gy, _] = self.grid.map(|g| g as usize);
        for &(lo, hi) in boxes {
            let (lo, hi) = (lo.max(-h), hi.min(h));
            if !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z) {
                continue;
            }
            bounds = Some(bounds.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
            let brick = |p: DVec3, a: usize| {
                let v = (p[a] / self.extent[a] + 0.5) * self.dims[a] as f64;
                ((v.max(0.0) as u32) / BRICK).min(self.grid[a] - 1) as usize
            };
            for z in brick(lo, 2)..=brick(hi, 2) {
                for y in brick(lo, 1)..=brick(hi, 1) {
                    for x in brick(lo, 0)..=brick(hi, 0) {
                        marks[x + gx * (y + gy * z)] = true;
                    }
                }
            }
        }
        self.layer_marks = if boxes.is_empty() { Vec::new() } else { marks };
        self.layer_bounds = bounds;
        self.set_tf(vol, tf);
    }

    /// Bricks and bounds for a new TF.
    pub fn set_tf(&mut self, vol: &Volume, tf: &TransferFunction) {
        let bins = VisibleBins::new(tf);
        for (v, r) in self.visible.iter_mut().zip(&self.ranges) {
            *v = bins.any(r.0, r.1);
        }
        self.bounds = cell_bounds(vol, &bins, |x, y, z| {
            let [gx, gy, _] = self.grid.map(|g| g as usize);
            let b = |i: usize| i / BRICK as usize;
            self.visible[b(x) + gx * (b(y) + gy * b(z))]
        });
        if let Some((lo, hi)) = self.layer_bounds {
            for (v, m) in self.visible.iter_mut().zip(&self.layer_marks) {
                *v |= *m;
            }
            self.bounds = Some(
                self.bounds
                    .map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))),
            );
        }
    }

    /// Which bricks are visible, a byte each (255 visible, 0 empty), x fastest over
    /// [`Bricks::grid`]: the rays' empty-space skipping reads it as a texture.
    pub fn visible_mask(&self) -> Vec<u8> {
        self.visible
            .iter()
            .map(|&v| if v { 255 } else { 0 })
            .collect()
    }

    /// The smallest box holding every visible point (None: nothing is visible).
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        self.bounds
    }

    /// Replaces the visible bounds: a slab's with the whole volume's (the union of every
    /// slab's), so boxes are cut, and light buffers framed, as for the whole.
    pub fn set_bounds(&mut self, bounds: Option<(DVec3, DVec3)>) {
        self.bounds = bounds;
    }

    /// Fraction of the volume's voxels in visible bricks.
    pub fn visible_fraction(&self) -> f64 {
        let mut vox = 0u64;
        for (b, _) in self.visible.iter().enumerate().filter(|(_, v)| **v) {
            let (lo, hi) = self.voxel_box(b);
            vox += (0..3).map(|a| (hi[a] - lo[a]) as u64).product::<u64>();
        }
        vox as f64 / self.dims.iter().map(|&d| d as u64).product::<u64>() as f64
    }

    /// Voxel faces `[lo, hi)` of brick `b`.
    fn voxel_box(&self, b: usize) -> ([u32; 3], [u32; 3]) {
        let [gx, gy, _] = self.grid.map(|g| g as usize);
        let g = [b % gx, (b / gx) % gy, b / (gx * gy)].map(|x| x as u32);
        let lo = [0, 1, 2].map(|a| g[a] * BRICK);
        let hi = [0, 1, 2].map(|a| ((g[a] + 1) * BRICK).min(self.dims[a]));
        (lo, hi)
    }

    /// World position of voxel face `i` along axis `a`. Neighbouring bricks compute their shared
    /// face with this one function, so it is the same number to the last bit in both.
    fn face(&self, a: usize, i: u32) -> f64 {
        (i as f64 / self.dims[a] as f64 - 0.5) * self.extent[a]
    }

    /// The world box of voxel layers `[lo, hi)` along z, the whole box across: a slab's own
    /// part, whose faces are its neighbours' to the last bit (`Bricks::face`).
    pub fn layer_box(&self, lo: u32, hi: u32) -> (DVec3, DVec3) {
        let h = 0.5 * self.extent;
        (
            DVec3::new(-h.x, -h.y, self.face(2, lo)),
            DVec3::new(h.x, h.y, self.face(2, hi)),
        )
    }

    /// World boxes of the visible bricks, cut to the visible bounds. Bricks that touch share
    /// their faces exactly (see `Bricks::face`), so slices cut from them meet without cracks or
    /// overlaps.
    pub fn boxes(&self) -> Vec<(DVec3, DVec3)> {
        self.boxes_within(0.0)
    }

    /// [`Bricks::bounds`] grown by `dist` (world units) on every side, within the volume: where
    /// a slab reaching `dist` from its slice can meet what is visible.
    pub fn bounds_within(&self, dist: f64) -> Option<(DVec3, DVec3)> {
        let (lo, hi) = self.bounds?;
        let h = 0.5 * self.extent;
        Some(((lo - dist).max(-h), (hi + dist).min(h)))
    }

    /// World box of brick `b`.
    fn world_box(&self, b: usize) -> (DVec3, DVec3) {
        let (lo, hi) = self.voxel_box(b);
        let w =
            |i: [u32; 3]| DVec3::new(self.face(0, i[0]), self.face(1, i[1]), self.face(2, i[2]));
        (w(lo), w(hi))
    }

    /// Disjoint boxes covering every point within `dist` (per axis) of a visible brick, cut to
    /// [`Bricks::bounds_within`]: what a pre-integrated slab, which reaches about half a slice
    /// spacing from its slice, needs to meet everything visible. Each visible brick is its box;
    /// an invisible brick near one contributes only its layers within `dist` of its visible
    /// neighbours (at 512 slices a whole-brick shell drew 1.75 times the fragments): each axis
    /// of the brick is split at `dist` from its faces into three intervals, the 27 cells a
    /// grown neighbour meets are kept, and runs of them are merged into boxes. Every box lies
    /// inside its own brick, so none overlap; faces on brick boundaries come from
    /// `Bricks::face`, shared exactly, and those inside a brick from one expression.
    pub fn boxes_within(&self, dist: f64) -> Vec<(DVec3, DVec3)> {
        let Some((blo, bhi)) = self.bounds_within(dist) else {
            return Vec::new();
        };
        let [gx, gy, gz] = self.grid.map(|g| g as i64);
        let side = DVec3::from_array(std::array::from_fn(|a| {
            BRICK as f64 / self.dims[a] as f64 * self.extent[a]
        }));
        let reach = (dist / side.min_element()).ceil() as i64;
        let mut out = Vec::new();
        let mut push = |lo: DVec3, hi: DVec3| {
            let (lo, hi) = (lo.max(blo), hi.min(bhi));
            if lo.x < hi.x && lo.y < hi.y && lo.z < hi.z {
                out.push((lo, hi));
            }
        };
        for b in 0..self.visible.len() {
            let (lo, hi) = self.world_box(b);
            if self.visible[b] {
                push(lo, hi);
                continue;
            }
            if dist <= 0.0 {
                continue;
            }
            // Each axis's intervals: near the low face, the middle, near the high face (one
            // interval where the layers would meet).
            let cuts: [Vec<f64>; 3] = std::array::from_fn(|a| {
                if 2.0 * dist < hi[a] - lo[a] {
                    vec![lo[a], lo[a] + dist, hi[a] - dist, hi[a]]
                } else {
                    vec![lo[a], hi[a]]
                }
            });
            let n = cuts.clone().map(|c| c.len() - 1);
            let mut need = [[[false; 3]; 3]; 3];
            let (x, y, z) = ((b as i64) % gx, (b as i64 / gx) % gy, b as i64 / (gx * gy));
            for k in (z - reach).max(0)..=(z + reach).min(gz - 1) {
                for j in (y - reach).max(0)..=(y + reach).min(gy - 1) {
                    for i in (x - reach).max(0)..=(x + reach).min(gx - 1) {
                        let v = (i + gx * (j + gy * k)) as usize;
                        if !self.visible[v] {
                            continue;
                        }
                        let (vlo, vhi) = self.world_box(v);
                        let (glo, ghi) = (vlo - dist, vhi + dist);
                        for (cz, row) in need.iter_mut().enumerate().take(n[2]) {
                            for (cy, cells) in row.iter_mut().enumerate().take(n[1]) {
                                for (cx, cell) in cells.iter_mut().enumerate().take(n[0]) {
                                    let c = [cx, cy, cz];
                                    *cell |= (0..3).all(|a| {
                                        glo[a] < cuts[a][c[a] + 1] && ghi[a] > cuts[a][c[a]]
                                    });
                                }
                            }
                        }
                    }
                }
            }
            // Runs along x, then rows of equal runs along y, then slabs of equal rows along z.
            let runs = |cells: &[bool; 3]| {
                let mut r = Vec::new();
                let mut c = 0;
                while c < n[0] {
                    if cells[c] {
                        let s = c;
                        while c < n[0] && cells[c] {
                            c += 1;
                        }
                        r.push((s, c));
                    } else {
                        c += 1;
                    }
                }
                r
            };
            let mut boxes: Vec<([usize; 3], [usize; 3])> = Vec::new();
            for (cz, row) in need.iter().enumerate().take(n[2]) {
                for (cy, cells) in row.iter().enumerate().take(n[1]) {
                    for (s, e) in runs(cells) {
                        let grown = boxes
                            .iter_mut()
                            .find(|q| q.0[0] == s && q.1[0] == e && q.1[1] == cy && q.0[2] == cz);
                        match grown {
                            Some(q) => q.1[1] = cy + 1,
                            None => boxes.push(([s, cy, cz], [e, cy + 1, cz + 1])),
                        }
                    }
                }
            }
            let mut merged: Vec<([usize; 3], [usize; 3])> = Vec::new();
            for q in boxes {
                match merged
                    .iter_mut()
                    .find(|m| m.0[..2] == q.0[..2] && m.1[..2] == q.1[..2] && m.1[2] == q.0[2])
                {
                    Some(m) => m.1[2] = q.1[2],
                    None => merged.push(q),
                }
            }
            for (c0, c1) in merged {
                let w = |c: [usize; 3]| DVec3::new(cuts[0][c[0]], cuts[1][c[1]], cuts[2][c[2]]);
                push(w(c0), w(c1));
            }
        }
        out
    }
}

/// World-space bounds of everything the TF can make visible, or None when nothing is (see
/// `cell_bounds`; the bricks give the same bounds, faster).
pub fn visible_bounds(vol: &Volume, tf: &TransferFunction) -> Option<(DVec3, DVec3)> {
    cell_bounds(vol, &VisibleBins::new(tf), |_, _, _| true)
}

/// A point's trilinear value lies between the least and greatest of the 8 voxel centres around
/// it, so a cell counts when the TF is visible anywhere in that range; the bounds are the occupied
/// cells plus half a voxel (the clamped rim before the first centre), so no visible point is lost.
/// Cells whose first voxel fails `maybe` are known invisible and skipped.
fn cell_bounds(
    vol: &Volume,
    bins: &VisibleBins,
    maybe: impl Fn(usize, usize, usize) -> bool + Sync,
) -> Option<(DVec3, DVec3)> {
    let [nx, ny, nz] = vol.whole_dims().map(|d| d as usize);
    // Cells between centres i and i+1 (a single-voxel axis has one degenerate cell).
    let cells = |n: usize| n.saturating_sub(1).max(1);
    // A slab's cells are those that meet its own faces [lo, hi): cell z spans faces z + 0.5 to
    // z + 1.5, and reads layers z and z + 1, both held (the halo).
    let (first, zs) = match vol.part {
        Some(p) => (
            p.first as usize,
            (p.own.0 as usize).saturating_sub(1)..(p.own.1 as usize).min(cells(nz)),
        ),
        None => (0, 0..cells(nz)),
    };
    let found = zs
        .into_par_iter()
        .filter_map(|z| {
            let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
            let mut any = false;
            for y in 0..cells(ny) {
                for x in 0..cells(nx) {
                    if !maybe(x, y, z) {
                        continue;
                    }
                    let (mut mn, mut mx) = (f32::MAX, f32::MIN);
                    for c in 0..8 {
                        let v = vol.at(
                            (x + (c & 1)).min(nx - 1),
                            (y + ((c >> 1) & 1)).min(ny - 1),
                            (z + ((c >> 2) & 1)).min(nz - 1) - first,
                        );
                        mn = mn.min(v);
                        mx = mx.max(v);
                    }
                    if bins.any(mn, mx) {
                        any = true;
                        for (a, i) in [x, y, z].into_iter().enumerate() {
                            lo[a] = lo[a].min(i);
                            hi[a] = hi[a].max(i);
                        }
                    }
                }
            }
            any.then_some((lo, hi))
        })
        .reduce_with(|a, b| {
            (
                [0, 1, 2].map(|k| a.0[k].min(b.0[k])),
                [0, 1, 2].map(|k| a.1[k].max(b.1[k])),
            )
        });
    let (lo, hi) = found?;
    let e = DVec3::from_array(vol.extent());
    let n = [nx, ny, nz];
    let mut wlo = DVec3::ZERO;
    let mut whi = DVec3::ZERO;
    for a in 0..3 {
        // Cell i spans centres i..i+1 = texture (i + 0.5)/n .. (i + 1.5)/n; a cell on the border
        // also owns the clamped half voxel out to the face.
        let t0 = if lo[a] == 0 {
            0.0
        } else {
            (lo[a] as f64 + 0.5) / n[a] as f64
        };
        let t1 = if hi[a] + 2 >= n[a] {
            1.0
        } else {
            (hi[a] as f64 + 1.5) / n[a] as f64
        };
        wlo[a] = (t0 - 0.5) * e[a];
        whi[a] = (t1 - 0.5) * e[a];
    }
    Some((wlo, whi))
}
