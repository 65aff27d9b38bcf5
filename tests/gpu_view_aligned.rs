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
