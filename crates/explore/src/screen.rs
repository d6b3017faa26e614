//! Analytic screening of one design: reachability, singularity margins and the energy along the
//! template's path, by a **shortcut**.
//!
//! The raster is a chain of rest-to-rest segments, so its energy (eq. 15, trapezoid rule) is the
//! sum of its segments' energies exactly: the power is zero at every segment boundary. The
//! shortcut splits the segments into periods (`period` segments: right line, step, left line,
//! step on the paper's raster), the periods into `groups` consecutive groups, and evaluates only
//! the middle period of each group, at the coarser step `screening.dt`, weighted by the number of
//! periods in its group — the midpoint rule over the raster's lines. Segments after the last
//! whole period are evaluated with weight 1. Reachability and the singularity measures are also checked at every
//! segment's start, middle and end pose (no dynamics: cheap), so a design whose unsampled lines
//! leave the workspace or near a singularity is caught.
//! [`evaluate_full`] runs the whole path at the template's step, to measure the shortcut's error.

use crate::space::Space;
use pkm_model::data::Data;
use pkm_model::energy;
use pkm_model::error::Error;
use pkm_model::kinematics;
use pkm_model::mechanism::Mechanism;
use pkm_model::trajectory::{Segment, Trajectory};
use pkm_scenario::Scenario;

/// Segments per period of a raster (right line, step, left line, step).
pub const RASTER_PERIOD: usize = 4;

/// What the screening measured of one design.
#[derive(Clone, Debug, PartialEq)]
pub struct Screened {
    /// Energy under each accounting (J), [`energy::Accounting::ALL`] order.
    pub energy: [f64; 4],
    /// Smallest leg measure `|sin(β−θ)|` met along the evaluated samples.
    pub min_leg_measure: f64,
    /// Smallest parallel measure met along the evaluated samples.
    pub min_parallel_measure: f64,
    /// Samples evaluated.
    pub samples: usize,
}

/// A design's verdict.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reachable, non-singular along the path, within the space's margins.
    Feasible(Screened),
    /// Failed a constraint: a short code (`unreachable`, `singular`, `leg_margin`,
    /// `parallel_margin`, `invalid`) and the reason.
    Infeasible {
        /// Short code.
        code: &'static str,
        /// One-line reason.
        reason: String,
        /// What was measured before the failure, if the path was run through.
        screened: Option<Screened>,
    },
}

/// The shortcut's segments and their weights for a trajectory with `segments`.
pub fn shortcut_plan(segments: &[Segment], period: usize, groups: usize) -> Vec<(Segment, f64)> {
    let periods = segments.len() / period;
    let mut plan = Vec::new();
    if periods > 0 {
        let groups = groups.min(periods);
        for g in 0..groups {
            // Group g holds periods [g·P/G, (g+1)·P/G): integer split, sizes differ by at most 1.
            let (a, b) = (g * periods / groups, (g + 1) * periods / groups);
            let mid = (a + b) / 2;
            let w = (b - a) as f64;
            for s in &segments[mid * period..(mid + 1) * period] {
                plan.push((*s, w));
            }
        }
    }
    for s in &segments[periods * period..] {
        plan.push((*s, 1.0));
    }
    plan
}

fn classify(e: Error) -> (&'static str, String) {
    match e {
        Error::Unreachable { .. } => ("unreachable", e.to_string()),
        Error::Singular { .. } => ("singular", e.to_string()),
        other => ("invalid", other.to_string()),
    }
}

/// Accumulates the weighted energies of `plan` at step `dt`.
fn run_plan(
    m: &Mechanism,
    plan: &[(Segment, f64)],
    profile: pkm_model::trajectory::Profile,
    dt: f64,
) -> Result<Screened, Error> {
    let mut data = Data::new(m);
    let mut out = Screened {
        energy: [0.0; 4],
        min_leg_measure: f64::INFINITY,
        min_parallel_measure: f64::INFINITY,
        samples: 0,
    };
    for (seg, w) in plan {
        let traj = Trajectory::through(&[seg.start, seg.end], &[seg.duration], profile, dt)?;
        let t = energy::trajectory_energy(m, &traj, &mut data)?;
        for (acc, e) in out.energy.iter_mut().zip(t.energy) {
            *acc += w * e;
        }
        out.min_leg_measure = out.min_leg_measure.min(t.min_leg_measure);
        out.min_parallel_measure = out.min_parallel_measure.min(t.min_parallel_measure);
        out.samples += t.samples;
    }
    Ok(out)
}

fn verdict(space: &Space, s: Screened) -> Outcome {
    if !(s.min_leg_measure >= space.min_leg_measure) {
        return Outcome::Infeasible {
            code: "leg_margin",
            reason: format!(
                "leg measure {:.4e} below the constraint {}",
                s.min_leg_measure, space.min_leg_measure
            ),
            screened: Some(s),
        };
    }
    if !(s.min_parallel_measure >= space.min_parallel_measure) {
        return Outcome::Infeasible {
            code: "parallel_margin",
            reason: format!(
                "parallel measure {:.4e} below the constraint {}",
                s.min_parallel_measure, space.min_parallel_measure
            ),
            screened: Some(s),
        };
    }
    Outcome::Feasible(s)
}

/// The outcome of a design the shortcut could not screen: infeasible for `e`'s reason.
fn unscreened(e: Error) -> Outcome {
    let (code, reason) = classify(e);
    Outcome::Infeasible {
        code,
        reason,
        screened: None,
    }
}

/// Screens scenario `sc` by the space's shortcut.
pub fn screen(space: &Space, sc: &Scenario) -> Outcome {
    let full = match sc.trajectory.build() {
        Ok(t) => t,
        Err(e) => return unscreened(e),
    };
    let m = &sc.mechanism;
    let poses = match check_poses(m, &full.segments) {
        Ok(p) => p,
        Err(e) => return unscreened(e),
    };
    let plan = shortcut_plan(&full.segments, RASTER_PERIOD, space.screening.groups);
    match run_plan(m, &plan, full.profile, space.screening.dt) {
        Ok(mut s) => {
            s.min_leg_measure = s.min_leg_measure.min(poses.0);
            s.min_parallel_measure = s.min_parallel_measure.min(poses.1);
            verdict(space, s)
        }
        Err(e) => unscreened(e),
    }
}

/// Position and singularity checks at every segment's start, middle and end pose (cheap: no
/// dynamics): the smallest leg and parallel measures met there. Catches the workspace exits and
/// singularities of the segments the shortcut does not sample.
fn check_poses(m: &Mechanism, segments: &[Segment]) -> Result<(f64, f64), Error> {
    let mut data = Data::new(m);
    let (mut leg, mut par) = (f64::INFINITY, f64::INFINITY);
    let zero = nalgebra::Vector3::zeros();
    let mids = segments.iter().map(|s| (s.start + s.end) * 0.5);
    let ends = segments
        .first()
        .map(|s| s.start)
        .into_iter()
        .chain(segments.iter().map(|s| s.end));
    for p in ends.chain(mids) {
        kinematics::position(m, &mut data, &p)?;
        kinematics::velocity(m, &mut data, &zero)?;
        leg = leg.min(data.leg_measure);
        par = par.min(data.parallel_measure);
    }
    Ok((leg, par))
}

/// Runs the whole path at the template's own step (every segment, weight 1): the reference the
/// shortcut is measured against.
pub fn evaluate_full(sc: &Scenario) -> Result<Screened, Error> {
    let full = sc.trajectory.build()?;
    let plan: Vec<(Segment, f64)> = full.segments.iter().map(|s| (*s, 1.0)).collect();
    run_plan(&sc.mechanism, &plan, full.profile, full.dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn segs(n: usize) -> Vec<Segment> {
        (0..n)
            .map(|k| Segment {
                start: Vector3::new(k as f64, 0.0, 0.0),
                end: Vector3::new(k as f64 + 1.0, 0.0, 0.0),
                duration: 1.0,
                steps: 10,
            })
            .collect()
    }

    /// Weights add up to the number of segments (every segment is stood for exactly once),
    /// whole periods are kept together and the tail is taken as is.
    #[test]
    fn plan_weights_cover_every_segment() {
        let mut checked = 0;
        for n in [1usize, 3, 4, 8, 400, 402] {
            for groups in [1usize, 3, 10, 1000] {
                let plan = shortcut_plan(&segs(n), 4, groups);
                let total: f64 = plan.iter().map(|(_, w)| w).sum();
                assert_eq!(total, n as f64, "n {n}, groups {groups}");
                let whole = (n / 4) * 4;
                for chunk in plan.chunks(4).take(groups.min(n / 4)) {
                    let first = chunk[0].0.start.x as usize;
                    assert_eq!(first % 4, 0, "a period starts on a period boundary");
                }
                assert_eq!(plan.len() - (n - whole), 4 * groups.min(n / 4));
                checked += 1;
            }
        }
        assert_eq!(checked, 24);
    }
}
