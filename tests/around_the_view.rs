//! What users do around the 3D view, end to end: `mspp slice` against the voxels it shows (and
//! the GPU slice views against it), the anatomy read from a file's header, a volume shown the way
//! a radiologist expects, sessions through `render`, and `movie`.

use std::path::{Path, PathBuf};
use std::process::Command;

use mspp::volume::orient::{Anatomy, SliceAxis, SliceLayout};
use mspp::volume::Meta;

mod common;

use common::{error_line, mspp};

fn tmp(name: &str) -> PathBuf {
    common::tmp_in("mspp-around", name)
}

const DIMS: [usize; 3] = [3, 4, 5];

/// Every voxel its own value (all distinct, all < 256).
fn value(x: usize, y: usize, z: usize) -> u8 {
    (4 * (1 + x + 3 * y + 12 * z)) as u8
}

/// A 3x4x5 uint8 NRRD in LPS whose index axes run toward R (x), S (y, 2 mm) and A (z): every
/// anatomical plane needs its axes swapped and mirrored.
fn oblique_nrrd() -> PathBuf {
    let p = tmp("axes.nrrd");
    let mut bytes = b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 4 5\n\
space: left-posterior-superior\nspace directions: (-1,0,0) (0,0,2) (0,-1,0)\n\
space origin: (0,0,0)\nencoding: raw\n\n"
        .to_vec();
    for z in 0..DIMS[2] {
        for y in 0..DIMS[1] {
            for x in 0..DIMS[0] {
                bytes.push(value(x, y, z));
            }
        }
    }
    // Tests run at once and each writes it: whole files only (a rename is atomic).
    let part = tmp(&format!("axes-{:?}.part", std::thread::current().id()));
    std::fs::write(&part, bytes).unwrap();
    std::fs::rename(&part, &p).unwrap();
    p
}

fn slice(file: &Path, extra: &[&str]) -> image::GrayImage {
    let out = tmp(&format!(
        "slice-{}.png",
        extra.join("_").replace([',', '-'], "")
    ));
    let mut args = vec![
        "slice",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = mspp(&args);
    assert!(ok, "{stderr}");
    assert!(stdout.is_empty() && stderr.is_empty(), "{stdout}{stderr}");
    image::open(&out).unwrap().to_luma8()
}

/// Each plane shows its voxels in radiological layout: axial from the feet (R on the left, A
/// up), coronal from the front (R left, S up), sagittal from the left (A left, S up). The
/// expected voxels are written out by hand from the header, not by the library's layout.
#[test]
fn slice_shows_the_voxels_of_its_plane_in_radiological_layout() {
    let f = oblique_nrrd();
    let w = ["--window", "0,255"];
    // Axial: across y's plane; columns toward L = x reversed, rows toward P = z reversed.
    let img = slice(&f, &["--axis", "axial", "--index", "2", w[0], w[1]]);
    assert_eq!(img.dimensions(), (3, 5));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(
            p[0],
            value(2 - c as usize, 2, 4 - r as usize),
            "axial ({c},{r})"
        );
    }
    // Coronal: across z; columns toward L = x reversed, rows toward I = y reversed.
    let img = slice(&f, &["--axis", "coronal", "--index", "1", w[0], w[1]]);
    assert_eq!(img.dimensions(), (3, 4));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(
            p[0],
            value(2 - c as usize, 3 - r as usize, 1),
            "coronal ({c},{r})"
        );
    }
    // Sagittal: across x; columns toward P = z reversed, rows toward I = y reversed.
    let img = slice(&f, &["--axis", "sagittal", "--index", "0", w[0], w[1]]);
    assert_eq!(img.dimensions(), (5, 4));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(
            p[0],
            value(0, 3 - r as usize, 4 - c as usize),
            "sagittal ({c},{r})"
        );
    }
    // Index planes as the 3D view sees them from each axis's positive side: z with +x right
    // and +y up, y with +x right and +z down, x with -z right and +y up.
    let img = slice(&f, &["--axis", "z", "--index", "3", w[0], w[1]]);
    assert_eq!(img.dimensions(), (3, 4));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(p[0], value(c as usize, 3 - r as usize, 3), "z ({c},{r})");
    }
    let img = slice(&f, &["--axis", "y", "--index", "1", w[0], w[1]]);
    assert_eq!(img.dimensions(), (3, 5));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(p[0], value(c as usize, 1, r as usize), "y ({c},{r})");
    }
    let img = slice(&f, &["--axis", "x", "--index", "2", w[0], w[1]]);
    assert_eq!(img.dimensions(), (5, 4));
    for (c, r, p) in img.enumerate_pixels() {
        assert_eq!(
            p[0],
            value(2, 3 - r as usize, 4 - c as usize),
            "x ({c},{r})"
        );
    }
}

/// The window is physical and linear, clamped: 8 (the least value) to 72 maps value v to
/// round(255 (v - 8) / 64), clamped to 0..255.
#[test]
fn slice_window_is_linear_and_clamped() {
    let f = oblique_nrrd();
    let img = slice(&f, &["--axis", "z", "--index", "0", "--window", "8,72"]);
    for (c, r, p) in img.enumerate_pixels() {
        let v = value(c as usize, 3 - r as usize, 0) as f64;
        let want = (255.0 * (v - 8.0) / 64.0).round().clamp(0.0, 255.0) as u8;
        assert_eq!(p[0], want, "({c},{r}) of value {v}");
    }
    // The default window is the range the volume was loaded with: 8..240 for uint8 is 0..255.
    let img = slice(&f, &["--axis", "z", "--index", "0"]);
    assert_eq!(img.get_pixel(0, 3)[0], value(0, 0, 0));
}

/// `--aspect` scales to the spacing: the coronal plane's rows are 2 mm apart, so 4 rows of
/// voxels become 8 pixel rows.
#[test]
fn slice_aspect_follows_the_spacing() {
    let f = oblique_nrrd();
    let img = slice(&f, &["--axis", "coronal", "--aspect"]);
    assert_eq!(img.dimensions(), (3, 8));
}

#[test]
fn slice_refuses_bad_options_with_one_line() {
    let f = oblique_nrrd();
    let out = tmp("bad.png");
    let o = out.to_str().unwrap();
    let fs = f.to_str().unwrap();
    for (args, want) in [
        (vec!["--axis", "up"], "unknown slice axis"),
        (vec!["--index", "9"], "out of range"),
        (vec!["--window", "5,1"], "LO < HI"),
        (vec!["--window", "bone"], "Hounsfield"),
        (vec!["--window", "wide"], "LO,HI"),
    ] {
        let mut a = vec!["slice", fs, "--out", o];
        a.extend(args.iter());
        let (ok, _, stderr) = mspp(&a);
        assert!(!ok, "{args:?} was accepted");
        let line = error_line(&stderr);
        assert!(line.contains(want), "{args:?}: {line}");
    }
}

fn meta(space: &str, dirs: [[f64; 3]; 3]) -> Meta {
    Meta {
        format: "NIfTI-1".into(),
        space: space.into(),
        directions: Some(dirs),
        ..Meta::default()
    }
}

/// Spaces are told apart (RAS negates x and y), oblique axes snap to the nearest patient axis,
/// and scanner coordinates or a degenerate matrix mean nothing anatomical.
#[test]
fn anatomy_reads_the_patient_space() {
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    assert_eq!(
        Anatomy::of(&meta("LPS (patient)", id)).unwrap().code(),
        "LPS"
    );
    assert_eq!(Anatomy::of(&meta("RAS (sform)", id)).unwrap().code(), "RAS");
    let tilted = [[0.0, 0.9, 0.1], [0.2, 0.1, -0.95], [0.98, 0.0, 0.1]];
    assert_eq!(Anatomy::of(&meta("LPS", tilted)).unwrap().code(), "PIL");
    assert!(Anatomy::of(&meta("scanner-xyz", id)).is_none());
    // A MetaImage's matrix is LPS whatever its AnatomicalOrientation names.
    let mha = Meta {
        format: "MetaImage".into(),
        ..meta("RAS", id)
    };
    assert_eq!(Anatomy::of(&mha).unwrap().code(), "LPS");
    assert!(Anatomy::of(&meta("LPS", [[1.0, 0.0, 0.0]; 3])).is_none());
    assert!(Anatomy::of(&Meta::default()).is_none());
}

/// A layout's pixel and voxel maps are inverses, for every plane of an anatomy with every
/// axis swapped and mirrored (the crosshair of linked views relies on it).
#[test]
fn slice_layout_pixel_and_voxel_are_inverse() {
    let an = Anatomy::of(&meta(
        "LPS",
        [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
    ));
    let dims = [3, 4, 5];
    for axis in [
        SliceAxis::Axial,
        SliceAxis::Coronal,
        SliceAxis::Sagittal,
        SliceAxis::Index(1),
    ] {
        let l = SliceLayout::new(axis, dims, [1.0, 2.0, 1.0], an.as_ref());
        let (w, h) = l.size();
        for i in 0..l.count() {
            for r in 0..h {
                for c in 0..w {
                    let v = l.voxel(i, c, r);
                    assert_eq!(l.pixel(v), (c, r, i), "{axis:?}");
                }
            }
        }
    }
}

/// Shown as a radiologist expects, a volume's index axes become the patient's Left, Superior
/// and Anterior (world +X, +Y up, +Z toward the eye at azimuth 0), whatever order and sense the
/// file stored them in; exactly, voxel for voxel.
#[test]
fn display_orientation_puts_superior_up_and_the_face_toward_the_eye() {
    let dirs = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]; // toward A, R, I
    let an = Anatomy::of(&meta("LPS", dirs)).unwrap();
    assert_eq!(an.code(), "ARI");
    let values: Vec<f32> = (0..60).map(|i| i as f32 / 59.0).collect();
    let mut vol = mspp::Volume::from_normalized("t", [3, 4, 5], [1.0, 2.0, 3.0], values).unwrap();
    vol.meta = meta("LPS", dirs);
    let r = vol.reoriented(an.display_axes());
    assert_eq!(r.dims, [4, 5, 3]);
    assert_eq!(r.spacing, [2.0, 3.0, 1.0]);
    assert_eq!(Anatomy::of(&r.meta).unwrap().code(), "LSA");
    for z in 0..3 {
        for y in 0..5 {
            for x in 0..4 {
                assert_eq!(r.at(x, y, z), vol.at(z, 3 - x, 4 - y), "({x},{y},{z})");
            }
        }
    }
}

/// `render --save-session` then `render --session` draws the same picture; a flag given over a
/// session overrides it; `--save-session` on that writes the override.
#[test]
fn render_session_round_trip_and_overrides() {
    if !common::has_gpu() {
        common::skipped("no GPU adapter");
        return;
    }
    let s = tmp("round.json");
    let (a, b, c) = (tmp("round-a.png"), tmp("round-b.png"), tmp("round-c.png"));
    let p = |p: &PathBuf| p.to_str().unwrap().to_string();
    let base = [
        "render",
        "synth:blobs",
        "--synth-size",
        "24",
        "--size",
        "64x48",
        "--slices",
        "48",
        "--camera",
        "20,25,3",
        "--shading",
        "0.3",
        "--crop",
        "0,1,0,1,0,0.7",
    ];
    let mut args: Vec<String> = base.iter().map(|x| x.to_string()).collect();
    args.extend(["--save-session".into(), p(&s), "--out".into(), p(&a)]);
    let (ok, _, e) = mspp(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(ok, "{e}");
    let (ok, _, e) = mspp(&["render", "--session", &p(&s), "--out", &p(&b)]);
    assert!(ok && e.is_empty(), "{e}");
    let (ia, ib) = (
        image::open(&a).unwrap().to_rgb8(),
        image::open(&b).unwrap().to_rgb8(),
    );
    assert_eq!(ia.dimensions(), (64, 48));
    assert_eq!(mspp::metrics::max_diff(&ia, &ib), 0);
    // Another camera over the session: another picture, and the new session says so.
    let s2 = tmp("round2.json");
    let (ok, _, e) = mspp(&[
        "render",
        "--session",
        &p(&s),
        "--camera",
        "120,25,3",
        "--save-session",
        &p(&s2),
        "--out",
        &p(&c),
    ]);
    assert!(ok, "{e}");
    let ic = image::open(&c).unwrap().to_rgb8();
    assert!(mspp::metrics::max_diff(&ia, &ic) > 20);
    let s2 = mspp::session::Session::load(&s2).unwrap();
    assert_eq!(s2.scene.camera.azimuth, 120.0);
    assert_eq!(s2.scene.shading, 0.3);
    assert_eq!(s2.settings.slices, mspp::SliceCount::Fixed(48));
    assert_eq!(s2.scene.cut.crop[5], 0.7);
    // A clip plane given over the session adds to its crop rather than replacing the cut.
    let s3 = tmp("round3.json");
    let (ok, _, e) = mspp(&[
        "render",
        "--session",
        &p(&s),
        "--clip",
        "0.5,0.5,0.5,1,0,0",
        "--save-session",
        &p(&s3),
        "--out",
        &p(&c),
    ]);
    assert!(ok, "{e}");
    let s3 = mspp::session::Session::load(&s3).unwrap();
    assert_eq!(s3.scene.cut.crop[5], 0.7);
    assert_eq!(s3.scene.cut.planes().len(), 1);
}

/// A bad session file: one error line naming what is wrong, never a picture.
#[test]
fn bad_session_files_get_one_error_line() {
    if !common::has_gpu() {
        common::skipped("no GPU adapter");
        return;
    }
    let good = tmp("good.json");
    let (ok, _, e) = mspp(&[
        "render",
        "synth:sphere",
        "--synth-size",
        "8",
        "--size",
        "8x8",
        "--method",
        "mspp",
        "--save-session",
        good.to_str().unwrap(),
        "--out",
        tmp("g.png").to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    let text = std::fs::read_to_string(&good).unwrap();
    // A raw file the session names, then changed under it.
    let raw = tmp("vol_4x4x4_uint8.raw");
    std::fs::write(&raw, vec![7u8; 64]).unwrap();
    let raw_session = tmp("raw.json");
    let (ok, _, e) = mspp(&[
        "render",
        raw.to_str().unwrap(),
        "--size",
        "8x8",
        "--save-session",
        raw_session.to_str().unwrap(),
        "--out",
        tmp("r.png").to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    std::fs::write(&raw, vec![9u8; 64]).unwrap();
    let moved = tmp("moved.json");
    std::fs::write(&moved, text.replace("synth:sphere", "/no/such/volume.nrrd")).unwrap();
    let cases: Vec<(String, &str)> = vec![
        (
            text.replace("\"mspp_session\": 1", "\"mspp_session\": 2"),
            "session version 2",
        ),
        (
            text.replace("\"ambient\"", "\"glow\": 1, \"ambient\""),
            "unknown field `glow`",
        ),
        (text[..text.len() / 2].to_string(), "bad JSON"),
        ("[1, 2]".into(), "no \"mspp_session\""),
        (
            text.replace("\"shading\": 0.0", "\"shading\": 3.0"),
            "shading",
        ),
        (
            text.replace("\"layout\": \"3d\"", "\"layout\": \"5d\""),
            "unknown layout",
        ),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let f = tmp(&format!("bad{i}.json"));
        std::fs::write(&f, body).unwrap();
        let (ok, _, e) = mspp(&[
            "render",
            "--session",
            f.to_str().unwrap(),
            "--out",
            tmp("x.png").to_str().unwrap(),
        ]);
        assert!(!ok, "case {i} was accepted");
        let line = error_line(&e);
        assert!(line.contains(want), "case {i}: {line}");
    }
    // A reading flag equal to the session's own (--orient index) still checks the content.
    for (f, want, extra) in [
        (moved, "is missing", None),
        (
            raw_session.clone(),
            "changed since the session was saved",
            None,
        ),
        (
            raw_session,
            "changed since the session was saved",
            Some("--orient"),
        ),
    ] {
        let x = tmp("x.png");
        let mut args = vec![
            "render",
            "--session",
            f.to_str().unwrap(),
            "--out",
            x.to_str().unwrap(),
        ];
        if let Some(flag) = extra {
            args.extend([flag, "index"]);
        }
        let (ok, _, e) = mspp(&args);
        assert!(!ok);
        let line = error_line(&e);
        assert!(line.contains(want), "{line}");
    }
}

/// A turntable: a folder of PNGs whose first frame is `render`'s picture of the same scene and
/// whose frames turn; a GIF of as many frames; the light orbiting moves the shadows.
#[test]
fn movie_writes_pngs_and_a_gif_of_a_turning_scene() {
    if !common::has_gpu() {
        common::skipped("no GPU adapter");
        return;
    }
    let scene = [
        "synth:blobs",
        "--synth-size",
        "24",
        "--size",
        "48x36",
        "--slices",
        "48",
        "--camera",
        "10,30,3",
    ];
    let dir = tmp("movie-pngs");
    // An earlier, longer movie's frames go; other files stay.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("frame_0009.png"), b"old").unwrap();
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    let mut a = vec!["movie"];
    a.extend(scene);
    a.extend([
        "--frames",
        "4",
        "--degrees",
        "90",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let (ok, out, e) = mspp(&a);
    assert!(ok && out.is_empty() && e.is_empty(), "{out}{e}");
    let frame = |k: u32| {
        image::open(dir.join(format!("frame_{k:04}.png")))
            .unwrap()
            .to_rgb8()
    };
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 5);
    assert!(!dir.join("frame_0009.png").exists() && dir.join("notes.txt").exists());
    // Frame 3 of 4 over 90 degrees is the camera at 10 + 67.5 degrees.
    for (k, az) in [(0, "10,30,3"), (3, "77.5,30,3")] {
        let png = tmp(&format!("movie-still-{k}.png"));
        let mut r = vec!["render"];
        r.extend(&scene[..scene.len() - 1]);
        r.extend([az, "--out", png.to_str().unwrap()]);
        let (ok, _, e) = mspp(&r);
        assert!(ok, "{e}");
        let still = image::open(&png).unwrap().to_rgb8();
        assert_eq!(mspp::metrics::max_diff(&frame(k), &still), 0, "frame {k}");
    }
    assert!(mspp::metrics::max_diff(&frame(0), &frame(2)) > 20);

    let gif = tmp("movie.gif");
    let mut a = vec!["movie"];
    a.extend(scene);
    a.extend([
        "--orbit",
        "light",
        "--frames",
        "3",
        "--out",
        gif.to_str().unwrap(),
    ]);
    let (ok, _, e) = mspp(&a);
    assert!(ok, "{e}");
    use image::AnimationDecoder;
    let dec = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
        std::fs::File::open(&gif).unwrap(),
    ))
    .unwrap();
    let frames = dec.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[0].buffer().dimensions(), (48, 36));
    let (f0, f1) = (frames[0].buffer(), frames[1].buffer());
    let moved = f0.pixels().zip(f1.pixels()).filter(|(a, b)| a != b).count();
    assert!(
        moved > 100,
        "the light turned, the shadows moved: {moved} pixels"
    );
}

/// MP4 needs ffmpeg: without it on PATH, one error line before any frame is drawn; bad movie
/// options get one line each.
#[test]
fn movie_refuses_mp4_without_ffmpeg_and_bad_options() {
    let empty = tmp("no-tools");
    std::fs::create_dir_all(&empty).unwrap();
    let mp4 = tmp("m.mp4");
    let out = Command::new(env!("CARGO_BIN_EXE_mspp"))
        .args([
            "movie",
            "synth:sphere",
            "--synth-size",
            "8",
            "--size",
            "8x8",
            "--frames",
            "2",
        ])
        .arg("--out")
        .arg(&mp4)
        .env("PATH", &empty)
        .env("MSPP_ADAPTER", "cpu")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let line = error_line(&String::from_utf8_lossy(&out.stderr));
    assert!(line.contains("needs ffmpeg on PATH"), "{line}");
    assert!(!mp4.exists());
    let gif = tmp("bad.gif");
    for (args, want) in [
        (vec!["--orbit", "sun"], "--orbit"),
        (vec!["--frames", "0"], "--frames"),
        (vec!["--fps", "0"], "--fps"),
        (vec!["--degrees", "inf"], "--degrees"),
    ] {
        let mut a = vec![
            "movie",
            "synth:sphere",
            "--synth-size",
            "8",
            "--out",
            gif.to_str().unwrap(),
        ];
        a.extend(args.iter());
        let (ok, _, e) = mspp(&a);
        assert!(!ok, "{args:?}");
        let line = error_line(&e);
        assert!(line.contains(want), "{args:?}: {line}");
    }
}

/// The viewer's slice views draw on the GPU from the uploaded volume texture what `mspp slice`
/// writes from the voxels: at a pixel a voxel, every plane of the swapped and mirrored file,
/// within one level (the GPU's float window against the CPU's rounding).
#[test]
fn gpu_slice_views_show_the_voxels_slice_writes() {
    let Some(ctx) = common::gpu() else {
        common::skipped("no GPU adapter");
        return;
    };
    let vol = mspp::volume::formats::open(&oblique_nrrd(), &Default::default(), None).unwrap();
    let mut r = mspp::Renderer::new(ctx, 8, 8).unwrap();
    r.set_volume(&vol).unwrap();
    let painter =
        mspp::render::slice_view::SlicePainter::new(r.shared(), wgpu::TextureFormat::Rgba8Unorm);
    let target = painter.target(r.context(), "test slice view");
    let window = mspp::volume::orient::Window::new(10.0, 200.0).unwrap();
    for axis in [
        SliceAxis::Axial,
        SliceAxis::Coronal,
        SliceAxis::Sagittal,
        SliceAxis::Index(0),
    ] {
        let layout = SliceLayout::of(axis, &vol);
        for index in 0..layout.count() {
            let u =
                mspp::gpu::uniforms::SliceViewUniforms::new(&layout, index, window.affine(&vol));
            let img = painter
                .picture(r.shared(), &target, &u, layout.size())
                .unwrap();
            let want = layout.values(&vol, index).unwrap();
            for (i, p) in img.pixels().enumerate() {
                let w = window.grey(&vol, want[i]);
                assert!(
                    p[0].abs_diff(w) <= 1,
                    "{axis:?} {index} pixel {i}: {} vs {w}",
                    p[0]
                );
            }
        }
    }
}

/// The viewer refuses a bad session, layout or slice count with one line before it asks for a
/// window (so without a display too).
#[test]
fn view_refuses_bad_options_before_a_window() {
    let bad = tmp("bad-view.json");
    std::fs::write(&bad, "{\"mspp_session\": 1}").unwrap();
    for (args, want) in [
        (vec!["view", "--session", bad.to_str().unwrap()], "session"),
        (
            vec!["view", "--session", "/no/such/session.json"],
            "cannot read",
        ),
        (vec!["view", "--layout", "4d"], "unknown layout"),
        (vec!["view", "--slices", "many"], "slices"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_mspp"))
            .args(&args)
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let line = error_line(&String::from_utf8_lossy(&out.stderr));
        assert!(line.contains(want), "{args:?}: {line}");
    }
}

/// A session saved beside its volume names it relative to itself: the folder of both moved
/// elsewhere still opens; a volume elsewhere is named by its real absolute path.
#[test]
fn a_session_and_its_volume_move_together() {
    if !common::has_gpu() {
        common::skipped("no GPU adapter");
        return;
    }
    let a = tmp("pair-a");
    let _ = std::fs::remove_dir_all(&a);
    std::fs::create_dir_all(a.join("data")).unwrap();
    let raw = a.join("data").join("cube_4x4x4_uint8.raw");
    std::fs::write(&raw, (0..64u8).map(|v| v * 4).collect::<Vec<u8>>()).unwrap();
    let s = a.join("s.json");
    let png = tmp("pair.png");
    let (ok, _, e) = mspp(&[
        "render",
        raw.to_str().unwrap(),
        "--size",
        "8x8",
        "--save-session",
        s.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    let sess = mspp::session::Session::load(&s).unwrap();
    assert_eq!(
        sess.volume.path.as_deref(),
        Some("data/cube_4x4x4_uint8.raw")
    );
    let b = tmp("pair-b");
    let _ = std::fs::remove_dir_all(&b);
    std::fs::rename(&a, &b).unwrap();
    let (ok, _, e) = mspp(&[
        "render",
        "--session",
        b.join("s.json").to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    // Saved from another folder, a volume outside it is named absolutely, `..` resolved.
    let other = tmp("pair-c");
    std::fs::create_dir_all(&other).unwrap();
    let up = format!("{}/../pair-b/data/cube_4x4x4_uint8.raw", other.display());
    let s2 = other.join("s2.json");
    let (ok, _, e) = mspp(&[
        "render",
        &up,
        "--size",
        "8x8",
        "--save-session",
        s2.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    let path = mspp::session::Session::load(&s2)
        .unwrap()
        .volume
        .path
        .unwrap();
    assert!(!path.contains(".."), "{path}");
    assert!(std::path::Path::new(&path).is_absolute(), "{path}");
}

/// Sessions keep opening across builds: `tests/fixtures/sessions/before-one-schema.json` was
/// written by `mspp render --save-session` of the build before the settings' schema (commit
/// 0732d26: every setting away from its default), and reads as the same scene and settings;
/// this build writes it back key for key. A key renamed in the schema would fail here unless it
/// is read under its old name too.
#[test]
fn a_session_written_before_the_schema_opens_the_same() {
    use mspp::session::Session;
    use mspp::{Integration, LightPrecision, Method, MsppVariant, ShadowEstimator, SliceCount};
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/sessions/before-one-schema.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let s = Session::from_json(&text).unwrap();
    let st = s.settings;
    assert_eq!(st.method, Method::HalfAngle);
    assert_eq!(st.slices, SliceCount::Fixed(64));
    assert_eq!((st.spp, st.variant), (3, MsppVariant::Paper));
    assert_eq!(st.estimator, ShadowEstimator::Plain);
    assert_eq!(
        (st.light_res, st.light_precision),
        (Some(40), LightPrecision::Float16)
    );
    assert_eq!(st.empty_space, mspp::EmptySpace::Bounds);
    assert!(!st.terminate);
    assert_eq!(st.integration, Integration::Preintegrated);
    assert_eq!(st.cut_by, mspp::model::settings::CutBy::Fragments);
    assert_eq!(st.gradient, mspp::model::settings::Gradient::Texture);
    let sc = s.scene;
    assert_eq!(
        (sc.camera.azimuth, sc.camera.elevation, sc.camera.distance),
        (40.0, 10.0, 3.0)
    );
    assert_eq!((sc.light.azimuth, sc.light.elevation), (200.0, -20.0));
    assert_eq!((sc.ambient, sc.shading, sc.soft_shadows), (0.3, 0.3, 0.05));
    assert_eq!(sc.cut.crop, [0.1, 0.9, 0.0, 1.0, 0.0, 1.0]);
    assert_eq!(s.size, [64, 48]);
    // Written back by this build: the same keys and values, and the settings added since at
    // their defaults (the light volume's, issue 31).
    let old: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut new: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    let added = new["settings"].as_object_mut().unwrap();
    assert_eq!(
        added.remove("light_volume_res"),
        Some(serde_json::Value::Null)
    );
    assert_eq!(
        added.remove("light_volume_steps"),
        Some(serde_json::json!(2))
    );
    assert_eq!(
        added.remove("light_volume_eye"),
        Some(serde_json::json!("rays"))
    );
    assert_eq!(old, new);
    // And the command line opens it (its volume is built in, so the content check runs).
    let out = tmp("old-session.png");
    let (ok, _, stderr) = mspp(&[
        "render",
        "--session",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(image::open(&out).unwrap().to_rgb8().dimensions(), (64, 48));
}

/// A flag given over a session replaces exactly its part of the scene (merged by the scene's key,
/// `model::with_given`), and every other value stays the session's: here --ambient and --light over
/// a session with its own shading, soft shadows, light, camera and field of view.
#[test]
fn scene_flags_over_a_session_replace_only_their_own_values() {
    use mspp::session::Session;
    let (s, s2, a) = (tmp("over.json"), tmp("over2.json"), tmp("over.png"));
    let p = |x: &PathBuf| x.to_str().unwrap().to_string();
    let (ok, _, e) = mspp(&[
        "render",
        "synth:sphere",
        "--synth-size",
        "16",
        "--size",
        "24x20",
        "--slices",
        "16",
        "--camera",
        "10,20,3",
        "--fov",
        "40",
        "--light",
        "50,60",
        "--shading",
        "0.3",
        "--soft-shadows",
        "0.05",
        "--ambient",
        "0.1",
        "--save-session",
        &p(&s),
        "--out",
        &p(&a),
    ]);
    assert!(ok, "{e}");
    let (ok, _, e) = mspp(&[
        "render",
        "--session",
        &p(&s),
        "--ambient",
        "0.5",
        "--light",
        "70,-5",
        "--save-session",
        &p(&s2),
        "--out",
        &p(&a),
    ]);
    assert!(ok, "{e}");
    let sc = Session::load(&s2).unwrap().scene;
    assert_eq!(sc.ambient, 0.5);
    assert_eq!((sc.light.azimuth, sc.light.elevation), (70.0, -5.0));
    assert_eq!((sc.shading, sc.soft_shadows), (0.3, 0.05));
    let c = sc.camera;
    assert_eq!(
        (c.azimuth, c.elevation, c.distance, c.fov_y),
        (10.0, 20.0, 3.0, 40.0)
    );
    assert!(sc.shadows);
}

/// A label NRRD over `synth:blobs` at 16^3 (no patient coordinates: placed index to index),
/// labels 1 and 2 in two halves along x, beside its Slicer table; the `--layer` text.
fn blobs_labels(dir: &Path) -> String {
    let n = 16;
    let mut bytes =
        format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: {n} {n} {n}\nencoding: raw\n\n")
            .into_bytes();
    for i in 0..n * n * n {
        bytes.push(1 + (i % n >= n / 2) as u8);
    }
    std::fs::write(dir.join("atlas.nrrd"), bytes).unwrap();
    std::fs::write(
        dir.join("atlas.txt"),
        "1 Left 255 0 0 255\n2 Right 0 0 255 128\n",
    )
    .unwrap();
    format!(
        "{},labels={},opacity=0.5",
        dir.join("atlas.nrrd").display(),
        dir.join("atlas.txt").display()
    )
}

fn blobs_app(
    ctx: mspp::gpu::GpuContext,
    layers: Vec<mspp::model::layers::Layer>,
) -> mspp::app::App {
    let source = mspp::session::Source {
        path: Some("synth:blobs".into()),
        synth_size: 16,
        ..Default::default()
    };
    let volume = source.open(None, None).unwrap();
    mspp::app::App::new(mspp::app::AppInit {
        ctx,
        tf: mspp::TransferFunction::default_for(volume.modality),
        volume,
        scene: Default::default(),
        settings: Default::default(),
        source,
        view: Default::default(),
        frame: false,
        waker: std::sync::Arc::new(|| {}),
        layers,
    })
    .unwrap()
}

/// The viewer's session keeps its layers (paths relative to the session file, opacity, table):
/// a viewer opening it has them on the GPU, `render --session` draws them, and a session whose
/// layer file is missing opens with an error line and without that layer.
#[test]
fn a_viewer_session_keeps_its_layers() {
    let Some(ctx) = common::gpu() else {
        common::skipped("no GPU adapter");
        return;
    };
    let dir = tmp("layer-session");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec: mspp::model::layers::LayerSpec = blobs_labels(&dir).parse().unwrap();
    let base = blobs_app(ctx.clone(), Vec::new());
    let layer = mspp::model::layers::Layer::load(base.volume(), &spec).unwrap();
    let mut app = blobs_app(ctx.clone(), vec![layer]);
    assert_eq!(app.gpu_layers().len(), 1);
    let s = dir.join("s.json");
    app.save_session(&s);
    assert!(
        app.status().starts_with("saved session"),
        "{}",
        app.status()
    );
    let saved = mspp::session::Session::load(&s).unwrap();
    assert_eq!(saved.layers.len(), 1);
    assert_eq!(saved.layers[0].path, PathBuf::from("atlas.nrrd"));
    assert_eq!(saved.layers[0].opacity, 0.5);
    let mut other = blobs_app(ctx.clone(), Vec::new());
    other.open_session(&s);
    assert!(
        other.status().starts_with("opened session"),
        "{}",
        other.status()
    );
    assert_eq!(other.gpu_layers().len(), 1);
    assert_eq!(other.layers()[0].spec.opacity, 0.5);
    assert!(other.layers()[0].is_labels());
    // render draws the session's layer: not the picture without it.
    let (with, without) = (tmp("with-layer.png"), tmp("without-layer.png"));
    let (ok, _, e) = mspp(&[
        "render",
        "--session",
        s.to_str().unwrap(),
        "--size",
        "64x64",
        "--out",
        with.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    let (ok, _, e) = mspp(&[
        "render",
        "synth:blobs",
        "--synth-size",
        "16",
        "--size",
        "64x64",
        "--out",
        without.to_str().unwrap(),
    ]);
    assert!(ok, "{e}");
    let (a, b) = (
        image::open(&with).unwrap().to_rgb8(),
        image::open(&without).unwrap().to_rgb8(),
    );
    assert!(
        mspp::metrics::max_diff(&a, &b) > 10,
        "the session's layer is not drawn"
    );
    // Its layer file gone: opened, said, no layer.
    std::fs::remove_file(dir.join("atlas.nrrd")).unwrap();
    let mut third = blobs_app(ctx, Vec::new());
    third.open_session(&s);
    let status = third.status().to_string();
    assert!(status.starts_with("opened session"), "{status}");
    assert!(
        status.contains("error: layer") && status.contains("atlas.nrrd"),
        "{status}"
    );
    assert!(third.layers().is_empty() && third.gpu_layers().is_empty());
}
