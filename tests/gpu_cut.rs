//! The cut on the GPU (issue 20): every method draws the kept region as the ground truth does
//! (crop boxes, oblique planes, several planes), MSPP stays equal to half-angle under cuts, a
//! cut is matter removed (the zeroed volume's picture), segments end exactly at the cut, and the
//! cases where a cut could break the slicing (a plane parallel to the slices, through the
//! half-angle flip, one that keeps nothing, a crop of one voxel, the camera inside).

mod common;

use common::*;
use mspp::metrics::{max_diff, psnr};
use mspp::model::cut::{ClipPlane, Cut};
use mspp::{
    Integration, Light, Method, MsppVariant, RenderSettings, Scene, SliceCount, TransferFunction,
    Volume,
};

fn settings(method: Method, n: u32, m: u32) -> RenderSettings {
    RenderSettings {
        method,
        slices: SliceCount::Fixed(n),
        spp: m,
        ..Default::default()
    }
}

fn plane(point: [f64; 3], normal: [f64; 3]) -> ClipPlane {
    ClipPlane::new(point, normal).unwrap()
}

fn cut(crop: [f64; 6], planes: &[ClipPlane]) -> Cut {
    Cut::new(crop, planes).unwrap()
}

const WHOLE: [f64; 6] = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0];

/// The cuts the accuracy tests draw: a crop, an oblique plane through the middle, and a crop
/// with three planes together.
fn cuts() -> Vec<(&'static str, Cut)> {
    vec![
        ("crop", cut([0.0, 0.6, 0.2, 1.0, 0.0, 0.7], &[])),
        (
            "oblique",
            cut(WHOLE, &[plane([0.5, 0.5, 0.5], [1.0, 0.6, -0.4])]),
        ),
        (
            "several",
            cut(
                [0.1, 1.0, 0.0, 0.9, 0.0, 1.0],
                &[
                    plane([0.5, 0.5, 0.5], [0.3, -1.0, 0.2]),
                    plane([0.6, 0.4, 0.5], [-1.0, 0.1, 0.3]),
                    plane([0.5, 0.5, 0.3], [0.0, 0.2, 1.0]),
                ],
            ),
        ),
    ]
}

/// Cut scenes are as close to their ground truth as the uncut scene is to its own, at the same
/// slice count, with shadows and without: every method, on the MRI head (half size) and the
/// blobs over a floor. Measured on lavapipe at 256 slices: the MRI's cut pictures 0.5-3.7 dB
/// closer than its uncut one (less to draw); the blobs' 2.1-15 dB closer, but for the oblique
/// plane without shadows, 2.4 dB farther: it cuts the thin floor, whose new edge is slicing's
/// silhouette (rays that cross the kept floor between two slices meet no sample), as the
/// floor's own edges are. Hence 3 dB.
#[test]
fn cut_scenes_match_their_ground_truth_as_uncut_ones_do() {
    let Some(ctx) = gpu() else { return };
    for (name, vol) in [("mri", small_mri()), ("blobs", blobs())] {
        let tf = TransferFunction::default_for(vol.modality);
        for shadows in [true, false] {
            let base = Scene {
                shadows,
                ..Scene::default()
            };
            let uncut_truth = reference(&format!("{name} {shadows}"), &vol, &tf, &base);
            for method in [Method::ViewAligned, Method::HalfAngle, Method::Mspp] {
                if shadows && !method.draws_light() {
                    continue;
                }
                let s = settings(method, 256, 4);
                let (uncut, _) = render(&ctx, &vol, &tf, &base, &s);
                let floor = psnr(&uncut, &uncut_truth);
                for (what, c) in cuts() {
                    let sc = Scene { cut: c, ..base };
                    let key = format!("{name} {shadows} {what}");
                    let truth = reference(&key, &vol, &tf, &sc);
                    let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
                    assert_shows_something(&img);
                    let p = psnr(&img, &truth);
                    eprintln!("{key} {method:?}: {p:.1} dB cut, {floor:.1} dB uncut");
                    assert!(
                        p >= floor - 3.0 && p >= 30.0,
                        "{key} {method:?}: {p:.1} dB against the truth, uncut {floor:.1}"
                    );
                    // The cut changes the picture: it is not the uncut one.
                    assert!(
                        psnr(&img, &uncut) < p,
                        "{key} {method:?}: the cut shows nothing"
                    );
                }
            }
        }
    }
}

/// MSPP computes half-angle slicing's discretisation under a cut too, for every layout.
#[test]
fn mspp_agrees_with_half_angle_under_cuts() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    for (what, c) in cuts() {
        let sc = Scene {
            cut: c,
            ..Scene::default()
        };
        for integration in [Integration::Point, Integration::Preintegrated] {
            let with = |s: RenderSettings| RenderSettings { integration, ..s };
            let (base, _) = render(
                &ctx,
                &vol,
                &tf,
                &sc,
                &with(settings(Method::HalfAngle, 100, 1)),
            );
            for (m, variant) in [
                (1, MsppVariant::Prefix),
                (4, MsppVariant::Prefix),
                (8, MsppVariant::Prefix),
                (16, MsppVariant::Prefix),
                (4, MsppVariant::Paper),
            ] {
                let s = RenderSettings {
                    variant,
                    ..with(settings(Method::Mspp, 100, m))
                };
                let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
                let d = max_diff(&img, &base);
                assert!(
                    d <= SAME_MODEL_MAX_DIFF,
                    "{what} {integration:?} m={m} {variant:?}: {d} levels from half-angle"
                );
            }
        }
    }
}

/// The cut removes matter: the volume with its cut-away voxels set to zero, drawn without a
/// cut, is the cut volume's picture but within a voxel of the cut (where trilinear samples
/// blend the zeros in). Measured on lavapipe (MRI head, half size, MSPP, 256 slices): 54.4 dB
/// with a crop, 55.7 with an oblique plane, where the uncut picture is 28-33 dB away.
#[test]
fn a_cut_is_the_volume_with_the_cut_matter_set_to_zero() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    for (what, c) in [
        ("crop", cut([0.0, 1.0, 0.0, 1.0, 0.0, 0.55], &[])),
        (
            "oblique",
            cut(WHOLE, &[plane([0.5, 0.5, 0.5], [1.0, 0.5, 0.3])]),
        ),
    ] {
        let sc = Scene {
            cut: c,
            ..Scene::default()
        };
        let zeroed = zero_outside(&vol, &c);
        let s = settings(Method::Mspp, 256, 4);
        let (cut_img, _) = render(&ctx, &vol, &tf, &sc, &s);
        let (zero_img, _) = render(&ctx, &zeroed, &tf, &Scene::default(), &s);
        let (whole, _) = render(&ctx, &vol, &tf, &Scene::default(), &s);
        let p = psnr(&cut_img, &zero_img);
        eprintln!(
            "{what}: cut vs zeroed volume {p:.1} dB; vs uncut {:.1} dB",
            psnr(&cut_img, &whole)
        );
        assert!(
            p >= 30.0,
            "{what}: {p:.1} dB from the zeroed volume's picture"
        );
        assert!(
            psnr(&cut_img, &whole) < p - 6.0,
            "{what}: the cut removed little"
        );
    }
}

/// `vol` with every voxel whose centre the cut leaves out set to 0.
fn zero_outside(vol: &Volume, c: &Cut) -> Volume {
    let e = glam::DVec3::from_array(vol.extent());
    let r = c.region(e);
    let mut out = vol.clone();
    let [nx, ny, nz] = vol.dims.map(|d| d as usize);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let t = glam::DVec3::new(
                    (x as f64 + 0.5) / nx as f64,
                    (y as f64 + 0.5) / ny as f64,
                    (z as f64 + 0.5) / nz as f64,
                );
                if !r.contains((t - 0.5) * e) {
                    out.values[x + nx * (y + ny * z)] = 0.0;
                }
            }
        }
    }
    out
}

/// Through a uniform cube cut by an oblique plane and a crop, every ray's segments end exactly at
/// the cut: every pixel whose ray crosses enough of the kept part to meet a slice in it lies
/// within two levels of the ground truth, at few slices (long segments), for both integrations
/// (a segment cut only at the box would be off by a fraction of a segment at the cut face, as
/// the box cut's test showed: 15-31 levels). Rays that cross the kept part only between two
/// slices (grazing the cut face's edges, where it meets the crop at a sharp angle) meet no
/// sample: that is slicing's silhouette, at a cut as at the box's own edges, and shrinks with
/// the spacing. And where a slice's edge on the cut face passes through a pixel's centre, the
/// rasteriser decides whether that slice is drawn there apart from its neighbours' reach, so
/// the pixel gets half a segment too much or too little (measured: one pixel in a few thousand,
/// 5-13 levels at 16-24 slices): at most one pixel in 500 past 2 levels, none past 16.
#[test]
fn segments_end_at_the_cut() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    let (tf, _) = uniform_tf(0.01);
    let sc = Scene {
        shadows: false,
        cut: cut(
            [0.1, 0.8, 0.0, 1.0, 0.0, 1.0],
            &[plane([0.5, 0.5, 0.5], [0.4, 1.0, 0.3])],
        ),
        ..Scene::default()
    };
    let truth = reference("uniform cube cut", &vol, &tf, &sc);
    let (w, h) = SIZE;
    let region = sc.cut.region(glam::DVec3::from_array(vol.extent()));
    let chord = |x: u32, y: u32| {
        let d = sc.camera.ray_dir(x, y, w, h);
        region.ray(sc.camera.eye(), d).map_or(0.0, |(a, b)| b - a)
    };
    // Pixels whose 5x5 neighbourhood crosses at least `least` of the kept part: there every
    // ray meets a slice inside it (a segment is at most the box's 1.73 along the sweep over
    // N, over the cosine to the ray).
    let inside = |x: u32, y: u32, least: f64| {
        (0..25).all(|k| {
            let (px, py) = (x as i32 + k % 5 - 2, y as i32 + k / 5 - 2);
            px >= 0
                && py >= 0
                && px < w as i32
                && py < h as i32
                && chord(px as u32, py as u32) >= least
        })
    };
    let mut counted = 0;
    for n in [16, 24, 40] {
        let least = 2.5 * 1.8 / n as f64;
        for method in [Method::ViewAligned, Method::HalfAngle] {
            for integration in [Integration::Point, Integration::Preintegrated] {
                let s = RenderSettings {
                    integration,
                    ..settings(method, n, 1)
                };
                let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
                let (mut worst, mut off, mut here) = (0, 0, 0);
                for y in 0..h {
                    for x in 0..w {
                        if inside(x, y, least) {
                            here += 1;
                            let d = (0..3)
                                .map(|c| img.get_pixel(x, y)[c].abs_diff(truth.get_pixel(x, y)[c]))
                                .max()
                                .unwrap();
                            worst = worst.max(d);
                            off += (d > 2) as u32;
                        }
                    }
                }
                counted += here;
                let what = format!("{method:?} {integration:?} N={n}");
                assert!(
                    off * 500 <= here,
                    "{what}: {off} of {here} pixels more than 2 levels off (worst {worst})"
                );
                assert!(worst <= 16, "{what}: {worst} levels inside");
            }
        }
    }
    assert!(counted > 1000, "the cut cube covers {counted} pixels");
}

/// Cut-away matter casts no shadow: with the light along z through a uniform cube cropped to
/// its upper half, the light left is exp(-sigma * kept depth), not that of the whole cube.
#[test]
fn cut_away_matter_casts_no_shadow() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    let (tf, sigma) = uniform_tf(0.0047);
    let depth = 0.5 * vol.extent()[2];
    let expected = 255.0 * (-sigma * depth).exp();
    let sc = Scene {
        light: Light {
            azimuth: 0.0,
            elevation: 0.0,
        },
        cut: cut([0.0, 1.0, 0.0, 1.0, 0.5, 1.0], &[]),
        ..Scene::default()
    };
    let mut r = renderer(&ctx, &vol, &tf, SIZE);
    for s in [
        settings(Method::HalfAngle, 16, 1),
        settings(Method::Mspp, 16, 4),
        RenderSettings {
            variant: MsppVariant::Paper,
            ..settings(Method::Mspp, 11, 3)
        },
    ] {
        r.render(&sc, &s).unwrap();
        let att = r.read_attenuation().unwrap().expect("a shadowed frame");
        let (w, h) = att.dimensions();
        let mut worst = 0.0f64;
        for y in h / 4..3 * h / 4 {
            for x in w / 4..3 * w / 4 {
                worst = worst.max((att.get_pixel(x, y)[0] as f64 - expected).abs());
            }
        }
        assert!(
            worst <= 1.0,
            "{:?}: light left {worst:.1} levels from exp(-sigma e_z / 2) = {expected:.1}",
            s.method
        );
    }
}

/// Where a cut could break the slicing: each renders without error, as the truth says.
#[test]
fn cuts_that_could_break_the_slicing_do_not() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    let s = settings(Method::Mspp, 128, 4);
    // The half-angle axis of the default scene, in texture coordinates' normal form (the box is
    // not a cube: a world normal n is the texture normal n * e).
    let base = Scene::default();
    let (forward, _, _) = base.camera.basis();
    let (axis, _) = mspp::model::scene::half_angle_axis(-forward, base.light.dir());
    let e = glam::DVec3::from_array(vol.extent());
    let tex_normal = (axis * e).to_array();
    let black = |img: &image::RgbImage| img.pixels().all(|p| p.0 == [0, 0, 0]);
    // A plane parallel to the slices, through the middle.
    let parallel = Scene {
        cut: cut(WHOLE, &[plane([0.5, 0.5, 0.5], tex_normal)]),
        ..base
    };
    let (img, _) = render(&ctx, &vol, &tf, &parallel, &s);
    let truth = reference("parallel", &vol, &tf, &parallel);
    assert!(
        psnr(&img, &truth) >= 30.0,
        "parallel: {:.1} dB",
        psnr(&img, &truth)
    );
    // A plane across the half-angle flip: the camera just either side of c.l = 0.
    for cl in [0.02, -0.02] {
        let cam = base.camera;
        let (ce, le) = (cam.elevation.to_radians(), 60f64.to_radians());
        let daz = ((cl - ce.sin() * le.sin()) / (ce.cos() * le.cos()))
            .acos()
            .to_degrees();
        let sc = Scene {
            light: Light {
                azimuth: cam.azimuth + daz,
                elevation: 60.0,
            },
            cut: cut(WHOLE, &[plane([0.5, 0.5, 0.5], [0.2, 1.0, 0.4])]),
            ..base
        };
        let (has, _) = render(&ctx, &vol, &tf, &sc, &settings(Method::HalfAngle, 128, 1));
        let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
        assert!(
            max_diff(&img, &has) <= SAME_MODEL_MAX_DIFF,
            "flip c.l = {cl}"
        );
        let truth = reference(&format!("flip {cl}"), &vol, &tf, &sc);
        assert!(
            psnr(&img, &truth) >= 28.0,
            "flip c.l = {cl}: {:.1} dB",
            psnr(&img, &truth)
        );
    }
    // A plane that keeps nothing of the volume, and two that together keep nothing: an empty
    // picture and no error.
    for c in [
        cut(WHOLE, &[plane([1.5, 0.5, 0.5], [1.0, 0.0, 0.0])]),
        cut(
            WHOLE,
            &[
                plane([0.6, 0.5, 0.5], [1.0, 0.0, 0.0]),
                plane([0.4, 0.5, 0.5], [-1.0, 0.0, 0.0]),
            ],
        ),
    ] {
        let sc = Scene { cut: c, ..base };
        for method in [Method::ViewAligned, Method::HalfAngle, Method::Mspp] {
            let (img, st) = render(&ctx, &vol, &tf, &sc, &settings(method, 128, 4));
            assert!(
                black(&img),
                "{method:?}: nothing is kept, yet something shows"
            );
            assert_eq!(st.drawn_slices, 0, "{method:?}");
        }
    }
    // A crop of one voxel: a speck, drawn, of the truth's colour.
    let [nx, ny, nz] = vol.dims.map(|d| d as f64);
    let (i, j, k) = (30.0, 30.0, 20.0);
    let one = Scene {
        cut: cut(
            [
                i / nx,
                (i + 1.0) / nx,
                j / ny,
                (j + 1.0) / ny,
                k / nz,
                (k + 1.0) / nz,
            ],
            &[],
        ),
        ..base
    };
    let (img, st) = render(&ctx, &vol, &tf, &one, &settings(Method::Mspp, 512, 4));
    assert!(
        st.drawn_slices > 0 && st.drawn_slices < 20,
        "{} slices",
        st.drawn_slices
    );
    let truth = reference("one voxel", &vol, &tf, &one);
    assert!(
        max_diff(&img, &truth) <= 8,
        "one voxel: {} levels",
        max_diff(&img, &truth)
    );
    // The camera inside the kept region: a crop around the eye, close in.
    let mut inside = base;
    inside.camera.distance = 0.3;
    let eye = inside.camera.eye() / e + 0.5;
    inside.cut = cut(
        [
            (eye.x - 0.3).max(0.0),
            (eye.x + 0.3).min(1.0),
            (eye.y - 0.3).max(0.0),
            (eye.y + 0.3).min(1.0),
            (eye.z - 0.3).max(0.0),
            (eye.z + 0.3).min(1.0),
        ],
        &[],
    );
    let (img, _) = render(&ctx, &vol, &tf, &inside, &settings(Method::Mspp, 256, 4));
    let truth = reference("eye inside", &vol, &tf, &inside);
    assert!(
        psnr(&img, &truth) >= 25.0,
        "eye inside: {:.1} dB",
        psnr(&img, &truth)
    );
}

/// Dropping fragments beyond the planes (whole polygons) draws what cutting the polygons does:
/// the same samples, but where a polygon's cut edge and the plane test round apart at a pixel
/// centre (measured: at most one level in a few pixels).
#[test]
fn dropping_fragments_draws_what_cutting_polygons_does() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    for (what, c) in cuts().into_iter().skip(1) {
        let sc = Scene {
            cut: c,
            ..Scene::default()
        };
        for method in [Method::HalfAngle, Method::Mspp] {
            let s = settings(method, 128, 4);
            let (geometry, _) = render(&ctx, &vol, &tf, &sc, &s);
            let fragments = RenderSettings {
                cut_by: mspp::model::settings::CutBy::Fragments,
                ..s
            };
            let (dropped, _) = render(&ctx, &vol, &tf, &sc, &fragments);
            let off = geometry
                .as_raw()
                .iter()
                .zip(dropped.as_raw())
                .filter(|(a, b)| a.abs_diff(**b) > 1)
                .count();
            assert!(
                off * 2000 <= geometry.as_raw().len(),
                "{what} {method:?}: {off} values more than a level apart"
            );
        }
    }
}
