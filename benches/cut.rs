//! `cargo bench --bench cut`: what the cut costs the CPU while a plane is dragged: each frame the
//! kept boxes are recomputed and the slice stack is cut again (the head CT under the bone TF,
//! 256 slices, the floor issue's view), with no plane, one, and six, beside the stack the uncut
//! frame keeps. Medians of 15 rebuilds, each with the plane moved; nothing is asserted.

use std::time::Instant;

use glam::DVec3;
use mspp::model::cut::{ClipPlane, Cut};
use mspp::render::boxes::{Boxes, SliceSource};
use mspp::slicer::KeptStack;
use mspp::{EmptySpace, Scene, TransferFunction};

/// The planes of the k-th rebuild (each moved a little from the last).
type Planes = Box<dyn Fn(usize) -> Vec<ClipPlane>>;

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/cranium_ct_256x256x108_uint16.raw");
    let opts = mspp::volume::formats::LoadOptions {
        spacing: Some([0.957, 0.957, 1.5]),
        ..Default::default()
    };
    let vol = match mspp::volume::formats::open(&path, &opts, None) {
        Ok(v) => v,
        Err(e) => {
            eprintln!("no head CT here ({e}): the embedded MRI instead");
            mspp::volume::formats::raw::embedded_default()
        }
    };
    let tf = TransferFunction::for_volume(Some("ct-bone"), &vol).expect("a preset");
    let e = DVec3::from_array(vol.extent());
    let scene = Scene {
        camera: mspp::Camera {
            azimuth: 180.0,
            elevation: 70.0,
            distance: 2.6,
            fov_y: 30.0,
        },
        ..Scene::default()
    };
    let (forward, _, _) = scene.camera.basis();
    let (axis, _) = mspp::model::scene::half_angle_axis(-forward, scene.light.dir());
    let sweep = -axis;
    let mut boxes = Boxes::new(&vol, &tf);
    let runs = if quick { 2 } else { 15 };
    let six = |k: usize| {
        let s = 0.01 * k as f64;
        let normals = [
            [1.0, 0.2, 0.0],
            [-1.0, 0.0, 0.2],
            [0.0, 1.0, 0.2],
            [0.2, -1.0, 0.0],
            [0.0, 0.2, 1.0],
            [0.0, 0.0, -1.0],
        ];
        normals
            .iter()
            .map(|n| {
                let u = DVec3::from_array(*n).normalize();
                ClipPlane::new((0.5 - (0.35 - s) * u).to_array(), *n).unwrap()
            })
            .collect::<Vec<_>>()
    };
    let cases: [(&str, Planes); 3] = [
        ("no plane (the crop box only)", Box::new(|_| Vec::new())),
        (
            "one oblique plane",
            Box::new(|k| {
                vec![ClipPlane::new([0.5 + 0.01 * k as f64, 0.5, 0.5], [1.0, 0.0, 0.3]).unwrap()]
            }),
        ),
        ("six planes around the centre", Box::new(six)),
    ];
    println!(
        "# {} {:?}, 256 slices along the half-angle axis",
        vol.name, vol.dims
    );
    for (name, planes) in &cases {
        let mut times = Vec::new();
        let mut tris = 0;
        for k in 0..runs {
            let crop = [0.0, 1.0 - 0.001 * k as f64, 0.0, 1.0, 0.0, 1.0];
            let cut = Cut::new(crop, &planes(k)).unwrap();
            let t = Instant::now();
            boxes.set_cut(&cut);
            let region = boxes.region().clone();
            let (set, _) = boxes.boxes(SliceSource::Visible(EmptySpace::Bricks));
            let mut stack = KeptStack::default();
            stack.update(e, set, &region, sweep, 256);
            times.push(t.elapsed().as_secs_f64() * 1e3);
            tris = stack.stack.vertices.len() / 3;
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{name}: {:.1} ms a rebuild (median of {runs}), {tris} triangles",
            times[times.len() / 2]
        );
    }
}
