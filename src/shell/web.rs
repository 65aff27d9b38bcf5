//! The web page's shell (`scripts/web.sh` builds it): the same viewer app in the page's canvas on
//! WebGPU (a browser with only WebGL2 is told why the page cannot run there). Its scene comes from the page's link, whose
//! parameters are `mspp render`'s options (`?method=mspp&spp=8&camera=30,20,3`, parsed by the
//! same clap arguments). `png=1` renders that frame once and prints it on the console as one
//! line `mspp-png:data:image/png;base64,...`; `frames=N` times N frames and prints
//! `mspp-frame-ms:` with their milliseconds (what the browser tests and docs/results.md read);
//! `ui_test=1` prints the viewer's whole canvas once its frame is complete (`mspp-ui-png:`),
//! drags across the 3D view with the browser's own pointer events (or, with `drop=URL`, drops
//! that file on the page as a person would), and prints it again.
//!
//! Files come as bytes, never paths: a picked, dropped or fetched file (`volume=` and `tf=` may
//! be URLs the page fetches; `volume=` a comma-separated list of a series' files, or a header
//! and its data file) is mounted in memory (`mspp::files`) and opened
//! by the desktop's readers. The page has one thread: nothing here may wait for the GPU, so the
//! device, readbacks, fetches and file reads all finish in the browser's event loop and wake
//! the shell.

use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::Arc;

use anyhow::{anyhow, Context, Result};
use mspp::app::{App, Output, Pick, Platform};
use mspp::gpu::GpuContext;
use mspp::Renderer;
use wasm_bindgen::closure::Closure;
use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy};
use winit::platform::web::{EventLoopExtWebSys, WindowAttributesExtWebSys, WindowExtWebSys};
use winit::window::Window;

use super::link::Link;
use super::window::{Running, Shared, Shell};
use crate::flags::setup::Setup;

/// The id of the page's canvas (`web/index.html`); without one the window makes its own.
const CANVAS_ID: &str = "mspp";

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

/// The device and the canvas's surface, once the browser has given them, and the link's
/// fetched files where they are mounted (by parameter).
type Gpu = (GpuContext, wgpu::Surface<'static>, Vec<(String, PathBuf)>);

struct WebShell {
    link: Link,
    proxy: EventLoopProxy<()>,
    window: Option<Arc<Window>>,
    /// Where the device's future leaves it.
    gpu: Rc<RefCell<Option<Result<Gpu>>>>,
    running: Option<Running>,
    /// The hooks' renderer, kept while its readback is under way.
    hook: Option<Renderer>,
    /// Where `ui_test` is (see [`UiTest`]).
    ui_test: Rc<std::cell::Cell<UiTest>>,
    /// Files picked or dropped, mounted, for the app to open.
    inbox: Rc<RefCell<Vec<PathBuf>>>,
    failed: bool,
}

/// Runs the page: called once by the wasm module's start.
pub fn start() {
    std::panic::set_hook(Box::new(|p| {
        web_sys::console::error_1(&format!("mspp-error: panic: {p}").into());
    }));
    // The loader's worker (web/worker.js) runs this module too, for its decoder alone.
    if web_sys::window().is_none() {
        return;
    }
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
        ui_test: Rc::default(),
        inbox: Rc::default(),
        failed: false,
    };
    el.spawn_app(Shared(shell));
    Ok(())
}

/// Fetches the link's files and mounts them, then asks the browser for an adapter that can draw
/// into `window`'s canvas, and its device.
async fn open_gpu(window: Arc<Window>, fetch: Vec<(String, String)>) -> Result<Gpu> {
    let mut fetched = Vec::new();
    for (key, urls) in fetch {
        // Several files, comma-separated: a series, or a header beside its data file.
        let mut files = Vec::new();
        for url in urls.split(',') {
            let bytes = fetch_bytes(url)
                .await
                .with_context(|| format!("{key}={url}"))?;
            let name = url.rsplit('/').next().unwrap_or(url);
            files.push((
                name.split(['?', '#']).next().unwrap_or(name).to_string(),
                bytes,
            ));
        }
        fetched.push((key, mount(files)));
    }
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
    Ok((ctx, surface, fetched))
}

/// The bytes at `url` (relative to the page).
async fn fetch_bytes(url: &str) -> Result<Vec<u8>> {
    let window = web_sys::window().ok_or_else(|| anyhow!("no window"))?;
    let resp: web_sys::Response = JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(|e| anyhow!("cannot fetch: {e:?}"))?
        .unchecked_into();
    if !resp.ok() {
        return Err(anyhow!("cannot fetch: HTTP {}", resp.status()));
    }
    let buf = resp.array_buffer().map_err(|e| anyhow!("{e:?}"))?;
    let buf = JsFuture::from(buf)
        .await
        .map_err(|e| anyhow!("cannot read the response: {e:?}"))?;
    Ok(js_sys::Uint8Array::new(&buf).to_vec())
}

/// Mounts files the page was given in a folder of their own; the path to open: the one file, a
/// header among several (`.mhd`, `.nhdr`, `.hdr` beside their data), else the folder (a DICOM
/// series).
fn mount(files: Vec<(String, Vec<u8>)>) -> PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let dir = PathBuf::from(format!(
        "/page-files-{}",
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let names: Vec<String> = files.iter().map(|f| f.0.clone()).collect();
    let files = files.into_iter().map(|(n, b)| (n, Arc::from(b))).collect();
    mspp::files::mount(&dir, files);
    let header = names.iter().find(|n| {
        let n = n.to_ascii_lowercase();
        [".mhd", ".nhdr", ".hdr"].iter().any(|e| n.ends_with(e))
    });
    match (names.as_slice(), header) {
        ([one], _) => dir.join(one),
        (_, Some(h)) => dir.join(h),
        _ => dir,
    }
}

/// Reads the files of a picker or a drop, mounts them, and leaves the path to open in `inbox`.
fn take_files(
    list: web_sys::FileList,
    inbox: Rc<RefCell<Vec<PathBuf>>>,
    proxy: EventLoopProxy<()>,
) {
    wasm_bindgen_futures::spawn_local(async move {
        let mut files = Vec::new();
        for i in 0..list.length() {
            let Some(f) = list.get(i) else { continue };
            match JsFuture::from(f.array_buffer()).await {
                Ok(buf) => files.push((f.name(), js_sys::Uint8Array::new(&buf).to_vec())),
                Err(e) => return say_error(&anyhow!("cannot read {}: {e:?}", f.name())),
            }
        }
        if !files.is_empty() {
            inbox.borrow_mut().push(mount(files));
            let _ = proxy.send_event(());
        }
    });
}

/// Shows the browser's file picker (several files, or a folder's).
fn show_picker(kind: Pick, inbox: &Rc<RefCell<Vec<PathBuf>>>, proxy: &EventLoopProxy<()>) {
    let Some(doc) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    let Ok(input) = doc.create_element("input") else {
        return;
    };
    let input: web_sys::HtmlInputElement = input.unchecked_into();
    input.set_type("file");
    input.set_multiple(true);
    if kind == Pick::Folder {
        let _ = input.set_attribute("webkitdirectory", "");
    }
    let (inbox, proxy, el) = (inbox.clone(), proxy.clone(), input.clone());
    let on_change = Closure::<dyn FnMut()>::new(move || {
        if let Some(list) = el.files() {
            take_files(list, inbox.clone(), proxy.clone());
        }
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget();
    // Within the click's user activation (the UI frame right after it).
    input.click();
}

/// Files dropped on the canvas are taken like picked ones.
fn accept_drops(
    canvas: &web_sys::HtmlCanvasElement,
    inbox: &Rc<RefCell<Vec<PathBuf>>>,
    proxy: &EventLoopProxy<()>,
) {
    let over = Closure::<dyn FnMut(web_sys::DragEvent)>::new(|e: web_sys::DragEvent| {
        e.prevent_default();
    });
    let (inbox, proxy) = (inbox.clone(), proxy.clone());
    let drop = Closure::<dyn FnMut(web_sys::DragEvent)>::new(move |e: web_sys::DragEvent| {
        e.prevent_default();
        if let Some(list) = e.data_transfer().and_then(|d| d.files()) {
            take_files(list, inbox.clone(), proxy.clone());
        }
    });
    let _ = canvas.add_event_listener_with_callback("dragover", over.as_ref().unchecked_ref());
    let _ = canvas.add_event_listener_with_callback("drop", drop.as_ref().unchecked_ref());
    over.forget();
    drop.forget();
}

impl WebShell {
    /// Says what failed on the console and on the page itself (over the canvas), once.
    fn fail(&mut self, e: anyhow::Error) {
        say_error(&e);
        self.failed = true;
        let doc = web_sys::window().and_then(|w| w.document());
        if let (Some(doc), Some(body)) = (doc.clone(), doc.and_then(|d| d.body())) {
            if let Ok(p) = doc.create_element("p") {
                let chain: Vec<String> = e.chain().map(|c| c.to_string()).collect();
                p.set_text_content(Some(&format!("mspp: {}", chain.join(": "))));
                let _ = p.set_attribute(
                    "style",
                    "position:fixed;top:1em;left:1em;right:1em;color:#f88;font:16px sans-serif",
                );
                let _ = body.append_child(&p);
            }
        }
    }

    /// The device is there: the hooks render their frames, the page its viewer.
    fn started(&mut self, (ctx, surface, fetched): Gpu) -> Result<()> {
        let mut layer_files = std::collections::HashMap::new();
        for (key, path) in fetched {
            let p = Some(path.display().to_string());
            match key.as_str() {
                "volume" => self.link.args.volume.volume = p,
                "tf" => self.link.args.scene.tf = p,
                k => {
                    let file = k.strip_prefix("layer:").unwrap_or(k);
                    layer_files.insert(file.to_string(), path);
                }
            }
        }
        for l in &mut self.link.args.scene.layer {
            *l = super::link_files::to_fetched(l, &layer_files);
        }
        // Browsers keep their adapter's name to themselves: the backend says which API it is.
        say(&format!(
            "mspp-adapter: {:?}, {} colour attachments, {} bytes per sample, 3D textures to {}",
            ctx.info.backend,
            ctx.caps.max_color_attachments,
            ctx.caps.max_color_attachment_bytes_per_sample,
            ctx.caps.max_texture_3d
        ));
        if ctx.info.backend == wgpu::Backend::Gl {
            // Said once, before any pipeline fails on it.
            return Err(anyhow!(
                "this browser gives WebGL2, not WebGPU: every slicing method reads its light \
                 buffers through a layout with a storage buffer (the soft shadows' blurred \
                 light, blurred by a compute pass), and WebGL2 has neither; open the page in a \
                 browser with WebGPU"
            ));
        }
        ctx.device.set_device_lost_callback(|reason, msg| {
            say(&format!(
                "mspp-error: the GPU device was lost ({reason:?}): {msg}"
            ));
        });
        let mut setup = self.link.setup()?;
        // A volume larger than the adapter's 3D textures is downsampled to fit, and said so.
        let limit = Platform::this_build().fit_limit(ctx.caps.max_texture_3d);
        let fit = mspp::gpu::volume_texture::fitted(setup.vol, limit)?;
        if let Some(note) = fit.note() {
            say(&format!("mspp-note: {note}"));
        }
        setup.vol = fit.volume;
        if self.link.png || self.link.frames > 0 {
            return self.hooks(ctx, setup);
        }
        let window = self.window.clone().expect("the window comes first");
        let init = setup.app_init(ctx.clone(), !self.link.camera, self.proxy.clone());
        let app = App::new(init)?;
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

impl Shell for WebShell {
    fn running(&mut self) -> Option<&mut Running> {
        self.running.as_mut()
    }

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
        if let Some(c) = window.canvas() {
            accept_drops(&c, &self.inbox, &self.proxy);
        }
        let (slot, proxy) = (self.gpu.clone(), self.proxy.clone());
        let fetch = self.link.fetch.clone();
        wasm_bindgen_futures::spawn_local(async move {
            *slot.borrow_mut() = Some(open_gpu(window, fetch).await);
            let _ = proxy.send_event(());
        });
    }

    /// The device arrived, or files were picked or dropped (or a worker finished).
    fn woken(&mut self) {
        let gpu = self.gpu.borrow_mut().take();
        if let Some(g) = gpu {
            if let Err(e) = g.and_then(|g| self.started(g)) {
                self.fail(e);
            }
        }
        if let Some(r) = self.running.as_mut() {
            // Picked or dropped files open as a path typed into the desktop's panel does (or
            // add layers, where the panel says so).
            for path in self.inbox.borrow_mut().drain(..) {
                r.app.take_file(&path, false);
            }
        }
    }

    fn failed(&self) -> bool {
        self.failed
    }

    fn before_frame(&mut self) {
        if let (true, Some(r)) = (self.link.ui_test, self.running.as_mut()) {
            ui_test_step(r, &self.ui_test, self.link.ui_drop.clone());
        }
    }

    /// A picker asked for is shown; a GPU error caught since is the page's failure.
    fn framed(&mut self, _el: &ActiveEventLoop, out: Result<Output>, first: bool) {
        match out {
            Ok(out) => {
                if let Some(kind) = out.pick {
                    show_picker(kind, &self.inbox, &self.proxy);
                }
            }
            Err(e) => return self.fail(e),
        }
        let Some(r) = self.running.as_mut() else {
            return;
        };
        // A page cannot wait for error scopes: what they caught arrives here later.
        if let Some(e) = r.ctx.take_uncaptured().into_iter().next() {
            return self.fail(anyhow!("GPU error: {e}"));
        }
        if first {
            say(&format!("mspp-first-frame-ms: {:.0}", now_ms()));
        }
    }
}

/// The `ui_test` hook's steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum UiTest {
    /// Waiting for the first complete frame.
    #[default]
    First,
    /// Its read back is under way.
    FirstShot,
    /// Dragged (by the first shot's callback); frames after this one count toward the second.
    Dragged,
    /// Waiting for the dragged view's complete frame, drawn after frame `.0`.
    Second(u64),
    SecondShot,
    Done,
}

/// Before a frame: where the viewer's picture is complete (full quality, nothing dragged or
/// loading), the frame about to be drawn is read back and printed; after the first, the view is
/// dragged.
fn ui_test_step(r: &mut Running, state: &Rc<std::cell::Cell<UiTest>>, drop: Option<String>) {
    let settled = r.frames >= 2 && !r.app.refining() && !r.app.interacting() && !r.app.loading();
    let shot = match state.get() {
        UiTest::First if settled => UiTest::FirstShot,
        UiTest::Dragged => {
            state.set(UiTest::Second(r.frames));
            return;
        }
        UiTest::Second(after) if settled && r.frames > after + 2 => UiTest::SecondShot,
        _ => return,
    };
    state.set(shot);
    let (st, canvas) = (state.clone(), r.window.canvas());
    r.capture = Some(Box::new(move |img| {
        match img.and_then(png_url) {
            Ok(url) => say(&format!("mspp-ui-png:{url}")),
            Err(e) => say_error(&e),
        }
        if shot == UiTest::FirstShot {
            match (canvas, drop) {
                (Some(c), Some(url)) => wasm_bindgen_futures::spawn_local(async move {
                    match drop_file(&c, &url).await {
                        Ok(()) => st.set(UiTest::Dragged),
                        Err(e) => say_error(&e),
                    }
                }),
                (Some(c), None) => {
                    drag(&c);
                    st.set(UiTest::Dragged);
                }
                _ => st.set(UiTest::Dragged),
            }
        } else {
            st.set(UiTest::Done);
        }
    }));
    r.window.request_redraw();
}

/// Drops the file at `url` on the canvas, as a person dragging it from their desktop would: a
/// `drop` event carrying it (the page then reads it as it reads any dropped file).
async fn drop_file(canvas: &web_sys::HtmlCanvasElement, url: &str) -> Result<()> {
    let bytes = fetch_bytes(url)
        .await
        .with_context(|| format!("drop={url}"))?;
    let name = url.rsplit('/').next().unwrap_or(url);
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes.as_slice()));
    let file = web_sys::File::new_with_u8_array_sequence(&parts, name)
        .map_err(|e| anyhow!("cannot make a file: {e:?}"))?;
    let dt = web_sys::DataTransfer::new().map_err(|e| anyhow!("{e:?}"))?;
    dt.items()
        .add_with_file(&file)
        .map_err(|e| anyhow!("{e:?}"))?;
    let init = web_sys::DragEventInit::new();
    init.set_bubbles(true);
    init.set_cancelable(true);
    init.set_data_transfer(Some(&dt));
    let e = web_sys::DragEvent::new_with_event_init_dict("drop", &init)
        .map_err(|e| anyhow!("{e:?}"))?;
    let _ = canvas.dispatch_event(&e);
    Ok(())
}

/// A left-button drag 120 pixels across the middle of the canvas's right part (the 3D view),
/// as the browser's pointer events: what a person's mouse sends.
fn drag(canvas: &web_sys::HtmlCanvasElement) {
    let b = canvas.get_bounding_client_rect();
    let (x0, y) = (b.left() + b.width() * 0.62, b.top() + b.height() * 0.5);
    let steps = [
        ("pointerdown", 0.0, 1),
        ("pointermove", 40.0, 1),
        ("pointermove", 80.0, 1),
        ("pointermove", 120.0, 1),
        ("pointerup", 120.0, 0),
    ];
    for (kind, dx, buttons) in steps {
        let init = web_sys::PointerEventInit::new();
        init.set_bubbles(true);
        init.set_client_x((x0 + dx) as i32);
        init.set_client_y(y as i32);
        init.set_button(if kind == "pointermove" { -1 } else { 0 });
        init.set_buttons(buttons);
        init.set_pointer_id(1);
        init.set_pointer_type("mouse");
        init.set_is_primary(true);
        if let Ok(e) = web_sys::PointerEvent::new_with_event_init_dict(kind, &init) {
            let _ = canvas.dispatch_event(&e);
        }
    }
}
