//! mspp: slice-based volume rendering with volume shadows, after Luo, Lin and Zhang's multi-slice-per-pass
//! (MSPP) algorithm. The pipeline reads like the module list: volume -> GPU texture; camera and
//! light (scene) -> slicer -> slice geometry -> frame setup and frame plan (settings, caps, plan,
//! render) -> passes -> targets -> image (gpu, metrics).

pub mod app;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
pub mod caps;
pub mod cut;
pub mod distributed;
pub mod error;
pub mod gpu;
pub mod guard;
pub mod metrics;
pub mod movie;
pub mod occupancy;
pub mod plan;
pub mod reference;
pub mod render;
pub mod scene;
pub mod session;
pub mod settings;
pub mod slicer;
pub mod transfer;
pub mod volume;
#[cfg(target_arch = "wasm32")]
mod wasm_libc;

pub use error::{Error, Result};
pub use render::{FrameStats, Renderer, Shared, View};
pub use scene::{Camera, Light, Scene};
pub use settings::{
    EmptySpace, Integration, LightPrecision, Method, MsppVariant, RenderSettings, ShadowEstimator,
    SliceCount,
};
pub use transfer::TransferFunction;
pub use volume::Volume;
