//! The viewer's state and controls, free of any window: what the egui panels edit and how drags move
//! the camera and light. The window (`mspp view`) and UI tests drive this same type.

use crate::methods::{Method, MsppVariant, RenderSettings, ShadowEstimator, SliceCount};
use crate::scene::{Camera, Light, Scene};
use crate::transfer::{TransferFunction, PRESETS};

/// Degrees of orbit per pixel dragged.
const ORBIT_PER_PIXEL: f64 = 0.4;
/// Slices drawn while the user drags: fewer, so the view keeps up; full quality when still.
pub const PREVIEW_SLICES: u32 = 64;

/// Everything the viewer shows, and whether the picture must be redrawn.
pub struct AppState {
    pub scene: Scene,
    pub settings: RenderSettings,
    pub tf: TransferFunction,
    pub tf_preset: String,
    pub volume_name: String,
    /// The picture no longer matches the state.
    pub dirty: bool,
    /// The TF changed and must be uploaded.
    pub tf_dirty: bool,
    /// A drag is in progress: draw the preview quality.
    pub interacting: bool,
    pub max_spp: u32,
    pub status: String,
    pub last_stats: Option<crate::methods::FrameStats>,
    pub last_frame_ms: f64,
    pub adapter: String,
}

impl AppState {
    pub fn new(volume_name: &str, max_spp: u32, adapter: String) -> Self {
        let tf = TransferFunction::default_for(volume_name);
        let preset = PRESETS
            .iter()
            .find(|p| TransferFunction::preset(p).ok().as_ref() == Some(&tf))
            .unwrap_or(&"custom")
            .to_string();
        AppState {
            scene: Scene::default(),
            settings: RenderSettings::default(),
            tf,
            tf_preset: preset,
            volume_name: volume_name.to_string(),
            dirty: true,
            tf_dirty: true,
            interacting: false,
            max_spp,
            status: String::new(),
            last_stats: None,
            last_frame_ms: 0.0,
            adapter,
        }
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

    pub fn orbit_camera(&mut self, dx: f64, dy: f64) {
        let c = &mut self.scene.camera;
        c.azimuth = (c.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        c.elevation = (c.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
        self.dirty = true;
    }

    pub fn orbit_light(&mut self, dx: f64, dy: f64) {
        let l = &mut self.scene.light;
        l.azimuth = (l.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        l.elevation = (l.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
        self.dirty = true;
    }

    pub fn zoom(&mut self, steps: f64) {
        let c = &mut self.scene.camera;
        c.distance = (c.distance * (-steps * 0.1).exp()).clamp(1.0, 20.0);
        self.dirty = true;
    }

    pub fn reset_view(&mut self) {
        self.scene.camera = Camera::default();
        self.scene.light = Light::default();
        self.dirty = true;
    }

    pub fn set_preset(&mut self, name: &str) {
        if let Ok(tf) = TransferFunction::preset(name) {
            self.tf = tf;
            self.tf_preset = name.to_string();
            self.tf_dirty = true;
            self.dirty = true;
        }
    }

    /// The controls panel.
    pub fn controls(&mut self, ui: &mut egui::Ui) {
        let before = (self.settings, self.scene);
        ui.heading("mspp");
        ui.label(format!("volume: {}", self.volume_name));
        ui.separator();
        egui::ComboBox::from_label("method")
            .selected_text(self.settings.method.name())
            .show_ui(ui, |ui| {
                for m in [Method::ViewAligned, Method::HalfAngle, Method::Mspp] {
                    ui.selectable_value(&mut self.settings.method, m, m.name());
                }
            });
        let mut auto = self.settings.slices == SliceCount::Auto;
        ui.checkbox(&mut auto, "slices: auto (one per voxel)");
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
        let mut preset = self.tf_preset.clone();
        egui::ComboBox::from_label("transfer function")
            .selected_text(&preset)
            .show_ui(ui, |ui| {
                for p in PRESETS {
                    ui.selectable_value(&mut preset, p.to_string(), *p);
                }
            });
        if preset != self.tf_preset {
            self.set_preset(&preset);
        }
        ui.separator();
        ui.label("left-drag: camera · right/shift-drag: light");
        ui.label("wheel: zoom · double-click or R: reset · S: screenshot");
        ui.separator();
        if let Some(s) = &self.last_stats {
            ui.label(format!(
                "frame: {:.1} ms (CPU wall clock, queue drained)",
                self.last_frame_ms
            ));
            ui.label(format!(
                "slices {} · spp {} · passes {} · draws {}",
                s.slices, s.spp, s.passes, s.draw_calls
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
            ui.colored_label(egui::Color32::YELLOW, &self.status);
        }
        if (self.settings, self.scene) != before {
            self.dirty = true;
        }
    }
}
