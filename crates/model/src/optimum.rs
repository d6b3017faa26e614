//! Energy-optimal orientation φ (and guide offset δ) of a mechanism on its trajectory: the
//! search the paper stops short of (it reports only the Table-2 grid).
//!
//! The objective is the total energy (eq. 15) under one accounting along the scenario's path at
//! constant φ. It is evaluated on a **coarser raster** for speed (see [`coarse_trajectory`]): at
//! most [`COARSE_LINES`] lines instead of the paper's 200, with the vertical step's duration
//! scaled with its length so that every line and step moves at the same pace as on the full path
//! (the energy per line is unchanged, the total about `lines / coarse lines` times smaller). The
//! optimum found is then re-evaluated on the full path.
//!
//! Method: a grid scan over the search box (feasibility and a bracket), then a real minimiser
//! from the best grid point — Brent's method in 1-D ([`argmin`]'s `BrentOpt`), Nelder–Mead in
//! 2-D — in the feasible region: reachable and non-singular along the whole path, and accepted
//! by a caller's predicate on `(φ, δ)` (the hook for the collision-free range).

use crate::data::Data;
use crate::energy::{Accounting, Energies};
use crate::error::Error;
use crate::mechanism::Mechanism;
use crate::sweep::Study;
use crate::trajectory::{Trajectory, TrajectorySpec};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Most raster lines of the coarse path the search runs on.
pub const COARSE_LINES: usize = 10;

/// A predicate on `(φ [rad], δ [m])`: whether the pose range is admissible beyond reachability
/// and singularity (e.g. collision-free). [`always`] admits everything.
pub type Admissible<'a> = &'a (dyn Fn(f64, Option<f64>) -> bool + Sync);

/// The energies (J, every accounting) of a mechanism along a trajectory: [`batch_energies`]
/// (the batch kernel, guides held), or the general path with the guides following a
/// scenario's δ(t) (the caller's, through [`search_with`]).
pub type EnergyFn<'a> = &'a (dyn Fn(&Mechanism, &Trajectory) -> Result<Energies, Error> + Sync);

/// The energies of `model` along `traj` by the batch kernel, every guide held
/// ([`crate::batch::trajectory_energies`]).
pub fn batch_energies(model: &Mechanism, traj: &Trajectory) -> Result<Energies, Error> {
    crate::batch::trajectory_energies(model, traj, &mut Data::new(model))
}

/// The predicate that admits every `(φ, δ)`.
pub fn always(_phi: f64, _delta: Option<f64>) -> bool {
    true
}

/// The box searched.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchSpace {
    /// Short name for reports (e.g. `paper range`).
    pub name: String,
    /// φ interval (rad).
    pub phi: (f64, f64),
    /// δ interval (m), for a mechanism with guides.
    pub delta: Option<(f64, f64)>,
}

/// Search settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Grid step in φ of the initial scan (rad).
    pub phi_step: f64,
    /// Grid step in δ of the initial scan (m).
    pub delta_step: f64,
    /// Run the search on the coarse path (`true`) or on the full path.
    pub coarse: bool,
    /// Iteration limit of the minimiser.
    pub max_iters: u64,
    /// Absolute tolerance on φ (rad) of Brent's method; δ's is `delta_step` times
    /// `phi_tol / phi_step`.
    pub phi_tol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            phi_step: 10f64.to_radians(),
            delta_step: 0.1,
            coarse: true,
            max_iters: 100,
            phi_tol: 0.01f64.to_radians(),
        }
    }
}

/// The outcome of one search.
#[derive(Clone, Debug, PartialEq)]
pub struct Optimum {
    /// The box searched.
    pub space: SearchSpace,
    /// Accounting minimised.
    pub accounting: Accounting,
    /// Raster step of the path searched on (m), `None` for a non-raster path (searched as is).
    pub search_step: Option<f64>,
    /// Grid points scanned and how many were feasible.
    pub grid_points: usize,
    /// Feasible grid points.
    pub grid_feasible: usize,
    /// Best grid point `(φ, δ, energy on the searched path)`.
    pub grid_best: (f64, Option<f64>, f64),
    /// Minimiser used (`"Brent"` or `"Nelder-Mead"`).
    pub method: &'static str,
    /// Minimiser iterations.
    pub iterations: u64,
    /// Objective evaluations, grid included.
    pub evaluations: usize,
    /// The optimum φ (rad).
    pub phi: f64,
    /// The optimum δ (m).
    pub delta: Option<f64>,
    /// Energy at the optimum on the searched path (J).
    pub energy_search: f64,
    /// Energy at the optimum on the full path (J).
    pub energy_full: f64,
    /// Whether the optimum lies on the boundary of the box (within two tolerances).
    pub on_boundary: bool,
}

/// The coarse version of the scenario's trajectory used by the search, and its raster step:
/// a raster with `L` lines becomes one with the largest divisor `L'` of `L` not above
/// [`COARSE_LINES`], its vertical steps `L/L'` times longer and slower in proportion. A
/// non-raster path is returned unchanged.
pub fn coarse_trajectory(spec: &TrajectorySpec) -> (TrajectorySpec, Option<f64>) {
    match spec {
        TrajectorySpec::Raster {
            raster,
            profile,
            dt,
        } => {
            let lines = (raster.side / raster.step).round().max(1.0) as usize;
            let coarse = (1..=lines.min(COARSE_LINES))
                .rev()
                .find(|c| lines % c == 0)
                .unwrap_or(1);
            let k = (lines / coarse) as f64;
            let mut r = *raster;
            r.step = raster.side / coarse as f64;
            r.vertical_duration = raster.vertical_duration * k;
            (
                TrajectorySpec::Raster {
                    raster: r,
                    profile: *profile,
                    dt: *dt,
                },
                Some(r.step),
            )
        }
        other => (other.clone(), None),
    }
}

/// Total energy of `scenario` at `(φ, δ)` along `spec`, or `None` where infeasible (unreachable,
/// singular or not admitted).
pub fn energy_at(
    scenario: &dyn Study,
    spec: &TrajectorySpec,
    accounting: Accounting,
    admissible: Admissible,
    phi: f64,
    delta: Option<f64>,
) -> Option<f64> {
    energy_at_with(
        scenario,
        spec,
        accounting,
        admissible,
        &batch_energies,
        (phi, delta),
    )
}

/// [`energy_at`] with the energies computed by `energy`.
fn energy_at_with(
    scenario: &dyn Study,
    spec: &TrajectorySpec,
    accounting: Accounting,
    admissible: Admissible,
    energy: EnergyFn,
    (phi, delta): (f64, Option<f64>),
) -> Option<f64> {
    if !admissible(phi, delta) {
        return None;
    }
    let model = scenario.mechanism_at(delta).ok()?;
    let traj = spec.with_phi(phi).build().ok()?;
    let e = energy(&model, &traj).ok()?[accounting.index()];
    e.is_finite().then_some(e)
}

struct Objective<'a> {
    scenario: &'a dyn Study,
    spec: &'a TrajectorySpec,
    accounting: Accounting,
    admissible: Admissible<'a>,
    energy: EnergyFn<'a>,
    space: &'a SearchSpace,
    /// Cost of an infeasible or out-of-box point (finite, above every feasible grid value).
    penalty: f64,
    evaluations: &'a AtomicUsize,
}

impl Objective<'_> {
    fn eval(&self, phi: f64, delta: Option<f64>) -> f64 {
        let (lo, hi) = self.space.phi;
        let in_box = phi >= lo
            && phi <= hi
            && match (delta, self.space.delta) {
                (Some(d), Some((a, b))) => d >= a && d <= b,
                _ => true,
            };
        if !in_box {
            return self.penalty;
        }
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        energy_at_with(
            self.scenario,
            self.spec,
            self.accounting,
            self.admissible,
            self.energy,
            (phi, delta),
        )
        .unwrap_or(self.penalty)
    }
}

struct Phi1<'a>(&'a Objective<'a>, Option<f64>);

impl CostFunction for Phi1<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, phi: &f64) -> Result<f64, argmin::core::Error> {
        Ok(self.0.eval(*phi, self.1))
    }
}

struct PhiDelta<'a>(&'a Objective<'a>);

impl CostFunction for PhiDelta<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.0.eval(p[0], Some(p[1])))
    }
}

fn grid(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step - 1e-9).ceil().max(0.0) as usize;
    (0..=n)
        .map(|k| (lo + k as f64 * step).min(hi))
        .collect::<Vec<_>>()
}

fn argmin_err(e: argmin::core::Error) -> Error {
    Error::Invalid(format!("optimum search: {e}"))
}

/// Searches `space` for the `(φ, δ)` of least total energy of `scenario` under `accounting`.
///
/// Stages: the grid scan (`grid_points`, in parallel), the best grid point, the minimiser from
/// it (`refine_phi` or `refine_phi_delta`), never worse than the grid, then the optimum's
/// energy on the full path. Fails when no grid point is feasible, or the optimum is infeasible on
/// the full path.
pub fn search(
    scenario: &dyn Study,
    accounting: Accounting,
    space: &SearchSpace,
    settings: &Settings,
    admissible: Admissible,
) -> Result<Optimum, Error> {
    search_with(
        scenario,
        accounting,
        space,
        settings,
        admissible,
        &batch_energies,
    )
}

/// [`search`] with every energy computed by `energy` (e.g. the general path with the guides
/// following the scenario's δ(t)).
pub fn search_with(
    scenario: &dyn Study,
    accounting: Accounting,
    space: &SearchSpace,
    settings: &Settings,
    admissible: Admissible,
    energy: EnergyFn,
) -> Result<Optimum, Error> {
    let (spec, search_step) = if settings.coarse {
        coarse_trajectory(scenario.trajectory())
    } else {
        (scenario.trajectory().clone(), None)
    };
    let points = grid_points(space, settings);
    let values: Vec<Option<f64>> = points
        .par_iter()
        .map(|&pd| energy_at_with(scenario, &spec, accounting, admissible, energy, pd))
        .collect();
    let feasible = values.iter().filter(|v| v.is_some()).count();
    let (best_k, best_e) = lowest(&values).ok_or_else(|| {
        Error::Invalid(format!(
            "{}: optimum search ({}): no feasible grid point among {}",
            scenario.name(),
            space.name,
            points.len()
        ))
    })?;
    let worst = values.iter().flatten().fold(0.0_f64, |m, v| m.max(v.abs()));
    let evaluations = AtomicUsize::new(points.len());
    let obj = Objective {
        scenario,
        spec: &spec,
        accounting,
        admissible,
        energy,
        space,
        penalty: 10.0 * worst.max(1e-300) + 1.0,
        evaluations: &evaluations,
    };
    let (phi_b, delta_b) = points[best_k];
    let found = match delta_b {
        None => refine_phi(&obj, phi_b, settings)?,
        Some(d0) => refine_phi_delta(&obj, (phi_b, d0), best_e, settings)?,
    };
    // Never worse than the grid (a minimiser may stop on a worse point of its bracket).
    let (phi, delta, e) = if found.energy <= best_e {
        (found.phi, found.delta, found.energy)
    } else {
        (phi_b, delta_b, best_e)
    };
    let energy_full = if settings.coarse {
        full_path_energy(
            scenario,
            accounting,
            (admissible, energy),
            space,
            (phi, delta),
        )?
    } else {
        e
    };
    Ok(Optimum {
        space: space.clone(),
        accounting,
        search_step,
        grid_points: points.len(),
        grid_feasible: feasible,
        grid_best: (phi_b, delta_b, best_e),
        method: found.method,
        iterations: found.iterations,
        evaluations: evaluations.load(Ordering::Relaxed),
        phi,
        delta,
        energy_search: e,
        energy_full,
        on_boundary: on_boundary(phi, delta, space, settings),
    })
}

/// The energy (J) at `(φ, δ)` on the scenario's full path; an error naming the search where it
/// is infeasible there.
fn full_path_energy(
    scenario: &dyn Study,
    accounting: Accounting,
    (admissible, energy): (Admissible, EnergyFn),
    space: &SearchSpace,
    (phi, delta): (f64, Option<f64>),
) -> Result<f64, Error> {
    energy_at_with(
        scenario,
        scenario.trajectory(),
        accounting,
        admissible,
        energy,
        (phi, delta),
    )
    .ok_or_else(|| {
        Error::Invalid(format!(
            "{}: optimum search ({}): the optimum φ = {:.4}° is infeasible on the full path",
            scenario.name(),
            space.name,
            phi.to_degrees()
        ))
    })
}

/// The points of the initial scan: every φ of the grid (`phi_step`, rad) with every δ of its grid
/// (`delta_step`, m; `None` without guides), φ-major.
fn grid_points(space: &SearchSpace, settings: &Settings) -> Vec<(f64, Option<f64>)> {
    let phis = grid(space.phi.0, space.phi.1, settings.phi_step);
    let deltas: Vec<Option<f64>> = match space.delta {
        Some((a, b)) => grid(a, b, settings.delta_step)
            .into_iter()
            .map(Some)
            .collect(),
        None => vec![None],
    };
    phis.iter()
        .flat_map(|&p| deltas.iter().map(move |&d| (p, d)))
        .collect()
}

/// Index and value of the lowest feasible value (the first of equal ones), `None` when none is.
fn lowest(values: &[Option<f64>]) -> Option<(usize, f64)> {
    values
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.map(|e| (k, e)))
        .fold(None, |acc: Option<(usize, f64)>, v| match acc {
            Some(a) if a.1 <= v.1 => Some(a),
            _ => Some(v),
        })
}

/// Where a minimiser stopped: `(φ [rad], δ [m])`, its energy on the searched path (J), its
/// iterations and its name.
struct Refined {
    phi: f64,
    delta: Option<f64>,
    energy: f64,
    iterations: u64,
    method: &'static str,
}

/// Brent's method on φ alone in the bracket of one grid step either side of `phi_b` (clipped to
/// the box).
fn refine_phi(obj: &Objective, phi_b: f64, settings: &Settings) -> Result<Refined, Error> {
    let h = settings.phi_step;
    let a = (phi_b - h).max(obj.space.phi.0);
    let b = (phi_b + h).min(obj.space.phi.1);
    let res = Executor::new(
        Phi1(obj, None),
        BrentOpt::new(a, b).set_tolerance(1e-8, settings.phi_tol),
    )
    .configure(|s| s.max_iters(settings.max_iters))
    .run()
    .map_err(argmin_err)?;
    let st = res.state();
    Ok(Refined {
        phi: st.get_best_param().copied().unwrap_or(phi_b),
        delta: None,
        energy: st.get_best_cost(),
        iterations: st.get_iter(),
        method: "Brent",
    })
}

/// Nelder–Mead on `(φ, δ)` from the grid point `(phi_b, d0)` with a simplex of half a grid step
/// along each axis (inwards at the box's edge); it stops when the simplex's spread of energies is
/// within 1e-6 of the grid's best energy `best_e`.
fn refine_phi_delta(
    obj: &Objective,
    (phi_b, d0): (f64, f64),
    best_e: f64,
    settings: &Settings,
) -> Result<Refined, Error> {
    let space = obj.space;
    let (h, hd) = (settings.phi_step, settings.delta_step);
    let (dlo, dhi) = space.delta.unwrap_or((d0, d0));
    let step_in = |x: f64, s: f64, lo: f64, hi: f64| {
        if x + s <= hi {
            x + s
        } else {
            (x - s).max(lo)
        }
    };
    let simplex = vec![
        vec![phi_b, d0],
        vec![step_in(phi_b, 0.5 * h, space.phi.0, space.phi.1), d0],
        vec![phi_b, step_in(d0, 0.5 * hd, dlo, dhi)],
    ];
    let tol = 1e-6 * best_e.abs().max(1e-300);
    let nm = NelderMead::new(simplex)
        .with_sd_tolerance(tol)
        .map_err(argmin_err)?;
    let res = Executor::new(PhiDelta(obj), nm)
        .configure(|s| s.max_iters(settings.max_iters))
        .run()
        .map_err(argmin_err)?;
    let st = res.state();
    let p = st
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| vec![phi_b, d0]);
    Ok(Refined {
        phi: p[0],
        delta: Some(p[1]),
        energy: st.get_best_cost(),
        iterations: st.get_iter(),
        method: "Nelder-Mead",
    })
}

/// Whether `(φ, δ)` lies within two φ tolerances of the box's edge (δ's tolerance scaled by
/// `delta_step / phi_step`).
fn on_boundary(phi: f64, delta: Option<f64>, space: &SearchSpace, settings: &Settings) -> bool {
    let tol = 2.0 * settings.phi_tol;
    (phi - space.phi.0).abs() <= tol
        || (phi - space.phi.1).abs() <= tol
        || match (delta, space.delta) {
            (Some(d), Some((a, b))) => {
                let td = tol / settings.phi_step * settings.delta_step;
                (d - a).abs() <= td || (d - b).abs() <= td
            }
            _ => false,
        }
}
