//! What the shaders take per frame: uniform blocks shared with WGSL, as `bytemuck::Pod` structs
//! whose layout is checked at compile time, and the pipeline-overridable constants a frame's
//! pipelines are specialised with ([`Variant`]).

use glam::DVec3;

use bytemuck::Zeroable;

use crate::model::cut::{Region, MAX_PLANES};
use crate::model::layers::MAX_LAYERS;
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
    /// x: slices per pass m; y: the light channel soft shadows blur
    /// (`ShadowLayout::last_channel`); zw: unused (what a frame's shaders are specialised for is
    /// in their pipelines, `Variant`).
    pub group: [u32; 4],
    /// xy: light-buffer texels in use (from the origin), zw: the light textures' size.
    pub light_rect: [f32; 4],
    /// The distance along the light vector l from a world point p to the crop box's faces ahead
    /// is `light_faces - p * light_inv` per axis, behind `light_behind + p * light_inv`: xyz
    /// `h / |l| +- c / l` for the crop box's half size h and centre c, and `1 / l` (a huge
    /// distance and 0 where l has no component). Without a crop, c = 0 and both are `(e/2) / |l|`.
    pub light_faces: [f32; 4],
    pub light_behind: [f32; 4],
    pub light_inv: [f32; 4],
    /// The crop box in world coordinates: centre and half size (xyz).
    pub crop_center: [f32; 4],
    pub crop_half: [f32; 4],
    /// The clip half-spaces `n . p >= d` in world coordinates: xyz the unit normal n, w d (the
    /// first `Variant::planes` are the frame's).
    pub planes: [[f32; 4]; MAX_PLANES],
    /// `1 / (n . l)` per plane, four a row (0 where the light runs along the plane).
    pub plane_light: [[f32; 4]; 2],
    /// xyz: a voxel's size along each axis in world units (the gradient's step), w: the least.
    pub voxel: [f32; 4],
    /// Soft shadows' blur (`render::frame::SoftBlur`, its kernels `render::blur`): xy a narrow axis's side weight a of three
    /// taps `(a, 1 - 2a, a)` along the light buffer's x and y, zw unused; per axis a wide
    /// axis's recursive filter `(B, a1, a2, a3)` (B = 0: the axis is narrow); `blur_line`: xy
    /// the positions past the end a wide filter runs on, z and w the row and column buffers'
    /// strides.
    pub blur: [f32; 4],
    pub blur_iir: [[f32; 4]; 2],
    pub blur_line: [u32; 4],
    /// The light volume's rays: clip -> world (a pixel's ray), and the box every sample lies
    /// in (xyz low and high corners) that they start and end at.
    pub world_from_clip: [[f32; 4]; 4],
    pub ray_lo: [f32; 4],
    pub ray_hi: [f32; 4],
}
const _: () = assert!(
    std::mem::size_of::<FrameUniforms>() == 3 * 64 + 30 * 16,
    "FrameUniforms mirrors struct Frame in common.wgsl"
);

/// The per-frame light-side constants of [`FrameUniforms`] for a light vector and kept region.
pub struct LightBox {
    pub faces: [f32; 4],
    pub behind: [f32; 4],
    pub inv: [f32; 4],
    pub planes: [[f32; 4]; 2],
}

impl FrameUniforms {
    /// The light's distances to the crop box's faces and planes (see `light_faces`).
    pub fn light_box(l: DVec3, region: &Region) -> LightBox {
        let lf = l.as_vec3().to_array();
        let h = (0.5 * (region.hi - region.lo)).as_vec3().to_array();
        let c = (0.5 * (region.lo + region.hi)).as_vec3().to_array();
        let mut b = LightBox {
            faces: [0.0; 4],
            behind: [0.0; 4],
            inv: [0.0; 4],
            planes: [[0.0; 4]; 2],
        };
        for a in 0..3 {
            if lf[a].abs() > 1e-12 {
                let inv = 1.0 / lf[a];
                b.faces[a] = h[a] / lf[a].abs() + c[a] * inv;
                b.behind[a] = h[a] / lf[a].abs() - c[a] * inv;
                b.inv[a] = inv;
            } else {
                b.faces[a] = f32::MAX;
                b.behind[a] = f32::MAX;
            }
        }
        for (i, (n, _)) in region.planes.iter().enumerate() {
            let nl = n.dot(l);
            b.planes[i / 4][i % 4] = if nl.abs() > 1e-9 {
                (1.0 / nl) as f32
            } else {
                0.0
            };
        }
        b
    }

    /// The region's planes as `FrameUniforms::planes`.
    pub fn planes(region: &Region) -> [[f32; 4]; MAX_PLANES] {
        let mut p = [[0.0; 4]; MAX_PLANES];
        for (q, (n, d)) in p.iter_mut().zip(&region.planes) {
            *q = [n.x as f32, n.y as f32, n.z as f32, *d as f32];
        }
        p
    }
}

/// The scene's layers as every volume pass reads them (group 1, shared by every view: they
/// change with the layers, not the frame). Mirrors `struct Layers` in `shaders/common.wgsl`;
/// the first `Variant::layers` entries are the scene's.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LayerUniforms {
    /// World -> the layer's texture coordinates (`model::layers::world_to_tex`).
    pub tex_from_world: [[[f32; 4]; 4]; MAX_LAYERS],
    /// x: the opacity f scaling its alphas (0: hidden), y: unused (a layer's kind is the
    /// pipeline constant `LAYER_LABELS`), z: 1 where the cut applies, w: its smallest voxel side
    /// in world units (its shading's edge strength).
    pub info: [[f32; 4]; MAX_LAYERS],
    /// World vectors of one of its voxels along each of its axes (xyz), three a layer: the
    /// steps of its gradient's central differences.
    pub axes: [[f32; 4]; 3 * MAX_LAYERS],
}
const _: () = assert!(std::mem::size_of::<LayerUniforms>() == MAX_LAYERS * (64 + 16 + 48));

impl LayerUniforms {
    /// The uniforms of `layers` (at most [`MAX_LAYERS`]; the rest zero).
    pub fn new(layers: &[crate::model::layers::Layer]) -> Self {
        let mut u = LayerUniforms::zeroed();
        for (k, l) in layers.iter().take(MAX_LAYERS).enumerate() {
            u.tex_from_world[k] = l.world_to_tex.as_mat4().to_cols_array_2d();
            u.info[k] = [
                l.opacity() as f32,
                0.0,
                l.spec.cut as u32 as f32,
                l.min_voxel_size() as f32,
            ];
            for (i, a) in l.voxel_axes().iter().enumerate() {
                u.axes[3 * k + i] = a.as_vec3().extend(0.0).to_array();
            }
        }
        u
    }
}

/// Inputs of the display resolve. Mirrors `struct Display` in `shaders/display.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DisplayUniforms {
    pub background: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<DisplayUniforms>() == 16);

/// One 2D slice view's plane and window. Mirrors `struct SliceView` in `shaders/slice.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SliceViewUniforms {
    /// Texture coordinates of the picture's top-left corner, and the steps across and down
    /// the whole picture.
    pub origin: [f32; 4],
    pub across: [f32; 4],
    pub down: [f32; 4],
    /// `grey = value * window[0] + window[1]`.
    pub window: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<SliceViewUniforms>() == 64);

impl SliceViewUniforms {
    /// Slice `index` of `layout` (the whole plane, voxel faces at the picture's edges), through
    /// a window's affine map of normalised values to grey.
    pub fn new(
        layout: &crate::volume::orient::SliceLayout,
        index: u32,
        affine: (f64, f64),
    ) -> Self {
        let mut origin = [0f32; 4];
        let mut across = [0f32; 4];
        let mut down = [0f32; 4];
        origin[layout.normal] = (index as f32 + 0.5) / layout.dims[layout.normal] as f32;
        for (a, v) in [(layout.across, &mut across), (layout.down, &mut down)] {
            origin[a.axis] = if a.flip { 1.0 } else { 0.0 };
            v[a.axis] = if a.flip { -1.0 } else { 1.0 };
        }
        SliceViewUniforms {
            origin,
            across,
            down,
            window: [affine.0 as f32, affine.1 as f32, 0.0, 0.0],
        }
    }
}

/// The shaders' `MODE_*`, the light buffers' layout the `MODE` override selects: their one
/// definition, written into `common.wgsl` by `gpu::shaders` and set by [`Variant::constants`].
pub const MODE_HALF_ANGLE: u32 = 0;
pub const MODE_PREFIX: u32 = 1;
pub const MODE_PAPER: u32 = 2;
/// The light-volume method: the eye reads the light from its 3D texture.
pub const MODE_LIGHT_VOLUME: u32 = 3;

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
    /// Segments are cut at the crop box (`Frame.crop_center`, `crop_half`), not the volume's.
    pub cropped: bool,
    /// Clip planes segments are cut at (`Frame.planes`), 0 to [`MAX_PLANES`].
    pub planes: u32,
    /// Fragments outside a plane are dropped (`CutBy::Fragments`: the polygons are whole).
    pub discard: bool,
    /// The eye pass shades by the gradient (the scene's shading S > 0).
    pub shading: bool,
    /// ... taking it from the gradient texture where it can (`Gradient::Texture`).
    pub gradient_texture: bool,
    /// Layers over the base the samples sum (`Layers`), 0 to [`MAX_LAYERS`].
    pub layers: u32,
    /// A layer is left uncut: slices and segments span the whole box, and the cut (`cropped`,
    /// `planes`) is each sample's test for the base and the cut layers.
    pub uncut_layers: bool,
    /// Bit k: layer k is a label layer (`LAYER_LABELS`).
    pub layer_labels: u32,
    /// The eye reads the light from the light volume (`MODE_LIGHT_VOLUME`; shadows without a
    /// light layout).
    pub light_volume: bool,
}

impl Variant {
    /// The shaders' `MODE_*` for the light layout (half-angle's where there are no shadows).
    fn mode(&self) -> u32 {
        match self.layout {
            _ if self.light_volume => MODE_LIGHT_VOLUME,
            None | Some(ShadowLayout::HalfAngle) => MODE_HALF_ANGLE,
            Some(ShadowLayout::PrefixLayered { .. } | ShadowLayout::PrefixPacked) => MODE_PREFIX,
            Some(ShadowLayout::Paper { .. }) => MODE_PAPER,
        }
    }

    /// The values of the shaders' `override` constants.
    pub fn constants(&self) -> [(&'static str, f64); 16] {
        let l = self.layout;
        [
            ("LAYER_LABELS", self.layer_labels as f64),
            ("UNCUT_LAYERS", self.uncut_layers as u32 as f64),
            ("LAYERS", self.layers as f64),
            ("GRADIENT_TEXTURE", self.gradient_texture as u32 as f64),
            ("SHADING", self.shading as u32 as f64),
            ("DISCARD", self.discard as u32 as f64),
            ("CROPPED", self.cropped as u32 as f64),
            ("PLANES", self.planes as f64),
            ("PREINTEGRATED", self.preintegrated as u32 as f64),
            ("SEEDED", self.seeded as u32 as f64),
            ("CLIPPED", self.clipped as u32 as f64),
            ("SHADOWS", (l.is_some() || self.light_volume) as u32 as f64),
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
