//! Rendering a scene, stage by stage: frame setup decides a frame as data ([`frame`], from the
//! boxes slices are cut from, [`boxes`], and soft shadows' blur kernels, [`blur`]); [`Shared`] GPU resources are built once and any number
//! of [`View`]s each hold one picture's targets, geometry and uniforms, record the plan and read
//! it back ([`readback`]); [`auto`] finds where more slices stop paying; [`queries`] time and
//! count frames. A [`Renderer`] is one shared set with one view: what the tests, the CLI and the
//! bench drive; the viewer adds a second view to compare methods.

pub mod auto;
pub mod blur;
pub mod boxes;
pub mod cache;
pub mod frame;
pub mod key;
pub mod queries;
pub mod readback;
mod renderer;
mod shared;
pub mod slice_layers;
pub mod slice_view;
pub mod stats;
mod view;

pub use renderer::Renderer;
pub use shared::Shared;
pub use stats::FrameStats;
pub use view::{PendingFrame, View};
