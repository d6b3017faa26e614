//! Collision-sweep checks: the two determinations (analytic, parry) agree on every (pose, pair)
//! sample, and the paper's qualitative claims on reachable orientations hold under the
//! documented geometry.

use super::Check;
use crate::collision::CollisionReport;

fn deg(v: Option<f64>) -> String {
    v.map(|x| format!("{:.0}°", x.to_degrees()))
        .unwrap_or_else(|| "none".into())
}

/// The per-scenario checks of a collision sweep.
///
/// - agreement: disagreements outside the distance band (must be 0; a sweep that compared no
///   sample fails);
/// - distance: largest |analytic − parry| where both say apart (≤ the spec's tolerance);
/// - layers: the requested φ range (default the paper's 0…90°, where Table 2 reports energies) is
///   reachable and non-singular, so that some layer assignment (given) makes it feasible.
pub fn checks(r: &CollisionReport) -> Vec<Check> {
    let a = &r.agreement;
    let first = a
        .listed
        .first()
        .map(|d| {
            format!(
                "; first: {} at (x = {:.4} m, y = {:.4} m, φ = {:.0}°): analytic {:.3e} m, parry {:.3e} m",
                d.pair,
                d.pose.x,
                d.pose.y,
                d.pose.z.to_degrees(),
                d.analytic,
                d.parry
            )
        })
        .unwrap_or_default();
    let worst = a
        .worst_separated
        .map(|d| {
            format!(
                " at {} (x = {:.4} m, y = {:.4} m, φ = {:.0}°), distance {:.4e} m",
                d.pair,
                d.pose.x,
                d.pose.y,
                d.pose.z.to_degrees(),
                d.analytic
            )
        })
        .unwrap_or_default();
    let ly = &r.layers;
    vec![
        Check::at_most(
            &r.scenario,
            "collision verdicts analytic vs parry: disagreements outside band",
            if a.samples == 0 { f64::NAN } else { a.failures as f64 },
            0.0,
            "samples",
            format!(
                "{} (pose, pair) samples: {} agree, {} differ within ±{:e} m of contact, {} outside{first}",
                a.samples, a.agree, a.in_band, r.spec.agreement_band, a.failures
            ),
        ),
        Check::at_most(
            &r.scenario,
            "collision distance |analytic − parry| where apart",
            if a.samples == 0 { f64::NAN } else { a.max_separated_error },
            r.spec.distance_tolerance,
            "m",
            format!("largest over the samples both call apart{worst}"),
        ),
        Check::claim(
            &r.scenario,
            format!("φ {} feasible with layers", ly.requested.degrees()),
            ly.kinematically_feasible,
            format!(
                "{} layer(s) make it collision-free ({}); {} overlapping pair(s) there{}; single-layer band around {:.0}°: {}",
                ly.fewest.layers,
                ly.fewest.describe(),
                ly.conflicts.len(),
                if ly.kinematically_feasible {
                    String::new()
                } else {
                    " — but some pose there is unreachable or below the conditioning threshold".into()
                },
                r.requested.lo.to_degrees(),
                r.anchor_band.map(|b| b.degrees()).unwrap_or_else(|| "none".into())
            ),
        ),
    ]
}

/// Cross-scenario claim of the paper (§Results): the 4RRR, with its square platform, reaches
/// larger orientations than the 3RRR (and than the (P)RRR+2RRR, when present), under the
/// documented geometry and each scenario's layers. Compares the reach: the largest φ such that
/// every orientation from the anchor (default 0°) up to it is feasible over the whole square.
/// Empty unless reports for the `4rrr` and `3rrr` paper columns are both given.
pub fn claim_checks(reports: &[CollisionReport]) -> Vec<Check> {
    let find = |c: &str| reports.iter().find(|r| r.paper_column.as_deref() == Some(c));
    let (Some(four), Some(three)) = (find("4rrr"), find("3rrr")) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut claim = |other: &CollisionReport, label: &str| {
        let (r4, ro) = (four.reach(), other.reach());
        let holds = match (r4, ro) {
            (Some(a), Some(b)) => a > b + 1e-12,
            (Some(_), None) => true,
            _ => false,
        };
        out.push(Check::claim(
            "paper",
            format!("4RRR reaches larger φ than the {label}"),
            holds,
            format!(
                "reach from {:.0}° over the whole square: 4RRR {} (band {}), {label} {} (band {})",
                four.requested.lo.to_degrees(),
                deg(r4),
                four.anchor_band.map(|b| b.degrees()).unwrap_or_else(|| "none".into()),
                deg(ro),
                other.anchor_band.map(|b| b.degrees()).unwrap_or_else(|| "none".into()),
            ),
        ));
    };
    claim(three, "3RRR");
    if let Some(p) = find("prrr_2rrr") {
        claim(p, "(P)RRR+2RRR");
    }
    out
}
