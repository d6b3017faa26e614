//! On-line use of kinematic redundancy: the guide offsets δ(t) of least energy along a
//! trajectory (the (P)RRR+2RRR's guide moved during the motion instead of held).
//!
//! The paper moves the guide off-line: δ is chosen before the motion and held (Table 2 sweeps
//! it). The redundancy exists to be moved during the motion, so this module resolves it
//! on-line: every guide follows a [`GuideProfile`] — a clamped cubic spline through offsets at
//! [`Settings::knots`] evenly spaced fractions of the duration, at rest at both ends — whose
//! offsets minimise the energy of one [`Accounting`] along the trajectory, as the general path
//! ([`crate::chain::trajectory_energy`]) integrates it, the guide's own power `f·δ̇` included.
//!
//! **Constraints.** A profile is admissible when every offset along it (the spline between the
//! knots too, sampled at [`Settings::range_samples`] instants) lies in [`Settings::range`] (the
//! guide's stroke: the δ range the scenario's sweep covers), every sample is reachable, the
//! smallest leg and parallel singularity measures met stay at or above
//! [`Settings::min_leg_measure`] and [`Settings::min_parallel_measure`], and the caller's
//! predicate ([`Admissible`], e.g. collision-free poses, which this crate cannot judge)
//! accepts it. An inadmissible profile is rejected: it costs a constant above every admissible
//! energy, so no minimiser step can end on it.
//!
//! **Stages** ([`resolve`]):
//! 1. [`search_trajectory`] — the search runs on the trajectory sampled at a coarser step (a
//!    whole multiple of the written `dt` that divides every segment, at most
//!    [`Settings::search_dt`]): the energy's pattern over δ is set by the motion, not by the
//!    quadrature, and every evaluation is that many times cheaper;
//! 2. [`best_fixed`] — the best *held* offset (one for every guide, as the sweep applies it): a
//!    grid scan over the range, then Brent's method around its best point;
//! 3. [`coordinate_descent`] — from the held profile, cyclic coordinate descent over the knot
//!    offsets, one bounded Brent line search per offset. The energy is nearly a sum over time of
//!    what the path costs near each instant, and a knot moves δ only near its own instant, so
//!    the problem is nearly separable in the offsets: a sweep of 1-D searches gets most of the
//!    way, and each accepted step strictly lowers the energy (never worse than the start);
//! 4. `finish` — both profiles evaluated at the trajectory's full `dt`; the on-line profile
//!    is kept only when it is at most the held one's energy there (otherwise the held profile is
//!    returned, and [`Resolution::fell_back`] says so), so the result is never worse than the
//!    best fixed δ on the path as written.
//!
//! Every loop is bounded ([`Settings::fixed_grid`], [`Settings::max_sweeps`],
//! [`Settings::max_line_iters`]). The search is sequential in the order above, the grid scan's
//! values are collected in grid order: the result is the same bit for bit on any thread count.

use crate::chain::{self, GuideMotion, GuideProfile};
use crate::data::Data;
use crate::energy::{self, Accounting, Energies, EnergyTotals};
use crate::error::{At, Error};
use crate::mechanism::Mechanism;
use crate::trajectory::{Trajectory, TrajectorySpec};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::brent::BrentOpt;
use rayon::prelude::*;
use std::cell::Cell;

/// A predicate on the guides' profiles (one per guide, in leg order): whether the motion is
/// admissible beyond stroke, reachability and singularity (e.g. collision-free at every pose).
/// [`always`] admits everything.
pub type Admissible<'a> = &'a (dyn Fn(&[GuideProfile]) -> bool + Sync);

/// The predicate that admits every profile.
pub fn always(_profiles: &[GuideProfile]) -> bool {
    true
}

/// The energy of a motion along a trajectory with the guides following the profiles: the
/// general path's [`chain::trajectory_energy`] in [`chain_energy`], a stand-in in tests.
pub type EnergyFn<'a> =
    &'a (dyn Fn(&Trajectory, &[GuideProfile]) -> Result<EnergyTotals, Error> + Sync);

/// The energy of `model` on the general path with moving guides, as an [`EnergyFn`].
pub fn chain_energy(
    model: &Mechanism,
) -> impl Fn(&Trajectory, &[GuideProfile]) -> Result<EnergyTotals, Error> + Sync + '_ {
    move |traj, guides| chain::trajectory_energy(model, traj, guides, &mut Data::new(model))
}

/// Search settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Knots of every profile (at least 2), at the fractions `k / (knots − 1)` of the duration
    /// unless [`Settings::knot_at`] places them.
    pub knots: usize,
    /// The knots' fractions of the duration when not evenly spaced: `knots` of them, strictly
    /// increasing from 0 to 1 ([`Settings::with_knot_fractions`]); `None`: evenly spaced.
    pub knot_at: Option<Vec<f64>>,
    /// Admissible offsets `(min, max)` of every guide (m).
    pub range: (f64, f64),
    /// Smallest admissible leg-singularity measure along the path (dimensionless).
    pub min_leg_measure: f64,
    /// Smallest admissible parallel-singularity measure along the path (dimensionless).
    pub min_parallel_measure: f64,
    /// Largest sampling step of the search (s); the trajectory's own step when it is larger.
    pub search_dt: f64,
    /// Points of the held-offset grid scan over the range, ends included (at least 2).
    pub fixed_grid: usize,
    /// Most sweeps of the coordinate descent over all knot offsets.
    pub max_sweeps: usize,
    /// Most iterations of one Brent line search.
    pub max_line_iters: u64,
    /// Absolute tolerance of a line search on an offset (m).
    pub delta_tol: f64,
    /// The descent stops after a sweep that lowers the energy by less than this fraction.
    pub rel_tol: f64,
    /// Instants at which a profile's range is checked (the spline may overshoot its knots).
    pub range_samples: usize,
}

impl Settings {
    /// Defaults for offsets in `range` (m) with singularity thresholds `(leg, parallel)`: seven
    /// knots (one every sixth of the motion: slow enough for the guide, fine enough for the
    /// path's pattern), a 50 ms search step, a 13-point held scan, at most 4 sweeps of line
    /// searches of at most 30 iterations to 0.1 mm, stopping below a 1e-5 relative gain.
    pub fn new(range: (f64, f64), (leg, parallel): (f64, f64)) -> Self {
        Settings {
            knots: 7,
            knot_at: None,
            range,
            min_leg_measure: leg,
            min_parallel_measure: parallel,
            search_dt: 0.05,
            fixed_grid: 13,
            max_sweeps: 4,
            max_line_iters: 30,
            delta_tol: 1e-4,
            rel_tol: 1e-5,
            range_samples: 400,
        }
    }

    /// These settings with the knots at the fractions `u` of the duration (strictly increasing
    /// from 0 to 1; [`Settings::check`] refuses other lists).
    #[must_use]
    pub fn with_knot_fractions(self, u: Vec<f64>) -> Self {
        Settings {
            knots: u.len(),
            knot_at: Some(u),
            ..self
        }
    }

    /// The knot fractions of the duration: [`Settings::knot_at`] when given, else
    /// `0, 1/(n−1), …, 1`.
    pub fn knot_fractions(&self) -> Vec<f64> {
        if let Some(u) = &self.knot_at {
            return u.clone();
        }
        let n = self.knots.max(2);
        (0..n)
            .map(|k| {
                if k + 1 == n {
                    1.0
                } else {
                    k as f64 / (n - 1) as f64
                }
            })
            .collect()
    }

    /// Refuses settings the stages cannot run with, naming the field.
    pub fn check(&self) -> Result<(), Error> {
        let bad = |field: &str, why: String| {
            Err(Error::Invalid(format!(
                "redundancy settings: `{field}` {why}"
            )))
        };
        let (lo, hi) = self.range;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return bad(
                "range",
                format!("must be finite with min < max, got ({lo}, {hi}) m"),
            );
        }
        if self.knots < 2 || self.fixed_grid < 2 || self.range_samples < 2 {
            return bad(
                "knots / fixed_grid / range_samples",
                "must each be at least 2".into(),
            );
        }
        if let Some(u) = &self.knot_at {
            if u.len() != self.knots {
                return bad(
                    "knot_at",
                    format!("lists {} fractions for {} knots", u.len(), self.knots),
                );
            }
            GuideProfile::new(u.clone(), vec![0.0; u.len()], 1.0)
                .map_err(|e| Error::Invalid(format!("redundancy settings: `knot_at`: {e}")))?;
        }
        let positive = [
            ("search_dt", self.search_dt),
            ("delta_tol", self.delta_tol),
            ("rel_tol", self.rel_tol),
        ];
        if let Some((f, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return bad(f, format!("must be positive, got {v}"));
        }
        Ok(())
    }
}

/// The best held offset.
#[derive(Clone, Debug, PartialEq)]
pub struct Fixed {
    /// The offset δ of every guide (m).
    pub delta: f64,
    /// Its energy on the search trajectory (J).
    pub energy_search: f64,
    /// Its totals on the trajectory as written (the general path, guides held).
    pub totals: EnergyTotals,
    /// Grid points scanned and how many were admissible.
    pub grid: (usize, usize),
}

/// The outcome of [`resolve`].
#[derive(Clone, Debug, PartialEq)]
pub struct Resolution {
    /// The accounting minimised.
    pub accounting: Accounting,
    /// The settings searched with.
    pub settings: Settings,
    /// Sampling step of the search (s) and of the trajectory as written (s).
    pub dt: (f64, f64),
    /// The best held offset.
    pub fixed: Fixed,
    /// The on-line profiles (one per guide, leg order).
    pub profiles: Vec<GuideProfile>,
    /// Their energy on the search trajectory (J).
    pub energy_search: f64,
    /// Their totals on the trajectory as written.
    pub totals: EnergyTotals,
    /// Coordinate-descent sweeps run.
    pub sweeps: usize,
    /// Line searches run, and the steps they made that were accepted.
    pub line_searches: (usize, usize),
    /// Brent iterations over all line searches (the held one included).
    pub iterations: u64,
    /// Energy evaluations and how many of them were rejected as inadmissible.
    pub evaluations: (usize, usize),
    /// Whether the last sweep's gain fell below [`Settings::rel_tol`] (else the sweep limit
    /// stopped the descent).
    pub converged: bool,
    /// Whether the on-line profile cost more than the held one on the trajectory as written and
    /// the held profile was returned instead.
    pub fell_back: bool,
}

impl Resolution {
    /// Energy of the on-line profiles and of the best held offset on the trajectory as
    /// written (J), under the accounting minimised.
    pub fn energies(&self) -> (f64, f64) {
        let k = self.accounting.index();
        (self.totals.energy[k], self.fixed.totals.energy[k])
    }

    /// Smallest and largest offset of any guide along the on-line profiles (m).
    pub fn delta_range(&self) -> (f64, f64) {
        self.profiles
            .iter()
            .map(|p| p.range(self.settings.range_samples))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| {
                (a.min(lo), b.max(hi))
            })
    }
}

/// What the search needs at every evaluation: the trajectory it runs on, the energy, the
/// constraints, and the counters.
pub struct Problem<'a> {
    /// The trajectory the search runs on.
    pub traj: &'a Trajectory,
    /// The energy of a motion.
    pub energy: EnergyFn<'a>,
    /// The caller's predicate.
    pub admissible: Admissible<'a>,
    /// The accounting minimised.
    pub accounting: Accounting,
    /// Number of guides.
    pub guides: usize,
    /// The settings.
    pub settings: &'a Settings,
    evaluations: Cell<usize>,
    rejected: Cell<usize>,
}

impl<'a> Problem<'a> {
    /// A problem on `traj` with `guides` guides.
    pub fn new(
        traj: &'a Trajectory,
        energy: EnergyFn<'a>,
        admissible: Admissible<'a>,
        accounting: Accounting,
        guides: usize,
        settings: &'a Settings,
    ) -> Self {
        Problem {
            traj,
            energy,
            admissible,
            accounting,
            guides,
            settings,
            evaluations: Cell::new(0),
            rejected: Cell::new(0),
        }
    }

    /// The profiles of the flat control offsets `x` (guide-major: [`Settings::knots`] per
    /// guide; see [`knot_values`]).
    pub fn profiles(&self, x: &[f64]) -> Result<Vec<GuideProfile>, Error> {
        let u = self.settings.knot_fractions();
        let d = self.traj.duration();
        x.chunks(u.len())
            .map(|c| GuideProfile::new(u.clone(), knot_values(&u, c), d))
            .collect()
    }

    /// The energy (J) of the motion with offsets `x`, `None` when it is inadmissible.
    pub fn eval(&self, x: &[f64]) -> Option<f64> {
        self.evaluations.set(self.evaluations.get() + 1);
        let e = self
            .profiles(x)
            .ok()
            .and_then(|p| self.admissible_energy(&p));
        if e.is_none() {
            self.rejected.set(self.rejected.get() + 1);
        }
        e
    }

    /// The energy (J) of `profiles` on the search trajectory when every constraint holds.
    fn admissible_energy(&self, profiles: &[GuideProfile]) -> Option<f64> {
        let s = self.settings;
        let (lo, hi) = s.range;
        let in_range = profiles.iter().all(|p| {
            let (a, b) = p.range(s.range_samples);
            a >= lo - RANGE_SLACK && b <= hi + RANGE_SLACK
        });
        if !in_range || !(self.admissible)(profiles) {
            return None;
        }
        let t = (self.energy)(self.traj, profiles).ok()?;
        let e = t.energy[self.accounting.index()];
        let regular = t.min_leg_measure >= s.min_leg_measure
            && t.min_parallel_measure >= s.min_parallel_measure;
        (regular && e.is_finite()).then_some(e)
    }

    /// Energy evaluations so far and how many were rejected.
    pub fn counts(&self) -> (usize, usize) {
        (self.evaluations.get(), self.rejected.get())
    }
}

/// How far (m) a sampled profile may pass the range's ends: rounding only (the convex-hull
/// property keeps the spline itself inside, see [`knot_values`]).
pub const RANGE_SLACK: f64 = 1e-12;

/// The offsets at the knots `u` (fractions, from 0 to 1) of the cubic spline whose B-spline
/// control offsets are `c` (m, one per knot).
///
/// Why control offsets rather than the knot offsets themselves: the interpolating spline
/// rings — raise one knot and its neighbours' arcs overshoot — so a profile resting on an end
/// of the range (where the best held offset often is) could not move a single knot without
/// leaving the range. A cubic B-spline lies in the convex hull of its control offsets and a
/// control offset moves it only over four knot intervals, without ringing: every `c` inside
/// the range gives a profile inside the range. The spline space is the clamped one
/// [`GuideProfile`] interpolates (knots of multiplicity four at both ends, simple inside; the
/// first two and the last two of the `n + 2` control offsets equal, which makes the rate zero
/// at both ends), so the profile through these knot offsets *is* the B-spline. Equal control
/// offsets give exactly that offset at every knot (a held guide).
pub fn knot_values(u: &[f64], c: &[f64]) -> Vec<f64> {
    let n = u.len();
    let base = c[0];
    // Control offsets relative to the first: a held profile stays exact under rounding.
    let mut ctrl = Vec::with_capacity(n + 2);
    ctrl.push(0.0);
    ctrl.extend(c.iter().map(|v| v - base));
    ctrl.push(c[n - 1] - base);
    let mut t = vec![u[0]; 3];
    t.extend_from_slice(u);
    t.extend([u[n - 1]; 3]);
    u.iter().map(|&x| base + de_boor(&t, &ctrl, x)).collect()
}

/// The cubic B-spline with knot vector `t` and control values `ctrl` at `x` (de Boor's
/// algorithm; `x` at the last knot is evaluated on the last non-empty span).
fn de_boor(t: &[f64], ctrl: &[f64], x: f64) -> f64 {
    let last = ctrl.len() - 1;
    let i = (3..=last)
        .rev()
        .find(|&i| t[i] <= x && t[i] < t[i + 1])
        .unwrap_or(3);
    let mut d: [f64; 4] = std::array::from_fn(|j| ctrl[j + i - 3]);
    for r in 1..=3 {
        for j in (r..=3).rev() {
            let (a, b) = (t[j + i - 3], t[j + 1 + i - r]);
            let w = (x - a) / (b - a);
            d[j] = (1.0 - w) * d[j - 1] + w * d[j];
        }
    }
    d[3]
}

/// `spec` sampled at the largest whole multiple `k·dt` of its step not above `target` (s) at
/// which every segment is still a whole number of steps, and that step (s).
pub fn search_trajectory(spec: &TrajectorySpec, target: f64) -> Result<(Trajectory, f64), Error> {
    let dt = spec.dt();
    let most = (target / dt + 1e-9).floor().max(1.0) as usize;
    for k in (1..=most).rev() {
        let mut s = spec.clone();
        let step = k as f64 * dt;
        match &mut s {
            TrajectorySpec::Raster { dt, .. } | TrajectorySpec::Segments { dt, .. } => *dt = step,
        }
        if s.plan().is_ok() {
            return Ok((s.build()?, step));
        }
    }
    Ok((spec.build()?, dt))
}

/// One line search: the energy at `x + α·d` as a function of `α`.
struct Line<'a, 'b> {
    problem: &'a Problem<'b>,
    x: &'a [f64],
    d: &'a [f64],
    penalty: f64,
}

impl CostFunction for Line<'_, '_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, a: &f64) -> Result<f64, argmin::core::Error> {
        let x: Vec<f64> = self.x.iter().zip(self.d).map(|(x, d)| x + a * d).collect();
        Ok(self.problem.eval(&x).unwrap_or(self.penalty))
    }
}

/// Brent's method on `α ∈ bracket` along `x + α·d`: the step reached, its energy (J; the
/// penalty when nothing admissible was met) and the iterations. The offset tolerance
/// [`Settings::delta_tol`] is scaled to `α` by `d`'s largest component.
fn line_search(
    problem: &Problem,
    (x, d): (&[f64], &[f64]),
    bracket: (f64, f64),
    penalty: f64,
) -> Result<(f64, f64, u64), Error> {
    let s = problem.settings;
    let scale = d.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1e-300);
    let line = Line {
        problem,
        x,
        d,
        penalty,
    };
    let res = Executor::new(
        line,
        BrentOpt::new(bracket.0, bracket.1).set_tolerance(1e-10, s.delta_tol / scale),
    )
    .configure(|st| st.max_iters(s.max_line_iters))
    .run()
    .map_err(|e| Error::Invalid(format!("redundancy line search: {e}")))?;
    let st = res.state();
    let a = st.get_best_param().copied().unwrap_or(bracket.0);
    Ok((a, st.get_best_cost(), st.get_iter()))
}

/// The largest `α ≤ cap` keeping `x + α·d` inside the range in every component.
fn largest_step(x: &[f64], d: &[f64], (lo, hi): (f64, f64), cap: f64) -> f64 {
    x.iter().zip(d).fold(cap, |a, (&x, &d)| {
        if d > 0.0 {
            a.min((hi - x) / d)
        } else if d < 0.0 {
            a.min((lo - x) / d)
        } else {
            a
        }
    })
}

/// Stage 2: the best held offset on the search trajectory — every point of a grid of
/// [`Settings::fixed_grid`] offsets over the range (in parallel, collected in grid order), then
/// Brent's method within one grid step of the best. Returns the offset (m), its energy (J),
/// the grid's size and admissible count, and the Brent iterations. Fails when no grid point is
/// admissible.
pub fn best_fixed(problem: &Problem) -> Result<(f64, f64, (usize, usize), u64), Error> {
    let s = problem.settings;
    let (lo, hi) = s.range;
    let n = s.fixed_grid;
    let grid: Vec<f64> = (0..n)
        .map(|k| {
            if k + 1 == n {
                hi
            } else {
                lo + (hi - lo) * k as f64 / (n - 1) as f64
            }
        })
        .collect();
    let (traj, energy, admissible) = (problem.traj, problem.energy, problem.admissible);
    let (accounting, guides) = (problem.accounting, problem.guides);
    // Each grid point on its own problem (the counters are per thread), merged below.
    let values: Vec<(Option<f64>, (usize, usize))> = grid
        .par_iter()
        .map(|&d| {
            let p = Problem::new(traj, energy, admissible, accounting, guides, s);
            (p.eval(&vec![d; guides * s.knots]), p.counts())
        })
        .collect();
    for (_, (e, r)) in &values {
        problem.evaluations.set(problem.evaluations.get() + e);
        problem.rejected.set(problem.rejected.get() + r);
    }
    let feasible = values.iter().filter(|v| v.0.is_some()).count();
    let (k, e0) = values
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.0.map(|e| (k, e)))
        .fold(None, |a: Option<(usize, f64)>, b| match a {
            Some(a) if a.1 <= b.1 => Some(a),
            _ => Some(b),
        })
        .ok_or_else(|| {
            Error::Invalid(format!(
                "redundancy: no held offset in [{lo}, {hi}] m is admissible ({n} tried)"
            ))
        })?;
    let worst = values
        .iter()
        .filter_map(|v| v.0)
        .fold(0.0_f64, |m, e| m.max(e.abs()));
    let step = (hi - lo) / (n - 1) as f64;
    let bracket = ((grid[k] - step).max(lo), (grid[k] + step).min(hi));
    // Along the held direction: every knot of every guide at the same offset `α`.
    let (zeros, ones) = (vec![0.0; guides * s.knots], vec![1.0; guides * s.knots]);
    let (d, e, iters) = line_search(problem, (&zeros, &ones), bracket, 10.0 * worst + 1.0)?;
    let (d, e) = if e < e0 { (d, e) } else { (grid[k], e0) };
    Ok((d, e, (n, feasible), iters))
}

/// What the coordinate descent did.
#[derive(Clone, Debug, PartialEq)]
pub struct Descent {
    /// The knot offsets reached (m).
    pub x: Vec<f64>,
    /// Their energy (J), never above the start's.
    pub energy: f64,
    /// Sweeps run.
    pub sweeps: usize,
    /// Line searches run and steps accepted.
    pub line_searches: (usize, usize),
    /// Brent iterations.
    pub iterations: u64,
    /// Whether a sweep's gain fell below the relative tolerance.
    pub converged: bool,
}

/// Stage 3: cyclic coordinate descent from the admissible offsets `x0` of energy `e0` (J).
/// Each sweep runs one Brent line search per knot offset over the whole range, the others
/// held, then one along the sweep's own displacement (a pattern step, up to twice as far
/// again: it shortens the zig-zag of coupled neighbouring knots); a search's point is taken
/// only when it strictly lowers the energy. Stops after a sweep gaining less than
/// [`Settings::rel_tol`] of the energy, or after [`Settings::max_sweeps`].
pub fn coordinate_descent(problem: &Problem, x0: Vec<f64>, e0: f64) -> Result<Descent, Error> {
    let s = problem.settings;
    let (lo, hi) = s.range;
    let penalty = 10.0 * e0.abs() + 1.0;
    let (mut x, mut e) = (x0, e0);
    let (mut sweeps, mut searches, mut accepted, mut iterations) = (0, 0, 0, 0);
    let mut converged = false;
    let mut unit = vec![0.0; x.len()];
    while sweeps < s.max_sweeps {
        sweeps += 1;
        let (start, before) = (x.clone(), e);
        for k in 0..x.len() {
            unit[k] = 1.0;
            let bracket = (lo - x[k], hi - x[k]);
            let (a, ev, it) = line_search(problem, (&x, &unit), bracket, penalty)?;
            unit[k] = 0.0;
            searches += 1;
            iterations += it;
            if ev < e {
                x[k] += a;
                e = ev;
                accepted += 1;
            }
        }
        let d: Vec<f64> = x.iter().zip(&start).map(|(a, b)| a - b).collect();
        let reach = largest_step(&x, &d, s.range, 2.0);
        if reach > 0.0 && d.iter().any(|v| *v != 0.0) {
            let (a, ev, it) = line_search(problem, (&x, &d), (0.0, reach), penalty)?;
            searches += 1;
            iterations += it;
            if ev < e {
                x.iter_mut().zip(&d).for_each(|(x, d)| *x += a * d);
                e = ev;
                accepted += 1;
            }
        }
        if before - e < s.rel_tol * before.abs() {
            converged = true;
            break;
        }
    }
    Ok(Descent {
        x,
        energy: e,
        sweeps,
        line_searches: (searches, accepted),
        iterations,
        converged,
    })
}

/// Stage 4: the held offset `delta` and the on-line profiles on the trajectory as written
/// (`full`); the on-line profiles are kept only when admissible there and at most the held
/// energy, else the held profile replaces them. Returns the held totals, the profiles kept,
/// their totals and whether the held profile replaced them.
fn finish(
    problem: &Problem,
    full: &Trajectory,
    delta: f64,
    profiles: Vec<GuideProfile>,
) -> Result<(EnergyTotals, Vec<GuideProfile>, EnergyTotals, bool), Error> {
    let k = problem.accounting.index();
    let s = problem.settings;
    let held: Vec<GuideProfile> = (0..problem.guides)
        .map(|_| GuideProfile::constant(delta, full.duration()))
        .collect();
    // A descent that took no step leaves the held profile itself (not a copy through more
    // knots, whose spline rounds differently).
    if profiles
        .iter()
        .all(|p| p.is_constant() && p.offsets()[0] == delta)
    {
        let fixed = (problem.energy)(full, &held)?;
        return Ok((fixed.clone(), held, fixed, false));
    }
    let (fixed, online) = rayon::join(
        || (problem.energy)(full, &held),
        || (problem.energy)(full, &profiles),
    );
    let fixed = fixed?;
    let keep = match &online {
        Ok(t) => {
            t.energy[k] <= fixed.energy[k]
                && t.min_leg_measure >= s.min_leg_measure
                && t.min_parallel_measure >= s.min_parallel_measure
        }
        Err(_) => false,
    };
    match online {
        Ok(t) if keep => Ok((fixed, profiles, t, false)),
        _ => Ok((fixed.clone(), held, fixed, true)),
    }
}

/// The energy-optimal guide profiles of `model` along `spec` under `accounting` (see the
/// module's stages), with the energy `energy` and the caller's predicate `admissible`.
///
/// Errors: settings that cannot run ([`Settings::check`]), a mechanism without guides, a
/// trajectory that cannot be sampled, no admissible held offset, or the held offset failing on
/// the trajectory as written.
pub fn resolve(
    model: &Mechanism,
    spec: &TrajectorySpec,
    accounting: Accounting,
    settings: &Settings,
    energy: EnergyFn,
    admissible: Admissible,
) -> Result<Resolution, Error> {
    settings.check()?;
    let guides = model.n_guides();
    if guides == 0 {
        return Err(Error::Invalid(format!(
            "redundancy: mechanism `{}` has no guide to move",
            model.name
        )));
    }
    let full = spec.build()?;
    let (search, search_dt) = search_trajectory(spec, settings.search_dt)?;
    let problem = Problem::new(&search, energy, admissible, accounting, guides, settings);
    let (delta, e_fixed, grid, held_iters) = best_fixed(&problem)?;
    let x0 = vec![delta; guides * settings.knots];
    let descent = coordinate_descent(&problem, x0, e_fixed)?;
    assert!(
        descent.energy <= e_fixed,
        "the descent only takes steps that lower the energy"
    );
    let found = problem.profiles(&descent.x)?;
    let (fixed_totals, profiles, totals, fell_back) = finish(&problem, &full, delta, found)?;
    let k = accounting.index();
    assert!(
        totals.energy[k] <= fixed_totals.energy[k],
        "the on-line profile is never worse than the best held offset"
    );
    Ok(Resolution {
        accounting,
        settings: settings.clone(),
        dt: (search_dt, full.dt),
        fixed: Fixed {
            delta,
            energy_search: e_fixed,
            totals: fixed_totals,
            grid,
        },
        profiles,
        energy_search: if fell_back { e_fixed } else { descent.energy },
        totals,
        sweeps: descent.sweeps,
        line_searches: descent.line_searches,
        iterations: held_iters + descent.iterations,
        evaluations: problem.counts(),
        converged: descent.converged,
        fell_back,
    })
}

/// One instant of a motion with moving guides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Time (s).
    pub time: f64,
    /// The first guide's offset δ (m), rate δ̇ (m/s) and acceleration δ̈ (m/s²).
    pub guide: GuideMotion,
    /// The power drawn under every accounting (W), eq. (14) with the guides' `f·δ̇`.
    pub power: Energies,
    /// Energy drawn since the start under every accounting (J), trapezoid rule at the
    /// trajectory's own step.
    pub energy: Energies,
}

/// The motion of `model` along `traj` with guide `k` following `profiles[k]`: every
/// `stride`-th sample (and the last) as a [`Point`], the energies integrated over every sample.
/// The inverse dynamics is the general path's ([`chain::inverse_dynamics`]); errors name the
/// sample.
pub fn series(
    model: &Mechanism,
    traj: &Trajectory,
    profiles: &[GuideProfile],
    stride: usize,
) -> Result<Vec<Point>, Error> {
    let stride = stride.max(1);
    let mut data = Data::new(model);
    let mut guides = vec![GuideMotion::default(); profiles.len()];
    let last = traj.n_samples() - 1;
    let mut out = Vec::with_capacity(last / stride + 2);
    let (mut energy, mut prev) = ([0.0; 4], [0.0; 4]);
    for s in traj.samples() {
        for (g, p) in guides.iter_mut().zip(profiles) {
            *g = p.eval(s.time);
        }
        chain::inverse_dynamics(model, &mut data, &s.motion, &guides).map_err(|e| {
            e.at(At {
                index: s.index,
                time: s.time,
            })
        })?;
        let power = energy::powers(chain::actuator_powers(model, &data, &guides)?);
        if s.index > 0 {
            for k in 0..4 {
                energy[k] += 0.5 * traj.dt * (prev[k] + power[k]);
            }
        }
        prev = power;
        if s.index % stride == 0 || s.index == last {
            out.push(Point {
                time: s.time,
                guide: guides.first().copied().unwrap_or_default(),
                power,
                energy,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Profile, Raster};
    use nalgebra::Vector2;

    /// A short raster (4 lines of 0.5 s, 0.05 s steps, 2 ms samples).
    fn spec() -> TrajectorySpec {
        TrajectorySpec::Raster {
            raster: Raster {
                centre: Vector2::zeros(),
                side: 0.2,
                step: 0.05,
                horizontal_duration: 0.5,
                vertical_duration: 0.05,
                phi: 0.0,
            },
            profile: Profile::Quintic,
            dt: 0.002,
        }
    }

    /// A hand-built energy with a known optimum: `E = E₀ + ∫ w(t) (δ(t) − δ*(t))² dt` over the
    /// samples, with a target `δ*(t)` inside the range and a weight that makes some instants
    /// matter more. Its minimiser over the profiles is near the target's own spline.
    fn quadratic(
        target: impl Fn(f64) -> f64 + Sync,
    ) -> impl Fn(&Trajectory, &[GuideProfile]) -> Result<EnergyTotals, Error> + Sync {
        move |traj, guides| {
            let mut e = 10.0;
            for s in traj.samples() {
                let d = guides[0].eval(s.time).offset - target(s.time);
                let w = 1.0 + (s.time / traj.duration());
                e += traj.dt * w * d * d;
            }
            Ok(EnergyTotals {
                energy: [e; 4],
                positive_work: vec![],
                peak_torque: vec![],
                peak_guide_force: vec![],
                kinetic: (0.0, 0.0),
                potential: (0.0, 0.0),
                min_leg_measure: 1.0,
                min_parallel_measure: 1.0,
                samples: traj.n_samples(),
            })
        }
    }

    /// A 3RRR with a guide along x under its third leg's base revolute.
    fn one_guide() -> Mechanism {
        use crate::mechanism::{Guide, Leg, Link, Platform};
        let link = Link {
            length: 0.4,
            mass: 1.0,
            com: 0.2,
            inertia: 0.01,
        };
        let leg = |a: f64| {
            let (s, c) = a.to_radians().sin_cos();
            Leg::new(
                Vector2::new(0.5 * c, 0.5 * s),
                Vector2::new(0.1 * c, 0.1 * s),
                link.clone(),
                link.clone(),
            )
        };
        let guided = leg(270.0).guide(Some(Guide {
            direction: Vector2::new(1.0, 0.0),
            offset: 0.0,
            actuated: true,
        }));
        let platform = Platform {
            mass: 0.1,
            inertia: 1e-3,
            com: Vector2::zeros(),
        };
        Mechanism::new(
            "test",
            vec![leg(30.0), leg(150.0), guided],
            platform,
            Vector2::zeros(),
        )
        .expect("valid mechanism")
    }

    fn settings() -> Settings {
        Settings {
            max_sweeps: 40,
            rel_tol: 1e-14,
            delta_tol: 1e-7,
            max_line_iters: 60,
            ..Settings::new((-0.3, 0.3), (0.05, 0.02))
        }
    }

    /// The profile through [`knot_values`] is the B-spline itself (de Boor's values between the
    /// knots too), at rest at both ends, inside its control offsets' range, and exactly held
    /// for equal control offsets.
    #[test]
    fn control_offsets_give_the_bspline() {
        let st = settings();
        let u = st.knot_fractions();
        let c = [0.3, -0.1, 0.3, 0.3, -0.3, 0.2, 0.3];
        let p = GuideProfile::new(u.clone(), knot_values(&u, &c), 2.0).expect("profile");
        let mut t = vec![0.0; 3];
        t.extend_from_slice(&u);
        t.extend([1.0; 3]);
        let mut ctrl = vec![c[0]];
        ctrl.extend(c);
        ctrl.push(c[6]);
        let mut checked = 0;
        for k in 0..=500 {
            let x = k as f64 / 500.0;
            let (a, b) = (p.eval(2.0 * x).offset, de_boor(&t, &ctrl, x));
            assert!((a - b).abs() < 1e-14, "at {x}: {a} vs {b}");
            assert!((-0.3 - 1e-15..=0.3 + 1e-15).contains(&a), "at {x}: {a}");
            checked += 1;
        }
        assert_eq!(checked, 501);
        assert!(p.eval(1e-9).rate.abs() < 1e-6 && p.eval(2.0 - 1e-9).rate.abs() < 1e-6);
        let held = knot_values(&u, &[0.1234; 7]);
        assert!(held.iter().all(|&v| v == 0.1234));
    }

    /// Knots placed unevenly ([`Settings::with_knot_fractions`]): the profile through
    /// [`knot_values`] is still the B-spline (de Boor's values between the knots), the
    /// profiles are built on those knots, and a list that is not strictly increasing from 0 to
    /// 1 is refused naming the field.
    #[test]
    fn uneven_knots_give_the_bspline() {
        let u = vec![0.0, 0.1, 0.45, 0.5, 1.0];
        let st = settings().with_knot_fractions(u.clone());
        assert_eq!((st.knots, st.knot_fractions()), (5, u.clone()));
        st.check().expect("valid");
        let c = [0.2, -0.1, 0.25, 0.0, -0.2];
        let p = GuideProfile::new(u.clone(), knot_values(&u, &c), 3.0).expect("profile");
        let mut t = vec![0.0; 3];
        t.extend_from_slice(&u);
        t.extend([1.0; 3]);
        let mut ctrl = vec![c[0]];
        ctrl.extend(c);
        ctrl.push(c[4]);
        let mut checked = 0;
        for k in 0..=400 {
            let x = k as f64 / 400.0;
            let (a, b) = (p.eval(3.0 * x).offset, de_boor(&t, &ctrl, x));
            assert!((a - b).abs() < 1e-13, "at {x}: {a} vs {b}");
            checked += 1;
        }
        assert_eq!(checked, 401);
        let traj = spec().build().expect("path");
        let f = quadratic(|_| 0.0);
        let problem = Problem::new(&traj, &f, &always, Accounting::Net, 1, &st);
        assert_eq!(problem.profiles(&c).expect("profiles")[0].knots(), &u[..]);
        for bad in [vec![0.0, 0.6, 0.5, 1.0], vec![0.1, 0.5, 1.0]] {
            let e = settings()
                .with_knot_fractions(bad)
                .check()
                .expect_err("refused");
            assert!(e.to_string().contains("knot_at"), "{e}");
        }
    }

    /// The search step is the largest whole multiple of `dt` dividing every segment.
    #[test]
    fn search_step_divides_every_segment() {
        let (t, dt) = search_trajectory(&spec(), 0.03).expect("samples");
        // Multiples of 2 ms up to 30 ms: 10 ms is the largest dividing 0.5 s and 0.05 s.
        assert!((dt - 0.01).abs() < 1e-15, "{dt}");
        assert!((t.duration() - spec().build().expect("full").duration()).abs() < 1e-12);
        let (_, same) = search_trajectory(&spec(), 0.001).expect("samples");
        assert_eq!(same, 0.002);
    }

    /// On a hand-built energy whose minimiser is a profile through known knot offsets, the
    /// held stage finds the best constant and the descent recovers the knots.
    #[test]
    fn recovers_a_known_optimum() {
        let st = settings();
        let duration = spec().build().expect("full").duration();
        let want = [0.05, 0.12, -0.08, 0.0, 0.15, 0.1, -0.02];
        let u = st.knot_fractions();
        let target =
            GuideProfile::new(u.clone(), knot_values(&u, &want), duration).expect("target profile");
        let want_knots = target.offsets().to_vec();
        let f = quadratic(move |t| target.eval(t).offset);
        let r =
            resolve(&one_guide(), &spec(), Accounting::Net, &st, &f, &always).expect("resolves");
        let got = r.profiles[0].offsets();
        let worst = got
            .iter()
            .zip(&want_knots)
            .fold(0.0_f64, |m, (g, w)| m.max((g - w).abs()));
        assert!(worst < 1e-4, "knots {got:?} vs {want_knots:?}");
        let (online, fixed) = r.energies();
        assert!(
            online <= fixed && online - 10.0 < 1e-8,
            "{online} vs {fixed}"
        );
        assert!(!r.fell_back && r.converged);
        // The held stage's best constant is the weighted mean of the target, inside its range.
        assert!(r.fixed.delta > -0.08 && r.fixed.delta < 0.15);
        assert!(r.iterations > 0 && r.evaluations.0 > r.line_searches.0);
    }

    /// The range and the caller's predicate are hard constraints: a target outside the range
    /// is followed only to the range's edge, a predicate refusing large offsets caps them, and
    /// the result is never worse than the best held offset.
    #[test]
    fn constraints_hold() {
        let st = Settings {
            range: (-0.1, 0.1),
            ..settings()
        };
        let f = quadratic(|t| if t < 0.5 { -0.25 } else { 0.25 });
        let cap = |p: &[GuideProfile]| p[0].range(200).1 <= 0.05;
        let r = resolve(&one_guide(), &spec(), Accounting::Net, &st, &f, &cap).expect("resolves");
        let (lo, hi) = r.delta_range();
        assert!(lo >= -0.1 && hi <= 0.05 + 1e-12, "{lo}..{hi}");
        let (online, fixed) = r.energies();
        assert!(online < fixed, "{online} vs {fixed}");
        assert!(r.evaluations.1 > 0, "the predicate rejected something");
        let none = |_: &[GuideProfile]| false;
        assert!(resolve(&one_guide(), &spec(), Accounting::Net, &st, &f, &none).is_err());
    }

    /// The same problem gives the same result bit for bit on one thread and on several.
    #[test]
    fn deterministic_across_thread_counts() {
        let st = Settings {
            max_sweeps: 3,
            ..settings()
        };
        let f = quadratic(|t| 0.1 * (3.0 * t).sin());
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| {
                resolve(&one_guide(), &spec(), Accounting::Net, &st, &f, &always).expect("resolves")
            })
        };
        assert_eq!(run(1), run(3));
    }

    /// Bad settings and a mechanism without a guide are refused with the field named.
    #[test]
    fn refuses_bad_input() {
        let f = quadratic(|_| 0.0);
        let bad = Settings {
            range: (0.2, -0.2),
            ..settings()
        };
        let e = resolve(&one_guide(), &spec(), Accounting::Net, &bad, &f, &always)
            .expect_err("refused");
        assert!(e.to_string().contains("range"), "{e}");
        let few = Settings {
            knots: 1,
            ..settings()
        };
        assert!(few.check().is_err());
    }
}
