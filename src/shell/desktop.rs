//! The desktop's window shell around the viewer app: it creates the window, the surface and the
//! device, forwards window events to egui, runs the app's UI once a frame and presents it; the app
//! (`mspp::app`) does everything else. Nothing is redrawn while nothing changes.

use std::sync::Arc;

use anyhow::{Context, Result};
use mspp::app::App;
use mspp::app::Output;
use mspp::gpu::GpuContext;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::window::Window;

use super::window::{Running, Shared, Shell};
use crate::flags::setup::Setup;

/// What the window opens on and how it runs.
pub struct Desktop {
    /// The scene to show (the command line's flags over a session's values).
    pub setup: Setup,
    /// Window size in logical pixels, at least 1x1.
    pub window: (u32, u32),
    /// Frame the volume to fill the view (no camera was asked for).
    pub frame: bool,
    /// Print each presented frame's interval and render time to stderr.
    pub log_frames: bool,
    /// Write a screenshot of the 3D view here after the first frames and exit (for tests).
    pub screenshot_and_exit: Option<std::path::PathBuf>,
}

struct DesktopShell {
    /// Taken when the window opens.
    start: Option<Desktop>,
    log_frames: bool,
    screenshot_and_exit: Option<std::path::PathBuf>,
    running: Option<Running>,
    error: Option<anyhow::Error>,
    proxy: EventLoopProxy<()>,
}

/// Opens the window and runs the viewer until it is closed.
pub fn run(d: Desktop) -> Result<()> {
    let event_loop = EventLoop::<()>::with_user_event()
        .build()
        .context("cannot open a window (no display?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut shell = Shared(DesktopShell {
        log_frames: d.log_frames,
        screenshot_and_exit: d.screenshot_and_exit.clone(),
        start: Some(d),
        running: None,
        error: None,
        proxy: event_loop.create_proxy(),
    });
    event_loop.run_app(&mut shell)?;
    match shell.0.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl DesktopShell {
    fn start(&mut self, el: &ActiveEventLoop) -> Result<Running> {
        let Desktop {
            setup,
            window: (ww, wh),
            frame,
            ..
        } = self.start.take().context("the window opened twice")?;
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
        let app = App::new(setup.app_init(ctx.clone(), frame, self.proxy.clone()))?;
        Running::new(window, surface, ctx, app)
    }
}

impl Shell for DesktopShell {
    fn running(&mut self) -> Option<&mut Running> {
        self.running.as_mut()
    }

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

    fn close(&mut self, el: &ActiveEventLoop) {
        el.exit();
    }

    fn log_frames(&self) -> bool {
        self.log_frames
    }

    /// Q or Escape quits, a new volume names the window; `--screenshot-and-exit` writes its
    /// picture after the first frames.
    fn framed(&mut self, el: &ActiveEventLoop, out: Result<Output>, _first: bool) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        match out {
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
        if let (Some(path), true) = (&self.screenshot_and_exit, r.frames >= 3) {
            r.app.screenshot(Some(path.clone()));
            el.exit();
        } else if self.screenshot_and_exit.is_some() {
            r.window.request_redraw();
        }
    }
}
