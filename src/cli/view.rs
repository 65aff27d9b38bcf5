//! `mspp view`: the winit + egui window around the same `Renderer` the tests drive. The volume renders
//! offscreen (its passes cannot live inside egui's pass), is resolved to a texture, and shown in the
//! central panel; nothing is redrawn while nothing changes. Loading files and computing the ground
//! truth run on worker threads, so the window never freezes.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use mspp::app::{AppState, Compare, PREVIEW_SCALE};
use mspp::gpu::GpuContext;
use mspp::{LightPrecision, RenderSettings, Renderer, Volume};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::args::{SceneArgs, VolumeArgs};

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

const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// An offscreen picture egui shows.
struct Display {
    _texture: wgpu::Texture,
    view: wgpu::TextureView,
    id: egui::TextureId,
    size: [u32; 2],
}

/// The ground truth being computed for the current view.
struct TruthJob {
    progress: Arc<AtomicUsize>,
    total: usize,
    rx: Receiver<image::RgbImage>,
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    /// Draws the compared method, on the same device.
    second: Option<Renderer>,
    volume: Volume,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    app: AppState,
    display: Option<Display>,
    display2: Option<Display>,
    /// Physical pixels one view may use, as laid out last frame.
    want: [u32; 2],
    frames: u64,
    last_present: Option<Instant>,
    log_frames: bool,
    /// When egui wants to be drawn again (None: not until an event).
    repaint_at: Option<Instant>,
    /// The next progress-bar tick while background work runs.
    tick_at: Option<Instant>,
    loader: Option<Receiver<mspp::Result<Volume>>>,
    /// Bytes read so far and the file's size, while a volume loads.
    load_bytes: Option<(Arc<std::sync::atomic::AtomicU64>, u64)>,
    truth: Option<TruthJob>,
    diff: Option<egui::TextureHandle>,
    /// The ground truth picture itself, once computed.
    truth_image: Option<egui::TextureHandle>,
    attenuation: Option<egui::TextureHandle>,
    proxy: EventLoopProxy<()>,
}

struct Viewer {
    args: ViewArgs,
    running: Option<Running>,
    error: Option<anyhow::Error>,
    proxy: EventLoopProxy<()>,
}

pub fn run(args: &ViewArgs) -> Result<()> {
    let event_loop = EventLoop::<()>::with_user_event()
        .build()
        .context("cannot open a window (no display?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut v = Viewer {
        args: args.clone(),
        running: None,
        error: None,
        proxy: event_loop.create_proxy(),
    };
    event_loop.run_app(&mut v)?;
    match v.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

impl Viewer {
    fn start(&mut self, el: &ActiveEventLoop) -> Result<Running> {
        let vol = self.args.volume.load()?;
        let tf = self.args.scene.tf(&vol)?;
        let scene = self.args.scene.scene(true)?;
        let (ww, wh) = super::args::parse_size(&self.args.window)?;
        if ww == 0 || wh == 0 {
            anyhow::bail!("--window {}x{} must be at least 1x1", ww, wh);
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
        let caps = surface.get_capabilities(&ctx.adapter);
        // egui blends in gamma space and wants a non-sRGB surface; the volume picture is linear
        // unorm as the scene model says (no gamma curve).
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .unwrap_or(caps.formats[0]);
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&ctx.device, &config);
        let mut renderer = Renderer::new(ctx.clone(), 640, 480)?;
        renderer.set_volume(&vol)?;
        renderer.set_gpu_timing(true);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.limits.max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, format, Default::default());
        let mut app = AppState::new(
            &vol,
            renderer.max_spp(LightPrecision::Auto)?,
            ctx.adapter_name(),
        );
        app.scene = scene;
        app.tf = tf;
        Ok(Running {
            window,
            surface,
            config,
            renderer,
            second: None,
            volume: vol,
            egui_ctx,
            egui_state,
            egui_renderer,
            app,
            display: None,
            display2: None,
            want: [640, 480],
            frames: 0,
            last_present: None,
            log_frames: self.args.log_frames,
            repaint_at: None,
            tick_at: None,
            loader: None,
            load_bytes: None,
            truth: None,
            diff: None,
            truth_image: None,
            attenuation: None,
            proxy: self.proxy.clone(),
        })
    }
}

impl ApplicationHandler<()> for Viewer {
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
    /// blinking cursor), or, while the ground truth computes, the next progress-bar tick.
    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        let Some(r) = self.running.as_mut() else {
            el.set_control_flow(ControlFlow::Wait);
            return;
        };
        let now = Instant::now();
        // Background work (loading, the ground truth) moves a progress bar: a tick every 200 ms.
        let busy = r.truth.is_some() || r.loader.is_some();
        if !busy {
            r.tick_at = None;
        } else if r.tick_at.is_none_or(|t| t <= now) {
            r.window.request_redraw();
            r.tick_at = Some(now + Duration::from_millis(200));
        }
        if r.repaint_at.is_some_and(|t| t <= now) {
            r.repaint_at = None;
            r.window.request_redraw();
        }
        let wake = match (r.repaint_at, r.tick_at) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        el.set_control_flow(match wake {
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
                    r.surface.configure(&r.renderer.context().device, &r.config);
                }
                r.window.request_redraw();
            }
            WindowEvent::DroppedFile(path) => {
                r.app.open(&path.to_string_lossy());
                r.window.request_redraw();
            }
            WindowEvent::KeyboardInput { event, .. }
                if event.state == ElementState::Pressed
                    && !r.egui_ctx.egui_wants_keyboard_input() =>
            {
                match &event.logical_key {
                    Key::Character(c) if c.eq_ignore_ascii_case("r") => r.app.reset_view(),
                    Key::Character(c) if c.eq_ignore_ascii_case("s") => screenshot(r, None),
                    Key::Character(c) if c.eq_ignore_ascii_case("q") => el.exit(),
                    Key::Named(NamedKey::Escape) => el.exit(),
                    _ => {}
                }
                r.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = frame(r) {
                    r.app.status = format!("error: {e:#}");
                }
                if let (Some(path), true) = (&self.args.screenshot_and_exit, r.frames >= 3) {
                    screenshot(r, Some(path.clone()));
                    el.exit();
                    return;
                }
                if r.app.dirty || self.args.screenshot_and_exit.is_some() {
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

fn screenshot(r: &mut Running, path: Option<std::path::PathBuf>) {
    let path = path.unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        std::path::PathBuf::from(format!("mspp-{t}.png"))
    });
    r.app.status = match r.renderer.read_rgb8().map(|img| img.save(&path)) {
        Ok(Ok(())) => format!("saved {}", path.display()),
        Ok(Err(e)) => format!("error: screenshot: {e}"),
        Err(e) => format!("error: screenshot: {e}"),
    };
}

/// Makes `slot` a display texture of `size`, registered with egui.
fn ensure_display(
    slot: &mut Option<Display>,
    size: [u32; 2],
    ctx: &GpuContext,
    egui_renderer: &mut egui_wgpu::Renderer,
) -> bool {
    if slot.as_ref().map(|d| d.size) == Some(size) {
        return false;
    }
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("viewer display"),
        size: wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DISPLAY_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let id = match slot.take() {
        Some(d) => {
            egui_renderer.update_egui_texture_from_wgpu_texture(
                &ctx.device,
                &view,
                wgpu::FilterMode::Linear,
                d.id,
            );
            d.id
        }
        None => egui_renderer.register_native_texture(&ctx.device, &view, wgpu::FilterMode::Linear),
    };
    *slot = Some(Display {
        _texture: texture,
        view,
        id,
        size,
    });
    true
}

/// Picks up finished background work: a loaded volume, a ground truth.
fn poll_workers(r: &mut Running) -> Result<()> {
    if let Some((path, opts)) = r.app.load_request.take() {
        let (tx, rx) = channel();
        let proxy = r.proxy.clone();
        let read = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let total = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let counter = read.clone();
        std::thread::spawn(move || {
            let v = mspp::volume::raw::load_raw_with_progress(&path, &opts, Some(&counter));
            let _ = tx.send(v);
            let _ = proxy.send_event(());
        });
        r.loader = Some(rx);
        r.load_bytes = Some((read, total));
    }
    if let Some((read, total)) = &r.load_bytes {
        r.app.load_progress = Some(read.load(Ordering::Relaxed) as f32 / (*total).max(1) as f32);
    }
    if let Some(rx) = &r.loader {
        if let Ok(res) = rx.try_recv() {
            r.loader = None;
            r.load_bytes = None;
            // The old volume stays until the new one is on the GPU.
            let res = res.and_then(|v| r.renderer.set_volume(&v).map(|_| v));
            if let Some(v) = r.app.finish_load(res) {
                if let Some(s) = r.second.as_mut() {
                    s.set_volume(&v)?;
                }
                r.window.set_title(&format!("mspp — {}", v.name));
                r.volume = v;
                r.truth = None;
            }
        }
    }
    if let Some(job) = &r.truth {
        r.app.truth_progress =
            Some(job.progress.load(Ordering::Relaxed) as f32 / job.total.max(1) as f32);
        if let Ok(truth) = job.rx.try_recv() {
            r.truth = None;
            r.app.truth_progress = None;
            let img = r.renderer.read_rgb8()?;
            if img.dimensions() == truth.dimensions() {
                let (p, tex) =
                    difference(&r.egui_ctx, "difference to the ground truth", &img, &truth);
                r.app.truth_psnr = Some(p);
                r.diff = Some(tex);
                let rgb = image::DynamicImage::ImageRgb8(truth);
                r.truth_image = Some(to_texture(&r.egui_ctx, "ground truth", &rgb, true));
            }
        }
    }
    Ok(())
}

/// An image as a texture egui can show; `smooth`: filtered when scaled (pictures), else nearest
/// (differences, whose pixels should stay visible).
fn to_texture(
    ctx: &egui::Context,
    name: &str,
    img: &image::DynamicImage,
    smooth: bool,
) -> egui::TextureHandle {
    let rgba = img.to_rgba8();
    let ci = egui::ColorImage::from_rgba_unmultiplied(
        [rgba.width() as usize, rgba.height() as usize],
        rgba.as_raw(),
    );
    let opts = if smooth {
        egui::TextureOptions::LINEAR
    } else {
        egui::TextureOptions::NEAREST
    };
    ctx.load_texture(name, ci, opts)
}

/// PSNR of two pictures and their difference (x8) as a texture to show.
fn difference(
    ctx: &egui::Context,
    name: &str,
    a: &image::RgbImage,
    b: &image::RgbImage,
) -> (f64, egui::TextureHandle) {
    let d = image::DynamicImage::ImageRgb8(mspp::metrics::diff_image(a, b, 8.0));
    (mspp::metrics::psnr(a, b), to_texture(ctx, name, &d, false))
}

fn start_truth(r: &mut Running) {
    let (w, h) = r.renderer.size();
    let (vol, tf, scene) = (r.volume.clone(), r.app.tf.clone(), r.app.scene);
    let progress = Arc::new(AtomicUsize::new(0));
    let (tx, rx) = channel();
    let p = progress.clone();
    let proxy = r.proxy.clone();
    std::thread::spawn(move || {
        let img =
            mspp::reference::render_with_progress(&vol, &tf, &scene, w, h, Some(&p)).to_rgb8();
        let _ = tx.send(img);
        let _ = proxy.send_event(());
    });
    r.truth = Some(TruthJob {
        progress,
        total: (w * h) as usize,
        rx,
    });
    r.app.truth_progress = Some(0.0);
}

fn frame(r: &mut Running) -> Result<()> {
    if r.config.width == 0 || r.config.height == 0 || r.window.is_minimized() == Some(true) {
        return Ok(());
    }
    poll_workers(r)?;
    if std::mem::take(&mut r.app.screenshot_request) {
        screenshot(r, None);
    }
    // Draw the volume first at the size egui laid out last frame, so this frame shows it.
    let ppp = r.window.scale_factor() as f32;
    let scale = if r.app.interacting {
        PREVIEW_SCALE
    } else {
        1.0
    };
    let want = [
        ((r.want[0] as f64 * scale) as u32).max(1),
        ((r.want[1] as f64 * scale) as u32).max(1),
    ];
    let ctx = r.renderer.context().clone();
    if ensure_display(&mut r.display, want, &ctx, &mut r.egui_renderer) {
        r.renderer.resize(want[0], want[1])?;
        r.app.dirty = true;
    }
    if r.app.tf_dirty {
        r.renderer.set_transfer_function(&r.app.tf);
        if let Some(s) = r.second.as_mut() {
            s.set_transfer_function(&r.app.tf);
        }
        r.app.tf_dirty = false;
    }
    if r.app.dirty {
        r.app.dirty = false;
        r.diff = None;
        r.truth_image = None;
        let t = Instant::now();
        match r.renderer.render(&r.app.scene, &r.app.frame_settings()) {
            Ok(stats) => {
                ctx.wait_idle()?;
                r.app.last_frame_ms = t.elapsed().as_secs_f64() * 1e3;
                r.app.last_stats = Some(stats);
                r.renderer
                    .resolve(&r.display.as_ref().unwrap().view, DISPLAY_FORMAT)?;
            }
            Err(e) => r.app.status = format!("error: {e}"),
        }
        if let Compare::SideBySide(m) = r.app.compare {
            if r.second.is_none() {
                let mut s = Renderer::new(ctx.clone(), want[0], want[1])?;
                s.set_volume(&r.volume)?;
                s.set_transfer_function(&r.app.tf);
                r.second = Some(s);
            }
            let s = r.second.as_mut().unwrap();
            s.resize(want[0], want[1])?;
            ensure_display(&mut r.display2, want, &ctx, &mut r.egui_renderer);
            let settings = RenderSettings {
                method: m,
                ..r.app.frame_settings()
            };
            s.render(&r.app.scene, &settings)?;
            s.resolve(&r.display2.as_ref().unwrap().view, DISPLAY_FORMAT)?;
            r.app.compare_psnr = None;
            if r.app.show_difference && !r.app.interacting {
                let (a, b) = (r.renderer.read_rgb8()?, s.read_rgb8()?);
                let (p, tex) = difference(&r.egui_ctx, "difference of the methods", &a, &b);
                r.app.compare_psnr = Some(p);
                r.diff = Some(tex);
            }
        }
        if r.app.compare == Compare::GroundTruth && !r.app.interacting {
            start_truth(r);
        } else {
            r.truth = None;
            r.app.truth_progress = None;
        }
        r.attenuation = None;
        if r.app.show_attenuation {
            if let Some(att) = r.renderer.read_attenuation()? {
                let gray = image::DynamicImage::ImageLuma8(att);
                r.attenuation = Some(to_texture(&r.egui_ctx, "attenuation", &gray, true));
            }
        }
    }

    let raw = r.egui_state.take_egui_input(&r.window);
    let tex = r.display.as_ref().map(|d| d.id);
    let tex2 = r.display2.as_ref().map(|d| d.id);
    let wire = r.app.show_wireframe.then(|| wireframe(r));
    let (diff, att) = (r.diff.clone(), r.attenuation.clone());
    let truth_image = r.truth_image.clone();
    let app = &mut r.app;
    let mut want_px = r.want;
    let out = r.egui_ctx.run_ui(raw, |ui| {
        egui::Panel::left("controls").show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| app.controls(ui));
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let avail = ui.available_size();
            let side = app.compare != Compare::Off;
            let w = if side { avail.x / 2.0 - 4.0 } else { avail.x };
            want_px = [(w * ppp) as u32, (avail.y * ppp) as u32];
            let size = egui::vec2(w, avail.y);
            ui.horizontal(|ui| {
                if let Some(id) = tex {
                    let resp =
                        ui.add(egui::Image::new((id, size)).sense(egui::Sense::click_and_drag()));
                    interact(ui, app, &resp);
                    light_gizmo(ui, &resp.rect, &app.scene);
                    if let Some(lines) = &wire {
                        let p = ui.painter_at(resp.rect);
                        for (a, b) in lines {
                            let map = |q: [f32; 2]| {
                                resp.rect.min
                                    + egui::vec2(
                                        q[0] * resp.rect.width(),
                                        q[1] * resp.rect.height(),
                                    )
                            };
                            p.line_segment(
                                [map(*a), map(*b)],
                                egui::Stroke::new(1.0, egui::Color32::GREEN),
                            );
                        }
                    }
                    if app.interacting {
                        ui.painter().text(
                            resp.rect.left_top() + egui::vec2(8.0, 8.0),
                            egui::Align2::LEFT_TOP,
                            format!(
                                "preview: {} slices, half size, while dragging",
                                mspp::app::PREVIEW_SLICES
                            ),
                            egui::FontId::proportional(14.0),
                            egui::Color32::YELLOW,
                        );
                    }
                }
                match app.compare {
                    Compare::SideBySide(_) if app.show_difference && diff.is_some() => {
                        ui.add(egui::Image::new((diff.as_ref().unwrap().id(), size)));
                    }
                    Compare::SideBySide(_) => {
                        if let Some(id) = tex2 {
                            let resp = ui.add(
                                egui::Image::new((id, size)).sense(egui::Sense::click_and_drag()),
                            );
                            interact(ui, app, &resp);
                        }
                    }
                    Compare::GroundTruth => {
                        let shown = if app.show_difference {
                            &diff
                        } else {
                            &truth_image
                        };
                        if let Some(d) = shown {
                            ui.add(egui::Image::new((d.id(), size)));
                        } else {
                            ui.label("computing the ground truth…");
                        }
                    }
                    Compare::Off => {}
                }
            });
        });
        if let Some(a) = &att {
            egui::Window::new("attenuation after the last slice (from the light)").show(
                ui.ctx(),
                |ui| {
                    ui.add(egui::Image::new((
                        a.id(),
                        egui::vec2(256.0, 256.0 * a.size()[1] as f32 / a.size()[0] as f32),
                    )));
                },
            );
        }
    });
    r.want = want_px;
    let delay = out
        .viewport_output
        .get(&egui::ViewportId::ROOT)
        .map(|v| v.repaint_delay)
        .unwrap_or(Duration::MAX);
    r.repaint_at = (delay < Duration::from_secs(3600)).then(|| Instant::now() + delay);
    let full = [r.want[0].max(1), r.want[1].max(1)];
    if r.display.as_ref().map(|d| d.size) != Some(want) || (!r.app.interacting && want != full) {
        r.app.dirty = true;
    }
    let mut out = out;
    let platform = std::mem::take(&mut out.platform_output);
    r.egui_state.handle_platform_output(&r.window, platform);
    present(r, out)?;
    r.frames += 1;
    let now = Instant::now();
    if r.log_frames {
        let gap = r
            .last_present
            .map(|t| (now - t).as_secs_f64() * 1e3)
            .unwrap_or(0.0);
        eprintln!(
            "frame {}: {gap:.1} ms since the last, render {:.1} ms{}",
            r.frames,
            r.app.last_frame_ms,
            if r.app.interacting { " (preview)" } else { "" }
        );
    }
    r.last_present = Some(now);
    Ok(())
}

/// Drags orbit the camera (left) or the light (right or shift); wheel zooms; double-click resets.
fn interact(ui: &egui::Ui, app: &mut AppState, resp: &egui::Response) {
    let d = resp.drag_delta();
    let shift = ui.input(|i| i.modifiers.shift);
    if resp.dragged_by(egui::PointerButton::Secondary) || (shift && resp.dragged()) {
        app.orbit_light(d.x as f64, d.y as f64);
    } else if resp.dragged_by(egui::PointerButton::Primary) {
        app.orbit_camera(d.x as f64, d.y as f64);
    }
    if resp.drag_started() {
        app.interacting = true;
    }
    if resp.drag_stopped() {
        app.interacting = false;
        app.dirty = true;
    }
    if resp.double_clicked() {
        app.reset_view();
    }
    if resp.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            app.zoom(scroll as f64 / 50.0);
        }
    }
}

/// A small dial in the view's corner: the arrow points where the light comes from, as seen
/// from the camera; hollow when the light is behind the volume (facing the camera).
fn light_gizmo(ui: &egui::Ui, rect: &egui::Rect, scene: &mspp::Scene) {
    let (f, right, up) = scene.camera.basis();
    let l = scene.light.dir();
    let c = rect.right_bottom() - egui::vec2(40.0, 40.0);
    let p = ui.painter_at(*rect);
    p.circle_stroke(c, 28.0, egui::Stroke::new(1.0, egui::Color32::GRAY));
    let tip = c + 26.0 * egui::vec2(l.dot(right) as f32, -l.dot(up) as f32);
    let colour = egui::Color32::from_rgb(255, 220, 80);
    p.line_segment([c, tip], egui::Stroke::new(2.0, colour));
    if l.dot(f) > 0.0 {
        p.circle_stroke(tip, 5.0, egui::Stroke::new(2.0, colour));
    } else {
        p.circle_filled(tip, 5.0, colour);
    }
    p.text(
        c + egui::vec2(0.0, 32.0),
        egui::Align2::CENTER_TOP,
        "light",
        egui::FontId::proportional(11.0),
        egui::Color32::GRAY,
    );
}

/// The first pass's slice polygons in view coordinates (0..1), for the wireframe overlay.
fn wireframe(r: &Running) -> Vec<([f32; 2], [f32; 2])> {
    let (w, h) = r.renderer.size();
    let m = r.app.last_stats.as_ref().map(|s| s.spp).unwrap_or(1).max(1) as usize;
    let clip = r.app.scene.camera.clip_from_world(w as f64 / h as f64);
    let to = |p: glam::DVec3| {
        let q = clip.project_point3(p);
        [(q.x * 0.5 + 0.5) as f32, (0.5 - q.y * 0.5) as f32]
    };
    let mut out = Vec::new();
    for poly in r.renderer.slice_stack().polygons.iter().take(m) {
        for k in 0..poly.len() {
            out.push((to(poly[k]), to(poly[(k + 1) % poly.len()])));
        }
    }
    out
}

fn present(r: &mut Running, out: egui::FullOutput) -> Result<()> {
    let ctx = r.renderer.context().clone();
    let frame = match r.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
        _ => {
            // Lost or outdated (e.g. mid-resize): configure again and draw next time.
            r.surface.configure(&ctx.device, &r.config);
            r.window.request_redraw();
            return Ok(());
        }
    };
    let view = frame.texture.create_view(&Default::default());
    let jobs = r.egui_ctx.tessellate(out.shapes, out.pixels_per_point);
    let sd = egui_wgpu::ScreenDescriptor {
        size_in_pixels: [r.config.width, r.config.height],
        pixels_per_point: out.pixels_per_point,
    };
    for (id, deltas) in &out.textures_delta.set {
        for delta in deltas {
            r.egui_renderer
                .update_texture(&ctx.device, &ctx.queue, *id, delta);
        }
    }
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("egui encoder"),
        });
    let extra = r
        .egui_renderer
        .update_buffers(&ctx.device, &ctx.queue, &mut enc, &jobs, &sd);
    {
        let pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui pass"),
            color_attachments: &[Some(mspp::gpu::targets::attachment(
                &view,
                wgpu::LoadOp::Clear(wgpu::Color::BLACK),
            ))],
            ..Default::default()
        });
        r.egui_renderer
            .render(&mut pass.forget_lifetime(), &jobs, &sd);
    }
    ctx.queue.submit(extra.into_iter().chain([enc.finish()]));
    ctx.queue.present(frame);
    for id in &out.textures_delta.free {
        r.egui_renderer.free_texture(id);
    }
    Ok(())
}
