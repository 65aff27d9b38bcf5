//! `mspp view`: the viewer's options, checked before a window is asked for, and the scene they
//! give, handed to the desktop's window shell (`crate::shell::desktop`).

use anyhow::Result;
use clap::Args;

use crate::flags::args::{parse_size, Given, MethodArgs, SceneArgs, VolumeArgs};
use crate::flags::setup::Setup;
use crate::shell::desktop::Desktop;

#[derive(Args, Debug, Clone)]
pub struct ViewArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Write a screenshot of the 3D view here after the first frames and exit (for tests).
    #[arg(long)]
    pub screenshot_and_exit: Option<std::path::PathBuf>,
    /// Print each presented frame's interval and render time to stderr (to measure frame rates).
    #[arg(long)]
    pub log_frames: bool,
    /// Window size WxH in logical pixels.
    #[arg(long, default_value = "1180x720")]
    pub window: String,
    /// Slice count to start with: auto, nyquist or a number (the panel changes it).
    #[arg(long, default_value_t = mspp::RenderSettings::default().slices)]
    pub slices: mspp::SliceCount,
    /// Open this session (one the viewer saved, or `mspp render --save-session` wrote): its
    /// volume, TF, camera, light, cut and settings.
    #[arg(long)]
    pub session: Option<std::path::PathBuf>,
    /// What the window shows: 3d (the 3D view alone), quad (3D, axial, coronal, sagittal),
    /// or one slice view large: axial, coronal, sagittal (default: 3d, or the session's).
    #[arg(long)]
    pub layout: Option<String>,
}

impl ViewArgs {
    /// The viewer's defaults, for `mspp` with no subcommand: the embedded volume.
    pub fn parse_from_defaults() -> Self {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            v: ViewArgs,
        }
        <Only as clap::Parser>::parse_from(["mspp"]).v
    }
}

pub fn run(args: &ViewArgs, given: &Given) -> Result<()> {
    // Bad options are refused before a window is asked for.
    if let Some(l) = &args.layout {
        l.parse::<mspp::session::Layout>()?;
    }
    if let Some(p) = &args.session {
        mspp::session::Session::load(p)?;
    }
    let (ww, wh) = parse_size(&args.window)?;
    if ww == 0 || wh == 0 {
        anyhow::bail!("--window {ww}x{wh} must be at least 1x1");
    }
    // The viewer shows a volume as a radiologist expects unless told otherwise.
    let mut va = args.volume.clone();
    va.orient.get_or_insert_with(|| "anatomical".into());
    // The scene as `render` would take it from these flags over the session, drawn with the
    // default method and the view's --slices.
    let mut how = MethodArgs::defaults();
    how.frame.slices = args.slices;
    let mut setup = Setup::resolve(&va, &args.scene, &how, args.session.as_deref(), given)?;
    if let Some(l) = &args.layout {
        setup.view.layout = l.parse()?;
    }
    crate::shell::desktop::run(Desktop {
        setup,
        window: (ww, wh),
        // Framed to fill the view unless a camera was asked for.
        frame: args.session.is_none() && !given.has("camera"),
        log_frames: args.log_frames,
        screenshot_and_exit: args.screenshot_and_exit.clone(),
    })
}
