//! The analytic model's own cross-checks, run on every scenario: the two torque formulations
//! agree, inverse and forward kinematics invert each other, the Jacobian matches finite
//! differences, the work–energy theorem holds over every sweep cell, and every cell is feasible.

use super::Check;
use nalgebra::Vector3;
use pkm_model::data::Data;
use pkm_model::energy::Accounting;
use pkm_model::error::Error;
use pkm_model::kinematics;
use pkm_model::sweep::{Cell, CellResult};
use pkm_model::{dynamics, lagrange};
use pkm_scenario::Scenario;

/// Tolerance of the two torque formulations' relative difference (round-off of dense solves).
pub const TORQUE_FORMULATIONS_TOL: f64 = 1e-9;
/// Tolerance of the IK → FK round trip (m or rad).
pub const ROUND_TRIP_TOL: f64 = 1e-10;
/// Tolerance of the Jacobian against central differences of the IK (relative, step 1e-6).
pub const JACOBIAN_TOL: f64 = 1e-6;
/// Tolerance of `|E_net − ΔKE − ΔPE| / E_abs` over a trajectory (round-off of the sum).
pub const WORK_ENERGY_TOL: f64 = 1e-9;
/// Number of trajectory samples each per-sample check visits (evenly spread).
pub const SAMPLES: usize = 64;

/// Largest relative difference of two vectors, scaled by their largest entry.
fn rel_max(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().chain(b).fold(0.0_f64, |m, v| m.max(v.abs()));
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    if scale > 0.0 {
        d / scale
    } else {
        d
    }
}

/// Worst values of the per-sample self-checks at one cell.
struct SampleChecks {
    torque: f64,
    torque_at: String,
    round_trip: f64,
    jacobian: f64,
}

fn sample_checks(scenario: &Scenario, cell: &Cell) -> Result<SampleChecks, Error> {
    let model = scenario.mechanism_at(cell.delta)?;
    let traj = scenario.trajectory.with_phi(cell.phi).build()?;
    let mut data = Data::new(&model);
    let mut out = SampleChecks {
        torque: 0.0,
        torque_at: String::new(),
        round_trip: 0.0,
        jacobian: 0.0,
    };
    let n = traj.n_samples();
    for k in 0..SAMPLES {
        // Spread over the trajectory, off the segment boundaries (moving samples).
        let s = traj.sample((k * n / SAMPLES + 7).min(n - 1));
        dynamics::inverse_dynamics(&model, &mut data, &s.motion)?;
        let sol = lagrange::inverse_dynamics(&model, &s.motion, &data.inv_weights)?;
        let mut d = rel_max(&data.tau, &sol.tau);
        if model.n_guides() > 0 {
            d = d.max(rel_max(&data.guide_force, &sol.guide_force));
        }
        if d > out.torque {
            out.torque = d;
            out.torque_at = format!("t = {:.3} s", s.time);
        }
        let back = kinematics::forward_kinematics(
            &model,
            &data.thetas(),
            s.motion.pos + Vector3::new(1e-3, -1e-3, 1e-3),
        )?;
        out.round_trip = out.round_trip.max((back - s.motion.pos).amax());
        let h = 1e-6;
        for c in 0..3 {
            let mut e = Vector3::zeros();
            e[c] = h;
            let p = kinematics::inverse_kinematics(&model, &(s.motion.pos + e))?;
            let m = kinematics::inverse_kinematics(&model, &(s.motion.pos - e))?;
            for (i, st) in data.legs.iter().enumerate() {
                let fd = wrap(p[i].0 - m[i].0) / (2.0 * h);
                let an = st.j_theta[c];
                out.jacobian = out.jacobian.max((fd - an).abs() / (1.0 + an.abs()));
            }
        }
    }
    Ok(out)
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    (a + PI).rem_euclid(2.0 * PI) - PI
}

fn cell_name(c: &Cell) -> String {
    match c.delta {
        Some(d) => format!("φ = {:.0}°, δ = {d} m", c.phi.to_degrees()),
        None => format!("φ = {:.0}°", c.phi.to_degrees()),
    }
}

/// Self-checks of the analytic model on one scenario, given its sweep outcomes (one per cell,
/// as from [`pkm_model::sweep::run`]): every cell feasible, the work–energy balance over every
/// feasible cell, and the per-sample cross-checks at the first feasible cell.
pub fn checks(scenario: &Scenario, cells: &[(Cell, Result<CellResult, Error>)]) -> Vec<Check> {
    let name = scenario.name.as_str();
    let mut out = vec![
        feasibility_check(name, cells),
        work_energy_check(name, cells),
    ];
    out.extend(per_sample_checks(scenario, cells));
    out
}

/// Every cell reachable and non-singular along the whole path (the count of failed cells, the
/// first named).
fn feasibility_check(name: &str, cells: &[(Cell, Result<CellResult, Error>)]) -> Check {
    let total = cells.len();
    let failed: Vec<String> = cells
        .iter()
        .filter_map(|(c, r)| r.as_ref().err().map(|e| format!("{}: {e}", cell_name(c))))
        .collect();
    Check::at_most(
        name,
        "sweep cells unreachable or singular",
        failed.len() as f64,
        0.0,
        "cells",
        if failed.is_empty() {
            format!("all {total} cells reachable and non-singular along the whole path")
        } else {
            format!("{} of {total} failed; first: {}", failed.len(), failed[0])
        },
    )
}

/// Work–energy over every feasible cell: the worst `|E_net − ΔKE − ΔPE| / E_abs`.
fn work_energy_check(name: &str, cells: &[(Cell, Result<CellResult, Error>)]) -> Check {
    let mut worst = (0.0_f64, String::new());
    for (c, r) in cells {
        if let Ok(r) = r {
            let t = &r.totals;
            let net = t.energy[Accounting::Net.index()];
            let abs = t.energy[Accounting::Absolute.index()];
            let delta = (t.kinetic.1 - t.kinetic.0) + (t.potential.1 - t.potential.0);
            let v = (net - delta).abs() / abs.max(1e-300);
            if v >= worst.0 {
                worst = (v, cell_name(c));
            }
        }
    }
    Check::at_most(
        name,
        "work-energy |E_net - dKE - dPE| / E_abs",
        worst.0,
        WORK_ENERGY_TOL,
        "",
        format!("worst cell {}; trapezoid rule over the whole path", worst.1),
    )
}

/// Per-sample checks at the first feasible cell of the sweep: the two torque formulations, the
/// IK → FK round trip and the Jacobian against finite differences (one failed claim when no
/// cell is feasible or the samples cannot be taken).
fn per_sample_checks(
    scenario: &Scenario,
    cells: &[(Cell, Result<CellResult, Error>)],
) -> Vec<Check> {
    let name = scenario.name.as_str();
    let failed = |why: String| vec![Check::claim(name, "per-sample self-checks", false, why)];
    let Some((c, _)) = cells.iter().find(|(_, r)| r.is_ok()) else {
        return failed("no feasible cell".into());
    };
    let s = match sample_checks(scenario, c) {
        Ok(s) => s,
        Err(e) => return failed(e.to_string()),
    };
    vec![
        Check::at_most(
            name,
            "virtual work vs Lagrange multipliers (rel.)",
            s.torque,
            TORQUE_FORMULATIONS_TOL,
            "",
            format!(
                "{} samples at {}, worst at {}",
                SAMPLES,
                cell_name(c),
                s.torque_at
            ),
        ),
        Check::at_most(
            name,
            "IK -> FK round trip (max pose error)",
            s.round_trip,
            ROUND_TRIP_TOL,
            "m|rad",
            format!("{} samples at {}", SAMPLES, cell_name(c)),
        ),
        Check::at_most(
            name,
            "Jacobian vs central differences of IK",
            s.jacobian,
            JACOBIAN_TOL,
            "",
            format!("{} samples at {}, step 1e-6", SAMPLES, cell_name(c)),
        ),
    ]
}
