//! GPU -> CPU: map a buffer and wait for it (the one place that does), texture layers copied out as
//! tight rows, and texel decoding. A web page cannot wait: there only [`read_texture_then`],
//! which hands the bytes to a callback once the browser has mapped them, brings anything back.

use crate::error::{Error, Result};
use crate::gpu::targets::texel_bytes;
use crate::gpu::GpuContext;

/// Whether this build may wait for the GPU (a browser's page may not).
pub const CAN_WAIT: bool = !cfg!(target_arch = "wasm32");

/// Waits for everything submitted, then returns the bytes of a `MAP_READ` buffer.
pub fn read_buffer(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    if !CAN_WAIT {
        return Err(Error::Gpu(
            "a web page cannot wait for the GPU to read a picture back".into(),
        ));
    }
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.wait_idle()?;
    rx.recv()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .map_err(|e| Error::Gpu(e.to_string()))?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| Error::Gpu(e.to_string()))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}

/// Copies the `width x height` corner of a texture layer to the CPU as tightly packed rows (wgpu
/// wants 256-byte rows).
pub fn read_texture(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    layer: u32,
    width: u32,
    height: u32,
) -> Result<Vec<u8>> {
    let (buffer, rows) = copy_out(ctx, texture, layer, width, height);
    Ok(rows.tight(&read_buffer(ctx, &buffer)?))
}

/// [`read_texture`] without waiting: `then` gets the rows once the GPU has them (on the desktop
/// at the device's next poll; in a browser when its event loop maps the buffer).
pub fn read_texture_then(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    width: u32,
    height: u32,
    then: impl FnOnce(Result<Vec<u8>>) + 'static + wgpu::WasmNotSend,
) {
    let (buffer, rows) = copy_out(ctx, texture, 0, width, height);
    let b = buffer.clone();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let bytes = r.map_err(|e| Error::Gpu(e.to_string())).and_then(|_| {
            let data = b
                .slice(..)
                .get_mapped_range()
                .map_err(|e| Error::Gpu(e.to_string()))?;
            Ok(rows.tight(&data))
        });
        b.unmap();
        then(bytes);
    });
}

/// A copy's rows: `unpadded` bytes of picture in each `padded` of buffer.
struct Rows {
    unpadded: u32,
    padded: u32,
}

impl Rows {
    fn tight(&self, data: &[u8]) -> Vec<u8> {
        data.chunks_exact(self.padded as usize)
            .flat_map(|row| &row[..self.unpadded as usize])
            .copied()
            .collect()
    }
}

/// Submits a copy of the `width x height` corner of a texture layer into a new `MAP_READ`
/// buffer.
fn copy_out(
    ctx: &GpuContext,
    texture: &wgpu::Texture,
    layer: u32,
    width: u32,
    height: u32,
) -> (wgpu::Buffer, Rows) {
    let bpp = texel_bytes(texture.format()) as u32;
    let unpadded = width * bpp;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback encoder"),
        });
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d {
                x: 0,
                y: 0,
                z: layer,
            },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    ctx.queue.submit([enc.finish()]);
    (buffer, Rows { unpadded, padded })
}

/// Decodes texels (f32, f16 or unorm8, any channel count) to f32.
pub fn decode_floats(format: wgpu::TextureFormat, bytes: &[u8]) -> Result<Vec<f32>> {
    use wgpu::TextureFormat as F;
    Ok(match format {
        F::Rgba32Float | F::R32Float => bytemuck::pod_collect_to_vec::<u8, f32>(bytes),
        F::Rgba16Float | F::R16Float => bytemuck::pod_collect_to_vec::<u8, half::f16>(bytes)
            .into_iter()
            .map(f32::from)
            .collect(),
        F::R8Unorm | F::Rgba8Unorm => bytes.iter().map(|&b| b as f32 / 255.0).collect(),
        f => return Err(Error::Gpu(format!("cannot decode texels of {f:?}"))),
    })
}
