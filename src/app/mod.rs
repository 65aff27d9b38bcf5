//! The viewer, free of any window, as parts that own their state: the model the panels edit
//! (`choices`), the frame schedule (`schedule`: preview while dragging, refine in pieces when
//! still, show), the GPU views it renders into (`views`), the background jobs (`background`:
//! loader, ground truth, movie recorder), the documents (`documents`: session, screenshot, TF
//! file), the 2D slice views (`slices`), and what the host can do (`platform`). `App` holds
//! them and runs a UI frame across them: the panels (`controls`) and the central view
//! (`central`). A window shell (`mspp view`, the web page) creates the window and surface,
//! forwards its events to egui and calls [`App::ui`] once a frame; the UI tests drive the same
//! type through egui_kittest.

pub mod background;
pub mod browser;
mod central;
mod choices;
mod controls;
mod cut_tool;
pub mod display;
pub mod documents;
mod frame;
pub mod jobs;
mod layer_panel;
mod layer_scalar;
mod pick_3d;
pub mod platform;
pub mod schedule;
mod slice_layers;
pub mod slice_values;
pub mod slices;
pub mod tf_editor;
mod views;
#[cfg(target_arch = "wasm32")]
pub mod worker;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use web_time::Duration;

use crate::error::Result;
use crate::gpu::GpuContext;
use crate::model::scene::{Camera, Light, Scene};
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;
use crate::render::key::PictureKey;
use crate::render::{FrameStats, PendingFrame};
use crate::session::{Session, Source, ViewState};
use crate::volume::formats;
use crate::volume::formats::raw::parse_scivis_name;
use crate::volume::Volume;
use background::Jobs;
use documents::{Documents, Opened};
use jobs::{JobCounts, Recording, Waker};
use schedule::Schedule;
use views::Views;

pub use background::RawForm;
pub use choices::{Compare, Model, PREVIEW_LIGHT};
pub use platform::{Platform, PREVIEW_RENDER};
pub use schedule::{PREVIEW_SCALE, PREVIEW_SLICES, PREVIEW_SLICES_RANGE};

/// How often the UI looks at a running background job (progress bars).
const JOB_TICK: Duration = Duration::from_millis(200);

/// Widget state that is no part of the picture.
#[derive(Default)]
struct Widgets {
    tf_editor: tf_editor::TfEditor,
    browser: Option<browser::Browser>,
    raw_form: Option<RawForm>,
    /// The path typed into the open field.
    open_path: String,
    /// The path typed into the session field.
    session_path: String,
    /// The movie's file, frame count and whether the light turns (else the camera).
    movie_path: String,
    movie_frames: u32,
    movie_light: bool,
    /// A drag on a picture in progress.
    orbit: Option<central::Orbit>,
    /// A drag of one of the cut's handles in progress.
    cut_drag: Option<cut_tool::CutDrag>,
    /// A file picker asked for this frame (see [`Output::pick`]).
    pick: Option<Pick>,
}

/// What the last frames produced, to show.
#[derive(Default)]
struct Shown {
    stats: Option<FrameStats>,
    render_ms: f64,
    /// The second view's stats, when it drew.
    second_stats: Option<FrameStats>,
    compare_psnr: Option<f64>,
    diff: Option<egui::TextureHandle>,
    truth: Option<(PictureKey, image::RgbImage)>,
    truth_image: Option<egui::TextureHandle>,
    truth_psnr: Option<f64>,
    attenuation: Option<egui::TextureHandle>,
}

/// What the window should do after a frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Output {
    pub quit: bool,
    /// A new window title (a new volume).
    pub title: Option<String>,
    /// The person asked to pick files (a web page's shell shows the browser's picker and
    /// hands what was picked back as dropped files; the desktop has its path field).
    pub pick: Option<Pick>,
}

/// What a file picker should offer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pick {
    /// One volume file, or a header and its data file, or a series' files.
    Files,
    /// A folder (a DICOM series).
    Folder,
}

/// How an app starts.
pub struct AppInit {
    pub ctx: GpuContext,
    pub volume: Volume,
    pub tf: TransferFunction,
    pub scene: Scene,
    pub settings: RenderSettings,
    /// Where the volume came from (what a saved session names).
    pub source: Source,
    /// The layout, slice views' window and crosshair.
    pub view: ViewState,
    /// Frame the volume in the first frame (the camera's distance chosen to fill the view).
    pub frame: bool,
    /// Wakes the window from a worker thread.
    pub waker: Waker,
    /// Layers over the volume, read and placed on it (`--layer`).
    pub layers: Vec<crate::model::layers::Layer>,
}

/// The viewer.
pub struct App {
    model: Model,
    volume: Arc<Volume>,
    /// Counts the volumes loaded and the layer edits: a new count, new pictures (the 3D
    /// frame's key and the slice views' hold it).
    generation: u64,
    histogram: Vec<u64>,
    views: Views,
    schedule: Schedule<PendingFrame>,
    jobs: Jobs,
    docs: Documents,
    widgets: Widgets,
    /// The 2D slice views.
    slices: slices::Slices,
    /// The layers over the volume as the panel edits them (the GPU holds their upload).
    layers: layer_panel::LayerPanel,
    /// What the 3D view last said under the pointer.
    pick: pick_3d::Pick3d,
    /// The camera's distance is set to frame the volume at the next frame.
    reframe: bool,
    shown: Shown,
    status: String,
    platform: Platform,
}

impl App {
    /// The viewer of `init`, on the host this build runs on.
    pub fn new(init: AppInit) -> Result<App> {
        let platform = Platform::this_build();
        let volume = Arc::new(init.volume);
        let views = Views::new(init.ctx, volume.clone())?;
        let mut model = Model::new(init.scene, init.settings, init.tf.clone());
        model.set_tf(init.tf, &volume);
        let mut slices = slices::Slices::new(&volume);
        apply_view(&mut slices, &init.view, &volume);
        let mut app = App {
            model,
            histogram: volume.histogram(128),
            volume,
            generation: 1,
            views,
            schedule: Schedule::new(platform.preview_budget),
            jobs: Jobs::new(init.waker),
            docs: Documents::new(init.source),
            widgets: Widgets {
                movie_frames: 60,
                ..Widgets::default()
            },
            slices,
            layers: layer_panel::LayerPanel::default(),
            pick: Default::default(),
            reframe: false,
            shown: Shown::default(),
            status: String::new(),
            platform,
        };
        if init.frame {
            app.go_home();
        }
        if !init.layers.is_empty() {
            app.layers.list = init.layers;
            app.upload_layers();
            app.status = app.layer_status();
        }
        Ok(app)
    }

    /// What the host can do, as the panels read it.
    pub fn platform(&self) -> Platform {
        self.platform
    }

    /// Runs the viewer as on another host (tests: the page's panels on the desktop).
    pub fn set_platform(&mut self, p: Platform) {
        self.platform = p;
        self.schedule = Schedule::new(p.preview_budget);
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn model_mut(&mut self) -> &mut Model {
        &mut self.model
    }

    pub fn volume(&self) -> &Arc<Volume> {
        &self.volume
    }

    /// The status line: what was loaded or saved, or the last error.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// The main view's last frame.
    pub fn stats(&self) -> Option<&FrameStats> {
        self.shown.stats.as_ref()
    }

    /// Wall-clock milliseconds of the main view's last render (queue drained).
    pub fn last_render_ms(&self) -> f64 {
        self.shown.render_ms
    }

    /// Whether the last frame drew the preview (something was being dragged).
    pub fn interacting(&self) -> bool {
        self.schedule.interacting()
    }

    /// The main view's picture as last rendered.
    pub fn picture(&self) -> Result<image::RgbImage> {
        self.views.picture()
    }

    pub fn loading(&self) -> bool {
        self.jobs.loader().is_some()
    }

    /// The form asking for dims, type and spacing is open.
    pub fn asks_for_dims(&self) -> bool {
        self.widgets.raw_form.is_some()
    }

    /// PSNR of the picture against its ground truth, once computed for the current view.
    pub fn truth_psnr(&self) -> Option<f64> {
        self.shown.truth_psnr
    }

    /// The ground truth shown, and what it was computed for.
    pub fn truth(&self) -> Option<&(PictureKey, image::RgbImage)> {
        self.shown.truth.as_ref()
    }

    /// Holds ground-truth jobs before their first pixel, or lets them go (for tests, which then
    /// know a job is running when they change the view, on any machine).
    pub fn hold_truth_jobs(&self, held: bool) {
        self.jobs.truth.hold(held);
    }

    pub fn truth_jobs(&self) -> JobCounts {
        self.jobs.truth.counts()
    }

    /// GPU bytes held: the shared resources once, and each view's own.
    pub fn gpu_bytes(&self) -> (u64, Vec<u64>) {
        self.views
            .bytes(self.model.settings.lit(self.model.scene.shadows))
    }

    /// Opens `path` (a file of any format [`formats::open`] reads, or a DICOM folder): straight
    /// away unless it is a headerless `.raw` whose name does not carry dims and type, which waits
    /// for the dims form. Loading runs on a worker thread; the old volume stays until the new one
    /// is on the GPU.
    pub fn open(&mut self, path: &Path) {
        self.widgets.open_path = path.display().to_string();
        let headerless = matches!(formats::detect(path), Ok(formats::Format::Raw));
        if !headerless || parse_scivis_name(path).is_some() {
            self.widgets.raw_form = None;
            self.start_load(Source::file(path, self.docs.source().orient), None);
        } else {
            self.widgets.raw_form = Some(RawForm {
                path: path.to_path_buf(),
                dims: String::new(),
                dtype: "u8".into(),
                spacing: "1,1,1".into(),
            });
            self.status = format!("{}: give dims, type and spacing", path.display());
        }
    }

    /// Stops waiting for the volume being loaded (a page's worker is stopped); the one shown
    /// stays.
    pub fn cancel_load(&mut self) {
        if self.jobs.cancel_load() {
            self.status = "loading cancelled".into();
        }
    }

    /// Loads `source` on a worker; `session` (if any) is applied once it is there.
    fn start_load(&mut self, source: Source, session: Option<Session>) {
        self.status = self.jobs.start_load(source, session);
    }

    /// Records a turntable of the 3D view as it is now (its size, full quality) to `out` in the
    /// background: a folder of PNGs, a `.gif`, or an `.mp4` through ffmpeg.
    pub fn record_turntable(&mut self, out: &Path, turntable: crate::movie::Turntable) {
        let job = Recording {
            ctx: self.views.renderer.context().clone(),
            volume: self.volume.clone(),
            tf: self.model.tf.clone(),
            layers: self.gpu_layers().to_vec(),
            scene: self.model.scene,
            settings: self.model.settings,
            size: self.views.renderer.size(),
            turntable,
            out: out.to_path_buf(),
        };
        self.status = self.jobs.record(job);
    }

    /// The recording's frames written and its total, while one runs.
    pub fn recording(&self) -> Option<(u32, u32)> {
        self.jobs.recording()
    }

    /// Stops the recording after its current frame.
    pub fn cancel_recording(&self) {
        self.jobs.cancel_recording();
    }

    /// The camera and light back where a volume opens, the volume framed.
    pub fn reset_view(&mut self) {
        self.model.reset_view();
        self.go_home();
    }

    /// The camera to the volume's home direction, where it has one, and framed.
    fn go_home(&mut self) {
        if let Some((az, el)) = self.volume.meta.home {
            let c = &mut self.model.scene.camera;
            (c.azimuth, c.elevation) = (az, el);
            // The light keeps the default's place beside the eye (90 degrees to its right).
            let d = (
                Light::default().azimuth - Camera::default().azimuth,
                Light::default().elevation,
            );
            self.model.scene.light.azimuth = (az + d.0).rem_euclid(360.0);
            self.model.scene.light.elevation = d.1;
        }
        self.reframe = true;
    }

    /// The camera looking from direction (az, el), the volume framed.
    pub fn look_from(&mut self, azimuth: f64, elevation: f64) {
        let c = &mut self.model.scene.camera;
        c.azimuth = azimuth;
        c.elevation = elevation;
        self.reframe = true;
    }

    /// The session of what is shown: the volume's source and content, TF, scene, settings and
    /// the 3D view's size.
    pub fn session(&self) -> Session {
        let (w, h) = self.views.renderer.size();
        let view = ViewState {
            layout: self.slices.layout,
            window: Some([self.slices.window.lo, self.slices.window.hi]),
            crosshair: Some(self.slices.crosshair),
        };
        let layers = self.layers.list.iter().map(|l| l.spec.clone()).collect();
        self.docs
            .session(&self.volume, &self.model, [w, h], (view, layers))
    }

    /// Writes [`App::session`] to `path`; the status line says how it went.
    pub fn save_session(&mut self, path: &Path) {
        self.status = Documents::save_session(&self.session(), path);
    }

    /// Opens a session: at once where it is of the volume shown, else after its volume loads.
    /// A bad file, or a missing or changed volume, leaves everything as it was and says why.
    pub fn open_session(&mut self, path: &Path) {
        match self.docs.open_session(path, &self.volume) {
            Ok(Opened::Here(s)) => {
                let v = self.volume.clone();
                self.status = format!("opened session {}", path.display());
                self.apply_session(&s, &v);
            }
            Ok(Opened::Load(source, s)) => self.start_load(source, Some(s)),
            Err(e) => self.status = format!("error: {e}"),
        }
    }

    fn apply_session(&mut self, s: &Session, vol: &Volume) {
        self.model.scene = s.scene;
        self.model.settings = s.settings;
        self.model.set_tf(s.transfer_function.clone(), vol);
        apply_view(&mut self.slices, &s.view, vol);
        self.session_layers(&s.layers, vol);
    }

    /// Opens the file browser at `dir`.
    pub fn browse(&mut self, dir: &Path) {
        self.widgets.browser = Some(browser::Browser::new(dir));
    }

    /// Saves the 3D view's picture (to `mspp-TIME.png` in the working directory by default); a
    /// full-quality frame being drawn is finished first.
    pub fn screenshot(&mut self, path: Option<PathBuf>) {
        if let Some(mut r) = self.schedule.take_refine() {
            if let Err(e) = self.views.advance(&mut r.frame, u32::MAX) {
                self.status = format!("error: screenshot: {e}");
                return;
            }
        }
        let path = Documents::screenshot_path(path);
        self.status = Documents::save_screenshot(self.picture(), &path);
    }

    /// One frame of the UI: picks up background results, handles keys and dropped files, draws
    /// the panels and the central view (rendering the volume where anything changed).
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Output {
        let ctx = ui.ctx().clone();
        let mut out = Output::default();
        self.poll_jobs(&ctx, &mut out);
        self.poll_layer_upload(&ctx);
        self.input(&ctx, &mut out);
        egui::Panel::left("controls")
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .auto_shrink([false, false])
                    .show(ui, |ui| self.controls(ui));
            });
        // No fill: the pictures are drawn into the window beneath (see `pictures`).
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.central(ui));
        if let Some(a) = &self.shown.attenuation {
            egui::Window::new("attenuation after the last slice (from the light)").show(
                &ctx,
                |ui| {
                    let h = 256.0 * a.size()[1] as f32 / a.size()[0] as f32;
                    ui.add(egui::Image::new((a.id(), egui::vec2(256.0, h))));
                },
            );
        }
        out.pick = self.widgets.pick.take();
        // Progress bars move while work runs; a drag held still still ends in a full frame.
        if self.jobs.busy() {
            ctx.request_repaint_after(JOB_TICK);
        }
        // A drag applied after this frame's render (the view renders before it handles its
        // pointer) is drawn next frame; a drag held still ends in a full-quality frame.
        // (A layout without the 3D view draws no 3D frame: nothing is stale then.)
        let shows_3d = !matches!(self.slices.layout, slices::Layout::One(_));
        let stale = shows_3d && self.schedule.stale(&self.model);
        if stale {
            ctx.request_repaint();
        } else if self.schedule.interacting() {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        out
    }

    /// A loaded volume goes on the GPU; a finished recording or ground truth is said or shown.
    fn poll_jobs(&mut self, ctx: &egui::Context, out: &mut Output) {
        if let Some(loaded) = self.jobs.poll_load() {
            match self.put_on_gpu(loaded.volume) {
                Ok((v, note)) => {
                    self.status = format!("loaded {} {:?}{note}", v.name, v.dims);
                    out.title = Some(format!("mspp — {}", v.name));
                    self.volume_loaded(v, loaded.source, loaded.session);
                }
                Err(e) => self.status = format!("error: {e}"),
            }
        }
        if let Some(status) = self.jobs.poll_recording() {
            self.status = status;
        }
        if let Some(t) = self.jobs.truth.poll() {
            let rgb = image::DynamicImage::ImageRgb8(t.1.clone());
            self.shown.truth_image = Some(display::to_texture(ctx, "ground truth", &rgb, true));
            self.shown.truth = Some(t);
            self.compare_with_truth(ctx);
        }
    }

    /// A loaded volume fitted to the device where the platform fits volumes (and said so), on
    /// the GPU. (A session's volume was checked against what it saw on the loader's thread.)
    fn put_on_gpu(&mut self, v: Result<Volume>) -> Result<(Arc<Volume>, String)> {
        let limit = (self.platform).fit_limit(self.views.renderer.context().caps.max_texture_3d);
        let fit = crate::gpu::volume_texture::fitted(v?, limit)?;
        let note = fit.note().map(|n| format!(" ({n})")).unwrap_or_default();
        let v = Arc::new(fit.volume);
        self.views.set_volume(v.clone())?;
        Ok((v, note))
    }

    /// The volume `v`, on the GPU, is the one shown: read from `source`, with `session` applied
    /// (else framed, with its default TF).
    fn volume_loaded(&mut self, v: Arc<Volume>, source: Source, session: Option<Session>) {
        self.histogram = v.histogram(128);
        self.docs.replaced(source);
        self.slices.reset_for(&v);
        // The GPU dropped them with the old volume (Shared::set_volume): they were placed on it.
        let dropped = std::mem::take(&mut self.layers.list).len();
        if dropped > 0 && session.is_none() {
            self.status +=
                &format!("; its {dropped} layer(s) were dropped (placed on the volume before)");
        }
        match &session {
            Some(s) => self.apply_session(s, &v),
            None => {
                self.volume = v.clone();
                self.go_home();
                let tf = TransferFunction::for_volume(None, &v).expect("presets are valid");
                self.model.set_tf(tf, &v);
            }
        }
        self.volume = v;
        self.generation += 1;
        self.shown.truth = None;
        self.jobs.truth.cancel();
    }

    /// The GPU pictures of the last UI frame and where they go (points): the window draws them
    /// before egui paints the panels and overlays around and over them.
    pub fn pictures(&self) -> Vec<(egui::Rect, &wgpu::TextureView)> {
        self.views.pictures(&self.slices)
    }

    /// The slice views' state (layout, crosshair, window).
    pub fn slices(&self) -> &slices::Slices {
        &self.slices
    }

    pub fn slices_mut(&mut self) -> &mut slices::Slices {
        &mut self.slices
    }

    /// Where the last frame placed slice view k's picture (points), where it is shown.
    pub fn slice_rect(&self, k: usize) -> Option<egui::Rect> {
        self.slices.rects.iter().find(|r| r.1 == k).map(|r| r.0)
    }

    /// Slice view k's picture as shown (read back from the GPU; tests), where it is shown.
    pub fn slice_picture(&self, k: usize) -> Result<Option<image::GrayImage>> {
        let Some(d) = self.slices.display(k) else {
            return Ok(None);
        };
        let ctx = self.views.renderer.context();
        let bytes = crate::gpu::readback::read_texture(ctx, d.texture(), 0, d.size[0], d.size[1])?;
        let grey = bytes.chunks_exact(4).map(|p| p[0]).collect();
        Ok(image::GrayImage::from_raw(d.size[0], d.size[1], grey))
    }

    /// Whether a full-quality frame is still being drawn.
    pub fn refining(&self) -> bool {
        self.schedule.refining()
    }
}

/// A session's layout, window and crosshair onto the slice views (a window or crosshair the
/// session does not hold stays as it was).
fn apply_view(sl: &mut slices::Slices, v: &ViewState, vol: &Volume) {
    sl.layout = v.layout;
    if let Some(w) = v
        .window
        .and_then(|[lo, hi]| crate::volume::orient::Window::new(lo, hi).ok())
    {
        sl.window = w;
    }
    if let Some(c) = v.crosshair {
        sl.set_crosshair(c, vol.dims);
    }
}
