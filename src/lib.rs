//! mspp: slice-based volume rendering with volume shadows, after Luo, Lin and Zhang's multi-slice-per-pass
//! (MSPP) algorithm. The pipeline reads like the module list: volume -> GPU texture; camera and
//! light -> slicer -> slice geometry -> frame plan (methods) -> passes -> targets -> image.

pub mod app;
pub mod bench;
pub mod distributed;
pub mod error;
pub mod gpu;
pub mod guard;
pub mod methods;
pub mod metrics;
pub mod occupancy;
pub mod plan;
pub mod reference;
pub mod renderer;
pub mod scene;
pub mod slicer;
pub mod transfer;
pub mod volume;

pub use error::{Error, Result};
pub use methods::{
    EmptySpace, FrameStats, Integration, LightPrecision, Method, MsppVariant, RenderSettings,
    ShadowEstimator, SliceCount,
};
pub use renderer::{Renderer, Shared, View};
pub use scene::{Camera, Light, Scene};
pub use transfer::TransferFunction;
pub use volume::Volume;
