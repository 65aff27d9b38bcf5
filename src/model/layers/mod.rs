//! Layers (scene model, "Layers"): volumes drawn over the base in one scene. What a person asks
//! for ([`LayerSpec`], parsed from `FILE[,key=value...]` once for the command line, sessions and
//! the page), a layer read and placed on the base ([`Layer`]: its TF or label table, its
//! opacity, whether the cut applies), and the lookups every renderer shares: the map from the
//! base's world box to the layer's texture coordinates, a label layer's pre-classified voxels
//! (what a linear texture filter interpolates: alpha and alpha-weighted colour, never a label),
//! the CPU sample the ground truth takes, and the world boxes of what a layer shows. No GPU.

mod sampler;
mod spec;

use std::sync::Arc;

use glam::{DMat3, DMat4, DVec3};

pub use sampler::LayerSampler;
pub use spec::{
    parse_iso_levels, parse_transform, read_transform, IsoLevel, LayerKind, LayerSpec, LAYER_KEYS,
    MAX_ISO_LEVELS,
};

use crate::error::{Error, Result};
use crate::model::transfer::TransferFunction;
use crate::volume::formats::{self, LoadOptions};
use crate::volume::labels::LabelTable;
use crate::volume::placement::{corner_box, Placement};
use crate::volume::Volume;

/// Most layers a scene holds over its base (the scene model's "up to three more").
pub const MAX_LAYERS: usize = 3;

/// A label volume is read with its raw values mapped from `0..LABEL_SCALE` to `0..1`: a power
/// of two, so `raw / 2^24` and back are exact in f32 for every label below it.
pub const LABEL_SCALE: f64 = 16_777_216.0;

/// The TF a scalar layer gets without `tf=`: a colour wash over its range (said when chosen).
pub const WASH_PRESET: &str = "wash";

/// What a layer's voxels mean.
#[derive(Clone, Debug)]
pub enum Content {
    /// Normalised values (the layer's volume) through a TF.
    Scalar { tf: TransferFunction },
    /// Labels: each voxel's slot in `values` (the distinct labels, ascending), and the table.
    Labels {
        table: LabelTable,
        values: Vec<i64>,
        slots: Vec<u16>,
    },
}

/// A layer read and placed on its base.
#[derive(Clone, Debug)]
pub struct Layer {
    pub spec: LayerSpec,
    /// Its grid and facts; a label layer's values are dropped (its `slots` hold the labels).
    pub volume: Arc<Volume>,
    pub content: Content,
    pub placement: Placement,
    /// The base's world box coordinates -> the layer's texture coordinates.
    pub world_to_tex: DMat4,
    /// Lines a person should hear once: the preset chosen, a frame of reference that differs.
    pub notes: Vec<String>,
}

/// One layer's extinction-weighted colour and extinction at a point (`sigma rgb`, `sigma`).
pub type Emission = ([f64; 3], f64);

impl Layer {
    /// Reads `spec`'s file and places it on `base` (whose world box the scene fills).
    pub fn load(base: &Volume, spec: &LayerSpec) -> Result<Layer> {
        spec.check()?;
        let name = spec.path.display().to_string();
        let table = spec.labels.as_deref().map(LabelTable::read).transpose()?;
        let asked_labels = spec.kind == Some(LayerKind::Labels) || table.is_some();
        let opts = |range| LoadOptions {
            range,
            ..LoadOptions::default()
        };
        let as_labels = || formats::open(&spec.path, &opts(Some((0.0, LABEL_SCALE))), None);
        // A file says it holds labels only once read; read it as labels where asked or said.
        let first = match asked_labels {
            true => as_labels()?,
            false => formats::open(&spec.path, &opts(spec.range), None)?,
        };
        let labels = match spec.kind {
            Some(k) => k == LayerKind::Labels,
            None => asked_labels || first.meta.holds_labels,
        };
        let mut notes = Vec::new();
        let content = match labels {
            true => {
                if !spec.iso.is_empty() {
                    return Err(Error::Parse(format!(
                        "layer {name}: iso= draws lines through a scalar layer's values; this \
                         is a label layer (its regions have outlines)"
                    )));
                }
                let v = if asked_labels { first } else { as_labels()? };
                return Layer::new(base, spec, label_content(v, table, &name, LABEL_SCALE)?);
            }
            false => match &spec.tf {
                Some(arg) => TransferFunction::for_volume(Some(arg), &first)?,
                None => {
                    notes.push(format!(
                        "layer {name}: no tf= given, drawn with the '{WASH_PRESET}' colour wash \
                         over {}",
                        range_text(&first)
                    ));
                    TransferFunction::preset(WASH_PRESET)?
                }
            },
        };
        let mut layer = Layer::new(base, spec, (first, Content::Scalar { tf: content }))?;
        notes.append(&mut layer.notes);
        layer.notes = notes;
        Ok(layer)
    }

    /// A label layer from a volume whose values are its labels (integers), read elsewhere.
    pub fn from_labels(
        base: &Volume,
        spec: &LayerSpec,
        labels: Volume,
        table: Option<LabelTable>,
    ) -> Result<Layer> {
        let name = spec.path.display().to_string();
        Layer::new(base, spec, label_content(labels, table, &name, 1.0)?)
    }

    /// A scalar layer from a volume read elsewhere (normalised values) and its TF.
    pub fn from_scalar(
        base: &Volume,
        spec: &LayerSpec,
        values: Volume,
        tf: TransferFunction,
    ) -> Result<Layer> {
        Layer::new(base, spec, (values, Content::Scalar { tf }))
    }

    /// Places `volume` on `base` under `spec`'s transform, its label edits over its table.
    fn new(
        base: &Volume,
        spec: &LayerSpec,
        (volume, mut content): (Volume, Content),
    ) -> Result<Layer> {
        spec.check()?;
        if let Content::Labels { table, .. } = &mut content {
            for (value, label) in &spec.label_edits {
                match table.get_mut(*value) {
                    Some(l) => *l = label.clone(),
                    None => table.add(*value, label.clone())?,
                }
            }
        }
        let name = spec.path.display().to_string();
        let transform = spec.transform.as_deref().map(read_transform).transpose()?;
        let placement = Placement::of(base, &volume, transform)?;
        let mut notes = Vec::new();
        if let (true, Some(a), Some(b)) = (
            placement.by_patient,
            base.meta.frame_of_reference.as_deref(),
            volume.meta.frame_of_reference.as_deref(),
        ) {
            if a != b {
                notes.push(format!(
                    "layer {name}: its frame of reference ({b}) is not the base's ({a}): placed \
                     by its patient coordinates as if they were the base's"
                ));
            }
        }
        let world_to_tex = world_to_tex(base, &volume, &placement);
        Ok(Layer {
            spec: spec.clone(),
            volume: Arc::new(volume),
            content,
            placement,
            world_to_tex,
            notes,
        })
    }

    pub fn is_labels(&self) -> bool {
        matches!(self.content, Content::Labels { .. })
    }

    pub fn name(&self) -> String {
        self.spec.path.file_name().map_or_else(
            || self.spec.path.display().to_string(),
            |n| n.to_string_lossy().into(),
        )
    }

    /// Edits label `value` (a label layer's): the table and the spec's edits, which a session
    /// keeps. The GPU's copy needs a new upload ([`Layer::classified`]).
    pub fn edit_label(&mut self, value: i64, edit: impl FnOnce(&mut crate::volume::labels::Label)) {
        let Content::Labels { table, .. } = &mut self.content else {
            return;
        };
        let Some(label) = table.get_mut(value) else {
            return;
        };
        edit(label);
        let label = label.clone();
        match self.spec.label_edits.iter_mut().find(|(v, _)| *v == value) {
            Some(e) => e.1 = label,
            None => self.spec.label_edits.push((value, label)),
        }
    }

    /// The opacity that scales its alphas: 0 where it is hidden.
    pub fn opacity(&self) -> f64 {
        if self.spec.shown {
            self.spec.opacity
        } else {
            0.0
        }
    }

    /// A label layer's voxels pre-classified for a linear filter: premultiplied colour and
    /// alpha per voxel (`alpha rgb`, `alpha`, in 0..255), a hidden label's alpha 0. Opacity is
    /// not in it (the shader scales by it), so a slider does not re-upload.
    pub fn classified(&self) -> Option<Vec<[u8; 4]>> {
        let Content::Labels { slots, .. } = &self.content else {
            return None;
        };
        let lut: Vec<[u8; 4]> = self
            .label_lut()
            .iter()
            .map(|c| {
                let q = |x: f64| (x * 255.0).round().clamp(0.0, 255.0) as u8;
                [q(c[0] * c[3]), q(c[1] * c[3]), q(c[2] * c[3]), q(c[3])]
            })
            .collect();
        Some(slots.iter().map(|&s| lut[s as usize]).collect())
    }

    /// Each slot's colour (0..1) and alpha (0 where hidden or not in the table).
    fn label_lut(&self) -> Vec<[f64; 4]> {
        let Content::Labels { table, values, .. } = &self.content else {
            return Vec::new();
        };
        values
            .iter()
            .map(|&v| match table.get(v) {
                Some(l) if l.shown => {
                    let c = l.rgb.map(|c| c as f64 / 255.0);
                    [c[0], c[1], c[2], l.alpha.clamp(0.0, 1.0)]
                }
                _ => [0.0; 4],
            })
            .collect()
    }

    /// How it lies on its base, one fact a line (`mspp info --layer`): its spec and kind, dims,
    /// how placed, its box in the base's voxels and in the world, the map from its voxels to
    /// the base's (rows of the 4x4).
    pub fn placement_facts(&self) -> Vec<(&'static str, String)> {
        let d = self.volume.dims;
        let (lo, hi) = self.placement.box_in_base(d);
        let (wlo, whi) = self.world_box();
        let span = |lo: DVec3, hi: DVec3, p: usize| {
            format!(
                "[{:.prec$}, {:.prec$}] x [{:.prec$}, {:.prec$}] x [{:.prec$}, {:.prec$}]",
                lo.x,
                hi.x,
                lo.y,
                hi.y,
                lo.z,
                hi.z,
                prec = p
            )
        };
        let kind = match &self.content {
            Content::Labels { table, values, .. } => format!(
                "labels ({} distinct values, {} named in its table)",
                values.len(),
                table.len()
            ),
            Content::Scalar { .. } => format!("scalar over {}", range_text(&self.volume)),
        };
        let m = self.placement.layer_to_base.transpose().to_cols_array_2d();
        let rows: Vec<String> = m
            .iter()
            .map(|r| format!("{:.4} {:.4} {:.4} {:.4}", r[0], r[1], r[2], r[3]))
            .collect();
        vec![
            ("spec", self.spec.to_string()),
            ("kind", kind),
            ("dims", format!("{}x{}x{}", d[0], d[1], d[2])),
            (
                "placed",
                match self.placement.by_patient {
                    true => "by patient coordinates".into(),
                    false => "index to index (no patient coordinates)".into(),
                },
            ),
            ("box in base voxels", span(lo, hi, 2)),
            ("box in world", span(wlo, whi, 4)),
            ("voxel to base voxel", rows.join(" | ")),
        ]
    }

    /// The layer's box (its grid's extent) in the base's world coordinates, axis-aligned.
    pub fn world_box(&self) -> (DVec3, DVec3) {
        let inv = self.world_to_tex.inverse();
        corner_box(DVec3::ZERO, DVec3::ONE, |c| inv.transform_point3(c))
    }

    /// World vectors of one of its voxels along each of its axes.
    pub fn voxel_axes(&self) -> [DVec3; 3] {
        let inv = DMat3::from_mat4(self.world_to_tex.inverse());
        let n = self.volume.dims;
        [0, 1, 2].map(|i| inv.col(i) / n[i] as f64)
    }

    /// The world length of its smallest voxel side (the step rule reads it).
    pub fn min_voxel_size(&self) -> f64 {
        self.voxel_axes()
            .iter()
            .map(|a| a.length())
            .fold(f64::MAX, f64::min)
    }

    /// The CPU sampler the ground truth reads (a table per label slot, a TF evaluation).
    pub fn sampler(&self) -> LayerSampler<'_> {
        LayerSampler {
            layer: self,
            lut: self.label_lut(),
            opacity: self.opacity(),
        }
    }

    /// World boxes holding everything the layer shows, for empty-space skipping (which keeps
    /// their union with the base's visible bricks): runs along x of the cells between its voxel
    /// centres (and the clamped rims before its outer ones) in which a sample can be visible —
    /// a label layer's where a corner's label shows, a scalar layer's where its TF is visible
    /// anywhere between the corners' least and greatest value (alpha is piecewise linear) —
    /// mapped to the base's world.
    pub fn visible_boxes(&self) -> Vec<(DVec3, DVec3)> {
        use rayon::prelude::*;
        if self.opacity() <= 0.0 {
            return Vec::new();
        }
        let n = self.volume.dims.map(|d| d as usize);
        let at = |x: isize, y: isize, z: isize| {
            let c = |v: isize, a: usize| v.clamp(0, n[a] as isize - 1) as usize;
            c(x, 0) + n[0] * (c(y, 1) + n[1] * c(z, 2))
        };
        let lut = self.label_lut();
        let shows: Vec<bool> = match &self.content {
            Content::Labels { slots, .. } => {
                slots.iter().map(|&s| lut[s as usize][3] > 0.0).collect()
            }
            Content::Scalar { .. } => Vec::new(),
        };
        // Cell (x, y, z) lies between centres x..x+1 (and so on); -1 and n - 1 are the rims.
        let cell = |x: isize, y: isize, z: isize| -> bool {
            let corners = (0..8).map(|k| at(x + (k & 1), y + (k >> 1 & 1), z + (k >> 2 & 1)));
            match &self.content {
                Content::Labels { .. } => corners.into_iter().any(|i| shows[i]),
                Content::Scalar { tf } => {
                    let v = &self.volume.values;
                    let (lo, hi) =
                        corners.fold((f32::MAX, f32::MIN), |(a, b), i| (a.min(v[i]), b.max(v[i])));
                    visible_between(tf, lo as f64, hi as f64)
                }
            }
        };
        let inv = self.world_to_tex.inverse();
        let nf = DVec3::from_array(n.map(|d| d as f64));
        // Faces of the box of centres a..b (in voxel-face units: a centre c sits at c + 0.5),
        // clipped to the layer's own box.
        let faces = |a: f64, b: f64, axis: usize| ((a + 0.5).max(0.0), (b + 0.5).min(nf[axis]));
        (-1..n[2] as isize)
            .into_par_iter()
            .flat_map_iter(|z| {
                let mut out = Vec::new();
                for y in -1..n[1] as isize {
                    let mut x = -1;
                    while x < n[0] as isize {
                        if !cell(x, y, z) {
                            x += 1;
                            continue;
                        }
                        let x0 = x;
                        while x < n[0] as isize && cell(x, y, z) {
                            x += 1;
                        }
                        let (fx, fy, fz) = (
                            faces(x0 as f64, x as f64, 0),
                            faces(y as f64, y as f64 + 1.0, 1),
                            faces(z as f64, z as f64 + 1.0, 2),
                        );
                        let lo = DVec3::new(fx.0, fy.0, fz.0) / nf;
                        let hi = DVec3::new(fx.1, fy.1, fz.1) / nf;
                        out.push(corner_box(lo, hi, |c| inv.transform_point3(c)));
                    }
                }
                out
            })
            .collect()
    }
}

/// Whether a TF's alpha is above 0 anywhere in `[lo, hi]`: at an end or at a point between
/// (alpha is piecewise linear).
fn visible_between(tf: &TransferFunction, lo: f64, hi: f64) -> bool {
    tf.eval(lo).alpha > 0.0
        || tf.eval(hi).alpha > 0.0
        || tf
            .points
            .iter()
            .any(|p| p[0] > lo && p[0] < hi && p[4] > 0.0)
}

/// The base's world -> the layer's texture coordinates: world to the base's texture
/// (`t = p / e + 0.5`), to its index (`t n - 0.5`), through the placement to the layer's index,
/// to its texture (`(i + 0.5) / n`).
pub fn world_to_tex(base: &Volume, layer: &Volume, placement: &Placement) -> DMat4 {
    let e = DVec3::from_array(base.extent());
    let nb = DVec3::from_array(base.whole_dims().map(|d| d as f64));
    let nl = DVec3::from_array(layer.whole_dims().map(|d| d as f64));
    let world_to_base_tex = DMat4::from_translation(DVec3::splat(0.5)) * DMat4::from_scale(1.0 / e);
    let tex_to_index =
        |n: DVec3| DMat4::from_translation(DVec3::splat(-0.5)) * DMat4::from_scale(n);
    let index_to_tex =
        |n: DVec3| DMat4::from_scale(1.0 / n) * DMat4::from_translation(DVec3::splat(0.5));
    index_to_tex(nl) * placement.layer_to_base.inverse() * tex_to_index(nb) * world_to_base_tex
}

fn range_text(v: &Volume) -> String {
    let units = if v.meta.units.is_empty() {
        String::new()
    } else {
        format!(" {}", v.meta.units)
    };
    format!("{:.4}..{:.4}{units}", v.range.0, v.range.1)
}

/// A volume whose values are labels times `1 / scale` (a file read with labels mapped from
/// `0..LABEL_SCALE`, or 1: the labels themselves) made into slots and a table (the one given,
/// the file's own, or the fixed palette).
fn label_content(
    mut v: Volume,
    table: Option<LabelTable>,
    name: &str,
    scale: f64,
) -> Result<(Volume, Content)> {
    let mut raw = Vec::with_capacity(v.values.len());
    for (i, &x) in v.values.iter().enumerate() {
        let l = (x as f64 * scale).round();
        if x as f64 * scale >= LABEL_SCALE || x < 0.0 {
            return Err(Error::Parse(format!(
                "layer {name}: voxel {i} holds {}, outside the labels 0..{} (read it as \
                 kind=scalar)",
                x as f64 * scale,
                LABEL_SCALE as u64 - 1
            )));
        }
        if (x as f64 * scale - l).abs() > 1e-3 {
            return Err(Error::Parse(format!(
                "layer {name}: voxel {i} holds {}, not an integer label (read it as kind=scalar)",
                x as f64 * scale
            )));
        }
        raw.push(l as i64);
    }
    let mut values = raw.clone();
    values.sort_unstable();
    values.dedup();
    if values.len() > crate::volume::labels::MAX_LABELS {
        return Err(Error::Parse(format!(
            "layer {name}: {} distinct labels (at most {})",
            values.len(),
            crate::volume::labels::MAX_LABELS
        )));
    }
    let slots = raw
        .iter()
        .map(|l| values.binary_search(l).expect("every label is listed") as u16)
        .collect();
    let table = table
        .or_else(|| v.meta.label_table.clone())
        .unwrap_or_else(|| LabelTable::palette(values.iter().copied()));
    // The normalised values mean nothing for labels: the slots hold them (half the memory).
    v.values = Vec::new();
    v.range = (0.0, LABEL_SCALE);
    Ok((
        v,
        Content::Labels {
            table,
            values,
            slots,
        },
    ))
}

/// Reads and places every spec on `base`: at most [`MAX_LAYERS`].
pub fn load_all(base: &Volume, specs: &[LayerSpec]) -> Result<Vec<Layer>> {
    if specs.len() > MAX_LAYERS {
        return Err(Error::Parse(format!(
            "{} layers given: a scene holds at most {MAX_LAYERS} over its base",
            specs.len()
        )));
    }
    specs.iter().map(|s| Layer::load(base, s)).collect()
}
