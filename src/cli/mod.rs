//! The `mspp` command line: subcommands over the library's `Renderer`.

pub mod args;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod distributed;
#[cfg(not(target_arch = "wasm32"))]
pub mod info;
#[cfg(not(target_arch = "wasm32"))]
pub mod movie;
#[cfg(not(target_arch = "wasm32"))]
pub mod render;
pub mod setup;
#[cfg(not(target_arch = "wasm32"))]
pub mod slice;
#[cfg(not(target_arch = "wasm32"))]
pub mod view;
#[cfg(target_arch = "wasm32")]
pub mod web;
pub mod window;
