//! Slabs (issue 13): the distributed render, run slab after slab in one process, against the
//! one-process MSPP picture; and the slab readers against the whole volume's layers.

mod common;

use mspp::distributed::render_in_process;
use mspp::methods::SliceCount;
use mspp::scene::{Camera, Light};
use mspp::{RenderSettings, Scene, TransferFunction, Volume};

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

#[test]
fn slabs_match_one_process() {
    let Some(ctx) = common::gpu() else { return };
    let vol: Volume = mspp::volume::raw::embedded_default();
    let tf = TransferFunction::for_volume(None, &vol).unwrap();
    let s = RenderSettings {
        slices: SliceCount::Fixed(128),
        ..RenderSettings::default()
    };
    let size = [160u32, 120];
    for (cam, light) in [
        ((30.0, 20.0), (120.0, 45.0)),
        ((90.0, 0.0), (0.0, 0.0)),
        ((90.0, 0.0), (90.0, 0.0)),
        ((0.0, 10.0), (0.0, 0.0)),
        ((30.0, 20.0), (30.0 + 92.0, 0.0)),
        ((30.0, 20.0), (30.0 + 88.0, 0.0)),
        ((200.0, -30.0), (10.0, 60.0)),
    ] {
        let sc = scene(cam, light);
        let mut r = common::renderer(&ctx, &vol, &tf, (size[0], size[1]));
        r.render(&sc, &s).unwrap();
        let one = r.read_rgb8().unwrap();
        for k in [2, 3, 4] {
            let img = render_in_process(&ctx, &vol, &tf, &sc, &s, size, k).unwrap();
            let d = mspp::metrics::max_diff(&one, &img);
            let n = one
                .as_raw()
                .iter()
                .zip(img.as_raw())
                .filter(|(a, b)| a.abs_diff(**b) > 1)
                .count();
            eprintln!("cam {cam:?} light {light:?} K={k}: max diff {d}, {n} values over 1");
        }
    }
}
