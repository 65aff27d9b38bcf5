//! The web page's shell (`scripts/web.sh` builds it): the same viewer app in the page's canvas on
//! WebGPU (WebGL2 where the browser has none). Its scene comes from the page's link, whose
//! parameters are `mspp render`'s options (`?method=mspp&spp=8&camera=30,20,3`, parsed by the
//! same clap arguments). `png=1` renders that frame once and prints it on the console as one
//! line `mspp-png:data:image/png;base64,...`; `frames=N` times N frames and prints
//! `mspp-frame-ms:` with their milliseconds (what the browser tests and docs/results.md read).
//! The page has one thread: nothing here may wait for the GPU, so the device, readbacks and
//! fetches all finish in the browser's event loop and wake the shell.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use anyhow::{anyhow, Context, Result};
use mspp::app::{App, AppInit};
use mspp::gpu::GpuContext;
use mspp::Renderer;
use wasm_bindgen::JsCast;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::platform::web::{EventLoopExtWebSys, WindowAttributesExtWebSys};
use winit::window::{Window, WindowId};

use super::args::{Given, MethodArgs, SceneArgs, VolumeArgs};
use super::setup::Setup;
use super::window::{frame, Running};

/// The id of the page's canvas (`web/index.html`); without one the window makes its own.
const CANVAS_ID: &str = "mspp";

/// `mspp render`'s scene options, as the link gives them.
#[derive(clap::Parser, Debug)]
#[command(name = "mspp-web", no_binary_name = true)]
struct LinkArgs {
    #[command(flatten)]
    volume: VolumeArgs,
    #[command(flatten)]
    scene: SceneArgs,
    #[command(flatten)]
    how: MethodArgs,
}

/// What the link asks of the page.
struct Link {
    args: LinkArgs,
    /// Render the link's frame once and print it as a PNG data URL.
    png: bool,
    /// Time this many frames of the link's scene.
    frames: u32,
    /// Whether the link names a camera (else the viewer frames the volume, as `view` does).
    camera: bool,
}

impl Link {
    /// The link's parameters as render's flags: `key=value` is `--key value` (underscores as
    /// dashes; `1`/`true` alone for flags that take no value), `volume=` the volume.
    fn parse(pairs: &[(String, String)]) -> Result<Link> {
        let mut argv = Vec::new();
        let (mut png, mut frames) = (false, 0);
        for (k, v) in pairs {
            match k.as_str() {
                "png" => png = matches!(v.as_str(), "1" | "true" | "on" | ""),
                "frames" => frames = v.parse().with_context(|| format!("frames={v}"))?,
                "volume" => argv.push(v.clone()),
                _ => {
                    let flag = format!("--{}", k.replace('_', "-"));
                    let takes_none = matches!(k.as_str(), "big_endian" | "big-endian" | "hu");
                    argv.push(flag);
                    if !takes_none {
                        argv.push(v.clone());
                    }
                }
            }
        }
        let args = <LinkArgs as clap::Parser>::try_parse_from(argv)
            .map_err(|e| anyhow!("{}", e.to_string().lines().next().unwrap_or("bad link")))?;
        let camera = pairs.iter().any(|(k, _)| k == "camera");
        Ok(Link {
            args,
            png,
            frames,
            camera,
        })
    }

    fn from_location() -> Result<Link> {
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
    fn setup(&self) -> Result<Setup> {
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

/// Says a line on the browser's console (what the tests read).
fn say(line: &str) {
    web_sys::console::log_1(&line.into());
}

fn say_error(e: &anyhow::Error) {
    let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
    web_sys::console::error_1(&format!("mspp-error: {}", chain.join(": ")).into());
}

/// Milliseconds since the page began loading.
fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// The device and the canvas's surface, once the browser has given them.
type Gpu = (GpuContext, wgpu::Surface<'static>);

struct WebShell {
    link: Link,
    proxy: EventLoopProxy<()>,
    window: Option<Arc<Window>>,
    /// Where the device's future leaves it.
    gpu: Rc<RefCell<Option<Result<Gpu>>>>,
    running: Option<Running>,
    /// The hooks' renderer, kept while its readback is under way.
    hook: Option<Renderer>,
    failed: bool,
}

/// Runs the page: called once by the wasm module's start.
pub fn start() {
    std::panic::set_hook(Box::new(|p| {
        web_sys::console::error_1(&format!("mspp-error: panic: {p}").into());
    }));
    if let Err(e) = run() {
        say_error(&e);
    }
}

fn run() -> Result<()> {
    let link = Link::from_location()?;
    let el = EventLoop::<()>::with_user_event().build()?;
    el.set_control_flow(ControlFlow::Wait);
    let shell = WebShell {
        link,
        proxy: el.create_proxy(),
        window: None,
        gpu: Rc::default(),
        running: None,
        hook: None,
        failed: false,
    };
    el.spawn_app(shell);
    Ok(())
}

/// Asks the browser for an adapter that can draw into `window`'s canvas, and its device.
async fn open_gpu(window: Arc<Window>) -> Result<Gpu> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL;
    // WebGPU where the browser has it, else WebGL2.
    let instance = wgpu::util::new_instance_with_webgpu_detection(desc).await;
    let surface = instance.create_surface(window)?;
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            force_fallback_adapter: false,
            apply_limit_buckets: false,
        })
        .await
        .map_err(|_| mspp::Error::NoAdapter)?;
    let ctx = GpuContext::open(instance, adapter).await?;
    Ok((ctx, surface))
}

impl WebShell {
    fn fail(&mut self, e: anyhow::Error) {
        say_error(&e);
        self.failed = true;
    }

    /// The device is there: the hooks render their frames, the page its viewer.
    fn started(&mut self, (ctx, surface): Gpu) -> Result<()> {
        // Browsers keep their adapter's name to themselves: the backend says which API it is.
        say(&format!(
            "mspp-adapter: {:?}, {} colour attachments, {} bytes per sample, 3D textures to {}",
            ctx.info.backend,
            ctx.caps.max_color_attachments,
            ctx.caps.max_color_attachment_bytes_per_sample,
            ctx.caps.max_texture_3d
        ));
        let setup = self.link.setup()?;
        if self.link.png || self.link.frames > 0 {
            return self.hooks(ctx, setup);
        }
        let window = self.window.clone().expect("the window comes first");
        let proxy = self.proxy.clone();
        let frame = !self.link.camera;
        let Setup {
            vol,
            tf,
            scene,
            settings,
            source,
            view,
            ..
        } = setup;
        let app = App::new(AppInit {
            ctx: ctx.clone(),
            volume: vol,
            tf,
            scene,
            settings: settings.unwrap_or_default(),
            source,
            view,
            frame,
            waker: Arc::new(move || {
                let _ = proxy.send_event(());
            }),
        })?;
        let r = Running::new(window, surface, ctx, app)?;
        r.window.request_redraw();
        self.running = Some(r);
        Ok(())
    }

    /// `png=1` and `frames=N`: the link's frame drawn as `mspp render` draws it.
    fn hooks(&mut self, ctx: GpuContext, setup: Setup) -> Result<()> {
        let settings = setup
            .settings
            .ok_or_else(|| anyhow!("the web build has no CPU ground truth (method=reference)"))?;
        settings.check(&ctx.caps)?;
        let (w, h) = setup.size;
        let mut r = Renderer::new(ctx, w, h)?;
        r.set_volume(&setup.vol)?;
        r.set_transfer_function(&setup.tf);
        r.render(&setup.scene, &settings)?;
        if self.link.frames > 0 {
            time_frames(&mut r, &setup.scene, &settings, self.link.frames)?;
        }
        if self.link.png {
            r.read_rgb8_then(
                |img| match img.map_err(anyhow::Error::from).and_then(png_url) {
                    Ok(url) => say(&format!("mspp-png:{url}")),
                    Err(e) => say_error(&e),
                },
            );
        }
        self.hook = Some(r);
        Ok(())
    }
}

/// Queues `n` frames and prints, once the GPU has done them, the time between one frame's end
/// and the next's (the first from when it was queued): the frame time of a steady stream.
fn time_frames(
    r: &mut Renderer,
    scene: &mspp::Scene,
    settings: &mspp::RenderSettings,
    n: u32,
) -> Result<()> {
    // on_submitted_work_done wants what it calls sendable, even in a page.
    let ends: Arc<std::sync::Mutex<Vec<f64>>> = Arc::default();
    let ctx = r.context().clone();
    let t0 = now_ms();
    for _ in 0..n {
        r.render(scene, settings)?;
        let ends = ends.clone();
        ctx.queue
            .on_submitted_work_done(move || ends.lock().unwrap().push(now_ms()));
    }
    ctx.queue.on_submitted_work_done(move || {
        let mut last = t0;
        let ms: Vec<String> = ends
            .lock()
            .unwrap()
            .iter()
            .map(|&t| format!("{:.1}", t - std::mem::replace(&mut last, t)))
            .collect();
        say(&format!("mspp-frame-ms: {}", ms.join(",")));
    });
    Ok(())
}

/// An 8-bit image as a PNG data URL.
fn png_url(img: image::RgbImage) -> Result<String> {
    use base64::Engine;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    ))
}

impl ApplicationHandler<()> for WebShell {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        let canvas = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.get_element_by_id(CANVAS_ID))
            .and_then(|c| c.dyn_into::<web_sys::HtmlCanvasElement>().ok());
        let attrs = Window::default_attributes()
            .with_title("mspp")
            .with_append(canvas.is_none())
            .with_canvas(canvas);
        let window = match el.create_window(attrs) {
            Ok(w) => Arc::new(w),
            Err(e) => return self.fail(e.into()),
        };
        self.window = Some(window.clone());
        let (slot, proxy) = (self.gpu.clone(), self.proxy.clone());
        wasm_bindgen_futures::spawn_local(async move {
            *slot.borrow_mut() = Some(open_gpu(window).await);
            let _ = proxy.send_event(());
        });
    }

    /// The device arrived, or a worker finished: pick it up and draw.
    fn user_event(&mut self, _el: &ActiveEventLoop, _e: ()) {
        let gpu = self.gpu.borrow_mut().take();
        if let Some(g) = gpu {
            if let Err(e) = g.and_then(|g| self.started(g)) {
                self.fail(e);
            }
        }
        if let Some(r) = &self.running {
            r.window.request_redraw();
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        let Some(r) = self.running.as_mut() else {
            el.set_control_flow(ControlFlow::Wait);
            return;
        };
        if r.repaint_due() {
            r.window.request_redraw();
        }
        el.set_control_flow(match r.repaint_at {
            Some(t) => ControlFlow::WaitUntil(t),
            None => ControlFlow::Wait,
        });
    }

    fn window_event(&mut self, _el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if self.failed {
            return;
        }
        let Some(r) = self.running.as_mut() else {
            return;
        };
        let resp = r.egui_state.on_window_event(&r.window, &event);
        match &event {
            WindowEvent::Resized(size) => r.resized(*size),
            WindowEvent::RedrawRequested => {
                let first = r.frames == 0;
                if let Err(e) = frame(r, false) {
                    return self.fail(e);
                }
                if first {
                    say(&format!("mspp-first-frame-ms: {:.0}", now_ms()));
                }
            }
            _ => {}
        }
        if resp.repaint && !matches!(event, WindowEvent::RedrawRequested) {
            r.window.request_redraw();
        }
    }
}
