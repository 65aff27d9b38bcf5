//! Camera, light and the world box exactly as the scene model defines them, plus the transforms built from them.

use glam::{DMat4, DVec3};
use serde::{Deserialize, Serialize};

use crate::model::cut::Cut;

/// Orbit camera around the origin (degrees, world units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    pub azimuth: f64,
    pub elevation: f64,
    pub distance: f64,
    pub fov_y: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            azimuth: 30.0,
            elevation: 20.0,
            distance: 3.5,
            fov_y: 30.0,
        }
    }
}

/// The scene model's orbit direction: az = 0, el = 0 is +Z; |el| clamped to 89.9.
pub fn orbit_dir(az_deg: f64, el_deg: f64) -> DVec3 {
    let az = az_deg.to_radians();
    let el = el_deg.clamp(-89.9, 89.9).to_radians();
    DVec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
}

impl Camera {
    pub fn eye(&self) -> DVec3 {
        orbit_dir(self.azimuth, self.elevation) * self.distance
    }

    /// `(forward, right, up)` of the scene model.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let f = -self.eye().normalize();
        let r = f.cross(DVec3::Y).normalize();
        let u = r.cross(f);
        (f, r, u)
    }

    /// Direction of the ray through the centre of pixel (x, y), y = 0 the top row.
    pub fn ray_dir(&self, x: u32, y: u32, w: u32, h: u32) -> DVec3 {
        let (f, r, u) = self.basis();
        let t = (self.fov_y.to_radians() / 2.0).tan();
        let px = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0) * t * w as f64 / h as f64;
        let py = (1.0 - 2.0 * (y as f64 + 0.5) / h as f64) * t;
        (f + px * r + py * u).normalize()
    }

    /// The distance at which the world boxes `boxes` (what is visible of the volume) fill
    /// `fill` (0..1) of the picture's height or width, whichever they reach first, seen from
    /// this camera's direction with this field of view, at `aspect` (width / height). Never
    /// closer than the depth range allows.
    pub fn framed_distance(&self, boxes: &[(DVec3, DVec3)], aspect: f64, fill: f64) -> f64 {
        let (f, r, u) = self.basis();
        let t = (self.fov_y.to_radians() / 2.0).tan() * fill.clamp(0.05, 1.0);
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let mut d: f64 = 0.0;
        let corners = boxes.iter().flat_map(|&(lo, hi)| {
            (0..8).map(move |k| {
                DVec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
        });
        for c in corners {
            // A corner's depth from the eye is c.f + d: it fits where |c.u| <= t (c.f + d) and
            // |c.r| <= t aspect (c.f + d).
            d = d
                .max(c.dot(u).abs() / t - c.dot(f))
                .max(c.dot(r).abs() / (t * aspect) - c.dot(f));
        }
        d.max(0.87 + 0.05)
    }

    /// Near and far planes that hold the whole unit-diagonal box (half-diagonal at most sqrt(3)/2).
    pub fn depth_range(&self) -> (f64, f64) {
        let r = 0.87;
        ((self.distance - r).max(0.01), self.distance + r)
    }

    pub fn view_from_world(&self) -> DMat4 {
        let (_, _, u) = self.basis();
        DMat4::look_at_rh(self.eye(), DVec3::ZERO, u)
    }

    /// Perspective with wgpu's 0..1 depth; pixel centres match [`Camera::ray_dir`].
    pub fn clip_from_world(&self, aspect: f64) -> DMat4 {
        let (n, f) = self.depth_range();
        DMat4::perspective_rh(self.fov_y.to_radians(), aspect, n, f) * self.view_from_world()
    }
}

/// One white directional light; `dir()` points TOWARD the light.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Light {
    pub azimuth: f64,
    pub elevation: f64,
}

impl Default for Light {
    fn default() -> Self {
        Light {
            azimuth: 120.0,
            elevation: 45.0,
        }
    }
}

impl Light {
    pub fn dir(&self) -> DVec3 {
        orbit_dir(self.azimuth, self.elevation)
    }
}

/// The scene model's local-shading constants ("Local shading (gradient)"): one definition for
/// the shaders (written into them) and the ground truth.
pub mod shading {
    /// Edge strength (value change over a voxel) at which shading takes its full weight.
    pub const Q0: f64 = 1.0 / 32.0;
    /// Diffuse and specular (white highlight) coefficients, and the highlight's exponent.
    pub const KD: f64 = 1.0;
    pub const KS: f64 = 0.2;
    pub const SHININESS: f64 = 20.0;
}

/// Everything about a picture except the volume, TF and method.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    pub camera: Camera,
    pub light: Light,
    /// Ambient term `a` of `L = a + (1 - a) Tl`.
    pub ambient: f64,
    pub shadows: bool,
    /// Background colour behind the volume (linear RGB); black by default.
    pub background: [f64; 3],
    /// The kept region: outside it nothing absorbs or emits (default: the whole volume).
    pub cut: Cut,
    /// Local shading amount S in [0, 1] (the scene model's "Local shading"; 0: none).
    pub shading: f64,
    /// Soft shadows' spread R >= 0 in world units: a shadow edge's standard deviation after the
    /// light has crossed one world unit (the scene model's "Soft shadows"; 0: hard shadows).
    pub soft_shadows: f64,
}

impl Default for Scene {
    fn default() -> Self {
        Scene {
            camera: Camera::default(),
            light: Light::default(),
            ambient: 0.2,
            shadows: true,
            background: [0.0; 3],
            cut: Cut::default(),
            shading: 0.0,
            soft_shadows: 0.0,
        }
    }
}

impl Scene {
    /// The scene's numbers against the model's ranges, the one check every renderer's scene
    /// passes (the command line's, a session's, the viewer's, the ground truth's): a camera at
    /// a finite distance > 0 with a field of view in (0, 180) degrees, finite angles, ambient and
    /// shading in [0, 1], a finite spread R >= 0 and a background in [0, 1]. One error naming what is
    /// wrong, by the setting's name; what passes is the scene frames and the truth take.
    pub fn check(&self) -> crate::Result<CheckedScene> {
        let bad = |what: String| Err(crate::Error::Parse(what));
        let c = &self.camera;
        if !(c.azimuth.is_finite() && c.elevation.is_finite()) {
            return bad(format!(
                "camera angles {},{} must be finite",
                c.azimuth, c.elevation
            ));
        }
        if !(c.distance.is_finite() && c.distance > 0.0) {
            return bad(format!("camera distance {} must be > 0", c.distance));
        }
        if !(c.fov_y > 0.0 && c.fov_y < 180.0) {
            return bad(format!("fov {} must be in (0, 180) degrees", c.fov_y));
        }
        let l = &self.light;
        if !(l.azimuth.is_finite() && l.elevation.is_finite()) {
            return bad(format!(
                "light angles {},{} must be finite",
                l.azimuth, l.elevation
            ));
        }
        if !(0.0..=1.0).contains(&self.ambient) {
            return bad(format!("ambient {} must be in [0, 1]", self.ambient));
        }
        if !(0.0..=1.0).contains(&self.shading) {
            return bad(format!("shading {} must be in [0, 1]", self.shading));
        }
        if !(self.soft_shadows.is_finite() && self.soft_shadows >= 0.0) {
            return bad(format!(
                "soft-shadows {} must be a finite spread >= 0 (world units)",
                self.soft_shadows
            ));
        }
        if !self.background.iter().all(|v| (0.0..=1.0).contains(v)) {
            return bad(format!(
                "background {:?} must be in [0, 1]",
                self.background
            ));
        }
        Ok(CheckedScene(*self))
    }
}

/// A scene that passed [`Scene::check`]: what frame setup and the ground truth take, so neither
/// draws a scene outside the model's ranges. Read through `Deref`; made only by the check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckedScene(Scene);

impl std::ops::Deref for CheckedScene {
    type Target = Scene;
    fn deref(&self) -> &Scene {
        &self.0
    }
}

/// The eight corners of the box `[-e/2, e/2]`.
pub fn box_corners(e: DVec3) -> [DVec3; 8] {
    let h = e * 0.5;
    let mut c = [DVec3::ZERO; 8];
    for (i, p) in c.iter_mut().enumerate() {
        *p = DVec3::new(
            if i & 1 == 0 { -h.x } else { h.x },
            if i & 2 == 0 { -h.y } else { h.y },
            if i & 4 == 0 { -h.z } else { h.z },
        );
    }
    c
}

/// The light's orthographic view of the box.
#[derive(Clone, Copy, Debug)]
pub struct LightProjection {
    /// World to light clip space: orthographic along `-l`, fitted tightly around the box.
    pub light_from_world: DMat4,
    /// World directions of the light buffer's x and y axes.
    pub right: DVec3,
    pub up: DVec3,
}

impl LightProjection {
    /// Voxels a footprint spans along the light buffer's x and y: for an axis u,
    /// `sum_i |u_i| n_i` (each world axis contributes its voxel count, foreshortened), with
    /// `voxels[i]` the voxels the projected box holds along world axis i.
    pub fn voxels_across(&self, voxels: [f64; 3]) -> (f64, f64) {
        let span = |u: DVec3| (0..3).map(|i| u[i].abs() * voxels[i]).sum::<f64>();
        (span(self.right), span(self.up))
    }
}

/// Voxels a line along unit direction `s` crosses through the box: `sum_i |s_i| n_i`.
pub fn voxels_along(s: DVec3, dims: [u32; 3]) -> f64 {
    (0..3).map(|i| s[i].abs() * dims[i] as f64).sum()
}

/// Orthographic projection along `-l` fitted tightly around the axis-aligned box `[lo, hi]` (the
/// visible part of the volume; see [`LightProjection`]).
pub fn light_projection_aabb(l: DVec3, blo: DVec3, bhi: DVec3) -> LightProjection {
    light_projection_around(l, blo, bhi, 0.0)
}

/// [`light_projection_aabb`] reaching `margin` world units further on every side across the
/// light (soft shadows spread past the box's shadow).
pub fn light_projection_around(l: DVec3, blo: DVec3, bhi: DVec3, margin: f64) -> LightProjection {
    let centre = 0.5 * (blo + bhi);
    let fwd = -l.normalize();
    // Any up not parallel to the light works; pick the axis least aligned with it.
    let up = if fwd.y.abs() < 0.9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let view = DMat4::look_to_rh(l.normalize() * 2.0, fwd, up);
    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    for c in box_corners(bhi - blo) {
        let p = view.transform_point3(c + centre);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    // A small margin keeps bilinear lookups at the footprint's rim inside cleared texels.
    let m = 0.01 + margin;
    let proj = DMat4::orthographic_rh(
        lo.x - m,
        hi.x + m,
        lo.y - m,
        hi.y + m,
        -hi.z + 0.0 - 1.0,
        -lo.z + 1.0,
    );
    LightProjection {
        light_from_world: proj * view,
        right: view.row(0).truncate(),
        up: view.row(1).truncate(),
    }
}

/// The slicing axis of half-angle slicing and MSPP, Eq. (1): with `c` toward the viewer,
/// `s = normalize(c + l)` when `c.l >= 0` (front-to-back), else `normalize(-c + l)` (back-to-front).
/// Returns `(s, front_to_back)`.
pub fn half_angle_axis(c: DVec3, l: DVec3) -> (DVec3, bool) {
    let c = c.normalize();
    let l = l.normalize();
    if c.dot(l) >= 0.0 {
        ((c + l).normalize(), true)
    } else {
        ((-c + l).normalize(), false)
    }
}
