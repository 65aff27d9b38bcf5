//! The viewer app driven through egui_kittest: the real `App` the window runs (panels, central
//! view, background jobs, the GPU views), clicked, dragged and typed into as a person would.

mod common;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mspp::app::jobs::JobCounts;
use mspp::app::{App, AppInit, Compare, Output, Pick, Platform};
use mspp::metrics::max_diff;
use mspp::{Method, Scene, TransferFunction, Volume};

/// The app and what its last frame asked of the window.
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
        // What the tests' volumes are (a saved session names it).
        source: mspp::session::Source {
            path: Some(format!("synth:{}", vol_name)),
            synth_size,
            // As `mspp view` opens: files shown as a radiologist expects.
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
                v.out.title = out.title.or(v.out.title.take());
                v.out.pick = out.pick.or(v.out.pick.take());
            },
            Viewer {
                app,
                out: Output::default(),
            },
        );
    h.run();
    Some(h)
}

fn blobs() -> Volume {
    mspp::volume::synthetic::blobs_over_floor(24)
}

/// Steps (sleeping between steps) until `done`, for work on other threads.
fn wait_for(h: &mut Harness<'static, Viewer>, what: &str, mut done: impl FnMut(&Viewer) -> bool) {
    let t = Instant::now();
    while !done(h.state()) {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.run();
}

fn drag(h: &mut Harness<'static, Viewer>, from: egui::Pos2, to: egui::Pos2, steps: usize) {
    h.drag_at(from);
    h.run();
    for k in 1..=steps {
        h.hover_at(from + (to - from) * (k as f32 / steps as f32));
        h.run();
    }
    h.drop_at(to);
    h.run();
}

#[test]
fn choosing_a_method_changes_the_picture() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    let before = h.state().app.picture().unwrap();
    common::assert_shows_something(&before);
    h.get_by_label("method").click();
    h.run();
    h.get_by_label("view-aligned").click();
    h.run();
    assert_eq!(h.state().app.model().settings.method, Method::ViewAligned);
    // The same scene before and after the click: shadows gone.
    let after = h.state().app.picture().unwrap();
    assert!(
        max_diff(&before, &after) > 10,
        "the click changed nothing on screen"
    );
    assert_eq!(h.state().app.stats().unwrap().method, "view-aligned");
}

/// The integration box switches the frame to pre-integrated slabs: the settings, the picture.
#[test]
fn choosing_preintegration_changes_the_picture() {
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    let before = h.state().app.picture().unwrap();
    h.get_by_label("integration").click();
    h.run();
    h.get_by_label("preintegrated").click();
    h.run();
    assert_eq!(
        h.state().app.model().settings.integration,
        mspp::Integration::Preintegrated
    );
    let after = h.state().app.picture().unwrap();
    assert!(
        max_diff(&before, &after) > 2,
        "pre-integration changed nothing on screen"
    );
}

#[test]
fn dragging_the_slices_per_pass_slider_raises_it_and_redraws() {
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    let before = h.state().app.model().settings.spp;
    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "slices per pass")
        .rect();
    let y = rect.center().y;
    drag(
        &mut h,
        egui::pos2(rect.left() + 2.0, y),
        egui::pos2(rect.right() - 2.0, y),
        3,
    );
    let spp = h.state().app.model().settings.spp;
    assert!(spp > before, "spp {spp} after the drag");
    let st = h.state().app.stats().unwrap();
    assert_eq!(st.spp, spp, "the last frame draws the new slices per pass");
    assert!(
        !h.state().app.interacting(),
        "still the preview after the drag"
    );
}

#[test]
fn dragging_the_view_orbits_the_camera_with_a_preview_then_full_quality() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    let before = h.state().app.picture().unwrap();
    let az = h.state().app.model().scene.camera.azimuth;
    let full = h.state().app.stats().unwrap().slices;
    // The central view starts right of the side panel.
    let (a, b) = (egui::pos2(600.0, 300.0), egui::pos2(700.0, 320.0));
    h.drag_at(a);
    h.run();
    h.hover_at(egui::pos2(650.0, 310.0));
    h.run();
    assert!(h.state().app.interacting(), "a drag draws the preview");
    let st = h.state().app.stats().unwrap();
    let (lo, hi) = mspp::app::PREVIEW_SLICES_RANGE;
    assert!(
        // At most the still frame's count: a preview is never finer (`auto` may settle on
        // fewer slices than the preview's budget allows on a fast machine).
        st.slices <= full && st.slices >= lo.min(full) && st.slices <= hi,
        "{} slices (full {full}, range {lo}..={hi})",
        st.slices
    );
    h.drop_at(b);
    h.run();
    wait_for(&mut h, "the full-quality frame", |v| !v.app.interacting());
    assert_ne!(h.state().app.model().scene.camera.azimuth, az);
    // Auto slices follow the slicing axis, which the orbit turned: about as many as before.
    let now = h.state().app.stats().unwrap().slices;
    assert!(
        now > mspp::app::PREVIEW_SLICES && now.abs_diff(full) <= full / 10,
        "{now} slices"
    );
    let after = h.state().app.picture().unwrap();
    assert_eq!(after.dimensions(), before.dimensions());
    assert!(max_diff(&before, &after) > 10, "the orbit must show");
}

#[test]
fn keys_reset_the_view_and_quit() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    h.state_mut().app.model_mut().orbit_camera(50.0, 10.0);
    h.run();
    h.key_press(egui::Key::R);
    h.run();
    // Reset: the default direction, the volume framed to fill the view (not the default
    // distance), and the same camera again after another orbit and zoom.
    let home = h.state().app.model().scene.camera;
    let d = mspp::Camera::default();
    assert_eq!((home.azimuth, home.elevation), (d.azimuth, d.elevation));
    assert!((home.distance - d.distance).abs() > 0.01, "{home:?}");
    h.state_mut().app.model_mut().orbit_camera(-70.0, 20.0);
    h.state_mut().app.model_mut().zoom(3.0);
    h.run();
    h.key_press(egui::Key::R);
    h.run();
    assert_eq!(h.state().app.model().scene.camera, home);
    assert!(!h.state().out.quit);
    h.key_press(egui::Key::Q);
    h.run();
    assert!(h.state().out.quit);
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mspp-ui-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sphere_file(dir: &Path, name: &str) -> std::path::PathBuf {
    let vol = mspp::volume::synthetic::sphere(16);
    let bytes: Vec<u8> = vol.values.iter().map(|v| (v * 255.0) as u8).collect();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn type_and_open(h: &mut Harness<'static, Viewer>, path: &Path) {
    h.get_by_label("file").click();
    h.run();
    h.get_by_label("file").type_text(path.to_str().unwrap());
    h.run();
    h.get_by_label("open").click();
    h.run();
}

#[test]
fn a_bad_file_shows_its_error_and_the_volume_stays() {
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    type_and_open(&mut h, Path::new("/nonexistent/head_8x8x8_uint8.raw"));
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    let status = h.state().app.status().to_string();
    assert!(status.starts_with("error: cannot read"), "{status}");
    assert_eq!(h.state().app.volume().name, "blobs");
    h.get_by_label_contains("error: cannot read");
}

/// The window's own loader: a worker thread reads the file while the UI keeps drawing; the new
/// volume replaces the old once it is on the GPU, and the picture shows it.
#[test]
fn a_good_file_loads_in_the_background_and_renders() {
    let dir = temp_dir("load");
    let named = sphere_file(&dir, "ball_16x16x16_uint8.raw");
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    type_and_open(&mut h, &named);
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    assert_eq!(h.state().app.status(), "loaded ball [16, 16, 16]");
    assert_eq!(h.state().app.volume().dims, [16, 16, 16]);
    assert_eq!(h.state().out.title.as_deref(), Some("mspp — ball"));
    let img = h.state().app.picture().unwrap();
    common::assert_shows_something(&img);
}

#[test]
fn unnamed_raw_files_ask_for_dims_then_load() {
    let dir = temp_dir("form");
    let unnamed = sphere_file(&dir, "ball.raw");
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    type_and_open(&mut h, &unnamed);
    assert!(h.state().app.asks_for_dims() && !h.state().app.loading());
    h.get_by_label("dims").click();
    h.run();
    h.get_by_label("dims").type_text("16x16x16");
    h.run();
    h.get_by_label("load volume").click();
    h.run();
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    assert_eq!(h.state().app.volume().dims, [16, 16, 16]);
    assert!(!h.state().app.asks_for_dims());
}

/// What the window shell forwards for a dropped file or folder.
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// A file dropped on the window opens, whatever its path holds (the shell forwards the drop as
/// it is, no lossy conversion).
#[test]
fn a_dropped_file_opens() {
    let dir = temp_dir("drop-é");
    let p = sphere_file(&dir, "drop_16x16x16_uint8.raw");
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    h.input_mut().dropped_files.push(Arc::new(Dropped(p)));
    h.run();
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    assert_eq!(h.state().app.volume().name, "drop");
}

#[test]
fn dragging_a_tf_point_edits_the_tf_and_the_picture() {
    let Some(mut h) = viewer(blobs(), (900.0, 1000.0)) else {
        return;
    };
    let before = h.state().app.model().tf.clone();
    let pic = h.state().app.picture().unwrap();
    // The point at v = 0.5 (alpha 0.3) of the synthetic preset, dragged upward.
    let r = h.get_by_label("tf editor").rect().shrink(4.0);
    let p = egui::pos2(r.left() + 0.5 * r.width(), r.bottom() - 0.3 * r.height());
    drag(&mut h, p, p + egui::vec2(0.0, -40.0), 2);
    wait_for(&mut h, "the full-quality frame", |v| !v.app.interacting());
    assert_ne!(
        h.state().app.model().tf,
        before,
        "the drag must move a point"
    );
    assert_eq!(h.state().app.model().tf_preset, "custom");
    assert!(
        max_diff(&pic, &h.state().app.picture().unwrap()) > 5,
        "the new TF must show"
    );
}

#[test]
fn the_file_browser_walks_folders_and_opens_a_raw_file() {
    let dir = temp_dir("browse");
    std::fs::create_dir_all(dir.join("inner")).unwrap();
    std::fs::write(dir.join("inner").join("cube_4x4x4_uint8.raw"), [9u8; 64]).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a volume").unwrap();
    let Some(mut h) = viewer(blobs(), (900.0, 1000.0)) else {
        return;
    };
    h.state_mut().app.browse(&dir);
    h.run();
    assert!(
        h.query_by_label("notes.txt").is_none(),
        "only folders and .raw files are listed"
    );
    h.get_by_label("inner/").click();
    h.run();
    h.get_by_label("cube_4x4x4_uint8.raw").click();
    h.run();
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    assert_eq!(h.state().app.volume().dims, [4, 4, 4]);
}

/// Side by side: a second view of the same shared volume, the other method beside the first.
#[test]
fn comparing_methods_side_by_side_shares_the_volume() {
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    let (shared_before, views) = h.state().app.gpu_bytes();
    assert_eq!(views.len(), 1);
    h.state_mut().app.model_mut().compare = Compare::SideBySide(Method::ViewAligned);
    h.run();
    let (shared, views) = h.state().app.gpu_bytes();
    assert_eq!(
        shared, shared_before,
        "one upload of the volume for both views"
    );
    assert_eq!(views.len(), 2, "the second view has its own targets");
    h.state_mut().app.model_mut().show_difference = true;
    h.run();
    h.get_by_label_contains("PSNR between the two");
}

/// Ground-truth mode while a slider is dragged: no truth is computed for the in-between
/// settings, at most one job runs at a time, and the truth shown belongs to the final settings.
#[test]
fn a_slider_drag_in_ground_truth_mode_computes_one_truth_for_the_final_settings() {
    let Some(mut h) = viewer(blobs(), (700.0, 900.0)) else {
        return;
    };
    h.state_mut().app.model_mut().compare = Compare::GroundTruth;
    h.run();
    wait_for(&mut h, "the first ground truth", |v| {
        v.app.truth_psnr().is_some()
    });
    let first = h.state().app.truth_jobs();
    assert_eq!((first.started, first.finished), (1, 1));
    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "ambient")
        .rect();
    let y = rect.center().y;
    drag(
        &mut h,
        egui::pos2(rect.left() + 30.0, y),
        egui::pos2(rect.right() - 30.0, y),
        6,
    );
    wait_for(&mut h, "the final ground truth", |v| {
        v.app.truth_psnr().is_some()
    });
    let app = &h.state().app;
    let jobs = app.truth_jobs();
    assert_eq!(
        jobs.started, 2,
        "one truth for the drag's end, none in between: {jobs:?}"
    );
    assert_eq!(jobs.finished, 2);
    let (key, _) = app.truth().unwrap();
    assert_eq!(
        key.scene,
        app.model().scene,
        "the truth shown is the final settings'"
    );
    assert!(app.truth_psnr().unwrap() > 20.0);
}

/// Settings that change while a truth computes cancel it: the next one starts only then, and
/// what finishes is the latest settings' truth.
#[test]
fn a_superseded_ground_truth_is_cancelled() {
    let Some(mut h) = viewer(
        mspp::volume::synthetic::blobs_over_floor(48),
        (900.0, 900.0),
    ) else {
        return;
    };
    // Held jobs wait before their first pixel, so each change below lands while a job runs, on
    // any machine (a truth of this size may otherwise finish between two frames).
    h.state().app.hold_truth_jobs(true);
    h.state_mut().app.model_mut().compare = Compare::GroundTruth;
    h.run();
    for k in 1..=4u64 {
        wait_for(&mut h, "a running ground truth", |v| {
            let j = v.app.truth_jobs();
            j.started == k && j.started - j.finished - j.cancelled == 1
        });
        h.state_mut().app.model_mut().scene.ambient = 0.2 + 0.1 * k as f64;
        h.run();
        let j = h.state().app.truth_jobs();
        assert!(
            j.started - j.finished - j.cancelled <= 1,
            "{j:?}: more than one job at once"
        );
    }
    h.state().app.hold_truth_jobs(false);
    wait_for(&mut h, "the last ground truth", |v| {
        v.app.truth_psnr().is_some()
    });
    let app = &h.state().app;
    // Every change cancelled the job running for the view before it; only the last one finished.
    assert_eq!(
        app.truth_jobs(),
        JobCounts {
            started: 5,
            finished: 1,
            cancelled: 4
        }
    );
    assert_eq!(
        app.truth().unwrap().0.scene.ambient,
        app.model().scene.ambient
    );
}

/// In an 800x600 window the side panel scrolls: its last line (the adapter) can be brought into
/// view.
#[test]
fn the_side_panel_scrolls_in_a_small_window() {
    let Some(mut h) = viewer(blobs(), (800.0, 600.0)) else {
        return;
    };
    let rect = h.get_by_label_contains("adapter:").rect();
    assert!(
        rect.bottom() > 600.0,
        "the panel is taller than the window here"
    );
    h.hover_at(egui::pos2(100.0, 300.0));
    for _ in 0..20 {
        h.event(egui::Event::MouseWheel {
            unit: egui::MouseWheelUnit::Point,
            delta: egui::vec2(0.0, -200.0),
            phase: egui::TouchPhase::Move,
            source: egui::MouseWheelSource::Wheel,
            modifiers: egui::Modifiers::NONE,
        });
        h.run();
    }
    let rect = h.get_by_label_contains("adapter:").rect();
    assert!(
        rect.bottom() <= 600.0 && rect.top() >= 0.0,
        "stats out of reach: {rect:?}"
    );
}

/// The page's platform value on the desktop build: the panel offers the browser's pickers and
/// leaves out what needs a file system or threads (the path fields, the folder browser, the
/// screenshot button, the ground truth); the desktop's offers them.
#[test]
fn the_platform_value_decides_what_the_panel_offers() {
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    assert_eq!(h.state().app.platform(), Platform::DESKTOP);
    for label in ["screenshot", "browse…", "save session"] {
        assert!(
            h.query_by_label(label).is_some(),
            "the desktop offers {label}"
        );
    }
    assert!(h.query_by_label("open a folder…").is_none());
    h.state_mut().app.set_platform(Platform::PAGE);
    h.run();
    for label in ["screenshot", "browse…", "save session", "record turntable"] {
        assert!(
            h.query_by_label(label).is_none(),
            "a page offers no {label}"
        );
    }
    h.get_by_label("open a folder…").click();
    h.run();
    assert_eq!(h.state().out.pick, Some(Pick::Folder));
    h.get_by_label("compare").click();
    h.run();
    assert!(h.query_by_label("beside half-angle").is_some());
    assert!(
        h.query_by_label("vs ground truth").is_none(),
        "a page computes no ground truth"
    );
}

/// A fast flick: press, moves and release all arrive before the next frame (xdotool does this,
/// and so does a busy frame). The orbit follows every move of it.
#[test]
fn a_drag_within_one_frame_still_orbits() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    let az = h.state().app.model().scene.camera.azimuth;
    let at = |x: f32| egui::pos2(x, 300.0);
    h.event(egui::Event::PointerMoved(at(600.0)));
    h.event(egui::Event::PointerButton {
        pos: at(600.0),
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: egui::Modifiers::NONE,
    });
    for x in [620.0, 660.0, 700.0] {
        h.event(egui::Event::PointerMoved(at(x)));
    }
    h.event(egui::Event::PointerButton {
        pos: at(700.0),
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: egui::Modifiers::NONE,
    });
    h.run();
    let now = h.state().app.model().scene.camera.azimuth;
    // 100 pixels at 0.4 degrees per pixel, to the left.
    assert!(
        ((az - now).rem_euclid(360.0) - 40.0).abs() < 1e-6,
        "{az} -> {now}"
    );
}

/// A still frame refines in pieces over several UI frames (the UI draws between them), shows only
/// when complete, and is dropped for a new one when the settings change meanwhile: what ends on
/// screen is the latest settings' full frame.
#[test]
fn a_still_frame_refines_in_pieces_and_a_new_input_replaces_it() {
    let Some(mut h) = viewer(
        mspp::volume::synthetic::blobs_over_floor(48),
        (900.0, 640.0),
    ) else {
        return;
    };
    h.state_mut().app.model_mut().settings.slices = mspp::SliceCount::Fixed(400);
    h.step();
    assert!(
        h.state().app.refining(),
        "a 400-slice frame takes more than one UI frame"
    );
    h.step();
    h.state_mut().app.model_mut().scene.ambient = 0.6;
    let mut steps = 0;
    while h.state().app.refining() || steps == 0 {
        h.step();
        steps += 1;
        assert!(steps < 200, "the frame never completes");
    }
    h.run();
    let app = &h.state().app;
    let st = app.stats().unwrap();
    assert_eq!(st.slices, 400);
    assert!(st.gpu_ms.is_none(), "drawn in pieces");
    // The picture is the final settings' frame, as a renderer of its own draws it.
    let shown = app.picture().unwrap();
    let ctx = common::gpu().unwrap();
    let vol = app.volume();
    let mut r = mspp::Renderer::new(ctx, shown.width(), shown.height()).unwrap();
    r.set_volume(vol).unwrap();
    r.set_transfer_function(&app.model().tf);
    r.render(&app.model().scene, &app.model().settings).unwrap();
    assert_eq!(max_diff(&shown, &r.read_rgb8().unwrap()), 0);
}

/// Copies a fixture (file or folder) of tests/fixtures/formats into `dir`.
fn fixture_into(dir: &Path, name: &str) -> std::path::PathBuf {
    let from = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/formats")
        .join(name);
    let to = dir.join(name);
    if from.is_dir() {
        std::fs::create_dir_all(&to).unwrap();
        for e in std::fs::read_dir(&from).unwrap() {
            let e = e.unwrap().path();
            std::fs::copy(&e, to.join(e.file_name().unwrap())).unwrap();
        }
    } else {
        std::fs::copy(&from, &to).unwrap();
    }
    to
}

/// Issue 12 in the viewer: the browser lists volume files of every format and offers a folder
/// of DICOM files as a series; the series loads in the background and its facts are listed.
#[test]
fn the_browser_lists_formats_and_opens_a_dicom_folder_with_its_facts() {
    let dir = temp_dir("formats");
    fixture_into(&dir, "nrrd_i16_big_gzip.nrrd");
    fixture_into(&dir, "nii_f32.nii");
    fixture_into(&dir, "dcm_ct_oblique");
    std::fs::write(dir.join("notes.txt"), "not a volume").unwrap();
    let Some(mut h) = viewer(blobs(), (900.0, 1200.0)) else {
        return;
    };
    h.state_mut().app.browse(&dir);
    h.run();
    h.get_by_label("nrrd_i16_big_gzip.nrrd");
    h.get_by_label("nii_f32.nii");
    assert!(h.query_by_label("notes.txt").is_none());
    h.get_by_label("dcm_ct_oblique/").click();
    h.run();
    h.get_by_label("open this folder as a DICOM series").click();
    h.run();
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    // Shown as a radiologist expects: index axes toward the patient's left, superior, anterior.
    let v = h.state().app.volume();
    assert_eq!((v.dims, v.meta.format.as_str()), ([11, 7, 9], "DICOM"));
    let an = mspp::volume::orient::Anatomy::of(&v.meta).unwrap();
    assert_eq!(an.code(), "LSA");
    h.get_by_label("volume: fixture CT 11x7x9").click();
    h.run();
    h.get_by_label("Hounsfield");
    h.get_by_label("slope 1, intercept -1024");
}

/// A dropped folder opens as a DICOM series; a dropped NRRD opens as NRRD.
#[test]
fn a_dropped_folder_opens_as_a_series() {
    let dir = temp_dir("drop-folder");
    let series = fixture_into(&dir, "dcm_ct_rle");
    let nrrd = fixture_into(&dir, "nrrd_u32_bzip2.nrrd");
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    // The DICOM series is shown as a radiologist expects (its axes to L, S, A); the NRRD says no
    // patient space and keeps its index axes.
    for (path, format, dims) in [(series, "DICOM", [11, 7, 9]), (nrrd, "NRRD", [11, 9, 7])] {
        h.input_mut().dropped_files.push(Arc::new(Dropped(path)));
        h.run();
        wait_for(&mut h, "the loader", |v| !v.app.loading());
        assert_eq!(h.state().app.volume().meta.format, format);
        assert_eq!(h.state().app.volume().dims, dims);
    }
}

/// The cut in the viewer (issue 20): shown, its crop face dragged in the 3D view (a preview
/// while dragging, then the full frame), a plane added, flipped, aligned with the view, moved by
/// its slider, turned by its handle and removed; the cut saved beside the TF and loaded back.
#[test]
fn the_cut_is_dragged_in_the_view_and_edited_in_the_panel() {
    let Some(mut h) = viewer(blobs(), (1000.0, 1100.0)) else {
        return;
    };
    let before = h.state().app.picture().unwrap();
    h.get_by_label("cut").click();
    h.run();
    h.get_by_label("show the cut and drag its handles in the view")
        .click();
    h.run();
    assert!(h.state().app.model().show_cut);
    let at = |h: &Harness<'static, Viewer>, name: &str| {
        h.state()
            .app
            .cut_handles()
            .into_iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("no handle '{name}'"))
            .1
    };
    // Drag the upper x face toward the lower one: the crop shrinks, a preview draws meanwhile.
    let (hi, lo) = (at(&h, "upper x face"), at(&h, "lower x face"));
    let to = hi + (lo - hi) * 0.5;
    h.drag_at(hi);
    h.run();
    h.hover_at(hi + (to - hi) * 0.5);
    h.run();
    assert!(
        h.state().app.interacting(),
        "a handle drag draws the preview"
    );
    h.drop_at(to);
    h.run();
    wait_for(&mut h, "the full-quality frame", |v| !v.app.interacting());
    let crop = h.state().app.model().scene.cut.crop;
    assert!(crop[1] < 0.8 && crop[1] > 0.2, "x now ends at {}", crop[1]);
    assert_eq!(
        h.state().app.model().scene.camera,
        mspp::Camera::default(),
        "a handle drag does not orbit"
    );
    let cropped = h.state().app.picture().unwrap();
    assert!(max_diff(&before, &cropped) > 10, "the crop must show");
    // A plane: added facing the view, flipped, moved, turned, removed.
    h.get_by_label("add plane").click();
    h.run();
    let n0 = h.state().app.model().scene.cut.planes()[0].normal;
    h.get_by_label("flip").click();
    h.run();
    let n1 = h.state().app.model().scene.cut.planes()[0].normal;
    assert_eq!(n1, n0.map(|v| -v), "flip turns the normal round");
    h.get_by_label("align with view").click();
    h.run();
    assert_eq!(h.state().app.model().scene.cut.planes()[0].normal, n0);
    let offset = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "offset")
        .rect();
    drag(
        &mut h,
        egui::pos2(offset.center().x, offset.center().y),
        egui::pos2(offset.right() - 2.0, offset.center().y),
        2,
    );
    let p = h.state().app.model().scene.cut.planes()[0];
    assert!(
        p.point != [0.5; 3],
        "the slider moves the plane along its normal"
    );
    let tip = at(&h, "plane 1 normal");
    drag(&mut h, tip, tip + egui::vec2(60.0, -30.0), 3);
    assert_ne!(
        h.state().app.model().scene.cut.planes()[0].normal,
        p.normal,
        "dragging the normal's tip turns the plane"
    );
    wait_for(&mut h, "the full-quality frame", |v| !v.app.interacting());
    let planed = h.state().app.picture().unwrap();
    assert!(max_diff(&cropped, &planed) > 10, "the plane must show");
    // Saved beside the TF, and loaded back after a reset.
    let dir = temp_dir("cut");
    let file = dir.join("tf-and-cut.json");
    let saved = h.state().app.model().scene.cut;
    h.get_by_label("TF file").click();
    h.run();
    h.get_by_label("TF file").type_text(file.to_str().unwrap());
    h.run();
    h.get_by_label("save TF").click();
    h.run();
    h.get_by_label("reset cut").click();
    h.run();
    assert!(h.state().app.model().scene.cut.is_whole());
    h.get_by_label("load TF").click();
    h.run();
    assert_eq!(
        h.state().app.model().scene.cut,
        saved,
        "{}",
        h.state().app.status()
    );
    h.get_by_label("remove").click();
    h.run();
    assert!(h.state().app.model().scene.cut.planes().is_empty());
}

/// Saved in the viewer, a session renders the viewer's 3D picture from the command line (within
/// one level: the same renderer on the same device, so in fact equal); opened again it puts
/// back what was changed since; a bad session file leaves the state as it was and says why.
#[test]
fn a_session_saved_in_the_viewer_renders_its_picture_and_opens_again() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    {
        let m = h.state_mut().app.model_mut();
        m.settings.slices = mspp::SliceCount::Fixed(96);
        m.settings.method = Method::HalfAngle;
        m.scene.shading = 0.4;
        m.orbit_camera(40.0, -25.0);
    }
    h.run();
    wait_for(&mut h, "the full frame", |v| !v.app.refining());
    let dir = temp_dir("session");
    let file = dir.join("s.json");
    h.get_by_label("session").click();
    h.run();
    h.get_by_label("session").type_text(file.to_str().unwrap());
    h.run();
    h.get_by_label("save session").click();
    h.run();
    assert_eq!(
        h.state().app.status(),
        format!("saved session {}", file.display())
    );
    let shown = h.state().app.picture().unwrap();
    let out = dir.join("cli.png");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_mspp"))
        .args(["render", "--session", file.to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    common::assert_shows_something(&shown);
    let cli = image::open(&out).unwrap().to_rgb8();
    assert_eq!(cli.dimensions(), shown.dimensions());
    assert!(max_diff(&shown, &cli) <= 1, "{}", max_diff(&shown, &cli));

    let saved = h.state().app.model().clone();
    h.state_mut().app.model_mut().orbit_camera(-80.0, 10.0);
    h.state_mut().app.model_mut().scene.shading = 0.0;
    h.get_by_label("open session").click();
    h.run();
    assert_eq!(h.state().app.model().scene, saved.scene);
    assert_eq!(h.state().app.model().settings, saved.settings);

    // The layout, the slice views' window and the crosshair go with the session too.
    h.get_by_label("quad").click();
    h.run();
    {
        let sl = h.state_mut().app.slices_mut();
        sl.crosshair = [3, 20, 7];
        sl.window = mspp::volume::orient::Window::new(0.1, 0.6).unwrap();
    }
    h.get_by_label("save session").click();
    h.run();
    h.get_by_label("3d").click();
    h.state_mut().app.slices_mut().crosshair = [1, 1, 1];
    h.run();
    h.get_by_label("open session").click();
    h.run();
    let sl = h.state().app.slices();
    assert_eq!(sl.layout.name(), "quad");
    assert_eq!(sl.crosshair, [3, 20, 7]);
    assert_eq!((sl.window.lo, sl.window.hi), (0.1, 0.6));

    std::fs::write(&file, "{\"mspp_session\": 9}").unwrap();
    h.state_mut().app.model_mut().scene.ambient = 0.7;
    h.get_by_label("open session").click();
    h.run();
    let status = h.state().app.status().to_string();
    assert!(status.contains("session version 9"), "{status}");
    assert_eq!(h.state().app.model().scene.ambient, 0.7);

    // A session of another volume file, changed since: it loads in the background, the check
    // fails, the blobs and the state stay.
    let raw = dir.join("cube_4x4x4_uint8.raw");
    std::fs::write(&raw, vec![200u8; 64]).unwrap();
    let other = dir.join("other.json");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_mspp"))
        .args([
            "render",
            raw.to_str().unwrap(),
            "--size",
            "8x8",
            "--save-session",
        ])
        .arg(&other)
        .arg("--out")
        .arg(dir.join("other.png"))
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::write(&raw, vec![100u8; 64]).unwrap();
    h.state_mut().app.open_session(&other);
    h.run();
    wait_for(&mut h, "the session's volume", |v| !v.app.loading());
    let status = h.state().app.status().to_string();
    assert!(
        status.contains("changed since the session was saved"),
        "{status}"
    );
    assert_eq!(h.state().app.volume().name, "blobs");
    assert_eq!(h.state().app.model().scene.ambient, 0.7);
}

fn press(
    h: &Harness<'static, Viewer>,
    pos: egui::Pos2,
    button: egui::PointerButton,
    pressed: bool,
) {
    h.event(egui::Event::PointerButton {
        pos,
        button,
        pressed,
        modifiers: Default::default(),
    });
}

/// The layouts: 3D alone, 2x2 with the three slice views, one slice view large; each slice
/// view shows a picture of its plane, and the 3D view is where the layout puts it.
#[test]
fn layouts_place_the_3d_view_and_the_slice_views() {
    let Some(mut h) = viewer(blobs(), (1000.0, 700.0)) else {
        return;
    };
    let count = |h: &Harness<'static, Viewer>| h.state().app.pictures().len();
    assert_eq!(count(&h), 1);
    for (button, layout, pictures, slices) in [
        ("quad", "quad", 4, vec![0, 1, 2]),
        ("axial", "axial", 1, vec![0]),
        ("sagittal", "sagittal", 1, vec![2]),
        ("3d", "3d", 1, vec![]),
    ] {
        h.get_by_label(button).click();
        h.run();
        wait_for(&mut h, "the full frame", |v| !v.app.refining());
        let app = &h.state().app;
        assert_eq!(app.slices().layout.name(), layout);
        assert_eq!(count(&h), pictures, "{layout}");
        for k in 0..3 {
            assert_eq!(
                app.slice_rect(k).is_some(),
                slices.contains(&k),
                "{layout} view {k}"
            );
        }
        for &k in &slices {
            let img = app.slice_picture(k).unwrap().unwrap();
            let (lo, hi) = img
                .pixels()
                .fold((255, 0), |(a, b), p| (a.min(p[0]), b.max(p[0])));
            assert!(
                hi > lo + 50,
                "{layout} view {k} shows its plane: {lo}..{hi}"
            );
            // At the voxels' physical aspect (the blobs' voxels are cubes).
            let r = app.slice_rect(k).unwrap();
            let layout = mspp::volume::orient::SliceLayout::of(
                mspp::app::slices::VIEW_AXES[k],
                app.volume(),
            );
            let (w, hh) = layout.size();
            let want = w as f32 / hh as f32;
            assert!((r.width() / r.height() - want).abs() < 0.02, "{layout:?}");
        }
    }
}

/// A click in one slice view moves the crosshair; the other views follow (their slices change),
/// the wheel steps the clicked view's slice, and a right-drag changes the window.
#[test]
fn the_crosshair_links_the_views_and_a_right_drag_windows() {
    let Some(mut h) = viewer(blobs(), (1000.0, 700.0)) else {
        return;
    };
    h.get_by_label("quad").click();
    h.run();
    let before: Vec<_> = (0..3)
        .map(|k| h.state().app.slice_picture(k).unwrap().unwrap())
        .collect();
    let start = h.state().app.slices().crosshair;
    // Click three quarters across and a quarter down the axial view.
    let r = h.state().app.slice_rect(0).unwrap();
    let at = r.min + egui::vec2(0.75 * r.width(), 0.25 * r.height());
    h.hover_at(at);
    h.run();
    press(&h, at, egui::PointerButton::Primary, true);
    h.run();
    press(&h, at, egui::PointerButton::Primary, false);
    h.run();
    let app = &h.state().app;
    let layout =
        mspp::volume::orient::SliceLayout::of(mspp::app::slices::VIEW_AXES[0], app.volume());
    let (w, hh) = layout.size();
    let want = layout.voxel(
        start[layout.normal],
        (0.75 * w as f32) as u32,
        (0.25 * hh as f32) as u32,
    );
    let now = app.slices().crosshair;
    assert_eq!(now, want, "from {start:?}");
    assert_eq!(
        now[layout.normal], start[layout.normal],
        "the clicked view keeps its slice"
    );
    let after: Vec<_> = (0..3)
        .map(|k| app.slice_picture(k).unwrap().unwrap())
        .collect();
    assert_eq!(
        max_diff_grey(&before[0], &after[0]),
        0,
        "the axial slice stays"
    );
    assert!(
        max_diff_grey(&before[1], &after[1]) > 20,
        "the coronal view follows"
    );
    assert!(
        max_diff_grey(&before[2], &after[2]) > 20,
        "the sagittal view follows"
    );

    // The wheel over the axial view: the next slice.
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Line,
        delta: egui::vec2(0.0, 1.0),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
        modifiers: Default::default(),
    });
    h.run();
    assert_eq!(
        h.state().app.slices().crosshair[layout.normal],
        start[layout.normal] + 1
    );

    // A right-drag to the right and up: a wider window, a higher level; the picture changes.
    let win = h.state().app.slices().window;
    let shown = h.state().app.slice_picture(0).unwrap().unwrap();
    let from = r.center();
    h.hover_at(from);
    h.run();
    press(&h, from, egui::PointerButton::Secondary, true);
    h.run();
    for k in 1..=8 {
        h.hover_at(from + egui::vec2(10.0 * k as f32, -8.0 * k as f32));
        h.run();
    }
    press(
        &h,
        from + egui::vec2(80.0, -64.0),
        egui::PointerButton::Secondary,
        false,
    );
    h.run();
    let now = h.state().app.slices().window;
    assert!(now.width() > win.width() * 1.2, "{win:?} -> {now:?}");
    assert!(now.level() > win.level(), "{win:?} -> {now:?}");
    assert_eq!(
        h.state().app.slices().crosshair[layout.normal],
        start[layout.normal] + 1
    );
    let windowed = h.state().app.slice_picture(0).unwrap().unwrap();
    assert!(max_diff_grey(&shown, &windowed) > 10);
}

fn max_diff_grey(a: &image::GrayImage, b: &image::GrayImage) -> u8 {
    assert_eq!(a.dimensions(), b.dimensions());
    a.pixels()
        .zip(b.pixels())
        .map(|(p, q)| p[0].abs_diff(q[0]))
        .max()
        .unwrap_or(0)
}

/// The crop box shows in the slice views, and its edge dragged there moves that crop face; the
/// named views turn the camera to look along the axes.
#[test]
fn the_crop_is_dragged_in_a_slice_and_named_views_turn_the_camera() {
    let Some(mut h) = viewer(blobs(), (1000.0, 700.0)) else {
        return;
    };
    h.get_by_label("axial").click();
    h.state_mut().app.model_mut().scene.cut.crop = [0.2, 0.8, 0.0, 1.0, 0.0, 1.0];
    h.run();
    let r = h.state().app.slice_rect(0).unwrap();
    // Blobs have no patient orientation: the axial view is the z plane, +x right, +y up.
    let from = egui::pos2(r.min.x + 0.2 * r.width(), r.center().y);
    let to = from + egui::vec2(0.1 * r.width(), 0.0);
    drag(&mut h, from, to, 5);
    let crop = h.state().app.model().scene.cut.crop;
    assert!((crop[0] - 0.3).abs() < 0.02, "{crop:?}");
    assert_eq!(crop[1], 0.8);
    // The crosshair stayed where it was: the drag took the crop's edge.
    assert_eq!(
        h.state().app.slices().crosshair,
        [12, 12, 12].map(|v: u32| v.min(23))
    );
    // A clip plane across y shows as a line; dragged down a tenth of the view (+y is up), it
    // moves a tenth along -y.
    let plane = mspp::model::cut::ClipPlane::new([0.3, 0.5, 0.5], [0.0, 1.0, 0.0]).unwrap();
    h.state_mut().app.model_mut().scene.cut.push(plane).unwrap();
    h.run();
    let from = egui::pos2(r.center().x + 0.15 * r.width(), r.min.y + 0.5 * r.height());
    drag(&mut h, from, from + egui::vec2(0.0, 0.1 * r.height()), 5);
    let p = h.state().app.model().scene.cut.planes()[0];
    assert!((p.point[1] - 0.4).abs() < 0.02, "{p:?}");
    assert_eq!(p.normal, [0.0, 1.0, 0.0]);

    h.get_by_label("3d").click();
    h.run();
    for (name, az, el) in [("+X", 90.0, 0.0), ("-Y", 0.0, -89.9), ("-Z", 180.0, 0.0)] {
        h.get_by_label(name).click();
        h.run();
        let c = h.state().app.model().scene.camera;
        assert_eq!((c.azimuth, c.elevation), (az, el), "{name}");
    }
}

/// "record turntable" writes the 3D view's turntable in the background (the window keeps
/// drawing; progress shown) to a GIF of the view's size; a long one is cancelled and says
/// how far it got.
#[test]
fn a_turntable_records_in_the_background_and_cancels() {
    let Some(mut h) = viewer(blobs(), (900.0, 640.0)) else {
        return;
    };
    h.state_mut().app.model_mut().settings.slices = mspp::SliceCount::Fixed(32);
    h.run();
    let dir = temp_dir("movie");
    let gif = dir.join("turn.gif");
    h.get_by_label("movie").click();
    h.run();
    h.get_by_label("movie").type_text(gif.to_str().unwrap());
    h.run();
    h.get_by_label("record turntable").click();
    h.run();
    assert!(h.state().app.recording().is_some());
    wait_for(&mut h, "the recording", |v| v.app.recording().is_none());
    assert_eq!(
        h.state().app.status(),
        format!("wrote 60 frames to {}", gif.display())
    );
    use image::AnimationDecoder;
    let frames = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap()
    .into_frames()
    .collect_frames()
    .unwrap();
    assert_eq!(frames.len(), 60);
    let shown = h.state().app.picture().unwrap();
    assert_eq!(frames[0].buffer().dimensions(), shown.dimensions());

    let long = mspp::movie::Turntable {
        orbit: mspp::movie::Orbit::Camera,
        frames: 5000,
        degrees: 360.0,
        fps: 30,
    };
    h.state_mut().app.record_turntable(&dir.join("long"), long);
    h.run();
    h.get_by_label("cancel recording").click();
    h.run();
    wait_for(&mut h, "the cancel", |v| v.app.recording().is_none());
    let status = h.state().app.status().to_string();
    assert!(status.starts_with("cancelled after "), "{status}");
    assert!(status.contains("of 5000 frames"), "{status}");
}

/// A label layer over `blobs()` (24^3, no patient coordinates: placed index to index): labels 1,
/// 2, 3 in three slabs along x, and its Slicer colour table naming them. The text `--layer`
/// takes.
fn label_layer(dir: &Path) -> String {
    let n = 24;
    let mut bytes =
        format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: {n} {n} {n}\nencoding: raw\n\n")
            .into_bytes();
    for _z in 0..n {
        for _y in 0..n {
            for x in 0..n {
                bytes.push(match x {
                    0..8 => 1,
                    8..16 => 2,
                    _ => 3,
                });
            }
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

fn gpu_label_shown(app: &App, value: i64) -> bool {
    match &app.gpu_layers()[0].content {
        mspp::model::layers::Content::Labels { table, .. } => table.get(value).unwrap().shown,
        _ => panic!("a label layer"),
    }
}

/// The layers panel: a layer typed in is added and drawn; its shown box hides it (the picture
/// as without it), its opacity slider sets the GPU's opacity, and the label search finds
/// labels by name, whose shown box hides that label on the GPU.
#[test]
fn the_layers_panel_adds_hides_fades_and_finds_labels() {
    let dir = temp_dir("layers-panel");
    let text = label_layer(&dir);
    let Some(mut h) = viewer(blobs(), (900.0, 1400.0)) else {
        return;
    };
    let plain = h.state().app.picture().unwrap();
    h.get_by_label("layer file").click();
    h.run();
    h.get_by_label("layer file").type_text(&text);
    h.run();
    h.get_by_label("add layer").click();
    h.run();
    let status = h.state().app.status().to_string();
    assert!(status.starts_with("added layer labels.nrrd"), "{status}");
    assert_eq!(h.state().app.gpu_layers().len(), 1);
    let with = h.state().app.picture().unwrap();
    assert!(max_diff(&plain, &with) > 10, "the layer changed nothing");
    // Hidden: the picture as without it.
    h.get_by_label("shown").click();
    h.run();
    assert!(!h.state().app.gpu_layers()[0].spec.shown);
    let hidden = h.state().app.picture().unwrap();
    assert!(max_diff(&plain, &hidden) <= 2, "a hidden layer still shows");
    h.get_by_label("shown").click();
    h.run();
    // The opacity slider: dragged to its left end.
    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "opacity")
        .rect();
    let y = rect.center().y;
    drag(
        &mut h,
        egui::pos2(rect.right() - 2.0, y),
        egui::pos2(rect.left() - 20.0, y),
        3,
    );
    let op = h.state().app.gpu_layers()[0].spec.opacity;
    assert!(op < 0.05, "opacity {op} after the drag");
    h.state_mut().app.set_layer_opacity(0, 1.0);
    // The search: hippocampus finds both, not the amygdala.
    h.get_by_label("find label").click();
    h.run();
    h.get_by_label("find label").type_text("hippocampus");
    h.run();
    h.get_by_label_contains("2 of 3 labels match");
    h.get_by_label("1 Hippocampus_L");
    h.get_by_label("2 Hippocampus_R");
    assert!(h.query_by_label("3 Amygdala_L").is_none());
    h.get_by_label("1 Hippocampus_L").click();
    h.run();
    wait_for(&mut h, "the label upload", |v| {
        !v.app.layer_upload_pending()
    });
    assert!(!gpu_label_shown(&h.state().app, 1));
    assert!(gpu_label_shown(&h.state().app, 2));
    h.get_by_label("show only these").click();
    h.run();
    wait_for(&mut h, "the label upload", |v| {
        !v.app.layer_upload_pending()
    });
    let app = &h.state().app;
    assert!(gpu_label_shown(app, 1) && gpu_label_shown(app, 2) && !gpu_label_shown(app, 3));
    // Left uncut: the GPU's layer is no longer cut (the frame then slices the whole box).
    h.get_by_label("drawn uncut").click();
    h.run();
    assert!(!h.state().app.gpu_layers()[0].spec.cut);
    // Remove.
    h.get_by_label("remove").click();
    h.run();
    assert!(h.state().app.gpu_layers().is_empty());
}

/// At most three layers: the fourth is refused in the status line. A file dropped with Shift
/// held adds a layer; a new volume drops the layers placed on the old one, and says so.
#[test]
fn a_fourth_layer_is_refused_and_a_new_volume_drops_them() {
    let dir = temp_dir("layers-max");
    let text = label_layer(&dir);
    let Some(mut h) = viewer(blobs(), (900.0, 900.0)) else {
        return;
    };
    for _ in 0..2 {
        h.state_mut().app.add_layer(&text);
    }
    // Shift held over the drop: a layer, not the volume.
    let file = dir.join("labels.nrrd");
    h.input_mut()
        .events
        .push(egui::Event::ModifiersChanged(egui::Modifiers::SHIFT));
    h.input_mut().dropped_files.push(Arc::new(Dropped(file)));
    h.run();
    h.input_mut()
        .events
        .push(egui::Event::ModifiersChanged(egui::Modifiers::NONE));
    assert_eq!(h.state().app.gpu_layers().len(), 3);
    assert_eq!(h.state().app.volume().name, "blobs");
    h.state_mut().app.add_layer(&text);
    let status = h.state().app.status().to_string();
    assert!(status.contains("at most 3 layers"), "{status}");
    assert_eq!(h.state().app.layers().len(), 3);
    let bad = dir.join("none.nrrd");
    h.state_mut().app.add_layer(bad.to_str().unwrap());
    assert!(h.state().app.status().starts_with("error: layer"));
    let p = sphere_file(&dir, "next_16x16x16_uint8.raw");
    h.state_mut().app.open(&p);
    h.run();
    wait_for(&mut h, "the loader", |v| !v.app.loading());
    let status = h.state().app.status().to_string();
    assert!(status.contains("3 layer(s) were dropped"), "{status}");
    assert!(h.state().app.layers().is_empty() && h.state().app.gpu_layers().is_empty());
}
