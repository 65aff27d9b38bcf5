//! `mspp render`: one image of a volume with any method (or the CPU ground truth) to PNG.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use mspp::gpu::volume_texture::{check_cap, texture_bytes};
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::{LightPrecision, MsppVariant, RenderSettings, Renderer, ShadowEstimator};

use super::args::{on_off, SceneArgs, VolumeArgs};
use super::setup::{Given, Setup};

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

/// How a picture is drawn: method, slices, light storage, size (shared by `render` and
/// `movie`).
#[derive(Args, Debug, Clone)]
pub struct MethodArgs {
    /// view-aligned | half-angle | mspp | reference (the CPU ground truth).
    #[arg(long, default_value = "mspp")]
    pub method: String,
    /// Slice count; `auto`: where more slices stop paying (the smallest count within one 8-bit
    /// level RMS of its doubling, found by small probe renders, at most `nyquist`); `nyquist`: two
    /// slices per voxel crossed along the slicing axis.
    #[arg(long, default_value = "auto")]
    pub slices: String,
    /// MSPP slices per pass.
    #[arg(long, default_value_t = 4)]
    pub spp: u32,
    /// MSPP variant: prefix (default, fastest) or paper (Algorithm 2 as written).
    #[arg(long, default_value = "prefix")]
    pub mspp_variant: String,
    /// on | off.
    #[arg(long, default_value = "on")]
    pub shadows: String,
    /// midpoint (default) | plain (the paper's).
    #[arg(long, default_value = "midpoint")]
    pub shadow_estimator: String,
    /// Longest side of the light buffers in texels (default: one texel per voxel).
    #[arg(long)]
    pub light_res: Option<u32>,
    /// Light-buffer precision: auto (f32 where the GPU blends it, else f16), f16, unorm8, f32.
    #[arg(long, default_value = "auto")]
    pub light_precision: String,
    /// What slices are cut from: bricks (the 8^3-voxel bricks the TF shows) or bounds (one box
    /// around them); the same picture, bricks draw fewer fragments.
    #[arg(long, default_value = "bricks")]
    pub empty_space: String,
    /// How a slice stands for its slab: point (one sample, the paper's) or preintegrated (the
    /// slab integrated over the TF between its two ends; two samples, no wood grain).
    #[arg(long, default_value = "point")]
    pub integration: String,
    /// How the cut's clip planes are kept: geometry (slice polygons cut on the CPU) or fragments
    /// (whole polygons, fragments outside dropped); the same picture, kept to compare costs.
    #[arg(long, default_value = "geometry")]
    pub cut_by: String,
    /// Where --shading takes its gradients: fly (six volume samples a fragment) or texture (a
    /// precomputed texture of central differences, 8 bytes a voxel); the same picture.
    #[arg(long, default_value = "fly")]
    pub gradient: String,
    /// Early ray termination, on | off: front-to-back frames stop shading pixels whose opacity
    /// reached 1 - 2^-10 (at most a quarter of an 8-bit level off).
    #[arg(long, default_value = "on")]
    pub early_termination: String,
    /// Image size WxH.
    #[arg(long, default_value = "800x600")]
    pub size: String,
}

impl MethodArgs {
    pub fn settings(&self) -> Result<RenderSettings> {
        Ok(RenderSettings {
            method: self.method.parse()?,
            slices: self.slices.parse()?,
            spp: self.spp,
            variant: self.mspp_variant.parse::<MsppVariant>()?,
            estimator: self.shadow_estimator.parse::<ShadowEstimator>()?,
            light_res: self.light_res,
            light_precision: self.light_precision.parse::<LightPrecision>()?,
            empty_space: self.empty_space.parse()?,
            terminate: on_off(&self.early_termination)?,
            integration: self.integration.parse()?,
            cut_by: self.cut_by.parse()?,
            gradient: self.gradient.parse()?,
        })
    }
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
        ..
    } = setup;
    let Some(settings) = settings else {
        if w == 0 || h == 0 || w > 16384 || h > 16384 {
            bail!("image size {w}x{h} is out of range (1..=16384 per side)");
        }
        let t = std::time::Instant::now();
        let img = mspp::reference::render(&vol, &tf, &scene, w, h).to_rgb8();
        save(&img, &a.out)?;
        if a.stats {
            eprintln!(
                "reference: {w}x{h} in {:.2} s (CPU, float64)",
                t.elapsed().as_secs_f64()
            );
        }
        return Ok(());
    };
    if scene.shadows && !settings.lit(true) {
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
