//! mspp: slice-based volume rendering with volume shadows, after Luo, Lin and Zhang's multi-slice-per-pass
//! (MSPP) algorithm. The pipeline reads like the module list: the model's vocabulary (`model`:
//! scene, cut, transfer function, settings, caps, the image); volume -> GPU texture; camera and
//! light -> slicer -> slice geometry -> frame setup and frame plan (plan, render) -> passes ->
//! targets -> image (gpu, render). Around it: the file store the readers and documents read
//! (`files`), the CPU ground truth (`reference`), metrics, the documents (session, movie), the
//! bench, the distributed renderer and the viewer without a window (`app`).

pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
pub mod distributed;
pub mod error;
pub mod files;
pub mod gpu;
pub mod metrics;
pub mod model;
pub mod movie;
pub mod occupancy;
pub mod plan;
pub mod reference;
pub mod render;
pub mod session;
pub mod slicer;
pub mod volume;

pub use error::{Error, Result};
pub use model::scene::{Camera, Light, Scene};
pub use model::settings::{
    EmptySpace, Integration, LightPrecision, Method, MsppVariant, RenderSettings, ShadowEstimator,
    SliceCount,
};
pub use model::transfer::TransferFunction;
pub use render::{FrameStats, Renderer, Shared, View};
pub use volume::Volume;
