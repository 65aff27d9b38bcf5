//! `mspp slice`: one 2D slice of a volume to PNG at a pixel per voxel, laid out as the viewer's
//! slice views lay it out, for scripts and reports.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use mspp::volume::orient::{SliceAxis, SliceLayout, Window};
use mspp::Volume;

use crate::flags::args::VolumeArgs;

#[derive(Args, Debug)]
pub struct SliceArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    /// x | y | z (across an index axis) or axial | coronal | sagittal (radiological layout
    /// where the file gives the patient's orientation, else the index axes z, y, x).
    #[arg(long, default_value = "axial")]
    pub axis: String,
    /// The slice: its voxel index along the axis across it, in the volume's index order (the
    /// file's, or as `--orient anatomical` placed it; default: the middle one).
    #[arg(long)]
    pub index: Option<u32>,
    /// Grey window LO,HI in physical units (HU for a CT), linear to 0..255 and clamped; or a CT
    /// preset: bone, brain, lung (default: the volume's range as loaded).
    #[arg(long, allow_hyphen_values = true)]
    pub window: Option<String>,
    /// Scale the image to the voxels' physical aspect (bilinear), instead of a pixel per voxel.
    #[arg(long)]
    pub aspect: bool,
    #[arg(long)]
    pub out: PathBuf,
}

/// The window a `--window` value names for `vol`.
pub fn parse_window(s: Option<&str>, vol: &Volume) -> Result<Window> {
    let Some(s) = s else {
        return Ok(Window::full(vol));
    };
    if let Some(w) = Window::preset(s) {
        if !vol.meta.hounsfield {
            bail!(
                "--window {s}: the preset is in Hounsfield units and this volume's values are not \
                 (give --window LO,HI, or --hu if they are)"
            );
        }
        return Ok(w);
    }
    let parts: Vec<&str> = s.split(',').collect();
    let nums: Option<Vec<f64>> = parts.iter().map(|p| p.trim().parse().ok()).collect();
    match nums.as_deref() {
        Some(&[lo, hi]) => Ok(Window::new(lo, hi)?),
        _ => bail!(
            "--window '{s}' must be LO,HI (physical units) or a preset: {}",
            Window::PRESETS.map(|p| p.0).join(", ")
        ),
    }
}

pub fn run(a: &SliceArgs) -> Result<()> {
    let axis: SliceAxis = a.axis.parse()?;
    let vol = a.volume.load()?;
    let window = parse_window(a.window.as_deref(), &vol)?;
    let layout = SliceLayout::of(axis, &vol);
    let index = a.index.unwrap_or(layout.count() / 2);
    let values = layout.values(&vol, index)?;
    let (w, h) = layout.size();
    let grey: Vec<u8> = values.iter().map(|&v| window.grey(&vol, v)).collect();
    let mut img = image::GrayImage::from_raw(w, h, grey).expect("one grey a voxel");
    if a.aspect {
        let r = layout.pixel_aspect();
        let (nw, nh) = if r >= 1.0 {
            ((w as f64 * r).round() as u32, h)
        } else {
            (w, (h as f64 / r).round() as u32)
        };
        if nw > mspp::model::settings::MAX_IMAGE_SIDE || nh > mspp::model::settings::MAX_IMAGE_SIDE
        {
            bail!("--aspect: {nw}x{nh} pixels is too large (the spacing is very uneven)");
        }
        img = image::imageops::resize(&img, nw.max(1), nh.max(1), image::imageops::Triangle);
    }
    img.save(&a.out).map_err(|e| mspp::Error::Image {
        path: a.out.clone(),
        msg: e.to_string(),
    })?;
    Ok(())
}
