//! `cargo xtask collisions`: the link-collision sweep over φ.

use crate::common::{self, Outcome};
use anyhow::{Context, Result};
use pkm_harness::agreement;
use pkm_harness::collision::{self, CollisionReport};
use pkm_harness::report;
use pkm_harness::tables;
use std::path::PathBuf;

/// Arguments of `collisions`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario files, bundled names or globs (default: every scenarios/*.toml).
    #[arg(long = "scenario")]
    scenarios: Vec<String>,
    /// Output folder for the CSVs and drawings.
    #[arg(long, default_value = "reports/collisions")]
    out: PathBuf,
}

fn print_report(r: &CollisionReport) {
    println!(
        "{}: {} positions × {} orientations, {} pairs",
        r.scenario,
        r.positions.len(),
        r.rows.len(),
        r.pairs.len()
    );
    for row in report::engines::collision_rows(r) {
        println!("  {}: {}", row[0], row[1]);
    }
}

/// Runs the sweep on each scenario, prints the feasible φ intervals and the checks, and writes
/// `<out>/<scenario>.csv` and one SVG per limiting pair.
pub fn run(a: Args) -> Result<Outcome> {
    let sc = common::load(&a.scenarios)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    let mut reports = Vec::new();
    let mut ok = true;
    for s in &sc {
        let t0 = std::time::Instant::now();
        let r = collision::validate_scenario(s)?;
        let secs = t0.elapsed().as_secs_f64();
        print_report(&r);
        println!(
            "  ({secs:.2} s on {} threads)",
            rayon::current_num_threads()
        );
        let csv = a.out.join(format!("{}.csv", r.scenario));
        tables::write_atomic(&csv, &collision::table::csv(&r)?)?;
        let mut written = vec![csv];
        for (stem, svg) in collision::svg::limiting_drawings(&r)? {
            let p = a.out.join(format!("{stem}.svg"));
            tables::write_atomic(&p, svg.as_bytes())?;
            written.push(p);
        }
        println!(
            "  wrote {}",
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        ok &= common::print_checks(&agreement::collision::checks(&r));
        reports.push(r);
    }
    let claims = agreement::collision::claim_checks(&reports);
    if !claims.is_empty() {
        println!("paper:");
        ok &= common::print_checks(&claims);
    }
    Ok(if ok { Outcome::Passed } else { Outcome::Failed })
}
