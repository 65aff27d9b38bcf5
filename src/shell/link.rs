//! The web page's link: its parameters are `mspp render`'s options (`?method=mspp&spp=8`),
//! parsed by the same clap arguments, beside the page's own hooks (`png`, `frames`, `ui_test`,
//! `drop`) and the files it fetches (see the page's shell, `web`).

use anyhow::{anyhow, Context, Result};
use wasm_bindgen::JsCast;

use crate::flags::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use crate::flags::setup::Setup;

/// `mspp render`'s scene options, as the link gives them.
#[derive(clap::Parser, Debug)]
#[command(name = "mspp-web", no_binary_name = true)]
pub struct LinkArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub how: MethodArgs,
}

/// What the link asks of the page.
pub struct Link {
    pub args: LinkArgs,
    /// Render the link's frame once and print it as a PNG data URL.
    pub png: bool,
    /// Time this many frames of the link's scene.
    pub frames: u32,
    /// Whether the link names a camera (else the viewer frames the volume, as `view` does).
    pub camera: bool,
    /// Print the canvas, drag the view (or drop `ui_drop` on it), print it again.
    pub ui_test: bool,
    pub ui_drop: Option<String>,
    /// `volume=` and `tf=` values that name files to fetch (relative to the page or whole
    /// URLs), by their parameter; `layer:FILE` for each file the layers name.
    pub fetch: Vec<(String, String)>,
}

/// Whether a link's `volume=` or `tf=` names a file to fetch (rather than `synth:NAME` or a
/// preset).
fn to_fetch(key: &str, v: &str) -> bool {
    match key {
        "volume" => !v.starts_with("synth:"),
        "tf" => v.contains('.') || v.contains('/'),
        _ => false,
    }
}

impl Link {
    /// The link's parameters as render's flags: `key=value` is `--key value` (underscores as
    /// dashes; `1`/`true` alone for flags that take no value), `volume=` the volume.
    pub fn parse(pairs: &[(String, String)]) -> Result<Link> {
        let mut argv = Vec::new();
        let (mut png, mut frames, mut ui_test, mut ui_drop) = (false, 0, false, None);
        let yes = |v: &str| matches!(v, "1" | "true" | "on" | "");
        for (k, v) in pairs {
            match k.as_str() {
                "png" => png = yes(v),
                "ui_test" => ui_test = yes(v),
                "drop" => ui_drop = Some(v.clone()),
                "frames" => frames = v.parse().with_context(|| format!("frames={v}"))?,
                "volume" => argv.push(v.clone()),
                _ => {
                    let flag = format!("--{}", k.replace('_', "-"));
                    // Flags that take no value are given by `1` (or `true`, `on`, nothing).
                    match matches!(k.as_str(), "big_endian" | "big-endian" | "hu") {
                        true if yes(v) => argv.push(flag),
                        true => {}
                        false => argv.extend([flag, v.clone()]),
                    }
                }
            }
        }
        let args = <LinkArgs as clap::Parser>::try_parse_from(argv)
            .map_err(|e| anyhow!("{}", e.to_string().lines().next().unwrap_or("bad link")))?;
        let camera = pairs.iter().any(|(k, _)| k == "camera");
        let mut fetch: Vec<(String, String)> = pairs
            .iter()
            .filter(|(k, v)| to_fetch(k, v))
            .cloned()
            .collect();
        // A layer's options hold commas: its files are fetched one by one, not as a series.
        let layers = super::link_files::layer_files(pairs);
        fetch.extend(layers.into_iter().map(|f| (format!("layer:{f}"), f)));
        Ok(Link {
            args,
            png,
            frames,
            camera,
            ui_test,
            ui_drop,
            fetch,
        })
    }

    pub fn from_location() -> Result<Link> {
        let href = web_sys::window()
            .and_then(|w| w.location().href().ok())
            .ok_or_else(|| anyhow!("the page has no location"))?;
        let url = web_sys::Url::new(&href).map_err(|_| anyhow!("bad page address {href}"))?;
        let mut pairs = Vec::new();
        let entries = js_sys::try_iter(&url.search_params())
            .ok()
            .flatten()
            .ok_or_else(|| anyhow!("cannot read the link's parameters"))?;
        for e in entries.flatten() {
            let pair: js_sys::Array = e.unchecked_into();
            pairs.push((
                pair.get(0).as_string().unwrap_or_default(),
                pair.get(1).as_string().unwrap_or_default(),
            ));
        }
        Link::parse(&pairs)
    }

    /// The scene as `mspp render` would draw it from these options.
    pub fn setup(&self) -> Result<Setup> {
        let mut va = self.args.volume.clone();
        // The page shows a volume as a radiologist expects unless told otherwise (as `view`).
        if !self.png && self.frames == 0 {
            va.orient.get_or_insert_with(|| "anatomical".into());
        }
        Setup::resolve(
            &va,
            &self.args.scene,
            &self.args.how,
            None,
            &Given::default(),
        )
    }
}
