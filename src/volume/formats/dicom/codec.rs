//! Compressed pixel data, a frame at a time: a file opened whole with its codestreams' declared
//! sizes checked first, then decoded by dicom-pixeldata, or by pure_jpegls for JPEG-LS.

use std::path::Path;

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, OpenFileOptions};
use dicom_pixeldata::{ConvertOptions, ModalityLutOption, PixelDecoder};

use super::attributes::{int, rescale_of};
use super::header::read_object;
use super::syntax_name;
use crate::error::Result;
use crate::volume::formats::stream::bad;

/// Opens a file whole (for a codec), its codestreams checked before any frame is decoded.
pub(super) fn open(p: &Path) -> Result<DefaultDicomObject> {
    let obj = crate::volume::formats::guard::catch(p, || read_object(p, OpenFileOptions::new()))?;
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

/// A frame's modality values (the slice's own rescale applied by dicom-pixeldata).
pub(super) fn frame_values(path: &Path, obj: &DefaultDicomObject, frame: u32) -> Result<Vec<f32>> {
    crate::volume::formats::guard::catch(path, || decode_frame(path, obj, frame))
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
