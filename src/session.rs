//! Sessions: everything a person set up around a volume (where it came from and how it was
//! read, TF, camera, light, cut, shading, method settings, layout, window and crosshair) as one
//! versioned JSON file, so that the viewer, `mspp render` and `mspp movie` open the same scene.
//! The volume is named by path, with a content check that says when the file changed.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Error, Result};
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;
use crate::volume::Volume;
use crate::Scene;

/// The one session format this build reads and writes.
pub const SESSION_VERSION: u32 = 1;

/// Where the volume came from and how it was read: the command line's volume options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Source {
    /// A file or DICOM folder (relative to the session file where it lies below or beside it),
    /// `synth:NAME`, or none for the embedded MRI head.
    pub path: Option<String>,
    /// Headerless raw: dims `NXxNYxNZ`, voxel type, byte order.
    pub dims: Option<String>,
    pub dtype: Option<String>,
    pub big_endian: bool,
    pub spacing: Option<[f64; 3]>,
    /// Physical values mapped to 0..1.
    pub range: Option<[f64; 2]>,
    pub hu: bool,
    pub series: Option<String>,
    /// Block averaging (1: none).
    pub downsample: u32,
    /// Voxels along a synthetic volume's longest side.
    pub synth_size: u32,
    /// Whether the volume is shown as a radiologist expects (`anatomical`: superior up, the
    /// face toward the eye) or in its index axes (`index`).
    pub orient: Orient,
}

impl Default for Source {
    /// The embedded MRI head, as read with no options.
    fn default() -> Self {
        Source {
            path: None,
            dims: None,
            dtype: None,
            big_endian: false,
            spacing: None,
            range: None,
            hu: false,
            series: None,
            downsample: 1,
            synth_size: 64,
            orient: Orient::Index,
        }
    }
}

impl Source {
    /// A file read with its header's values, placed as `orient` says.
    pub fn file(path: &Path, orient: Orient) -> Source {
        Source {
            path: Some(path.display().to_string()),
            orient,
            ..Source::default()
        }
    }
}

impl Source {
    /// The volume these options read: the embedded MRI head, a synthetic volume or a file
    /// (slab k of K where `part` says, read alone where its format allows), downsampled and
    /// placed as `orient` says; `read` counts a file's bytes as they come.
    pub fn open(
        &self,
        part: Option<(u32, u32)>,
        read: Option<&std::sync::atomic::AtomicU64>,
    ) -> Result<Volume> {
        use crate::volume::formats::{self, raw, LoadOptions};
        let n = self.downsample;
        if n == 0 {
            return Err(Error::BadDownsample(0));
        }
        if part.is_some() && self.orient == Orient::Anatomical {
            return Err(Error::Parse(
                "--orient anatomical: slabs on ranks keep the index axes (give --orient index)"
                    .into(),
            ));
        }
        let vol = match self.path.as_deref() {
            None => raw::embedded_default().downsample(n)?,
            Some(s) if s.starts_with("synth:") => {
                let name = &s[6..];
                if self.synth_size == 0 || self.synth_size > 1024 {
                    return Err(Error::Parse("--synth-size must be in 1..=1024".into()));
                }
                crate::volume::synthetic::by_name(name, self.synth_size)
                    .ok_or_else(|| {
                        Error::Parse(format!(
                            "unknown synthetic volume '{name}' (known: {})",
                            crate::volume::synthetic::NAMES.join(", ")
                        ))
                    })?
                    .downsample(n)?
            }
            Some(path) => {
                let opts = LoadOptions {
                    dims: self.dims.as_deref().map(raw::parse_dims).transpose()?,
                    dtype: self.dtype.as_deref().map(str::parse).transpose()?,
                    spacing: self.spacing,
                    range: self.range.map(|[a, b]| (a, b)),
                    big_endian: self.big_endian,
                    downsample: Some(n),
                    hu: self.hu,
                    series: self.series.clone(),
                    part,
                };
                return Ok(self
                    .orient
                    .apply(formats::open(Path::new(path), &opts, read)?));
            }
        };
        Ok(match part {
            Some((k, parts)) => vol.slab(k, parts)?,
            None => self.orient.apply(vol),
        })
    }
}

/// How a volume's index axes are placed in the world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Orient {
    /// Index axes along world X, Y, Z, as the scene model places them.
    #[default]
    Index,
    /// Where the file gives the patient's orientation: the index axes permuted and mirrored to
    /// the patient's Left, Superior and Anterior (world X, Y up, Z toward the eye at azimuth
    /// 0); else as `Index`.
    Anatomical,
}

impl std::str::FromStr for Orient {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "index" => Ok(Orient::Index),
            "anatomical" => Ok(Orient::Anatomical),
            _ => Err(Error::Parse(format!(
                "unknown orientation '{s}' (index, anatomical)"
            ))),
        }
    }
}

impl Orient {
    /// The name `FromStr` reads.
    pub fn name(self) -> &'static str {
        match self {
            Orient::Index => "index",
            Orient::Anatomical => "anatomical",
        }
    }

    /// `vol` placed in the world this way.
    pub fn apply(self, vol: Volume) -> Volume {
        match (self, crate::volume::orient::Anatomy::of(&vol.meta)) {
            (Orient::Anatomical, Some(a)) if vol.part.is_none() => {
                if a.is_display() {
                    vol
                } else {
                    vol.reoriented(a.display_axes())
                }
            }
            _ => vol,
        }
    }
}

/// What the loaded volume was: its dims and a SHA-256 of its normalised values, value range,
/// spacing and directions (so a changed file, or the same file read with other options, is
/// noticed, whatever its format).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContentCheck {
    pub dims: [u32; 3],
    pub sha256: String,
}

impl ContentCheck {
    pub fn of(vol: &Volume) -> ContentCheck {
        let mut h = Sha256::new();
        for d in vol.dims {
            h.update(d.to_le_bytes());
        }
        // What the values mean and where they lie, beside the values: a re-export with another
        // rescale or spacing normalises to the same values but is another volume.
        let (lo, hi) = vol.range;
        for v in [lo, hi].iter().chain(&vol.spacing) {
            h.update(v.to_le_bytes());
        }
        for row in vol.meta.directions.iter().flatten() {
            for v in row {
                h.update(v.to_le_bytes());
            }
        }
        // f32 is little-endian on every target wgpu runs on; bytes are hashed as stored.
        h.update(bytemuck::cast_slice::<f32, u8>(&vol.values));
        let digest = h.finalize();
        ContentCheck {
            dims: vol.dims,
            sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
        }
    }

    /// An error naming what changed, where `vol` is not what the session saw.
    pub fn verify(&self, vol: &Volume, what: &str) -> Result<()> {
        let now = ContentCheck::of(vol);
        if now.dims != self.dims {
            return Err(Error::Session(format!(
                "the volume {what} changed since the session was saved: it is {}x{}x{}, the session's was {}x{}x{}",
                now.dims[0], now.dims[1], now.dims[2], self.dims[0], self.dims[1], self.dims[2]
            )));
        }
        if now.sha256 != self.sha256 {
            return Err(Error::Session(format!(
                "the volume {what} changed since the session was saved (same dims, other voxel values)"
            )));
        }
        Ok(())
    }
}

/// What the central area shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Layout {
    /// The 3D view alone.
    ThreeD,
    /// 2x2: the 3D view and axial on top, coronal and sagittal below.
    Quad,
    /// One slice view (0 axial, 1 coronal, 2 sagittal) filling the area.
    One(usize),
}

impl Layout {
    pub const ALL: [Layout; 5] = [
        Layout::ThreeD,
        Layout::Quad,
        Layout::One(0),
        Layout::One(1),
        Layout::One(2),
    ];

    pub fn name(self) -> &'static str {
        match self {
            Layout::ThreeD => "3d",
            Layout::Quad => "quad",
            Layout::One(k) => crate::volume::orient::SliceAxis::ANATOMICAL[k.min(2)].name(),
        }
    }

    /// Whether slice views are shown.
    pub fn has_slices(self) -> bool {
        self != Layout::ThreeD
    }
}

impl std::str::FromStr for Layout {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Layout::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| {
                Error::Parse(format!(
                    "unknown layout '{s}' ({})",
                    Layout::ALL.map(Layout::name).join(", ")
                ))
            })
    }
}

impl From<Layout> for String {
    fn from(l: Layout) -> String {
        l.name().into()
    }
}

impl TryFrom<String> for Layout {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

/// The viewer's arrangement: which views, and the 2D views' window and crosshair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewState {
    /// `3d`, `quad`, `axial`, `coronal` or `sagittal` in the file.
    pub layout: Layout,
    /// The slice views' grey window LO,HI in physical units (None: the volume's range).
    pub window: Option<[f64; 2]>,
    /// The voxel the slice views cross at (None: the middle).
    pub crosshair: Option<[u32; 3]>,
}

impl Default for ViewState {
    fn default() -> Self {
        ViewState {
            layout: Layout::ThreeD,
            window: None,
            crosshair: None,
        }
    }
}

/// One session file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Session {
    /// The format's version: [`SESSION_VERSION`].
    pub mspp_session: u32,
    pub volume: Source,
    /// What the loaded volume was (None: not checked).
    #[serde(default)]
    pub content: Option<ContentCheck>,
    pub transfer_function: TransferFunction,
    pub scene: Scene,
    pub settings: RenderSettings,
    /// The 3D picture's size in pixels, WxH.
    pub size: [u32; 2],
    #[serde(default)]
    pub view: ViewState,
    /// Layers over the volume (scene model, "Layers"), as their specs: files, TFs or tables,
    /// opacity, uncut. Left out where there are none (a session without layers reads as before).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub layers: Vec<crate::model::layers::LayerSpec>,
}

impl Session {
    /// Reads and checks a session file: one error naming the file and what is wrong.
    pub fn load(path: &Path) -> Result<Session> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Session::from_json(&text).map_err(|e| match e {
            Error::Session(m) => Error::Session(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// Parses and checks session JSON (the version first, so a newer file says so rather than
    /// naming a field it does not know).
    pub fn from_json(text: &str) -> Result<Session> {
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| Error::Session(format!("not a session file (bad JSON: {e})")))?;
        match v.get("mspp_session").map(|x| x.as_u64()) {
            None => {
                return Err(Error::Session(
                    "not a session file (no \"mspp_session\" version)".into(),
                ))
            }
            Some(Some(n)) if n == SESSION_VERSION as u64 => {}
            Some(n) => {
                return Err(Error::Session(format!(
                    "session version {} is not one this build reads (it reads {SESSION_VERSION})",
                    n.map_or("?".to_string(), |n| n.to_string())
                )))
            }
        }
        let s: Session = serde_json::from_value(v).map_err(|e| Error::Session(e.to_string()))?;
        s.check()?;
        s.transfer_function
            .validate()
            .map_err(|e| Error::Session(e.to_string()))?;
        Ok(s)
    }

    /// The values a session may hold: the model's checks of its scene and picture size, and the
    /// session's own (the slice window, the volume's reading options).
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Session(m));
        // The scene's ranges are the model's, checked as every renderer's scene is.
        self.scene
            .check()
            .map_err(|e| Error::Session(e.to_string()))?;
        let [w, h] = self.size;
        crate::model::settings::check_image_size(w, h)
            .map_err(|e| Error::Session(e.to_string()))?;
        if let Some([lo, hi]) = self.view.window {
            crate::volume::orient::Window::new(lo, hi)
                .map_err(|e| Error::Session(e.to_string()))?;
        }
        if self.volume.downsample == 0 {
            return bad("volume downsample must be at least 1".into());
        }
        Ok(())
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a session always serialises")
    }

    /// Writes the session, its volume path made relative to the session file's folder where
    /// the volume lies inside it (so a folder of both can be moved or sent).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut s = self.clone();
        if let Some(p) = s
            .volume
            .path
            .as_deref()
            .filter(|p| !p.starts_with("synth:"))
        {
            s.volume.path = Some(relative_to(Path::new(p), path));
        }
        s.layers = s
            .layers
            .iter()
            .map(|l| l.map_paths(|f| PathBuf::from(relative_to(f, path))))
            .collect();
        std::fs::write(path, s.to_json() + "\n").map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// The session's source as the session file at `session` names it, its path resolved
    /// (relative paths are relative to the session's folder); a volume file that is not there
    /// is an error naming both.
    pub fn source_at(&self, session: &Path) -> Result<Source> {
        let mut source = self.volume.clone();
        if let Some(p) = self.volume_path(session) {
            if !p.exists() {
                return Err(Error::Session(format!(
                    "{}: its volume {} is missing",
                    session.display(),
                    p.display()
                )));
            }
            source.path = Some(p.display().to_string());
        }
        Ok(source)
    }

    /// The layers as the session file at `session` names them, their paths resolved (relative
    /// to its folder).
    pub fn layers_at(&self, session: &Path) -> Vec<crate::model::layers::LayerSpec> {
        let dir = session.parent().unwrap_or(Path::new("."));
        self.layers
            .iter()
            .map(|l| {
                l.map_paths(|f| {
                    if f.is_absolute() {
                        f.to_path_buf()
                    } else {
                        dir.join(f)
                    }
                })
            })
            .collect()
    }

    /// The volume's file as the session file at `session` names it, resolved; None for the
    /// embedded or a synthetic volume.
    fn volume_path(&self, session: &Path) -> Option<PathBuf> {
        let p = self.volume.path.as_deref()?;
        if p.starts_with("synth:") {
            return None;
        }
        let p = Path::new(p);
        Some(if p.is_absolute() {
            p.to_path_buf()
        } else {
            session.parent().unwrap_or(Path::new(".")).join(p)
        })
    }
}

/// `file` as seen from the folder of `session`: relative where it lies inside that folder,
/// else absolute.
fn relative_to(file: &Path, session: &Path) -> String {
    // Real paths (links and `..` resolved) where they exist, so "inside the folder" means it.
    let real = |p: &Path| {
        std::fs::canonicalize(p)
            .or_else(|_| std::path::absolute(p))
            .unwrap_or_else(|_| p.to_path_buf())
    };
    let f = real(file);
    let dir = session
        .parent()
        .map(|d| {
            real(if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            })
        })
        .unwrap_or_default();
    match f.strip_prefix(&dir) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => f.display().to_string(),
    }
}
