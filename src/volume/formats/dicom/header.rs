//! One file's header read into a [`Slice`]: its place in a series, its pixels' layout, and
//! whether its pixel data can be read as plain bytes ([`Native`]).

use std::path::Path;

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, InMemDicomObject, OpenFileOptions};

use super::attributes::{dose_scaled, floats, grouped, int, rescale_of, text};
use super::lengths::{self, Pixels};
use super::order::frame_positions;
use super::{Native, Slice};
use crate::error::Result;
use crate::volume::formats::stream::{bad, io};
use crate::volume::VoxelType;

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

/// Reads a file's header (up to its pixel data); an error where it is not a DICOM image.
pub(super) fn header(path: &Path) -> Result<Slice> {
    let pixels = lengths::check(path)?;
    let obj = crate::volume::formats::guard::catch(path, || {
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
        frame_of_reference: text(&obj, tags::FRAME_OF_REFERENCE_UID),
        native: native(&obj, &syntax, pixels),
        syntax,
    })
}

/// A DICOM file read as `opts` say: by its path on disk, through its bytes where it is held in
/// memory (the preamble then found by looking, as a file on disk has it).
pub(super) fn read_object(path: &Path, opts: OpenFileOptions) -> Result<DefaultDicomObject> {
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
