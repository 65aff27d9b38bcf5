//! `mspp view`: the winit + egui window around the same `Renderer` the tests drive. The volume renders
//! offscreen (its passes cannot live inside egui's pass), is resolved to a texture, and shown in the
//! central panel; nothing is drawn while nothing changes.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use mspp::app::AppState;
use mspp::gpu::GpuContext;
use mspp::{LightPrecision, Renderer};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use super::args::{SceneArgs, VolumeArgs};

#[derive(Args, Debug, Clone)]
pub struct ViewArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Write a screenshot of the 3D view here after the first frame and exit (for tests).
    #[arg(long)]
    pub screenshot_and_exit: Option<std::path::PathBuf>,
}

const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The offscreen picture egui shows.
struct Display {
    _texture: wgpu::Texture,
    view: wgpu::TextureView,
    id: egui::TextureId,
    size: [u32; 2],
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    app: AppState,
    display: Option<Display>,
    /// Physical pixels the central panel asked for last frame.
    want: [u32; 2],
    frames: u64,
}

struct Viewer {
    args: ViewArgs,
    running: Option<Running>,
    error: Option<anyhow::Error>,
}

pub fn run(args: &ViewArgs) -> Result<()> {
    let event_loop = EventLoop::new().context("cannot open a window (no display?)")?;
    event_loop.set_control_flow(ControlFlow::Wait);
    let mut v = Viewer {
        args: args.clone(),
        running: None,
        error: None,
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
        let window = Arc::new(
            el.create_window(
                Window::default_attributes()
                    .with_title(format!("mspp — {}", vol.name))
                    .with_inner_size(winit::dpi::LogicalSize::new(1100.0, 640.0)),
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
            &vol.name,
            renderer.max_spp(LightPrecision::Auto),
            ctx.adapter_name(),
        );
        app.scene = scene;
        app.tf = tf;
        Ok(Running {
            window,
            surface,
            config,
            renderer,
            egui_ctx,
            egui_state,
            egui_renderer,
            app,
            display: None,
            want: [640, 480],
            frames: 0,
        })
    }
}

impl ApplicationHandler for Viewer {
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
                if let (Some(path), true) = (&self.args.screenshot_and_exit, r.frames >= 2) {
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
        if resp.repaint {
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
        Ok(Err(e)) => format!("screenshot failed: {e}"),
        Err(e) => format!("screenshot failed: {e}"),
    };
}

fn frame(r: &mut Running) -> Result<()> {
    if r.config.width == 0 || r.config.height == 0 || r.window.is_minimized() == Some(true) {
        return Ok(());
    }
    // Draw the volume first at the size egui laid out last frame, so this frame shows it.
    let ppp = r.window.scale_factor() as f32;
    let want = [r.want[0].max(1), r.want[1].max(1)];
    let need_display = r.display.as_ref().map(|d| d.size) != Some(want);
    if need_display {
        r.renderer.resize(want[0], want[1])?;
        let ctx = r.renderer.context().clone();
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer display"),
            size: wgpu::Extent3d {
                width: want[0],
                height: want[1],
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
        let id = match r.display.take() {
            Some(d) => {
                r.egui_renderer.update_egui_texture_from_wgpu_texture(
                    &ctx.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    d.id,
                );
                d.id
            }
            None => r.egui_renderer.register_native_texture(
                &ctx.device,
                &view,
                wgpu::FilterMode::Linear,
            ),
        };
        r.display = Some(Display {
            _texture: texture,
            view,
            id,
            size: want,
        });
        r.app.dirty = true;
    }
    if r.app.tf_dirty {
        r.renderer.set_transfer_function(&r.app.tf);
        r.app.tf_dirty = false;
    }
    if r.app.dirty {
        r.app.dirty = false;
        let t = Instant::now();
        match r.renderer.render(&r.app.scene, &r.app.frame_settings()) {
            Ok(stats) => {
                r.renderer.context().wait_idle()?;
                r.app.last_frame_ms = t.elapsed().as_secs_f64() * 1e3;
                r.app.last_stats = Some(stats);
                let d = r.display.as_ref().unwrap();
                r.renderer.resolve(&d.view, DISPLAY_FORMAT)?;
            }
            Err(e) => r.app.status = format!("error: {e}"),
        }
    }

    let raw = r.egui_state.take_egui_input(&r.window);
    let tex = r.display.as_ref().map(|d| (d.id, d.size));
    let app = &mut r.app;
    let mut want_px = r.want;
    let out = r.egui_ctx.run_ui(raw, |ui| {
        egui::Panel::left("controls").show(ui, |ui| app.controls(ui));
        egui::CentralPanel::default().show(ui, |ui| {
            let avail = ui.available_size();
            want_px = [(avail.x * ppp) as u32, (avail.y * ppp) as u32];
            if let Some((id, size)) = tex {
                let img =
                    egui::Image::new((id, egui::vec2(size[0] as f32 / ppp, size[1] as f32 / ppp)))
                        .sense(egui::Sense::click_and_drag());
                let resp = ui.add(img);
                let d = resp.drag_delta();
                let shift = ui.input(|i| i.modifiers.shift);
                if resp.dragged_by(egui::PointerButton::Secondary) || (shift && resp.dragged()) {
                    app.orbit_light(d.x as f64, d.y as f64);
                } else if resp.dragged_by(egui::PointerButton::Primary) {
                    app.orbit_camera(d.x as f64, d.y as f64);
                }
                let was = app.interacting;
                app.interacting = resp.dragged();
                if was != app.interacting {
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
                if app.interacting {
                    ui.painter().text(
                        resp.rect.left_top() + egui::vec2(8.0, 8.0),
                        egui::Align2::LEFT_TOP,
                        format!(
                            "preview: {} slices while dragging",
                            mspp::app::PREVIEW_SLICES
                        ),
                        egui::FontId::proportional(14.0),
                        egui::Color32::YELLOW,
                    );
                }
            }
        });
    });
    r.want = want_px;
    if r.want != want {
        r.app.dirty = true;
    }
    r.egui_state
        .handle_platform_output(&r.window, out.platform_output);

    let ctx = r.renderer.context().clone();
    let frame = match r.surface.get_current_texture() {
        wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
        _ => {
            // Lost or outdated (e.g. mid-resize): configure again and try next frame.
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
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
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
    r.frames += 1;
    Ok(())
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
