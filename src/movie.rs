//! Turntable movies: the camera or the light orbiting about the vertical axis, each frame drawn
//! at full quality and one size, into a folder of PNGs, an animated GIF, or an MP4 through
//! ffmpeg. `mspp movie` and the viewer's "record turntable" both run [`record`].

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use crate::error::{Error, Result};
use crate::model::scene::Scene;
use crate::model::settings::{RenderSettings, SliceCount};
use crate::model::transfer::TransferFunction;
use crate::render::Renderer;
use crate::volume::Volume;

/// What turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orbit {
    Camera,
    Light,
}

impl std::str::FromStr for Orbit {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "camera" => Ok(Orbit::Camera),
            "light" => Ok(Orbit::Light),
            _ => Err(Error::Parse(format!(
                "--orbit '{s}' must be camera or light"
            ))),
        }
    }
}

/// A turntable: what turns, by how much over how many frames, shown how fast.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turntable {
    pub orbit: Orbit,
    pub frames: u32,
    /// Degrees over the whole movie (360: a loop, the last frame one step short of the first).
    pub degrees: f64,
    pub fps: u32,
}

impl Turntable {
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Parse(m));
        if self.frames == 0 || self.frames > 100_000 {
            return bad(format!("--frames {} must be in 1..=100000", self.frames));
        }
        if !self.degrees.is_finite() {
            return bad("--degrees must be a finite angle".into());
        }
        if self.fps == 0 || self.fps > 240 {
            return bad(format!("--fps {} must be in 1..=240", self.fps));
        }
        Ok(())
    }

    /// The scene of frame `k`: the camera or the light turned by its share of the degrees.
    pub fn scene(&self, base: &Scene, k: u32) -> Scene {
        let mut s = *base;
        let turn = self.degrees * k as f64 / self.frames as f64;
        match self.orbit {
            Orbit::Light => s.light.azimuth = (s.light.azimuth + turn).rem_euclid(360.0),
            Orbit::Camera => s.camera.azimuth = (s.camera.azimuth + turn).rem_euclid(360.0),
        }
        s
    }
}

/// Where the frames go.
enum Sink {
    Pngs(PathBuf),
    Gif(Box<image::codecs::gif::GifEncoder<std::io::BufWriter<std::fs::File>>>),
    Mp4(Child, PathBuf),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn image_error(path: &Path) -> impl FnOnce(image::ImageError) -> Error + '_ {
    move |e| Error::Image {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

impl Sink {
    /// The sink `out` names: `.gif`, `.mp4` (ffmpeg must be on PATH: refused before any frame
    /// is drawn where it is not), else a folder of PNGs.
    fn create(out: &Path, (w, h): (u32, u32), fps: u32) -> Result<Sink> {
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        Ok(match ext.as_deref() {
            Some("gif") => {
                let file = std::fs::File::create(out).map_err(io(out))?;
                let mut enc = image::codecs::gif::GifEncoder::new_with_speed(
                    std::io::BufWriter::new(file),
                    10,
                );
                enc.set_repeat(image::codecs::gif::Repeat::Infinite)
                    .map_err(image_error(out))?;
                Sink::Gif(Box::new(enc))
            }
            Some("mp4") => {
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
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                        return Err(Error::Parse(format!(
                            "--out {}: writing MP4 needs ffmpeg on PATH, and there is none; \
                             write a .gif or a folder of PNGs instead",
                            out.display()
                        )))
                    }
                    Err(e) => return Err(Error::Parse(format!("cannot start ffmpeg: {e}"))),
                }
            }
            Some(e) if !out.is_dir() && ["png", "apng", "webm", "avi", "mov"].contains(&e) => {
                return Err(Error::Parse(format!(
                    "--out {}: a movie is a folder of PNGs, a .gif or an .mp4",
                    out.display()
                )))
            }
            _ => {
                std::fs::create_dir_all(out).map_err(io(out))?;
                // The folder holds this movie's frames only: an earlier, longer movie's
                // frame_NNNN.png go (nothing else is touched).
                for e in std::fs::read_dir(out).map_err(io(out))?.flatten() {
                    let name = e.file_name();
                    let name = name.to_string_lossy();
                    let digits = name
                        .strip_prefix("frame_")
                        .and_then(|n| n.strip_suffix(".png"));
                    if digits.is_some_and(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
                    {
                        std::fs::remove_file(e.path()).map_err(io(&e.path()))?;
                    }
                }
                Sink::Pngs(out.to_path_buf())
            }
        })
    }

    fn put(&mut self, k: u32, img: image::RgbImage, fps: u32) -> Result<()> {
        match self {
            Sink::Pngs(dir) => {
                let p = dir.join(format!("frame_{k:04}.png"));
                img.save(&p).map_err(image_error(&p))?;
            }
            Sink::Gif(enc) => {
                let rgba = image::DynamicImage::ImageRgb8(img).to_rgba8();
                let delay = image::Delay::from_numer_denom_ms(1000, fps.max(1));
                enc.encode_frame(image::Frame::from_parts(rgba, 0, 0, delay))
                    .map_err(|e| Error::Parse(format!("GIF: {e}")))?;
            }
            Sink::Mp4(child, out) => child
                .stdin
                .as_mut()
                .expect("ffmpeg's stdin is piped")
                .write_all(img.as_raw())
                .map_err(|e| {
                    Error::Parse(format!(
                        "ffmpeg stopped taking frames for {}: {e}",
                        out.display()
                    ))
                })?,
        }
        Ok(())
    }

    fn finish(self) -> Result<()> {
        if let Sink::Mp4(mut child, out) = self {
            // Closing its input tells ffmpeg that the frames have ended.
            child.stdin = None;
            let st = child.wait().map_err(io(&out))?;
            if !st.success() {
                return Err(Error::Parse(format!(
                    "ffmpeg could not write {} ({st})",
                    out.display()
                )));
            }
        }
        Ok(())
    }
}

/// What a movie is drawn with: a renderer and its settings, or None for the CPU ground truth.
pub struct Frames<'a> {
    pub renderer: Option<(&'a mut Renderer, RenderSettings)>,
    pub volume: &'a Volume,
    pub tf: &'a TransferFunction,
    /// Layers over the volume (the truth's; a renderer holds its own).
    pub layers: &'a [crate::model::layers::Layer],
    pub size: (u32, u32),
}

/// Draws and writes the turntable `t` of `scene` to `out`; `progress(k)` hears of each frame
/// written and stops the movie where it returns false (what was written stays). A slice
/// count `auto` is decided on the first frame and kept: every frame as fine as the first, no
/// probe renders per frame. Returns the frames written.
pub fn record(
    mut frames: Frames<'_>,
    scene: &Scene,
    t: &Turntable,
    out: &Path,
    progress: &mut dyn FnMut(u32) -> bool,
) -> Result<u32> {
    t.check()?;
    let (w, h) = frames.size;
    let mut sink = Sink::create(out, (w, h), t.fps)?;
    let mut frame = |k: u32| -> Result<()> {
        let s = t.scene(scene, k);
        let img = match &mut frames.renderer {
            Some((r, settings)) => {
                let st = r.render(&s, settings)?;
                if !matches!(settings.slices, SliceCount::Fixed(_)) {
                    settings.slices = SliceCount::Fixed(st.slices);
                }
                r.read_rgb8()?
            }
            None => crate::reference::render_layers(
                frames.volume,
                frames.tf,
                frames.layers,
                &s.check()?,
                (w, h),
                crate::reference::Fineness::default(),
                &crate::reference::Job::default(),
            )
            .expect("nothing cancels it")
            .to_rgb8(),
        };
        sink.put(k, img, t.fps)
    };
    let mut written = 0;
    let mut drawn = Ok(());
    for k in 0..t.frames {
        drawn = frame(k);
        if drawn.is_err() {
            break;
        }
        written = k + 1;
        if !progress(written) {
            break;
        }
    }
    // ffmpeg is waited for (and told the frames ended) whatever happened.
    let finished = sink.finish();
    drawn.and(finished).map(|_| written)
}
