//! The viewer's state and controls, free of any window: what the egui panels edit, how drags move
//! the camera and light, and how files load. The window (`mspp view`) and the UI tests drive this
//! same type.

pub mod browser;
pub mod tf_editor;

use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::methods::{
    FrameStats, Method, MsppVariant, RenderSettings, ShadowEstimator, SliceCount,
};
use crate::scene::{Camera, Light, Scene};
use crate::transfer::{TransferFunction, PRESETS};
use crate::volume::raw::{load_raw, parse_dims, parse_scivis_name, RawOptions};
use crate::volume::Volume;

/// Degrees of orbit per pixel dragged.
const ORBIT_PER_PIXEL: f64 = 0.4;
/// Slices drawn while the user drags: fewer, so the view keeps up; full quality when still.
pub const PREVIEW_SLICES: u32 = 64;
/// While dragging, the 3D view renders at this fraction of its size and is scaled up.
pub const PREVIEW_SCALE: f64 = 0.5;

/// What the second view shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Compare {
    Off,
    /// Another method side by side, same camera.
    SideBySide(Method),
    /// The difference to the CPU ground truth (computed in the background), with its PSNR.
    GroundTruth,
}

/// The dims/type/spacing form shown when a `.raw` name does not carry them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawForm {
    pub dims: String,
    pub dtype: String,
    pub spacing: String,
}

/// Everything the viewer shows, and whether the picture must be redrawn.
pub struct AppState {
    pub scene: Scene,
    pub settings: RenderSettings,
    pub tf: TransferFunction,
    pub tf_preset: String,
    pub tf_editor: tf_editor::TfEditor,
    pub volume_name: String,
    pub volume_dims: [u32; 3],
    pub histogram: Vec<u64>,
    /// The picture no longer matches the state.
    pub dirty: bool,
    /// The TF changed and must be uploaded.
    pub tf_dirty: bool,
    /// A drag is in progress: draw the preview quality.
    pub interacting: bool,
    pub max_spp: u32,
    pub status: String,
    pub last_stats: Option<FrameStats>,
    pub last_frame_ms: f64,
    pub adapter: String,
    pub compare: Compare,
    /// PSNR of the view against the ground truth, once computed.
    pub truth_psnr: Option<f64>,
    /// 0..1 while the ground truth is computed.
    pub truth_progress: Option<f32>,
    pub show_wireframe: bool,
    pub show_attenuation: bool,
    /// The path typed into the open field.
    pub open_path: String,
    /// Shown when the file's name does not say its dims.
    pub raw_form: Option<RawForm>,
    /// A load the window should start (it runs it off the UI thread).
    pub load_request: Option<(PathBuf, RawOptions)>,
    pub loading: bool,
    /// 0..1 of the file read so far, while loading.
    pub load_progress: Option<f32>,
    /// The screenshot button was pressed; the window saves the 3D view.
    pub screenshot_request: bool,
    /// Side by side: show the difference of the two methods instead of the second picture.
    pub show_difference: bool,
    /// PSNR of the second method against the first, when shown.
    pub compare_psnr: Option<f64>,
    /// The file browser, while open.
    pub browser: Option<browser::Browser>,
}

impl AppState {
    pub fn new(vol: &Volume, max_spp: u32, adapter: String) -> Self {
        let mut s = AppState {
            scene: Scene::default(),
            settings: RenderSettings::default(),
            tf: TransferFunction::default_for(&vol.name),
            tf_preset: String::new(),
            tf_editor: Default::default(),
            volume_name: String::new(),
            volume_dims: vol.dims,
            histogram: Vec::new(),
            dirty: true,
            tf_dirty: true,
            interacting: false,
            max_spp,
            status: String::new(),
            last_stats: None,
            last_frame_ms: 0.0,
            adapter,
            compare: Compare::Off,
            truth_psnr: None,
            truth_progress: None,
            show_wireframe: false,
            show_attenuation: false,
            open_path: String::new(),
            raw_form: None,
            load_request: None,
            loading: false,
            load_progress: None,
            screenshot_request: false,
            show_difference: false,
            compare_psnr: None,
            browser: None,
        };
        s.volume_loaded(vol);
        s
    }

    /// Takes a newly loaded volume: its name, histogram and default TF.
    pub fn volume_loaded(&mut self, vol: &Volume) {
        self.volume_name = vol.name.clone();
        self.volume_dims = vol.dims;
        self.histogram = vol.histogram(128);
        self.tf = TransferFunction::default_for(&vol.name);
        self.tf_preset = PRESETS
            .iter()
            .find(|p| TransferFunction::preset(p).ok().as_ref() == Some(&self.tf))
            .unwrap_or(&"custom")
            .to_string();
        self.tf_dirty = true;
        self.dirty = true;
        self.truth_psnr = None;
        self.loading = false;
    }

    /// A load finished: the new volume, or its error shown while the old volume stays.
    pub fn finish_load(&mut self, result: Result<Volume>) -> Option<Volume> {
        self.loading = false;
        self.load_progress = None;
        match result {
            Ok(v) => {
                self.status = format!("loaded {} {:?}", v.name, v.dims);
                self.volume_loaded(&v);
                Some(v)
            }
            Err(e) => {
                self.status = format!("error: {e}");
                None
            }
        }
    }

    /// Asks to open `path`: straight away when its name carries dims and type, else after the
    /// dims form is filled in.
    pub fn open(&mut self, path: &str) {
        self.open_path = path.to_string();
        let p = PathBuf::from(path);
        if parse_scivis_name(&p).is_some() {
            self.raw_form = None;
            self.load_request = Some((p, RawOptions::default()));
            self.loading = true;
            self.status = format!("loading {path}…");
        } else {
            self.raw_form = Some(RawForm {
                dims: String::new(),
                dtype: "u8".into(),
                spacing: "1,1,1".into(),
            });
            self.status = format!("{path}: give dims, type and spacing");
        }
    }

    /// The form's answers as load options.
    pub fn form_options(form: &RawForm) -> Result<RawOptions> {
        let spacing: Vec<f64> = form
            .spacing
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| Error::Parse(format!("spacing '{}' must be SX,SY,SZ", form.spacing)))?;
        if spacing.len() != 3 {
            return Err(Error::Parse(format!(
                "spacing '{}' must be SX,SY,SZ",
                form.spacing
            )));
        }
        Ok(RawOptions {
            dims: Some(parse_dims(&form.dims)?),
            dtype: Some(form.dtype.parse()?),
            spacing: Some([spacing[0], spacing[1], spacing[2]]),
            ..RawOptions::default()
        })
    }

    /// Runs a load request here and now (the window runs the same on a worker thread).
    pub fn load_blocking(&mut self) -> Option<Volume> {
        let (path, opts) = self.load_request.take()?;
        self.finish_load(load_raw(&path, &opts))
    }

    /// Settings for the next frame: the preview slice count while dragging.
    pub fn frame_settings(&self) -> RenderSettings {
        let mut s = self.settings;
        if self.interacting {
            s.slices = match s.slices {
                SliceCount::Fixed(n) => SliceCount::Fixed(n.min(PREVIEW_SLICES)),
                SliceCount::Auto => SliceCount::Fixed(PREVIEW_SLICES),
            };
        }
        s
    }

    fn changed_view(&mut self) {
        self.dirty = true;
        self.truth_psnr = None;
    }

    pub fn orbit_camera(&mut self, dx: f64, dy: f64) {
        let c = &mut self.scene.camera;
        c.azimuth = (c.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        c.elevation = (c.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
        self.changed_view();
    }

    pub fn orbit_light(&mut self, dx: f64, dy: f64) {
        let l = &mut self.scene.light;
        l.azimuth = (l.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        l.elevation = (l.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
        self.changed_view();
    }

    pub fn zoom(&mut self, steps: f64) {
        let c = &mut self.scene.camera;
        c.distance = (c.distance * (-steps * 0.1).exp()).clamp(1.0, 20.0);
        self.changed_view();
    }

    pub fn reset_view(&mut self) {
        self.scene.camera = Camera::default();
        self.scene.light = Light::default();
        self.changed_view();
    }

    pub fn set_preset(&mut self, name: &str) {
        if let Ok(tf) = TransferFunction::preset(name) {
            self.tf = tf;
            self.tf_preset = name.to_string();
            self.tf_dirty = true;
            self.changed_view();
        }
    }

    /// The controls panel.
    pub fn controls(&mut self, ui: &mut egui::Ui) {
        let before = (self.settings, self.scene, self.compare);
        ui.heading("mspp");
        ui.label(format!(
            "volume: {} {:?}",
            self.volume_name, self.volume_dims
        ));
        self.file_controls(ui);
        ui.separator();
        egui::ComboBox::from_label("method")
            .selected_text(self.settings.method.name())
            .show_ui(ui, |ui| {
                for m in [Method::ViewAligned, Method::HalfAngle, Method::Mspp] {
                    ui.selectable_value(&mut self.settings.method, m, m.name());
                }
            });
        let mut auto = self.settings.slices == SliceCount::Auto;
        ui.checkbox(&mut auto, "slices: auto (two per voxel)");
        if auto {
            self.settings.slices = SliceCount::Auto;
        } else {
            let mut n = match self.settings.slices {
                SliceCount::Fixed(n) => n,
                SliceCount::Auto => 256,
            };
            ui.add(
                egui::Slider::new(&mut n, 16..=1024)
                    .logarithmic(true)
                    .text("slices"),
            );
            self.settings.slices = SliceCount::Fixed(n);
        }
        if self.settings.method == Method::Mspp {
            ui.add(
                egui::Slider::new(&mut self.settings.spp, 1..=self.max_spp).text("slices per pass"),
            );
            egui::ComboBox::from_label("MSPP variant")
                .selected_text(format!("{:?}", self.settings.variant).to_lowercase())
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut self.settings.variant, MsppVariant::Prefix, "prefix");
                    ui.selectable_value(&mut self.settings.variant, MsppVariant::Paper, "paper");
                });
        }
        if self.settings.method != Method::ViewAligned {
            ui.checkbox(&mut self.scene.shadows, "shadows");
            let mut mid = self.settings.estimator == ShadowEstimator::Midpoint;
            ui.checkbox(&mut mid, "midpoint shadow estimator");
            self.settings.estimator = if mid {
                ShadowEstimator::Midpoint
            } else {
                ShadowEstimator::Plain
            };
            let mut auto_light = self.settings.light_res.is_none();
            ui.checkbox(&mut auto_light, "light buffer: auto (one texel per voxel)");
            if auto_light {
                self.settings.light_res = None;
            } else {
                let mut r = self.settings.light_res.unwrap_or(256);
                ui.add(
                    egui::Slider::new(&mut r, 16..=2048)
                        .logarithmic(true)
                        .text("light buffer"),
                );
                self.settings.light_res = Some(r);
            }
        } else {
            ui.label("view-aligned slicing draws no shadows");
        }
        ui.add(egui::Slider::new(&mut self.scene.ambient, 0.0..=1.0).text("ambient"));
        ui.separator();
        if self.tf_editor.ui(
            ui,
            &mut self.tf,
            &mut self.tf_preset,
            &self.histogram,
            &mut self.status,
        ) {
            self.tf_dirty = true;
            self.changed_view();
        }
        ui.separator();
        egui::ComboBox::from_label("compare")
            .selected_text(match self.compare {
                Compare::Off => "off".to_string(),
                Compare::SideBySide(m) => format!("beside {}", m.name()),
                Compare::GroundTruth => "vs ground truth".to_string(),
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut self.compare, Compare::Off, "off");
                for m in [Method::ViewAligned, Method::HalfAngle, Method::Mspp] {
                    ui.selectable_value(
                        &mut self.compare,
                        Compare::SideBySide(m),
                        format!("beside {}", m.name()),
                    );
                }
                ui.selectable_value(&mut self.compare, Compare::GroundTruth, "vs ground truth");
            });
        if self.compare != Compare::Off {
            if ui
                .checkbox(&mut self.show_difference, "show the difference (x8)")
                .changed()
            {
                // Side by side recomputes the difference; the ground truth view only swaps pictures.
                if matches!(self.compare, Compare::SideBySide(_)) {
                    self.dirty = true;
                }
            }
            if let Some(p) = self.compare_psnr {
                ui.label(format!("PSNR between the two: {p:.2} dB"));
            }
        }
        if let Some(p) = self.truth_progress {
            ui.add(egui::ProgressBar::new(p).text("ground truth (CPU)"));
        }
        if let Some(p) = self.truth_psnr {
            ui.label(format!("PSNR vs ground truth: {p:.2} dB"));
        }
        ui.checkbox(&mut self.show_wireframe, "slice geometry of the first pass");
        ui.checkbox(
            &mut self.show_attenuation,
            "attenuation buffer after the last slice",
        );
        if ui.button("screenshot").clicked() {
            self.screenshot_request = true;
        }
        ui.separator();
        ui.label("left-drag: camera · right/shift-drag: light");
        ui.label("wheel: zoom · double-click or R: reset · S: screenshot");
        if let Some(s) = &self.last_stats {
            // GPU timestamps where the adapter has them, else the CPU wall clock.
            match s.gpu_ms {
                Some(g) => ui.label(format!(
                    "frame: {g:.1} ms GPU (timestamps), {:.1} ms wall clock",
                    self.last_frame_ms
                )),
                None => ui.label(format!(
                    "frame: {:.1} ms (CPU wall clock, queue drained)",
                    self.last_frame_ms
                )),
            };
            ui.label(format!(
                "slices {} ({} drawn) · spp {} · passes {}{} · draws {}",
                s.slices,
                s.drawn_slices,
                s.spp,
                s.passes,
                if s.fused { " (eye+light shared)" } else { "" },
                s.draw_calls
            ));
            ui.label(format!(
                "GPU memory: {:.1} MiB",
                s.gpu_bytes() as f64 / (1 << 20) as f64
            ));
            if let Some([w, h]) = s.light_size {
                ui.label(format!("light buffers {w}x{h}"));
            }
        }
        ui.label(format!("adapter: {}", self.adapter));
        if !self.status.is_empty() {
            let c = if self.status.starts_with("error") {
                egui::Color32::LIGHT_RED
            } else {
                egui::Color32::YELLOW
            };
            ui.colored_label(c, &self.status);
        }
        if (self.settings, self.scene, self.compare) != before {
            self.changed_view();
        }
    }

    fn file_controls(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let mut path = self.open_path.clone();
            let l = ui.label("file");
            ui.add(
                egui::TextEdit::singleline(&mut path)
                    .hint_text("file.raw")
                    .desired_width(150.0),
            )
            .labelled_by(l.id);
            self.open_path = path;
            if ui
                .add_enabled(!self.loading, egui::Button::new("open"))
                .clicked()
            {
                let p = self.open_path.clone();
                self.open(&p);
            }
            if ui.button("browse…").clicked() {
                let start = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("/"));
                self.browser = Some(browser::Browser::new(&start));
            }
        });
        if let Some(b) = self.browser.as_mut() {
            let picked = b.ui(ui);
            let close = ui.button("close the browser").clicked();
            if let Some(p) = picked {
                self.browser = None;
                self.open(&p.to_string_lossy());
            } else if close {
                self.browser = None;
            }
        }
        if let Some(mut form) = self.raw_form.take() {
            let mut submit = false;
            let mut keep = true;
            egui::Grid::new("raw form").show(ui, |ui| {
                for (name, field) in [
                    ("dims", &mut form.dims),
                    ("type", &mut form.dtype),
                    ("spacing", &mut form.spacing),
                ] {
                    let l = ui.label(name);
                    ui.text_edit_singleline(field).labelled_by(l.id);
                    ui.end_row();
                }
            });
            ui.horizontal(|ui| {
                submit = ui.button("load volume").clicked();
                keep = !ui.button("cancel").clicked();
            });
            if submit {
                match Self::form_options(&form) {
                    Ok(o) => {
                        self.load_request = Some((PathBuf::from(&self.open_path), o));
                        self.loading = true;
                        keep = false;
                    }
                    Err(e) => self.status = format!("error: {e}"),
                }
            }
            if keep {
                self.raw_form = Some(form);
            }
        }
        if self.loading {
            match self.load_progress {
                Some(p) => {
                    ui.add(egui::ProgressBar::new(p).text("loading"));
                }
                None => {
                    ui.add(egui::Spinner::new());
                }
            }
        }
    }
}
