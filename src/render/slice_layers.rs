//! The layers in the 2D slice views (issue 30): each shown layer's plane in its own texture
//! coordinates and how it is drawn over the grey base (a label layer's regions and outlines, a
//! scalar layer's colour wash and, for a dose, its isodose lines). Mirrors `struct SliceLayers`
//! in `shaders/slice.wgsl`; all zero draws the grey alone, as before layers.

use bytemuck::Zeroable;
use glam::DVec3;

use crate::gpu::uniforms::SliceViewUniforms;
use crate::model::layers::{Content, IsoLevel, Layer, MAX_ISO_LEVELS, MAX_LAYERS};
use crate::model::transfer::LUT_SIZE;
use crate::volume::Volume;

/// A dose's isodose levels where none are chosen (`iso=`), as fractions of its range's
/// maximum: what radiotherapy plans are read by (95% the usual coverage line of the
/// prescription).
pub const ISO_FRACTIONS: [f64; MAX_LEVELS] = [0.2, 0.4, 0.6, 0.8, 0.95];
/// Each level's line colour (sRGB 0..1), cold to hot as planning systems draw them.
pub const ISO_COLOURS: [[f32; 3]; MAX_LEVELS] = [
    [0.2, 0.4, 1.0],
    [0.0, 0.9, 0.9],
    [0.1, 0.9, 0.1],
    [1.0, 0.9, 0.0],
    [1.0, 0.15, 0.1],
];
/// Most isodose levels a layer draws (the uniform holds two vec4s a layer).
pub const MAX_LEVELS: usize = MAX_ISO_LEVELS;

/// The slice views' layers uniform. Mirrors `struct SliceLayers` in `shaders/slice.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SliceLayerUniforms {
    /// Layer k's texture coordinates at the picture's top-left corner, and the steps across
    /// and down the whole picture (the base's plane mapped through `Layer::world_to_tex`).
    pub origin: [[f32; 4]; MAX_LAYERS],
    pub across: [[f32; 4]; MAX_LAYERS],
    pub down: [[f32; 4]; MAX_LAYERS],
    /// x: 1 for a label layer, y: its opacity (0: not drawn), z: its isodose levels.
    pub info: [[f32; 4]; MAX_LAYERS],
    /// Its isodose levels as normalised values, two vec4s a layer.
    pub levels: [[f32; 4]; 2 * MAX_LAYERS],
    /// Level i's line colour (rgb).
    pub iso_colours: [[f32; 4]; MAX_LEVELS],
    /// x: the layers (0: the grey alone), y, z: the picture's size in pixels, w: the last
    /// index of a TF row.
    pub params: [f32; 4],
}
const _: () = assert!(
    std::mem::size_of::<SliceLayerUniforms>()
        == 16 * (4 * MAX_LAYERS + 2 * MAX_LAYERS + MAX_LEVELS + 1)
);

/// Whether a scalar layer is a dose (isodose lines are drawn for it).
pub fn is_dose(l: &Layer) -> bool {
    l.volume.meta.units.eq_ignore_ascii_case("gy")
}

/// A scalar layer's iso levels, those chosen (`iso=`) or else a dose's defaults: (fraction of
/// its range's maximum, physical value, normalised value) of those inside its range.
pub fn iso_levels(l: &Layer) -> Vec<(f64, f64, f64)> {
    let (lo, hi) = l.volume.range;
    if hi <= lo {
        return Vec::new();
    }
    let levels: Vec<IsoLevel> = match (l.spec.iso.is_empty(), is_dose(l)) {
        (false, _) => l.spec.iso.clone(),
        (true, true) => ISO_FRACTIONS
            .iter()
            .map(|f| IsoLevel::Percent(f * 100.0))
            .collect(),
        (true, false) => Vec::new(),
    };
    levels
        .into_iter()
        .map(|iso| {
            let v = iso.value(hi);
            (if hi > 0.0 { v / hi } else { 0.0 }, v, (v - lo) / (hi - lo))
        })
        .filter(|&(_, _, n)| n > 0.0 && n < 1.0)
        .collect()
}

impl SliceLayerUniforms {
    /// The uniform of `layers` over `vol`'s plane `u`, drawn at `size` pixels.
    pub fn new(vol: &Volume, layers: &[Layer], u: &SliceViewUniforms, size: [u32; 2]) -> Self {
        let mut s = SliceLayerUniforms::zeroed();
        let e = DVec3::from_array(vol.extent());
        let v3 = |a: [f32; 4]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        let v4 = |a: DVec3| a.as_vec3().extend(0.0).to_array();
        // The base's texture coordinate t lies at world (t - 0.5) e.
        let world_origin = (v3(u.origin) - 0.5) * e;
        for (k, l) in layers.iter().take(MAX_LAYERS).enumerate() {
            let m = l.world_to_tex;
            s.origin[k] = v4(m.transform_point3(world_origin));
            s.across[k] = v4(m.transform_vector3(v3(u.across) * e));
            s.down[k] = v4(m.transform_vector3(v3(u.down) * e));
            let levels = match &l.content {
                Content::Scalar { .. } => iso_levels(l),
                Content::Labels { .. } => Vec::new(),
            };
            for (i, &(_, _, n)) in levels.iter().take(MAX_LEVELS).enumerate() {
                s.levels[2 * k + i / 4][i % 4] = n as f32;
            }
            s.info[k] = [
                l.is_labels() as u32 as f32,
                l.opacity() as f32,
                levels.len().min(MAX_LEVELS) as f32,
                0.0,
            ];
        }
        for (i, c) in ISO_COLOURS.iter().enumerate() {
            s.iso_colours[i] = [c[0], c[1], c[2], 1.0];
        }
        s.params = [
            layers.len().min(MAX_LAYERS) as f32,
            size[0] as f32,
            size[1] as f32,
            (LUT_SIZE - 1) as f32,
        ];
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::layers::LayerSpec;
    use crate::model::transfer::TransferFunction;

    /// A layer on the base's own grid has the base's plane; a dose gets levels inside 0..1.
    #[test]
    fn a_layer_on_the_base_grid_has_the_base_plane_and_a_dose_its_levels() {
        let base = crate::volume::synthetic::sphere(8);
        let mut dose = base.clone();
        dose.range = (0.0, 60.0);
        dose.meta.units = "Gy".into();
        let tf = TransferFunction::preset("wash").unwrap();
        let l = Layer::from_scalar(&base, &LayerSpec::new("dose.dcm"), dose, tf).unwrap();
        let layout = crate::volume::orient::SliceLayout::of(
            crate::volume::orient::SliceAxis::ANATOMICAL[0],
            &base,
        );
        let u = SliceViewUniforms::new(&layout, 3, (1.0, 0.0));
        let s = SliceLayerUniforms::new(&base, std::slice::from_ref(&l), &u, [8, 8]);
        for i in 0..3 {
            assert!((s.origin[0][i] - u.origin[i]).abs() < 1e-5);
            assert!((s.across[0][i] - u.across[i]).abs() < 1e-5);
            assert!((s.down[0][i] - u.down[i]).abs() < 1e-5);
        }
        assert_eq!(s.info[0][2], 5.0);
        assert!((s.levels[1][0] - 0.95).abs() < 1e-6);
        assert_eq!(s.params[0], 1.0);
        let none = SliceLayerUniforms::new(&base, &[], &u, [8, 8]);
        assert_eq!(none.params[0], 0.0);
    }

    /// Chosen levels replace a dose's defaults, in Gy or in percent of its maximum; those past
    /// its range are left out; a scalar layer that is not a dose draws only chosen ones.
    #[test]
    fn chosen_iso_levels_replace_the_defaults() {
        let base = crate::volume::synthetic::sphere(8);
        let mut dose = base.clone();
        dose.range = (0.0, 60.0);
        dose.meta.units = "Gy".into();
        let tf = TransferFunction::preset("wash").unwrap();
        let spec: LayerSpec = "dose.dcm,iso=30:50%:75".parse().unwrap();
        let l = Layer::from_scalar(&base, &spec, dose.clone(), tf.clone()).unwrap();
        let levels = iso_levels(&l);
        assert_eq!(levels, [(0.5, 30.0, 0.5), (0.5, 30.0, 0.5)]);
        dose.meta.units = "Bq/ml".into();
        let pet = Layer::from_scalar(&base, &LayerSpec::new("pet.nii"), dose.clone(), tf.clone());
        assert!(iso_levels(&pet.unwrap()).is_empty());
        let spec: LayerSpec = "pet.nii,iso=15".parse().unwrap();
        let pet = Layer::from_scalar(&base, &spec, dose, tf).unwrap();
        assert_eq!(iso_levels(&pet), [(0.25, 15.0, 0.25)]);
    }
}
