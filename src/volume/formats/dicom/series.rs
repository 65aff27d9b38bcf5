//! The series of a folder: its files' headers read (a bounded number), the series to show
//! chosen, what decoding it will allocate checked first, and its facts for `mspp info`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::header::header;
use super::{syntax_name, Slice};
use crate::error::Result;
use crate::volume::formats::options::LoadOptions;
use crate::volume::formats::stream::{bad, io, MAX_DATA_BYTES};
use crate::volume::{Meta, VoxelType, MAX_VOXELS};

/// Files of a folder past this many are not looked at (a folder of a whole archive).
const MAX_FILES: usize = 20_000;

/// The headers of the series' folder (at most [`MAX_FILES`] files, the DICOM images among
/// them) and the folder; a chosen file that is no DICOM image is an error naming why.
pub(super) fn read_headers(path: &Path) -> Result<(PathBuf, Option<PathBuf>, Vec<Slice>)> {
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
pub(super) fn choose_series(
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
pub(super) fn check_sizes(slices: &[Slice], folder: &Path) -> Result<()> {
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

/// The series' facts for `mspp info`: its syntax, stored type, units, frame of reference, the
/// other series.
pub(super) fn series_meta(
    slices: &[Slice],
    series: &str,
    others: usize,
    opts: &LoadOptions,
) -> Meta {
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
        frame_of_reference: (!first.frame_of_reference.is_empty())
            .then(|| format!("DICOM frame {}", first.frame_of_reference)),
        ..Meta::default()
    };
    // One series is one frame of reference by the standard; a folder pieced together from
    // several is told, since layers are compared by the first's.
    if slices
        .iter()
        .any(|s| s.frame_of_reference != first.frame_of_reference)
    {
        meta.notes.push(
            "the series' images name different frames of reference: the first's is kept".into(),
        );
    }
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
