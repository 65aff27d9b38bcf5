//! What a frame records on the GPU against its plan: passes and draws, GPU timestamps where the
//! adapter has them, and views that share one volume upload.

mod common;

use common::*;
use mspp::metrics::max_diff;
use mspp::{Method, MsppVariant, RenderSettings, Scene, SliceCount, TransferFunction, View};

fn settings(method: Method, variant: MsppVariant, m: u32) -> RenderSettings {
    RenderSettings {
        method,
        variant,
        spp: m,
        slices: SliceCount::Fixed(45),
        ..Default::default()
    }
}

fn every_kind() -> Vec<RenderSettings> {
    let mut v = vec![
        settings(Method::ViewAligned, MsppVariant::Prefix, 1),
        settings(Method::HalfAngle, MsppVariant::Prefix, 1),
    ];
    for m in [1, 4, 7, 8, 16, 32] {
        v.push(settings(Method::Mspp, MsppVariant::Prefix, m));
        v.push(settings(Method::Mspp, MsppVariant::Paper, m));
        v.push(settings(Method::Floor, MsppVariant::Prefix, m));
    }
    v
}

#[test]
fn what_is_recorded_is_what_was_planned() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let mut r = renderer(&ctx, &vol, &tf, (64, 48));
    for shadows in [true, false] {
        let sc = Scene {
            shadows,
            ..Scene::default()
        };
        for s in every_kind() {
            let st = r.render(&sc, &s).unwrap();
            assert_recorded_as_planned(&st);
            let plan = r.view().plan().expect("a plan per frame");
            assert_eq!(st.passes, plan.pass_count());
            assert_eq!(st.fused, plan.shadow.is_some_and(|p| p.layout.shared()));
            // The attenuation readback reads where the plan says the final light is.
            assert_eq!(
                r.read_attenuation().unwrap().is_some(),
                shadows && s.method != Method::ViewAligned,
                "{s:?}"
            );
        }
    }
}

/// Where the adapter has timestamps, every frame of every method is timed: a frame whose last pass
/// is not stamped would read a stale or zero time, and timing must not silently switch off.
#[test]
fn gpu_timestamps_are_read_where_the_adapter_has_them() {
    let Some(ctx) = gpu() else { return };
    let has = ctx.caps.timestamps;
    if std::env::var_os("CI").is_some() {
        assert!(
            has,
            "lavapipe has timestamps; CI must time frames with them"
        );
    }
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let mut r = renderer(&ctx, &vol, &tf, (64, 48));
    assert_eq!(r.set_gpu_timing(true), has);
    for s in every_kind() {
        let st = r.render(&Scene::default(), &s).unwrap();
        match st.gpu_ms {
            Some(ms) => assert!(has && ms > 0.0 && ms < 60_000.0, "{s:?}: {ms} ms"),
            None => assert!(!has, "{s:?}: no GPU time where the adapter has timestamps"),
        }
    }
    // Nothing visible: the one clearing pass is timed too.
    r.set_volume(&mspp::volume::synthetic::zero(8)).unwrap();
    let st = r
        .render(
            &Scene::default(),
            &settings(Method::Mspp, MsppVariant::Prefix, 4),
        )
        .unwrap();
    assert_eq!((st.passes, st.gpu_ms.is_some()), (1, has));
    r.set_gpu_timing(false);
    assert!(r
        .render(&Scene::default(), &every_kind()[1])
        .unwrap()
        .gpu_ms
        .is_none());
}

/// A second view draws the same volume from the same upload: its own targets, the same picture
/// as the first view at the same settings, and nothing of the volume in its own bytes.
#[test]
fn views_share_one_volume_upload() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let mut r = renderer(&ctx, &vol, &tf, (64, 48));
    let mut second = View::new(r.shared(), 64, 48).unwrap();
    let sc = Scene::default();
    for s in every_kind() {
        r.render(&sc, &s).unwrap();
        let (shared, _) = r.parts();
        let st = second.render(shared, &sc, &s).unwrap();
        assert_recorded_as_planned(&st);
        let a = r.read_rgb8().unwrap();
        let b = second.read_rgb8(r.shared()).unwrap();
        assert_shows_something(&a);
        assert_eq!(max_diff(&a, &b), 0, "{s:?}: two views of one scene differ");
    }
    let shared: Vec<String> = r.shared().bytes().into_iter().map(|b| b.0).collect();
    assert_eq!(shared, ["volume texture", "transfer function"]);
    assert!(
        second
            .bytes(true)
            .iter()
            .all(|(what, _)| !what.contains("volume")),
        "a view holds no volume of its own: {:?}",
        second.bytes(true)
    );
    // A different method in the second view leaves the first view's picture alone.
    r.render(&sc, &every_kind()[1]).unwrap();
    let before = r.read_rgb8().unwrap();
    let (shared, _) = r.parts();
    second
        .render(
            shared,
            &sc,
            &settings(Method::ViewAligned, MsppVariant::Prefix, 1),
        )
        .unwrap();
    assert_eq!(max_diff(&before, &r.read_rgb8().unwrap()), 0);
}
