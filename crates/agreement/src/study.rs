//! Simulation settings that certify themselves: the convergence study behind
//! `[simulation] settings = "auto"`, and the error budget of every simulated check.
//!
//! # The study
//! Starting from the scenario's settings (the trajectory's step, the default PGS sweeps) the
//! simulation runs at three settings side by side: the current `(dt, k)`, a coarser step
//! `(r·dt, k)` (`r = 2` where the trajectory allows it, or the previous round's step) and half
//! the sweeps `(dt, k/2)`. For every scored quantity `e` (the checks of
//! [`super::simulation::scored_checks`]):
//!
//! * the **observed order** in dt is `p = ln(e(r·dt) / e(dt)) / ln r`;
//! * the **discretisation** part at dt is the Richardson estimate with the expected order `q`
//!   (2 for the torques, forces, energies and poses, whose error is O(dt²); 1 at segment
//!   boundaries): `D = (e(r·dt) − e(dt)) / (r^q − 1)`, clipped at 0;
//! * the **solver** part is the rest, `S = e(dt, k) − D`, clipped at 0 (the two parts add up to
//!   the value when the errors add); the sweep pair shows it converging: at `k/2` sweeps the
//!   same rest is `S½ = e(dt, k/2) − D`, and PGS, which converges geometrically, makes
//!   `S / S½` the rate per `k/2` sweeps.
//!
//! When a quantity exceeds its tolerance the next settings are predicted from those parts, not
//! by blind doubling: each part is given its share of `TARGET`·tolerance (the step at least
//! `STEP_SHARE` of it); while a solver part dominates only the sweeps are raised (a
//! discretisation part measured with an unconverged solver is not reliable); the step shrinks by
//! `(share / D)^(1/q)` (then rounded to the trajectory's step divided by a whole number, so every
//! segment stays a whole number of steps), and the sweeps grow with the geometric rate measured
//! between `k/2` and `k` (doubling when that rate is not measurable). The most demanding
//! quantity decides. One setting changes at a time: a round that refines the step keeps the
//! sweeps, so that round's coarser-step run is the previous round's main run, reused as it
//! stands (likewise the half-sweeps run when the sweeps exactly doubled); only the missing runs
//! are made. The budget is bounded: at most [`Study::max_refinements`] refinements,
//! the step no finer than [`Study::min_dt`], the sweeps no more than
//! [`Study::max_pgs_iterations`]; a quantity that cannot reach its tolerance within them ends
//! the study with a one-line error naming the scenario file and the quantity. A failing quantity
//! that does not respond to the settings at all ([`Budget::insensitive`], e.g. a wrong analytic
//! model) ends the study at the current settings: its check fails in the report. Nothing is
//! kept between calls: the same scenario takes the same path on every run.

// Negated comparisons are deliberate: a NaN must count as exceeding a bound.

use super::{simulation, Check, Comparison, Progress};
use pkm_engines::simulation::{self as sim, SimulationReport};
use pkm_model::error::Error;
use pkm_scenario::simulation::Study;
use pkm_scenario::Scenario;

/// The fraction of a tolerance the study aims at when it refines (room for the prediction's
/// error).
pub const TARGET: f64 = 0.9;

/// The smallest share of the target given to the discretisation part when both parts must
/// fall: a finer step costs in proportion while the solver part falls geometrically with the
/// sweeps, so the step gets the larger share.
const STEP_SHARE: f64 = 0.7;

/// Tolerance on the observed order of the torque error in dt (against the expected 2).
pub const ORDER_TOLERANCE: f64 = 0.3;

/// Name of the check on the observed order of the torque error.
pub const ORDER_CHECK: &str = "observed order of the torque error in dt";

/// The solver settings of one set of runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Time step (s).
    pub dt: f64,
    /// PGS sweeps of the motion-driven and torque-driven runs.
    pub pgs: usize,
    /// PGS sweeps of the redundancy-split runs.
    pub split_pgs: usize,
}

impl Settings {
    /// `dt 0.001 s, 128 PGS sweeps (256 in split runs)`; `split` with redundant actuation.
    pub fn describe(&self, split: bool) -> String {
        let mut s = format!("dt {} s, {} PGS sweeps", sig(self.dt), self.pgs);
        if split {
            s.push_str(&format!(" ({} in split runs)", self.split_pgs));
        }
        s
    }

    /// The same settings with half the sweeps (at least one).
    fn fewer_sweeps(&self) -> Settings {
        Settings {
            pgs: (self.pgs / 2).max(1),
            split_pgs: (self.split_pgs / 2).max(1),
            ..*self
        }
    }
}

/// A number to four significant digits, without trailing zeros.
fn sig(x: f64) -> String {
    let s = format!("{x:.4e}");
    match s.split_once('e') {
        Some((m, e)) => {
            let m = m.trim_end_matches('0').trim_end_matches('.');
            let v: f64 = format!("{m}e{e}").parse().unwrap_or(x);
            format!("{v}")
        }
        None => s,
    }
}

/// One scored quantity's error budget at the chosen settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Budget {
    /// The check's name.
    pub name: String,
    /// Unit of the values (`""` dimensionless).
    pub unit: String,
    /// Value at the chosen settings.
    pub value: f64,
    /// Its tolerance.
    pub tolerance: f64,
    /// Value at the coarser step.
    pub coarse: f64,
    /// Value with half the sweeps.
    pub fewer_sweeps: f64,
    /// Expected order in dt (2, or 1 at segment boundaries).
    pub expected_order: f64,
    /// Observed order in dt, `ln(coarse / value) / ln r` (NaN when a value is 0).
    pub order: f64,
    /// Richardson estimate of the discretisation part (same unit as the value).
    pub discretisation: f64,
    /// Estimate of the solver-convergence part (the rest beyond the discretisation part).
    pub solver: f64,
    /// The same rest with half the sweeps.
    pub solver_fewer: f64,
}

impl Budget {
    /// Whether the value meets its tolerance (a NaN does not).
    pub fn passes(&self) -> bool {
        self.value <= self.tolerance
    }

    /// Whether the value hardly responds to the settings: the discretisation part and the
    /// change with half the sweeps together below a tenth of it. No refinement can bring such a
    /// quantity down (a model disagreement, not a settings problem): the study stops and the
    /// check fails in the report.
    pub fn insensitive(&self) -> bool {
        self.discretisation + (self.fewer_sweeps - self.value).max(0.0) < 0.1 * self.value
    }
}

/// One set of settings the study ran, with what it found.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The settings.
    pub settings: Settings,
    /// Scored quantities above their tolerance.
    pub failing: usize,
    /// The quantity with the largest value / tolerance and that ratio.
    pub worst: (String, f64),
}

/// A scenario's simulation at settings that meet its tolerances (or as fixed by the file),
/// with the study that found them and the error budget there.
#[derive(Clone, Debug, PartialEq)]
pub struct Certified {
    /// The simulation at the chosen settings (sensors as the scenario asks).
    pub report: SimulationReport,
    /// Whether the settings were chosen by the study (`settings = "auto"`).
    pub auto: bool,
    /// Every set of settings run, the last the chosen one.
    pub levels: Vec<Level>,
    /// The coarser step of the budget pair.
    pub coarse: Settings,
    /// The fewer-sweeps settings of the budget pair.
    pub fewer: Settings,
    /// Every scored quantity's budget at the chosen settings.
    pub budget: Vec<Budget>,
}

impl Certified {
    /// The chosen settings.
    pub fn settings(&self) -> Settings {
        self.levels.last().map(|l| l.settings).unwrap_or(Settings {
            dt: self.report.dt,
            pgs: self.report.spec.pgs_iterations,
            split_pgs: self.report.spec.split_pgs_iterations,
        })
    }
}

/// The scenario with its simulation at the settings `s` (e.g. [`Certified::settings`], for
/// further runs of the machine at the step and sweeps its study chose).
pub fn with_settings(scenario: &Scenario, s: Settings) -> Scenario {
    at(scenario, s, true)
}

/// The scenario with its simulation at `s` (sensors only when `sensors`).
fn at(scenario: &Scenario, s: Settings, sensors: bool) -> Scenario {
    let mut sc = scenario.clone();
    sc.simulation.dt = Some(s.dt);
    sc.simulation.pgs_iterations = s.pgs;
    sc.simulation.split_pgs_iterations = s.split_pgs;
    sc.simulation.sensors = sc.simulation.sensors && sensors;
    sc
}

/// The settings the scenario starts from, and its trajectory's sampling step.
fn start(scenario: &Scenario) -> Result<(Settings, f64), Error> {
    let base = {
        let mut sc = scenario.clone();
        sc.simulation.dt = None;
        sim::trajectory(&sc)?.dt
    };
    let spec = &scenario.simulation;
    let s = Settings {
        dt: spec.dt.unwrap_or(base),
        pgs: spec.pgs_iterations,
        split_pgs: spec.split_pgs_iterations,
    };
    Ok((s, base))
}

/// The coarser step of the budget pair at `dt`: `2·dt` when the trajectory can be sampled at
/// it, else the next coarser step `base / (m − 1)` of the `base / m` family, else `dt / 2`.
fn coarser(scenario: &Scenario, dt: f64, base: f64) -> f64 {
    let builds = |h: f64| {
        let mut sc = scenario.clone();
        sc.simulation.dt = Some(h);
        sim::trajectory(&sc).is_ok()
    };
    let m = (base / dt).round();
    [2.0 * dt, if m > 1.5 { base / (m - 1.0) } else { 0.0 }]
        .into_iter()
        .find(|&h| h > dt && builds(h))
        .unwrap_or(0.5 * dt)
}

/// A set of runs the study has made: its settings and its report (sensors only on a main run).
struct Made {
    settings: Settings,
    sensors: bool,
    report: SimulationReport,
}

/// Smallest step ratio accepted from an earlier round as the budget's step pair (closer steps
/// make the Richardson estimate `1 / (r^q − 1)` amplify the noise).
const MIN_PAIR_RATIO: f64 = 1.4;

/// The step partner of `s` among the runs made: the same sweeps at the nearest coarser step,
/// at least [`MIN_PAIR_RATIO`] coarser.
fn step_partner(made: &[Made], s: Settings) -> Option<usize> {
    made.iter()
        .enumerate()
        .filter(|(_, m)| {
            let t = m.settings;
            t.pgs == s.pgs && t.split_pgs == s.split_pgs && t.dt >= MIN_PAIR_RATIO * s.dt
        })
        .min_by(|a, b| a.1.settings.dt.total_cmp(&b.1.settings.dt))
        .map(|(i, _)| i)
}

/// The sweep partner of `s` among the runs made: the same step with half the sweeps (an
/// earlier round's main run when that round had half the sweeps).
fn sweep_partner(made: &[Made], s: Settings) -> Option<usize> {
    made.iter().position(|m| m.settings == s.fewer_sweeps())
}

/// The main run at `s` and its budget pair (indices into `made`): a coarser step and half the
/// sweeps. An earlier round's run that is such a member (the previous round's main run when
/// this round refined the step alone) serves as it stands; only the missing runs are made,
/// side by side.
fn runs_at(
    scenario: &Scenario,
    s: Settings,
    base: f64,
    made: &mut Vec<Made>,
    progress: &dyn Progress,
) -> Result<(usize, usize, usize), Error> {
    let sensors = scenario.simulation.sensors;
    let main = made
        .iter()
        .position(|m| m.settings == s && (m.sensors || !sensors));
    let step = step_partner(made, s);
    let sweep = sweep_partner(made, s);
    let coarse = Settings {
        dt: coarser(scenario, s.dt, base),
        ..s
    };
    let fewer = s.fewer_sweeps();
    let split = scenario.mechanism.actuated_legs().count() > 3;
    let run = |t: Settings, sensors: bool, what: &str, need: bool| {
        need.then(|| {
            let r = sim::validate_scenario(&at(scenario, t, sensors));
            progress.detail(&format!(
                "{}: {what} run at {} done",
                scenario.name,
                t.describe(split)
            ));
            r
        })
    };
    let (m, (c, f)) = rayon::join(
        || run(s, sensors, "main", main.is_none()),
        || {
            rayon::join(
                || run(coarse, false, "coarser-step", step.is_none()),
                || run(fewer, false, "fewer-sweeps", sweep.is_none()),
            )
        },
    );
    // In order, so the error reported is the same whatever the thread count.
    let mut index = |found: Option<usize>,
                     new: Option<Result<SimulationReport, Error>>,
                     t,
                     sensors| match (found, new) {
        (Some(i), _) => Ok(i),
        (None, Some(r)) => {
            made.push(Made {
                settings: t,
                sensors,
                report: r?,
            });
            Ok(made.len() - 1)
        }
        (None, None) => Err(Error::Invalid(format!(
            "scenario `{}`: the settings study lost a run",
            scenario.name
        ))),
    };
    let m = index(main, m, s, sensors)?;
    let c = index(step, c, coarse, false)?;
    let f = index(sweep, f, fewer, false)?;
    Ok((m, c, f))
}

/// The expected order in dt of a scored check.
fn expected_order(name: &str) -> f64 {
    if name.contains("at boundaries") {
        1.0
    } else {
        2.0
    }
}

/// The scored quantities of a report: every at-most check with a finite tolerance.
fn scored(r: &SimulationReport) -> Vec<Check> {
    simulation::scored_checks(r)
        .into_iter()
        .filter(|c| c.comparison == Comparison::AtMost && c.tolerance.is_finite())
        .collect()
}

/// Every scored quantity's budget from the main run and the pair (`ratio`: coarse dt / dt).
pub fn budget(
    main: &SimulationReport,
    coarse: &SimulationReport,
    fewer: &SimulationReport,
    ratio: f64,
) -> Vec<Budget> {
    let (cs, fs) = (scored(coarse), scored(fewer));
    let value_in = |v: &[Check], name: &str| {
        v.iter()
            .find(|c| c.name == name)
            .map_or(f64::NAN, |c| c.value)
    };
    scored(main)
        .into_iter()
        .map(|c| {
            let e_c = value_in(&cs, &c.name);
            let e_f = value_in(&fs, &c.name);
            let q = expected_order(&c.name);
            let order = if c.value > 0.0 && e_c > 0.0 {
                (e_c / c.value).ln() / ratio.ln()
            } else {
                f64::NAN
            };
            let d = ((e_c - c.value) / (ratio.powf(q) - 1.0)).max(0.0);
            Budget {
                expected_order: q,
                order,
                discretisation: d,
                solver: (c.value - d).max(0.0),
                solver_fewer: (e_f - d).max(0.0),
                coarse: e_c,
                fewer_sweeps: e_f,
                value: c.value,
                tolerance: c.tolerance,
                unit: c.unit,
                name: c.name,
            }
        })
        .collect()
}

/// The level record of a budget.
fn level(settings: Settings, budget: &[Budget]) -> Level {
    let worst = budget
        .iter()
        .map(|b| (b.name.clone(), b.value / b.tolerance))
        .fold(
            (String::new(), 0.0),
            |a, b| {
                if !(b.1 <= a.1) {
                    b
                } else {
                    a
                }
            },
        );
    Level {
        settings,
        failing: budget.iter().filter(|b| !b.passes()).count(),
        worst,
    }
}

/// What the study may change, and how far.
struct Limits<'a> {
    study: &'a Study,
    base: f64,
    min_dt: f64,
}

/// Factor beyond its tolerance at which a quantity's discretisation part, extrapolated to the
/// smallest step, is declared out of reach without running there.
const HOPELESS: f64 = 10.0;

/// What one failing quantity asks for.
struct Request {
    /// The step it needs (s).
    dt: f64,
    /// The factor on the sweeps it needs (1: none).
    sweeps: f64,
    /// Its solver part dominates: refine the sweeps before the step (a discretisation part
    /// measured with an unconverged solver is not reliable).
    solver_first: bool,
}

/// The settings one failing quantity asks for, or why it cannot get there.
fn request(b: &Budget, s: Settings, fewer: Settings, lim: &Limits) -> Result<Request, String> {
    let target = TARGET * b.tolerance;
    let (d, sv) = (b.discretisation, b.solver);
    if !(d + sv > 0.0) {
        return Err(format!(
            "it changes neither with the step ({} at the coarser step) nor with the sweeps ({} \
             with half), so no setting reaches it",
            sig(b.coarse),
            sig(b.fewer_sweeps)
        ));
    }
    let share_d = if !(d > 0.0) {
        0.0
    } else if !(sv > 0.0) {
        target
    } else {
        target * (d / (d + sv)).max(STEP_SHARE)
    };
    let share_s = target - share_d;
    let solver_first = sv >= d && sv > share_s;
    let mut dt = s.dt;
    if d > share_d && !solver_first {
        let q = b.expected_order;
        let at_min = d * (lim.min_dt / s.dt).powf(q);
        let finest = s.dt <= lim.min_dt * (1.0 + 1e-9);
        if !lim.study.dt || finest || at_min > HOPELESS * b.tolerance {
            return Err(format!(
                "its discretisation part {} would still be {} at {}",
                sig(d),
                sig(if lim.study.dt { at_min } else { d }),
                if lim.study.dt {
                    format!("the smallest step min_dt = {} s", sig(lim.min_dt))
                } else {
                    "the step the scenario fixes".into()
                }
            ));
        }
        dt = (s.dt * (share_d / d).powf(1.0 / q)).max(lim.min_dt);
    }
    let mut factor = 1.0;
    if sv > share_s {
        // Geometric convergence: the solver part at k/2 and at k.
        let (a, bb) = (b.solver_fewer, sv);
        let k = s.pgs.max(s.split_pgs) as f64;
        let dk = k - fewer.pgs.max(fewer.split_pgs) as f64;
        factor = if a > bb && bb > 0.0 && dk > 0.0 {
            let rate = (a / bb).ln() / dk;
            (1.0 + (bb / share_s).ln() / rate / k).max(1.25)
        } else {
            2.0
        };
        factor = factor.min(4.0);
        let can = (lim.study.pgs || lim.study.split_pgs)
            && (s.pgs.max(s.split_pgs) as f64) < lim.study.max_pgs_iterations as f64;
        if !can {
            return Err(format!(
                "its solver part {} needs more PGS sweeps than {}",
                sig(sv),
                if lim.study.pgs || lim.study.split_pgs {
                    format!("max_pgs_iterations = {}", lim.study.max_pgs_iterations)
                } else {
                    "the scenario fixes".into()
                }
            ));
        }
    }
    Ok(Request {
        dt,
        sweeps: factor,
        solver_first,
    })
}

/// The next settings from the failing quantities' budgets, or the error naming the first that
/// cannot be reached. While any failing quantity is dominated by its solver part only the
/// sweeps are raised.
fn refine(
    scenario: &Scenario,
    s: Settings,
    fewer: Settings,
    budget: &[Budget],
    lim: &Limits,
) -> Result<Settings, Error> {
    let requests = budget
        .iter()
        .filter(|b| !b.passes())
        .map(|b| request(b, s, fewer, lim).map_err(|why| unreachable(scenario, b, s, &why)))
        .collect::<Result<Vec<_>, _>>()?;
    let solver_first = requests.iter().any(|r| r.solver_first);
    let factor = requests.iter().map(|r| r.sweeps).fold(1.0, f64::max);
    let mut dt = if solver_first {
        s.dt
    } else {
        requests.iter().map(|r| r.dt).fold(s.dt, f64::min)
    };
    // The step: the trajectory's step divided by a whole number, at most 4× finer per refinement.
    if dt < s.dt {
        let m_now = (lim.base / s.dt).round();
        let m_max = (lim.base / lim.min_dt).floor().max(1.0);
        let m = (lim.base / dt)
            .ceil()
            .max(m_now + 1.0)
            .min(4.0 * m_now)
            .min(m_max);
        dt = lim.base / m;
    }
    // One setting at a time: a round that refines the step keeps the sweeps, so this round's
    // main run is the next one's step partner (the sweeps follow in a later round if needed).
    let refined = dt < s.dt;
    let grow = |k: usize, free: bool| {
        if free && factor > 1.0 && !refined {
            let v = (k as f64 * factor / 8.0).ceil() as usize * 8;
            v.clamp(k, lim.study.max_pgs_iterations.max(k))
        } else {
            k
        }
    };
    Ok(Settings {
        dt,
        pgs: grow(s.pgs, lim.study.pgs),
        split_pgs: grow(s.split_pgs, lim.study.split_pgs),
    })
}

/// The one-line error of a quantity the study cannot bring under its tolerance.
fn unreachable(scenario: &Scenario, b: &Budget, s: Settings, why: &str) -> Error {
    Error::Scenario {
        file: scenario.path.display().to_string(),
        field: "simulation.settings".into(),
        reason: format!(
            "scenario `{}`: `{}` = {} exceeds its tolerance {} at {}: {why}",
            scenario.name,
            b.name,
            sig(b.value),
            sig(b.tolerance),
            s.describe(true)
        ),
    }
}

/// The scenario's simulation at settings that meet every scored tolerance (`settings =
/// "auto"`), or at its fixed settings, with the error budget there (see the module
/// documentation). Errors: a run that cannot be built or diverges, and (auto) a quantity the
/// study's budget cannot bring under its tolerance.
pub fn certify(scenario: &Scenario) -> Result<Certified, Error> {
    certify_with(scenario, &super::Silent)
}

/// [`certify`], telling `progress` ([`Progress::detail`]) each round's settings and each run as
/// it ends. The result does not depend on `progress`.
pub fn certify_with(scenario: &Scenario, progress: &dyn Progress) -> Result<Certified, Error> {
    let (mut s, base) = start(scenario)?;
    let study = scenario.simulation.study.clone();
    let lim = study.as_ref().map(|st| Limits {
        study: st,
        base,
        min_dt: st.min_dt.unwrap_or(base / 10.0).min(s.dt),
    });
    let split = scenario.mechanism.actuated_legs().count() > 3;
    let mut levels = Vec::new();
    let mut made = Vec::new();
    let rounds = study.as_ref().map_or(0, |st| st.max_refinements);
    for round in 0..=rounds {
        progress.detail(&format!(
            "{}: settings round {} at {}",
            scenario.name,
            round + 1,
            s.describe(split)
        ));
        let (m, c, f) = runs_at(scenario, s, base, &mut made, progress)?;
        let (coarse, fewer) = (made[c].settings, made[f].settings);
        let b = budget(
            &made[m].report,
            &made[c].report,
            &made[f].report,
            coarse.dt / s.dt,
        );
        levels.push(level(s, &b));
        // Done when every quantity passes, or when one that fails does not respond to the
        // settings (refining cannot help it; its check fails in the report).
        let done = b.iter().all(Budget::passes) || b.iter().any(|x| !x.passes() && x.insensitive());
        let Some(lim) = lim.as_ref().filter(|_| !done) else {
            return Ok(Certified {
                report: made.swap_remove(m).report,
                auto: study.is_some(),
                levels,
                coarse,
                fewer,
                budget: b,
            });
        };
        if round == rounds {
            let worst = b
                .iter()
                .filter(|b| !b.passes())
                .fold(None::<&Budget>, |a, x| match a {
                    Some(y) if !(x.value / x.tolerance > y.value / y.tolerance) => a,
                    _ => Some(x),
                });
            if let Some(w) = worst {
                let why = format!("{} refinements spent (max_refinements)", rounds);
                return Err(unreachable(scenario, w, s, &why));
            }
        }
        let next = refine(scenario, s, fewer, &b, lim)?;
        if next == s {
            let w = b.iter().find(|b| !b.passes());
            if let Some(w) = w {
                return Err(unreachable(scenario, w, s, "no setting left to refine"));
            }
        }
        s = next;
    }
    Err(Error::Invalid(format!(
        "scenario `{}`: the settings study ended without a result",
        scenario.name
    )))
}

/// The study's checks: the observed order of the torque error in dt (the largest torque RMS
/// error, against 2 within [`ORDER_TOLERANCE`]).
pub fn checks(c: &Certified) -> Vec<Check> {
    let torque = c
        .budget
        .iter()
        .filter(|b| {
            ["torque", "force"]
                .iter()
                .any(|q| b.name.contains(&format!("{q} rel. RMS error")))
        })
        .fold(None::<&Budget>, |a, x| match a {
            Some(y) if !(x.value > y.value) => a,
            _ => Some(x),
        });
    let Some(b) = torque else {
        return Vec::new();
    };
    vec![Check::at_most(
        c.report.scenario.as_str(),
        ORDER_CHECK,
        (b.order - b.expected_order).abs(),
        ORDER_TOLERANCE,
        "",
        format!(
            "|p − 2| of `{}`: observed order p = {:.3} between dt = {} s and {} s",
            b.name,
            b.order,
            sig(c.coarse.dt),
            sig(c.settings().dt)
        ),
    )]
}
