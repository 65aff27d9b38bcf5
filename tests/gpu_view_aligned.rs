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
        ("mri", mspp::volume::raw::embedded_default()),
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
    let vol =
        mspp::Volume::from_normalized("cube", [32, 32, 32], [1.0; 3], vec![0.5; 32 * 32 * 32])
            .unwrap();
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
