//! DICOM series: a folder, or any one file of a series (its folder is read). One series per
//! volume: where a folder holds several, the largest, with a note (`--series UID` picks).
//! Slices are ordered by their position along the slice normal (ImagePositionPatient against
//! ImageOrientationPatient), not by file name or instance number; the spacing comes from
//! PixelSpacing and the positions, with an error where slices are missing, repeated or unevenly
//! spaced. Values are the modality's (RescaleSlope and RescaleIntercept per slice, signed or
//! unsigned); a CT's are Hounsfield units. Multi-frame files are a series in themselves, their
//! frames placed by their functional groups or, in an RT Dose grid, by GridFrameOffsetVector
//! (scaled by DoseGridScaling, in Gy where DoseUnits says so).
//!
//! Uncompressed pixel data (Pixel Data of 8, 16 or 32 bits allocated, Float and Double Float
//! Pixel Data) is plain bytes, read where the file holds them through the shared data path,
//! only BitsStored of each value kept as DICOM readers do. Compressed pixel data is decoded by
//! dicom-pixeldata with its pure-Rust codecs (deflate, RLE, JPEG baseline, extended and
//! lossless, JPEG 2000), JPEG-LS by pure_jpegls (dicom-pixeldata has it only through C CharLS);
//! other syntaxes (HTJ2K, JPEG XL, video) get one error naming them.
//!
//! The pieces: the element lengths walked before any parser reads a file (`lengths`); a file's
//! header read into a [`Slice`] (`header`), through the attribute reads it shares with the
//! decoders (`attributes`); the folder's series listed and chosen (`series`); the planes placed
//! along the slice normal and their spacing measured (`order`); the pixel data read as plain
//! bytes or decoded frame by frame (`planes`, through the codecs of `codec`). Here: what a file
//! says, and [`load`], which puts them together.

mod attributes;
mod codec;
mod header;
mod lengths;
mod order;
mod planes;
mod series;

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicU64;

use crate::error::Result;
use crate::volume::formats::decode::{read_volume, Data, Header};
use crate::volume::formats::options::LoadOptions;
use crate::volume::{Modality, Volume, VoxelType};
use lengths::Pixels;
use order::{axes_of, place};
use planes::{codec_planes, native_planes};
use series::{check_sizes, choose_series, read_headers, series_meta};

/// Transfer syntaxes by UID, for messages and `mspp info`.
pub fn syntax_name(uid: &str) -> String {
    let uid = uid.trim_end_matches('\0').trim();
    match uid {
        "1.2.840.10008.1.2" => "implicit VR little endian (uncompressed)".into(),
        "1.2.840.10008.1.2.1" => "explicit VR little endian (uncompressed)".into(),
        "1.2.840.10008.1.2.1.99" => "deflated explicit VR little endian".into(),
        "1.2.840.10008.1.2.2" => "explicit VR big endian (uncompressed)".into(),
        "1.2.840.10008.1.2.4.50" => "JPEG baseline".into(),
        "1.2.840.10008.1.2.4.51" => "JPEG extended".into(),
        "1.2.840.10008.1.2.4.57" => "JPEG lossless".into(),
        "1.2.840.10008.1.2.4.70" => "JPEG lossless, first-order prediction".into(),
        "1.2.840.10008.1.2.4.80" => "JPEG-LS lossless".into(),
        "1.2.840.10008.1.2.4.81" => "JPEG-LS near-lossless".into(),
        "1.2.840.10008.1.2.4.90" => "JPEG 2000 lossless".into(),
        "1.2.840.10008.1.2.4.91" => "JPEG 2000".into(),
        "1.2.840.10008.1.2.4.201" => "HTJ2K lossless".into(),
        "1.2.840.10008.1.2.4.202" => "HTJ2K lossless RPCL".into(),
        "1.2.840.10008.1.2.4.203" => "HTJ2K".into(),
        "1.2.840.10008.1.2.4.110" => "JPEG XL lossless".into(),
        "1.2.840.10008.1.2.4.111" => "JPEG XL JPEG recompression".into(),
        "1.2.840.10008.1.2.4.112" => "JPEG XL".into(),
        "1.2.840.10008.1.2.5" => "RLE lossless".into(),
        u => format!("transfer syntax {u}"),
    }
}

/// What one file says of its place in a series and of its pixels.
struct Slice {
    path: PathBuf,
    series: String,
    rows: u32,
    cols: u32,
    frames: u32,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 6]>,
    pixel_spacing: Option<[f64; 2]>,
    between: Option<f64>,
    thickness: Option<f64>,
    modality: String,
    syntax: String,
    bits: u16,
    signed: bool,
    description: String,
    instance: i64,
    rescale: (f64, f64),
    /// A multi-frame file's per-frame positions (its functional groups, or an RT Dose grid's
    /// offsets), one per frame.
    frame_positions: Vec<Option<[f64; 3]>>,
    /// A multi-frame file's per-frame rescales, one per frame, where its functional groups
    /// give them.
    frame_rescales: Vec<(f64, f64)>,
    /// What the values measure where the file says (an RT Dose grid's "Gy").
    units: String,
    /// FrameOfReferenceUID: what its patient coordinates are relative to (empty where absent).
    frame_of_reference: String,
    /// How its pixel data can be read as plain bytes; None where a codec must decode it.
    native: Option<Native>,
}

/// Uncompressed pixel data: where it lies and how its values are stored.
#[derive(Clone, Copy, Debug)]
struct Native {
    pixels: Pixels,
    dtype: VoxelType,
    /// BitsStored, where below the values' width (16 or 32 bits allocated).
    bits: Option<u32>,
    big_endian: bool,
}

pub fn load(path: &Path, opts: &LoadOptions, progress: Option<&AtomicU64>) -> Result<Volume> {
    let (folder, chosen, mut slices) = read_headers(path)?;
    let (series, others) = choose_series(&slices, &folder, chosen.as_deref(), opts)?;
    slices.retain(|s| s.series == series);
    check_sizes(&slices, &folder)?;
    let mut meta = series_meta(&slices, &series, others, opts);
    let first = &slices[0];
    let modality = match first.modality.as_str() {
        "CT" => Modality::Ct,
        "MR" => Modality::Mri,
        _ => Modality::Unknown,
    };
    let [dx, dy] = first.pixel_spacing.unwrap_or_else(|| {
        meta.notes.push("no PixelSpacing: 1 mm used".into());
        [1.0, 1.0]
    });
    let (r, c, n) = axes_of(first.orientation);
    let (planes, sz) = place(&slices, &folder, n, &mut meta)?;
    if first.orientation.is_some() {
        meta.directions = Some([r, c, n]);
    }
    let per_slice = slices.iter().any(|s| s.rescale != first.rescale);
    if per_slice {
        let span = |f: fn(&Slice) -> f64| {
            let (lo, hi) = slices
                .iter()
                .map(f)
                .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
            // + 0.0: no minus zero.
            format!("{}..{}", lo + 0.0, hi + 0.0)
        };
        meta.notes.push(format!(
            "each slice has its own rescale (slopes {}, intercepts {})",
            span(|s| s.rescale.0),
            span(|s| s.rescale.1)
        ));
    }
    let native = native_planes(&slices, &planes)?;
    let kind = native.as_ref().and(first.native);
    let h = Header {
        name: if first.description.is_empty() {
            folder
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_else(|| "dicom".into())
        } else {
            first.description.clone()
        },
        // PixelSpacing is (row spacing, column spacing): y then x.
        dims: [first.cols, first.rows, planes.len() as u32],
        spacing: [dy, dx, sz],
        // Modality values: no 8-bit scale of their own.
        dtype: VoxelType::F32,
        big_endian: kind.is_some_and(|k| k.big_endian),
        // Each plane is rescaled by its own; this is for `mspp info`.
        rescale: if per_slice { (1.0, 0.0) } else { first.rescale },
        bits: kind.and_then(|k| k.bits),
        modality,
        meta,
    };
    let data = match native {
        Some(planes) => Data::Planes(planes),
        None => Data::Codec(codec_planes(&slices, planes, progress)),
    };
    let mut v = read_volume(&folder, h, data, opts, progress)?;
    if per_slice {
        // No one rescale maps the physical range back to the stored one.
        v.meta.stored_range = None;
    }
    Ok(v)
}
