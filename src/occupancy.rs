//! TF-aware empty-space bounds: the smallest box outside which the TF makes the volume invisible.

use glam::DVec3;

use crate::transfer::TransferFunction;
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

/// World-space bounds of everything the TF can make visible, or None when nothing is. A point's
/// trilinear value lies between the least and greatest of the 8 voxel centres around it, so a
/// cell counts when the TF is visible anywhere in that range; the bounds are the occupied cells
/// plus half a voxel (the clamped rim before the first centre), so no visible point is lost.
pub fn visible_bounds(vol: &Volume, tf: &TransferFunction) -> Option<(DVec3, DVec3)> {
    let bins = VisibleBins::new(tf);
    let [nx, ny, nz] = vol.dims.map(|d| d as usize);
    let (mut lo, mut hi) = ([usize::MAX; 3], [0usize; 3]);
    let mut any = false;
    // Cells between centres i and i+1 (a single-voxel axis has one degenerate cell).
    let cells = |n: usize| n.saturating_sub(1).max(1);
    for z in 0..cells(nz) {
        for y in 0..cells(ny) {
            for x in 0..cells(nx) {
                let (mut mn, mut mx) = (f32::MAX, f32::MIN);
                for c in 0..8 {
                    let v = vol.at(
                        (x + (c & 1)).min(nx - 1),
                        (y + ((c >> 1) & 1)).min(ny - 1),
                        (z + ((c >> 2) & 1)).min(nz - 1),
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
    }
    if !any {
        return None;
    }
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
