//! GPU side of the pipeline: device, uniforms, shaders, textures, geometry and render targets.

pub mod context;
pub mod geometry;
pub mod pipelines;
pub mod shaders;
pub mod targets;
pub mod uniforms;
pub mod volume_texture;

pub use context::{AdapterPreference, GpuContext};
