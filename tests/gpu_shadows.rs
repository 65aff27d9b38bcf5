//! Half-angle slicing and MSPP with volume shadows (issue 3): agreement with each other, accuracy
//! against the ground truth, pass counts, and the cases where slicing methods break.

mod common;

use common::*;
use mspp::metrics::{max_diff, psnr};
use mspp::volume::synthetic;
use mspp::{
    Camera, Integration, Light, LightPrecision, Method, MsppVariant, RenderSettings, Scene,
    ShadowEstimator, SliceCount, TransferFunction,
};

fn has(n: u32) -> RenderSettings {
    RenderSettings {
        method: Method::HalfAngle,
        slices: SliceCount::Fixed(n),
        ..Default::default()
    }
}

fn mspp(n: u32, m: u32, variant: MsppVariant) -> RenderSettings {
    RenderSettings {
        method: Method::Mspp,
        slices: SliceCount::Fixed(n),
        spp: m,
        variant,
        ..Default::default()
    }
}

fn scene(shadows: bool) -> Scene {
    Scene {
        shadows,
        ..Scene::default()
    }
}

#[test]
fn mspp_agrees_with_half_angle_for_every_m() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    // 100 slices: not a multiple of 3, 6, 7, 8, 16 or 32, so most m end on a short pass.
    let n = 100;
    for (shadows, integration) in [
        (true, Integration::Point),
        (false, Integration::Point),
        (true, Integration::Preintegrated),
        (false, Integration::Preintegrated),
    ] {
        let sc = scene(shadows);
        let with = |s: RenderSettings| RenderSettings { integration, ..s };
        let (base, _) = render(&ctx, &vol, &tf, &sc, &with(has(n)));
        assert_shows_something(&base);
        for m in (1..=8).chain([16, 32]) {
            for variant in [MsppVariant::Prefix, MsppVariant::Paper] {
                let (img, st) = render(&ctx, &vol, &tf, &sc, &with(mspp(n, m, variant)));
                let d = max_diff(&img, &base);
                assert!(
                    d <= SAME_MODEL_MAX_DIFF,
                    "shadows {shadows}, {integration:?}, m={m}, {variant:?}: {d} levels from half-angle"
                );
                // The blobs' light buffer is about the image's size: prefix shares render
                // passes wherever the eye buffer fits beside the m light attachments.
                let shares = shadows && variant == MsppVariant::Prefix && m <= 7;
                assert_eq!(st.fused, shares, "m={m} {variant:?} shadows {shadows}");
            }
        }
    }
}

#[test]
fn shadowed_methods_match_ground_truth_and_improve_with_slices() {
    let Some(ctx) = gpu() else { return };
    for (name, vol) in [("blobs", blobs()), ("mri/2", small_mri())] {
        let tf = TransferFunction::default_for(vol.modality);
        let sc = scene(true);
        let truth = reference(name, &vol, &tf, &sc);
        for (method, integration) in [
            ("half-angle", Integration::Point),
            ("mspp", Integration::Point),
            ("mspp-paper", Integration::Point),
            ("half-angle", Integration::Preintegrated),
            ("mspp", Integration::Preintegrated),
        ] {
            let mut last = 0.0;
            for n in [64, 128, 256] {
                let s = match method {
                    "half-angle" => has(n),
                    "mspp" => mspp(n, 8, MsppVariant::Prefix),
                    _ => mspp(n, 4, MsppVariant::Paper),
                };
                let s = RenderSettings { integration, ..s };
                let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
                let p = psnr(&img, &truth);
                eprintln!(
                    "{name} {method} {integration:?} N={n}: {p:.2} dB (max diff {})",
                    max_diff(&img, &truth)
                );
                assert!(
                    p > last,
                    "{name} {method}: PSNR fell from {last:.2} to {p:.2} at N={n}"
                );
                last = p;
            }
            assert!(
                last >= SHADOW_MIN_PSNR,
                "{name} {method}: {last:.2} dB at N=256"
            );
        }
    }
}

#[test]
fn midpoint_estimator_beats_plain() {
    let Some(ctx) = gpu() else { return };
    for (name, vol) in [("blobs", blobs()), ("mri/2", small_mri())] {
        let tf = TransferFunction::default_for(vol.modality);
        let sc = scene(true);
        let truth = reference(name, &vol, &tf, &sc);
        for method in [Method::HalfAngle, Method::Mspp] {
            let mut s = RenderSettings {
                method,
                slices: SliceCount::Fixed(128),
                ..Default::default()
            };
            let (mid, _) = render(&ctx, &vol, &tf, &sc, &s);
            s.estimator = ShadowEstimator::Plain;
            let (plain, _) = render(&ctx, &vol, &tf, &sc, &s);
            let (pm, pp) = (psnr(&mid, &truth), psnr(&plain, &truth));
            eprintln!("{name} {method:?}: midpoint {pm:.2} dB, plain {pp:.2} dB");
            assert!(
                pm > pp + 0.5,
                "{name} {method:?}: midpoint {pm:.2} vs plain {pp:.2}"
            );
        }
    }
}

#[test]
fn pass_and_draw_counts_follow_the_algorithms() {
    let Some(ctx) = gpu() else { return };
    let vol = synthetic::sphere(32);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let n = 50;
    let on = scene(true);
    let off = scene(false);
    // The algorithms' own counts: no early-termination masks among them.
    let has = |n| RenderSettings {
        terminate: false,
        ..has(n)
    };
    let mspp = |n, m, v| RenderSettings {
        terminate: false,
        ..mspp(n, m, v)
    };
    let (_, s) = render(&ctx, &vol, &tf, &on, &has(n));
    // Slices that miss what the TF shows are dropped; the counts hold for those drawn.
    let d = s.drawn_slices;
    assert!(
        d > 0 && d < n,
        "the sphere leaves empty slices at both ends: {d} of {n} drawn"
    );
    assert_eq!((s.passes, s.draw_calls), (2 * d, 2 * d));
    let (_, s) = render(&ctx, &vol, &tf, &off, &has(n));
    assert_eq!((s.passes, s.draw_calls), (d, d));
    for m in [1, 3, 4, 8, 16, 32] {
        let g = d.div_ceil(m);
        let (_, s) = render(&ctx, &vol, &tf, &on, &mspp(n, m, MsppVariant::Paper));
        assert_eq!(s.passes, 3 * g, "paper m={m}");
        assert_eq!(s.draw_calls, 3 * g, "paper m={m}");
        let (_, s) = render(&ctx, &vol, &tf, &on, &mspp(n, m, MsppVariant::Prefix));
        assert_eq!(s.passes, 2 * g, "prefix m={m}");
        // One slice draw per light and eye pass; packed layouts (m > 8) add a seed draw per
        // light pass but the first, unpacked ones seed by copying a layer.
        let seeds = if m > 8 { g - 1 } else { 0 };
        assert_eq!(s.draw_calls, 2 * g + seeds, "prefix m={m}");
        let (_, s) = render(&ctx, &vol, &tf, &off, &mspp(n, m, MsppVariant::Prefix));
        assert_eq!((s.passes, s.draw_calls), (g, g), "no shadows m={m}");
    }
    // Nothing visible: one clearing pass, no draws.
    let (img, s) = render(
        &ctx,
        &synthetic::zero(8),
        &tf,
        &on,
        &mspp(n, 4, MsppVariant::Prefix),
    );
    assert_eq!((s.drawn_slices, s.passes, s.draw_calls), (0, 1, 0));
    assert!(img.as_raw().iter().all(|&v| v == 0));
    // Shared render passes (the blobs fill the image): group 0's light pass, each group's eye
    // pass with the next group's light pass, the last eye pass.
    let vol = blobs();
    for m in [1, 3, 4, 7] {
        let (_, s) = render(&ctx, &vol, &tf, &on, &mspp(n, m, MsppVariant::Prefix));
        let g = s.drawn_slices.div_ceil(m);
        assert!(s.fused, "m={m}");
        assert_eq!((s.passes, s.draw_calls), (g + 1, 2 * g), "shared m={m}");
    }
}

/// A light buffer taller and wider than the image: the shared render passes grow the eye buffer
/// to the light buffer's size, and everything must still land where half-angle puts it: the
/// picture, and the light left after the last slice (the attenuation inset).
#[test]
fn shared_passes_with_a_light_buffer_larger_than_the_image() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let sc = scene(true);
    let draw = |s: &RenderSettings| {
        let mut r = renderer(&ctx, &vol, &tf, (96, 80));
        let st = r.render(&sc, s).unwrap();
        (
            r.read_rgb8().unwrap(),
            r.read_attenuation().unwrap().unwrap(),
            st,
        )
    };
    let res = |mut s: RenderSettings| {
        s.light_res = Some(150);
        s
    };
    let (base, base_att, _) = draw(&res(has(90)));
    assert_shows_something(&base);
    for m in [2, 5] {
        let (img, att, st) = draw(&res(mspp(90, m, MsppVariant::Prefix)));
        assert!(st.fused, "m={m}");
        let [lw, lh] = st.light_size.unwrap();
        assert!(lw.max(lh) == 150 && (lw > 96 || lh > 80), "light {lw}x{lh}");
        let eye = st.buffers.iter().find(|b| b.0 == "eye buffer").unwrap().1;
        assert!(
            eye > 96 * 80 * 8,
            "eye buffer grown to the light's size: {eye} bytes"
        );
        let d = max_diff(&img, &base);
        assert!(
            d <= SAME_MODEL_MAX_DIFF,
            "m={m}: {d} levels from half-angle"
        );
        assert_eq!(att.dimensions(), base_att.dimensions());
        let da = att
            .as_raw()
            .iter()
            .zip(base_att.as_raw())
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(da <= 1, "m={m}: final light {da} levels from half-angle's");
        assert!(
            att.as_raw().iter().any(|&v| v < 128),
            "the blobs cast a shadow"
        );
    }
}

/// The default camera and a light 60 degrees up, turned in azimuth until `c.l = cl`.
fn flip_scene(cl: f64) -> Scene {
    let cam = Camera::default();
    let (ce, le) = (cam.elevation.to_radians(), 60f64.to_radians());
    let cos_daz = (cl - ce.sin() * le.sin()) / (ce.cos() * le.cos());
    let scene = Scene {
        camera: cam,
        light: Light {
            azimuth: cam.azimuth + cos_daz.acos().to_degrees(),
            elevation: 60.0,
        },
        ..Scene::default()
    };
    let c = scene.camera.eye().normalize();
    assert!((c.dot(scene.light.dir()) - cl).abs() < 1e-9);
    scene
}

#[test]
fn stable_across_the_half_angle_axis_flip() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let (before, after) = (flip_scene(0.02), flip_scene(-0.02));
    let tb = reference("flip+", &vol, &tf, &before);
    let ta = reference("flip-", &vol, &tf, &after);
    let (hb, _) = render(&ctx, &vol, &tf, &before, &has(512));
    let (ha, _) = render(&ctx, &vol, &tf, &after, &has(512));
    for s in [
        has(512),
        // m = 8 draws eye and light passes apart, m = 6 shares them: both blend orders each.
        mspp(512, 8, MsppVariant::Prefix),
        mspp(512, 6, MsppVariant::Prefix),
        mspp(512, 4, MsppVariant::Paper),
    ] {
        let (ib, sb) = render(&ctx, &vol, &tf, &before, &s);
        let (ia, sa) = render(&ctx, &vol, &tf, &after, &s);
        assert!(
            sb.front_to_back && !sa.front_to_back,
            "the blend order must flip"
        );
        let shares = s.method == Method::Mspp && s.variant == MsppVariant::Prefix && s.spp <= 7;
        assert!(sb.fused == shares && sa.fused == shares, "m={}", s.spp);
        for (img, base, side) in [(&ib, &hb, "+0.02"), (&ia, &ha, "-0.02")] {
            let d = max_diff(img, base);
            assert!(
                d <= SAME_MODEL_MAX_DIFF,
                "{:?} m={} at {side}: {d} levels from half-angle",
                s.variant,
                s.spp
            );
        }
        let (pb, pa, pab) = (psnr(&ib, &tb), psnr(&ia, &ta), psnr(&ia, &ib));
        eprintln!(
            "{:?} flip: +0.02 {pb:.2} dB, -0.02 {pa:.2} dB, between {pab:.2} dB",
            s.method
        );
        assert!(pb >= SHADOW_MIN_PSNR && pa >= SHADOW_MIN_PSNR);
        // The two scenes differ by a 2.3 degree light move: the images must too, only a little.
        assert!(
            pab >= SHADOW_MIN_PSNR,
            "images either side of the flip differ: {pab:.2} dB"
        );
    }
}

/// (what, volume, TF, scene, N, m, least PSNR against the truth).
type Case<'a> = (
    &'a str,
    &'a mspp::Volume,
    &'a TransferFunction,
    Scene,
    u32,
    u32,
    Option<f64>,
);

#[test]
fn survives_degenerate_scenes() {
    let Some(ctx) = gpu() else { return };
    let blob = blobs();
    let syn = TransferFunction::preset("synthetic").unwrap();
    let opaque = TransferFunction::preset("opaque").unwrap();
    let opposite = Scene {
        light: Light {
            azimuth: 30.0 + 180.0,
            elevation: -20.0,
        },
        ..Scene::default()
    };
    let along = Scene {
        light: Light {
            azimuth: 30.0,
            elevation: 20.0,
        },
        ..Scene::default()
    };
    // (what, volume, TF, scene, N, m, least PSNR against the truth). N = 1, m > N and a fully
    // opaque TF are far from the integral by construction (one slice; a hard surface sliced
    // into wood grain): there the methods must still agree with each other and stay finite.
    let thin = synthetic::thin_slab(64);
    let zero = synthetic::zero(16);
    let cases: Vec<Case> = vec![
        (
            "light opposite the camera",
            &blob,
            &syn,
            opposite,
            256,
            4,
            Some(SHADOW_MIN_PSNR),
        ),
        (
            "light along the camera",
            &blob,
            &syn,
            along,
            256,
            4,
            Some(LIGHT_ALONG_VIEW_MIN_PSNR),
        ),
        ("one slice", &blob, &syn, Scene::default(), 1, 4, None),
        ("m > N", &blob, &syn, Scene::default(), 5, 16, None),
        // 1/64 thick: the slices must be closer than the slab is thin.
        (
            "1-voxel-thin volume",
            &thin,
            &syn,
            Scene::default(),
            512,
            8,
            Some(SHADOW_MIN_PSNR),
        ),
        ("opaque TF", &blob, &opaque, Scene::default(), 128, 8, None),
        (
            "all-zero volume",
            &zero,
            &syn,
            Scene::default(),
            64,
            8,
            Some(f64::INFINITY),
        ),
    ];
    for (what, vol, tf, sc, n, m, min_psnr) in cases {
        let truth = reference(what, vol, tf, &sc);
        let (base, _) = render(&ctx, vol, tf, &sc, &has(n));
        if min_psnr != Some(f64::INFINITY) {
            assert_shows_something(&base);
        }
        for s in [
            mspp(n, m, MsppVariant::Prefix),
            mspp(n, m, MsppVariant::Paper),
        ] {
            let (img, _) = render(&ctx, vol, tf, &sc, &s);
            let d = max_diff(&img, &base);
            assert!(
                d <= SAME_MODEL_MAX_DIFF,
                "{what} {:?}: {d} levels from half-angle",
                s.variant
            );
        }
        let p = psnr(&base, &truth);
        eprintln!("{what}: {p:.2} dB against the ground truth");
        if let Some(min) = min_psnr {
            assert!(p >= min, "{what}: {p:.2} dB, need {min}");
        }
    }
}

#[test]
fn light_precision_is_chosen_by_measured_error() {
    let Some(ctx) = gpu() else { return };
    let f32_ok = ctx
        .features
        .contains(wgpu::Features::FLOAT32_BLENDABLE | wgpu::Features::FLOAT32_FILTERABLE);
    assert_eq!(
        LightPrecision::Auto.format(&ctx.caps).unwrap(),
        if f32_ok {
            mspp::model::caps::LightFormat::Float32
        } else {
            mspp::model::caps::LightFormat::Float16
        }
    );
    if !f32_ok {
        common::skipped_part(
            "the f32 light buffer against f16 and unorm8",
            "the adapter cannot blend and filter f32 textures",
        );
        return;
    }
    // Many slices through a translucent medium: each slice's light transmittance is within
    // 1/2000 of 1, which 8 bits round to 1 and f16 to 1 or 1 - 2^-11.
    let vol = blobs();
    let tf = TransferFunction::preset("gray").unwrap();
    let sc = scene(true);
    let truth = reference("blobs gray", &vol, &tf, &sc);
    let q = |prec| {
        let s = RenderSettings {
            light_precision: prec,
            ..mspp(1024, 8, MsppVariant::Prefix)
        };
        let (img, _) = render(&ctx, &vol, &tf, &sc, &s);
        let q = psnr(&img, &truth);
        eprintln!("light precision {prec:?}: {q:.2} dB");
        q
    };
    let (p8, p16, p32) = (
        q(LightPrecision::Unorm8),
        q(LightPrecision::Float16),
        q(LightPrecision::Float32),
    );
    assert!(
        p32 > p16 + 3.0 && p32 > p8 + 3.0,
        "f32 {p32:.2}, f16 {p16:.2}, unorm8 {p8:.2}"
    );
}

/// The light's footprint, and so the light buffer's size, changes as the light orbits; the light
/// textures must be kept (not reallocated frame after frame) and still give the picture a fresh
/// renderer gives.
#[test]
fn orbiting_the_light_keeps_its_textures() {
    let Some(ctx) = gpu() else { return };
    let vol = blobs();
    let tf = TransferFunction::default_for(vol.modality);
    let lit = |az: f64| Scene {
        light: Light {
            azimuth: az,
            elevation: 45.0,
        },
        ..scene(true)
    };
    for s in [
        has(64),
        mspp(64, 4, MsppVariant::Prefix),
        mspp(64, 4, MsppVariant::Paper),
        mspp(64, 16, MsppVariant::Prefix),
    ] {
        let mut r = renderer(&ctx, &vol, &tf, SIZE);
        let mut sizes = std::collections::BTreeSet::new();
        let azs: Vec<f64> = (0..12).map(|i| 100.0 + 4.0 * i as f64).collect();
        for &az in &azs {
            sizes.insert(r.render(&lit(az), &s).unwrap().light_size.unwrap());
        }
        let what = format!("{:?} {:?} m={}", s.method, s.variant, s.spp);
        assert!(
            sizes.len() >= 3,
            "{what}: the orbit changes the light size: {sizes:?}"
        );
        assert!(
            r.shadow_target_rebuilds() <= 3,
            "{what}: {} allocations for {} light sizes",
            r.shadow_target_rebuilds(),
            sizes.len()
        );
        let last = lit(*azs.last().unwrap());
        let kept = r.read_rgb8().unwrap();
        let (fresh, _) = render(&ctx, &vol, &tf, &last, &s);
        let d = max_diff(&kept, &fresh);
        assert!(d <= 1, "{what}: {d} levels from a fresh renderer");
    }
}

/// `--slices auto` stops where more slices stop paying: never more than Nyquist's count, and its
/// picture within 1 level RMS of its doubling's, so within about 2 of the Nyquist count's (a
/// geometric sum: 42.1 dB), measured here on the full image rather than the probe's.
#[test]
fn auto_slices_stop_where_more_stop_paying() {
    let Some(ctx) = gpu() else { return };
    for (name, vol) in [("blobs", blobs()), ("mri/2", small_mri())] {
        let tf = TransferFunction::default_for(vol.modality);
        let sc = scene(true);
        let truth = reference(name, &vol, &tf, &sc);
        let at = |slices| {
            let s = RenderSettings {
                slices,
                ..Default::default()
            };
            render(&ctx, &vol, &tf, &sc, &s)
        };
        let (auto, sa) = at(SliceCount::Auto);
        let (nyq, sn) = at(SliceCount::Nyquist);
        let (pa, pn, between) = (psnr(&auto, &truth), psnr(&nyq, &truth), psnr(&auto, &nyq));
        eprintln!(
            "{name}: auto {} slices {pa:.2} dB, nyquist {} slices {pn:.2} dB, between {between:.2} dB",
            sa.slices, sn.slices
        );
        assert!(
            sa.slices <= sn.slices,
            "{name}: auto {} > nyquist {}",
            sa.slices,
            sn.slices
        );
        assert!(
            between >= 42.1,
            "{name}: auto is {between:.2} dB from nyquist"
        );
        // The ground truth: what auto gives up is bounded by what it stays near.
        assert!(
            pa >= pn.min(between) - 3.0,
            "{name}: auto {pa:.2} dB vs nyquist {pn:.2} dB"
        );
    }
}

/// Light segments are cut at the box as eye segments are (`segments_are_cut_at_the_box`): with the
/// light along z through a uniform cube, the light leaving it is `exp(-sigma e_z)` on every light
/// ray, whatever the slice count and however the planes fall against the faces, since the light
/// segments tile each ray from the box to the box. Uncut, a ray's first and last segments stand for
/// half a segment each whatever lies there, and with few slices (long segments) the light left is
/// several levels off. Read as the 8-bit attenuation image, away from the footprint's edge.
#[test]
fn light_segments_are_cut_at_the_box() {
    let Some(ctx) = gpu() else { return };
    let vol = uniform_cube();
    // Optical depth about 1.2 across the cube: light left about 0.3, where a part in ten of the
    // depth is about nine levels.
    let (tf, sigma) = uniform_tf(0.0047);
    let expected = 255.0 * (-sigma * vol.extent()[2]).exp();
    let sc = Scene {
        light: Light {
            azimuth: 0.0,
            elevation: 0.0,
        },
        ..scene(true)
    };
    let mut r = renderer(&ctx, &vol, &tf, SIZE);
    let integrations = [Integration::Point, Integration::Preintegrated];
    for (n, integration) in [6, 8, 11, 16, 32]
        .into_iter()
        .flat_map(|n| integrations.map(|i| (n, i)))
    {
        for s in [
            has(n),
            mspp(n, 4, MsppVariant::Prefix),
            mspp(n, 3, MsppVariant::Paper),
        ] {
            let s = RenderSettings { integration, ..s };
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
                "{:?} {:?} {integration:?} N={n}: light left {worst:.1} levels from \
                 exp(-sigma e_z) = {expected:.1}",
                s.method,
                s.variant
            );
        }
    }
}
