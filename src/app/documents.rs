//! The viewer's documents: the session (where the shown volume came from, its content check,
//! and the session file made of it and read back), the screenshot file and the TF file. Each
//! says how it went as a status line; the app applies what they read.

use std::cell::OnceCell;
use std::path::{Path, PathBuf};

use crate::error::Result;
use crate::model::cut::Cut;
use crate::model::layers::LayerSpec;
use crate::model::transfer::{TfFile, TransferFunction};
use crate::session::{ContentCheck, Session, Source, ViewState, SESSION_VERSION};
use crate::volume::Volume;

use super::Model;

/// What opening a session file comes to.
#[derive(Debug, PartialEq)]
pub enum Opened {
    /// It is of the volume shown: apply it at once.
    Here(Session),
    /// It is of another volume: load that, then apply it.
    Load(Source, Session),
}

/// The shown volume's documents.
pub struct Documents {
    /// Where the shown volume came from.
    source: Source,
    /// Its content check, computed once (a SHA-256 over every voxel) when first asked for.
    content: OnceCell<ContentCheck>,
}

impl Documents {
    /// The documents of a volume read from `source`.
    pub fn new(source: Source) -> Documents {
        Documents {
            source,
            content: OnceCell::new(),
        }
    }

    pub fn source(&self) -> &Source {
        &self.source
    }

    /// Another volume is shown, read from `source` (its content is hashed again when asked).
    pub fn replaced(&mut self, source: Source) {
        *self = Documents::new(source);
    }

    /// The shown volume's content check (hashed once per volume).
    pub fn content(&self, vol: &Volume) -> &ContentCheck {
        self.content.get_or_init(|| ContentCheck::of(vol))
    }

    /// The session of what is shown: the volume's source and content, the model's TF, scene
    /// and settings, the 3D view's size and the slice views' state, and the layers' specs.
    pub fn session(
        &self,
        vol: &Volume,
        model: &Model,
        size: [u32; 2],
        (view, layers): (ViewState, Vec<LayerSpec>),
    ) -> Session {
        Session {
            mspp_session: SESSION_VERSION,
            volume: self.source.clone(),
            content: Some(self.content(vol).clone()),
            transfer_function: model.tf.clone(),
            scene: model.scene,
            settings: model.settings,
            size,
            view,
            layers,
        }
    }

    /// Writes `session` to `path`; the status line.
    pub fn save_session(session: &Session, path: &Path) -> String {
        match session.save(path) {
            Ok(()) => format!("saved session {}", path.display()),
            Err(e) => format!("error: {e}"),
        }
    }

    /// Reads the session at `path`: at once where it is of the volume shown (`vol`), else after
    /// its volume loads. A bad file, or one naming no volume it can find, is an error. Its
    /// layers' paths come resolved (they are relative to the session file).
    pub fn open_session(&self, path: &Path, vol: &Volume) -> Result<Opened> {
        let mut s = Session::load(path)?;
        s.layers = s.layers_at(path);
        let source = s.source_at(path)?;
        let same =
            source == self.source && s.content.as_ref().is_none_or(|c| c == self.content(vol));
        Ok(match same {
            true => Opened::Here(s),
            false => Opened::Load(source, s),
        })
    }

    /// Where a screenshot goes: `path`, else `mspp-TIME.png` in the working directory.
    pub fn screenshot_path(path: Option<PathBuf>) -> PathBuf {
        path.unwrap_or_else(|| {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0);
            PathBuf::from(format!("mspp-{t}.png"))
        })
    }

    /// Writes the picture (or says why there is none) to `path`; the status line.
    pub fn save_screenshot(picture: Result<image::RgbImage>, path: &Path) -> String {
        match picture.map(|img| img.save(path)) {
            Ok(Ok(())) => format!("saved {}", path.display()),
            Ok(Err(e)) => format!("error: screenshot: {e}"),
            Err(e) => format!("error: screenshot: {e}"),
        }
    }

    /// Writes the TF and the cut beside it to `path` as JSON; the status line.
    pub fn save_tf(path: &str, tf: &TransferFunction, cut: &Cut) -> String {
        match std::fs::write(path, TfFile::to_json(tf, Some(cut))) {
            Ok(()) => format!("saved {path}"),
            Err(e) => format!("error: {path}: {e}"),
        }
    }

    /// Reads a TF file (and the cut it carries, if any).
    pub fn load_tf(path: &str) -> Result<TfFile> {
        TfFile::read(Path::new(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::transfer::TransferFunction;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mspp-documents-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    fn setup() -> (Documents, Volume, Model) {
        let source = Source {
            path: Some("synth:blobs".into()),
            synth_size: 16,
            ..Default::default()
        };
        let vol = source.open(None, None).unwrap();
        let model = Model::new(
            Default::default(),
            Default::default(),
            TransferFunction::default_for(vol.modality),
        );
        (Documents::new(source), vol, model)
    }

    #[test]
    fn a_saved_session_opens_at_once_on_its_volume_and_loads_on_another() {
        let (docs, vol, mut model) = setup();
        model.scene.camera.azimuth = 42.0;
        let s = docs.session(&vol, &model, [320, 240], Default::default());
        assert_eq!(s.content.as_ref(), Some(docs.content(&vol)));
        let path = temp("session.json");
        assert!(Documents::save_session(&s, &path).starts_with("saved session"));
        let Opened::Here(back) = docs.open_session(&path, &vol).unwrap() else {
            panic!("the session is of the volume shown");
        };
        assert_eq!((back.scene.camera.azimuth, back.size), (42.0, [320, 240]));
        // Shown another volume, the same file asks for its own.
        let mut other = Documents::new(Source::default());
        other.replaced(Source {
            synth_size: 8,
            ..docs.source().clone()
        });
        match other.open_session(&path, &vol).unwrap() {
            Opened::Load(source, _) => assert_eq!(source, *docs.source()),
            Opened::Here(_) => panic!("another volume's session applied at once"),
        }
        assert!(docs.open_session(&temp("none.json"), &vol).is_err());
    }

    #[test]
    fn a_tf_file_keeps_the_tf_and_the_cut() {
        let (_, _, model) = setup();
        let path = temp("tf.json");
        let path = path.to_str().unwrap();
        let cut = Cut::default();
        assert_eq!(
            Documents::save_tf(path, &model.tf, &cut),
            format!("saved {path}")
        );
        let back = Documents::load_tf(path).unwrap();
        assert_eq!(back.tf, model.tf);
        assert!(Documents::load_tf("/no/such/tf.json").is_err());
    }

    #[test]
    fn a_screenshot_goes_where_it_is_asked_or_to_a_timed_name() {
        let named = Documents::screenshot_path(Some("x.png".into()));
        assert_eq!(named, PathBuf::from("x.png"));
        let timed = Documents::screenshot_path(None).display().to_string();
        assert!(
            timed.starts_with("mspp-") && timed.ends_with(".png"),
            "{timed}"
        );
        let path = temp("shot.png");
        let img = image::RgbImage::new(2, 2);
        assert!(Documents::save_screenshot(Ok(img), &path).starts_with("saved"));
        let none = Err(crate::Error::Gpu("no picture".into()));
        assert!(Documents::save_screenshot(none, &path).starts_with("error: screenshot"));
    }
}
