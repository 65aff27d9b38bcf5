//! Tests that need no GPU: WGSL validation, volume loading and its errors, the TF, the slicer and the
//! ground truth's basic physics.

use std::io::Write;

use glam::DVec3;
use mspp::gpu::shaders;
use mspp::model::scene::{half_angle_axis, orbit_dir};
use mspp::model::transfer::{TransferFunction, DREF};
use mspp::slicer::{cut_box, SliceStack};
use mspp::volume::formats::raw::{load_raw, parse_scivis_name};
use mspp::volume::formats::LoadOptions as RawOptions;
use mspp::volume::{synthetic, Volume, VoxelType};
use mspp::{Error, Scene};

// ---------------------------------------------------------------- shaders

#[test]
fn every_wgsl_module_validates_with_naga() {
    let all = shaders::all_sources();
    assert!(all.len() >= 3 + shaders::MAX_LIGHT_ATTACHMENTS as usize);
    for (name, src) in all {
        if let Err(e) = shaders::validate(&name, &src) {
            panic!("{e}");
        }
    }
}

#[test]
fn light_module_has_one_output_per_attachment() {
    for fused in [false, true] {
        for k in 1..=shaders::MAX_LIGHT_ATTACHMENTS - fused as u32 {
            let m = shaders::validate("light", &shaders::light_source(k, fused)).unwrap();
            let out = m
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some("LightOut"))
                .expect("LightOut");
            let naga::TypeInner::Struct { members, .. } = &out.1.inner else {
                panic!("LightOut must be a struct");
            };
            // Fused modules leave location 0 to the eye buffer that shares the render pass.
            let locations: Vec<u32> = members
                .iter()
                .map(|mb| match mb.binding {
                    Some(naga::Binding::Location { location, .. }) => location,
                    _ => panic!("LightOut member without a location"),
                })
                .collect();
            let want: Vec<u32> = (0..k).map(|a| a + fused as u32).collect();
            assert_eq!(locations, want, "k={k} fused={fused}");
        }
    }
}

// ---------------------------------------------------------------- volumes

fn temp_file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("mspp-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::File::create(&p).unwrap().write_all(bytes).unwrap();
    p
}

#[test]
fn scivis_names_carry_dims_and_type() {
    let p = std::path::Path::new("engine_256x256x128_uint8.raw");
    assert_eq!(parse_scivis_name(p), Some(([256, 256, 128], VoxelType::U8)));
    let p = std::path::Path::new("/x/my_ct_scan_512x512x100_uint16.raw");
    assert_eq!(
        parse_scivis_name(p),
        Some(([512, 512, 100], VoxelType::U16))
    );
    let p = std::path::Path::new("fluid_64x32x16_float32.raw");
    assert_eq!(parse_scivis_name(p), Some(([64, 32, 16], VoxelType::F32)));
    assert_eq!(parse_scivis_name(std::path::Path::new("head.raw")), None);
    assert_eq!(
        parse_scivis_name(std::path::Path::new("a_2x2x2_int7.raw")),
        None
    );
}

#[test]
fn loads_u8_u16_f32_in_both_endiannesses() {
    // u8: default range 0..255.
    let p = temp_file("a_2x1x1_uint8.raw", &[0, 255]);
    let v = load_raw(&p, &RawOptions::default()).unwrap();
    assert_eq!((v.dims, v.values.clone()), ([2, 1, 1], vec![0.0, 1.0]));
    // u16 little- and big-endian: the data's own min..max.
    let p = temp_file("b_3x1x1_uint16.raw", &[0, 0, 0x10, 0, 0x20, 0]);
    let v = load_raw(&p, &RawOptions::default()).unwrap();
    assert_eq!(v.values, vec![0.0, 0.5, 1.0]);
    assert_eq!(v.range, (0.0, 32.0));
    let p = temp_file("c_3x1x1_uint16.raw", &[0, 0, 0, 0x10, 0, 0x20]);
    let be = RawOptions {
        big_endian: true,
        ..RawOptions::default()
    };
    assert_eq!(load_raw(&p, &be).unwrap().values, vec![0.0, 0.5, 1.0]);
    // f32 with an explicit range that clamps.
    let bytes: Vec<u8> = [-1.0f32, 0.25, 2.0]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let p = temp_file("d_3x1x1_float32.raw", &bytes);
    let r = RawOptions {
        range: Some((0.0, 1.0)),
        ..RawOptions::default()
    };
    assert_eq!(load_raw(&p, &r).unwrap().values, vec![0.0, 0.25, 1.0]);
    // Flags override the name.
    let p = temp_file("e_9x9x9_uint8.raw", &[1, 2, 3, 4]);
    let o = RawOptions {
        dims: Some([2, 2, 1]),
        ..RawOptions::default()
    };
    assert_eq!(load_raw(&p, &o).unwrap().dims, [2, 2, 1]);
}

#[test]
fn spacing_shapes_the_world_box() {
    let v = Volume::from_normalized("s", [10, 20, 5], [1.0, 1.0, 4.0], vec![0.0; 1000]).unwrap();
    assert_eq!(v.extent(), [0.5, 1.0, 1.0]);
    assert!((v.min_voxel_size() - 0.05).abs() < 1e-12);
}

#[test]
fn bad_inputs_get_one_clear_error() {
    let msg = |e: Error| {
        let s = e.to_string();
        assert!(!s.contains('\n'), "one line: {s}");
        s
    };
    let p = temp_file("f_4x4x4_uint8.raw", &[0; 10]);
    let e = msg(load_raw(&p, &RawOptions::default()).unwrap_err());
    assert!(
        e.contains("has 10 bytes") && e.contains("need 64 bytes"),
        "{e}"
    );

    let p = temp_file("g_0x4x4_uint8.raw", &[]);
    let e = msg(load_raw(&p, &RawOptions::default()).unwrap_err());
    assert!(e.contains("at least 1"), "{e}");

    let o = RawOptions {
        dims: Some([100000, 100000, 100000]),
        ..RawOptions::default()
    };
    let e = msg(load_raw(&p, &o).unwrap_err());
    assert!(e.contains("too large"), "{e}");

    let e = msg("int7".parse::<VoxelType>().unwrap_err());
    assert!(e.contains("unknown voxel type 'int7'"), "{e}");

    let bytes: Vec<u8> = [1.0f32, f32::NAN]
        .iter()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let p = temp_file("h_2x1x1_float32.raw", &bytes);
    let e = msg(load_raw(&p, &RawOptions::default()).unwrap_err());
    assert!(e.contains("voxel 1 (x=1, y=0, z=0) is NaN"), "{e}");

    let p = temp_file("noname.raw", &[0; 8]);
    let e = msg(load_raw(&p, &RawOptions::default()).unwrap_err());
    assert!(e.contains("--dims"), "{e}");

    let e = msg(load_raw(
        std::path::Path::new("/nonexistent/x_2x2x2_uint8.raw"),
        &RawOptions::default(),
    )
    .unwrap_err());
    assert!(e.contains("cannot read"), "{e}");

    let e = msg(mspp::gpu::volume_texture::check_fits([5000, 10, 10], 2048).unwrap_err());
    assert!(
        e.contains("3D-texture limit of 2048") && e.contains("--downsample 3"),
        "{e}"
    );
}

#[test]
fn downsample_averages_blocks_and_keeps_the_box() {
    let vals: Vec<f32> = (0..4 * 4 * 2).map(|i| (i % 2) as f32).collect();
    let v = Volume::from_normalized("d", [4, 4, 2], [1.0; 3], vals).unwrap();
    let d = v.downsample(2).unwrap();
    assert_eq!(d.dims, [2, 2, 1]);
    assert!(d.values.iter().all(|&x| (x - 0.5).abs() < 1e-6));
    assert_eq!(d.extent(), v.extent());
    // Odd sizes: partial blocks, box unchanged.
    let v = synthetic::sphere(9);
    let d = v.downsample(4).unwrap();
    assert_eq!(d.dims, [3, 3, 3]);
    assert_eq!(d.extent(), v.extent());
    assert!(v.downsample(0).is_err());
}

#[test]
fn trilinear_sampling_clamps_to_edge_voxels() {
    let v = Volume::from_normalized("t", [2, 1, 1], [1.0; 3], vec![0.0, 1.0]).unwrap();
    assert_eq!(v.sample([0.0, 0.5, 0.5]), 0.0); // before the first centre: clamped
    assert_eq!(v.sample([0.25, 0.5, 0.5]), 0.0); // first centre
    assert_eq!(v.sample([0.5, 0.5, 0.5]), 0.5);
    assert_eq!(v.sample([1.0, 0.5, 0.5]), 1.0);
}

#[test]
fn embedded_default_is_upright_mri() {
    let v = mspp::volume::formats::raw::embedded_default();
    assert_eq!(v.dims, [128, 128, 84]);
    // Stored head-down; after the flip the top of the head (empty air above it) is at high y.
    let row_mean = |y: usize| {
        let mut s = 0.0;
        for z in 0..84 {
            for x in 0..128 {
                s += v.at(x, y, z) as f64;
            }
        }
        s
    };
    assert!(row_mean(120) < row_mean(64));
}

// ---------------------------------------------------------------- transfer function

#[test]
fn tf_is_piecewise_linear_in_alpha_and_constant_outside() {
    let tf =
        TransferFunction::new(vec![[0.2, 1.0, 0.0, 0.0, 0.0], [0.6, 0.0, 1.0, 0.0, 0.4]]).unwrap();
    assert_eq!(tf.eval(0.0).alpha, 0.0);
    assert_eq!(tf.eval(1.0).alpha, 0.4);
    let m = tf.eval(0.4);
    assert!((m.alpha - 0.2).abs() < 1e-12 && (m.rgb[0] - 0.5).abs() < 1e-12);
    // sigma is derived after interpolating alpha.
    assert!((m.sigma() - (-(0.8f64).ln() / DREF)).abs() < 1e-9);
    // Opacity correction: two half slabs make one slab.
    let a = 0.3f64;
    let half = 1.0 - (1.0 - a).powf(0.5);
    assert!((1.0 - (1.0 - half) * (1.0 - half) - a).abs() < 1e-12);
    // Alpha 1 stays finite.
    let opaque = TransferFunction::preset("opaque").unwrap();
    assert!(opaque.eval(0.5).sigma().is_finite());
}

#[test]
fn tf_table_matches_exact_evaluation() {
    for name in mspp::model::transfer::PRESETS {
        let tf = TransferFunction::preset(name).unwrap();
        let lut = tf.bake();
        let n = lut.len() - 1;
        // Interpolating the table as the shader does errs only in the cells holding a kink, by at
        // most (slope change) * cell / 4: bounded here by the steepest segment's slope.
        let steepest = tf
            .points
            .windows(2)
            .filter(|w| w[1][0] > w[0][0])
            .map(|w| ((w[1][4] - w[0][4]) / (w[1][0] - w[0][0])).abs())
            .fold(0.0, f64::max);
        let bound = 2.0 * steepest / (4.0 * n as f64) + 1e-6;
        for k in 0..=10000 {
            let v = k as f64 / 10000.0;
            let x = v * n as f64;
            let i = (x.floor() as usize).min(n);
            let j = (i + 1).min(n);
            let f = x - i as f64;
            let a = lut[i][3] as f64 * (1.0 - f) + lut[j][3] as f64 * f;
            assert!((a - tf.eval(v).alpha).abs() <= bound, "{name} at {v}");
        }
    }
}

#[test]
fn tf_json_roundtrip_and_errors() {
    let tf = TransferFunction::preset("mri").unwrap();
    let back = TransferFunction::from_json(&tf.to_json()).unwrap();
    assert_eq!(tf, back);
    let j = r#"{"points": [[0.0, 1, 1, 1, 0.1], [0.5, 1, 1, 1, 0.2]]}"#;
    assert_eq!(TransferFunction::from_json(j).unwrap().points.len(), 2);
    for bad in [
        r#"{"points": []}"#,
        r#"{"points": [[0.5, 1, 1, 1, 0.1], [0.2, 1, 1, 1, 0.1]]}"#,
        r#"{"points": [[0.5, 1, 1, 1, 1.5]]}"#,
        r#"{"points": [[0.5, 1, 1]]}"#,
        "not json",
    ] {
        let e = TransferFunction::from_json(bad).unwrap_err().to_string();
        assert!(e.starts_with("transfer function:"), "{e}");
    }
    assert!(TransferFunction::from_arg("nope")
        .unwrap_err()
        .to_string()
        .contains("known: synthetic"));
}

// ---------------------------------------------------------------- slicer

/// Exact area of the section of the box [-e/2, e/2] by the plane n.p = t (all n_i != 0),
/// by inclusion-exclusion over the box's corners: an independent formula, not the slicer's.
fn exact_area(e: DVec3, n: DVec3, t: f64) -> f64 {
    // Work in the box [0, e] with positive normal components.
    let m = DVec3::new(n.x.abs(), n.y.abs(), n.z.abs());
    let t0 = t + m.dot(e * 0.5);
    let mut a = 0.0;
    for c in 0..8 {
        let v = DVec3::new(
            if c & 1 != 0 { e.x } else { 0.0 },
            if c & 2 != 0 { e.y } else { 0.0 },
            if c & 4 != 0 { e.z } else { 0.0 },
        );
        let sign = if (c as u32).count_ones().is_multiple_of(2) {
            1.0
        } else {
            -1.0
        };
        a += sign * (t0 - m.dot(v)).max(0.0).powi(2);
    }
    a / (2.0 * m.x * m.y * m.z)
}

fn check_stack(e: DVec3, axis: DVec3, n: u32) {
    let s = SliceStack::new(e, axis, n);
    assert_eq!(s.count, n);
    let h = e * 0.5;
    for i in 0..n as usize {
        let pieces: Vec<&[DVec3]> = s.pieces(i).collect();
        assert_eq!(pieces.len(), 1, "one box, one piece per slice");
        let poly = pieces[0];
        assert!(
            (3..=6).contains(&poly.len()),
            "slice {i}: {} corners",
            poly.len()
        );
        let t = s.first + i as f64 * s.spacing;
        for p in poly {
            // On the plane, on the surface of the box.
            assert!((p.dot(s.sweep) - t).abs() < 1e-9);
            let on_face = (0..3).any(|a| (p[a].abs() - h[a]).abs() < 1e-9);
            let inside = (0..3).all(|a| p[a].abs() <= h[a] + 1e-9);
            assert!(on_face && inside, "{p} not on the box surface");
        }
        // Convex and consistently wound around the sweep axis.
        for k in 0..poly.len() {
            let (a, b, c) = (
                poly[k],
                poly[(k + 1) % poly.len()],
                poly[(k + 2) % poly.len()],
            );
            assert!(
                (b - a).cross(c - b).dot(s.sweep) > -1e-12,
                "slice {i} not convex"
            );
        }
        // Triangles cover the polygon: their vertex count is 3 (corners - 2).
        let r = s.vertex_range(i as u32, i as u32 + 1);
        assert_eq!(r.len(), 3 * (poly.len() - 2));
        assert!(s.vertices[r.start as usize..r.end as usize]
            .iter()
            .all(|v| v.slice == i as u32));
    }
    // Evenly spaced, centred in equal slabs that exactly span the box along the axis.
    let corners = mspp::model::scene::box_corners(e);
    let lo = corners
        .iter()
        .map(|c| c.dot(s.sweep))
        .fold(f64::MAX, f64::min);
    let hi = corners
        .iter()
        .map(|c| c.dot(s.sweep))
        .fold(f64::MIN, f64::max);
    assert!((s.spacing * n as f64 - (hi - lo)).abs() < 1e-12);
    assert!((s.first - (lo + 0.5 * s.spacing)).abs() < 1e-12);
}

#[test]
fn slices_lie_on_the_box_and_are_convex_and_even() {
    let e = DVec3::new(1.0, 0.6, 0.3);
    for axis in [
        DVec3::X,
        -DVec3::Y,
        DVec3::Z,
        DVec3::ONE,
        DVec3::new(0.3, -0.8, 0.5),
        orbit_dir(30.0, 20.0),
    ] {
        for n in [1, 2, 7, 64] {
            check_stack(e, axis.normalize(), n);
        }
    }
}

#[test]
fn slice_areas_are_exact_cross_sections() {
    // Axis-aligned: every slice is the full face.
    let e = DVec3::new(1.0, 0.5, 0.25);
    let s = SliceStack::new(e, DVec3::Z, 10);
    for i in 0..10 {
        assert!((s.area(i) - 0.5).abs() < 1e-12);
    }
    // Diagonal axes against the inclusion-exclusion formula.
    for axis in [
        DVec3::ONE,
        DVec3::new(1.0, -2.0, 0.5),
        orbit_dir(120.0, 45.0),
    ] {
        let n = axis.normalize();
        let s = SliceStack::new(e, n, 33);
        for i in 0..33 {
            let t = s.first + i as f64 * s.spacing;
            let want = exact_area(e, n, t);
            assert!(
                (s.area(i) - want).abs() < 1e-9 * want.max(1.0),
                "slice {i}: {} vs {want}",
                s.area(i)
            );
        }
    }
    // The regular hexagon through a unit cube's centre perpendicular to its diagonal.
    let hex = cut_box(DVec3::ONE, DVec3::ONE.normalize(), 0.0);
    assert_eq!(hex.len(), 6);
    let s = SliceStack::new(DVec3::ONE, DVec3::ONE, 1);
    assert!((s.area(0) - 3.0 * 3f64.sqrt() / 4.0).abs() < 1e-12);
}

#[test]
fn groups_cover_all_slices_with_a_short_last_pass() {
    let s = SliceStack::new(DVec3::ONE, DVec3::X, 10);
    let g: Vec<_> = s.groups(4).collect();
    assert_eq!(g, vec![(0, 4), (4, 8), (8, 10)]);
    assert_eq!(s.groups(16).collect::<Vec<_>>(), vec![(0, 10)]);
}

#[test]
fn half_angle_axis_follows_eq_1() {
    let c = DVec3::Z;
    let (s, ftb) = half_angle_axis(c, DVec3::X);
    assert!(ftb && (s - DVec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-12);
    let (s, ftb) = half_angle_axis(c, DVec3::new(1.0, 0.0, -1.0).normalize());
    assert!(!ftb);
    assert!((s - (-c + DVec3::new(1.0, 0.0, -1.0).normalize()).normalize()).length() < 1e-12);
}

// ---------------------------------------------------------------- scene model and ground truth

#[test]
fn camera_follows_the_scene_model() {
    let cam = mspp::Camera {
        azimuth: 0.0,
        elevation: 0.0,
        distance: 2.0,
        fov_y: 90.0,
    };
    assert!((cam.eye() - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-12);
    let (f, r, u) = cam.basis();
    assert!(
        (f + DVec3::Z).length() < 1e-12
            && (r - DVec3::X).length() < 1e-12
            && (u - DVec3::Y).length() < 1e-12
    );
    // Top-left pixel of a 2x2 image at 90 degrees: half a pixel in from the corner.
    let d = cam.ray_dir(0, 0, 2, 2);
    assert!((d - DVec3::new(-0.5, 0.5, -1.0).normalize()).length() < 1e-12);
    // clip_from_world puts the pixel's ray through the same pixel.
    let m = cam.clip_from_world(1.0);
    let p = m.project_point3(cam.eye() + d * 1.5);
    assert!((p.x + 0.5).abs() < 1e-9 && (p.y - 0.5).abs() < 1e-9);
}

#[test]
fn ground_truth_of_a_uniform_slab_is_beer_lambert() {
    // A constant volume filling a 1 x 1 x 1 box seen head-on through its centre pixel:
    // colour = rgb * (1 - exp(-sigma * 1)) with no shadows.
    let vol = Volume::from_normalized("u", [4, 4, 4], [1.0; 3], vec![1.0; 64]).unwrap();
    let tf = TransferFunction::new(vec![[0.0, 1.0, 1.0, 1.0, 0.01]]).unwrap();
    let scene = Scene {
        camera: mspp::Camera {
            azimuth: 0.0,
            elevation: 0.0,
            distance: 3.0,
            fov_y: 1.0,
        },
        shadows: false,
        ..Scene::default()
    };
    let img = mspp::reference::render(&vol, &tf, &scene.check().unwrap(), 1, 1);
    let sigma = tf.eval(1.0).sigma();
    let want = 1.0 - (-sigma).exp();
    assert!(
        (img.rgb[0][0] - want).abs() < 1e-3,
        "{} vs {want}",
        img.rgb[0][0]
    );
    // With shadows, a sample deep in the slab receives less light, so the pixel is darker.
    let lit = mspp::reference::render(
        &vol,
        &tf,
        &Scene {
            shadows: true,
            ..scene
        }
        .check()
        .unwrap(),
        1,
        1,
    );
    assert!(lit.rgb[0][0] < img.rgb[0][0]);
}

// ---------------------------------------------------------------- docs

#[test]
fn scene_model_doc_is_in_sync_with_the_shared_one() {
    let ours = include_str!("../docs/scene-model.md");
    let shared =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/docs/scene-model.md");
    match std::fs::read_to_string(&shared) {
        Ok(theirs) => assert_eq!(
            ours,
            theirs,
            "docs/scene-model.md differs from {}",
            shared.display()
        ),
        // CI has the shared folder beside the clone: a missing copy there is a broken check,
        // not a pass.
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("CI is set but {} cannot be read: {e}", shared.display())
        }
        Err(_) => eprintln!("no {} here; nothing to compare", shared.display()),
    }
    // The constants the code uses are the ones the model states.
    assert!(ours.contains("dref = 1/256") && mspp::model::transfer::DREF == 1.0 / 256.0);
    assert!(ours.contains("min(alpha(v), 0.999)") && mspp::model::transfer::ALPHA_MAX == 0.999);
    assert!(ours.contains("at most\n  1/4 voxel") || ours.contains("at most 1/4 voxel"));
    const { assert!(mspp::reference::STEP_FRACTION <= 0.25) };
}

#[test]
fn visible_bounds_hold_every_visible_point() {
    use mspp::occupancy::visible_bounds;
    let vol = synthetic::blobs_over_floor(32);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let (lo, hi) = visible_bounds(&vol, &tf).expect("blobs are visible");
    let e = DVec3::from_array(vol.extent());
    assert!(lo.cmpge(-0.5 * e - 1e-12).all() && hi.cmple(0.5 * e + 1e-12).all());
    // The TF hides values below 0.4: the empty air above the blobs is cut away.
    assert!(hi.y < 0.5 * e.y);
    // Every sample point the TF can see lies inside the bounds (a dense sweep of the box).
    let n = 60;
    for k in 0..n * n * n {
        let t = [(k % n) as f64, ((k / n) % n) as f64, (k / (n * n)) as f64]
            .map(|x| (x + 0.5) / n as f64);
        if tf.eval(vol.sample(t)).alpha > 0.0 {
            let p = (DVec3::from_array(t) - 0.5) * e;
            assert!(
                p.cmpge(lo - 1e-9).all() && p.cmple(hi + 1e-9).all(),
                "{p} outside {lo}..{hi}"
            );
        }
    }
    assert!(visible_bounds(&synthetic::zero(8), &tf).is_none());
}

#[test]
fn loading_reports_its_progress_in_bytes() {
    let p = temp_file("p_64x64x64_uint8.raw", &vec![3u8; 64 * 64 * 64]);
    let read = std::sync::atomic::AtomicU64::new(0);
    let v =
        mspp::volume::formats::raw::load_raw_with_progress(&p, &RawOptions::default(), Some(&read))
            .unwrap();
    assert_eq!(v.dims, [64, 64, 64]);
    assert_eq!(
        read.load(std::sync::atomic::Ordering::Relaxed),
        64 * 64 * 64
    );
}

#[test]
fn the_default_tf_follows_what_the_data_says_it_is() {
    use mspp::volume::formats::raw::modality_from_name;
    use mspp::volume::Modality;
    assert_eq!(modality_from_name("cranium_ct"), Modality::Ct);
    assert_eq!(modality_from_name("head-CT-2"), Modality::Ct);
    assert_eq!(modality_from_name("volpack_mrbrain"), Modality::Mri);
    assert_eq!(modality_from_name("mni152_2009a_t1_mri"), Modality::Mri);
    // Words, not letters: "octopus" holds "ct" but says nothing of CT.
    assert_eq!(modality_from_name("octopus"), Modality::Unknown);
    assert_eq!(synthetic::blobs_over_floor(8).modality, Modality::Synthetic);
    assert_eq!(
        mspp::volume::formats::raw::embedded_default().modality,
        Modality::Mri
    );
    let preset = |p| TransferFunction::preset(p).unwrap();
    assert_eq!(
        TransferFunction::default_for(Modality::Ct),
        preset("ct-bone")
    );
    assert_eq!(
        TransferFunction::default_for(Modality::Synthetic),
        preset("synthetic")
    );
    assert_eq!(
        TransferFunction::default_for(Modality::Unknown),
        preset("mri")
    );
}

// ---------------------------------------------------------------- bricks

/// A small volume with structure at several scales, and TFs that show parts of it.
fn brick_cases() -> Vec<(Volume, TransferFunction)> {
    let vol = synthetic::blobs_over_floor(37); // not a multiple of the brick size
    let mri = mspp::volume::formats::raw::embedded_default()
        .downsample(2)
        .unwrap();
    let band = |lo: f64| {
        TransferFunction::new(vec![
            [0.0, 1.0, 1.0, 1.0, 0.0],
            [lo, 1.0, 1.0, 1.0, 0.0],
            [lo + 0.05, 1.0, 1.0, 1.0, 0.4],
            [lo + 0.1, 1.0, 1.0, 1.0, 0.0],
        ])
        .unwrap()
    };
    vec![
        (vol.clone(), TransferFunction::preset("synthetic").unwrap()),
        (vol, band(0.55)),
        (mri.clone(), TransferFunction::preset("mri").unwrap()),
        (mri, band(0.3)),
    ]
}

/// Every point the TF makes visible lies in a visible brick's box, and the bounds from the bricks
/// are the bounds a scan of every cell finds.
#[test]
fn visible_bricks_hold_every_visible_point() {
    use mspp::occupancy::{visible_bounds, Bricks};
    for (vol, tf) in brick_cases() {
        let mut b = Bricks::new(&vol);
        b.set_tf(&vol, &tf);
        assert_eq!(b.bounds(), visible_bounds(&vol, &tf));
        let boxes = b.boxes();
        let frac = b.visible_fraction();
        assert!(frac > 0.0 && frac < 1.0, "{}: {frac}", vol.name);
        let e = DVec3::from_array(vol.extent());
        // A deterministic scatter of points through the whole box.
        let mut rng = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut visible = 0;
        for _ in 0..200_000 {
            let t = [next(), next(), next()];
            if tf.eval(vol.sample(t)).alpha <= 0.0 {
                continue;
            }
            visible += 1;
            let p = (DVec3::from_array(t) - 0.5) * e;
            let inside = boxes
                .iter()
                .any(|(lo, hi)| (0..3).all(|a| p[a] >= lo[a] - 1e-12 && p[a] <= hi[a] + 1e-12));
            assert!(
                inside,
                "{}: visible point {p} in no visible brick",
                vol.name
            );
        }
        assert!(
            visible > 100,
            "{}: the TF shows too little to test",
            vol.name
        );
    }
}

/// The boxes a pre-integrated slab is cut from: disjoint, inside the grown bounds, and holding
/// every point within the reach (per axis) of a visible point, for reaches from a fraction of a
/// voxel to past the precise search's two bricks.
#[test]
fn boxes_within_a_reach_cover_it_without_overlaps() {
    use mspp::occupancy::Bricks;
    for (vol, tf) in brick_cases() {
        let mut b = Bricks::new(&vol);
        b.set_tf(&vol, &tf);
        let e = DVec3::from_array(vol.extent());
        let voxel = (e / DVec3::from_array(vol.dims.map(|d| d as f64))).min_element();
        let mut rng = 0x2545f4914f6cdd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let plain: f64 = b
            .boxes()
            .iter()
            .map(|(lo, hi)| (*hi - *lo).element_product())
            .sum();
        for dist in [0.3 * voxel, 3.0 * voxel, 12.0 * voxel, 30.0 * voxel] {
            let boxes = b.boxes_within(dist);
            let (glo, ghi) = b.bounds_within(dist).unwrap();
            let volume: f64 = boxes
                .iter()
                .map(|(lo, hi)| (*hi - *lo).element_product())
                .sum();
            assert!(
                volume >= plain,
                "{}: the shell adds to the bricks",
                vol.name
            );
            for (i, (lo, hi)) in boxes.iter().enumerate() {
                assert!(lo.cmpge(glo).all() && hi.cmple(ghi).all());
                for (l2, h2) in &boxes[i + 1..] {
                    let overlap = (0..3).all(|a| lo[a].max(l2[a]) < hi[a].min(h2[a]));
                    assert!(!overlap, "{}: boxes overlap at reach {dist}", vol.name);
                }
            }
            let mut checked = 0;
            while checked < 3000 {
                let t = [next(), next(), next()];
                if tf.eval(vol.sample(t)).alpha <= 0.0 {
                    continue;
                }
                checked += 1;
                // A point within the reach of a visible one (inside the volume).
                let off = DVec3::new(next(), next(), next()) * 2.0 - 1.0;
                let p = ((DVec3::from_array(t) - 0.5) * e + off * dist).clamp(-0.5 * e, 0.5 * e);
                let inside = boxes
                    .iter()
                    .any(|(lo, hi)| (0..3).all(|a| p[a] >= lo[a] - 1e-12 && p[a] <= hi[a] + 1e-12));
                assert!(
                    inside,
                    "{}: {p} within {dist} of a visible point in no box",
                    vol.name
                );
            }
        }
        // A shell as thin as a sub-voxel reach adds little: not a whole brick's layer.
        let thin: f64 = b
            .boxes_within(0.3 * voxel)
            .iter()
            .map(|(lo, hi)| (*hi - *lo).element_product())
            .sum();
        assert!(thin < 1.3 * plain, "{}: {thin} against {plain}", vol.name);
    }
}

/// Pieces cut from a grid of bricks cover each slice once: their areas add up to the slice's,
/// and every edge inside the slice is the reverse of another piece's edge, to the last bit.
#[test]
fn brick_pieces_tile_each_slice_without_cracks_or_overlaps() {
    use mspp::occupancy::Bricks;
    let vol = Volume::from_normalized(
        "full",
        [29, 17, 21],
        [1.0, 1.3, 0.8],
        vec![0.5; 29 * 17 * 21],
    )
    .unwrap();
    let mut b = Bricks::new(&vol);
    b.set_tf(&vol, &TransferFunction::preset("gray").unwrap());
    let boxes = b.boxes();
    assert_eq!(boxes.len(), 4 * 3 * 3);
    let e = DVec3::from_array(vol.extent());
    for axis in [
        DVec3::new(0.3, 0.5, 0.81),
        DVec3::new(-0.7, 0.1, 0.2),
        DVec3::Z,
        DVec3::new(1.0, 1.0, 0.0),
    ] {
        let whole = SliceStack::new(e, axis, 40);
        let mut cut = SliceStack::new(e, axis, 40);
        cut.rebuild_boxes(e, &boxes, &[], axis, 40);
        assert_eq!((cut.count, cut.skipped), (whole.count, whole.skipped));
        for i in 0..cut.count as usize {
            let (a, w) = (cut.area(i), whole.area(i));
            assert!(
                (a - w).abs() < 1e-9 * w.max(1e-3),
                "axis {axis} slice {i}: {a} vs {w}"
            );
            let mut edges = std::collections::HashMap::new();
            for p in cut.pieces(i) {
                for k in 0..p.len() {
                    let (u, v) = (p[k], p[(k + 1) % p.len()]);
                    let key = |a: DVec3, b: DVec3| {
                        (
                            a.to_array().map(f64::to_bits),
                            b.to_array().map(f64::to_bits),
                        )
                    };
                    *edges.entry(key(u, v)).or_insert(0) += 1;
                    if edges.contains_key(&key(v, u)) {
                        continue;
                    }
                }
            }
            // An edge inside the slice (not on the box's surface) must come back reversed.
            for ((u, v), _) in edges.iter() {
                let (u, v) = (u.map(f64::from_bits), v.map(f64::from_bits));
                let (u, v) = (DVec3::from_array(u), DVec3::from_array(v));
                let mid = 0.5 * (u + v);
                let on_surface = (0..3).any(|a| (mid[a].abs() - 0.5 * e[a]).abs() < 1e-12);
                if !on_surface && (u - v).length() > 1e-12 {
                    let back = (
                        v.to_array().map(f64::to_bits),
                        u.to_array().map(f64::to_bits),
                    );
                    assert!(
                        edges.contains_key(&back),
                        "axis {axis} slice {i}: edge {u}->{v} has no twin"
                    );
                }
            }
        }
    }
}

/// Every `Pod` uniform block is exactly the size of the WGSL struct it mirrors, as naga lays it out.
#[test]
fn uniform_blocks_match_their_wgsl_structs() {
    use mspp::gpu::uniforms::{DisplayUniforms, FrameUniforms, SliceViewUniforms};
    let size_of = |src: &str, name: &str| {
        let m = shaders::validate(name, src).unwrap();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(m.to_ctx()).unwrap();
        let (h, _) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no struct {name}"));
        layouter[h].size as usize
    };
    assert_eq!(
        size_of(&shaders::eye_source(), "Frame"),
        std::mem::size_of::<FrameUniforms>()
    );
    assert_eq!(
        size_of(&shaders::display_source(), "Display"),
        std::mem::size_of::<DisplayUniforms>()
    );
    assert_eq!(
        size_of(&shaders::slice_source(), "SliceView"),
        std::mem::size_of::<SliceViewUniforms>()
    );
}

// ---------------------------------------------------------------- pre-integration

/// The integral tables hold what integrating the TF directly gives, for a TF with a sharp step
/// and one with a narrow spike (where a coarse table or a lost kink would show), and a slab's
/// optical depth and colour are the exact integrals over its linear run of values.
#[test]
fn preintegration_tables_match_direct_integration() {
    let step = TransferFunction::new(vec![
        [0.0, 0.2, 0.4, 0.6, 0.0],
        [0.5, 0.2, 0.4, 0.6, 0.0],
        [0.5001, 1.0, 0.9, 0.8, 0.8],
        [1.0, 1.0, 0.9, 0.8, 0.8],
    ])
    .unwrap();
    let spike = TransferFunction::new(vec![
        [0.0, 1.0, 1.0, 1.0, 0.0],
        [0.3, 1.0, 0.5, 0.2, 0.0],
        [0.3005, 1.0, 0.5, 0.2, 0.95],
        [0.301, 1.0, 0.5, 0.2, 0.0],
        [1.0, 1.0, 1.0, 1.0, 0.0],
    ])
    .unwrap();
    // Midpoint rule with a million steps over [a, b]: slow and sure.
    let direct = |tf: &TransferFunction, a: f64, b: f64| {
        let n = 1_000_000;
        let h = (b - a) / n as f64;
        let mut acc = [0.0f64; 4];
        for k in 0..n {
            let s = tf.eval(a + (k as f64 + 0.5) * h);
            let sh = s.sigma() * h;
            for (a, c) in acc.iter_mut().zip(s.rgb) {
                *a += c * sh;
            }
            acc[3] += sh;
        }
        acc
    };
    for tf in [&step, &spike] {
        let table = tf.preintegration();
        for (a, b) in [(0.0, 1.0), (0.25, 0.6), (0.2999, 0.3012), (0.49, 0.51)] {
            let want = direct(tf, a, b);
            let (ta, tb) = (table.at(a), table.at(b));
            // The table is linear between its 4096 entries: within the cells that hold a and b
            // it spreads the cell's integral evenly, off by at most the cell's integral.
            let cell = 1.0 / 4095.0;
            let peak = |v: f64| {
                (0..=16)
                    .map(|k| tf.eval(v - cell + k as f64 * cell / 8.0).sigma())
                    .fold(0.0, f64::max)
            };
            let tol = 1e-5 * want[3].abs().max(1.0) + (peak(a) + peak(b)) * cell;
            for c in 0..4 {
                let got = tb[c] - ta[c];
                assert!(
                    (got - want[c]).abs() <= tol,
                    "[{a}, {b}] channel {c}: {got} vs {want:?}"
                );
            }
            // A slab over [a, b] of length 0.01: its optical depth is the mean extinction's,
            // within what the table's cells allow.
            let (rgb, tau) = table.slab(tf, a, b, 0.01);
            let mean = want[3] / (b - a);
            assert!(
                (tau - mean * 0.01).abs() <= tol / (b - a) * 0.01 + 1e-9,
                "tau {tau} vs {}",
                mean * 0.01
            );
            if want[3] > 1e-9 {
                for c in 0..3 {
                    assert!(
                        (rgb[c] - want[c] / want[3]).abs() < 1e-3 + 2.0 * tol / want[3],
                        "colour {rgb:?}"
                    );
                }
            }
        }
        // Equal ends: the TF at that value.
        let (rgb, tau) = table.slab(tf, 0.7, 0.7, 0.02);
        let s = tf.eval(0.7);
        assert!((tau - s.sigma() * 0.02).abs() < 1e-12 && rgb == s.rgb);
    }
}
