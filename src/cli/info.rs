//! `mspp info VOLUME`: what a volume file holds and says, one fact a line (`key: value`), for
//! scripts and for people.

use anyhow::Result;
use clap::Args;

use crate::flags::args::VolumeArgs;

#[derive(Args, Debug)]
pub struct InfoArgs {
    #[command(flatten)]
    pub volume: VolumeArgs,
}

pub fn run(a: &InfoArgs) -> Result<()> {
    let v = a.volume.load_quiet()?;
    for (k, val) in v.facts() {
        println!("{k}: {val}");
    }
    Ok(())
}
