//! `mspp view`: the window shell around the viewer app. It creates the window, the surface and the
//! device, forwards window events to egui, runs the app's UI once a frame and presents it; the app
//! (`mspp::app`) does everything else. Nothing is redrawn while nothing changes.

use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Args;
use mspp::app::App;
use mspp::gpu::GpuContext;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::window::{Window, WindowId};

use super::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use super::setup::Setup;
use super::window::{frame, Running};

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
    #[arg(long, default_value = "auto")]
    pub slices: String,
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

struct Shell {
    args: ViewArgs,
    frame: bool,
    /// Which flags the command line gave (they override a session's values).
    given: Given,
    running: Option<Running>,
    error: Option<anyhow::Error>,
    proxy: EventLoopProxy<()>,
}

pub fn run(args: &ViewArgs, given: &Given) -> Result<()> {
    // Bad options are refused before a window is asked for.
    if let Some(l) = &args.layout {
        l.parse::<mspp::session::Layout>()?;
    }
    args.slices.parse::<mspp::SliceCount>()?;
    if let Some(p) = &args.session {
        mspp::session::Session::load(p)?;
    }
    let event_loop = EventLoop::<()>::with_user_event()
        .build()
        .context("cannot open a window (no display?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut shell = Shell {
        // Framed to fill the view unless a camera was asked for.
        frame: args.session.is_none() && !given.has("camera"),
        given: given.clone(),
        args: args.clone(),
        running: None,
        error: None,
        proxy: event_loop.create_proxy(),
    };
    event_loop.run_app(&mut shell)?;
    match shell.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl Shell {
    fn start(&mut self, el: &ActiveEventLoop) -> Result<Running> {
        // The viewer shows a volume as a radiologist expects unless told otherwise.
        let mut va = self.args.volume.clone();
        va.orient.get_or_insert_with(|| "anatomical".into());
        // The scene as `render` would take it from these flags over the session, drawn with
        // the default method and the view's --slices.
        let how = MethodArgs {
            slices: self.args.slices.clone(),
            ..MethodArgs::defaults()
        };
        let mut setup = Setup::resolve(
            &va,
            &self.args.scene,
            &how,
            self.args.session.as_deref(),
            &self.given,
        )?;
        if let Some(l) = &self.args.layout {
            setup.view.layout = l.parse()?;
        }
        let (ww, wh) = super::args::parse_size(&self.args.window)?;
        if ww == 0 || wh == 0 {
            anyhow::bail!("--window {ww}x{wh} must be at least 1x1");
        }
        let window = Arc::new(
            el.create_window(
                Window::default_attributes()
                    .with_title(format!("mspp — {}", setup.vol.name))
                    .with_inner_size(winit::dpi::LogicalSize::new(ww as f64, wh as f64)),
            )?,
        );
        let instance = GpuContext::instance();
        let surface = instance.create_surface(window.clone())?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            force_fallback_adapter: false,
            apply_limit_buckets: false,
        }))
        .map_err(|_| mspp::Error::NoAdapter)?;
        let ctx = GpuContext::from_adapter(instance, adapter)?;
        let app = App::new(setup.app_init(ctx.clone(), self.frame, self.proxy.clone()))?;
        Running::new(window, surface, ctx, app)
    }
}

impl ApplicationHandler<()> for Shell {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match self.start(el) {
            Ok(r) => {
                r.window.request_redraw();
                self.running = Some(r);
            }
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    /// A worker finished: draw again to pick its result up.
    fn user_event(&mut self, _el: &ActiveEventLoop, _e: ()) {
        if let Some(r) = &self.running {
            r.window.request_redraw();
        }
    }

    /// Sleeps until the next event, or until egui asked to be drawn again (an animation, a
    /// progress bar, a blinking cursor).
    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        el.set_control_flow(super::window::next_wake(self.running.as_mut()));
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let resp = r.egui_state.on_window_event(&r.window, &event);
        match &event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                r.resized(*size);
            }
            WindowEvent::RedrawRequested => {
                match frame(r, self.args.log_frames) {
                    Ok(out) if out.quit => el.exit(),
                    Ok(out) => {
                        if let Some(t) = out.title {
                            r.window.set_title(&t);
                        }
                    }
                    Err(e) => {
                        self.error = Some(e);
                        el.exit();
                    }
                }
                if let (Some(path), true) = (&self.args.screenshot_and_exit, r.frames >= 3) {
                    r.app.screenshot(Some(path.clone()));
                    el.exit();
                } else if self.args.screenshot_and_exit.is_some() {
                    r.window.request_redraw();
                }
            }
            _ => {}
        }
        // egui asks for a repaint after every redraw too; what it really wants next comes from
        // its output's repaint delay (see `about_to_wait`), so a still window draws nothing.
        if resp.repaint && !matches!(event, WindowEvent::RedrawRequested) {
            r.window.request_redraw();
        }
    }
}
