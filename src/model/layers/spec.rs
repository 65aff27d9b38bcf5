//! What a person asks of a layer ([`LayerSpec`]): its file and options, parsed once from
//! `FILE[,key=value...]` for the command line, sessions and the page; and a user's transform
//! file (a 4x4 matrix in patient space).

use std::path::{Path, PathBuf};
use std::str::FromStr;

use glam::DMat4;

use crate::error::{Error, Result};
use crate::model::transfer::TransferFunction;

/// Which kind of layer a file makes.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum LayerKind {
    /// Integer labels through a label table (a segmentation, an atlas).
    Labels,
    /// Values through a TF (dose, PET, a second MRI).
    Scalar,
}

fn yes() -> bool {
    true
}

fn one() -> f64 {
    1.0
}

/// Most iso levels a scalar layer's slice views draw (the slice views' uniform holds five).
pub const MAX_ISO_LEVELS: usize = 5;

/// A level at which the slice views draw a scalar layer's iso line (a dose's isodose line):
/// a value in the file's physical units (`57`: 57 Gy), or a percentage of its range's maximum
/// (`95%`, as radiotherapy reads a plan against its prescription).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IsoLevel {
    Value(f64),
    Percent(f64),
}

impl IsoLevel {
    /// The level in physical units, on a layer whose range's maximum is `max`.
    pub fn value(self, max: f64) -> f64 {
        match self {
            IsoLevel::Value(v) => v,
            IsoLevel::Percent(p) => p / 100.0 * max,
        }
    }
}

impl std::fmt::Display for IsoLevel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IsoLevel::Value(v) => write!(f, "{v}"),
            IsoLevel::Percent(p) => write!(f, "{p}%"),
        }
    }
}

/// Iso levels written `20%:40%:57` (colons, as `range=`: commas separate a layer's options;
/// the viewer's field takes spaces too): at most [`MAX_ISO_LEVELS`], each a finite number, a
/// percentage in (0, 100].
pub fn parse_iso_levels(text: &str) -> std::result::Result<Vec<IsoLevel>, String> {
    let words: Vec<&str> = text
        .split(|c: char| c == ':' || c.is_whitespace())
        .filter(|w| !w.is_empty())
        .collect();
    if words.len() > MAX_ISO_LEVELS {
        return Err(format!(
            "{} iso levels given, at most {MAX_ISO_LEVELS} are drawn",
            words.len()
        ));
    }
    words
        .iter()
        .map(|w| {
            let (number, percent) = match w.strip_suffix('%') {
                Some(n) => (n, true),
                None => (*w, false),
            };
            let x: f64 = number
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("iso level '{w}' is not a number (or a percentage)"))?;
            match percent {
                true if !(x > 0.0 && x <= 100.0) => {
                    Err(format!("iso level {w} is not a percentage in (0, 100]"))
                }
                true => Ok(IsoLevel::Percent(x)),
                false => Ok(IsoLevel::Value(x)),
            }
        })
        .collect()
}

/// A layer as a person asks for it: `FILE[,tf=TF][,labels=TABLE][,kind=labels|scalar]
/// [,range=LO:HI][,opacity=F][,transform=M.txt][,cut=off][,iso=L1:L2...]`. The same in a
/// session.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayerSpec {
    pub path: PathBuf,
    /// A TF preset or file (scalar layers); its saved cut is not the layer's.
    #[serde(default)]
    pub tf: Option<String>,
    /// A label table file, over a segmentation's own.
    #[serde(default)]
    pub labels: Option<PathBuf>,
    #[serde(default)]
    pub kind: Option<LayerKind>,
    /// Physical values mapped to 0..1 (scalar layers), e.g. a dose in Gy.
    #[serde(default)]
    pub range: Option<(f64, f64)>,
    /// Scales every alpha of the layer's TF or table, in [0, 1].
    #[serde(default = "one")]
    pub opacity: f64,
    /// A 4x4 matrix in patient space (LPS mm), applied after the file's placement.
    #[serde(default)]
    pub transform: Option<PathBuf>,
    /// The scene's cut applies to it (false: `cut=off`, left whole).
    #[serde(default = "yes")]
    pub cut: bool,
    /// Drawn (the viewer's eye toggle; a hidden layer keeps its place).
    #[serde(default = "yes")]
    pub shown: bool,
    /// Labels edited over the layer's table (the viewer's colour, alpha, shown), by value:
    /// what a session keeps of a table it did not write.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub label_edits: Vec<(i64, crate::volume::labels::Label)>,
    /// A scalar layer's iso lines in the slice views (empty: a dose's at 20, 40, 60, 80 and
    /// 95% of its maximum, none for another layer).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub iso: Vec<IsoLevel>,
}

/// The keys a layer spec takes, for the error that lists them.
pub const LAYER_KEYS: &str = "tf, labels, kind, range, opacity, transform, cut, iso";

impl LayerSpec {
    pub fn new(path: impl Into<PathBuf>) -> Self {
        LayerSpec {
            path: path.into(),
            tf: None,
            labels: None,
            kind: None,
            range: None,
            opacity: 1.0,
            transform: None,
            cut: true,
            shown: true,
            label_edits: Vec::new(),
            iso: Vec::new(),
        }
    }

    /// The spec with each file it names (the volume, a TF file, the table, the transform)
    /// passed through `f`: a session's paths made relative to it, or resolved from it.
    pub fn map_paths(&self, f: impl Fn(&Path) -> PathBuf) -> LayerSpec {
        let tf = self
            .tf
            .as_ref()
            .map(|t| match TransferFunction::names_file(t) {
                true => f(Path::new(t)).display().to_string(),
                false => t.clone(),
            });
        LayerSpec {
            path: f(&self.path),
            tf,
            labels: self.labels.as_deref().map(&f),
            transform: self.transform.as_deref().map(&f),
            ..self.clone()
        }
    }

    /// Refuses what no layer can be: an opacity outside [0, 1], a range that is not `LO < HI`.
    pub fn check(&self) -> Result<()> {
        let name = self.path.display();
        if !(0.0..=1.0).contains(&self.opacity) {
            return Err(Error::Parse(format!(
                "layer {name}: opacity {} is not in 0..1",
                self.opacity
            )));
        }
        // A session's levels pass the parser's rules too.
        let text: Vec<String> = self.iso.iter().map(IsoLevel::to_string).collect();
        parse_iso_levels(&text.join(":"))
            .map_err(|e| Error::Parse(format!("layer {name}: {e}")))?;
        if let Some((lo, hi)) = self.range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::Parse(format!(
                    "layer {name}: range {lo}:{hi} must be two finite numbers LO < HI"
                )));
            }
        }
        Ok(())
    }
}

impl FromStr for LayerSpec {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let mut parts = s.split(',');
        let path = parts.next().unwrap_or("").trim();
        if path.is_empty() {
            return Err(Error::Parse(format!(
                "--layer '{s}': give a file first, then key=value options ({LAYER_KEYS})"
            )));
        }
        let mut spec = LayerSpec::new(path);
        let mut seen = Vec::new();
        for part in parts {
            let bad = |what: String| Error::Parse(format!("--layer {path}: {what}"));
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("'{part}' is not key=value ({LAYER_KEYS})")))?;
            let (key, value) = (key.trim(), value.trim());
            if seen.contains(&key) {
                return Err(bad(format!("{key}= is given twice")));
            }
            seen.push(key);
            let number = |v: &str| {
                v.parse::<f64>()
                    .map_err(|_| bad(format!("{key}={v}: '{v}' is not a number")))
            };
            match key {
                "tf" => spec.tf = Some(value.to_string()),
                "labels" => spec.labels = Some(PathBuf::from(value)),
                "kind" => {
                    spec.kind = Some(
                        <LayerKind as clap::ValueEnum>::from_str(value, true).map_err(|_| {
                            bad(format!("kind={value}: a layer is 'labels' or 'scalar'"))
                        })?,
                    )
                }
                "range" => {
                    let (lo, hi) = value.split_once(':').ok_or_else(|| {
                        bad(format!(
                            "range={value}: write it LO:HI (commas separate options)"
                        ))
                    })?;
                    spec.range = Some((number(lo)?, number(hi)?));
                }
                "opacity" => spec.opacity = number(value)?,
                "transform" => spec.transform = Some(PathBuf::from(value)),
                "iso" => {
                    spec.iso =
                        parse_iso_levels(value).map_err(|e| bad(format!("iso={value}: {e}")))?
                }
                "cut" => {
                    spec.cut = match value {
                        "on" | "yes" | "true" => true,
                        "off" | "no" | "false" => false,
                        _ => return Err(bad(format!("cut={value}: say cut=off or cut=on"))),
                    }
                }
                _ => return Err(bad(format!("no option '{key}' (options: {LAYER_KEYS})"))),
            }
        }
        spec.check()?;
        Ok(spec)
    }
}

impl std::fmt::Display for LayerSpec {
    /// The spec as `--layer` takes it (the viewer's status line, `mspp info`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(tf) = &self.tf {
            write!(f, ",tf={tf}")?;
        }
        if let Some(l) = &self.labels {
            write!(f, ",labels={}", l.display())?;
        }
        if let Some(k) = self.kind {
            write!(
                f,
                ",kind={}",
                if k == LayerKind::Labels {
                    "labels"
                } else {
                    "scalar"
                }
            )?;
        }
        if let Some((lo, hi)) = self.range {
            write!(f, ",range={lo}:{hi}")?;
        }
        if self.opacity != 1.0 {
            write!(f, ",opacity={}", self.opacity)?;
        }
        if let Some(t) = &self.transform {
            write!(f, ",transform={}", t.display())?;
        }
        if !self.cut {
            write!(f, ",cut=off")?;
        }
        if !self.iso.is_empty() {
            let levels: Vec<String> = self.iso.iter().map(IsoLevel::to_string).collect();
            write!(f, ",iso={}", levels.join(":"))?;
        }
        Ok(())
    }
}

/// A 4x4 matrix from a text file: 16 numbers, row by row (or 12: the last row `0 0 0 1`),
/// separated by spaces, commas or new lines; `#` starts a comment.
pub fn read_transform(path: &Path) -> Result<DMat4> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    if crate::files::len(path).map_err(io)? > 64 << 10 {
        return Err(Error::Parse(format!(
            "{}: a transform is 16 numbers, not a file this large",
            path.display()
        )));
    }
    let text = crate::files::read_to_string(path).map_err(io)?;
    parse_transform(&text).map_err(|e| Error::Parse(format!("{}: {e}", path.display())))
}

/// [`read_transform`]'s text.
pub fn parse_transform(text: &str) -> std::result::Result<DMat4, String> {
    let mut v = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("");
        for w in line.split(|c: char| c.is_whitespace() || c == ',') {
            if w.is_empty() {
                continue;
            }
            let x: f64 = w
                .parse()
                .map_err(|_| format!("'{w}' in the transform is not a number"))?;
            v.push(x);
        }
    }
    if v.len() == 12 {
        v.extend([0.0, 0.0, 0.0, 1.0]);
    }
    if v.len() != 16 {
        return Err(format!(
            "a transform is 16 numbers (a 4x4 matrix, row by row), this has {}",
            v.len()
        ));
    }
    if v[12..] != [0.0, 0.0, 0.0, 1.0] {
        return Err("a transform's last row must be 0 0 0 1 (an affine map)".into());
    }
    let rows: [f64; 16] = v.try_into().expect("16 numbers");
    Ok(DMat4::from_cols_array(&rows).transpose())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn specs_parse_every_option_and_refuse_bad_ones_in_one_line() {
        let s: LayerSpec =
            "dose.dcm,tf=d.json,kind=scalar,range=0:60,opacity=0.5,cut=off,iso=20%:57:95%"
                .parse()
                .unwrap();
        assert_eq!(
            s.iso,
            [
                IsoLevel::Percent(20.0),
                IsoLevel::Value(57.0),
                IsoLevel::Percent(95.0)
            ]
        );
        assert_eq!(s.path, PathBuf::from("dose.dcm"));
        assert_eq!(s.tf.as_deref(), Some("d.json"));
        assert_eq!(
            (s.kind, s.range, s.opacity, s.cut),
            (Some(LayerKind::Scalar), Some((0.0, 60.0)), 0.5, false)
        );
        assert_eq!(s.to_string().parse::<LayerSpec>().unwrap(), s);
        for (bad, says) in [
            ("a.nii,opacity=2", "not in 0..1"),
            ("a.nii,range=3:1", "LO < HI"),
            ("a.nii,range=0,60", "write it LO:HI"),
            ("a.nii,opacity", "is not key=value"),
            ("a.nii,kind=mesh", "'labels' or 'scalar'"),
            ("a.nii,colour=red", "no option 'colour'"),
            ("a.nii,cut=maybe", "cut=off"),
            ("a.nii,opacity=1,opacity=0", "given twice"),
            (",tf=x", "give a file first"),
            ("a.nii,iso=1:2:3:4:5:6", "at most 5"),
            ("a.nii,iso=120%", "percentage in (0, 100]"),
            ("a.nii,iso=0%", "percentage in (0, 100]"),
            ("a.nii,iso=ten", "'ten' is not a number"),
            ("a.nii,iso=inf", "'inf' is not a number"),
        ] {
            let e = bad.parse::<LayerSpec>().unwrap_err().to_string();
            assert!(e.contains(says) && !e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn transforms_read_sixteen_or_twelve_numbers() {
        let m = parse_transform("1 0 0 5\n0 1 0 0\n0 0 1 0\n0 0 0 1").unwrap();
        assert_eq!(m.transform_point3(DVec3::ZERO), DVec3::new(5.0, 0.0, 0.0));
        assert_eq!(parse_transform("1,0,0,5, 0,1,0,0, 0,0,1,0").unwrap(), m);
        assert!(parse_transform("1 0 0").unwrap_err().contains("16 numbers"));
        assert!(parse_transform("1 0 0 0 0 1 0 0 0 0 1 0 1 0 0 1").is_err());
    }
}
