//! Command-line flags shared by the subcommands: which volume, how to read it, the scene, how
//! a picture is drawn (`render`, `movie`), and which of them the command line gave.

use anyhow::{bail, Context, Result};
use clap::parser::ValueSource;
use clap::Args;
use mspp::model::cut::{ClipPlane, Cut};
pub use mspp::model::settings::on_off;
use mspp::model::transfer::TfFile;
use mspp::session::Source;
use mspp::{Camera, Light, Method, RenderSettings, Scene, TransferFunction, Volume};

/// The volume to load and how.
#[derive(Args, Clone, Debug)]
pub struct VolumeArgs {
    /// A volume file (NRRD .nrrd/.nhdr, MetaImage .mhd/.mha, NIfTI .nii/.nii.gz/.hdr, a DICOM
    /// file or folder, a TIFF stack, headerless .raw), `synth:NAME` (blobs, sphere,
    /// marschner-lobb, thin, zero), or nothing for the embedded MRI head.
    pub volume: Option<String>,
    /// Dims NXxNYxNZ of a headerless .raw (default: from a NAME_XxYxZ_TYPE.raw file name).
    #[arg(long)]
    pub dims: Option<String>,
    /// Voxel type of a headerless .raw: u8, i8, u16, i16, u32, i32, u64, i64, f32, f64 (default:
    /// from the file name, else u8).
    #[arg(long)]
    pub dtype: Option<String>,
    /// Voxel spacing SX,SY,SZ (default: the file's, else 1,1,1).
    #[arg(long)]
    pub spacing: Option<String>,
    /// Values mapped to 0..1, LO,HI, in the file's physical units after its rescale (default:
    /// uint8 0..255, else the data's min..max); may be negative, e.g. HU: --range -1000,2000.
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// A headerless .raw is big-endian.
    #[arg(long)]
    pub big_endian: bool,
    /// The values are Hounsfield units (DICOM CTs say so themselves): the CT presets then
    /// place their points in HU, whatever the stored range.
    #[arg(long)]
    pub hu: bool,
    /// DICOM: the SeriesInstanceUID to load where a folder holds several (default: the
    /// largest).
    #[arg(long)]
    pub series: Option<String>,
    /// Average NxNxN blocks (for volumes over the GPU's 3D-texture limit).
    #[arg(long, default_value_t = 1)]
    pub downsample: u32,
    /// Voxels along the longest side of a synthetic volume.
    #[arg(long, default_value_t = 64)]
    pub synth_size: u32,
    /// How the volume is placed in the world: index (its index axes along X, Y, Z; the
    /// default but in the viewer) or anatomical (where the file gives the patient's
    /// orientation: superior up, the face toward the eye at azimuth 0; the viewer's default).
    #[arg(long)]
    pub orient: Option<String>,
}

/// Camera, light and TF.
#[derive(Args, Clone, Debug)]
pub struct SceneArgs {
    /// Camera orbit AZ,EL,DIST (degrees, world units).
    #[arg(long, default_value_t = camera_default(), allow_hyphen_values = true)]
    pub camera: String,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = Camera::default().fov_y)]
    pub fov: f64,
    /// Light direction AZ,EL (degrees; the vector points toward the light).
    #[arg(long, default_value_t = light_default(), allow_hyphen_values = true)]
    pub light: String,
    /// Ambient term a in [0, 1].
    #[arg(long, default_value_t = Scene::default().ambient)]
    pub ambient: f64,
    /// Local shading S in [0, 1]: surfaces lit by their gradient (Blinn-Phong), blended with the
    /// volumetric light by edge strength (0: none).
    #[arg(long, default_value_t = Scene::default().shading, allow_hyphen_values = true)]
    pub shading: f64,
    /// Soft shadows: R >= 0, the spread (world units) of a shadow edge after the light crossed
    /// one world unit, the box's longest side (0: hard shadows).
    #[arg(long, default_value_t = Scene::default().soft_shadows, allow_hyphen_values = true)]
    pub soft_shadows: f64,
    /// TF preset (synthetic, ct-bone, ct-skin, mri, gray, opaque) or a JSON file (one the
    /// viewer saved carries its cut too, used unless --crop, --crop-voxels or --clip is given).
    #[arg(long)]
    pub tf: Option<String>,
    /// Keep only X0,X1,Y0,Y1,Z0,Z1 of the volume: fractions along its index axes (0..1, each
    /// pair ascending). Outside, nothing absorbs or emits, for the eye and for the light.
    #[arg(long, allow_hyphen_values = true)]
    pub crop: Option<String>,
    /// The crop in voxels: I0,I1,J0,J1,K0,K1, voxel faces (0..dims along each index axis).
    #[arg(long, allow_hyphen_values = true)]
    pub crop_voxels: Option<String>,
    /// A clip plane PX,PY,PZ,NX,NY,NZ: a point and a normal in texture coordinates (0..1 across
    /// the volume along each index axis), keeping the side the normal points to. Up to six.
    #[arg(long, allow_hyphen_values = true)]
    pub clip: Vec<String>,
    /// A layer over the volume, up to three: FILE[,tf=TF][,labels=TABLE][,kind=labels|scalar]
    /// [,range=LO:HI][,opacity=F][,transform=M.txt][,cut=off][,iso=20%:57...]. A segmentation,
    /// an atlas (labels through their table) or a scalar (a dose, PET: through its TF, else the 'wash' preset),
    /// placed on the volume by the files' patient coordinates (index to index where either has
    /// none); one sum for the eye and the light, so layers shadow each other. iso= sets the
    /// slice views' iso lines of a scalar layer (in its units, or % of its range's maximum).
    #[arg(long = "layer", value_name = "FILE[,KEY=VALUE...]", value_parser = parse_layer)]
    pub layer: Vec<mspp::model::layers::LayerSpec>,
}

pub fn parse_layer(s: &str) -> std::result::Result<mspp::model::layers::LayerSpec, String> {
    s.parse().map_err(|e: mspp::Error| e.to_string())
}

/// The scene model's camera as `--camera` writes it (its one definition is `Camera::default`).
fn camera_default() -> String {
    let c = Camera::default();
    format!("{},{},{}", c.azimuth, c.elevation, c.distance)
}

/// The scene model's light as `--light` writes it (`Light::default`).
fn light_default() -> String {
    let l = Light::default();
    format!("{},{}", l.azimuth, l.elevation)
}

fn floats<const N: usize>(s: &str, what: &str) -> Result<[f64; N]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} '{s}' must be {N} comma-separated numbers"))?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        bail!("{what} '{s}' must be {N} comma-separated finite numbers");
    }
    Ok(v.try_into().unwrap())
}

impl VolumeArgs {
    /// The volume, its file's notes on stderr (a 4-D file's first volume, another series ...).
    pub fn load(&self) -> Result<Volume> {
        let v = self.load_quiet()?;
        for n in &v.meta.notes {
            eprintln!("note: {n}");
        }
        Ok(v)
    }

    /// The volume, saying nothing.
    pub fn load_quiet(&self) -> Result<Volume> {
        self.load_part(None)
    }

    /// Slab k of K of the volume (`--distributed`): a file's own layers read alone where its
    /// format allows, a built-in volume cut in memory. Nothing said.
    pub fn load_part(&self, part: Option<(u32, u32)>) -> Result<Volume> {
        Ok(self.source()?.open(part, None)?)
    }

    /// These options as a session records them.
    pub fn source(&self) -> Result<Source> {
        Ok(Source {
            path: self.volume.clone(),
            dims: self.dims.clone(),
            dtype: self.dtype.clone(),
            big_endian: self.big_endian,
            spacing: self
                .spacing
                .as_deref()
                .map(|s| floats::<3>(s, "--spacing"))
                .transpose()?,
            range: self
                .range
                .as_deref()
                .map(|s| floats::<2>(s, "--range"))
                .transpose()?,
            hu: self.hu,
            series: self.series.clone(),
            downsample: self.downsample,
            synth_size: self.synth_size,
            orient: self.orient.as_deref().unwrap_or("index").parse()?,
        })
    }

    /// The options a session recorded (its path resolved: [`mspp::session::Session::source_at`]),
    /// as the command line would give them.
    pub fn from_source(s: &Source) -> VolumeArgs {
        let list = |v: &[f64]| v.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
        VolumeArgs {
            volume: s.path.clone(),
            dims: s.dims.clone(),
            dtype: s.dtype.clone(),
            spacing: s.spacing.as_ref().map(|v| list(v)),
            range: s.range.as_ref().map(|v| list(v)),
            big_endian: s.big_endian,
            hu: s.hu,
            series: s.series.clone(),
            downsample: s.downsample,
            synth_size: s.synth_size,
            orient: Some(s.orient.name().into()),
        }
    }
}

impl SceneArgs {
    /// The scene of these flags for `vol` (whose dims a crop in voxels is given in), not yet
    /// checked against the model's ranges.
    pub fn scene(&self, shadows: bool, vol: &Volume) -> Result<Scene> {
        let c = floats::<3>(&self.camera, "--camera")?;
        let l = floats::<2>(&self.light, "--light")?;
        // Its ranges are the model's, checked once for the scene the flags make over a session
        // (`Scene::check`, in `Setup::resolve`).
        Ok(Scene {
            camera: Camera {
                azimuth: c[0],
                elevation: c[1],
                distance: c[2],
                fov_y: self.fov,
            },
            light: Light {
                azimuth: l[0],
                elevation: l[1],
            },
            ambient: self.ambient,
            shadows,
            cut: self.cut(vol.whole_dims())?,
            shading: self.shading,
            soft_shadows: self.soft_shadows,
            ..Scene::default()
        })
    }

    /// The kept region: --crop or --crop-voxels and every --clip, else the cut a --tf file
    /// saved by the viewer carries, else the whole volume. Each bad value is one error naming
    /// its option.
    pub fn cut(&self, dims: [u32; 3]) -> Result<Cut> {
        let flags = self.crop.is_some() || self.crop_voxels.is_some() || !self.clip.is_empty();
        if !flags {
            if let Some(cut) = self.saved_cut()? {
                return Ok(cut);
            }
        }
        let crop = match (&self.crop, &self.crop_voxels) {
            (Some(_), Some(_)) => bail!("--crop-voxels: give --crop or --crop-voxels, not both"),
            (Some(c), None) => floats::<6>(c, "--crop")?,
            (None, Some(v)) => {
                let f = floats::<6>(v, "--crop-voxels")?;
                std::array::from_fn(|i| f[i] / dims[i / 2] as f64)
            }
            (None, None) => Cut::default().crop,
        };
        let what = if self.crop_voxels.is_some() {
            "--crop-voxels"
        } else {
            "--crop"
        };
        let mut cut = Cut::new(crop, &[]).context(what)?;
        for (i, c) in self.clip.iter().enumerate() {
            let v = floats::<6>(c, "--clip")?;
            let plane = ClipPlane::new([v[0], v[1], v[2]], [v[3], v[4], v[5]])
                .with_context(|| format!("--clip '{c}'"))?;
            cut.push(plane)
                .with_context(|| format!("--clip '{c}' (the {}th)", i + 1))?;
        }
        Ok(cut)
    }

    /// The cut a `--tf` file the viewer saved carries, if it is one.
    pub fn saved_cut(&self) -> Result<Option<Cut>> {
        self.tf.as_deref().map_or(Ok(None), saved_cut)
    }

    pub fn tf(&self, vol: &Volume) -> Result<TransferFunction> {
        Ok(TransferFunction::for_volume(self.tf.as_deref(), vol)?)
    }
}

/// The cut a TF file the viewer saved carries (`"cut"` beside the TF's `"points"`): None for a
/// preset, an unknown name (which `--tf` refuses itself) or a file without one; an error for a
/// file that cannot be read or whose cut is bad.
fn saved_cut(tf: &str) -> Result<Option<Cut>> {
    if !TransferFunction::names_file(tf) {
        return Ok(None);
    }
    Ok(TfFile::read(std::path::Path::new(tf))
        .with_context(|| format!("--tf {tf}"))?
        .cut)
}

pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size '{s}' must look like WxH"))?;
    Ok((
        w.trim()
            .parse()
            .with_context(|| format!("--size '{s}': bad width"))?,
        h.trim()
            .parse()
            .with_context(|| format!("--size '{s}': bad height"))?,
    ))
}

/// Which flags the command line gave (rather than left to their defaults).
#[derive(Clone, Default)]
pub struct Given(Option<clap::ArgMatches>);

impl Given {
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    pub fn new(m: &clap::ArgMatches) -> Given {
        Given(Some(m.clone()))
    }

    pub fn has(&self, id: &str) -> bool {
        self.0.as_ref().is_some_and(|m| {
            m.try_contains_id(id).unwrap_or(false)
                && m.value_source(id) == Some(ValueSource::CommandLine)
        })
    }
}

/// What `--method` names: a GPU method (its names are [`Method`]'s), or the CPU ground truth,
/// which draws without frame settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Drawer {
    Gpu(Method),
    Reference,
}

impl std::str::FromStr for Drawer {
    type Err = mspp::Error;
    fn from_str(s: &str) -> mspp::Result<Drawer> {
        match s {
            "reference" => Ok(Drawer::Reference),
            _ => Ok(Drawer::Gpu(s.parse()?)),
        }
    }
}

impl std::fmt::Display for Drawer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Drawer::Gpu(m) => m.fmt(f),
            Drawer::Reference => f.write_str("reference"),
        }
    }
}

/// How a picture is drawn: method, the frame's settings (each defined once, in
/// [`RenderSettings`]), shadows and size (shared by `render`, `movie`, the viewer and a page's
/// link).
#[derive(Args, Debug, Clone)]
pub struct MethodArgs {
    /// view-aligned | half-angle | mspp | light-volume | reference (the CPU ground truth).
    #[arg(long, default_value_t = Drawer::Gpu(Method::default()))]
    pub method: Drawer,
    #[command(flatten)]
    pub frame: RenderSettings,
    /// on | off.
    #[arg(long, value_name = "on|off", default_value = "on", value_parser = on_off,
          action = clap::ArgAction::Set)]
    pub shadows: bool,
    /// Image size WxH.
    #[arg(long, default_value = "800x600")]
    pub size: String,
}

impl MethodArgs {
    /// Every flag at its default.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    pub fn defaults() -> MethodArgs {
        #[derive(clap::Parser)]
        struct Only {
            #[command(flatten)]
            m: MethodArgs,
        }
        <Only as clap::Parser>::parse_from(["mspp"]).m
    }

    /// The frame's settings; None for the CPU ground truth (`--method reference`).
    pub fn settings(&self) -> Option<RenderSettings> {
        match self.method {
            Drawer::Gpu(method) => Some(RenderSettings {
                method,
                ..self.frame
            }),
            Drawer::Reference => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session's volume is merged with the reading flags given by the source's keys
    /// (`model::with_given`): every key but the path (which `volume`, the positional, replaces
    /// whole) must be a flag's id.
    #[test]
    fn source_keys_are_reading_flag_ids() {
        let cmd = VolumeArgs::augment_args(clap::Command::new("t"));
        let ids: Vec<String> = cmd
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .collect();
        let json = serde_json::to_value(Source::default()).unwrap();
        for key in json.as_object().unwrap().keys().filter(|k| *k != "path") {
            assert!(ids.contains(key), "{key} is no flag id: {ids:?}");
        }
    }
}
