//! A volume's facts as its file gave them (format, dims, type, spacing, ranges, units,
//! orientation, series, compression, notes), for `mspp info` and the viewer's info list.

use super::{Modality, Volume};

/// Six decimals at most (positions and spacings come from decimal strings and cross products:
/// 1.9999999737 is 2 to anyone reading), no trailing zeros, no minus zero.
fn num(v: f64) -> String {
    if v.abs() >= 1e15 {
        return format!("{v:e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn triple(v: [f64; 3]) -> String {
    v.map(num).join(", ")
}

impl Volume {
    /// What the volume's file said about it, one `(key, value)` a fact: `mspp info` prints them
    /// as `key: value` lines, the viewer lists them.
    pub fn facts(&self) -> Vec<(&'static str, String)> {
        let m = &self.meta;
        let mut out: Vec<(&'static str, String)> = Vec::new();
        let mut line = |k: &'static str, val: String| out.push((k, val));
        line("name", self.name.clone());
        line(
            "format",
            if m.format.is_empty() {
                "built in".into()
            } else {
                m.format.clone()
            },
        );
        line(
            "dims",
            format!("{}x{}x{}", self.dims[0], self.dims[1], self.dims[2]),
        );
        line(
            "type",
            if m.stored.is_empty() {
                self.source_type.name().into()
            } else {
                m.stored.clone()
            },
        );
        line("spacing", triple(self.spacing));
        if let Some((lo, hi)) = m.stored_range {
            line("stored range", format!("{}..{}", num(lo), num(hi)));
        }
        if let Some((s, i)) = m.rescale {
            line("rescale", format!("slope {}, intercept {}", num(s), num(i)));
        }
        if let Some((lo, hi)) = m.physical_range {
            line("physical range", format!("{}..{}", num(lo), num(hi)));
        }
        line(
            "mapped to 0..1",
            format!("{}..{}", num(self.range.0), num(self.range.1)),
        );
        line(
            "modality",
            match self.modality {
                Modality::Ct => "CT",
                Modality::Mri => "MRI",
                Modality::Synthetic => "synthetic",
                Modality::Unknown => "unknown",
            }
            .into(),
        );
        line(
            "units",
            if m.hounsfield {
                "Hounsfield".into()
            } else if !m.units.is_empty() {
                m.units.clone()
            } else {
                "as stored".into()
            },
        );
        if !m.space.is_empty() {
            line("space", m.space.clone());
        }
        match m.directions {
            Some(d) => line(
                "orientation",
                d.iter()
                    .map(|r| format!("({})", triple(*r)))
                    .collect::<Vec<_>>()
                    .join(" "),
            ),
            None => line("orientation", "not given".into()),
        }
        line(
            "anatomy",
            match super::orient::Anatomy::of(m) {
                Some(a) => {
                    let toward: Vec<String> =
                        a.axes.iter().map(|x| x.toward().to_string()).collect();
                    format!("{} (index axes run toward {})", a.code(), toward.join(", "))
                }
                None => "unknown (slices and views use the index axes)".into(),
            },
        );
        if let Some(o) = m.origin {
            line("origin", triple(o));
        }
        if let Some(f) = &m.frame_of_reference {
            line("frame of reference", f.clone());
        }
        if m.holds_labels || m.label_table.is_some() {
            let named = m.label_table.as_ref().map_or(0, |t| t.len());
            line("labels", format!("yes ({named} named in the file)"));
        }
        if let Some(s) = &m.series {
            line("series", s.clone());
            line("other series", m.other_series.to_string());
        }
        if !m.compression.is_empty() {
            line("compression", m.compression.clone());
        }
        for n in &m.notes {
            line("note", n.clone());
        }
        out
    }
}
