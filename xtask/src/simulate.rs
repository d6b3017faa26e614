//! `cargo xtask simulate`: the closed-chain Rapier simulation of scenarios, its checks, and the
//! full time series (analytic vs measured, every run and sample) as CSV.

use crate::common::{self, Outcome};
use anyhow::{Context, Result};
use pkm_harness::{agreement, simulation, tables};
use std::path::PathBuf;

/// Arguments of `simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario files, bundled names or globs (default: every scenarios/*.toml).
    #[arg(long = "scenario")]
    scenarios: Vec<String>,
    /// Output folder: one `<scenario>_series.csv` per scenario (every run, every sample:
    /// torques, guide forces, joint angles and rates, gaps, pose error, kinetic energy, power).
    #[arg(long, default_value = "reports/simulation")]
    out: PathBuf,
}

/// Simulates each scenario, prints its checks and writes its time series.
pub fn run(a: Args) -> Result<Outcome> {
    let sc = common::load(&a.scenarios)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    let mut ok = true;
    for s in &sc {
        let t0 = std::time::Instant::now();
        let r = simulation::validate_scenario(s)?;
        let secs = t0.elapsed().as_secs_f64();
        let runs = 2 + r.splits.len();
        println!(
            "{}: {runs} runs (motion-driven: {} samples at dt = {} s) in {secs:.2} s on {} threads",
            s.name,
            r.motion.steps.len(),
            r.dt,
            rayon::current_num_threads()
        );
        ok &= common::print_checks(&agreement::simulation::checks(&r));
        let path = a.out.join(format!("{}_series.csv", s.name));
        tables::write_atomic(&path, &agreement::simulation::series_csv(&r)?)?;
        println!("  wrote {}", path.display());
    }
    Ok(if ok { Outcome::Passed } else { Outcome::Failed })
}
