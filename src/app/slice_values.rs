//! What the slice views say under the pointer: the base's value at the voxel there, and each
//! layer's at the same point (a label layer's label by name, a scalar layer's physical value
//! in its units, e.g. a dose in Gy), read from the CPU copies the layers keep.

use glam::DVec3;

use crate::model::layers::{Content, Layer};
use crate::volume::Volume;

/// A normalised value in `vol`'s physical units (its range), with the units where it has any.
fn physical(vol: &Volume, v: f32) -> String {
    let (lo, hi) = vol.range;
    let x = lo + v as f64 * (hi - lo);
    match vol.meta.units.as_str() {
        "" => format!("{x:.4}"),
        u => format!("{x:.4} {u}"),
    }
}

/// Layer `l`'s value at base world point `p` (nothing outside its box): the nearest voxel's.
pub fn layer_value(l: &Layer, p: DVec3) -> Option<String> {
    let t = l.sampler().tex(p)?;
    let n = l.volume.dims;
    let i: [usize; 3] =
        std::array::from_fn(|a| ((t[a] * n[a] as f64) as usize).min(n[a] as usize - 1));
    let idx = i[0] + n[0] as usize * (i[1] + n[1] as usize * i[2]);
    Some(match &l.content {
        Content::Labels {
            table,
            values,
            slots,
        } => {
            let value = values[slots[idx] as usize];
            match table.get(value) {
                Some(label) => label.name.clone(),
                None if value == 0 => "none".into(),
                None => format!("label {value}"),
            }
        }
        Content::Scalar { .. } => physical(&l.volume, l.volume.values[idx]),
    })
}

/// The line a slice view shows for the voxel `v` of `vol` under the pointer.
pub fn values_at(vol: &Volume, layers: &[Layer], v: [u32; 3]) -> String {
    let e = DVec3::from_array(vol.extent());
    let world = (DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64) + 0.5)
        / DVec3::from_array(vol.dims.map(|d| d as f64))
        - 0.5;
    let world = world * e;
    let base = vol.at(v[0] as usize, v[1] as usize, v[2] as usize);
    let mut s = format!("({}, {}, {}) {}", v[0], v[1], v[2], physical(vol, base));
    for l in layers {
        if let Some(x) = layer_value(l, world) {
            s += &format!(" · {}: {x}", l.name());
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::layers::LayerSpec;
    use crate::model::transfer::TransferFunction;
    use crate::volume::labels::LabelTable;

    #[test]
    fn the_pointer_reads_the_base_a_label_by_name_and_a_scalar_in_its_units() {
        let base = crate::volume::synthetic::sphere(8);
        let mut labels = base.clone();
        labels.values = (0..512).map(|i| (i % 8 >= 4) as u8 as f32).collect();
        let table = LabelTable::parse_slicer("1 Hippocampus_L 255 0 0 255\n").unwrap();
        let atlas =
            Layer::from_labels(&base, &LayerSpec::new("atlas.nii"), labels, Some(table)).unwrap();
        let mut dose = base.clone();
        dose.range = (0.0, 60.0);
        dose.meta.units = "Gy".into();
        let dose = Layer::from_scalar(
            &base,
            &LayerSpec::new("dose.dcm"),
            dose,
            TransferFunction::preset("wash").unwrap(),
        )
        .unwrap();
        let layers = [atlas, dose];
        let right = values_at(&base, &layers, [5, 4, 4]);
        assert!(right.contains("atlas.nii: Hippocampus_L"), "{right}");
        let v = base.at(5, 4, 4) as f64 * 60.0;
        assert!(right.contains(&format!("dose.dcm: {v:.4} Gy")), "{right}");
        let left = values_at(&base, &layers, [1, 4, 4]);
        assert!(left.contains("atlas.nii: none"), "{left}");
    }
}
