//! What the 3D view says under the pointer (issue 30): the first visible surface on the camera
//! ray through the pointer's pixel (where the scene's accumulated opacity passes one half, as
//! the ground truth integrates it) and there each label layer's label by name and each scalar
//! layer's physical value. Computed on the CPU once the pointer rests, not while dragging.

use glam::DVec3;

use super::App;
use crate::model::layers::{Content, Layer};
use crate::model::scene::Scene;
use crate::model::transfer::TransferFunction;
use crate::reference::Field;
use crate::volume::Volume;

/// The accumulated opacity a surface is seen at: half the light from behind it is gone.
const SURFACE_OPACITY: f64 = 0.5;

/// The point where the ray through pixel (x, y) of a `w` x `h` picture first becomes opaque
/// (accumulated opacity past [`SURFACE_OPACITY`]); None where it stays see-through.
pub fn first_surface(
    vol: &Volume,
    tf: &TransferFunction,
    layers: &[Layer],
    scene: &Scene,
    (x, y): (u32, u32),
    (w, h): (u32, u32),
) -> Option<DVec3> {
    let field = Field::with_layers(vol, tf, layers, &scene.cut);
    let o = scene.camera.eye();
    let d = scene.camera.ray_dir(x, y, w, h);
    let (t0, t1) = field.kept.ray(o, d)?;
    // The scene model's step rule: a quarter of the smallest voxel, base's or a layer's.
    let dt = field.min_voxel_size() / 4.0;
    let mut transmittance = 1.0;
    let mut t = t0 + dt / 2.0;
    while t < t1 {
        let p = o + d * t;
        let (_, sigma) = field.at(p);
        transmittance *= (-sigma * dt).exp();
        if 1.0 - transmittance > SURFACE_OPACITY {
            return Some(p);
        }
        t += dt;
    }
    None
}

/// The label a label layer shows at `p`: of the voxels a trilinear sample there reads, the
/// visible label that weighs most in its alpha. A surface lies where the interpolated alpha
/// rises, often nearer a background voxel than a labelled one, so the nearest voxel alone
/// would name the background. None where no visible label is near (the nearest voxel's then).
fn seen_label(l: &Layer, p: DVec3) -> Option<String> {
    let Content::Labels {
        table,
        values,
        slots,
    } = &l.content
    else {
        return None;
    };
    let sampler = l.sampler();
    let t = sampler.tex(p)?;
    let mut best: Option<(f64, i64)> = None;
    // The sample's own voxels and weights, each weighed by its label's alpha (0 where hidden).
    sampler.trilinear(t, |i, w| {
        let weight = w * sampler.slot_alpha(slots[i]);
        if weight > best.map_or(0.0, |b| b.0) {
            best = Some((weight, values[slots[i] as usize]));
        }
    });
    let (_, value) = best?;
    table.get(value).map(|label| label.name.clone())
}

/// The line the 3D view shows for the surface at `p`: each shown layer's value there (a label
/// by name, a scalar in its units), as the slice views say them.
pub fn values_at_surface(layers: &[Layer], p: DVec3) -> String {
    let mut parts = Vec::new();
    for l in layers.iter().filter(|l| l.opacity() > 0.0) {
        let seen = seen_label(l, p).or_else(|| super::slice_values::layer_value(l, p));
        if let Some(v) = seen {
            parts.push(format!("{}: {v}", l.name()));
        }
    }
    match parts.is_empty() {
        true => format!("surface at ({:.1}, {:.1}, {:.1})", p.x, p.y, p.z),
        false => parts.join(" · "),
    }
}

/// What a pick was computed for: a new one, a new pick.
#[derive(Clone, Debug, PartialEq)]
struct PickKey {
    pixel: (u32, u32),
    size: (u32, u32),
    camera: crate::model::scene::Camera,
    cut: crate::model::cut::Cut,
    tf: TransferFunction,
    generation: u64,
}

/// The 3D view's last pick.
#[derive(Default)]
pub(super) struct Pick3d {
    key: Option<PickKey>,
    line: Option<String>,
}

impl App {
    /// Over the 3D picture `resp` (drawn at `size` pixels): once the pointer rests there (no
    /// button held, no preview frame), the layers at the first surface under it, painted in
    /// the picture's corner. Only with layers (without them the 3D view says nothing).
    pub(super) fn pick_3d(&mut self, ui: &egui::Ui, resp: &egui::Response, size: [u32; 2]) {
        let none = self.gpu_layers().is_empty();
        let Some(pos) = resp.hover_pos().filter(|_| !none) else {
            self.pick.line = None;
            return;
        };
        let (still, down) = ui.input(|i| (i.pointer.is_still(), i.pointer.any_down()));
        if !still || down || self.schedule.interacting() {
            self.pick.line = None;
            // A frame after the pointer stops picks (a release brings its own frame).
            if !down {
                ui.ctx().request_repaint();
            }
            return;
        }
        let f = (pos - resp.rect.min) / resp.rect.size();
        let pixel = (
            ((f.x * size[0] as f32) as u32).min(size[0] - 1),
            ((f.y * size[1] as f32) as u32).min(size[1] - 1),
        );
        let key = PickKey {
            pixel,
            size: (size[0], size[1]),
            camera: self.model.scene.camera,
            cut: self.model.scene.cut,
            tf: self.model.tf.clone(),
            generation: self.generation,
        };
        if self.pick.key.as_ref() != Some(&key) {
            let layers = self.gpu_layers();
            let (tf, scene) = (&self.model.tf, &self.model.scene);
            let p = first_surface(&self.volume, tf, layers, scene, pixel, key.size);
            let line = p.map(|p| values_at_surface(layers, p));
            self.pick.line = line;
            self.pick.key = Some(key);
        }
        if let Some(line) = &self.pick.line {
            let at = resp.rect.left_top() + egui::vec2(8.0, 8.0);
            let font = egui::FontId::proportional(13.0);
            let p = ui.painter_at(resp.rect);
            p.text(at, egui::Align2::LEFT_TOP, line, font, egui::Color32::WHITE);
        }
    }

    /// What the 3D view says under the pointer (the layers at the first surface there), where
    /// it says anything.
    pub fn pointer_values_3d(&self) -> Option<&str> {
        self.pick.line.as_deref()
    }
}
