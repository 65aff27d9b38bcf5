//! `.raw` volume files: dims and type from flags or from the open-scivis name `NAME_XxYxZ_TYPE.raw`.

use std::path::{Path, PathBuf};

use super::formats::LoadOptions;
use super::{check_dims, check_spacing, Meta, Modality, Volume, VoxelType};
use crate::error::{Error, Result};

/// Parses `NXxNYxNZ` (also used by the CLI's `--dims`).
pub fn parse_dims(s: &str) -> Result<[u32; 3]> {
    let parts: Vec<&str> = s.split(['x', 'X']).collect();
    if parts.len() != 3 {
        return Err(Error::Parse(format!("dims '{s}' must look like NXxNYxNZ")));
    }
    let mut d = [0u32; 3];
    for (i, p) in parts.iter().enumerate() {
        d[i] = p
            .trim()
            .parse()
            .map_err(|_| Error::Parse(format!("dims '{s}': '{p}' is not a whole number")))?;
    }
    Ok(d)
}

/// Reads dims and type from an open-scivis file name, `NAME_NXxNYxNZ_TYPE.raw`.
pub fn parse_scivis_name(path: &Path) -> Option<([u32; 3], VoxelType)> {
    let stem = path.file_stem()?.to_str()?;
    let mut it = stem.rsplitn(3, '_');
    let ty = it.next()?;
    let dims = it.next()?;
    it.next()?; // a NAME must stand before the dims
    let ty: VoxelType = ty.parse().ok()?;
    let dims = parse_dims(dims).ok()?;
    Some((dims, ty))
}

/// The name a volume is shown under: the file stem without its dims and type.
fn display_name(path: &Path) -> String {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("volume");
    match parse_scivis_name(path) {
        Some(_) => stem.rsplitn(3, '_').nth(2).unwrap_or(stem).to_string(),
        None => stem.to_string(),
    }
}

/// Loads a `.raw` file from disk.
pub fn load_raw(path: &Path, opts: &LoadOptions) -> Result<Volume> {
    load_raw_with_progress(path, opts, None)
}

/// [`load_raw`], counting the bytes read so far into `progress` (out of the file's size).
pub fn load_raw_with_progress(
    path: &Path,
    opts: &LoadOptions,
    progress: Option<&std::sync::atomic::AtomicU64>,
) -> Result<Volume> {
    let named = parse_scivis_name(path);
    let dims = opts
        .dims
        .or(named.map(|n| n.0))
        .ok_or_else(|| Error::NoDims(path.to_path_buf()))?;
    let dtype = opts.dtype.or(named.map(|n| n.1)).unwrap_or(VoxelType::U8);
    let n = check_dims(dims)?;
    let expected = n * dtype.bytes() as u64;
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    // Compare sizes before reading, so a wrong --dims never allocates gigabytes.
    let actual = std::fs::metadata(path).map_err(io)?.len();
    if actual != expected {
        return Err(Error::FileSize {
            path: path.to_path_buf(),
            actual,
            expected,
            nx: dims[0],
            ny: dims[1],
            nz: dims[2],
            dtype: dtype.name(),
        });
    }
    // A slab reads its own layers' bytes alone.
    let slab = opts
        .part
        .map(|(k, parts)| crate::volume::slab::Slab::part(dims, k, parts))
        .transpose()?;
    let (bytes, dims) = match slab {
        Some(s) => {
            let layer = dims[0] as u64 * dims[1] as u64 * dtype.bytes() as u64;
            let b = read_range(
                path,
                s.first as u64 * layer,
                s.count as u64 * layer,
                progress,
            );
            (b.map_err(io)?, s.dims())
        }
        None => (read_counting(path, actual, progress).map_err(io)?, dims),
    };
    let opts = LoadOptions {
        dims: Some(dims),
        dtype: Some(dtype),
        part: None,
        ..opts.clone()
    };
    let mut vol = from_bytes(display_name(path), path.to_path_buf(), &bytes, &opts)?;
    vol.part = slab;
    if !opts.hu {
        vol.modality = modality_from_name(&vol.name);
    }
    Ok(vol)
}

/// A headerless file says nothing of what it measures but its name: `ct` or `cranium` as a word
/// of it means CT, `mr`, `mri`, `t1`, `t2` or `brain` MRI.
pub fn modality_from_name(name: &str) -> Modality {
    let lower = name.to_ascii_lowercase();
    let words: Vec<&str> = lower.split(|c: char| !c.is_ascii_alphanumeric()).collect();
    let has = |w: &[&str]| words.iter().any(|x| w.contains(x));
    if has(&["ct", "cranium", "cta"]) {
        Modality::Ct
    } else if has(&["mr", "mri", "t1", "t2", "brain", "mrbrain"]) {
        Modality::Mri
    } else {
        Modality::Unknown
    }
}

/// Decodes raw bytes (already checked or embedded) into a normalised volume.
pub fn from_bytes(name: String, path: PathBuf, bytes: &[u8], opts: &LoadOptions) -> Result<Volume> {
    let dims = opts.dims.ok_or(Error::NoDims(path.clone()))?;
    let dtype = opts.dtype.unwrap_or(VoxelType::U8);
    let n = check_dims(dims)?;
    let expected = n * dtype.bytes() as u64;
    if bytes.len() as u64 != expected {
        return Err(Error::FileSize {
            path,
            actual: bytes.len() as u64,
            expected,
            nx: dims[0],
            ny: dims[1],
            nz: dims[2],
            dtype: dtype.name(),
        });
    }
    let spacing = opts.spacing.unwrap_or([1.0; 3]);
    check_spacing(spacing)?;
    let mut raw = Vec::with_capacity(n as usize);
    dtype.decode_into(bytes, opts.big_endian, (1.0, 0.0), &mut raw);
    // A slab not already cut when read (embedded data).
    let mut dims = dims;
    let mut part = None;
    if let Some((k, parts)) = opts.part {
        let slab = crate::volume::slab::Slab::part(dims, k, parts)?;
        raw = crate::volume::slab::crop(raw, dims, slab.first, slab.count)?;
        dims = slab.dims();
        part = Some(slab);
    }
    // Headerless data is what it is: only 8 bits keep their own 0..255 scale.
    let source = if dtype == VoxelType::U8 {
        VoxelType::U8
    } else {
        VoxelType::F32
    };
    let (lo, hi) = raw
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let physical = (lo as f64, hi as f64);
    let mut vol = Volume::from_raw(name, dims, spacing, source, raw, opts.range)?;
    vol.meta = Meta {
        format: "raw".into(),
        stored: dtype.name().into(),
        compression: "none".into(),
        stored_range: Some(physical),
        physical_range: Some(physical),
        hounsfield: opts.hu,
        ..Meta::default()
    };
    vol.part = part;
    if opts.hu {
        vol.modality = Modality::Ct;
    }
    match opts.downsample {
        Some(0) => Err(Error::BadDownsample(0)),
        Some(n) if n > 1 => vol.downsample(n),
        _ => Ok(vol),
    }
}

/// The embedded default volume (`assets/`), shown upright.
pub fn embedded_default() -> Volume {
    const BYTES: &[u8] = include_bytes!("../../assets/volpack_mrbrain_128x128x84_uint8.raw");
    let opts = LoadOptions {
        dims: Some([128, 128, 84]),
        dtype: Some(VoxelType::U8),
        ..LoadOptions::default()
    };
    let mut v = from_bytes(
        "volpack_mrbrain".into(),
        PathBuf::from("(embedded)"),
        BYTES,
        &opts,
    )
    .expect("embedded volume is valid");
    // Stored head-down (y = 0 is the top of the head): +Y is up in the world.
    v.flip(1);
    v.modality = Modality::Mri;
    v.meta.format = "raw (embedded)".into();
    v
}

/// Reads a whole file in 4 MiB pieces, adding each piece's size to `progress`.
/// `len` bytes of a file from byte `start`, counted into `progress`.
fn read_range(
    path: &Path,
    start: u64,
    len: u64,
    progress: Option<&std::sync::atomic::AtomicU64>,
) -> std::io::Result<Vec<u8>> {
    use std::io::{Read, Seek};
    let mut f = std::fs::File::open(path)?;
    f.seek(std::io::SeekFrom::Start(start))?;
    let mut out = Vec::with_capacity(len as usize);
    f.take(len).read_to_end(&mut out)?;
    if let Some(p) = progress {
        p.fetch_add(out.len() as u64, std::sync::atomic::Ordering::Relaxed);
    }
    Ok(out)
}

fn read_counting(
    path: &Path,
    size: u64,
    progress: Option<&std::sync::atomic::AtomicU64>,
) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut f = std::fs::File::open(path)?;
    let mut out = Vec::with_capacity(size as usize);
    let mut buf = vec![0u8; 4 << 20];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok(out);
        }
        out.extend_from_slice(&buf[..n]);
        if let Some(p) = progress {
            p.fetch_add(n as u64, std::sync::atomic::Ordering::Relaxed);
        }
    }
}
