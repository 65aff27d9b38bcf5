//! NIfTI-1 and NIfTI-2 (`.nii`, `.nii.gz`, and `.hdr`/`.img` pairs, the image possibly
//! gzipped), either byte order. Read here rather than with the `nifti` crate, which rejects
//! NIfTI-2 and allocates what a header declares before checking it against the file: the
//! header is a fixed layout of 348 or 540 bytes. `scl_slope`/`scl_inter` are applied where the
//! slope is finite and not 0; a 4-D file shows its first volume and says so.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::decode::{read_volume, spacing_or_one, Data, Header as Facts};
use super::detect::named;
use super::options::LoadOptions;
use super::stream::{bad, data_bytes, io, Encoding, Layout, Offset};
use crate::error::Result;
use crate::volume::{Meta, Volume, VoxelType};

fn datatype(code: i64) -> std::result::Result<VoxelType, &'static str> {
    Ok(match code {
        2 => VoxelType::U8,
        4 => VoxelType::I16,
        8 => VoxelType::I32,
        16 => VoxelType::F32,
        64 => VoxelType::F64,
        256 => VoxelType::I8,
        512 => VoxelType::U16,
        768 => VoxelType::U32,
        1024 => VoxelType::I64,
        1280 => VoxelType::U64,
        1 => return Err("binary (1 bit)"),
        32 | 1792 | 2048 => return Err("complex"),
        128 | 2304 => return Err("RGB colour"),
        1536 => return Err("128-bit float"),
        _ => return Err("unknown"),
    })
}

/// A header's fields, whichever version.
struct Header {
    version: u8,
    big_endian: bool,
    dims: Vec<i64>,
    datatype: i64,
    intent_code: i64,
    pixdim: [f64; 8],
    vox_offset: f64,
    slope: f64,
    inter: f64,
    qform_code: i64,
    sform_code: i64,
    quatern: [f64; 3],
    qoffset: [f64; 3],
    srow: [[f64; 4]; 3],
    magic: [u8; 4],
    descrip: String,
}

/// The first `N` bytes of `b` (which has at least that many: the header's length is checked
/// before any field is read).
fn array<const N: usize>(b: &[u8]) -> [u8; N] {
    std::array::from_fn(|i| b[i])
}

fn parse(path: &Path, h: &[u8]) -> Result<Header> {
    if h.len() < 348 {
        return Err(bad(
            path,
            format!("a NIfTI header has 348 or 540 bytes, this file {}", h.len()),
        ));
    }
    let size_le = i32::from_le_bytes(array(&h[0..4]));
    let size_be = i32::from_be_bytes(array(&h[0..4]));
    let (version, be) = match (size_le, size_be) {
        (348, _) => (1, false),
        (_, 348) => (1, true),
        (540, _) => (2, false),
        (_, 540) => (2, true),
        _ => {
            return Err(bad(
                path,
                format!("not a NIfTI header (sizeof_hdr {size_le})"),
            ))
        }
    };
    if version == 2 && h.len() < 540 {
        return Err(bad(
            path,
            "a NIfTI-2 header has 540 bytes; the file ends before",
        ));
    }
    let i16_at = |o: usize| {
        let a = [h[o], h[o + 1]];
        (if be {
            i16::from_be_bytes(a)
        } else {
            i16::from_le_bytes(a)
        }) as i64
    };
    let i32_at = |o: usize| {
        let a: [u8; 4] = array(&h[o..o + 4]);
        (if be {
            i32::from_be_bytes(a)
        } else {
            i32::from_le_bytes(a)
        }) as i64
    };
    let i64_at = |o: usize| {
        let a: [u8; 8] = array(&h[o..o + 8]);
        if be {
            i64::from_be_bytes(a)
        } else {
            i64::from_le_bytes(a)
        }
    };
    // NIfTI-1 stores f32: read as the shortest decimal that rounds to it (0.957, not
    // 0.9570000171661377), what the writer meant, so its spacing matches the same volume's
    // in any other format.
    let f32_at = |o: usize| {
        let a: [u8; 4] = array(&h[o..o + 4]);
        let x = if be {
            f32::from_be_bytes(a)
        } else {
            f32::from_le_bytes(a)
        };
        x.to_string().parse::<f64>().unwrap_or(x as f64)
    };
    let f64_at = |o: usize| {
        let a: [u8; 8] = array(&h[o..o + 8]);
        if be {
            f64::from_be_bytes(a)
        } else {
            f64::from_le_bytes(a)
        }
    };
    let text = |o: usize, n: usize| {
        let b = &h[o..o + n];
        let end = b.iter().position(|&c| c == 0).unwrap_or(n);
        String::from_utf8_lossy(&b[..end]).trim().to_string()
    };
    Ok(if version == 1 {
        Header {
            version,
            big_endian: be,
            dims: (0..8).map(|i| i16_at(40 + 2 * i)).collect(),
            datatype: i16_at(70),
            intent_code: i16_at(68),
            pixdim: std::array::from_fn(|i| f32_at(76 + 4 * i)),
            vox_offset: f32_at(108),
            slope: f32_at(112),
            inter: f32_at(116),
            qform_code: i16_at(252),
            sform_code: i16_at(254),
            quatern: [f32_at(256), f32_at(260), f32_at(264)],
            qoffset: [f32_at(268), f32_at(272), f32_at(276)],
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f32_at(280 + 16 * r + 4 * c))),
            magic: array(&h[344..348]),
            descrip: text(148, 80),
        }
    } else {
        Header {
            version,
            big_endian: be,
            dims: (0..8).map(|i| i64_at(16 + 8 * i)).collect(),
            datatype: i16_at(12),
            intent_code: i32_at(504),
            pixdim: std::array::from_fn(|i| f64_at(104 + 8 * i)),
            vox_offset: i64_at(168) as f64,
            slope: f64_at(176),
            inter: f64_at(184),
            qform_code: i32_at(344),
            sform_code: i32_at(348),
            quatern: [f64_at(352), f64_at(360), f64_at(368)],
            qoffset: [f64_at(376), f64_at(384), f64_at(392)],
            srow: std::array::from_fn(|r| std::array::from_fn(|c| f64_at(400 + 32 * r + 8 * c))),
            magic: array(&h[4..8]),
            descrip: text(240, 80),
        }
    })
}

/// Reads the first `n` bytes of a file, through gzip where it starts with gzip's magic.
fn head_of(path: &Path, n: u64) -> Result<(Vec<u8>, bool)> {
    let mut f = crate::files::open(path).map_err(io(path))?;
    let mut magic = [0u8; 2];
    let got = f.read(&mut magic).map_err(io(path))?;
    let gz = got == 2 && magic == [0x1f, 0x8b];
    let f = crate::files::open(path).map_err(io(path))?;
    let mut out = Vec::new();
    if gz {
        flate2::read::MultiGzDecoder::new(f)
            .take(n)
            .read_to_end(&mut out)
            .map_err(|e| bad(path, format!("the gzip stream is corrupt: {e}")))?;
    } else {
        f.take(n).read_to_end(&mut out).map_err(io(path))?;
    }
    Ok((out, gz))
}

fn is_gz(path: &Path) -> Result<bool> {
    let mut magic = [0u8; 2];
    let mut f = crate::files::open(path).map_err(io(path))?;
    Ok(f.read(&mut magic).map_err(io(path))? == 2 && magic == [0x1f, 0x8b])
}

/// The header and image files of a path: itself for `.nii`, the pair for `.hdr`/`.img`.
fn pair(path: &Path) -> (PathBuf, Option<PathBuf>) {
    let s = path.to_string_lossy().to_string();
    let lower = s.to_ascii_lowercase();
    let swap = |from: &str, to: &str| -> Option<PathBuf> {
        lower
            .ends_with(from)
            .then(|| PathBuf::from(format!("{}{to}", &s[..s.len() - from.len()])))
    };
    let first = |c: Vec<Option<PathBuf>>| c.into_iter().flatten().find(|p| crate::files::exists(p));
    if lower.ends_with(".img") || lower.ends_with(".img.gz") {
        let hdr = first(vec![
            swap(".img", ".hdr"),
            swap(".img.gz", ".hdr"),
            swap(".img.gz", ".hdr.gz"),
        ]);
        return (
            hdr.unwrap_or_else(|| path.to_path_buf()),
            Some(path.to_path_buf()),
        );
    }
    if lower.ends_with(".hdr") || lower.ends_with(".hdr.gz") {
        let img = first(vec![
            swap(".hdr", ".img"),
            swap(".hdr", ".img.gz"),
            swap(".hdr.gz", ".img.gz"),
        ]);
        return (path.to_path_buf(), img);
    }
    (path.to_path_buf(), None)
}

/// Rows of the quaternion's rotation (qform), NIfTI's formula with the `qfac` of pixdim[0].
fn quaternion_rows(q: [f64; 3], qfac: f64) -> [[f64; 3]; 3] {
    let [b, c, d] = q;
    let a = (1.0 - (b * b + c * c + d * d)).max(0.0).sqrt();
    let r = [
        [
            a * a + b * b - c * c - d * d,
            2.0 * (b * c - a * d),
            2.0 * (b * d + a * c),
        ],
        [
            2.0 * (b * c + a * d),
            a * a + c * c - b * b - d * d,
            2.0 * (c * d - a * b),
        ],
        [
            2.0 * (b * d - a * c),
            2.0 * (c * d + a * b),
            a * a + d * d - c * c - b * b,
        ],
    ];
    let s = if qfac < 0.0 { -1.0 } else { 1.0 };
    // Columns are the index axes' directions: rows of the result are per index axis.
    std::array::from_fn(|axis| {
        std::array::from_fn(|w| r[w][axis] * if axis == 2 { s } else { 1.0 })
    })
}

/// The header's facts: which file holds the image (and whether its magic says one file or a
/// pair), the dims, stored type, spacing, rescale, orientation and notes.
fn facts(hdr_path: &Path, h: &Header) -> Result<(bool, Facts)> {
    let single = match h.version {
        1 => &h.magic[..3] == b"n+1",
        _ => &h.magic[..3] == b"n+2",
    };
    let pair_magic = match h.version {
        1 => &h.magic[..3] == b"ni1",
        _ => &h.magic[..3] == b"ni2",
    };
    if !single && !pair_magic {
        return Err(bad(
            hdr_path,
            format!(
                "NIfTI magic {:?} is neither single-file nor pair",
                String::from_utf8_lossy(&h.magic)
            ),
        ));
    }
    let ndim = h.dims[0];
    if !(1..=7).contains(&ndim) {
        return Err(bad(hdr_path, format!("NIfTI dim[0] = {ndim} (1 to 7)")));
    }
    let size = |i: usize| if (i as i64) <= ndim { h.dims[i] } else { 1 };
    let mut dims = [1u32; 3];
    for (j, d) in dims.iter_mut().enumerate() {
        let v = size(j + 1);
        if v < 1 || v > u32::MAX as i64 {
            return Err(bad(hdr_path, format!("NIfTI dim[{}] = {v}", j + 1)));
        }
        *d = v as u32;
    }
    let mut meta = Meta {
        format: format!("NIfTI-{}", h.version),
        ..Meta::default()
    };
    // Saturating: hostile dims must not overflow (nor wrap to a small count).
    let later: i64 = (4..=7).fold(1i64, |a, i| a.saturating_mul(size(i).max(1)));
    if (4..=7).any(|i| size(i) < 1) {
        return Err(bad(hdr_path, "NIfTI dims past the third are below 1"));
    }
    if later > 1 {
        meta.notes.push(format!(
            "a {ndim}-D file of {later} volumes: the first is shown"
        ));
    }
    let dtype = datatype(h.datatype).map_err(|what| {
        bad(
            hdr_path,
            format!(
                "NIfTI datatype {} ({what}) is not a scalar type mspp reads",
                h.datatype
            ),
        )
    })?;
    meta.stored = dtype.name().into();
    let spacing = spacing_or_one(
        [h.pixdim[1].abs(), h.pixdim[2].abs(), h.pixdim[3].abs()],
        &mut meta,
    );
    let rescale = if h.slope.is_finite() && h.slope != 0.0 {
        (h.slope, if h.inter.is_finite() { h.inter } else { 0.0 })
    } else {
        (1.0, 0.0)
    };
    orientation(h, &mut meta);
    meta.holds_labels = h.intent_code == NIFTI_INTENT_LABEL;
    if !h.descrip.is_empty() {
        meta.notes.push(format!("description: {}", h.descrip));
    }
    let (name, modality) = named(hdr_path);
    let facts = Facts {
        modality,
        name,
        dims,
        spacing,
        dtype,
        big_endian: h.big_endian,
        rescale,
        bits: None,
        meta,
    };
    Ok((single, facts))
}

/// NIfTI's intent code for voxels that are labels (an atlas, a segmentation), whose names an
/// intent_name or a table beside the file may give.
const NIFTI_INTENT_LABEL: i64 = 1002;

/// A form code as the space it names, for [`Meta::frame_of_reference`]: two files compare by
/// it (a code past the standard's five is named by its number only).
fn frame_of_reference(form: &str, code: i64) -> String {
    let name = match code {
        1 => "scanner anatomical",
        2 => "aligned anatomical",
        3 => "Talairach",
        4 => "MNI 152",
        5 => "template",
        _ => return format!("NIfTI {form} code {code}"),
    };
    format!("NIfTI {form} code {code} ({name})")
}

/// The index axes' world directions and the first voxel's position: the sform where it is
/// set, else the qform; with the space the code used says they are in.
fn orientation(h: &Header, meta: &mut Meta) {
    if h.sform_code > 0 {
        meta.frame_of_reference = Some(frame_of_reference("sform", h.sform_code));
        let col = |c: usize| {
            let v = [h.srow[0][c], h.srow[1][c], h.srow[2][c]];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 0.0 {
                v.map(|x| x / n)
            } else {
                v
            }
        };
        meta.directions = Some([col(0), col(1), col(2)]);
        meta.origin = Some([h.srow[0][3], h.srow[1][3], h.srow[2][3]]);
        meta.space = "RAS (sform)".into();
    } else if h.qform_code > 0 {
        meta.frame_of_reference = Some(frame_of_reference("qform", h.qform_code));
        meta.directions = Some(quaternion_rows(h.quatern, h.pixdim[0]));
        meta.origin = Some(h.qoffset);
        meta.space = "RAS (qform)".into();
    }
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let (hdr_path, img) = pair(path);
    let (head, gz) = head_of(&hdr_path, 540)?;
    let h = parse(&hdr_path, &head)?;
    let (single, mut facts) = facts(&hdr_path, &h)?;
    let want = data_bytes(&hdr_path, facts.dims, facts.dtype)?;
    let (data_file, offset) = if single {
        if !h.vox_offset.is_finite() || h.vox_offset < 0.0 || h.vox_offset > 1e12 {
            return Err(bad(&hdr_path, format!("NIfTI vox_offset {}", h.vox_offset)));
        }
        (hdr_path.clone(), h.vox_offset as u64)
    } else {
        let img =
            img.ok_or_else(|| bad(&hdr_path, "a NIfTI pair header without its .img beside it"))?;
        let off = if h.vox_offset.is_finite() && h.vox_offset > 0.0 {
            h.vox_offset as u64
        } else {
            0
        };
        (img, off)
    };
    let data_gz = if data_file == hdr_path {
        gz
    } else {
        is_gz(&data_file)?
    };
    let enc = if data_gz {
        Encoding::Gzip
    } else {
        Encoding::Raw
    };
    facts.meta.compression = enc.name().into();
    // Through gzip the offset counts decompressed bytes: a byte skip after decompression.
    let layout = match enc {
        Encoding::Gzip => Layout {
            byte_skip: offset,
            ..Layout::at(Offset::At(0), enc, want, facts.dtype)
        },
        _ => Layout::at(Offset::At(offset), enc, want, facts.dtype),
    };
    let data = Data::Stream {
        file: data_file,
        layout,
    };
    read_volume(&hdr_path, facts, data, opts, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn form_codes_name_their_spaces() {
        assert_eq!(
            frame_of_reference("sform", 4),
            "NIfTI sform code 4 (MNI 152)"
        );
        assert_eq!(
            frame_of_reference("qform", 1),
            "NIfTI qform code 1 (scanner anatomical)"
        );
        // A code past the standard's is still compared, by its number.
        assert_eq!(frame_of_reference("sform", 9), "NIfTI sform code 9");
    }
}
