//! The slice views' layer legend (issue 30): under the slice controls, each shown scalar layer's
//! colour bar over its range in physical units, its isodose levels marked in their line
//! colours (a dose), and the slice pictures in colour for tests.

use egui::{Color32, Rect, Sense, Stroke};

use super::App;
use crate::error::Result;
use crate::model::layers::Content;
use crate::render::slice_layers::{iso_levels, ISO_COLOURS};

/// Steps the bar is drawn in (a TF's colours change slowly over a range).
const BAR_STEPS: usize = 64;

fn colour(rgb: [f64; 3]) -> Color32 {
    let q = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    Color32::from_rgb(q(rgb[0]), q(rgb[1]), q(rgb[2]))
}

impl App {
    /// A colour bar for each shown scalar layer the slice views draw.
    pub(super) fn slice_layer_bars(&self, ui: &mut egui::Ui) {
        for l in self.gpu_layers().iter().filter(|l| l.opacity() > 0.0) {
            let Content::Scalar { tf } = &l.content else {
                continue;
            };
            let (lo, hi) = l.volume.range;
            let units = &l.volume.meta.units;
            ui.label(format!("{}: {lo:.4}..{hi:.4} {units}", l.name()));
            let (rect, _) = ui.allocate_exact_size(egui::vec2(180.0, 12.0), Sense::hover());
            let p = ui.painter_at(rect);
            let w = rect.width() / BAR_STEPS as f32;
            for i in 0..BAR_STEPS {
                let v = (i as f64 + 0.5) / BAR_STEPS as f64;
                let x = rect.left() + i as f32 * w;
                let r =
                    Rect::from_min_max(egui::pos2(x, rect.top()), egui::pos2(x + w, rect.bottom()));
                p.rect_filled(r, 0.0, colour(tf.eval(v).rgb));
            }
            let levels = iso_levels(l);
            for (i, &(_, _, n)) in levels.iter().enumerate() {
                let x = rect.left() + n as f32 * rect.width();
                let c = ISO_COLOURS[i].map(|c| c as f64);
                p.line_segment(
                    [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
                    Stroke::new(2.0, colour(c)),
                );
            }
            if !levels.is_empty() {
                let text: Vec<String> = levels
                    .iter()
                    .map(|(f, v, _)| format!("{:.0}% {v:.1}", f * 100.0))
                    .collect();
                ui.label(format!("isodose lines: {} {units}", text.join(", ")));
            }
        }
    }

    /// Slice view k's picture as shown, in colour (read back from the GPU; tests).
    pub fn slice_picture_rgba(&self, k: usize) -> Result<Option<image::RgbaImage>> {
        let Some(d) = self.slices.display(k) else {
            return Ok(None);
        };
        let ctx = self.views.renderer.context();
        let bytes = crate::gpu::readback::read_texture(ctx, d.texture(), 0, d.size[0], d.size[1])?;
        Ok(image::RgbaImage::from_raw(d.size[0], d.size[1], bytes))
    }
}
