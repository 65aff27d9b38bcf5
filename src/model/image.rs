//! The scene model's 8-bit image: premultiplied colour composited over the background, rounded,
//! no gamma. One function for the GPU frames' readback, the slabs' composite and the CPU ground
//! truth, so they form the same image from the same numbers.

use image::RgbImage;

/// A value of the model's image as an 8-bit level: `round(255 * clamp(v, 0, 1))`, no gamma.
pub fn level(v: f64) -> u8 {
    (255.0 * v.clamp(0.0, 1.0)).round() as u8
}

/// Premultiplied pixels as the model's 8-bit image: `level(C + (1 - A) background)`.
pub fn to_rgb8(px: &[[f32; 4]], size: [u32; 2], background: [f64; 3]) -> RgbImage {
    let mut img = RgbImage::new(size[0], size[1]);
    for (p, c) in img.pixels_mut().zip(px) {
        for k in 0..3 {
            p[k] = level(c[k] as f64 + (1.0 - c[3] as f64) * background[k]);
        }
    }
    img
}
