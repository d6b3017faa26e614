//! On-line kinematic redundancy: the (P)RRR+2RRR's guide moved during the motion along the
//! energy-optimal δ(t) ([`pkm_model::redundancy`]) against the best offset held off-line (the
//! paper's case), at one orientation φ, with the checks that the comparison is sound.
//!
//! The constraints are the ones the rest of the harness uses: δ(t) inside the range the
//! scenario's sweep covers (the paper's Table 2: the guide's stroke), reachable, the leg and
//! parallel singularity measures at or above the collision section's thresholds, and no two
//! bodies on one of the scenario's layers touching at any checked pose (the poses at every
//! segment's start and middle and the path's end, each with its δ(t)).

use crate::Check;
use nalgebra::Vector3;
use pkm_engines::collision::shapes::{self, Pair};
use pkm_model::chain::GuideProfile;
use pkm_model::data::Data;
use pkm_model::energy::Accounting;
use pkm_model::error::Error;
use pkm_model::kinematics;
use pkm_model::mechanism::Mechanism;
use pkm_model::redundancy::{self, Point, Resolution, Settings};
use pkm_model::trajectory::Trajectory;
use pkm_scenario::Scenario;

/// Rows of the δ(t) series a run keeps for the report (about one every 0.1 s on the paper's
/// 220 s raster).
pub const SERIES_POINTS: usize = 2200;

/// Tolerance of the moving-guide run's work–energy balance, `|E_net − ΔKE − ΔPE| / E_abs`:
/// the trapezoid rule's error on the guide's smooth rate is far below it, a wrong guide power
/// or inertia term far above.
pub const WORK_ENERGY_TOL: f64 = 1e-6;

/// Tolerance of the series' own integral of the accounted power against the energy the
/// general path returns (relative): the same samples, the same rule, summed in another order.
pub const SERIES_TOL: f64 = 1e-9;

/// One scenario's on-line resolution and the series the report draws.
#[derive(Clone, Debug, PartialEq)]
pub struct OnlineRun {
    /// Scenario name.
    pub scenario: String,
    /// Platform orientation φ (rad).
    pub phi: f64,
    /// Where φ comes from (one line for the report).
    pub phi_source: String,
    /// The resolution: best held offset, on-line profile, counts.
    pub resolution: Resolution,
    /// Poses each profile was checked for collisions at.
    pub collision_poses: usize,
    /// The on-line motion, every few samples (see [`SERIES_POINTS`]).
    pub online: Vec<Point>,
    /// The held motion at the same instants.
    pub fixed: Vec<Point>,
}

impl OnlineRun {
    /// `(on-line, held)` energy on the full path under the accounting minimised (J).
    pub fn energies(&self) -> (f64, f64) {
        self.resolution.energies()
    }

    /// Energy saved by moving the guide (J) and as a fraction of the held energy.
    pub fn saving(&self) -> (f64, f64) {
        let (online, fixed) = self.energies();
        (fixed - online, (fixed - online) / fixed)
    }
}

/// The search settings for `sc`: δ over the span of its sweep, the collision section's
/// singularity thresholds, the rest [`Settings::new`]'s defaults. `None` when the sweep has
/// fewer than two distinct offsets (no range to move in).
pub fn settings(sc: &Scenario) -> Option<Settings> {
    let d = &sc.sweep.delta;
    let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo < hi).then(|| {
        Settings::new(
            (lo, hi),
            (
                sc.collision.min_leg_measure,
                sc.collision.min_parallel_measure,
            ),
        )
    })
}

/// The instants and platform poses a profile is checked for collisions at: every segment's
/// start and middle, and the path's end.
fn collision_instants(traj: &Trajectory) -> Vec<(f64, Vector3<f64>)> {
    let mut out = Vec::with_capacity(2 * traj.segments.len() + 1);
    let mut t = 0.0;
    for seg in &traj.segments {
        for time in [t, t + 0.5 * seg.duration] {
            out.push((time, traj.eval(time).pos));
        }
        t += seg.duration;
    }
    out.push((traj.duration(), traj.eval(traj.duration()).pos));
    out
}

/// Whether `model` with every guide at `offsets` (m) is collision-free at `pos` on the
/// scenario's layers: no same-layer pair at distance ≤ 0. An unreachable pose is not.
fn collision_free(
    sc: &Scenario,
    model: &Mechanism,
    same_layer: &[Pair],
    offsets: &[f64],
    pos: &Vector3<f64>,
) -> bool {
    let Ok(m) = model.with_guide_offsets(offsets) else {
        return false;
    };
    let mut data = Data::new(&m);
    if kinematics::position(&m, &mut data, pos).is_err() {
        return false;
    }
    let bodies = shapes::body_shapes(&m, &sc.collision, &data);
    let n = m.n_legs();
    same_layer
        .iter()
        .all(|p| bodies[p.a.index(n)].distance(&bodies[p.b.index(n)]) > 0.0)
}

/// The pairs that can collide on the scenario's layers.
fn same_layer_pairs(sc: &Scenario) -> Result<Vec<Pair>, Error> {
    let n = sc.mechanism.n_legs();
    Ok(shapes::pairs(n)?
        .into_iter()
        .filter(|p| p.a.layer(&sc.collision) == p.b.layer(&sc.collision))
        .collect())
}

/// The on-line resolution of `sc` at orientation `phi` (rad; `phi_source` says why this φ):
/// the search ([`redundancy::resolve`] on the general path, with the collision predicate),
/// then both motions' series on the path as written.
///
/// Errors: a scenario without guides or without a δ range, or the resolution's own errors
/// (no admissible held offset at this φ, a path that cannot be sampled).
pub fn run(sc: &Scenario, phi: f64, phi_source: &str) -> Result<OnlineRun, Error> {
    let st = settings(sc).ok_or_else(|| {
        Error::Invalid(format!(
            "{}: on-line redundancy: the sweep gives no δ range to move the guide in",
            sc.name
        ))
    })?;
    let spec = sc.trajectory.with_phi(phi);
    let full = spec.build()?;
    let instants = collision_instants(&full);
    let pairs = same_layer_pairs(sc)?;
    let model = &sc.mechanism;
    let admissible = |profiles: &[GuideProfile]| {
        instants.iter().all(|(t, pos)| {
            let offsets: Vec<f64> = profiles.iter().map(|p| p.eval(*t).offset).collect();
            collision_free(sc, model, &pairs, &offsets, pos)
        })
    };
    let energy = redundancy::chain_energy(model);
    let resolution = redundancy::resolve(model, &spec, sc.accounting, &st, &energy, &admissible)?;
    let stride = (full.n_samples() / SERIES_POINTS).max(1);
    let held: Vec<GuideProfile> = (0..model.n_guides())
        .map(|_| GuideProfile::constant(resolution.fixed.delta, full.duration()))
        .collect();
    let (online, fixed) = rayon::join(
        || redundancy::series(model, &full, &resolution.profiles, stride),
        || redundancy::series(model, &full, &held, stride),
    );
    let (online, fixed) = (online?, fixed?);
    Ok(OnlineRun {
        scenario: sc.name.clone(),
        phi,
        phi_source: phi_source.to_string(),
        resolution,
        collision_poses: instants.len(),
        online,
        fixed,
    })
}

/// The run's checks: the on-line energy at most the held one, δ(t) inside the range, the
/// moving-guide run's work–energy balance, the series' integral against the general path's
/// energy (agreements), and the saving itself (a finding: what on-line use buys).
pub fn checks(run: &OnlineRun) -> Vec<Check> {
    let r = &run.resolution;
    let sc = run.scenario.as_str();
    let acc = r.accounting.name();
    let (online, fixed) = run.energies();
    let (lo, hi) = r.delta_range();
    let (a, b) = r.settings.range;
    let outside = (a - lo).max(hi - b).max(0.0);
    let t = &r.totals;
    let net = t.energy[Accounting::Net.index()];
    let abs = t.energy[Accounting::Absolute.index()];
    let balance = (t.kinetic.1 - t.kinetic.0) + (t.potential.1 - t.potential.0);
    let last = run.online.last().map(|p| p.energy[r.accounting.index()]);
    let series_rel = last.map_or(f64::NAN, |e| (e - online).abs() / online.abs().max(1e-300));
    let (saved, frac) = run.saving();
    vec![
        Check::at_most(
            sc,
            "on-line δ(t) energy minus best fixed δ energy",
            online - fixed,
            0.0,
            "J",
            format!(
                "{acc}: on-line {online:.6e} J vs fixed δ = {:.4} m {fixed:.6e} J, full path",
                r.fixed.delta
            ),
        ),
        Check::at_most(
            sc,
            "δ(t) outside the stroke",
            outside,
            redundancy::RANGE_SLACK,
            "m",
            format!(
                "δ(t) in [{lo:.5}, {hi:.5}] m sampled at {} instants, stroke [{a}, {b}] m; \
                 tolerance: rounding",
                r.settings.range_samples + 1
            ),
        ),
        Check::at_most(
            sc,
            "moving-guide work-energy |E_net - dKE - dPE| / E_abs",
            (net - balance).abs() / abs.max(1e-300),
            WORK_ENERGY_TOL,
            "",
            format!(
                "E_net {net:.4e} J, dKE + dPE {balance:.4e} J, E_abs {abs:.4e} J; trapezoid \
                 rule, dt {} s",
                r.dt.1
            ),
        ),
        Check::at_most(
            sc,
            "δ(t) series energy vs general-path energy (rel.)",
            series_rel,
            SERIES_TOL,
            "",
            format!("{acc}: per-sample powers integrated again over every sample"),
        ),
        Check::at_least(
            sc,
            "on-line δ(t) saving vs best fixed δ",
            100.0 * frac,
            0.0,
            "%",
            format!("{saved:.4e} J saved ({acc})"),
        )
        .finding(),
    ]
}
