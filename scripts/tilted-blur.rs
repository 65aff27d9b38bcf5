//! Why half-angle's soft shadows plateau where the light and the view part: a 2D model of the
//! light on tilted slices against the light diffused at one depth (issue 21).
//!
//! The light `I(x, u)` obeys `dI/du = -sigma I + (R^2 / 2) d2I/dx2` (u along the light, x across
//! it). The truth marches it at fixed depths, finely. A slicing method holds the light on slices
//! `u = s + g x` tilted against the light (g = tan of the angle between the slicing axis and the
//! light), attenuates it by each slab and blurs it along the slice: its neighbours then sit at
//! other depths. The other schemes try to blur at one depth within one sweep: a deeper
//! neighbour's light is read from its own past (the slices before), a shallower one's must come
//! from slices not yet drawn and is carried forward (by the volume's extinction, or by
//! extrapolating its own past); none converges, as a slice's light at one depth needs later
//! slices.
//!
//!   rustc -O -o /tmp/tilted-blur scripts/tilted-blur.rs && /tmp/tilted-blur [R] [g] [density]
//!
//! prints the RMS error of the light on the slices (1 the unshadowed) for each scheme as the
//! slices grow, and `g = 0` (slices across the light) beside it. Tilted slices span `1 + |g|`
//! of depth between them (the corners), so n tilted slices lie `1 + |g|` times as far apart
//! along a light line as n slices across the light.

/// Extinction (per unit length) of a disk, a thin floor and a small dense disk, edges smoothed
/// over a 128th (like trilinear voxels): `scale` times it.
fn sigma(x: f64, u: f64, scale: f64) -> f64 {
    let w = 1.0 / 128.0;
    let edge = |d: f64| 0.5 - 0.5 * (d / w).clamp(-1.0, 1.0);
    let disk = ((x - 0.45).powi(2) + (u - 0.35).powi(2)).sqrt() - 0.15;
    let floor = (u - 0.75).abs() - 0.02;
    let small = ((x - 0.7).powi(2) + (u - 0.5).powi(2)).sqrt() - 0.06;
    let on_floor = if x > 0.2 && x < 0.9 { 1.0 } else { 0.0 };
    scale * (40.0 * edge(disk) + 150.0 * edge(floor) * on_floor + 100.0 * edge(small))
}

/// A normalised Gaussian of variance `var` (in cells squared), to 4 standard deviations; under
/// half a cell squared, three taps of that variance (a sampled Gaussian would fall short).
fn kernel(var: f64) -> Vec<f64> {
    if var < 0.5 {
        return vec![var / 2.0, 1.0 - var, var / 2.0];
    }
    let r = (4.0 * var.sqrt()).ceil() as i64;
    let k: Vec<f64> = (-r..=r)
        .map(|i| (-((i * i) as f64) / (2.0 * var)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    k.iter().map(|v| v / sum).collect()
}

/// `f` blurred by `k`, the light beyond its ends 1.
fn blur(f: &[f64], k: &[f64]) -> Vec<f64> {
    let r = (k.len() / 2) as i64;
    let n = f.len() as i64;
    (0..n)
        .map(|i| {
            (-r..=r)
                .map(|j| {
                    let t = i + j;
                    let v = if t < 0 || t >= n { 1.0 } else { f[t as usize] };
                    k[(j + r) as usize] * v
                })
                .sum()
        })
        .collect()
}

/// The light at fixed depths on a fine grid, each step split (half a blur, the attenuation, half
/// a blur), and a bilinear read of it.
struct Truth {
    planes: Vec<Vec<f64>>,
    dx: f64,
    du: f64,
}

impl Truth {
    fn new(spread: f64, scale: f64) -> Self {
        let (nx, nu) = (1024usize, 16384usize);
        let (dx, du) = (1.0 / nx as f64, 1.0 / nu as f64);
        let half = kernel(spread * spread * du / 2.0 / (dx * dx));
        let mut i = vec![1.0; nx];
        let mut planes = vec![i.clone()];
        for s in 0..nu {
            let u = (s as f64 + 0.5) * du;
            i = blur(&i, &half);
            for (c, v) in i.iter_mut().enumerate() {
                *v *= (-sigma((c as f64 + 0.5) * dx, u, scale) * du).exp();
            }
            i = blur(&i, &half);
            planes.push(i.clone());
        }
        Truth { planes, dx, du }
    }

    fn at(&self, x: f64, u: f64) -> f64 {
        let nu = self.planes.len() - 1;
        let nx = self.planes[0].len();
        let fu = (u / self.du).clamp(0.0, nu as f64 - 1e-9);
        let (iu, a) = (fu.floor() as usize, fu.fract());
        let fx = (x / self.dx - 0.5).clamp(0.0, nx as f64 - 1.0 - 1e-9);
        let (ix, b) = (fx.floor() as usize, fx.fract());
        let row = |k: usize| self.planes[k][ix] * (1.0 - b) + self.planes[k][ix + 1] * b;
        row(iu) * (1.0 - a) + row(iu + 1) * a
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Scheme {
    /// Blur along the slice (what half-angle and MSPP do, as the scene model has it).
    AlongSlice,
    /// One depth: deeper neighbours from their past, shallower ones carried forward by the
    /// volume's extinction along their own line.
    PastAndExtinction,
    /// One depth: deeper neighbours from their past, shallower ones extrapolated from their
    /// past (the log of the light, linearly).
    PastAndExtrapolation,
    /// As `PastAndExtinction`, and the diffusion over the carried way added from the slice's
    /// own second differences (explicitly: it is unstable once the way spans many slices).
    PastExtinctionDiffused,
}

/// RMS error of the light on the slices against the truth, `n` slices tilted by `g`.
fn slices(truth: &Truth, spread: f64, scale: f64, g: f64, n: usize, scheme: Scheme) -> f64 {
    let nx = 256usize;
    let dx = 1.0 / nx as f64;
    let (s0, s1) = (-g.max(0.0), 1.0 - g.min(0.0));
    let ds = (s1 - s0) / n as f64;
    let k = kernel(spread * spread * ds / (dx * dx));
    let r = (k.len() / 2) as i64;
    let x_of = |i: i64| (i as f64 + 0.5) * dx;
    let sig = |i: i64, u: f64| {
        if u > 0.0 && u < 1.0 {
            sigma(x_of(i), u, scale)
        } else {
            0.0
        }
    };
    let mut f = vec![1.0f64; nx];
    let mut past: Vec<Vec<f64>> = Vec::new();
    let (mut se, mut count) = (0.0, 0.0);
    for kk in 0..n {
        let (mid, s) = (s0 + (kk as f64 + 0.5) * ds, s0 + (kk as f64 + 1.0) * ds);
        for (i, v) in f.iter_mut().enumerate() {
            *v *= (-sig(i as i64, mid + g * x_of(i as i64)) * ds).exp();
        }
        f = if scheme == Scheme::AlongSlice {
            blur(&f, &k)
        } else {
            let depth_blur = |i: i64| -> f64 {
                (-r..=r)
                    .map(|j| {
                        let t = i + j;
                        if t < 0 || t >= nx as i64 {
                            return k[(j + r) as usize];
                        }
                        // The neighbour sits `off` deeper than this node's depth.
                        let off = g * j as f64 * dx;
                        let here = f[t as usize];
                        let v = if off > 0.0 {
                            let back = off / ds;
                            let (b, a) = (back.floor() as usize, back.fract());
                            let at = |q: usize| match q {
                                0 => here,
                                q if q > past.len() => 1.0,
                                q => past[past.len() - q][t as usize],
                            };
                            at(b) * (1.0 - a) + at(b + 1) * a
                        } else if scheme != Scheme::PastAndExtrapolation {
                            let ut = s + g * x_of(t);
                            let steps = 8;
                            let depth: f64 = (0..steps)
                                .map(|q| sig(t, ut + -off * (q as f64 + 0.5) / steps as f64))
                                .sum::<f64>()
                                * -off
                                / steps as f64;
                            let carried = here * (-depth).exp();
                            if scheme == Scheme::PastAndExtinction || t == 0 || t + 1 == nx as i64 {
                                carried
                            } else {
                                let (a, b) = (f[t as usize - 1], f[t as usize + 1]);
                                let lap = (a - 2.0 * here + b) / (dx * dx);
                                carried + 0.5 * spread * spread * -off * lap * (-depth / 2.0).exp()
                            }
                        } else {
                            let before = past.last().map_or(1.0, |p| p[t as usize]);
                            (here * (here / before.max(1e-30)).powf(-off / ds)).clamp(0.0, 1.0)
                        };
                        k[(j + r) as usize] * v
                    })
                    .sum()
            };
            (0..nx as i64).map(depth_blur).collect()
        };
        past.push(f.clone());
        for (i, v) in f.iter().enumerate() {
            let x = x_of(i as i64);
            let u = s + g * x;
            if u > 0.02 && u < 0.98 {
                se += (v - truth.at(x, u)).powi(2);
                count += 1.0;
            }
        }
    }
    (se / count).sqrt()
}

fn main() {
    let arg = |i: usize, d: f64| std::env::args().nth(i).map_or(d, |a| a.parse().unwrap());
    let (spread, g, scale) = (arg(1, 0.2), arg(2, 0.7), arg(3, 0.2));
    let truth = Truth::new(spread, scale);
    println!("R {spread}, density x{scale}: RMS error of the light on the slices");
    println!(
        "slices | g 0, along the slice | g {g}: along the slice | past + extinction | past + \
         extrapolation | past + extinction + diffusion"
    );
    for n in [128, 256, 512, 1024, 2048] {
        let e = |g, s| slices(&truth, spread, scale, g, n, s);
        println!(
            "{n} | {:.5} | {:.5} | {:.5} | {:.5} | {:.3e}",
            e(0.0, Scheme::AlongSlice),
            e(g, Scheme::AlongSlice),
            e(g, Scheme::PastAndExtinction),
            e(g, Scheme::PastAndExtrapolation),
            e(g, Scheme::PastExtinctionDiffused)
        );
    }
}
