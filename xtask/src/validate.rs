//! `cargo xtask validate`: every check on the bundled (or named) scenarios.

use crate::common::{self, Outcome};
use anyhow::Result;
use pkm_harness::agreement::{self, Check};
use pkm_harness::sweep;

/// Arguments of `validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario files, bundled names or globs (default: every scenarios/*.toml).
    #[arg(long = "scenario")]
    scenarios: Vec<String>,
    /// Print only failing checks and the summary line.
    #[arg(long)]
    quiet: bool,
}

fn line(c: &Check) -> String {
    format!(
        "{}  {:<10} {:<44} {:>11.3e} {:<6} tol {:>8.1e}  {}",
        if c.passed() { "PASS" } else { "FAIL" },
        c.scenario,
        c.name,
        c.value,
        c.unit,
        c.tolerance,
        c.detail
    )
}

/// Runs the checks and prints one line per check.
pub fn run(a: Args) -> Result<Outcome> {
    let scenarios = common::load(&a.scenarios)?;
    let mut per_scenario: Vec<Vec<_>> = scenarios.iter().map(|_| Vec::new()).collect();
    for (k, cell, result) in sweep::run_each(&scenarios) {
        per_scenario[k].push((cell, result));
    }
    let mut checks = Vec::new();
    for (sc, cells) in scenarios.iter().zip(&per_scenario) {
        checks.extend(agreement::analytic::checks(sc, cells));
    }
    let failed = checks.iter().filter(|c| !c.passed()).count();
    for c in &checks {
        if !a.quiet || !c.passed() {
            println!("{}", line(c));
        }
    }
    println!(
        "{} checks, {} passed, {} failed",
        checks.len(),
        checks.len() - failed,
        failed
    );
    if failed > 0 {
        println!("failing checks:");
        for c in checks.iter().filter(|c| !c.passed()) {
            println!("  {}", line(c));
        }
    }
    Ok(if failed == 0 {
        Outcome::Passed
    } else {
        Outcome::Failed
    })
}
