//! The window's drawing, for the desktop shell (`mspp view`) and the web page's alike: the
//! surface, egui's state and renderer around the app, one UI frame, and its present; and the
//! event handling both share ([`Shared`]: wake-ups, sleeping between frames, window events),
//! around what each shell does its own way ([`Shell`]: opening the window and the device, and
//! what a frame's output means to it).

use std::sync::Arc;

use anyhow::{anyhow, Result};
use mspp::app::App;
use mspp::gpu::GpuContext;
use web_time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::window::{Window, WindowId};

/// The window and what draws into it.
pub struct Running {
    pub window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    pub ctx: GpuContext,
    egui_ctx: egui::Context,
    pub egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    /// Draws the app's 3D pictures straight into the surface.
    blitter: mspp::app::display::Blitter,
    pub app: App,
    /// Frames presented so far.
    pub frames: u64,
    last_present: Option<Instant>,
    /// When egui wants to be drawn again (None: not until an event).
    pub repaint_at: Option<Instant>,
    /// A web page's test hook: the next presented frame, read back (see [`Capture`]).
    #[cfg(target_arch = "wasm32")]
    pub capture: Option<Capture>,
}

/// What gets the window's next frame as an image (the page's `ui_test` hook).
#[cfg(target_arch = "wasm32")]
pub type Capture = Box<dyn FnOnce(Result<image::RgbImage>)>;

impl Running {
    /// The app drawn into `surface`, which `window` shows, on `ctx`'s device.
    pub fn new(
        window: Arc<Window>,
        surface: wgpu::Surface<'static>,
        ctx: GpuContext,
        app: App,
    ) -> Result<Running> {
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
            #[cfg(target_arch = "wasm32")]
            capture: None,
        })
    }

    /// The window's new size (minimised windows report 0x0: the old surface is kept and
    /// nothing is drawn).
    pub fn resized(&mut self, size: winit::dpi::PhysicalSize<u32>) {
        if size.width > 0 && size.height > 0 {
            self.config.width = size.width;
            self.config.height = size.height;
            self.surface.configure(&self.ctx.device, &self.config);
        }
        self.window.request_redraw();
    }
}

/// What differs between the desktop's shell and the page's: how each opens its window and
/// device, what it picks up when woken, and what it does with a frame's output. The event
/// handling they share is [`Shared`]'s.
pub trait Shell {
    /// The window and its app, once started.
    fn running(&mut self) -> Option<&mut Running>;
    /// The loop resumed: open the window (once).
    fn resumed(&mut self, el: &ActiveEventLoop);
    /// The loop was woken (a worker finished; in a page also the device arrived, or files
    /// came): what came is picked up here, before the redraw that shows it.
    fn woken(&mut self) {}
    /// The shell failed and takes no more window events.
    fn failed(&self) -> bool {
        false
    }
    /// The window's close button.
    fn close(&mut self, _el: &ActiveEventLoop) {}
    /// Just before a UI frame.
    fn before_frame(&mut self) {}
    /// Print each presented frame's interval and render time to stderr.
    fn log_frames(&self) -> bool {
        false
    }
    /// After a UI frame (`first`: the window's first): what the app asked of the window, or
    /// why the frame failed.
    fn framed(&mut self, el: &ActiveEventLoop, out: Result<mspp::app::Output>, first: bool);
}

/// A shell as winit's event handler: the wake-ups, the sleep between frames and the window's
/// events, handled once for both shells.
pub struct Shared<S>(pub S);

impl<S: Shell> ApplicationHandler<()> for Shared<S> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        self.0.resumed(el);
    }

    /// Something finished off the UI thread: pick it up and draw again.
    fn user_event(&mut self, _el: &ActiveEventLoop, _e: ()) {
        self.0.woken();
        if let Some(r) = self.0.running() {
            r.window.request_redraw();
        }
    }

    /// Sleeps until the next event, or until egui asked to be drawn again (an animation, a
    /// progress bar, a blinking cursor).
    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        el.set_control_flow(next_wake(self.0.running()));
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if self.0.failed() {
            return;
        }
        let Some(r) = self.0.running() else {
            return;
        };
        let resp = r.egui_state.on_window_event(&r.window, &event);
        match &event {
            WindowEvent::CloseRequested => self.0.close(el),
            WindowEvent::Resized(size) => r.resized(*size),
            WindowEvent::RedrawRequested => self.redraw(el),
            _ => {}
        }
        // egui asks for a repaint after every redraw too; what it really wants next comes from
        // its output's repaint delay (see `about_to_wait`), so a still window draws nothing.
        if resp.repaint && !matches!(event, WindowEvent::RedrawRequested) {
            if let Some(r) = self.0.running() {
                r.window.request_redraw();
            }
        }
    }
}

impl<S: Shell> Shared<S> {
    /// One UI frame, between what the shell does before and after it.
    fn redraw(&mut self, el: &ActiveEventLoop) {
        self.0.before_frame();
        let log = self.0.log_frames();
        let Some(r) = self.0.running() else {
            return;
        };
        let first = r.frames == 0;
        let out = frame(r, log);
        self.0.framed(el, out, first);
    }
}

/// Before the event loop sleeps: a redraw where egui asked for one by now, and when to wake
/// next (at egui's next request, else at the next event).
fn next_wake(r: Option<&mut Running>) -> ControlFlow {
    let Some(r) = r else {
        return ControlFlow::Wait;
    };
    if r.repaint_at.is_some_and(|t| t <= Instant::now()) {
        r.repaint_at = None;
        r.window.request_redraw();
    }
    match r.repaint_at {
        Some(t) => ControlFlow::WaitUntil(t),
        None => ControlFlow::Wait,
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
    let (device, queue) = (&r.ctx.device.clone(), &r.ctx.queue.clone());
    for (id, deltas) in &out.textures_delta.set {
        for delta in deltas {
            r.egui_renderer.update_texture(device, queue, *id, delta);
        }
    }
    let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("egui encoder"),
    });
    let extra = r
        .egui_renderer
        .update_buffers(device, queue, &mut enc, &jobs, &sd);
    draw_ui(r, &mut enc, &view, out.pixels_per_point, &jobs, &sd);
    queue.submit(extra.into_iter().chain([enc.finish()]));
    // A page's test hook reads a frame back: the canvas's own texture cannot be copied from
    // (asked for COPY_SRC, headless Chromium finds no swap buffer for it and loses the
    // device), so that frame is drawn again, on its own, into one that can.
    #[cfg(target_arch = "wasm32")]
    if let Some(then) = r.capture.take() {
        let (texture, view) = mspp::gpu::targets::texture_2d(
            &r.ctx,
            "captured frame",
            [r.config.width, r.config.height],
            r.config.format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("captured frame encoder"),
        });
        draw_ui(r, &mut enc, &view, out.pixels_per_point, &jobs, &sd);
        r.ctx.queue.submit([enc.finish()]);
        capture(&r.ctx, &texture, then);
    }
    r.ctx.queue.present(frame);
    for id in &out.textures_delta.free {
        r.egui_renderer.free_texture(id);
    }
    Ok(())
}

/// One UI frame into `target`: the app's 3D pictures where it laid them out, then egui's paint
/// around and over them.
fn draw_ui(
    r: &mut Running,
    enc: &mut wgpu::CommandEncoder,
    target: &wgpu::TextureView,
    ppp: f32,
    jobs: &[egui::ClippedPrimitive],
    sd: &egui_wgpu::ScreenDescriptor,
) {
    let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("egui pass"),
        color_attachments: &[Some(mspp::gpu::targets::attachment(
            target,
            wgpu::LoadOp::Clear(wgpu::Color::BLACK),
        ))],
        ..Default::default()
    });
    let mut pass = pass.forget_lifetime();
    for (rect, view) in r.app.pictures() {
        let px = [rect.min.x, rect.min.y, rect.width(), rect.height()].map(|v| v * ppp);
        r.blitter.draw(&r.ctx, &mut pass, r.config.format, view, px);
    }
    r.egui_renderer.render(&mut pass, jobs, sd);
}

/// Reads a presented frame back as RGB (the surface may be BGRA).
#[cfg(target_arch = "wasm32")]
fn capture(ctx: &GpuContext, texture: &wgpu::Texture, then: Capture) {
    let (w, h) = (texture.width(), texture.height());
    let bgra = matches!(
        texture.format(),
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    mspp::gpu::readback::read_texture_then(ctx, texture, w, h, move |bytes| {
        then(bytes.map_err(anyhow::Error::from).and_then(|b| {
            let px = b
                .chunks_exact(4)
                .flat_map(|p| {
                    if bgra {
                        [p[2], p[1], p[0]]
                    } else {
                        [p[0], p[1], p[2]]
                    }
                })
                .collect();
            image::RgbImage::from_raw(w, h, px).ok_or_else(|| anyhow!("short frame"))
        }))
    });
}
