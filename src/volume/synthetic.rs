//! Built-in synthetic volumes for tests and demos: shapes whose right picture is easy to reason about.

use super::Volume;

/// The built-in volumes, by name (`mspp render synth:blobs`).
pub const NAMES: &[&str] = &["blobs", "sphere", "marschner-lobb", "thin", "zero"];

/// Builds a synthetic volume by name with `n` voxels along its longest side.
pub fn by_name(name: &str, n: u32) -> Option<Volume> {
    Some(match name {
        "blobs" => blobs_over_floor(n),
        "sphere" => sphere(n),
        "marschner-lobb" | "ml" => marschner_lobb(n),
        "thin" => thin_slab(n),
        "zero" => zero(n),
        _ => return None,
    })
}

fn build(name: &str, dims: [u32; 3], f: impl Fn(f64, f64, f64) -> f64) -> Volume {
    let [nx, ny, nz] = dims;
    let mut v = Vec::with_capacity((nx * ny * nz) as usize);
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                // Voxel centre in [-0.5, 0.5]^3 (world units for a cube).
                let p = (
                    (x as f64 + 0.5) / nx as f64 - 0.5,
                    (y as f64 + 0.5) / ny as f64 - 0.5,
                    (z as f64 + 0.5) / nz as f64 - 0.5,
                );
                v.push(f(p.0, p.1, p.2).clamp(0.0, 1.0) as f32);
            }
        }
    }
    let mut vol =
        Volume::from_normalized(name, dims, [1.0; 3], v).expect("synthetic volume is valid");
    vol.modality = super::Modality::Synthetic;
    vol
}

/// Smooth step from 0 to 1 over a band of width `w` around 0 (antialiased edges keep slicing
/// error about sampling, not about aliasing a hard edge).
fn edge(d: f64, w: f64) -> f64 {
    (0.5 - d / w).clamp(0.0, 1.0)
}

/// Three soft blobs hovering over a floor slab that catches their shadows. Values: floor 0.5,
/// blob cores 1.0; the `synthetic` TF preset shows the floor grey and the blobs orange.
pub fn blobs_over_floor(n: u32) -> Volume {
    let blobs = [
        ([-0.18, 0.12, -0.05], 0.13),
        ([0.16, 0.02, 0.12], 0.11),
        ([0.05, 0.25, -0.15], 0.08),
    ];
    build("blobs", [n, n, n], move |x, y, z| {
        let floor = 0.5 * edge((y + 0.38).abs() - 0.05, 2.0 / n as f64);
        let mut b: f64 = 0.0;
        for (c, r) in blobs {
            let d2 = (x - c[0]).powi(2) + (y - c[1]).powi(2) + (z - c[2]).powi(2);
            b = b.max((-d2 / (r * r)).exp());
        }
        floor.max(b)
    })
}

/// A solid sphere of radius 0.35, value 1 inside.
pub fn sphere(n: u32) -> Volume {
    build("sphere", [n, n, n], move |x, y, z| {
        let r = (x * x + y * y + z * z).sqrt();
        edge(r - 0.35, 2.0 / n as f64)
    })
}

/// The Marschner-Lobb test signal (fM = 6, alpha = 0.25) on [-1, 1]^3, values in [0, 1].
pub fn marschner_lobb(n: u32) -> Volume {
    build("marschner-lobb", [n, n, n], |x, y, z| {
        let (x, y, z) = (2.0 * x, 2.0 * y, 2.0 * z);
        let (fm, a) = (6.0, 0.25);
        let r = (x * x + y * y).sqrt();
        let pr = (2.0 * std::f64::consts::PI * fm * (std::f64::consts::PI * r / 2.0).cos()).cos();
        (1.0 - (std::f64::consts::PI * z / 2.0).sin() + a * (1.0 + pr)) / (2.0 * (1.0 + a))
    })
}

/// One voxel thin along z: a degenerate box every slicer and the light buffer must survive.
pub fn thin_slab(n: u32) -> Volume {
    build("thin", [n, n, 1], move |x, y, _| {
        0.8 * edge((x * x + y * y).sqrt() - 0.4, 2.0 / n as f64)
    })
}

/// All zeros: nothing to see, and nothing may go NaN.
pub fn zero(n: u32) -> Volume {
    build("zero", [n, n, n], |_, _, _| 0.0)
}
