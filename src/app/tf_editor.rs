//! Transfer-function editor: the volume's histogram (log scale) behind draggable opacity points,
//! a colour per point, add and remove points, presets, and TF JSON files.

use egui::{Color32, Pos2, Rect, Sense, Stroke};

use super::documents::Documents;
use crate::model::cut::Cut;
use crate::model::transfer::{TfFile, TransferFunction, PRESETS};

/// Editor state that is not the TF itself.
#[derive(Default)]
pub struct TfEditor {
    pub selected: Option<usize>,
    pub path: String,
}

fn to_screen(r: Rect, v: f64, a: f64) -> Pos2 {
    Pos2::new(
        r.left() + v as f32 * r.width(),
        r.bottom() - a as f32 * r.height(),
    )
}

fn from_screen(r: Rect, p: Pos2) -> (f64, f64) {
    (
        ((p.x - r.left()) / r.width()).clamp(0.0, 1.0) as f64,
        ((r.bottom() - p.y) / r.height()).clamp(0.0, 1.0) as f64,
    )
}

impl TfEditor {
    /// Draws the editor; returns true when the TF changed. `preset` names the TF while it is
    /// unedited. The scene's cut is saved beside the TF, and a file that carries one restores it.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        (tf, cut): (&mut TransferFunction, &mut Cut),
        preset: &mut String,
        histogram: &[u64],
        vol: &crate::volume::Volume,
        status: &mut String,
    ) -> bool {
        let mut changed = self.presets(ui, tf, preset, vol);
        changed |= self.canvas(ui, tf, histogram);
        ui.label("drag points (value, opacity) · double-click to add");
        changed |= self.selected_point(ui, tf);
        changed |= self.files(ui, (tf, cut), preset, status);
        // An edited TF is no longer its preset.
        if changed && TransferFunction::preset_for(preset, vol).ok().as_ref() != Some(tf) {
            *preset = "custom".into();
        }
        changed
    }

    /// The preset menu; true when a preset was picked.
    fn presets(
        &mut self,
        ui: &mut egui::Ui,
        tf: &mut TransferFunction,
        preset: &mut String,
        vol: &crate::volume::Volume,
    ) -> bool {
        let mut chosen = preset.clone();
        egui::ComboBox::from_label("transfer function")
            .selected_text(chosen.as_str())
            .show_ui(ui, |ui| {
                for p in PRESETS {
                    ui.selectable_value(&mut chosen, p.to_string(), *p);
                }
            });
        if chosen == *preset {
            return false;
        }
        match TransferFunction::preset_for(&chosen, vol) {
            Ok(t) => {
                *tf = t;
                *preset = chosen;
                self.selected = None;
                true
            }
            Err(_) => false,
        }
    }

    /// The histogram behind the opacity curve and its draggable points; true when a point
    /// moved or was added.
    fn canvas(&mut self, ui: &mut egui::Ui, tf: &mut TransferFunction, histogram: &[u64]) -> bool {
        let width = ui.available_width().max(100.0);
        let (resp, painter) = ui.allocate_painter(egui::vec2(width, 140.0), Sense::click());
        resp.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "tf editor"));
        let r = resp.rect.shrink(4.0);
        painter.rect_filled(resp.rect, 2.0, Color32::from_gray(20));
        paint_histogram(&painter, r, histogram);
        // The alpha curve, coloured by each point's colour.
        let pts: Vec<Pos2> = tf.points.iter().map(|p| to_screen(r, p[0], p[4])).collect();
        let ends = [
            Pos2::new(r.left(), pts[0].y),
            Pos2::new(r.right(), pts[pts.len() - 1].y),
        ];
        painter.line_segment([ends[0], pts[0]], Stroke::new(1.5, Color32::WHITE));
        painter.line_segment(
            [pts[pts.len() - 1], ends[1]],
            Stroke::new(1.5, Color32::WHITE),
        );
        for w in pts.windows(2) {
            painter.line_segment([w[0], w[1]], Stroke::new(1.5, Color32::WHITE));
        }
        let mut changed = self.drag_points(ui, &resp, &painter, tf, &pts, r);
        // Double-click on empty space adds a point there, coloured as the TF is there.
        if resp.double_clicked() {
            if let Some(pos) = resp.interact_pointer_pos() {
                let (v, a) = from_screen(r, pos);
                let s = tf.eval(v);
                let at = tf.points.partition_point(|p| p[0] <= v);
                tf.points.insert(at, [v, s.rgb[0], s.rgb[1], s.rgb[2], a]);
                self.selected = Some(at);
                changed = true;
            }
        }
        changed
    }

    /// The TF's points at `pts` on the canvas `r`, each selectable and draggable between its
    /// neighbours; true when one moved.
    fn drag_points(
        &mut self,
        ui: &mut egui::Ui,
        resp: &egui::Response,
        painter: &egui::Painter,
        tf: &mut TransferFunction,
        pts: &[Pos2],
        r: Rect,
    ) -> bool {
        let mut drag_to: Option<(usize, Pos2)> = None;
        for (i, &p) in pts.iter().enumerate() {
            let id = resp.id.with(("tf point", i));
            let pr = ui.interact(
                Rect::from_center_size(p, egui::vec2(14.0, 14.0)),
                id,
                Sense::click_and_drag(),
            );
            if pr.clicked() || pr.drag_started() {
                self.selected = Some(i);
            }
            if pr.dragged() {
                if let Some(pos) = pr.interact_pointer_pos() {
                    drag_to = Some((i, pos));
                }
            }
            let q = tf.points[i];
            let fill = Color32::from_rgb(
                (q[1] * 255.0) as u8,
                (q[2] * 255.0) as u8,
                (q[3] * 255.0) as u8,
            );
            let ring = if self.selected == Some(i) {
                Color32::YELLOW
            } else {
                Color32::BLACK
            };
            painter.circle(p, 5.0, fill, Stroke::new(2.0, ring));
        }
        let Some((i, pos)) = drag_to else {
            return false;
        };
        let (mut v, a) = from_screen(r, pos);
        // Points keep their order: a point moves between its neighbours.
        if i > 0 {
            v = v.max(tf.points[i - 1][0]);
        }
        if i + 1 < tf.points.len() {
            v = v.min(tf.points[i + 1][0]);
        }
        tf.points[i][0] = v;
        tf.points[i][4] = a;
        true
    }

    /// The selected point's colour and a button to remove it; true when either changed the TF.
    fn selected_point(&mut self, ui: &mut egui::Ui, tf: &mut TransferFunction) -> bool {
        let Some(i) = self.selected.filter(|&i| i < tf.points.len()) else {
            return false;
        };
        let mut changed = false;
        ui.horizontal(|ui| {
            let p = &mut tf.points[i];
            let mut rgb = [p[1] as f32, p[2] as f32, p[3] as f32];
            ui.label(format!("point {i}: v {:.3}, alpha {:.3}", p[0], p[4]));
            if ui.color_edit_button_rgb(&mut rgb).changed() {
                p[1] = rgb[0] as f64;
                p[2] = rgb[1] as f64;
                p[3] = rgb[2] as f64;
                changed = true;
            }
            if tf.points.len() > 1 && ui.button("remove").clicked() {
                tf.points.remove(i);
                self.selected = None;
                changed = true;
            }
        });
        changed
    }

    /// Saving and loading the TF (and the cut beside it) as JSON; true when one was loaded.
    fn files(
        &mut self,
        ui: &mut egui::Ui,
        (tf, cut): (&mut TransferFunction, &mut Cut),
        preset: &mut String,
        status: &mut String,
    ) -> bool {
        let mut changed = false;
        ui.horizontal(|ui| {
            let l = ui.label("TF file");
            ui.add(
                egui::TextEdit::singleline(&mut self.path)
                    .hint_text("tf.json")
                    .desired_width(110.0),
            )
            .labelled_by(l.id);
            if ui.button("save TF").clicked() {
                *status = Documents::save_tf(&self.path, tf, cut);
            }
            if ui.button("load TF").clicked() {
                match Documents::load_tf(&self.path) {
                    Ok(TfFile { tf: t, cut: c }) => {
                        *tf = t;
                        if let Some(c) = c {
                            *cut = c;
                        }
                        *preset = "custom".into();
                        self.selected = None;
                        changed = true;
                        *status = format!("loaded {}", self.path);
                    }
                    Err(e) => *status = format!("error: {e}"),
                }
            }
        });
        changed
    }
}

/// The volume's histogram on a log scale, so thin tissue classes show beside the air peak.
fn paint_histogram(painter: &egui::Painter, r: Rect, histogram: &[u64]) {
    let peak = histogram
        .iter()
        .map(|&c| ((c + 1) as f64).ln())
        .fold(0.0, f64::max)
        .max(1e-9);
    let n = histogram.len().max(1);
    for (i, &c) in histogram.iter().enumerate() {
        let h = ((c + 1) as f64).ln() / peak;
        let x0 = r.left() + r.width() * i as f32 / n as f32;
        let x1 = r.left() + r.width() * (i + 1) as f32 / n as f32;
        painter.rect_filled(
            Rect::from_min_max(
                Pos2::new(x0, r.bottom() - h as f32 * r.height()),
                Pos2::new(x1, r.bottom()),
            ),
            0.0,
            Color32::from_gray(70),
        );
    }
}
