//! Volume files people have: one entry point ([`open`]) that picks the reader by content, then
//! by extension, and the checks every reader shares (declared sizes before allocating, reading
//! compressed streams no further than the declared size, one error line for any bad file).

pub mod dicom;
mod dicom_lengths;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;
pub mod tiff;

use std::io::{Read, Seek};

use super::slab::Slab;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::{check_dims, Meta, Modality, Volume, VoxelType};
use crate::error::{Error, Result};

/// Most bytes of stored voxels a file may declare: 4 GiB (the most [`super::MAX_VOXELS`] take as
/// f32 on the GPU). A header asking for more is refused before anything is allocated.
pub const MAX_DATA_BYTES: u64 = 4 << 30;

/// How to read a volume file. Every field overrides what the file says; `dims`, `dtype` and
/// `big_endian` matter only for headerless `.raw` files.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub dims: Option<[u32; 3]>,
    pub dtype: Option<VoxelType>,
    pub spacing: Option<[f64; 3]>,
    /// Physical values (after the file's rescale) mapped to 0..1.
    pub range: Option<(f64, f64)>,
    pub big_endian: bool,
    /// Average NxNxN blocks; 0 is refused, and None or 1 keep every voxel.
    pub downsample: Option<u32>,
    /// The physical values are Hounsfield units (the CT presets place their points in HU).
    pub hu: bool,
    /// DICOM: the series to load where a folder holds several (default: the largest).
    pub series: Option<String>,
    /// Only slab k of K (`volume::slab::Slab::part`, one rank of a distributed render): raw
    /// data in one stream is read from its first layer to its last alone, anything else decoded
    /// and cut before it is normalised.
    pub part: Option<(u32, u32)>,
}

/// The formats [`open`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Raw,
    Nrrd,
    MetaImage,
    Nifti,
    Dicom,
    Tiff,
}

/// File name endings the viewer's browser lists as volumes.
pub const EXTENSIONS: &[&str] = &[
    ".raw", ".nrrd", ".nhdr", ".mhd", ".mha", ".nii", ".nii.gz", ".hdr", ".img", ".img.gz", ".dcm",
    ".dicom", ".ima", ".tif", ".tiff",
];

/// Whether a file name ends like a volume file [`open`] reads.
pub fn looks_like_volume(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    EXTENSIONS.iter().any(|e| name.ends_with(e))
}

/// Which reader a path needs: a folder is a DICOM series; a file is told by its first bytes
/// (NRRD's magic, DICOM's preamble, TIFF's byte order mark, NIfTI's header size, a MetaImage
/// key), then by its name; anything else is headerless raw.
pub fn detect(path: &Path) -> Result<Format> {
    if path.is_dir() {
        return Ok(Format::Dicom);
    }
    let mut head = Vec::with_capacity(1024);
    std::fs::File::open(path)
        .and_then(|f| f.take(1024).read_to_end(&mut head))
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let ends = |e: &str| name.ends_with(e);
    let int_at0 = |be: bool| {
        head.get(..4).map(|b| {
            let a = [b[0], b[1], b[2], b[3]];
            if be {
                i32::from_be_bytes(a)
            } else {
                i32::from_le_bytes(a)
            }
        })
    };
    if head.starts_with(b"NRRD000") {
        return Ok(Format::Nrrd);
    }
    if head.get(128..132) == Some(b"DICM") {
        return Ok(Format::Dicom);
    }
    if [&b"II*\0"[..], b"MM\0*", b"II+\0", b"MM\0+"]
        .iter()
        .any(|m| head.starts_with(m))
    {
        return Ok(Format::Tiff);
    }
    if [Some(348), Some(540)].contains(&int_at0(false))
        || [Some(348), Some(540)].contains(&int_at0(true))
        || ends(".nii.gz")
        || ends(".img")
        || ends(".img.gz")
    {
        return Ok(Format::Nifti);
    }
    if metaimage::looks_like(&head) || ends(".mhd") || ends(".mha") {
        return Ok(Format::MetaImage);
    }
    if ends(".nrrd") || ends(".nhdr") {
        return Ok(Format::Nrrd);
    }
    if ends(".dcm") || ends(".dicom") || ends(".ima") {
        return Ok(Format::Dicom);
    }
    if ends(".tif") || ends(".tiff") {
        return Ok(Format::Tiff);
    }
    Ok(Format::Raw)
}

/// Loads any volume file [`detect`] knows, counting the bytes read into `progress` (out of the
/// file's size, or the folder's files' sizes).
/// A panic in a decoder becomes one error line (see [`crate::guard`]).
pub fn open(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    crate::guard::catch(path, || open_unguarded(path, opts, progress))
}

/// [`open`] without the panic guard: for the fuzz targets and the hostile-file tests, where a
/// panic is a finding, not an error line.
pub fn open_unguarded(
    path: &Path,
    opts: &LoadOptions,
    progress: Option<&AtomicU64>,
) -> Result<Volume> {
    if opts.downsample == Some(0) {
        return Err(Error::BadDownsample(0));
    }
    if opts.part.is_some() && opts.downsample.is_some_and(|n| n > 1) {
        return Err(Error::Distributed(
            "--downsample is not offered with slabs: each rank would average its own layers".into(),
        ));
    }
    match detect(path)? {
        Format::Raw => super::raw::load_raw_with_progress(path, opts, progress),
        Format::Nrrd => nrrd::load(path, opts, progress),
        Format::MetaImage => metaimage::load(path, opts, progress),
        Format::Nifti => nifti::load(path, opts, progress),
        Format::Dicom => dicom::load(path, opts, progress),
        Format::Tiff => tiff::load(path, opts, progress),
    }
}

/// Loads `data` as a file named `name` (its extension and content pick the reader), alone in a
/// fresh temporary folder, unguarded: the fuzz targets' and the hostile-file tests' entry. The
/// folder is removed afterwards.
pub fn load_bytes(name: &str, data: &[u8]) -> Result<Volume> {
    load_bytes_with(name, data, &LoadOptions::default())
}

/// [`load_bytes`] with options (a slab of the file, say).
pub fn load_bytes_with(name: &str, data: &[u8], opts: &LoadOptions) -> Result<Volume> {
    use std::sync::atomic::AtomicUsize;
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "mspp-bytes-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let path = dir.join(name);
    let r = std::fs::write(&path, data)
        .map_err(io(&path))
        .and_then(|_| open_unguarded(&path, opts, None));
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// The size in bytes of what a folder or file holds, for progress.
pub fn total_bytes(path: &Path) -> u64 {
    if path.is_dir() {
        std::fs::read_dir(path)
            .map(|d| {
                d.flatten()
                    .filter_map(|e| e.metadata().ok())
                    .filter(|m| m.is_file())
                    .map(|m| m.len())
                    .sum()
            })
            .unwrap_or(0)
    } else {
        std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
    }
}

/// The most a text header (NRRD, MetaImage) may take: real ones are a few hundred bytes.
pub(crate) const MAX_HEADER: usize = 1 << 20;

/// A text header's first bytes: up to [`MAX_HEADER`] and one more (to tell a header that runs
/// past the limit).
pub(crate) fn read_head(path: &Path) -> Result<Vec<u8>> {
    let f = std::fs::File::open(path).map_err(io(path))?;
    let mut v = Vec::new();
    f.take(MAX_HEADER as u64 + 1)
        .read_to_end(&mut v)
        .map_err(io(path))?;
    Ok(v)
}

/// A header's error: `path: what`.
pub(crate) fn bad(path: &Path, msg: impl std::fmt::Display) -> Error {
    Error::BadFile {
        path: path.to_path_buf(),
        msg: msg.to_string(),
    }
}

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Bytes the declared voxels take, refused past [`MAX_DATA_BYTES`] or [`super::MAX_VOXELS`].
pub(crate) fn data_bytes(path: &Path, dims: [u32; 3], dtype: VoxelType) -> Result<u64> {
    let n = check_dims(dims)?;
    let bytes = n * dtype.bytes() as u64;
    if bytes > MAX_DATA_BYTES {
        return Err(bad(
            path,
            format!(
                "{}x{}x{} {} voxels take {bytes} bytes, over the {MAX_DATA_BYTES} a volume may",
                dims[0],
                dims[1],
                dims[2],
                dtype.name()
            ),
        ));
    }
    Ok(bytes)
}

/// How voxel bytes are stored after their offset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Encoding {
    Raw,
    Gzip,
    /// A zlib stream (MetaImage's `CompressedData`).
    Zlib,
    Bzip2,
    /// Whitespace-separated numbers (NRRD `ascii`).
    Ascii,
    /// Two hex digits a byte, whitespace anywhere (NRRD `hex`).
    Hex,
}

impl Encoding {
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Raw => "none",
            Encoding::Gzip => "gzip",
            Encoding::Zlib => "zlib",
            Encoding::Bzip2 => "bzip2",
            Encoding::Ascii => "ascii",
            Encoding::Hex => "hex",
        }
    }
}

/// Where and how a reader's voxel bytes are stored in their data file(s): where they start,
/// the lines and bytes skipped after that (NRRD's `line skip` and `byte skip`; through a
/// compressed stream the byte skip counts decompressed bytes), the encoding, how many bytes the
/// header declares, and their type.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    pub offset: Offset,
    pub line_skip: u64,
    pub byte_skip: u64,
    pub enc: Encoding,
    pub want: u64,
    pub dtype: VoxelType,
}

impl Layout {
    /// The layout of only the slab `opts.part` asks for, and the slab (its dims and
    /// [`Decoded::part`]): a byte stream in one file skips to the slab's first layer and stops
    /// after its last. None where the layers cannot be addressed in the stream (data at the end
    /// of the file, text encodings); [`finish`] then cuts after decoding.
    pub fn window(&self, dims: [u32; 3], opts: &LoadOptions) -> Option<(Layout, Slab)> {
        let (k, parts) = opts.part?;
        let slab = Slab::part(dims, k, parts).ok()?;
        let streams = matches!(
            self.enc,
            Encoding::Raw | Encoding::Gzip | Encoding::Zlib | Encoding::Bzip2
        );
        let layer = dims[0] as u64 * dims[1] as u64 * self.dtype.bytes() as u64;
        if !streams || self.offset == Offset::FromEnd || layer * dims[2] as u64 != self.want {
            return None;
        }
        let w = Layout {
            byte_skip: self.byte_skip + slab.first as u64 * layer,
            want: slab.count as u64 * layer,
            ..*self
        };
        Some((w, slab))
    }

    /// Data at `offset`, nothing skipped.
    pub fn at(offset: Offset, enc: Encoding, want: u64, dtype: VoxelType) -> Self {
        Layout {
            offset,
            line_skip: 0,
            byte_skip: 0,
            enc,
            want,
            dtype,
        }
    }
}

/// Where a reader's voxel bytes start in a file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Offset {
    /// This many bytes into the file.
    At(u64),
    /// The data ends the file (a header size or byte skip of -1): raw encoding only.
    FromEnd,
}

/// Adds what it reads to a progress counter.
struct Counting<'a, R> {
    inner: R,
    progress: Option<&'a AtomicU64>,
}

impl<R: Read> Read for Counting<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if let Some(p) = self.progress {
            p.fetch_add(n as u64, Ordering::Relaxed);
        }
        Ok(n)
    }
}

/// Reads up to `want` bytes (no more: a stream that goes on, a gzip bomb, ends there) into a
/// buffer that grows as data arrives; fewer is an error naming both counts.
fn read_exact_limited(path: &Path, r: &mut impl Read, want: u64, what: &str) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(want.min(64 << 20) as usize);
    r.take(want)
        .read_to_end(&mut out)
        .map_err(|e| bad(path, format!("{what} is corrupt: {e}")))?;
    if (out.len() as u64) < want {
        return Err(bad(
            path,
            format!(
                "{what} ends after {} of the {want} bytes the header declares",
                out.len()
            ),
        ));
    }
    Ok(out)
}

/// Reads `want` voxel bytes of `file` stored as `enc` from `offset`, after `line_skip` lines and
/// then `byte_skip` bytes of the decoded stream (NRRD's order). For ascii, `want` counts values
/// of `dtype` and the bytes returned are native-endian little-endian packed values.
pub(crate) fn read_data(
    path: &Path,
    file: &Path,
    layout: &Layout,
    progress: Option<&AtomicU64>,
) -> Result<Vec<u8>> {
    let Layout {
        offset,
        line_skip,
        byte_skip,
        enc,
        want,
        dtype,
    } = *layout;
    // Errors name the header; the data file too where it is another file.
    let what = if file == path {
        "the file".to_string()
    } else {
        format!("its data file {}", file.display())
    };
    let f = std::fs::File::open(file).map_err(io(file))?;
    let size = f.metadata().map_err(io(file))?.len();
    let start = match offset {
        Offset::At(o) => o,
        Offset::FromEnd => {
            if enc != Encoding::Raw {
                return Err(bad(
                    path,
                    "data at the end of the file (a skip of -1) needs raw encoding",
                ));
            }
            size.checked_sub(want).ok_or_else(|| {
                bad(
                    path,
                    format!(
                        "{} has {size} bytes, fewer than the {want} the header declares",
                        what
                    ),
                )
            })?
        }
    };
    if start > size {
        return Err(bad(
            path,
            format!("data starts at byte {start} of a {size}-byte file"),
        ));
    }
    if enc == Encoding::Raw && line_skip == 0 && start + byte_skip + want > size {
        return Err(bad(
            path,
            format!(
                "{} has {} bytes of data after byte {}, the header declares {want}",
                what,
                size - (start + byte_skip).min(size),
                start + byte_skip
            ),
        ));
    }
    // Raw bytes after no line skip are sought, not read through: a slab reads its own bytes.
    let (f, start, byte_skip) = if enc == Encoding::Raw && line_skip == 0 {
        let mut f = f;
        f.seek(std::io::SeekFrom::Start(start + byte_skip))
            .map_err(io(file))?;
        (f, 0, 0)
    } else {
        (f, start, byte_skip)
    };
    let mut r = std::io::BufReader::new(Counting { inner: f, progress });
    std::io::copy(&mut (&mut r).take(start), &mut std::io::sink()).map_err(io(file))?;
    let mut lines = 0;
    while lines < line_skip {
        let mut b = [0u8];
        match r.read(&mut b).map_err(io(file))? {
            0 => return Err(bad(path, "the file ends inside its line skip")),
            _ if b[0] == b'\n' => lines += 1,
            _ => {}
        }
    }
    let skip = |r: &mut dyn Read| -> Result<()> {
        let n = std::io::copy(&mut r.take(byte_skip), &mut std::io::sink())
            .map_err(|e| bad(path, format!("the data stream is corrupt: {e}")))?;
        if n < byte_skip {
            return Err(bad(path, "the data ends inside its byte skip"));
        }
        Ok(())
    };
    let what = format!("the {} data of {}", enc.name(), what);
    match enc {
        Encoding::Raw | Encoding::Gzip | Encoding::Zlib | Encoding::Bzip2 => {
            // Multi-member streams: gzip and bzip2 files may be concatenations.
            let mut d: Box<dyn Read + '_> = match enc {
                Encoding::Gzip => Box::new(flate2::read::MultiGzDecoder::new(r)),
                Encoding::Zlib => Box::new(flate2::read::ZlibDecoder::new(r)),
                Encoding::Bzip2 => Box::new(bzip2::read::MultiBzDecoder::new(r)),
                _ => Box::new(r),
            };
            skip(&mut d)?;
            read_exact_limited(path, &mut d, want, &what)
        }
        Encoding::Hex => {
            skip(&mut r)?;
            let mut out = Vec::with_capacity(want.min(64 << 20) as usize);
            let mut hi: Option<u8> = None;
            for b in r.bytes() {
                let b = b.map_err(io(file))?;
                if b.is_ascii_whitespace() {
                    continue;
                }
                let v = (b as char)
                    .to_digit(16)
                    .ok_or_else(|| bad(path, format!("'{}' in hex data", b as char)))?
                    as u8;
                match hi.take() {
                    None => hi = Some(v),
                    Some(h) => {
                        out.push(h << 4 | v);
                        if out.len() as u64 == want {
                            return Ok(out);
                        }
                    }
                }
            }
            Err(bad(
                path,
                format!("hex data ends after {} of {want} bytes", out.len()),
            ))
        }
        Encoding::Ascii => {
            skip(&mut r)?;
            let n = want / dtype.bytes() as u64;
            let mut out = Vec::with_capacity((n.min(16 << 20) * 4) as usize);
            let mut text = String::new();
            let mut count = 0u64;
            let mut buf = Vec::new();
            // Numbers separated by whitespace or commas.
            for b in r.bytes() {
                let b = b.map_err(io(file))?;
                if b.is_ascii_whitespace() || b == b',' {
                    if !buf.is_empty() {
                        text.clear();
                        text.push_str(std::str::from_utf8(&buf).unwrap_or("?"));
                        let v: f64 = text
                            .parse()
                            .map_err(|_| bad(path, format!("'{text}' in ascii data")))?;
                        out.extend_from_slice(&(v as f32).to_le_bytes());
                        buf.clear();
                        count += 1;
                        if count == n {
                            return Ok(out);
                        }
                    }
                } else if buf.len() < 64 {
                    buf.push(b);
                } else {
                    return Err(bad(
                        path,
                        "a number in the ascii data runs past 64 characters",
                    ));
                }
            }
            if !buf.is_empty() && count + 1 == n {
                let t = String::from_utf8_lossy(&buf).to_string();
                let v: f64 = t
                    .parse()
                    .map_err(|_| bad(path, format!("'{t}' in ascii data")))?;
                out.extend_from_slice(&(v as f32).to_le_bytes());
                return Ok(out);
            }
            Err(bad(
                path,
                format!("ascii data ends after {count} of {n} values"),
            ))
        }
    }
}

/// A file's volume name (its stem) and the modality that name suggests: one rule for the
/// header readers whose files say nothing of their modality (DICOM says it itself).
pub(crate) fn named(path: &Path) -> (String, Modality) {
    let name = stem(path);
    let modality = super::raw::modality_from_name(&name);
    (name, modality)
}

/// What a header reader found, to be decoded into a volume by [`finish`].
pub(crate) struct Decoded {
    pub name: String,
    pub dims: [u32; 3],
    pub spacing: [f64; 3],
    /// The stored type (f32 for ascii data, which is read as numbers).
    pub dtype: VoxelType,
    pub big_endian: bool,
    /// `physical = slope * stored + intercept`.
    pub rescale: (f64, f64),
    pub modality: Modality,
    pub meta: Meta,
    /// The slab of the file the data already is, where the reader read its layers alone
    /// (`dims` are then the slab's); None: the whole, which [`finish`] cuts to `opts.part`.
    pub part: Option<Slab>,
}

/// Turns stored bytes into the volume the renderers take: rescaled to physical units, the
/// options' spacing, range and HU mark over the file's, normalised, downsampled.
pub(crate) fn finish(d: Decoded, bytes: &[u8], opts: &LoadOptions) -> Result<Volume> {
    let mut raw = Vec::with_capacity(bytes.len() / d.dtype.bytes());
    d.dtype
        .decode_into(bytes, d.big_endian, d.rescale, &mut raw);
    finish_values(d, raw, opts)
}

/// [`finish`] for readers that decode the voxels themselves (physical values already).
pub(crate) fn finish_values(d: Decoded, raw: Vec<f32>, opts: &LoadOptions) -> Result<Volume> {
    // A slab a reader could not address in its file is cut here, before the range is taken.
    let (mut d, mut raw, mut part) = (d, raw, None);
    if let Some(slab) = d.part {
        part = Some(slab);
    } else if let Some((k, parts)) = opts.part {
        let slab = Slab::part(d.dims, k, parts)?;
        raw = super::slab::crop(raw, d.dims, slab.first, slab.count)?;
        d.dims = slab.dims();
        part = Some(slab);
    }
    let (mn, mx) = raw
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let identity = d.rescale == (1.0, 0.0);
    let mut meta = d.meta;
    if !raw.is_empty() && mn.is_finite() && mx.is_finite() {
        meta.physical_range = Some((mn as f64, mx as f64));
        let (s, i) = d.rescale;
        let back = |v: f32| (v as f64 - i) / s;
        meta.stored_range = Some(if s > 0.0 {
            (back(mn), back(mx))
        } else {
            (back(mx), back(mn))
        });
    }
    if !identity {
        meta.rescale = Some(d.rescale);
    }
    if meta.stored.is_empty() {
        meta.stored = d.dtype.name().into();
    }
    meta.hounsfield |= opts.hu;
    // 8-bit data on its own scale keeps the 0..255 range (and an exact 8-bit texture); anything
    // rescaled is physical numbers, ranged by their extremes.
    let source = if d.dtype == VoxelType::U8 && identity {
        VoxelType::U8
    } else {
        VoxelType::F32
    };
    let spacing = opts.spacing.unwrap_or(d.spacing);
    let mut v = Volume::from_raw(d.name, d.dims, spacing, source, raw, opts.range)?;
    v.modality = if meta.hounsfield {
        Modality::Ct
    } else {
        d.modality
    };
    v.meta = meta;
    v.part = part;
    match opts.downsample {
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

/// The display name of a file: its name without the extensions this module knows.
pub(crate) fn stem(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "volume".into());
    let lower = name.to_ascii_lowercase();
    let mut best = name.len();
    for e in EXTENSIONS.iter().chain(&[".gz", ".raw.gz", ".zraw"]) {
        if lower.ends_with(e) {
            best = best.min(name.len() - e.len());
        }
    }
    name[..best].to_string()
}

/// A path named in a header, relative to the header's folder.
pub(crate) fn beside(header: &Path, name: &str) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        header.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// Expands a printf-style file pattern (`slice%03d.raw`) over `min..=max` by `step`.
pub(crate) fn pattern_files(
    path: &Path,
    pattern: &str,
    min: i64,
    max: i64,
    step: i64,
) -> Result<Vec<PathBuf>> {
    let Some(pc) = pattern.find('%') else {
        return Err(bad(path, format!("file pattern '{pattern}' has no %d")));
    };
    let rest = &pattern[pc + 1..];
    let dpos = rest
        .find('d')
        .ok_or_else(|| bad(path, format!("file pattern '{pattern}' has no %d")))?;
    let spec = &rest[..dpos];
    let (zero, width) = (spec.starts_with('0'), spec.trim_start_matches('0'));
    let width: usize = if width.is_empty() {
        0
    } else {
        width
            .parse()
            .map_err(|_| bad(path, format!("file pattern '{pattern}'")))?
    };
    if step == 0 || (max - min) / step < 0 || (max - min) / step > 100_000 {
        return Err(bad(
            path,
            format!("file pattern range {min} {max} {step} is empty or too long"),
        ));
    }
    let (pre, post) = (&pattern[..pc], &rest[dpos + 1..]);
    let mut out = Vec::new();
    let mut i = min;
    while (step > 0 && i <= max) || (step < 0 && i >= max) {
        let n = if zero {
            format!("{i:0width$}")
        } else {
            format!("{i:width$}")
        };
        out.push(beside(path, &format!("{pre}{n}{post}")));
        i += step;
    }
    Ok(out)
}

/// Reads voxel bytes spread over several files, one after another (NRRD and MetaImage file
/// lists): each file's data is what is left of `want` divided evenly.
pub(crate) fn read_files(
    path: &Path,
    files: &[PathBuf],
    layout: &Layout,
    progress: Option<&AtomicU64>,
) -> Result<Vec<u8>> {
    let (want, dtype) = (layout.want, layout.dtype);
    if files.is_empty() {
        return Err(bad(path, "the data file list is empty"));
    }
    let n = files.len() as u64;
    let value = dtype.bytes() as u64;
    if !want.is_multiple_of(n * value) {
        return Err(bad(
            path,
            format!("{want} bytes of data do not split evenly over {n} files"),
        ));
    }
    let each = want / n;
    let mut out = Vec::with_capacity(want.min(64 << 20) as usize);
    for f in files {
        let part = read_data(
            path,
            f,
            &Layout {
                want: each,
                ..*layout
            },
            progress,
        )?;
        out.extend_from_slice(&part);
    }
    Ok(out)
}
