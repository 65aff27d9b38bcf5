//! Where a reader's voxel bytes are and reading them: the [`Layout`] of one stream in a file
//! (where it starts, what is skipped, its encoding, how many bytes the header declares),
//! [`read_data`] reading no further than declared (a stream that goes on, a gzip bomb, ends
//! there), [`read_files`] for data spread over several files, and the size checks every reader
//! makes before it allocates.

use std::io::{BufRead, Read, Seek};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};
use crate::volume::slab::Slab;
use crate::volume::{check_dims, VoxelType};

/// Most bytes of stored voxels a file may declare: 4 GiB (the most [`crate::volume::MAX_VOXELS`]
/// take as f32 on the GPU). A header asking for more is refused before anything is allocated.
pub const MAX_DATA_BYTES: u64 = 4 << 30;

/// The most a text header (NRRD, MetaImage) may take: real ones are a few hundred bytes.
pub(crate) const MAX_HEADER: usize = 1 << 20;

/// Most bytes reserved ahead of a stream's data: more is grown as it arrives, so a header that
/// declares more than its stream holds costs no more than this before its error.
const RESERVE: u64 = 64 << 20;

/// A text header's first bytes: up to [`MAX_HEADER`] and one more (to tell a header that runs
/// past the limit).
pub(crate) fn read_head(path: &Path) -> Result<Vec<u8>> {
    let f = crate::files::open(path).map_err(io(path))?;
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

/// An I/O error on `path`, for `map_err`.
pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Bytes the declared voxels take, refused past [`MAX_DATA_BYTES`] or
/// [`crate::volume::MAX_VOXELS`].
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
    /// A raw deflate stream (DICOM's deflated data set).
    Deflate,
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
            Encoding::Deflate => "deflate",
            Encoding::Bzip2 => "bzip2",
            Encoding::Ascii => "ascii",
            Encoding::Hex => "hex",
        }
    }

    /// Bytes, possibly compressed, whose decoded stream can be skipped into (not numbers).
    fn is_stream(self) -> bool {
        !matches!(self, Encoding::Ascii | Encoding::Hex)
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

/// Where and how a reader's voxel bytes are stored in their data file(s): where they start,
/// the lines and bytes skipped after that (NRRD's `line skip` and `byte skip`; through a
/// compressed stream the byte skip counts decompressed bytes), the encoding, how many bytes the
/// header declares, their type, and which of them the volume is.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Layout {
    pub offset: Offset,
    pub line_skip: u64,
    pub byte_skip: u64,
    pub enc: Encoding,
    pub want: u64,
    pub dtype: VoxelType,
    /// Where the stream holds more than the volume (NRRD's non-spatial axes, MetaImage's
    /// channels): the strides, in values, of the volume's x, y and z in it (all files of a
    /// list one after another); the volume takes the value at each, the rest is dropped.
    /// None: the stream is the volume, x fastest.
    pub pick: Option<[u64; 3]>,
}

impl Layout {
    /// Data at `offset`, nothing skipped, all of it the volume.
    pub fn at(offset: Offset, enc: Encoding, want: u64, dtype: VoxelType) -> Self {
        Layout {
            offset,
            line_skip: 0,
            byte_skip: 0,
            enc,
            want,
            dtype,
            pick: None,
        }
    }

    /// The layout of only the slab `part` asks for of a volume `dims` in size, and the slab: a
    /// byte stream skips to the slab's first layer and stops after its last. None where the
    /// layers cannot be addressed in the stream (data at the end of the file, text encodings,
    /// values picked from more); the whole is then read and cut after decoding.
    pub fn window(&self, dims: [u32; 3], part: Option<(u32, u32)>) -> Option<(Layout, Slab)> {
        let (k, parts) = part?;
        let slab = Slab::part(dims, k, parts).ok()?;
        let layer = dims[0] as u64 * dims[1] as u64 * self.dtype.bytes() as u64;
        if !self.enc.is_stream()
            || self.pick.is_some()
            || self.offset == Offset::FromEnd
            || layer * dims[2] as u64 != self.want
        {
            return None;
        }
        let w = Layout {
            byte_skip: self.byte_skip.saturating_add(slab.first as u64 * layer),
            want: slab.count as u64 * layer,
            ..*self
        };
        Some((w, slab))
    }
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
    let mut out = Vec::with_capacity(want.min(RESERVE) as usize);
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

/// The file offset the data starts at, checked against the file's `size`: raw data must fit
/// in the file before a byte is read. `what` names the data file in errors.
fn start_of(path: &Path, layout: &Layout, size: u64, what: &str) -> Result<u64> {
    let Layout {
        offset,
        line_skip,
        byte_skip,
        enc,
        want,
        ..
    } = *layout;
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
                    format!("{what} has {size} bytes, fewer than the {want} the header declares"),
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
    // Saturating: a hostile skip must not wrap around to a small end.
    if enc == Encoding::Raw
        && line_skip == 0
        && start.saturating_add(byte_skip).saturating_add(want) > size
    {
        return Err(bad(
            path,
            format!(
                "{what} has {} bytes of data after byte {}, the header declares {want}",
                size - start.saturating_add(byte_skip).min(size),
                start.saturating_add(byte_skip)
            ),
        ));
    }
    Ok(start)
}

/// The file from where its data's encoded stream starts: past `start` and the layout's line
/// skip, and (raw bytes after no line skip, which are sought rather than read through, so a
/// slab reads its own bytes alone) past its byte skip too. Returns the reader and the byte
/// skip left to take from the decoded stream.
fn open_at<'a>(
    path: &Path,
    file: &Path,
    f: crate::files::File,
    layout: &Layout,
    start: u64,
    progress: Option<&'a AtomicU64>,
) -> Result<(std::io::BufReader<Counting<'a, crate::files::File>>, u64)> {
    let sought = layout.enc == Encoding::Raw && layout.line_skip == 0;
    let (f, start, byte_skip) = if sought {
        let mut f = f;
        f.seek(std::io::SeekFrom::Start(start + layout.byte_skip))
            .map_err(io(file))?;
        (f, 0, 0)
    } else {
        (f, start, layout.byte_skip)
    };
    let mut r = std::io::BufReader::new(Counting { inner: f, progress });
    std::io::copy(&mut (&mut r).take(start), &mut std::io::sink()).map_err(io(file))?;
    let mut lines = 0;
    while lines < layout.line_skip {
        let mut b = [0u8];
        match r.read(&mut b).map_err(io(file))? {
            0 => return Err(bad(path, "the file ends inside its line skip")),
            _ if b[0] == b'\n' => lines += 1,
            _ => {}
        }
    }
    Ok((r, byte_skip))
}

/// Skips `n` bytes of a decoded stream.
fn skip(path: &Path, r: &mut dyn Read, n: u64) -> Result<()> {
    let got = std::io::copy(&mut r.take(n), &mut std::io::sink())
        .map_err(|e| bad(path, format!("the data stream is corrupt: {e}")))?;
    if got < n {
        return Err(bad(path, "the data ends inside its byte skip"));
    }
    Ok(())
}

/// Reads `want` voxel bytes of `file` stored as the layout says: from its offset, after its
/// line skip and then its byte skip of the decoded stream (NRRD's order). For ascii, `want`
/// counts values of the layout's type and the bytes returned are little-endian f32 values.
/// Errors name `path` (the header), and the data file where it is another.
pub(crate) fn read_data(
    path: &Path,
    file: &Path,
    layout: &Layout,
    progress: Option<&AtomicU64>,
) -> Result<Vec<u8>> {
    let what = if file == path {
        "the file".to_string()
    } else {
        format!("its data file {}", file.display())
    };
    let f = crate::files::open(file).map_err(io(file))?;
    let size = f.size().map_err(io(file))?;
    let start = start_of(path, layout, size, &what)?;
    let (mut r, byte_skip) = open_at(path, file, f, layout, start, progress)?;
    let (enc, want) = (layout.enc, layout.want);
    let what = format!("the {} data of {what}", enc.name());
    match enc {
        Encoding::Raw | Encoding::Gzip | Encoding::Zlib | Encoding::Deflate | Encoding::Bzip2 => {
            // Multi-member streams: gzip and bzip2 files may be concatenations.
            let mut d: Box<dyn Read + '_> = match enc {
                Encoding::Gzip => Box::new(flate2::read::MultiGzDecoder::new(r)),
                Encoding::Zlib => Box::new(flate2::read::ZlibDecoder::new(r)),
                Encoding::Deflate => Box::new(flate2::read::DeflateDecoder::new(r)),
                Encoding::Bzip2 => Box::new(bzip2::read::MultiBzDecoder::new(r)),
                _ => Box::new(r),
            };
            skip(path, &mut d, byte_skip)?;
            read_exact_limited(path, &mut d, want, &what)
        }
        Encoding::Hex => {
            skip(path, &mut r, byte_skip)?;
            read_hex(path, file, r, want)
        }
        Encoding::Ascii => {
            skip(path, &mut r, byte_skip)?;
            read_ascii(path, file, r, want / layout.dtype.bytes() as u64)
        }
    }
}

/// `want` bytes written as two hex digits each, whitespace anywhere.
fn read_hex(path: &Path, file: &Path, r: impl BufRead, want: u64) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(want.min(RESERVE) as usize);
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

/// `n` numbers separated by whitespace or commas, as little-endian f32 bytes.
fn read_ascii(path: &Path, file: &Path, r: impl BufRead, n: u64) -> Result<Vec<u8>> {
    let number = |text: &str| -> Result<[u8; 4]> {
        let v: f64 = text
            .parse()
            .map_err(|_| bad(path, format!("'{text}' in ascii data")))?;
        Ok((v as f32).to_le_bytes())
    };
    let mut out = Vec::with_capacity((n.min(RESERVE / 4) * 4) as usize);
    let mut count = 0u64;
    let mut buf = Vec::new();
    for b in r.bytes() {
        let b = b.map_err(io(file))?;
        if b.is_ascii_whitespace() || b == b',' {
            if !buf.is_empty() {
                out.extend_from_slice(&number(std::str::from_utf8(&buf).unwrap_or("?"))?);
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
        out.extend_from_slice(&number(&String::from_utf8_lossy(&buf))?);
        return Ok(out);
    }
    Err(bad(
        path,
        format!("ascii data ends after {count} of {n} values"),
    ))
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
    let mut out = Vec::with_capacity(want.min(RESERVE) as usize);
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
    // Checked: hostile bounds must not overflow.
    let steps = max.checked_sub(min).and_then(|d| d.checked_div(step));
    if !steps.is_some_and(|n| (0..=100_000).contains(&n)) {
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
        match i.checked_add(step) {
            Some(next) => i = next,
            None => break,
        }
    }
    Ok(out)
}
