//! Link collisions seen by the Rapier simulation's sensor colliders against the analytic
//! verdicts at the same poses (see [`pkm_engines::simulation::sensors`]): for every (pose, pair)
//! sample the two agree, or the sample lies within the distance band of contact (counted); a
//! disagreement outside the band fails, listed with time, pose and pair.

use super::Check;
use pkm_engines::simulation::{SensorAgreement, SimulationReport};

/// Disagreements spelled out in a check's detail.
const SHOWN: usize = 3;

/// The check of one sensor comparison: disagreements outside the band (must be 0; a
/// comparison of no sample fails). The detail gives the samples compared, how many agree and
/// how many differ within the band, the intersecting (sample, pair) counts of each side and
/// per pair, the closest approach to contact, and the first disagreements.
pub fn check(scenario: &str, run: &str, a: &SensorAgreement) -> Check {
    let per_pair = per_pair_text(a);
    let closest = a
        .closest
        .map(|(d, k, p)| {
            format!(
                "; closest same-layer approach {d:.2e} m ({} at sample {k})",
                p.name()
            )
        })
        .unwrap_or_default();
    let listed = listed_text(a);
    Check::at_most(
        scenario,
        format!("collision verdicts Rapier sensors vs analytic ({run}): disagreements outside band"),
        if a.samples == 0 {
            f64::NAN
        } else {
            a.failures as f64
        },
        0.0,
        "samples",
        format!(
            "{} poses × {} pairs ({} on one layer) = {} samples: {} agree, {} differ within ±{:e} m of contact, {} outside; \
             intersecting (sample, pair) sensors/analytic {}/{} at {}/{} poses{per_pair}{closest}{listed}",
            a.poses,
            a.pairs,
            a.same_layer_pairs,
            a.samples,
            a.agree,
            a.in_band,
            a.band,
            a.failures,
            a.engine_intersections,
            a.analytic_intersections,
            a.engine_poses,
            a.analytic_poses,
        ),
    )
}

/// The intersecting (sample, pair) counts per pair, ` (pair sensors/analytic, …)`; empty when
/// no pair intersected.
fn per_pair_text(a: &SensorAgreement) -> String {
    if a.per_pair.is_empty() {
        return String::new();
    }
    format!(
        " ({})",
        a.per_pair
            .iter()
            .map(|c| format!("{} {}/{}", c.pair.name(), c.engine, c.analytic))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The first disagreements (at most `SHOWN`), `; first: …`; empty without any.
fn listed_text(a: &SensorAgreement) -> String {
    let listed = a
        .listed
        .iter()
        .take(SHOWN)
        .map(|d| {
            format!(
                "t = {:.3} s (x = {:.4} m, y = {:.4} m, φ = {:.2}°) {}: sensors {}, analytic {} ({:.3e} m{})",
                d.time,
                d.pose.x,
                d.pose.y,
                d.pose.z.to_degrees(),
                d.pair.name(),
                if d.engine { "intersecting" } else { "apart" },
                if d.same_layer && d.analytic <= 0.0 {
                    "colliding"
                } else {
                    "apart"
                },
                d.analytic,
                if d.same_layer { "" } else { ", different layers" }
            )
        })
        .collect::<Vec<_>>();
    if listed.is_empty() {
        return String::new();
    }
    format!(
        "; first: {}{}",
        listed.join("; "),
        if a.failures > listed.len() {
            format!("; … {} more", a.failures - listed.len())
        } else {
            String::new()
        }
    )
}

/// The sensor checks of a simulation report (empty when its sensors were off). Included in
/// [`super::simulation::checks`].
pub fn checks(r: &SimulationReport) -> Vec<Check> {
    r.sensors
        .iter()
        .map(|a| check(&r.scenario, &r.motion.kind.label(), a))
        .collect()
}
