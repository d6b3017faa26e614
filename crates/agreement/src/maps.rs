//! Energy over the workspace along a scenario's path at one orientation: the mean power per
//! sample `E(n)/Δt = P(n)` of eq. (16) binned on a grid over the square (the paper's Fig. 7–8,
//! in W so that it does not depend on the time step), the difference of two such maps, and the
//! per-sample energy `E(n)` summed per horizontal raster line (Fig. 9). The report draws these;
//! it does not compute them.

use pkm_engines::collision::PhiInterval;
use pkm_model::chain::{self, GuideMotion, GuideProfile};
use pkm_model::data::Data;
use pkm_model::energy::{self, Accounting};
use pkm_model::error::{At, Error};
use pkm_model::mechanism::Mechanism;
use pkm_model::sweep::CellResult;
use pkm_model::trajectory::{Sample, Trajectory};
use pkm_scenario::{Scenario, TrajectorySpec};

/// Orientations of the per-sample energy maps (degrees), as in the paper's Fig. 7–8.
pub const MAP_PHI_DEG: [f64; 3] = [0.0, 30.0, 60.0];
/// Orientations of the energy-against-y profiles (degrees), as in the paper's Fig. 9.
pub const PROFILE_PHI_DEG: [f64; 4] = [0.0, 30.0, 60.0, 90.0];
/// Most bins of a map along each axis.
pub const MAP_BINS: usize = 20;

/// Values on a regular grid of bins, row-major from the bottom row (`values[iy * nx + ix]`);
/// `None` for an empty bin.
#[derive(Clone, Debug, PartialEq)]
pub struct HeatGrid {
    /// x extent (m).
    pub x: (f64, f64),
    /// y extent (m).
    pub y: (f64, f64),
    /// Bins along x.
    pub nx: usize,
    /// Bins along y.
    pub ny: usize,
    /// Bin values.
    pub values: Vec<Option<f64>>,
}

impl HeatGrid {
    /// Centre of bin `(ix, iy)` (m).
    pub fn centre(&self, ix: usize, iy: usize) -> (f64, f64) {
        let dx = (self.x.1 - self.x.0) / self.nx as f64;
        let dy = (self.y.1 - self.y.0) / self.ny as f64;
        (
            self.x.0 + (ix as f64 + 0.5) * dx,
            self.y.0 + (iy as f64 + 0.5) * dy,
        )
    }

    /// Smallest and largest bin value (`None` when every bin is empty).
    pub fn span(&self) -> Option<(f64, f64)> {
        let v: Vec<f64> = self.values.iter().flatten().copied().collect();
        (!v.is_empty()).then(|| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        })
    }
}

/// Per-sample energy over the workspace and per raster line at one orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct MapRun {
    /// φ (rad).
    pub phi: f64,
    /// δ (m).
    pub delta: Option<f64>,
    /// Mean power per sample `E(n)/Δt = P(n)` (eq. 16) of the samples in each bin (W).
    pub grid: HeatGrid,
    /// `(y, Σ E(n))` of each horizontal raster line (m, J; empty for a non-raster path).
    pub lines: Vec<(f64, f64)>,
}

/// The orientations (degrees) at which [`map_run`] is needed: those of the maps and of the
/// profiles, sorted, each once.
pub fn map_orientations_deg() -> Vec<f64> {
    let mut v: Vec<f64> = MAP_PHI_DEG
        .iter()
        .chain(&PROFILE_PHI_DEG)
        .copied()
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The area a map covers and how it is binned.
struct Extent {
    /// x range (m).
    x: (f64, f64),
    /// y range (m).
    y: (f64, f64),
    /// Bins along x and y.
    nx: usize,
    ny: usize,
    /// For a raster: the first line's y (m), the step between lines (m) and the line count.
    raster: Option<(f64, f64, usize)>,
}

/// The map's extent: the raster's square, or the bounding box of the poses of a segment path
/// (widened by 1 cm where it is flat).
fn extent(spec: &TrajectorySpec) -> Extent {
    match spec {
        TrajectorySpec::Raster { raster, .. } => {
            let h = 0.5 * raster.side;
            let lines = (raster.side / raster.step).round().max(1.0) as usize;
            Extent {
                x: (raster.centre.x - h, raster.centre.x + h),
                y: (raster.centre.y - h, raster.centre.y + h),
                nx: MAP_BINS,
                ny: MAP_BINS.min(lines),
                raster: Some((raster.centre.y - h, raster.step, lines)),
            }
        }
        TrajectorySpec::Segments { poses, .. } => {
            let fold = |f: fn(&nalgebra::Vector3<f64>) -> f64| {
                poses
                    .iter()
                    .map(f)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    })
            };
            let widen = |(a, b): (f64, f64)| {
                if b - a > 1e-9 {
                    (a, b)
                } else {
                    (a - 0.01, b + 0.01)
                }
            };
            Extent {
                x: widen(fold(|p| p.x)),
                y: widen(fold(|p| p.y)),
                nx: MAP_BINS,
                ny: MAP_BINS,
                raster: None,
            }
        }
    }
}

/// Runs the analytic model along the scenario's path at `(φ, δ)` and bins eq. (16)'s power per
/// sample under `accounting`, and sums its per-sample energy per raster line: the data of one
/// energy map and one energy-against-y profile. A scenario on the general path
/// ([`Scenario::needs_general_path`]) is run on it, its guides following their δ(t)
/// ([`general_samples`]); the others on the fast path.
pub fn map_run(
    scenario: &Scenario,
    phi: f64,
    delta: Option<f64>,
    accounting: Accounting,
) -> Result<MapRun, Error> {
    let model = scenario.mechanism_at(delta)?;
    let traj = scenario.trajectory.with_phi(phi).build()?;
    let ex = extent(&scenario.trajectory);
    let mut bins = Bins::new(&ex);
    if scenario.needs_general_path() {
        let profiles = scenario.guide_profiles(traj.duration(), delta)?;
        general_samples(&model, &traj, &profiles, |s, powers| {
            let p = energy::powers(powers.iter().copied())[accounting.index()];
            bins.add(&ex, s, p, traj.dt);
        })?;
    } else {
        let mut data = Data::new(&model);
        energy::for_each_sample(&model, &traj, &mut data, |s, d| {
            // P(n) (W) and E(n) = P(n)·Δt (J).
            let p = energy::powers(energy::actuator_powers(&model, d))[accounting.index()];
            bins.add(&ex, s, p, traj.dt);
        })?;
    }
    Ok(bins.finish(&ex, phi, delta))
}

/// Every sample of `traj` on the general path ([`chain::inverse_dynamics`]) with guide `k`
/// following `profiles[k]`, handed to `visit` with the actuator powers (W) in
/// [`chain::actuator_powers`]' order. Errors carry the sample index and time.
pub fn general_samples(
    model: &Mechanism,
    traj: &Trajectory,
    profiles: &[GuideProfile],
    mut visit: impl FnMut(&Sample, &[f64]),
) -> Result<(), Error> {
    let mut data = Data::new(model);
    let mut motions = vec![GuideMotion::default(); profiles.len()];
    for s in traj.samples() {
        for (m, p) in motions.iter_mut().zip(profiles) {
            *m = p.eval(s.time);
        }
        let at = At {
            index: s.index,
            time: s.time,
        };
        chain::inverse_dynamics(model, &mut data, &s.motion, &motions).map_err(|e| e.at(at))?;
        let powers = chain::actuator_powers(model, &data, &motions).map_err(|e| e.at(at))?;
        visit(&s, &powers);
    }
    Ok(())
}

/// The sums a map and its raster lines are made of, filled sample by sample.
struct Bins {
    /// Σ P(n) per bin (W).
    sum: Vec<f64>,
    /// Samples per bin.
    count: Vec<usize>,
    /// Σ E(n) per raster line (J).
    lines: Vec<f64>,
}

impl Bins {
    fn new(ex: &Extent) -> Self {
        Bins {
            sum: vec![0.0; ex.nx * ex.ny],
            count: vec![0; ex.nx * ex.ny],
            lines: ex.raster.map(|(_, _, n)| vec![0.0; n]).unwrap_or_default(),
        }
    }

    /// One sample of power `p` (W) lasting `dt` (s).
    fn add(&mut self, ex: &Extent, s: &Sample, p: f64, dt: f64) {
        let bin = |v: f64, (a, b): (f64, f64), n: usize| {
            (((v - a) / (b - a) * n as f64).floor().max(0.0) as usize).min(n - 1)
        };
        let (x, y) = (s.motion.pos.x, s.motion.pos.y);
        let k = bin(y, ex.y, ex.ny) * ex.nx + bin(x, ex.x, ex.nx);
        self.sum[k] += p;
        self.count[k] += 1;
        // Even segments of a raster are its horizontal lines.
        if ex.raster.is_some() && s.segment % 2 == 0 && s.segment / 2 < self.lines.len() {
            self.lines[s.segment / 2] += p * dt;
        }
    }

    fn finish(self, ex: &Extent, phi: f64, delta: Option<f64>) -> MapRun {
        let values = self
            .sum
            .iter()
            .zip(&self.count)
            .map(|(s, &c)| (c > 0).then(|| s / c as f64))
            .collect();
        let lines = match ex.raster {
            Some((y0, step, _)) => self
                .lines
                .iter()
                .enumerate()
                .map(|(k, &e)| (y0 + k as f64 * step, e))
                .collect(),
            None => Vec::new(),
        };
        MapRun {
            phi,
            delta,
            grid: HeatGrid {
                x: ex.x,
                y: ex.y,
                nx: ex.nx,
                ny: ex.ny,
                values,
            },
            lines,
        }
    }
}

/// The map `a − b` bin by bin (a bin empty in either is empty); `None` when the two grids do
/// not cover the same area with the same bins.
pub fn difference(a: &HeatGrid, b: &HeatGrid) -> Option<HeatGrid> {
    let same = a.x == b.x && a.y == b.y && a.nx == b.nx && a.ny == b.ny;
    (same && a.values.len() == b.values.len()).then(|| HeatGrid {
        values: a
            .values
            .iter()
            .zip(&b.values)
            .map(|(u, v)| Some((*u)? - (*v)?))
            .collect(),
        ..a.clone()
    })
}

/// The map each map is compared with: the one at φ = 0 (the first of [`MAP_PHI_DEG`]), if
/// it ran.
pub fn reference_map<'a>(maps: &[&'a MapRun]) -> Option<&'a MapRun> {
    maps.iter()
        .copied()
        .find(|m| (m.phi.to_degrees() - MAP_PHI_DEG[0]).abs() < 1e-9)
}

/// The end of a feasible φ interval within `tol` (rad) of `phi` (rad), if any: an optimum there
/// sits on the limit of the collision-feasible range, not at a stationary point of the energy.
pub fn feasible_limit(phi: f64, feasible: &[PhiInterval], tol: f64) -> Option<f64> {
    feasible
        .iter()
        .flat_map(|i| [i.lo, i.hi])
        .find(|end| (phi - end).abs() <= tol)
}

/// One energy-against-φ curve: its δ (m; `None` without guide) and its `(φ°, E (J))` points.
pub type PhiCurve = (Option<f64>, Vec<(f64, f64)>);

/// Total energy against φ (degrees, J) of a scenario's sweep under `accounting`, one curve per
/// δ (ascending; `None` for a machine without guide), each sorted by φ.
pub fn energy_against_phi(results: &[CellResult], accounting: Accounting) -> Vec<PhiCurve> {
    let mut deltas: Vec<Option<f64>> = results.iter().map(|r| r.cell.delta).collect();
    deltas.sort_by(|a, b| {
        a.unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&b.unwrap_or(f64::NEG_INFINITY))
    });
    deltas.dedup();
    deltas
        .into_iter()
        .map(|d| {
            let mut pts: Vec<(f64, f64)> = results
                .iter()
                .filter(|r| r.cell.delta == d)
                .map(|r| (r.cell.phi.to_degrees(), r.totals.energy[accounting.index()]))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            (d, pts)
        })
        .collect()
}

/// The guide offset the maps use: the sweep's δ of least mean energy over φ under `accounting`
/// (`None` for a machine without guide).
pub fn map_delta(results: &[CellResult], accounting: Accounting) -> Option<f64> {
    let mut deltas: Vec<f64> = results.iter().filter_map(|r| r.cell.delta).collect();
    deltas.sort_by(f64::total_cmp);
    deltas.dedup();
    deltas
        .into_iter()
        .map(|d| {
            let v: Vec<f64> = results
                .iter()
                .filter(|r| r.cell.delta == Some(d))
                .map(|r| r.totals.energy[accounting.index()])
                .collect();
            (v.iter().sum::<f64>() / v.len().max(1) as f64, d)
        })
        .fold(None, |acc: Option<(f64, f64)>, v| match acc {
            Some(a) if a.0 <= v.0 => Some(a),
            _ => Some(v),
        })
        .map(|(_, d)| d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(values: Vec<Option<f64>>) -> HeatGrid {
        HeatGrid {
            x: (-0.1, 0.1),
            y: (-0.1, 0.1),
            nx: 2,
            ny: 1,
            values,
        }
    }

    #[test]
    fn feasible_limit_finds_the_interval_end_within_tolerance() {
        let iv = [PhiInterval { lo: -0.5, hi: 0.8 }];
        assert_eq!(feasible_limit(0.8 - 1e-5, &iv, 1e-4), Some(0.8));
        assert_eq!(feasible_limit(-0.5, &iv, 1e-4), Some(-0.5));
        assert_eq!(feasible_limit(0.3, &iv, 1e-4), None);
        assert_eq!(feasible_limit(0.3, &[], 1e-4), None);
    }

    #[test]
    fn difference_is_bin_by_bin_and_empty_where_either_is() {
        let a = grid(vec![Some(3.0), Some(1.0)]);
        let b = grid(vec![Some(1.0), None]);
        assert_eq!(difference(&a, &b).unwrap().values, vec![Some(2.0), None]);
        // a − a is zero everywhere a has a value.
        assert_eq!(difference(&a, &a).unwrap().values, vec![Some(0.0); 2]);
        let mut other = b.clone();
        other.nx = 1;
        other.values = vec![Some(1.0)];
        assert!(difference(&a, &other).is_none());
    }

    #[test]
    fn maps_are_mean_power_independent_of_the_time_step() {
        // The same path sampled at dt and dt/2: the bins' mean power stays, summed over the
        // bins, to the sampling of the bins' edges (a per-sample energy would halve); the line energies (Σ P·Δt)
        // agree too.
        let root =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/small.toml");
        let sc = Scenario::from_file(&root).unwrap();
        let mut fine = sc.clone();
        match &mut fine.trajectory {
            TrajectorySpec::Raster { dt, .. } | TrajectorySpec::Segments { dt, .. } => *dt *= 0.5,
        }
        let a = map_run(&sc, 0.0, None, sc.accounting).unwrap();
        let b = map_run(&fine, 0.0, None, sc.accounting).unwrap();
        let (mut sa, mut sb, mut checked) = (0.0, 0.0, 0);
        for (u, v) in a.grid.values.iter().zip(&b.grid.values) {
            if let (Some(u), Some(v)) = (u, v) {
                sa += u;
                sb += v;
                checked += 1;
            }
        }
        assert!(checked > 0, "no bin compared");
        assert!((sb / sa - 1.0).abs() < 0.05, "mean power ratio {}", sb / sa);
        assert!(!a.lines.is_empty());
        for (u, v) in a.lines.iter().zip(&b.lines) {
            assert!(
                (u.1 - v.1).abs() <= 0.05 * u.1.abs() + 1e-9,
                "{u:?} vs {v:?}"
            );
        }
    }
}
