//! View-aligned 3D-texture slicing against the CPU ground truth (issue 2).

mod common;

use common::*;
use mspp::metrics::{max_diff, psnr};
use mspp::{Method, RenderSettings, Scene, SliceCount, TransferFunction};

fn settings(n: u32) -> RenderSettings {
    RenderSettings {
        method: Method::ViewAligned,
        slices: SliceCount::Fixed(n),
        // One pass for all slices (early termination would split it between mask updates).
        terminate: false,
        ..Default::default()
    }
}

#[test]
fn view_aligned_matches_ground_truth_and_improves_with_slices() {
    let Some(ctx) = gpu() else { return };
    let scene = Scene {
        shadows: false,
        ..Scene::default()
    };
    for (name, vol) in [
        ("blobs", blobs()),
        ("mri", mspp::volume::formats::raw::embedded_default()),
    ] {
        let tf = TransferFunction::default_for(vol.modality);
        let truth = reference(&format!("{name}-noshadow"), &vol, &tf, &scene);
        let mut last = 0.0;
        for n in [64, 256, 1024] {
            let (img, stats) = render(&ctx, &vol, &tf, &scene, &settings(n));
            assert_eq!((stats.passes, stats.draw_calls), (1, 1));
            let p = psnr(&img, &truth);
            eprintln!(
                "{name} N={n}: PSNR {p:.2} dB, max diff {}",
                max_diff(&img, &truth)
            );
            assert!(
                p > last,
                "{name}: PSNR must grow with N ({last:.2} -> {p:.2} at N={n})"
            );
            last = p;
        }
        assert!(
            last >= VIEW_ALIGNED_MIN_PSNR,
            "{name}: PSNR {last:.2} dB at N=1024 is below {VIEW_ALIGNED_MIN_PSNR}"
        );
    }
}

/// A sample's segment (a point sample's, and a pre-integrated slab) is cut at the box and reaches
/// it where the neighbouring slice lies outside it, so through a uniform cube every ray that meets
/// a slice gets its exact optical depth (Beer-Lambert) whatever the slice count: within two levels
/// of the ground truth away from the outline (the f32 table's rounding over the slabs; at the
/// outline a ray may pass between two slices and meet none). Segments of a whole spacing each,
/// uncut, were 15-31 levels off here with point samples (measured before the cut).
#[test]
fn segments_are_cut_at_the_box() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    let tf = TransferFunction::preset("gray").unwrap();
    let sc = Scene {
        shadows: false,
        ..Scene::default()
    };
    let truth = reference("uniform cube", &vol, &tf, &sc);
    let (w, h) = SIZE;
    let inside = |x: u32, y: u32| {
        (0..25).all(|k| {
            let (px, py) = (x as i32 + k % 5 - 2, y as i32 + k / 5 - 2);
            px >= 0
                && py >= 0
                && px < w as i32
                && py < h as i32
                && truth.get_pixel(px as u32, py as u32).0 != [0, 0, 0]
        })
    };
    let interior_max = |img: &image::RgbImage| {
        let mut worst = 0;
        for y in 0..h {
            for x in 0..w {
                if inside(x, y) {
                    for c in 0..3 {
                        worst =
                            worst.max(img.get_pixel(x, y)[c].abs_diff(truth.get_pixel(x, y)[c]));
                    }
                }
            }
        }
        worst
    };
    for n in [32, 64] {
        for method in [Method::ViewAligned, Method::HalfAngle] {
            let at = |integration| {
                let s = RenderSettings {
                    method,
                    slices: SliceCount::Fixed(n),
                    integration,
                    ..Default::default()
                };
                interior_max(&render(&ctx, &vol, &tf, &sc, &s).0)
            };
            let (point, pre) = (
                at(mspp::Integration::Point),
                at(mspp::Integration::Preintegrated),
            );
            eprintln!("{method:?} N={n}: interior max {point} levels point, {pre} pre-integrated");
            assert!(
                point <= 2 && pre <= 2,
                "{method:?} N={n}: {point} levels (point), {pre} (pre-integrated) inside the cube"
            );
        }
    }
}

/// With the eye inside the box the scene model integrates from the eye, so the first slice in front
/// of it stands for the part of its segment between the eye and itself, not half a segment behind
/// it: through a uniform cube seen from inside, every pixel within two levels of the ground truth,
/// with few slices (long segments), for both integrations (measured: 1 level in every case; half
/// a segment behind the eye was 2-22 levels off, so it asserts the cut). One box, not
/// bricks: where the near plane clips slice pieces the rasteriser cuts their shared edges anew,
/// and a seam pixel may be drawn twice (one pixel 8 levels off at 11 slices, noticed, not mended).
#[test]
fn segments_start_at_an_eye_inside_the_box() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    // Optical depth about 0.5-1.7 along the rays: the picture far from black and from saturation.
    let (tf, _) = uniform_tf(0.01);
    let sc = Scene {
        shadows: false,
        camera: mspp::Camera {
            distance: 0.25,
            ..Default::default()
        },
        ..Scene::default()
    };
    let truth = reference("uniform cube from inside", &vol, &tf, &sc);
    for n in [6, 8, 11, 32] {
        for method in [Method::ViewAligned, Method::HalfAngle] {
            for integration in [mspp::Integration::Point, mspp::Integration::Preintegrated] {
                let s = RenderSettings {
                    method,
                    slices: SliceCount::Fixed(n),
                    integration,
                    empty_space: mspp::EmptySpace::Bounds,
                    ..Default::default()
                };
                let d = max_diff(&render(&ctx, &vol, &tf, &sc, &s).0, &truth);
                assert!(
                    d <= 2,
                    "{method:?} {integration:?} N={n}: {d} levels from the ground truth"
                );
            }
        }
    }
}
