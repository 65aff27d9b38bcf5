//! Slabs (issue 13): the distributed render, slab after slab in one process, against the
//! one-process MSPP picture; slabs read from files against the whole volume's layers; and,
//! with the `mpi` feature, `mpirun -n K mspp render --distributed` against `mspp render`.

mod common;

use std::path::{Path, PathBuf};

use mspp::distributed::render_in_process;
use mspp::model::cut::{ClipPlane, Cut};
use mspp::model::scene::{Camera, Light};
use mspp::model::settings::{EmptySpace, MsppVariant, SliceCount};
use mspp::volume::formats::{self, LoadOptions};
use mspp::volume::slab::{Slab, HALO, LIGHT_MARGIN};
use mspp::{Method, RenderSettings, Scene, TransferFunction, Volume};

/// The bound: the distributed picture equals the one-process one within one 8-bit
/// level. Both draw the same planes, light texels and samples; what remains is float rounding
/// in another order (products of light maps, `over` of slab pictures), far below a level, so a
/// value may round the other way but never by two.
const MAX_LEVELS: u8 = 1;

/// The same with local shading: a slab maps world z to its own layers of the texture, so its
/// trilinear weights round apart from the whole volume's in the last bits; a gradient (two
/// samples a voxel apart, over two voxels) and the highlight's 20th power amplify that (measured
/// on the MRI head: 2 levels in 3 of 57,600 values, every other value within one).
const MAX_LEVELS_SHADED: u8 = 2;

fn scene(cam: (f64, f64), light: (f64, f64)) -> Scene {
    Scene {
        camera: Camera {
            azimuth: cam.0,
            elevation: cam.1,
            distance: 3.0,
            fov_y: 30.0,
        },
        light: Light {
            azimuth: light.0,
            elevation: light.1,
        },
        shadows: true,
        ..Scene::default()
    }
}

/// Cameras outside the slabs' z range and inside it (azimuth 90, elevation 0: the eye at z = 0
/// looks along the cuts, rays up meet the slabs in one order and rays down in the other); lights
/// along the slab axis (world z: azimuth 0 or 180, elevation 0), across it (no slab shadows
/// another), and either side of the half-angle flip (light 90 degrees from the view).
/// (camera azimuth, elevation), (light azimuth, elevation) in degrees.
type Case = ((f64, f64), (f64, f64));

const CASES: &[Case] = &[
    ((30.0, 20.0), (120.0, 45.0)),
    ((30.0, 20.0), (0.0, 0.0)),
    ((30.0, 20.0), (180.0, 0.0)),
    ((90.0, 0.0), (0.0, 0.0)),
    ((90.0, 0.0), (90.0, 0.0)),
    ((90.0, 0.0), (200.0, 30.0)),
    ((0.0, 10.0), (90.0, 60.0)),
    ((30.0, 20.0), (120.0 + 2.0, 0.0)),
    ((30.0, 20.0), (120.0 - 2.0, 0.0)),
    ((200.0, -30.0), (10.0, 60.0)),
];

fn max_and_over(a: &image::RgbImage, b: &image::RgbImage) -> (u8, usize) {
    let over = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .filter(|(x, y)| x.abs_diff(**y) > MAX_LEVELS)
        .count();
    (mspp::metrics::max_diff(a, b), over)
}

fn check_in_process(vol: &Volume, tf: &TransferFunction, s: &RenderSettings, cases: &[Case]) {
    check_cut_in_process(vol, tf, s, cases, &Scene::default());
}

/// The cases with `base`'s cut and shading.
fn check_cut_in_process(
    vol: &Volume,
    tf: &TransferFunction,
    s: &RenderSettings,
    cases: &[Case],
    base: &Scene,
) {
    let Some(ctx) = common::gpu() else { return };
    let size = [160u32, 120];
    let cut = &base.cut;
    for &(cam, light) in cases {
        let sc = Scene {
            cut: *cut,
            shading: base.shading,
            ..scene(cam, light)
        };
        let mut r = common::renderer(&ctx, vol, tf, (size[0], size[1]));
        r.render(&sc, s).unwrap();
        let one = r.read_rgb8().unwrap();
        // The picture must show something the slabs can get wrong (a cut shows less).
        let least = if cut.is_whole() { 1000 } else { 300 };
        let shown = one.pixels().filter(|p| p.0 != [0, 0, 0]).count();
        assert!(
            shown > least,
            "camera {cam:?} light {light:?} {cut:?}: {shown} pixels"
        );
        let bound = if sc.shading > 0.0 {
            MAX_LEVELS_SHADED
        } else {
            MAX_LEVELS
        };
        for k in [2, 3, 4] {
            let img = render_in_process(&ctx, vol, tf, &sc, s, size, k).unwrap();
            let (d, n) = max_and_over(&one, &img);
            assert!(
                d <= bound,
                "camera {cam:?} light {light:?}, {k} slabs, {s:?}, {cut:?}: max diff {d} ({n} values)"
            );
        }
    }
}

#[test]
fn slabs_drawn_in_turn_make_the_one_process_picture() {
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    check_in_process(&vol, &tf, &s, CASES);
}

/// Cuts across the slabs (issue 20): a crop that leaves the top slabs empty (they pass the light
/// on), a crop along the cuts, an oblique plane through all of them, and several planes; the
/// slabs' picture is the one-process picture.
#[test]
fn cuts_cross_the_slabs() {
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(96),
        ..RenderSettings::default()
    };
    let plane = |p: [f64; 3], n: [f64; 3]| ClipPlane::new(p, n).unwrap();
    let cases = &[CASES[0], CASES[1], CASES[3], CASES[7]];
    for cut in [
        Cut::new([0.0, 1.0, 0.0, 1.0, 0.0, 0.45], &[]).unwrap(),
        Cut::new([0.2, 0.7, 0.0, 1.0, 0.0, 1.0], &[]).unwrap(),
        Cut::new(
            [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
            &[plane([0.5, 0.5, 0.5], [0.3, 0.4, 1.0])],
        )
        .unwrap(),
        Cut::new(
            [0.0, 1.0, 0.1, 0.9, 0.0, 1.0],
            &[
                plane([0.5, 0.5, 0.5], [1.0, 0.0, 0.6]),
                plane([0.5, 0.6, 0.5], [0.0, -1.0, 0.2]),
            ],
        )
        .unwrap(),
    ] {
        let base = Scene {
            cut,
            ..Scene::default()
        };
        check_cut_in_process(&vol, &tf, &s, cases, &base);
    }
}

/// Shading across the slabs (issue 21): a gradient at an eye sample reads a voxel past it,
/// which the slab's light margins already hold; with a cut too. Soft shadows are refused
/// (tests/frame.rs).
#[test]
fn shading_crosses_the_cuts() {
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(96),
        ..RenderSettings::default()
    };
    let shaded = Scene {
        shading: 1.0,
        ..Scene::default()
    };
    check_cut_in_process(&vol, &tf, &s, &[CASES[0], CASES[3], CASES[7]], &shaded);
    let cut = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.5, 0.5], [0.2, 0.3, 1.0]).unwrap()],
    )
    .unwrap();
    let both = Scene { cut, ..shaded };
    check_cut_in_process(&vol, &tf, &s, &[CASES[0], CASES[1]], &both);
}

/// Every light layout seeds from the incoming map: half-angle, packed prefix (m past the
/// attachments), the paper's variant, bounds instead of bricks, and no early termination.
#[test]
fn every_light_layout_crosses_the_cuts() {
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let base = RenderSettings {
        slices: SliceCount::Fixed(96),
        ..RenderSettings::default()
    };
    let cases = &[CASES[0], CASES[3], CASES[7]];
    for s in [
        RenderSettings {
            method: Method::HalfAngle,
            ..base
        },
        RenderSettings { spp: 12, ..base },
        RenderSettings {
            variant: MsppVariant::Paper,
            ..base
        },
        RenderSettings {
            empty_space: EmptySpace::Bounds,
            terminate: false,
            ..base
        },
    ] {
        check_in_process(&vol, &tf, &s, cases);
    }
}

/// Opaque data (light cannot pass a slab) and a synthetic volume whose floor spans the cuts.
#[test]
fn opaque_and_synthetic_volumes_cross_the_cuts() {
    let vol = mspp::volume::synthetic::blobs_over_floor(64);
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    check_in_process(&vol, &tf, &s, &[CASES[1], CASES[4], CASES[9]]);
    let head = mspp::volume::formats::raw::embedded_default();
    let opaque = TransferFunction::preset("opaque").unwrap();
    check_in_process(&head, &opaque, &s, &[CASES[0], CASES[3]]);
}

/// Slabs that show nothing (a blob in the middle layers of four slabs; an empty volume): they
/// pass all light on and add nothing to the picture.
#[test]
fn empty_slabs_pass_the_light_on() {
    let n = 64usize;
    let values = (0..n * n * n)
        .map(|i| {
            let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
            let d = |a: usize| (a as f64 + 0.5) / n as f64 - 0.5;
            // A flat disc: z within about 0.11 of the middle (layers 25..39 of 64).
            let r2 = d(x).powi(2) + d(y).powi(2) + (d(z) * 4.0).powi(2);
            (1.0 - r2 / 0.2).max(0.0) as f32
        })
        .collect();
    let vol = Volume::from_normalized("middle blob", [64; 3], [1.0; 3], values).unwrap();
    let tf = TransferFunction::preset("opaque").unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    check_in_process(&vol, &tf, &s, &[CASES[1], CASES[2], CASES[3]]);
    let Some(ctx) = common::gpu() else { return };
    let zero = mspp::volume::synthetic::zero(32);
    let sc = scene((30.0, 20.0), (0.0, 0.0));
    let img = render_in_process(&ctx, &zero, &tf, &sc, &s, [64, 48], 3).unwrap();
    assert!(img.pixels().all(|p| p.0 == [0, 0, 0]));
}

/// A slab whose visible part lies only in its margin toward the next slab in light order, or
/// only away from it: its light map must still be handed on whole (with three slabs the third
/// takes the first's map through the scan).
#[test]
fn a_slab_visible_only_in_or_only_outside_its_margin_still_shadows() {
    // 64 layers in three slabs: [0, 16), [16, 40), [40, 64); the light from -z meets slab 0
    // first, and slab 0's margin toward slab 1 is layers 12..16.
    let n = 64usize;
    let volume = |plate: std::ops::Range<usize>| {
        let values = (0..n * n * n)
            .map(|i| {
                let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
                let d = |a: usize| (a as f64 + 0.5) / n as f64 - 0.5;
                let disc = d(x).powi(2) + d(y).powi(2) < 0.09;
                let blob = d(x).powi(2) + d(y).powi(2) + (d(z) - 0.28).powi(2) < 0.02;
                if (disc && plate.contains(&z)) || blob {
                    0.6
                } else {
                    0.0
                }
            })
            .collect();
        Volume::from_normalized("plate over blob", [64; 3], [1.0; 3], values).unwrap()
    };
    let tf = TransferFunction::new(vec![
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.3, 1.0, 1.0, 1.0, 0.0],
        [0.5, 1.0, 0.9, 0.8, 0.1],
        [1.0, 1.0, 0.9, 0.8, 0.1],
    ])
    .unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    let Some(ctx) = common::gpu() else { return };
    let sc = scene((90.0, 0.0), (180.0, 10.0));
    for plate in [13..15, 2..5] {
        let vol = volume(plate.clone());
        let mut r = common::renderer(&ctx, &vol, &tf, (160, 120));
        r.render(&sc, &s).unwrap();
        let one = r.read_rgb8().unwrap();
        let img = render_in_process(&ctx, &vol, &tf, &sc, &s, [160, 120], 3).unwrap();
        let (d, n) = max_and_over(&one, &img);
        assert!(
            d <= MAX_LEVELS,
            "plate in layers {plate:?}: max diff {d} ({n} values)"
        );
    }
}

#[test]
fn slabs_hold_their_layers_and_the_margins_beside() {
    let dims = [10, 10, 84];
    let parts: Vec<Slab> = (0..4).map(|k| Slab::part(dims, k, 4).unwrap()).collect();
    // The own parts tile the volume on brick faces.
    assert_eq!(parts[0].own.0, 0);
    assert_eq!(parts[3].own.1, 84);
    for w in parts.windows(2) {
        assert_eq!(w[0].own.1, w[1].own.0);
        assert_eq!(w[0].own.1 % 8, 0);
    }
    for p in &parts {
        let margin = LIGHT_MARGIN + HALO;
        assert_eq!(p.first, p.own.0.saturating_sub(margin));
        assert_eq!(p.first + p.count, (p.own.1 + margin).min(84));
    }
    // More slabs than bricks along z, and none, are refused.
    assert!(Slab::part(dims, 0, 12).is_err());
    assert!(Slab::part(dims, 10, 11).is_ok());
    assert!(Slab::part(dims, 0, 0).is_err());
    assert!(Slab::part(dims, 4, 4).is_err());
}

/// A slab read from a file is the whole volume's layers (normalised as the whole), in every
/// format: read alone where the format stores one stream, cut after decoding otherwise.
#[test]
fn slabs_read_from_files_are_the_whole_volumes_layers() {
    let Some(d) = common::shared_data() else {
        return;
    };
    let mut files: Vec<PathBuf> = [
        "volpack_mrbrain_128x128x84_uint8.raw",
        "cranium_ct_256x256x108_uint16.raw",
        "formats/mrbrain.nrrd",
        "formats/mrbrain_detached.nhdr",
        "formats/mrbrain.mha",
        "formats/mrbrain.mhd",
        "formats/mrbrain.nii.gz",
        "formats/mrbrain.tif",
        "formats/cranium_ct_hu.nii.gz",
        "formats/cranium_ct_dicom",
    ]
    .iter()
    .map(|p| d.join(p))
    .filter(|p| p.exists())
    .collect();
    assert!(!files.is_empty(), "none of the volumes in {}", d.display());
    files.sort();
    for f in files {
        let whole = formats::open(&f, &LoadOptions::default(), None).unwrap();
        for k in [2u32, 3] {
            for i in 0..k {
                let opts = LoadOptions {
                    part: Some((i, k)),
                    ..LoadOptions::default()
                };
                let mut part = formats::open(&f, &opts, None).unwrap();
                let want = whole.slab(i, k).unwrap();
                assert_eq!(part.part, want.part, "{}", f.display());
                assert_eq!(part.dims, want.dims, "{}", f.display());
                part.renormalize_from_physical(whole.meta.physical_range.unwrap())
                    .unwrap();
                let d = part
                    .values
                    .iter()
                    .zip(&want.values)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0f32, f32::max);
                assert!(
                    d < 1e-6,
                    "{} slab {i} of {k}: values differ by {d}",
                    f.display()
                );
            }
        }
    }
}

/// Every reader's slab path, on the small fixtures (7 layers: one brick, so one slab): the
/// slab is the whole, value for value, and knows it.
#[test]
fn every_reader_reads_a_slab() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats");
    let mut read = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let f = e.unwrap().path();
        let Ok(whole) = formats::open(&f, &LoadOptions::default(), None) else {
            continue; // companions (.f64, .raw) and the refused fixtures
        };
        let opts = LoadOptions {
            part: Some((0, 1)),
            ..LoadOptions::default()
        };
        let part = formats::open(&f, &opts, None).unwrap();
        assert_eq!(part.values, whole.values, "{}", f.display());
        assert_eq!(
            part.part,
            Some(Slab::part(whole.dims, 0, 1).unwrap()),
            "{}",
            f.display()
        );
        assert!(formats::open(
            &f,
            &LoadOptions {
                part: Some((0, 2)),
                ..opts
            },
            None
        )
        .is_err());
        read += 1;
    }
    assert!(read >= 30, "{read} fixtures read");
}

#[cfg(feature = "mpi")]
mod mpirun {
    use std::process::Command;

    use super::*;

    fn mpirun(ranks: u32, args: &[&str]) -> std::process::Output {
        Command::new("mpirun")
            .args([
                "-n",
                &ranks.to_string(),
                "--oversubscribe",
                "-x",
                "LP_NUM_THREADS=1",
            ])
            // Containers often forbid the cross-process copy Open MPI tries first (it then
            // warns on stderr).
            .args(["--mca", "btl_vader_single_copy_mechanism", "none"])
            .arg(env!("CARGO_BIN_EXE_mspp"))
            .args(args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .env("LP_NUM_THREADS", "1")
            .output()
            .expect("mpirun runs (scripts/setup.sh --mpi installs Open MPI)")
    }

    fn mspp(args: &[&str]) -> std::process::Output {
        Command::new(env!("CARGO_BIN_EXE_mspp"))
            .args(args)
            .output()
            .unwrap()
    }

    fn head() -> String {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/volpack_mrbrain_128x128x84_uint8.raw")
            .display()
            .to_string()
    }

    fn tmp(name: &str) -> String {
        std::env::temp_dir()
            .join(format!("mspp-mpi-{}-{name}", std::process::id()))
            .display()
            .to_string()
    }

    #[test]
    fn mpirun_pictures_equal_the_one_process_picture() {
        if common::gpu().is_none() {
            return;
        }
        let vol = head();
        for &(cam, light) in &[CASES[0], CASES[1], CASES[3], CASES[4], CASES[7]] {
            let c = format!("{},{},3", cam.0, cam.1);
            let l = format!("{},{}", light.0, light.1);
            let common = [
                "--camera", &c, "--light", &l, "--slices", "128", "--size", "160x120",
            ];
            let one = tmp("one.png");
            let o = mspp(&[&["render", &vol][..], &common, &["--out", &one]].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let a = image::open(&one).unwrap().to_rgb8();
            for k in [2, 3, 4] {
                let out = tmp(&format!("k{k}.png"));
                let o = mpirun(
                    k,
                    &[
                        &["render", &vol][..],
                        &common,
                        &["--distributed", "--out", &out],
                    ]
                    .concat(),
                );
                assert!(
                    o.status.success(),
                    "{k} ranks: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                assert!(
                    o.stderr.is_empty(),
                    "{}",
                    String::from_utf8_lossy(&o.stderr)
                );
                let b = image::open(&out).unwrap().to_rgb8();
                let (d, n) = max_and_over(&a, &b);
                assert!(
                    d <= MAX_LEVELS,
                    "camera {cam:?} light {light:?}, {k} ranks: max diff {d} ({n} values)"
                );
                let _ = std::fs::remove_file(&out);
            }
            let _ = std::fs::remove_file(&one);
        }
    }

    /// The cut from the command line across ranks (issue 20): a crop that leaves the upper
    /// slabs empty and an oblique plane, 3 ranks, against one process.
    #[test]
    fn mpirun_cuts_equal_the_one_process_picture() {
        if common::gpu().is_none() {
            return;
        }
        let vol = head();
        for cut in [
            &["--crop", "0,1,0,1,0,0.45"][..],
            &[
                "--clip",
                "0.5,0.5,0.5,0.3,0.4,1",
                "--crop",
                "0.1,0.9,0,1,0,1",
            ][..],
        ] {
            let common = [&["--slices", "96", "--size", "160x120"][..], cut].concat();
            let one = tmp("cut-one.png");
            let o = mspp(&[&["render", &vol][..], &common, &["--out", &one]].concat());
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let out = tmp("cut-k3.png");
            let o = mpirun(
                3,
                &[
                    &["render", &vol][..],
                    &common,
                    &["--distributed", "--out", &out],
                ]
                .concat(),
            );
            assert!(
                o.status.success() && o.stderr.is_empty(),
                "{}",
                String::from_utf8_lossy(&o.stderr)
            );
            let (a, b) = (
                image::open(&one).unwrap().to_rgb8(),
                image::open(&out).unwrap().to_rgb8(),
            );
            let (d, n) = max_and_over(&a, &b);
            assert!(d <= MAX_LEVELS, "{cut:?}: max diff {d} ({n} values)");
        }
    }

    /// A volume over the cap is refused by one process with one line, and renders across
    /// ranks whose slabs fit; each rank uploads its slab and margins alone.
    #[test]
    fn a_volume_over_the_cap_renders_across_ranks() {
        if common::gpu().is_none() {
            return;
        }
        let vol = head();
        // The head is 128x128x84 bytes (R8Unorm): 1376256; a cap of 600000 fits a quarter
        // with its margins (21 + 10 layers of 16384 bytes: 507904), not a half (524288 + ...).
        let cap = "600000";
        let out = tmp("cap.png");
        let o = mspp(&["render", &vol, "--max-volume-bytes", cap, "--out", &out]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            err.contains("--max-volume-bytes 600000") && err.contains("mpirun"),
            "{err}"
        );
        let o = mpirun(
            2,
            &["render", &vol, "--max-volume-bytes", cap, "--out", &out],
        );
        assert!(!o.status.success(), "two halves do not fit");
        let o = mpirun(
            4,
            &[
                "render",
                &vol,
                "--distributed",
                "--max-volume-bytes",
                cap,
                "--stats",
                "--size",
                "160x120",
                "--out",
                &out,
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        let layer = 128 * 128;
        let rows: Vec<Vec<u64>> = text
            .lines()
            .filter(|l| {
                l.trim_start()
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_digit())
            })
            .map(|l| {
                l.split_whitespace()
                    .filter_map(|x| x.parse::<f64>().ok())
                    .map(|x| x as u64)
                    .collect()
            })
            .collect();
        assert_eq!(rows.len(), 4, "{text}");
        for (k, r) in rows.iter().enumerate() {
            let slab = Slab::part([128, 128, 84], k as u32, 4).unwrap();
            // rank, light, scan, render, composite, layers, volume bytes, ...
            assert_eq!(r[5], slab.count as u64, "{text}");
            assert_eq!(r[6], slab.count as u64 * layer, "{text}");
            assert!(r[6] <= 600000);
        }
        let _ = std::fs::remove_file(&out);
    }

    /// A file no rank can read, more slabs than the volume has bricks, a bad size, a bad flag:
    /// rank 0 says what failed in one line (before any rank exits), the others nothing.
    #[test]
    fn a_failing_rank_gives_one_error_line() {
        let out = tmp("fail.png");
        let vol = head();
        for (ranks, args, says) in [
            (
                2,
                vec!["render", "/nonexistent.nrrd", "--out", &out],
                "nonexistent",
            ),
            (12, vec!["render", &vol, "--out", &out], "12 slabs"),
            (
                3,
                vec!["render", &vol, "--size", "0x0", "--out", &out],
                "0x0",
            ),
            (2, vec!["bench", &vol, "--csv", &out], "one value"),
        ] {
            let o = mpirun(ranks, &[&args[..], &["--distributed"]].concat());
            assert!(!o.status.success());
            let err = String::from_utf8_lossy(&o.stderr);
            let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
            assert_eq!(ours.len(), 1, "{err}");
            assert!(ours[0].contains(says), "{err}");
        }
    }
}
