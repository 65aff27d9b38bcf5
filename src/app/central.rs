//! The central view: the 3D picture (orbit by dragging, zoom with the wheel), the light dial, the
//! slice wireframe, and the compared picture beside it.

use super::cut_tool::{self, CutDrag, Projection};
use super::{App, Compare, Model};

/// How much of the 3D view's height or width a framed volume fills.
const FRAME_FILL: f64 = 0.9;

/// A drag that started on a picture: which of camera or light it orbits, and where the pointer
/// was last.
#[derive(Clone, Copy, Debug)]
pub(super) struct Orbit {
    button: egui::PointerButton,
    light: bool,
    last: egui::Pos2,
}

impl App {
    /// The 3D view (and the compared picture beside it) in the space `ui` has.
    pub(super) fn central_3d(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        let ppp = ctx.pixels_per_point();
        let avail = ui.available_size();
        let side = self.model.compare != Compare::Off;
        let w = if side { avail.x / 2.0 - 4.0 } else { avail.x };
        let size = egui::vec2(w.max(1.0), avail.y.max(1.0));
        let mut reset = false;
        let full = [
            ((size.x * ppp) as u32).max(1),
            ((size.y * ppp) as u32).max(1),
        ];
        // Anything dragged (the view, a cut handle, a slider, a TF point) draws the cheap
        // preview.
        let dragged = self.widgets.orbit.is_some()
            || self.widgets.cut_drag.is_some()
            || ctx.dragged_id().is_some();
        self.schedule.set_interacting(dragged);
        if let Err(e) = self.render(&ctx, full) {
            self.status = format!("error: {e}");
        }
        // A new volume, a reset or a named view: the bricks the TF shows framed to fill most
        // of the view (the next frame draws it).
        if self.reframe {
            // The renderer's own bricks: the render above gave it the model's TF.
            let mut boxes = self.views.renderer.shared().visible_bricks();
            if boxes.is_empty() {
                let e = glam::DVec3::from_array(self.volume.extent()) * 0.5;
                boxes.push((-e, e));
            }
            let c = &mut self.model.scene.camera;
            c.distance = c.framed_distance(&boxes, (size.x / size.y) as f64, FRAME_FILL);
            self.reframe = false;
            ctx.request_repaint();
        }
        let wire = self.model.show_wireframe.then(|| self.wireframe());
        let (main, second) = self.views.displayed();
        self.views.rects.clear();
        let mut pictures = Vec::new();
        let mut main_rect = None;
        ui.horizontal(|ui| {
            if main {
                let (rect, resp) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
                self.views.rects.push((rect, false));
                interact(ui, &mut self.model, &resp, &mut reset);
                pictures.push(resp.rect);
                main_rect = Some(resp.rect);
                light_dial(ui, &resp.rect, &self.model.scene);
                if self.model.show_cut {
                    let proj = Projection::new(&self.model.scene.camera, resp.rect);
                    let e = glam::DVec3::from_array(self.volume.extent());
                    cut_tool::paint(&ui.painter_at(resp.rect), &self.model.scene.cut, e, &proj);
                }
                let proj = Projection::new(&self.model.scene.camera, resp.rect);
                self.paint_planes(&ui.painter_at(resp.rect), &proj);
                self.pick_3d(ui, &resp, full);
                if let Some(lines) = &wire {
                    let p = ui.painter_at(resp.rect);
                    let map = |q: [f32; 2]| {
                        resp.rect.min
                            + egui::vec2(q[0] * resp.rect.width(), q[1] * resp.rect.height())
                    };
                    for (a, b) in lines {
                        p.line_segment(
                            [map(*a), map(*b)],
                            egui::Stroke::new(1.0, egui::Color32::GREEN),
                        );
                    }
                }
                if self.schedule.interacting() {
                    let n = self.shown.stats.as_ref().map_or(0, |s| s.slices);
                    ui.painter().text(
                        resp.rect.left_top() + egui::vec2(8.0, 8.0),
                        egui::Align2::LEFT_TOP,
                        format!("preview: {n} slices, half size, while dragging"),
                        egui::FontId::proportional(14.0),
                        egui::Color32::YELLOW,
                    );
                }
            }
            let diff = self.shown.diff.as_ref().map(|t| t.id());
            match self.model.compare {
                Compare::SideBySide(_) if self.model.show_difference && diff.is_some() => {
                    ui.add(egui::Image::new((diff.unwrap(), size)));
                }
                Compare::SideBySide(_) => {
                    if second {
                        let (rect, resp) =
                            ui.allocate_exact_size(size, egui::Sense::click_and_drag());
                        self.views.rects.push((rect, true));
                        interact(ui, &mut self.model, &resp, &mut reset);
                        pictures.push(resp.rect);
                    }
                }
                Compare::GroundTruth => {
                    let shown = if self.model.show_difference {
                        diff.filter(|_| self.shown.truth_psnr.is_some())
                    } else {
                        self.shown.truth_image.as_ref().map(|t| t.id())
                    };
                    match shown {
                        Some(id) => {
                            ui.add(egui::Image::new((id, size)));
                        }
                        None => {
                            ui.label("computing the ground truth…");
                        }
                    }
                }
                Compare::Off => {}
            }
        });
        let handles = main_rect.filter(|_| self.model.show_cut).map(|rect| {
            let e = glam::DVec3::from_array(self.volume.extent());
            (
                Projection::new(&self.model.scene.camera, rect),
                e,
                self.volume.dims,
            )
        });
        if reset {
            self.reset_view();
        }
        let drags = (&mut self.widgets.orbit, &mut self.widgets.cut_drag);
        orbit(ui, &mut self.model, &pictures, drags, handles.as_ref());
    }

    /// The first pass's slice polygons in view coordinates (0..1), for the wireframe overlay.
    fn wireframe(&self) -> Vec<([f32; 2], [f32; 2])> {
        let (w, h) = self.views.renderer.size();
        let m = self.shown.stats.as_ref().map_or(1, |s| s.spp).max(1) as usize;
        let clip = self.model.scene.camera.clip_from_world(w as f64 / h as f64);
        let to = |p: glam::DVec3| {
            let q = clip.project_point3(p);
            [(q.x * 0.5 + 0.5) as f32, (0.5 - q.y * 0.5) as f32]
        };
        let mut out = Vec::new();
        let stack = self.views.renderer.slice_stack();
        for i in 0..m.min(stack.count as usize) {
            for poly in stack.pieces(i) {
                for k in 0..poly.len() {
                    out.push((to(poly[k]), to(poly[(k + 1) % poly.len()])));
                }
            }
        }
        out
    }
}

/// The main picture's projection, the volume's extent and dims, where the cut's handles show.
type CutHandles = (Projection, glam::DVec3, [u32; 3]);

/// Drags that start on one of the `pictures` orbit the camera (left) or the light (right or
/// shift); a left press on one of the cut's handles (where they show) drags that instead. The
/// drag follows this frame's pointer events themselves, in order, so a press, moves and a
/// release that arrive within one frame (a fast flick, or a busy frame) still move by all of it.
fn orbit(
    ui: &egui::Ui,
    model: &mut Model,
    pictures: &[egui::Rect],
    (orbit, cut_drag): (&mut Option<Orbit>, &mut Option<CutDrag>),
    handles: Option<&CutHandles>,
) {
    ui.input(|i| {
        for e in &i.events {
            match *e {
                egui::Event::PointerButton {
                    pos,
                    button: egui::PointerButton::Primary,
                    pressed: true,
                    ..
                } if orbit.is_none()
                    && cut_drag.is_none()
                    && handles.is_some_and(|(p, ext, _)| {
                        cut_tool::grab(&model.scene.cut, *ext, p, pos).is_some()
                    }) =>
                {
                    let (p, ext, _) = handles.expect("checked above");
                    let handle = cut_tool::grab(&model.scene.cut, *ext, p, pos).expect("checked");
                    *cut_drag = Some(CutDrag { handle, last: pos });
                }
                egui::Event::PointerButton {
                    pos,
                    button: button @ (egui::PointerButton::Primary | egui::PointerButton::Secondary),
                    pressed: true,
                    modifiers,
                } if orbit.is_none()
                    && cut_drag.is_none()
                    && pictures.iter().any(|r| r.contains(pos)) =>
                {
                    let light = button == egui::PointerButton::Secondary || modifiers.shift;
                    *orbit = Some(Orbit { button, light, last: pos });
                }
                egui::Event::PointerMoved(pos)
                | egui::Event::PointerButton {
                    pos, pressed: false, ..
                } => {
                    if let (Some(d), Some((p, ext, dims))) = (cut_drag.as_mut(), handles) {
                        let (from, camera) = (d.last, model.scene.camera);
                        d.last = pos;
                        let cut = &mut model.scene.cut;
                        cut_tool::drag(cut, (*ext, *dims), &camera, p, d.handle, (from, pos));
                    }
                    if let egui::Event::PointerButton { pressed: false, .. } = *e {
                        *cut_drag = None;
                    }
                    if let Some(o) = orbit.as_mut() {
                        let d = pos - o.last;
                        o.last = pos;
                        if o.light {
                            model.orbit_light(d.x as f64, d.y as f64);
                        } else {
                            model.orbit_camera(d.x as f64, d.y as f64);
                        }
                    }
                    if let egui::Event::PointerButton { button, .. } = *e {
                        if orbit.is_some_and(|o| o.button == button) {
                            *orbit = None;
                        }
                    }
                }
                egui::Event::PointerGone => {
                    *orbit = None;
                    *cut_drag = None;
                }
                _ => {}
            }
        }
    });
}

/// The wheel zooms over a picture; a double-click resets the view.
fn interact(ui: &egui::Ui, model: &mut Model, resp: &egui::Response, reset: &mut bool) {
    if resp.double_clicked() {
        *reset = true;
    }
    if resp.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            model.zoom(scroll as f64 / 50.0);
        }
    }
}

/// A small dial in the view's corner: the arrow points where the light comes from, as seen
/// from the camera; hollow when the light is behind the volume (facing the camera). With soft
/// shadows a ring around its tip shows the spread: how far a shadow edge widens across the
/// volume (R after one world unit, on the dial's scale of one unit to its radius).
fn light_dial(ui: &egui::Ui, rect: &egui::Rect, scene: &crate::model::scene::Scene) {
    let (f, right, up) = scene.camera.basis();
    let l = scene.light.dir();
    let c = rect.right_bottom() - egui::vec2(40.0, 40.0);
    let p = ui.painter_at(*rect);
    p.circle_stroke(c, 28.0, egui::Stroke::new(1.0, egui::Color32::GRAY));
    let tip = c + 26.0 * egui::vec2(l.dot(right) as f32, -l.dot(up) as f32);
    let colour = egui::Color32::from_rgb(255, 220, 80);
    p.line_segment([c, tip], egui::Stroke::new(2.0, colour));
    if l.dot(f) > 0.0 {
        p.circle_stroke(tip, 5.0, egui::Stroke::new(2.0, colour));
    } else {
        p.circle_filled(tip, 5.0, colour);
    }
    if scene.soft_shadows > 0.0 {
        let spread = (26.0 * scene.soft_shadows as f32).clamp(0.0, 26.0);
        p.circle_stroke(
            tip,
            5.0 + spread,
            egui::Stroke::new(1.0, colour.gamma_multiply(0.6)),
        );
    }
    p.text(
        c + egui::vec2(0.0, 32.0),
        egui::Align2::CENTER_TOP,
        "light",
        egui::FontId::proportional(11.0),
        egui::Color32::GRAY,
    );
}
