//! Local shading and soft shadows on the GPU (issue 21): each method against the ground truth,
//! the blur's spread against a Gaussian's, MSPP with one slice per pass equal to half-angle, where shading must not break (uniform
//! matter, the volume's edge, a cut face) and where soft shadows must not (the half-angle flip,
//! light along the view, a spread wider than the volume, m = 32).

mod common;

use common::*;
use mspp::metrics::{max_diff, psnr};
use mspp::model::cut::{ClipPlane, Cut};
use mspp::render::frame::SOFT_MARGIN_SPREADS;
use mspp::{
    Light, Method, MsppVariant, RenderSettings, Scene, SliceCount, TransferFunction, Volume,
};

fn settings(method: Method, n: u32, m: u32) -> RenderSettings {
    RenderSettings {
        method,
        slices: SliceCount::Fixed(n),
        spp: m,
        ..Default::default()
    }
}

/// A thin opaque plate across half the box at the top (z), the rest empty but for one voxel in
/// the far corner below (so the visible bounds, and the light buffer, span the box): with the
/// light along -z, the plate's shadow edge at depth u behind it is a Gaussian's integral of
/// standard deviation R sqrt(u) (the model's diffusion).
fn half_plate(n: usize) -> Volume {
    let mut v = vec![0.0f32; n * n * n];
    for z in n - 3..n - 1 {
        for y in 0..n {
            for x in 0..n / 2 {
                v[x + n * (y + n * z)] = 1.0;
            }
        }
    }
    v[n - 1] = 1.0;
    Volume::from_normalized("half plate", [n as u32; 3], [1.0; 3], v).unwrap()
}

/// The light left after the last slice, along the row through the light buffer's middle, where
/// it crosses the plate's edge: how wide the edge is (the distance between where it is a quarter
/// and three quarters of the way up), in world units.
fn edge_width(att: &image::GrayImage, world_per_texel: f64) -> f64 {
    let y = att.height() / 2;
    let row: Vec<f64> = (0..att.width())
        .map(|x| att.get_pixel(x, y)[0] as f64 / 255.0)
        .collect();
    let (lo, hi) = (
        row.iter().cloned().fold(1.0, f64::min),
        row.iter().cloned().fold(0.0, f64::max),
    );
    let at = |f: f64| {
        let level = lo + f * (hi - lo);
        // The first texel from the dark side where the light passes `level`, interpolated.
        let dark_left = row[0] < row[row.len() - 1];
        let idx: Vec<usize> = if dark_left {
            (0..row.len()).collect()
        } else {
            (0..row.len()).rev().collect()
        };
        for w in idx.windows(2) {
            let (a, b) = (row[w[0]], row[w[1]]);
            if a <= level && b > level {
                return w[0] as f64 + (level - a) / (b - a) * (w[1] as f64 - w[0] as f64);
            }
        }
        f64::NAN
    };
    (at(0.75) - at(0.25)).abs() * world_per_texel
}

/// The blur spreads a shadow edge as the model's diffusion does: between the quartiles of a
/// Gaussian's integral lie 1.349 standard deviations, and the deviation after the light crossed
/// depth u behind the plate is R sqrt(u). Half-angle and MSPP, two spreads, on the light buffer
/// of the volume's resolution (three taps where the spread is under a texel) and a finer one (512 texels: recursive filters
/// past a few texels' variance); with R = 0 the edge stays within a few texels.
#[test]
fn the_blur_spreads_a_shadow_edge_as_the_diffusion_does() {
    let Some(ctx) = gpu() else { return };
    let vol = half_plate(48);
    let tf = TransferFunction::preset("opaque").unwrap();
    let base = Scene {
        // Light from +z down through the plate (azimuth 0, elevation 0 is +z).
        light: Light {
            azimuth: 0.0,
            elevation: 0.0,
        },
        ..Scene::default()
    };
    let mut r = renderer(&ctx, &vol, &tf, SIZE);
    let fine = |s: RenderSettings| RenderSettings {
        light_res: Some(512),
        ..s
    };
    for s in [
        settings(Method::HalfAngle, 96, 1),
        settings(Method::Mspp, 96, 4),
        fine(settings(Method::HalfAngle, 96, 1)),
        fine(settings(Method::Mspp, 96, 4)),
    ] {
        let mut widths = Vec::new();
        for spread in [0.0, 0.05, 0.1] {
            let sc = Scene {
                soft_shadows: spread,
                ..base
            };
            let st = r.render(&sc, &s).unwrap();
            let att = r.read_attenuation().unwrap().expect("a shadowed frame");
            let [w, _] = st.light_size.unwrap();
            // The light buffer spans the box's footprint and its margin across x.
            let margin = if spread > 0.0 {
                SOFT_MARGIN_SPREADS * spread * 1.0f64.sqrt()
            } else {
                0.0
            };
            let world = (1.0 + 0.02 + 2.0 * margin) / w as f64;
            widths.push((spread, edge_width(&att, world), world));
        }
        // From the plate's lower face (z = 0.4375) to the box's far face (z = -0.5).
        let u = 0.9375f64;
        for &(spread, width, texel) in &widths {
            let want = 1.349 * spread * u.sqrt();
            if spread == 0.0 {
                assert!(
                    width < 4.0 * texel,
                    "{:?} {:?} hard edge {width:.4} wide",
                    s.method,
                    s.light_res
                );
            } else {
                let sharp = widths[0].1;
                let got = (width * width - sharp * sharp).max(0.0).sqrt();
                assert!(
                    (got - want).abs() < 0.15 * want,
                    "{:?} {:?} R = {spread}: edge {got:.4} wide, the diffusion's {want:.4}",
                    s.method,
                    s.light_res
                );
            }
        }
    }
}

/// MSPP with one slice per pass blurs after every slice as half-angle does: the same picture,
/// with soft shadows and shading.
#[test]
fn mspp_with_one_slice_per_pass_is_half_angle_with_soft_shadows_and_shading() {
    let Some(ctx) = gpu() else { return };
    let vol = small_mri();
    let tf = TransferFunction::default_for(vol.modality);
    for (shading, spread) in [(0.0, 0.05), (1.0, 0.0), (1.0, 0.1)] {
        let sc = Scene {
            shading,
            soft_shadows: spread,
            ..Scene::default()
        };
        let (has, _) = render(&ctx, &vol, &tf, &sc, &settings(Method::HalfAngle, 128, 1));
        assert_shows_something(&has);
        for variant in [MsppVariant::Prefix, MsppVariant::Paper] {
            let s = RenderSettings {
                variant,
                ..settings(Method::Mspp, 128, 1)
            };
            let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
            let d = max_diff(&img, &has);
            assert!(
                d <= SAME_MODEL_MAX_DIFF,
                "S {shading} R {spread} {variant:?}: {d} levels from half-angle"
            );
        }
    }
}

/// Shading where the gradient vanishes or is cut: inside uniform matter the picture is the
/// unshaded one; a cut face through dense matter is lit (its gradient, with what is cut away
/// taken as 0, faces out of the cut), not black; the gradient texture gives what six samples
/// give, but for the filter's rounding.
#[test]
fn shading_holds_where_the_gradient_vanishes_or_is_cut() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    let (tf, _) = uniform_tf(0.02);
    let plain = Scene::default();
    let shaded = Scene {
        shading: 1.0,
        ..plain
    };
    let s = settings(Method::Mspp, 64, 4);
    let (a, _) = render(&ctx, &vol, &tf, &plain, &s);
    let (b, _) = render(&ctx, &vol, &tf, &shaded, &s);
    // Inside, the gradient vanishes (w = 0: unshaded, no NaN from normalising it); the box's
    // faces are where values fall to 0 outside, so the samples within a voxel of a face are
    // shaded: the pictures differ there alone (measured: 24.6 dB apart at 64 slices).
    let psnr = mspp::metrics::psnr(&a, &b);
    assert!(
        psnr > 20.0 && a != b,
        "uniform cube: {psnr:.1} dB shaded against plain"
    );
    // A cut face through the dense head: brighter shaded than black.
    let head = small_mri();
    let htf = TransferFunction::default_for(head.modality);
    let cut = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.5, 0.5], [-1.0, -0.3, -0.5]).unwrap()],
    )
    .unwrap();
    let face = Scene {
        cut,
        shading: 1.0,
        ..Scene::default()
    };
    let (img, _) = render(&ctx, &head, &htf, &face, &s);
    let (unshaded, _) = render(
        &ctx,
        &head,
        &htf,
        &Scene {
            shading: 0.0,
            ..face
        },
        &s,
    );
    let mean = |i: &image::RgbImage| {
        i.as_raw().iter().map(|&v| v as f64).sum::<f64>() / i.as_raw().len() as f64
    };
    assert!(
        mean(&img) > 0.5 * mean(&unshaded),
        "the cut face went dark: {:.1} shaded, {:.1} unshaded",
        mean(&img),
        mean(&unshaded)
    );
    // The gradient texture and the six samples agree.
    for sc in [shaded, face] {
        let volume = if sc.cut.is_whole() { &vol } else { &head };
        let t = if sc.cut.is_whole() { &tf } else { &htf };
        let (fly, _) = render(&ctx, volume, t, &sc, &s);
        let tex = RenderSettings {
            gradient: mspp::model::settings::Gradient::Texture,
            ..s
        };
        let (texture, st) = render(&ctx, volume, t, &sc, &tex);
        let off = fly
            .as_raw()
            .iter()
            .zip(texture.as_raw())
            .filter(|(a, b)| a.abs_diff(**b) > 1)
            .count();
        // The same central differences, filtered apart: the texture's (f16 differences,
        // interpolated) and the six samples' (interpolated, differenced) round differently in
        // the hardware's filter weights, which the highlight's 20th power amplifies (measured on
        // the half-size MRI head: at most 5 levels, in 0.3-0.5% of the values; the uniform cube
        // and the head CT within one).
        let d = max_diff(&fly, &texture);
        assert!(
            d <= 6 && off * 100 <= fly.as_raw().len(),
            "{d} levels, {off} values over one"
        );
        assert!(
            st.buffers.iter().any(|b| b.0 == "volume gradient"),
            "counted in the GPU bytes"
        );
    }
}

/// Where soft shadows could break: near the half-angle flip (the blur's direction turns with the
/// light), light along the view, a spread wider than the volume, 32 slices per pass with a blur:
/// each renders, MSPP within a few levels of half-angle where they share the discretisation
/// (m = 1), and a wide spread lights the volume nearly evenly.
#[test]
fn soft_shadows_hold_where_slicing_could_break() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let cam = Scene::default().camera;
    for (what, light) in [
        ("flip +", cam.azimuth + 100.0),
        ("flip -", cam.azimuth + 80.0),
        ("along the view", cam.azimuth),
    ] {
        let sc = Scene {
            light: Light {
                azimuth: light,
                elevation: cam.elevation,
            },
            soft_shadows: 0.05,
            ..Scene::default()
        };
        let (has, _) = render(&ctx, &vol, &tf, &sc, &settings(Method::HalfAngle, 128, 1));
        let (m1, _) = render(&ctx, &vol, &tf, &sc, &settings(Method::Mspp, 128, 1));
        assert_shows_something(&has);
        assert!(max_diff(&has, &m1) <= SAME_MODEL_MAX_DIFF, "{what}");
    }
    // Wider than the volume: the shadows spread to nearly nothing, the picture is nearly that
    // without shadows' contrast but dimmer by what the matter absorbs on average.
    let wide = Scene {
        soft_shadows: 2.0,
        ..Scene::default()
    };
    let (img, st) = render(&ctx, &vol, &tf, &wide, &settings(Method::Mspp, 128, 4));
    assert_shows_something(&img);
    assert!(st.light_size.unwrap()[0] <= 8192);
    // 32 slices per pass (packed) with a blur between passes.
    let soft = Scene {
        soft_shadows: 0.05,
        ..Scene::default()
    };
    let (packed, st) = render(&ctx, &vol, &tf, &soft, &settings(Method::Mspp, 256, 32));
    assert_eq!(st.spp, 32);
    assert_shows_something(&packed);
}

/// Each method against the ground truth with local shading and with soft shadows of two
/// spreads, on the blobs over their floor and the halved MRI head: nearer the truth with every
/// doubling of the slices (a wide spread may plateau past 128), within the bound at 256, and MSPP's group blur (m = 4) within the
/// issue's loss of half-angle's per-slice blur. View-aligned draws no shadows: shaded only.
#[test]
fn shaded_and_soft_shadowed_methods_match_the_truth_and_improve_with_slices() {
    let Some(ctx) = gpu() else { return };
    let lights = [
        ("S 1", 1.0, 0.0, SHADED_MIN_PSNR),
        ("R 0.05", 0.0, 0.05, SOFT_MIN_PSNR),
        ("R 0.2", 0.0, 0.2, SOFT_MIN_PSNR),
    ];
    for (name, vol) in [("blobs", blobs()), ("mri/2", small_mri())] {
        let tf = TransferFunction::default_for(vol.modality);
        let mut r = renderer(&ctx, &vol, &tf, SIZE);
        for (light, shading, soft, min) in lights {
            let lit = Scene {
                shading,
                soft_shadows: soft,
                ..Scene::default()
            };
            let truth = reference(&format!("{name} {light}"), &vol, &tf, &lit);
            let unlit = Scene {
                shadows: false,
                ..lit
            };
            let unlit_truth = (shading > 0.0)
                .then(|| reference(&format!("{name} {light} unshadowed"), &vol, &tf, &unlit));
            let mut at_256 = Vec::new();
            for (method, m) in [
                (Method::HalfAngle, 1),
                (Method::Mspp, 4),
                (Method::ViewAligned, 1),
            ] {
                let (sc, truth) = match (method, &unlit_truth) {
                    (Method::ViewAligned, Some(t)) => (unlit, t),
                    (Method::ViewAligned, None) => continue,
                    _ => (lit, &truth),
                };
                let mut last = 0.0;
                for n in [64, 128, 256] {
                    r.render(&sc, &settings(method, n, m)).unwrap();
                    let p = psnr(&r.read_rgb8().unwrap(), truth);
                    eprintln!("{name} {light} {method:?} m={m} N={n}: {p:.2} dB");
                    // A wide spread's plateau (SOFT_PLATEAU_DB) past 128 slices.
                    let slack = if soft > 0.1 && n > 128 {
                        SOFT_PLATEAU_DB
                    } else {
                        0.0
                    };
                    assert!(
                        p > last - slack,
                        "{name} {light} {method:?}: PSNR fell from {last:.2} to {p:.2} at N={n}"
                    );
                    last = p;
                }
                assert!(
                    last >= min,
                    "{name} {light} {method:?}: {last:.2} dB at N=256, want {min}"
                );
                at_256.push(last);
            }
            assert!(
                at_256[1] >= at_256[0] - SOFT_GROUP_MAX_LOSS_DB,
                "{name} {light}: MSPP m=4 {:.2} dB, half-angle {:.2}",
                at_256[1],
                at_256[0]
            );
        }
    }
}
