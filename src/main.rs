//! `mspp`: render, view and benchmark volumes with view-aligned, half-angle and MSPP slicing.

mod cli;
mod flags;
mod shell;

#[cfg(not(target_arch = "wasm32"))]
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

/// In a web page (`scripts/web.sh`): the viewer in the page's canvas, its scene from the link.
#[cfg(target_arch = "wasm32")]
fn main() {
    shell::web::start();
}

#[cfg(not(target_arch = "wasm32"))]
#[derive(Parser)]
#[command(
    name = "mspp",
    version,
    about = "Volume rendering with multi-slice-per-pass volume shadows"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[cfg(not(target_arch = "wasm32"))]
#[derive(Subcommand)]
enum Command {
    /// Render one image to PNG.
    Render(Box<cli::render::RenderArgs>),
    /// Time methods against each other (and against the ground truth with --accuracy).
    Bench(Box<cli::bench::BenchArgs>),
    /// Open the interactive viewer (the default with no subcommand).
    View(Box<cli::view::ViewArgs>),
    /// What a volume file holds: format, dims, type, spacing, ranges, modality, orientation.
    Info(Box<cli::info::InfoArgs>),
    /// A turntable movie (camera or light orbiting) to PNGs, a GIF or an MP4.
    Movie(Box<cli::movie::MovieArgs>),
    /// One 2D slice (axial, coronal, sagittal or across an index axis) to PNG, a pixel a voxel.
    Slice(Box<cli::slice::SliceArgs>),
    /// Fingerprints of a list of scenes, each given as `render`'s flags (scripts/same-pictures.sh;
    /// hidden: a tool for checking a change, not a user's command).
    #[command(hide = true)]
    Pictures(Box<cli::pictures::PicturesArgs>),
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    // Mesa's Vulkan device-select layer connects to Wayland while it lists GPUs and, in a plain
    // shell without XDG_RUNTIME_DIR, prints "error: XDG_RUNTIME_DIR is invalid" twice on a
    // successful run. wgpu picks the adapter itself, so the layer is not needed then. Set here,
    // before any thread exists (the library never touches the environment).
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    // Which flags were given, for those that override a session's values.
    let given = |name: &str| {
        matches
            .subcommand_matches(name)
            .map(flags::args::Given::new)
            .unwrap_or_default()
    };
    let result = match cli.command {
        // --distributed renders across the ranks of mpirun.
        Some(Command::Render(a)) if a.distributed => {
            cli::distributed::refuse_layers(&a.scene).and_then(|()| cli::distributed::render(&a))
        }
        Some(Command::Render(a)) => cli::render::run(&a, &given("render")),
        Some(Command::View(a)) => cli::view::run(&a, &given("view")),
        Some(Command::Bench(a)) if a.distributed => {
            cli::distributed::refuse_layers(&a.scene).and_then(|()| cli::distributed::bench(&a))
        }
        Some(Command::Bench(a)) => cli::bench::run(&a),
        Some(Command::Info(a)) => cli::info::run(&a),
        Some(Command::Slice(a)) => cli::slice::run(&a),
        Some(Command::Movie(a)) => cli::movie::run(&a, &given("movie")),
        Some(Command::Pictures(a)) => cli::pictures::run(&a),
        None => {
            let a = cli::view::ViewArgs::parse_from_defaults();
            cli::view::run(&a, &Default::default())
        }
    };
    if let Err(e) = result {
        // Rank 0 of a distributed run says what failed where; the others say nothing more.
        if matches!(
            e.downcast_ref::<mspp::Error>(),
            Some(mspp::Error::OtherRank)
        ) {
            std::process::exit(1);
        }
        // One line: the error and its causes.
        // A cause its error already quotes (an I/O error's text) is not said twice.
        let mut chain: Vec<String> = Vec::new();
        for c in e.chain().map(|c| c.to_string()) {
            if !chain.last().is_some_and(|l| l.ends_with(&c)) {
                chain.push(c);
            }
        }
        eprintln!("error: {}", chain.join(": "));
        std::process::exit(1);
    }
}
