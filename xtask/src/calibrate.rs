//! `cargo xtask calibrate`: fit the paper's omitted parameters to its Table 2.

use crate::common::Outcome;
use anyhow::{bail, Result};

/// Arguments of `calibrate`.
#[derive(clap::Args)]
pub struct Args {}

/// Not built yet.
pub fn run(_a: Args) -> Result<Outcome> {
    bail!("calibrate: not implemented yet")
}
