//! `mspp render|bench --distributed` under `mpirun -n K`: slab k of the volume on rank k (the
//! library's `distributed` module); rank 0 writes the picture, the stats and the bench rows.

#[cfg(not(feature = "mpi"))]
use anyhow::Result;

#[cfg(not(feature = "mpi"))]
use super::{bench::BenchArgs, render::RenderArgs};

#[cfg(not(feature = "mpi"))]
pub fn render(_: &RenderArgs) -> Result<()> {
    anyhow::bail!(NO_MPI)
}

#[cfg(not(feature = "mpi"))]
pub fn bench(_: &BenchArgs) -> Result<()> {
    anyhow::bail!(NO_MPI)
}

#[cfg(not(feature = "mpi"))]
const NO_MPI: &str = "--distributed needs mspp built with MPI: scripts/setup.sh --mpi, then \
                      cargo build --release --features mpi";

/// Layers are not split into slabs yet (each rank would read only its part of each layer):
/// refused in one line rather than drawn without them.
pub fn refuse_layers(scene: &crate::flags::args::SceneArgs) -> anyhow::Result<()> {
    if !scene.layer.is_empty() {
        anyhow::bail!(
            "--layer with --distributed: layers are not carried by distributed slabs yet; \
             render them on one GPU (without --distributed)"
        );
    }
    Ok(())
}

#[cfg(feature = "mpi")]
pub use with_mpi::{bench, render};

#[cfg(feature = "mpi")]
mod with_mpi {
    use std::io::Write;
    use std::path::Path;
    use std::time::Instant;

    use anyhow::{bail, Context, Result};
    use mspp::bench::chart::{self, Series};
    use mspp::distributed::mpi::{Cluster, PhaseTimes, RankFrame};
    use mspp::distributed::SlabView;
    use mspp::gpu::volume_texture::{check_cap, texture_bytes};
    use mspp::gpu::{AdapterPreference, GpuContext};
    use mspp::model::image::to_rgb8;
    use mspp::{Error, RenderSettings, Scene, SliceCount};

    use super::super::bench::BenchArgs;
    use super::super::render::RenderArgs;
    use crate::flags::args::{parse_size, SceneArgs, VolumeArgs};

    /// Everything a rank needs for its frames.
    struct Rank<'c> {
        cluster: &'c Cluster,
        view: SlabView,
        scene: Scene,
        settings: RenderSettings,
        size: [u32; 2],
        device: String,
        /// Bytes of the slab's volume texture, and its layers held.
        volume_bytes: u64,
        layers: u32,
    }

    /// Joins the cluster and sets up this rank's slab; errors are agreed across ranks.
    fn join<'c>(
        cluster: &'c Cluster,
        volume: &VolumeArgs,
        scene: &SceneArgs,
        shadows: bool,
        settings: RenderSettings,
        size: (u32, u32),
        cap: Option<u64>,
    ) -> Result<Rank<'c>> {
        let (k, n) = (cluster.rank(), cluster.size());
        let mut vol = agreed(cluster, volume.load_part(Some((k, n))))?;
        if k == 0 {
            for note in &vol.meta.notes {
                eprintln!("note: {note}");
            }
        }
        if volume.range.is_none() {
            let r = cluster.agree_range(&mut vol);
            cluster.agree(r)?;
        }
        let tf = agreed(cluster, scene.tf(&vol))?;
        let scene = agreed(cluster, scene.scene(shadows, &vol))?;
        let mut settings = settings;
        if settings.slices == SliceCount::Auto {
            // `auto` probes the whole volume's picture, which no rank has: every rank draws the
            // Nyquist count of the whole instead (the same planes on every rank).
            settings.slices = SliceCount::Nyquist;
            if k == 0 {
                eprintln!("note: --slices auto needs the whole picture; drawing --slices nyquist");
            }
        }
        // One GPU per rank where a node has several (by the rank's index on its node).
        let ctx = cluster.agree(GpuContext::headless_nth(
            AdapterPreference::from_env_or(AdapterPreference::HighPerformance),
            cluster.local_rank() as usize,
        ))?;
        let device = ctx.adapter_name();
        let volume_bytes = texture_bytes(&vol, &ctx.caps);
        let layers = vol.dims[2];
        agreed(cluster, check_cap(volume_bytes, cap, n).map_err(Into::into))?;
        let mut view = cluster.agree(SlabView::new(ctx, vol, &tf, [size.0, size.1]))?;
        cluster.agree_bounds(&mut view);
        Ok(Rank {
            cluster,
            view,
            scene,
            settings,
            size: [size.0, size.1],
            device,
            volume_bytes,
            layers,
        })
    }

    impl Rank<'_> {
        fn frame(&mut self) -> Result<RankFrame> {
            let f = self
                .cluster
                .frame(&mut self.view, &self.scene, &self.settings, self.size);
            Ok(f?)
        }
    }

    /// Ends a run: where a rank failed, rank 0 says which and why before any rank exits
    /// (mpirun stops the job at the first rank that exits with an error, which could cut rank
    /// 0 off before it speaks); the others exit after it, saying nothing.
    fn conclude(cluster: &Cluster, r: Result<()>) -> Result<()> {
        match r.as_ref().err().and_then(|e| e.downcast_ref::<Error>()) {
            Some(e @ Error::RankFailed { .. }) => {
                eprintln!("error: distributed rendering: {e}");
                cluster.barrier();
                Err(Error::OtherRank.into())
            }
            Some(Error::OtherRank) => {
                cluster.barrier();
                r
            }
            _ => r,
        }
    }

    pub fn render(a: &RenderArgs) -> Result<()> {
        let cluster = Cluster::init()?;
        let r = render_on(&cluster, a);
        conclude(&cluster, r)
    }

    pub fn bench(a: &BenchArgs) -> Result<()> {
        let cluster = Cluster::init()?;
        let r = bench_on(&cluster, a);
        conclude(&cluster, r)
    }

    /// An error every rank meets alike (a bad flag), agreed: rank 0 says it.
    fn agreed<T>(cluster: &Cluster, r: Result<T>) -> Result<T> {
        Ok(cluster.agree(r.map_err(plain))?)
    }

    /// An error as one distributed-rendering line (without saying so twice).
    fn plain(e: anyhow::Error) -> Error {
        match e.downcast_ref::<Error>() {
            Some(Error::Distributed(m)) => Error::Distributed(m.clone()),
            _ => Error::Distributed(format!("{e:#}")),
        }
    }

    fn render_on(cluster: &Cluster, a: &RenderArgs) -> Result<()> {
        let parsed = (|| -> Result<_> {
            if a.session.is_some() || a.save_session.is_some() {
                bail!("--session and --save-session are not offered with --distributed");
            }
            let Some(settings) = a.how.settings() else {
                bail!("--distributed draws slices on GPUs: the reference renderer runs alone");
            };
            if a.attenuation_out.is_some() {
                bail!("--attenuation-out shows one light buffer: not offered with --distributed");
            }
            Ok((parse_size(&a.how.size)?, a.how.shadows, settings))
        })();
        let (size, shadows, settings) = agreed(cluster, parsed)?;
        let mut r = join(
            cluster,
            &a.volume,
            &a.scene,
            shadows,
            settings,
            size,
            a.max_volume_bytes,
        )?;
        let t = Instant::now();
        let f = r.frame()?;
        let wall = t.elapsed().as_secs_f64() * 1e3;
        let records = r.cluster.gather(&record(&r, &f));
        if let Some(px) = &f.image {
            let img = to_rgb8(px, r.size, r.scene.background);
            super::super::render::save(&img, &a.out)?;
        }
        if let (true, Some(all)) = (a.stats, records) {
            println!("adapter: {}", r.device);
            println!(
                "ranks: {}  slices: {}  spp: {}  frame: {wall:.1} ms (rank 0, wall clock)",
                all.len(),
                f.stats.slices,
                f.stats.spp
            );
            print_ranks(&all);
        }
        Ok(())
    }

    /// What each rank reports (gathered on rank 0 as plain bytes).
    #[repr(C)]
    #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
    struct RankRecord {
        light_ms: f64,
        scan_ms: f64,
        render_ms: f64,
        composite_ms: f64,
        volume_bytes: u64,
        gpu_bytes: u64,
        sent_bytes: u64,
        layers: u64,
        drawn_slices: u64,
    }

    fn record(r: &Rank<'_>, f: &RankFrame) -> RankRecord {
        let t = f.times;
        RankRecord {
            light_ms: t.light,
            scan_ms: t.scan,
            render_ms: t.render,
            composite_ms: t.composite,
            volume_bytes: r.volume_bytes,
            gpu_bytes: f.stats.gpu_bytes(),
            sent_bytes: f.sent,
            layers: r.layers as u64,
            drawn_slices: f.stats.drawn_slices as u64,
        }
    }

    /// The slowest rank's phase times.
    fn slowest(all: &[RankRecord]) -> PhaseTimes {
        let max = |f: fn(&RankRecord) -> f64| all.iter().map(f).fold(0.0, f64::max);
        PhaseTimes {
            light: max(|x| x.light_ms),
            scan: max(|x| x.scan_ms),
            render: max(|x| x.render_ms),
            composite: max(|x| x.composite_ms),
        }
    }

    fn print_ranks(all: &[RankRecord]) {
        println!(
            "rank  light ms  scan ms  render ms  composite ms  layers  volume bytes  gpu bytes  sent bytes  slices"
        );
        for (k, x) in all.iter().enumerate() {
            println!(
                "{k:>4}  {:>8.1}  {:>7.1}  {:>9.1}  {:>12.1}  {:>6}  {:>12}  {:>9}  {:>10}  {:>6}",
                x.light_ms,
                x.scan_ms,
                x.render_ms,
                x.composite_ms,
                x.layers,
                x.volume_bytes,
                x.gpu_bytes,
                x.sent_bytes,
                x.drawn_slices
            );
        }
        let sum = |f: fn(&RankRecord) -> u64| all.iter().map(f).sum::<u64>();
        let slow = slowest(all);
        println!(
            "total: volume bytes {} (largest rank {}), gpu bytes {}, sent {} bytes; slowest rank \
             per phase: light {:.1}, scan {:.1}, render {:.1}, composite {:.1} ms",
            sum(|x| x.volume_bytes),
            all.iter().map(|x| x.volume_bytes).max().unwrap_or(0),
            sum(|x| x.gpu_bytes),
            sum(|x| x.sent_bytes),
            slow.light,
            slow.scan,
            slow.render,
            slow.composite
        );
    }

    /// The one value of a list flag: the distributed bench times one configuration.
    fn one<T: Copy>(list: &[T], flag: &str, given: &str) -> Result<T> {
        match list {
            [x] => Ok(*x),
            _ => bail!(
                "--distributed times one configuration: give one value to {flag} (not '{given}')"
            ),
        }
    }

    fn bench_on(cluster: &Cluster, a: &BenchArgs) -> Result<()> {
        let parsed = (|| -> Result<_> {
            let g = a.grid()?;
            let settings = RenderSettings {
                method: one(&g.methods, "--methods", &a.methods)?,
                slices: one(&g.slices, "--slices", &a.slices)?,
                spp: one(&g.spps, "--spp", &a.spp)?,
                variant: one(&g.variants, "--mspp-variant", &a.mspp_variant)?,
                estimator: one(&g.estimators, "--shadow-estimator", &a.shadow_estimator)?,
                integration: one(&g.integrations, "--integration", &a.integration)?,
                ..g.base
            };
            let shadows = one(&g.shadows, "--shadows", &a.shadows)?;
            Ok((settings, shadows, parse_size(&a.size)?))
        })();
        let (settings, shadows, size) = agreed(cluster, parsed)?;
        let mut r = join(
            cluster,
            &a.volume,
            &a.scene,
            shadows,
            settings,
            size,
            a.max_volume_bytes,
        )?;
        for _ in 0..a.warmup {
            r.frame()?;
        }
        // Per frame: rank 0's wall clock from a common start, and each phase's slowest rank.
        let mut frames: Vec<(f64, PhaseTimes)> = Vec::new();
        let mut last = None;
        for _ in 0..a.frames.max(1) {
            r.cluster.barrier();
            let t = Instant::now();
            let f = r.frame()?;
            let wall = t.elapsed().as_secs_f64() * 1e3;
            let all = r.cluster.gather(&record(&r, &f));
            if let Some(all) = &all {
                frames.push((wall, slowest(all)));
            }
            last = all.map(|a| (a, f.stats.slices));
        }
        let Some((all, slices)) = last else {
            return Ok(());
        };
        let med = |f: &dyn Fn(&(f64, PhaseTimes)) -> f64| {
            let mut v: Vec<f64> = frames.iter().map(f).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let row = Row {
            device: r.device.clone(),
            ranks: all.len() as u32,
            cores: machine_cores(),
            size: r.size,
            slices,
            spp: r.settings.spp,
            frame: med(&|f| f.0),
            light: med(&|f| f.1.light),
            scan: med(&|f| f.1.scan),
            render: med(&|f| f.1.render),
            composite: med(&|f| f.1.composite),
            volume_bytes: all.iter().map(|x| x.volume_bytes).max().unwrap_or(0),
            gpu_bytes: all.iter().map(|x| x.gpu_bytes).max().unwrap_or(0),
            sent: all.iter().map(|x| x.sent_bytes).sum(),
        };
        println!(
            "{} ranks on {} ({} cores): frame {:.1} ms median of {} (light {:.1}, scan {:.1}, \
             render {:.1}, composite {:.1}); largest rank: volume {} bytes, gpu {} bytes; {} \
             bytes sent per frame",
            row.ranks,
            row.device,
            row.cores,
            row.frame,
            frames.len(),
            row.light,
            row.scan,
            row.render,
            row.composite,
            row.volume_bytes,
            row.gpu_bytes,
            row.sent
        );
        append_row(&a.csv, &row)?;
        if let Some(p) = &a.chart {
            scaling_chart(&a.csv, p)?;
        }
        Ok(())
    }

    /// The machine's cores (mpirun binds each rank to fewer, so not this process's share).
    fn machine_cores() -> u32 {
        std::fs::read_to_string("/proc/cpuinfo")
            .map(|t| t.lines().filter(|l| l.starts_with("processor")).count() as u32)
            .ok()
            .filter(|&n| n > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(0, |n| n.get() as u32))
    }

    /// One strong-scaling measurement: medians over the timed frames.
    struct Row {
        device: String,
        ranks: u32,
        cores: u32,
        size: [u32; 2],
        slices: u32,
        spp: u32,
        frame: f64,
        light: f64,
        scan: f64,
        render: f64,
        composite: f64,
        volume_bytes: u64,
        gpu_bytes: u64,
        sent: u64,
    }

    const HEADER: &str = "device,ranks,cores,width,height,slices,spp,frame_ms,light_ms,scan_ms,render_ms,composite_ms,max_volume_bytes,max_gpu_bytes,sent_bytes";

    /// Appends a row (a header first into a new file): runs of 1, 2, 4 ranks build one table.
    fn append_row(path: &Path, r: &Row) -> Result<()> {
        let new = !path.exists();
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if new {
            writeln!(f, "{HEADER}")?;
        }
        writeln!(
            f,
            "{},{},{},{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{}",
            r.device.replace(',', ";"),
            r.ranks,
            r.cores,
            r.size[0],
            r.size[1],
            r.slices,
            r.spp,
            r.frame,
            r.light,
            r.scan,
            r.render,
            r.composite,
            r.volume_bytes,
            r.gpu_bytes,
            r.sent
        )?;
        Ok(())
    }

    /// Frame time and its phases against the rank count, from every row of the CSV.
    fn scaling_chart(csv: &Path, out: &Path) -> Result<()> {
        let text = std::fs::read_to_string(csv)?;
        let rows: Vec<Vec<String>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        let col = |name: &str| HEADER.split(',').position(|h| h == name).expect("a column");
        let series = [
            "frame_ms",
            "light_ms",
            "scan_ms",
            "render_ms",
            "composite_ms",
        ]
        .iter()
        .map(|&c| Series {
            name: c.trim_end_matches("_ms").to_string(),
            points: rows
                .iter()
                .filter_map(|r| {
                    Some((
                        r.get(col("ranks"))?.parse().ok()?,
                        r.get(col(c))?.parse().ok()?,
                    ))
                })
                .collect(),
        })
        .collect::<Vec<_>>();
        let first = |c: &str| {
            rows.first()
                .and_then(|r| r.get(col(c)))
                .cloned()
                .unwrap_or_default()
        };
        let (device, cores) = (first("device"), first("cores"));
        chart::line_chart(
            out,
            &format!("strong scaling, {device}, {cores} cores"),
            ("ranks", "ms per frame (median)"),
            &series,
            false,
            None,
        )?;
        // Memory per rank beside it: the largest rank's volume texture and all its GPU bytes.
        let mib = |c: &str| Series {
            name: c.replace('_', " "),
            points: rows
                .iter()
                .filter_map(|r| {
                    let b: f64 = r.get(col(c))?.parse().ok()?;
                    Some((r.get(col("ranks"))?.parse().ok()?, b / (1 << 20) as f64))
                })
                .collect(),
        };
        let stem = out
            .file_stem()
            .map_or("scaling".into(), |s| s.to_string_lossy().to_string());
        chart::line_chart(
            &out.with_file_name(format!("{stem}-memory.png")),
            &format!("GPU memory per rank, {device}"),
            ("ranks", "MiB (largest rank)"),
            &[mib("max_volume_bytes"), mib("max_gpu_bytes")],
            false,
            None,
        )?;
        Ok(())
    }
}
