//! Volume files (issue 12): every file in `../shared/data/formats` against its `.raw` twin, value
//! by value and picture by picture; the fixtures in `tests/fixtures/formats` (written by the
//! formats' own tools, scripts/fixtures.py) against the values those tools read back; header
//! facts; HU-placed presets; and refused files.

mod common;

use std::path::{Path, PathBuf};

use mspp::volume::formats::{self, LoadOptions};
use mspp::volume::Modality;
use mspp::{Method, RenderSettings, Scene, SliceCount, TransferFunction, Volume};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixtures() -> PathBuf {
    root().join("tests/fixtures/formats")
}

fn open(path: &Path, opts: &LoadOptions) -> Volume {
    formats::open(path, opts, None).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A volume's physical values (its 0..1 values mapped back through its range).
fn physical(v: &Volume) -> Vec<f64> {
    let (lo, hi) = v.range;
    v.values
        .iter()
        .map(|&x| lo + x as f64 * (hi - lo))
        .collect()
}

/// Largest difference between two value lists, after checking their lengths.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn shared_twins(d: &Path) -> Vec<(PathBuf, PathBuf, LoadOptions)> {
    let f = d.join("formats");
    let mri = d.join("volpack_mrbrain_128x128x84_uint8.raw");
    let ct = d.join("cranium_ct_256x256x108_uint16.raw");
    let none = LoadOptions::default;
    // The raw CT says nothing of its spacing: the DICOM series and the NIfTI do.
    let ct_raw = LoadOptions {
        spacing: Some([0.957, 0.957, 1.5]),
        ..LoadOptions::default()
    };
    let mut out: Vec<_> = [
        "mrbrain.mha",
        "mrbrain.mhd",
        "mrbrain.nii.gz",
        "mrbrain.nrrd",
        "mrbrain.tif",
        "mrbrain_detached.nhdr",
    ]
    .iter()
    .map(|n| (f.join(n), mri.clone(), none()))
    .collect();
    out.push((f.join("cranium_ct_dicom"), ct.clone(), ct_raw.clone()));
    out.push((f.join("cranium_ct_hu.nii.gz"), ct, ct_raw));
    out
}

/// The same voxels as the twin, in the same order: equal after each file's rescale, up to the
/// twin's offset (the CT raw stores HU + 1024).
#[test]
fn shared_formats_hold_their_twins_voxels() {
    let Some(d) = common::shared_data() else {
        return;
    };
    for (file, twin, twin_opts) in shared_twins(&d) {
        let v = open(&file, &LoadOptions::default());
        let t = open(&twin, &twin_opts);
        assert_eq!(v.dims, t.dims, "{}", file.display());
        for a in 0..3 {
            assert!(
                (v.spacing[a] - t.spacing[a]).abs() < 1e-3,
                "{}: spacing {:?} vs {:?}",
                file.display(),
                v.spacing,
                t.spacing
            );
        }
        let (pv, pt) = (physical(&v), physical(&t));
        let offset = if v.meta.hounsfield || file.to_string_lossy().contains("_hu") {
            1024.0
        } else {
            0.0
        };
        let shifted: Vec<f64> = pt.iter().map(|x| x - offset).collect();
        // f32 normalised values carry ~1e-7 of the range; the data are integers.
        let tol = 1e-5 * (t.range.1 - t.range.0);
        let m = max_diff(&pv, &shifted);
        assert!(m <= tol, "{}: values differ by {m}", file.display());
    }
}

/// What a person sees: each shared file renders pixel for pixel like its twin under the TF
/// each starts with (the CT's bone placed in HU for the DICOM and NIfTI, in its raw units for
/// the raw file).
#[test]
fn shared_formats_render_like_their_twins() {
    let Some(d) = common::shared_data() else {
        return;
    };
    let Some(ctx) = common::gpu() else { return };
    let s = RenderSettings {
        method: Method::Mspp,
        slices: SliceCount::Fixed(96),
        ..RenderSettings::default()
    };
    let scene = Scene::default();
    for (file, twin, twin_opts) in shared_twins(&d) {
        let v = open(&file, &LoadOptions::default());
        let t = open(&twin, &twin_opts);
        let tv = TransferFunction::for_volume(None, &v).unwrap();
        let tt = TransferFunction::for_volume(None, &t).unwrap();
        let a = common::render(&ctx, &v, &tv, &scene, &s).0;
        let b = common::render(&ctx, &t, &tt, &scene, &s).0;
        let diff = mspp::metrics::max_diff(&a, &b);
        assert_eq!(diff, 0, "{} against {}", file.display(), twin.display());
        // Not a blank frame matching a blank frame.
        common::assert_shows_something(&a);
    }
}

#[derive(serde::Deserialize)]
struct Fixture {
    name: String,
    path: String,
    expect: Option<String>,
    error: Option<String>,
    #[serde(default)]
    dims: Vec<u32>,
    #[serde(default)]
    tolerance: f64,
    spacing: Option<Vec<f64>>,
    stored: Option<String>,
    compression: Option<String>,
    rescale: Option<Vec<f64>>,
    hounsfield: Option<bool>,
    format: Option<String>,
    note: Option<String>,
    origin: Option<Vec<f64>>,
    #[serde(default)]
    args: Vec<String>,
}

fn manifest() -> Vec<Fixture> {
    let text = std::fs::read_to_string(fixtures().join("manifest.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn options(f: &Fixture) -> LoadOptions {
    let mut o = LoadOptions::default();
    if let [flag, uid] = f.args.as_slice() {
        assert_eq!(flag, "--series");
        o.series = Some(uid.clone());
    }
    o
}

/// Every fixture: the values its own tools read back, and the header facts.
#[test]
fn fixtures_load_as_their_tools_read_them() {
    let all = manifest();
    assert!(all.len() >= 30, "the manifest lists {} fixtures", all.len());
    for f in all.iter().filter(|f| f.expect.is_some()) {
        let path = fixtures().join(&f.path);
        let v = open(&path, &options(f));
        let ctx = &f.name;
        assert_eq!(v.dims.to_vec(), f.dims, "{ctx}: dims");
        let bytes = std::fs::read(fixtures().join(f.expect.as_ref().unwrap())).unwrap();
        let want: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let got = physical(&v);
        let span = v.range.1 - v.range.0;
        let m = max_diff(&got, &want);
        assert!(
            m <= f.tolerance + 1e-6 * span,
            "{ctx}: values differ by up to {m} (range {:?})",
            v.range
        );
        let spacing = f.spacing.clone().unwrap_or(vec![1.0; 3]);
        for a in 0..3 {
            assert!(
                (v.spacing[a] - spacing[a]).abs() < 1e-5,
                "{ctx}: spacing {:?}, want {spacing:?}",
                v.spacing
            );
        }
        let m = &v.meta;
        if let Some(s) = &f.stored {
            assert_eq!(&m.stored, s, "{ctx}: stored type");
        }
        if let Some(c) = &f.compression {
            assert_eq!(&m.compression, c, "{ctx}: compression");
        }
        if let Some(r) = &f.rescale {
            assert_eq!(m.rescale, Some((r[0], r[1])), "{ctx}: rescale");
        }
        if let Some(h) = f.hounsfield {
            assert_eq!(m.hounsfield, h, "{ctx}: Hounsfield units");
        }
        if let Some(fmt) = &f.format {
            assert_eq!(&m.format, fmt, "{ctx}: format");
        }
        if let Some(o) = &f.origin {
            assert_eq!(m.origin, Some([o[0], o[1], o[2]]), "{ctx}: origin");
        }
        if let Some(n) = &f.note {
            assert!(
                m.notes.iter().any(|x| x.contains(n.as_str())),
                "{ctx}: notes {:?} lack {n:?}",
                m.notes
            );
        } else {
            assert!(m.notes.is_empty(), "{ctx}: unexpected notes {:?}", m.notes);
        }
    }
}

/// RT Dose grids (issue 19): one multi-frame file of 32-bit unsigned values, its frames placed
/// by GridFrameOffsetVector (offsets from the first frame where the first is 0, else along the
/// normal from the patient origin) and scaled by DoseGridScaling into Gy. The two fixtures hold
/// the same field, the relative one stored top down: its lowest layer is its last frame.
#[test]
fn rt_dose_grids_are_placed_by_their_frame_offsets_in_gray() {
    let load = |name: &str| {
        open(
            &fixtures().join(name).join("dose.dcm"),
            &LoadOptions::default(),
        )
    };
    let (rel, abs) = (load("dcm_rtdose"), load("dcm_rtdose_absolute"));
    for (v, lowest) in [(&rel, -11.0), (&abs, -40.0)] {
        assert_eq!(v.dims, [12, 9, 7]);
        assert_eq!(v.spacing, [3.0, 2.0, 2.5]);
        assert_eq!(v.meta.origin, Some([-20.0, 15.0, lowest]));
        assert_eq!(v.meta.units, "Gy");
        assert_eq!(v.meta.rescale, Some((1.3e-5, 0.0)));
        assert_eq!(v.modality, Modality::Unknown);
        assert!(!v.meta.hounsfield);
        assert!(v.facts().contains(&("units", "Gy".to_string())));
        // Past 2^31 stored: read unsigned.
        assert!(v.meta.stored_range.unwrap().1 > 2f64.powi(31));
    }
    let (a, b) = (physical(&rel), physical(&abs));
    let layer = 12 * 9;
    for z in 0..7 {
        let flipped = &b[(6 - z) * layer..(7 - z) * layer];
        let m = max_diff(&a[z * layer..(z + 1) * layer], flipped);
        assert!(m < 1e-6 * (rel.range.1 - rel.range.0), "layer {z}: {m}");
    }
}

/// Fixtures a loader must refuse, with the reason in the one error line.
#[test]
fn refused_fixtures_say_why() {
    for f in manifest().iter().filter(|f| f.error.is_some()) {
        let path = fixtures().join(&f.path);
        let e = formats::open(&path, &options(f), None)
            .err()
            .unwrap_or_else(|| panic!("{}: loaded", f.name))
            .to_string();
        let want = f.error.as_ref().unwrap();
        assert!(
            e.contains(want.as_str()),
            "{}: {e:?} lacks {want:?}",
            f.name
        );
        assert!(!e.contains('\n'), "{}: more than one line: {e:?}", f.name);
    }
}

/// Issue 12's preset rule: on Hounsfield units the CT presets sit at fixed HU, so one CT mapped
/// to 0..1 over two different ranges (as a CT stored as -2048..3071 and one stored as 0..4095
/// are) shows the same bone. What remains is the TF table's quantisation: 4096 entries over
/// 5119 HU against 4010 HU, a fraction of an HU at each point, and the 16-bit texture's rounding.
#[test]
fn ct_presets_in_hu_show_the_same_bone_whatever_the_range() {
    let Some(d) = common::shared_data() else {
        return;
    };
    let Some(ctx) = common::gpu() else { return };
    let file = d.join("formats/cranium_ct_hu.nii.gz");
    let load = |range| {
        open(
            &file,
            &LoadOptions {
                hu: true,
                range,
                downsample: Some(2),
                ..LoadOptions::default()
            },
        )
    };
    let a = load(None);
    let b = load(Some((-2048.0, 3071.0)));
    assert!(a.meta.hounsfield && b.meta.hounsfield);
    assert_ne!(a.range, b.range);
    let s = RenderSettings {
        method: Method::Mspp,
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    let scene = Scene::default();
    let ta = TransferFunction::for_volume(Some("ct-bone"), &a).unwrap();
    let tb = TransferFunction::for_volume(Some("ct-bone"), &b).unwrap();
    let ia = common::render(&ctx, &a, &ta, &scene, &s).0;
    let ib = common::render(&ctx, &b, &tb, &scene, &s).0;
    common::assert_shows_something(&ia);
    let same = mspp::metrics::psnr(&ia, &ib);
    // The preset placed on 0..1 as if both ranges were one: the bone moves.
    let plain = TransferFunction::preset("ct-bone").unwrap();
    let moved = common::render(&ctx, &b, &plain, &scene, &s).0;
    let apart = mspp::metrics::psnr(&ia, &moved);
    eprintln!("HU-placed: {same:.1} dB apart; placed on 0..1: {apart:.1} dB");
    assert!(same >= HU_SAME_MIN_PSNR, "{same:.1} dB");
    assert!(
        apart < HU_SAME_MIN_PSNR - 10.0,
        "{apart:.1} dB: the check cannot fail"
    );
}

/// See the test above: quantisation only (on lavapipe at 128x128 the two pictures are identical;
/// the bound leaves room for other drivers' TF filtering).
const HU_SAME_MIN_PSNR: f64 = 40.0;

/// The AAL atlas's own table (`aal.nii.txt` beside `aal.nii.lut`, as MRIcron ships it) reads as
/// 116 named regions with the palette's colours, and a region is found by name; a table in
/// Slicer's and ITK-SNAP's forms is told by its content (issue 30's label tables).
#[test]
fn label_tables_read_the_atlas_names_and_palette() {
    use mspp::volume::labels::LabelTable;
    let Some(d) = common::shared_data() else {
        return;
    };
    let t = LabelTable::read(&d.join("layers/aal.nii.txt")).unwrap();
    assert_eq!(t.len(), 116);
    let lut = std::fs::read(d.join("layers/aal.nii.lut")).unwrap();
    let found = t.find("Hippocampus_L");
    assert_eq!(found.len(), 1);
    let (v, l) = found[0];
    assert_eq!(v, 37);
    assert_eq!(l.rgb, [lut[37], lut[256 + 37], lut[512 + 37]]);
    let dir = std::env::temp_dir().join(format!("mspp-labels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let slicer = dir.join("t.ctbl");
    std::fs::write(&slicer, "0 Background 0 0 0 0\n3 Thing 1 2 3 255\n").unwrap();
    assert_eq!(
        LabelTable::read(&slicer).unwrap().get(3).unwrap().rgb,
        [1, 2, 3]
    );
    let snap = dir.join("t.label.txt");
    std::fs::write(&snap, "    3   1    2    3        0.5  1  1    \"Thing\"\n").unwrap();
    assert_eq!(LabelTable::read(&snap).unwrap().get(3).unwrap().alpha, 0.5);
    let bad = dir.join("bad.txt");
    std::fs::write(&bad, "1 a 300 0 0 255\n").unwrap();
    let e = LabelTable::read(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.txt") && e.contains("line 1"), "{e}");
}

/// The atlas on the MRI's grid (both NIfTI, RAS by their sforms) is placed voxel on voxel by
/// their patient coordinates (issue 30's placement).
#[test]
fn the_atlas_lands_on_the_mri_voxel_for_voxel() {
    use mspp::volume::placement::Placement;
    let Some(d) = common::shared_data() else {
        return;
    };
    let opts = formats::LoadOptions::default();
    let mri = formats::open(&d.join("layers/ch2.nii.gz"), &opts, None).unwrap();
    let aal = formats::open(&d.join("layers/aal.nii.gz"), &opts, None).unwrap();
    let p = Placement::of(&mri, &aal, None).unwrap();
    assert!(p.by_patient);
    let m = p.layer_to_base.to_cols_array();
    let id = glam::DMat4::IDENTITY.to_cols_array();
    assert!(
        m.iter().zip(id).all(|(a, b)| (a - b).abs() < 1e-6),
        "{:?}",
        p.layer_to_base
    );
}

// Issue 30's layers, the files' side: label maps (3D Slicer segmentations, NIfTI's label
// intent) and frames of reference, on files written here byte by byte.

/// What a label layer loads with: `value * 2^24` is the stored integer, exactly.
const LABEL_RANGE: (f64, f64) = (0.0, 16777216.0);

fn labels_of(v: &Volume) -> Vec<f64> {
    v.values.iter().map(|&x| x as f64 * LABEL_RANGE.1).collect()
}

fn label_options() -> LoadOptions {
    LoadOptions {
        range: Some(LABEL_RANGE),
        ..LoadOptions::default()
    }
}

/// A NRRD file: its magic line, `header` lines, the blank line and the data attached.
fn nrrd_file(header: &[&str], data: &[u8]) -> Vec<u8> {
    let mut b = format!("NRRD0004\n{}\n\n", header.join("\n")).into_bytes();
    b.extend_from_slice(data);
    b
}

/// A one-layer Slicer segmentation keeps the file's label values, its segments the table.
#[test]
fn a_slicer_segmentation_of_one_layer_keeps_its_label_values() {
    let labels: Vec<u8> = vec![0, 1, 1, 5, 0, 5, 1, 0, 0, 0, 5, 5];
    let file = nrrd_file(
        &[
            "type: unsigned char",
            "dimension: 3",
            "space: left-posterior-superior",
            "sizes: 3 2 2",
            "space directions: (2,0,0) (0,2,0) (0,0,3)",
            "kinds: domain domain domain",
            "encoding: raw",
            "space origin: (-10,-20,5)",
            "Segment0_Color:=1 0 0",
            "Segment0_ColorAutoGenerated:=1",
            "Segment0_Extent:=0 2 0 1 0 1",
            "Segment0_ID:=Segment_1",
            "Segment0_LabelValue:=1",
            "Segment0_Layer:=0",
            "Segment0_Name:=Liver",
            "Segment1_Color:=0 0.501961 1",
            "Segment1_ID:=Segment_2",
            "Segment1_LabelValue:=5",
            "Segment1_Layer:=0",
            "Segment1_Name:=Portal vein",
            "Segmentation_MasterRepresentation:=Binary labelmap",
        ],
        &labels,
    );
    let v = formats::load_bytes_with("liver.seg.nrrd", &file, &label_options()).unwrap();
    assert_eq!(v.dims, [3, 2, 2]);
    assert_eq!(v.spacing, [2.0, 2.0, 3.0]);
    assert!(v.meta.holds_labels);
    assert_eq!(v.meta.frame_of_reference, None);
    let want: Vec<f64> = labels.iter().map(|&x| x as f64).collect();
    assert_eq!(labels_of(&v), want);
    let t = v.meta.label_table.as_ref().unwrap();
    assert_eq!(t.len(), 2);
    let (liver, vein) = (t.get(1).unwrap(), t.get(5).unwrap());
    assert_eq!((liver.name.as_str(), liver.rgb), ("Liver", [255, 0, 0]));
    assert_eq!(
        (vein.name.as_str(), vein.rgb),
        ("Portal vein", [0, 128, 255])
    );
    assert!(vein.shown && vein.alpha == 1.0);
    // Loaded as any 8-bit file, it is one too: 0..255.
    let plain = formats::load_bytes("liver.seg.nrrd", &file).unwrap();
    assert_eq!(plain.range, (0.0, 255.0));
    assert!(plain.meta.holds_labels);
}

/// Two Slicer layers (a 4-D file, its first axis a list) are one volume: one label map whose
/// labels 1..K are the segments in order, the later layer's segment where they overlap; a file
/// not named `.seg.nrrd` is told by its segments' keys.
#[test]
fn a_slicer_segmentation_of_two_layers_is_merged_into_one_label_map() {
    use std::io::Write;
    // Layers fastest: (layer 0, layer 1) per voxel, 3x2 voxels a plane, 16 planes alike (deep
    // enough for two slabs).
    let samples: [[u8; 2]; 6] = [[0, 0], [1, 0], [2, 1], [1, 1], [0, 1], [7, 0]];
    let raw: Vec<u8> = samples
        .iter()
        .flatten()
        .copied()
        .cycle()
        .take(12 * 16)
        .collect();
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(&raw).unwrap();
    let file = nrrd_file(
        &[
            "type: unsigned char",
            "dimension: 4",
            "space: left-posterior-superior",
            "sizes: 2 3 2 16",
            "space directions: none (1,0,0) (0,1,0) (0,0,1)",
            "kinds: list domain domain domain",
            "encoding: gzip",
            "space origin: (0,0,0)",
            "Segment0_Color:=0.5 0.25 0",
            "Segment0_ID:=liver",
            "Segment0_LabelValue:=1",
            "Segment0_Layer:=0",
            "Segment0_Name:=Liver",
            "Segment1_Color:=0 0 1",
            "Segment1_ID:=vessel",
            "Segment1_LabelValue:=2",
            "Segment1_Layer:=0",
            "Segment1_Name:=Vessel",
            "Segment2_Color:=1 0 0",
            "Segment2_ID:=tumour",
            "Segment2_LabelValue:=1",
            "Segment2_Layer:=1",
            "Segment2_Name:=Tumour",
        ],
        &gz.finish().unwrap(),
    );
    let v = formats::load_bytes_with("case.nrrd", &file, &label_options()).unwrap();
    assert_eq!(v.dims, [3, 2, 16]);
    assert!(v.meta.holds_labels);
    // Liver 1, Vessel 2, Tumour 3; 7 is no segment's: background.
    let plane = [0.0, 1.0, 3.0, 3.0, 3.0, 0.0];
    let want: Vec<f64> = plane.iter().copied().cycle().take(6 * 16).collect();
    assert_eq!(labels_of(&v), want);
    let t = v.meta.label_table.as_ref().unwrap();
    let names: Vec<(i64, &str)> = t.iter().map(|(k, l)| (k, l.name.as_str())).collect();
    assert_eq!(names, [(1, "Liver"), (2, "Vessel"), (3, "Tumour")]);
    assert_eq!(t.get(1).unwrap().rgb, [128, 64, 0]);
    let notes = v.meta.notes.join("\n");
    assert!(
        notes.contains(
            "32 voxels lie in segments of several layers: the later layer's segment is shown"
        ),
        "{notes}"
    );
    assert!(!notes.contains("first sample"), "{notes}");
    // A slab of it is the same labels, cut.
    let slab = formats::load_bytes_with(
        "case.nrrd",
        &file,
        &LoadOptions {
            part: Some((1, 2)),
            ..label_options()
        },
    )
    .unwrap();
    let s = slab.part.unwrap();
    let at = |z: u32| 6 * z as usize;
    assert_eq!(labels_of(&slab), want[at(s.first)..at(s.first + s.count)]);
}

/// A segmentation's bad keys get one error line naming the key, never a panic.
#[test]
fn bad_segment_keys_are_refused_naming_the_key() {
    let head = [
        "type: unsigned char",
        "dimension: 4",
        "sizes: 2 2 1 1",
        "kinds: list domain domain domain",
        "encoding: raw",
    ];
    let cases: [(&str, &str); 5] = [
        ("Segment0_LabelValue:=one", "Segment0_LabelValue"),
        ("Segment0_LabelValue:=0", "Segment0_LabelValue"),
        ("Segment0_Layer:=2", "Segment0_Layer"),
        ("Segment0_Color:=1 0", "Segment0_Color"),
        ("Segment65536_Name:=past the table", "Segment65536_Name"),
    ];
    for (line, key) in cases {
        let mut h = head.to_vec();
        h.extend(["Segment0_ID:=a", line]);
        let file = nrrd_file(&h, &[1, 0, 0, 1]);
        let e = formats::load_bytes("bad.seg.nrrd", &file).unwrap_err();
        assert!(matches!(e, mspp::Error::Parse(_)), "{line}: {e:?}");
        let e = e.to_string();
        assert!(e.contains(key) && !e.contains('\n'), "{line}: {e}");
    }
    let twice = nrrd_file(
        &[
            head.as_slice(),
            &[
                "Segment0_LabelValue:=1",
                "Segment1_LabelValue:=1",
                "Segment1_Layer:=0",
            ],
        ]
        .concat(),
        &[1, 0, 0, 1],
    );
    let e = formats::load_bytes("twice.seg.nrrd", &twice)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Segment1_LabelValue") && e.contains("Segment0"),
        "{e}"
    );
}

/// A NIfTI-1 file of 2x2x1 8-bit voxels at offset 352, with its intent and form codes.
fn nifti1(intent: i16, qform: i16, sform: i16, voxels: [u8; 4]) -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (i, d) in [3i16, 2, 2, 1, 1, 1, 1, 1].iter().enumerate() {
        h[40 + 2 * i..42 + 2 * i].copy_from_slice(&d.to_le_bytes());
    }
    h[68..70].copy_from_slice(&intent.to_le_bytes());
    h[70..72].copy_from_slice(&2i16.to_le_bytes()); // uint8
    h[72..74].copy_from_slice(&8i16.to_le_bytes());
    for i in 0..8 {
        h[76 + 4 * i..80 + 4 * i].copy_from_slice(&1f32.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[252..254].copy_from_slice(&qform.to_le_bytes());
    h[254..256].copy_from_slice(&sform.to_le_bytes());
    for (r, row) in [
        [1f32, 0., 0., -90.],
        [0., 1., 0., -126.],
        [0., 0., 1., -72.],
    ]
    .iter()
    .enumerate()
    {
        for (c, x) in row.iter().enumerate() {
            h[280 + 16 * r + 4 * c..284 + 16 * r + 4 * c].copy_from_slice(&x.to_le_bytes());
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend_from_slice(&voxels);
    h
}

/// NIfTI's label intent (1002) marks an atlas; the form code used for placement is its frame.
#[test]
fn nifti_says_labels_by_its_intent_and_its_frame_by_its_form_code() {
    let atlas = nifti1(1002, 1, 4, [0, 37, 116, 37]);
    let v = formats::load_bytes_with("atlas.nii", &atlas, &label_options()).unwrap();
    assert!(v.meta.holds_labels);
    assert_eq!(labels_of(&v), [0.0, 37.0, 116.0, 37.0]);
    assert_eq!(
        v.meta.frame_of_reference.as_deref(),
        Some("NIfTI sform code 4 (MNI 152)")
    );
    assert_eq!(v.meta.label_table, None);
    let mri = formats::load_bytes("mri.nii", &nifti1(0, 1, 0, [0; 4])).unwrap();
    assert!(!mri.meta.holds_labels);
    assert_eq!(
        mri.meta.frame_of_reference.as_deref(),
        Some("NIfTI qform code 1 (scanner anatomical)")
    );
    let bare = formats::load_bytes("bare.nii", &nifti1(0, 0, 0, [0; 4])).unwrap();
    assert_eq!(bare.meta.frame_of_reference, None);
    // NIfTI-2 keeps its intent at byte 504.
    let mut h2 = vec![0u8; 544];
    h2[0..4].copy_from_slice(&540i32.to_le_bytes());
    h2[4..12].copy_from_slice(b"n+2\0\r\n\x1a\n");
    h2[12..14].copy_from_slice(&2i16.to_le_bytes());
    h2[14..16].copy_from_slice(&8i16.to_le_bytes());
    for (i, d) in [3i64, 2, 2, 1, 1, 1, 1, 1].iter().enumerate() {
        h2[16 + 8 * i..24 + 8 * i].copy_from_slice(&d.to_le_bytes());
    }
    for i in 0..8 {
        h2[104 + 8 * i..112 + 8 * i].copy_from_slice(&1f64.to_le_bytes());
    }
    h2[168..176].copy_from_slice(&544i64.to_le_bytes());
    h2[344..348].copy_from_slice(&2i32.to_le_bytes());
    h2[504..508].copy_from_slice(&1002i32.to_le_bytes());
    h2.extend_from_slice(&[0, 1, 2, 3]);
    let v2 = formats::load_bytes("atlas2.nii", &h2).unwrap();
    assert!(v2.meta.holds_labels);
    assert_eq!(
        v2.meta.frame_of_reference.as_deref(),
        Some("NIfTI qform code 2 (aligned anatomical)")
    );
}

/// DICOM's FrameOfReferenceUID is the frame: a slice series and an RT Dose grid (the fixtures
/// given one) compare equal where they share it; without it, none.
#[test]
fn dicom_frames_of_reference_are_their_uids() {
    use dicom_core::{DataElement, PrimitiveValue, VR};
    let dir = std::env::temp_dir().join(format!("mspp-frames-{}", std::process::id()));
    let stamp = |from: &Path, to: &Path| {
        let mut obj = dicom_object::open_file(from).unwrap();
        obj.put(DataElement::new(
            dicom_dictionary_std::tags::FRAME_OF_REFERENCE_UID,
            VR::UI,
            PrimitiveValue::from("1.2.826.0.1.3680043.2.1125.1"),
        ));
        obj.write_to_file(to).unwrap();
    };
    let (ct, dose) = (dir.join("ct"), dir.join("dose"));
    std::fs::create_dir_all(&ct).unwrap();
    std::fs::create_dir_all(&dose).unwrap();
    let signed = fixtures().join("dcm_ct_signed");
    for e in std::fs::read_dir(&signed).unwrap().flatten() {
        stamp(&e.path(), &ct.join(e.file_name()));
    }
    stamp(
        &fixtures().join("dcm_rtdose/dose.dcm"),
        &dose.join("dose.dcm"),
    );
    let frame = |p: &Path| open(p, &LoadOptions::default()).meta.frame_of_reference;
    let want = Some("DICOM frame 1.2.826.0.1.3680043.2.1125.1".to_string());
    assert_eq!(frame(&ct), want);
    assert_eq!(frame(&dose.join("dose.dcm")), want);
    assert_eq!(frame(&signed), None);
    std::fs::remove_dir_all(&dir).unwrap();
}
