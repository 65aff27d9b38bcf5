//! Shared test helpers: the GPU context (never silently skipped in CI), rendering shortcuts, and the
//! tolerances every rendering test uses, stated and justified once.
#![allow(dead_code)]

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use image::RgbImage;
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::{RenderSettings, Renderer, Scene, TransferFunction, Volume};

/// View-aligned slicing with enough slices against the ground truth (issue 2): what remains is
/// the 8-bit GPU filter weights and slice-vs-ray sampling, well under one level on average.
pub const VIEW_ALIGNED_MIN_PSNR: f64 = 38.0;
/// Shadowed methods at N = 256 against the ground truth (issue 3): the light buffer is sampled
/// bilinearly at one texel per voxel and light steps are d/|s.l| long, coarser than the truth's.
pub const SHADOW_MIN_PSNR: f64 = 30.0;
/// The same with the light along the view: the blobs' floor, a thin band of the synthetic TF,
/// self-shadows into wood grain under point sampling (measured on lavapipe: 27.9 dB at N = 256,
/// 29.0 at 512, 29.6 at 1024; the stripes lie in the floor, the shadows themselves are right).
/// Pre-integrated slabs are the remedy (issue 11); until then this is the bound for that scene.
pub const LIGHT_ALONG_VIEW_MIN_PSNR: f64 = 27.0;
/// Half-angle and MSPP compute the same discretisation; they differ only by f16 rounding of the
/// light products in another order, and 8-bit output rounding (issue 3: "a few levels").
pub const SAME_MODEL_MAX_DIFF: u8 = 3;
/// Local shading (S = 1) at N = 256 against the ground truth (issue 21): the shadowed bound's
/// causes plus the gradient's, which the GPU takes by trilinear central differences of the
/// filtered texture (measured on lavapipe: blobs 39.6 dB, the halved MRI 60.9).
pub const SHADED_MIN_PSNR: f64 = 36.0;
/// Soft shadows at N = 256 against the ground truth (issue 21): the shadowed bound's causes plus
/// the blur's split (one blur a slice or a group) and its recursive Gaussian on the light
/// buffer's texels (measured on lavapipe: blobs 37.1 dB at R 0.05, 38.3 at R 0.2; the halved MRI
/// 58.6 and 48.0).
pub const SOFT_MIN_PSNR: f64 = 34.0;
/// A wide spread's plateau: the light buffer is blurred along the slice, which the half-angle
/// tilts against the light, so a blur mixes light from depths a texel's tilt apart, an error per
/// unit of the light's path that more slices do not shrink (the halved MRI at R 0.2: 45.6, 48.1,
/// 48.0, 47.9 dB at 64-512 slices; with the light along the view, no tilt, 50.8, 60.5, 64.5,
/// 63.2). Past 128 slices such a scene may stay within this of its last PSNR instead of rising.
pub const SOFT_PLATEAU_DB: f64 = 0.5;
/// MSPP's soft shadows blur once per group of m slices (m times one slice's variance): the
/// issue's bound on what that costs against half-angle at N = 256, m <= 4.
pub const SOFT_GROUP_MAX_LOSS_DB: f64 = 3.0;
/// Small images keep CI fast on two cores.
pub const SIZE: (u32, u32) = (128, 128);

/// A headless context on a CPU adapter (lavapipe) when there is one. Without any adapter the
/// test is skipped locally, saying so, but fails under CI, where a GPU test must never pass
/// unseen.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::headless(AdapterPreference::Cpu) {
        Ok(c) => Some(c),
        Err(e) => {
            skipped(&e.to_string());
            None
        }
    }
}

/// Whether a GPU adapter exists (see [`gpu`]: skipped and said so where none does).
pub fn has_gpu() -> bool {
    gpu().is_some()
}

/// Says on the terminal that the running test was skipped for want of an adapter (panics under
/// CI). libtest captures the print macros, not the stream: written to stderr itself, the line
/// shows in `cargo test`'s output, so a skipped GPU test never reads as a pass.
pub fn skipped(why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but no GPU adapter is available: {why}");
    }
    say_skipped(&format!("no GPU adapter ({why})"));
}

/// The real volumes beside the clone (`../shared/data`); None where the folder is absent,
/// said on the terminal as [`skipped`] says it, and a panic under CI, which always has it.
pub fn shared_data() -> Option<std::path::PathBuf> {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if d.is_dir() {
        return Some(d);
    }
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {} is missing", d.display());
    }
    say_skipped(&format!("no {}", d.display()));
    None
}

/// Says on the terminal that `part` of the running test was skipped and why, where the adapter
/// lacks what that part needs (panics under CI, whose lavapipe has it all): a test that stops
/// halfway must read as a partial run, never as a whole pass.
pub fn skipped_part(part: &str, why: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {part} cannot run: {why}");
    }
    say_skipped(&format!("{part} not run: {why}"));
}

fn say_skipped(why: &str) {
    use std::io::Write;
    let name = std::thread::current()
        .name()
        .unwrap_or("a test")
        .to_string();
    let _ = writeln!(std::io::stderr(), "SKIPPED {name}: {why}");
}

/// A renderer of `size` holding `vol` under `tf`.
pub fn renderer(
    ctx: &GpuContext,
    vol: &Volume,
    tf: &TransferFunction,
    size: (u32, u32),
) -> Renderer {
    let mut r = Renderer::new(ctx.clone(), size.0, size.1).expect("renderer");
    r.set_volume(vol).expect("volume");
    r.set_transfer_function(tf);
    r
}

/// Renders with the GPU inside validation and out-of-memory error scopes. Every frame is also
/// checked to be what its plan says (passes and draws recorded), and finite: the readback fails
/// on a NaN or infinite pixel.
pub fn render(
    ctx: &GpuContext,
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    s: &RenderSettings,
) -> (RgbImage, mspp::FrameStats) {
    let mut r = renderer(ctx, vol, tf, SIZE);
    let stats = r.render(scene, s).expect("render");
    assert_recorded_as_planned(&stats);
    (r.read_rgb8().expect("readback"), stats)
}

/// A picture of `vol` under `tf` with `layers` over it, drawn and checked as [`render`] does.
pub fn render_with_layers(
    ctx: &GpuContext,
    vol: &Volume,
    tf: &TransferFunction,
    layers: &[mspp::model::layers::Layer],
    scene: &Scene,
    s: &RenderSettings,
) -> RgbImage {
    let mut r = renderer(ctx, vol, tf, SIZE);
    r.set_layers(layers.to_vec()).expect("layers");
    let st = r.render(scene, s).expect("render");
    assert_recorded_as_planned(&st);
    r.read_rgb8().expect("readback")
}

/// What the encoder recorded is what the frame's plan says.
pub fn assert_recorded_as_planned(st: &mspp::FrameStats) {
    assert_eq!(
        (st.recorded_passes, st.recorded_draws),
        (st.passes, st.draw_calls),
        "{}: recorded (passes, draws) differ from the plan",
        st.method
    );
}

/// The ground truth, computed once per scene per test binary.
pub fn reference(key: &str, vol: &Volume, tf: &TransferFunction, scene: &Scene) -> RgbImage {
    static CACHE: OnceLock<Mutex<HashMap<String, RgbImage>>> = OnceLock::new();
    let cache = CACHE.get_or_init(Default::default);
    if let Some(img) = cache.lock().unwrap().get(key) {
        return img.clone();
    }
    let img = mspp::reference::render(vol, tf, &scene.check().unwrap(), SIZE.0, SIZE.1).to_rgb8();
    cache.lock().unwrap().insert(key.to_string(), img.clone());
    img
}

/// The embedded MRI head, halved (64x64x42) so its shadowed ground truth takes seconds.
pub fn small_mri() -> Volume {
    mspp::volume::formats::raw::embedded_default()
        .downsample(2)
        .unwrap()
}

pub fn blobs() -> Volume {
    mspp::volume::synthetic::blobs_over_floor(64)
}

/// 32^3 voxels of one value, 0.5: under [`uniform_tf`] a medium of one extinction, through which
/// the exact optical depth is extinction times path length (the box-cut tests).
pub fn uniform_cube() -> Volume {
    Volume::from_normalized("cube", [32, 32, 32], [1.0; 3], vec![0.5; 32 * 32 * 32]).unwrap()
}

/// White at one opacity `alpha` per reference length at every value, and its extinction.
pub fn uniform_tf(alpha: f64) -> (TransferFunction, f64) {
    let tf = TransferFunction::new(vec![
        [0.0, 1.0, 1.0, 1.0, alpha],
        [1.0, 1.0, 1.0, 1.0, alpha],
    ])
    .unwrap();
    (tf, -(1.0 - alpha).ln() / mspp::model::transfer::DREF)
}

/// A picture that shows something: neither one flat colour (all black, a frame that drew
/// nothing; all white, a NaN or infinity spread by blending) nor nearly so. Comparisons between
/// two methods mean nothing on blank pictures.
pub fn assert_shows_something(img: &RgbImage) {
    let first = &img.as_raw()[..3];
    let differing = img.pixels().filter(|p| p.0[..] != *first).count();
    let total = (img.width() * img.height()) as usize;
    assert!(
        differing * 50 >= total,
        "the picture is (nearly) one colour {first:?}: {differing} of {total} pixels differ"
    );
}

/// lavapipe's limits (the machine CI runs on), for CPU tests of plans and frame setup.
pub const LAVAPIPE: mspp::model::caps::DeviceCaps = mspp::model::caps::DeviceCaps {
    max_color_attachments: 8,
    max_color_attachment_bytes_per_sample: 128,
    max_texture_2d: 8192,
    max_texture_3d: 4096,
    float32_blendable: true,
    float32_filterable: true,
    timestamps: true,
};

/// A WebGPU-default device: 32 bytes per sample, no f32 blending or filtering.
pub const SMALL: mspp::model::caps::DeviceCaps = mspp::model::caps::DeviceCaps {
    max_color_attachments: 8,
    max_color_attachment_bytes_per_sample: 32,
    max_texture_2d: 2048,
    max_texture_3d: 2048,
    float32_blendable: false,
    float32_filterable: false,
    timestamps: false,
};

/// What `View::begin` decides for the frame `req` asks for, on the CPU: the slice count settled
/// (`auto` taking half the Nyquist count), the boxes made for its volume under `tf`.
pub fn frame_setup(
    req: &mspp::render::frame::FrameRequest,
    tf: &TransferFunction,
) -> mspp::Result<(mspp::render::frame::FrameSetup, mspp::slicer::KeptStack)> {
    let slicing = req.slicing();
    let n = req.slice_count(&slicing, |nyquist| Ok(nyquist / 2))?;
    let mut boxes = mspp::render::boxes::Boxes::new(req.volume, tf);
    let mut stack = mspp::slicer::KeptStack::default();
    let f = mspp::render::frame::decide(req, &slicing, n, &mut boxes, &mut stack)?;
    Ok((f, stack))
}

/// Runs the `mspp` binary (on the CPU adapter): whether it succeeded, its stdout and stderr.
pub fn mspp(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mspp"))
        .args(args)
        .env("MSPP_ADAPTER", "cpu")
        .output()
        .expect("run mspp");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A file `name` in this test process's own folder `prefix-PID` under the temp dir.
pub fn tmp_in(prefix: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The `error:` line of stderr: exactly one (drivers may print unrelated warnings around it).
pub fn error_line(stderr: &str) -> String {
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect();
    assert_eq!(lines.len(), 1, "want exactly one error line, got: {stderr}");
    lines[0].to_string()
}
