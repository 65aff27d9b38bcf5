//! A DICOM file's element lengths checked against its size before dicom-object parses it:
//! the parser reserves and zeroes whatever length an element declares, so a 1 kB file claiming
//! a 4 GB element costs 4 GB of memory and seconds (the fuzzing found it). This walks the
//! elements (file meta group, then the data set in its transfer syntax; sequences and their
//! items, encapsulated pixel data fragments) seeking past values, and refuses a length past the
//! end of what holds it, or nesting deeper than any real file. On the way it notes where the
//! data set's native (uncompressed) pixel data lies, for the reader to read it directly.

use std::io::{BufReader, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use crate::error::Result;
use crate::volume::formats::stream::{bad, io, MAX_DATA_BYTES};

const UNDEFINED: u32 = 0xFFFF_FFFF;
/// Sequences nest a few levels in real files; past this it is a hostile file (and the
/// parser's recursion would overflow the stack).
const MAX_DEPTH: u32 = 32;

/// Where a file's native pixel data lies: the data set's Pixel Data (7FE0,0010), Float Pixel
/// Data (7FE0,0008) or Double Float Pixel Data (7FE0,0009) element of a defined length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pixels {
    /// The element (0x0010, 0x0008 or 0x0009 of group 0x7FE0).
    pub element: u16,
    /// Where its value starts: a file offset, or in a deflated file an offset into the
    /// inflated data set.
    pub at: u64,
    pub len: u32,
    /// A deflated file's data set: the file offset its deflate stream starts at.
    pub deflated_at: Option<u64>,
}

struct Walk<'a, R> {
    r: R,
    path: &'a Path,
    explicit: bool,
    little: bool,
    /// The bytes walked in all (the file, or the inflated data set).
    size: u64,
    /// The first native pixel data element met at the top level.
    pixels: Option<Pixels>,
}

enum End {
    /// The end of the bytes that hold the walk (a file, a defined-length item).
    Bytes,
    /// An item or sequence delimiter.
    Delimiter,
}

impl<R: Read + Seek> Walk<'_, R> {
    fn pos(&mut self) -> Result<u64> {
        self.r.stream_position().map_err(io(self.path))
    }

    /// None at the end of the bytes.
    fn read<const N: usize>(&mut self) -> Result<Option<[u8; N]>> {
        let mut b = [0u8; N];
        match self.r.read_exact(&mut b) {
            Ok(()) => Ok(Some(b)),
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Ok(None),
            Err(e) => Err(io(self.path)(e)),
        }
    }

    fn u16(&self, b: [u8; 2]) -> u16 {
        if self.little {
            u16::from_le_bytes(b)
        } else {
            u16::from_be_bytes(b)
        }
    }

    fn u32(&self, b: [u8; 4]) -> u32 {
        if self.little {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        }
    }

    fn skip(&mut self, len: u32, end: u64) -> Result<()> {
        let at = self.pos()?;
        if at + len as u64 > end {
            return Err(bad(
                self.path,
                format!(
                    "a DICOM element declares {len} bytes where {} remain",
                    end.saturating_sub(at)
                ),
            ));
        }
        self.r
            .seek(SeekFrom::Current(len as i64))
            .map_err(io(self.path))?;
        Ok(())
    }

    /// A defined-length sequence or item: its length within `end`, then its elements within it.
    fn nested(&mut self, len: u32, end: u64, depth: u32) -> Result<()> {
        let start = self.pos()?;
        self.skip(len, end)?;
        self.r.seek(SeekFrom::Start(start)).map_err(io(self.path))?;
        self.elements(start + len as u64, depth + 1, false)?;
        self.r
            .seek(SeekFrom::Start(start + len as u64))
            .map_err(io(self.path))?;
        Ok(())
    }

    /// Elements up to `end` or a delimiter; `fragments`: the items are encapsulated pixel data
    /// (bytes), not data sets.
    fn elements(&mut self, end: u64, depth: u32, fragments: bool) -> Result<End> {
        if depth > MAX_DEPTH {
            return Err(bad(self.path, "DICOM sequences nest too deep"));
        }
        loop {
            let at = self.pos()?;
            if at + 8 > end {
                if at < end && end < self.size {
                    // The parser reads the next header across a defined-length item's end (a
                    // fuzzed item one byte longer than its element read 318 MB from there).
                    return Err(bad(self.path, "a DICOM item ends inside an element header"));
                }
                return Ok(End::Bytes);
            }
            let Some(t) = self.read::<4>()? else {
                return Ok(End::Bytes);
            };
            let group = self.u16([t[0], t[1]]);
            let elem = self.u16([t[2], t[3]]);
            if group == 0xFFFE && depth == 0 {
                // Outside any sequence the parser reads an item tag as an element with a VR
                // (a fuzzed file's stray delimiter declared 1.3 GB that way): no real file has one.
                return Err(bad(
                    self.path,
                    "a DICOM item or delimiter outside any sequence",
                ));
            }
            if group == 0xFFFE {
                // Items and delimiters: a 4-byte length, never a VR.
                let Some(l) = self.read::<4>()? else {
                    return Ok(End::Bytes);
                };
                let len = self.u32(l);
                match elem {
                    0xE00D | 0xE0DD => return Ok(End::Delimiter),
                    _ if fragments => self.skip(len, end)?,
                    _ if len == UNDEFINED => {
                        self.elements(end, depth + 1, false)?;
                    }
                    _ => self.nested(len, end, depth)?,
                }
                continue;
            }
            let (vr, len) = if self.explicit && group != 0xFFFE {
                let Some(vr) = self.read::<2>()? else {
                    return Ok(End::Bytes);
                };
                let len = if long_length(vr) {
                    let Some(l) = self.read::<6>()? else {
                        return Ok(End::Bytes);
                    };
                    self.u32([l[2], l[3], l[4], l[5]])
                } else {
                    let Some(l) = self.read::<2>()? else {
                        return Ok(End::Bytes);
                    };
                    self.u16(l) as u32
                };
                (Some(vr), len)
            } else {
                let Some(l) = self.read::<4>()? else {
                    return Ok(End::Bytes);
                };
                (None, self.u32(l))
            };
            let pixel_data = (group, elem) == (0x7FE0, 0x0010);
            let native = group == 0x7FE0 && matches!(elem, 0x0008 | 0x0009 | 0x0010);
            if native && depth == 0 && len != UNDEFINED && self.pixels.is_none() {
                self.pixels = Some(Pixels {
                    element: elem,
                    at: self.pos()?,
                    len,
                    deflated_at: None,
                });
            }
            // The VR the parser will read the value as: the file's, or the dictionary's.
            let vr = vr.or_else(|| self.dictionary_vr(group, elem));
            let unit = value_unit(vr);
            if len != UNDEFINED && len % unit != 0 {
                // dicom-parser reads whole values only and takes the rest for the next
                // element's header (a fuzzed OD of 198 bytes left 6 that declared 2 GB).
                return Err(bad(
                    self.path,
                    format!(
                        "a DICOM {} element of {len} bytes, not a whole number of values",
                        String::from_utf8_lossy(&vr.unwrap_or(*b"??"))
                    ),
                ));
            }
            if len == UNDEFINED {
                // A sequence, or encapsulated pixel data (its items are fragments).
                let encapsulated = pixel_data || matches!(vr, Some([b'O', b'B'] | [b'O', b'W']));
                self.elements(end, depth + 1, encapsulated)?;
            } else if vr == Some(*b"SQ") {
                self.nested(len, end, depth)?;
            } else {
                self.skip(len, end)?;
            }
        }
    }

    /// Implicit VR: the dictionary's VR for a tag (None where it has none).
    fn dictionary_vr(&self, group: u16, elem: u16) -> Option<[u8; 2]> {
        use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry};
        dicom_dictionary_std::StandardDataDictionary
            .by_tag(dicom_core::Tag(group, elem))
            .map(|e| e.vr().relaxed().to_bytes())
    }
}

/// The size of one value of a binary VR (1 for text and bytes): a value's length must be a
/// whole number of them.
fn value_unit(vr: Option<[u8; 2]>) -> u32 {
    match vr.as_ref().map(|v| &v[..]) {
        Some(b"FD" | b"OD" | b"SV" | b"UV" | b"OV") => 8,
        Some(b"FL" | b"OF" | b"OL" | b"SL" | b"UL" | b"AT") => 4,
        Some(b"US" | b"SS" | b"OW") => 2,
        _ => 1,
    }
}

/// Explicit VR: whether the length takes 4 bytes (after 2 reserved). The parser reads an
/// unknown VR as one of these, so the walk does too.
fn long_length(vr: [u8; 2]) -> bool {
    !matches!(
        &vr,
        b"AE"
            | b"AS"
            | b"AT"
            | b"CS"
            | b"DA"
            | b"DS"
            | b"DT"
            | b"FL"
            | b"FD"
            | b"IS"
            | b"LO"
            | b"LT"
            | b"PN"
            | b"SH"
            | b"SL"
            | b"SS"
            | b"ST"
            | b"TM"
            | b"UI"
            | b"UL"
            | b"US"
    )
}

/// Checks `path` (see the module doc); Ok where the lengths fit, whatever else is wrong (the
/// parser reports that), with where its native pixel data lies if it has any.
pub fn check(path: &Path) -> Result<Option<Pixels>> {
    let file = crate::files::open(path).map_err(io(path))?;
    let size = file.size().map_err(io(path))?;
    let mut r = BufReader::new(file);
    let mut pre = [0u8; 132];
    let start = if r.read_exact(&mut pre).is_ok() && &pre[128..132] == b"DICM" {
        132
    } else {
        0
    };
    r.seek(SeekFrom::Start(start)).map_err(io(path))?;
    // The file meta group: explicit VR little endian, group 2, its transfer syntax inside.
    let mut syntax = String::new();
    // As dicom-object reads it: after a group length (0002,0000), elements of any group until
    // that many bytes are read; without one, the group-2 elements.
    let mut meta_end: Option<u64> = None;
    loop {
        let mut h = [0u8; 8];
        let at = r.stream_position().map_err(io(path))?;
        let inside = meta_end.is_some_and(|e| at < e);
        if meta_end.is_some() && !inside {
            break;
        }
        if r.read_exact(&mut h).is_err() || (!inside && u16::from_le_bytes([h[0], h[1]]) != 2) {
            r.seek(SeekFrom::Start(at)).map_err(io(path))?;
            break;
        }
        let elem = u16::from_le_bytes([h[2], h[3]]);
        let len = if long_length([h[4], h[5]]) {
            let mut l = [0u8; 4];
            if r.read_exact(&mut l).is_err() {
                break;
            }
            u32::from_le_bytes(l)
        } else {
            u16::from_le_bytes([h[6], h[7]]) as u32
        };
        let here = r.stream_position().map_err(io(path))?;
        if len == UNDEFINED || here + len as u64 > size {
            return Err(bad(path, "a DICOM file meta element runs past the file"));
        }
        let group = u16::from_le_bytes([h[0], h[1]]);
        if (group, elem) == (2, 0) && len == 4 && meta_end.is_none() && at == start {
            let mut v = [0u8; 4];
            r.read_exact(&mut v).map_err(io(path))?;
            meta_end = Some(here + 4 + u32::from_le_bytes(v) as u64);
        } else if (group, elem) == (2, 0x0010) && len <= 64 {
            let mut v = vec![0u8; len as usize];
            r.read_exact(&mut v).map_err(io(path))?;
            syntax = String::from_utf8_lossy(&v)
                .trim_end_matches(['\0', ' '])
                .to_string();
        } else {
            r.seek(SeekFrom::Current(len as i64)).map_err(io(path))?;
        }
    }
    let explicit = syntax != "1.2.840.10008.1.2";
    let little = syntax != "1.2.840.10008.1.2.2";
    if syntax == "1.2.840.10008.1.2.1.99" {
        // Deflated: the data set is a raw deflate stream; walk it inflated, up to what a
        // volume may hold (a deflate bomb stops there, as in the other readers).
        let deflated_at = r.stream_position().map_err(io(path))?;
        let limit = MAX_DATA_BYTES.min(size.saturating_mul(1100) + (1 << 20));
        let mut data = Vec::new();
        flate2::read::DeflateDecoder::new(r)
            .take(limit)
            .read_to_end(&mut data)
            .map_err(|e| bad(path, format!("its deflated data set: {e}")))?;
        if data.len() as u64 == limit {
            return Err(bad(path, "its deflated data set expands past the limit"));
        }
        let end = data.len() as u64;
        let mut w = Walk {
            r: Cursor::new(data),
            path,
            explicit,
            little,
            size: end,
            pixels: None,
        };
        w.elements(end, 0, false)?;
        return Ok(w.pixels.map(|p| Pixels {
            deflated_at: Some(deflated_at),
            ..p
        }));
    }
    let mut w = Walk {
        r,
        path,
        explicit,
        little,
        size,
        pixels: None,
    };
    w.elements(size, 0, false)?;
    Ok(w.pixels)
}
