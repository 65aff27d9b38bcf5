//! Slabs: a volume cut along z into parts that separate processes hold and draw (`--distributed`).
//! A part keeps the voxel layers its light passes draw (its own and a margin of each neighbour's)
//! and one more for trilinear interpolation; its cuts lie on brick faces, so its empty-space
//! bricks are the whole volume's.

use crate::error::{Error, Result};

/// Voxels per side of a brick: the unit of empty-space skipping (`occupancy::Bricks`), and the
/// grain slabs are cut on, so a slab's bricks are the whole volume's. Measured on the head CT
/// under the bone TF: 13.8% of the volume lies in visible bricks at 4^3, 21.5% at 8^3, 37% at
/// 16^3; 8^3 keeps the slice pieces few enough (a few per slice and brick row) for the
/// rasteriser's setup.
pub const BRICK: u32 = 8;

/// One part of a volume cut along z: which layers it holds and which it draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Slab {
    /// The whole volume's dims.
    pub whole: [u32; 3],
    /// Voxel layers held: `[first, first + count)` (the own layers and the halo).
    pub first: u32,
    pub count: u32,
    /// Voxel faces this part draws, `[lo, hi)` along z: every point there interpolates held
    /// voxels only.
    pub own: (u32, u32),
    /// Voxel faces its light passes draw: the own part and [`LIGHT_MARGIN`] layers of each
    /// neighbour, so the light texels its eye samples filter between hold the light of the
    /// neighbour's planes where they lie across a cut.
    pub lit: (u32, u32),
}

/// The voxel layers beyond a cut that a point inside it interpolates: a point within half a
/// voxel of the cut reads the centre on the other side.
pub const HALO: u32 = 1;

/// Layers of each neighbour a slab's light passes draw. An eye sample filters the light texels
/// around it, whose rays cross its plane up to `sqrt(2) texel / |s.l|` away, so up to that far
/// into the next slab; with a texel per voxel and `|s.l| >= cos 45` (the half-angle vector)
/// that is two layers, twice that for slices thinner than the texels. Frames whose light
/// texels need more are refused (`renderer`), never drawn wrong.
pub const LIGHT_MARGIN: u32 = 4;

impl Slab {
    /// Part `k` of `parts`: as equal as whole bricks allow (cuts on brick faces), each with the
    /// light margins and the interpolation layer beside it. More parts than bricks along z is
    /// an error.
    pub fn part(dims: [u32; 3], k: u32, parts: u32) -> Result<Slab> {
        let bricks = dims[2].div_ceil(BRICK);
        if k >= parts {
            return Err(Error::Distributed(format!("slab {k} of {parts}")));
        }
        if parts > bricks {
            return Err(Error::Distributed(format!(
                "{parts} slabs of a volume {} voxels deep: at most one per {BRICK} layers ({bricks})",
                dims[2]
            )));
        }
        let cut = |i: u32| ((i as u64 * bricks as u64 / parts as u64) as u32 * BRICK).min(dims[2]);
        let own = (cut(k), cut(k + 1));
        let lit = (
            own.0.saturating_sub(LIGHT_MARGIN),
            (own.1 + LIGHT_MARGIN).min(dims[2]),
        );
        let first = lit.0.saturating_sub(HALO);
        let last = (lit.1 + HALO).min(dims[2]);
        Ok(Slab {
            whole: dims,
            first,
            count: last - first,
            own,
            lit,
        })
    }

    /// The dims of the part's volume.
    pub fn dims(&self) -> [u32; 3] {
        [self.whole[0], self.whole[1], self.count]
    }

    /// Voxels held.
    pub fn voxels(&self) -> u64 {
        self.whole[0] as u64 * self.whole[1] as u64 * self.count as u64
    }
}

/// World height of voxel face `i` of a volume `nz` deep whose box is `ez` tall, as a bound of
/// the part a slab draws: the volume's own faces are no bound (a fragment on them is kept).
pub fn face_bound(i: u32, nz: u32, ez: f64) -> f64 {
    if i == 0 {
        -f64::MAX
    } else if i >= nz {
        f64::MAX
    } else {
        (i as f64 / nz as f64 - 0.5) * ez
    }
}

/// Keeps z layers `[first, first + count)` of values `dims` in size, x fastest.
pub fn crop(values: Vec<f32>, dims: [u32; 3], first: u32, count: u32) -> Result<Vec<f32>> {
    if first as u64 + count as u64 > dims[2] as u64 || count == 0 {
        return Err(Error::Distributed(format!(
            "layers {first}..{} of a volume {} deep",
            first as u64 + count as u64,
            dims[2]
        )));
    }
    let layer = dims[0] as usize * dims[1] as usize;
    if first == 0 && count == dims[2] {
        return Ok(values);
    }
    Ok(values[first as usize * layer..(first + count) as usize * layer].to_vec())
}
