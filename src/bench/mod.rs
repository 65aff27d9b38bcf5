//! Speed against accuracy: timed frames per configuration, PSNR against a cached ground truth, the
//! CSV every chart and table is made from. `mspp bench` and `cargo bench` both run this.

pub mod chart;
pub mod tables;

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::model::scene::Scene;
use crate::model::settings::{
    Integration, LightVolumeEye, Method, MsppVariant, RenderSettings, ShadowEstimator, SliceCount,
};
use crate::model::transfer::TransferFunction;
use crate::render::Renderer;
use crate::volume::Volume;

/// The CSV header, exactly as issue 5 fixes it.
pub const CSV_HEADER: &str = "method,shadows,slices,spp,width,height,frames,median_ms,p10_ms,p90_ms,passes,draw_calls,gpu_bytes,psnr_db,fragments,build_ms,light_bytes";

/// One configuration to time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchConfig {
    pub method: Method,
    pub variant: MsppVariant,
    pub shadows: bool,
    /// A fixed count, or `auto`/`nyquist` (the CSV's column says the count they chose).
    pub slices: SliceCount,
    pub spp: u32,
    pub estimator: ShadowEstimator,
    pub integration: Integration,
    /// The light-volume method's eye (slices elsewhere).
    pub eye: LightVolumeEye,
}

impl BenchConfig {
    /// The CSV's `method` column (the light volume's rays: `light-volume-rays`).
    pub fn label(&self) -> &'static str {
        match (self.method, self.eye) {
            (Method::LightVolume, LightVolumeEye::Rays) => "light-volume-rays",
            _ => self.method.label(self.variant),
        }
    }

    /// The configuration's settings, the rest from the defaults.
    pub fn settings(&self) -> RenderSettings {
        self.settings_over(&RenderSettings::default())
    }

    /// The configuration's settings, the rest (empty-space skipping, early termination, light
    /// precision) from `base`.
    pub fn settings_over(&self, base: &RenderSettings) -> RenderSettings {
        RenderSettings {
            method: self.method,
            slices: self.slices,
            spp: self.spp,
            variant: self.variant,
            estimator: self.estimator,
            integration: self.integration,
            light_volume_eye: self.eye,
            ..*base
        }
    }
}

/// One timed configuration: a CSV row. The shadow estimator is no column of the fixed
/// header: rows of a second estimator go to a CSV of their own ([`write_csvs`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BenchRow {
    pub estimator: ShadowEstimator,
    pub integration: Integration,
    pub method: String,
    pub shadows: bool,
    pub slices: u32,
    pub spp: u32,
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub median_ms: f64,
    pub p10_ms: f64,
    pub p90_ms: f64,
    pub passes: u32,
    pub draw_calls: u32,
    pub gpu_bytes: u64,
    pub psnr_db: Option<f64>,
    /// Fragment shader invocations of one frame, where the adapter counts them.
    pub fragments: Option<u64>,
    /// The light-volume method: the median frame that builds its light (`median_ms` is of the
    /// frames that reuse it, a camera-only frame's), and the light's bytes.
    pub build_ms: Option<f64>,
    pub light_bytes: Option<u64>,
}

impl BenchRow {
    pub fn to_csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{:.4},{:.4},{:.4},{},{},{},{},{},{},{}",
            self.method,
            if self.shadows { "on" } else { "off" },
            self.slices,
            self.spp,
            self.width,
            self.height,
            self.frames,
            self.median_ms,
            self.p10_ms,
            self.p90_ms,
            self.passes,
            self.draw_calls,
            self.gpu_bytes,
            self.psnr_db
                .map(|p| if p.is_finite() {
                    format!("{p:.3}")
                } else {
                    "inf".into()
                })
                .unwrap_or_default(),
            self.fragments.map(|n| n.to_string()).unwrap_or_default(),
            self.build_ms.map(|t| format!("{t:.4}")).unwrap_or_default(),
            self.light_bytes.map(|n| n.to_string()).unwrap_or_default()
        )
    }

    pub fn from_csv(line: &str) -> Result<Self> {
        let f: Vec<&str> = line.trim().split(',').collect();
        let bad = || Error::Parse(format!("bad bench CSV line: {line}"));
        // Runs before fragment counting wrote 14 fields, before the light volume 15.
        if !(14..=17).contains(&f.len()) || f.len() == 16 {
            return Err(bad());
        }
        let n = |i: usize| f[i].parse::<f64>().map_err(|_| bad());
        Ok(BenchRow {
            estimator: ShadowEstimator::Midpoint,
            integration: Integration::Point,
            method: f[0].to_string(),
            shadows: f[1] == "on",
            slices: n(2)? as u32,
            spp: n(3)? as u32,
            width: n(4)? as u32,
            height: n(5)? as u32,
            frames: n(6)? as u32,
            median_ms: n(7)?,
            p10_ms: n(8)?,
            p90_ms: n(9)?,
            passes: n(10)? as u32,
            draw_calls: n(11)? as u32,
            gpu_bytes: n(12)? as u64,
            psnr_db: if f[13].is_empty() { None } else { Some(n(13)?) },
            build_ms: match f.get(15) {
                Some(v) if !v.is_empty() => Some(v.parse().map_err(|_| bad())?),
                _ => None,
            },
            light_bytes: match f.get(16) {
                Some(v) if !v.is_empty() => Some(v.parse().map_err(|_| bad())?),
                _ => None,
            },
            fragments: match f.get(14) {
                Some(v) if !v.is_empty() => Some(v.parse().map_err(|_| bad())?),
                _ => None,
            },
        })
    }

    /// The series a row belongs to in charts: method and slices per pass, and the shadow
    /// estimator where it is not the default.
    pub fn series(&self) -> String {
        let s = match self.method.as_str() {
            "mspp" | "mspp-paper" | "floor" => format!("{} m={}", self.method, self.spp),
            m => m.to_string(),
        };
        let s = if self.shadows && self.estimator != ShadowEstimator::Midpoint {
            format!("{s} ({})", self.estimator.name())
        } else {
            s
        };
        match self.integration {
            Integration::Point => s,
            i => format!("{s} [{}]", i.name()),
        }
    }
}

/// `STEM-SUFFIX.EXT` beside `path` (further CSVs and charts of one run).
pub fn beside(path: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("bench");
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}

/// What a row was drawn with beyond the CSV's fixed columns: the shadow estimator (shadowed rows
/// only) and the integration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowKind {
    pub estimator: ShadowEstimator,
    pub integration: Integration,
}

impl RowKind {
    fn of(r: &BenchRow, primary: RowKind) -> RowKind {
        RowKind {
            estimator: if r.shadows {
                r.estimator
            } else {
                primary.estimator
            },
            integration: r.integration,
        }
    }

    /// The suffix of its CSV beside the main one: the parts that are not the primary's.
    fn suffix(&self, primary: RowKind) -> String {
        let mut parts = Vec::new();
        if self.estimator != primary.estimator {
            parts.push(self.estimator.name());
        }
        if self.integration != primary.integration {
            parts.push(self.integration.name());
        }
        parts.join("-")
    }
}

/// Where rows of `kind` go: `path` for the primary kind, else `NAME-SUFFIX.csv` beside it (the
/// issue fixes the main CSV's header, which has no column for them).
pub fn kind_csv(path: &Path, kind: RowKind, primary: RowKind) -> PathBuf {
    if kind == primary {
        path.to_path_buf()
    } else {
        beside(path, &kind.suffix(primary), "csv")
    }
}

/// Writes the rows of `primary` (and every unshadowed row of its integration) to `path`, those of
/// each other kind to [`kind_csv`]; returns the files written.
pub fn write_csvs(path: &Path, rows: &[BenchRow], primary: RowKind) -> Result<Vec<PathBuf>> {
    let mut by: Vec<(RowKind, Vec<BenchRow>)> = vec![(primary, Vec::new())];
    for r in rows {
        let k = RowKind::of(r, primary);
        match by.iter_mut().find(|(x, _)| *x == k) {
            Some((_, v)) => v.push(r.clone()),
            None => by.push((k, vec![r.clone()])),
        }
    }
    let mut out = Vec::new();
    for (k, rs) in by {
        let p = kind_csv(path, k, primary);
        write_csv(&p, &rs)?;
        out.push(p);
    }
    Ok(out)
}

/// [`read_csv`] of `path` (the first kind's rows) and of the CSVs of the other kinds beside it,
/// where they exist.
pub fn read_csvs(path: &Path, kinds: &[RowKind]) -> Result<Vec<BenchRow>> {
    let primary = kinds[0];
    let mut rows = Vec::new();
    for &k in kinds {
        let p = kind_csv(path, k, primary);
        if k != primary && !p.exists() {
            continue;
        }
        rows.extend(read_csv(&p)?.into_iter().map(|r| BenchRow {
            estimator: k.estimator,
            integration: k.integration,
            ..r
        }));
    }
    Ok(rows)
}

pub fn write_csv(path: &Path, rows: &[BenchRow]) -> Result<()> {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_csv());
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

pub fn read_csv(path: &Path) -> Result<Vec<BenchRow>> {
    let s = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = s.lines();
    if lines.next() != Some(CSV_HEADER) {
        return Err(Error::Parse(format!("{}: not a bench CSV", path.display())));
    }
    lines
        .filter(|l| !l.trim().is_empty())
        .map(BenchRow::from_csv)
        .collect()
}

/// The cross product of the lists, less what cannot run: view-aligned has no shadows, slices
/// per pass apply to MSPP and the floor only, the MSPP variants to MSPP only, and shadow
/// estimators beyond the first to shadowed MSPP only (one chart line each).
pub fn configs(
    methods: &[Method],
    variants: &[MsppVariant],
    shadows: &[bool],
    slices: &[SliceCount],
    spps: &[u32],
    estimators: &[ShadowEstimator],
    integrations: &[Integration],
) -> Vec<BenchConfig> {
    let first = estimators
        .first()
        .copied()
        .unwrap_or(ShadowEstimator::Midpoint);
    let mut out = Vec::new();
    for &sh in shadows {
        for &n in slices {
            for &method in methods {
                // Shadows asked of a method whose frames are not lit (the one rule, `lit`):
                // the unshadowed row is that method's.
                let settings = RenderSettings {
                    method,
                    ..RenderSettings::default()
                };
                if sh && !settings.lit(sh) {
                    continue;
                }
                let (vs, ms): (&[MsppVariant], &[u32]) = match method {
                    Method::Mspp => (variants, spps),
                    Method::Floor => (&[MsppVariant::Prefix], spps),
                    _ => (&[MsppVariant::Prefix], &[1]),
                };
                // The light volume's two eyes, side by side (its rays take point samples).
                let eyes: &[LightVolumeEye] = match method {
                    Method::LightVolume => &[LightVolumeEye::Slices, LightVolumeEye::Rays],
                    _ => &[LightVolumeEye::Slices],
                };
                let es: &[ShadowEstimator] =
                    if method == Method::Mspp && sh && !estimators.is_empty() {
                        estimators
                    } else {
                        &[first]
                    };
                for &variant in vs {
                    for &spp in ms {
                        for &estimator in es {
                            for &integration in integrations {
                                for &eye in eyes {
                                    if eye == LightVolumeEye::Rays
                                        && integration == Integration::Preintegrated
                                    {
                                        continue;
                                    }
                                    out.push(BenchConfig {
                                        method,
                                        variant,
                                        shadows: sh,
                                        slices: n,
                                        spp,
                                        estimator,
                                        integration,
                                        eye,
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

/// How many frames and whether to measure accuracy.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    pub frames: u32,
    pub warmup: u32,
    pub accuracy: bool,
    /// Where ground truths are cached (one PNG per scene).
    pub cache_dir: PathBuf,
    /// Time with GPU timestamps (first pass's start to last pass's end) instead of the wall
    /// clock; falls back to the wall clock where the adapter has no timestamps.
    pub gpu_timer: bool,
    /// Sweeps through all configurations the frames are spread over (see [`run`]).
    pub rounds: u32,
    /// What the configurations leave open (empty-space skipping, early termination, ...).
    pub base: RenderSettings,
}

/// The `p`-quantile of sorted samples (nearest rank).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// The ground truth for a scene at the renderer's size, from the disk cache when there.
pub fn cached_truth(
    vol: &Volume,
    tf: &TransferFunction,
    layers: &[crate::model::layers::Layer],
    scene: &Scene,
    width: u32,
    height: u32,
    cache_dir: &Path,
) -> Result<image::RgbImage> {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for v in &vol.values {
        v.to_bits().hash(&mut h);
    }
    // A layer is its spec (file, table or TF, opacity) and where it was placed.
    let layer_key: String = layers
        .iter()
        .map(|l| format!("|{}@{:?}", l.spec, l.world_to_tex.to_cols_array()))
        .collect();
    let key = format!(
        "v{}|{}|{:?}|{:?}|{}|{:?}|{width}x{height}|{:016x}{layer_key}",
        crate::reference::REVISION,
        vol.name,
        vol.dims,
        vol.spacing,
        tf.to_json(),
        scene,
        h.finish()
    );
    let mut h2 = std::collections::hash_map::DefaultHasher::new();
    key.hash(&mut h2);
    let stem = cache_dir.join(format!("truth-{:016x}", h2.finish()));
    let (png, keyfile) = (stem.with_extension("png"), stem.with_extension("key"));
    if std::fs::read_to_string(&keyfile).ok().as_deref() == Some(key.as_str()) {
        if let Ok(img) = image::open(&png) {
            return Ok(img.to_rgb8());
        }
    }
    let fine = crate::reference::Fineness::default();
    let job = crate::reference::Job::default();
    let img = crate::reference::render_layers(
        vol,
        tf,
        layers,
        &scene.check()?,
        (width, height),
        fine,
        &job,
    )
    .expect("nothing cancels it")
    .to_rgb8();
    std::fs::create_dir_all(cache_dir).map_err(|source| Error::Io {
        path: cache_dir.to_path_buf(),
        source,
    })?;
    img.save(&png).map_err(|e| Error::Image {
        path: png.clone(),
        msg: e.to_string(),
    })?;
    std::fs::write(&keyfile, &key).map_err(|source| Error::Io {
        path: keyfile,
        source,
    })?;
    Ok(img)
}

/// Times every configuration with the queue drained after each frame: GPU timestamps (the
/// issue's measure, where the adapter has them) from the first pass's start to the last pass's
/// end, or the wall clock, which also counts encoding and submitting the passes on the CPU. The frames are spread over `rounds` sweeps through all configurations, each sweep
/// starting a configuration with one untimed frame (it may rebuild targets): on a shared, noisy
/// machine, drift then falls on every configuration alike instead of on whichever ran during it.
pub fn run(
    r: &mut Renderer,
    vol: &Volume,
    tf: &TransferFunction,
    scene: &Scene,
    configs: &[BenchConfig],
    opts: &BenchOptions,
    mut progress: impl FnMut(usize, &BenchConfig),
) -> Result<Vec<BenchRow>> {
    let (w, h) = r.size();
    let gpu_timer = r.set_gpu_timing(opts.gpu_timer);
    let rounds = opts.rounds.clamp(1, opts.frames.max(1));
    let frames = opts.frames.max(1);
    let mut times: Vec<Vec<f64>> = vec![Vec::with_capacity(frames as usize); configs.len()];
    let mut stats: Vec<Option<crate::render::FrameStats>> = vec![None; configs.len()];
    // The light volume's frames that build its light, timed apart from those that reuse it.
    let mut builds: Vec<Vec<f64>> = vec![Vec::new(); configs.len()];
    let scene_for = |c: &BenchConfig| Scene {
        shadows: c.shadows,
        ..*scene
    };
    for round in 0..rounds {
        // Frames of this round: an even share, the remainder in the first rounds.
        let share = frames / rounds + u32::from(round < frames % rounds);
        for (i, c) in configs.iter().enumerate() {
            progress(i + round as usize * configs.len(), c);
            let (sc, s) = (scene_for(c), c.settings_over(&opts.base));
            let warm = if round == 0 { opts.warmup.max(1) } else { 1 };
            for _ in 0..warm {
                r.render(&sc, &s)?;
                r.context().wait_idle()?;
            }
            for _ in 0..share {
                let t = Instant::now();
                let st = r.render(&sc, &s)?;
                r.context().wait_idle()?;
                let wall = t.elapsed().as_secs_f64() * 1e3;
                times[i].push(st.gpu_ms.filter(|_| gpu_timer).unwrap_or(wall));
                stats[i] = Some(st);
            }
            if c.method == Method::LightVolume && c.shadows {
                for _ in 0..share {
                    r.forget_light();
                    let t = Instant::now();
                    let st = r.render(&sc, &s)?;
                    r.context().wait_idle()?;
                    let wall = t.elapsed().as_secs_f64() * 1e3;
                    builds[i].push(st.gpu_ms.filter(|_| gpu_timer).unwrap_or(wall));
                }
            }
        }
    }
    r.set_gpu_timing(false);
    // One more frame per configuration, counted (the queries would weigh on the timed frames)
    // and, with --accuracy, held against the ground truth.
    r.set_fragment_counting(true);
    let mut truths: [Option<image::RgbImage>; 2] = [None, None];
    let mut rows = Vec::with_capacity(configs.len());
    for (i, c) in configs.iter().enumerate() {
        let t = &mut times[i];
        t.sort_by(f64::total_cmp);
        let st = stats[i].take().expect("at least one frame");
        let sc = scene_for(c);
        let fragments = r.render(&sc, &c.settings_over(&opts.base))?.fragments;
        let psnr_db = if opts.accuracy && c.method != Method::Floor {
            let k = c.shadows as usize;
            if truths[k].is_none() {
                let layers = r.shared().layers();
                truths[k] = Some(cached_truth(vol, tf, layers, &sc, w, h, &opts.cache_dir)?);
            }
            Some(crate::metrics::psnr(
                &r.read_rgb8()?,
                truths[k].as_ref().unwrap(),
            ))
        } else {
            None
        };
        rows.push(BenchRow {
            estimator: c.estimator,
            integration: c.integration,
            method: c.label().to_string(),
            shadows: c.shadows,
            slices: st.slices,
            spp: c.spp,
            width: w,
            height: h,
            frames: t.len() as u32,
            median_ms: quantile(t, 0.5),
            p10_ms: quantile(t, 0.1),
            p90_ms: quantile(t, 0.9),
            passes: st.passes,
            draw_calls: st.draw_calls,
            gpu_bytes: st.gpu_bytes(),
            psnr_db,
            fragments,
            build_ms: (!builds[i].is_empty()).then(|| {
                builds[i].sort_by(f64::total_cmp);
                quantile(&builds[i], 0.5)
            }),
            light_bytes: st
                .light_volume
                .map(|d| 4 * d.iter().map(|&n| n as u64).product::<u64>()),
        });
    }
    r.set_fragment_counting(false);
    Ok(rows)
}
