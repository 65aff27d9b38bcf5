//! A scalar layer's own controls in the layers panel (issue 30): its TF (a preset or a TF
//! file), the window its TF spans (its range, in the file's physical units: Gy for a dose) and
//! the iso levels its slice views draw. A new TF or range reads the layer again from its spec,
//! as a session would; iso levels change what the slice views draw, not the layer.

use super::App;
use crate::model::layers::{parse_iso_levels, IsoLevel, Layer, LayerSpec, WASH_PRESET};
use crate::model::transfer::PRESETS;

/// What the panel's fields hold for one scalar layer until they are applied.
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct ScalarFields {
    /// A TF file's path typed in.
    tf_file: String,
    /// The range as edited (None: not yet read from the layer).
    range: Option<(f64, f64)>,
    /// The iso levels as typed (None: not yet read from the layer).
    iso: Option<String>,
    /// The layer's spec the fields were read from: another (a session, a reload, a layer
    /// removed before it) reads them again.
    of: Option<LayerSpec>,
}

fn iso_text(levels: &[IsoLevel]) -> String {
    let words: Vec<String> = levels.iter().map(IsoLevel::to_string).collect();
    words.join(" ")
}

impl App {
    /// Layer i's TF, range and iso levels (a scalar layer).
    pub(super) fn scalar_controls(&mut self, ui: &mut egui::Ui, i: usize, f: &mut ScalarFields) {
        let l = &self.layers.list[i];
        let units = l.volume.meta.units.clone();
        let spec = l.spec.clone();
        let range = l.volume.range;
        if f.of.as_ref() != Some(&spec) {
            (f.range, f.iso, f.of) = (None, None, Some(spec.clone()));
        }
        let current = spec.tf.clone().unwrap_or_else(|| WASH_PRESET.into());
        let mut chosen = current.clone();
        egui::ComboBox::from_label("layer TF")
            .selected_text(chosen.as_str())
            .show_ui(ui, |ui| {
                for p in PRESETS {
                    ui.selectable_value(&mut chosen, p.to_string(), *p);
                }
            });
        let mut load_file = false;
        ui.horizontal(|ui| {
            let l = ui.label("TF file");
            let r = ui
                .add(
                    egui::TextEdit::singleline(&mut f.tf_file)
                        .hint_text("dose_tf.json")
                        .desired_width(110.0),
                )
                .labelled_by(l.id);
            let entered = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            load_file = (ui.small_button("load").clicked() || entered) && !f.tf_file.is_empty();
        });
        let (mut lo, mut hi) = *f.range.get_or_insert(range);
        let mut apply_range = false;
        ui.horizontal(|ui| {
            ui.label(format!("range ({units})"));
            let speed = ((range.1 - range.0).abs() / 200.0).max(1e-6);
            ui.add(egui::DragValue::new(&mut lo).speed(speed).prefix("from "));
            ui.add(egui::DragValue::new(&mut hi).speed(speed).prefix("to "));
            apply_range = ui
                .add_enabled((lo, hi) != range, egui::Button::new("apply").small())
                .clicked();
        });
        f.range = Some((lo, hi));
        let iso = f.iso.get_or_insert_with(|| iso_text(&spec.iso));
        let mut apply_iso = false;
        ui.horizontal(|ui| {
            let l = ui.label("iso levels");
            let r = ui
                .add(
                    egui::TextEdit::singleline(iso)
                        .hint_text("20% 40% 60% 80% 95%")
                        .desired_width(130.0),
                )
                .labelled_by(l.id)
                .on_hover_text(format!(
                    "values in {units} or percentages of the range's maximum; empty: a dose's \
                     20, 40, 60, 80 and 95%"
                ));
            apply_iso = r.lost_focus() && *iso != iso_text(&spec.iso);
        });
        if chosen != current {
            self.reload_layer(
                i,
                LayerSpec {
                    tf: Some(chosen),
                    ..spec.clone()
                },
            );
        } else if load_file {
            let tf = Some(f.tf_file.trim().to_string());
            self.reload_layer(i, LayerSpec { tf, ..spec.clone() });
        }
        if apply_range {
            let spec = LayerSpec {
                range: Some((lo, hi)),
                ..self.layers.list[i].spec.clone()
            };
            // A refused range leaves the field as typed, for the user to mend.
            if self.reload_layer(i, spec) {
                f.range = Some(self.layers.list[i].volume.range);
            }
        }
        if apply_iso {
            let text = f.iso.clone().unwrap_or_default();
            self.set_layer_iso(i, &text);
        }
    }

    /// Layer i read again from `spec` (a new TF or range); whether it was. A file that cannot
    /// be read leaves the layer as it was, said in the status line.
    pub fn reload_layer(&mut self, i: usize, spec: LayerSpec) -> bool {
        match Layer::load(&self.volume, &spec) {
            Ok(l) => {
                self.status = format!("layer {}: {spec}", l.name());
                if let Some(slot) = self.layers.list.get_mut(i) {
                    *slot = l;
                    self.upload_layers();
                }
                true
            }
            Err(e) => {
                self.status = format!("error: {e}");
                false
            }
        }
    }

    /// Layer i's iso levels from the text of its field (`20% 57`, spaces or colons): the slice
    /// views' lines, kept in its spec (sessions). A bad level is said and changes nothing.
    pub fn set_layer_iso(&mut self, i: usize, text: &str) {
        let levels = match parse_iso_levels(text) {
            Ok(v) => v,
            Err(e) => {
                self.status = format!("error: iso levels: {e}");
                return;
            }
        };
        if let Some(l) = self.layers.list.get_mut(i) {
            l.spec.iso = levels;
            self.status = format!("layer {}: iso levels {}", l.name(), iso_text(&l.spec.iso));
            self.layer_uniforms();
        }
    }
}
