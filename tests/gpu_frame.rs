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
    assert_eq!(
        shared,
        [
            "volume texture",
            "transfer function",
            "pre-integration table"
        ]
    );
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

/// Slices cut from the visible bricks give the picture slices cut from one box around them give:
/// no crack or doubled seam between the pieces of a slice (a seam would blend a slice twice or not
/// at all along brick edges, many levels off). The data stays off the volume's faces here: where
/// it touches them, a pixel centre on a face's outline is a tie the rasteriser may break either
/// way for one long edge and for several collinear short ones (docs/design.md).
#[test]
fn brick_pieces_give_the_picture_of_whole_slices() {
    let Some(ctx) = gpu() else { return };
    let n = 40usize;
    let mut v = vec![0.0f32; n * n * n];
    for z in 1..n - 1 {
        for y in 1..n - 1 {
            for x in 1..n - 1 {
                let (fx, fy, fz) = (x as f32, y as f32, z as f32);
                v[x + n * (y + n * z)] =
                    0.5 + 0.4 * ((fx * 0.31).sin() * (fy * 0.23).cos() * (fz * 0.17).sin());
            }
        }
    }
    let vol = mspp::Volume::from_normalized("waves", [40, 40, 40], [1.0, 1.0, 1.2], v).unwrap();
    // Half the range visible: many bricks are empty, the rest touch each other.
    let tf = TransferFunction::new(vec![
        [0.0, 1.0, 0.8, 0.6, 0.0],
        [0.55, 1.0, 0.8, 0.6, 0.0],
        [0.9, 1.0, 0.9, 0.8, 0.5],
    ])
    .unwrap();
    let mut r = renderer(&ctx, &vol, &tf, (160, 120));
    for shadows in [true, false] {
        let sc = Scene {
            shadows,
            ..Scene::default()
        };
        for mut s in every_kind() {
            s.slices = SliceCount::Fixed(97);
            s.empty_space = mspp::EmptySpace::Bounds;
            r.render(&sc, &s).unwrap();
            let whole = r.read_rgb8().unwrap();
            assert_shows_something(&whole);
            s.empty_space = mspp::EmptySpace::Bricks;
            let st = r.render(&sc, &s).unwrap();
            let bricks = r.read_rgb8().unwrap();
            let d = max_diff(&whole, &bricks);
            assert!(
                d <= 1,
                "{s:?} shadows {shadows}: {d} levels between bricks and one box"
            );
            assert!(
                st.buffers.iter().any(|b| b.0 == "slice vertices"),
                "{:?}",
                st.buffers
            );
        }
    }
}

/// Early ray termination leaves out only what an opaque pixel can no longer show: within one
/// level of the full frame (plan::TERMINATE_ALPHA bounds it by a quarter level), on a scene that
/// turns opaque fast, for every method that composites front to back.
#[test]
fn early_termination_changes_no_picture_by_more_than_a_level() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    for tf in ["opaque", "synthetic"] {
        let tf = TransferFunction::preset(tf).unwrap();
        let mut r = renderer(&ctx, &vol, &tf, (96, 80));
        for shadows in [true, false] {
            let sc = Scene {
                shadows,
                ..Scene::default()
            };
            for mut s in every_kind() {
                s.slices = SliceCount::Fixed(120);
                s.terminate = false;
                r.render(&sc, &s).unwrap();
                let full = r.read_rgb8().unwrap();
                assert_shows_something(&full);
                s.terminate = true;
                let st = r.render(&sc, &s).unwrap();
                assert!(st.front_to_back);
                assert_recorded_as_planned(&st);
                let plan = r.view().plan().unwrap();
                assert_eq!(plan.terminate, s.method != Method::Floor, "{s:?}");
                let d = max_diff(&full, &r.read_rgb8().unwrap());
                assert!(d <= 1, "{s:?} shadows {shadows}: {d} levels");
            }
        }
    }
}

/// A frame drawn a few slices at a time (the viewer's refinement, which keeps the UI drawing
/// between pieces) is the frame drawn at once, to the bit; a newer frame makes it stale.
#[test]
fn a_frame_drawn_in_pieces_is_the_frame_drawn_at_once() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let mut r = renderer(&ctx, &vol, &tf, (64, 48));
    let sc = Scene::default();
    for mut s in every_kind() {
        s.slices = SliceCount::Fixed(70);
        r.render(&sc, &s).unwrap();
        let whole = r.read_rgb8().unwrap();
        let (shared, view) = r.parts();
        let mut f = view.begin(shared, &sc, &s).unwrap();
        let steps = f.plan().steps.len();
        let mut pieces = 0;
        let stats = loop {
            pieces += 1;
            if let Some(st) = view.advance(shared, &mut f, 8).unwrap() {
                break st;
            }
        };
        assert!(
            pieces >= 2 || steps <= 2,
            "{s:?}: {pieces} pieces of {steps} steps"
        );
        assert_recorded_as_planned(&stats);
        assert!(
            stats.gpu_ms.is_none(),
            "a frame in pieces has no one GPU time"
        );
        assert_eq!(max_diff(&whole, &r.read_rgb8().unwrap()), 0, "{s:?}");
    }
    let s = every_kind()[2];
    let (shared, view) = r.parts();
    let mut old = view.begin(shared, &sc, &s).unwrap();
    view.render(shared, &sc, &s).unwrap();
    assert!(
        view.advance(shared, &mut old, 8).is_err(),
        "a stale frame must not draw"
    );
}

/// Counted fragments are the slices' projected area: a view-aligned frame without shadows,
/// termination or bricks shades each slice polygon's pixels once, so the count is the sum of the
/// polygons' areas on screen, less at most the pixels their edges cross (a pixel is shaded when
/// its centre is inside), and more by the blocks a driver shades whole at edges: 2x2 quads on
/// GPUs, 4x4 blocks on llvmpipe (at most 16 pixels for each block an edge crosses: one per 4
/// pixels of its length, and a couple per corner).
#[test]
fn counted_fragments_are_the_slices_area_on_screen() {
    let Some(ctx) = gpu() else { return };
    let has = ctx
        .features
        .contains(wgpu::Features::PIPELINE_STATISTICS_QUERY);
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let (w, h) = (96u32, 72u32);
    let mut r = renderer(&ctx, &vol, &tf, (w, h));
    let sc = Scene {
        shadows: false,
        ..Scene::default()
    };
    let s = RenderSettings {
        method: Method::ViewAligned,
        slices: SliceCount::Fixed(24),
        terminate: false,
        empty_space: mspp::EmptySpace::Bounds,
        ..Default::default()
    };
    assert_eq!(r.set_fragment_counting(true), has);
    let st = r.render(&sc, &s).unwrap();
    let Some(counted) = st.fragments else {
        assert!(!has, "no count where the adapter counts");
        // What ran (counting is off, a frame draws without it) is only the first half.
        common::skipped_part(
            "the fragment count against the slices' area",
            "the adapter has no pipeline statistics queries",
        );
        return;
    };
    let m = sc.camera.clip_from_world(w as f64 / h as f64);
    let (mut area, mut perimeter, mut pieces) = (0.0, 0.0, 0.0);
    let stack = r.view().slice_stack();
    for i in 0..stack.count as usize {
        for p in stack.pieces(i) {
            let px: Vec<glam::DVec2> = p
                .iter()
                .map(|&v| {
                    let c = m * v.extend(1.0);
                    let ndc = c.truncate() / c.w;
                    glam::DVec2::new(
                        (ndc.x + 1.0) * 0.5 * w as f64,
                        (1.0 - ndc.y) * 0.5 * h as f64,
                    )
                })
                .collect();
            let n = px.len();
            pieces += 1.0;
            area += 0.5
                * (0..n)
                    .map(|k| px[k].perp_dot(px[(k + 1) % n]))
                    .sum::<f64>()
                    .abs();
            perimeter += (0..n).map(|k| px[k].distance(px[(k + 1) % n])).sum::<f64>();
        }
    }
    assert!(area > (w * h) as f64, "the slices cover the view: {area}");
    let c = counted as f64;
    assert!(
        c >= area - perimeter && c <= area + 4.0 * perimeter + 32.0 * pieces,
        "counted {counted} fragments, slices cover {area:.0} px (perimeter {perimeter:.0})"
    );
    // Counting off: no count, the same picture.
    let counted_img = r.read_rgb8().unwrap();
    r.set_fragment_counting(false);
    assert!(r.render(&sc, &s).unwrap().fragments.is_none());
    assert_eq!(max_diff(&counted_img, &r.read_rgb8().unwrap()), 0);
}

/// A pre-integrated slab reaches half a segment past its slice, so a slab cut from an invisible
/// brick may end inside the visible one beside it: its pieces must include the invisible bricks'
/// layers within that reach ([`mspp::occupancy::Bricks::boxes_within`]). A sharp-edged cube one
/// voxel past a brick face under a step TF, with few slices (long slabs), gives the picture of
/// slices cut from one box; without the layers its faces lose most of a voxel of opaque matter.
#[test]
fn preintegrated_pieces_reach_into_the_bricks_beside_them() {
    let Some(ctx) = gpu() else { return };
    let n = 40usize;
    let mut v = vec![0.1f32; n * n * n];
    for z in 9..31 {
        for y in 9..31 {
            for x in 9..31 {
                v[x + n * (y + n * z)] = 0.9;
            }
        }
    }
    let vol = mspp::Volume::from_normalized("cube", [40, 40, 40], [1.0, 1.0, 1.0], v).unwrap();
    let tf = TransferFunction::new(vec![
        [0.0, 1.0, 0.8, 0.6, 0.0],
        [0.5, 1.0, 0.8, 0.6, 0.0],
        [0.52, 1.0, 0.8, 0.6, 0.6],
        [1.0, 0.9, 0.9, 1.0, 0.6],
    ])
    .unwrap();
    let mut r = renderer(&ctx, &vol, &tf, (160, 120));
    for shadows in [true, false] {
        let sc = Scene {
            shadows,
            ..Scene::default()
        };
        for s in every_kind() {
            let mut s = RenderSettings {
                integration: mspp::Integration::Preintegrated,
                slices: SliceCount::Fixed(20),
                empty_space: mspp::EmptySpace::Bounds,
                ..s
            };
            r.render(&sc, &s).unwrap();
            let whole = r.read_rgb8().unwrap();
            assert_shows_something(&whole);
            s.empty_space = mspp::EmptySpace::Bricks;
            r.render(&sc, &s).unwrap();
            let d = max_diff(&whole, &r.read_rgb8().unwrap());
            assert!(
                d <= 1,
                "{s:?} shadows {shadows}: {d} levels between bricks and one box"
            );
        }
    }
}
