//! Layers (issue 30): several volumes in one scene, one sum for the eye and the light. Every
//! method against the ground truth with a label layer on the base's grid and layers on other
//! grids; a layer on a mirrored, shifted grid against the same layer resampled by hand; labels
//! never interpolated as numbers; empty-space skipping that keeps what only a layer shows; the
//! real atlas over its MRI and a dose over the head CT; bad layers refused in one line.

mod common;

use common::*;
use image::RgbImage;
use mspp::metrics::{max_diff, psnr};
use mspp::model::layers::{Layer, LayerSpec};
use mspp::reference::{render_layers, Fineness, Job};
use mspp::volume::labels::LabelTable;
use mspp::volume::{Meta, Volume};
use mspp::{Method, RenderSettings, Scene, SliceCount, TransferFunction};

/// Labels 1 (red) and 3 (blue) half transparent, 2 (green) opaque: label 2 is in no voxel, so
/// green anywhere is a label interpolated as a number between 1 and 3.
const TABLE: &str = "1 left 255 0 0 128\n2 between 0 255 0 255\n3 right 0 0 255 128\n";

/// A picture through a layer on another grid than the one resampled by hand onto the base's:
/// the same voxels in another order, so only the filter's rounding differs (issue: 1-2 levels).
const PERMUTED_MAX_DIFF: u8 = 2;

fn settings(method: Method) -> RenderSettings {
    RenderSettings {
        method,
        slices: SliceCount::Fixed(256),
        ..Default::default()
    }
}

/// The halved embedded MRI head, given patient coordinates (LPS, axes along x, y, z).
fn base() -> Volume {
    let mut v = small_mri();
    v.meta = patient(
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [0.0; 3],
    );
    v
}

fn patient(directions: [[f64; 3]; 3], origin: [f64; 3]) -> Meta {
    Meta {
        space: "LPS".into(),
        directions: Some(directions),
        origin: Some(origin),
        ..Meta::default()
    }
}

/// A ball of labels in the head, 1 on its -x half and 3 on its +x half: a sharp boundary
/// between labels whose number between is another label.
fn ball_labels(dims: [u32; 3]) -> Vec<f32> {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let c = [nx as f64 * 0.55, ny as f64 * 0.5, nz as f64 * 0.5];
    let r = nx.min(ny).min(nz) as f64 * 0.3;
    let mut out = vec![0f32; nx * ny * nz];
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let d = [x as f64 - c[0], y as f64 - c[1], z as f64 - c[2]];
                if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < r {
                    out[x + nx * (y + ny * z)] = if d[0] < 0.0 { 1.0 } else { 3.0 };
                }
            }
        }
    }
    out
}

fn label_volume(dims: [u32; 3], spacing: [f64; 3], values: Vec<f32>, meta: Meta) -> Volume {
    let mut v = Volume::from_normalized("labels", dims, spacing, values).unwrap();
    v.meta = meta;
    v
}

fn label_layer(base: &Volume, labels: Volume) -> Layer {
    let table = LabelTable::parse_slicer(TABLE).unwrap();
    Layer::from_labels(base, &LayerSpec::new("labels"), labels, Some(table)).unwrap()
}

/// The ball on the base's own grid, index to index.
fn layer_on_base(base: &Volume) -> Layer {
    let v = label_volume(
        base.dims,
        base.spacing,
        ball_labels(base.dims),
        Meta::default(),
    );
    label_layer(base, v)
}

fn truth(vol: &Volume, tf: &TransferFunction, layers: &[Layer], scene: &Scene) -> RgbImage {
    let fine = Fineness::default();
    render_layers(
        vol,
        tf,
        layers,
        &scene.check().unwrap(),
        SIZE,
        fine,
        &Job::default(),
    )
    .unwrap()
    .to_rgb8()
}

/// The layer shows: the picture with it differs from the one without by more than a few
/// levels over a part of the picture (a tenth of a level of mean squared error is far below).
fn assert_changes(with: &RgbImage, without: &RgbImage, what: &str) {
    let (p, d) = (psnr(with, without), max_diff(with, without));
    assert!(
        d > 40 && p < 45.0,
        "{what} changes nothing: {p:.1} dB, {d} levels"
    );
}

/// The scene cut open at half height (the crop keeps y below the middle): the eye, from above,
/// sees into the head where the layers lie.
fn opened() -> Scene {
    Scene {
        cut: mspp::model::cut::Cut::new([0.0, 1.0, 0.0, 0.5, 0.0, 1.0], &[]).unwrap(),
        ..Scene::default()
    }
}

/// The largest green level where green leads red and blue (a green pixel, not a grey one).
fn greenest(img: &RgbImage) -> u8 {
    img.pixels()
        .filter(|p| p[1] > p[0].max(p[2]))
        .map(|p| p[1] - p[0].max(p[2]))
        .max()
        .unwrap_or(0)
}

#[test]
fn a_label_layer_on_the_base_grid_matches_the_truth_in_every_method() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let tf = TransferFunction::default_for(vol.modality);
    let layers = [layer_on_base(&vol)];
    for shadows in [true, false] {
        let scene = Scene {
            shadows,
            ..opened()
        };
        let want = truth(&vol, &tf, &layers, &scene);
        // The layer shows: the picture without it differs.
        let without = truth(&vol, &tf, &[], &scene);
        assert_changes(&want, &without, "the ball");
        let half = render_with_layers(
            &ctx,
            &vol,
            &tf,
            &layers,
            &scene,
            &settings(Method::HalfAngle),
        );
        let mspp = render_with_layers(&ctx, &vol, &tf, &layers, &scene, &settings(Method::Mspp));
        let p = psnr(&mspp, &want);
        let bound = if shadows {
            SHADOW_MIN_PSNR
        } else {
            VIEW_ALIGNED_MIN_PSNR
        };
        assert!(p >= bound, "shadows {shadows}: MSPP {p:.1} dB < {bound}");
        let d = max_diff(&mspp, &half);
        assert!(d <= SAME_MODEL_MAX_DIFF, "MSPP vs half-angle: {d} levels");
        if !shadows {
            let va = render_with_layers(
                &ctx,
                &vol,
                &tf,
                &layers,
                &scene,
                &settings(Method::ViewAligned),
            );
            let p = psnr(&va, &want);
            assert!(p >= VIEW_ALIGNED_MIN_PSNR, "view-aligned {p:.1} dB");
        }
    }
}

#[test]
fn a_layer_on_a_mirrored_shifted_grid_draws_as_the_same_layer_resampled_by_hand() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let tf = TransferFunction::default_for(vol.modality);
    let on_base = layer_on_base(&vol);
    // The same labels on a grid two voxels wider each side along x and one along y, its x
    // running the other way: layer voxel (i, j, k) is base voxel (nx + 1 - i, j - 1, k).
    let [nx, ny, nz] = vol.dims.map(|d| d as usize);
    let ball = ball_labels(vol.dims);
    let (mx, my) = (nx + 4, ny + 2);
    let mut values = vec![0f32; mx * my * nz];
    for k in 0..nz {
        for j in 1..=ny {
            for i in 2..nx + 2 {
                values[i + mx * (j + my * k)] = ball[(nx + 1 - i) + nx * ((j - 1) + ny * k)];
            }
        }
    }
    let s = vol.spacing;
    let mirrored = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let origin = [(nx + 1) as f64 * s[0], -s[1], 0.0];
    let dims = [mx as u32, my as u32, nz as u32];
    let other = label_layer(
        &vol,
        label_volume(dims, s, values, patient(mirrored, origin)),
    );
    assert!(other.placement.by_patient);
    let scene = opened();
    let by_hand = render_with_layers(&ctx, &vol, &tf, &[on_base], &scene, &settings(Method::Mspp));
    let placed = render_with_layers(&ctx, &vol, &tf, &[other], &scene, &settings(Method::Mspp));
    let d = max_diff(&by_hand, &placed);
    assert!(d <= PERMUTED_MAX_DIFF, "{d} levels apart");
}

#[test]
fn labels_are_never_interpolated_as_numbers() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    // The base shows nothing, so every colour is the layer's.
    let clear =
        TransferFunction::new(vec![[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 0.0]]).unwrap();
    let layers = [layer_on_base(&vol)];
    let scene = Scene {
        shadows: false,
        ..Scene::default()
    };
    let img = render_with_layers(&ctx, &vol, &clear, &layers, &scene, &settings(Method::Mspp));
    assert_shows_something(&img);
    let want = truth(&vol, &clear, &layers, &scene);
    for (what, i) in [("GPU", &img), ("truth", &want)] {
        assert!(
            greenest(i) <= 1,
            "{what}: green {} between labels 1 and 3",
            greenest(i)
        );
    }
    // The test can fail: the same voxels read as numbers through a TF that colours 2 green
    // show green at the boundary.
    let numbers = Volume::from_normalized("numbers", vol.dims, vol.spacing, {
        ball_labels(vol.dims).iter().map(|v| v / 3.0).collect()
    })
    .unwrap();
    let as_numbers = TransferFunction::new(vec![
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 3.0, 1.0, 0.0, 0.0, 0.5],
        [2.0 / 3.0, 0.0, 1.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 1.0, 0.5],
    ])
    .unwrap();
    let wrong = Layer::from_scalar(&vol, &LayerSpec::new("numbers"), numbers, as_numbers).unwrap();
    let img = render_with_layers(
        &ctx,
        &vol,
        &clear,
        &[wrong],
        &scene,
        &settings(Method::Mspp),
    );
    assert!(
        greenest(&img) > 20,
        "a label read as a number shows no green"
    );
}

#[test]
fn empty_space_skipping_keeps_what_only_a_layer_shows() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let clear =
        TransferFunction::new(vec![[0.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 0.0]]).unwrap();
    let layers = [layer_on_base(&vol)];
    let scene = Scene::default();
    let want = truth(&vol, &clear, &layers, &scene);
    assert_shows_something(&want);
    let img = render_with_layers(&ctx, &vol, &clear, &layers, &scene, &settings(Method::Mspp));
    let p = psnr(&img, &want);
    assert!(
        p >= SHADOW_MIN_PSNR,
        "{p:.1} dB: the layer's matter was skipped"
    );
}

#[test]
fn layers_shade_and_soften_shadows_as_the_truth() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let tf = TransferFunction::default_for(vol.modality);
    let layers = [layer_on_base(&vol)];
    for (scene, bound) in [
        (
            Scene {
                shading: 1.0,
                ..opened()
            },
            SHADED_MIN_PSNR,
        ),
        (
            Scene {
                soft_shadows: 0.05,
                ..opened()
            },
            SOFT_MIN_PSNR,
        ),
    ] {
        let want = truth(&vol, &tf, &layers, &scene);
        let img = render_with_layers(&ctx, &vol, &tf, &layers, &scene, &settings(Method::Mspp));
        let p = psnr(&img, &want);
        assert!(
            p >= bound,
            "shading {} soft {}: {p:.1} dB",
            scene.shading,
            scene.soft_shadows
        );
    }
}

#[test]
fn a_finer_scalar_layer_over_part_of_the_base_matches_the_truth() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let tf = TransferFunction::default_for(vol.modality);
    // A smooth "dose" on a grid twice as fine over the middle of the head, its values 0..1.
    let s = vol.spacing.map(|x| x / 2.0);
    let dims = [48, 48, 32];
    let (c, r) = ([24.0, 24.0, 16.0], 14.0);
    let mut values = Vec::with_capacity(48 * 48 * 32);
    for z in 0..32 {
        for y in 0..48 {
            for x in 0..48 {
                let d2: f64 = [x as f64, y as f64, z as f64]
                    .iter()
                    .zip(c)
                    .map(|(p, c)| (p - c).powi(2))
                    .sum();
                values.push((-d2 / (2.0 * r * r)).exp() as f32);
            }
        }
    }
    let centre = vol.dims.map(|d| d as f64 / 2.0);
    let origin = [0, 1, 2].map(|a| (centre[a] - 12.0) * vol.spacing[a]);
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut dose = Volume::from_normalized("dose", dims, s, values).unwrap();
    dose.meta = patient(identity, origin);
    let wash = TransferFunction::preset("wash").unwrap();
    let layer = Layer::from_scalar(&vol, &LayerSpec::new("dose"), dose, wash).unwrap();
    assert!(layer.min_voxel_size() < vol.min_voxel_size());
    let layers = [layer];
    let scene = opened();
    let want = truth(&vol, &tf, &layers, &scene);
    assert_changes(&want, &truth(&vol, &tf, &[], &scene), "the dose");
    let img = render_with_layers(&ctx, &vol, &tf, &layers, &scene, &settings(Method::Mspp));
    let p = psnr(&img, &want);
    assert!(p >= SHADOW_MIN_PSNR, "{p:.1} dB");
}

#[test]
fn the_atlas_over_its_mri_and_a_dose_over_the_ct_match_the_truth() {
    let (Some(ctx), Some(data)) = (gpu(), shared_data()) else {
        return;
    };
    let l = data.join("layers");
    let dose =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dose/ct_dose.dcm");
    let cases = [
        (
            l.join("ch2.nii.gz"),
            format!(
                "{},labels={},opacity=0.3",
                l.join("aal.nii.gz").display(),
                l.join("aal.nii.txt").display()
            ),
        ),
        (
            data.join("formats/cranium_ct_dicom"),
            format!("{},range=0:60", dose.display()),
        ),
    ];
    for (base_path, spec) in cases {
        let opts = mspp::volume::formats::LoadOptions {
            downsample: Some(2),
            ..Default::default()
        };
        let vol = mspp::volume::formats::open(&base_path, &opts, None).unwrap();
        let tf = TransferFunction::for_volume(None, &vol).unwrap();
        let layer = Layer::load(&vol, &spec.parse().unwrap()).unwrap();
        assert!(layer.placement.by_patient, "{spec}");
        let layers = [layer];
        let scene = opened();
        let want = truth(&vol, &tf, &layers, &scene);
        assert_changes(&want, &truth(&vol, &tf, &[], &scene), &spec);
        let img = render_with_layers(&ctx, &vol, &tf, &layers, &scene, &settings(Method::Mspp));
        let p = psnr(&img, &want);
        assert!(p >= SHADOW_MIN_PSNR, "{spec}: {p:.1} dB");
    }
}

#[test]
fn bad_layers_are_one_error_line_each() {
    let dose = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/dose/ct_dose.dcm"
    );
    let table = tmp_in("mspp-layers", "bad.txt");
    std::fs::write(&table, "1 left 255 0\n").unwrap();
    let far = tmp_in("mspp-layers", "far.txt");
    std::fs::write(&far, "1 0 0 5000\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").unwrap();
    let not_there = tmp_in("mspp-layers", "missing.nii");
    let out = tmp_in("mspp-layers", "out.png");
    let out = out.to_str().unwrap();
    let with_table = format!("{dose},labels={}", table.display());
    let far_away = format!("{dose},transform={}", far.display());
    let missing = not_there.display().to_string();
    let opacity = format!("{dose},opacity=1.5");
    let iso = format!("{dose},iso=10:120%");
    let iso_labels = format!("{dose},kind=labels,iso=5");
    let four = [dose; 4];
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--layer", &missing], "missing.nii"),
        (vec!["--layer", &with_table], "bad.txt"),
        (vec!["--layer", &opacity], "not in 0..1"),
        (vec!["--layer", &iso], "not a percentage in (0, 100]"),
        (vec!["--layer", &iso_labels], "this is a label layer"),
        // The embedded head has no patient coordinates and other dims than the dose.
        (vec!["--layer", dose], "must have the base's dims"),
        (vec!["--layer", "x.nii,colour=red"], "no option 'colour'"),
        (
            vec!["--layer", dose, "--distributed"],
            "not carried by distributed",
        ),
    ];
    let mut four_args = Vec::new();
    for d in &four {
        four_args.extend(["--layer", *d]);
    }
    cases.push((four_args, "at most 3"));
    for (args, says) in cases {
        let mut all = vec!["render", "--size", "32x24", "--out", out];
        all.extend(args.iter().copied());
        let (ok, _, err) = mspp(&all);
        assert!(!ok, "{args:?} succeeded");
        let line = error_line(&err);
        assert!(line.contains(says), "{args:?}: {line}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // A layer that misses the base's box: the CT under a transform 5 m away.
    let Some(data) = shared_data() else { return };
    let ct = data.join("formats/cranium_ct_dicom");
    let ct = ct.to_str().unwrap();
    let (ok, _, err) = mspp(&["info", ct, "--layer", &far_away]);
    assert!(!ok);
    assert!(
        error_line(&err).contains("does not overlap the base"),
        "{err}"
    );
    // Pre-integration is one TF's: refused with layers, naming the way out.
    let (ok, _, err) = mspp(&[
        "render",
        ct,
        "--layer",
        dose,
        "--integration",
        "preintegrated",
        "--size",
        "32x24",
        "--out",
        out,
    ]);
    assert!(!ok);
    assert!(error_line(&err).contains("--integration point"), "{err}");
}

#[test]
fn info_says_where_a_layer_lies_on_the_base() {
    let Some(data) = shared_data() else { return };
    let ct = data.join("formats/cranium_ct_dicom");
    let dose = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/dose/ct_dose.dcm"
    );
    let (ok, out, err) = mspp(&["info", ct.to_str().unwrap(), "--layer", dose]);
    assert!(ok, "{err}");
    // The fixture's README: the dose grid's voxel edges in the CT's voxels.
    let want = "layer 1 box in base voxels: [41.83, 223.65] x [19.39, 223.16] x [7.45, 100.95]";
    assert!(out.contains(want), "{out}");
    assert!(
        out.contains("layer 1 placed: by patient coordinates"),
        "{out}"
    );
    assert!(
        err.contains("'wash' colour wash over 0.0000..60.0000 Gy"),
        "{err}"
    );
}

#[test]
fn an_uncut_layer_stays_whole_where_the_cut_opens_the_base() {
    let Some(ctx) = gpu() else { return };
    let vol = base();
    let tf = TransferFunction::default_for(vol.modality);
    let cut = layer_on_base(&vol);
    let mut uncut = cut.clone();
    uncut.spec.cut = false;
    let scene = opened();
    let want = truth(&vol, &tf, std::slice::from_ref(&uncut), &scene);
    // The upper half of the ball, cut away with the head, is back.
    assert_changes(&want, &truth(&vol, &tf, &[cut], &scene), "cut=off");
    for method in [Method::HalfAngle, Method::Mspp] {
        let img = render_with_layers(
            &ctx,
            &vol,
            &tf,
            std::slice::from_ref(&uncut),
            &scene,
            &settings(method),
        );
        let p = psnr(&img, &want);
        assert!(p >= SHADOW_MIN_PSNR, "{method:?}: {p:.1} dB");
    }
}

#[test]
fn label_edits_ride_in_the_spec_and_apply_on_reading() {
    let vol = base();
    let mut layer = layer_on_base(&vol);
    layer.edit_label(3, |l| l.shown = false);
    layer.edit_label(1, |l| l.rgb = [0, 255, 255]);
    // What a session writes and reads back.
    let json = serde_json::to_string(&layer.spec).unwrap();
    let spec: LayerSpec = serde_json::from_str(&json).unwrap();
    assert_eq!(spec.label_edits.len(), 2);
    let v = label_volume(
        vol.dims,
        vol.spacing,
        ball_labels(vol.dims),
        Meta::default(),
    );
    let table = LabelTable::parse_slicer(TABLE).unwrap();
    let again = Layer::from_labels(&vol, &spec, v, Some(table)).unwrap();
    let texels = again.classified().unwrap();
    let ball = ball_labels(vol.dims);
    for (t, l) in texels.iter().zip(&ball) {
        match *l as i64 {
            3 => assert_eq!(t[3], 0, "label 3 hidden"),
            1 => assert_eq!((t[0], t[1] > 0, t[3]), (0, true, 128), "label 1 cyan"),
            _ => {}
        }
    }
}

#[test]
fn a_layer_in_another_frame_of_reference_is_placed_and_said_once() {
    let mut vol = base();
    vol.meta.frame_of_reference = Some("DICOM frame 1.2.3".into());
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut meta = patient(identity, [0.0; 3]);
    let labels = |meta: Meta| label_volume(vol.dims, vol.spacing, ball_labels(vol.dims), meta);
    let same = label_layer(
        &vol,
        labels(Meta {
            frame_of_reference: Some("DICOM frame 1.2.3".into()),
            ..meta.clone()
        }),
    );
    assert!(same.notes.is_empty(), "{:?}", same.notes);
    meta.frame_of_reference = Some("NIfTI sform code 4 (MNI 152)".into());
    let other = label_layer(&vol, labels(meta));
    assert!(other.placement.by_patient);
    assert_eq!(other.notes.len(), 1, "{:?}", other.notes);
    let n = &other.notes[0];
    assert!(
        n.contains("MNI 152") && n.contains("1.2.3") && !n.contains('\n'),
        "{n}"
    );
}
