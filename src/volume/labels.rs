//! Label tables: what each label of a segmentation or an atlas is called and how it shows (its
//! colour, its alpha, shown or hidden), read from the files people have — 3D Slicer's colour
//! table (`index name r g b a`, each 0..255), ITK-SNAP's label description file (`IDX R G B A VIS
//! MSH "name"`, alpha 0..1), a `.txt` of names beside a `.lut` palette (MRIcron's: 256 reds, 256
//! greens, 256 blues) — or, without a table, distinct colours from a fixed palette. The data side
//! of label layers (issue 30): no GPU here, and a label is never a number to interpolate.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, Result};

/// Most labels a table may hold: past any atlas (AAL has 116, FreeSurfer's LUT about 1300), and
/// small enough that a hostile file costs little.
pub const MAX_LABELS: usize = 65536;

/// Largest label table file read: a table of `MAX_LABELS` lines fits with room to spare.
pub const MAX_TABLE_BYTES: u64 = 8 << 20;

/// One label: its name and how it shows.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Label {
    pub name: String,
    pub rgb: [u8; 3],
    /// Opacity scale in [0, 1] (Slicer's a / 255, ITK-SNAP's alpha).
    pub alpha: f64,
    pub shown: bool,
}

/// Labels by their value in the volume. Label 0 is the background unless a table names it.
/// Serialised as a list of `[value, label]` pairs: JSON's map keys are strings, and a session
/// must read back the numbers it wrote; read back through the same checks as a table file.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "Vec<(i64, Label)>", try_from = "Vec<(i64, Label)>")]
pub struct LabelTable {
    labels: BTreeMap<i64, Label>,
}

impl From<LabelTable> for Vec<(i64, Label)> {
    fn from(t: LabelTable) -> Self {
        t.labels.into_iter().collect()
    }
}

impl TryFrom<Vec<(i64, Label)>> for LabelTable {
    type Error = Error;
    fn try_from(entries: Vec<(i64, Label)>) -> Result<LabelTable> {
        let mut t = LabelTable::default();
        for (value, label) in entries {
            t.add(value, label)?;
        }
        Ok(t)
    }
}

fn bad(line: usize, what: impl std::fmt::Display) -> Error {
    Error::Parse(format!("label table line {line}: {what}"))
}

/// The lines that carry entries: numbered from 1, comments (`#`) and blank lines left out.
fn entries(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// `N` fields that are each a byte (0..255): a colour, with or without its alpha.
fn bytes<const N: usize>(line: usize, fields: &[&str]) -> Result<[u8; N]> {
    let mut out = [0u8; N];
    for (o, s) in out.iter_mut().zip(fields) {
        *o = number(line, s, "colour (0..255)")?;
    }
    Ok(out)
}

fn number<T: std::str::FromStr>(line: usize, s: &str, what: &str) -> Result<T> {
    s.parse()
        .map_err(|_| bad(line, format!("{what} '{s}' is not a number")))
}

impl LabelTable {
    /// Every label, in order of value.
    pub fn iter(&self) -> impl Iterator<Item = (i64, &Label)> {
        self.labels.iter().map(|(&v, l)| (v, l))
    }

    pub fn get(&self, value: i64) -> Option<&Label> {
        self.labels.get(&value)
    }

    /// A label to edit (the viewer's colour, alpha and shown).
    pub fn get_mut(&mut self, value: i64) -> Option<&mut Label> {
        self.labels.get_mut(&value)
    }

    pub fn len(&self) -> usize {
        self.labels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Labels whose name holds `query`, ignoring case (the viewer's search: `hippocampus_l`).
    pub fn find(&self, query: &str) -> Vec<(i64, &Label)> {
        let q = query.to_lowercase();
        self.iter()
            .filter(|(_, l)| l.name.to_lowercase().contains(&q))
            .collect()
    }

    /// Adds one label: refused past [`MAX_LABELS`] or where `value` is named already (a table
    /// that names a label twice cannot say which it means). The error says what, not where:
    /// callers name the line or key.
    pub fn add(&mut self, value: i64, label: Label) -> Result<()> {
        if self.labels.len() >= MAX_LABELS {
            return Err(Error::Parse(format!("more than {MAX_LABELS} labels")));
        }
        if self.labels.contains_key(&value) {
            return Err(Error::Parse(format!("label {value} is named twice")));
        }
        self.labels.insert(value, label);
        Ok(())
    }

    fn insert(&mut self, line: usize, value: i64, label: Label) -> Result<()> {
        self.add(value, label).map_err(|e| match e {
            Error::Parse(what) => bad(line, what),
            e => e,
        })
    }

    /// 3D Slicer's colour table: `index name r g b a`, each of r, g, b, a in 0..255.
    pub fn parse_slicer(text: &str) -> Result<LabelTable> {
        let mut t = LabelTable::default();
        for (n, l) in entries(text) {
            let f: Vec<&str> = l.split_whitespace().collect();
            if f.len() != 6 {
                return Err(bad(n, "want 'index name r g b a'"));
            }
            let value = number(n, f[0], "index")?;
            let c: [u8; 4] = bytes(n, &f[2..6])?;
            let label = Label {
                name: f[1].to_string(),
                rgb: [c[0], c[1], c[2]],
                alpha: c[3] as f64 / 255.0,
                shown: true,
            };
            t.insert(n, value, label)?;
        }
        Ok(t)
    }

    /// ITK-SNAP's label description file: `IDX R G B A VIS MSH "name"`, R, G, B in 0..255, A
    /// in 0..1, VIS 1 where shown.
    pub fn parse_itksnap(text: &str) -> Result<LabelTable> {
        let mut t = LabelTable::default();
        for (n, l) in entries(text) {
            let (fields, name) = match (l.find('"'), l.rfind('"')) {
                (Some(a), Some(b)) if b > a => (&l[..a], &l[a + 1..b]),
                _ => return Err(bad(n, "want 'IDX R G B A VIS MSH \"name\"'")),
            };
            let f: Vec<&str> = fields.split_whitespace().collect();
            if f.len() != 7 {
                return Err(bad(n, "want 'IDX R G B A VIS MSH \"name\"'"));
            }
            let value = number(n, f[0], "index")?;
            let rgb: [u8; 3] = bytes(n, &f[1..4])?;
            let alpha: f64 = number(n, f[4], "alpha")?;
            if !(0.0..=1.0).contains(&alpha) {
                return Err(bad(n, format!("alpha {alpha} must be in [0, 1]")));
            }
            let vis: u8 = number(n, f[5], "visibility")?;
            let label = Label {
                name: name.to_string(),
                rgb,
                alpha,
                shown: vis != 0,
            };
            t.insert(n, value, label)?;
        }
        Ok(t)
    }

    /// A `.txt` of `index name [anything]` lines with a 768-byte palette (256 reds, 256 greens,
    /// 256 blues, indexed by label), as MRIcron ships its atlases.
    pub fn from_names_and_palette(names: &str, lut: &[u8]) -> Result<LabelTable> {
        if lut.len() != 768 {
            return Err(Error::Parse(format!(
                "a palette has 768 bytes (256 reds, greens, blues), this one {}",
                lut.len()
            )));
        }
        let mut t = LabelTable::default();
        for (n, l) in entries(names) {
            let mut f = l.split_whitespace();
            let (Some(v), Some(name)) = (f.next(), f.next()) else {
                return Err(bad(n, "want 'index name'"));
            };
            let value: i64 = number(n, v, "index")?;
            if !(0..256).contains(&value) {
                return Err(bad(
                    n,
                    format!("label {value} is past the palette's 0..255"),
                ));
            }
            let i = value as usize;
            let label = Label {
                name: name.to_string(),
                rgb: [lut[i], lut[256 + i], lut[512 + i]],
                alpha: 1.0,
                shown: true,
            };
            t.insert(n, value, label)?;
        }
        Ok(t)
    }

    /// Distinct colours for `values` from a fixed palette (golden-angle hues), named by value:
    /// a segmentation without a table.
    pub fn palette(values: impl IntoIterator<Item = i64>) -> LabelTable {
        let mut t = LabelTable::default();
        for (k, v) in values
            .into_iter()
            .filter(|&v| v != 0)
            .take(MAX_LABELS)
            .enumerate()
        {
            t.labels.insert(
                v,
                Label {
                    name: format!("label {v}"),
                    rgb: palette_colour(k),
                    alpha: 1.0,
                    shown: true,
                },
            );
        }
        t
    }

    /// A table file, its kind told by its content: ITK-SNAP's where entries quote their names,
    /// else Slicer's; a `.txt` with a `.lut` beside it (same stem) is names and palette.
    pub fn read(path: &Path) -> Result<LabelTable> {
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let len = crate::files::len(path).map_err(io)?;
        if len > MAX_TABLE_BYTES {
            return Err(Error::Parse(format!(
                "{}: a label table of {len} bytes (at most {MAX_TABLE_BYTES})",
                path.display()
            )));
        }
        let text = crate::files::read_to_string(path).map_err(io)?;
        let lut = path.with_extension("lut");
        let named = |e: Error| Error::Parse(format!("{}: {e}", path.display()));
        if let (true, Ok(lut_len)) = (
            path.extension().is_some_and(|e| e == "txt"),
            crate::files::len(&lut),
        ) {
            // Read no more than a palette holds: a larger file is refused by its length.
            let mut bytes = Vec::new();
            if lut_len == 768 {
                let lut_io = |source| Error::Io {
                    path: lut.clone(),
                    source,
                };
                let f = crate::files::open(&lut).map_err(lut_io)?;
                std::io::Read::read_to_end(&mut std::io::Read::take(f, 768), &mut bytes)
                    .map_err(lut_io)?;
            }
            return LabelTable::from_names_and_palette(&text, &bytes).map_err(named);
        }
        let quoted = entries(&text).any(|(_, l)| l.contains('"'));
        let table = match quoted {
            true => LabelTable::parse_itksnap(&text),
            false => LabelTable::parse_slicer(&text),
        };
        table.map_err(named)
    }
}

/// The `k`th colour of the fixed palette: hues a golden angle apart, so neighbours in the
/// list stay distinct however many there are.
pub fn palette_colour(k: usize) -> [u8; 3] {
    hsv((k as f64 * 137.507_764) % 360.0, 0.65, 0.95)
}

/// An RGB colour of hue `h` degrees, saturation `s` and value `v`.
fn hsv(h: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let x = c * (1.0 - ((h / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (h / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|u| ((u + m) * 255.0).round() as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slicer_colour_table() {
        let t = LabelTable::parse_slicer(
            "# Slicer\n0 Background 0 0 0 0\n17 Hippocampus_L 220 216 20 255\n",
        )
        .unwrap();
        let h = t.get(17).unwrap();
        assert_eq!(
            (h.name.as_str(), h.rgb, h.alpha),
            ("Hippocampus_L", [220, 216, 20], 1.0)
        );
        assert_eq!(t.get(0).unwrap().alpha, 0.0);
        assert!(LabelTable::parse_slicer("1 a 300 0 0 255").is_err());
        assert!(LabelTable::parse_slicer("1 a 1 2 3").is_err());
        let e = LabelTable::parse_slicer("1 a 1 2 3 4\n1 b 1 2 3 4")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("twice"), "{e}");
    }

    #[test]
    fn itksnap_label_description() {
        let text = "# ITK-SnAP Label Description File\n    0     0    0    0        0  0  0    \
                    \"Clear Label\"\n    1   255    0    0      0.5  1  1    \"Left hippo\"\n    \
                    2     0  255    0        1  0  1    \"Hidden one\"\n";
        let t = LabelTable::parse_itksnap(text).unwrap();
        let l = t.get(1).unwrap();
        assert_eq!(
            (l.name.as_str(), l.rgb, l.alpha, l.shown),
            ("Left hippo", [255, 0, 0], 0.5, true)
        );
        assert!(!t.get(2).unwrap().shown);
        assert!(LabelTable::parse_itksnap("1 255 0 0 1.5 1 1 \"x\"").is_err());
        assert_eq!(t.find("HIPPO").len(), 1);
    }

    #[test]
    fn names_beside_a_palette_and_the_default_palette() {
        let mut lut = vec![0u8; 768];
        lut[37] = 10;
        lut[256 + 37] = 20;
        lut[512 + 37] = 30;
        let t = LabelTable::from_names_and_palette("37 Hippocampus_L 4101\n", &lut).unwrap();
        assert_eq!(t.get(37).unwrap().rgb, [10, 20, 30]);
        assert!(LabelTable::from_names_and_palette("300 x", &lut).is_err());
        assert!(LabelTable::from_names_and_palette("1 x", &lut[..10]).is_err());
        let p = LabelTable::palette([0, 1, 2, 3]);
        assert_eq!(p.len(), 3, "the background gets no colour");
        let c: Vec<[u8; 3]> = p.iter().map(|(_, l)| l.rgb).collect();
        assert!(c[0] != c[1] && c[1] != c[2] && c[0] != c[2]);
    }

    #[test]
    fn a_table_round_trips_through_json() {
        let t = LabelTable::parse_itksnap(
            "0 0 0 0 0 0 0 \"Clear\"\n-3 1 2 3 0.25 1 1 \"Minus three\"\n1000 9 8 7 1 0 1 \"Big\"\n",
        )
        .unwrap();
        let json = serde_json::to_string(&t).unwrap();
        assert!(json.starts_with("[[-3,"), "{json}");
        let back: LabelTable = serde_json::from_str(&json).unwrap();
        assert_eq!(back, t);
        let twice = r#"[[1,{"name":"a","rgb":[1,2,3],"alpha":1.0,"shown":true}],
                        [1,{"name":"b","rgb":[1,2,3],"alpha":1.0,"shown":true}]]"#;
        let e = serde_json::from_str::<LabelTable>(twice)
            .unwrap_err()
            .to_string();
        assert!(e.contains("twice"), "{e}");
    }
}
