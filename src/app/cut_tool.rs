//! The cut in the viewer: its panel (the crop's six faces as sliders; clip planes added, removed,
//! flipped, moved along their normal, aligned with the view) and, in the 3D view, the outlines of
//! the crop box and the planes with handles to drag: a crop face's centre moves that face, a
//! plane's centre moves it along its normal, the tip of its normal turns it.

use glam::{DMat4, DVec3, DVec4};

use super::App;
use crate::model::cut::{ClipPlane, Cut, MAX_PLANES};
use crate::model::scene::Camera;

/// How near (points) a press must be to a handle to take it.
const GRAB: f32 = 10.0;
/// A plane's normal arrow, in world units (the box's longest side is 1).
const ARROW: f64 = 0.25;

/// What a handle moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Handle {
    /// A crop face: its axis and whether it is the upper one.
    Face { axis: usize, upper: bool },
    /// Plane i along its normal.
    Move(usize),
    /// Plane i's normal, by its tip.
    Turn(usize),
}

/// A handle being dragged, and where the pointer was last.
#[derive(Clone, Copy, Debug)]
pub(super) struct CutDrag {
    pub handle: Handle,
    pub last: egui::Pos2,
}

/// Where world points land in a picture on screen, and back.
pub(super) struct Projection {
    clip: DMat4,
    rect: egui::Rect,
}

impl Projection {
    pub fn new(camera: &Camera, rect: egui::Rect) -> Self {
        let aspect = (rect.width() / rect.height().max(1.0)) as f64;
        Projection {
            clip: camera.clip_from_world(aspect),
            rect,
        }
    }

    /// The point on screen; None behind the eye.
    pub fn to_screen(&self, p: DVec3) -> Option<egui::Pos2> {
        let q = self.clip * p.extend(1.0);
        if q.w <= 1e-9 {
            return None;
        }
        let (x, y) = (q.x / q.w, q.y / q.w);
        Some(egui::pos2(
            self.rect.left() + ((x * 0.5 + 0.5) as f32) * self.rect.width(),
            self.rect.top() + ((0.5 - y * 0.5) as f32) * self.rect.height(),
        ))
    }

    /// The world point under `pos` on the plane through `at` facing the camera along `forward`.
    fn unproject(&self, pos: egui::Pos2, at: DVec3, forward: DVec3) -> Option<DVec3> {
        let x = ((pos.x - self.rect.left()) / self.rect.width()) as f64 * 2.0 - 1.0;
        let y = 1.0 - ((pos.y - self.rect.top()) / self.rect.height()) as f64 * 2.0;
        let inv = self.clip.inverse();
        let point = |z: f64| {
            let p = inv * DVec4::new(x, y, z, 1.0);
            p.truncate() / p.w
        };
        let (a, b) = (point(0.0), point(1.0));
        let d = b - a;
        let nd = forward.dot(d);
        (nd.abs() > 1e-12).then(|| a + d * (forward.dot(at - a) / nd))
    }

    /// Screen motion `delta` as a world distance along `dir` from `at` (the motion's part along
    /// where `dir` points on screen).
    fn along(&self, at: DVec3, dir: DVec3, delta: egui::Vec2) -> f64 {
        let step = 0.05;
        let (Some(a), Some(b)) = (self.to_screen(at), self.to_screen(at + dir * step)) else {
            return 0.0;
        };
        let v = b - a;
        let len2 = v.length_sq();
        if len2 < 1e-6 {
            return 0.0;
        }
        (delta.dot(v) / len2) as f64 * step
    }
}

/// A plane's point and unit normal in the world of a volume whose box is `[-e/2, e/2]`.
fn world_plane(p: &ClipPlane, e: DVec3) -> (DVec3, DVec3) {
    let c = (DVec3::from_array(p.point) - 0.5) * e;
    let n = (DVec3::from_array(p.normal) / e).normalize();
    (c, n)
}

/// The texture-space normal of a world normal (the inverse of [`world_plane`]'s).
fn texture_normal(n: DVec3, e: DVec3) -> [f64; 3] {
    (n * e).normalize().to_array()
}

/// Where the handles are on screen.
pub(super) fn handles(cut: &Cut, e: DVec3, proj: &Projection) -> Vec<(Handle, egui::Pos2)> {
    let r = cut.region(e);
    let centre = 0.5 * (r.lo + r.hi);
    let mut out = Vec::new();
    for axis in 0..3 {
        for upper in [false, true] {
            let mut c = centre;
            c[axis] = if upper { r.hi[axis] } else { r.lo[axis] };
            if let Some(p) = proj.to_screen(c) {
                out.push((Handle::Face { axis, upper }, p));
            }
        }
    }
    for (i, p) in cut.planes().iter().enumerate() {
        let (c, n) = world_plane(p, e);
        if let Some(s) = proj.to_screen(c) {
            out.push((Handle::Move(i), s));
        }
        if let Some(s) = proj.to_screen(c + n * ARROW) {
            out.push((Handle::Turn(i), s));
        }
    }
    out
}

/// The handle a press at `pos` takes, if it is near one. A normal's tip wins over handles
/// under it: a plane facing the viewer has its tip on its centre, and the offset slider moves
/// it as well.
pub(super) fn grab(cut: &Cut, e: DVec3, proj: &Projection, pos: egui::Pos2) -> Option<Handle> {
    let rank = |h: &Handle, d: f32| match h {
        Handle::Turn(_) => d - GRAB,
        _ => d,
    };
    handles(cut, e, proj)
        .into_iter()
        .map(|(h, p)| (h, p.distance(pos)))
        .filter(|(_, d)| *d <= GRAB)
        .min_by(|a, b| rank(&a.0, a.1).total_cmp(&rank(&b.0, b.1)))
        .map(|(h, _)| h)
}

/// Moves what `handle` holds by the pointer's motion from `from` to `to`. Crop faces keep at
/// least a voxel between them; a plane's point stays within half a volume of the box.
pub(super) fn drag(
    cut: &mut Cut,
    (e, dims): (DVec3, [u32; 3]),
    camera: &Camera,
    proj: &Projection,
    handle: Handle,
    (from, to): (egui::Pos2, egui::Pos2),
) {
    let r = cut.region(e);
    match handle {
        Handle::Face { axis, upper } => {
            let mut c = 0.5 * (r.lo + r.hi);
            c[axis] = if upper { r.hi[axis] } else { r.lo[axis] };
            let mut u = DVec3::ZERO;
            u[axis] = 1.0;
            let d = proj.along(c, u, to - from) / e[axis];
            cut.move_face(axis, upper, d, dims);
        }
        Handle::Move(i) => {
            let Some(p) = cut.plane_mut(i) else { return };
            let (c, n) = world_plane(p, e);
            let c = c + n * proj.along(c, n, to - from);
            p.point = (c / e + 0.5)
                .clamp(DVec3::splat(-0.5), DVec3::splat(1.5))
                .to_array();
        }
        Handle::Turn(i) => {
            let Some(p) = cut.plane_mut(i) else { return };
            let (c, n) = world_plane(p, e);
            let (forward, _, _) = camera.basis();
            let Some(tip) = proj.unproject(to, c + n * ARROW, forward) else {
                return;
            };
            let arm = tip - c;
            if arm.length() > 1e-3 {
                p.normal = texture_normal(arm.normalize(), e);
            }
        }
    }
}

/// The crop box's edges and each plane's outline where it cuts the crop box, and the handles.
pub(super) fn paint(painter: &egui::Painter, cut: &Cut, e: DVec3, proj: &Projection) {
    let r = cut.region(e);
    let box_colour = egui::Color32::from_rgb(90, 200, 255);
    let line = |a: DVec3, b: DVec3, colour| {
        if let (Some(p), Some(q)) = (proj.to_screen(a), proj.to_screen(b)) {
            painter.line_segment([p, q], egui::Stroke::new(1.0, colour));
        }
    };
    let corner = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { r.lo.x } else { r.hi.x },
            if i & 2 == 0 { r.lo.y } else { r.hi.y },
            if i & 4 == 0 { r.lo.z } else { r.hi.z },
        )
    };
    for i in 0..8 {
        for bit in [1, 2, 4] {
            if i & bit == 0 {
                line(corner(i), corner(i | bit), box_colour);
            }
        }
    }
    let plane_colour = egui::Color32::from_rgb(255, 140, 60);
    for p in cut.planes() {
        let (c, n) = world_plane(p, e);
        let outline = crate::slicer::cut_aabb(r.lo, r.hi, n, n.dot(c));
        for k in 0..outline.len() {
            line(outline[k], outline[(k + 1) % outline.len()], plane_colour);
        }
        line(c, c + n * ARROW, plane_colour);
    }
    for (h, p) in handles(cut, e, proj) {
        let colour = match h {
            Handle::Face { .. } => box_colour,
            Handle::Move(_) | Handle::Turn(_) => plane_colour,
        };
        match h {
            Handle::Turn(_) => painter.circle_stroke(p, 4.0, egui::Stroke::new(2.0, colour)),
            _ => painter.circle_filled(p, 4.0, colour),
        };
    }
}

impl Handle {
    /// What the handle is, in words.
    pub fn name(&self) -> String {
        match *self {
            Handle::Face { axis, upper } => {
                let side = if upper { "upper" } else { "lower" };
                format!("{side} {} face", ["x", "y", "z"][axis])
            }
            Handle::Move(i) => format!("plane {} centre", i + 1),
            Handle::Turn(i) => format!("plane {} normal", i + 1),
        }
    }
}

impl App {
    /// The cut's handles in the main picture (names and screen positions, points), where they
    /// show: what a person would grab.
    pub fn cut_handles(&self) -> Vec<(String, egui::Pos2)> {
        let Some((rect, _)) = self.pictures().into_iter().next() else {
            return Vec::new();
        };
        if !self.model.show_cut {
            return Vec::new();
        }
        let proj = Projection::new(&self.model.scene.camera, rect);
        let e = DVec3::from_array(self.volume.extent());
        handles(&self.model.scene.cut, e, &proj)
            .into_iter()
            .map(|(h, p)| (h.name(), p))
            .collect()
    }

    /// The cut's panel: show and drag it in the view, the crop's faces, the planes.
    pub(super) fn cut_controls(&mut self, ui: &mut egui::Ui) {
        let dims = self.volume.dims;
        let camera = self.model.scene.camera;
        let e = DVec3::from_array(self.volume.extent());
        let show = &mut self.model.show_cut;
        let cut = &mut self.model.scene.cut;
        egui::CollapsingHeader::new("cut")
            .id_salt("cut")
            .show(ui, |ui| {
                ui.checkbox(show, "show the cut and drag its handles in the view");
                crop_sliders(ui, cut, dims);
                let mut remove = None;
                let (forward, _, _) = camera.basis();
                for i in 0..cut.planes().len() {
                    let p = cut.plane_mut(i).expect("a plane of the list");
                    // Where the plane lies along its normal from the volume's centre.
                    let n = DVec3::from_array(p.normal).normalize();
                    let mut offset = n.dot(DVec3::from_array(p.point) - 0.5);
                    let slider = egui::Slider::new(&mut offset, -0.9..=0.9).text("offset");
                    if ui.add(slider).changed() {
                        p.point = (n * offset + 0.5).to_array();
                    }
                    ui.horizontal(|ui| {
                        ui.label(format!("plane {}", i + 1));
                        if ui.button("flip").clicked() {
                            *p = p.flipped();
                        }
                        if ui.button("align with view").clicked() {
                            p.normal = texture_normal(forward, e);
                        }
                        if ui.button("remove").clicked() {
                            remove = Some(i);
                        }
                    });
                }
                if let Some(i) = remove {
                    cut.remove(i);
                }
                ui.horizontal(|ui| {
                    let room = cut.planes().len() < MAX_PLANES;
                    if ui
                        .add_enabled(room, egui::Button::new("add plane"))
                        .clicked()
                    {
                        // Through the centre, facing the viewer: it keeps the far half.
                        let p = ClipPlane::new([0.5; 3], texture_normal(forward, e))
                            .expect("a unit normal");
                        let _ = cut.push(p);
                    }
                    if ui.button("reset cut").clicked() {
                        *cut = Cut::default();
                    }
                });
            });
    }
}

/// The crop's six faces as sliders, kept at least a voxel apart.
fn crop_sliders(ui: &mut egui::Ui, cut: &mut Cut, dims: [u32; 3]) {
    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
        let gap = 1.0 / dims[axis] as f64;
        let (mut lo, mut hi) = (cut.crop[2 * axis], cut.crop[2 * axis + 1]);
        ui.add(egui::Slider::new(&mut lo, 0.0..=1.0).text(format!("crop {name} from")));
        ui.add(egui::Slider::new(&mut hi, 0.0..=1.0).text(format!("crop {name} to")));
        if hi - lo < gap {
            // The face that moved stops a voxel short of the other.
            if lo != cut.crop[2 * axis] {
                lo = hi - gap;
            } else {
                hi = lo + gap;
            }
        }
        cut.crop[2 * axis] = lo.clamp(0.0, 1.0 - gap);
        cut.crop[2 * axis + 1] = hi.clamp(gap, 1.0);
    }
}
