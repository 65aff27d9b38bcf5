//! Soft shadows' blur kernels, as numbers: where three taps suffice and, wider, Young and van
//! Vliet's recursive Gaussian tuned to an exact variance. Frame setup (`super::frame`) picks a
//! kernel per axis from the spread; the blur pass (`shaders/blur.wgsl`) runs it.

/// Variance (texels^2) up to which an axis of a blur is three taps `(a, 1 - 2a, a)`, `a = v / 2`
/// (exact variance, weights >= 0 up to 2/3); wider, Young and van Vliet's recursive filter,
/// which holds its variance from about 0.37 texels^2 up and costs the same at any spread
/// (measured on lavapipe, the head CT at 800x600, MSPP m = 8: a 17-tap sampled kernel an
/// invocation a texel took 230 ms of blurs a frame where the recursive filter takes 30-50).
pub const NARROW_VARIANCE: f64 = 0.5;
const _: () = assert!(
    NARROW_VARIANCE <= 2.0 / 3.0,
    "three taps' weights stay >= 0"
);

/// Young and van Vliet's recursive Gaussian `(B, a1, a2, a3)` for the parameter sigma (texels):
/// `w[i] = B x[i] + a1 w[i-1] + a2 w[i-2] + a3 w[i-3]`, then the same backward.
pub fn young_van_vliet(sigma: f64) -> [f64; 4] {
    let q = if sigma >= 2.5 {
        0.98711 * sigma - 0.96330
    } else {
        3.97156 - 4.14554 * (1.0 - 0.26891 * sigma).max(0.0).sqrt()
    };
    let b0 = 1.57825 + 2.44413 * q + 1.4281 * q * q + 0.422205 * q * q * q;
    let b1 = 2.44413 * q + 2.85619 * q * q + 1.26661 * q * q * q;
    let b2 = -(1.4281 * q * q + 1.26661 * q * q * q);
    let b3 = 0.422205 * q * q * q;
    [1.0 - (b1 + b2 + b3) / b0, b1 / b0, b2 / b0, b3 / b0]
}

/// The variance of the forward-and-backward recursive filter's impulse response (numerically).
pub fn recursive_variance(c: [f64; 4], sigma: f64) -> f64 {
    let half = (10.0 * sigma).ceil() as usize + 16;
    let n = 2 * half + 1;
    let mut w = vec![0.0; n];
    for i in 0..n {
        let x = if i == half { 1.0 } else { 0.0 };
        let at = |k: usize| if i >= k { w[i - k] } else { 0.0 };
        w[i] = c[0] * x + c[1] * at(1) + c[2] * at(2) + c[3] * at(3);
    }
    let mut y = vec![0.0; n];
    for i in (0..n).rev() {
        let at = |k: usize| if i + k < n { y[i + k] } else { 0.0 };
        y[i] = c[0] * w[i] + c[1] * at(1) + c[2] * at(2) + c[3] * at(3);
    }
    let total: f64 = y.iter().sum();
    let mean: f64 = y.iter().enumerate().map(|(i, v)| i as f64 * v).sum::<f64>() / total;
    y.iter()
        .enumerate()
        .map(|(i, v)| (i as f64 - mean).powi(2) * v)
        .sum::<f64>()
        / total
}

/// The recursive filter whose impulse response has variance `v` texels^2 (its parameter tuned
/// by bisection: Young and van Vliet's formula is a few percent off), and that parameter.
pub fn recursive_for(v: f64) -> ([f64; 4], f64) {
    let sigma = bisect(0.5, 4.0 * v.sqrt() + 4.0, |s| {
        recursive_variance(young_van_vliet(s), s) < v
    });
    (young_van_vliet(sigma), sigma)
}

/// The point between lo and hi where `below` turns false (it is true below it).
fn bisect(mut lo: f64, mut hi: f64, below: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if below(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
