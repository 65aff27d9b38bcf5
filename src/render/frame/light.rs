//! What a frame's light takes, decided with the rest of the frame (`super::decide`): the light
//! buffers' projection and size and soft shadows' blur between them (the slicing methods), and
//! the light-volume method's grid, its blur a step and the key of what its light depends on.

use glam::DVec3;

use super::super::blur::{recursive_for, NARROW_VARIANCE};
use super::{clip_voxels, sweep_extent, FrameRequest};
use crate::gpu::uniforms::{FrameUniforms, Variant};
use crate::model::layers::Layer;
use crate::model::scene::{light_projection_around, LightProjection};
use crate::model::settings::{Method, RenderSettings};
use crate::plan::{self, LightGrid, LightVolumeBlur, LightVolumePlan};

/// The light volume's texels per voxel (the least voxel of the volume and its layers), across
/// and along the light, where no `--light-volume-res` is given. Measured on lavapipe against the
/// truth at 256 eye slices, 128x128, the halved MRI head: one texel a voxel 57.1 dB (half-angle
/// 57.2), two 64.2, three 65.8; the blobs 41.1 at two (half-angle 35.9). Two keep the method
/// ahead of half-angle at a quarter of three's memory per voxel cubed.
pub const LIGHT_VOLUME_TEXELS_PER_VOXEL: f64 = 2.0;

/// What a light volume's light depends on in a frame's request beyond its grid, hashed: the
/// light and the spread, the march's steps, the cut, the volume's texture map, dref and the
/// build's specialisation (layers, their kinds, uncut ones). The camera's uniforms are left
/// out: a frame whose camera alone moved has the same key. The grid is compared apart: a kept
/// light on a grid as fine as the one asked for serves (`View::prepare_light_volume`).
pub(super) fn light_key(p: &LightVolumePlan, u: &FrameUniforms, v: &Variant, spread: f64) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (p.steps, spread.to_bits()).hash(&mut h);
    let floats = [
        &u.light_dir[..3],
        &u.box_extent,
        &u.crop_center,
        &u.crop_half,
        &u.planes.concat(),
        &u.volume_scale,
        &u.volume_offset,
        &u.params[1..2],
    ];
    for f in floats.iter().flat_map(|s| s.iter()) {
        f.to_bits().hash(&mut h);
    }
    (
        v.cropped,
        v.planes,
        v.layers,
        v.uncut_layers,
        v.layer_labels,
    )
        .hash(&mut h);
    h.finish()
}

/// Spreads (standard deviations) the light buffer's margin reaches ([`soft_margin`]).
pub const SOFT_MARGIN_SPREADS: f64 = 3.0;

/// Soft shadows: how far the light buffer reaches past the box's shadow, `3 R sqrt(u_max)`
/// world units for the light's longest path `u_max` through the box: three of the widest
/// spread, past which a shadow edge keeps under 0.14% of its depth (erfc(3 / sqrt 2) / 2), under
/// half an 8-bit level, so what diffused further and would come back is below what shows.
/// Past one footprint's width the margin stops growing: a spread that wide leaves shadows so
/// thin that the light there is 1 within what the buffer's texels resolve, and the buffer (and
/// every blur over it) would otherwise grow as R squared.
pub(super) fn soft_margin(r: f64, clip: (DVec3, DVec3), l: DVec3) -> f64 {
    match r > 0.0 {
        true => (SOFT_MARGIN_SPREADS * r * sweep_extent(clip.1 - clip.0, l).sqrt())
            .min((clip.1 - clip.0).max_element()),
        false => 0.0,
    }
}

/// The fewest texels across a soft-shadowed light buffer, however wide the spread.
const MIN_SOFT_TEXELS: u32 = 16;

/// Soft shadows' blur: whether there is one, and its uniforms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftBlur {
    /// Whether the light is blurred (soft shadows where the method draws light).
    pub on: bool,
    /// A narrow axis's side weight a of three taps `(a, 1 - 2a, a)` (`FrameUniforms::blur`).
    pub taps: [f32; 2],
    /// A wide axis's recursive filter `(B, a1, a2, a3)`; B = 0 where the axis is narrow.
    pub iir: [[f32; 4]; 2],
    /// Positions past each line's end the recursive filter runs on.
    pub pad: [u32; 2],
}

/// The light buffer's projection around the kept box `clip` and its size in texels; 1x1 where
/// nothing is lit. Soft shadows widen it past the box's shadow (as far as the light spreads)
/// and, unless a resolution is asked for, coarsen its texels to about half the spread over the
/// light's way between two blurs (`step` world units along it: a slice's for half-angle, a
/// group's for MSPP): every shadow is blurred that much before the light reaches the next group
/// of reads, so finer texels would hold what no blurred sample can see. What an MSPP group's
/// own slices cast on each other is read unblurred, the split's error, which the coarser texels
/// smooth rather than add to (measured: the MRI head at 128x128, R 0.2, 256 slices: m = 4 at
/// 113 -> 52-67 ms for 48.1 -> 47.9 dB, m = 8 82 -> 44-50 ms for 47.6 -> 47.7 dB, m = 16 81 ->
/// 36-44 ms for 45.8 -> 46.2 dB, two runs).
pub(super) fn light_for(
    req: &FrameRequest,
    clip: (DVec3, DVec3),
    step: f64,
    lit: bool,
) -> (LightProjection, [u32; 2]) {
    let s = req.settings;
    let l = req.scene.light.dir();
    let margin = match lit {
        true => soft_margin(req.scene.soft_shadows, clip, l),
        false => 0.0,
    };
    let light = light_projection_around(l, clip.0, clip.1, margin);
    if !lit {
        return (light, [1, 1]);
    }
    let bare = light_projection_around(l, clip.0, clip.1, 0.0);
    let grow = [0, 1].map(|r| {
        let w = 2.0 / bare.light_from_world.row(r).truncate().length();
        (w + 2.0 * margin) / w
    });
    let mut px = light_size(
        &bare,
        clip_voxels(req.volume, clip),
        s.light_res,
        req.caps.max_texture_2d,
        grow,
    );
    let texel = 0.5 * req.scene.soft_shadows * step.sqrt();
    if s.light_res.is_none() && texel > 0.0 {
        for (a, n) in px.iter_mut().enumerate() {
            let across = 2.0 / light.light_from_world.row(a).truncate().length();
            *n = (*n).min(((across / texel).ceil() as u32).max(MIN_SOFT_TEXELS));
        }
    }
    (light, px)
}

/// Slices between two of soft shadows' blurs, which the light buffer's texels follow:
/// half-angle blurs after each slice, MSPP after each group of m (the paper's variant too); the
/// floor (a bench's bound on MSPP's time) takes MSPP's light buffer and no blur. None for
/// view-aligned slicing, which draws no light.
pub(super) fn slices_per_blur(s: &RenderSettings) -> Option<f64> {
    match (s.method.groups_slices(), s.method.draws_light()) {
        (true, _) => Some(s.spp.max(1) as f64),
        (false, true) => Some(1.0),
        (false, false) => None,
    }
}

/// Between consecutive slices the light moves `d / |s.l|` and spreads by a Gaussian of
/// variance `R^2 d / |s.l|` across it: a blur after [`slices_per_blur`] slices, the light's
/// `way` between blurs, has variance `R^2 way`. In texels of the light buffer along its x and y;
/// each axis three taps of that variance or, past [`NARROW_VARIANCE`], a recursive filter tuned
/// to it.
pub(super) fn soft_blur(
    req: &FrameRequest,
    light: &LightProjection,
    light_px: [u32; 2],
    way: f64,
) -> SoftBlur {
    let s = req.settings;
    let r = req.scene.soft_shadows;
    let none = SoftBlur {
        on: false,
        taps: [0.0; 2],
        iir: [[0.0; 4]; 2],
        pad: [0, 0],
    };
    // The floor takes MSPP's light buffer but no blur (it draws no extras).
    if r <= 0.0 || !s.lit(req.scene.shadows) || !s.method.draws_extras() {
        return none;
    }
    let variance = r * r * way;
    let texel = [0, 1]
        .map(|a| 2.0 / (light.light_from_world.row(a).truncate().length() * light_px[a] as f64));
    let mut b = SoftBlur { on: true, ..none };
    for (a, t) in texel.into_iter().enumerate() {
        // The widest the buffers' slack lets a recursive filter run on.
        let v = (variance / (t * t)).min((plan::MAX_BLUR_PAD as f64 / 4.0).powi(2));
        (b.taps[a], b.iir[a], b.pad[a]) = gaussian(v);
    }
    b
}

/// A Gaussian of variance `v` texels^2 along a line, as the blurs run it: three taps' side
/// weight a where narrow ([`NARROW_VARIANCE`]; the filter then 0), else the recursive filter
/// tuned to it and the positions past the line's end it runs on (taps then 0).
fn gaussian(v: f64) -> (f32, [f32; 4], u32) {
    if v <= NARROW_VARIANCE {
        return ((v / 2.0) as f32, [0.0; 4], 0);
    }
    let (coeffs, sigma) = recursive_for(v);
    let pad = ((4.0 * sigma).ceil() as u32).min(plan::MAX_BLUR_PAD);
    (0.0, coeffs.map(|c| c as f32), pad)
}

/// Light-buffer size: one texel per voxel the footprint spans as seen from the light (grown by
/// `grow` per axis, for a margin around it), or that shape scaled so its longest side is `res`
/// (checked to lie in `1..=max_texture_2d` by [`RenderSettings::check`]).
pub fn light_size(
    proj: &LightProjection,
    voxels: [f64; 3],
    res: Option<u32>,
    max_texture_2d: u32,
    grow: [f64; 2],
) -> [u32; 2] {
    let max = max_texture_2d;
    let (w, h) = proj.voxels_across(voxels);
    // The projection adds a rim; one texel more per side keeps a texel per voxel.
    let (w, h) = ((w + 2.0) * grow[0], (h + 2.0) * grow[1]);
    let scale = match res {
        Some(r) => r as f64 / w.max(h),
        None => 1.0,
    };
    [
        ((w * scale).ceil() as u32).clamp(1, max),
        ((h * scale).ceil() as u32).clamp(1, max),
    ]
}

/// Soft shadows' blur of a light volume a step of `spacing` world units at spread `r` (None at
/// 0): three taps of the step's variance where narrow ([`NARROW_VARIANCE`]), else the recursive
/// filter tuned to it.
pub fn light_volume_blur(r: f64, spacing: f64) -> Option<LightVolumeBlur> {
    if r <= 0.0 {
        return None;
    }
    let (taps, iir, pad) = gaussian(r * r / spacing);
    Some(LightVolumeBlur {
        taps,
        iir,
        pad: [pad; 2],
    })
}

/// The light-volume method's plan for a frame lit by it whose samples lie in `clip` (its key
/// made once the uniforms are): its grid, steps and blur; None for every other frame.
pub(super) fn light_volume_for(
    req: &FrameRequest,
    clip: (DVec3, DVec3),
) -> Option<LightVolumePlan> {
    let s = req.settings;
    if s.method != Method::LightVolume || !s.lit(req.scene.shadows) {
        return None;
    }
    let l = req.scene.light.dir();
    let voxel = req
        .layers
        .iter()
        .map(Layer::min_voxel_size)
        .fold(req.volume.min_voxel_size(), f64::min);
    // Soft shadows spread past the box's shadow: the grid reaches as far as the light buffers
    // do (`soft_margin`), past which the light is 1.
    let grid = LightGrid::new(
        l,
        clip,
        LIGHT_VOLUME_TEXELS_PER_VOXEL.recip() * voxel,
        s.light_volume_res,
        req.caps.max_texture_3d,
        soft_margin(req.scene.soft_shadows, clip, l),
    );
    Some(LightVolumePlan {
        grid,
        covers: clip,
        steps: s.light_volume_steps,
        blur: light_volume_blur(req.scene.soft_shadows, grid.spacing),
        key: 0,
    })
}
