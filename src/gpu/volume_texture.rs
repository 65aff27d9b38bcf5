//! Volume -> GPU: the 3D texture (linear filter, clamp to edge) and the baked TF table.

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::model::caps::DeviceCaps;
use crate::model::transfer::{TransferFunction, LUT_SIZE};
use crate::volume::{Volume, VoxelType};

/// The volume as a filterable 3D texture.
pub struct VolumeTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub format: wgpu::TextureFormat,
    pub dims: [u32; 3],
    pub bytes: u64,
}

/// Fails with the downsample factor that would fit when a volume exceeds the device's 3D limit.
pub fn check_fits(dims: [u32; 3], limit: u32) -> Result<()> {
    let big = dims.iter().copied().max().unwrap_or(0);
    if big > limit {
        return Err(Error::OverTextureLimit {
            nx: dims[0],
            ny: dims[1],
            nz: dims[2],
            limit,
            suggest: big.div_ceil(limit),
        });
    }
    Ok(())
}

/// A volume as it fits a device's 3D textures (see [`fitted`]).
pub struct Fitted {
    pub volume: Volume,
    /// The downsample factor taken, 1 for none.
    pub factor: u32,
    /// The dims before.
    pub from: [u32; 3],
    /// The side it was fitted to.
    pub limit: u32,
}

impl Fitted {
    /// What the viewer says where it downsampled (nothing where it did not).
    pub fn note(&self) -> Option<String> {
        (self.factor > 1).then(|| {
            format!(
                "downsampled {}x from {:?} to fit the adapter's 3D textures of {}",
                self.factor, self.from, self.limit
            )
        })
    }
}

/// The one fit-to-device rule: `v` as it fits a device's 3D textures of side `limit`, itself or
/// downsampled by the least factor that fits. A viewer opens a large file this way, with a note,
/// where `render` refuses it with the factor to ask for ([`check_fits`]).
pub fn fitted(v: Volume, limit: u32) -> Result<Fitted> {
    let from = v.dims;
    let (volume, factor) = match check_fits(v.dims, limit) {
        Err(Error::OverTextureLimit { suggest, .. }) => (v.downsample(suggest)?, suggest),
        _ => (v, 1),
    };
    Ok(Fitted {
        volume,
        factor,
        from,
        limit,
    })
}

/// The texture format a volume takes on a device: 8-bit data on its native range stays 8 bits,
/// exactly; anything else needs more precision: f32 where the adapter can filter it, else f16
/// (11 significant bits).
pub fn format_for(vol: &Volume, caps: &DeviceCaps) -> wgpu::TextureFormat {
    if vol.source_type == VoxelType::U8 && vol.range == (0.0, 255.0) {
        wgpu::TextureFormat::R8Unorm
    } else {
        filterable_float(caps)
    }
}

/// One float channel the device filters: f32 where it can, else f16.
pub fn filterable_float(caps: &DeviceCaps) -> wgpu::TextureFormat {
    if caps.float32_filterable {
        wgpu::TextureFormat::R32Float
    } else {
        wgpu::TextureFormat::R16Float
    }
}

/// Bytes the volume's texture takes on a device (`--max-volume-bytes` holds them to a cap).
pub fn texture_bytes(vol: &Volume, caps: &DeviceCaps) -> u64 {
    let texel = format_for(vol, caps).block_copy_size(None).unwrap_or(4) as u64;
    vol.dims.iter().map(|&d| d as u64).product::<u64>() * texel
}

/// Refuses a volume texture of `bytes` over `cap` (`--max-volume-bytes`, per process; with
/// `ranks` slabs, per rank), saying how many ranks would hold it: each rank holds its slab and
/// a margin, so one more than the bytes divide.
pub fn check_cap(bytes: u64, cap: Option<u64>, ranks: u32) -> Result<()> {
    match cap {
        Some(cap) if bytes > cap => Err(Error::VolumeTooLarge {
            bytes,
            cap,
            ranks: bytes.div_ceil(cap.max(1)) * ranks as u64 + 1,
        }),
        _ => Ok(()),
    }
}

impl VolumeTexture {
    pub fn new(ctx: &GpuContext, vol: &Volume) -> Result<Self> {
        Self::labelled(ctx, vol, "volume")
    }

    /// [`VolumeTexture::new`] under another label (a scalar layer's).
    pub fn labelled(ctx: &GpuContext, vol: &Volume, label: &str) -> Result<Self> {
        check_fits(vol.dims, ctx.caps.max_texture_3d)?;
        let format = format_for(vol, &ctx.caps);
        let (format, data): (wgpu::TextureFormat, Vec<u8>) = if format
            == wgpu::TextureFormat::R8Unorm
        {
            let d = vol
                .values
                .iter()
                .map(|v| (v * 255.0).round() as u8)
                .collect();
            (wgpu::TextureFormat::R8Unorm, d)
        } else if format == wgpu::TextureFormat::R32Float {
            (
                wgpu::TextureFormat::R32Float,
                bytemuck::cast_slice(&vol.values).to_vec(),
            )
        } else {
            let h: Vec<half::f16> = vol.values.iter().map(|&v| half::f16::from_f32(v)).collect();
            (
                wgpu::TextureFormat::R16Float,
                bytemuck::cast_slice(&h).to_vec(),
            )
        };
        texture_3d(ctx, label, vol.dims, format, &data)
    }
}

/// The volume's central differences for local shading (`Gradient::Texture`): per voxel and
/// axis half the difference of its two neighbours (clamped at the edges), as RGBA f16. Sampled
/// trilinearly a voxel or more inside the box and the cut, this is exactly the central
/// difference of trilinear samples the model takes (a shift by one voxel keeps the weights),
/// over one voxel: one lookup instead of six.
pub fn gradient_texture(ctx: &GpuContext, vol: &Volume) -> Result<VolumeTexture> {
    use rayon::prelude::*;
    let [nx, ny, nz] = vol.dims.map(|d| d as usize);
    let at = |x: usize, y: usize, z: usize| vol.values[x + nx * (y + ny * z)];
    let texels: Vec<[half::f16; 4]> = (0..nx * ny * nz)
        .into_par_iter()
        .map(|i| {
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let d = |a: f32, b: f32| half::f16::from_f32(0.5 * (a - b));
            [
                d(at((x + 1).min(nx - 1), y, z), at(x.saturating_sub(1), y, z)),
                d(at(x, (y + 1).min(ny - 1), z), at(x, y.saturating_sub(1), z)),
                d(at(x, y, (z + 1).min(nz - 1)), at(x, y, z.saturating_sub(1))),
                half::f16::ZERO,
            ]
        })
        .collect();
    texture_3d(
        ctx,
        "volume gradient",
        vol.dims,
        wgpu::TextureFormat::Rgba16Float,
        bytemuck::cast_slice(&texels),
    )
}

/// A filterable 3D texture of `dims` texels of `format`, holding `data`.
pub fn texture_3d(
    ctx: &GpuContext,
    label: &str,
    dims: [u32; 3],
    format: wgpu::TextureFormat,
    data: &[u8],
) -> Result<VolumeTexture> {
    check_fits(dims, ctx.caps.max_texture_3d)?;
    let bpp = format.block_copy_size(None).unwrap_or(1);
    let [nx, ny, nz] = dims;
    let size = wgpu::Extent3d {
        width: nx,
        height: ny,
        depth_or_array_layers: nz,
    };
    let texture = ctx.scoped(|| {
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D3,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(nx * bpp),
                rows_per_image: Some(ny),
            },
            size,
        );
        Ok(texture)
    })?;
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some(&format!("{label} view")),
        ..Default::default()
    });
    Ok(VolumeTexture {
        texture,
        view,
        format,
        dims,
        bytes: data.len() as u64,
    })
}

/// The TF as a 1D table of RGBA f32, read with `textureLoad` and interpolated in the shader.
pub struct TfTexture {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub bytes: u64,
}

impl TfTexture {
    /// A table of `LUT_SIZE` RGBA f32 entries (the TF, or its pre-integration).
    pub fn new(ctx: &GpuContext, label: &str) -> Self {
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: LUT_SIZE as u32,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D1,
            format: wgpu::TextureFormat::Rgba32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some(&format!("{label} view")),
            ..Default::default()
        });
        TfTexture {
            texture,
            view,
            bytes: (LUT_SIZE * 16) as u64,
        }
    }

    /// The TF's table.
    pub fn upload(&self, ctx: &GpuContext, tf: &TransferFunction) {
        self.upload_table(ctx, &tf.bake());
    }

    pub fn upload_table(&self, ctx: &GpuContext, table: &[[f32; 4]]) {
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(table),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(LUT_SIZE as u32 * 16),
                rows_per_image: None,
            },
            wgpu::Extent3d {
                width: LUT_SIZE as u32,
                height: 1,
                depth_or_array_layers: 1,
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_volume_over_the_limit_is_downsampled_by_the_least_factor_that_fits() {
        let v = crate::volume::synthetic::by_name("blobs", 64).unwrap();
        let same = fitted(v.clone(), 64).unwrap();
        assert_eq!((same.volume.dims, same.factor), (v.dims, 1));
        assert_eq!(same.note(), None);
        // 64 voxels into 30: a factor of 3 (2 leaves 32), 22 voxels (a partial block at the end).
        let small = fitted(v, 30).unwrap();
        assert_eq!(small.factor, 3);
        let d = small.volume.dims;
        assert!(d.iter().all(|&d| d <= 30), "{d:?}");
        assert_eq!(d[0], 22);
        let note = small.note().unwrap();
        let from = format!("3x from {:?}", small.from);
        assert!(note.contains(&from) && note.ends_with("of 30"), "{note}");
    }
}
