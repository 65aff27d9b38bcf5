//! The ground truth's new parts on the CPU: local shading's gradient and normals against
//! analytic fields, the light solver's blur against a Gaussian's exact spread, hard shadows
//! against the exact optical depth, the cut (cut-away matter casts no shadow), the truth's
//! convergence (halving the light's fineness moves no 8-bit level by more than one), and
//! cancelling.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use glam::DVec3;
use mspp::model::cut::{ClipPlane, Cut};
use mspp::model::scene::shading::Q0;
use mspp::reference::light::blur::discrete_gaussian;
use mspp::reference::light::{LightField, READ_TOLERANCE};
use mspp::reference::shading::{gradient, Shading};
use mspp::reference::{self, Field, Fineness, Job};
use mspp::{Scene, TransferFunction, Volume};

fn field_volume(dims: [u32; 3], spacing: [f64; 3], f: impl Fn(DVec3) -> f64) -> Volume {
    let e = {
        let p = [0, 1, 2].map(|a| dims[a] as f64 * spacing[a]);
        let m = p[0].max(p[1]).max(p[2]);
        DVec3::from_array(p.map(|x| x / m))
    };
    let mut v = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let t = DVec3::new(
                    (x as f64 + 0.5) / dims[0] as f64,
                    (y as f64 + 0.5) / dims[1] as f64,
                    (z as f64 + 0.5) / dims[2] as f64,
                );
                v.push(f((t - 0.5) * e) as f32);
            }
        }
    }
    Volume::from_normalized("field", dims, spacing, v).unwrap()
}

/// What "exact" allows: rounding. Volumes hold f32 values (2^-24 relative) and the light's
/// planes hold `-ln I` as f32 (optical depths of a few units here); central differences one
/// voxel apart divide the values' rounding by `2 h`. All of it stays below this by a factor of
/// ten or more; a real error in these tests is a voxel's worth, thousands of times larger.
const ROUNDING: f64 = 1e-6;

fn gray() -> TransferFunction {
    TransferFunction::preset("gray").unwrap()
}

// ---------------------------------------------------------------- shading

#[test]
fn the_gradient_of_a_linear_ramp_is_exact() {
    // v = 0.5 + g.p in world units, on anisotropic voxels: trilinear samples of a linear field
    // and central differences of them are exact, so the gradient is g to rounding.
    let g = DVec3::new(0.6, -0.35, 0.2);
    let vol = field_volume([24, 20, 16], [1.0, 1.2, 1.5], |p| 0.5 + g.dot(p));
    let tf = gray();
    let f = Field::new(&vol, &tf, &Cut::default());
    let h = vol.min_voxel_size();
    for p in [
        DVec3::ZERO,
        DVec3::new(0.2, -0.1, 0.1),
        DVec3::new(-0.3, 0.25, -0.2),
    ] {
        let got = gradient(&f, p);
        assert!(
            (got - g).length() < 10.0 * ROUNDING,
            "{got} at {p}, want {g}"
        );
    }
    // Edge strength and weight: |g| h over q0 (here below 1), times S.
    let shading = Shading {
        ambient: 0.2,
        amount: 0.5,
        l: DVec3::new(0.0, 1.0, 0.0),
        voxel: h,
    };
    let w = 0.5 * (g.length() * h / Q0).min(1.0);
    let n = -g.normalize();
    let dir = DVec3::new(0.0, 0.0, -1.0);
    let (l, hs) = shading.at(&f, DVec3::ZERO, dir, 0.7);
    let diffuse = n.dot(shading.l).max(0.0);
    let hv = (shading.l - dir).normalize();
    let want_l = 0.2 + 0.8 * 0.7 * ((1.0 - w) + w * diffuse);
    let want_hs = 0.8 * 0.7 * w * 0.2 * n.dot(hv).max(0.0).powi(20);
    assert!(
        (l - want_l).abs() < ROUNDING && (hs - want_hs).abs() < ROUNDING,
        "L {l}, Hs {hs}: want {want_l}, {want_hs}"
    );
    // S = 0: the model without shading.
    let plain = Shading {
        amount: 0.0,
        ..shading
    };
    assert_eq!(plain.at(&f, DVec3::ZERO, dir, 0.7), (0.2 + 0.8 * 0.7, 0.0));
}

#[test]
fn sphere_normals_are_radial() {
    // A smooth radial field falling outward: normals point out along the radius, within a
    // fraction of a degree where the field is resolved (away from the centre, where the
    // gradient vanishes, and from the box's edge, where values outside count as 0).
    let vol = field_volume([48, 48, 48], [1.0; 3], |p| {
        (-p.length_squared() / 0.06).exp()
    });
    let tf = gray();
    let f = Field::new(&vol, &tf, &Cut::default());
    let mut worst: f64 = 0.0;
    for i in 0..200 {
        let a = i as f64 * 2.399_963;
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / 200.0;
        let d = DVec3::new(
            (1.0 - z * z).sqrt() * a.cos(),
            z,
            (1.0 - z * z).sqrt() * a.sin(),
        );
        for r in [0.1, 0.2, 0.3, 0.38] {
            let g = gradient(&f, d * r);
            let n = -g.normalize();
            worst = worst.max(n.dot(d).clamp(-1.0, 1.0).acos().to_degrees());
        }
    }
    eprintln!("sphere normals: worst {worst:.3} degrees from radial");
    assert!(worst < 0.5, "a normal {worst:.3} degrees from radial");
}

#[test]
fn the_gradient_sees_the_cut_as_zero() {
    // A constant field cut by a crop: inside, no gradient; at the crop face (x = 0), the values
    // beyond count as 0, so the gradient points into the kept part (the normal out of it). A
    // point 0.32 voxel inside the face has its +x neighbour one voxel on cut away and its -x
    // one kept: g_x = (0 - v) / (2 h) exactly, the sharp cut not smoothed.
    let vol = field_volume([32, 32, 32], [1.0; 3], |_| 0.6);
    let tf = gray();
    let cut = Cut::new([0.0, 0.5, 0.0, 1.0, 0.0, 1.0], &[]).unwrap();
    let f = Field::new(&vol, &tf, &cut);
    assert!(gradient(&f, DVec3::new(-0.2, 0.0, 0.0)).length() < ROUNDING);
    let g = gradient(&f, DVec3::new(-0.01, 0.0, 0.0));
    let want = -(0.6f32 as f64) / (2.0 * vol.min_voxel_size());
    assert!(
        (g.x - want).abs() < ROUNDING && g.y.abs() < ROUNDING && g.z.abs() < ROUNDING,
        "{g}, want ({want}, 0, 0)"
    );
}

#[test]
fn the_densest_matter_at_the_faces_is_bounded_over_their_values() {
    // Dense matter in the middle; on the faces values 0.4 and 0.6, where the TF is clear, with
    // a peak between them that samples blending the two reach: the faces' bound takes it (a
    // face's samples blend its voxels), the whole volume's the dense middle; a cut has faces
    // anywhere, so there is no faces' bound under one.
    let vol = field_volume([16, 16, 16], [1.0; 3], |p| {
        if p.length() < 0.25 {
            1.0
        } else if p.x < 0.0 {
            0.4
        } else {
            0.6
        }
    });
    let tf = TransferFunction::new(vec![
        [0.0, 1.0, 1.0, 1.0, 0.0],
        [0.4, 1.0, 1.0, 1.0, 0.0],
        [0.5, 1.0, 1.0, 1.0, 0.3],
        [0.6, 1.0, 1.0, 1.0, 0.0],
        [0.9, 1.0, 1.0, 1.0, 0.0],
        [1.0, 1.0, 1.0, 1.0, 0.9],
    ])
    .unwrap();
    let sigma = |a: f64| -(1.0 - a).ln() / mspp::model::transfer::DREF;
    let f = Field::new(&vol, &tf, &Cut::default());
    let faces = f.sigma_max_at_faces().expect("an uncut volume's faces");
    assert!((faces - sigma(0.3)).abs() < 1e-9 * sigma(0.3), "{faces}");
    assert!((f.sigma_max() - sigma(0.9)).abs() < 1e-9 * sigma(0.9));
    assert_eq!(Field::new(&vol, &tf, &crop()).sigma_max_at_faces(), None);
}

// ---------------------------------------------------------------- the light's blur

#[test]
fn the_discrete_gaussian_has_the_variance_asked() {
    // Summed to 1 by construction; the taps dropped below KERNEL_CUTOFF (1e-10) take at most
    // 1e-7 of t from the variance (measured 8e-8 at t = 0.01, 1e-8 elsewhere): 1e-6 of t (of 1
    // where t is smaller) passes them, and fails a sampled continuous Gaussian (variance near 0
    // at t = 0.01) or a wrong term in the Bessel series (2.02 for 2 in its ratio: 3e-4 of t off
    // at t = 0.3, 1.5e-2 at t = 7).
    for t in [0.01, 0.3, 1.28, 7.0, 60.0] {
        let k = discrete_gaussian(t);
        let r = (k.len() / 2) as f64;
        let sum: f64 = k.iter().sum();
        let var: f64 = k
            .iter()
            .enumerate()
            .map(|(i, w)| w * (i as f64 - r).powi(2))
            .sum();
        assert!((sum - 1.0).abs() < 1e-12, "t {t}: sum {sum}"); // 1e-16 measured
        assert!((var - t).abs() < 1e-6 * t.max(1.0), "t {t}: variance {var}");
    }
}

/// A black half-plane (x < 0) about a voxel thick near the top of an empty 64^3 box, lit from
/// straight above: the shadow's edge below it.
fn half_plane() -> (Volume, TransferFunction) {
    let vol = field_volume([64, 64, 64], [1.0; 3], |p| {
        if p.x < 0.0 && (p.y - 0.42).abs() < 0.01 {
            1.0
        } else {
            0.0
        }
    });
    let tf = TransferFunction::new(vec![[0.0, 1.0, 1.0, 1.0, 0.0], [0.5, 1.0, 1.0, 1.0, 0.999]])
        .unwrap();
    (vol, tf)
}

/// The variance across x of the shadow's edge at height y: of the edge's derivative, the light
/// sampled finely along x.
fn edge_variance(lf: &LightField, y: f64) -> f64 {
    let n = 1600;
    // From well inside the shadow (the box's side, where light leaks in past the box, 4 std
    // away) to the lit side.
    let xs: Vec<f64> = (0..=n).map(|i| -0.3 + 0.75 * i as f64 / n as f64).collect();
    let i: Vec<f64> = xs.iter().map(|&x| lf.at(DVec3::new(x, y, 0.0))).collect();
    let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for k in 0..n {
        let w = i[k + 1] - i[k];
        let x = 0.5 * (xs[k] + xs[k + 1]);
        m0 += w;
        m1 += w * x;
        m2 += w * x * x;
    }
    assert!(
        (m0 - 1.0).abs() < 0.02,
        "the edge rises from {} to {}",
        i[0],
        i[n]
    );
    m2 / m0 - (m1 / m0).powi(2)
}

#[test]
fn soft_shadow_edges_spread_as_a_gaussian() {
    // Behind the occluder the edge is erf-shaped with variance R^2 u after a distance u: the
    // growth between two depths is R^2 times their distance, whatever the edge's first width.
    // Measured within 1.2% (R 0.07: the lower edge's tails, 3.3 std wide there, reach the box's
    // side, where light leaks in); 3% allowed, a tenth of what a blur off by a step's half
    // (variance R^2 h instead of R^2 h / 2 per half step: a ratio of 2) would give.
    let (vol, tf) = half_plane();
    let f = Field::new(&vol, &tf, &Cut::default());
    let (y1, y2) = (0.2, -0.35);
    for r in [0.04, 0.07] {
        let lf = LightField::new(&f, DVec3::Y, r, Fineness::default(), &Job::default()).unwrap();
        let grown = edge_variance(&lf, y2) - edge_variance(&lf, y1);
        let want = r * r * (y1 - y2);
        eprintln!(
            "R {r}: variance grew by {grown:.3e}, want {want:.3e} (ratio {:.4})",
            grown / want
        );
        assert!(
            (grown / want - 1.0).abs() < 0.03,
            "R {r}: variance grew {grown:.5}, want {want:.5}"
        );
    }
    // R = 0: hard shadows, the edge as sharp far below as just under the occluder (measured
    // 1e-5 wide at both depths: each point's own line is marched exactly).
    let lf = LightField::new(&f, DVec3::Y, 0.0, Fineness::default(), &Job::default()).unwrap();
    let (v1, v2) = (edge_variance(&lf, y1), edge_variance(&lf, y2));
    let voxel = vol.min_voxel_size();
    eprintln!("R 0: edge std {:.5} then {:.5}", v1.sqrt(), v2.sqrt());
    assert!(
        v1.sqrt() < 0.5 * voxel && (v2 - v1).abs() < 0.01 * voxel * voxel,
        "hard edge std {} then {}",
        v1.sqrt(),
        v2.sqrt()
    );
}

// ---------------------------------------------------------------- hard shadows, exactly

/// Points well inside a box of half-extent h, on a lattice.
fn inside(h: DVec3) -> Vec<DVec3> {
    let mut v = Vec::new();
    for i in 0..7 {
        for j in 0..7 {
            for k in 0..7 {
                let t = DVec3::new(i as f64, j as f64, k as f64) / 6.0 * 1.8 - 0.9;
                v.push(t * h);
            }
        }
    }
    v
}

#[test]
fn hard_shadows_of_a_uniform_cube_are_beer_lambert() {
    // One extinction everywhere: the light at p is exp(-sigma * the way from p to the light
    // through the box), to rounding along an axis (every node sees the same depth), and
    // within a read's tolerance obliquely (the depth varies across the light, with kinks
    // where the box's edges are).
    let vol = common::uniform_cube();
    let (tf, sigma) = common::uniform_tf(0.02);
    let f = Field::new(&vol, &tf, &Cut::default());
    let h = 0.5 * f.e;
    for (l, tol) in [
        (DVec3::Y, ROUNDING),
        (DVec3::new(0.5, 0.8, -0.3).normalize(), READ_TOLERANCE),
        (DVec3::new(-0.9, 0.3, 0.2).normalize(), READ_TOLERANCE),
    ] {
        let lf = LightField::new(&f, l, 0.0, Fineness::default(), &Job::default()).unwrap();
        let mut worst: f64 = 0.0;
        for p in inside(h) {
            let (_, s1) = f.kept.ray(p, l).unwrap();
            let want = (-sigma * s1).exp();
            worst = worst.max((lf.at(p) - want).abs());
        }
        eprintln!("uniform cube, light {l}: worst error {worst:.2e}");
        assert!(worst < tol, "light {l}: error {worst:.2e}");
    }
}

#[test]
fn cut_away_matter_casts_no_shadow() {
    // The cube's upper half cropped away, then an oblique plane too: below, the light has
    // crossed only what is kept.
    let vol = common::uniform_cube();
    let (tf, sigma) = common::uniform_tf(0.02);
    let crop = Cut::new([0.0, 1.0, 0.0, 0.5, 0.0, 1.0], &[]).unwrap();
    let plane = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.4, 0.5], [0.3, -1.0, 0.2]).unwrap()],
    )
    .unwrap();
    // Measured 1e-8 in all three; READ_TOLERANCE where the light is oblique to the grid, as
    // above. Matter cut away and still casting its shadow would take 0.9 of the light.
    for (cut, l, tol) in [
        (crop, DVec3::Y, ROUNDING),
        (crop, DVec3::new(0.3, 0.9, 0.2).normalize(), READ_TOLERANCE),
        (plane, DVec3::Y, READ_TOLERANCE),
    ] {
        let f = Field::new(&vol, &tf, &cut);
        let lf = LightField::new(&f, l, 0.0, Fineness::default(), &Job::default()).unwrap();
        let mut worst: f64 = 0.0;
        let mut checked = 0;
        for p in inside(0.5 * f.e)
            .into_iter()
            .filter(|p| f.kept.contains(*p))
        {
            let Some((_, s1)) = f.kept.ray(p, l) else {
                continue; // on the region's face, leaving it
            };
            let want = (-sigma * s1).exp();
            worst = worst.max((lf.at(p) - want).abs());
            checked += 1;
        }
        eprintln!(
            "cut {:?}, light {l}: {checked} points, worst {worst:.2e}",
            cut.crop
        );
        assert!(checked > 50 && worst < tol, "error {worst:.2e}");
    }
}

// ---------------------------------------------------------------- convergence

/// The largest 8-bit difference between the truth at the default fineness and at half its
/// spacing and steps.
fn halving_changes(vol: &Volume, tf: &TransferFunction, scene: &Scene, size: u32) -> u8 {
    let at = |fine| {
        reference::render_with(
            vol,
            tf,
            &scene.check().unwrap(),
            size,
            size,
            fine,
            &Job::default(),
        )
        .unwrap()
        .to_rgb8()
    };
    let (a, b) = (at(Fineness::default()), at(Fineness::default().halved()));
    common::assert_shows_something(&a);
    mspp::metrics::max_diff(&a, &b)
}

fn crop() -> Cut {
    Cut::new([0.0, 1.0, 0.0, 0.8, 0.2, 1.0], &[]).unwrap()
}

fn plane() -> Cut {
    Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.55, 0.5], [-0.3, -1.0, 0.2]).unwrap()],
    )
    .unwrap()
}

#[test]
fn hard_shadow_truth_is_converged() {
    // The model's demand: halving the light's spacing and steps moves no 8-bit level by more
    // than one, on the blobs over their floor (dense, thin, a narrow TF band) and the halved
    // MRI head, with and without shading, cut and uncut.
    let blobs = common::blobs();
    let syn = TransferFunction::preset("synthetic").unwrap();
    let mri = common::small_mri();
    let mri_tf = TransferFunction::for_volume(None, &mri).unwrap();
    let cases = [
        ("blobs", &blobs, &syn, 0.0, Cut::default()),
        ("blobs, S 1, crop", &blobs, &syn, 1.0, crop()),
        ("MRI", &mri, &mri_tf, 0.0, Cut::default()),
        ("MRI, S 1, plane", &mri, &mri_tf, 1.0, plane()),
    ];
    for (name, vol, tf, s, cut) in cases {
        let scene = Scene {
            shading: s,
            cut,
            ..Scene::default()
        };
        let d = halving_changes(vol, tf, &scene, common::SIZE.0);
        eprintln!("{name}: halving the light's fineness moves {d} levels at most");
        assert!(
            d <= 1,
            "{name}: halving the light's fineness moved {d} levels"
        );
    }
}

/// What halving the light's fineness moves with soft shadows, at most: the model asks for 1.
/// The blobs' floor reaches the box's sides, where light enters its dense matter through a
/// sharp face: there the solver's grid is finer across and its steps shorter (see
/// `light::SOFT_DEPTH_AT_FACE`, `light::SOFT_DEPTH_STEP`); before it was, halving moved 2 levels
/// on them (228 values at R 0.05). Before the reads marched patches (each sample carried along
/// its own line from planes a voxel or two back, the blur over that way missed): 11, 16, 2 and 5.
const SOFT_HALVING_BOUNDS: [(&str, f64, u8); 4] = [
    ("blobs", 0.05, 1),
    ("blobs", 0.2, 1),
    ("MRI", 0.05, 1),
    ("MRI", 0.2, 1),
];

#[test]
fn soft_shadow_truth_converges() {
    let blobs = common::blobs();
    let syn = TransferFunction::preset("synthetic").unwrap();
    let mri = common::small_mri();
    let mri_tf = TransferFunction::for_volume(None, &mri).unwrap();
    for (name, r, bound) in SOFT_HALVING_BOUNDS {
        let (vol, tf) = if name == "blobs" {
            (&blobs, &syn)
        } else {
            (&mri, &mri_tf)
        };
        let scene = Scene {
            soft_shadows: r,
            ..Scene::default()
        };
        let d = halving_changes(vol, tf, &scene, common::SIZE.0);
        eprintln!("{name}, R {r}: halving the light's fineness moves {d} levels at most");
        assert!(d <= bound, "{name}, R {r}: halving moved {d} levels");
    }
}

// ---------------------------------------------------------------- the rest

#[test]
fn without_matter_the_light_is_one() {
    let vol = mspp::volume::synthetic::zero(16);
    let tf = gray();
    let f = Field::new(&vol, &tf, &Cut::default());
    for r in [0.0, 0.2] {
        let lf = LightField::new(
            &f,
            DVec3::new(0.3, 0.8, 0.5),
            r,
            Fineness::default(),
            &Job::default(),
        )
        .unwrap();
        for p in inside(0.5 * f.e) {
            assert!((lf.at(p) - 1.0).abs() < 1e-12);
        }
    }
}

#[test]
fn a_cancelled_truth_stops_promptly() {
    // Cancelled before it starts: no picture. Cancelled while the light is solved or the
    // pixels run (the embedded MRI with soft shadows): back well within a second (measured a
    // few ms after the cancel).
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let scene = Scene {
        soft_shadows: 0.2,
        ..Scene::default()
    };
    let stop = AtomicBool::new(true);
    let job = Job {
        done: None,
        cancel: Some(&stop),
    };
    let scene = scene.check().unwrap();
    assert!(reference::render_job(&vol, &tf, &scene, 64, 64, &job).is_none());
    stop.store(false, Ordering::Relaxed);
    // Cancelled 50 ms in, a job far longer than that on any machine (1200x900: about 30 s of
    // work on two cores, seconds on sixteen); back within a second of the cancel.
    let cancelled_at = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(50));
            *cancelled_at.lock().unwrap() = Some(Instant::now());
            stop.store(true, Ordering::Relaxed);
        });
        let out = reference::render_job(&vol, &tf, &scene, 1200, 900, &job);
        let back = Instant::now();
        let at = cancelled_at.lock().unwrap().expect("the cancel came first");
        let took = back - at;
        eprintln!("cancelled 50 ms in: back {took:?} after the cancel");
        assert!(out.is_none());
        assert!(took < Duration::from_millis(1000), "took {took:?}");
    });
}
