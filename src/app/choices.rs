//! The user's choices a picture is made of (the model the panels edit), and the edits the
//! central view makes to it by dragging: orbit the camera or the light, zoom, reset.

use crate::model::scene::{Camera, Light, Scene};
use crate::model::settings::{Method, RenderSettings, SliceCount};
use crate::model::transfer::{TransferFunction, PRESETS};
use crate::volume::Volume;

/// Degrees of orbit per pixel dragged.
const ORBIT_PER_PIXEL: f64 = 0.4;
/// While dragging, the light buffers' longest side (where it is left to the volume): the light
/// passes then cost about what the half-size eye passes do.
pub const PREVIEW_LIGHT: u32 = 128;
/// While dragging, the light volume's texels across (where it is left to the volume): a light
/// dragged rebuilds this coarser grid each frame, and a still frame the full one. A camera
/// dragged keeps the full grid built when still (a kept light as fine serves a coarser ask).
pub const PREVIEW_LIGHT_VOLUME: u32 = 96;

/// What the second view shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Compare {
    Off,
    /// Another method side by side, same camera.
    SideBySide(Method),
    /// The CPU ground truth (computed in the background), or the difference to it.
    GroundTruth,
}

/// The user's choices the picture is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub scene: Scene,
    pub settings: RenderSettings,
    pub tf: TransferFunction,
    /// The preset the TF is, or "custom".
    pub tf_preset: String,
    pub compare: Compare,
    /// Compare: show the difference (x8) instead of the second picture.
    pub show_difference: bool,
    pub show_wireframe: bool,
    pub show_attenuation: bool,
    /// The crop box's and planes' outlines and handles in the 3D view.
    pub show_cut: bool,
}

impl Model {
    /// The model of a scene drawn with these settings and TF: nothing compared, no debug view,
    /// the cut's outlines hidden (the viewer's start; the TF's preset name is the caller's).
    pub fn new(scene: Scene, settings: RenderSettings, tf: TransferFunction) -> Model {
        Model {
            scene,
            settings,
            tf,
            tf_preset: "custom".into(),
            compare: Compare::Off,
            show_difference: false,
            show_wireframe: false,
            show_attenuation: false,
            show_cut: false,
        }
    }

    /// Settings for a frame: with `preview` slices (and a smaller light buffer) while dragging.
    pub fn frame_settings(&self, preview: Option<u32>) -> RenderSettings {
        let mut s = self.settings;
        if let Some(p) = preview {
            s.light_res = Some(s.light_res.map_or(PREVIEW_LIGHT, |r| r.min(PREVIEW_LIGHT)));
            s.light_volume_res = Some(
                (s.light_volume_res).map_or(PREVIEW_LIGHT_VOLUME, |r| r.min(PREVIEW_LIGHT_VOLUME)),
            );
            s.slices = match s.slices {
                SliceCount::Fixed(n) => SliceCount::Fixed(n.min(p)),
                SliceCount::Auto | SliceCount::Nyquist => SliceCount::Fixed(p),
            };
        }
        s
    }

    pub fn orbit_camera(&mut self, dx: f64, dy: f64) {
        let c = &mut self.scene.camera;
        c.azimuth = (c.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        c.elevation = (c.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
    }

    pub fn orbit_light(&mut self, dx: f64, dy: f64) {
        let l = &mut self.scene.light;
        l.azimuth = (l.azimuth - dx * ORBIT_PER_PIXEL).rem_euclid(360.0);
        l.elevation = (l.elevation + dy * ORBIT_PER_PIXEL).clamp(-89.9, 89.9);
    }

    pub fn zoom(&mut self, steps: f64) {
        let c = &mut self.scene.camera;
        c.distance = (c.distance * (-steps * 0.1).exp()).clamp(1.0, 20.0);
    }

    pub fn reset_view(&mut self) {
        self.scene.camera = Camera::default();
        self.scene.light = Light::default();
    }

    /// Sets the TF, naming the preset it is on this volume (or "custom").
    pub(super) fn set_tf(&mut self, tf: TransferFunction, vol: &Volume) {
        self.tf_preset = PRESETS
            .iter()
            .find(|p| TransferFunction::preset_for(p, vol).ok().as_ref() == Some(&tf))
            .unwrap_or(&"custom")
            .to_string();
        self.tf = tf;
    }
}
