//! Frame setup: everything a frame needs decided, as data. From the device's caps, the volume's
//! facts, the scene, the settings, the image size and (for a slab of a distributed render) the
//! incoming light's size, [`decide`] returns the sweep and blend order, the slice count, the
//! boxes to cut, the slab clip, the light-buffer size, the frame plan, the uniforms and the
//! pipeline variant, or one error. No GPU: the renderer records what this decided, and
//! tests/frame.rs runs it on the CPU, every refusal included.

use glam::{DMat4, DVec3};

use super::boxes::{Boxes, SliceSource};
use crate::error::{Error, Result};
use crate::gpu::uniforms::{FrameUniforms, Variant};
use crate::model::caps::DeviceCaps;
use crate::model::cut::Region;
use crate::model::layers::Layer;
use crate::model::scene::{half_angle_axis, voxels_along, CheckedScene, LightProjection};
use crate::model::settings::{
    CheckedSettings, CutBy, EmptySpace, Gradient, Integration, LightVolumeEye, Method,
    ShadowEstimator, SliceCount, MAX_SLICES,
};
use crate::model::transfer::{DREF, LUT_SIZE};
use crate::plan::{self, BlendOrder, FramePlan, LightVolumePlan, PlanInput};

mod light;
use crate::slicer::KeptStack;
use crate::volume::slab::{self, Slab};
use crate::volume::Volume;
use light::{light_for, light_key, light_volume_for, slices_per_blur, soft_blur};
pub use light::{
    light_size, light_volume_blur, SoftBlur, LIGHT_VOLUME_TEXELS_PER_VOXEL, SOFT_MARGIN_SPREADS,
};

/// What a frame draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// The picture: light and eye passes.
    Picture,
    /// The light passes alone ([`FramePlan::light_only`]): the light a slab of a distributed
    /// render lets through. Its light samples keep to voxel faces `layers` (`[lo, hi)` along z)
    /// where given, else to its own part and margins.
    LightOnly { layers: Option<(u32, u32)> },
}

impl Purpose {
    /// The voxel layers a light-only frame's geometry is cut to, where it has its own.
    pub fn layers(self) -> Option<(u32, u32)> {
        match self {
            Purpose::LightOnly { layers } => layers,
            Purpose::Picture => None,
        }
    }
}

/// What a frame is asked for.
#[derive(Clone, Copy)]
pub struct FrameRequest<'a> {
    pub caps: &'a DeviceCaps,
    /// Its extent, dims and, for a slab, which part of the whole it is.
    pub volume: &'a Volume,
    /// Checked once a frame, before the request is made ([`Scene::check`]).
    pub scene: &'a CheckedScene,
    /// Checked against `caps` once a frame ([`RenderSettings::check`]).
    pub settings: &'a CheckedSettings,
    /// The scene's layers over the volume, placed on it (empty: none).
    pub layers: &'a [Layer],
    /// The image's size in pixels.
    pub image: [u32; 2],
    /// The size of the light map entering the volume (a slab behind others); None: full light.
    pub incoming: Option<[u32; 2]>,
    pub purpose: Purpose,
}

/// The slicing axis, the eye's compositing order and the Nyquist count: what the slice count
/// is chosen for, so known before it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slicing {
    /// The unit direction the slices advance along.
    pub sweep: DVec3,
    pub order: BlendOrder,
    /// Two slices per voxel crossed along `sweep` (`SliceCount::Nyquist`, and the most `Auto`
    /// takes).
    pub nyquist: u32,
}

/// Everything a frame needs decided; the renderer allocates, uploads and records from it.
#[derive(Clone, Debug)]
pub struct FrameSetup {
    pub slicing: Slicing,
    /// Slices asked for across the whole box (the plan draws those that meet what is visible).
    pub requested: u32,
    /// What the slices were cut from.
    pub source: SliceSource,
    /// The box every sample lies in (what the light buffers fit and the footprint covers);
    /// empty where nothing is visible.
    pub clip: (DVec3, DVec3),
    pub plan: FramePlan,
    /// Group 0's uniforms. `light_rect`'s texture size (zw) is the planned canvas; the renderer
    /// puts in the size of the light textures it keeps ([`FrameSetup::set_light_canvas`]).
    pub uniforms: FrameUniforms,
    pub variant: Variant,
    /// Behind the volume, where the picture is resolved.
    pub background: [f64; 3],
    /// The light-volume method's grid and what its light depends on in this frame's request.
    pub light_volume: Option<LightVolumePlan>,
}

impl FrameSetup {
    /// The light textures' size, where it is larger than planned (kept from an earlier frame),
    /// and the blur buffers' strides that follow from it.
    pub fn set_light_canvas(&mut self, canvas: [u32; 2]) {
        if self.plan.shadow.is_some() {
            self.uniforms.light_rect[2] = canvas[0] as f32;
            self.uniforms.light_rect[3] = canvas[1] as f32;
            let [rows, cols] = plan::blur_strides(canvas);
            self.uniforms.blur_line[2] = rows;
            self.uniforms.blur_line[3] = cols;
        }
    }
}

impl FrameRequest<'_> {
    /// The sweep and blend order. View-aligned slices face the eye; the others lie across the
    /// half vector, Eq. (1), and are drawn starting from the light's side.
    pub fn slicing(&self) -> Slicing {
        let (forward, _, _) = self.scene.camera.basis();
        let (sweep, order) = match self.settings.method {
            // The light volume's eye slices face the eye too: its light is no slice's.
            Method::ViewAligned | Method::LightVolume => (forward, BlendOrder::FrontToBack),
            _ => {
                let (axis, ftb) = half_angle_axis(-forward, self.scene.light.dir());
                let order = match ftb {
                    true => BlendOrder::FrontToBack,
                    false => BlendOrder::BackToFront,
                };
                (-axis, order)
            }
        };
        // A slab is drawn as its part of the whole: the whole's planes. A layer finer than the
        // volume asks for as many more slices as it is finer (the model's step rule).
        let finer = self
            .layers
            .iter()
            .map(|l| self.volume.min_voxel_size() / l.min_voxel_size())
            .fold(1.0f64, f64::max);
        let nyquist = match finer > 1.0 {
            true => ((nyquist_slices(sweep, self.volume.whole_dims()) as f64 * finer).ceil()
                as u32)
                .min(MAX_SLICES),
            false => nyquist_slices(sweep, self.volume.whole_dims()),
        };
        Slicing {
            sweep,
            order,
            nyquist,
        }
    }

    /// The slices asked for: fixed, Nyquist's, or for `Auto` what `converged` finds below the
    /// Nyquist count (the renderer's probe renders; not called otherwise).
    pub fn slice_count(
        &self,
        slicing: &Slicing,
        converged: impl FnOnce(u32) -> Result<u32>,
    ) -> Result<u32> {
        match self.settings.slices {
            SliceCount::Fixed(n) => Ok(n),
            SliceCount::Nyquist => Ok(slicing.nyquist),
            // Auto probes pictures read back, which a web page cannot wait for: there the
            // Nyquist count stands in (said in the viewer's panel).
            SliceCount::Auto if !crate::gpu::readback::CAN_WAIT => Ok(slicing.nyquist),
            SliceCount::Auto => converged(slicing.nyquist),
        }
    }
}

/// Gives `boxes` the region slices are cut to, and returns whether a layer is left uncut and the
/// scene's kept region. A layer left uncut keeps the whole box drawn: slices and segments are
/// the box's, and the cut becomes each sample's exact test for the base and the cut layers
/// (`UNCUT_LAYERS`).
fn set_cut(req: &FrameRequest, boxes: &mut Boxes) -> (bool, Region) {
    let uncut =
        !req.scene.cut.is_whole() && req.layers.iter().any(|l| !l.spec.cut && l.opacity() > 0.0);
    let whole = crate::model::cut::Cut::default();
    boxes.set_cut(match uncut {
        true => &whole,
        false => &req.scene.cut,
    });
    let e = DVec3::from_array(req.volume.extent());
    (uncut, req.scene.cut.region(e))
}

/// What no frame of this request can draw, refused before anything is cut or planned.
fn refuse(req: &FrameRequest) -> Result<()> {
    let (s, vol) = (req.settings, req.volume);
    if vol.part.is_some() && req.scene.soft_shadows > 0.0 && s.lit(req.scene.shadows) {
        // Diffusion couples the slabs across the light: each would wait for the whole light
        // of the slabs before it (its blur reaches past their margins), which the exclusive
        // product scan of hard shadows cannot give.
        return Err(Error::Distributed(
            "soft shadows couple the slabs across the light: not offered with --distributed \
             (use --soft-shadows 0)"
                .into(),
        ));
    }
    if !req.layers.is_empty() && s.integration == Integration::Preintegrated {
        // Pre-integration tabulates one TF's integrals over value; a sum of layers on their
        // own grids has no such table.
        return Err(Error::Parse(
            "pre-integrated slabs integrate one TF: with layers, draw with --integration point"
                .into(),
        ));
    }
    if s.method == Method::LightVolume && s.lit(req.scene.shadows) {
        if vol.part.is_some() {
            return Err(Error::Distributed(
                "the light-volume method is not carried by distributed slabs yet: use --method mspp"
                    .into(),
            ));
        }
        if !req.caps.float32_filterable {
            return Err(Error::Parse(
                "the light-volume method filters its f32 light, which this device cannot: use \
                 --method mspp"
                    .into(),
            ));
        }
    }
    if s.method == Method::LightVolume
        && s.light_volume_eye == LightVolumeEye::Rays
        && vol.part.is_some()
    {
        return Err(Error::Distributed(
            "the light volume's rays are not carried by distributed slabs: use --method mspp"
                .into(),
        ));
    }
    if s.method == Method::LightVolume
        && s.light_volume_eye == LightVolumeEye::Rays
        && s.integration == Integration::Preintegrated
    {
        return Err(Error::Parse(
            "the light volume's rays take point samples: use --integration point, or \
             --light-volume-eye slices"
                .into(),
        ));
    }
    if !req.layers.is_empty() && vol.part.is_some() {
        return Err(Error::Distributed(
            "layers are not carried by distributed slabs yet: render them on one GPU".into(),
        ));
    }
    Ok(())
}

/// Decides the frame for `requested` slices: cuts its slices from `boxes` into `stack` (kept
/// while its inputs stay) and plans it (settings and scene checked before). Refuses a light-buffer
/// size the device cannot hold, pre-integrated slabs and soft-shadowed slabs, slab margins too
/// thin for the light texels and an incoming light map of another size than the light buffer.
pub fn decide(
    req: &FrameRequest,
    slicing: &Slicing,
    requested: u32,
    boxes: &mut Boxes,
    stack: &mut KeptStack,
) -> Result<FrameSetup> {
    let s = req.settings;
    let vol = req.volume;
    let e = DVec3::from_array(vol.extent());
    refuse(req)?;
    let reach = slab_reach(req, slicing.sweep, requested);
    let source = source_for(req, reach)?;
    let Cuts {
        uncut,
        kept,
        region,
        clip,
        discard,
    } = cut_slices(req, (slicing, requested, source), boxes, stack);
    let (spacing, drawn) = (stack.stack.spacing, stack.stack.count);
    let l = req.scene.light.dir();
    // A light sample's segment, d / |s.l|, and the light's way between two soft-shadow blurs
    // (what the light buffer's texels follow and a blur spreads over).
    let segment = spacing / slicing.sweep.dot(l).abs().max(1e-6);
    let blur_way = segment * slices_per_blur(s).unwrap_or(1.0);
    let slices_lit = s.lit(req.scene.shadows) && s.method.slices_light();
    let (light, light_px) = light_for(req, clip, blur_way, slices_lit);
    let clip_from_world = req
        .scene
        .camera
        .clip_from_world(req.image[0] as f64 / req.image[1] as f64);
    let blur = soft_blur(req, &light, light_px, blur_way);
    let mut plan = FramePlan::new(
        req.caps,
        &PlanInput {
            settings: *s,
            shadows: req.scene.shadows,
            slices: drawn,
            image: req.image,
            light: light_px,
            front_to_back: slicing.order == BlendOrder::FrontToBack,
            footprint: footprint(clip_from_world, clip.0, clip.1, req.image),
            seeded: req.incoming.is_some(),
            blurred: blur.on,
        },
    )?;
    if let Purpose::LightOnly { .. } = req.purpose {
        plan = plan.light_only();
    }
    let lit = plan.shadow.is_some();
    let clip_z = slab_clip(req, &light, light_px, slicing.sweep, lit)?;
    let seeded = seeded(req.incoming, light_px, lit)?;
    let lb = FrameUniforms::light_box(l, &region);
    let light_volume = light_volume_for(req, clip);
    let (tex_scale, tex_offset) = texture_scale(vol, e);
    let uniforms = FrameUniforms {
        clip_from_world: mat(clip_from_world),
        light_from_world: mat(
            light_volume.map_or(light.light_from_world, |p| p.grid.tex_from_world)
        ),
        eye_pos: v4(req.scene.camera.eye(), 1.0),
        box_extent: v4(e, 0.0),
        sweep: v4(slicing.sweep, spacing),
        light_dir: v4(l, segment),
        params: [
            req.scene.ambient as f32,
            (1.0 / DREF) as f32,
            (LUT_SIZE - 1) as f32,
            req.scene.shading as f32,
        ],
        volume_scale: v4(tex_scale, 0.0),
        volume_offset: v4(tex_offset, 0.0),
        clip_z,
        group: [
            plan.m,
            plan.shadow.map_or(0, |sp| sp.layout.last_channel(plan.m)),
            0,
            0,
        ],
        light_rect: match plan.shadow {
            Some(sp) => {
                let c = plan::light_canvas(sp.size, req.caps.max_texture_2d);
                [
                    sp.size[0] as f32,
                    sp.size[1] as f32,
                    c[0] as f32,
                    c[1] as f32,
                ]
            }
            None => [1.0; 4],
        },
        light_faces: lb.faces,
        light_behind: lb.behind,
        light_inv: lb.inv,
        crop_center: v4(0.5 * (kept.lo + kept.hi), 0.0),
        crop_half: v4(0.5 * (kept.hi - kept.lo), 0.0),
        planes: FrameUniforms::planes(&kept),
        plane_light: lb.planes,
        voxel: voxel_size(vol, e),
        blur: [blur.taps[0], blur.taps[1], 0.0, 0.0],
        blur_iir: blur.iir,
        world_from_clip: mat(clip_from_world.inverse()),
        ray_lo: v4(clip.0, 0.0),
        ray_hi: v4(clip.1, 0.0),
        blur_line: match plan.shadow {
            Some(sp) => {
                let c = plan::light_canvas(sp.size, req.caps.max_texture_2d);
                let [rows, cols] = plan::blur_strides(c);
                [blur.pad[0], blur.pad[1], rows, cols]
            }
            None => [0; 4],
        },
    };
    let variant = Variant {
        layout: plan.shadow.map(|p| p.layout),
        // The light volume is read at the sample: no half segment to add.
        midpoint: s.estimator == ShadowEstimator::Midpoint && light_volume.is_none(),
        preintegrated: s.integration == Integration::Preintegrated,
        seeded,
        clipped: vol.part.is_some(),
        cropped: kept.cropped,
        planes: kept.planes.len() as u32,
        discard,
        shading: req.scene.shading > 0.0,
        gradient_texture: req.scene.shading > 0.0 && s.gradient == Gradient::Texture,
        layers: req.layers.len() as u32,
        uncut_layers: uncut,
        layer_labels: label_bits(req.layers),
        light_volume: light_volume.is_some(),
    };
    let light_volume = light_volume.map(|p| LightVolumePlan {
        key: light_key(&p, &uniforms, &variant, req.scene.soft_shadows),
        ..p
    });
    Ok(FrameSetup {
        slicing: *slicing,
        requested,
        source,
        clip,
        plan,
        uniforms,
        variant,
        background: req.scene.background,
        light_volume,
    })
}

/// What the cut makes of a frame (`cut_slices`).
struct Cuts {
    /// A layer is left uncut (`set_cut`).
    uncut: bool,
    /// The scene's kept region, and the region the boxes were cut to.
    kept: Region,
    region: Region,
    /// The box every sample lies in (empty where nothing is visible or kept).
    clip: (DVec3, DVec3),
    /// Fragments outside the planes are dropped (`CutBy::Fragments`).
    discard: bool,
}

/// Cuts the frame's slices from `boxes` into `stack` (kept while its inputs stay): the
/// visible boxes of `source` under the cut, the polygons cut by its planes unless fragments
/// are.
fn cut_slices(
    req: &FrameRequest,
    (slicing, requested, source): (&Slicing, u32, SliceSource),
    boxes: &mut Boxes,
    stack: &mut KeptStack,
) -> Cuts {
    let e = DVec3::from_array(req.volume.extent());
    let (uncut, kept) = set_cut(req, boxes);
    let region = boxes.region().clone();
    let (cut_from, clip) = boxes.boxes(source);
    // Nothing visible or kept: an empty clip box gives no slices and the frame is just cleared.
    let clip = clip.unwrap_or((DVec3::ZERO, DVec3::ZERO));
    let discard = req.settings.cut_by == CutBy::Fragments && !region.planes.is_empty() && !uncut;
    // Fragments outside the planes are dropped where the polygons are whole.
    let planes = if discard {
        Vec::new()
    } else {
        region.planes.clone()
    };
    let polygons_cut_by = Region {
        planes,
        ..region.clone()
    };
    stack.update(e, cut_from, &polygons_cut_by, slicing.sweep, requested);
    Cuts {
        uncut,
        kept,
        region,
        clip,
        discard,
    }
}

/// Bit k: layer k is a label layer (the shaders' `LAYER_LABELS`).
fn label_bits(layers: &[Layer]) -> u32 {
    (layers.iter().enumerate())
        .filter(|(_, l)| l.is_labels())
        .fold(0, |bits, (k, _)| bits | 1 << k)
}

/// How far a slice's samples reach past it: 0 for point samples; a pre-integrated slab reaches
/// half a segment either side of its slice (a segment is the spacing over |s.dir| or |s.l|,
/// half again for the perspective's spread), so slices must be cut from wherever such a slab
/// can meet what is visible.
fn slab_reach(req: &FrameRequest, sweep: DVec3, requested: u32) -> f64 {
    let s = req.settings;
    if s.integration == Integration::Point {
        return 0.0;
    }
    let e = DVec3::from_array(req.volume.extent());
    let dims = req.volume.whole_dims();
    let d = sweep_extent(e, sweep) / requested.max(1) as f64;
    let (forward, _, _) = req.scene.camera.basis();
    // Light slabs only where there are light passes.
    let cos_l = match s.lit(req.scene.shadows) && s.method.slices_light() {
        true => sweep.dot(req.scene.light.dir()).abs(),
        false => 1.0,
    };
    let cos = sweep.dot(forward).abs().min(cos_l).max(0.1);
    // Rounded up to a 64th of a voxel, so frames that differ little share the boxes.
    let voxel = (0..3)
        .map(|a| e[a] / dims[a] as f64)
        .fold(f64::MAX, f64::min);
    ((0.75 * d / cos / voxel * 64.0).ceil() / 64.0 * voxel).min(e.max_element())
}

/// Which boxes the slices are cut from: the visible ones, grown by a slab's reach, or (a slab's
/// light-only frame) cut to the layers it keeps. Pre-integrated slabs of a distributed render
/// are refused: they would reach past the slab's halo.
fn source_for(req: &FrameRequest, reach: f64) -> Result<SliceSource> {
    let grain: EmptySpace = req.settings.empty_space;
    let part = req.volume.part;
    match (req.purpose.layers(), part, reach == 0.0) {
        (Some(layers), Some(_), true) => Ok(SliceSource::Layers { layers, grain }),
        (_, _, true) => Ok(SliceSource::Visible(grain)),
        (_, Some(_), false) => Err(Error::Distributed(
            "pre-integrated slabs reach past a slab's halo: use --integration point".into(),
        )),
        (_, None, false) => Ok(SliceSource::Around { reach, grain }),
    }
}

/// Voxels of the whole volume's grid inside `clip`, per axis (what the light buffer resolves).
fn clip_voxels(vol: &Volume, clip: (DVec3, DVec3)) -> [f64; 3] {
    let e = DVec3::from_array(vol.extent());
    let frac = (clip.1 - clip.0) / e;
    let dims = vol.whole_dims();
    [0, 1, 2].map(|i| dims[i] as f64 * frac[i])
}

/// A voxel's size along each axis in world units (of the whole volume's grid), and the least.
fn voxel_size(vol: &Volume, e: DVec3) -> [f32; 4] {
    let d = vol.whole_dims();
    let h = DVec3::new(e.x / d[0] as f64, e.y / d[1] as f64, e.z / d[2] as f64);
    v4(h, h.min_element())
}

/// Texture coordinates `world * scale + offset`: the whole box onto the whole texture, or a
/// slab's layers.
fn texture_scale(vol: &Volume, e: DVec3) -> (DVec3, DVec3) {
    let (mut scale, mut offset) = (1.0 / e, DVec3::splat(0.5));
    if let Some(p) = vol.part {
        let (nz, count) = (p.whole[2] as f64, p.count as f64);
        scale.z = nz / (e.z * count);
        offset.z = (0.5 * nz - p.first as f64) / count;
    }
    (scale, offset)
}

/// What a slab keeps, as world z ranges `[eye lo, eye hi, light lo, light hi]`: eye samples in
/// its own part, light samples there and in the margins beside (or the layers asked for);
/// everything for a whole volume. The margins must reach as far as the light texels an eye
/// sample filters (sqrt(2) texels across, over |s.l| on its plane): frames whose texels would
/// need more are refused.
fn slab_clip(
    req: &FrameRequest,
    light: &LightProjection,
    light_px: [u32; 2],
    sweep: DVec3,
    lit: bool,
) -> Result<[f32; 4]> {
    let Some(p) = req.volume.part else {
        return Ok([-f32::MAX, f32::MAX, -f32::MAX, f32::MAX]);
    };
    let (nz, ez) = (p.whole[2], req.volume.extent()[2]);
    let b = |i| slab::face_bound(i, nz, ez) as f32;
    let kept = req.purpose.layers().unwrap_or(p.lit);
    if lit {
        check_margins(light, light_px, sweep, req.scene.light.dir(), &p, ez)?;
    }
    Ok([b(p.own.0), b(p.own.1), b(kept.0), b(kept.1)])
}

/// The slab margins against the light texels an eye sample near a cut filters.
fn check_margins(
    light: &LightProjection,
    light_px: [u32; 2],
    sweep: DVec3,
    l: DVec3,
    p: &Slab,
    ez: f64,
) -> Result<()> {
    let m = light.light_from_world;
    let texel = (2.0 / (m.row(0).truncate().length() * light_px[0] as f64))
        .max(2.0 / (m.row(1).truncate().length() * light_px[1] as f64));
    let need = 2f64.sqrt() * texel / sweep.dot(l).abs().max(1e-6);
    let have = slab::LIGHT_MARGIN as f64 * ez / p.whole[2] as f64;
    if need > have {
        return Err(Error::Distributed(format!(
            "light texels of {texel:.4} need slab margins of {need:.4}, over the {have:.4} held: \
             raise --light-res"
        )));
    }
    Ok(())
}

/// Whether the light sets start from an incoming map: only a lit frame has them, and the map
/// must be the light buffer's size texel for texel.
fn seeded(incoming: Option<[u32; 2]>, light_px: [u32; 2], lit: bool) -> Result<bool> {
    match incoming {
        Some(size) if lit => {
            if size != light_px {
                return Err(Error::Distributed(format!(
                    "an incoming light map of {}x{} texels for a light buffer of {}x{}",
                    size[0], size[1], light_px[0], light_px[1]
                )));
            }
            Ok(true)
        }
        _ => Ok(false),
    }
}

/// The box `[-e/2, e/2]`'s extent along the unit direction s (what N slices divide).
pub fn sweep_extent(e: DVec3, s: DVec3) -> f64 {
    (0..3).map(|a| e[a] * s[a].abs()).sum()
}

/// Two slices per voxel crossed along the slicing direction: Nyquist for trilinearly
/// reconstructed data (one per voxel leaves visible wood grain on dense TFs, 21 vs 32 dB on the
/// blobs at 64 vs 256 slices).
pub fn nyquist_slices(sweep: DVec3, dims: [u32; 3]) -> u32 {
    ((2.0 * voxels_along(sweep, dims)).ceil() as u32).clamp(1, MAX_SLICES)
}

/// The pixels of a `size` image that the box `[lo, hi]` can cover through `clip_from_world`,
/// `[x0, y0, x1, y1)`, a pixel wider on each side; the whole image when a corner lies behind the
/// eye.
pub fn footprint(clip_from_world: DMat4, lo: DVec3, hi: DVec3, size: [u32; 2]) -> [u32; 4] {
    let (mut a, mut b) = (glam::DVec2::splat(f64::MAX), glam::DVec2::splat(f64::MIN));
    for c in crate::model::scene::box_corners(hi - lo) {
        let q = clip_from_world * (c + 0.5 * (lo + hi)).extend(1.0);
        if q.w <= 1e-9 {
            return [0, 0, size[0], size[1]];
        }
        let ndc = q.truncate().truncate() / q.w;
        a = a.min(ndc);
        b = b.max(ndc);
    }
    let (w, h) = (size[0] as f64, size[1] as f64);
    // NDC y is up, pixel rows go down.
    let x0 = ((a.x * 0.5 + 0.5) * w - 1.0).floor().clamp(0.0, w) as u32;
    let x1 = ((b.x * 0.5 + 0.5) * w + 1.0).ceil().clamp(0.0, w) as u32;
    let y0 = ((0.5 - b.y * 0.5) * h - 1.0).floor().clamp(0.0, h) as u32;
    let y1 = ((0.5 - a.y * 0.5) * h + 1.0).ceil().clamp(0.0, h) as u32;
    [x0, y0, x1.max(x0), y1.max(y0)]
}

fn mat(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

fn v4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}
