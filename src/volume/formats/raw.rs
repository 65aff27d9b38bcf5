//! `.raw` volume files: dims and type from flags or from the open-scivis name
//! `NAME_XxYxZ_TYPE.raw`, read through the shared data path (a slab reads its own layers).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use super::decode::{finish, read_volume, Data, Header};
use super::options::LoadOptions;
use super::stream::{Encoding, Layout, Offset};
use crate::error::{Error, Result};
use crate::volume::{check_dims, Meta, Modality, Volume, VoxelType};

/// The modality a name suggests; here too for the raw reader's callers.
pub use super::detect::modality_from_name;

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

/// What a headerless file is, as the options and its name say: headerless data is what it is
/// (no rescale; 8 bits keep their own 0..255 scale), named by its stem.
fn header(name: String, dims: [u32; 3], dtype: VoxelType, opts: &LoadOptions) -> Header {
    Header {
        modality: modality_from_name(&name),
        name,
        dims,
        spacing: [1.0; 3],
        dtype,
        big_endian: opts.big_endian,
        rescale: (1.0, 0.0),
        bits: None,
        meta: Meta {
            format: "raw".into(),
            stored: dtype.name().into(),
            compression: "none".into(),
            ..Meta::default()
        },
    }
}

/// [`load_raw`], counting the bytes read so far into `progress` (out of the file's size).
pub fn load_raw_with_progress(
    path: &Path,
    opts: &LoadOptions,
    progress: Option<&AtomicU64>,
) -> Result<Volume> {
    let named = parse_scivis_name(path);
    let dims = opts
        .dims
        .or(named.map(|n| n.0))
        .ok_or_else(|| Error::NoDims(path.to_path_buf()))?;
    let dtype = opts.dtype.or(named.map(|n| n.1)).unwrap_or(VoxelType::U8);
    let expected = check_dims(dims)? * dtype.bytes() as u64;
    // Compare sizes before reading, so a wrong --dims never allocates gigabytes.
    let actual = crate::files::len(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if actual != expected {
        return Err(size_error(path.to_path_buf(), actual, dims, dtype));
    }
    let data = Data::Stream {
        file: path.to_path_buf(),
        layout: Layout::at(Offset::At(0), Encoding::Raw, expected, dtype),
    };
    let h = header(display_name(path), dims, dtype, opts);
    read_volume(path, h, data, opts, progress)
}

/// The error of a file whose size is not what its dims and type take.
fn size_error(path: PathBuf, actual: u64, dims: [u32; 3], dtype: VoxelType) -> Error {
    Error::FileSize {
        path,
        actual,
        expected: dims.iter().map(|&d| d as u64).product::<u64>() * dtype.bytes() as u64,
        nx: dims[0],
        ny: dims[1],
        nz: dims[2],
        dtype: dtype.name(),
    }
}

/// Decodes raw bytes (already checked or embedded) into a normalised volume.
pub fn from_bytes(name: String, path: PathBuf, bytes: &[u8], opts: &LoadOptions) -> Result<Volume> {
    let dims = opts.dims.ok_or(Error::NoDims(path.clone()))?;
    let dtype = opts.dtype.unwrap_or(VoxelType::U8);
    let expected = check_dims(dims)? * dtype.bytes() as u64;
    if bytes.len() as u64 != expected {
        return Err(size_error(path, bytes.len() as u64, dims, dtype));
    }
    // Embedded data has no file name to say its modality.
    let h = Header {
        modality: Modality::Unknown,
        ..header(name, dims, dtype, opts)
    };
    finish(h, bytes, opts)
}

/// The embedded default volume (`assets/`), shown upright.
pub fn embedded_default() -> Volume {
    const BYTES: &[u8] = include_bytes!("../../../assets/volpack_mrbrain_128x128x84_uint8.raw");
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
    // The face looks toward -X: a three-quarter view of it, from a little above.
    v.meta.home = Some((300.0, 15.0));
    v
}
