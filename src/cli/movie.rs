//! `mspp movie`: a turntable (the camera or the light orbiting) rendered at full quality and a
//! fixed size into a folder of PNGs, an animated GIF, or an MP4 through ffmpeg, with a
//! progress bar (`mspp::movie` draws it).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::movie::{Frames, Turntable};
use mspp::Renderer;

use crate::flags::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use crate::flags::setup::Setup;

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

pub fn run(a: &MovieArgs, given: &Given) -> Result<()> {
    let t = Turntable {
        orbit: a.orbit.parse()?,
        frames: a.frames,
        degrees: a.degrees,
        fps: a.fps,
    };
    t.check()?;
    let setup = Setup::resolve(&a.volume, &a.scene, &a.how, a.session.as_deref(), given)?;
    let (w, h) = setup.size;
    let mut renderer = match setup.settings {
        Some(settings) => {
            let ctx = GpuContext::headless(AdapterPreference::from_env_or(
                AdapterPreference::HighPerformance,
            ))?;
            settings.check(&ctx.caps)?;
            let mut r = Renderer::new(ctx, w, h)?;
            r.set_volume(&setup.vol)?;
            r.set_layers(setup.layers.clone())?;
            r.set_transfer_function(&setup.tf);
            Some((r, settings))
        }
        None => None,
    };
    let bar = indicatif::ProgressBar::new(a.frames as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:30}] {pos}/{len} frames, {elapsed} gone, {eta} left",
        )
        .expect("a fixed template")
        .progress_chars("=> "),
    );
    bar.set_message("movie");
    let frames = Frames {
        renderer: renderer.as_mut().map(|(r, s)| (r, *s)),
        volume: &setup.vol,
        tf: &setup.tf,
        layers: &setup.layers,
        size: (w, h),
    };
    mspp::movie::record(frames, &setup.scene, &t, &a.out, &mut |k| {
        bar.set_position(k as u64);
        true
    })?;
    bar.finish_and_clear();
    Ok(())
}
