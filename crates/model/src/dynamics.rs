//! Inverse dynamics by the principle of virtual work (paper eq. 13), with Newton–Euler inertia
//! forces, gravity, a weighted minimum-norm split for redundant actuation, and the force a fixed
//! linear guide must hold.
//!
//! Eq. (13), `τᵀJ⁻¹… − Ωp = 0`, is solved in its velocity-level form: for every platform
//! velocity `ẋ`, the actuators' power `Σ τ_i θ̇_i = τᵀ J⁻¹ ẋ` equals the power of the bodies'
//! inertia-minus-gravity wrenches `p` through their partial velocities `Ω`. With the inverse
//! Jacobian `J⁻¹ = B⁻¹A` (rows [`crate::data::LegState::j_theta`]) this gives
//! `J⁻ᵀ τ = w = Ωᵀp`. For `n_a > 3` actuators the weighted minimum-norm solution is
//! `τ = W⁻¹J⁻¹ (J⁻ᵀ W⁻¹ J⁻¹)⁻¹ w`; with `n_a = 3` it is the unique solution.

use crate::data::{Data, LegState};
use crate::error::{Error, Singularity};
use crate::kinematics::{self, Motion, Sym3};
use crate::mechanism::{Leg, Mechanism};
use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};

#[inline(always)]
fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

#[inline(always)]
fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The generalised force `w = Ωᵀp` (eq. 13) of all bodies' inertia-minus-gravity wrenches, and
/// the per-leg forces conjugate to `θ_i` and `β_i`, after [`kinematics::motion`].
///
/// Newton–Euler per body: force `m (a_G − g)`, moment `I_G α`. Proximal link: centre of mass at
/// `A + c₁e_θ`; distal link: at `M + c₂e_β`; platform: at `c + R(φ)·com`.
pub fn generalized_forces(model: &Mechanism, data: &mut Data, m: &Motion) {
    let g = model.gravity;
    let mut w = Vector3::zeros();
    for (leg, st) in model.legs.iter().zip(data.legs.iter_mut()) {
        w += leg_forces(leg, st, g);
    }
    data.wrench = w + platform_forces(model, data.rotation, m);
}

/// Per-leg kernel of [`generalized_forces`]: fills the leg's inertia-minus-gravity forces and
/// returns its contribution to `w`.
#[inline(always)]
fn leg_forces(leg: &Leg, st: &mut LegState, g: Vector2<f64>) -> Vector3<f64> {
    let p = &leg.proximal;
    let d = &leg.distal;
    let et_p = perp(st.e_theta);
    let eb_p = perp(st.e_beta);
    let td2 = st.theta_dot * st.theta_dot;
    let bd2 = st.beta_dot * st.beta_dot;
    let a_elbow = et_p * (p.length * st.theta_ddot) - st.e_theta * (p.length * td2);
    let a_g1 = et_p * (p.com * st.theta_ddot) - st.e_theta * (p.com * td2);
    let a_g2 = a_elbow + eb_p * (d.com * st.beta_ddot) - st.e_beta * (d.com * bd2);
    let f1 = (a_g1 - g) * p.mass;
    let f2 = (a_g2 - g) * d.mass;
    st.force_proximal = f1;
    st.force_distal = f2;
    st.gen_theta = p.com * et_p.dot(&f1) + p.inertia * st.theta_ddot + p.length * et_p.dot(&f2);
    st.gen_beta = d.com * eb_p.dot(&f2) + d.inertia * st.beta_ddot;
    st.j_theta * st.gen_theta + st.j_beta * st.gen_beta
}

/// The platform's contribution to `w`: force `m(a_G − g)` and moment about `c`.
#[inline(always)]
fn platform_forces(model: &Mechanism, (c, s): (f64, f64), m: &Motion) -> Vector3<f64> {
    let pf = &model.platform;
    let rg = Vector2::new(c * pf.com.x - s * pf.com.y, s * pf.com.x + c * pf.com.y);
    let a_g = Vector2::new(m.acc.x, m.acc.y) + perp(rg) * m.acc.z - rg * (m.vel.z * m.vel.z);
    let fp = (a_g - model.gravity) * pf.mass;
    Vector3::new(fp.x, fp.y, cross(rg, fp) + pf.inertia * m.acc.z)
}

/// Solves `J⁻ᵀ τ = w` for the actuator torques with the weights in `data.inv_weights`
/// (minimum norm for redundant actuation), then the guide forces. After [`generalized_forces`].
pub fn solve_torques(model: &Mechanism, data: &mut Data) -> Result<(), Error> {
    data.check_sizes(model)?;
    let mut gram = Sym3::default();
    for ((leg, st), &iw) in model.legs.iter().zip(&data.legs).zip(&data.inv_weights) {
        if leg.actuated {
            gram.add_outer_weighted(&st.j_theta, iw);
        }
    }
    solve_torques_with(model, data, &gram)
}

/// [`solve_torques`] with the weighted Gram matrix `Σ_act w_i⁻¹ j_i j_iᵀ` already summed.
#[inline(always)]
fn solve_torques_with(model: &Mechanism, data: &mut Data, gram: &Sym3) -> Result<(), Error> {
    let Some(y) = solve_spd3(gram, &data.wrench) else {
        return Err(Error::Singular {
            kind: Singularity::Parallel,
            leg: None,
            measure: data.parallel_measure,
            threshold: data.thresholds.parallel,
            at: None,
        });
    };
    let outputs = data.tau.iter_mut().zip(data.guide_force.iter_mut());
    let inputs = model.legs.iter().zip(&data.legs).zip(&data.inv_weights);
    for (((leg, st), &iw), (tau_out, guide_out)) in inputs.zip(outputs) {
        let tau = if leg.actuated {
            iw * st.j_theta.dot(&y)
        } else {
            0.0
        };
        *tau_out = tau;
        *guide_out = match &leg.guide {
            // Virtual displacement of δ with the platform held: the base moves by u δ̇, the leg
            // follows with ∂θ/∂δ = −e_β·u/(l1 s), ∂β/∂δ = e_θ·u/(l2 s).
            Some(gd) => {
                let u = gd.direction;
                let dtheta = -st.e_beta.dot(&u) / (leg.proximal.length * st.sin_bt);
                let dbeta = st.e_theta.dot(&u) / (leg.distal.length * st.sin_bt);
                u.dot(&(st.force_proximal + st.force_distal))
                    + (st.gen_theta - tau) * dtheta
                    + st.gen_beta * dbeta
            }
            None => 0.0,
        };
    }
    Ok(())
}

/// Solves `G y = w` for a symmetric positive-definite 3×3 `G` by its adjugate (Cramer's rule);
/// `None` when `G` is not positive definite to working precision.
#[inline]
pub(crate) fn solve_spd3(g: &Sym3, w: &Vector3<f64>) -> Option<Vector3<f64>> {
    let [a, b, c, d, e, f] = g.0;
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let det = a * c00 + b * c01 + c * c02;
    let scale = (a * d * f).abs();
    if !(det > 1e-13 * scale && det.is_finite()) {
        return None;
    }
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let inv = 1.0 / det;
    Some(Vector3::new(
        (c00 * w.x + c01 * w.y + c02 * w.z) * inv,
        (c01 * w.x + c11 * w.y + c12 * w.z) * inv,
        (c02 * w.x + c12 * w.y + c22 * w.z) * inv,
    ))
}

/// Inverse dynamics of one platform motion sample (eq. 11–13): kinematics, inertia forces,
/// actuator torques `data.tau` (N·m) and guide forces `data.guide_force` (N).
///
/// A mechanism that is not [`Mechanism::is_base_actuated_rrr`] takes the general path,
/// [`crate::chain::inverse_dynamics`] with its guides held at their offsets.
///
/// Errors: unreachable or singular poses, and a workspace sized for another mechanism
/// ([`Data::check`]).
pub fn inverse_dynamics(model: &Mechanism, data: &mut Data, m: &Motion) -> Result<(), Error> {
    if !model.is_base_actuated_rrr() {
        return crate::chain::dynamics::inverse_dynamics_held(model, data, m);
    }
    data.check_sizes(model)?;
    // One fused pass over the legs (the same per-leg kernels as the staged functions in
    // `kinematics`, kept in registers): position, velocity, acceleration, inertia forces.
    let (c, s) = data.rotation_for(m.pos.z);
    let centre = Vector2::new(m.pos.x, m.pos.y);
    let (inv_len, threshold, g) = (data.inv_length_scale, data.thresholds.leg, model.gravity);
    let mut ata = Matrix3::zeros();
    let mut leg_min = f64::INFINITY;
    let mut w = Vector3::zeros();
    let mut gram = Sym3::default();
    let legs = model
        .legs
        .iter()
        .zip(data.legs.iter_mut())
        .zip(&data.inv_weights);
    for (i, ((leg, st), &iw)) in legs.enumerate() {
        kinematics::leg_position(i, leg, st, centre, (c, s), &m.pos)?;
        let row_a = kinematics::leg_velocity(i, leg, st, &m.vel, threshold)?;
        leg_min = leg_min.min(st.sin_bt.abs());
        if leg.actuated {
            kinematics::accumulate_ata(&mut ata, &row_a, inv_len);
            gram.add_outer_weighted(&st.j_theta, iw);
        }
        kinematics::leg_acceleration(leg, st, &m.vel, &m.acc);
        w += leg_forces(leg, st, g);
    }
    kinematics::finish_measures(data, ata, leg_min)?;
    data.wrench = w + platform_forces(model, (c, s), m);
    solve_torques_with(model, data, &gram)
}

/// Sets actuator weights `w_i > 0` for the weighted minimum-norm split (`min τᵀWτ`); one per leg
/// (ignored for unactuated legs).
pub fn set_weights(data: &mut Data, weights: &[f64]) -> Result<(), Error> {
    if weights.len() != data.inv_weights.len() {
        return Err(Error::Invalid(format!(
            "{} weights for {} legs",
            weights.len(),
            data.inv_weights.len()
        )));
    }
    for (i, (&w, iw)) in weights.iter().zip(data.inv_weights.iter_mut()).enumerate() {
        if !(w.is_finite() && w > 0.0) {
            return Err(Error::Invalid(format!(
                "weight {i} must be positive, got {w}"
            )));
        }
        *iw = 1.0 / w;
    }
    Ok(())
}

/// Orthonormal basis (columns, one row per leg, zero rows for unactuated legs) of the torques
/// that move nothing: the null space of `J⁻ᵀ` over the actuated legs. Empty (n×0) without
/// redundant actuation. After [`kinematics::velocity`].
pub fn torque_null_space(model: &Mechanism, data: &Data) -> DMatrix<f64> {
    let act: Vec<usize> = model.actuated_legs().collect();
    let n = model.n_legs();
    let k = act.len().saturating_sub(3);
    if k == 0 {
        return DMatrix::zeros(n, 0);
    }
    let mut jt = DMatrix::zeros(3, act.len());
    for (c, &i) in act.iter().enumerate() {
        jt.set_column(c, &data.legs[i].j_theta);
    }
    // Projector onto null(J⁻ᵀ): P = I − J⁻(J⁻ᵀJ⁻)⁻¹J⁻ᵀ; its unit eigenvalues span the null space.
    let jtj = &jt * jt.transpose();
    let inv = jtj.try_inverse().unwrap_or_else(|| DMatrix::zeros(3, 3));
    let p = DMatrix::identity(act.len(), act.len()) - jt.transpose() * inv * &jt;
    let eig = p.symmetric_eigen();
    let mut order: Vec<usize> = (0..act.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut out = DMatrix::zeros(n, k);
    for (c, &e) in order.iter().take(k).enumerate() {
        let v = eig.eigenvectors.column(e);
        // Deterministic sign: largest component positive.
        let imax = v.iamax();
        let sgn = if v[imax] < 0.0 { -1.0 } else { 1.0 };
        for (r, &i) in act.iter().enumerate() {
            out[(i, c)] = sgn * v[r];
        }
    }
    out
}

/// Kinetic energy of the whole mechanism (J) after [`kinematics::velocity`]:
/// `Σ ½ m v_G² + ½ I_G ω²` over links and platform. A mechanism that is not
/// [`Mechanism::is_base_actuated_rrr`] takes [`crate::chain::kinetic_energy`] (guides held), after
/// [`inverse_dynamics`].
pub fn kinetic_energy(model: &Mechanism, data: &Data, vel: &Vector3<f64>, phi: f64) -> f64 {
    if !model.is_base_actuated_rrr() {
        return crate::chain::energy::kinetic(
            model,
            data,
            vel,
            phi,
            crate::chain::dynamics::Guides::Held,
        );
    }
    let mut ke = 0.0;
    for (leg, st) in model.legs.iter().zip(&data.legs) {
        let p = &leg.proximal;
        let d = &leg.distal;
        let v1 = perp(st.e_theta) * (p.com * st.theta_dot);
        let v2 =
            perp(st.e_theta) * (p.length * st.theta_dot) + perp(st.e_beta) * (d.com * st.beta_dot);
        ke += 0.5 * (p.mass * v1.norm_squared() + p.inertia * st.theta_dot * st.theta_dot);
        ke += 0.5 * (d.mass * v2.norm_squared() + d.inertia * st.beta_dot * st.beta_dot);
    }
    let pf = &model.platform;
    let (s, c) = phi.sin_cos();
    let rg = Vector2::new(c * pf.com.x - s * pf.com.y, s * pf.com.x + c * pf.com.y);
    let v = Vector2::new(vel.x, vel.y) + perp(rg) * vel.z;
    ke + 0.5 * (pf.mass * v.norm_squared() + pf.inertia * vel.z * vel.z)
}

/// Gravitational potential energy `−Σ m g·x_G` (J) after [`kinematics::position`] at pose `pos`
/// (a mechanism that is not [`Mechanism::is_base_actuated_rrr`]: after [`inverse_dynamics`],
/// by [`crate::chain::potential_energy`]).
pub fn potential_energy(model: &Mechanism, data: &Data, pos: &Vector3<f64>) -> f64 {
    if !model.is_base_actuated_rrr() {
        return crate::chain::potential_energy(model, data, pos);
    }
    let g = model.gravity;
    let mut pe = 0.0;
    for (leg, st) in model.legs.iter().zip(&data.legs) {
        let g1 = st.base + st.e_theta * leg.proximal.com;
        let g2 = st.elbow + st.e_beta * leg.distal.com;
        pe -= leg.proximal.mass * g.dot(&g1) + leg.distal.mass * g.dot(&g2);
    }
    let pf = &model.platform;
    let (s, c) = pos.z.sin_cos();
    let gp = Vector2::new(pos.x, pos.y)
        + Vector2::new(c * pf.com.x - s * pf.com.y, s * pf.com.x + c * pf.com.y);
    pe - pf.mass * g.dot(&gp)
}

/// The inverse-Jacobian rows of the actuated legs as a matrix (n_a × 3), after
/// [`kinematics::velocity`]: `θ̇_act = J⁻¹ ẋ`.
pub fn actuated_inverse_jacobian(model: &Mechanism, data: &Data) -> DMatrix<f64> {
    let act: Vec<usize> = model.actuated_legs().collect();
    let mut m = DMatrix::zeros(act.len(), 3);
    for (r, &i) in act.iter().enumerate() {
        m.set_row(r, &data.legs[i].j_theta.transpose());
    }
    m
}

/// The platform wrench the actuator torques `tau` (one per leg) produce, `J⁻ᵀ τ`.
pub fn platform_wrench(model: &Mechanism, data: &Data, tau: &[f64]) -> Vector3<f64> {
    let mut w = Vector3::zeros();
    for ((leg, st), &t) in model.legs.iter().zip(&data.legs).zip(tau) {
        if leg.actuated {
            w += st.j_theta * t;
        }
    }
    w
}

/// Convenience: torques of every leg for one motion sample, in a fresh workspace.
pub fn torques(model: &Mechanism, m: &Motion) -> Result<DVector<f64>, Error> {
    let mut data = Data::new(model);
    inverse_dynamics(model, &mut data, m)?;
    Ok(DVector::from_vec(data.tau))
}
