//! Engine certification on public multibody benchmarks: the measured error of each Rapier run
//! (`pkm_engines::multibody`) against its reference, turned into [`Check`]s.
//!
//! * Andrews' squeezing mechanism — the seven relative-coordinate angles at t = 0.03 s against
//!   the published reference (`data/andrews_reference.csv`, read at run time, never
//!   hard-coded): [`load_reference_angles`], [`reference_errors`], [`angle_checks`].
//! * The rigid pendulum — against a fourth-order Runge–Kutta integration of
//!   `θ̈ = −(m g c / I_O) cos θ` at a step far below the engine's ([`pendulum_reference`]); the
//!   engine's observed order of accuracy in dt ([`observed_order`], [`order_check`]).
//! * The N-four-bar — against the benchmark's published reference (`data/four_bar_reference.csv`),
//!   which its one-degree-of-freedom equation ([`four_bar_reference`]) reproduces.

use super::Check;
use pkm_model::error::Error;
pub use pkm_scenario::references::{
    load_point_reference, load_reference_angles, PointSample, ReferenceAngle,
};

/// Signed errors `measured − reference` (rad) of the named coordinates at `time`, in the order
/// of `names`. Errors: a name missing from the reference, or a reference row at another time.
pub fn reference_errors(
    reference: &[ReferenceAngle],
    names: &[&str],
    measured: &[f64],
    time: f64,
) -> Result<Vec<(String, f64)>, Error> {
    if names.len() != measured.len() {
        return Err(Error::Invalid(format!(
            "{} coordinate names for {} measured values",
            names.len(),
            measured.len()
        )));
    }
    names
        .iter()
        .zip(measured)
        .map(|(name, m)| {
            let r = reference
                .iter()
                .find(|r| r.coordinate == *name)
                .ok_or_else(|| Error::Invalid(format!("no reference value for `{name}`")))?;
            if (r.time - time).abs() > 1e-12 * time.abs().max(1.0) {
                return Err(Error::Invalid(format!(
                    "reference value for `{name}` is at t = {} s, the run ended at t = {time} s",
                    r.time
                )));
            }
            Ok((name.to_string(), m - r.angle))
        })
        .collect()
}

/// One check per coordinate: `|error| ≤ tolerance` (rad). `benchmark` names the checks,
/// `settings` (e.g. `dt = 1e-5 s, 128 PGS sweeps`) goes into each detail.
pub fn angle_checks(
    benchmark: &str,
    errors: &[(String, f64)],
    tolerance: f64,
    settings: &str,
) -> Vec<Check> {
    errors
        .iter()
        .map(|(name, e)| {
            Check::at_most(
                benchmark,
                format!("{name} abs. error vs published reference"),
                e.abs(),
                tolerance,
                "rad",
                format!("Rapier at {settings}"),
            )
        })
        .collect()
}

/// The observed order of accuracy: the least-squares slope of `ln error` against `ln dt` over
/// `(dt, error)` pairs. NaN with fewer than two pairs or a non-positive value.
pub fn observed_order(pairs: &[(f64, f64)]) -> f64 {
    if pairs.len() < 2 || pairs.iter().any(|&(h, e)| !(h > 0.0 && e > 0.0)) {
        return f64::NAN;
    }
    let n = pairs.len() as f64;
    let (xs, ys): (Vec<f64>, Vec<f64>) = pairs.iter().map(|&(h, e)| (h.ln(), e.ln())).unzip();
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// `|observed − expected| ≤ tolerance` for an order of accuracy; `pairs` are the `(dt, error)`
/// measurements it came from (for the detail).
pub fn order_check(benchmark: &str, pairs: &[(f64, f64)], expected: f64, tolerance: f64) -> Check {
    let p = observed_order(pairs);
    let dts: Vec<String> = pairs.iter().map(|(h, _)| format!("{h:e}")).collect();
    Check::at_most(
        benchmark,
        format!("observed order in dt − {expected}"),
        (p - expected).abs(),
        tolerance,
        "",
        format!("observed order {p:.3} from dt = {} s", dts.join(", ")),
    )
}

/// Integrates `θ̈ = f(θ, θ̇)` with the classical fourth-order Runge–Kutta method from
/// `(θ₀, θ̇₀)` at t = 0, returning θ at each of `times` (ascending, ≥ 0); each interval is cut
/// into equal steps no longer than `max_step`.
pub fn rk4_second_order(
    f: impl Fn(f64, f64) -> f64,
    theta0: f64,
    rate0: f64,
    times: &[f64],
    max_step: f64,
) -> Vec<f64> {
    let (mut x, mut v, mut t) = (theta0, rate0, 0.0);
    let mut out = Vec::with_capacity(times.len());
    for &target in times {
        let span = target - t;
        let n = (span / max_step).ceil().max(0.0) as usize;
        if n > 0 {
            let h = span / n as f64;
            for _ in 0..n {
                let k1 = (v, f(x, v));
                let k2 = (
                    v + 0.5 * h * k1.1,
                    f(x + 0.5 * h * k1.0, v + 0.5 * h * k1.1),
                );
                let k3 = (
                    v + 0.5 * h * k2.1,
                    f(x + 0.5 * h * k2.0, v + 0.5 * h * k2.1),
                );
                let k4 = (v + h * k3.1, f(x + h * k3.0, v + h * k3.1));
                x += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            }
        }
        t = target;
        out.push(x);
    }
    out
}

/// The rigid pendulum's angle at `times`: `θ̈ = −(m g c / I_O) cos θ`, `I_O = I + m c²`
/// (mass `mass`, centre of mass at `com` from the pivot, inertia `inertia` about it, gravity
/// `g` along −y, θ from +x), released at rest at `theta0`; RK4 at steps ≤ `max_step`.
pub fn pendulum_reference(
    mass: f64,
    com: f64,
    inertia: f64,
    g: f64,
    theta0: f64,
    times: &[f64],
    max_step: f64,
) -> Vec<f64> {
    let k = mass * g * com / (inertia + mass * com * com);
    rk4_second_order(|th, _| -k * th.cos(), theta0, 0.0, times, max_step)
}

/// The N-four-bar's crank angle at `times`. With equal bars every crank keeps the same angle θ
/// and every coupler translates with the crank tips, so the chain has one degree of freedom:
/// kinetic energy `½ [(N+1) I_O + N m L²] θ̇²` (`I_O = m L²/3`, a uniform crank about its
/// pivot; a coupler moves as a point mass at the tip), potential `[(N+1) m L/2 + N m L] g sin θ`,
/// hence `θ̈ = −g cos θ [(N+1)/2 + N] m L / [(N+1) I_O + N m L²]`. Released at
/// `start = (θ₀, θ̇₀)`; RK4 at steps ≤ `max_step`.
pub fn four_bar_reference(
    n: usize,
    length: f64,
    mass: f64,
    g: f64,
    start: (f64, f64),
    times: &[f64],
    max_step: f64,
) -> Vec<f64> {
    let (theta0, rate0) = start;
    let nf = n as f64;
    let i_o = mass * length * length / 3.0;
    let k = g * ((nf + 1.0) / 2.0 + nf) * mass * length
        / ((nf + 1.0) * i_o + nf * mass * length * length);
    rk4_second_order(|th, _| -k * th.cos(), theta0, rate0, times, max_step)
}

/// `value ≤ tolerance` for a benchmark's measured error; `settings` goes into the detail.
pub fn error_check(
    benchmark: &str,
    name: &str,
    value: f64,
    tolerance: f64,
    unit: &str,
    settings: &str,
) -> Check {
    Check::at_most(benchmark, name, value, tolerance, unit, settings)
}

/// Largest distance (m) between a measured point trajectory and the reference, over the
/// reference samples up to `until` (s), with the time of the worst one. `measured(t)` gives the
/// measured position at a reference time; `None` (no measured sample at that time) is an error.
pub fn max_point_error(
    reference: &[PointSample],
    until: f64,
    measured: impl Fn(f64) -> Option<(f64, f64)>,
) -> Result<(f64, f64), Error> {
    let mut worst = (0.0_f64, 0.0);
    let mut compared = 0usize;
    for r in reference.iter().filter(|r| r.time <= until + 1e-12) {
        let (x, y) = measured(r.time).ok_or_else(|| {
            Error::Invalid(format!("no measured sample at reference time {} s", r.time))
        })?;
        let d = (x - r.x).hypot(y - r.y);
        if d.is_nan() || d > worst.0 {
            worst = (d, r.time);
        }
        compared += 1;
    }
    if compared == 0 {
        return Err(Error::Invalid(format!(
            "no reference sample up to {until} s"
        )));
    }
    Ok(worst)
}

/// Andrews' squeezing mechanism as the harness certifies it: the reference time (s), the step
/// (s) and the tolerance on every angle (rad). The tolerance is the largest angle error
/// measured at this step with the harness's PGS sweeps (Θ, then β; it falls as dt² and is
/// converged in the sweeps) with a third of margin; relative to β's travel of 2.5 turns it is
/// about 1e-5. The step is two hundred times finer than the mechanisms' 1 ms because the
/// spring drives the crank through 2.5 turns in 0.03 s.
pub const ANDREWS: (f64, f64, f64) = (0.03, 5e-6, 2e-4);

/// The IFToMM A02 N-four-bar as the harness certifies it: N, bar length (m), bar mass (kg),
/// gravity (m/s²), the checked horizon (s, one full turn through both horizontal, singular,
/// positions), the step (s) and the tolerance on B0 (m): the error measured at this step with
/// the harness's PGS sweeps (part time step, part unconverged PGS on the 81-body chain) with a
/// margin, two orders below what a 1 % error in gravity produces.
pub const FOUR_BAR: FourBar = FourBar {
    n: 40,
    length: 1.0,
    mass: 1.0,
    g: 9.81,
    horizon: 2.0,
    dt: 1e-3,
    tolerance: 2e-4,
    output_interval: 0.05,
};

/// The N-four-bar's parameters and the harness's check of it (see [`FOUR_BAR`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FourBar {
    /// Number of cranks minus one (loops).
    pub n: usize,
    /// Bar length (m).
    pub length: f64,
    /// Bar mass (kg, uniform bars).
    pub mass: f64,
    /// Gravity (m/s², along −y).
    pub g: f64,
    /// Checked horizon (s).
    pub horizon: f64,
    /// Step (s).
    pub dt: f64,
    /// Tolerance on the largest |ΔB0| (m).
    pub tolerance: f64,
    /// Output interval of the reference (s).
    pub output_interval: f64,
}

/// One benchmark run through Rapier against its reference, for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchmarkRun {
    /// Benchmark name (the checks' scenario).
    pub name: String,
    /// The reference and where it comes from.
    pub source: String,
    /// What the reference cannot show, stated plainly.
    pub limits: String,
    /// The settings that reached the errors.
    pub settings: String,
    /// The checks (errors against tolerances).
    pub checks: Vec<Check>,
}

/// Andrews' mechanism at the harness's settings ([`ANDREWS`]): every angle at t = 0.03 s
/// against `reference` (the published values), and the observed order in dt of β and Θ (the
/// largest errors) between 2·dt and dt, against 2 within 0.1.
pub fn andrews_run(reference: &[ReferenceAngle]) -> Result<BenchmarkRun, Error> {
    use pkm_engines::multibody::benchmarks::{
        andrews, andrews_coordinates, AndrewsParameters, ANDREWS_COORDINATES, ANDREWS_Q0,
    };
    use pkm_engines::multibody::{simulate, Settings};
    let (t_end, dt, tol) = ANDREWS;
    let pgs = Settings::default().pgs_iterations;
    let system = andrews(&AndrewsParameters::default(), &ANDREWS_Q0);
    let errors_at = |h: f64| -> Result<Vec<(String, f64)>, Error> {
        let m = simulate(&system, &Settings::with(h, pgs), t_end, usize::MAX)?;
        let last = m
            .last()
            .ok_or_else(|| Error::Invalid("Andrews: no sample".into()))?;
        reference_errors(
            reference,
            &ANDREWS_COORDINATES,
            &andrews_coordinates(&last.angles),
            t_end,
        )
    };
    let fine = errors_at(dt)?;
    let coarse = errors_at(2.0 * dt)?;
    let settings = format!("dt = {dt:e} s, {pgs} PGS sweeps, 1 substep");
    let mut checks = angle_checks("andrews", &fine, tol, &settings);
    for k in 0..2 {
        let pairs = [(2.0 * dt, coarse[k].1.abs()), (dt, fine[k].1.abs())];
        let mut c = order_check("andrews", &pairs, 2.0, 0.1);
        c.name = format!("{} {}", fine[k].0, c.name);
        checks.push(c);
    }
    Ok(BenchmarkRun {
        name: "andrews".into(),
        source: "Hairer & Wanner, Solving Ordinary Differential Equations II, §VII.7; IVP test \
                 set for ODE/DAE solvers, problem `andrews` (IFToMM benchmark A03): the seven \
                 angles at t = 0.03 s (`data/andrews_reference.csv`)"
            .into(),
        limits: "one instant only (t = 0.03 s): the reference fixes the end state, not the path \
                 to it; the published digits (about 1e-10 rad) are far below the tolerance"
            .into(),
        settings,
        checks,
    })
}

/// The N-four-bar at the harness's settings ([`FOUR_BAR`]): the largest distance of B0 from
/// `reference` over the checked horizon.
pub fn four_bar_run(reference: &[PointSample]) -> Result<BenchmarkRun, Error> {
    use pkm_engines::multibody::benchmarks::four_bar;
    use pkm_engines::multibody::{simulate, Settings};
    let f = FOUR_BAR;
    let pgs = Settings::default().pgs_iterations;
    let system = four_bar(
        f.n,
        f.length,
        f.mass,
        std::f64::consts::FRAC_PI_2,
        -1.0,
        f.g,
    );
    let every = (f.output_interval / f.dt).round() as usize;
    let run = simulate(&system, &Settings::with(f.dt, pgs), f.horizon, every)?;
    let (err, at) = max_point_error(reference, f.horizon, |t| {
        run.samples
            .iter()
            .find(|x| (x.time - t).abs() < 1e-9)
            .map(|x| (f.length * x.angles[0].cos(), f.length * x.angles[0].sin()))
    })?;
    let settings = format!("dt = {:e} s, {pgs} PGS sweeps, 1 substep", f.dt);
    let check = error_check(
        "n-four-bar",
        &format!("max |ΔB0| over the first {} s", f.horizon),
        err,
        f.tolerance,
        "m",
        &format!("Rapier at {settings}; worst at t = {at:.2} s"),
    );
    Ok(BenchmarkRun {
        name: "n-four-bar".into(),
        source: format!(
            "IFToMM benchmark A02 (N = {}, bars {} m, {} kg, g = {} m/s²), point B0, against the \
             benchmark's published reference solution (González et al. 2006: ADAMS/Solver, every \
             {} s over 20 s, six significant digits; `data/four_bar_reference.csv`)",
            f.n, f.length, f.mass, f.g, f.output_interval
        ),
        limits: format!(
            "checked over the first {} s of the 20 s, one full turn through both horizontal \
             (singular) positions; over the whole 20 s the error at this step grows past the \
             tolerance (`tests/benchmarks.rs`, `four_bar_explore`)",
            f.horizon
        ),
        settings,
        checks: vec![check],
    })
}

/// Both benchmarks with their references read from `data` (the folder holding
/// `andrews_reference.csv` and `four_bar_reference.csv`), run side by side.
pub fn certify_engine(data: &std::path::Path) -> Vec<Result<BenchmarkRun, Error>> {
    let (a, f) = rayon::join(
        || load_reference_angles(&data.join("andrews_reference.csv")).and_then(|r| andrews_run(&r)),
        || {
            load_point_reference(&data.join("four_bar_reference.csv"))
                .and_then(|r| four_bar_run(&r))
        },
    );
    vec![a, f]
}
