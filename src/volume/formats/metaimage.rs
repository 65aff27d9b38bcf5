//! MetaImage (ITK's `.mhd` header with its data beside it, `.mha` with the data attached):
//! `NDims`, `DimSize`, `ElementType`, `ElementSpacing` (or `ElementSize`), `ElementDataFile`
//! (`LOCAL`, a file, `LIST` or a `%d` pattern), `CompressedData` (a zlib stream),
//! `BinaryDataByteOrderMSB` / `ElementByteOrderMSB`, `HeaderSize` (-1: the data ends the file),
//! `ElementNumberOfChannels` (the first channel is shown), `TransformMatrix` and `Offset`.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::decode::{read_volume, spacing_or_one, Data, Header};
use super::detect::named;
use super::options::LoadOptions;
use super::stream::{
    bad, beside, data_bytes, pattern_files, read_head, Encoding, Layout, Offset, MAX_HEADER,
};
use crate::error::Result;
use crate::volume::{Meta, Volume, VoxelType};

/// Whether the first bytes of a file read like a MetaImage header.
pub use super::detect::looks_like_metaimage as looks_like;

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

/// A MetaImage header as written: its `Key = Value` fields (the first of a key counts, any
/// case), where LOCAL data starts, and the files after `ElementDataFile = LIST`.
struct Fields {
    path: PathBuf,
    fields: Vec<(String, String)>,
    data_at: Option<u64>,
    list: Vec<PathBuf>,
}

impl Fields {
    fn get(&self, k: &str) -> Option<&str> {
        self.fields
            .iter()
            .find(|(f, _)| f.eq_ignore_ascii_case(k))
            .map(|(_, v)| v.as_str())
    }

    fn need(&self, k: &str) -> Result<&str> {
        self.get(k)
            .ok_or_else(|| bad(&self.path, format!("MetaImage header has no {k}")))
    }

    fn truthy(&self, k: &str) -> bool {
        self.get(k)
            .is_some_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
    }

    fn nums(&self, k: &str) -> Result<Option<Vec<f64>>> {
        self.get(k)
            .map(|v| {
                v.split_whitespace()
                    .map(|x| x.parse::<f64>())
                    .collect::<std::result::Result<Vec<_>, _>>()
                    .map_err(|_| bad(&self.path, format!("MetaImage {k} '{v}' is not numbers")))
            })
            .transpose()
    }
}

/// Tokenises the header: `Key = Value` lines up to ElementDataFile, which ends it (LOCAL data
/// follows; a LIST's file names, one a line, follow it).
fn parse(path: &Path) -> Result<Fields> {
    let head = read_head(path)?;
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut pos = 0usize;
    let mut data_at: Option<u64> = None;
    let mut list: Vec<PathBuf> = Vec::new();
    while pos < head.len() {
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e);
        let line = String::from_utf8_lossy(&head[pos..end.unwrap_or(head.len())])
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
    Ok(Fields {
        path: path.to_path_buf(),
        fields,
        data_at,
        list,
    })
}

/// The image's shape: its NDims, DimSize, element type and channels a voxel.
fn shape(f: &Fields) -> Result<(usize, Vec<f64>, VoxelType, u64)> {
    let path = f.path.as_path();
    let ndims: usize = f
        .need("NDims")?
        .parse()
        .map_err(|_| bad(path, "MetaImage NDims is not a whole number"))?;
    if !(1..=4).contains(&ndims) {
        return Err(bad(path, format!("MetaImage NDims {ndims} (1 to 4)")));
    }
    let size = f
        .nums("DimSize")?
        .ok_or_else(|| bad(path, "MetaImage header has no DimSize"))?;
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
    let t = f.need("ElementType")?;
    let dtype = element(t).ok_or_else(|| bad(path, format!("MetaImage ElementType {t}")))?;
    let channels: u64 = match f.get("ElementNumberOfChannels") {
        Some(c) => c
            .parse()
            .ok()
            .filter(|&c| (1..=64).contains(&c))
            .ok_or_else(|| bad(path, format!("MetaImage ElementNumberOfChannels {c}")))?,
        None => 1,
    };
    Ok((ndims, size, dtype, channels))
}

/// The header's facts: dims, spacing and (into `meta`) orientation, origin and notes.
fn facts(
    f: &Fields,
    ndims: usize,
    size: &[f64],
    channels: u64,
    meta: &mut Meta,
) -> Result<([u32; 3], [f64; 3])> {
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
    let sp = f.nums("ElementSpacing")?.or(f.nums("ElementSize")?);
    let mut spacing = [1.0; 3];
    if let Some(s) = sp {
        for (j, v) in s.iter().take(3.min(ndims)).enumerate() {
            spacing[j] = v.abs();
        }
    }
    let spacing = spacing_or_one(spacing, meta);
    let tm = f
        .nums("TransformMatrix")?
        .or(f.nums("Rotation")?)
        .or(f.nums("Orientation")?);
    if let Some(m) = tm.filter(|m| m.len() == 9 && ndims == 3) {
        meta.directions = Some([[m[0], m[1], m[2]], [m[3], m[4], m[5]], [m[6], m[7], m[8]]]);
    }
    if let Some(o) = f
        .nums("Offset")?
        .or(f.nums("Position")?)
        .or(f.nums("Origin")?)
    {
        if o.len() == 3 {
            meta.origin = Some([o[0], o[1], o[2]]);
        }
    }
    Ok((dims, spacing))
}

/// Where the first volume's elements are (`slices` of them along z, every channel): LOCAL
/// after the header, a data file, a LIST of files, or a `%d` pattern.
fn data(f: Fields, layout: Layout, header_size: i64, slices: u32) -> Result<Data<'static>> {
    let path = f.path.as_path();
    let df = f.need("ElementDataFile")?;
    let offset_for = |local: Option<u64>| match header_size {
        -1 => Offset::FromEnd,
        h => Offset::At(local.unwrap_or(0) + h as u64),
    };
    let parts: Vec<&str> = df.split_whitespace().collect();
    if df == "LOCAL" {
        let at = f
            .data_at
            .ok_or_else(|| bad(path, "MetaImage LOCAL data: header not ended"))?;
        let layout = Layout {
            offset: offset_for(Some(at)),
            ..layout
        };
        return Ok(Data::Stream {
            file: path.to_path_buf(),
            layout,
        });
    }
    let layout = Layout {
        offset: offset_for(None),
        ..layout
    };
    let listed = df.starts_with("LIST") || (parts.len() >= 3 && parts[0].contains('%'));
    if !listed {
        return Ok(Data::Stream {
            file: beside(path, df),
            layout,
        });
    }
    let files: Vec<PathBuf> = if df.starts_with("LIST") {
        // One file a slice (or a volume, with `LIST 3D`): the first volume's worth.
        let per = if df.contains("3D") { slices } else { 1 };
        let need_files = (slices / per.max(1)) as usize;
        let files: Vec<PathBuf> = f.list.iter().take(need_files).cloned().collect();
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
        files.into_iter().take(slices as usize).collect()
    };
    Ok(Data::Files { files, layout })
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let f = parse(path)?;
    let (ndims, size, dtype, channels) = shape(&f)?;
    let mut meta = Meta {
        format: "MetaImage".into(),
        stored: dtype.name().into(),
        space: f.get("AnatomicalOrientation").unwrap_or("").to_string(),
        ..Meta::default()
    };
    let (dims, spacing) = facts(&f, ndims, &size, channels, &mut meta)?;
    let big_endian = f.truthy("BinaryDataByteOrderMSB") || f.truthy("ElementByteOrderMSB");
    let enc = if f.truthy("CompressedData") {
        Encoding::Zlib
    } else {
        Encoding::Raw
    };
    meta.compression = enc.name().into();
    if f.get("BinaryData")
        .is_some_and(|v| v.eq_ignore_ascii_case("false"))
    {
        return Err(bad(
            path,
            "MetaImage with BinaryData = False (text voxels) is not read",
        ));
    }
    let header_size: i64 = match f.get("HeaderSize") {
        Some(h) => h
            .parse()
            .ok()
            .filter(|&h| h >= -1)
            .ok_or_else(|| bad(path, format!("MetaImage HeaderSize {h}")))?,
        None => 0,
    };
    // The whole first volume, every channel; the first channel is picked from it.
    let slices = dims[2].saturating_mul(channels as u32);
    let want = data_bytes(path, [dims[0], dims[1], slices], dtype)?;
    let c = channels;
    let layout = Layout {
        pick: (c > 1).then(|| [c, c * dims[0] as u64, c * dims[0] as u64 * dims[1] as u64]),
        ..Layout::at(Offset::At(0), enc, want, dtype)
    };
    let (name, modality) = named(path);
    let h = Header {
        modality,
        name,
        dims,
        spacing,
        dtype,
        big_endian,
        rescale: (1.0, 0.0),
        bits: None,
        meta,
    };
    let data = data(f, layout, header_size, slices)?;
    read_volume(path, h, data, opts, progress)
}
