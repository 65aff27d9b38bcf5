//! The `mspp` subcommands over the library's `Renderer`: each reads its flags (`crate::flags`),
//! does its one job, and the viewer's hands its scene to the desktop shell (`crate::shell`).

#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod distributed;
#[cfg(not(target_arch = "wasm32"))]
pub mod info;
#[cfg(not(target_arch = "wasm32"))]
pub mod movie;
#[cfg(not(target_arch = "wasm32"))]
pub mod pictures;
#[cfg(not(target_arch = "wasm32"))]
pub mod render;
#[cfg(not(target_arch = "wasm32"))]
pub mod slice;
#[cfg(not(target_arch = "wasm32"))]
pub mod view;
