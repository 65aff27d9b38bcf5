//! Past one GPU: a volume cut into z slabs ([`crate::volume::slab`]), one per process, with
//! shadows that cross the cuts exactly and the slabs' pictures composited in view order. What
//! every slab does ([`SlabView`]) and the orders are here, apart from the transport: the MPI
//! driver (`mpi.rs`, feature `mpi`) and [`render_in_process`] (tests, and a check without MPI)
//! run the same steps.
//!
//! Why it is exact: every slab draws the whole volume's slice planes cut to its own part, in
//! one light-buffer frame (the whole volume's visible bounds). Along a light ray the planes
//! and the slabs are met in one order each, so whatever a slab nearer the light holds lies on
//! earlier planes: the light entering a slab is the product of the nearer slabs' whole light
//! maps (an exclusive product scan in light order), and a slab seeded with it lights its planes
//! as the one-process render does. Along an eye ray the premultiplied `over` is associative, so
//! the slabs' pictures composite to the one-process picture, in the order the ray meets them.

#[cfg(feature = "mpi")]
pub mod mpi;

use std::sync::Arc;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::model::image::to_rgb8;
use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;
use crate::render::FrameStats;
use crate::render::Renderer;
use crate::volume::slab::{face_bound, Slab, LIGHT_MARGIN};
use crate::volume::Volume;

/// Premultiplied RGBA, as the eye buffer holds it.
pub type Rgba = [f32; 4];

/// A light map: transmittance per texel of the light buffers' used part, and its size.
pub type LightMap = (Vec<f32>, [u32; 2]);

/// Which way the light crosses the slabs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightOrder {
    /// Slab 0 is nearest the light (the light shines toward +z).
    Ascending,
    /// The last slab is nearest the light.
    Descending,
}

/// The order the light meets the slabs: the one nearest the light first. Light along the cuts
/// (no slab shadows another) takes either; its maps are 1 where another slab draws.
pub fn light_order(scene: &Scene) -> LightOrder {
    // `dir` points toward the light: a light above (+z) reaches the last slab first.
    if scene.light.dir().z > 0.0 {
        LightOrder::Descending
    } else {
        LightOrder::Ascending
    }
}

/// `front over back`, premultiplied, pixel by pixel: `C = Cf + (1 - Af) Cb`, alike for alpha.
pub fn over(front: &[Rgba], back: &[Rgba]) -> Vec<Rgba> {
    front
        .iter()
        .zip(back)
        .map(|(f, b)| {
            let t = 1.0 - f[3];
            [
                f[0] + t * b[0],
                f[1] + t * b[1],
                f[2] + t * b[2],
                f[3] + t * b[3],
            ]
        })
        .collect()
}

/// Whether the slabs below the cut at world height `z` lie in front of those above it, for
/// every pixel: an eye ray from below can meet the upper part only after crossing the cut, and
/// one that never crosses it meets one side only (so the order does not matter to it). With the
/// eye inside the slabs' range, cuts below the eye and above it take opposite orders: rays
/// looking up and down meet the slabs in opposite orders.
pub fn below_in_front(scene: &Scene, z: f64) -> bool {
    scene.camera.eye().z < z
}

/// The pictures of the parts below and above the cut at world height `z`, composited in the
/// order the eye meets them ([`below_in_front`]).
pub fn in_view_order(scene: &Scene, z: f64, lower: &[Rgba], upper: &[Rgba]) -> Vec<Rgba> {
    if below_in_front(scene, z) {
        over(lower, upper)
    } else {
        over(upper, lower)
    }
}

/// Composites the pictures of consecutive slabs, lowest first, into one: adjacent groups meet
/// at their cut in the order [`below_in_front`] gives (a tree over slab order).
pub fn composite(
    scene: &Scene,
    slabs: &[Slab],
    extent_z: f64,
    images: Vec<Vec<Rgba>>,
) -> Vec<Rgba> {
    let mut groups: Vec<(u32, Vec<Rgba>)> = slabs.iter().map(|s| s.own.0).zip(images).collect();
    let nz = slabs.first().map_or(1, |s| s.whole[2]);
    while groups.len() > 1 {
        let mut next = Vec::with_capacity(groups.len().div_ceil(2));
        let mut it = groups.into_iter();
        while let Some((lo, a)) = it.next() {
            match it.next() {
                Some((cut, b)) => {
                    let z = face_bound(cut, nz, extent_z);
                    next.push((lo, in_view_order(scene, z, &a, &b)));
                }
                None => next.push((lo, a)),
            }
        }
        groups = next;
    }
    groups.pop().map(|g| g.1).unwrap_or_default()
}

/// The union of boxes (None: empty).
pub fn union(a: Option<(DVec3, DVec3)>, b: Option<(DVec3, DVec3)>) -> Option<(DVec3, DVec3)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, b) => a.or(b),
    }
}

/// One slab on its GPU: what each rank of a distributed render does, between the exchanges.
pub struct SlabView {
    renderer: Renderer,
    slab: Slab,
}

impl SlabView {
    /// The slab's volume (`Volume::part` says where it lies) uploaded alone, with the TF.
    pub fn new(
        ctx: GpuContext,
        vol: Volume,
        tf: &TransferFunction,
        size: [u32; 2],
    ) -> Result<Self> {
        let slab = vol
            .part
            .ok_or_else(|| Error::Distributed("a slab view needs a slab of a volume".into()))?;
        let mut renderer = Renderer::new(ctx, size[0], size[1])?;
        renderer.parts().0.set_volume(Arc::new(vol))?;
        renderer.set_transfer_function(tf);
        Ok(SlabView { renderer, slab })
    }

    pub fn slab(&self) -> Slab {
        self.slab
    }

    /// The whole volume's box height (world units).
    pub fn extent_z(&self) -> f64 {
        self.renderer
            .shared()
            .volume()
            .map_or(1.0, |v| v.extent()[2])
    }

    /// The visible bounds of this slab's own part.
    pub fn own_bounds(&self) -> Option<(DVec3, DVec3)> {
        self.renderer.shared().visible_bounds()
    }

    /// The whole volume's visible bounds (the union of every slab's own).
    pub fn set_bounds(&mut self, b: Option<(DVec3, DVec3)>) {
        self.renderer.parts().0.set_visible_bounds(b);
    }

    /// The light this slab lets through, from its light passes alone, in two parts: `(G, F)`,
    /// what all but its margin toward the next slab in light order lets through, and what all
    /// of it does (the same where it is last). The next slab draws that margin itself (its
    /// light texels filter across the cut), so it takes G of this one and F of those before
    /// ([`incoming_lights`]). None: the frame has no shadows.
    pub fn light_maps(
        &mut self,
        scene: &Scene,
        s: &RenderSettings,
        last: bool,
    ) -> Result<(Option<(LightMap, LightMap)>, FrameStats)> {
        let own = self.slab.own;
        let m = LIGHT_MARGIN.min(own.1 - own.0);
        let (g, margin) = match (last, light_order(scene)) {
            (true, _) => (own, None),
            (false, LightOrder::Ascending) => ((own.0, own.1 - m), Some((own.1 - m, own.1))),
            (false, LightOrder::Descending) => ((own.0 + m, own.1), Some((own.0, own.0 + m))),
        };
        let mut pass = |layers| -> Result<(Option<LightMap>, FrameStats)> {
            let (shared, view) = self.renderer.parts();
            view.set_incoming_light(shared, None);
            let stats = view.render_light(shared, scene, s, Some(layers))?;
            Ok((view.read_light_map(shared)?, stats))
        };
        // A part with no slices lets all light through (its frame has no light map).
        let (g_map, stats) = pass(g)?;
        let m_map = match margin {
            Some(layers) => pass(layers)?.0,
            None => None,
        };
        let maps = match (g_map, m_map) {
            (None, None) => None,
            (Some(g), None) => Some((g.clone(), g)),
            (None, Some(m)) => Some(((vec![1.0; m.0.len()], m.1), m)),
            (Some(g), Some(mut f)) => {
                multiply(&mut f.0, &g.0);
                Some((g, f))
            }
        };
        Ok((maps, stats))
    }

    /// The slab's premultiplied picture, lit by `incoming` (None: full light).
    pub fn render(
        &mut self,
        scene: &Scene,
        s: &RenderSettings,
        incoming: Option<&LightMap>,
    ) -> Result<(Vec<Rgba>, FrameStats)> {
        let stats = {
            let (shared, view) = self.renderer.parts();
            view.set_incoming_light(shared, incoming.map(|(v, sz)| (v.as_slice(), *sz)));
            view.render(shared, scene, s)?
        };
        let px = self.renderer.view().read_eye(self.renderer.shared())?;
        Ok((px, stats))
    }
}

/// Multiplies `b` into `a`, texel by texel.
pub fn multiply(a: &mut [f32], b: &[f32]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x *= y;
    }
}

/// The light entering each slab, given each slab's `(G, F)` ([`SlabView::light_maps`]), slab
/// order: for the q-th slab in light order the product of F of the slabs before its neighbour
/// and G of that neighbour (None for the first: full light). The MPI driver computes the same
/// by an exclusive product scan of F and one message to the next rank.
pub fn incoming_lights(
    maps: &[Option<(LightMap, LightMap)>],
    order: LightOrder,
) -> Vec<Option<LightMap>> {
    let k = maps.len();
    let idx: Vec<usize> = match order {
        LightOrder::Ascending => (0..k).collect(),
        LightOrder::Descending => (0..k).rev().collect(),
    };
    let mut out = vec![None; k];
    // The product of F before the current slab, and what goes to the next one.
    let mut scan: Option<LightMap> = None;
    let mut next: Option<LightMap> = None;
    for i in idx {
        out[i] = next.take();
        if let Some((g, f)) = &maps[i] {
            let mut h = g.clone();
            if let Some(e) = &scan {
                multiply(&mut h.0, &e.0);
            }
            next = Some(h);
            match &mut scan {
                Some(e) => multiply(&mut e.0, &f.0),
                None => scan = Some(f.clone()),
            }
        } else {
            next = scan.clone();
        }
    }
    out
}

/// The distributed render in one process, slab after slab on one GPU (tests, and a check of
/// the method without MPI): the picture `mpirun -n parts mspp render --distributed` makes.
pub fn render_in_process(
    ctx: &GpuContext,
    whole: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    s: &RenderSettings,
    size: [u32; 2],
    parts: u32,
) -> Result<image::RgbImage> {
    let mut views = (0..parts)
        .map(|k| SlabView::new(ctx.clone(), whole.slab(k, parts)?, tf, size))
        .collect::<Result<Vec<_>>>()?;
    let bounds = views.iter().fold(None, |b, v| union(b, v.own_bounds()));
    for v in &mut views {
        v.set_bounds(bounds);
    }
    let shadows = s.lit(scene.shadows);
    let incoming = if shadows {
        let order = light_order(scene);
        let last = match order {
            LightOrder::Ascending => parts as usize - 1,
            LightOrder::Descending => 0,
        };
        let maps = views
            .iter_mut()
            .enumerate()
            .map(|(i, v)| match i == last {
                // The last slab in light order shadows no other.
                true => Ok(None),
                false => v.light_maps(scene, s, false).map(|m| m.0),
            })
            .collect::<Result<Vec<_>>>()?;
        incoming_lights(&maps, order)
    } else {
        vec![None; parts as usize]
    };
    let images = views
        .iter_mut()
        .zip(&incoming)
        .map(|(v, inc)| v.render(scene, s, inc.as_ref()).map(|r| r.0))
        .collect::<Result<Vec<_>>>()?;
    let slabs: Vec<Slab> = views.iter().map(|v| v.slab()).collect();
    let px = composite(scene, &slabs, whole.extent()[2], images);
    Ok(to_rgb8(&px, size, scene.background))
}
