//! 3D Slicer segmentations (`.seg.nrrd`): a NRRD whose `SegmentN_*` key/values name its
//! segments (name, colour, label value, layer). One label map, or a 4-D file whose first axis
//! (`list`) holds several Slicer layers, each a label map; several layers are one volume, merged
//! into one label map whose labels are the segments in order (1..K). Either way the file's
//! segments become the volume's label table.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::atomic::AtomicU64;

use super::spatial_kind;
use crate::error::{Error, Result};
use crate::volume::formats::decode::{finish_values, Data, Header};
use crate::volume::formats::options::LoadOptions;
use crate::volume::formats::stream::{read_data, read_files};
use crate::volume::labels::{palette_colour, Label, LabelTable, MAX_LABELS};
use crate::volume::{Volume, VoxelType};

/// Largest label value a segment may have: every integer below 2^24 is exact in f32, which is
/// how a label layer reads its labels back (`range: (0, 2^24)`).
const MAX_LABEL_VALUE: i64 = (1 << 24) - 1;

/// One segment as the file names it (segments are in the order of N of their `SegmentN_`
/// keys).
#[derive(Clone, Debug, PartialEq)]
struct Segment {
    name: String,
    rgb: [u8; 3],
    /// Its label in its layer.
    value: i64,
    layer: usize,
}

/// A segmentation's layers (the list axis's size, 1 for a 3-D file) and its segments.
#[derive(Debug)]
pub(super) struct Segmentation {
    pub layers: usize,
    segments: Vec<Segment>,
}

/// A bad segment key's error: the file, the key and what is wrong with it, one line.
fn bad_key(path: &Path, key: &str, what: impl std::fmt::Display) -> Error {
    Error::Parse(format!("{}: {key} {what}", path.display()))
}

/// `SegmentN_Field` as (N, Field); None for other keys (`Segmentation_*`, anything else).
fn segment_key(key: &str) -> Option<(&str, &str)> {
    let (n, field) = key.strip_prefix("Segment")?.split_once('_')?;
    (!n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())).then_some((n, field))
}

impl Segmentation {
    /// The segmentation a NRRD header describes, or None where it is not one: not named
    /// `.seg.nrrd` and no `SegmentN_ID` or `SegmentN_LabelValue` among its key/values.
    pub(super) fn of(
        path: &Path,
        key_values: &[(String, String)],
        sizes: &[u64],
        kinds: &[String],
    ) -> Result<Option<Segmentation>> {
        let named = path
            .to_string_lossy()
            .to_ascii_lowercase()
            .ends_with(".seg.nrrd");
        let keyed = key_values
            .iter()
            .any(|(k, _)| segment_key(k).is_some_and(|(_, f)| f == "ID" || f == "LabelValue"));
        if !named && !keyed {
            return Ok(None);
        }
        // Slicer writes several layers as a 4-D file whose first axis is a list of them.
        let layers = match (sizes.len(), kinds.first()) {
            (4, Some(k)) if !spatial_kind(k) => sizes[0] as usize,
            _ => 1,
        };
        let segments = segments(path, key_values, layers)?;
        Ok(Some(Segmentation { layers, segments }))
    }

    /// Whether its layers are merged into one label map (several, with segments to merge).
    pub(super) fn merges(&self) -> bool {
        self.layers > 1 && !self.segments.is_empty()
    }

    /// The label table: the file's own label values for one layer, 1..K (the segments in
    /// order) where layers are merged; None where no segment is named.
    pub(super) fn table(&self) -> Option<LabelTable> {
        if self.segments.is_empty() {
            return None;
        }
        let mut t = LabelTable::default();
        for (k, s) in self.segments.iter().enumerate() {
            let value = if self.merges() { k as i64 + 1 } else { s.value };
            let label = Label {
                name: s.name.clone(),
                rgb: s.rgb,
                alpha: 1.0,
                shown: true,
            };
            // Values are distinct (checked as the segments were read), at most MAX_LABELS.
            t.add(value, label).expect("distinct segment labels");
        }
        Some(t)
    }

    /// The merged label map of `raw` (the file's samples, the layers fastest): each voxel the
    /// segment (1..K) of the last layer with a named label there, 0 where none has; with how
    /// many voxels more than one layer claims and how many hold labels no segment names.
    fn merge(&self, raw: &[f32]) -> (Vec<f32>, usize, usize) {
        let mut by_layer: Vec<HashMap<i64, f32>> = vec![HashMap::new(); self.layers];
        for (k, s) in self.segments.iter().enumerate() {
            by_layer[s.layer].insert(s.value, (k + 1) as f32);
        }
        let (mut overlaps, mut unnamed) = (0usize, 0usize);
        let merged = raw
            .chunks_exact(self.layers)
            .map(|voxel| {
                let mut hits = 0;
                let mut out = 0.0;
                for (x, names) in voxel.iter().zip(&by_layer) {
                    if *x == 0.0 {
                        continue;
                    }
                    // A sample that is no integer is no label: it cannot name a segment.
                    match (x.fract() == 0.0)
                        .then(|| names.get(&(*x as i64)))
                        .flatten()
                    {
                        Some(&v) => {
                            hits += 1;
                            out = v;
                        }
                        None => unnamed += 1,
                    }
                }
                overlaps += usize::from(hits > 1);
                out
            })
            .collect();
        (merged, overlaps, unnamed)
    }
}

/// A segment's fields as written, before they are checked.
#[derive(Default)]
struct Written<'a> {
    name: Option<&'a str>,
    id: Option<&'a str>,
    color: Option<&'a str>,
    value: Option<&'a str>,
    layer: Option<&'a str>,
}

/// The segments the key/values name, in order of N, checked: label values whole numbers from 1
/// to [`MAX_LABEL_VALUE`], layers within the file's, colours three numbers in 0..1, at most
/// [`MAX_LABELS`] segments, no label named twice in one layer. Other fields
/// (`_ColorAutoGenerated`, `_Extent`, `_Tags` ...) are not needed and not read.
fn segments(path: &Path, key_values: &[(String, String)], layers: usize) -> Result<Vec<Segment>> {
    let mut written: BTreeMap<usize, Written> = BTreeMap::new();
    for (key, v) in key_values {
        let Some((n, field)) = segment_key(key) else {
            continue;
        };
        // Past MAX_LABELS (or past usize) the table could not hold it: refused before any
        // map grows by a hostile header's numbering.
        let index = n.parse::<usize>().ok().filter(|&i| i < MAX_LABELS);
        let Some(index) = index else {
            return Err(bad_key(
                path,
                key,
                format!("names segment {n}: a table holds at most {MAX_LABELS} segments"),
            ));
        };
        let w = written.entry(index).or_default();
        let v = v.trim();
        match field {
            "Name" => w.name = Some(v),
            "ID" => w.id = Some(v),
            "Color" => w.color = Some(v),
            "LabelValue" => w.value = Some(v),
            "Layer" => w.layer = Some(v),
            _ => {}
        }
    }
    let mut out: Vec<Segment> = Vec::with_capacity(written.len());
    let mut seen: HashMap<(usize, i64), usize> = HashMap::new();
    for (k, (&index, w)) in written.iter().enumerate() {
        let s = segment(path, index, k, w, layers)?;
        if let Some(first) = seen.insert((s.layer, s.value), index) {
            return Err(bad_key(
                path,
                &format!("Segment{index}_LabelValue"),
                format!(
                    "{}: label {} of layer {} is Segment{first}'s already",
                    s.value, s.value, s.layer
                ),
            ));
        }
        out.push(s);
    }
    Ok(out)
}

/// Segment `index` (the `k`th in order) from its written fields. Where a field is missing it
/// is what Slicer's older files meant: one segment a layer, label 1 (its layer is its place,
/// where the file has layers); its name is its ID, else `Segment N`; its colour the palette's.
fn segment(path: &Path, index: usize, k: usize, w: &Written, layers: usize) -> Result<Segment> {
    let key = |field: &str| format!("Segment{index}_{field}");
    let value = match w.value {
        None => 1,
        Some(v) => v
            .parse::<i64>()
            .ok()
            .filter(|x| (1..=MAX_LABEL_VALUE).contains(x))
            .ok_or_else(|| {
                bad_key(
                    path,
                    &key("LabelValue"),
                    format!("'{v}' is not a label from 1 to {MAX_LABEL_VALUE}"),
                )
            })?,
    };
    let layer = match w.layer {
        None if layers > 1 => k,
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| bad_key(path, &key("Layer"), format!("'{v}' is not a layer number")))?,
    };
    if layer >= layers {
        return Err(bad_key(
            path,
            &key("Layer"),
            format!("{layer} is past the file's {layers} layer(s) (its list axis)"),
        ));
    }
    let rgb = match w.color {
        None => palette_colour(k),
        Some(c) => colour(c).ok_or_else(|| {
            bad_key(
                path,
                &key("Color"),
                format!("'{c}' is not three numbers from 0 to 1 (r g b)"),
            )
        })?,
    };
    let name = w
        .name
        .or(w.id)
        .filter(|n| !n.is_empty())
        .map_or_else(|| format!("Segment {index}"), str::to_string);
    Ok(Segment {
        name,
        rgb,
        value,
        layer,
    })
}

/// Slicer's `r g b` (each 0..1) as bytes.
fn colour(c: &str) -> Option<[u8; 3]> {
    let f: Vec<f64> = c
        .split_whitespace()
        .map(|x| x.parse::<f64>().ok().filter(|x| (0.0..=1.0).contains(x)))
        .collect::<Option<_>>()?;
    let [r, g, b] = f[..] else { return None };
    Some([r, g, b].map(|x| (x * 255.0).round() as u8))
}

/// Reads a segmentation of several layers as one label map: every sample the file holds (its
/// layers fastest), merged ([`Segmentation::merge`]) into labels 1..K as raw values, then
/// finished as any volume is, so `range: (0, 2^24)` reads back exactly the integers 1..K.
pub(super) fn read_merged(
    path: &Path,
    mut h: Header,
    data: Data,
    seg: &Segmentation,
    opts: &LoadOptions,
    progress: Option<&AtomicU64>,
) -> Result<Volume> {
    let (bytes, dtype) = match &data {
        Data::Stream { file, layout } => (read_data(path, file, layout, progress)?, layout.dtype),
        Data::Files { files, layout } => (read_files(path, files, layout, progress)?, layout.dtype),
        // A NRRD's data is a stream, or one spread over files: planes are other formats'.
        Data::Planes(_) | Data::Codec(_) => {
            return Err(Error::Parse(format!(
                "{}: a segmentation's layers are read from one stream",
                path.display()
            )))
        }
    };
    let mut raw = Vec::with_capacity(bytes.len() / dtype.bytes());
    dtype.decode_into(&bytes, h.big_endian, (1.0, 0.0), &mut raw);
    let voxels = h.dims.iter().map(|&d| d as usize).product::<usize>();
    if raw.len() != voxels * seg.layers {
        return Err(Error::Parse(format!(
            "{}: a segmentation of {} layers over {:?} voxels holds {} samples",
            path.display(),
            seg.layers,
            h.dims,
            raw.len()
        )));
    }
    let (merged, overlaps, unnamed) = seg.merge(&raw);
    let notes = &mut h.meta.notes;
    notes.push(format!(
        "{} layers of segments merged into one label map: labels 1..{} are the segments in order",
        seg.layers,
        seg.segments.len()
    ));
    if overlaps > 0 {
        notes.push(format!(
            "{overlaps} voxels lie in segments of several layers: the later layer's segment is shown"
        ));
    }
    if unnamed > 0 {
        notes.push(format!(
            "{unnamed} samples hold labels no segment names: not shown"
        ));
    }
    // 8 bits while the labels fit (an 8-bit texture, 0..255 as a u8 file has), else f32.
    h.dtype = if seg.segments.len() <= 255 {
        VoxelType::U8
    } else {
        VoxelType::F32
    };
    h.rescale = (1.0, 0.0);
    h.bits = None;
    finish_values(h, merged, opts, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kv(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn segments_read_in_order_and_merge_the_later_layer_over_the_earlier() {
        let keys = kv(&[
            ("Segment1_Name", "Tumour"),
            ("Segment1_LabelValue", "1"),
            ("Segment1_Layer", "1"),
            ("Segment1_Color", "1 0 0"),
            ("Segment0_Name", "Liver"),
            ("Segment0_LabelValue", "1"),
            ("Segment0_Layer", "0"),
            ("Segment0_Color", "0 0.5 1"),
            ("Segment0_ColorAutoGenerated", "1"),
            ("Segmentation_MasterRepresentation", "Binary labelmap"),
        ]);
        let kinds: Vec<String> = ["list", "domain", "domain", "domain"]
            .map(String::from)
            .into();
        let s = Segmentation::of(Path::new("x.nrrd"), &keys, &[2, 2, 1, 1], &kinds)
            .unwrap()
            .unwrap();
        assert!(s.merges());
        let t = s.table().unwrap();
        assert_eq!(t.get(1).unwrap().name, "Liver");
        assert_eq!(t.get(1).unwrap().rgb, [0, 128, 255]);
        assert_eq!(t.get(2).unwrap().name, "Tumour");
        // Voxel 0 in both layers: the later (Tumour) shows; voxel 1 in the liver alone.
        let (m, overlaps, unnamed) = s.merge(&[1.0, 1.0, 1.0, 0.0]);
        assert_eq!((m, overlaps, unnamed), (vec![2.0, 1.0], 1, 0));
        assert_eq!(s.merge(&[7.0, 0.0, 0.0, 0.0]).2, 1);
    }

    #[test]
    fn a_file_named_seg_without_segments_holds_labels_and_no_table() {
        let s = Segmentation::of(Path::new("a.SEG.nrrd"), &[], &[4, 4, 4], &[])
            .unwrap()
            .unwrap();
        assert!(!s.merges() && s.table().is_none());
        assert!(Segmentation::of(Path::new("a.nrrd"), &[], &[4, 4, 4], &[])
            .unwrap()
            .is_none());
    }
}
