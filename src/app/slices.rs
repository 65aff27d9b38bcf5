//! The linked 2D slice views beside the 3D view: axial, coronal and sagittal (radiological
//! layout and R/L/A/P/S/I labels where the file gives the patient's orientation, else the index
//! axes z, y, x), drawn on the GPU from the volume texture the 3D views read, at the voxels'
//! physical aspect. The wheel steps a slice, a click or drag moves the crosshair every view
//! follows, a right-drag changes the grey window (physical units), and the crop box and clip
//! planes show in each slice, the crop's edges and the planes' lines draggable there. The
//! layouts place them.

use egui::{Color32, Pos2, Rect, Sense, Stroke};

use super::display::{Display, DISPLAY_FORMAT};
use super::App;
use crate::error::Result;
use crate::gpu::uniforms::SliceViewUniforms;
use crate::render::slice_layers::SliceLayerUniforms;
use crate::render::slice_view::{SlicePainter, SliceTarget};
use crate::volume::orient::{SliceAxis, SliceLayout, Window};
use crate::volume::Volume;

/// The three views, in the order their colours and the layouts use.
pub const VIEW_AXES: [SliceAxis; 3] = SliceAxis::ANATOMICAL;
/// Each view's colour (its crosshair line in the others, its plane in the 3D view): Slicer's red
/// axial, green coronal, yellow sagittal.
pub const VIEW_COLOURS: [Color32; 3] = [
    Color32::from_rgb(235, 80, 70),
    Color32::from_rgb(90, 200, 90),
    Color32::from_rgb(235, 210, 70),
];
/// The six views along the world axes, (azimuth, elevation): shown as a radiologist expects
/// (world X the patient's left, Y superior, Z anterior) they are the anterior, posterior, left,
/// right, superior (anterior up) and inferior (the patient's right on the left, anterior up)
/// views.
pub const VIEWS: [(f64, f64); 6] = [
    (0.0, 0.0),
    (180.0, 0.0),
    (90.0, 0.0),
    (270.0, 0.0),
    (180.0, 89.9),
    (0.0, -89.9),
];
const VIEW_NAMES: [(&str, &str); 6] = [
    ("A", "anterior: the face"),
    ("P", "posterior"),
    ("L", "the patient's left"),
    ("R", "the patient's right"),
    ("S", "superior: from above, anterior up"),
    ("I", "inferior: from the feet, as axial slices are seen"),
];
const VIEW_AXIS_NAMES: [(&str, &str); 6] = [
    ("+Z", "from +Z (the file gives no patient orientation)"),
    ("-Z", "from -Z"),
    ("+X", "from +X"),
    ("-X", "from -X"),
    ("+Y", "from +Y, above"),
    ("-Y", "from -Y, below"),
];

/// How near (points) a press must be to a crop edge to drag it.
const GRAB: f32 = 6.0;

pub use crate::session::Layout;

/// What one view's picture was drawn for.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Drawn {
    generation: u64,
    index: u32,
    affine: (f64, f64),
    size: [u32; 2],
}

/// A drag that started on a slice view.
#[derive(Clone, Copy, Debug)]
enum SliceDrag {
    /// The crosshair follows the pointer in view k.
    Crosshair,
    /// The grey window: across changes its width, down its level.
    Window,
    /// A crop face, by its edge in a view.
    Face { axis: usize, upper: bool },
    /// Clip plane i, by its line in a view: it moves along its normal with the pointer.
    Plane(usize),
}

/// The slice views' state and pictures.
pub struct Slices {
    pub layout: Layout,
    /// The voxel every view crosses at.
    pub crosshair: [u32; 3],
    /// The grey window, physical units.
    pub window: Window,
    /// The three planes outlined in the 3D view.
    pub planes_in_3d: bool,
    gpu: Option<(SlicePainter, [SliceTarget; 3])>,
    displays: [Option<Display>; 3],
    drawn: [Option<Drawn>; 3],
    /// Where this frame placed each view's picture (points), for the window to draw.
    pub(super) rects: Vec<(Rect, usize)>,
    drag: Option<(usize, SliceDrag)>,
}

impl Slices {
    pub fn new(vol: &Volume) -> Slices {
        Slices {
            layout: Layout::ThreeD,
            crosshair: vol.dims.map(|d| d / 2),
            window: Window::full(vol),
            planes_in_3d: true,
            gpu: None,
            displays: [None, None, None],
            drawn: [None; 3],
            rects: Vec::new(),
            drag: None,
        }
    }

    /// A new volume: the crosshair at its middle, the window its range.
    pub fn reset_for(&mut self, vol: &Volume) {
        self.crosshair = vol.dims.map(|d| d / 2);
        self.window = Window::full(vol);
        self.drawn = [None; 3];
    }

    /// The crosshair, kept inside `dims`.
    pub fn set_crosshair(&mut self, v: [u32; 3], dims: [u32; 3]) {
        self.crosshair = std::array::from_fn(|i| v[i].min(dims[i].saturating_sub(1)));
    }

    /// View k's picture, where it has one.
    pub fn display(&self, k: usize) -> Option<&Display> {
        self.displays[k].as_ref()
    }

    /// Changes the window by a drag of (dx, dy) points: right widens, down lowers the level.
    pub fn drag_window(&mut self, dx: f32, dy: f32) {
        let w = (self.window.width() * (dx as f64 * 0.005).exp()).max(1e-6);
        let level = self.window.level() - dy as f64 * w * 0.0025;
        if let Ok(win) = Window::from_width_level(w, level) {
            self.window = win;
        }
    }
}

/// The voxel under `p` in a view's picture, where it is over it.
fn voxel_under(layout: &SliceLayout, rect: Rect, p: Pos2, app: &App) -> Option<[u32; 3]> {
    let (w, h) = layout.size();
    let f = (p - rect.min) / rect.size();
    if !(0.0..1.0).contains(&f.x) || !(0.0..1.0).contains(&f.y) {
        return None;
    }
    let (col, row) = ((f.x * w as f32) as u32, (f.y * h as f32) as u32);
    let index = app.slices.crosshair[layout.normal].min(layout.count() - 1);
    Some(layout.voxel(index, col.min(w - 1), row.min(h - 1)))
}

/// Where view k's picture lies in `cell`: the slice at its physical aspect, as large as fits.
fn picture_rect(layout: &SliceLayout, cell: Rect) -> Rect {
    let (w, h) = layout.size();
    let pw = w as f64 * layout.spacing[layout.across.axis];
    let ph = h as f64 * layout.spacing[layout.down.axis];
    let s = (cell.width() as f64 / pw).min(cell.height() as f64 / ph);
    Rect::from_center_size(cell.center(), egui::vec2((pw * s) as f32, (ph * s) as f32))
}

/// Where texture coordinate `f` along an image axis's index axis lies across the picture
/// (0..1 from its left or top edge): mirrored where the axis runs against the picture.
fn along(a: crate::volume::orient::ImageAxis, f: f32) -> f64 {
    let f = f.clamp(0.0, 1.0) as f64;
    if a.flip {
        1.0 - f
    } else {
        f
    }
}

impl App {
    /// The central area as the layout has it.
    pub(super) fn central(&mut self, ui: &mut egui::Ui) {
        // Only what this frame lays out is drawn (one slice view large: no 3D frame at all).
        self.slices.rects.clear();
        self.views.rects.clear();
        let full = ui.available_rect_before_wrap();
        match self.slices.layout {
            Layout::ThreeD => self.central_3d(ui),
            Layout::One(k) => {
                ui.allocate_rect(full, Sense::hover());
                self.slice_view(ui, k, full);
            }
            Layout::Quad => {
                let gap = 4.0;
                let (w, h) = ((full.width() - gap) / 2.0, (full.height() - gap) / 2.0);
                let cell = |c: f32, r: f32| {
                    Rect::from_min_size(
                        full.min + egui::vec2(c * (w + gap), r * (h + gap)),
                        egui::vec2(w.max(1.0), h.max(1.0)),
                    )
                };
                ui.allocate_rect(full, Sense::hover());
                ui.scope_builder(egui::UiBuilder::new().max_rect(cell(0.0, 0.0)), |ui| {
                    self.central_3d(ui)
                });
                for (k, (c, r)) in [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].into_iter().enumerate() {
                    self.slice_view(ui, k, cell(c, r));
                }
            }
        }
    }

    /// Slice view k in `cell`: its picture (drawn again only when it changed), the crosshair,
    /// the cut, the labels, and what the pointer does there.
    fn slice_view(&mut self, ui: &mut egui::Ui, k: usize, cell: Rect) {
        let vol = self.volume.clone();
        let layout = SliceLayout::of(VIEW_AXES[k], &vol);
        let rect = picture_rect(&layout, cell);
        let id = ui.scope_id().with(("slice view", k));
        let resp = ui.interact(cell, id, Sense::click_and_drag());
        // No fill: the picture is drawn into the window beneath egui (see `App::pictures`).
        if let Err(e) = self.draw_slice(ui.ctx().pixels_per_point(), k, &layout, rect) {
            self.status = format!("error: {e}");
        }
        self.slices.rects.push((rect, k));
        self.slice_input(ui, k, &layout, rect, &resp);
        self.slice_overlay(&ui.painter_at(cell), k, &layout, rect);
        // The values under the pointer: the base's and each layer's.
        if let Some(v) = resp
            .hover_pos()
            .and_then(|p| voxel_under(&layout, rect, p, self))
        {
            let line = super::slice_values::values_at(&vol, &self.layers.list, v);
            let at = cell.left_top() + egui::vec2(4.0, 4.0);
            let font = egui::FontId::proportional(13.0);
            let p = ui.painter_at(cell);
            p.text(at, egui::Align2::LEFT_TOP, line, font, Color32::WHITE);
        }
    }

    fn draw_slice(&mut self, ppp: f32, k: usize, layout: &SliceLayout, rect: Rect) -> Result<()> {
        let index = self.slices.crosshair[layout.normal].min(layout.count() - 1);
        let size = [
            ((rect.width() * ppp).round() as u32).max(1),
            ((rect.height() * ppp).round() as u32).max(1),
        ];
        let affine = self.slices.window.affine(&self.volume);
        let key = Drawn {
            generation: self.generation,
            index,
            affine,
            size,
        };
        if self.slices.drawn[k] == Some(key) {
            return Ok(());
        }
        let shared = self.views.renderer.shared();
        let ctx = shared.context().clone();
        let (painter, targets) = self.slices.gpu.get_or_insert_with(|| {
            let p = SlicePainter::new(shared, DISPLAY_FORMAT);
            let t = std::array::from_fn(|i| p.target(&ctx, &format!("slice view {i}")));
            (p, t)
        });
        Display::ensure(&mut self.slices.displays[k], size, &ctx);
        let d = self.slices.displays[k].as_ref().expect("made above");
        let u = SliceViewUniforms::new(layout, index, affine);
        let l = SliceLayerUniforms::new(&self.volume, shared.layers(), &u, size);
        painter.set_layers(&ctx, &targets[k], &l);
        painter.draw(shared, &targets[k], &d.view, &u)?;
        self.slices.drawn[k] = Some(key);
        Ok(())
    }

    fn slice_input(
        &mut self,
        ui: &egui::Ui,
        k: usize,
        layout: &SliceLayout,
        rect: Rect,
        resp: &egui::Response,
    ) {
        let dims = self.volume.dims;
        if resp.hovered() {
            let steps: i32 = ui.input(|i| {
                i.events
                    .iter()
                    .map(|e| match e {
                        egui::Event::MouseWheel { delta, .. } if delta.y > 0.0 => 1,
                        egui::Event::MouseWheel { delta, .. } if delta.y < 0.0 => -1,
                        _ => 0,
                    })
                    .sum()
            });
            if steps != 0 {
                let n = layout.normal;
                let v = self.slices.crosshair[n] as i64 + steps as i64;
                self.slices.crosshair[n] = v.clamp(0, dims[n] as i64 - 1) as u32;
            }
        }
        let pos = resp.interact_pointer_pos();
        if resp.drag_started() {
            // What was under the press, not where the pointer is once it counts as a drag.
            let origin = ui.input(|i| i.pointer.press_origin()).or(pos);
            let grab = origin.and_then(|p| self.crop_edge_at(layout, rect, p));
            let plane = origin.and_then(|p| self.plane_at(layout, rect, p));
            self.slices.drag = Some((
                k,
                if resp.dragged_by(egui::PointerButton::Secondary) {
                    SliceDrag::Window
                } else if let Some(i) = plane {
                    SliceDrag::Plane(i)
                } else if let Some((axis, upper)) = grab {
                    SliceDrag::Face { axis, upper }
                } else {
                    SliceDrag::Crosshair
                },
            ));
        }
        let dragging = self.slices.drag.filter(|d| d.0 == k && resp.dragged());
        match dragging.map(|d| d.1) {
            Some(SliceDrag::Window) => {
                let d = resp.drag_delta();
                self.slices.drag_window(d.x, d.y);
            }
            Some(SliceDrag::Face { axis, upper }) => {
                let d = resp.drag_delta();
                let (a, px) = if axis == layout.across.axis {
                    (layout.across, d.x / rect.width())
                } else {
                    (layout.down, d.y / rect.height())
                };
                let dt = if a.flip { -px } else { px } as f64;
                self.model.scene.cut.move_face(axis, upper, dt, dims);
            }
            Some(SliceDrag::Plane(i)) => {
                let d = resp.drag_delta();
                let u = SliceViewUniforms::new(layout, 0, (1.0, 0.0));
                let (du, dv) = ((d.x / rect.width()) as f64, (d.y / rect.height()) as f64);
                let step: [f64; 3] =
                    std::array::from_fn(|a| du * u.across[a] as f64 + dv * u.down[a] as f64);
                if let Some(p) = self.model.scene.cut.plane_mut(i) {
                    // Along the normal only: the plane follows the pointer, its point stays
                    // over the volume.
                    let n = glam::DVec3::from_array(p.normal).normalize();
                    let moved =
                        glam::DVec3::from_array(p.point) + n * n.dot(glam::DVec3::from_array(step));
                    p.point = moved
                        .clamp(glam::DVec3::splat(-0.5), glam::DVec3::splat(1.5))
                        .to_array();
                }
            }
            Some(SliceDrag::Crosshair) | None => {
                let moved = resp.clicked() || dragging.is_some();
                if let (true, Some(p)) = (moved, pos) {
                    self.move_crosshair(layout, rect, p);
                }
            }
        }
        if resp.drag_stopped() {
            self.slices.drag = None;
        }
    }

    /// The crosshair to the voxel under `p` in a view (its slice kept).
    fn move_crosshair(&mut self, layout: &SliceLayout, rect: Rect, p: Pos2) {
        let (w, h) = layout.size();
        let f = (p - rect.min) / rect.size();
        let col = ((f.x.clamp(0.0, 1.0) * w as f32) as u32).min(w - 1);
        let row = ((f.y.clamp(0.0, 1.0) * h as f32) as u32).min(h - 1);
        let index = self.slices.crosshair[layout.normal];
        let v = layout.voxel(index.min(layout.count() - 1), col, row);
        self.slices.set_crosshair(v, self.volume.dims);
    }

    /// The crop face whose edge in this view lies under `p`, where the slice crosses the crop.
    fn crop_edge_at(&self, layout: &SliceLayout, rect: Rect, p: Pos2) -> Option<(usize, bool)> {
        let cut = &self.model.scene.cut;
        if cut.uncropped() && !self.model.show_cut {
            return None;
        }
        let crop_rect = self.crop_rect(layout, rect)?;
        let mut best: Option<(f32, (usize, bool))> = None;
        for (a, horizontal) in [(layout.across, false), (layout.down, true)] {
            for upper in [false, true] {
                let t = cut.crop[2 * a.axis + upper as usize];
                let f = along(a, t as f32) as f32;
                let d = if horizontal {
                    let y = rect.min.y + f * rect.height();
                    let inside = p.x >= crop_rect.min.x - GRAB && p.x <= crop_rect.max.x + GRAB;
                    inside.then_some((p.y - y).abs())
                } else {
                    let x = rect.min.x + f * rect.width();
                    let inside = p.y >= crop_rect.min.y - GRAB && p.y <= crop_rect.max.y + GRAB;
                    inside.then_some((p.x - x).abs())
                };
                if let Some(d) = d.filter(|d| *d <= GRAB) {
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, (a.axis, upper)));
                    }
                }
            }
        }
        best.map(|b| b.1)
    }

    /// The clip plane whose line in this view passes within reach of `p`.
    fn plane_at(&self, layout: &SliceLayout, rect: Rect, p: Pos2) -> Option<usize> {
        let index = self.slices.crosshair[layout.normal].min(layout.count() - 1);
        let map = |q: [f64; 2]| {
            rect.min + egui::vec2(q[0] as f32 * rect.width(), q[1] as f32 * rect.height())
        };
        let dist = |a: Pos2, b: Pos2| {
            let (ab, ap) = (b - a, p - a);
            let t = (ap.dot(ab) / ab.length_sq().max(1e-6)).clamp(0.0, 1.0);
            (a + ab * t).distance(p)
        };
        self.model
            .scene
            .cut
            .planes()
            .iter()
            .enumerate()
            .filter_map(|(i, pl)| {
                let s = plane_segment(layout, index, pl)?;
                Some((dist(map(s[0]), map(s[1])), i))
            })
            .filter(|(d, _)| *d <= GRAB)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i)
    }

    /// The crop box where it crosses view `layout`'s slice, in screen points (None where the
    /// slice lies outside it).
    fn crop_rect(&self, layout: &SliceLayout, rect: Rect) -> Option<Rect> {
        let c = &self.model.scene.cut.crop;
        let n = layout.normal;
        let t = (self.slices.crosshair[n] as f64 + 0.5) / layout.dims[n] as f64;
        if t < c[2 * n] || t > c[2 * n + 1] {
            return None;
        }
        let span = |a: crate::volume::orient::ImageAxis| {
            let (x0, x1) = (
                along(a, c[2 * a.axis] as f32),
                along(a, c[2 * a.axis + 1] as f32),
            );
            (x0.min(x1) as f32, x0.max(x1) as f32)
        };
        let (u0, u1) = span(layout.across);
        let (v0, v1) = span(layout.down);
        Some(Rect::from_min_max(
            rect.min + egui::vec2(u0 * rect.width(), v0 * rect.height()),
            rect.min + egui::vec2(u1 * rect.width(), v1 * rect.height()),
        ))
    }

    /// The crosshair lines (in the other views' colours), the cut, the edge labels and the
    /// slice's number.
    fn slice_overlay(&self, p: &egui::Painter, k: usize, layout: &SliceLayout, rect: Rect) {
        let (w, h) = layout.size();
        let (col, row, index) = layout.pixel(self.slices.crosshair);
        let x = rect.min.x + (col as f32 + 0.5) / w as f32 * rect.width();
        let y = rect.min.y + (row as f32 + 0.5) / h as f32 * rect.height();
        // The vertical line is the view whose normal runs across this one, the horizontal the
        // one whose normal runs down it.
        let colour_of = |axis: usize| {
            (0..3)
                .find(|&j| j != k && SliceLayout::of(VIEW_AXES[j], &self.volume).normal == axis)
                .map_or(Color32::WHITE, |j| VIEW_COLOURS[j])
        };
        let thin = |c: Color32| Stroke::new(1.0, c.gamma_multiply(0.8));
        p.line_segment(
            [Pos2::new(x, rect.min.y), Pos2::new(x, rect.max.y)],
            thin(colour_of(layout.across.axis)),
        );
        p.line_segment(
            [Pos2::new(rect.min.x, y), Pos2::new(rect.max.x, y)],
            thin(colour_of(layout.down.axis)),
        );
        p.rect_stroke(
            rect,
            0.0,
            Stroke::new(1.5, VIEW_COLOURS[k]),
            egui::StrokeKind::Outside,
        );
        let cut = &self.model.scene.cut;
        let cut_colour = Color32::from_rgb(90, 200, 255);
        if !cut.uncropped() || self.model.show_cut {
            if let Some(c) = self.crop_rect(layout, rect) {
                p.rect_stroke(
                    c,
                    0.0,
                    Stroke::new(1.5, cut_colour),
                    egui::StrokeKind::Middle,
                );
            }
        }
        for plane in cut.planes() {
            if let Some(seg) = plane_segment(layout, index, plane) {
                let map = |q: [f64; 2]| {
                    rect.min + egui::vec2(q[0] as f32 * rect.width(), q[1] as f32 * rect.height())
                };
                p.line_segment([map(seg[0]), map(seg[1])], Stroke::new(1.5, Color32::GOLD));
            }
        }
        let font = egui::FontId::proportional(14.0);
        let text = |pos: Pos2, align: egui::Align2, s: &str| {
            p.text(
                pos,
                align,
                s,
                font.clone(),
                Color32::from_rgb(255, 220, 120),
            );
        };
        let names = |a: crate::volume::orient::ImageAxis| {
            let n = ["x", "y", "z"][a.axis];
            if a.flip {
                (format!("+{n}"), format!("{n}=0"))
            } else {
                (format!("{n}=0"), format!("+{n}"))
            }
        };
        let [l, r, t, b] = match layout.labels {
            Some(l) => l.map(|c| c.to_string()),
            None => {
                let (a0, a1) = names(layout.across);
                let (d0, d1) = names(layout.down);
                [a0, a1, d0, d1]
            }
        };
        // Each edge's letter, 4 points in from its middle.
        for (at, inward, align, s) in [
            (
                rect.left_center(),
                egui::vec2(4.0, 0.0),
                egui::Align2::LEFT_CENTER,
                &l,
            ),
            (
                rect.right_center(),
                egui::vec2(-4.0, 0.0),
                egui::Align2::RIGHT_CENTER,
                &r,
            ),
            (
                rect.center_top(),
                egui::vec2(0.0, 4.0),
                egui::Align2::CENTER_TOP,
                &t,
            ),
            (
                rect.center_bottom(),
                egui::vec2(0.0, -4.0),
                egui::Align2::CENTER_BOTTOM,
                &b,
            ),
        ] {
            text(at + inward, align, s);
        }
        let win = self.slices.window;
        text(
            p.clip_rect().left_bottom() + egui::vec2(4.0, -4.0),
            egui::Align2::LEFT_BOTTOM,
            &format!(
                "{} {}/{} · W {:.0} L {:.0}",
                // Without a patient orientation the plane is named by its index axis.
                if layout.labels.is_some() {
                    VIEW_AXES[k].name()
                } else {
                    ["x", "y", "z"][layout.normal]
                },
                index + 1,
                layout.count(),
                win.width(),
                win.level()
            ),
        );
    }

    /// The three slice planes through the crosshair, outlined in their colours in the 3D view.
    pub(super) fn paint_planes(&self, painter: &egui::Painter, proj: &super::cut_tool::Projection) {
        if !self.slices.layout.has_slices() || !self.slices.planes_in_3d {
            return;
        }
        let e = glam::DVec3::from_array(self.volume.extent());
        for k in 0..3 {
            let layout = SliceLayout::of(VIEW_AXES[k], &self.volume);
            let n = layout.normal;
            let t = (self.slices.crosshair[n] as f64 + 0.5) / layout.dims[n] as f64;
            let corner = |u: f64, v: f64| {
                let mut c = glam::DVec3::ZERO;
                c[n] = t;
                c[layout.across.axis] = u;
                c[layout.down.axis] = v;
                (c - 0.5) * e
            };
            let pts: Vec<Pos2> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]
                .iter()
                .filter_map(|&(u, v)| proj.to_screen(corner(u, v)))
                .collect();
            if pts.len() == 5 {
                painter.add(egui::Shape::line(pts, Stroke::new(1.5, VIEW_COLOURS[k])));
            }
        }
    }

    /// The six views along the axes (named by the patient where the volume is shown as a
    /// radiologist expects), the layout, window and crosshair controls.
    pub(super) fn slice_controls(&mut self, ui: &mut egui::Ui) {
        let anatomical =
            crate::volume::orient::Anatomy::of(&self.volume.meta).is_some_and(|a| a.is_display());
        ui.horizontal(|ui| {
            ui.label("view from");
            for (i, &(az, el)) in VIEWS.iter().enumerate() {
                let (name, tip) = if anatomical {
                    VIEW_NAMES[i]
                } else {
                    VIEW_AXIS_NAMES[i]
                };
                if ui.button(name).on_hover_text(tip).clicked() {
                    self.look_from(az, el);
                }
            }
        });
        let s = &mut self.slices;
        ui.horizontal(|ui| {
            ui.label("layout");
            for l in Layout::ALL {
                ui.selectable_value(&mut s.layout, l, l.name());
            }
        });
        if !s.layout.has_slices() {
            return;
        }
        ui.horizontal(|ui| {
            ui.label("window");
            if ui.button("full").clicked() {
                s.window = Window::full(&self.volume);
            }
            if self.volume.meta.hounsfield {
                for (name, _, _) in Window::PRESETS {
                    if ui.button(name).clicked() {
                        s.window = Window::preset(name).expect("a preset by its name");
                    }
                }
            }
        });
        let unit = if self.volume.meta.hounsfield {
            " HU"
        } else {
            ""
        };
        ui.label(format!(
            "W {:.1} L {:.1}{unit} (right-drag a slice to change)",
            s.window.width(),
            s.window.level()
        ));
        let [x, y, z] = s.crosshair;
        ui.label(format!(
            "crosshair voxel {x}, {y}, {z} (click a slice; wheel: next slice)"
        ));
        ui.checkbox(&mut s.planes_in_3d, "slice planes in the 3D view");
        self.slice_layer_bars(ui);
    }
}

/// Where clip plane `plane` crosses slice `index` of `layout`, as a segment in picture
/// fractions (0..1 across and down); None where it misses the picture.
fn plane_segment(
    layout: &SliceLayout,
    index: u32,
    plane: &crate::model::cut::ClipPlane,
) -> Option<[[f64; 2]; 2]> {
    let u = SliceViewUniforms::new(layout, index, (1.0, 0.0));
    let dot = |a: [f32; 4]| (0..3).map(|i| a[i] as f64 * plane.normal[i]).sum::<f64>();
    let np: f64 = (0..3).map(|i| plane.normal[i] * plane.point[i]).sum();
    // n . (o + u A + v D) = n . p: a + b u + c v = 0.
    let (a, b, c) = (dot(u.origin) - np, dot(u.across), dot(u.down));
    let mut pts: Vec<[f64; 2]> = Vec::new();
    for (fixed_u, f) in [(true, 0.0), (true, 1.0), (false, 0.0), (false, 1.0)] {
        let q = if fixed_u {
            (c.abs() > 1e-12).then(|| [f, -(a + b * f) / c])
        } else {
            (b.abs() > 1e-12).then(|| [-(a + c * f) / b, f])
        };
        if let Some(q) = q.filter(|q| q.iter().all(|x| (-1e-9..=1.0 + 1e-9).contains(x))) {
            if !pts
                .iter()
                .any(|p| (p[0] - q[0]).abs() + (p[1] - q[1]).abs() < 1e-9)
            {
                pts.push(q);
            }
        }
    }
    (pts.len() >= 2).then(|| [pts[0], pts[1]])
}
