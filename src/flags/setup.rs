//! One scene from the command line and, where given, a session file: the session's values
//! first, every flag given on the command line over them. `render` and `movie` read it; both
//! can write the result back as a session.

use std::path::Path;

use anyhow::{bail, Context, Result};
use mspp::session::{ContentCheck, Session, Source, ViewState, SESSION_VERSION};
use mspp::{Camera, RenderSettings, Scene, TransferFunction, Volume};

use super::args::{parse_size, Given, MethodArgs, SceneArgs, VolumeArgs};

/// A scene ready to draw, and where it came from.
pub struct Setup {
    pub vol: Volume,
    pub tf: TransferFunction,
    pub scene: Scene,
    /// None for `--method reference` (the CPU ground truth).
    pub settings: Option<RenderSettings>,
    pub size: (u32, u32),
    pub source: Source,
    pub view: ViewState,
    /// Layers over the volume, read and placed (their notes said on stderr).
    pub layers: Vec<mspp::model::layers::Layer>,
}

impl Setup {
    /// The viewer's start on `ctx` with this scene (the default settings for the CPU ground
    /// truth's), framing the volume where `frame`, its workers waking the shell's event loop.
    pub fn app_init(
        self,
        ctx: mspp::gpu::GpuContext,
        frame: bool,
        proxy: winit::event_loop::EventLoopProxy<()>,
    ) -> mspp::app::AppInit {
        mspp::app::AppInit {
            ctx,
            volume: self.vol,
            tf: self.tf,
            scene: self.scene,
            settings: self.settings.unwrap_or_default(),
            source: self.source,
            view: self.view,
            frame,
            layers: self.layers,
            waker: std::sync::Arc::new(move || {
                let _ = proxy.send_event(());
            }),
        }
    }

    /// The scene of the flags over the session at `session`, if any.
    pub fn resolve(
        v: &VolumeArgs,
        s: &SceneArgs,
        m: &MethodArgs,
        session: Option<&Path>,
        given: &Given,
    ) -> Result<Setup> {
        let sess = session.map(Session::load).transpose()?;
        let (vol, source) = match (&sess, session) {
            (Some(sess), Some(path)) => volume_of_session(sess, path, v, given)?,
            _ => (v.load()?, v.source()?),
        };
        let specs = match (&sess, session) {
            (Some(sess), Some(path)) if !given.has("layer") => sess.layers_at(path),
            _ => s.layer.clone(),
        };
        let layers = mspp::model::layers::load_all(&vol, &specs)?;
        for n in layers.iter().flat_map(|l| &l.notes) {
            eprintln!("note: {n}");
        }
        let flag_settings = m.settings();
        let flag_scene = s.scene(m.shadows, &vol)?;
        let size = parse_size(&m.size)?;
        mspp::model::settings::check_image_size(size.0, size.1)?;
        let Some(sess) = sess else {
            flag_scene.check()?;
            return Ok(Setup {
                tf: s.tf(&vol)?,
                vol,
                scene: flag_scene,
                settings: flag_settings,
                size,
                source,
                view: ViewState::default(),
                layers,
            });
        };
        let tf = match given.has("tf") {
            true => s.tf(&vol)?,
            false => sess.transfer_function.clone(),
        };
        let f = flag_scene;
        let over = |id: &str| given.has(id);
        // Flags named as the scene's keys (light, ambient, shading, soft_shadows, shadows) by
        // key; the camera's flag is its orbit alone, its field of view a flag of its own.
        let mut scene = mspp::model::with_given(&sess.scene, &f, |k| k != "camera" && over(k));
        if over("camera") {
            let fov = scene.camera.fov_y;
            scene.camera = Camera {
                fov_y: fov,
                ..f.camera
            };
        }
        if over("fov") {
            scene.camera.fov_y = f.camera.fov_y;
        }
        // The crop and the planes are flags of their own: one given replaces only its part of
        // the session's cut; a TF file given with a cut saved beside it brings that cut.
        let (crop_given, clip_given) = (over("crop") || over("crop_voxels"), over("clip"));
        if crop_given || clip_given {
            let crop = if crop_given {
                f.cut.crop
            } else {
                scene.cut.crop
            };
            let planes = if clip_given {
                f.cut.planes()
            } else {
                scene.cut.planes()
            };
            scene.cut = mspp::model::cut::Cut::new(crop, planes)?;
        } else if over("tf") {
            if let Some(cut) = s.saved_cut()? {
                scene.cut = cut;
            }
        }
        // `--method reference` can only come from the command line (a session holds a GPU
        // method): then there are no settings; else the session's, with the flags given.
        let settings = flag_settings.map(|f| sess.settings.with_given(&f, |id| given.has(id)));
        scene.check()?;
        Ok(Setup {
            vol,
            tf,
            scene,
            settings,
            size: if over("size") {
                size
            } else {
                (sess.size[0], sess.size[1])
            },
            source,
            view: sess.view.clone(),
            layers,
        })
    }

    /// The session of this setup (the volume checked by its content).
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    pub fn session(&self) -> Result<Session> {
        let Some(settings) = self.settings else {
            bail!(
                "--save-session: the reference renderer is not a setting the viewer has; save \
                 the session of a GPU method"
            );
        };
        Ok(Session {
            mspp_session: SESSION_VERSION,
            volume: self.source.clone(),
            content: Some(ContentCheck::of(&self.vol)),
            transfer_function: self.tf.clone(),
            scene: self.scene,
            settings,
            size: [self.size.0, self.size.1],
            view: self.view.clone(),
            layers: self.layers.iter().map(|l| l.spec.clone()).collect(),
        })
    }
}

/// The session's volume, unless the command line names another; its content checked against
/// what the session saw where it was read the same way.
fn volume_of_session(
    sess: &Session,
    path: &Path,
    v: &VolumeArgs,
    given: &Given,
) -> Result<(Volume, Source)> {
    if given.has("volume") {
        return Ok((v.load()?, v.source()?));
    }
    // Reading options given on the command line apply to the session's volume, merged by the
    // source's keys (each a flag's id); only where they change how it is read is the session's
    // content check moot.
    let saved = sess.source_at(path)?;
    let source = mspp::model::with_given(&saved, &v.source()?, |k| given.has(k));
    let reread = source != saved;
    let args = VolumeArgs::from_source(&source);
    let what = args.volume.clone().unwrap_or_else(|| "(embedded)".into());
    let vol = args
        .load()
        .with_context(|| format!("session {}: its volume", path.display()))?;
    if let (Some(check), false) = (&sess.content, reread) {
        check
            .verify(&vol, &what)
            .with_context(|| format!("{}", path.display()))?;
    }
    // The path resolved against the session's folder: what a session saved from this one
    // makes relative to its own.
    Ok((vol, source))
}
