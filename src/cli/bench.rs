//! `mspp bench`: timed frames over methods, slice counts and slices per pass; CSV, charts, the paper's
//! tables, the half-angle flip sweep and an image grid like the paper's Figs. 6-7.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;
use mspp::bench::{self, chart, tables, BenchOptions, RowKind};
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::metrics::psnr;
use mspp::model::settings::{CutBy, Gradient};
use mspp::{
    EmptySpace, Integration, Method, MsppVariant, RenderSettings, Renderer, Scene, ShadowEstimator,
    SliceCount,
};

use crate::flags::args::{on_off, parse_size, SceneArgs, VolumeArgs};

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Image size WxH (128x128: pass overhead dominates on lavapipe; 800x600: the paper's).
    #[arg(long, default_value = "128x128")]
    pub size: String,
    /// Slice counts: numbers, `auto` (where more stop paying) or `nyquist` (two per voxel).
    #[arg(long, default_value = "16,32,64,128,256,512")]
    pub slices: String,
    /// Slices per pass for MSPP (and the floor).
    #[arg(long, default_value = "2,3,4,5,6,7,8,16")]
    pub spp: String,
    #[arg(long, default_value = "view-aligned,half-angle,mspp,floor")]
    pub methods: String,
    #[arg(long, default_value = "prefix,paper")]
    pub mspp_variant: String,
    #[arg(long, default_value = "on,off")]
    pub shadows: String,
    /// Integrations (point, preintegrated): every configuration with each; rows of the further
    /// ones go to CSV-INTEGRATION.csv beside --csv and get chart lines of their own.
    #[arg(long, default_value = "point")]
    pub integration: String,
    /// Shadow estimators (midpoint, plain): the first for every method; each further one adds a
    /// chart line per shadowed MSPP series and its rows go to CSV-ESTIMATOR.csv beside --csv.
    #[arg(long, default_value = "midpoint")]
    pub shadow_estimator: String,
    #[arg(long, default_value_t = 10)]
    pub frames: u32,
    #[arg(long, default_value_t = 3)]
    pub warmup: u32,
    /// Sweeps through all configurations the timed frames are spread over, so the machine's
    /// drift falls on all of them alike.
    #[arg(long, default_value_t = 3)]
    pub rounds: u32,
    /// gpu: GPU timestamps of the frame's first and last pass where the adapter has them, else
    /// the wall clock; wall: frame time on the wall clock with the queue drained (also counts
    /// the CPU's cost of encoding and submitting the passes).
    #[arg(long, default_value = "gpu")]
    pub timer: String,
    /// Also measure PSNR against the ground truth (cached on disk per scene).
    #[arg(long)]
    pub accuracy: bool,
    /// Where ground truths are cached.
    #[arg(long, default_value = "target/mspp-truth-cache")]
    pub cache_dir: PathBuf,
    #[arg(long)]
    pub csv: PathBuf,
    /// Speed-vs-accuracy chart (needs --accuracy); time and memory charts are written beside it.
    #[arg(long)]
    pub chart: Option<PathBuf>,
    /// The paper's Tables 1 and 2 beside ours, as markdown.
    #[arg(long)]
    pub tables: Option<PathBuf>,
    /// Sweep the camera through the half-angle axis flip; CSV here, chart beside it.
    #[arg(long)]
    pub flip_sweep: Option<PathBuf>,
    /// An image grid (rows: methods, again for each further --integration; columns: slice
    /// counts) with attenuation insets.
    #[arg(long)]
    pub grid: Option<PathBuf>,
    /// What slices are cut from in every configuration: bricks or bounds (see `mspp render`).
    #[arg(long, default_value_t = RenderSettings::default().empty_space)]
    pub empty_space: EmptySpace,
    /// Early ray termination in every configuration, on | off.
    #[arg(long, value_name = "on|off", default_value_t = RenderSettings::default().terminate,
          value_parser = on_off, action = clap::ArgAction::Set)]
    pub early_termination: bool,
    /// How every configuration keeps to the cut's planes: geometry or fragments (see `mspp
    /// render`).
    #[arg(long, default_value_t = RenderSettings::default().cut_by)]
    pub cut_by: CutBy,
    /// Where --shading takes its gradients in every configuration: fly or texture (see `mspp
    /// render`).
    #[arg(long, default_value_t = RenderSettings::default().gradient)]
    pub gradient: Gradient,
    /// Make the charts and tables from this CSV of an earlier run instead of timing again.
    #[arg(long)]
    pub from_csv: Option<PathBuf>,
    /// Time one configuration across the ranks of `mpirun -n K` (a build with `--features
    /// mpi`): one value each for --methods, --slices, --spp, --shadows; rank 0 appends the
    /// medians of each phase to --csv and, with --chart, charts every row there against the
    /// rank count.
    #[arg(long)]
    pub distributed: bool,
    /// Refuse a volume whose GPU texture takes more bytes than this (per process or rank).
    #[arg(long)]
    pub max_volume_bytes: Option<u64>,
}

fn list<T>(s: &str, f: impl Fn(&str) -> Result<T>) -> Result<Vec<T>> {
    s.split(',').map(|x| f(x.trim())).collect()
}

/// What a bench run sweeps over: every list flag, parsed once (the distributed bench takes one
/// value of each).
pub struct Grid {
    pub methods: Vec<Method>,
    pub variants: Vec<MsppVariant>,
    pub shadows: Vec<bool>,
    pub slices: Vec<SliceCount>,
    pub spps: Vec<u32>,
    pub estimators: Vec<ShadowEstimator>,
    pub integrations: Vec<Integration>,
    /// The settings every configuration starts from (--empty-space, --early-termination).
    pub base: RenderSettings,
}

impl BenchArgs {
    pub fn grid(&self) -> Result<Grid> {
        Ok(Grid {
            methods: list(&self.methods, |s| Ok(s.parse::<Method>()?))?,
            variants: list(&self.mspp_variant, |s| Ok(s.parse::<MsppVariant>()?))?,
            shadows: list(&self.shadows, |s| Ok(on_off(s)?))?,
            slices: list(&self.slices, |s| Ok(s.parse::<SliceCount>()?))?,
            spps: list(&self.spp, |s| {
                s.parse::<u32>().with_context(|| format!("bad --spp '{s}'"))
            })?,
            estimators: list(
                &self.shadow_estimator,
                |s| Ok(s.parse::<ShadowEstimator>()?),
            )?,
            integrations: list(&self.integration, |s| Ok(s.parse::<Integration>()?))?,
            base: RenderSettings {
                empty_space: self.empty_space,
                terminate: self.early_termination,
                cut_by: self.cut_by,
                gradient: self.gradient,
                ..RenderSettings::default()
            },
        })
    }
}

impl Grid {
    /// The first estimator and integration: the paper's tables and the main CSV have these.
    fn primary(&self) -> RowKind {
        RowKind {
            estimator: self.estimators[0],
            integration: self.integrations[0],
        }
    }

    /// Every kind of row a run makes (for reading its CSVs back).
    fn kinds(&self) -> Vec<RowKind> {
        self.integrations
            .iter()
            .flat_map(|&integration| {
                self.estimators.iter().map(move |&estimator| RowKind {
                    estimator,
                    integration,
                })
            })
            .collect()
    }
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let (w, h) = parse_size(&a.size)?;
    let g = a.grid()?;
    if a.chart.is_some() && !a.accuracy {
        bail!("--chart plots PSNR: add --accuracy");
    }
    let vol = a.volume.load()?;
    let tf = a.scene.tf(&vol)?;
    let scene = a.scene.scene(true, &vol)?;
    let layers = mspp::model::layers::load_all(&vol, &a.scene.layer)?;
    for n in layers.iter().flat_map(|l| &l.notes) {
        eprintln!("note: {n}");
    }
    let ctx = GpuContext::headless(AdapterPreference::from_env_or(
        AdapterPreference::HighPerformance,
    ))?;
    let device = ctx.adapter_name();
    let stamps = ctx.features.contains(wgpu::Features::TIMESTAMP_QUERY);
    let bytes = mspp::gpu::volume_texture::texture_bytes(&vol, &ctx.caps);
    mspp::gpu::volume_texture::check_cap(bytes, a.max_volume_bytes, 1)?;
    let mut r = Renderer::new(ctx, w, h)?;
    r.set_volume(&vol)?;
    r.set_layers(layers)?;
    r.set_transfer_function(&tf);
    let configs = bench::configs(
        &g.methods,
        &g.variants,
        &g.shadows,
        &g.slices,
        &g.spps,
        &g.estimators,
        &g.integrations,
    );
    let gpu_timer = match a.timer.as_str() {
        "wall" => false,
        "gpu" => true,
        t => bail!("--timer must be wall or gpu, got '{t}'"),
    };
    let timer = if gpu_timer && stamps {
        "GPU timestamps"
    } else {
        "wall clock, queue drained"
    };
    eprintln!(
        "{} configurations on {device}, {w}x{h}, volume {} {:?}, timed by {timer}",
        configs.len(),
        vol.name,
        vol.dims
    );
    let opts = BenchOptions {
        frames: a.frames,
        warmup: a.warmup,
        accuracy: a.accuracy,
        cache_dir: a.cache_dir.clone(),
        gpu_timer,
        rounds: a.rounds,
        base: g.base,
    };
    let rows = match &a.from_csv {
        Some(p) => bench::read_csvs(p, &g.kinds())?,
        None => timed_rows(a, &mut r, (&vol, &tf, &scene), &configs, &opts)?,
    };
    for p in bench::write_csvs(&a.csv, &rows, g.primary())? {
        eprintln!("wrote {}", p.display());
    }
    if let Some(p) = &a.chart {
        charts(&rows, &g.shadows, p, &light_label(&device, &scene))?;
    }
    if let Some(p) = &a.tables {
        let head = format!("{device}, {w}x{h}, timed by {timer}");
        write_tables(&rows, g.primary(), &head, p)?;
    }
    if let Some(p) = &a.flip_sweep {
        flip_sweep(&mut r, &vol, &tf, &scene, p, &a.cache_dir, &device)?;
    }
    if let Some(p) = &a.grid {
        grid(&mut r, &scene, &g.integrations, p)?;
    }
    Ok(())
}

/// Times every configuration, with a progress bar.
fn timed_rows(
    a: &BenchArgs,
    r: &mut Renderer,
    (vol, tf, scene): (&mspp::Volume, &mspp::TransferFunction, &Scene),
    configs: &[bench::BenchConfig],
    opts: &BenchOptions,
) -> Result<Vec<bench::BenchRow>> {
    let bar = indicatif::ProgressBar::new(
        configs.len() as u64 * a.rounds.clamp(1, a.frames.max(1)) as u64,
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg} [{elapsed} / ~{eta}]")
            .expect("valid template"),
    );
    let rows = bench::run(r, vol, tf, scene, configs, opts, |i, c| {
        bar.set_position(i as u64);
        let what = format!(
            "{} m={} N={} shadows {} {}",
            c.label(),
            c.spp,
            c.slices,
            c.shadows,
            c.estimator.name()
        );
        bar.set_message(what);
    })?;
    bar.finish_and_clear();
    Ok(rows)
}

/// Speed against accuracy, time and memory against slices, with and without shadows.
/// The charts' device label, with the scene's shading and soft shadows where they are on (a
/// chart of shaded frames must say so).
fn light_label(device: &str, scene: &Scene) -> String {
    let mut label = device.to_string();
    if scene.shading > 0.0 {
        label += &format!("; shading {}", scene.shading);
    }
    if scene.soft_shadows > 0.0 {
        label += &format!("; soft shadows R {}", scene.soft_shadows);
    }
    label
}

fn charts(rows: &[bench::BenchRow], shadows: &[bool], p: &Path, device: &str) -> Result<()> {
    for &sh in shadows {
        let tag = if sh { "shadows" } else { "noshadows" };
        chart::speed_vs_accuracy(rows, sh, &bench::beside(p, tag, "png"), device)?;
        chart::time_vs_slices(
            rows,
            sh,
            &bench::beside(p, &format!("time-{tag}"), "png"),
            device,
        )?;
        chart::memory_vs_slices(
            rows,
            sh,
            &bench::beside(p, &format!("memory-{tag}"), "png"),
            device,
        )?;
    }
    chart::speed_vs_accuracy(rows, shadows[0], p, device)?;
    eprintln!("wrote {} and its siblings", p.display());
    Ok(())
}

/// The paper's tables beside ours, as markdown; `head` says where they were measured.
fn write_tables(rows: &[bench::BenchRow], primary: RowKind, head: &str, p: &Path) -> Result<()> {
    // The paper's tables have one estimator and one integration: the first.
    let paper: Vec<_> = rows
        .iter()
        .filter(|r| {
            (!r.shadows || r.estimator == primary.estimator) && r.integration == primary.integration
        })
        .cloned()
        .collect();
    let mut md = format!(
        "<!-- generated by mspp bench on {head} -->\n\n### Table 1 (no shadows)\n\n{}\n### Table 2 (shadows)\n\n{}\n### Where more slices stop paying\n\n{}",
        tables::table1(&paper),
        tables::table2(&paper),
        tables::saturation(&paper)
    );
    let both = tables::integrations(rows);
    if !both.is_empty() {
        md += &format!("\n### Point sampling and pre-integrated slabs\n\n{both}");
    }
    std::fs::write(p, md).with_context(|| format!("cannot write {}", p.display()))?;
    eprintln!("wrote {}", p.display());
    Ok(())
}

/// Camera azimuths where `c.l` changes sign for a fixed light (the half-angle axis flips there).
fn flip_azimuths(scene: &Scene) -> Vec<f64> {
    let l = scene.light.dir();
    let cl = |az: f64| {
        let c = Scene {
            camera: mspp::Camera {
                azimuth: az,
                ..scene.camera
            },
            ..*scene
        };
        c.camera.eye().normalize().dot(l)
    };
    let mut out = Vec::new();
    let mut prev = cl(0.0);
    for i in 1..=3600 {
        let az = i as f64 * 0.1;
        let v = cl(az);
        if (prev >= 0.0) != (v >= 0.0) {
            out.push(az);
        }
        prev = v;
    }
    out
}

fn flip_sweep(
    r: &mut Renderer,
    vol: &mspp::Volume,
    tf: &mspp::TransferFunction,
    scene: &Scene,
    path: &Path,
    cache: &Path,
    device: &str,
) -> Result<()> {
    let Some(&az0) = flip_azimuths(scene).first() else {
        bail!("the camera orbit never crosses c.l = 0 for this light");
    };
    let (w, h) = r.size();
    let settings = [
        (
            "half-angle",
            RenderSettings {
                method: Method::HalfAngle,
                slices: SliceCount::Fixed(256),
                ..Default::default()
            },
        ),
        (
            "mspp m=8",
            RenderSettings {
                method: Method::Mspp,
                spp: 8,
                slices: SliceCount::Fixed(256),
                ..Default::default()
            },
        ),
    ];
    let mut csv =
        String::from("azimuth,c_dot_l,method,front_to_back,psnr_db,psnr_to_previous_db\n");
    let mut psnr_series: Vec<chart::Series> = Vec::new();
    let mut step_series: Vec<chart::Series> = Vec::new();
    let azs: Vec<f64> = (-10..=10).map(|i| az0 + i as f64).collect();
    eprintln!(
        "flip sweep: c.l = 0 at camera azimuth {az0:.1}; {} frames",
        azs.len()
    );
    for (name, s) in settings {
        let mut prev: Option<image::RgbImage> = None;
        let mut ps = Vec::new();
        let mut steps = Vec::new();
        for &az in &azs {
            let sc = Scene {
                camera: mspp::Camera {
                    azimuth: az,
                    ..scene.camera
                },
                ..*scene
            };
            let cl = sc.camera.eye().normalize().dot(sc.light.dir());
            let stats = r.render(&sc, &s)?;
            let img = r.read_rgb8()?;
            let truth = bench::cached_truth(vol, tf, r.shared().layers(), &sc, w, h, cache)?;
            let p = psnr(&img, &truth);
            let step = prev.as_ref().map(|q| psnr(&img, q));
            csv.push_str(&format!(
                "{az:.2},{cl:.4},{name},{},{p:.3},{}\n",
                stats.front_to_back,
                step.map(|x| format!("{x:.3}")).unwrap_or_default()
            ));
            ps.push((cl, p));
            if let Some(x) = step {
                steps.push((cl, x.min(80.0)));
            }
            prev = Some(img);
        }
        psnr_series.push(chart::Series {
            name: format!("{name}: vs ground truth"),
            points: ps,
        });
        step_series.push(chart::Series {
            name: format!("{name}: vs previous frame"),
            points: steps,
        });
    }
    std::fs::write(path, csv).with_context(|| format!("cannot write {}", path.display()))?;
    let mut all = psnr_series;
    all.extend(step_series);
    chart::line_chart(
        &path.with_extension("png"),
        &format!(
            "half-angle flip sweep, camera az {:.0}..{:.0} ({device})",
            azs[0],
            azs[azs.len() - 1]
        ),
        ("c . l (camera direction . light)", "PSNR, dB"),
        &all,
        false,
        None,
    )?;
    eprintln!(
        "wrote {} and {}",
        path.display(),
        path.with_extension("png").display()
    );
    Ok(())
}

/// The grid's soft-shadow spread: wide enough that the penumbrae show at a tile's size.
const GRID_SOFT_SHADOWS: f64 = 0.1;

/// Rows: view-aligned (no shadows), half-angle, MSPP prefix m=4, MSPP paper m=4; columns: 32, 64,
/// 128, 256 slices; each shadowed tile with its final attenuation buffer as an inset. A last row
/// shows the light: MSPP m=4 at 256 slices hard-shadowed, shaded (S = 1), soft-shadowed
/// (R = [`GRID_SOFT_SHADOWS`]) and both.
fn grid(r: &mut Renderer, scene: &Scene, integrations: &[Integration], path: &Path) -> Result<()> {
    let (w, h) = r.size();
    // The methods' rows (MSPP in both variants), again for each further integration (point
    // sampling's wood grain against pre-integrated slabs at the same slice counts).
    let rows: Vec<(Method, MsppVariant, Integration)> = integrations
        .iter()
        .flat_map(|&i| {
            [
                (Method::ViewAligned, MsppVariant::Prefix, i),
                (Method::HalfAngle, MsppVariant::Prefix, i),
                (Method::Mspp, MsppVariant::Prefix, i),
                (Method::Mspp, MsppVariant::Paper, i),
                (Method::LightVolume, MsppVariant::Prefix, i),
            ]
        })
        .collect();
    let cols = [32u32, 64, 128, 256];
    let lights = [
        (0.0, 0.0),
        (1.0, 0.0),
        (0.0, GRID_SOFT_SHADOWS),
        (1.0, GRID_SOFT_SHADOWS),
    ];
    let mut out = image::RgbImage::from_pixel(
        w * cols.len() as u32,
        h * (rows.len() + 1) as u32,
        image::Rgb([40, 40, 40]),
    );
    let tiles = rows
        .iter()
        .enumerate()
        .flat_map(|(i, &(method, variant, integration))| {
            cols.iter()
                .enumerate()
                .map(move |(j, &n)| (i, j, *scene, (method, variant, integration, n)))
        });
    let light_row = lights.iter().enumerate().map(|(j, &(shading, soft))| {
        let sc = Scene {
            shading,
            soft_shadows: soft,
            ..*scene
        };
        (
            rows.len(),
            j,
            sc,
            (Method::Mspp, MsppVariant::Prefix, Integration::Point, 256),
        )
    });
    for (i, j, scene, (method, variant, integration, n)) in tiles.chain(light_row) {
        {
            let s = RenderSettings {
                method,
                variant,
                integration,
                spp: 4,
                slices: SliceCount::Fixed(n),
                ..Default::default()
            };
            r.render(&scene, &s)?;
            let mut tile = r.read_rgb8()?;
            if let Some(att) = r.read_attenuation()? {
                let iw = (w / 3).max(1);
                let ih = ((att.height() as f64 / att.width() as f64) * iw as f64)
                    .round()
                    .max(1.0) as u32;
                let small = image::imageops::resize(
                    &att,
                    iw,
                    ih.min(h / 2),
                    image::imageops::FilterType::Triangle,
                );
                let rgb = image::DynamicImage::ImageLuma8(small).to_rgb8();
                image::imageops::overlay(&mut tile, &rgb, 2, (h - rgb.height() - 2) as i64);
            }
            image::imageops::overlay(
                &mut out,
                &tile,
                (j as u32 * w) as i64,
                (i as u32 * h) as i64,
            );
        }
    }
    out.save(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
