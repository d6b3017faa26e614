//! The dynamics stage: the equations of motion `M q̈ = Q_g + Gᵀ τ − Φ_qᵀ λ` projected on the
//! null space of the joint constraints (which eliminates `λ`), solved for the actuator efforts
//! `τ` with the weighted minimum norm, then for the multipliers `λ` (the joint reactions).
//!
//! `G` holds, for each actuator (a leg may have several, in the slot order of
//! [`Mechanism::actuators`]), the gradient `∂q_j/∂q` of its joint's coordinate:
//! the actuator's virtual power is `τ q̇_j = τ (∂q_j/∂q) q̇`, so its generalised force is
//! `(∂q_j/∂q)ᵀ τ` (a torque pair on the joint's two bodies for an R, a force pair along the
//! slide for a P).

use super::system::{masses, System};
use crate::error::{Error, Singularity};
use crate::mechanism::Mechanism;
use nalgebra::{DMatrix, DVector, Vector2};

/// The error of a singular solve (the formulation has no single leg to name).
pub(crate) fn singular() -> Error {
    Error::Singular {
        kind: Singularity::Leg,
        leg: None,
        measure: 0.0,
        threshold: 0.0,
        at: None,
    }
}

/// `M q̈ − Q_g` per coordinate: each body's mass times its centre of mass's acceleration less
/// gravity (N), and its inertia times its angular acceleration (N·m).
pub(crate) fn inertial_forces(model: &Mechanism, qdd: &DVector<f64>) -> DVector<f64> {
    let mut out = DVector::zeros(qdd.len());
    for (b, (m, i)) in masses(model).into_iter().enumerate() {
        out[3 * b] = m * (qdd[3 * b] - model.gravity.x);
        out[3 * b + 1] = m * (qdd[3 * b + 1] - model.gravity.y);
        out[3 * b + 2] = i * qdd[3 * b + 2];
    }
    out
}

/// `G` (one row per actuator, in slot order): the gradient of the actuated joint's coordinate
/// at `q` — one driving row per actuator.
pub(crate) fn actuator_gradients(
    model: &Mechanism,
    sys: &System,
    q: &DVector<f64>,
) -> DMatrix<f64> {
    let act: Vec<(usize, usize, usize)> = model.actuators().collect();
    let mut g = DMatrix::zeros(act.len(), q.len());
    for (r, &(_, i, j)) in act.iter().enumerate() {
        sys.coords[i][j].f.gradient_into(q, &mut g, r);
    }
    g
}

/// The actuator efforts (one per slot of [`crate::Data::tau`]: N·m for an actuated R, N for
/// an actuated P, zero for a passive leg's slot) solving `Nᵀ Gᵀ τ = Nᵀ (M q̈ − Q_g)` with the
/// least `Σ τ_a² / w_a` (`inv_weights[slot] = 1 / w_a`).
pub(crate) fn weighted_efforts(
    model: &Mechanism,
    nsp: &DMatrix<f64>,
    g: &DMatrix<f64>,
    inertial: &DVector<f64>,
    inv_weights: &[f64],
) -> Result<Vec<f64>, Error> {
    let act: Vec<(usize, usize, usize)> = model.actuators().collect();
    let a = (g * nsp).transpose();
    let b = nsp.transpose() * inertial;
    let winv = DMatrix::from_diagonal(&DVector::from_iterator(
        act.len(),
        act.iter().map(|&(slot, _, _)| inv_weights[slot]),
    ));
    let gram = &a * &winv * a.transpose();
    let y = gram.lu().solve(&b).ok_or_else(singular)?;
    let tau_a = &winv * a.transpose() * y;
    let mut tau = vec![0.0; model.n_effort_slots()];
    for (c, &(slot, _, _)) in act.iter().enumerate() {
        tau[slot] = tau_a[c];
    }
    Ok(tau)
}

/// The multipliers `λ` of `Φ_qᵀ λ = Gᵀ τ − (M q̈ − Q_g)` (one per row of `Φ`; the driving
/// rows' vanish once `τ` balances the motion).
pub(crate) fn multipliers(
    model: &Mechanism,
    jac: &DMatrix<f64>,
    g: &DMatrix<f64>,
    tau: &[f64],
    inertial: &DVector<f64>,
) -> Result<DVector<f64>, Error> {
    let tau_a = DVector::from_iterator(g.nrows(), model.actuators().map(|(s, _, _)| tau[s]));
    let rhs = g.transpose() * tau_a - inertial;
    jac.transpose().lu().solve(&rhs).ok_or_else(singular)
}

/// Each leg's base reaction (N): the constraint force `−Σ λ_k ∂Φ_k/∂x` of its base joint's
/// two rows on its proximal body, from the ground, guide or rail.
pub(crate) fn base_reactions(
    sys: &System,
    jac: &DMatrix<f64>,
    lambda: &DVector<f64>,
) -> Vec<Vector2<f64>> {
    (0..sys.n)
        .map(|i| {
            let (x, y) = (3 * (2 * i), 3 * (2 * i) + 1);
            (6 * i..6 * i + 2).fold(Vector2::zeros(), |f, k| {
                f - Vector2::new(jac[(k, x)], jac[(k, y)]) * lambda[k]
            })
        })
        .collect()
}

/// Each leg's guide force along its direction (N; zero without a guide): `−λ` of the row
/// prescribing the guide's offset, whose gradient on the base point is the direction `u`, so
/// the guide pushes the leg's base with `−λ u`; its power is `f δ̇`.
pub(crate) fn guide_forces(sys: &System, lambda: &DVector<f64>) -> Vec<f64> {
    sys.guide_rows
        .iter()
        .map(|r| r.map_or(0.0, |r| -lambda[r]))
        .collect()
}
