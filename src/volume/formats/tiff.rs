//! TIFF stacks (`.tif`, `.tiff`): one page a slice, 8 to 64-bit integer and float greyscale
//! pages (uncompressed, deflate, LZW, PackBits; the `tiff` crate decodes), the first sample of a
//! multi-sample page with a note. Spacing from ImageJ's description (`spacing=`, `unit=`) and
//! the pages' X/YResolution where present.

use crate::files::File;
use std::io::BufReader;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use ::tiff::decoder::{Decoder, DecodingResult, Limits};
use ::tiff::tags::Tag;
use ::tiff::ColorType;

use super::decode::{read_volume, spacing_or_one, Data, Header};
use super::detect::named;
use super::options::LoadOptions;
use super::stream::{bad, io, MAX_DATA_BYTES};
use crate::error::Result;
use crate::volume::{Meta, Volume, VoxelType, MAX_VOXELS};

/// A page's samples per pixel, from its colour type.
fn samples(c: ColorType) -> (u16, u8) {
    match c {
        ColorType::Gray(b) | ColorType::Palette(b) => (1, b),
        ColorType::GrayA(b) => (2, b),
        ColorType::RGB(b) | ColorType::YCbCr(b) | ColorType::Lab(b) => (3, b),
        ColorType::RGBA(b) | ColorType::CMYK(b) => (4, b),
        ColorType::CMYKA(b) => (5, b),
        ColorType::Multiband {
            bit_depth,
            num_samples,
        } => (num_samples, bit_depth),
        _ => (1, 8),
    }
}

/// Every `step`th value of a page (its first sample per pixel), as f32, with the stored type.
fn page_values(r: DecodingResult, step: usize) -> (Vec<f32>, VoxelType) {
    macro_rules! take {
        ($v:expr, $t:expr) => {
            ($v.iter().step_by(step).map(|&x| x as f32).collect(), $t)
        };
    }
    match r {
        DecodingResult::U8(v) => take!(v, VoxelType::U8),
        DecodingResult::I8(v) => take!(v, VoxelType::I8),
        DecodingResult::U16(v) => take!(v, VoxelType::U16),
        DecodingResult::I16(v) => take!(v, VoxelType::I16),
        DecodingResult::U32(v) => take!(v, VoxelType::U32),
        DecodingResult::I32(v) => take!(v, VoxelType::I32),
        DecodingResult::U64(v) => take!(v, VoxelType::U64),
        DecodingResult::I64(v) => take!(v, VoxelType::I64),
        DecodingResult::F32(v) => take!(v, VoxelType::F32),
        DecodingResult::F64(v) => take!(v, VoxelType::F64),
        DecodingResult::F16(v) => (
            v.iter().step_by(step).map(|x| x.to_f32()).collect(),
            VoxelType::F32,
        ),
    }
}

/// `key=value` lines of an ImageJ description.
fn imagej(desc: &str, key: &str) -> Option<String> {
    desc.lines().find_map(|l| {
        l.split_once('=')
            .filter(|(k, _)| k.trim() == key)
            .map(|(_, v)| v.trim().to_string())
    })
}

/// The tiff crate parses and decodes throughout: all of it under the guard.
pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    super::guard::catch(path, || read(path, opts, progress))
}

/// Every IFD entry's values within the file, before the tiff crate reads them: it sizes
/// buffers by the declared counts (and prints a `dbg!` line on some it refuses), so a hostile
/// count is refused here with one error line. IFDs are followed until a repeat or the end.
fn check_ifds(path: &Path) -> Result<()> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = BufReader::new(crate::files::open(path).map_err(io(path))?);
    let size = f.get_ref().size().map_err(io(path))?;
    let mut head = [0u8; 16];
    if f.read_exact(&mut head[..8]).is_err() {
        return Ok(()); // the decoder names what is wrong
    }
    let little = &head[..2] == b"II";
    let u16_at = |b: &[u8]| {
        let a = [b[0], b[1]];
        if little {
            u16::from_le_bytes(a)
        } else {
            u16::from_be_bytes(a)
        }
    };
    let u32_at = |b: &[u8]| {
        let a = [b[0], b[1], b[2], b[3]];
        if little {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        }
    };
    let u64_at = |b: &[u8]| {
        let a: [u8; 8] = std::array::from_fn(|i| b[i]);
        if little {
            u64::from_le_bytes(a)
        } else {
            u64::from_be_bytes(a)
        }
    };
    let big = u16_at(&head[2..4]) == 43;
    let mut next = if big {
        if f.read_exact(&mut head[8..16]).is_err() {
            return Ok(());
        }
        u64_at(&head[8..16])
    } else {
        u32_at(&head[4..8]) as u64
    };
    let mut seen = std::collections::HashSet::new();
    while next != 0 && next < size && seen.insert(next) {
        f.seek(SeekFrom::Start(next)).map_err(io(path))?;
        let mut n = [0u8; 8];
        let count = if big {
            if f.read_exact(&mut n).is_err() {
                return Ok(());
            }
            u64_at(&n)
        } else {
            if f.read_exact(&mut n[..2]).is_err() {
                return Ok(());
            }
            u16_at(&n) as u64
        };
        let entry = if big { 20 } else { 12 };
        if next.saturating_add(count.saturating_mul(entry)) > size {
            return Err(bad(
                path,
                format!("a TIFF directory of {count} entries runs past the file"),
            ));
        }
        let mut e = vec![0u8; entry as usize];
        for _ in 0..count {
            f.read_exact(&mut e).map_err(io(path))?;
            let unit: u64 = match u16_at(&e[2..4]) {
                1 | 2 | 6 | 7 => 1,
                3 | 8 => 2,
                4 | 9 | 11 | 13 => 4,
                5 | 10 | 12 | 16 | 17 | 18 => 8,
                _ => 1,
            };
            let n = if big {
                u64_at(&e[4..12])
            } else {
                u32_at(&e[4..8]) as u64
            };
            if n.saturating_mul(unit) > size {
                return Err(bad(
                    path,
                    format!("a TIFF tag declares {n} values in a file of {size} bytes"),
                ));
            }
        }
        let mut o = [0u8; 8];
        next = if big {
            if f.read_exact(&mut o).is_err() {
                return Ok(());
            }
            u64_at(&o)
        } else {
            if f.read_exact(&mut o[..4]).is_err() {
                return Ok(());
            }
            u32_at(&o) as u64
        };
    }
    Ok(())
}

/// The pages' compression, the first page's ImageJ description and resolution: the meta and
/// spacing the stack's first directory gives.
fn facts(dec: &mut Decoder<BufReader<File>>, spp: u16) -> (Meta, [f64; 3]) {
    let mut meta = Meta {
        format: "TIFF".into(),
        ..Meta::default()
    };
    if spp > 1 {
        meta.notes
            .push(format!("{spp} samples a pixel: the first is shown"));
    }
    let compression = dec
        .find_tag_unsigned::<u16>(Tag::Compression)
        .ok()
        .flatten()
        .unwrap_or(1);
    meta.compression = match compression {
        1 => "none".into(),
        5 => "LZW".into(),
        8 | 0x80B2 => "deflate".into(),
        0x8005 => "PackBits".into(),
        c => format!("TIFF compression {c}"),
    };
    let desc = dec
        .get_tag_ascii_string(Tag::ImageDescription)
        .unwrap_or_default();
    let mut res = |t: Tag| -> Option<f64> {
        match dec.find_tag(t).ok().flatten()? {
            ::tiff::decoder::ifd::Value::Rational(n, d) if n > 0 && d > 0 => {
                Some(d as f64 / n as f64)
            }
            _ => None,
        }
    };
    let (sx, sy) = (res(Tag::XResolution), res(Tag::YResolution));
    let is_imagej = desc.starts_with("ImageJ=");
    let z = if is_imagej {
        imagej(&desc, "spacing").and_then(|s| s.parse::<f64>().ok())
    } else {
        None
    };
    let spacing = if is_imagej || z.is_some() {
        [sx.unwrap_or(1.0), sy.unwrap_or(1.0), z.unwrap_or(1.0)]
    } else {
        [1.0; 3]
    };
    if let Some(u) = imagej(&desc, "unit") {
        meta.space = format!("units: {u}");
    }
    let spacing = spacing_or_one(spacing, &mut meta);
    (meta, spacing)
}

/// The stack's pages, counted through their directories alone (nothing decoded).
fn count_pages(path: &Path) -> Result<u32> {
    let tiff_err = |e: ::tiff::TiffError| bad(path, format!("TIFF: {e}"));
    let f = crate::files::open(path).map_err(io(path))?;
    let mut d = Decoder::new(BufReader::new(f)).map_err(tiff_err)?;
    let mut n = 1u32;
    while d.more_images() {
        d.next_image().map_err(tiff_err)?;
        n += 1;
    }
    Ok(n)
}

fn read(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    check_ifds(path)?;
    let file = crate::files::open(path).map_err(io(path))?;
    let size = file.size().map_err(io(path))?;
    let tiff_err = |e: ::tiff::TiffError| bad(path, format!("TIFF: {e}"));
    let mut limits = Limits::default();
    // One page at a time: at most what a volume may hold, and what the file can expand to
    // (deflate's ratio tops out near 1032:1; a page past 2048x its file is a bomb).
    limits.decoding_buffer_size =
        MAX_DATA_BYTES.min(size.saturating_mul(2048) + (16 << 20)) as usize;
    limits.intermediate_buffer_size = 256 << 20;
    let mut dec = Decoder::new(BufReader::new(file))
        .map_err(tiff_err)?
        .with_limits(limits);
    let (w, h) = dec.dimensions().map_err(tiff_err)?;
    let (spp, _) = samples(dec.colortype().map_err(tiff_err)?);
    let (meta, spacing) = facts(&mut dec, spp);
    let pages = count_pages(path)?;
    let page_voxels = w as u64 * h as u64;
    if (pages as u64).saturating_mul(page_voxels) > MAX_VOXELS {
        return Err(bad(
            path,
            format!("the TIFF stack passes {MAX_VOXELS} voxels"),
        ));
    }
    let (name, modality) = named(path);
    let header = Header {
        modality,
        name,
        dims: [w, h, pages],
        spacing,
        // The pages say their sample type when decoded: the first decoded decides.
        dtype: VoxelType::U8,
        big_endian: false,
        rescale: (1.0, 0.0),
        bits: None,
        meta,
    };
    // Pages are decoded in order, those before the one asked for skipped (directories only).
    let (mut at, mut stored) = (0u32, None);
    let decode = move |page: u32| -> Result<(Vec<f32>, VoxelType)> {
        while at < page {
            dec.next_image().map_err(tiff_err)?;
            at += 1;
        }
        let (pw, ph) = dec.dimensions().map_err(tiff_err)?;
        if (pw, ph) != (w, h) {
            return Err(bad(
                path,
                format!("TIFF page {page} is {pw}x{ph}, the first {w}x{h}"),
            ));
        }
        let (v, t) = page_values(dec.read_image().map_err(tiff_err)?, spp as usize);
        if v.len() as u64 != page_voxels {
            return Err(bad(
                path,
                format!("TIFF page {page} holds {} of {page_voxels} pixels", v.len()),
            ));
        }
        if stored.is_some_and(|s| s != t) {
            return Err(bad(
                path,
                format!("TIFF page {page} has another sample type"),
            ));
        }
        stored = Some(t);
        if let Some(p) = progress {
            // Pages decode whole: progress in the file's share of them (an estimate).
            let done = page as u64 + 1;
            p.store(size.min(size / (done + 1) * done), Ordering::Relaxed);
        }
        Ok((v, t))
    };
    read_volume(path, header, Data::Codec(Box::new(decode)), opts, progress)
}
