//! The side panel: file, method and slicing controls, the TF editor, compare and debug views, and
//! what the last frame cost; and the keys and dropped files that act as its buttons do.

use std::path::PathBuf;

use super::{App, Compare, Output, Pick};

/// What the web page's panel leaves out, and why (said once, under its file buttons).
const WEB_LEAVES_OUT: &str = "In the browser: the CPU ground truth, sessions, movies and \
    screenshots are left out (they need threads or a file system a page does not have); slices \
    \"auto\" takes the Nyquist count (finding where more stop paying reads pictures back, which \
    a page cannot wait for); JPEG 2000 DICOM is not decoded.";

/// Where "save/open session" and "record turntable" write when their field is empty (what the
/// field shows as its hint).
const SESSION_FILE: &str = "mspp-session.json";
const MOVIE_FILE: &str = "turntable.gif";
use crate::model::settings::{
    Integration, LightPrecision, LightVolumeEye, Method, MsppVariant, ShadowEstimator, SliceCount,
};

impl App {
    pub(super) fn controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("mspp");
        let [nx, ny, nz] = self.volume.dims;
        // What the file said (`mspp info`'s facts), folded under the volume's name.
        egui::CollapsingHeader::new(format!("volume: {} {nx}x{ny}x{nz}", self.volume.name))
            .id_salt("volume info")
            .show(ui, |ui| {
                egui::Grid::new("volume facts")
                    .num_columns(2)
                    .show(ui, |ui| {
                        for (k, v) in self.volume.facts() {
                            ui.label(k);
                            ui.label(v);
                            ui.end_row();
                        }
                    });
            });
        if self.platform.browse_folders {
            self.file_controls(ui);
        } else {
            self.web_file_controls(ui);
        }
        ui.separator();
        self.method_controls(ui);
        ui.separator();
        self.slice_controls(ui);
        ui.separator();
        self.cut_controls(ui);
        ui.separator();
        self.layer_controls(ui);
        ui.separator();
        let m = &mut self.model;
        self.widgets.tf_editor.ui(
            ui,
            (&mut m.tf, &mut m.scene.cut),
            &mut m.tf_preset,
            &self.histogram,
            &self.volume,
            &mut self.status,
        );
        ui.separator();
        self.compare_controls(ui);
        ui.separator();
        ui.label("left-drag: camera · right/shift-drag: light · drag a cut handle: the cut");
        ui.label("wheel: zoom · double-click or R: reset · S: screenshot");
        self.stats_panel(ui);
    }

    /// Keys (when no text field has them) and files dropped on the window.
    pub(super) fn input(&mut self, ctx: &egui::Context, out: &mut Output) {
        let (dropped, shift): (Vec<PathBuf>, bool) = ctx.input(|i| {
            let files = i.raw.dropped_files.iter();
            (
                files.map(|f| f.path().to_path_buf()).collect(),
                i.modifiers.shift,
            )
        });
        // Shift held over a drop adds the file as a layer; a plain drop opens it as the volume.
        if let Some(p) = dropped.first() {
            self.take_file(p, shift);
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

    fn method_controls(&mut self, ui: &mut egui::Ui) {
        let caps = self.views.renderer.context().caps;
        let (s, scene) = (&mut self.model.settings, &mut self.model.scene);
        egui::ComboBox::from_label("method")
            .selected_text(s.method.name())
            .show_ui(ui, |ui| {
                for m in Method::PICTURES {
                    ui.selectable_value(&mut s.method, m, m.name());
                }
            });
        egui::ComboBox::from_label("integration")
            .selected_text(s.integration.name())
            .show_ui(ui, |ui| {
                for i in [Integration::Point, Integration::Preintegrated] {
                    ui.selectable_value(&mut s.integration, i, i.name());
                }
            });
        let mut auto = s.slices == SliceCount::Auto;
        ui.checkbox(&mut auto, "slices: auto (where more stop paying)");
        if auto {
            s.slices = SliceCount::Auto;
        } else {
            let mut n = match s.slices {
                SliceCount::Fixed(n) => n,
                SliceCount::Auto | SliceCount::Nyquist => 256,
            };
            ui.add(
                egui::Slider::new(&mut n, 16..=1024)
                    .logarithmic(true)
                    .text("slices"),
            );
            s.slices = SliceCount::Fixed(n);
        }
        if s.method == Method::Mspp {
            // The most the settings' check lets through on this device, at their precision.
            let max_spp = (s.light_precision.max_spp(&caps))
                .or_else(|_| LightPrecision::Auto.max_spp(&caps))
                .unwrap_or(1);
            ui.add(egui::Slider::new(&mut s.spp, 1..=max_spp).text("slices per pass"));
            egui::ComboBox::from_label("MSPP variant")
                .selected_text(format!("{:?}", s.variant).to_lowercase())
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut s.variant, MsppVariant::Prefix, "prefix");
                    ui.selectable_value(&mut s.variant, MsppVariant::Paper, "paper");
                });
        }
        if s.method == Method::LightVolume {
            ui.checkbox(&mut scene.shadows, "shadows");
            let mut auto = s.light_volume_res.is_none();
            ui.checkbox(&mut auto, "light volume: auto (two texels per voxel)");
            if auto {
                s.light_volume_res = None;
            } else {
                let mut r = s.light_volume_res.unwrap_or(256);
                ui.add(
                    egui::Slider::new(&mut r, 16..=1024)
                        .logarithmic(true)
                        .text("light volume texels"),
                );
                s.light_volume_res = Some(r);
            }
            ui.add(egui::Slider::new(&mut s.light_volume_steps, 1..=16).text("march steps"));
            egui::ComboBox::from_label("light volume eye")
                .selected_text(s.light_volume_eye.name())
                .show_ui(ui, |ui| {
                    for e in [LightVolumeEye::Rays, LightVolumeEye::Slices] {
                        ui.selectable_value(&mut s.light_volume_eye, e, e.name());
                    }
                });
            ui.label("the light is kept while only the camera moves; hard shadows only so far");
        } else if s.method.draws_light() {
            ui.checkbox(&mut scene.shadows, "shadows");
            let mut mid = s.estimator == ShadowEstimator::Midpoint;
            ui.checkbox(&mut mid, "midpoint shadow estimator");
            s.estimator = if mid {
                ShadowEstimator::Midpoint
            } else {
                ShadowEstimator::Plain
            };
            let mut auto_light = s.light_res.is_none();
            ui.checkbox(&mut auto_light, "light buffer: auto (one texel per voxel)");
            if auto_light {
                s.light_res = None;
            } else {
                let mut r = s.light_res.unwrap_or(256);
                ui.add(
                    egui::Slider::new(&mut r, 16..=2048)
                        .logarithmic(true)
                        .text("light buffer"),
                );
                s.light_res = Some(r);
            }
            if scene.shadows {
                ui.add(
                    egui::Slider::new(&mut scene.soft_shadows, 0.0..=0.5)
                        .text("soft shadows (spread)"),
                );
            }
        } else {
            ui.label("view-aligned slicing draws no shadows");
        }
        ui.add(egui::Slider::new(&mut scene.shading, 0.0..=1.0).text("shading"));
        ui.add(egui::Slider::new(&mut scene.ambient, 0.0..=1.0).text("ambient"));
    }

    fn compare_controls(&mut self, ui: &mut egui::Ui) {
        let m = &mut self.model;
        egui::ComboBox::from_label("compare")
            .selected_text(match m.compare {
                Compare::Off => "off".to_string(),
                Compare::SideBySide(x) => format!("beside {}", x.name()),
                Compare::GroundTruth => "vs ground truth".to_string(),
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut m.compare, Compare::Off, "off");
                for x in Method::PICTURES {
                    ui.selectable_value(
                        &mut m.compare,
                        Compare::SideBySide(x),
                        format!("beside {}", x.name()),
                    );
                }
                if self.platform.threads {
                    ui.selectable_value(&mut m.compare, Compare::GroundTruth, "vs ground truth");
                }
            });
        if m.compare != Compare::Off {
            ui.checkbox(&mut m.show_difference, "show the difference (x8)");
            if let Some(p) = self.shown.compare_psnr {
                ui.label(format!("PSNR between the two: {p:.2} dB"));
            }
        }
        if m.compare == Compare::GroundTruth {
            let (w, h) = self.views.renderer.size();
            if let Some(p) = self.jobs.truth.progress((w * h) as usize) {
                ui.add(egui::ProgressBar::new(p).text("ground truth (CPU)"));
            }
            if let Some(p) = self.shown.truth_psnr {
                ui.label(format!("PSNR vs ground truth: {p:.2} dB"));
            }
        }
        ui.checkbox(&mut m.show_wireframe, "slice geometry of the first pass");
        ui.checkbox(
            &mut m.show_attenuation,
            "attenuation buffer after the last slice",
        );
        if self.platform.write_files && ui.button("screenshot").clicked() {
            self.screenshot(None);
        }
    }

    fn stats_panel(&self, ui: &mut egui::Ui) {
        if let Some(s) = &self.shown.stats {
            // GPU timestamps where the adapter has them, else the CPU wall clock.
            match s.gpu_ms {
                Some(g) => ui.label(format!(
                    "frame: {g:.1} ms GPU (timestamps), {:.1} ms wall clock",
                    self.shown.render_ms
                )),
                None => ui.label(format!(
                    "frame: {:.1} ms (CPU wall clock, queue drained)",
                    self.shown.render_ms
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
            let mib = |b: u64| b as f64 / (1 << 20) as f64;
            let (shared, views) = self.gpu_bytes();
            let views: u64 = views.iter().sum();
            ui.label(format!(
                "GPU memory: {:.1} MiB ({:.1} MiB volume and TF, shared; {:.1} MiB views)",
                mib(shared + views),
                mib(shared),
                mib(views)
            ));
            if let Some([w, h]) = s.light_size {
                ui.label(format!("light buffers {w}x{h}"));
            }
        }
        ui.label(format!(
            "adapter: {}",
            self.views.renderer.context().adapter_name()
        ));
        if !self.status.is_empty() {
            let c = if self.status.starts_with("error") {
                egui::Color32::LIGHT_RED
            } else {
                egui::Color32::YELLOW
            };
            ui.colored_label(c, &self.status);
        }
    }

    /// The turntable: where to, how many frames, what turns; record, then its progress and a
    /// cancel.
    fn movie_controls(&mut self, ui: &mut egui::Ui) {
        if let Some((done, total)) = self.recording() {
            ui.horizontal(|ui| {
                ui.add(
                    egui::ProgressBar::new(done as f32 / total.max(1) as f32)
                        .desired_width(220.0)
                        .text(format!("turntable {done}/{total}")),
                );
                if ui.button("cancel recording").clicked() {
                    self.cancel_recording();
                }
            });
            return;
        }
        ui.horizontal(|ui| {
            let l = ui.label("movie");
            ui.add(
                egui::TextEdit::singleline(&mut self.widgets.movie_path)
                    .hint_text(MOVIE_FILE)
                    .desired_width(110.0),
            )
            .labelled_by(l.id);
            ui.add(
                egui::DragValue::new(&mut self.widgets.movie_frames)
                    .range(1..=3600)
                    .suffix(" frames"),
            );
            ui.checkbox(&mut self.widgets.movie_light, "light");
            if ui.button("record turntable").clicked() {
                let p = std::path::PathBuf::from(match self.widgets.movie_path.trim() {
                    "" => MOVIE_FILE,
                    p => p,
                });
                let t = crate::movie::Turntable {
                    orbit: if self.widgets.movie_light {
                        crate::movie::Orbit::Light
                    } else {
                        crate::movie::Orbit::Camera
                    },
                    frames: self.widgets.movie_frames,
                    degrees: 360.0,
                    fps: 30,
                };
                self.record_turntable(&p, t);
            }
        });
    }

    /// A web page's files: the browser's pickers (the page's shell shows them) and drops.
    fn web_file_controls(&mut self, ui: &mut egui::Ui) {
        let loading = self.jobs.loader().is_some();
        ui.horizontal(|ui| {
            if ui
                .add_enabled(!loading, egui::Button::new("open files…"))
                .clicked()
            {
                self.widgets.pick = Some(Pick::Files);
            }
            if ui
                .add_enabled(!loading, egui::Button::new("open a folder…"))
                .clicked()
            {
                self.widgets.pick = Some(Pick::Folder);
            }
            ui.label("or drop them here");
        });
        ui.small(WEB_LEAVES_OUT);
        // What the browser's adapter lets MSPP reach (a browser may give WebGPU's defaults).
        let caps = self.views.renderer.context().caps;
        let reach = |f| caps.max_spp_at(f);
        ui.small(format!(
            "This browser's adapter: {} colour attachments, {} bytes per sample: up to {} slices \
             per pass with f16 light buffers, {} with f32.",
            caps.max_color_attachments,
            caps.max_color_attachment_bytes_per_sample,
            reach(crate::model::caps::LightFormat::Float16),
            reach(crate::model::caps::LightFormat::Float32),
        ));
        self.raw_form_ui(ui);
    }

    fn file_controls(&mut self, ui: &mut egui::Ui) {
        let loading = self.jobs.loader().is_some();
        ui.horizontal(|ui| {
            let l = ui.label("file");
            ui.add(
                egui::TextEdit::singleline(&mut self.widgets.open_path)
                    .hint_text("file.raw")
                    .desired_width(150.0),
            )
            .labelled_by(l.id);
            if ui
                .add_enabled(!loading, egui::Button::new("open"))
                .clicked()
            {
                let p = std::path::PathBuf::from(self.widgets.open_path.trim());
                self.open(&p);
            }
            if ui.button("browse…").clicked() {
                let start = std::env::current_dir().unwrap_or_else(|_| "/".into());
                self.browse(&start);
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("session");
            ui.add(
                egui::TextEdit::singleline(&mut self.widgets.session_path)
                    .hint_text(SESSION_FILE)
                    .desired_width(150.0),
            )
            .labelled_by(l.id);
            let p = std::path::PathBuf::from(match self.widgets.session_path.trim() {
                "" => SESSION_FILE,
                p => p,
            });
            if ui.button("save session").clicked() {
                self.save_session(&p);
            }
            if ui
                .add_enabled(!loading, egui::Button::new("open session"))
                .clicked()
            {
                self.open_session(&p);
            }
        });
        self.movie_controls(ui);
        if let Some(b) = self.widgets.browser.as_mut() {
            let picked = b.ui(ui);
            let close = ui.button("close the browser").clicked();
            if let Some(p) = picked {
                self.widgets.browser = None;
                self.open(&p);
            } else if close {
                self.widgets.browser = None;
            }
        }
        self.raw_form_ui(ui);
    }

    /// A headerless file's form (its dims, type, spacing), and the load's progress.
    fn raw_form_ui(&mut self, ui: &mut egui::Ui) {
        if let Some(mut form) = self.widgets.raw_form.take() {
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
                match form.source(self.docs.source().orient) {
                    Ok(o) => {
                        self.start_load(o, None);
                        keep = false;
                    }
                    Err(e) => self.status = format!("error: {e}"),
                }
            }
            if keep {
                self.widgets.raw_form = Some(form);
            }
        }
        if let Some(l) = self.jobs.loader() {
            let p = self.platform;
            let cancel = ui
                .horizontal(|ui| {
                    let bar = match l.progress() {
                        Some(f) => egui::ProgressBar::new(f).text("loading"),
                        None => egui::ProgressBar::new(0.0)
                            .animate(true)
                            .text(p.loading_label()),
                    };
                    ui.add(bar.desired_width(200.0));
                    // Only where a load can be stopped (see `Platform::cancel_load`).
                    p.cancel_load && ui.button("cancel loading").clicked()
                })
                .inner;
            if cancel {
                self.cancel_load();
            }
        }
    }
}
