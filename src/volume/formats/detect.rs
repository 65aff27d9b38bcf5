//! Telling a volume file's format ([`detect`]: by its first bytes, then by its name), the names
//! the viewer's browser lists ([`EXTENSIONS`]), and what a file's name says of its volume: the
//! name it is shown under and the modality it suggests.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::volume::Modality;

/// The formats [`crate::volume::formats::open`] reads.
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

/// Whether a file name ends like a volume file [`crate::volume::formats::open`] reads.
pub fn looks_like_volume(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    EXTENSIONS.iter().any(|e| name.ends_with(e))
}

/// Keys a MetaImage header may start with.
const METAIMAGE_KEYS: &[&str] = &[
    "ObjectType",
    "NDims",
    "DimSize",
    "ElementType",
    "ElementDataFile",
];

/// Whether the first bytes of a file read like a MetaImage header (its first line a known
/// `Key = Value`).
pub fn looks_like_metaimage(head: &[u8]) -> bool {
    let text = String::from_utf8_lossy(head);
    let first = text.lines().next().unwrap_or("").trim_start();
    METAIMAGE_KEYS
        .iter()
        .any(|k| first.starts_with(k) && first[k.len()..].trim_start().starts_with('='))
}

/// Which reader a path needs: a folder is a DICOM series; a file is told by its first bytes
/// (NRRD's magic, DICOM's preamble, TIFF's byte order mark, NIfTI's header size, a MetaImage
/// key), then by its name; anything else is headerless raw.
pub fn detect(path: &Path) -> Result<Format> {
    if crate::files::is_dir(path) {
        return Ok(Format::Dicom);
    }
    let mut head = Vec::with_capacity(1024);
    crate::files::open(path)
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
    if looks_like_metaimage(&head) || ends(".mhd") || ends(".mha") {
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

/// A file's volume name (its stem) and the modality that name suggests: one rule for the
/// header readers whose files say nothing of their modality (DICOM says it itself).
pub(crate) fn named(path: &Path) -> (String, Modality) {
    let name = stem(path);
    let modality = modality_from_name(&name);
    (name, modality)
}

/// A file that says nothing of what it measures has its name: `ct` or `cranium` as a word of
/// it means CT, `mr`, `mri`, `t1`, `t2` or `brain` MRI.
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
