//! `.raw` volume files: dims and type from flags or from the open-scivis name `NAME_XxYxZ_TYPE.raw`.

use std::path::{Path, PathBuf};

use super::{check_dims, check_spacing, Modality, Volume, VoxelType};
use crate::error::{Error, Result};

/// How to read a headerless `.raw` file; explicit fields override what the file name says.
#[derive(Clone, Debug)]
pub struct RawOptions {
    pub dims: Option<[u32; 3]>,
    pub dtype: Option<VoxelType>,
    pub spacing: Option<[f64; 3]>,
    pub range: Option<(f64, f64)>,
    pub big_endian: bool,
    pub downsample: u32,
}

impl Default for RawOptions {
    fn default() -> Self {
        RawOptions {
            dims: None,
            dtype: None,
            spacing: None,
            range: None,
            big_endian: false,
            downsample: 1,
        }
    }
}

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
pub fn load_raw(path: &Path, opts: &RawOptions) -> Result<Volume> {
    load_raw_with_progress(path, opts, None)
}

/// [`load_raw`], counting the bytes read so far into `progress` (out of the file's size).
pub fn load_raw_with_progress(
    path: &Path,
    opts: &RawOptions,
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
    let bytes = read_counting(path, actual, progress).map_err(io)?;
    let opts = RawOptions {
        dims: Some(dims),
        dtype: Some(dtype),
        ..opts.clone()
    };
    let mut vol = from_bytes(display_name(path), path.to_path_buf(), &bytes, &opts)?;
    vol.modality = modality_from_name(&vol.name);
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
pub fn from_bytes(name: String, path: PathBuf, bytes: &[u8], opts: &RawOptions) -> Result<Volume> {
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
    if opts.downsample == 0 {
        return Err(Error::BadDownsample(0));
    }
    let be = opts.big_endian;
    let raw: Vec<f32> = match dtype {
        VoxelType::U8 => bytes.iter().map(|&b| b as f32).collect(),
        VoxelType::U16 => bytes
            .chunks_exact(2)
            .map(|c| {
                let a = [c[0], c[1]];
                (if be {
                    u16::from_be_bytes(a)
                } else {
                    u16::from_le_bytes(a)
                }) as f32
            })
            .collect(),
        VoxelType::F32 => bytes
            .chunks_exact(4)
            .map(|c| {
                let a = [c[0], c[1], c[2], c[3]];
                if be {
                    f32::from_be_bytes(a)
                } else {
                    f32::from_le_bytes(a)
                }
            })
            .collect(),
    };
    let vol = Volume::from_raw(name, dims, spacing, dtype, raw, opts.range)?;
    vol.downsample(opts.downsample)
}

/// The embedded default volume (`assets/`), shown upright.
pub fn embedded_default() -> Volume {
    const BYTES: &[u8] = include_bytes!("../../assets/volpack_mrbrain_128x128x84_uint8.raw");
    let opts = RawOptions {
        dims: Some([128, 128, 84]),
        dtype: Some(VoxelType::U8),
        ..RawOptions::default()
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
    v
}

/// Reads a whole file in 4 MiB pieces, adding each piece's size to `progress`.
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
