//! `mspp info VOLUME [--layer F]`: what a volume file holds and says, one fact a line (`key:
//! value`), for scripts and for people; with layers, how each is placed on it.

use anyhow::Result;
use clap::Args;

use crate::flags::args::VolumeArgs;

#[derive(Args, Debug)]
pub struct InfoArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
    /// A layer over the volume (as `render --layer` takes it): how it is placed on the volume,
    /// its box in the volume's voxels and world, the map from its voxels to the volume's.
    #[arg(long = "layer", value_name = "FILE[,KEY=VALUE...]", value_parser = crate::flags::args::parse_layer)]
    pub layer: Vec<mspp::model::layers::LayerSpec>,
}

pub fn run(a: &InfoArgs) -> Result<()> {
    let v = a.volume.load_quiet()?;
    for (k, val) in v.facts() {
        println!("{k}: {val}");
    }
    let layers = mspp::model::layers::load_all(&v, &a.layer)?;
    for (k, l) in layers.iter().enumerate() {
        for (key, val) in l.placement_facts() {
            println!("layer {} {key}: {val}", k + 1);
        }
        for n in &l.notes {
            eprintln!("note: {n}");
        }
    }
    Ok(())
}
