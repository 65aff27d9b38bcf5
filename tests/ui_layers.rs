//! The layers in the viewer driven through egui_kittest (issue 30): drawn in the 2D slice views
//! (a label layer's regions and outlines, a dose's wash and isodose lines), named under the
//! pointer in the 3D view, and in the ground-truth comparison.

mod common;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mspp::app::{App, AppInit, Output};
use mspp::{Scene, TransferFunction, Volume};

struct Viewer {
    app: App,
    out: Output,
}

fn viewer(vol: Volume, size: (f32, f32)) -> Option<Harness<'static, Viewer>> {
    let ctx = common::gpu()?;
    let tf = TransferFunction::default_for(vol.modality);
    let vol_name = vol.name.clone();
    let synth_size = vol.dims.iter().copied().max().unwrap_or(64);
    let app = App::new(AppInit {
        ctx,
        volume: vol,
        tf,
        scene: Scene::default(),
        settings: Default::default(),
        source: mspp::session::Source {
            path: Some(format!("synth:{}", vol_name)),
            synth_size,
            orient: mspp::session::Orient::Anatomical,
            ..Default::default()
        },
        view: Default::default(),
        frame: false,
        waker: Arc::new(|| {}),
        layers: Vec::new(),
    })
    .expect("the app starts");
    let mut h = Harness::builder()
        .with_size(egui::vec2(size.0, size.1))
        .with_max_steps(64)
        .build_ui_state(
            |ui, v: &mut Viewer| {
                let out = v.app.ui(ui);
                v.out.quit |= out.quit;
            },
            Viewer {
                app,
                out: Output::default(),
            },
        );
    h.run();
    Some(h)
}

/// Steps (sleeping between steps) until `done`, for work on other threads.
#[allow(dead_code)] // The 3D pick and truth tests wait on jobs.
fn wait_for(h: &mut Harness<'static, Viewer>, what: &str, mut done: impl FnMut(&Viewer) -> bool) {
    let t = Instant::now();
    while !done(h.state()) {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mspp-ui-layers-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A label layer over the 24^3 blobs (placed index to index): labels 1, 2, 3 in slabs along x
/// (red, green, blue in its table). The text `--layer` takes.
fn label_layer(dir: &Path) -> String {
    let n = 24;
    let mut bytes =
        format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: {n} {n} {n}\nencoding: raw\n\n")
            .into_bytes();
    for _ in 0..n * n {
        for x in 0..n {
            bytes.push(match x {
                0..8 => 1,
                8..16 => 2,
                _ => 3,
            });
        }
    }
    let file = dir.join("labels.nrrd");
    std::fs::write(&file, bytes).unwrap();
    let table = dir.join("labels.txt");
    std::fs::write(
        &table,
        "1 Hippocampus_L 255 0 0 255\n2 Hippocampus_R 0 255 0 255\n3 Amygdala_L 0 0 255 255\n",
    )
    .unwrap();
    format!("{},labels={}", file.display(), table.display())
}

fn near(p: &image::Rgba<u8>, c: [u8; 3], tol: i32) -> bool {
    (0..3).all(|i| (p[i] as i32 - c[i] as i32).abs() <= tol)
}

fn axial(h: &mut Harness<'static, Viewer>) -> image::RgbaImage {
    h.state()
        .app
        .slice_picture_rgba(0)
        .unwrap()
        .expect("the axial view is shown")
}

/// A label layer fills its regions at part strength over the grey with an opaque outline one
/// pixel inside each region where the label changes (not along the box's faces); hidden, the
/// slice is as without it, bit for bit.
#[test]
fn a_label_layer_fills_and_outlines_its_regions_in_the_slice_views() {
    let dir = temp_dir("slice-labels");
    let text = label_layer(&dir);
    let Some(mut h) = viewer(
        mspp::volume::synthetic::blobs_over_floor(24),
        (900.0, 700.0),
    ) else {
        return;
    };
    h.get_by_label("axial").click();
    h.run();
    let plain = axial(&mut h);
    h.state_mut().app.add_layer(&text);
    h.run();
    assert_eq!(h.state().app.gpu_layers().len(), 1);
    let with = axial(&mut h);
    assert_eq!(with.dimensions(), plain.dimensions());
    let changed = plain
        .pixels()
        .zip(with.pixels())
        .filter(|(a, b)| (0..3).any(|i| (a[i] as i32 - b[i] as i32).abs() > 20))
        .count();
    let n = (plain.width() * plain.height()) as usize;
    assert!(
        changed > n / 2,
        "the labels cover the slice: {changed} of {n} changed"
    );
    // The outline: pure label colours, in a few columns or rows at the slab boundaries.
    let (w, _) = with.dimensions();
    let mut cols = std::collections::BTreeSet::new();
    let mut pure = 0;
    for (x, _, p) in with.enumerate_pixels() {
        if near(p, [255, 0, 0], 2) || near(p, [0, 255, 0], 2) || near(p, [0, 0, 255], 2) {
            pure += 1;
            cols.insert(x);
        }
    }
    assert!(pure > 0, "no outline pixels");
    assert!(
        pure < n / 10,
        "{pure} outline pixels of {n}: a fill, not a line"
    );
    // Two boundaries (1|2, 2|3), each outlined on both sides: at most a few columns each, near
    // a third and two thirds of the way across, none at the box's faces.
    assert!(cols.len() <= 8, "outline columns {cols:?}");
    for &x in &cols {
        let f = x as f32 / w as f32;
        assert!(
            (f - 1.0 / 3.0).abs() < 0.05 || (f - 2.0 / 3.0).abs() < 0.05,
            "an outline at {f} across: {cols:?}"
        );
    }
    // The fill: a region's colour over the grey, neither grey nor the pure colour.
    let tinted = with
        .pixels()
        .filter(|p| p[0] as i32 > p[1] as i32 + 30 && p[0] < 250)
        .count();
    assert!(tinted > n / 10, "{tinted} red-tinted pixels");
    // Hidden: as without it.
    h.state_mut().app.set_layer_shown(0, false);
    h.run();
    assert!(
        axial(&mut h) == plain,
        "a hidden layer still shows in the slice"
    );
}

/// A dose over the head CT: a colour wash and the isodose lines (95% of 60 Gy, 20%) in their
/// colours through the target; the panel's colour bar says the range in Gy.
#[test]
fn a_dose_shows_its_wash_and_isodose_lines_in_the_slice_views() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let opts = mspp::volume::formats::LoadOptions {
        downsample: Some(2),
        ..Default::default()
    };
    let ct = data.join("formats/cranium_ct_dicom");
    let vol = mspp::volume::formats::open(&ct, &opts, None).unwrap();
    let dose = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dose/ct_dose.dcm");
    let Some(mut h) = viewer(vol, (900.0, 900.0)) else {
        return;
    };
    h.get_by_label("axial").click();
    h.run();
    // Through the target's centre (CT index about (110, 89, 67), halved).
    let dims = h.state().app.volume().dims;
    h.state_mut()
        .app
        .slices_mut()
        .set_crosshair([55, 44, 33], dims);
    h.run();
    let plain = axial(&mut h);
    h.state_mut()
        .app
        .add_layer(&format!("{},range=0:60", dose.display()));
    h.run();
    let status = h.state().app.status().to_string();
    assert!(status.starts_with("added layer"), "{status}");
    let with = axial(&mut h);
    let count = |img: &image::RgbaImage, c: [f32; 3]| {
        let c = c.map(|x| (x * 255.0).round() as u8);
        img.pixels().filter(|p| near(p, c, 3)).count()
    };
    use mspp::render::slice_layers::ISO_COLOURS;
    for (i, what) in [(0, "20%"), (4, "95%")] {
        let (a, b) = (count(&plain, ISO_COLOURS[i]), count(&with, ISO_COLOURS[i]));
        assert!(
            b > a + 10,
            "the {what} isodose line: {a} pixels before, {b} with the dose"
        );
    }
    h.get_by_label("ct_dose.dcm: 0.0000..60.0000 Gy");
    h.get_by_label_contains("isodose lines: 20% 12.0, 40% 24.0, 60% 36.0, 80% 48.0, 95% 57.0 Gy");

    // Levels chosen in the panel's field (Gy and percent), kept in the layer's spec: the first
    // level's colour now draws 30 Gy, and a bad level is said and changes nothing.
    h.get_by_label("iso levels").click();
    h.run();
    h.get_by_label("iso levels").type_text("30 95%");
    h.run();
    h.key_press(egui::Key::Enter);
    h.run();
    h.get_by_label_contains("isodose lines: 50% 30.0, 95% 57.0 Gy");
    let spec = h.state().app.layers()[0].spec.clone();
    assert_eq!(
        spec.to_string(),
        format!("{},range=0:60,iso=30:95%", dose.display())
    );
    let chosen = axial(&mut h);
    assert_ne!(chosen, with, "the chosen levels draw other lines");
    h.state_mut().app.set_layer_iso(0, "30 200%");
    let status = h.state().app.status().to_string();
    assert!(status.contains("not a percentage in (0, 100]"), "{status}");
    assert_eq!(h.state().app.layers()[0].spec, spec);
    // A new TF and a narrower window read the layer again: the bar says the range.
    let tf = mspp::model::layers::LayerSpec {
        tf: Some("gray".into()),
        range: Some((0.0, 30.0)),
        ..spec
    };
    assert!(h.state_mut().app.reload_layer(0, tf));
    h.run();
    h.get_by_label("ct_dose.dcm: 0.0000..30.0000 Gy");
    assert_ne!(axial(&mut h), chosen, "another TF and window, another wash");
}

/// A ball of label 1 (Hippocampus_L) radius 7 at the middle of a 24^3 grid, 0 around it.
fn label_ball(dir: &Path) -> String {
    let n = 24;
    let mut bytes =
        format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: {n} {n} {n}\nencoding: raw\n\n")
            .into_bytes();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let d = |i: i32| (i as f64 + 0.5 - n as f64 / 2.0).powi(2);
                bytes.push(((d(x) + d(y) + d(z)).sqrt() < 7.0) as u8);
            }
        }
    }
    let file = dir.join("ball.nrrd");
    std::fs::write(&file, bytes).unwrap();
    let table = dir.join("ball.txt");
    std::fs::write(&table, "1 Hippocampus_L 255 0 0 255\n").unwrap();
    format!("{},labels={}", file.display(), table.display())
}

/// Over the 3D view, once the pointer rests: the label of the first visible surface under it
/// (the ball's, through a see-through base), and nothing where the ray meets no surface.
#[test]
fn the_3d_view_names_the_label_of_the_surface_under_the_resting_pointer() {
    let dir = temp_dir("pick");
    let text = label_ball(&dir);
    let Some(mut h) = viewer(
        mspp::volume::synthetic::blobs_over_floor(24),
        (900.0, 700.0),
    ) else {
        return;
    };
    h.state_mut().app.add_layer(&text);
    // The base drawn see-through: the ball is the only surface.
    let mut tf = h.state().app.model().tf.clone();
    tf.points.iter_mut().for_each(|p| p[4] = 0.0);
    h.state_mut().app.model_mut().tf = tf;
    h.run();
    wait_for(&mut h, "the full frame", |v| !v.app.refining());
    let rect = h.state().app.pictures()[0].0;
    h.hover_at(rect.center());
    h.run();
    let said = h.state().app.pointer_values_3d().map(str::to_string);
    assert_eq!(said.as_deref(), Some("ball.nrrd: Hippocampus_L"));
    // A corner of the view: the ray misses the ball.
    h.hover_at(rect.left_top() + egui::vec2(5.0, 5.0));
    h.run();
    assert_eq!(h.state().app.pointer_values_3d(), None);
    // While a button is held (a drag), nothing is picked.
    h.hover_at(rect.center());
    h.drag_at(rect.center());
    h.run();
    assert_eq!(h.state().app.pointer_values_3d(), None);
    h.drop_at(rect.center());
    h.run();
}

/// The ground-truth comparison draws the layers: the truth matches the GPU's picture with the
/// label layer, and differs from the truth of the base alone.
#[test]
fn the_ground_truth_comparison_draws_the_layers() {
    let dir = temp_dir("truth");
    let text = label_layer(&dir);
    let Some(mut h) = viewer(
        mspp::volume::synthetic::blobs_over_floor(24),
        (500.0, 700.0),
    ) else {
        return;
    };
    h.state_mut().app.add_layer(&text);
    h.state_mut().app.model_mut().compare = mspp::app::Compare::GroundTruth;
    h.run();
    wait_for(&mut h, "the ground truth", |v| v.app.truth_psnr().is_some());
    let app = &h.state().app;
    let psnr = app.truth_psnr().unwrap();
    assert!(
        psnr > 20.0,
        "the GPU's layers against the truth's: {psnr:.1} dB"
    );
    let (key, truth) = app.truth().unwrap();
    let scene = key.scene.check().unwrap();
    let job = mspp::reference::Job::default();
    let fine = mspp::reference::Fineness::default();
    let size = (key.size[0], key.size[1]);
    let base_alone =
        mspp::reference::render_layers(app.volume(), &key.tf, &[], &scene, size, fine, &job)
            .unwrap()
            .to_rgb8();
    let d = mspp::metrics::max_diff(truth, &base_alone);
    assert!(d > 20, "the truth shows no layer: {d}");
}
