//! Reading a view's results back: the eye buffer's premultiplied pixels (refusing any that is
//! not finite), and the light a frame's slices let through, from where its plan says it sits.

use crate::error::{Error, Result};
use crate::gpu::readback::{decode_floats, read_texture};
use crate::gpu::targets::{EyeTarget, ShadowTargets};
use crate::gpu::GpuContext;
use crate::plan::FramePlan;

/// A light map: transmittance texels of the light buffers' used part (row 0 first), and its size.
pub type LightMap = (Vec<f32>, [u32; 2]);

/// The eye buffer's premultiplied RGBA, row 0 at the top; an error where a pixel is not finite
/// (a NaN must never reach a picture unseen).
pub fn read_eye(ctx: &GpuContext, eye: &EyeTarget) -> Result<Vec<[f32; 4]>> {
    let bytes = read_texture(ctx, &eye.texture, 0, eye.width, eye.height)?;
    decode_eye(eye.format, eye.width, &bytes)
}

/// [`read_eye`] without waiting (a web page): `then` gets the pixels once they are back.
pub fn read_eye_then(
    ctx: &GpuContext,
    eye: &EyeTarget,
    then: impl FnOnce(Result<Vec<[f32; 4]>>) + 'static + wgpu::WasmNotSend,
) {
    let (format, w) = (eye.format, eye.width);
    crate::gpu::readback::read_texture_then(ctx, &eye.texture, w, eye.height, move |bytes| {
        then(bytes.and_then(|b| decode_eye(format, w, &b)))
    });
}

/// An eye buffer's texels as RGBA, refused where any is not finite.
fn decode_eye(format: wgpu::TextureFormat, w: u32, bytes: &[u8]) -> Result<Vec<[f32; 4]>> {
    let px = decode_floats(format, bytes)?;
    if let Some(i) = px.iter().position(|v| !v.is_finite()) {
        let p = i / 4;
        return Err(Error::Gpu(format!(
            "the frame has a non-finite pixel at ({}, {}): {}",
            p as u32 % w,
            p as u32 / w,
            px[i]
        )));
    }
    Ok(px
        .chunks_exact(4)
        .map(|c| [c[0], c[1], c[2], c[3]])
        .collect())
}

/// The light `plan`'s slices let through, without the incoming light; None where the frame had
/// no shadows. A frame with shadows but no slice lets everything through.
pub fn read_light_map(
    ctx: &GpuContext,
    targets: &ShadowTargets,
    plan: &FramePlan,
) -> Result<Option<LightMap>> {
    let Some(shadow) = plan.shadow else {
        return Ok(None);
    };
    let [w, h] = shadow.size;
    let Some(fl) = plan.final_light else {
        return Ok(Some((vec![1.0; (w * h) as usize], [w, h])));
    };
    let set = &targets.sets[fl.set];
    let fmt = set.texture.format();
    let comps = fmt.components() as usize;
    let bytes = read_texture(ctx, &set.texture, fl.layer, w, h)?;
    let v = decode_floats(fmt, &bytes)?;
    let map = (0..(w * h) as usize)
        .map(|i| v[i * comps + fl.component as usize])
        .collect();
    Ok(Some((map, [w, h])))
}
