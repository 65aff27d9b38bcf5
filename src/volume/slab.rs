//! Slabs: a volume cut along z into parts that separate processes hold and draw (`--distributed`).
//! A part keeps the voxel layers its own box needs for trilinear interpolation (one beyond each
//! cut), and its cuts lie on brick faces, so its empty-space bricks are the whole volume's.

use crate::error::{Error, Result};
use crate::occupancy::BRICK;

/// One part of a volume cut along z: which layers it holds and which it draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slab {
    /// The whole volume's dims.
    pub whole: [u32; 3],
    /// Voxel layers held: `[first, first + count)` (the own layers and the halo).
    pub first: u32,
    pub count: u32,
    /// Voxel faces this part draws, `[lo, hi)` along z: every point there interpolates held
    /// voxels only.
    pub own: (u32, u32),
}

/// The voxel layers beyond a cut that a point inside it interpolates: a point within half a
/// voxel of the cut reads the centre on the other side.
pub const HALO: u32 = 1;

impl Slab {
    /// The whole volume as one part.
    pub fn whole(dims: [u32; 3]) -> Slab {
        Slab {
            whole: dims,
            first: 0,
            count: dims[2],
            own: (0, dims[2]),
        }
    }

    /// Part `k` of `parts`: as equal as whole bricks allow (cuts on brick faces), each with the
    /// halo its interpolation needs. More parts than bricks along z is an error.
    pub fn part(dims: [u32; 3], k: u32, parts: u32) -> Result<Slab> {
        let bricks = dims[2].div_ceil(BRICK);
        if parts == 0 || parts > bricks {
            return Err(Error::Distributed(format!(
                "{parts} slabs of a volume {} voxels deep: at most one per {BRICK} layers ({bricks})",
                dims[2]
            )));
        }
        let cut = |i: u32| ((i as u64 * bricks as u64 / parts as u64) as u32 * BRICK).min(dims[2]);
        let own = (cut(k), cut(k + 1));
        let first = own.0.saturating_sub(HALO);
        let last = (own.1 + HALO).min(dims[2]);
        Ok(Slab {
            whole: dims,
            first,
            count: last - first,
            own,
        })
    }

    /// The dims of the part's volume.
    pub fn dims(&self) -> [u32; 3] {
        [self.whole[0], self.whole[1], self.count]
    }

    /// Whether this is the whole volume.
    pub fn is_whole(&self) -> bool {
        self.own == (0, self.whole[2]) && self.first == 0 && self.count == self.whole[2]
    }

    /// Voxels held.
    pub fn voxels(&self) -> u64 {
        self.whole[0] as u64 * self.whole[1] as u64 * self.count as u64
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
