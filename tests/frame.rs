//! Frame setup on the CPU (no GPU): what it decides for a frame (the sweep and order, the slice
//! count, what slices are cut from, the plan, the uniforms and the pipeline variant), and every
//! one of its refusals.

mod common;

use common::{LAVAPIPE, SMALL};

use glam::DVec3;
use mspp::error::Error;
use mspp::model::caps::DeviceCaps;
use mspp::plan::{BlendOrder, Pass, Step};
use mspp::render::boxes::SliceSource;
use mspp::render::cache::BoundedCache;
use mspp::render::frame::{footprint, FrameRequest, FrameSetup, Purpose};
use mspp::{
    EmptySpace, Integration, LightPrecision, Method, RenderSettings, Scene, SliceCount,
    TransferFunction, Volume,
};

fn blobs() -> (Volume, TransferFunction) {
    let vol = mspp::volume::synthetic::blobs_over_floor(32);
    let tf = TransferFunction::preset("synthetic").unwrap();
    (vol, tf)
}

fn mspp_at(n: u32, m: u32) -> RenderSettings {
    RenderSettings {
        method: Method::Mspp,
        slices: SliceCount::Fixed(n),
        spp: m,
        ..RenderSettings::default()
    }
}

/// What `View::begin` would decide for this volume and request, on the CPU: the one check of
/// the scene and the settings, then the frame's setup.
fn setup(
    caps: &DeviceCaps,
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    s: &RenderSettings,
    incoming: Option<[u32; 2]>,
    purpose: Purpose,
) -> mspp::Result<FrameSetup> {
    let (scene, s) = (scene.check()?, s.check(caps)?);
    let req = FrameRequest {
        caps,
        volume: vol,
        scene: &scene,
        settings: &s,
        layers: &[],
        image: [128, 96],
        incoming,
        purpose,
    };
    common::frame_setup(&req, tf).map(|f| f.0)
}

fn picture(s: &RenderSettings) -> mspp::Result<FrameSetup> {
    let (vol, tf) = blobs();
    setup(
        &LAVAPIPE,
        &vol,
        &tf,
        &Scene::default(),
        s,
        None,
        Purpose::Picture,
    )
}

#[test]
fn a_frame_is_decided_whole_on_the_cpu() {
    let f = picture(&mspp_at(64, 4)).unwrap();
    let (forward, _, _) = Scene::default().camera.basis();
    // The default scene looks toward the light's side: half-angle axis, front to back.
    assert_eq!(f.slicing.order, BlendOrder::FrontToBack);
    let s = f.slicing.sweep;
    assert!((s.length() - 1.0).abs() < 1e-12 && s.dot(forward) > 0.0);
    assert_eq!(f.requested, 64);
    assert_eq!(f.source, SliceSource::Visible(EmptySpace::Bricks));
    assert!(f.plan.slices > 0 && f.plan.slices <= 64);
    assert_eq!(f.plan.m, 4);
    assert_eq!(f.variant.layout, f.plan.shadow.map(|p| p.layout));
    assert!(f.variant.midpoint && !f.variant.preintegrated && !f.variant.clipped);
    // The uniforms say what the plan and slicing do.
    let u = &f.uniforms;
    assert_eq!(u.group[0], 4);
    assert_eq!(u.sweep[..3], [s.x as f32, s.y as f32, s.z as f32]);
    let size = f.plan.shadow.unwrap().size;
    assert_eq!(u.light_rect[..2], [size[0] as f32, size[1] as f32]);
    assert!(u.light_rect[2] >= u.light_rect[0] && u.light_rect[3] >= u.light_rect[1]);
    // A whole volume keeps every sample.
    assert_eq!(u.clip_z, [-f32::MAX, f32::MAX, -f32::MAX, f32::MAX]);
    // The light canvas the view keeps goes into the uniforms, and nothing else changes.
    let mut g = f.clone();
    g.set_light_canvas([512, 256]);
    assert_eq!(g.uniforms.light_rect[2..], [512.0, 256.0]);
    assert_eq!(g.uniforms.light_rect[..2], f.uniforms.light_rect[..2]);
}

#[test]
fn the_lit_rule_decides_shadows_once() {
    for (method, shadows, lit) in [
        (Method::ViewAligned, true, false),
        (Method::HalfAngle, true, true),
        (Method::Mspp, true, true),
        (Method::Mspp, false, false),
    ] {
        let s = RenderSettings {
            method,
            ..mspp_at(32, 4)
        };
        assert_eq!(s.lit(shadows), lit, "{method:?} {shadows}");
        let (vol, tf) = blobs();
        let scene = Scene {
            shadows,
            ..Scene::default()
        };
        let f = setup(&LAVAPIPE, &vol, &tf, &scene, &s, None, Purpose::Picture).unwrap();
        assert_eq!(f.plan.shadow.is_some(), lit, "{method:?} {shadows}");
        assert_eq!(f.variant.layout.is_some(), lit, "{method:?} {shadows}");
    }
}

#[test]
fn slice_counts_fixed_nyquist_and_auto() {
    let (vol, _) = blobs();
    let scene = Scene::default().check().unwrap();
    let count = |slices| {
        let s = RenderSettings {
            slices,
            ..mspp_at(1, 4)
        }
        .check(&LAVAPIPE)
        .unwrap();
        let req = FrameRequest {
            caps: &LAVAPIPE,
            volume: &vol,
            scene: &scene,
            settings: &s,
            layers: &[],
            image: [64, 64],
            incoming: None,
            purpose: Purpose::Picture,
        };
        let slicing = req.slicing();
        let mut asked = None;
        let n = req
            .slice_count(&slicing, |nyquist| {
                asked = Some(nyquist);
                Ok(40)
            })
            .unwrap();
        (n, asked, slicing.nyquist)
    };
    let (n, asked, nyquist) = count(SliceCount::Fixed(77));
    assert_eq!((n, asked), (77, None), "a fixed count probes nothing");
    assert!(nyquist >= 64, "two slices per voxel crossed: {nyquist}");
    assert_eq!(count(SliceCount::Nyquist).0, nyquist);
    assert_eq!(count(SliceCount::Auto), (40, Some(nyquist), nyquist));
}

#[test]
fn bad_settings_are_refused_before_anything_is_decided() {
    let cases: Vec<(&str, &DeviceCaps, RenderSettings)> = vec![
        ("no slices", &LAVAPIPE, mspp_at(0, 4)),
        (
            "too many slices",
            &LAVAPIPE,
            mspp_at(mspp::model::settings::MAX_SLICES + 1, 4),
        ),
        ("no slices per pass", &LAVAPIPE, mspp_at(64, 0)),
        (
            "more slices per pass than attachments hold",
            &LAVAPIPE,
            mspp_at(64, 33),
        ),
        ("16 per pass at f16 on 32 bytes", &SMALL, mspp_at(64, 17)),
        (
            "a light buffer of no texels",
            &LAVAPIPE,
            RenderSettings {
                light_res: Some(0),
                ..mspp_at(64, 4)
            },
        ),
        (
            "a light buffer past the device's textures",
            &SMALL,
            RenderSettings {
                light_res: Some(4096),
                ..mspp_at(64, 4)
            },
        ),
        (
            "f32 light where f32 does not blend",
            &SMALL,
            RenderSettings {
                light_precision: LightPrecision::Float32,
                ..mspp_at(64, 4)
            },
        ),
    ];
    let (vol, tf) = blobs();
    for (what, caps, s) in cases {
        let e = setup(
            caps,
            &vol,
            &tf,
            &Scene::default(),
            &s,
            None,
            Purpose::Picture,
        )
        .expect_err(what);
        assert_eq!(
            s.check(caps).unwrap_err().to_string(),
            e.to_string(),
            "{what}"
        );
        assert!(
            matches!(
                e,
                Error::SliceCount(..)
                    | Error::SlicesPerPass(..)
                    | Error::LightRes(..)
                    | Error::Gpu(_)
            ),
            "{what}: {e}"
        );
    }
    // View-aligned and half-angle take no slices per pass: a 0 there is no error.
    for method in [Method::ViewAligned, Method::HalfAngle] {
        let s = RenderSettings {
            method,
            ..mspp_at(64, 0)
        };
        assert!(picture(&s).is_ok(), "{method:?}");
    }
}

#[test]
fn pre_integrated_slabs_are_refused() {
    let (vol, tf) = blobs();
    let slab = vol.slab(0, 2).unwrap();
    let s = RenderSettings {
        integration: Integration::Preintegrated,
        ..mspp_at(64, 4)
    };
    let e = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &Scene::default(),
        &s,
        None,
        Purpose::Picture,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::Distributed(m) if m.contains("--integration point")),
        "{e}"
    );
    // The whole volume takes them, cut from the boxes grown by their reach.
    let f = setup(
        &LAVAPIPE,
        &vol,
        &tf,
        &Scene::default(),
        &s,
        None,
        Purpose::Picture,
    )
    .unwrap();
    assert!(
        matches!(f.source, SliceSource::Around { reach, .. } if reach > 0.0),
        "{:?}",
        f.source
    );
}

#[test]
fn soft_shadowed_slabs_and_bad_scene_numbers_are_refused() {
    let (vol, tf) = blobs();
    let slab = vol.slab(0, 2).unwrap();
    let soft = Scene {
        soft_shadows: 0.05,
        ..Scene::default()
    };
    let s = mspp_at(64, 4);
    let e = setup(&LAVAPIPE, &slab, &tf, &soft, &s, None, Purpose::Picture).unwrap_err();
    assert!(
        matches!(&e, Error::Distributed(m) if m.contains("soft shadows")),
        "{e}"
    );
    // The whole volume takes them; an unlit slab frame has no light to couple.
    assert!(setup(&LAVAPIPE, &vol, &tf, &soft, &s, None, Purpose::Picture).is_ok());
    let dark = Scene {
        shadows: false,
        ..soft
    };
    assert!(setup(&LAVAPIPE, &slab, &tf, &dark, &s, None, Purpose::Picture).is_ok());
    for (what, scene) in [
        (
            "shading",
            Scene {
                shading: 1.5,
                ..Scene::default()
            },
        ),
        (
            "shading",
            Scene {
                shading: f64::NAN,
                ..Scene::default()
            },
        ),
        (
            "spread",
            Scene {
                soft_shadows: -0.1,
                ..Scene::default()
            },
        ),
        (
            "spread",
            Scene {
                soft_shadows: f64::INFINITY,
                ..Scene::default()
            },
        ),
        (
            "ambient",
            Scene {
                ambient: -0.5,
                ..Scene::default()
            },
        ),
    ] {
        let e = setup(&LAVAPIPE, &vol, &tf, &scene, &s, None, Purpose::Picture).unwrap_err();
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
}

#[test]
fn soft_shadows_blur_by_the_spread_and_widen_the_light_buffer() {
    let (vol, tf) = blobs();
    let at = |r: f64, s: RenderSettings| {
        let scene = Scene {
            soft_shadows: r,
            ..Scene::default()
        };
        setup(&LAVAPIPE, &vol, &tf, &scene, &s, None, Purpose::Picture).unwrap()
    };
    let hard = at(0.0, mspp_at(128, 4));
    let soft = at(0.05, mspp_at(128, 4));
    let wide = at(0.2, mspp_at(128, 4));
    assert!(!hard.plan.shadow.unwrap().blurred);
    assert_eq!(hard.uniforms.blur, [0.0; 4]);
    assert_eq!(hard.uniforms.blur_iir, [[0.0; 4]; 2]);
    let size = |f: &FrameSetup| f.plan.shadow.unwrap().size;
    assert!(size(&soft)[0] > size(&hard)[0] && size(&wide)[0] > size(&soft)[0]);
    // A wide spread coarsens the texels to about half the spread over the light's way between
    // two blurs (a whole number of them across; what every shadow is blurred by before the
    // next group of reads): a group of m slices' way for MSPP, one slice's for half-angle;
    // unless a resolution is asked for; a narrow one keeps a texel per voxel.
    let texel = |f: &FrameSetup| {
        let m = f.uniforms.light_from_world;
        let row = (m[0][0] as f64).hypot(m[1][0] as f64).hypot(m[2][0] as f64);
        2.0 / row / size(f)[0] as f64
    };
    let step = |f: &FrameSetup| f.uniforms.light_dir[3] as f64;
    let coarsened = |f: &FrameSetup, slices: f64| {
        let half_spread = 0.5 * 1.0 * (slices * step(f)).sqrt();
        assert!(
            texel(f) <= half_spread && texel(f) > 0.9 * half_spread,
            "texel {} for half the spread between blurs {half_spread}",
            texel(f)
        );
    };
    coarsened(&at(1.0, mspp_at(128, 4)), 4.0);
    coarsened(
        &at(
            1.0,
            RenderSettings {
                method: Method::HalfAngle,
                ..mspp_at(128, 4)
            },
        ),
        1.0,
    );
    assert!((texel(&soft) - texel(&hard)).abs() < 0.05 * texel(&hard));
    let asked = at(
        1.0,
        RenderSettings {
            light_res: Some(200),
            ..mspp_at(128, 4)
        },
    );
    assert_eq!(size(&asked)[0].max(size(&asked)[1]), 200);
    // A blur's variance along the light buffer's x is the model's R^2 m d / |s.l| in texels:
    // three taps' where narrow, the recursive filter's where wide.
    let variance = |f: &FrameSetup| {
        let u = &f.uniforms;
        assert!(f.plan.shadow.unwrap().blurred);
        let iir = u.blur_iir[0].map(f64::from);
        if iir[0] > 0.0 {
            assert!(
                u.blur_line[0] > 0,
                "a recursive filter runs past the line's end"
            );
            return mspp::render::blur::recursive_variance(iir, u.blur_line[0] as f64 / 4.0);
        }
        // Three taps (a, 1 - 2a, a): variance 2a.
        assert!(u.blur[0] > 0.0 && u.blur[0] <= (mspp::render::blur::NARROW_VARIANCE / 2.0) as f32);
        2.0 * u.blur[0] as f64
    };
    assert!(
        variance(&wide) > 4.0 * variance(&soft),
        "R^2: {} {}",
        variance(&wide),
        variance(&soft)
    );
    // Half-angle blurs after every slice, by one slice's spread: a quarter of m = 4's (on its
    // light buffer, which differs a little in texels).
    let has = at(
        0.05,
        RenderSettings {
            method: Method::HalfAngle,
            ..mspp_at(128, 4)
        },
    );
    assert!(variance(&has) < 0.5 * variance(&soft));
    // The recursive filters hold the variance asked for.
    for v in [
        mspp::render::blur::NARROW_VARIANCE,
        1.0,
        9.5,
        40.0,
        400.0,
        4000.0,
    ] {
        let (c, sigma) = mspp::render::blur::recursive_for(v);
        let got = mspp::render::blur::recursive_variance(c, sigma);
        assert!((got - v).abs() < 1e-3 * v, "variance {got} for {v}");
    }
    // Three taps hold their variance exactly with weights >= 0 up to 2/3 texels^2; the
    // recursive filter takes over from there.
}

#[test]
fn slab_margins_too_thin_for_the_light_texels_are_refused() {
    let (vol, tf) = blobs();
    let slab = vol.slab(1, 2).unwrap();
    let scene = Scene::default();
    // One texel per voxel: the margins hold what an eye sample filters.
    let f = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &mspp_at(64, 4),
        None,
        Purpose::Picture,
    )
    .unwrap();
    assert!(f.variant.clipped);
    let z = f.uniforms.clip_z;
    assert!(z[2] <= z[0] && z[0] < z[1] && z[1] <= z[3], "{z:?}");
    // Four texels across the whole light buffer: each spans many voxels, past the margins.
    let coarse = RenderSettings {
        light_res: Some(4),
        ..mspp_at(64, 4)
    };
    let e = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &coarse,
        None,
        Purpose::Picture,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::Distributed(m) if m.contains("raise --light-res")),
        "{e}"
    );
    // Without shadows there are no light texels to hold.
    let dark = Scene {
        shadows: false,
        ..scene
    };
    assert!(setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &dark,
        &coarse,
        None,
        Purpose::Picture
    )
    .is_ok());
}

#[test]
fn an_incoming_light_map_must_match_the_light_buffer() {
    let (vol, tf) = blobs();
    let slab = vol.slab(1, 2).unwrap();
    let scene = Scene::default();
    let s = mspp_at(64, 4);
    let f = setup(&LAVAPIPE, &slab, &tf, &scene, &s, None, Purpose::Picture).unwrap();
    let size = f.plan.shadow.unwrap().size;
    assert!(!f.variant.seeded);
    let seeded = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &s,
        Some(size),
        Purpose::Picture,
    )
    .unwrap();
    assert!(seeded.variant.seeded);
    assert!(
        seeded.plan.passes().any(|p| matches!(p, Pass::Seed { .. })),
        "a seeded frame starts its light from the map"
    );
    let other = [size[0] + 1, size[1]];
    let e = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &s,
        Some(other),
        Purpose::Picture,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::Distributed(m) if m.contains("incoming light map")),
        "{e}"
    );
    // An unlit frame reads no map, whatever its size.
    let dark = Scene {
        shadows: false,
        ..scene
    };
    let f = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &dark,
        &s,
        Some(other),
        Purpose::Picture,
    )
    .unwrap();
    assert!(!f.variant.seeded);
}

#[test]
fn light_only_frames_draw_light_passes_cut_to_their_layers() {
    let (vol, tf) = blobs();
    let slab = vol.slab(0, 2).unwrap();
    let scene = Scene::default();
    let s = mspp_at(64, 4);
    let layers = (0, 12);
    let f = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &s,
        None,
        Purpose::LightOnly {
            layers: Some(layers),
        },
    )
    .unwrap();
    assert_eq!(
        f.source,
        SliceSource::Layers {
            layers,
            grain: EmptySpace::Bricks
        }
    );
    assert!(f.plan.passes().all(|p| !matches!(
        p,
        Pass::Eye { .. } | Pass::EyeAndLight { .. } | Pass::Terminate
    )));
    let face = |i: u32| mspp::volume::slab::face_bound(i, 32, slab.extent()[2]) as f32;
    assert_eq!(f.uniforms.clip_z[2..], [face(0), face(12)]);
    // Its own part, without layers: light samples keep to the part and its margins.
    let own = setup(
        &LAVAPIPE,
        &slab,
        &tf,
        &scene,
        &s,
        None,
        Purpose::LightOnly { layers: None },
    )
    .unwrap();
    assert_eq!(own.source, SliceSource::Visible(EmptySpace::Bricks));
    let p = slab.part.unwrap();
    assert_eq!(own.uniforms.clip_z[2..], [face(p.lit.0), face(p.lit.1)]);
}

#[test]
fn nothing_visible_is_one_clear() {
    let vol = mspp::volume::synthetic::zero(16);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let f = setup(
        &LAVAPIPE,
        &vol,
        &tf,
        &Scene::default(),
        &mspp_at(64, 4),
        None,
        Purpose::Picture,
    )
    .unwrap();
    assert_eq!(f.plan.steps, vec![Step::Pass(Pass::Clear)]);
    assert_eq!(f.plan.shadow, None);
    assert_eq!(f.clip, (DVec3::ZERO, DVec3::ZERO));
}

#[test]
fn the_footprint_holds_the_projected_box() {
    let cam = mspp::Camera::default();
    let size = [200, 150];
    let clip = cam.clip_from_world(200.0 / 150.0);
    let (lo, hi) = (DVec3::splat(-0.2), DVec3::new(0.3, 0.1, 0.2));
    let [x0, y0, x1, y1] = footprint(clip, lo, hi, size);
    assert!(x0 < x1 && y0 < y1 && x1 <= 200 && y1 <= 150);
    assert!(
        (x1 - x0) * (y1 - y0) < 200 * 150 / 2,
        "a small box covers little"
    );
    // Every corner's pixel lies inside.
    for c in mspp::model::scene::box_corners(hi - lo) {
        let q = clip.project_point3(c + 0.5 * (lo + hi));
        let (px, py) = ((q.x * 0.5 + 0.5) * 200.0, (0.5 - q.y * 0.5) * 150.0);
        assert!(px >= x0 as f64 && px <= x1 as f64 && py >= y0 as f64 && py <= y1 as f64);
    }
    // A box around the eye: the whole image.
    let eye = cam.eye();
    assert_eq!(
        footprint(clip, eye - 0.1, eye + 0.1, size),
        [0, 0, 200, 150]
    );
}

#[test]
fn the_bounded_cache_keeps_the_newest_and_drops_the_oldest() {
    let mut c = BoundedCache::new(2);
    *c.get_or_insert_with(1, || 10) += 1;
    c.get_or_insert_with(2, || 20);
    assert_eq!(c.get(&1), Some(&11), "a hit keeps the value");
    c.get_or_insert_with(3, || 30);
    assert_eq!(
        (c.get(&1), c.get(&2), c.get(&3)),
        (None, Some(&20), Some(&30))
    );
    c.insert(2, 21);
    c.insert(4, 40);
    assert_eq!(
        (c.get(&2), c.get(&3), c.get(&4)),
        (Some(&21), None, Some(&40))
    );
    assert_eq!(c.len(), 2);
    let r: Result<&mut i32, ()> = c.get_or_try_insert_with(5, || Err(()));
    assert!(
        r.is_err() && c.get(&2).is_some(),
        "a failed make keeps what was there"
    );
}
