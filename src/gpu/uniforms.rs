//! What the shaders take per frame: uniform blocks shared with WGSL, as `bytemuck::Pod` structs
//! whose layout is checked at compile time, and the pipeline-overridable constants a frame's
//! pipelines are specialised with ([`Variant`]).

use crate::plan::ShadowLayout;

/// Per-frame inputs of every volume pass. Mirrors `struct Frame` in `shaders/common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    pub clip_from_world: [[f32; 4]; 4],
    pub light_from_world: [[f32; 4]; 4],
    /// xyz: eye position.
    pub eye_pos: [f32; 4],
    /// xyz: box extent e.
    pub box_extent: [f32; 4],
    /// xyz: unit sweep direction of the slices; w: slice spacing d.
    pub sweep: [f32; 4],
    /// xyz: unit vector toward the light; w: light segment d / |s.l|.
    pub light_dir: [f32; 4],
    /// x: ambient, y: 1/dref, z: TF table entries - 1.
    pub params: [f32; 4],
    /// Volume texture coordinates = world * volume_scale + volume_offset (xyz).
    pub volume_scale: [f32; 4],
    pub volume_offset: [f32; 4],
    /// World z kept by eye samples (xy) and light samples (zw), `[lo, hi)`.
    pub clip_z: [f32; 4],
    /// x: slices per pass m; yzw: unused (what a frame's shaders are specialised for is in
    /// their pipelines, `pipelines::Variant`).
    pub group: [u32; 4],
    /// xy: light-buffer texels in use (from the origin), zw: the light textures' size.
    pub light_rect: [f32; 4],
    /// The distance along the light vector l from a world point p to the box's faces ahead is
    /// `light_faces - p * light_inv` per axis, behind `light_faces + p * light_inv`:
    /// xyz `(e / 2) / |l|` and `1 / l` (a huge distance and 0 where l has no component).
    pub light_faces: [f32; 4],
    pub light_inv: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<FrameUniforms>() == 2 * 64 + 12 * 16);

impl FrameUniforms {
    /// `light_faces` and `light_inv` for the unit light vector `l` and the box extent `e`.
    pub fn light_box(l: [f32; 3], e: [f32; 3]) -> ([f32; 4], [f32; 4]) {
        let mut faces = [0.0; 4];
        let mut inv = [0.0; 4];
        for a in 0..3 {
            if l[a].abs() > 1e-12 {
                faces[a] = 0.5 * e[a] / l[a].abs();
                inv[a] = 1.0 / l[a];
            } else {
                faces[a] = f32::MAX;
            }
        }
        (faces, inv)
    }
}

/// Inputs of the display resolve. Mirrors `struct Display` in `shaders/display.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DisplayUniforms {
    pub background: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<DisplayUniforms>() == 16);

/// What a slice pipeline's shaders are specialised for: the pipeline-overridable constants of
/// `shaders/common.wgsl`, from the frame plan. llvmpipe runs both sides of a branch on a uniform,
/// so one shader for every mode paid for all of them (an eye pass three times its own cost).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    /// The frame's light layout; None: no shadows (no light passes, eye samples fully lit).
    pub layout: Option<ShadowLayout>,
    pub midpoint: bool,
    pub preintegrated: bool,
    /// The light buffers start from the incoming light map (`Pass::Seed`; a slab behind others).
    pub seeded: bool,
    /// Samples keep to a slab's z ranges (`Frame.clip_z`).
    pub clipped: bool,
}

impl Variant {
    /// The shaders' `MODE_*` for the light layout (half-angle's where there are no shadows).
    fn mode(&self) -> u32 {
        match self.layout {
            None | Some(ShadowLayout::HalfAngle) => 0,
            Some(ShadowLayout::PrefixLayered { .. } | ShadowLayout::PrefixPacked) => 1,
            Some(ShadowLayout::Paper { .. }) => 2,
        }
    }

    /// The values of the shaders' `override` constants.
    pub fn constants(&self) -> [(&'static str, f64); 8] {
        let l = self.layout;
        [
            ("PREINTEGRATED", self.preintegrated as u32 as f64),
            ("SEEDED", self.seeded as u32 as f64),
            ("CLIPPED", self.clipped as u32 as f64),
            ("SHADOWS", l.is_some() as u32 as f64),
            ("MIDPOINT", self.midpoint as u32 as f64),
            ("MODE", self.mode() as f64),
            ("CHANNELS", l.map_or(1, |l| l.channels()) as f64),
            (
                "SEED_LAYER",
                l.is_some_and(|l| l.seed_layer()) as u32 as f64,
            ),
        ]
    }
}
