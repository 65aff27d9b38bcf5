//! The cut on the CPU: the kept region's geometry (polygons cut by planes against a brute force,
//! rays, bounds, boxes left out), its checks and JSON, the slice stack and frame setup under a
//! cut, and the ground truth's cut.

mod common;

use glam::DVec3;
use mspp::model::cut::{ClipPlane, Cut, Region, MAX_PLANES};
use mspp::model::transfer::TfFile;
use mspp::render::frame::{FrameRequest, Purpose};
use mspp::slicer::{cut_aabb, BoxSet, KeptStack, SliceStack};
use mspp::{Method, RenderSettings, Scene, SliceCount, TransferFunction};

/// A small deterministic generator (xorshift), for repeatable random cases.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }

    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if v.length() > 0.1 && v.length() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

fn area(poly: &[DVec3]) -> f64 {
    let mut a = DVec3::ZERO;
    for k in 0..poly.len() {
        a += poly[k].cross(poly[(k + 1) % poly.len()]);
    }
    0.5 * a.length()
}

/// Whether p lies in the convex polygon (on its plane), within `eps`.
fn in_polygon(poly: &[DVec3], p: DVec3, eps: f64) -> bool {
    let n = (poly[1] - poly[0]).cross(poly[2] - poly[0]).normalize();
    (0..poly.len()).all(|k| {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        (b - a).cross(p - a).dot(n) >= -eps
    })
}

/// Points spread over a convex polygon (barycentric over its fan).
fn points_in(poly: &[DVec3], rng: &mut Rng, n: usize) -> Vec<DVec3> {
    let mut out = Vec::new();
    for _ in 0..n {
        let k = 1 + (rng.next() * (poly.len() - 2) as f64) as usize;
        let k = k.min(poly.len() - 2);
        let (mut u, mut v) = (rng.next(), rng.next());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        out.push(poly[0] + (poly[k] - poly[0]) * u + (poly[k + 1] - poly[0]) * v);
    }
    out
}

fn region(planes: Vec<(DVec3, f64)>) -> Region {
    Region {
        lo: DVec3::splat(-10.0),
        hi: DVec3::splat(10.0),
        planes,
        cropped: false,
    }
}

#[test]
fn polygons_cut_by_planes_keep_exactly_the_kept_points() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut cases = 0;
    for _ in 0..400 {
        // A slice of a random box, cut by one to three random planes.
        let lo = DVec3::new(
            rng.range(-0.5, 0.0),
            rng.range(-0.5, 0.0),
            rng.range(-0.5, 0.0),
        );
        let hi = lo
            + DVec3::new(
                rng.range(0.1, 0.5),
                rng.range(0.1, 0.5),
                rng.range(0.1, 0.5),
            );
        let s = rng.unit();
        let t = s.dot(0.5 * (lo + hi)) + rng.range(-0.05, 0.05);
        let poly = cut_aabb(lo, hi, s, t);
        if poly.len() < 3 {
            continue;
        }
        let planes: Vec<(DVec3, f64)> = (0..1 + (rng.next() * 3.0) as usize)
            .map(|_| {
                let n = rng.unit();
                (n, n.dot(0.5 * (lo + hi)) + rng.range(-0.15, 0.15))
            })
            .collect();
        let r = region(planes.clone());
        let cut = r.clip_polygon(&poly);
        let kept = |p: DVec3| planes.iter().all(|(n, d)| n.dot(p) >= *d);
        let margin = |p: DVec3| {
            planes
                .iter()
                .map(|(n, d)| (n.dot(p) - d).abs())
                .fold(f64::MAX, f64::min)
        };
        // Brute force: points of the slice are in the cut polygon exactly where they are kept
        // (away from the planes, where rounding decides).
        for p in points_in(&poly, &mut rng, 200) {
            if margin(p) < 1e-9 {
                continue;
            }
            let inside = cut.len() >= 3 && in_polygon(&cut, p, 1e-12);
            assert_eq!(inside, kept(p), "point {p} of a slice cut by {planes:?}");
        }
        if cut.len() >= 3 {
            // Convex, on the slice's plane, inside the slice, every corner kept.
            let n = (cut[1] - cut[0]).cross(cut[2] - cut[0]);
            for k in 0..cut.len() {
                let (a, b, c) = (cut[k], cut[(k + 1) % cut.len()], cut[(k + 2) % cut.len()]);
                assert!((b - a).cross(c - b).dot(n) >= -1e-12, "not convex: {cut:?}");
                assert!((s.dot(a) - t).abs() < 1e-12);
                assert!(in_polygon(&poly, a, 1e-9));
                assert!(planes.iter().all(|(n, d)| n.dot(a) >= d - 1e-9));
            }
            assert!(area(&cut) <= area(&poly) + 1e-12);
            cases += 1;
        }
    }
    assert!(cases > 100, "only {cases} polygons were kept in part");
}

#[test]
fn neighbouring_pieces_share_their_cut_edges_to_the_bit() {
    // Two boxes sharing the face x = 0, one slice across both, one oblique plane through both.
    let (a, b) = (
        (DVec3::new(-0.3, -0.2, -0.2), DVec3::new(0.0, 0.2, 0.2)),
        (DVec3::new(0.0, -0.2, -0.2), DVec3::new(0.3, 0.2, 0.2)),
    );
    let s = DVec3::new(0.2, 0.3, 1.0).normalize();
    let r = region(vec![(DVec3::new(0.3, 1.0, -0.4).normalize(), 0.02)]);
    let pa = r.clip_polygon(&cut_aabb(a.0, a.1, s, 0.01));
    let pb = r.clip_polygon(&cut_aabb(b.0, b.1, s, 0.01));
    let on_face = |p: &[DVec3]| p.iter().copied().filter(|q| q.x == 0.0).collect::<Vec<_>>();
    let (mut fa, mut fb) = (on_face(&pa), on_face(&pb));
    let key = |q: &DVec3| (q.y.to_bits(), q.z.to_bits());
    fa.sort_by_key(key);
    fb.sort_by_key(key);
    assert_eq!(fa.len(), 2, "{pa:?}");
    assert_eq!(fa, fb, "the shared edge's ends differ");
}

#[test]
fn rays_and_bounds_of_the_region_match_a_brute_force() {
    let e = DVec3::new(1.0, 0.8, 0.6);
    let cut = Cut::new(
        [0.1, 0.9, 0.0, 0.7, 0.2, 1.0],
        &[
            ClipPlane::new([0.5, 0.5, 0.5], [1.0, 1.0, 0.0]).unwrap(),
            ClipPlane::new([0.3, 0.4, 0.5], [-0.2, 0.1, 1.0]).unwrap(),
        ],
    )
    .unwrap();
    let r = cut.region(e);
    // Contains agrees with the texture-space definition.
    let mut rng = Rng(42);
    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    for _ in 0..20000 {
        let t = DVec3::new(rng.next(), rng.next(), rng.next());
        let p = (t - 0.5) * e;
        let c = &cut.crop;
        let tex_in = (0..3).all(|a| t[a] >= c[2 * a] && t[a] <= c[2 * a + 1])
            && cut
                .planes()
                .iter()
                .all(|pl| DVec3::from_array(pl.normal).dot(t - DVec3::from_array(pl.point)) >= 0.0);
        assert_eq!(r.contains(p), tex_in, "{t}");
        if tex_in {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let (blo, bhi) = r
        .bounds_within(-0.5 * e, 0.5 * e)
        .expect("something is kept");
    assert!(
        blo.cmple(lo).all() && bhi.cmpge(hi).all(),
        "bounds {blo} {bhi} miss {lo} {hi}"
    );
    assert!((blo - lo).max_element() < 0.02 && (hi - bhi).max_element() < 0.02);
    // A ray is inside the region exactly between its entry and exit.
    for _ in 0..500 {
        let o = rng.unit() * 2.0;
        let d = (rng.unit() * 0.3 - o).normalize();
        let hit = r.ray(o, d);
        for k in 0..400 {
            let s = k as f64 * 0.01;
            let inside = r.contains(o + d * s);
            let between = hit.is_some_and(|(a, b)| s > a + 1e-9 && s < b - 1e-9);
            let near = hit.is_some_and(|(a, b)| (s - a).abs() < 1e-9 || (s - b).abs() < 1e-9);
            if !near {
                assert_eq!(inside, between, "ray {o} {d} at {s}: {hit:?}");
            }
        }
    }
    // Boxes left out hold nothing kept.
    for _ in 0..500 {
        let c = DVec3::new(
            rng.range(-0.5, 0.5),
            rng.range(-0.4, 0.4),
            rng.range(-0.3, 0.3),
        );
        let h = DVec3::splat(rng.range(0.01, 0.1));
        if r.excludes_box(c - h, c + h) {
            for _ in 0..50 {
                let p = c + (DVec3::new(rng.next(), rng.next(), rng.next()) * 2.0 - 1.0) * h;
                assert!(!r.contains(p), "box at {c} was left out but holds {p}");
            }
        }
    }
    // Nothing kept: no bounds.
    let none = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[
            ClipPlane::new([0.4, 0.5, 0.5], [1.0, 0.0, 0.0]).unwrap(),
            ClipPlane::new([0.3, 0.5, 0.5], [-1.0, 0.0, 0.0]).unwrap(),
        ],
    )
    .unwrap();
    assert_eq!(none.region(e).bounds_within(-0.5 * e, 0.5 * e), None);
}

#[test]
fn bad_cuts_are_refused_with_what_is_wrong() {
    let whole = [0.0, 1.0, 0.0, 1.0, 0.0, 1.0];
    let bad = |crop: [f64; 6], want: &str| {
        let e = Cut::new(crop, &[]).unwrap_err().to_string();
        assert!(e.contains(want), "{crop:?}: {e}");
    };
    bad([0.5, 0.5, 0.0, 1.0, 0.0, 1.0], "keeps nothing");
    bad([0.0, 1.0, 0.7, 0.2, 0.0, 1.0], "crop y");
    bad([0.0, 1.2, 0.0, 1.0, 0.0, 1.0], "within 0..1");
    bad([-0.1, 1.0, 0.0, 1.0, 0.0, 1.0], "within 0..1");
    bad([0.0, 1.0, 0.0, 1.0, 0.0, f64::NAN], "crop z");
    let e = ClipPlane::new([0.5; 3], [0.0; 3]).unwrap_err().to_string();
    assert!(e.contains("zero"), "{e}");
    assert!(ClipPlane::new([f64::INFINITY, 0.5, 0.5], [1.0, 0.0, 0.0]).is_err());
    let p = ClipPlane::new([0.5; 3], [1.0, 0.0, 0.0]).unwrap();
    let mut c = Cut::new(whole, &[p; MAX_PLANES]).unwrap();
    let e = c.push(p).unwrap_err().to_string();
    assert!(e.contains("seventh"), "{e}");
    assert!(Cut::new(whole, &[p; MAX_PLANES + 1]).is_err());
    c.remove(0);
    assert_eq!(c.planes().len(), MAX_PLANES - 1);
    assert!(Cut::default().is_whole() && !c.is_whole());
}

#[test]
fn a_cut_goes_to_json_and_back_and_rides_with_a_tf() {
    let cut = Cut::new(
        [0.0, 0.5, 0.1, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.5, 0.5], [0.0, -1.0, 1.0]).unwrap()],
    )
    .unwrap();
    let json = serde_json::to_string(&cut).unwrap();
    assert!(
        json.contains("\"crop\"") && json.contains("\"planes\""),
        "{json}"
    );
    assert_eq!(serde_json::from_str::<Cut>(&json).unwrap(), cut);
    // A bad cut in a file is an error, not a cut.
    assert!(serde_json::from_str::<Cut>(r#"{"crop": [0.6, 0.5, 0, 1, 0, 1]}"#).is_err());
    let tf = TransferFunction::preset("mri").unwrap();
    let saved = TfFile::to_json(&tf, Some(&cut));
    assert_eq!(TransferFunction::from_json(&saved).unwrap(), tf);
    assert_eq!(TfFile::from_json(&saved).unwrap().cut, Some(cut));
    assert_eq!(TfFile::from_json(&tf.to_json()).unwrap().cut, None);
    assert!(TfFile::from_json(
        "{\"points\": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 1]], \"cut\": {\"crop\": [1]}}"
    )
    .is_err());
}

#[test]
fn slices_cut_by_planes_lie_in_the_region_and_none_is_left_empty() {
    let e = DVec3::new(1.0, 0.9, 0.7);
    let cut = Cut::new(
        [0.1, 0.9, 0.0, 1.0, 0.0, 0.8],
        &[ClipPlane::new([0.5, 0.5, 0.5], [0.3, 1.0, 0.5]).unwrap()],
    )
    .unwrap();
    let r = cut.region(e);
    let (lo, hi) = r.crop_box(-0.5 * e, 0.5 * e).unwrap();
    let sweep = DVec3::new(0.3, 1.0, 0.5).normalize();
    let mut s = SliceStack::new(e, sweep, 64);
    s.rebuild_boxes(e, &[(lo, hi)], &r.planes, sweep, 64);
    assert!(s.count > 10 && s.count < 40, "{} slices kept", s.count);
    for i in 0..s.count as usize {
        assert!(s.pieces(i).count() > 0, "slice {i} is empty");
        for p in s.pieces(i) {
            for q in p {
                assert!(r.planes.iter().all(|(n, d)| n.dot(*q) >= d - 1e-9), "{q}");
            }
        }
    }
    // A plane parallel to the slices keeps whole slices on its side.
    let mut whole = SliceStack::new(e, sweep, 64);
    whole.rebuild_boxes(e, &[(lo, hi)], &[], sweep, 64);
    assert!(s.count < whole.count);
    let last = s.count as usize - 1;
    let (kept, all) = (
        s.area(last),
        whole.area(last + s.skipped as usize - whole.skipped as usize),
    );
    assert!(
        (kept - all).abs() < 1e-9,
        "a slice the plane misses is whole: {kept} {all}"
    );
    // The kept stack follows the planes: moving one rebuilds it.
    let mut k = KeptStack::default();
    let set = BoxSet::new(vec![(lo, hi)]);
    k.update(e, &set, &r, sweep, 64);
    let v = k.version;
    k.update(e, &set, &r, sweep, 64);
    assert_eq!(k.version, v, "nothing changed");
    let moved = Cut::new(
        cut.crop,
        &[ClipPlane::new([0.5, 0.6, 0.5], [0.3, 1.0, 0.5]).unwrap()],
    )
    .unwrap()
    .region(e);
    k.update(e, &set, &moved, sweep, 64);
    assert_eq!(k.version, v + 1);
}

#[test]
fn frame_setup_fits_the_light_and_the_boxes_to_what_is_kept() {
    let vol = mspp::volume::synthetic::blobs_over_floor(32);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let s = RenderSettings {
        method: Method::Mspp,
        slices: SliceCount::Fixed(64),
        ..RenderSettings::default()
    };
    let at = |cut: Cut| {
        let scene = Scene {
            cut,
            ..Scene::default()
        };
        let (scene, s) = (scene.check().unwrap(), s.check(&common::LAVAPIPE).unwrap());
        let req = FrameRequest {
            caps: &common::LAVAPIPE,
            volume: &vol,
            scene: &scene,
            settings: &s,
            layers: &[],
            image: [128, 96],
            incoming: None,
            purpose: Purpose::Picture,
        };
        let (f, stack) = common::frame_setup(&req, &tf).unwrap();
        (f, stack.stack.vertices.len())
    };
    let (whole, tris) = at(Cut::default());
    assert!(!whole.variant.cropped && whole.variant.planes == 0);
    let half = Cut::new([0.0, 0.5, 0.0, 1.0, 0.0, 1.0], &[]).unwrap();
    let (h, htris) = at(half);
    assert!(h.variant.cropped && h.variant.planes == 0);
    let area = |f: &mspp::render::frame::FrameSetup| {
        let [w, h] = f.plan.shadow.unwrap().size;
        w * h
    };
    assert!(
        area(&h) < area(&whole),
        "the light buffer fits what is kept"
    );
    assert!(htris < tris, "fewer triangles: {htris} of {tris}");
    assert!(
        h.clip.1.x <= 1e-12,
        "the clip box ends at the crop: {:?}",
        h.clip
    );
    let plane = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[ClipPlane::new([0.5, 0.5, 0.5], [1.0, 0.2, 0.1]).unwrap()],
    )
    .unwrap();
    let (p, _) = at(plane);
    assert!(!p.variant.cropped && p.variant.planes == 1);
    assert_eq!(p.uniforms.planes[1], [0.0; 4], "unused planes are zero");
    // Planes that together keep nothing: one clear, nothing lit.
    let nothing = Cut::new(
        [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
        &[
            ClipPlane::new([0.6, 0.5, 0.5], [1.0, 0.0, 0.0]).unwrap(),
            ClipPlane::new([0.4, 0.5, 0.5], [-1.0, 0.0, 0.0]).unwrap(),
        ],
    )
    .unwrap();
    let (n, _) = at(nothing);
    assert_eq!(
        n.plan.steps,
        vec![mspp::plan::Step::Pass(mspp::plan::Pass::Clear)]
    );
}

#[test]
fn the_ground_truth_keeps_only_the_region() {
    // Blobs over a floor, the floor cut away by a crop above it: the truth is that of the
    // volume with the floor's voxels set to zero, but within a voxel of the cut (the trilinear
    // samples there blend the zeros in), and both differ from the uncut truth.
    let vol = mspp::volume::synthetic::blobs_over_floor(24);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let keep = Cut::new([0.0, 1.0, 0.25, 1.0, 0.0, 1.0], &[]).unwrap();
    let scene = Scene {
        cut: keep,
        ..Scene::default()
    };
    let cut = mspp::reference::render(&vol, &tf, &scene.check().unwrap(), 48, 48).to_rgb8();
    let mut zeroed = vol.clone();
    let [nx, ny, nz] = vol.dims;
    for z in 0..nz as usize {
        for y in 0..ny as usize {
            for x in 0..nx as usize {
                if (y as f64 + 0.5) / (ny as f64) < 0.25 {
                    zeroed.values[x + nx as usize * (y + ny as usize * z)] = 0.0;
                }
            }
        }
    }
    let uncut = Scene::default();
    let uncut = uncut.check().unwrap();
    let zero_truth = mspp::reference::render(&zeroed, &tf, &uncut, 48, 48).to_rgb8();
    let full_truth = mspp::reference::render(&vol, &tf, &uncut, 48, 48).to_rgb8();
    let p = mspp::metrics::psnr(&cut, &zero_truth);
    let q = mspp::metrics::psnr(&cut, &full_truth);
    eprintln!("cut truth vs zeroed volume: {p:.1} dB; vs uncut: {q:.1} dB");
    assert!(
        p > 30.0 && q < p - 5.0,
        "{p:.1} dB to the zeroed volume, {q:.1} to the uncut"
    );
}

/// Moving a face of a crop already thinner than a voxel keeps it where it is instead of
/// panicking (a checked crop may be that thin: `--crop 0.95,1,...` on 10 voxels).
#[test]
fn a_face_of_a_thin_crop_moves_without_panicking() {
    let mut c = mspp::model::cut::Cut::new([0.95, 1.0, 0.0, 1.0, 0.0, 1.0], &[]).unwrap();
    c.move_face(0, true, 0.3, [10, 10, 10]);
    c.move_face(0, false, 0.3, [10, 10, 10]);
    c.move_face(0, true, -0.5, [10, 10, 10]);
    assert!(c.crop[0] < c.crop[1], "{:?}", c.crop);
    assert!((0.0..=1.0).contains(&c.crop[0]) && (0.0..=1.0).contains(&c.crop[1]));
    // An ordinary move still moves, by the asked amount.
    let mut c = mspp::model::cut::Cut::new([0.2, 0.8, 0.0, 1.0, 0.0, 1.0], &[]).unwrap();
    c.move_face(0, false, 0.1, [10, 10, 10]);
    assert!((c.crop[0] - 0.3).abs() < 1e-12);
}
