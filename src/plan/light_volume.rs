//! The light-volume method's plan, on the CPU (scene model, "How a light-volume method
//! discretises it"): its grid, a box of texels that follows the light around what the frame can
//! see (two axes across the light and one along it, the way light travels, `-l`; node k along
//! it lies k steps behind the grid's face toward the light, where the light is 1), its march
//! and its blur a step. Frame setup decides it; the GPU builds and reads it
//! (`gpu::light_volume`).

use glam::{DMat4, DVec3, DVec4};

/// The most bytes a light volume takes (f32 texels); a finer grid asked for is coarsened to fit.
pub const MAX_LIGHT_VOLUME_BYTES: u64 = 256 << 20;

/// A light volume's grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightGrid {
    /// Texels across the light (two axes) and along it.
    pub dims: [u32; 3],
    /// World point -> texture coordinates (texel (i, j, k)'s centre at `(i + 0.5) / n`, ...).
    pub tex_from_world: DMat4,
    /// Texel index (i, j, k) -> the world point its light is of.
    pub world_from_texel: DMat4,
    /// World length between nodes, across and along the light.
    pub spacing: f64,
}

impl LightGrid {
    /// The grid over the box `clip` (where every sample lies) for light toward `l`: texels
    /// `voxel` apart across and along the light or, given `res`, `res` texels along the longer
    /// side across; coarsened until it fits `max_dim` texels an axis and
    /// [`MAX_LIGHT_VOLUME_BYTES`]. `margin`: world units it reaches past the box's shadow across
    /// the light (soft shadows spread that far).
    pub fn new(
        l: DVec3,
        clip: (DVec3, DVec3),
        voxel: f64,
        res: Option<u32>,
        max_dim: u32,
        margin: f64,
    ) -> Self {
        let axes = axes(l);
        let corners =
            crate::model::scene::box_corners(clip.1 - clip.0).map(|c| c + 0.5 * (clip.0 + clip.1));
        let grow = [margin, margin, 0.0];
        let lo: [f64; 3] = std::array::from_fn(|a| {
            corners
                .iter()
                .map(|c| c.dot(axes[a]))
                .fold(f64::MAX, f64::min)
                - grow[a]
        });
        let hi: [f64; 3] = std::array::from_fn(|a| {
            corners
                .iter()
                .map(|c| c.dot(axes[a]))
                .fold(f64::MIN, f64::max)
                + grow[a]
        });
        let extent: [f64; 3] = std::array::from_fn(|a| (hi[a] - lo[a]).max(0.0));
        let across = extent[0].max(extent[1]);
        let mut spacing = match res {
            Some(r) if across > 0.0 => across / (r - 1).max(1) as f64,
            _ => voxel,
        }
        .max(1e-9);
        let dims_at = |h: f64| extent.map(|e| (e / h).ceil() as u64 + 1);
        // Coarsened (never finer): each axis within the device, the whole within the bytes.
        loop {
            let d = dims_at(spacing);
            let bytes = 4 * d.iter().product::<u64>();
            let widest = *d.iter().max().expect("three axes");
            if widest <= max_dim as u64 && bytes <= MAX_LIGHT_VOLUME_BYTES {
                break;
            }
            let by_bytes = (bytes as f64 / MAX_LIGHT_VOLUME_BYTES as f64).cbrt();
            let by_dim = widest as f64 / max_dim as f64;
            spacing *= by_bytes.max(by_dim).max(1.0) * 1.01;
        }
        let dims = dims_at(spacing).map(|d| d as u32);
        let row = |a: usize| {
            let n = dims[a] as f64;
            let s = 1.0 / (spacing * n);
            DVec4::new(
                axes[a].x * s,
                axes[a].y * s,
                axes[a].z * s,
                (0.5 - lo[a] / spacing) / n,
            )
        };
        let tex_from_world =
            DMat4::from_cols(row(0), row(1), row(2), DVec4::new(0.0, 0.0, 0.0, 1.0)).transpose();
        let origin = axes[0] * lo[0] + axes[1] * lo[1] + axes[2] * lo[2];
        let world_from_texel = DMat4::from_cols(
            (axes[0] * spacing).extend(0.0),
            (axes[1] * spacing).extend(0.0),
            (axes[2] * spacing).extend(0.0),
            origin.extend(1.0),
        );
        LightGrid {
            dims,
            tex_from_world,
            world_from_texel,
            spacing,
        }
    }

    /// Bytes its texture takes (f32 texels).
    pub fn bytes(&self) -> u64 {
        4 * self.dims.iter().map(|&d| d as u64).product::<u64>()
    }
}

/// A light volume a frame reads: its grid, its march steps, its blur, and a key of everything
/// else its light depends on (the light, the spread, the cut, the layers' flags, and once the
/// view has added it the volume's, TF's and layers' count; never the camera or the grid).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightVolumePlan {
    pub grid: LightGrid,
    /// The box its grid covers (the frame's clip box: where every sample lies), low and high
    /// corners; a kept light serves a frame whose box lies inside it.
    pub covers: (DVec3, DVec3),
    pub steps: u32,
    /// Soft shadows: the blur across the light each step (None: hard shadows).
    pub blur: Option<LightVolumeBlur>,
    pub key: u64,
}

/// Soft shadows' blur of a light volume a step along the light: a Gaussian of variance
/// `R^2 h` world units (h the step), `R^2 / h` texels^2 across a grid of texels h apart, the
/// same along both axes; three taps where narrow, else a recursive filter tuned to it (frame
/// setup picks, `render::frame`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightVolumeBlur {
    /// Three taps' side weight a; 0 where the filter is recursive.
    pub taps: f32,
    /// The recursive filter (B, a1, a2, a3); B = 0 where narrow.
    pub iir: [f32; 4],
    /// Positions past a line's end the recursive filter runs on (rows, columns).
    pub pad: [u32; 2],
}

/// Two unit axes across the light and the way it travels (`-l`), orthonormal.
fn axes(l: DVec3) -> [DVec3; 3] {
    let w = -l.normalize();
    // The world axis least along the light keeps the cross product well conditioned.
    let a = if w.x.abs() <= w.y.abs() && w.x.abs() <= w.z.abs() {
        DVec3::X
    } else if w.y.abs() <= w.z.abs() {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let u = w.cross(a).normalize();
    [u, w.cross(u), w]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes sit on texel centres: the texel index a node's world point maps to is its own, and
    /// node 0 along the light lies on the box's face toward the light.
    #[test]
    fn nodes_are_texel_centres_and_node_zero_faces_the_light() {
        let l = DVec3::new(0.3, 0.8, -0.5).normalize();
        let clip = (DVec3::new(-0.4, -0.3, -0.2), DVec3::new(0.5, 0.3, 0.25));
        let g = LightGrid::new(l, clip, 1.0 / 64.0, None, 4096, 0.0);
        for (i, j, k) in [(0, 0, 0), (3, 7, 2), (g.dims[0] - 1, 0, g.dims[2] - 1)] {
            let p = g
                .world_from_texel
                .transform_point3(DVec3::new(i as f64, j as f64, k as f64));
            let t = g.tex_from_world.transform_point3(p);
            let want = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5)
                / DVec3::new(g.dims[0] as f64, g.dims[1] as f64, g.dims[2] as f64);
            assert!((t - want).abs().max_element() < 1e-9, "{t} {want}");
        }
        // Every corner of the box lies on or behind node 0 along the light, the nearest on it.
        let p0 = g.world_from_texel.transform_point3(DVec3::ZERO);
        let depth = |p: DVec3| (p - p0).dot(-l);
        let corners =
            crate::model::scene::box_corners(clip.1 - clip.0).map(|c| c + 0.5 * (clip.0 + clip.1));
        let nearest = corners.iter().map(|&c| depth(c)).fold(f64::MAX, f64::min);
        assert!(nearest.abs() < 1e-9, "{nearest}");
        assert!(corners
            .iter()
            .all(|&c| depth(c) <= (g.dims[2] - 1) as f64 * g.spacing + 1e-9));
    }

    /// A grid past the bytes or the device's texels is coarsened to fit, never refused.
    #[test]
    fn a_grid_too_fine_is_coarsened_to_fit() {
        let clip = (DVec3::splat(-0.5), DVec3::splat(0.5));
        let g = LightGrid::new(DVec3::Z, clip, 1e-4, None, 512, 0.0);
        assert!(g.dims.iter().all(|&d| d <= 512));
        assert!(g.bytes() <= MAX_LIGHT_VOLUME_BYTES);
        let r = LightGrid::new(DVec3::Z, clip, 1.0 / 64.0, Some(33), 4096, 0.0);
        assert_eq!(r.dims[0].max(r.dims[1]), 33);
    }
}
