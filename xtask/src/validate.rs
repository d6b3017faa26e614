//! `cargo xtask validate`: every check on the bundled (or named) scenarios.

use crate::common::{self, Outcome};
use anyhow::Result;
use pkm_harness::agreement;

/// Arguments of `validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario files, bundled names or globs (default: every scenarios/*.toml).
    #[arg(long = "scenario")]
    scenarios: Vec<String>,
    /// Print only the summary (also the default when stdout is not a terminal).
    #[arg(long)]
    quiet: bool,
}

/// Runs the checks and prints one line per check.
pub fn run(a: Args) -> Result<Outcome> {
    let scenarios = common::load(&a.scenarios)?;
    let checks = agreement::analytic::checks(&scenarios)?;
    let mut failed = 0;
    for c in &checks {
        let verdict = if c.passed() { "PASS" } else { "FAIL" };
        if !c.passed() {
            failed += 1;
        }
        println!(
            "{verdict}  {:<10} {:<48} {:>12.3e} {} (tol {:.1e})  {}",
            c.scenario, c.name, c.value, c.unit, c.tolerance, c.detail
        );
    }
    println!(
        "{} checks, {} passed, {} failed",
        checks.len(),
        checks.len() - failed,
        failed
    );
    Ok(if failed == 0 {
        Outcome::Passed
    } else {
        Outcome::Failed
    })
}
