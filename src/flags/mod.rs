//! The command line's vocabulary, shared by the subcommands and both shells (a web page's link is
//! parsed by the same flags): which volume and how to read it, the scene, how a picture is drawn,
//! which flags were given, and the scene they make over a session's (`setup`).

pub mod args;
pub mod setup;
