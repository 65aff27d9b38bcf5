//! Where a layer's voxels sit on the base volume, as the scene model's "Layers" section places
//! them: by the two files' patient coordinates (each index-to-patient map read in LPS, with the
//! spacing in force), the user's transform applied after the file's placement, then into the
//! base's index coordinates by the inverse of the base's map; index to index where either file
//! gives no patient coordinates, whose dims must then match. No GPU: the layers' sampling and
//! the ground truth read this one map. (Issue 30's first part: the map and its refusals.)

use glam::{DMat4, DVec3};

use super::orient::to_lps;
use super::Volume;
use crate::error::{Error, Result};

/// A volume's index-to-patient map in LPS millimetres: `p = origin + sum_i idx_i spacing_i d_i`
/// (index `(0, 0, 0)` the first voxel's centre); None where its file gives no patient
/// coordinates (raw, TIFF, built in, NIfTI with both codes 0, NRRD without a space).
pub fn index_to_patient(vol: &Volume) -> Option<DMat4> {
    let d = vol.meta.directions?;
    let o = vol.meta.origin?;
    let sign = DVec3::from_array(to_lps(&vol.meta)?);
    let axis = |i: usize| {
        let dir = DVec3::from_array(d[i]) * sign;
        (dir * vol.spacing[i]).extend(0.0)
    };
    let origin = (DVec3::from_array(o) * sign).extend(1.0);
    let m = DMat4::from_cols(axis(0), axis(1), axis(2), origin);
    (m.determinant().abs() > 1e-12).then_some(m)
}

/// How a layer's grid lies on the base's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Layer index -> base index (voxel centres at whole numbers).
    pub layer_to_base: DMat4,
    /// Placed by patient coordinates; false: index to index.
    pub by_patient: bool,
}

impl Placement {
    /// The layer's place on the base. `transform` (a 4x4 in patient space, LPS millimetres)
    /// moves the layer after its file's placement; placed index to index, it acts in the base's
    /// millimetres along its index axes. Refused in one line: a layer without patient
    /// coordinates whose dims differ from the base's, one that does not overlap the base's box,
    /// and a transform that is not invertible or not finite.
    pub fn of(base: &Volume, layer: &Volume, transform: Option<DMat4>) -> Result<Placement> {
        let t = transform.unwrap_or(DMat4::IDENTITY);
        if !t.to_cols_array().iter().all(|v| v.is_finite()) || t.determinant().abs() < 1e-12 {
            return Err(Error::Parse(format!(
                "layer {}: its transform must be finite and invertible",
                layer.name
            )));
        }
        let (bd, ld) = (base.whole_dims(), layer.whole_dims());
        let placement = match (index_to_patient(base), index_to_patient(layer)) {
            (Some(b), Some(l)) => Placement {
                layer_to_base: b.inverse() * t * l,
                by_patient: true,
            },
            _ if bd != ld => {
                return Err(Error::Parse(format!(
                    "layer {}: it has no patient coordinates to place it by (or the base has \
                     none), so it must have the base's dims {}x{}x{}, not {}x{}x{}",
                    layer.name, bd[0], bd[1], bd[2], ld[0], ld[1], ld[2]
                )))
            }
            _ => {
                let mm = DMat4::from_scale(DVec3::from_array(base.spacing));
                Placement {
                    layer_to_base: mm.inverse() * t * mm,
                    by_patient: false,
                }
            }
        };
        let (lo, hi) = placement.box_in_base(ld);
        let (blo, bhi) = (
            DVec3::splat(-0.5),
            DVec3::from_array(bd.map(|n| n as f64 - 0.5)),
        );
        if lo.cmpge(bhi).any() || hi.cmple(blo).any() {
            return Err(Error::Parse(format!(
                "layer {} does not overlap the base: its box in the base's voxels is \
                 [{:.1}, {:.1}] x [{:.1}, {:.1}] x [{:.1}, {:.1}], the base's 0..{}x0..{}x0..{}",
                layer.name, lo.x, hi.x, lo.y, hi.y, lo.z, hi.z, bd[0], bd[1], bd[2]
            )));
        }
        Ok(placement)
    }

    /// The layer's box (its grid's extent, half a voxel past its outer centres) in the base's
    /// index coordinates: the axis-aligned box around its eight corners.
    pub fn box_in_base(&self, layer_dims: [u32; 3]) -> (DVec3, DVec3) {
        let hi = DVec3::from_array(layer_dims.map(|n| n as f64 - 0.5));
        corner_box(DVec3::splat(-0.5), hi, |c| {
            self.layer_to_base.transform_point3(c)
        })
    }
}

/// The axis-aligned box around the images under `f` of the eight corners of `[lo, hi]`.
pub fn corner_box(lo: DVec3, hi: DVec3, f: impl Fn(DVec3) -> DVec3) -> (DVec3, DVec3) {
    let (mut a, mut b) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for k in 0..8 {
        let c = DVec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let p = f(c);
        a = a.min(p);
        b = b.max(p);
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::Meta;

    fn vol(name: &str, dims: [u32; 3], spacing: [f64; 3], meta: Meta) -> Volume {
        let mut v = crate::volume::synthetic::by_name("zero", 8).unwrap();
        v.name = name.into();
        v.dims = dims;
        v.spacing = spacing;
        v.meta = meta;
        v
    }

    fn meta(space: &str, directions: [[f64; 3]; 3], origin: [f64; 3]) -> Meta {
        Meta {
            space: space.into(),
            directions: Some(directions),
            origin: Some(origin),
            ..Meta::default()
        }
    }

    const I: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

    /// The same anatomy on a mirrored, shifted grid lands voxel on voxel: a layer whose x runs
    /// the other way from the base's far side maps index i to n - 1 - i, exactly.
    #[test]
    fn a_mirrored_shifted_grid_maps_voxel_to_voxel() {
        let base = vol(
            "base",
            [10, 8, 6],
            [1.0, 2.0, 3.0],
            meta("LPS", I, [5.0, 0.0, 0.0]),
        );
        let mirrored = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let layer = vol(
            "l",
            [10, 8, 6],
            [1.0, 2.0, 3.0],
            meta("LPS", mirrored, [14.0, 0.0, 0.0]),
        );
        let p = Placement::of(&base, &layer, None).unwrap();
        assert!(p.by_patient);
        let at = |i: f64| p.layer_to_base.transform_point3(DVec3::new(i, 2.0, 3.0));
        for i in 0..10 {
            let q = at(i as f64);
            assert!(
                (q - DVec3::new(9.0 - i as f64, 2.0, 3.0)).length() < 1e-9,
                "{i}: {q}"
            );
        }
        // RAS's x and y run against LPS's: the same point written in RAS lands the same.
        let ras = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
        let layer_ras = vol(
            "r",
            [10, 8, 6],
            [1.0, 2.0, 3.0],
            meta("RAS", ras, [-5.0, 0.0, 0.0]),
        );
        let p = Placement::of(&base, &layer_ras, None).unwrap();
        assert!((p.layer_to_base.transform_point3(DVec3::ZERO)).length() < 1e-9);
    }

    #[test]
    fn index_to_index_needs_the_base_dims_and_overlap_is_checked() {
        let base = vol("base", [10, 8, 6], [1.0; 3], Meta::default());
        let same = vol("same", [10, 8, 6], [2.0; 3], Meta::default());
        let p = Placement::of(&base, &same, None).unwrap();
        assert!(!p.by_patient && p.layer_to_base == DMat4::IDENTITY);
        let other = vol("other", [10, 8, 5], [1.0; 3], Meta::default());
        let e = Placement::of(&base, &other, None).unwrap_err().to_string();
        assert!(e.contains("must have the base's dims 10x8x6"), "{e}");
        let far = DMat4::from_translation(DVec3::new(100.0, 0.0, 0.0));
        let e = Placement::of(&base, &same, Some(far))
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not overlap the base"), "{e}");
        let flat = DMat4::from_scale(DVec3::new(1.0, 0.0, 1.0));
        assert!(Placement::of(&base, &same, Some(flat)).is_err());
    }
}
