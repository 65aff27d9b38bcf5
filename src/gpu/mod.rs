//! GPU side of the pipeline: device, uniforms, shaders, textures, geometry, render targets, the
//! recorder that turns a frame plan into passes, and readback.

pub mod context;
pub mod encoder;
pub mod geometry;
pub mod layer_textures;
pub mod light_volume;
pub mod pipelines;
pub mod readback;
pub mod shaders;
pub mod targets;
pub mod uniforms;
pub mod volume_texture;

pub use context::{AdapterPreference, GpuContext};
