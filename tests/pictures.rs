//! Picture fingerprints for refactors that must change no pixel: renders a fixed set of scenes
//! (every method and variant, m = 1..8, 16, 32, shadows on and off, both shadow estimators, both
//! blend orders, a light buffer larger than the image, every light precision) and writes one line
//! per picture, `scene<TAB>hash of the 8-bit image<TAB>hash of the attenuation image`, to the file
//! named by `MSPP_PICTURES_OUT`. Ignored by default: the hashes are exact, so they only compare
//! builds on one driver, never a build against a stored file. `scripts/same-pictures.sh` renders
//! these scenes through the command line now (`tests/pictures/scenes.txt`, made from this test's
//! loops; `mspp pictures` writes the same lines); this test stays as what a commit from before
//! that command runs, and its `compare` as the script's tolerance check.

use std::fmt::Write;
use std::hash::{Hash, Hasher};

use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::{
    Light, LightPrecision, Method, MsppVariant, RenderSettings, Renderer, Scene, ShadowEstimator,
    SliceCount, TransferFunction,
};

/// Leaves out what builds before bricks and early termination could not do (a build that
/// predates them has neither field: scripts/same-pictures.sh drops these lines for it).
#[allow(unused)]
fn set_old(s: &mut RenderSettings) {
    s.empty_space = mspp::EmptySpace::Bounds; // newer-only
    s.terminate = false; // newer-only
}

fn hash(bytes: &[u8]) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

#[test]
#[ignore = "writes fingerprints for scripts/same-pictures.sh"]
fn fingerprints() {
    let out = std::env::var("MSPP_PICTURES_OUT").expect("set MSPP_PICTURES_OUT");
    let ctx = GpuContext::headless(AdapterPreference::Cpu).expect("a GPU adapter");
    // MSPP_PICTURES_DIR: also write every picture there, to compare with a tolerance.
    let pictures_dir = std::env::var_os("MSPP_PICTURES_DIR").map(std::path::PathBuf::from);
    if let Some(d) = &pictures_dir {
        std::fs::create_dir_all(d).unwrap();
    }
    let vols = [
        mspp::volume::synthetic::blobs_over_floor(48),
        mspp::volume::formats::raw::embedded_default()
            .downsample(2)
            .unwrap(),
    ];
    // Front to back (the default scene) and back to front (light behind the volume).
    let scenes = [
        ("ftb", Scene::default()),
        (
            "btf",
            Scene {
                light: Light {
                    azimuth: 200.0,
                    elevation: -10.0,
                },
                ..Scene::default()
            },
        ),
    ];
    let mut lines = String::new();
    for vol in &vols {
        let tf = TransferFunction::preset(if vol.name == "blobs" {
            "synthetic"
        } else {
            "mri"
        })
        .unwrap();
        for size in [(96u32, 80u32), (40, 36)] {
            let mut r = Renderer::new(ctx.clone(), size.0, size.1).unwrap();
            r.set_volume(vol).unwrap();
            r.set_transfer_function(&tf);
            let mut cases: Vec<RenderSettings> = Vec::new();
            // MSPP_PICTURES_OLD=1: the settings of builds before bricks and early termination,
            // to hold a newer build against them.
            let old = std::env::var_os("MSPP_PICTURES_OLD").is_some();
            let mut base = RenderSettings {
                slices: SliceCount::Fixed(100),
                ..RenderSettings::default()
            };
            if old {
                set_old(&mut base);
            }
            for method in [Method::ViewAligned, Method::HalfAngle] {
                cases.push(RenderSettings { method, ..base });
            }
            for m in (1..=8).chain([16, 32]) {
                for variant in [MsppVariant::Prefix, MsppVariant::Paper] {
                    cases.push(RenderSettings {
                        method: Method::Mspp,
                        spp: m,
                        variant,
                        ..base
                    });
                }
                cases.push(RenderSettings {
                    method: Method::Floor,
                    spp: m,
                    ..base
                });
            }
            let more: Vec<RenderSettings> = cases
                .iter()
                .filter(|s| s.method != Method::ViewAligned)
                .map(|s| RenderSettings {
                    estimator: ShadowEstimator::Plain,
                    ..*s
                })
                .collect();
            cases.extend(more);
            for p in [LightPrecision::Unorm8, LightPrecision::Float16] {
                cases.push(RenderSettings {
                    light_precision: p,
                    method: Method::Mspp,
                    spp: 6,
                    ..base
                });
            }
            for m in [2, 5, 12] {
                cases.push(RenderSettings {
                    light_res: Some(150),
                    method: Method::Mspp,
                    spp: m,
                    ..base
                });
            }
            cases.push(RenderSettings {
                slices: SliceCount::Auto,
                ..base
            });
            for (sname, sc) in &scenes {
                for shadows in [true, false] {
                    let sc = Scene { shadows, ..*sc };
                    for s in &cases {
                        if !shadows && s.estimator == ShadowEstimator::Plain {
                            continue;
                        }
                        let key = format!(
                            "{} {}x{} {sname} shadows={shadows} {:?} {:?} m={} {:?} {:?} res={:?} {:?}",
                            vol.name,
                            size.0,
                            size.1,
                            s.method,
                            s.variant,
                            s.spp,
                            s.estimator,
                            s.light_precision,
                            s.light_res,
                            s.slices
                        );
                        let st = r.render(&sc, s).unwrap_or_else(|e| panic!("{key}: {e}"));
                        let img = r.read_rgb8().unwrap();
                        if let Some(dir) = &pictures_dir {
                            img.save(dir.join(format!("{:04}.png", lines.lines().count())))
                                .unwrap();
                        }
                        let att = r
                            .read_attenuation()
                            .unwrap()
                            .map(|a| hash(a.as_raw()))
                            .unwrap_or(0);
                        writeln!(
                            lines,
                            "{key}\t{:016x}\t{att:016x}\tpasses={} draws={}",
                            hash(img.as_raw()),
                            st.passes,
                            st.draw_calls
                        )
                        .unwrap();
                    }
                }
            }
        }
    }
    if let Some(d) = &pictures_dir {
        std::fs::write(d.join("keys.txt"), &lines).unwrap();
    }
    std::fs::write(&out, lines).unwrap();
}

/// Compares the pictures of two `fingerprints` runs (`MSPP_PICTURES_A`, `MSPP_PICTURES_B`: their
/// `MSPP_PICTURES_DIR`s): prints every scene that differs with its largest difference and fails
/// where one differs by more than `MSPP_PICTURES_WITHIN` levels (default 0).
#[test]
#[ignore = "compares two fingerprint runs for scripts/same-pictures.sh"]
fn compare() {
    let dir =
        |v| std::path::PathBuf::from(std::env::var_os(v).expect("set MSPP_PICTURES_A and _B"));
    let (a, b) = (dir("MSPP_PICTURES_A"), dir("MSPP_PICTURES_B"));
    let within: u8 = std::env::var("MSPP_PICTURES_WITHIN")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let keys: Vec<String> = std::fs::read_to_string(b.join("keys.txt"))
        .unwrap()
        .lines()
        .map(|l| l.split('\t').next().unwrap().to_string())
        .collect();
    let mut worst = 0;
    let mut differ = 0;
    for (i, key) in keys.iter().enumerate() {
        let name = format!("{i:04}.png");
        let pa = image::open(a.join(&name)).unwrap().to_rgb8();
        let pb = image::open(b.join(&name)).unwrap().to_rgb8();
        let d = mspp::metrics::max_diff(&pa, &pb);
        if d > 0 {
            differ += 1;
            let n = pa
                .as_raw()
                .iter()
                .zip(pb.as_raw())
                .filter(|(x, y)| x != y)
                .count();
            println!("{key}: {d} levels at most, {n} channels differ");
        }
        worst = worst.max(d);
    }
    println!(
        "{differ} of {} pictures differ; largest difference {worst} levels",
        keys.len()
    );
    assert!(worst <= within, "{worst} levels > {within}");
}
