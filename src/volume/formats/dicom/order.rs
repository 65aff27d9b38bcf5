//! Where the planes lie: the slice normal of an orientation, a multi-frame file's frame
//! positions (its functional groups, or an RT Dose grid's offsets), and the planes ordered along
//! the normal with their spacing measured (missing, repeated or unevenly spaced planes refused).

use std::path::Path;

use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;

use super::attributes::{floats, item};
use super::Slice;
use crate::error::Result;
use crate::volume::formats::stream::bad;
use crate::volume::Meta;

/// The slice normal of an orientation (rows, columns, and their cross product at unit length:
/// the direction cosines are decimal strings, not exactly orthonormal); axial where none.
pub(super) fn axes_of(orientation: Option<[f64; 6]>) -> ([f64; 3], [f64; 3], [f64; 3]) {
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
pub(super) fn frame_positions(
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

/// The series' planes in z order, each a file and a frame of it, and their spacing; the first
/// plane's position into `meta`. A multi-frame file's frames are placed by their positions
/// where it gives them all, else kept in stored order at the spacing its header gives.
pub(super) fn place(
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
