//! The viewer's shells: the desktop's window (`desktop`) and the web page's canvas (`web`), each
//! a thin layer that opens a surface and a device, forwards events to the app and presents; the
//! frame loop they share (`window`).

#[cfg(not(target_arch = "wasm32"))]
pub mod desktop;
#[cfg(target_arch = "wasm32")]
mod link;
mod link_files;
#[cfg(target_arch = "wasm32")]
pub mod web;
pub mod window;
