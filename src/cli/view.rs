//! `mspp view`: the window shell around the viewer app. It creates the window, the surface and the
//! device, forwards window events to egui, runs the app's UI once a frame and presents it; the app
//! (`mspp::app`) does everything else. Nothing is redrawn while nothing changes.

use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use clap::Args;
use mspp::app::{App, AppInit};
use mspp::gpu::GpuContext;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::window::{Window, WindowId};

use super::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use super::setup::Setup;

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

/// The window and what draws into it.
struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    ctx: GpuContext,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// Draws the app's 3D pictures straight into the surface.
    blitter: mspp::app::display::Blitter,
    app: App,
    frames: u64,
    last_present: Option<Instant>,
    /// When egui wants to be drawn again (None: not until an event).
    repaint_at: Option<Instant>,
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
        let setup = Setup::resolve(
            &va,
            &self.args.scene,
            &how,
            self.args.session.as_deref(),
            &self.given,
        )?;
        let Setup {
            vol,
            tf,
            scene,
            settings,
            source,
            mut view,
            ..
        } = setup;
        let settings = settings.unwrap_or_default();
        if let Some(l) = &self.args.layout {
            view.layout = l.parse()?;
        }
        let (ww, wh) = super::args::parse_size(&self.args.window)?;
        if ww == 0 || wh == 0 {
            anyhow::bail!("--window {ww}x{wh} must be at least 1x1");
        }
        let window = Arc::new(
            el.create_window(
                Window::default_attributes()
                    .with_title(format!("mspp — {}", vol.name))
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
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&ctx.adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| anyhow!("the window's surface cannot be drawn on by this adapter"))?;
        // egui blends in gamma space and wants a non-sRGB surface; the volume picture is linear
        // unorm as the scene model says (no gamma curve).
        let caps = surface.get_capabilities(&ctx.adapter);
        if let Some(f) = caps.formats.iter().copied().find(|f| !f.is_srgb()) {
            config.format = f;
        }
        config.present_mode = wgpu::PresentMode::AutoVsync;
        surface.configure(&ctx.device, &config);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.caps.max_texture_2d as usize),
        );
        let egui_renderer =
            egui_wgpu::Renderer::new(&ctx.device, config.format, Default::default());
        let blitter = mspp::app::display::Blitter::new(&ctx);
        let proxy = self.proxy.clone();
        let app = App::new(AppInit {
            ctx: ctx.clone(),
            volume: vol,
            tf,
            scene,
            settings,
            source,
            view,
            frame: self.frame,
            waker: Arc::new(move || {
                let _ = proxy.send_event(());
            }),
        })?;
        Ok(Running {
            window,
            surface,
            config,
            ctx,
            egui_ctx,
            egui_state,
            egui_renderer,
            blitter,
            app,
            frames: 0,
            last_present: None,
            repaint_at: None,
        })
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
        let Some(r) = self.running.as_mut() else {
            el.set_control_flow(ControlFlow::Wait);
            return;
        };
        if r.repaint_at.is_some_and(|t| t <= Instant::now()) {
            r.repaint_at = None;
            r.window.request_redraw();
        }
        el.set_control_flow(match r.repaint_at {
            Some(t) => ControlFlow::WaitUntil(t),
            None => ControlFlow::Wait,
        });
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let resp = r.egui_state.on_window_event(&r.window, &event);
        match &event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                // Minimised windows report 0x0: keep the old surface and draw nothing.
                if size.width > 0 && size.height > 0 {
                    r.config.width = size.width;
                    r.config.height = size.height;
                    r.surface.configure(&r.ctx.device, &r.config);
                }
                r.window.request_redraw();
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

/// Runs the app's UI and presents it.
fn frame(r: &mut Running, log: bool) -> Result<mspp::app::Output> {
    if r.config.width == 0 || r.config.height == 0 || r.window.is_minimized() == Some(true) {
        return Ok(Default::default());
    }
    let t0 = Instant::now();
    let raw = r.egui_state.take_egui_input(&r.window);
    let mut app_out = Default::default();
    let app = &mut r.app;
    let mut out = r.egui_ctx.run_ui(raw, |ui| app_out = app.ui(ui));
    let ui_ms = t0.elapsed().as_secs_f64() * 1e3;
    let delay = out
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .map(|v| v.repaint_delay)
        .unwrap_or(Duration::MAX);
    r.repaint_at = (delay < Duration::from_secs(3600)).then(|| Instant::now() + delay);
    let platform = std::mem::take(&mut out.platform_output);
    r.egui_state.handle_platform_output(&r.window, platform);
    let t1 = Instant::now();
    present(r, out)?;
    let present_ms = t1.elapsed().as_secs_f64() * 1e3;
    r.frames += 1;
    let now = Instant::now();
    if log {
        let gap = r
            .last_present
            .map(|t| (now - t).as_secs_f64() * 1e3)
            .unwrap_or(0.0);
        eprintln!(
            "frame {}: {gap:.1} ms since the last, render {:.1} ms{}, ui {ui_ms:.1} ms, paint and present {present_ms:.1} ms",
            r.frames,
            r.app.last_render_ms(),
            if r.app.interacting() { " (preview)" } else { "" },
        );
    }
    r.last_present = Some(now);
    Ok(app_out)
}

fn present(r: &mut Running, out: egui::FullOutput) -> Result<()> {
    let frame = match r.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
        _ => {
            // Lost or outdated (e.g. mid-resize): configure again and draw next time.
            r.surface.configure(&r.ctx.device, &r.config);
            r.window.request_redraw();
            return Ok(());
        }
    };
    let view = frame.texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("window surface view"),
        ..Default::default()
    });
    let jobs = r.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
    let sd = egui_wgpu::ScreenDescriptor {
        size_in_pixels: [r.config.width, r.config.height],
        pixels_per_point: out.pixels_per_point,
    };
    let (device, queue) = (&r.ctx.device, &r.ctx.queue);
    let egui_renderer = &mut r.egui_renderer;
    for (id, deltas) in &out.textures_delta.set {
        for delta in deltas {
            egui_renderer.update_texture(device, queue, *id, delta);
        }
    }
    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("egui encoder"),
    });
    let extra = egui_renderer.update_buffers(device, queue, &mut enc, &jobs, &sd);
    {
        let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui pass"),
            color_attachments: &[Some(mspp::gpu::targets::attachment(
                &view,
                wgpu::LoadOp::Clear(wgpu::Color::BLACK),
            ))],
            ..Default::default()
        });
        let mut pass = pass.forget_lifetime();
        // The 3D pictures first, where the app laid them out; egui paints around and over them.
        let ppp = out.pixels_per_point;
        for (rect, view) in r.app.pictures() {
            let px = [rect.min.x, rect.min.y, rect.width(), rect.height()].map(|v| v * ppp);
            r.blitter.draw(&r.ctx, &mut pass, r.config.format, view, px);
        }
        egui_renderer.render(&mut pass, &jobs, &sd);
    }
    queue.submit(extra.into_iter().chain([enc.finish()]));
    queue.present(frame);
    for id in &out.textures_delta.free {
        egui_renderer.free_texture(id);
    }
    Ok(())
}
