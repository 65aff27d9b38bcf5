//! The viewer, free of any window: the model the panels edit, the panels and the central view
//! (compare layouts, light dial, wireframe), the GPU views it renders into, and the background
//! jobs. A window shell (`mspp view`) creates the window and surface, forwards its events to egui
//! and calls [`App::ui`] once a frame; the UI tests drive the same type through egui_kittest.

pub mod browser;
mod central;
mod controls;
mod cut_tool;
pub mod display;
pub mod jobs;
pub mod slices;
pub mod tf_editor;
#[cfg(target_arch = "wasm32")]
pub mod worker;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use web_time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::model::scene::{Camera, Light, Scene};
use crate::model::settings::{LightPrecision, Method, RenderSettings, SliceCount};
use crate::model::transfer::{TransferFunction, PRESETS};
use crate::render::key::PictureKey;
use crate::render::FrameStats;
use crate::render::{PendingFrame, Renderer, View};
use crate::session::{ContentCheck, Orient, Session, Source, ViewState, SESSION_VERSION};
use crate::volume::formats;
use crate::volume::formats::raw::{parse_dims, parse_scivis_name};
use crate::volume::Volume;
use display::{Display, DISPLAY_FORMAT};
use jobs::{JobCounts, Loader, Recorder, Recording, TruthWorker, Waker};

/// Degrees of orbit per pixel dragged.
const ORBIT_PER_PIXEL: f64 = 0.4;
/// Slices drawn while anything is dragged, to begin with: fewer, so the view keeps up; full
/// quality when still. The count then follows [`PREVIEW_RENDER`] within `PREVIEW_SLICES_RANGE`.
pub const PREVIEW_SLICES: u32 = 64;
pub const PREVIEW_SLICES_RANGE: (u32, u32) = (24, 160);
/// What a preview render should take: with egui's paint (about 17 ms at 800x600 on lavapipe)
/// that is about 20 frames a second.
pub const PREVIEW_RENDER: Duration = Duration::from_millis(30);
/// While dragging, the 3D view renders at this fraction of its size and is scaled up.
pub const PREVIEW_SCALE: f64 = 0.5;
/// While dragging, the light buffers' longest side (where it is left to the volume): the light
/// passes then cost about what the half-size eye passes do.
pub const PREVIEW_LIGHT: u32 = 128;
/// The views' size before the first layout says how large the central panel is.
const FIRST_VIEW_SIZE: (u32, u32) = (640, 480);
/// How often the UI looks at a running background job (progress bars).
const JOB_TICK: Duration = Duration::from_millis(200);

/// What the second view shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Compare {
    Off,
    /// Another method side by side, same camera.
    SideBySide(Method),
    /// The CPU ground truth (computed in the background), or the difference to it.
    GroundTruth,
}

/// The user's choices the picture is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub scene: Scene,
    pub settings: RenderSettings,
    pub tf: TransferFunction,
    /// The preset the TF is, or "custom".
    pub tf_preset: String,
    pub compare: Compare,
    /// Compare: show the difference (x8) instead of the second picture.
    pub show_difference: bool,
    pub show_wireframe: bool,
    pub show_attenuation: bool,
    /// The crop box's and planes' outlines and handles in the 3D view.
    pub show_cut: bool,
}

impl Model {
    /// Settings for a frame: with `preview` slices (and a smaller light buffer) while dragging.
    pub fn frame_settings(&self, preview: Option<u32>) -> RenderSettings {
        let mut s = self.settings;
        if let Some(p) = preview {
            s.light_res = Some(s.light_res.map_or(PREVIEW_LIGHT, |r| r.min(PREVIEW_LIGHT)));
            s.slices = match s.slices {
                SliceCount::Fixed(n) => SliceCount::Fixed(n.min(p)),
                SliceCount::Auto | SliceCount::Nyquist => SliceCount::Fixed(p),
            };
        }
        s
    }

    pub fn orbit_camera(&mut self, dx: f64, dy: f64) {
        let c = &mut self.scene.camera;
        c.azimuth = (c.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        c.elevation = (c.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
    }

    pub fn orbit_light(&mut self, dx: f64, dy: f64) {
        let l = &mut self.scene.light;
        l.azimuth = (l.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        l.elevation = (l.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
    }

    pub fn zoom(&mut self, steps: f64) {
        let c = &mut self.scene.camera;
        c.distance = (c.distance * (-steps * 0.1).exp()).clamp(1.0, 20.0);
    }

    pub fn reset_view(&mut self) {
        self.scene.camera = Camera::default();
        self.scene.light = Light::default();
    }

    /// Sets the TF, naming the preset it is on this volume (or "custom").
    fn set_tf(&mut self, tf: TransferFunction, vol: &Volume) {
        self.tf_preset = PRESETS
            .iter()
            .find(|p| TransferFunction::preset_for(p, vol).ok().as_ref() == Some(&tf))
            .unwrap_or(&"custom")
            .to_string();
        self.tf = tf;
    }
}

/// The dims/type/spacing form shown when a `.raw` name does not carry them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawForm {
    /// The file the answers are for.
    pub path: PathBuf,
    pub dims: String,
    pub dtype: String,
    pub spacing: String,
}

impl RawForm {
    /// The form's answers as what to load (placed as `orient` says), checked.
    pub fn source(&self, orient: Orient) -> Result<Source> {
        let bad = || Error::Parse(format!("spacing '{}' must be SX,SY,SZ", self.spacing));
        let spacing: Vec<f64> = self
            .spacing
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad())?;
        let spacing: [f64; 3] = spacing.try_into().map_err(|_| bad())?;
        parse_dims(&self.dims)?;
        self.dtype.parse::<crate::volume::VoxelType>()?;
        Ok(Source {
            dims: Some(self.dims.trim().to_string()),
            dtype: Some(self.dtype.trim().to_string()),
            spacing: Some(spacing),
            ..Source::file(&self.path, orient)
        })
    }
}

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

/// What the views show: the model (every choice their pictures are made of) at the size and
/// preview slice count they are drawn with, of the volume loaded. Equal keys, the same pictures
/// (a picture alone is keyed by [`PictureKey`]).
#[derive(Clone, Debug, PartialEq)]
struct RenderKey {
    model: Model,
    /// The preview's slice count while dragging.
    preview: Option<u32>,
    size: [u32; 2],
    volume: u64,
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

/// A full-quality frame being drawn in pieces.
struct Refine {
    key: RenderKey,
    frame: PendingFrame,
    started: Instant,
    /// When the last piece went to the GPU.
    last_step: Option<Instant>,
}

/// What a UI frame that draws a piece of a full-quality frame should take (piece and paint):
/// about 10 frames a second while a still frame refines, which an input still interrupts at
/// once; smaller pieces would spend more on the UI frames between them than they gain (measured
/// on the head CT at 800x600: 677 ms to the full frame with 50 ms pieces).
const REFINE_FRAME: Duration = Duration::from_millis(100);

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
}

/// The viewer.
pub struct App {
    model: Model,
    volume: Arc<Volume>,
    /// Counts the volumes loaded.
    generation: u64,
    histogram: Vec<u64>,
    renderer: Renderer,
    /// Draws the compared method, on the same shared resources.
    second: Option<View>,
    main_display: Option<Display>,
    side_display: Option<Display>,
    /// Where the last UI frame laid the GPU pictures out (points): main, then side.
    picture_rects: Vec<(egui::Rect, bool)>,
    widgets: Widgets,
    loader: Option<Loader>,
    /// What the loader reads, and the session to apply once it is there.
    loading: Option<(Source, Option<Session>)>,
    /// Where the shown volume came from.
    source: Source,
    /// Its content check, computed once (a SHA-256 over every voxel) when first asked for.
    content: std::cell::OnceCell<ContentCheck>,
    /// The 2D slice views.
    slices: slices::Slices,
    /// The camera's distance is set to frame the volume at the next frame.
    reframe: bool,
    /// A turntable being recorded.
    recorder: Option<Recorder>,
    truth: TruthWorker,
    shown: Shown,
    rendered: Option<RenderKey>,
    refine: Option<Refine>,
    /// Eye slices per piece of a refining frame (adapted to [`REFINE_FRAME`]).
    refine_slices: u32,
    /// Slices of the next preview (adapted to [`PREVIEW_RENDER`]).
    preview_slices: u32,
    interacting: bool,
    status: String,
    max_spp: u32,
    waker: Waker,
}

impl App {
    pub fn new(init: AppInit) -> Result<App> {
        let mut renderer = Renderer::new(init.ctx, FIRST_VIEW_SIZE.0, FIRST_VIEW_SIZE.1)?;
        let volume = Arc::new(init.volume);
        let (shared, _) = renderer.parts();
        shared.set_volume(volume.clone())?;
        renderer.set_gpu_timing(true);
        let max_spp = LightPrecision::Auto.max_spp(&renderer.context().caps)?;
        let mut model = Model {
            scene: init.scene,
            settings: init.settings,
            tf: init.tf.clone(),
            tf_preset: String::new(),
            compare: Compare::Off,
            show_difference: false,
            show_wireframe: false,
            show_attenuation: false,
            show_cut: false,
        };
        model.set_tf(init.tf, &volume);
        let mut slices = slices::Slices::new(&volume);
        apply_view(&mut slices, &init.view, &volume);
        let mut app = App {
            model,
            histogram: volume.histogram(128),
            volume,
            generation: 1,
            renderer,
            second: None,
            main_display: None,
            side_display: None,
            picture_rects: Vec::new(),
            widgets: Widgets {
                movie_frames: 60,
                ..Widgets::default()
            },
            loader: None,
            loading: None,
            source: init.source,
            content: std::cell::OnceCell::new(),
            slices,
            reframe: false,
            recorder: None,
            truth: TruthWorker::new(init.waker.clone()),
            shown: Shown::default(),
            rendered: None,
            refine: None,
            refine_slices: 64,
            preview_slices: PREVIEW_SLICES,
            interacting: false,
            status: String::new(),
            max_spp,
            waker: init.waker,
        };
        if init.frame {
            app.go_home();
        }
        Ok(app)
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
        self.interacting
    }

    /// The main view's picture as last rendered.
    pub fn picture(&self) -> Result<image::RgbImage> {
        self.renderer.read_rgb8()
    }

    pub fn loading(&self) -> bool {
        self.loader.is_some()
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
        self.truth.hold(held);
    }

    pub fn truth_jobs(&self) -> JobCounts {
        self.truth.counts()
    }

    /// GPU bytes held: the shared resources once, and each view's own.
    pub fn gpu_bytes(&self) -> (u64, Vec<u64>) {
        let sum = |v: Vec<(String, u64)>| v.iter().map(|b| b.1).sum::<u64>();
        let shadows = self.model.scene.shadows;
        let views = std::iter::once(self.renderer.view())
            .chain(self.second.as_ref())
            .map(|v| sum(v.bytes(shadows)))
            .collect();
        (sum(self.renderer.shared().bytes()), views)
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
            self.start_load(Source::file(path, self.source.orient), None);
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
        if self.loader.take().is_some() {
            self.loading = None;
            self.status = "loading cancelled".into();
        }
    }

    /// Loads `source` on a worker; `session` (if any) is applied once it is there.
    fn start_load(&mut self, source: Source, session: Option<Session>) {
        if self.loader.is_some() {
            self.status = "a volume is still loading".into();
            return;
        }
        self.status = format!(
            "loading {}…",
            source.path.as_deref().unwrap_or("the embedded volume")
        );
        let check = session.as_ref().and_then(|s| s.content.clone());
        self.loader = Some(Loader::start(source.clone(), check, self.waker.clone()));
        self.loading = Some((source, session));
    }

    /// Records a turntable of the 3D view as it is now (its size, full quality) to `out` in the
    /// background: a folder of PNGs, a `.gif`, or an `.mp4` through ffmpeg.
    pub fn record_turntable(&mut self, out: &Path, turntable: crate::movie::Turntable) {
        if self.recorder.is_some() {
            self.status = "a turntable is still being recorded".into();
            return;
        }
        if let Err(e) = turntable.check() {
            self.status = format!("error: {e}");
            return;
        }
        let job = Recording {
            ctx: self.renderer.context().clone(),
            volume: self.volume.clone(),
            tf: self.model.tf.clone(),
            scene: self.model.scene,
            settings: self.model.settings,
            size: self.renderer.size(),
            turntable,
            out: out.to_path_buf(),
        };
        self.status = format!("recording {}…", out.display());
        self.recorder = Some(Recorder::start(job, self.waker.clone()));
    }

    /// The recording's frames written and its total, while one runs.
    pub fn recording(&self) -> Option<(u32, u32)> {
        self.recorder.as_ref().map(Recorder::progress)
    }

    /// Stops the recording after its current frame.
    pub fn cancel_recording(&self) {
        if let Some(r) = &self.recorder {
            r.cancel();
        }
    }

    /// The shown volume's content check (hashed once per volume).
    fn content(&self) -> &ContentCheck {
        self.content.get_or_init(|| ContentCheck::of(&self.volume))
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
        let (w, h) = self.renderer.size();
        Session {
            mspp_session: SESSION_VERSION,
            volume: self.source.clone(),
            content: Some(self.content().clone()),
            transfer_function: self.model.tf.clone(),
            scene: self.model.scene,
            settings: self.model.settings,
            size: [w, h],
            view: ViewState {
                layout: self.slices.layout,
                window: Some([self.slices.window.lo, self.slices.window.hi]),
                crosshair: Some(self.slices.crosshair),
            },
        }
    }

    /// Writes [`App::session`] to `path`; the status line says how it went.
    pub fn save_session(&mut self, path: &Path) {
        self.status = match self.session().save(path) {
            Ok(()) => format!("saved session {}", path.display()),
            Err(e) => format!("error: {e}"),
        };
    }

    /// Opens a session: at once where it is of the volume shown, else after its volume loads.
    /// A bad file, or a missing or changed volume, leaves everything as it was and says why.
    pub fn open_session(&mut self, path: &Path) {
        let s = match Session::load(path) {
            Ok(s) => s,
            Err(e) => {
                self.status = format!("error: {e}");
                return;
            }
        };
        let source = match s.source_at(path) {
            Ok(source) => source,
            Err(e) => {
                self.status = format!("error: {e}");
                return;
            }
        };
        let same = source == self.source && s.content.as_ref().is_none_or(|c| c == self.content());
        if same {
            let v = self.volume.clone();
            self.apply_session(&s, &v);
            self.status = format!("opened session {}", path.display());
        } else {
            self.start_load(source, Some(s));
        }
    }

    fn apply_session(&mut self, s: &Session, vol: &Volume) {
        self.model.scene = s.scene;
        self.model.settings = s.settings;
        self.model.set_tf(s.transfer_function.clone(), vol);
        apply_view(&mut self.slices, &s.view, vol);
    }

    /// Opens the file browser at `dir`.
    pub fn browse(&mut self, dir: &Path) {
        self.widgets.browser = Some(browser::Browser::new(dir));
    }

    /// Saves the 3D view's picture (to `mspp-TIME.png` in the working directory by default); a
    /// full-quality frame being drawn is finished first.
    pub fn screenshot(&mut self, path: Option<PathBuf>) {
        if let Some(mut r) = self.refine.take() {
            let (shared, view) = self.renderer.parts();
            if let Err(e) = view.advance(shared, &mut r.frame, u32::MAX) {
                self.status = format!("error: screenshot: {e}");
                return;
            }
        }
        let path = path.unwrap_or_else(|| {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0);
            PathBuf::from(format!("mspp-{t}.png"))
        });
        self.status = match self.picture().map(|img| img.save(&path)) {
            Ok(Ok(())) => format!("saved {}", path.display()),
            Ok(Err(e)) => format!("error: screenshot: {e}"),
            Err(e) => format!("error: screenshot: {e}"),
        };
    }

    /// One frame of the UI: picks up background results, handles keys and dropped files, draws
    /// the panels and the central view (rendering the volume where anything changed).
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Output {
        let ctx = ui.ctx().clone();
        let mut out = Output::default();
        self.poll_jobs(&ctx, &mut out);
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
        if self.loader.is_some() || self.truth.busy() || self.recorder.is_some() {
            ctx.request_repaint_after(JOB_TICK);
        }
        // A drag applied after this frame's render (the view renders before it handles its
        // pointer) is drawn next frame; a drag held still ends in a full-quality frame.
        // (A layout without the 3D view draws no 3D frame: nothing is stale then.)
        let shows_3d = !matches!(self.slices.layout, slices::Layout::One(_));
        let stale = shows_3d && self.rendered.as_ref().is_none_or(|k| k.model != self.model);
        if stale {
            ctx.request_repaint();
        } else if self.interacting {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        out
    }

    /// Keys (when no text field has them) and files dropped on the window.
    fn input(&mut self, ctx: &egui::Context, out: &mut Output) {
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        if let Some(p) = dropped.first() {
            self.open(p);
        }
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (r, s, q) = ctx.input(|i| {
            (
                i.key_pressed(egui::Key::R),
                i.key_pressed(egui::Key::S),
                i.key_pressed(egui::Key::Q) || i.key_pressed(egui::Key::Escape),
            )
        });
        if r {
            self.reset_view();
        }
        if s {
            self.screenshot(None);
        }
        out.quit |= q;
    }

    /// A loaded volume goes on the GPU; a finished ground truth is shown.
    fn poll_jobs(&mut self, ctx: &egui::Context, out: &mut Output) {
        if let Some(res) = self.loader.as_ref().and_then(Loader::poll) {
            self.loader = None;
            let (source, session) = self.loading.take().unwrap_or_default();
            // (A session's volume was checked against what it saw on the loader's thread.)
            // In a page, larger than the adapter's 3D textures (a browser's 2048): downsampled
            // by the least factor that fits, and said so, rather than refused. (Not on the
            // desktop: a saved session would name the file without the factor.)
            let limit = match jobs::IN_BROWSER {
                true => self.renderer.context().caps.max_texture_3d,
                false => u32::MAX,
            };
            let mut note = String::new();
            let res = res
                .and_then(|v| {
                    let dims = v.dims;
                    let (v, n) = crate::gpu::volume_texture::fitted(v, limit)?;
                    if n > 1 {
                        note = format!(
                            " (downsampled {n}x from {dims:?} to fit the adapter's 3D \
                             textures of {limit})"
                        );
                    }
                    Ok(v)
                })
                .and_then(|v| {
                    let v = Arc::new(v);
                    let (shared, _) = self.renderer.parts();
                    shared.set_volume(v.clone()).map(|_| v)
                });
            match res {
                Ok(v) => {
                    self.status = format!("loaded {} {:?}{note}", v.name, v.dims);
                    self.histogram = v.histogram(128);
                    self.source = source;
                    self.content = std::cell::OnceCell::new();
                    self.slices.reset_for(&v);
                    if session.is_none() {
                        self.volume = v.clone();
                        self.go_home();
                    }
                    match &session {
                        Some(s) => self.apply_session(s, &v),
                        None => self.model.set_tf(
                            TransferFunction::for_volume(None, &v).expect("presets are valid"),
                            &v,
                        ),
                    }
                    out.title = Some(format!("mspp — {}", v.name));
                    self.volume = v;
                    self.generation += 1;
                    self.shown.truth = None;
                    self.truth.cancel();
                }
                Err(e) => self.status = format!("error: {e}"),
            }
        }
        if let Some(res) = self.recorder.as_ref().and_then(Recorder::poll) {
            let r = self.recorder.take().expect("polled above");
            let (_, total) = r.progress();
            self.status = match res {
                Ok(n) if n < total => {
                    format!("cancelled after {n} of {total} frames: {}", r.out.display())
                }
                Ok(n) => format!("wrote {n} frames to {}", r.out.display()),
                Err(e) => format!("error: {e}"),
            };
        }
        if let Some(t) = self.truth.poll() {
            let rgb = image::DynamicImage::ImageRgb8(t.1.clone());
            self.shown.truth_image = Some(display::to_texture(ctx, "ground truth", &rgb, true));
            self.shown.truth = Some(t);
            self.compare_with_truth(ctx);
        }
    }

    /// The ground truth's key for a full-quality frame of `size` now.
    fn truth_key(&self, size: [u32; 2]) -> PictureKey {
        PictureKey {
            volume: self.generation,
            tf: self.model.tf.clone(),
            scene: self.model.scene,
            settings: None,
            size,
        }
    }

    /// The difference between the picture and its ground truth, where both are of this view.
    fn compare_with_truth(&mut self, ctx: &egui::Context) {
        self.shown.truth_psnr = None;
        let Some((key, truth)) = &self.shown.truth else {
            return;
        };
        let size = [truth.width(), truth.height()];
        // A frame still being drawn has no picture to compare yet (it compares once shown).
        if self.refine.is_some()
            || self.interacting
            || *key != self.truth_key(size)
            || self.renderer.size() != (size[0], size[1])
        {
            return;
        }
        match self.picture() {
            Ok(img) => {
                let (p, tex) =
                    display::difference(ctx, "difference to the ground truth", &img, truth);
                self.shown.truth_psnr = Some(p);
                self.shown.diff = Some(tex);
            }
            Err(e) => self.status = format!("error: {e}"),
        }
    }

    /// Renders the views at `full` pixels unless the last frame is still what the model asks
    /// for: while something is dragged, a preview at half size and fewer slices, at once; when
    /// still, the full-quality frame in pieces over the next UI frames (the picture on show stays
    /// until it is complete, and a new input drops it), so the UI never waits on a whole frame.
    fn render(&mut self, ctx: &egui::Context, full: [u32; 2]) -> Result<()> {
        let scale = if self.interacting { PREVIEW_SCALE } else { 1.0 };
        let size = full.map(|x| ((x as f64 * scale) as u32).max(1));
        let preview = self.interacting.then_some(self.preview_slices);
        let key = RenderKey {
            model: self.model.clone(),
            preview,
            size,
            volume: self.generation,
        };
        // While dragging, a frame is as good as the last preview if only the count changed.
        let same = |k: &RenderKey| {
            k == &key
                || (preview.is_some()
                    && k.preview.is_some()
                    && RenderKey {
                        preview,
                        ..k.clone()
                    } == key)
        };
        if self.rendered.as_ref().is_some_and(same) {
            return Ok(());
        }
        if self.refine.as_ref().is_some_and(|r| r.key == key) {
            return self.refine_step(ctx);
        }
        self.refine = None;
        self.renderer.resize(size[0], size[1])?;
        if self.renderer.shared().transfer_function() != &self.model.tf {
            self.renderer.set_transfer_function(&self.model.tf);
        }
        let settings = self.model.frame_settings(key.preview);
        let scene = self.model.scene;
        let t = Instant::now();
        if let Some(n) = key.preview {
            let stats = self.renderer.render(&scene, &settings)?;
            self.renderer.context().wait_idle()?;
            let took = t.elapsed();
            self.shown.render_ms = took.as_secs_f64() * 1e3;
            // The next preview's slices, for about PREVIEW_RENDER a frame.
            let want = n as f64 * PREVIEW_RENDER.as_secs_f64() / took.as_secs_f64().max(1e-3);
            let (lo, hi) = PREVIEW_SLICES_RANGE;
            self.preview_slices = (want.round() as u32).clamp(lo, hi);
            return self.show(ctx, key, stats);
        }
        let (shared, view) = self.renderer.parts();
        let frame = view.begin(shared, &scene, &settings)?;
        self.refine = Some(Refine {
            key,
            frame,
            started: t,
            last_step: None,
        });
        self.refine_step(ctx)
    }

    /// The next piece of the full-quality frame; shows it once complete. The pieces grow or
    /// shrink so a UI frame (piece and paint) takes about [`REFINE_FRAME`].
    fn refine_step(&mut self, ctx: &egui::Context) -> Result<()> {
        let r = self.refine.as_mut().expect("a frame being refined");
        let now = Instant::now();
        if let Some(last) = r.last_step {
            let took = now - last;
            self.refine_slices = if took > REFINE_FRAME * 3 / 2 {
                (self.refine_slices * 3 / 4).max(8)
            } else if took < REFINE_FRAME * 2 / 3 {
                (self.refine_slices * 4 / 3).min(1024)
            } else {
                self.refine_slices
            };
        }
        r.last_step = Some(now);
        let (shared, view) = self.renderer.parts();
        match view.advance(shared, &mut r.frame, self.refine_slices)? {
            None => {
                ctx.request_repaint();
                Ok(())
            }
            Some(stats) => {
                let r = self.refine.take().expect("checked above");
                self.shown.render_ms = r.started.elapsed().as_secs_f64() * 1e3;
                self.show(ctx, r.key, stats)
            }
        }
    }

    /// A complete frame: on screen, and what is compared with it.
    fn show(&mut self, ctx: &egui::Context, key: RenderKey, stats: FrameStats) -> Result<()> {
        let size = key.size;
        let settings = key.model.frame_settings(key.preview);
        let scene = key.model.scene;
        self.rendered = Some(key);
        // The side panel, drawn before this, shows the new frame's stats on the next pass.
        ctx.request_repaint();
        self.shown.stats = Some(stats);
        let gpu = self.renderer.context().clone();
        Display::ensure(&mut self.main_display, size, &gpu);
        let main = self.main_display.as_ref().expect("made above");
        self.renderer.resolve(&main.view, DISPLAY_FORMAT)?;
        self.shown.diff = None;
        self.shown.compare_psnr = None;
        self.shown.second_stats = None;
        match self.model.compare {
            Compare::SideBySide(method) => {
                Display::ensure(&mut self.side_display, size, &gpu);
                let (shared, view) = self.renderer.parts();
                let second = match &mut self.second {
                    Some(v) => v,
                    None => self.second.insert(View::new(shared, size[0], size[1])?),
                };
                second.resize(shared, size[0], size[1])?;
                let s = RenderSettings { method, ..settings };
                self.shown.second_stats = Some(second.render(shared, &scene, &s)?);
                let side = self.side_display.as_ref().expect("made above");
                second.resolve(shared, &side.view, DISPLAY_FORMAT)?;
                if self.model.show_difference && !self.interacting {
                    let (a, b) = (view.read_rgb8(shared)?, second.read_rgb8(shared)?);
                    let (p, tex) = display::difference(ctx, "difference of the methods", &a, &b);
                    self.shown.compare_psnr = Some(p);
                    self.shown.diff = Some(tex);
                }
            }
            Compare::GroundTruth if !self.interacting => {
                let key = self.truth_key(size);
                if self.shown.truth.as_ref().map(|t| &t.0) != Some(&key) {
                    self.shown.truth = None;
                    self.shown.truth_image = None;
                    self.truth.request(key, self.volume.clone());
                }
                self.compare_with_truth(ctx);
            }
            Compare::GroundTruth => {}
            // The second view's targets are freed with it.
            Compare::Off => self.second = None,
        }
        if self.model.compare != Compare::GroundTruth {
            self.truth.cancel();
        }
        self.shown.attenuation = None;
        if self.model.show_attenuation {
            if let Some(att) = self.renderer.read_attenuation()? {
                let gray = image::DynamicImage::ImageLuma8(att);
                self.shown.attenuation = Some(display::to_texture(ctx, "attenuation", &gray, true));
            }
        }
        Ok(())
    }

    /// The GPU pictures of the last UI frame and where they go (points): the window draws them
    /// before egui paints the panels and overlays around and over them.
    pub fn pictures(&self) -> Vec<(egui::Rect, &wgpu::TextureView)> {
        let slices = self
            .slices
            .rects
            .iter()
            .filter_map(|&(rect, k)| self.slices.display(k).map(|d| (rect, &d.view)));
        self.picture_rects
            .iter()
            .filter_map(|&(rect, side)| {
                let d = if side {
                    &self.side_display
                } else {
                    &self.main_display
                };
                d.as_ref().map(|d| (rect, &d.view))
            })
            .chain(slices)
            .collect()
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
        let ctx = self.renderer.context();
        let bytes = crate::gpu::readback::read_texture(ctx, d.texture(), 0, d.size[0], d.size[1])?;
        let grey = bytes.chunks_exact(4).map(|p| p[0]).collect();
        Ok(image::GrayImage::from_raw(d.size[0], d.size[1], grey))
    }

    /// Whether a full-quality frame is still being drawn.
    pub fn refining(&self) -> bool {
        self.refine.is_some()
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
