//! The scene model's vocabulary, as `docs/scene-model.md` defines it and every renderer reads it:
//! the scene (camera, light, shading), the cut, the transfer function and its file, what a frame
//! is asked to draw (settings), what a device can do (caps), and the 8-bit image a frame ends in.
//! Nothing here knows a GPU object or draws a pass.

pub mod caps;
pub mod cut;
pub mod image;
pub mod scene;
pub mod settings;
pub mod transfer;
