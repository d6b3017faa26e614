//! `cargo xtask calibrate`: fit the paper's omitted parameters to its Table 2, test the fit on
//! held-out cells, write the fitted machines as scenarios and the results under
//! `reports/calibration/`.

use crate::common::Outcome;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pkm_harness::calibration::objective::{grid_poses, CollisionCheck};
use pkm_harness::calibration::paper::Machine;
use pkm_harness::calibration::{self, fit::Progress, render, CalibrationConfig};
use pkm_harness::collision::shapes::Body;
use pkm_harness::collision::{LayerVerdict, Overlaps};
use pkm_harness::error::Error;
use pkm_harness::mechanism::Mechanism;
use pkm_harness::scenario::collision::{CollisionSpec, LinkShape};
use pkm_harness::scenario::Scenario;
use pkm_harness::tables;
use pkm_harness::trajectory::Raster;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Arguments of `calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// Seed of the start points (the result is deterministic for a fixed seed).
    #[arg(long, default_value_t = 2015)]
    seed: u64,
    /// Screening start points per discrete combination.
    #[arg(long)]
    starts: Option<usize>,
    /// Nelder–Mead iterations per run.
    #[arg(long)]
    iters: Option<u64>,
    /// Discrete combinations polished by Nelder–Mead.
    #[arg(long)]
    candidates: Option<usize>,
    /// Folder of the results (CSV and the Markdown fragment).
    #[arg(long, default_value = "reports/calibration")]
    out: PathBuf,
    /// Folder of the fitted scenarios.
    #[arg(long, default_value = "scenarios/fitted")]
    scenarios_out: PathBuf,
}

/// Violation reported when the verdict itself fails (a non-finite distance): a hundred link
/// widths of penetration, so the search leaves such points.
const FAILED_VERDICT: f64 = 100.0;

/// The calibration's collision constraint: per machine, the collision module's layered verdict
/// ([`Overlaps::verdict`]) over the singularity check's pose grid of every cell of the machine,
/// with the link shapes and `max_layers` of the bundled scenario's `[collision]` section. The
/// violation is the least penetration depth left on one layer divided by the narrowest link
/// width. Counts its calls and their time (shared by the search threads).
struct LayeredCollision {
    specs: Vec<(Machine, CollisionSpec)>,
    grid: usize,
    calls: AtomicU64,
    violated: AtomicU64,
    nanos: AtomicU64,
}

impl LayeredCollision {
    fn spec(&self, machine: Machine) -> Option<&CollisionSpec> {
        self.specs
            .iter()
            .find(|(m, _)| *m == machine)
            .map(|(_, s)| s)
    }

    fn verdict(
        &self,
        machine: Machine,
        cells: &[(Mechanism, Raster)],
    ) -> Result<Option<(LayerVerdict, f64)>, Error> {
        let (Some(spec), Some((first, _))) = (self.spec(machine), cells.first()) else {
            return Ok(None);
        };
        let mut o = Overlaps::new(first.n_legs())?;
        for (model, raster) in cells {
            o.add(model, spec, &grid_poses(raster, self.grid))?;
        }
        let width = spec.proximal_width.min(spec.distal_width);
        Ok(Some((o.verdict(spec.max_layers), width)))
    }
}

fn shape(spec: &CollisionSpec) -> String {
    let kind = match spec.link_shape {
        LinkShape::Capsule => "capsule".to_string(),
        LinkShape::RoundedRectangle {
            corner_radius,
            end_margin,
        } => format!(
            "rounded-rectangle (corner radius {corner_radius} m, {end_margin} m beyond each joint)"
        ),
    };
    format!(
        "{kind} links {} m (proximal) / {} m (distal) wide, platform hull grown by {} m, at most {} layer(s)",
        spec.proximal_width, spec.distal_width, spec.platform_margin, spec.max_layers
    )
}

impl CollisionCheck for LayeredCollision {
    fn violation(&self, machine: Machine, cells: &[(Mechanism, Raster)]) -> f64 {
        let t0 = Instant::now();
        let v = match self.verdict(machine, cells) {
            Ok(Some((v, width))) => v.violation / width,
            Ok(None) => 0.0,
            Err(_) => FAILED_VERDICT,
        };
        let v = if v.is_finite() { v } else { FAILED_VERDICT };
        self.calls.fetch_add(1, Ordering::Relaxed);
        if v > 0.0 {
            self.violated.fetch_add(1, Ordering::Relaxed);
        }
        let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(ns, Ordering::Relaxed);
        v
    }

    fn describe(&self) -> String {
        let per: Vec<String> = self
            .specs
            .iter()
            .map(|(m, s)| format!("{}: {}", m.label(), shape(s)))
            .collect();
        format!(
            "per machine, every pose of the {g}×{g} grid of every cell (all its φ, and δ) collision-free in the plane under one layer assignment of at most `max_layers` levels (the fewest-layers search over the pairs that touch or overlap at any of those poses; the scenarios' own layers are not used, as the links \"can be built at different levels of altitude\"), with the bundled scenarios' `[collision]` shapes — {}; violation = least total penetration depth the best such assignment leaves on one level ÷ the narrowest link width, added to the singularity excess",
            per.join("; "),
            g = self.grid.max(2)
        )
    }

    fn detail(&self, machine: Machine, cells: &[(Mechanism, Raster)]) -> Option<String> {
        let (v, _) = self.verdict(machine, cells).ok()??;
        let n = cells.first()?.0.n_legs();
        let layer = |k: usize| v.assignment.get(k).copied().unwrap_or(0);
        let conflicts: Vec<String> = v.conflicts.iter().map(|p| p.to_string()).collect();
        Some(format!(
            "needs {} of at most {} layer(s) (proximal {:?}, distal {:?}, platform {}); {} pair(s) overlap in the plane at some pose{}{}",
            v.layers_needed,
            v.max_layers,
            (0..n).map(|i| layer(Body::Proximal(i).index(n))).collect::<Vec<_>>(),
            (0..n).map(|i| layer(Body::Distal(i).index(n))).collect::<Vec<_>>(),
            layer(Body::Platform.index(n)),
            conflicts.len(),
            if conflicts.is_empty() {
                String::new()
            } else {
                format!(": {}", conflicts.join(", "))
            },
            if v.unreachable > 0 {
                format!("; {} of {} poses unreachable, skipped", v.unreachable, v.poses)
            } else {
                String::new()
            }
        ))
    }
}

struct Bar(Mutex<Option<ProgressBar>>, bool);

impl Progress for Bar {
    fn stage(&self, name: &str, total: u64) {
        if let Ok(mut g) = self.0.lock() {
            if let Some(b) = g.take() {
                b.finish_and_clear();
            }
            let b = if self.1 {
                ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
            } else {
                ProgressBar::hidden()
            };
            b.set_style(
                ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {elapsed}/{eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b.set_message(name.to_string());
            *g = Some(b);
        }
    }

    fn inc(&self, n: u64) {
        if let Ok(g) = self.0.lock() {
            if let Some(b) = g.as_ref() {
                b.inc(n);
            }
        }
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    }
    tables::write_atomic(path, bytes)?;
    Ok(())
}

/// Runs the default search and writes its results.
pub fn run(a: Args) -> Result<Outcome> {
    let mut cfg = CalibrationConfig::new(Path::new("."));
    cfg.fit.seed = a.seed;
    if let Some(s) = a.starts {
        cfg.fit.screen_starts = s;
    }
    if let Some(c) = a.candidates {
        cfg.fit.candidates = c;
    }
    if let Some(i) = a.iters {
        cfg.fit.max_iters = i;
    }
    let specs = [Machine::ThreeRrr, Machine::FourRrr, Machine::Prrr2Rrr]
        .into_iter()
        .zip(&cfg.scenarios)
        .map(|(m, p)| Ok((m, Scenario::from_file(p)?.collision)))
        .collect::<Result<Vec<_>, Error>>()?;
    let hook = Arc::new(LayeredCollision {
        specs,
        grid: cfg.constraints.grid,
        calls: AtomicU64::new(0),
        violated: AtomicU64::new(0),
        nanos: AtomicU64::new(0),
    });
    cfg.constraints.collision = Some(hook.clone());
    let bar = Bar(Mutex::new(None), std::io::stderr().is_terminal());
    let report = calibration::calibrate(&cfg, &bar)?;
    if let Ok(mut g) = bar.0.lock() {
        if let Some(b) = g.take() {
            b.finish_and_clear();
        }
    }
    write(
        &a.out.join("calibration.md"),
        render::markdown(&report).as_bytes(),
    )?;
    write(&a.out.join("cells.csv"), &render::cells_csv(&report)?)?;
    write(&a.out.join("params.csv"), &render::params_csv(&report)?)?;
    write(&a.out.join("profiles.csv"), &render::profiles_csv(&report)?)?;
    write(&a.out.join("timing.csv"), &render::timing_csv(&report)?)?;
    let mut outcome = Outcome::Passed;
    if let Some(primary) = report.primary() {
        for (name, text) in render::fitted_scenarios(&report, primary) {
            let path = a.scenarios_out.join(&name);
            // The written file must load as an ordinary scenario.
            Scenario::from_toml(&text, &path)?;
            write(&path, text.as_bytes())?;
            println!("wrote {}", path.display());
        }
    }
    for f in [&report.heldout, &report.all].into_iter().flatten() {
        let b = &f.fit.best;
        println!(
            "{}: accounting {}, objective {:.4} (full raster), s* = {:.4} (line {:.4} s, step {:.4} s)",
            f.id,
            b.accounting.name(),
            f.objective_final,
            f.time_scale,
            f.horizontal_duration,
            f.vertical_duration
        );
        println!(
            "  in-sample: Spearman {:.3}, mean |ln ratio| {:.4}",
            f.in_sample.spearman, f.in_sample.mean_abs_log
        );
        if let Some(h) = &f.held_out {
            println!(
                "  held-out:  Spearman {:.3}, mean |ln ratio| {:.4}",
                h.spearman, h.mean_abs_log
            );
        }
        for c in &f.claims {
            println!(
                "  claim {:<36} paper {:<5} model {:<5} {}",
                c.name,
                if c.paper.holds { "holds" } else { "fails" },
                if c.model.holds { "holds" } else { "fails" },
                c.model.detail
            );
        }
        println!(
            "  {} sweep evaluations, {} cell evaluations, {} NM runs in {:.1} s",
            f.fit.sweep_evaluations, f.fit.cell_evaluations, f.fit.runs, f.fit.seconds
        );
        if f.cells.iter().any(|c| c.model.is_none()) {
            outcome = Outcome::Failed;
        }
    }
    println!(
        "collision check: {} machine verdicts, {} with a violation, {:.2} s of thread time",
        hook.calls.load(Ordering::Relaxed),
        hook.violated.load(Ordering::Relaxed),
        hook.nanos.load(Ordering::Relaxed) as f64 * 1e-9
    );
    println!(
        "one 72-cell sweep: {:.4} s (search fidelity), {:.4} s (screening); one full-raster cell {:?} s; total {:.1} s on {} threads; wrote {}",
        report.sweep_seconds,
        report.screen_sweep_seconds,
        report.full_cell_seconds,
        report.seconds,
        report.threads,
        a.out.display()
    );
    Ok(outcome)
}
