//! The one path from a file's facts to a volume. A reader parses its header into a [`Header`]
//! (dims, spacing, stored type, byte order, rescale, modality, what else it said) and says where
//! its voxels are ([`Data`]); [`read_volume`] reads them (only a slab's layers where `part`
//! asks and the data can address them), decodes them to physical values and finishes the volume
//! ([`finish_values`]: the options over the file's facts, normalised, downsampled).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::options::LoadOptions;
use super::stream::{bad, read_data, read_files, Layout};
use crate::error::{Error, Result};
use crate::volume::slab::{self, Slab};
use crate::volume::{Meta, Modality, Volume, VoxelType};

/// What a header reader found: the volume's facts, before its voxels are read.
pub(crate) struct Header {
    pub name: String,
    /// The whole volume's (the kept axes' where the file has more).
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    /// The type whose own scale the values keep: 8-bit data that is not rescaled stays 0..255
    /// (f32 where the numbers are not the stored bytes: ascii data, DICOM's modality values).
    pub dtype: VoxelType,
    pub big_endian: bool,
    /// `physical = slope * stored + intercept`.
    pub rescale: (f64, f64),
    /// The low bits of each stored integer that hold its value, where fewer than its width
    /// (DICOM's BitsStored below BitsAllocated): the others are cleared and the sign is
    /// extended from the highest kept bit, as DICOM readers do (real files hold garbage there).
    pub bits: Option<u32>,
    pub modality: Modality,
    pub meta: Meta,
}

/// One plane of a volume stored on its own (a DICOM slice or frame).
pub(crate) struct Plane {
    pub file: PathBuf,
    pub layout: Layout,
    /// Its own rescale (DICOM slices may each have one).
    pub rescale: (f64, f64),
}

/// A codec's decoder of planes: plane `z`'s values (physical already) and their stored type.
/// Planes are asked for in increasing `z`.
pub(crate) type PlaneDecoder<'a> = Box<dyn FnMut(u32) -> Result<(Vec<f32>, VoxelType)> + 'a>;

/// Where a volume's voxels are.
pub(crate) enum Data<'a> {
    /// One stream in one file (the header's own, or the one it names).
    Stream { file: PathBuf, layout: Layout },
    /// One stream spread over several files, an equal share each (NRRD and MetaImage lists
    /// and patterns).
    Files { files: Vec<PathBuf>, layout: Layout },
    /// Each plane in its own place, in z order.
    Planes(Vec<Plane>),
    /// Planes a codec decodes (TIFF pages, compressed DICOM pixel data), the header's dims[2]
    /// of them; the first one's stored type is the header's.
    Codec(PlaneDecoder<'a>),
}

/// Reads a volume's voxels where `data` says, decodes them as `h` says and finishes the volume:
/// the shared tail of every reader. A slab (`opts.part`) is read alone where the data can
/// address its layers (a stream's window, planes), else cut once decoded.
pub(crate) fn read_volume(
    path: &Path,
    mut h: Header,
    data: Data,
    opts: &LoadOptions,
    progress: Option<&AtomicU64>,
) -> Result<Volume> {
    let (values, part) = match data {
        Data::Stream { file, layout } => {
            let (layout, part) = match layout.window(h.dims, opts.part) {
                Some((w, s)) => (w, Some(s)),
                None => (layout, None),
            };
            let bytes = read_data(path, &file, &layout, progress)?;
            let dims = part.map_or(h.dims, |s| s.dims());
            (stored_values(path, &h, &layout, &bytes, dims)?, part)
        }
        Data::Files { files, layout } => {
            let bytes = read_files(path, &files, &layout, progress)?;
            (stored_values(path, &h, &layout, &bytes, h.dims)?, None)
        }
        Data::Planes(planes) => {
            let (range, part) = planes_of(h.dims, opts.part)?;
            let plane = h.dims[0] as usize * h.dims[1] as usize;
            let mut values = Vec::with_capacity(plane * range.len());
            let planes = planes
                .get(range)
                .ok_or_else(|| bad(path, "fewer planes than the volume's layers"))?;
            for p in planes {
                let bytes = read_data(&p.file, &p.file, &p.layout, progress)?;
                decode(&bytes, p.layout.dtype, &h, p.rescale, &mut values);
            }
            (values, part)
        }
        Data::Codec(mut decode_plane) => {
            let (range, part) = planes_of(h.dims, opts.part)?;
            let (mut values, mut stored) = (Vec::new(), None);
            for z in range {
                let (v, t) = decode_plane(z as u32)?;
                stored.get_or_insert(t);
                values.extend(v);
            }
            if let Some(t) = stored {
                h.dtype = t;
            }
            (values, part)
        }
    };
    finish_values(h, values, opts, part)
}

/// The planes (indices in z order) of the slab `part` asks for of a volume `dims` in size, and
/// the slab; every plane where no part is asked for.
fn planes_of(
    dims: [u32; 3],
    part: Option<(u32, u32)>,
) -> Result<(std::ops::Range<usize>, Option<Slab>)> {
    match part {
        Some((k, parts)) => {
            let s = Slab::part(dims, k, parts)?;
            Ok((s.first as usize..(s.first + s.count) as usize, Some(s)))
        }
        None => Ok((0..dims[2] as usize, None)),
    }
}

/// A stream's bytes as the volume's values (`dims` of them): the values the layout picks, each
/// decoded with the header's rescale.
fn stored_values(
    path: &Path,
    h: &Header,
    layout: &Layout,
    bytes: &[u8],
    dims: [u32; 3],
) -> Result<Vec<f32>> {
    let mut values = Vec::with_capacity(bytes.len() / layout.dtype.bytes());
    match layout.pick {
        None => decode(bytes, layout.dtype, h, h.rescale, &mut values),
        Some(strides) => {
            let picked = pick(path, bytes, layout.dtype.bytes(), dims, strides)?;
            decode(&picked, layout.dtype, h, h.rescale, &mut values);
        }
    }
    Ok(values)
}

/// The values at `strides` (in values) of x, y and z, `dims` of them, x fastest.
fn pick(path: &Path, bytes: &[u8], b: usize, dims: [u32; 3], strides: [u64; 3]) -> Result<Vec<u8>> {
    let n = dims.iter().map(|&d| d as usize).product::<usize>();
    let mut out = Vec::with_capacity(n * b);
    let [sx, sy, sz] = strides;
    for z in 0..dims[2] as u64 {
        for y in 0..dims[1] as u64 {
            for x in 0..dims[0] as u64 {
                let at = (x * sx + y * sy + z * sz) as usize * b;
                let v = bytes
                    .get(at..at + b)
                    .ok_or_else(|| bad(path, "the data ends before the volume's last value"))?;
                out.extend_from_slice(v);
            }
        }
    }
    Ok(out)
}

/// Decodes packed values of `dtype` in the header's byte order into `out` as
/// `slope * v + intercept`, keeping only the header's low bits of each integer where it says.
fn decode(bytes: &[u8], dtype: VoxelType, h: &Header, rescale: (f64, f64), out: &mut Vec<f32>) {
    let width = 8 * dtype.bytes() as u32;
    let integer = !matches!(dtype, VoxelType::F32 | VoxelType::F64);
    let Some(bits) = h.bits.filter(|&b| integer && (1..width).contains(&b)) else {
        dtype.decode_into(bytes, h.big_endian, rescale, out);
        return;
    };
    let signed = matches!(
        dtype,
        VoxelType::I8 | VoxelType::I16 | VoxelType::I32 | VoxelType::I64
    );
    let (slope, intercept) = rescale;
    let mask = (1u64 << bits) - 1;
    let shift = 64 - bits;
    out.extend(bytes.chunks_exact(dtype.bytes()).map(|c| {
        let v = c.iter().enumerate().fold(0u64, |v, (i, &byte)| {
            let at = if h.big_endian { c.len() - 1 - i } else { i };
            v | (byte as u64) << (8 * at)
        }) & mask;
        let v = if signed {
            ((v << shift) as i64 >> shift) as f64
        } else {
            v as f64
        };
        (v * slope + intercept) as f32
    }));
}

/// Turns stored bytes (the whole volume's, in the header's type) into the volume the
/// renderers take: [`finish_values`] after decoding.
pub(crate) fn finish(h: Header, bytes: &[u8], opts: &LoadOptions) -> Result<Volume> {
    let mut raw = Vec::with_capacity(bytes.len() / h.dtype.bytes());
    decode(bytes, h.dtype, &h, h.rescale, &mut raw);
    finish_values(h, raw, opts, None)
}

/// Physical values to the volume the renderers take: the options' spacing, range and HU mark
/// over the file's, normalised, downsampled. `part` is the slab the values already are, where
/// they were read alone; else a slab `opts.part` asks for is cut here, before the range is
/// taken.
pub(crate) fn finish_values(
    h: Header,
    raw: Vec<f32>,
    opts: &LoadOptions,
    part: Option<Slab>,
) -> Result<Volume> {
    let (mut h, mut raw, mut part) = (h, raw, part);
    match part {
        Some(s) => h.dims = s.dims(),
        None => {
            if let Some((k, parts)) = opts.part {
                let s = Slab::part(h.dims, k, parts)?;
                raw = slab::crop(raw, h.dims, s.first, s.count)?;
                h.dims = s.dims();
                part = Some(s);
            }
        }
    }
    let (mn, mx) = raw
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let identity = h.rescale == (1.0, 0.0);
    let mut meta = h.meta;
    if !raw.is_empty() && mn.is_finite() && mx.is_finite() {
        meta.physical_range = Some((mn as f64, mx as f64));
        let (s, i) = h.rescale;
        let back = |v: f32| (v as f64 - i) / s;
        meta.stored_range = Some(if s > 0.0 {
            (back(mn), back(mx))
        } else {
            (back(mx), back(mn))
        });
    }
    if !identity {
        meta.rescale = Some(h.rescale);
    }
    if meta.stored.is_empty() {
        meta.stored = h.dtype.name().into();
    }
    meta.hounsfield |= opts.hu;
    // 8-bit data on its own scale keeps the 0..255 range (and an exact 8-bit texture); anything
    // rescaled is physical numbers, ranged by their extremes.
    let source = if h.dtype == VoxelType::U8 && identity {
        VoxelType::U8
    } else {
        VoxelType::F32
    };
    let spacing = opts.spacing.unwrap_or(h.spacing);
    let mut v = Volume::from_raw(h.name, h.dims, spacing, source, raw, opts.range)?;
    v.modality = if meta.hounsfield {
        Modality::Ct
    } else {
        h.modality
    };
    v.meta = meta;
    v.part = part;
    match opts.downsample {
        Some(0) => Err(Error::BadDownsample(0)),
        Some(n) if n > 1 => v.downsample(n),
        _ => Ok(v),
    }
}

/// Header spacing, checked: a missing, zero or non-finite entry becomes 1 with a note.
pub(crate) fn spacing_or_one(s: [f64; 3], meta: &mut Meta) -> [f64; 3] {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if s.iter().all(|&v| ok(v)) {
        return s;
    }
    meta.notes.push(format!(
        "spacing {s:?} is not all positive: 1 used where it is not"
    ));
    s.map(|v| if ok(v) { v } else { 1.0 })
}
