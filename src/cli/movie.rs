//! `mspp movie`: a turntable (the camera or the light orbiting) rendered at full quality and a
//! fixed size into a folder of PNGs, an animated GIF, or an MP4 through ffmpeg.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use anyhow::{bail, Context, Result};
use clap::Args;
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::{Renderer, Scene, SliceCount};

use super::args::{SceneArgs, VolumeArgs};
use super::render::MethodArgs;
use super::setup::{Given, Setup};

#[derive(Args, Debug)]
pub struct MovieArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub how: MethodArgs,
    /// Start from this session; flags given as well override its values.
    #[arg(long)]
    pub session: Option<PathBuf>,
    /// What turns: camera or light (about the vertical axis, from the scene's azimuth).
    #[arg(long, default_value = "camera")]
    pub orbit: String,
    /// Frames in the movie (a slice count `auto` is decided on the first and kept).
    #[arg(long, default_value_t = 60)]
    pub frames: u32,
    /// Degrees turned over the whole movie (360: a loop, its last frame one step short of the
    /// first).
    #[arg(long, default_value_t = 360.0, allow_hyphen_values = true)]
    pub degrees: f64,
    /// Frames a second of the GIF or MP4.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// A folder (frame_0000.png ...), FILE.gif, or FILE.mp4 (needs ffmpeg on PATH).
    #[arg(long)]
    pub out: PathBuf,
}

/// Where the frames go.
enum Sink {
    Pngs(PathBuf),
    Gif(Box<image::codecs::gif::GifEncoder<std::io::BufWriter<std::fs::File>>>),
    Mp4(Child, PathBuf),
}

fn sink(out: &Path, (w, h): (u32, u32), fps: u32) -> Result<Sink> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let create = |p: &Path| {
        std::fs::File::create(p).with_context(|| format!("cannot write {}", p.display()))
    };
    Ok(match ext.as_deref() {
        Some("gif") => {
            let mut enc = image::codecs::gif::GifEncoder::new_with_speed(
                std::io::BufWriter::new(create(out)?),
                10,
            );
            enc.set_repeat(image::codecs::gif::Repeat::Infinite)?;
            Sink::Gif(Box::new(enc))
        }
        Some("mp4") => {
            // Fail before any frame is drawn where ffmpeg is not there.
            let child = Command::new("ffmpeg")
                .args([
                    "-loglevel",
                    "error",
                    "-y",
                    "-f",
                    "rawvideo",
                    "-pix_fmt",
                    "rgb24",
                ])
                .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string(), "-i", "-"])
                .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-vf"])
                // yuv420p needs even sides.
                .arg("pad=ceil(iw/2)*2:ceil(ih/2)*2")
                .arg(out)
                .stdin(Stdio::piped())
                .stdout(Stdio::null())
                .spawn();
            match child {
                Ok(c) => Sink::Mp4(c, out.to_path_buf()),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
                    "--out {}: writing MP4 needs ffmpeg on PATH, and there is none; write a \
                     .gif or a folder of PNGs instead",
                    out.display()
                ),
                Err(e) => bail!("cannot start ffmpeg: {e}"),
            }
        }
        Some(e) if !out.is_dir() && ["png", "apng", "webm", "avi", "mov"].contains(&e) => bail!(
            "--out {}: a movie is a folder of PNGs, a .gif or an .mp4",
            out.display()
        ),
        _ => {
            std::fs::create_dir_all(out)
                .with_context(|| format!("cannot create the folder {}", out.display()))?;
            Sink::Pngs(out.to_path_buf())
        }
    })
}

impl Sink {
    fn put(&mut self, k: u32, img: image::RgbImage, fps: u32) -> Result<()> {
        match self {
            Sink::Pngs(dir) => {
                super::render::save(&img, &dir.join(format!("frame_{k:04}.png")))?;
            }
            Sink::Gif(enc) => {
                let rgba = image::DynamicImage::ImageRgb8(img).to_rgba8();
                let delay = image::Delay::from_numer_denom_ms(1000, fps.max(1));
                enc.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))?;
            }
            Sink::Mp4(child, _) => child
                .stdin
                .as_mut()
                .expect("ffmpeg's stdin is piped")
                .write_all(img.as_raw())
                .context("ffmpeg stopped taking frames")?,
        }
        Ok(())
    }

    fn finish(self) -> Result<()> {
        if let Sink::Mp4(mut child, out) = self {
            drop(child.stdin.take());
            let st = child.wait()?;
            if !st.success() {
                bail!("ffmpeg could not write {} ({st})", out.display());
            }
        }
        Ok(())
    }
}

/// The scene of frame `k` of `n`: the camera or the light turned by its share of `degrees`.
pub fn frame_scene(base: &Scene, light: bool, degrees: f64, k: u32, n: u32) -> Scene {
    let mut s = *base;
    let turn = degrees * k as f64 / n as f64;
    if light {
        s.light.azimuth = (s.light.azimuth + turn).rem_euclid(360.0);
    } else {
        s.camera.azimuth = (s.camera.azimuth + turn).rem_euclid(360.0);
    }
    s
}

pub fn run(a: &MovieArgs, given: &Given) -> Result<()> {
    let light = match a.orbit.as_str() {
        "camera" => false,
        "light" => true,
        o => bail!("--orbit '{o}' must be camera or light"),
    };
    if a.frames == 0 || a.frames > 100_000 {
        bail!("--frames {} must be in 1..=100000", a.frames);
    }
    if !a.degrees.is_finite() {
        bail!("--degrees must be a finite angle");
    }
    if a.fps == 0 || a.fps > 240 {
        bail!("--fps {} must be in 1..=240", a.fps);
    }
    let setup = Setup::resolve(&a.volume, &a.scene, &a.how, a.session.as_deref(), given)?;
    let (w, h) = setup.size;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        bail!("image size {w}x{h} is out of range (1..=16384 per side)");
    }
    let mut renderer = match setup.settings {
        Some(settings) => {
            let ctx = GpuContext::headless(AdapterPreference::from_env_or(
                AdapterPreference::HighPerformance,
            ))?;
            settings.check(&ctx.caps)?;
            let mut r = Renderer::new(ctx, w, h)?;
            r.set_volume(&setup.vol)?;
            r.set_transfer_function(&setup.tf);
            Some((r, settings))
        }
        None => None,
    };
    let mut out = sink(&a.out, (w, h), a.fps)?;
    let bar = indicatif::ProgressBar::new(a.frames as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames, {elapsed} gone, {eta} left",
        )
        .expect("a fixed template")
        .progress_chars("=> "),
    );
    bar.set_message("movie");
    for k in 0..a.frames {
        let scene = frame_scene(&setup.scene, light, a.degrees, k, a.frames);
        let img = match &mut renderer {
            Some((r, settings)) => {
                let st = r.render(&scene, settings)?;
                // `auto` is decided on the first frame and kept: every frame as fine as the
                // first, and no probe renders per frame.
                if !matches!(settings.slices, SliceCount::Fixed(_)) {
                    settings.slices = SliceCount::Fixed(st.slices);
                }
                r.read_rgb8()?
            }
            None => mspp::reference::render(&setup.vol, &setup.tf, &scene, w, h).to_rgb8(),
        };
        out.put(k, img, a.fps)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    out.finish()
}
