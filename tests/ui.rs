//! The viewer's controls driven through egui_kittest: the real `AppState` the window uses, and the
//! real `Renderer` where the picture matters.

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mspp::app::AppState;
use mspp::{Method, Renderer};

fn harness(app: AppState) -> Harness<'static, AppState> {
    Harness::builder()
        .with_size(egui::vec2(420.0, 1000.0))
        .build_ui_state(|ui, app: &mut AppState| app.controls(ui), app)
}

fn app() -> AppState {
    let vol = mspp::volume::synthetic::blobs_over_floor(24);
    AppState::new(&vol, 32, "test".into())
}

#[test]
fn choosing_a_method_changes_the_settings_and_the_picture() {
    let mut h = harness(app());
    h.run();
    h.state_mut().dirty = false;
    h.get_by_label("method").click();
    h.run();
    h.get_by_label("half-angle").click();
    h.run();
    assert_eq!(h.state().settings.method, Method::HalfAngle);
    assert!(h.state().dirty, "a new method must redraw");

    // Where it matters, the picture: the same scene before and after the change differs.
    let Ok(ctx) = mspp::gpu::GpuContext::headless(mspp::gpu::AdapterPreference::Cpu) else {
        assert!(std::env::var_os("CI").is_none(), "CI needs a GPU adapter");
        return;
    };
    let vol = mspp::volume::synthetic::blobs_over_floor(24);
    let mut r = Renderer::new(ctx, 64, 64).unwrap();
    r.set_volume(&vol).unwrap();
    let app = h.state();
    r.set_transfer_function(&app.tf);
    r.render(&app.scene, &app.frame_settings()).unwrap();
    let with_shadows = r.read_rgb8().unwrap();
    let mut s = app.settings;
    s.method = Method::ViewAligned;
    r.render(&app.scene, &s).unwrap();
    let without = r.read_rgb8().unwrap();
    assert!(
        mspp::metrics::max_diff(&with_shadows, &without) > 10,
        "shadows must show"
    );
}

#[test]
fn dragging_the_slices_per_pass_slider_raises_it() {
    let mut h = harness(app());
    h.run();
    let before = h.state().settings.spp;
    let rect = h
        .get_by_role_and_label(egui::accesskit::Role::Slider, "slices per pass")
        .rect();
    h.drag_at(egui::pos2(rect.left() + 2.0, rect.center().y));
    h.run();
    h.hover_at(egui::pos2(
        rect.left() + rect.width() * 0.5,
        rect.center().y,
    ));
    h.run();
    h.drop_at(egui::pos2(rect.right() - 2.0, rect.center().y));
    h.run();
    assert!(
        h.state().settings.spp > before,
        "spp {} after the drag",
        h.state().settings.spp
    );
    assert!(h.state().dirty);
}

#[test]
fn a_bad_file_shows_its_error_and_the_volume_stays() {
    let mut h = harness(app());
    h.run();
    h.get_by_label("file").click();
    h.run();
    h.get_by_label("file")
        .type_text("/nonexistent/head_8x8x8_uint8.raw");
    h.run();
    h.get_by_label("open").click();
    // A spinner shows while loading: step, since it never settles.
    h.run_steps(2);
    assert!(h.state().load_request.is_some());
    assert!(h.state_mut().load_blocking().is_none());
    h.run();
    assert!(
        h.state().status.starts_with("error: cannot read"),
        "{}",
        h.state().status
    );
    assert_eq!(h.state().volume_name, "blobs");
    // The error is on screen.
    h.get_by_label_contains("error: cannot read");
}

#[test]
fn a_good_file_loads_and_renders_and_unnamed_raw_files_ask_for_dims() {
    let dir = std::env::temp_dir().join(format!("mspp-ui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let vol = mspp::volume::synthetic::sphere(16);
    let bytes: Vec<u8> = vol.values.iter().map(|v| (v * 255.0) as u8).collect();
    let named = dir.join("ball_16x16x16_uint8.raw");
    std::fs::write(&named, &bytes).unwrap();
    let unnamed = dir.join("ball.raw");
    std::fs::write(&unnamed, &bytes).unwrap();

    let mut h = harness(app());
    h.run();
    h.state_mut().open(named.to_str().unwrap());
    let v = h.state_mut().load_blocking().expect("loads");
    assert_eq!(
        (h.state().volume_name.as_str(), v.dims),
        ("ball", [16, 16, 16])
    );

    // No dims in the name: the form asks, then loads.
    h.state_mut().open(unnamed.to_str().unwrap());
    h.run();
    assert!(h.state().raw_form.is_some() && h.state().load_request.is_none());
    h.get_by_label("dims").click();
    h.run();
    h.get_by_label("dims").type_text("16x16x16");
    h.run();
    h.get_by_label("load volume").click();
    h.run_steps(2);
    let v = h
        .state_mut()
        .load_blocking()
        .expect("loads with the form's dims");
    assert_eq!(v.dims, [16, 16, 16]);

    let Ok(ctx) = mspp::gpu::GpuContext::headless(mspp::gpu::AdapterPreference::Cpu) else {
        assert!(std::env::var_os("CI").is_none(), "CI needs a GPU adapter");
        return;
    };
    let mut r = Renderer::new(ctx, 48, 48).unwrap();
    r.set_volume(&v).unwrap();
    r.set_transfer_function(&mspp::TransferFunction::preset("gray").unwrap());
    r.render(&h.state().scene, &h.state().frame_settings())
        .unwrap();
    let img = r.read_rgb8().unwrap();
    assert!(
        img.as_raw().iter().any(|&x| x > 20),
        "the loaded sphere must show"
    );
}

#[test]
fn dragging_a_tf_point_edits_the_tf() {
    let mut h = harness(app());
    h.run();
    h.state_mut().tf_dirty = false;
    let before = h.state().tf.clone();
    // The editor is the painter below the TF combo box; its points sit on the alpha curve. Drag
    // the point at v = 0.5 (alpha 0.3) of the synthetic preset upward.
    let r = h.get_by_label("tf editor").rect().shrink(4.0);
    let p = egui::pos2(r.left() + 0.5 * r.width(), r.bottom() - 0.3 * r.height());
    h.drag_at(p);
    h.run();
    h.hover_at(p + egui::vec2(0.0, -20.0));
    h.run();
    h.drop_at(p + egui::vec2(0.0, -40.0));
    h.run();
    assert_ne!(h.state().tf, before, "the drag must move a point");
    assert!(h.state().tf_dirty);
    assert_eq!(h.state().tf_preset, "custom");
}

#[test]
fn the_file_browser_walks_folders_and_opens_a_raw_file() {
    let dir = std::env::temp_dir().join(format!("mspp-browse-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("inner")).unwrap();
    std::fs::write(dir.join("inner").join("cube_4x4x4_uint8.raw"), [9u8; 64]).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a volume").unwrap();
    let mut h = harness(app());
    h.state_mut().browser = Some(mspp::app::browser::Browser::new(&dir));
    h.run();
    assert!(
        h.query_by_label("notes.txt").is_none(),
        "only folders and .raw files are listed"
    );
    h.get_by_label("inner/").click();
    h.run();
    h.get_by_label("cube_4x4x4_uint8.raw").click();
    h.run_steps(2);
    assert!(h.state().browser.is_none());
    let v = h
        .state_mut()
        .load_blocking()
        .expect("opens the picked file");
    assert_eq!(v.dims, [4, 4, 4]);
}
