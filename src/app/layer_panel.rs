//! The layers over the volume as the viewer edits them (scene model, "Layers"): added from a
//! path, a drop or a session, removed, shown or hidden, their opacity, and a label layer's
//! table (found by name, each label's colour, alpha and shown). Opacity and shown change the
//! GPU's uniforms only; a label edit re-classifies the layer on the CPU and uploads it again,
//! once the edits pause.

use std::path::Path;

use web_time::{Duration, Instant};

use super::App;
use crate::model::layers::{Content, Layer, LayerSpec, MAX_LAYERS};
use crate::volume::labels::Label;
use crate::volume::Volume;

/// How long label edits wait for the next before the layers go up again: a colour being
/// dragged re-classifies every voxel once it rests, not at every frame of the drag.
const UPLOAD_DEBOUNCE: Duration = Duration::from_millis(150);
/// Labels listed at most for a search (an atlas has hundreds; the search narrows them).
const LISTED: usize = 40;

/// The layers and the panel's own state.
#[derive(Default)]
pub(super) struct LayerPanel {
    /// The layers as edited (the GPU has their last upload).
    pub list: Vec<Layer>,
    /// `FILE[,key=value...]` typed into the add field.
    add_text: String,
    /// Each layer's label search.
    search: Vec<String>,
    /// Each scalar layer's TF, range and iso fields.
    scalar: Vec<super::layer_scalar::ScalarFields>,
    /// Label edits wait to be uploaded until then.
    upload_due: Option<Instant>,
    /// Files dropped or picked are added as layers (else they open as the volume).
    pub files_add_layers: bool,
}

/// One label's edit from the panel.
enum LabelEdit {
    Set(i64, Label),
    /// Shown: only the labels found, or every label.
    ShowOnly(Vec<i64>),
    ShowAll,
}

impl App {
    /// The layers over the volume, as edited.
    pub fn layers(&self) -> &[Layer] {
        &self.layers.list
    }

    /// The layers the GPU draws (their last upload).
    pub fn gpu_layers(&self) -> &[Layer] {
        self.views.renderer.shared().layers()
    }

    /// Whether label edits wait to be uploaded.
    pub fn layer_upload_pending(&self) -> bool {
        self.layers.upload_due.is_some()
    }

    /// Adds a layer from `FILE[,key=value...]` (as `--layer` takes it); the status line says
    /// how it went. Read at once, on this thread (a second for an atlas).
    pub fn add_layer(&mut self, text: &str) {
        match text.trim().parse::<LayerSpec>() {
            Ok(spec) => self.add_layer_spec(spec),
            Err(e) => self.status = format!("error: layer {text}: {e}"),
        }
    }

    /// Adds the layer `spec` asks for, placed on the volume shown: at most [`MAX_LAYERS`].
    pub fn add_layer_spec(&mut self, spec: LayerSpec) {
        if self.layers.list.len() >= MAX_LAYERS {
            self.status = format!(
                "error: layer {}: a scene holds at most {MAX_LAYERS} layers over its volume",
                spec.path.display()
            );
            return;
        }
        match Layer::load(&self.volume, &spec) {
            Ok(l) => {
                let notes = l.notes.join("; ");
                let what = if l.is_labels() { "labels" } else { "scalar" };
                self.status = format!("added layer {} ({what})", l.name());
                if !notes.is_empty() {
                    self.status += &format!(": {notes}");
                }
                self.layers.list.push(l);
                self.upload_layers();
            }
            Err(e) => self.status = format!("error: layer {}: {e}", spec.path.display()),
        }
    }

    /// A file dropped on the window or picked on the page: a layer where the panel says so
    /// (or `as_layer`, Shift held over a drop), else the volume to open.
    pub fn take_file(&mut self, path: &Path, as_layer: bool) {
        if as_layer || self.layers.files_add_layers {
            self.add_layer_spec(LayerSpec::new(path));
        } else {
            self.open(path);
        }
    }

    pub fn remove_layer(&mut self, i: usize) {
        if i < self.layers.list.len() {
            let l = self.layers.list.remove(i);
            self.status = format!("removed layer {}", l.name());
            self.upload_layers();
        }
    }

    /// Layer i's opacity (0..1): the uniforms only.
    pub fn set_layer_opacity(&mut self, i: usize, opacity: f64) {
        if let Some(l) = self.layers.list.get_mut(i) {
            l.spec.opacity = opacity.clamp(0.0, 1.0);
            self.layer_uniforms();
        }
    }

    /// Leaves layer i whole under the cut (or cuts it again): the uniforms, and the frame's
    /// plan (slices then span the whole box).
    pub fn set_layer_uncut(&mut self, i: usize, uncut: bool) {
        if let Some(l) = self.layers.list.get_mut(i) {
            l.spec.cut = !uncut;
            self.layer_uniforms();
        }
    }

    /// Shows or hides layer i: the uniforms only.
    pub fn set_layer_shown(&mut self, i: usize, shown: bool) {
        if let Some(l) = self.layers.list.get_mut(i) {
            l.spec.shown = shown;
            self.layer_uniforms();
        }
    }

    /// Edits label `value` of layer i (a label layer); uploaded once the edits pause.
    pub fn edit_label(&mut self, i: usize, value: i64, edit: impl FnOnce(&mut Label)) {
        if let Some(l) = self.layers.list.get_mut(i) {
            // The layer's spec keeps the edit, so a session saves it.
            l.edit_label(value, edit);
            self.layers.upload_due = Some(Instant::now() + UPLOAD_DEBOUNCE);
        }
    }

    /// Uploads the layers as edited now (tests; the panel waits for edits to pause).
    pub fn upload_layers_now(&mut self) {
        if self.layers.upload_due.is_some() {
            self.upload_layers();
        }
    }

    /// Every layer up to the GPU again (textures, TF rows, uniforms); new pictures.
    pub(super) fn upload_layers(&mut self) {
        self.layers.upload_due = None;
        if let Err(e) = self.views.renderer.set_layers(self.layers.list.clone()) {
            self.status = format!("error: layers: {e}");
        }
        self.generation += 1;
    }

    /// New opacities and shown flags (no upload); new pictures.
    pub(super) fn layer_uniforms(&mut self) {
        let (shared, _) = self.views.renderer.parts();
        shared.set_layer_uniforms(&self.layers.list);
        self.generation += 1;
    }

    /// Label edits that have paused go up.
    pub(super) fn poll_layer_upload(&mut self, ctx: &egui::Context) {
        if let Some(due) = self.layers.upload_due {
            let now = Instant::now();
            if now >= due {
                self.upload_layers();
            } else {
                ctx.request_repaint_after(due - now);
            }
        }
    }

    /// A session's layers, read and placed on `vol` (its volume): those that cannot be read
    /// are left out, each said in the status line.
    pub(super) fn session_layers(&mut self, specs: &[LayerSpec], vol: &Volume) {
        if specs.is_empty() && self.layers.list.is_empty() {
            return;
        }
        let mut errors = Vec::new();
        self.layers.list = specs
            .iter()
            .take(MAX_LAYERS)
            .filter_map(|s| match Layer::load(vol, s) {
                Ok(l) => Some(l),
                Err(e) => {
                    errors.push(format!("layer {}: {e}", s.path.display()));
                    None
                }
            })
            .collect();
        if specs.len() > MAX_LAYERS {
            errors.push(format!("only the first {MAX_LAYERS} layers are read"));
        }
        self.upload_layers();
        if !errors.is_empty() {
            self.status += &format!("; error: {}", errors.join("; "));
        }
    }

    /// What the layers given at the start are, and their notes (the status line).
    pub(super) fn layer_status(&self) -> String {
        let names: Vec<String> = self.layers.list.iter().map(Layer::name).collect();
        let notes: Vec<&str> = (self.layers.list.iter())
            .flat_map(|l| l.notes.iter().map(String::as_str))
            .collect();
        let mut s = format!("layers: {}", names.join(", "));
        if !notes.is_empty() {
            s += &format!(" ({})", notes.join("; "));
        }
        s
    }

    /// The "layers" section of the side panel.
    pub(super) fn layer_controls(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new(format!("layers ({}/{MAX_LAYERS})", self.layers.list.len()))
            .id_salt("layers")
            .default_open(true)
            .show(ui, |ui| {
                let n = self.layers.list.len();
                self.layers.search.resize(n, String::new());
                self.layers.scalar.resize(n, Default::default());
                let mut remove = None;
                for i in 0..self.layers.list.len() {
                    ui.push_id(("layer", i), |ui| {
                        if self.one_layer(ui, i) {
                            remove = Some(i);
                        }
                    });
                    ui.separator();
                }
                if let Some(i) = remove {
                    self.layers.search.remove(i);
                    self.layers.scalar.remove(i);
                    self.remove_layer(i);
                }
                self.add_layer_controls(ui);
            });
    }

    /// The add field, its button and where dropped files go.
    fn add_layer_controls(&mut self, ui: &mut egui::Ui) {
        let full = self.layers.list.len() >= MAX_LAYERS;
        if self.platform.browse_folders {
            ui.horizontal(|ui| {
                let l = ui.label("layer file");
                ui.add(
                    egui::TextEdit::singleline(&mut self.layers.add_text)
                        .hint_text("FILE[,labels=T,opacity=F]")
                        .desired_width(150.0),
                )
                .labelled_by(l.id);
                if ui
                    .add_enabled(!full, egui::Button::new("add layer"))
                    .clicked()
                {
                    let text = self.layers.add_text.clone();
                    self.add_layer(&text);
                }
            });
        } else if ui
            .add_enabled(!full, egui::Button::new("add layer files…"))
            .clicked()
        {
            // The page's picker hands its files back as dropped ones: they add layers now.
            self.layers.files_add_layers = true;
            self.widgets.pick = Some(super::Pick::Files);
        }
        ui.checkbox(
            &mut self.layers.files_add_layers,
            "dropped or picked files add layers",
        )
        .on_hover_text("else they open as the volume; Shift held over a drop adds a layer too");
    }

    /// Layer i's row and, folded under it, its TF or its label table; whether to remove it.
    fn one_layer(&mut self, ui: &mut egui::Ui, i: usize) -> bool {
        let l = &self.layers.list[i];
        let (mut shown, mut opacity, mut uncut) = (l.spec.shown, l.spec.opacity, !l.spec.cut);
        let mut remove = false;
        ui.horizontal(|ui| {
            ui.checkbox(&mut shown, "shown")
                .on_hover_text(l.spec.path.display().to_string());
            ui.strong(l.name());
            remove = ui.small_button("remove").clicked();
        });
        let opacity_changed = ui
            .add(egui::Slider::new(&mut opacity, 0.0..=1.0).text("opacity"))
            .changed();
        let was_uncut = uncut;
        ui.checkbox(&mut uncut, "drawn uncut")
            .on_hover_text("the cut opens the other layers and the volume, not this one");
        if uncut != was_uncut {
            self.set_layer_uncut(i, uncut);
        }
        if shown != self.layers.list[i].spec.shown {
            self.set_layer_shown(i, shown);
        }
        if opacity_changed {
            self.set_layer_opacity(i, opacity);
        }
        match &self.layers.list[i].content {
            Content::Scalar { .. } => {
                let mut fields = std::mem::take(&mut self.layers.scalar[i]);
                self.scalar_controls(ui, i, &mut fields);
                self.layers.scalar[i] = fields;
            }
            Content::Labels { .. } => self.label_table(ui, i),
        }
        remove
    }

    /// A label layer's table: the search, and each label found with its shown, colour and
    /// alpha.
    fn label_table(&mut self, ui: &mut egui::Ui, i: usize) {
        let Content::Labels { table, .. } = &self.layers.list[i].content else {
            return;
        };
        let total = table.len();
        let search = &mut self.layers.search[i];
        ui.horizontal(|ui| {
            let l = ui.label("find label");
            ui.add(
                egui::TextEdit::singleline(search)
                    .hint_text("Hippocampus_L")
                    .desired_width(140.0),
            )
            .labelled_by(l.id);
        });
        let found: Vec<(i64, Label)> = match search.trim() {
            "" => Vec::new(),
            q => table
                .find(q)
                .into_iter()
                .map(|(v, l)| (v, l.clone()))
                .collect(),
        };
        let mut edits = Vec::new();
        if search.trim().is_empty() {
            ui.label(format!("{total} labels: type a name to find them"));
        } else {
            ui.label(format!("{} of {total} labels match", found.len()));
            ui.horizontal(|ui| {
                if ui.small_button("show only these").clicked() {
                    edits.push(LabelEdit::ShowOnly(found.iter().map(|f| f.0).collect()));
                }
                if ui.small_button("show all").clicked() {
                    edits.push(LabelEdit::ShowAll);
                }
            });
        }
        egui::Grid::new("labels found")
            .num_columns(4)
            .show(ui, |ui| {
                for (value, label) in found.iter().take(LISTED) {
                    let mut l = label.clone();
                    ui.checkbox(&mut l.shown, format!("{value} {}", l.name));
                    egui::color_picker::color_edit_button_srgb(ui, &mut l.rgb);
                    ui.add(
                        egui::DragValue::new(&mut l.alpha)
                            .range(0.0..=1.0)
                            .speed(0.01)
                            .prefix("alpha "),
                    );
                    ui.end_row();
                    if l != *label {
                        edits.push(LabelEdit::Set(*value, l));
                    }
                }
            });
        if found.len() > LISTED {
            ui.small(format!("{} more: narrow the search", found.len() - LISTED));
        }
        for e in edits {
            self.apply_label_edit(i, e);
        }
    }

    fn apply_label_edit(&mut self, i: usize, e: LabelEdit) {
        match e {
            LabelEdit::Set(v, new) => self.edit_label(i, v, |l| *l = new),
            LabelEdit::ShowOnly(keep) => self.show_labels(i, |v| keep.contains(&v)),
            LabelEdit::ShowAll => self.show_labels(i, |_| true),
        }
    }

    /// Every label of layer i shown where `shown(value)` says.
    pub fn show_labels(&mut self, i: usize, shown: impl Fn(i64) -> bool) {
        let values: Vec<i64> = match self.layers.list.get(i).map(|l| &l.content) {
            Some(Content::Labels { table, .. }) => table.iter().map(|(v, _)| v).collect(),
            _ => return,
        };
        for v in values {
            self.edit_label(i, v, |l| l.shown = shown(v));
        }
    }
}
