//! The `mspp` command line: subcommands over the library's `Renderer`.

pub mod args;
pub mod render;
pub mod view;
