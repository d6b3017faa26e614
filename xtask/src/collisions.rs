//! `cargo xtask collisions`: the link-collision sweep over φ.

use crate::common::Outcome;
use anyhow::{bail, Result};

/// Arguments of `collisions`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario files, bundled names or globs (default: every scenarios/*.toml).
    #[arg(long = "scenario")]
    scenarios: Vec<String>,
}

/// Not built yet.
pub fn run(_a: Args) -> Result<Outcome> {
    bail!("collisions: not implemented yet")
}
