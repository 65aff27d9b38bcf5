//! The light-volume method (issue 31): its light on a grid that follows the light, built on the
//! GPU and kept while only the camera moves; its eyes, view-aligned slices or a ray a pixel,
//! reading it. Held to the
//! ground truth beside half-angle at the same slices, through a cut and a layer, and shown to
//! rebuild exactly when what its light depends on changes; soft shadows converge past
//! half-angle's plateau.

mod common;

use common::*;
use image::RgbImage;
use mspp::metrics::{max_diff, psnr};
use mspp::model::cut::{ClipPlane, Cut};
use mspp::model::layers::{Layer, LayerSpec};
use mspp::model::scene::Camera;
use mspp::model::settings::LightVolumeEye;
use mspp::movie::{record, Frames, Orbit, Turntable};
use mspp::reference::{render_layers, Fineness, Job};
use mspp::{Method, RenderSettings, Scene, SliceCount, TransferFunction, Volume};

fn settings(method: Method) -> RenderSettings {
    RenderSettings {
        method,
        slices: SliceCount::Fixed(256),
        ..RenderSettings::default()
    }
}

/// The light volume's ray-cast eye (its default).
fn rays() -> RenderSettings {
    RenderSettings {
        light_volume_eye: LightVolumeEye::Rays,
        ..settings(Method::LightVolume)
    }
}

/// The light volume's view-aligned slices.
fn slices() -> RenderSettings {
    RenderSettings {
        light_volume_eye: LightVolumeEye::Slices,
        ..settings(Method::LightVolume)
    }
}

fn picture(
    ctx: &mspp::gpu::GpuContext,
    vol: &Volume,
    tf: &TransferFunction,
    layers: &[Layer],
    scene: &Scene,
    method: Method,
) -> RgbImage {
    render_with_layers(ctx, vol, tf, layers, scene, &settings(method))
}

fn truth(vol: &Volume, tf: &TransferFunction, layers: &[Layer], scene: &Scene) -> RgbImage {
    let scene = scene.check().unwrap();
    render_layers(
        vol,
        tf,
        layers,
        &scene,
        SIZE,
        Fineness::default(),
        &Job::default(),
    )
    .unwrap()
    .to_rgb8()
}

/// Against the truth, hard shadows at least as close as half-angle's at the same eye samples
/// (256 slices; the bar), on the MRI head, the blobs, the blobs cut by a crop and an
/// oblique plane (the light's march counts only its part inside the cut) and the MRI under a
/// scalar layer of itself (one sum in the light).
#[test]
fn hard_shadows_are_as_close_to_the_truth_as_half_angle() {
    let Some(ctx) = gpu() else { return };
    let (mri, blobs) = (small_mri(), blobs());
    let cut = Cut::new(
        [0.0, 0.7, 0.0, 1.0, 0.1, 1.0],
        &[ClipPlane::new([0.5, 0.5, 0.5], [1.0, 0.5, -0.3]).unwrap()],
    )
    .unwrap();
    let mri_tf = TransferFunction::default_for(mri.modality);
    let blobs_tf = TransferFunction::default_for(blobs.modality);
    let layer = Layer::from_scalar(
        &mri,
        &LayerSpec::new("itself"),
        mri.clone(),
        TransferFunction::preset("wash").unwrap(),
    )
    .unwrap();
    let cases: Vec<(&str, &Volume, &TransferFunction, Vec<Layer>, Scene)> = vec![
        ("mri", &mri, &mri_tf, vec![], Scene::default()),
        ("blobs", &blobs, &blobs_tf, vec![], Scene::default()),
        (
            "blobs cut",
            &blobs,
            &blobs_tf,
            vec![],
            Scene {
                cut,
                ..Scene::default()
            },
        ),
        ("mri + layer", &mri, &mri_tf, vec![layer], Scene::default()),
    ];
    for (what, vol, tf, layers, scene) in cases {
        let t = truth(vol, tf, &layers, &scene);
        let lv = render_with_layers(&ctx, vol, tf, &layers, &scene, &slices());
        let ha = picture(&ctx, vol, tf, &layers, &scene, Method::HalfAngle);
        let ray = render_with_layers(&ctx, vol, tf, &layers, &scene, &rays());
        assert_shows_something(&lv);
        let (p_lv, p_ha, p_ray) = (psnr(&lv, &t), psnr(&ha, &t), psnr(&ray, &t));
        eprintln!("{what}: light volume {p_lv:.2} dB (rays {p_ray:.2}), half-angle {p_ha:.2} dB");
        for (eye, p) in [("slices", p_lv), ("rays", p_ray)] {
            assert!(p >= SHADOW_MIN_PSNR, "{what}, {eye}: {p:.2} dB");
            assert!(
                p >= p_ha - LIGHT_VOLUME_SLACK_DB,
                "{what}, {eye}: light volume {p:.2} dB, half-angle {p_ha:.2} dB"
            );
        }
        // Shadows are drawn: the unshadowed picture is far from it.
        let flat = Scene {
            shadows: false,
            ..scene
        };
        let unlit = picture(&ctx, vol, tf, &layers, &flat, Method::LightVolume);
        assert!(max_diff(&unlit, &lv) > 20, "{what}: no shadow drawn");
    }
}

/// The bar is "at least as close as half-angle". Measured on lavapipe at 256 slices the
/// light volume leads on every scene above by 4.9-7.6 dB (MRI 64.2 against 57.2, blobs 41.1
/// against 35.9, cut blobs 50.1 against 43.7, MRI with a layer 64.2 against 56.6); the slack is a
/// tenth of a dB, so a grid one texel a voxel (57.1 on the MRI) already fails.
const LIGHT_VOLUME_SLACK_DB: f64 = 0.1;

/// A layer marked uncut (`cut=off`) where nothing is cut is one like any other: it casts its
/// shadow in the light volume as in the eye (the same picture as the layer marked cut).
#[test]
fn an_uncut_layer_without_a_cut_casts_its_shadow() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    let layer = |cut: bool| {
        let spec = LayerSpec {
            cut,
            ..LayerSpec::new("itself")
        };
        let wash = TransferFunction::preset("wash").unwrap();
        Layer::from_scalar(&vol, &spec, vol.clone(), wash).unwrap()
    };
    let scene = Scene::default();
    let cut = picture(&ctx, &vol, &tf, &[layer(true)], &scene, Method::LightVolume);
    let uncut = picture(
        &ctx,
        &vol,
        &tf,
        &[layer(false)],
        &scene,
        Method::LightVolume,
    );
    assert_eq!(max_diff(&cut, &uncut), 0, "an uncut layer's shadow is lost");
}

/// A frame whose camera alone moved reads the kept light (no build) and draws what a fresh
/// renderer draws there, bit for bit; a new light, TF, cut or layer builds it again.
#[test]
fn the_light_is_kept_while_only_the_camera_moves() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    let s = settings(Method::LightVolume);
    let mut r = renderer(&ctx, &vol, &tf, SIZE);
    let scene = Scene::default();
    let first = r.render(&scene, &s).unwrap();
    assert!(first.light_built && first.light_volume.is_some());
    assert!(first
        .buffers
        .iter()
        .any(|(what, b)| what == "light volume" && *b > 0));
    let moved = Scene {
        camera: Camera {
            azimuth: 75.0,
            elevation: -10.0,
            ..Camera::default()
        },
        ..scene
    };
    let again = r.render(&moved, &s).unwrap();
    assert!(!again.light_built, "a camera-only frame rebuilt the light");
    let kept = r.read_rgb8().unwrap();
    let mut fresh = renderer(&ctx, &vol, &tf, SIZE);
    assert!(fresh.render(&moved, &s).unwrap().light_built);
    assert!(
        kept == fresh.read_rgb8().unwrap(),
        "the kept light differs from a fresh one"
    );
    // A coarser grid asked for (the viewer's preview while dragging) is served by the finer
    // light kept; a new light then builds the coarse one, which a still frame's finer ask
    // replaces.
    let coarse = RenderSettings {
        light_volume_res: Some(24),
        ..s
    };
    let preview = r.render(&moved, &coarse).unwrap();
    assert!(!preview.light_built && preview.light_volume == first.light_volume);
    assert!(
        r.read_rgb8().unwrap() == kept,
        "the preview reads the kept light"
    );
    let mut dragged = moved;
    dragged.light.elevation -= 20.0;
    let preview = r.render(&dragged, &coarse).unwrap();
    assert!(preview.light_built && preview.light_volume.unwrap()[0] <= 24);
    let still = r.render(&dragged, &s).unwrap();
    assert!(still.light_built && still.light_volume == fresh_dims(&ctx, &vol, &tf, &dragged, &s));
    // What the light depends on: each builds it again.
    let mut lit = moved;
    lit.light.azimuth += 30.0;
    assert!(r.render(&lit, &s).unwrap().light_built, "a new light");
    assert!(!r.render(&lit, &s).unwrap().light_built);
    r.set_transfer_function(&TransferFunction::preset("gray").unwrap());
    assert!(r.render(&lit, &s).unwrap().light_built, "a new TF");
    let mut cut = lit;
    cut.cut = Cut::new([0.0, 1.0, 0.0, 0.6, 0.0, 1.0], &[]).unwrap();
    assert!(r.render(&cut, &s).unwrap().light_built, "a new cut");
    // Shadows off: no light volume, and none kept.
    let off = Scene {
        shadows: false,
        ..cut
    };
    let st = r.render(&off, &s).unwrap();
    assert!(!st.light_built && st.light_volume.is_none());
    assert!(!st.buffers.iter().any(|(what, _)| what == "light volume"));
}

/// A camera turntable builds the light once, a light turntable every frame (`mspp movie`).
#[test]
fn a_camera_turntable_builds_the_light_once() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    let dir = tmp_in("mspp-light-volume", "turntable");
    for (orbit, builds) in [(Orbit::Camera, 1), (Orbit::Light, 4)] {
        let mut r = renderer(&ctx, &vol, &tf, (48, 48));
        let frames = Frames {
            renderer: Some((&mut r, settings(Method::LightVolume))),
            volume: &vol,
            tf: &tf,
            layers: &[],
            size: (48, 48),
        };
        let t = Turntable {
            orbit,
            frames: 4,
            degrees: 360.0,
            fps: 10,
        };
        let written = record(frames, &Scene::default(), &t, &dir, &mut |_| true).unwrap();
        assert_eq!(written, 4);
        assert_eq!(r.light_builds(), builds, "{orbit:?}");
    }
}

/// A fresh renderer's light volume texels for `scene`.
fn fresh_dims(
    ctx: &mspp::gpu::GpuContext,
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    s: &RenderSettings,
) -> Option<[u32; 3]> {
    renderer(ctx, vol, tf, SIZE)
        .render(scene, s)
        .unwrap()
        .light_volume
}

/// Soft shadows: the light volume blurs across the light at one depth, so it keeps converging
/// where half-angle's blur along a tilted slice plateaus (the bar: above half-angle at
/// every spread, and at R 0.2 past its plateau by a margin).
#[test]
fn soft_shadows_are_closer_to_the_truth_than_half_angle() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    for r in [0.05, 0.2] {
        let scene = Scene {
            soft_shadows: r,
            ..Scene::default()
        };
        let t = truth(&vol, &tf, &[], &scene);
        let lv = render_with_layers(&ctx, &vol, &tf, &[], &scene, &slices());
        let ha = picture(&ctx, &vol, &tf, &[], &scene, Method::HalfAngle);
        let ray = render_with_layers(&ctx, &vol, &tf, &[], &scene, &rays());
        let (p_lv, p_ha, p_ray) = (psnr(&lv, &t), psnr(&ha, &t), psnr(&ray, &t));
        eprintln!("R {r}: light volume {p_lv:.2} dB (rays {p_ray:.2}), half-angle {p_ha:.2} dB");
        for (eye, p) in [("slices", p_lv), ("rays", p_ray)] {
            assert!(p >= SOFT_MIN_PSNR, "R {r}, {eye}: {p:.2} dB");
            assert!(p > p_ha, "R {r}, {eye}: {p:.2} dB, half-angle {p_ha:.2} dB");
        }
        // Hard shadows are another picture: the spread is drawn.
        let hard = picture(&ctx, &vol, &tf, &[], &Scene::default(), Method::LightVolume);
        assert!(max_diff(&hard, &lv) > 10, "R {r}: no spread drawn");
    }
}
