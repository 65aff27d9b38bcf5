//! MetaImage (ITK's `.mhd` header with its data beside it, `.mha` with the data attached):
//! `NDims`, `DimSize`, `ElementType`, `ElementSpacing` (or `ElementSize`), `ElementDataFile`
//! (`LOCAL`, a file, `LIST` or a `%d` pattern), `CompressedData` (a zlib stream),
//! `BinaryDataByteOrderMSB` / `ElementByteOrderMSB`, `HeaderSize` (-1: the data ends the file),
//! `ElementNumberOfChannels` (the first channel is shown), `TransformMatrix` and `Offset`.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::{
    bad, beside, data_bytes, finish, named, pattern_files, read_data, read_files, read_head,
    spacing_or_one, Decoded, Encoding, Layout, LoadOptions, Offset, MAX_HEADER,
};
use crate::error::Result;
use crate::volume::slab::Slab;
use crate::volume::{Meta, Volume, VoxelType};

const KEYS: &[&str] = &[
    "ObjectType",
    "NDims",
    "DimSize",
    "ElementType",
    "ElementDataFile",
];

/// Whether the first bytes of a file read like a MetaImage header.
pub fn looks_like(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let first = text.lines().next().unwrap_or("").trim_start();
    KEYS.iter()
        .any(|k| first.starts_with(k) && first[k.len()..].trim_start().starts_with('='))
}

fn element(t: &str) -> Option<VoxelType> {
    Some(match t {
        "MET_CHAR" => VoxelType::I8,
        "MET_UCHAR" => VoxelType::U8,
        "MET_SHORT" => VoxelType::I16,
        "MET_USHORT" => VoxelType::U16,
        "MET_INT" | "MET_LONG" => VoxelType::I32,
        "MET_UINT" | "MET_ULONG" => VoxelType::U32,
        "MET_LONG_LONG" => VoxelType::I64,
        "MET_ULONG_LONG" => VoxelType::U64,
        "MET_FLOAT" => VoxelType::F32,
        "MET_DOUBLE" => VoxelType::F64,
        _ => return None,
    })
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let head = read_head(path)?;
    // `Key = Value` lines up to ElementDataFile, which ends the header (LOCAL data follows).
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut pos = 0usize;
    let mut data_at: Option<u64> = None;
    let mut list: Vec<PathBuf> = Vec::new();
    while pos < head.len() {
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e);
        let line_end = end.unwrap_or(head.len());
        let line = String::from_utf8_lossy(&head[pos..line_end])
            .trim_end_matches('\r')
            .to_string();
        pos = end.map_or(head.len(), |e| e + 1);
        if line.trim().is_empty() {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            return Err(bad(
                path,
                format!("MetaImage header line '{line}' is not 'Key = Value'"),
            ));
        };
        let (k, v) = (k.trim().to_string(), v.trim().to_string());
        let last = k == "ElementDataFile";
        fields.push((k, v.clone()));
        if last {
            data_at = Some(pos as u64);
            if v.starts_with("LIST") {
                // One file name a line after it.
                let rest = String::from_utf8_lossy(&head[pos.min(head.len())..]).to_string();
                list = rest
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty())
                    .map(|l| beside(path, l))
                    .collect();
            }
            break;
        }
        if pos > MAX_HEADER {
            return Err(bad(path, "the MetaImage header runs past 1 MiB"));
        }
    }
    let get = |k: &str| {
        fields
            .iter()
            .find(|(f, _)| f.eq_ignore_ascii_case(k))
            .map(|(_, v)| v.as_str())
    };
    let need = |k: &str| get(k).ok_or_else(|| bad(path, format!("MetaImage header has no {k}")));
    let truthy = |k: &str| get(k).is_some_and(|v| v.eq_ignore_ascii_case("true") || v == "1");
    let nums = |k: &str| -> Result<Option<Vec<f64>>> {
        get(k)
            .map(|v| {
                v.split_whitespace()
                    .map(|x| x.parse::<f64>())
                    .collect::<std::result::Result<Vec<_>, _>>()
                    .map_err(|_| bad(path, format!("MetaImage {k} '{v}' is not numbers")))
            })
            .transpose()
    };
    let ndims: usize = need("NDims")?
        .parse()
        .map_err(|_| bad(path, "MetaImage NDims is not a whole number"))?;
    if !(1..=4).contains(&ndims) {
        return Err(bad(path, format!("MetaImage NDims {ndims} (1 to 4)")));
    }
    let size = nums("DimSize")?.ok_or_else(|| bad(path, "MetaImage header has no DimSize"))?;
    if size.len() != ndims
        || size
            .iter()
            .any(|&s| s < 1.0 || s.fract() != 0.0 || s > u32::MAX as f64)
    {
        return Err(bad(
            path,
            format!("MetaImage DimSize {size:?} for NDims {ndims}"),
        ));
    }
    let t = need("ElementType")?;
    let dtype = element(t).ok_or_else(|| bad(path, format!("MetaImage ElementType {t}")))?;
    let channels: u64 = match get("ElementNumberOfChannels") {
        Some(c) => c
            .parse()
            .ok()
            .filter(|&c| (1..=64).contains(&c))
            .ok_or_else(|| bad(path, format!("MetaImage ElementNumberOfChannels {c}")))?,
        None => 1,
    };
    let mut meta = Meta {
        format: "MetaImage".into(),
        stored: dtype.name().into(),
        space: get("AnatomicalOrientation").unwrap_or("").to_string(),
        ..Meta::default()
    };
    let mut dims = [1u32; 3];
    for (j, d) in size.iter().take(3).enumerate() {
        dims[j] = *d as u32;
    }
    let frames = if ndims == 4 { size[3] as u64 } else { 1 };
    if frames > 1 {
        meta.notes.push(format!(
            "a 4-D image of {frames} volumes: the first is shown"
        ));
    }
    if channels > 1 {
        meta.notes
            .push(format!("{channels} channels a voxel: the first is shown"));
    }
    let sp = nums("ElementSpacing")?.or(nums("ElementSize")?);
    let mut spacing = [1.0; 3];
    if let Some(s) = sp {
        for (j, v) in s.iter().take(3.min(ndims)).enumerate() {
            spacing[j] = v.abs();
        }
    }
    let spacing = spacing_or_one(spacing, &mut meta);
    let tm = nums("TransformMatrix")?
        .or(nums("Rotation")?)
        .or(nums("Orientation")?);
    if let Some(m) = tm.filter(|m| m.len() == 9 && ndims == 3) {
        meta.directions = Some([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]);
    }
    if let Some(o) = nums("Offset")?.or(nums("Position")?).or(nums("Origin")?) {
        if o.len() == 3 {
            meta.origin = Some([o[0], o[1], o[2]]);
        }
    }
    let big_endian = truthy("BinaryDataByteOrderMSB") || truthy("ElementByteOrderMSB");
    let enc = if truthy("CompressedData") {
        Encoding::Zlib
    } else {
        Encoding::Raw
    };
    meta.compression = enc.name().into();
    if get("BinaryData").is_some_and(|v| v.eq_ignore_ascii_case("false")) {
        return Err(bad(
            path,
            "MetaImage with BinaryData = False (text voxels) is not read",
        ));
    }
    let header_size: i64 = match get("HeaderSize") {
        Some(h) => h
            .parse()
            .ok()
            .filter(|&h| h >= -1)
            .ok_or_else(|| bad(path, format!("MetaImage HeaderSize {h}")))?,
        None => 0,
    };
    // The whole first volume, every channel; the first channel is picked below.
    let full = [dims[0], dims[1], dims[2].saturating_mul(channels as u32)];
    let want = data_bytes(path, full, dtype)?;
    let df = need("ElementDataFile")?;
    let offset_for = |local: Option<u64>| match header_size {
        -1 => Offset::FromEnd,
        h => Offset::At(local.unwrap_or(0) + h as u64),
    };
    let at_ = |offset| Layout::at(offset, enc, want, dtype);
    let parts: Vec<&str> = df.split_whitespace().collect();
    // A slab's layers alone, where the data is one stream of one channel.
    let mut windowed: Option<Slab> = None;
    let mut one_stream = |l: Layout| -> Layout {
        if channels == 1 {
            if let Some((w, s)) = l.window(dims, opts) {
                windowed = Some(s);
                return w;
            }
        }
        l
    };
    let bytes = if df == "LOCAL" {
        let at = data_at.ok_or_else(|| bad(path, "MetaImage LOCAL data: header not ended"))?;
        read_data(path, path, &one_stream(at_(offset_for(Some(at)))), progress)?
    } else if df.starts_with("LIST") || (parts.len() >= 3 && parts[0].contains('%')) {
        let files: Vec<PathBuf> = if df.starts_with("LIST") {
            // One file a slice (or a volume, with `LIST 3D`): the first volume's worth.
            let per = if df.contains("3D") { full[2] } else { 1 };
            let need_files = (full[2] / per.max(1)) as usize;
            let files: Vec<PathBuf> = list.into_iter().take(need_files).collect();
            if files.len() < need_files {
                return Err(bad(
                    path,
                    format!("MetaImage LIST names {} of {need_files} files", files.len()),
                ));
            }
            files
        } else {
            let num = |s: &str| {
                s.parse::<i64>()
                    .map_err(|_| bad(path, format!("MetaImage ElementDataFile '{df}'")))
            };
            let step = parts.get(3).map(|s| num(s)).transpose()?.unwrap_or(1);
            let files = pattern_files(path, parts[0], num(parts[1])?, num(parts[2])?, step)?;
            files.into_iter().take(full[2] as usize).collect()
        };
        read_files(path, &files, &at_(offset_for(None)), progress)?
    } else {
        read_data(
            path,
            &beside(path, df),
            &one_stream(at_(offset_for(None))),
            progress,
        )?
    };
    let dims = windowed.map_or(dims, |s| s.dims());
    let bytes = if channels > 1 {
        let b = dtype.bytes();
        bytes
            .chunks_exact(b * channels as usize)
            .flat_map(|c| c[..b].to_vec())
            .collect()
    } else {
        bytes
    };
    let (name, modality) = named(path);
    let d = Decoded {
        modality,
        name,
        dims,
        spacing,
        dtype,
        big_endian,
        rescale: (1.0, 0.0),
        meta,
        part: windowed,
    };
    finish(d, &bytes, opts)
}
