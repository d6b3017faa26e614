//! The study's results from its merged rows: the Pareto front, the shortcut's measured error,
//! the reference machines and where each stands against the front, the front's scenario files,
//! and their full validation through a [`FrontValidator`] the caller gives (the validation
//! pipeline sits above this crate).

use crate::design::{self, Design};
use crate::pareto;
use crate::results::{self, Row};
use crate::screen::{self, Outcome, Screened};
use crate::space::{Objective, Space};
use pkm_model::error::Error;
use pkm_scenario::tables::write_atomic;
use pkm_scenario::Scenario;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The shortcut against the full path on one design.
#[derive(Clone, Debug, PartialEq)]
pub struct ShortcutError {
    /// Design index.
    pub design: usize,
    /// Shortcut energy under the study's accounting (J).
    pub shortcut: f64,
    /// Full-path energy (J).
    pub full: f64,
    /// Shortcut's smallest parallel measure and the full path's.
    pub parallel: (f64, f64),
    /// Shortcut's smallest leg measure and the full path's.
    pub leg: (f64, f64),
}

impl ShortcutError {
    /// `|E_shortcut − E_full| / |E_full|`.
    pub fn energy_rel(&self) -> f64 {
        (self.shortcut - self.full).abs() / self.full.abs()
    }

    /// Relative error of the smallest parallel measure, `|μ_shortcut − μ_full| / |μ_full|`.
    pub fn parallel_rel(&self) -> f64 {
        (self.parallel.0 - self.parallel.1).abs() / self.parallel.1.abs()
    }

    /// Relative error of the smallest leg measure, `|μ_shortcut − μ_full| / |μ_full|`.
    pub fn leg_rel(&self) -> f64 {
        (self.leg.0 - self.leg.1).abs() / self.leg.1.abs()
    }
}

/// The shortcut's errors over the measured designs (each relative, see [`ShortcutError`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShortcutSummary {
    /// Largest energy error.
    pub max_energy: f64,
    /// Mean energy error.
    pub mean_energy: f64,
    /// Largest error of the smallest parallel measure.
    pub max_parallel: f64,
    /// Largest error of the smallest leg measure.
    pub max_leg: f64,
}

impl ShortcutSummary {
    /// The summary of `errors`; `None` when no design was measured.
    pub fn of(errors: &[ShortcutError]) -> Option<Self> {
        if errors.is_empty() {
            return None;
        }
        let max = |f: fn(&ShortcutError) -> f64| errors.iter().map(f).fold(0.0, f64::max);
        Some(ShortcutSummary {
            max_energy: max(ShortcutError::energy_rel),
            mean_energy: errors.iter().map(ShortcutError::energy_rel).sum::<f64>()
                / errors.len() as f64,
            max_parallel: max(ShortcutError::parallel_rel),
            max_leg: max(ShortcutError::leg_rel),
        })
    }
}

/// Where a reference machine stands against the study's feasible designs.
#[derive(Clone, Debug, PartialEq)]
pub enum Standing {
    /// No feasible design dominates it (it is on or beyond the front).
    NonDominated,
    /// Dominated: `count` front designs dominate it; `by` (an index into the rows) is the one
    /// of least energy among them.
    Dominated {
        /// Row index of the dominating front design of least energy.
        by: usize,
        /// How many front designs dominate it.
        count: usize,
    },
    /// It fails the space's constraints (the screening's code), so it is not compared.
    Infeasible(&'static str),
}

/// A reference machine screened like the designs.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Scenario name.
    pub name: String,
    /// Its file.
    pub path: PathBuf,
    /// The screening's verdict.
    pub outcome: Outcome,
    /// Where it stands against the front (set by [`place_references`]).
    pub standing: Standing,
}

/// A front design's full validation.
#[derive(Clone, Debug, PartialEq)]
pub struct Validated {
    /// Design index.
    pub design: usize,
    /// `passed`, `failed (k of n checks)` or the error.
    pub verdict: String,
    /// Wall time (s); printed, never written into the summary.
    pub seconds: f64,
}

/// Everything the summary shows.
#[derive(Clone, Debug)]
pub struct Study {
    /// Every design.
    pub rows: Vec<Row>,
    /// Indices into `rows` of the front, by increasing energy.
    pub front: Vec<usize>,
    /// The shortcut's error on the measured sample.
    pub shortcut: Vec<ShortcutError>,
    /// Reference machines.
    pub references: Vec<Reference>,
    /// Validated front designs.
    pub validated: Vec<Validated>,
}

/// The objective vector of a feasible row, each to be minimised.
pub fn objectives(space: &Space, s: &Screened) -> Vec<f64> {
    space
        .objectives
        .iter()
        .map(|o| match o {
            Objective::Energy => s.energy[space.accounting.index()],
            Objective::Conditioning => -s.min_parallel_measure,
        })
        .collect()
}

/// The front of the feasible rows (indices into `rows`), by increasing energy, then index.
pub fn front(space: &Space, rows: &[Row]) -> Vec<usize> {
    let feasible: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].feasible()).collect();
    let points: Vec<Vec<f64>> = feasible
        .iter()
        .filter_map(|&i| rows[i].screened.as_ref().map(|s| objectives(space, s)))
        .collect();
    let mut f: Vec<usize> = pareto::front(&points)
        .into_iter()
        .map(|k| feasible[k])
        .collect();
    let e = |i: usize| rows[i].energy(space.accounting).unwrap_or(f64::INFINITY);
    f.sort_by(|&a, &b| e(a).total_cmp(&e(b)).then(a.cmp(&b)));
    f
}

fn design_of(row: &Row, space: &Space) -> Design {
    Design {
        index: row.design,
        values: space
            .ranges
            .iter()
            .map(|r| r.param)
            .zip(row.values.iter().copied())
            .collect(),
    }
}

/// The shortcut's error on the first `error_sample` feasible designs.
pub fn shortcut_errors(space: &Space, rows: &[Row]) -> Result<Vec<ShortcutError>, Error> {
    let sample: Vec<&Row> = rows
        .iter()
        .filter(|r| r.feasible())
        .take(space.screening.error_sample)
        .collect();
    sample
        .par_iter()
        .map(|r| {
            let (_, sc) = design::scenario(space, &design_of(r, space))?;
            let full = screen::evaluate_full(&sc)?;
            let s = r.screened.as_ref().ok_or_else(|| {
                Error::Invalid(format!("design {}: feasible without measures", r.design))
            })?;
            let acc = space.accounting.index();
            Ok(ShortcutError {
                design: r.design,
                shortcut: s.energy[acc],
                full: full.energy[acc],
                parallel: (s.min_parallel_measure, full.min_parallel_measure),
                leg: (s.min_leg_measure, full.min_leg_measure),
            })
        })
        .collect()
}

/// The reference machines, screened by the space's shortcut at their written φ and δ, each on
/// its own scenario's path, and placed against the front of `rows`.
pub fn references(space: &Space, rows: &[Row], front: &[usize]) -> Result<Vec<Reference>, Error> {
    let mut refs = space
        .references
        .iter()
        .map(|p| {
            let sc = Scenario::from_file(p)?;
            let outcome = screen::screen(space, &sc);
            Ok(Reference {
                name: sc.name.clone(),
                path: p.clone(),
                outcome,
                standing: Standing::NonDominated,
            })
        })
        .collect::<Result<Vec<_>, Error>>()?;
    place_references(space, rows, front, &mut refs);
    Ok(refs)
}

/// Sets each reference's [`Standing`]: a point dominated by some feasible design is dominated by
/// a front design, so checking the front is enough.
pub fn place_references(space: &Space, rows: &[Row], front: &[usize], refs: &mut [Reference]) {
    for r in refs.iter_mut() {
        r.standing = match &r.outcome {
            Outcome::Infeasible { code, .. } => Standing::Infeasible(code),
            Outcome::Feasible(s) => {
                let me = objectives(space, s);
                // `front` is sorted by increasing energy: the first dominating one has least.
                let by: Vec<usize> = front
                    .iter()
                    .copied()
                    .filter(|&i| {
                        rows[i]
                            .screened
                            .as_ref()
                            .is_some_and(|d| pareto::dominates(&objectives(space, d), &me))
                    })
                    .collect();
                match by.first() {
                    Some(&first) => Standing::Dominated {
                        by: first,
                        count: by.len(),
                    },
                    None => Standing::NonDominated,
                }
            }
        };
    }
}

/// Screens every design of `space` in this process (rayon over the designs, rows in design
/// order) and derives the study without the full validation: the front, the shortcut's
/// error and the reference machines placed against the front.
pub fn screen_all(space: &Space) -> Result<Study, Error> {
    let designs = design::designs(space, 0..space.designs)?;
    let rows: Vec<Row> = designs
        .par_iter()
        .map(|d| results::screen_design(space, d))
        .collect();
    let front = front(space, &rows);
    let shortcut = shortcut_errors(space, &rows)?;
    let references = references(space, &rows, &front)?;
    Ok(Study {
        rows,
        front,
        shortcut,
        references,
        validated: Vec::new(),
    })
}

/// Which front designs (positions in `front`) are validated: up to `k`, evenly spread along the
/// front from the least energy to the best conditioning.
pub fn validation_picks(front_len: usize, k: usize) -> Vec<usize> {
    let k = k.min(front_len);
    match k {
        0 => Vec::new(),
        1 => vec![0],
        _ => {
            let mut v: Vec<usize> = (0..k)
                .map(|j| (j * (front_len - 1) + (k - 1) / 2) / (k - 1))
                .collect();
            v.dedup();
            v
        }
    }
}

/// The scenario file text of a front design.
fn front_file(space: &Space, row: &Row) -> Result<String, Error> {
    let body = design::scenario_toml(space, &design_of(row, space))?;
    Ok(format!(
        "# Design {} of the study `{}` (space {}, hash {}), on its Pareto front.\n# Written by `cargo xtask explore`; a scenario file like any other.\n\n{body}",
        row.design,
        space.name,
        space.path.display(),
        space.hash
    ))
}

/// The full validation of one front design: given its scenario file, the paper's Table 2 and
/// the folder to write its report into, a one-line verdict (`passed (n checks)`,
/// `failed (…)` or `error: …`). The validation pipeline, above this crate, provides it.
pub type FrontValidator<'a> = &'a dyn Fn(&Path, &Path, &Path) -> String;

/// Writes `front/*.toml` and runs `validator` on the picked ones (each into
/// `validation/<name>/`).
pub fn write_and_validate_front(
    space: &Space,
    rows: &[Row],
    front: &[usize],
    validate: usize,
    out: &Path,
    validator: FrontValidator<'_>,
) -> Result<Vec<Validated>, Error> {
    let dir = out.join("front");
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut files = Vec::new();
    for &i in front {
        let name = design::scenario_name(&space.name, rows[i].design);
        let path = dir.join(format!("{name}.toml"));
        write_atomic(&path, front_file(space, &rows[i])?.as_bytes())?;
        files.push((i, name, path));
    }
    let mut out_v = Vec::new();
    for k in validation_picks(front.len(), validate) {
        let (i, name, path) = &files[k];
        let t0 = std::time::Instant::now();
        let verdict = validator(path, &space.paper_table, &out.join("validation").join(name));
        out_v.push(Validated {
            design: rows[*i].design,
            verdict,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    Ok(out_v)
}

/// The rows of the front as CSV (the results' columns).
pub fn front_csv(space: &Space, rows: &[Row], front: &[usize]) -> Result<Vec<u8>, Error> {
    let f: Vec<Row> = front.iter().map(|&i| rows[i].clone()).collect();
    results::to_csv(space, &f)
}
