//! NRRD (`.nrrd` with its data attached, `.nhdr` with a `data file`), after Teem's format
//! definition: every scalar type, raw, gzip, bzip2, ascii and hex encodings, `endian`,
//! `line skip`, `byte skip` (-1: the data ends the file), `sizes`, `spacings` or `space
//! directions`, `space origin`. Axes of size 1 are dropped; a non-spatial axis (a vector or
//! colour, a time series) keeps its first sample, with a note. A 3D Slicer segmentation
//! (`seg`) is read as a label map with its table, its layers merged where it has several.

mod seg;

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

/// A NRRD header as written: its fields in order (the last of a name counts), its `key:=value`
/// pairs (a segmentation's segments), where attached data starts, and the files a `data file:
/// LIST` names.
struct Fields {
    path: PathBuf,
    fields: Vec<(String, String)>,
    key_values: Vec<(String, String)>,
    attached_at: Option<u64>,
    list: Option<Vec<PathBuf>>,
}

impl Fields {
    fn get(&self, k: &str) -> Option<&str> {
        self.fields
            .iter()
            .rev()
            .find(|(f, _)| f == k)
            .map(|(_, v)| v.as_str())
    }

    fn need(&self, k: &str) -> Result<&str> {
        self.get(k)
            .ok_or_else(|| bad(&self.path, format!("NRRD header has no '{k}'")))
    }
}

/// The header's lines: up to the first empty line (attached data follows it) or the end of a
/// detached header. Returns them and where attached data would start.
fn lines(path: &Path, head: &[u8]) -> Result<(Vec<String>, Option<u64>)> {
    let mut pos = 0usize;
    let mut lines: Vec<String> = Vec::new();
    while pos < head.len() {
        let end = head[pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|e| pos + e);
        let line = std::str::from_utf8(&head[pos..end.unwrap_or(head.len())])
            .map_err(|_| bad(path, "the NRRD header is not text"))?
            .trim_end_matches('\r');
        pos = end.map_or(head.len(), |e| e + 1);
        if line.is_empty() {
            return Ok((lines, Some(pos as u64)));
        }
        lines.push(line.to_string());
        if pos > MAX_HEADER {
            return Err(bad(path, "the NRRD header runs past 1 MiB"));
        }
    }
    Ok((lines, None))
}

/// Tokenises the header: its magic line, then `field: value` lines and `key:=value` pairs
/// (comments skipped).
fn parse(path: &Path) -> Result<Fields> {
    let (lines, attached_at) = lines(path, &read_head(path)?)?;
    let magic = lines.first().map(String::as_str).unwrap_or("");
    if !magic.starts_with("NRRD000") {
        return Err(bad(path, "not a NRRD file (no NRRD000X magic line)"));
    }
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut key_values: Vec<(String, String)> = Vec::new();
    let mut list: Option<Vec<PathBuf>> = None;
    let mut i = 1;
    while i < lines.len() {
        let l = &lines[i];
        i += 1;
        if l.starts_with('#') {
            continue;
        }
        if let Some((k, v)) = l.split_once(":=") {
            if !k.contains(": ") {
                // Key/value pairs: not the format's fields, but a segmentation's segments.
                key_values.push((k.to_string(), v.to_string()));
                continue;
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
            list = Some(lines[i..].iter().map(|f| beside(path, f.trim())).collect());
            i = lines.len();
        }
        fields.push((k, v));
    }
    Ok(Fields {
        path: path.to_path_buf(),
        fields,
        key_values,
        attached_at,
        list,
    })
}

/// The stored type, the axes' sizes and their kinds.
fn shape(f: &Fields) -> Result<(VoxelType, Vec<u64>, Vec<String>)> {
    let path = f.path.as_path();
    let t = f.need("type")?;
    let dtype = scalar(t).ok_or_else(|| {
        bad(
            path,
            format!("NRRD type '{t}' is not a scalar type mspp reads"),
        )
    })?;
    let dim: usize = f
        .need("dimension")?
        .parse()
        .map_err(|_| bad(path, "NRRD dimension is not a whole number"))?;
    if !(1..=16).contains(&dim) {
        return Err(bad(path, format!("NRRD dimension {dim} (1 to 16 axes)")));
    }
    let sizes: Vec<u64> = f
        .need("sizes")?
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
    let kinds: Vec<String> = f
        .get("kinds")
        .map(|k| k.split_whitespace().map(str::to_string).collect())
        .unwrap_or_else(|| vec!["domain".into(); dim]);
    if kinds.len() != dim {
        return Err(bad(path, "NRRD kinds do not match its dimension"));
    }
    Ok((dtype, sizes, kinds))
}

/// The volume's axes: the spatial ones of size > 1 (at most three), in file order, with their
/// spacing and directions (into `meta`, with the origin); any other axis is sampled at 0, with
/// a note. Returns the kept axes, their sizes and spacings.
fn axes(
    f: &Fields,
    sizes: &[u64],
    kinds: &[String],
    meta: &mut Meta,
) -> Result<(Vec<usize>, [u32; 3], [f64; 3])> {
    let (path, dim) = (f.path.as_path(), sizes.len());
    let spacings: Option<Vec<f64>> = match f.get("spacings") {
        None => None,
        Some(v) => {
            let xs: Vec<f64> = v
                .split_whitespace()
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            if xs.len() != dim {
                return Err(bad(path, "NRRD spacings do not match its dimension"));
            }
            Some(xs)
        }
    };
    let directions = match f.get("space directions") {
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
    if let Some(o) = f.get("space origin") {
        if let Some(v) = vector(path, o)? {
            if v.len() == 3 {
                meta.origin = Some([v[0], v[1], v[2]]);
            }
        }
    }
    Ok((keep, dims, spacing_or_one(spacing, meta)))
}

/// How the samples are stored: the encoding, the byte order, and the line and byte skips
/// (a byte skip of -1 as [`Offset::FromEnd`]).
fn encoding(f: &Fields, dtype: VoxelType) -> Result<(Encoding, bool, u64, Option<u64>)> {
    let path = f.path.as_path();
    let enc = match f.need("encoding")?.to_ascii_lowercase().as_str() {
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
    let big_endian = match f.get("endian") {
        Some("big") => true,
        Some("little") | None => false,
        Some(e) => return Err(bad(path, format!("NRRD endian '{e}'"))),
    };
    if f.get("endian").is_none() && dtype.bytes() > 1 && enc != Encoding::Ascii {
        return Err(bad(
            path,
            "NRRD data of more than one byte needs an 'endian' field",
        ));
    }
    let skip_num = |k: &str| -> Result<i64> {
        f.get(k)
            .map(|v| {
                v.parse::<i64>()
                    .map_err(|_| bad(path, format!("NRRD {k} '{v}'")))
            })
            .transpose()
            .map(|v| v.unwrap_or(0))
    };
    let line_skip = skip_num("line skip")?.max(0) as u64;
    let byte_skip = match skip_num("byte skip")? {
        -1 => None,
        b if b < -1 => return Err(bad(path, format!("NRRD byte skip {b}"))),
        b => Some(b as u64),
    };
    Ok((enc, big_endian, line_skip, byte_skip))
}

/// Where the samples are: attached after the header, in the data file it names, or in the
/// files of a list or a `FORMAT MIN MAX STEP` pattern.
fn data(f: Fields, layout: Layout, byte_skip: Option<u64>) -> Result<Data<'static>> {
    let path = f.path.as_path();
    let data_file = f.get("data file").or(f.get("datafile"));
    if let Some(files) = f.list.clone() {
        return Ok(Data::Files { files, layout });
    }
    let Some(df) = data_file else {
        let at = f
            .attached_at
            .ok_or_else(|| bad(path, "NRRD header has no data file and no data after it"))?;
        let offset = byte_skip.map_or(Offset::FromEnd, |_| Offset::At(at));
        let layout = Layout { offset, ..layout };
        return Ok(Data::Stream {
            file: path.to_path_buf(),
            layout,
        });
    };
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
        return Ok(Data::Files { files, layout });
    }
    Ok(Data::Stream {
        file: beside(path, df),
        layout,
    })
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let f = parse(path)?;
    let (dtype, sizes, kinds) = shape(&f)?;
    let mut meta = Meta {
        format: "NRRD".into(),
        stored: dtype.name().into(),
        space: f.get("space").unwrap_or("").to_string(),
        ..Meta::default()
    };
    let segmentation = seg::Segmentation::of(path, &f.key_values, &sizes, &kinds)?;
    if let Some(s) = &segmentation {
        meta.holds_labels = true;
        meta.label_table = s.table();
    }
    let merged = segmentation.filter(seg::Segmentation::merges);
    let noted = meta.notes.len();
    let (keep, dims, spacing) = axes(&f, &sizes, &kinds, &mut meta)?;
    if merged.is_some() {
        // The list axis is not dropped but merged: its "first sample is shown" note is untrue.
        let dropped = meta.notes.split_off(noted);
        meta.notes
            .extend(dropped.into_iter().filter(|n| !n.starts_with("axis 0 ")));
    }
    let (enc, big_endian, line_skip, byte_skip) = encoding(&f, dtype)?;
    meta.compression = enc.name().into();
    // Every sample the file holds is read, then the kept axes picked (the others at index 0).
    // Ascii data is read as numbers, f32.
    let read_type = if enc == Encoding::Ascii {
        VoxelType::F32
    } else {
        dtype
    };
    // Saturating: hostile sizes must not wrap around to a small count.
    let total: u64 = sizes.iter().fold(1u64, |a, &b| a.saturating_mul(b));
    let count_dims = [
        u32::try_from(total).map_err(|_| bad(path, "NRRD holds over 2^32 samples"))?,
        1,
        1,
    ];
    let want =
        data_bytes(path, count_dims, dtype)? / dtype.bytes() as u64 * read_type.bytes() as u64;
    // Merged layers are read whole: every layer's sample of every voxel.
    let pick = (keep.len() != sizes.len() && merged.is_none()).then(|| {
        let stride = |a: usize| sizes[..a].iter().product::<u64>();
        let s = |j: usize| keep.get(j).map_or(0, |&a| stride(a));
        [s(0), s(1), s(2)]
    });
    let layout = Layout {
        offset: byte_skip.map_or(Offset::FromEnd, |_| Offset::At(0)),
        line_skip,
        byte_skip: byte_skip.unwrap_or(0),
        enc,
        want,
        dtype: read_type,
        pick,
    };
    let (name, modality) = named(path);
    let h = Header {
        modality,
        name,
        dims,
        spacing,
        dtype: read_type,
        big_endian: big_endian && enc != Encoding::Ascii,
        rescale: (1.0, 0.0),
        bits: None,
        meta,
    };
    let data = data(f, layout, byte_skip)?;
    match &merged {
        Some(s) => seg::read_merged(path, h, data, s, opts, progress),
        None => read_volume(path, h, data, opts, progress),
    }
}
