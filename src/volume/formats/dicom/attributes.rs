//! Reading a DICOM object's attributes: a tag's value as text, an integer or floats, where an
//! enhanced multi-frame file keeps it (its functional groups), and the values' rescale (an RT
//! Dose grid's DoseGridScaling with it).

use dicom_dictionary_std::tags;
use dicom_object::InMemDicomObject;

/// The first item of a sequence.
pub(super) fn item(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<&InMemDicomObject> {
    obj.element_opt(tag).ok().flatten()?.items()?.first()
}

/// An attribute at the top level, else where an enhanced multi-frame file keeps it: in a
/// functional group (`group`, within the shared functional groups, or the frame's own).
pub(super) fn grouped<T>(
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

pub(super) fn floats(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    obj.element_opt(tag).ok().flatten()?.to_multi_float64().ok()
}

pub(super) fn text(obj: &InMemDicomObject, tag: dicom_object::Tag) -> String {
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

pub(super) fn int(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<i64> {
    obj.element_opt(tag).ok().flatten()?.to_int::<i64>().ok()
}

/// A file's (or an enhanced file's frame's) RescaleSlope and RescaleIntercept: a slope of 0 or
/// NaN means none.
pub(super) fn rescale_of(obj: &InMemDicomObject, frame: Option<&InMemDicomObject>) -> (f64, f64) {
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

/// An RT Dose grid's DoseGridScaling (stored values to dose) applied to a rescale.
pub(super) fn dose_scaled(obj: &InMemDicomObject, (slope, intercept): (f64, f64)) -> (f64, f64) {
    match floats(obj, tags::DOSE_GRID_SCALING)
        .and_then(|v| v.first().copied())
        .filter(|g| g.is_finite() && *g != 0.0)
    {
        Some(g) => (slope * g, intercept * g),
        None => (slope, intercept),
    }
}
