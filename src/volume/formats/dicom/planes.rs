//! The series' planes for the shared data path: where every file's pixel data is native, each
//! plane's bytes where they lie; else a decoder that decodes each plane's frame by a codec.

use std::sync::atomic::{AtomicU64, Ordering};

use dicom_object::DefaultDicomObject;

use super::codec::{frame_values, open};
use super::{Native, Slice};
use crate::error::Result;
use crate::volume::formats::decode::{Plane, PlaneDecoder};
use crate::volume::formats::stream::{bad, Encoding, Layout, Offset};
use crate::volume::VoxelType;

/// Native pixel data in every file of the series, stored alike: each plane's bytes, where they
/// lie, with its rescale. None where any file needs a codec.
pub(super) fn native_planes(
    slices: &[Slice],
    planes: &[(usize, u32)],
) -> Result<Option<Vec<Plane>>> {
    let Some(kind) = slices[0].native else {
        return Ok(None);
    };
    let alike = |n: &Native| {
        (
            n.dtype,
            n.bits,
            n.big_endian,
            n.pixels.deflated_at.is_some(),
        ) == (
            kind.dtype,
            kind.bits,
            kind.big_endian,
            kind.pixels.deflated_at.is_some(),
        )
    };
    if !slices.iter().all(|s| s.native.as_ref().is_some_and(alike)) {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(planes.len());
    for &(i, frame) in planes {
        let s = &slices[i];
        let Some(Native { pixels, dtype, .. }) = s.native else {
            return Ok(None);
        };
        let plane = s.rows as u64 * s.cols as u64 * dtype.bytes() as u64;
        let need = plane * s.frames as u64;
        if (pixels.len as u64) < need {
            return Err(bad(
                &s.path,
                format!(
                    "its pixel data holds {} bytes, {} frames of {}x{} {} need {need}",
                    pixels.len,
                    s.frames,
                    s.cols,
                    s.rows,
                    dtype.name()
                ),
            ));
        }
        let at = pixels.at + frame as u64 * plane;
        let layout = match pixels.deflated_at {
            // In the inflated data set, which starts where the deflate stream does.
            Some(start) => Layout {
                byte_skip: at,
                ..Layout::at(Offset::At(start), Encoding::Deflate, plane, dtype)
            },
            None => Layout::at(Offset::At(at), Encoding::Raw, plane, dtype),
        };
        let rescale = if s.frame_rescales.len() == s.frames as usize && s.frames > 1 {
            s.frame_rescales[frame as usize]
        } else {
            s.rescale
        };
        out.push(Plane {
            file: s.path.clone(),
            layout,
            rescale,
        });
    }
    Ok(Some(out))
}

/// Compressed pixel data (or any a codec must read): each plane's frame decoded by
/// dicom-pixeldata (or pure_jpegls), each file opened once, its progress counted as its frames
/// are decoded.
pub(super) fn codec_planes<'a>(
    slices: &'a [Slice],
    planes: Vec<(usize, u32)>,
    progress: Option<&'a AtomicU64>,
) -> PlaneDecoder<'a> {
    let mut opened: Option<(usize, DefaultDicomObject)> = None;
    Box::new(move |z| {
        let &(i, frame) = planes
            .get(z as usize)
            .ok_or_else(|| bad(&slices[0].path, format!("no plane {z} in the series")))?;
        let s = &slices[i];
        let obj = match opened.take() {
            Some((j, obj)) if j == i => obj,
            _ => open(&s.path)?,
        };
        let v = frame_values(&s.path, &obj, frame);
        opened = Some((i, obj));
        let v = v?;
        let voxels = s.rows as u64 * s.cols as u64;
        if v.len() as u64 != voxels {
            return Err(bad(
                &s.path,
                format!("pixel data holds {} of {voxels} values", v.len()),
            ));
        }
        if let (Some(p), Ok(len)) = (progress, crate::files::len(&s.path)) {
            // The file's share of its frames.
            let share = |k: u64| len * k / s.frames as u64;
            let f = frame as u64;
            p.fetch_add(share(f + 1) - share(f), Ordering::Relaxed);
        }
        Ok((v, VoxelType::F32))
    })
}
