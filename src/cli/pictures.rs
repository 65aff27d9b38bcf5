//! `mspp pictures` (hidden; scripts/same-pictures.sh's): renders a list of scenes, each given as
//! `render`'s own flags, and writes one fingerprint line per picture. Through the command line,
//! not the library's API, a build can be held against another whose modules or renderer differ.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, FromArgMatches};
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::session::Source;
use mspp::{Renderer, TransferFunction, Volume};

use super::render::RenderArgs;
use crate::flags::args::{parse_size, Given};

#[derive(Args, Debug)]
pub struct PicturesArgs {
    /// The scene list: a line per scene, `KEY<TAB>FLAGS` (`render`'s flags without --out, split
    /// at spaces); blank lines and lines starting with `#` are skipped.
    pub scenes: PathBuf,
    /// The fingerprints: a line per scene, `KEY<TAB>hash of the 8-bit image<TAB>hash of the
    /// attenuation image (0 without one)<TAB>passes=N draws=N`.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write each picture here, NNNN.png by its place in the list, and the fingerprints
    /// as keys.txt (what tests/pictures.rs's `compare` reads).
    #[arg(long)]
    pub dir: Option<PathBuf>,
}

/// The hash tests/pictures.rs's `fingerprints` takes (std's DefaultHasher over the slice, its
/// length first): the same numbers, so the test's file and this command's compare.
fn hash(bytes: &[u8]) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

/// One line's flags, read by `render`'s own arguments.
fn parse(flags: &str) -> Result<RenderArgs> {
    // A scene writes no file of its own (the fingerprints go to this command's --out), so
    // render's required --out is not asked of it; given, it is refused below.
    let cmd = <RenderArgs as Args>::augment_args(clap::Command::new("render").no_binary_name(true))
        .mut_arg("out", |a| a.required(false).default_value("-"));
    let m = cmd.try_get_matches_from(flags.split_whitespace())?;
    let given = Given::new(&m);
    for flag in [
        "out",
        "session",
        "save_session",
        "attenuation_out",
        "distributed",
    ] {
        if given.has(flag) {
            bail!("--{} has no place in a scene line", flag.replace('_', "-"));
        }
    }
    Ok(RenderArgs::from_arg_matches(&m)?)
}

/// A renderer of one volume and size, and the TF it was last given.
struct Held {
    vol: usize,
    size: (u32, u32),
    tf: TransferFunction,
    r: Renderer,
}

pub fn run(a: &PicturesArgs) -> Result<()> {
    let list = std::fs::read_to_string(&a.scenes)
        .with_context(|| format!("cannot read {}", a.scenes.display()))?;
    if let Some(d) = &a.dir {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    // The CPU adapter, as tests/pictures.rs takes it: the fingerprints of a base that predates
    // this command come from that test.
    let ctx = GpuContext::headless(AdapterPreference::from_env_or(AdapterPreference::Cpu))?;
    // Each distinct volume read once; a renderer per volume and size, kept for the whole list
    // so each draws its scenes in the list's order, as the test's renderers do.
    let mut vols: Vec<(Source, Volume)> = Vec::new();
    let mut held: Vec<Held> = Vec::new();
    let mut lines = String::new();
    for (n, line) in list.lines().enumerate() {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let at = || format!("{}:{}", a.scenes.display(), n + 1);
        let (key, flags) = line
            .split_once('\t')
            .with_context(|| format!("{}: want KEY<TAB>FLAGS", at()))?;
        let fp = fingerprint(&ctx, &mut vols, &mut held, flags)
            .with_context(|| format!("{}: {key}", at()))?;
        if let Some(d) = &a.dir {
            let p = d.join(format!("{:04}.png", lines.lines().count()));
            super::render::save(&fp.img, &p)?;
        }
        lines.push_str(&format!("{key}\t{}\n", fp.text));
    }
    if let Some(d) = &a.dir {
        write(&d.join("keys.txt"), &lines)?;
    }
    write(&a.out, &lines)
}

fn write(p: &Path, text: &str) -> Result<()> {
    std::fs::write(p, text).with_context(|| format!("cannot write {}", p.display()))
}

/// A scene's picture and its line less the key.
struct Fingerprint {
    img: image::RgbImage,
    text: String,
}

/// Renders the scene of `flags` as `render` would (the same steps as `Setup::resolve` without
/// a session), on a renderer of `held` where one holds its volume at its size.
fn fingerprint(
    ctx: &GpuContext,
    vols: &mut Vec<(Source, Volume)>,
    held: &mut Vec<Held>,
    flags: &str,
) -> Result<Fingerprint> {
    let a = parse(flags)?;
    let source = a.volume.source()?;
    let v = match vols.iter().position(|(s, _)| *s == source) {
        Some(v) => v,
        None => {
            vols.push((source, a.volume.load_quiet()?));
            vols.len() - 1
        }
    };
    let vol = &vols[v].1;
    let Some(settings) = a.how.settings() else {
        bail!("--method reference: the CPU ground truth has no fingerprint here");
    };
    let scene = a.scene.scene(a.how.shadows, vol)?;
    let tf = a.scene.tf(vol)?;
    let size = parse_size(&a.how.size)?;
    settings.check(&ctx.caps)?;
    let k = match held.iter().position(|h| h.vol == v && h.size == size) {
        Some(k) => k,
        None => {
            let mut r = Renderer::new(ctx.clone(), size.0, size.1)?;
            r.set_volume(vol)?;
            r.set_transfer_function(&tf);
            held.push(Held {
                vol: v,
                size,
                tf: tf.clone(),
                r,
            });
            held.len() - 1
        }
    };
    let h = &mut held[k];
    // The TF set again only where a line changes it: the test sets it once per renderer.
    if h.tf != tf {
        h.r.set_transfer_function(&tf);
        h.tf = tf;
    }
    let st = h.r.render(&scene, &settings)?;
    let img = h.r.read_rgb8()?;
    let att =
        h.r.read_attenuation()?
            .map(|a| hash(a.as_raw()))
            .unwrap_or(0);
    let text = format!(
        "{:016x}\t{att:016x}\tpasses={} draws={}",
        hash(img.as_raw()),
        st.passes,
        st.draw_calls
    );
    Ok(Fingerprint { img, text })
}
