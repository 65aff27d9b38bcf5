//! `mspp render`: one image of a volume with any method (or the CPU ground truth) to PNG.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use mspp::gpu::volume_texture::{check_cap, texture_bytes};
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::Renderer;

use crate::flags::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use crate::flags::setup::Setup;

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub how: MethodArgs,
    /// Print passes, draw calls and GPU memory.
    #[arg(long)]
    pub stats: bool,
    /// Also write the final light attenuation buffer (as seen from the light) here.
    #[arg(long)]
    pub attenuation_out: Option<PathBuf>,
    /// Render across the ranks of `mpirun -n K mspp render ... --distributed` (a build with
    /// `--features mpi`): slab k of the volume on rank k, shadows exact across the slabs; rank
    /// 0 writes the picture (and --stats per rank).
    #[arg(long)]
    pub distributed: bool,
    /// Refuse a volume whose GPU texture takes more bytes than this (per process; per rank
    /// with --distributed, where each holds its slab).
    #[arg(long)]
    pub max_volume_bytes: Option<u64>,
    /// Start from this session (a file the viewer or --save-session wrote): its volume, TF,
    /// camera, light, cut and settings; any flag given as well overrides the session's value.
    #[arg(long)]
    pub session: Option<PathBuf>,
    /// Also write the session of this command line here (open it with `mspp view --session`).
    #[arg(long)]
    pub save_session: Option<PathBuf>,
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: &RenderArgs, given: &Given) -> Result<()> {
    let setup = Setup::resolve(&a.volume, &a.scene, &a.how, a.session.as_deref(), given)?;
    if let Some(p) = &a.save_session {
        setup.session()?.save(p)?;
    }
    let Setup {
        vol,
        tf,
        scene,
        settings,
        size: (w, h),
        layers,
        ..
    } = setup;
    let Some(settings) = settings else {
        let t = std::time::Instant::now();
        let job = mspp::reference::Job::default();
        let fine = mspp::reference::Fineness::default();
        let img =
            mspp::reference::render_layers(&vol, &tf, &layers, &scene.check()?, (w, h), fine, &job)
                .expect("nothing cancels it")
                .to_rgb8();
        save(&img, &a.out)?;
        if a.stats {
            eprintln!(
                "reference: {w}x{h} in {:.2} s (CPU, float64)",
                t.elapsed().as_secs_f64()
            );
        }
        return Ok(());
    };
    // Said where the command line asked for shadows, not where a session (whose viewer keeps
    // them on for every method) brought them.
    let asked = a.session.is_none() || given.has("shadows");
    if asked && scene.shadows && !settings.lit(true) {
        eprintln!("note: view-aligned slicing draws no shadows; rendering without them");
    }
    let ctx = GpuContext::headless(AdapterPreference::from_env_or(
        AdapterPreference::HighPerformance,
    ))?;
    // Bad settings are refused before the volume is uploaded.
    settings.check(&ctx.caps)?;
    check_cap(texture_bytes(&vol, &ctx.caps), a.max_volume_bytes, 1)?;
    let mut r = Renderer::new(ctx, w, h)?;
    r.set_volume(&vol)?;
    r.set_layers(layers)?;
    r.set_transfer_function(&tf);
    if a.stats {
        r.set_gpu_timing(true);
    }
    let stats = r.render(&scene, &settings)?;
    let img = r.read_rgb8()?;
    save(&img, &a.out)?;
    if let Some(p) = &a.attenuation_out {
        match r.read_attenuation()? {
            Some(att) => att
                .save(p)
                .with_context(|| format!("cannot write {}", p.display()))?,
            None => eprintln!("note: no attenuation buffer without shadows"),
        }
    }
    if a.stats {
        println!("adapter: {}", r.context().adapter_name());
        println!(
            "method: {}  slices: {}  spp: {}  order: {}",
            stats.method,
            stats.slices,
            stats.spp,
            if stats.front_to_back {
                "front-to-back"
            } else {
                "back-to-front"
            }
        );
        let shared = if stats.fused {
            "  (eye and light passes share render passes)"
        } else {
            ""
        };
        println!(
            "passes: {}  draw calls: {}{shared}",
            stats.passes, stats.draw_calls
        );
        if let Some(ms) = stats.gpu_ms {
            println!("gpu time: {ms:.2} ms (timestamps, first pass to last)");
        }
        if let Some([lw, lh]) = stats.light_size {
            println!("light buffers: {lw}x{lh}");
        }
        for (what, bytes) in &stats.buffers {
            println!("  {what}: {bytes} bytes");
        }
        println!("gpu bytes: {}", stats.gpu_bytes());
    }
    Ok(())
}

pub fn save(img: &image::RgbImage, path: &std::path::Path) -> Result<()> {
    img.save(path)
        .map_err(|e| mspp::Error::Image {
            path: path.to_path_buf(),
            msg: e.to_string(),
        })
        .map_err(Into::into)
}
