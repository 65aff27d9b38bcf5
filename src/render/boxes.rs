//! What slices are cut from, on the CPU: the bricks a TF makes visible and the scene's cut keeps,
//! their boxes, the visible bounds as one box, and (made when a frame first needs them) the boxes
//! grown by a pre-integrated slab's reach and a slab's boxes cut to voxel layers. Frame setup
//! picks one of these ([`SliceSource`]); nothing here touches the GPU.

use glam::DVec3;

use super::cache::BoundedCache;
use crate::model::cut::{Cut, Region};
use crate::model::settings::EmptySpace;
use crate::model::transfer::TransferFunction;
use crate::occupancy::Bricks;
use crate::slicer::BoxSet;
use crate::volume::Volume;

/// Which boxes a frame's slices are cut from (frame setup decides).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SliceSource {
    /// What the TF makes visible, at the grain asked for.
    Visible(EmptySpace),
    /// The same grown by `reach` (pre-integrated slabs reach that far past their slice).
    Around { reach: f64, grain: EmptySpace },
    /// A slab's light-only frame: the visible part cut to voxel layers `[lo, hi)` along z.
    Layers {
        layers: (u32, u32),
        grain: EmptySpace,
    },
}

/// Grown boxes kept per reach: the viewer's preview and still frames differ in slices, so in
/// reach.
const AROUND_KEPT: usize = 4;
/// Layer-cut boxes kept per layer range (a slab's frames ask for two or three).
const LAYERS_KEPT: usize = 4;

/// The volume's visible bricks and the boxes cut from them, for the current TF and cut.
pub struct Boxes {
    bricks: Bricks,
    /// The volume's box `[-e/2, e/2]` (the whole volume's, for a slab).
    extent: DVec3,
    /// What the scene keeps, and that in world coordinates.
    cut: Cut,
    region: Region,
    /// The layers a slab keeps lit (its own and the margins), where the volume is a slab.
    lit: Option<(u32, u32)>,
    bricks_boxes: BoxSet,
    bounds_box: BoxSet,
    /// (the boxes within reach of a visible brick, the bounds grown by it), by reach bits.
    around: BoundedCache<u64, (BoxSet, BoxSet)>,
    layered: BoundedCache<((u32, u32), EmptySpace), BoxSet>,
}

impl Boxes {
    /// The boxes of `vol` under `tf`.
    pub fn new(vol: &Volume, tf: &TransferFunction) -> Self {
        let extent = DVec3::from_array(vol.extent());
        let mut b = Boxes {
            bricks: Bricks::new(vol),
            extent,
            cut: Cut::default(),
            region: Region::whole(extent),
            lit: vol.part.map(|p| p.lit),
            bricks_boxes: BoxSet::new(Vec::new()),
            bounds_box: BoxSet::new(Vec::new()),
            around: BoundedCache::new(AROUND_KEPT),
            layered: BoundedCache::new(LAYERS_KEPT),
        };
        b.set_tf(vol, tf);
        b
    }

    /// The visible set for a new TF.
    pub fn set_tf(&mut self, vol: &Volume, tf: &TransferFunction) {
        self.bricks.set_tf(vol, tf);
        self.cut_boxes();
    }

    /// What the scene's layers show, as world boxes, kept visible through new TFs.
    pub fn set_layers(&mut self, vol: &Volume, tf: &TransferFunction, boxes: &[(DVec3, DVec3)]) {
        self.bricks.set_layers(vol, tf, boxes);
        self.cut_boxes();
    }

    /// The boxes for what `cut` keeps (nothing is done where it is the cut they are for).
    pub fn set_cut(&mut self, cut: &Cut) {
        if *cut != self.cut {
            self.cut = *cut;
            self.region = cut.region(self.extent);
            self.cut_boxes();
        }
    }

    /// The kept region the boxes are cut to.
    /// The volume's bricks under the current TF and layers.
    pub fn bricks(&self) -> &Bricks {
        &self.bricks
    }

    pub fn region(&self) -> &Region {
        &self.region
    }

    /// The smallest box holding every visible point, whatever the cut (of a slab: of its own
    /// part, until [`Boxes::set_bounds`] gives it the whole's).
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        self.bricks.bounds()
    }

    /// World boxes of the bricks the TF shows, whatever the cut ([`Bricks::boxes`]).
    pub fn visible_bricks(&self) -> Vec<(DVec3, DVec3)> {
        self.bricks.boxes()
    }

    /// A slab's visible bounds replaced by the whole volume's, so its slices and light frame are
    /// the whole's.
    pub fn set_bounds(&mut self, bounds: Option<(DVec3, DVec3)>) {
        self.bricks.set_bounds(bounds);
        self.cut_boxes();
    }

    /// The boxes slices are cut from, for the bricks' visible set and bounds and the cut; a
    /// slab's bounds box is cut to the slab (its bricks lie in it already).
    fn cut_boxes(&mut self) {
        self.bricks_boxes = BoxSet::new(kept(&self.region, self.bricks.boxes()));
        let own = self.lit.map(|(lo, hi)| self.bricks.layer_box(lo, hi));
        let bounds = self.bricks.bounds().and_then(|(lo, hi)| match own {
            Some((a, b)) => {
                let (lo, hi) = (lo.max(a), hi.min(b));
                (lo.z < hi.z).then_some((lo, hi))
            }
            None => Some((lo, hi)),
        });
        let bounds = bounds.and_then(|(lo, hi)| self.region.bounds_within(lo, hi));
        self.bounds_box = BoxSet::new(bounds.into_iter().collect());
        self.around.clear();
        self.layered.clear();
    }

    /// The boxes `source` names, and the box their samples can reach (what is visible and
    /// kept: what the light buffers fit and the footprint covers); None where nothing is.
    pub fn boxes(&mut self, source: SliceSource) -> (&BoxSet, Option<(DVec3, DVec3)>) {
        let grain = |g: EmptySpace, bricks, bounds| match g {
            EmptySpace::Bricks => bricks,
            EmptySpace::Bounds => bounds,
        };
        let region = &self.region;
        let within =
            |b: Option<(DVec3, DVec3)>| b.and_then(|(lo, hi)| region.bounds_within(lo, hi));
        match source {
            SliceSource::Visible(g) => (
                grain(g, &self.bricks_boxes, &self.bounds_box),
                within(self.bricks.bounds()),
            ),
            SliceSource::Around { reach, grain: g } => {
                let clip = within(self.bricks.bounds_within(reach));
                let bricks = &self.bricks;
                let (a, b) = self.around.get_or_insert_with(reach.to_bits(), || {
                    (
                        BoxSet::new(kept(region, bricks.boxes_within(reach))),
                        BoxSet::new(within(bricks.bounds_within(reach)).into_iter().collect()),
                    )
                });
                (grain(g, a, b), clip)
            }
            SliceSource::Layers { layers, grain: g } => {
                let clip = within(self.bricks.bounds());
                let (a, b) = self.bricks.layer_box(layers.0, layers.1);
                let from = grain(g, &self.bricks_boxes, &self.bounds_box);
                let set = self.layered.get_or_insert_with((layers, g), || {
                    let boxes = from
                        .boxes
                        .iter()
                        .map(|&(lo, hi)| (lo.max(a), hi.min(b)))
                        .filter(|(lo, hi)| lo.z < hi.z)
                        .collect();
                    BoxSet::new(boxes)
                });
                (set, clip)
            }
        }
    }
}

/// The boxes cut to the crop box, less those the cut keeps nothing of.
fn kept(region: &Region, boxes: Vec<(DVec3, DVec3)>) -> Vec<(DVec3, DVec3)> {
    if region.is_whole() {
        return boxes;
    }
    boxes
        .into_iter()
        .filter_map(|(lo, hi)| region.crop_box(lo, hi))
        .filter(|(lo, hi)| !region.excludes_box(*lo, *hi))
        .collect()
}
