//! The `mspp` command line: subcommands over the library's `Renderer`.

pub mod args;
pub mod bench;
pub mod distributed;
pub mod info;
pub mod movie;
pub mod render;
pub mod setup;
pub mod slice;
pub mod view;
