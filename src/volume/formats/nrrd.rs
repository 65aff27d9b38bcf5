//! NRRD (`.nrrd` with its data attached, `.nhdr` with a `data file`), after Teem's format
//! definition: every scalar type, raw, gzip, bzip2, ascii and hex encodings, `endian`,
//! `line skip`, `byte skip` (-1: the data ends the file), `sizes`, `spacings` or `space
//! directions`, `space origin`. Axes of size 1 are dropped; a non-spatial axis (a vector or
//! colour, a time series) keeps its first sample, with a note.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::{
    bad, beside, data_bytes, finish, named, pattern_files, read_data, read_files, read_head,
    spacing_or_one, Decoded, Encoding, Layout, LoadOptions, Offset, MAX_HEADER,
};
use crate::error::Result;
use crate::volume::slab::Slab;
use crate::volume::{Meta, Volume, VoxelType};

fn scalar(t: &str) -> Option<VoxelType> {
    let t = t.trim().to_ascii_lowercase();
    let t = t.as_str();
    Some(match t {
        "signed char" | "int8" | "int8_t" => VoxelType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => VoxelType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            VoxelType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            VoxelType::U16
        }
        "int" | "signed int" | "int32" | "int32_t" => VoxelType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => VoxelType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => VoxelType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            VoxelType::U64
        }
        "float" => VoxelType::F32,
        "double" => VoxelType::F64,
        _ => return None,
    })
}

/// A vector `(a,b,c)` of `space directions` / `space origin`, or None for `none`.
fn vector(path: &Path, s: &str) -> Result<Option<Vec<f64>>> {
    let s = s.trim();
    if s == "none" {
        return Ok(None);
    }
    let inner = s
        .strip_prefix('(')
        .and_then(|x| x.strip_suffix(')'))
        .ok_or_else(|| bad(path, format!("'{s}' is not a vector (a,b,c)")))?;
    inner
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| bad(path, format!("'{x}' in vector '{s}' is not a number")))
        })
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// Splits `(1,0,0) (0,1,0) none` into its vectors.
fn vectors(path: &Path, s: &str) -> Result<Vec<Option<Vec<f64>>>> {
    let mut out = Vec::new();
    let mut rest = s.trim();
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("none") {
            out.push(None);
            rest = r.trim_start();
        } else if rest.starts_with('(') {
            let end = rest
                .find(')')
                .ok_or_else(|| bad(path, format!("unclosed vector in '{s}'")))?;
            out.push(vector(path, &rest[..=end])?);
            rest = rest[end + 1..].trim_start();
        } else {
            return Err(bad(path, format!("'{s}' is not a list of vectors")));
        }
    }
    Ok(out)
}

/// Kinds that are positions in space (or say nothing): the rest are per-voxel components.
fn spatial_kind(k: &str) -> bool {
    matches!(
        k.trim().to_ascii_lowercase().as_str(),
        "domain" | "space" | "time" | "none" | "???" | ""
    )
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let bytes_head = read_head(path)?;
    // The header ends at the first empty line (attached data follows it) or at the end of a
    // detached header.
    let mut pos = 0usize;
    let mut lines: Vec<String> = Vec::new();
    let mut attached_at: Option<u64> = None;
    while pos < bytes_head.len() {
        let end = bytes_head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e);
        let line_end = end.unwrap_or(bytes_head.len());
        let raw_line = &bytes_head[pos..line_end];
        let line = std::str::from_utf8(raw_line)
            .map_err(|_| bad(path, "the NRRD header is not text"))?
            .trim_end_matches('\r');
        pos = end.map_or(bytes_head.len(), |e| e + 1);
        if line.is_empty() {
            attached_at = Some(pos as u64);
            break;
        }
        lines.push(line.to_string());
        if pos > MAX_HEADER {
            return Err(bad(path, "the NRRD header runs past 1 MiB"));
        }
    }
    let magic = lines.first().map(String::as_str).unwrap_or("");
    if !magic.starts_with("NRRD000") {
        return Err(bad(path, "not a NRRD file (no NRRD000X magic line)"));
    }
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut list_files: Option<Vec<PathBuf>> = None;
    let mut i = 1;
    while i < lines.len() {
        let l = &lines[i];
        i += 1;
        if l.starts_with('#') {
            continue;
        }
        if let Some((k, _)) = l.split_once(":=") {
            if !k.contains(": ") {
                continue; // key/value pairs: not the format's fields
            }
        }
        let Some((k, v)) = l.split_once(": ") else {
            return Err(bad(
                path,
                format!("NRRD header line '{l}' is not 'field: value'"),
            ));
        };
        let k = k.trim().to_ascii_lowercase();
        let v = v.trim().to_string();
        if (k == "data file" || k == "datafile") && v.starts_with("LIST") {
            // The rest of the header's lines are the files.
            let files = lines[i..].iter().map(|f| beside(path, f.trim())).collect();
            list_files = Some(files);
            i = lines.len();
        }
        fields.push((k, v));
    }
    let get = |k: &str| {
        fields
            .iter()
            .rev()
            .find(|(f, _)| f == k)
            .map(|(_, v)| v.as_str())
    };
    let need = |k: &str| get(k).ok_or_else(|| bad(path, format!("NRRD header has no '{k}'")));
    let dtype = scalar(need("type")?).ok_or_else(|| {
        bad(
            path,
            format!(
                "NRRD type '{}' is not a scalar type mspp reads",
                need("type").unwrap_or("")
            ),
        )
    })?;
    let dim: usize = need("dimension")?
        .parse()
        .map_err(|_| bad(path, "NRRD dimension is not a whole number"))?;
    if !(1..=16).contains(&dim) {
        return Err(bad(path, format!("NRRD dimension {dim} (1 to 16 axes)")));
    }
    let sizes: Vec<u64> = need("sizes")?
        .split_whitespace()
        .map(|x| x.parse::<u64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| bad(path, "NRRD sizes are not whole numbers"))?;
    if sizes.len() != dim || sizes.contains(&0) {
        return Err(bad(
            path,
            format!("NRRD sizes {sizes:?} do not give {dim} axes of at least 1"),
        ));
    }
    let kinds: Vec<String> = get("kinds")
        .map(|k| k.split_whitespace().map(str::to_string).collect())
        .unwrap_or_else(|| vec!["domain".into(); dim]);
    if kinds.len() != dim {
        return Err(bad(path, "NRRD kinds do not match its dimension"));
    }
    let per_axis = |k: &str| -> Result<Option<Vec<f64>>> {
        match get(k) {
            None => Ok(None),
            Some(v) => {
                let xs: Vec<f64> = v
                    .split_whitespace()
                    .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                    .collect();
                if xs.len() != dim {
                    return Err(bad(path, format!("NRRD {k} do not match its dimension")));
                }
                Ok(Some(xs))
            }
        }
    };
    let spacings = per_axis("spacings")?;
    let directions = match get("space directions") {
        Some(v) => {
            let d = vectors(path, v)?;
            if d.len() != dim {
                return Err(bad(
                    path,
                    "NRRD space directions do not match its dimension",
                ));
            }
            Some(d)
        }
        None => None,
    };
    let mut meta = Meta {
        format: "NRRD".into(),
        stored: dtype.name().into(),
        space: get("space").unwrap_or("").to_string(),
        ..Meta::default()
    };
    // The volume's axes: the spatial ones of size > 1 (at most three), in file order; any other
    // axis is sampled at 0.
    let mut strides = vec![1u64; dim];
    for a in 1..dim {
        strides[a] = strides[a - 1].saturating_mul(sizes[a - 1]);
    }
    // Saturating: hostile sizes must not wrap around to a small count.
    let total: u64 = sizes.iter().fold(1u64, |a, &b| a.saturating_mul(b));
    let mut keep: Vec<usize> = Vec::new();
    for a in 0..dim {
        let component = !spatial_kind(&kinds[a])
            || directions
                .as_ref()
                .is_some_and(|d| d[a].is_none() && sizes[a] > 1 && dim > 3);
        if sizes[a] == 1 {
            continue;
        }
        if component || keep.len() == 3 {
            meta.notes.push(format!(
                "axis {a} ({}, {} samples) is not a space axis: its first sample is shown",
                kinds[a], sizes[a]
            ));
            continue;
        }
        keep.push(a);
    }
    let mut dims = [1u32; 3];
    let mut spacing = [1.0f64; 3];
    let mut dirs = [[0.0f64; 3]; 3];
    let mut have_dirs = directions.is_some();
    for (j, &a) in keep.iter().enumerate() {
        dims[j] = u32::try_from(sizes[a]).map_err(|_| bad(path, "NRRD size over 2^32"))?;
        if let Some(d) = directions.as_ref().and_then(|d| d[a].clone()) {
            let n = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            spacing[j] = n;
            if d.len() == 3 && n > 0.0 {
                dirs[j] = [d[0] / n, d[1] / n, d[2] / n];
            } else {
                have_dirs = false;
            }
        } else if let Some(s) = &spacings {
            spacing[j] = s[a].abs();
            have_dirs = false;
        } else {
            have_dirs = false;
        }
    }
    for (j, row) in dirs.iter_mut().enumerate().skip(keep.len()) {
        row[j] = 1.0;
    }
    if have_dirs {
        meta.directions = Some(dirs);
    }
    if let Some(o) = get("space origin") {
        if let Some(v) = vector(path, o)? {
            if v.len() == 3 {
                meta.origin = Some([v[0], v[1], v[2]]);
            }
        }
    }
    let spacing = spacing_or_one(spacing, &mut meta);
    let enc = match need("encoding")?.to_ascii_lowercase().as_str() {
        "raw" => Encoding::Raw,
        "gzip" | "gz" => Encoding::Gzip,
        "bzip2" | "bz2" => Encoding::Bzip2,
        "ascii" | "text" | "txt" => Encoding::Ascii,
        "hex" => Encoding::Hex,
        e => {
            return Err(bad(
                path,
                format!("NRRD encoding '{e}' is not one mspp reads"),
            ))
        }
    };
    meta.compression = enc.name().into();
    let big_endian = match get("endian") {
        Some("big") => true,
        Some("little") | None => false,
        Some(e) => return Err(bad(path, format!("NRRD endian '{e}'"))),
    };
    if get("endian").is_none()
        && dtype.bytes() > 1
        && matches!(
            enc,
            Encoding::Raw | Encoding::Gzip | Encoding::Bzip2 | Encoding::Hex
        )
    {
        return Err(bad(
            path,
            "NRRD data of more than one byte needs an 'endian' field",
        ));
    }
    let skip_num = |k: &str| -> Result<i64> {
        get(k)
            .map(|v| {
                v.parse::<i64>()
                    .map_err(|_| bad(path, format!("NRRD {k} '{v}'")))
            })
            .transpose()
            .map(|v| v.unwrap_or(0))
    };
    let line_skip = skip_num("line skip")?.max(0) as u64;
    let byte_skip = skip_num("byte skip")?;
    if byte_skip < -1 {
        return Err(bad(path, format!("NRRD byte skip {byte_skip}")));
    }
    // Everything the file holds is read, then the kept axes gathered.
    let read_type = if enc == Encoding::Ascii {
        VoxelType::F32
    } else {
        dtype
    };
    let count_dims = [
        u32::try_from(total).map_err(|_| bad(path, "NRRD holds over 2^32 samples"))?,
        1,
        1,
    ];
    let want =
        data_bytes(path, count_dims, dtype)? / dtype.bytes() as u64 * read_type.bytes() as u64;
    let (offset, skip) = if byte_skip == -1 {
        (Offset::FromEnd, 0)
    } else {
        (Offset::At(0), byte_skip as u64)
    };
    let layout = |offset| Layout {
        offset,
        line_skip,
        byte_skip: skip,
        enc,
        want,
        dtype: read_type,
    };
    // A slab's layers alone, where the data is one stream of exactly the kept axes.
    let mut windowed: Option<Slab> = None;
    let mut one_stream = |l: Layout| -> Layout {
        if keep.len() == dim {
            if let Some((w, s)) = l.window(dims, opts) {
                windowed = Some(s);
                return w;
            }
        }
        l
    };
    let data_file = get("data file").or(get("datafile"));
    let bytes = match (data_file, list_files) {
        (_, Some(files)) => read_files(path, &files, &layout(offset), progress)?,
        (Some(df), None) => {
            let parts: Vec<&str> = df.split_whitespace().collect();
            if parts.len() >= 4 && parts[0].contains('%') {
                let num = |s: &str| {
                    s.parse::<i64>()
                        .map_err(|_| bad(path, format!("NRRD data file '{df}'")))
                };
                let files = pattern_files(
                    path,
                    parts[0],
                    num(parts[1])?,
                    num(parts[2])?,
                    num(parts[3])?,
                )?;
                read_files(path, &files, &layout(offset), progress)?
            } else {
                read_data(
                    path,
                    &beside(path, df),
                    &one_stream(layout(offset)),
                    progress,
                )?
            }
        }
        (None, None) => {
            let at = attached_at
                .ok_or_else(|| bad(path, "NRRD header has no data file and no data after it"))?;
            let offset = if byte_skip == -1 {
                Offset::FromEnd
            } else {
                Offset::At(at)
            };
            read_data(path, path, &one_stream(layout(offset)), progress)?
        }
    };
    let dims = windowed.map_or(dims, |s| s.dims());
    let bytes = if keep.len() == dim {
        bytes
    } else {
        // Gather the kept axes (the others at index 0).
        let b = read_type.bytes();
        let n = dims.iter().map(|&d| d as usize).product::<usize>();
        let mut out = Vec::with_capacity(n * b);
        let st: Vec<u64> = keep.iter().map(|&a| strides[a]).collect();
        let s = |j: usize| st.get(j).copied().unwrap_or(0);
        for z in 0..dims[2] as u64 {
            for y in 0..dims[1] as u64 {
                for x in 0..dims[0] as u64 {
                    let idx = (x * s(0) + y * s(1) + z * s(2)) as usize * b;
                    out.extend_from_slice(&bytes[idx..idx + b]);
                }
            }
        }
        out
    };
    let (name, modality) = named(path);
    let d = Decoded {
        modality,
        name,
        dims,
        spacing,
        dtype: read_type,
        big_endian: big_endian && enc != Encoding::Ascii,
        rescale: (1.0, 0.0),
        meta: Meta {
            stored: dtype.name().into(),
            ..meta
        },
        part: windowed,
    };
    finish(d, &bytes, opts)
}
