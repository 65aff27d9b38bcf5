//! What a picture depends on, as one key: equal keys, the same picture. The ground truth, the
//! `--slices auto` probe's cache and the viewer's "is the frame on show still right" all ask it.

use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;

/// The volume (by how many were uploaded before it, so a new file is a new key), the TF, the
/// scene, the image size and, for a GPU frame, its settings (None: the ground truth, which no
/// setting changes).
#[derive(Clone, Debug, PartialEq)]
pub struct PictureKey {
    pub volume: u64,
    pub tf: TransferFunction,
    pub scene: Scene,
    pub settings: Option<RenderSettings>,
    pub size: [u32; 2],
}
