//! How far two 8-bit pictures are apart: PSNR of RGB images, the mean squared error, the largest
//! per-channel difference and a difference picture (the image itself is formed once, in
//! `model::image`).

use image::RgbImage;

/// Mean squared difference in 8-bit levels over all RGB channels (0 for empty images).
pub fn mse(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(
        a.dimensions(),
        b.dimensions(),
        "images must have the same size"
    );
    let se: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum();
    se / a.as_raw().len().max(1) as f64
}

/// PSNR in dB over all RGB channels; infinite for identical images.
pub fn psnr(a: &RgbImage, b: &RgbImage) -> f64 {
    let mse = mse(a, b);
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// Largest difference of any channel of any pixel, in 8-bit levels.
pub fn max_diff(a: &RgbImage, b: &RgbImage) -> u8 {
    assert_eq!(
        a.dimensions(),
        b.dimensions(),
        "images must have the same size"
    );
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| x.abs_diff(y))
        .max()
        .unwrap_or(0)
}

/// Per-pixel absolute difference, scaled by `gain`, for showing where two images disagree.
pub fn diff_image(a: &RgbImage, b: &RgbImage, gain: f32) -> RgbImage {
    let mut out = RgbImage::new(a.width(), a.height());
    for ((o, p), q) in out.pixels_mut().zip(a.pixels()).zip(b.pixels()) {
        for c in 0..3 {
            o[c] = ((p[c].abs_diff(q[c]) as f32) * gain).min(255.0) as u8;
        }
    }
    out
}
