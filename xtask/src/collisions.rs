//! `cargo xtask collisions`: the link-collision sweep over φ.

use crate::common::{self, Outcome};
use anyhow::{Context, Result};
use pkm_harness::agreement;
use pkm_harness::collision::{self, CollisionReport, PhiInterval};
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

fn list(v: &[PhiInterval]) -> String {
    if v.is_empty() {
        "none".into()
    } else {
        v.iter().map(|i| i.degrees()).collect::<Vec<_>>().join(" ")
    }
}

fn print_report(r: &CollisionReport) {
    let a = &r.agreement;
    println!(
        "{}: {} positions × {} orientations, {} pairs",
        r.scenario,
        r.positions.len(),
        r.rows.len(),
        r.pairs.len()
    );
    println!("  feasible φ:        {}", list(&r.feasible));
    println!("  collision-free φ:  {}", list(&r.collision_free));
    match &r.anchor_band {
        Some(b) => println!(
            "  band around {:.0}°:  {} (requested {} {})",
            r.requested.lo.to_degrees(),
            b.degrees(),
            r.requested.degrees(),
            if r.band.is_some() {
                "covered"
            } else {
                "NOT covered"
            }
        ),
        None => println!(
            "  band around {:.0}°:  none (infeasible there)",
            r.requested.lo.to_degrees()
        ),
    }
    for (name, l) in ["below", "above"].iter().zip(&r.limits) {
        match l.phi {
            None => println!("  limit {name}: end of the sweep"),
            Some(phi) => println!(
                "  limit {name}: φ = {:.0}°: {} unreachable, {} singular, colliding [{}]",
                phi.to_degrees(),
                l.unreachable,
                l.singular,
                l.pairs
                    .iter()
                    .map(|p| p.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
    for l in &r.limiting {
        println!(
            "  limiting pair {}: {} first at (x = {:.3}, y = {:.3}, φ = {:.0}°)",
            if l.side > 0 { "+" } else { "−" },
            l.pair,
            l.pose.x,
            l.pose.y,
            l.pose.z.to_degrees()
        );
    }
    let ly = &r.layers;
    println!(
        "  layers for {}: {} ({}){}",
        ly.requested.degrees(),
        ly.fewest.layers,
        ly.fewest.describe(),
        if ly.kinematically_feasible {
            ""
        } else {
            "; but the range is not reachable/non-singular everywhere"
        }
    );
    for b in &ly.best {
        match (&b.assignment, &b.band) {
            (Some(asg), Some(band)) => println!(
                "  best with ≤{} layers: {} ({})",
                b.k,
                band.degrees(),
                asg.describe()
            ),
            (Some(_), None) => println!("  best with ≤{} layers: none", b.k),
            (None, _) => println!(
                "  best with ≤{} layers: too many assignments to enumerate",
                b.k
            ),
        }
    }
    println!(
        "  agreement: {} samples, {} agree, {} in the ±{:e} m band, {} failures; {} distances near contact, max |Δd| apart {:.2e} m",
        a.samples, a.agree, a.in_band, r.spec.agreement_band, a.failures, a.distance_samples, a.max_separated_error
    );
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
