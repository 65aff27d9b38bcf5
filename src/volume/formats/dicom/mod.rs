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

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, InMemDicomObject, OpenFileOptions};
use dicom_pixeldata::{ConvertOptions, ModalityLutOption, PixelDecoder};

use super::decode::{read_volume, Data, Header, Plane, PlaneDecoder};
use super::dicom_lengths::{self, Pixels};
use super::options::LoadOptions;
use super::stream::{bad, io, Encoding, Layout, Offset, MAX_DATA_BYTES};
use crate::error::Result;
use crate::volume::{Meta, Modality, Volume, VoxelType, MAX_VOXELS};

/// Files of a folder past this many are not looked at (a folder of a whole archive).
const MAX_FILES: usize = 20_000;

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

/// The syntaxes whose pixel data is native: plain values, possibly in a deflated data set.
const UNCOMPRESSED: [&str; 4] = [
    "1.2.840.10008.1.2",
    "1.2.840.10008.1.2.1",
    "1.2.840.10008.1.2.2",
    "1.2.840.10008.1.2.1.99",
];

/// How a file's pixel data is read as plain bytes, where it can be: an uncompressed syntax, one
/// greyscale sample a pixel (MONOCHROME1 or 2: no palette or colour to apply), and Pixel Data
/// of 8, 16 or 32 bits with its BitsStored, HighBit and PixelRepresentation (what
/// dicom-pixeldata requires of it too), or Float or Double Float Pixel Data. Anything else is
/// left to dicom-pixeldata, which says what is wrong.
fn native(obj: &InMemDicomObject, syntax: &str, pixels: Option<Pixels>) -> Option<Native> {
    let pixels = pixels?;
    let monochrome = matches!(
        text(obj, tags::PHOTOMETRIC_INTERPRETATION).as_str(),
        "MONOCHROME1" | "MONOCHROME2"
    );
    if !UNCOMPRESSED.contains(&syntax)
        || int(obj, tags::SAMPLES_PER_PIXEL) != Some(1)
        || !monochrome
    {
        return None;
    }
    let allocated = int(obj, tags::BITS_ALLOCATED)?;
    let (dtype, bits) = match pixels.element {
        0x0008 => (VoxelType::F32, None),
        0x0009 => (VoxelType::F64, None),
        _ => {
            let stored = int(obj, tags::BITS_STORED)?;
            int(obj, tags::HIGH_BIT)?;
            let signed = match int(obj, tags::PIXEL_REPRESENTATION)? {
                0 => false,
                1 => true,
                _ => return None,
            };
            let dtype = match (allocated, signed) {
                (8, false) => VoxelType::U8,
                (8, true) => VoxelType::I8,
                (16, false) => VoxelType::U16,
                (16, true) => VoxelType::I16,
                (32, false) => VoxelType::U32,
                (32, true) => VoxelType::I32,
                _ => return None,
            };
            // dicom-pixeldata keeps BitsStored of 16-bit values and all 8 of 8-bit ones.
            let bits = (allocated > 8 && (1..allocated).contains(&stored)).then_some(stored as u32);
            (dtype, bits)
        }
    };
    Some(Native {
        pixels,
        dtype,
        bits,
        big_endian: syntax == "1.2.840.10008.1.2.2",
    })
}

/// The slice normal of an orientation (rows, columns, and their cross product at unit length:
/// the direction cosines are decimal strings, not exactly orthonormal); axial where none.
fn axes_of(orientation: Option<[f64; 6]>) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let o = orientation.unwrap_or([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let (r, c) = ([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
    let n = cross(r, c);
    let len = dot(n, n).sqrt();
    let n = if len > 0.0 {
        n.map(|v| v / len)
    } else {
        [0.0, 0.0, 1.0]
    };
    (r, c, n)
}

/// A multi-frame file's frame positions: its per-frame functional groups' where it has one a
/// frame, else an RT Dose grid's GridFrameOffsetVector from its ImagePositionPatient along the
/// normal (DICOM PS3.3 C.8.8.3.2: offsets relative to the first frame where the first is 0,
/// else to the patient origin along the normal); none otherwise.
fn frame_positions(
    obj: &InMemDicomObject,
    per_frame: &[&InMemDicomObject],
    frames: u32,
    position: Option<[f64; 3]>,
    orientation: Option<[f64; 6]>,
) -> Vec<Option<[f64; 3]>> {
    let three = |v: Vec<f64>| (v.len() >= 3).then(|| [v[0], v[1], v[2]]);
    if frames <= 1 {
        return Vec::new();
    }
    if per_frame.len() == frames as usize {
        return per_frame
            .iter()
            .map(|f| {
                item(f, tags::PLANE_POSITION_SEQUENCE)
                    .and_then(|p| floats(p, tags::IMAGE_POSITION_PATIENT).and_then(three))
            })
            .collect();
    }
    let offsets =
        floats(obj, tags::GRID_FRAME_OFFSET_VECTOR).filter(|o| o.len() == frames as usize);
    let (Some(offsets), Some(p)) = (offsets, position) else {
        return Vec::new();
    };
    let (_, _, n) = axes_of(orientation);
    let base = if offsets[0] == 0.0 { 0.0 } else { dot(p, n) };
    offsets
        .iter()
        .map(|o| Some(std::array::from_fn(|i| p[i] + (o - base) * n[i])))
        .collect()
}

/// An RT Dose grid's DoseGridScaling (stored values to dose) applied to a rescale.
fn dose_scaled(obj: &InMemDicomObject, (slope, intercept): (f64, f64)) -> (f64, f64) {
    match floats(obj, tags::DOSE_GRID_SCALING)
        .and_then(|v| v.first().copied())
        .filter(|g| g.is_finite() && *g != 0.0)
    {
        Some(g) => (slope * g, intercept * g),
        None => (slope, intercept),
    }
}

/// Reads a file's header (up to its pixel data); an error where it is not a DICOM image.
fn header(path: &Path) -> Result<Slice> {
    let pixels = dicom_lengths::check(path)?;
    let obj = super::guard::catch(path, || {
        read_object(path, OpenFileOptions::new().read_until(tags::PIXEL_DATA))
    })?;
    let no_image = || bad(path, "not a DICOM file with an image (no rows and columns)");
    let rows = int(&obj, tags::ROWS).ok_or_else(no_image)? as u32;
    let cols = int(&obj, tags::COLUMNS).ok_or_else(no_image)? as u32;
    let three = |v: Vec<f64>| (v.len() >= 3).then(|| [v[0], v[1], v[2]]);
    let frames = int(&obj, tags::NUMBER_OF_FRAMES).unwrap_or(1).max(1) as u32;
    let per_frame: Vec<&InMemDicomObject> = obj
        .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items())
        .map(|items| items.iter().collect())
        .unwrap_or_default();
    let first_frame = per_frame.first().copied();
    let position = floats(&obj, tags::IMAGE_POSITION_PATIENT).and_then(three);
    let orientation = grouped(&obj, first_frame, tags::PLANE_ORIENTATION_SEQUENCE, |o| {
        floats(o, tags::IMAGE_ORIENTATION_PATIENT)
            .filter(|v| v.len() >= 6)
            .map(|v| [v[0], v[1], v[2], v[3], v[4], v[5]])
    });
    let measures = |get: &dyn Fn(&InMemDicomObject) -> Option<f64>| {
        grouped(&obj, first_frame, tags::PIXEL_MEASURES_SEQUENCE, get)
    };
    let syntax = obj
        .meta()
        .transfer_syntax()
        .trim_end_matches('\0')
        .to_string();
    Ok(Slice {
        path: path.to_path_buf(),
        series: text(&obj, tags::SERIES_INSTANCE_UID),
        rows,
        cols,
        frames,
        position,
        orientation,
        pixel_spacing: grouped(&obj, first_frame, tags::PIXEL_MEASURES_SEQUENCE, |o| {
            floats(o, tags::PIXEL_SPACING)
                .filter(|v| v.len() >= 2)
                .map(|v| [v[0], v[1]])
        }),
        between: measures(&|o| {
            floats(o, tags::SPACING_BETWEEN_SLICES).and_then(|v| v.first().copied())
        }),
        thickness: measures(&|o| floats(o, tags::SLICE_THICKNESS).and_then(|v| v.first().copied())),
        frame_positions: frame_positions(&obj, &per_frame, frames, position, orientation),
        frame_rescales: per_frame
            .iter()
            .map(|f| dose_scaled(&obj, rescale_of(&obj, Some(f))))
            .collect(),
        modality: text(&obj, tags::MODALITY),
        bits: int(&obj, tags::BITS_ALLOCATED).unwrap_or(16) as u16,
        signed: int(&obj, tags::PIXEL_REPRESENTATION).unwrap_or(0) == 1,
        description: text(&obj, tags::SERIES_DESCRIPTION),
        instance: int(&obj, tags::INSTANCE_NUMBER).unwrap_or(0),
        rescale: dose_scaled(&obj, rescale_of(&obj, first_frame)),
        units: match text(&obj, tags::DOSE_UNITS).as_str() {
            "GY" => "Gy".into(),
            _ => String::new(),
        },
        native: native(&obj, &syntax, pixels),
        syntax,
    })
}

/// The first item of a sequence.
fn item(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<&InMemDicomObject> {
    obj.element_opt(tag).ok().flatten()?.items()?.first()
}

/// An attribute at the top level, else where an enhanced multi-frame file keeps it: in a
/// functional group (`group`, within the shared functional groups, or the frame's own).
fn grouped<T>(
    obj: &InMemDicomObject,
    frame: Option<&InMemDicomObject>,
    group: dicom_object::Tag,
    get: impl Fn(&InMemDicomObject) -> Option<T>,
) -> Option<T> {
    get(obj)
        .or_else(|| frame.and_then(|f| item(f, group)).and_then(&get))
        .or_else(|| {
            item(obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE)
                .and_then(|s| item(s, group))
                .and_then(&get)
        })
}

fn floats(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

fn text(obj: &InMemDicomObject, tag: dicom_object::Tag) -> String {
    obj.element_opt(tag)
        .ok()
        .flatten()
        .and_then(|e| {
            e.to_str()
                .ok()
                .map(|s| s.trim().trim_end_matches('\0').to_string())
        })
        .unwrap_or_default()
}

fn int(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A frame's modality values (the slice's own rescale applied by dicom-pixeldata).
fn frame_values(path: &Path, obj: &DefaultDicomObject, frame: u32) -> Result<Vec<f32>> {
    super::guard::catch(path, || decode_frame(path, obj, frame))
}

fn decode_frame(path: &Path, obj: &DefaultDicomObject, frame: u32) -> Result<Vec<f32>> {
    let uid = obj.meta().transfer_syntax().trim_end_matches('\0');
    let syntax = syntax_name(uid);
    if JPEG_LS.contains(&uid) {
        return jpegls_frame(path, obj, frame, &syntax);
    }
    let decoded = obj.decode_pixel_data_frame(frame).map_err(|e| {
        let e = e.to_string();
        if e.contains("Unsupported TransferSyntax") {
            bad(
                path,
                format!(
                    "its transfer syntax, {syntax}, has no decoder here (none in pure Rust): \
                     convert the series first, e.g. gdcmconv --raw"
                ),
            )
        } else {
            bad(
                path,
                format!("cannot decode its pixel data ({syntax}): {e}"),
            )
        }
    })?;
    if decoded.samples_per_pixel() != 1 {
        return Err(bad(
            path,
            format!(
                "{} samples a pixel (colour): a volume needs one",
                decoded.samples_per_pixel()
            ),
        ));
    }
    let opts = ConvertOptions::new().with_modality_lut(ModalityLutOption::Default);
    decoded
        .to_vec_frame_with_options::<f32>(0, &opts)
        .map_err(|e| {
            bad(
                path,
                format!("cannot convert its pixel data ({syntax}): {e}"),
            )
        })
}

/// The image size a JPEG (SOFn, JPEG-LS's SOF55 included) or JPEG 2000 (SIZ) codestream
/// declares, and its component count; None where `data` starts as neither.
fn codestream_size(data: &[u8]) -> Option<(u32, u32, u32)> {
    let be16 = |i: usize| {
        data.get(i..i + 2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]) as u32)
    };
    let be32 = |i: usize| {
        data.get(i..i + 4)
            .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    };
    if data.starts_with(&[0xFF, 0x4F, 0xFF, 0x51]) {
        // JPEG 2000: SOC, then SIZ (Lsiz Rsiz Xsiz Ysiz XOsiz YOsiz ... Csiz).
        let (x, y, xo, yo) = (be32(8)?, be32(12)?, be32(16)?, be32(20)?);
        return Some((x.saturating_sub(xo), y.saturating_sub(yo), be16(40)?));
    }
    if !data.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    // JPEG: markers after SOI up to the frame header.
    let mut i = 2;
    while i + 4 <= data.len() {
        if data[i] != 0xFF {
            return None;
        }
        let m = data[i + 1];
        if m == 0xFF {
            i += 1;
            continue;
        }
        let len = be16(i + 2)? as usize;
        let sof = matches!(m, 0xC0..=0xCF if m != 0xC4 && m != 0xC8 && m != 0xCC) || m == 0xF7;
        if sof {
            // Lf P Y X Nf
            return Some((be16(i + 7)?, be16(i + 5)?, *data.get(i + 9)? as u32));
        }
        i += 2 + len;
    }
    None
}

/// Every fragment that starts a JPEG or JPEG 2000 codestream must declare the image the
/// header says: the decoders allocate for the size the codestream declares (a fuzzed J2K
/// fragment of a 11x9 image made openjp2 take 9 GB and 30 s).
fn check_codestreams(path: &Path, obj: &DefaultDicomObject, syntax: &str) -> Result<()> {
    let Ok(pixel) = obj.element(tags::PIXEL_DATA) else {
        return Ok(());
    };
    let Some(fragments) = pixel.value().fragments() else {
        return Ok(());
    };
    let rows = int(obj, tags::ROWS).unwrap_or(0) as u32;
    let cols = int(obj, tags::COLUMNS).unwrap_or(0) as u32;
    for f in fragments {
        if let Some((w, h, c)) = codestream_size(f) {
            if (w, h) != (cols, rows) || c == 0 || c > 4 {
                return Err(bad(
                    path,
                    format!(
                        "its {syntax} data declares a {w}x{h} image of {c} components in a \
                         {cols}x{rows} series"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// JPEG-LS lossless and near-lossless: dicom-pixeldata decodes them only through C CharLS.
const JPEG_LS: [&str; 2] = ["1.2.840.10008.1.2.4.80", "1.2.840.10008.1.2.4.81"];

/// A file's (or an enhanced file's frame's) RescaleSlope and RescaleIntercept: a slope of 0 or
/// NaN means none.
fn rescale_of(obj: &InMemDicomObject, frame: Option<&InMemDicomObject>) -> (f64, f64) {
    let get = |tag| {
        grouped(obj, frame, tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE, |o| {
            floats(o, tag).and_then(|v| v.first().copied())
        })
    };
    (
        get(tags::RESCALE_SLOPE)
            .filter(|v| v.is_finite() && *v != 0.0)
            .unwrap_or(1.0),
        get(tags::RESCALE_INTERCEPT)
            .filter(|v| v.is_finite())
            .unwrap_or(0.0),
    )
}

/// A JPEG-LS frame through pure_jpegls: one fragment a frame (or all fragments for a single
/// frame), stored values sign-extended from BitsStored where signed, then the rescale.
fn jpegls_frame(
    path: &Path,
    obj: &DefaultDicomObject,
    frame: u32,
    syntax: &str,
) -> Result<Vec<f32>> {
    let fail = |e: &dyn std::fmt::Display| {
        bad(
            path,
            format!("cannot decode its pixel data ({syntax}): {e}"),
        )
    };
    let rows = int(obj, tags::ROWS).unwrap_or(0) as u32;
    let cols = int(obj, tags::COLUMNS).unwrap_or(0) as u32;
    if int(obj, tags::SAMPLES_PER_PIXEL).unwrap_or(1) != 1 {
        return Err(fail(
            &"more than one sample a pixel (colour): a volume needs one",
        ));
    }
    let stored = int(obj, tags::BITS_STORED).unwrap_or(16).clamp(1, 16) as u32;
    let signed = int(obj, tags::PIXEL_REPRESENTATION).unwrap_or(0) == 1;
    let frames = int(obj, tags::NUMBER_OF_FRAMES).unwrap_or(1).max(1) as usize;
    let pixel = obj.element(tags::PIXEL_DATA).map_err(|e| fail(&e))?;
    let fragments = pixel
        .value()
        .fragments()
        .ok_or_else(|| fail(&"its pixel data is not encapsulated"))?;
    let data: Vec<u8> = if frames == 1 {
        fragments.iter().flatten().copied().collect()
    } else if fragments.len() == frames {
        fragments[frame as usize].clone()
    } else {
        return Err(fail(&format!(
            "{} fragments for {frames} frames",
            fragments.len()
        )));
    };
    let (values, w, h) = jpegls::decode(&data, cols, rows).map_err(|e| fail(&e))?;
    if (w, h) != (cols, rows) || values.len() != rows as usize * cols as usize {
        return Err(fail(&format!("a {w}x{h} frame in a {cols}x{rows} image")));
    }
    let per_frame = obj
        .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items())
        .and_then(|items| items.get(frame as usize));
    let (slope, intercept) = rescale_of(obj, per_frame);
    let mask = ((1u64 << stored) - 1) as u32;
    let shift = 32 - stored;
    Ok(values
        .iter()
        .map(|&v| {
            let v = v as u32 & mask;
            let v = if signed {
                ((v << shift) as i32 >> shift) as f64
            } else {
                v as f64
            };
            (slope * v + intercept) as f32
        })
        .collect())
}

/// A DICOM file read as `opts` say: by its path on disk, through its bytes where it is held in
/// memory (the preamble then found by looking, as a file on disk has it).
fn read_object(path: &Path, opts: OpenFileOptions) -> Result<DefaultDicomObject> {
    let cannot = |e: dicom_object::ReadError| bad(path, format!("cannot read DICOM: {e}"));
    let f = crate::files::open(path).map_err(io(path))?;
    if f.in_memory() {
        return opts
            .read_preamble(dicom_object::file::ReadPreamble::Auto)
            .from_reader(std::io::BufReader::new(f))
            .map_err(cannot);
    }
    opts.open_file(path).map_err(cannot)
}

/// Opens a file whole (for a codec), its codestreams checked before any frame is decoded.
fn open(p: &Path) -> Result<DefaultDicomObject> {
    let obj = super::guard::catch(p, || read_object(p, OpenFileOptions::new()))?;
    let syntax = syntax_name(obj.meta().transfer_syntax());
    // The JPEG 2000 decoder (openjp2, translated from C) reads out of bounds on wasm32 (the
    // page traps on the series in tests/fixtures/formats/dcm_ct_j2k): refused there, not run.
    if cfg!(target_arch = "wasm32") && syntax.starts_with("JPEG 2000") {
        return Err(bad(
            p,
            format!("{syntax} is not decoded in the web build (its decoder fails there); the desktop viewer opens it"),
        ));
    }
    check_codestreams(p, &obj, &syntax)?;
    Ok(obj)
}

/// The headers of the series' folder (at most [`MAX_FILES`] files, the DICOM images among
/// them) and the folder; a chosen file that is no DICOM image is an error naming why.
fn read_headers(path: &Path) -> Result<(PathBuf, Option<PathBuf>, Vec<Slice>)> {
    let (folder, chosen) = if crate::files::is_dir(path) {
        (path.to_path_buf(), None)
    } else {
        (
            path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            Some(path.to_path_buf()),
        )
    };
    let mut files: Vec<PathBuf> = crate::files::list(&folder).map_err(io(&folder))?;
    files.truncate(MAX_FILES);
    files.sort();
    let slices: Vec<Slice> = files.iter().filter_map(|f| header(f).ok()).collect();
    if let Some(f) = &chosen {
        if !slices.iter().any(|s| &s.path == f) {
            return Err(header(f)
                .err()
                .unwrap_or_else(|| bad(f, "not a DICOM image")));
        }
    }
    if slices.is_empty() {
        return Err(bad(&folder, "no DICOM images in this folder"));
    }
    Ok((folder, chosen, slices))
}

/// The series to show: the one asked for, the chosen file's, or the largest (by frames); and
/// how many others the folder holds.
fn choose_series(
    slices: &[Slice],
    folder: &Path,
    chosen: Option<&Path>,
    opts: &LoadOptions,
) -> Result<(String, usize)> {
    let mut by_series: BTreeMap<String, usize> = BTreeMap::new();
    for s in slices {
        *by_series.entry(s.series.clone()).or_default() += s.frames as usize;
    }
    let others = by_series.len().saturating_sub(1);
    if let Some(uid) = &opts.series {
        if !by_series.contains_key(uid) {
            return Err(bad(
                folder,
                format!(
                    "no series {uid} here (series: {})",
                    by_series.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        return Ok((uid.clone(), others));
    }
    let series = match chosen.and_then(|f| slices.iter().find(|s| s.path == f)) {
        Some(s) => s.series.clone(),
        None => by_series
            .iter()
            .max_by_key(|(uid, n)| (**n, std::cmp::Reverse((*uid).clone())))
            .map(|(uid, _)| uid.clone())
            .unwrap_or_default(),
    };
    Ok((series, others))
}

/// What decoding will allocate, before it does: within a volume's limits, and within what the
/// files' bytes can expand to (a 1 kB file declaring 65535x65535 frames is hostile); and one
/// slice size in the series.
fn check_sizes(slices: &[Slice], folder: &Path) -> Result<()> {
    let mut voxels_total = 0u64;
    for s in slices {
        let size = crate::files::len(&s.path).map_err(io(&s.path))?;
        let pixels = (s.rows as u64 * s.cols as u64).saturating_mul(s.frames as u64);
        let bytes = pixels.saturating_mul((s.bits as u64).div_ceil(8).max(1));
        if bytes > (64u64 << 20).max(size.saturating_mul(4096)) {
            return Err(bad(
                &s.path,
                format!(
                    "declares {}x{}x{} pixels of {} bits in a file of {size} bytes",
                    s.cols, s.rows, s.frames, s.bits
                ),
            ));
        }
        voxels_total = voxels_total.saturating_add(pixels);
    }
    if voxels_total > MAX_VOXELS || voxels_total * 4 > MAX_DATA_BYTES {
        return Err(bad(
            folder,
            format!("the series' {voxels_total} voxels pass the limit of {MAX_VOXELS}"),
        ));
    }
    let (rows, cols) = (slices[0].rows, slices[0].cols);
    if let Some(s) = slices.iter().find(|s| (s.rows, s.cols) != (rows, cols)) {
        return Err(bad(
            &s.path,
            format!("a {}x{} slice in a series of {cols}x{rows}", s.cols, s.rows),
        ));
    }
    Ok(())
}

/// The series' facts for `mspp info`: its syntax, stored type, units, the other series.
fn series_meta(slices: &[Slice], series: &str, others: usize, opts: &LoadOptions) -> Meta {
    let first = &slices[0];
    let stored = match first.native.map(|n| n.dtype) {
        Some(t @ (VoxelType::F32 | VoxelType::F64)) => t.name().to_string(),
        _ => format!("{}int{}", if first.signed { "" } else { "u" }, first.bits),
    };
    let mut meta = Meta {
        format: "DICOM".into(),
        compression: syntax_name(&first.syntax),
        series: Some(series.to_string()),
        other_series: others,
        stored,
        space: "LPS (patient)".into(),
        units: first.units.clone(),
        hounsfield: first.modality == "CT",
        ..Meta::default()
    };
    if others > 0 && opts.series.is_none() {
        meta.notes.push(format!(
            "the folder holds {} series; showing {series} ({} images{}); choose with --series UID",
            others + 1,
            slices.len(),
            if first.description.is_empty() {
                String::new()
            } else {
                format!(", \"{}\"", first.description)
            }
        ));
    }
    meta
}

/// The series' planes in z order, each a file and a frame of it, and their spacing; the first
/// plane's position into `meta`. A multi-frame file's frames are placed by their positions
/// where it gives them all, else kept in stored order at the spacing its header gives.
fn place(
    slices: &[Slice],
    folder: &Path,
    n: [f64; 3],
    meta: &mut Meta,
) -> Result<(Vec<(usize, u32)>, f64)> {
    let first = &slices[0];
    let header_gap = first.between.or(first.thickness).filter(|v| *v > 0.0);
    if slices.len() == 1 && first.frames > 1 {
        let s = first;
        let placed = !s.frame_positions.is_empty() && s.frame_positions.iter().all(Option::is_some);
        if !placed {
            let sz = header_gap.unwrap_or_else(|| {
                meta.notes
                    .push("a multi-frame file without slice spacing: 1 mm used".into());
                1.0
            });
            meta.origin = s.position;
            return Ok(((0..s.frames).map(|f| (0, f)).collect(), sz));
        }
        let pos: Vec<Option<f64>> = s
            .frame_positions
            .iter()
            .map(|p| p.map(|p| dot(p, n)))
            .collect();
        let tie: Vec<i64> = (0..pos.len() as i64).collect();
        let paths = vec![s.path.as_path(); pos.len()];
        let (order, sz) = order_planes(&s.path, &paths, &pos, &tie, header_gap, "frame")?;
        meta.origin = s.frame_positions[order[0]];
        return Ok((order.into_iter().map(|f| (0, f as u32)).collect(), sz));
    }
    if let Some(s) = slices.iter().find(|s| s.frames > 1) {
        return Err(bad(
            &s.path,
            "a multi-frame file inside a series of several files",
        ));
    }
    let pos: Vec<Option<f64>> = slices
        .iter()
        .map(|s| s.position.map(|p| dot(p, n)))
        .collect();
    let tie: Vec<i64> = slices.iter().map(|s| s.instance).collect();
    let paths: Vec<&Path> = slices.iter().map(|s| s.path.as_path()).collect();
    let (order, sz) = order_planes(folder, &paths, &pos, &tie, header_gap, "slice")?;
    meta.origin = slices[order[0]].position;
    Ok((order.into_iter().map(|i| (i, 0)).collect(), sz))
}

/// Native pixel data in every file of the series, stored alike: each plane's bytes, where they
/// lie, with its rescale. None where any file needs a codec.
fn native_planes(slices: &[Slice], planes: &[(usize, u32)]) -> Result<Option<Vec<Plane>>> {
    let Some(kind) = slices[0].native else {
        return Ok(None);
    };
    let alike = |n: &Native| {
        (
            n.dtype,
            n.bits,
            n.big_endian,
            n.pixels.deflated_at.is_some(),
        ) == (
            kind.dtype,
            kind.bits,
            kind.big_endian,
            kind.pixels.deflated_at.is_some(),
        )
    };
    if !slices.iter().all(|s| s.native.as_ref().is_some_and(alike)) {
        return Ok(None);
    }
    let mut out = Vec::with_capacity(planes.len());
    for &(i, frame) in planes {
        let s = &slices[i];
        let Some(Native { pixels, dtype, .. }) = s.native else {
            return Ok(None);
        };
        let plane = s.rows as u64 * s.cols as u64 * dtype.bytes() as u64;
        let need = plane * s.frames as u64;
        if (pixels.len as u64) < need {
            return Err(bad(
                &s.path,
                format!(
                    "its pixel data holds {} bytes, {} frames of {}x{} {} need {need}",
                    pixels.len,
                    s.frames,
                    s.cols,
                    s.rows,
                    dtype.name()
                ),
            ));
        }
        let at = pixels.at + frame as u64 * plane;
        let layout = match pixels.deflated_at {
            // In the inflated data set, which starts where the deflate stream does.
            Some(start) => Layout {
                byte_skip: at,
                ..Layout::at(Offset::At(start), Encoding::Deflate, plane, dtype)
            },
            None => Layout::at(Offset::At(at), Encoding::Raw, plane, dtype),
        };
        let rescale = if s.frame_rescales.len() == s.frames as usize && s.frames > 1 {
            s.frame_rescales[frame as usize]
        } else {
            s.rescale
        };
        out.push(Plane {
            file: s.path.clone(),
            layout,
            rescale,
        });
    }
    Ok(Some(out))
}

/// Compressed pixel data (or any a codec must read): each plane's frame decoded by
/// dicom-pixeldata (or pure_jpegls), each file opened once, its progress counted as its frames
/// are decoded.
fn codec_planes<'a>(
    slices: &'a [Slice],
    planes: Vec<(usize, u32)>,
    progress: Option<&'a AtomicU64>,
) -> PlaneDecoder<'a> {
    let mut opened: Option<(usize, DefaultDicomObject)> = None;
    Box::new(move |z| {
        let &(i, frame) = planes
            .get(z as usize)
            .ok_or_else(|| bad(&slices[0].path, format!("no plane {z} in the series")))?;
        let s = &slices[i];
        let obj = match opened.take() {
            Some((j, obj)) if j == i => obj,
            _ => open(&s.path)?,
        };
        let v = frame_values(&s.path, &obj, frame);
        opened = Some((i, obj));
        let v = v?;
        let voxels = s.rows as u64 * s.cols as u64;
        if v.len() as u64 != voxels {
            return Err(bad(
                &s.path,
                format!("pixel data holds {} of {voxels} values", v.len()),
            ));
        }
        if let (Some(p), Ok(len)) = (progress, crate::files::len(&s.path)) {
            // The file's share of its frames.
            let share = |k: u64| len * k / s.frames as u64;
            let f = frame as u64;
            p.fetch_add(share(f + 1) - share(f), Ordering::Relaxed);
        }
        Ok((v, VoxelType::F32))
    })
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

/// Orders image planes along the slice normal and measures their spacing: plane `i` lies at
/// `pos[i]` along the normal (None: it has no position), `tie` orders planes at one position
/// (they are then refused), `fallback` is the header's spacing for a single plane; errors name
/// the plane's file (`paths`) or `folder`, and call a plane `what` ("slice", "frame").
fn order_planes(
    folder: &Path,
    paths: &[&Path],
    pos: &[Option<f64>],
    tie: &[i64],
    fallback: Option<f64>,
    what: &str,
) -> Result<(Vec<usize>, f64)> {
    if pos.len() > 1 && pos.iter().any(Option::is_none) {
        return Err(bad(
            folder,
            format!("a {what} without ImagePositionPatient: cannot order the series"),
        ));
    }
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by(|&a, &b| {
        pos[a]
            .unwrap_or(0.0)
            .total_cmp(&pos[b].unwrap_or(0.0))
            .then(tie[a].cmp(&tie[b]))
    });
    let at: Vec<f64> = order.iter().map(|&i| pos[i].unwrap_or(0.0)).collect();
    let gaps: Vec<f64> = at.windows(2).map(|w| w[1] - w[0]).collect();
    if gaps.is_empty() {
        return Ok((order, fallback.unwrap_or(1.0)));
    }
    let mut g = gaps.clone();
    g.sort_by(f64::total_cmp);
    let median = g[g.len() / 2];
    if median <= 1e-6 {
        return Err(bad(
            folder,
            format!("the series' {what}s share one position"),
        ));
    }
    for (k, gap) in gaps.iter().enumerate() {
        if *gap <= 1e-3 * median {
            return Err(bad(
                paths[order[k + 1]],
                format!("two {what}s at position {:.3} mm", at[k]),
            ));
        }
        if (gap - median).abs() > 0.01 * median + 1e-4 {
            let times = (gap / median).round();
            let msg = if times >= 2.0 && (gap / median - times).abs() < 0.05 {
                format!(
                    "about {} {what}s missing between positions {:.3} and {:.3} mm",
                    times as i64 - 1,
                    at[k],
                    at[k + 1]
                )
            } else {
                format!(
                    "unevenly spaced {what}s: {gap:.3} mm between {:.3} and {:.3}, {median:.3} elsewhere",
                    at[k],
                    at[k + 1]
                )
            };
            return Err(bad(folder, msg));
        }
    }
    Ok((order, median))
}
