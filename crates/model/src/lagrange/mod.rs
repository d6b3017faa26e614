//! A second, independent formulation of the inverse dynamics: absolute coordinates with Lagrange
//! multipliers on the loop-closure constraints, for legs of every kind ([`LegKind`](crate::mechanism::LegKind)).
//!
//! Every body (each leg's two moving bodies, as [`LegKind`](crate::mechanism::LegKind)'s table defines them, and the
//! platform) gets its own coordinates `(x_G, y_G, ϑ)`. Every joint is two algebraic
//! constraints `Φ(q, t) = 0`: a revolute, two coincident points; a prismatic
//! joint, the relative rotation locked and the offset normal to the slide zero; a guide, the
//! base point on the guide's line and its offset along it prescribed as δ(t) (a rheonomic
//! constraint for a moving guide). The prescribed platform pose adds three driving
//! constraints. The stages, none of which uses the model's closed-form kinematics:
//!
//! 1. positions: Newton's method on `Φ = 0` from a start that knows only each leg's working
//!    mode, the mode found checked ([`mod@positions`]);
//! 2. velocities and accelerations: generic linear solves `Φ_q q̇ = −Φ_t`, `Φ_q q̈ = γ`;
//! 3. efforts: the equations of motion `M q̈ = Q_g + Gᵀ τ − Φ_qᵀ λ` projected on the null
//!    space `N` of the joint constraints (`Φ_j N = 0`), `Nᵀ Gᵀ τ = Nᵀ (M q̈ − Q_g)`, with the
//!    weighted minimum norm under redundancy; then the multipliers `λ`, which give every joint
//!    reaction and the guide forces.
//!
//! This is slow (dense `O(n³)` solves per sample) and exists to cross-check [`crate::dynamics`]
//! and [`crate::chain`]; they must agree to round-off.

mod constraints;
mod efforts;
pub mod positions;
mod system;

use crate::chain::GuideMotion;
use crate::error::Error;
use crate::kinematics::Motion;
use crate::mechanism::Mechanism;
use nalgebra::{DMatrix, DVector, Vector2, Vector3};
pub use positions::Positions;

/// Result of the multiplier formulation at one sample.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Actuator efforts, one per slot of [`crate::Data::tau`] (N·m for an actuated R, N for an
    /// actuated P, zero for a passive leg's slot; a leg's further actuators after the legs', see
    /// [`Mechanism::actuators`]), conjugate to the actuated joint's coordinate as
    /// [`LegKind`](crate::mechanism::LegKind)'s table defines it; the weighted minimum norm
    /// under redundancy.
    pub tau: Vec<f64>,
    /// Force each leg's guide holds along its direction (N); zero without a guide.
    pub guide_force: Vec<f64>,
    /// Reaction force on each leg's proximal body from its base joint: the ground, the guide's
    /// carriage or (PRR) the rail (N).
    pub reaction_base: Vec<Vector2<f64>>,
    /// The solved positions (absolute coordinates and joint coordinates).
    pub positions: Positions,
    /// Absolute coordinate rates `q̇` (per body `ẋ_G, ẏ_G, ϑ̇`; proximal, distal per leg, then
    /// the platform; m/s, rad/s).
    pub qd: DVector<f64>,
    /// Absolute coordinate accelerations `q̈` (m/s², rad/s²).
    pub qdd: DVector<f64>,
    /// Each leg's joint rates `(q̇₁, q̇₂, q̇₃)` (rad/s or m/s).
    pub joint_rates: Vec<[f64; 3]>,
    /// Each leg's joint accelerations (rad/s² or m/s²).
    pub joint_accels: Vec<[f64; 3]>,
}

/// Inverse dynamics of one motion sample by Lagrange multipliers, every guide held at its
/// mechanism offset; `inv_weights` as in [`crate::Data::inv_weights`] (one per effort slot).
pub fn inverse_dynamics(
    model: &Mechanism,
    m: &Motion,
    inv_weights: &[f64],
) -> Result<Solution, Error> {
    let held: Vec<GuideMotion> = model
        .legs
        .iter()
        .filter_map(|l| l.guide.as_ref().map(|g| GuideMotion::held(g.offset)))
        .collect();
    inverse_dynamics_guided(model, m, &held, inv_weights)
}

/// Inverse dynamics of one motion sample with guide `k` (in leg order) moving as `guides[k]`:
/// its actuator force along its direction ([`Solution::guide_force`]) does work `f δ̇`.
///
/// Errors: [`Error::Invalid`] for a wrong number of guide motions or weights; those of
/// [`positions()`] (an unreachable pose, a mode not found, a stroke left); [`Error::Singular`]
/// when a linear solve fails (a singular configuration).
pub fn inverse_dynamics_guided(
    model: &Mechanism,
    m: &Motion,
    guides: &[GuideMotion],
    inv_weights: &[f64],
) -> Result<Solution, Error> {
    if inv_weights.len() != model.n_effort_slots() {
        return Err(Error::Invalid(format!(
            "Lagrange formulation: {} actuator weights given for {} effort slots ({} legs)",
            inv_weights.len(),
            model.n_effort_slots(),
            model.n_legs()
        )));
    }
    let sys = system::build(model, m, guides)?;
    let pos = positions::solve(model, &sys, &m.pos)?;
    dynamics_at(model, &sys, pos, inv_weights)
}

/// The positions of every body at platform pose `pos` with guide `k` at `guides[k].offset`,
/// by Newton's method from the working-mode starts (see [`mod@positions`]).
pub fn positions(
    model: &Mechanism,
    pos: &Vector3<f64>,
    guides: &[GuideMotion],
) -> Result<Positions, Error> {
    let sys = system::build(model, &Motion::at_rest(*pos), guides)?;
    positions::solve(model, &sys, pos)
}

/// [`positions()`] by Newton's method from the start `q0` only (absolute coordinates laid out
/// as [`Positions::q`]); landing in another working mode than the legs' is an error.
pub fn positions_from(
    model: &Mechanism,
    pos: &Vector3<f64>,
    guides: &[GuideMotion],
    q0: DVector<f64>,
) -> Result<Positions, Error> {
    let sys = system::build(model, &Motion::at_rest(*pos), guides)?;
    if q0.len() != sys.nq() {
        return Err(Error::Invalid(format!(
            "Lagrange formulation: a start of {} coordinates for {}",
            q0.len(),
            sys.nq()
        )));
    }
    positions::solve_from(model, &sys, pos, q0)
}

/// Velocities, accelerations, efforts and reactions at solved positions `pos`.
fn dynamics_at(
    model: &Mechanism,
    sys: &system::System,
    pos: Positions,
    inv_weights: &[f64],
) -> Result<Solution, Error> {
    let q = &pos.q;
    let jac = positions::jacobian(&sys.rows, q);
    let lu = jac.clone().lu();
    // Φ = f(q) − c(t): Φ_q q̇ = −Φ_t = ċ.
    let rates = DVector::from_iterator(sys.nq(), sys.rows.iter().map(|c| c.target.rate));
    let qd = lu.solve(&rates).ok_or_else(efforts::singular)?;
    let gamma = DVector::from_iterator(sys.nq(), sys.rows.iter().map(|c| c.gamma(q, &qd)));
    let qdd = lu.solve(&gamma).ok_or_else(efforts::singular)?;
    let nsp = null_space(sys, &lu)?;
    let inertial = efforts::inertial_forces(model, &qdd);
    let g = efforts::actuator_gradients(model, sys, q);
    let tau = efforts::weighted_efforts(model, &nsp, &g, &inertial, inv_weights)?;
    let lambda = efforts::multipliers(model, &jac, &g, &tau, &inertial)?;
    let (joint_rates, joint_accels) = joint_motion(sys, q, &qd, &qdd);
    Ok(Solution {
        tau,
        guide_force: efforts::guide_forces(sys, &lambda),
        reaction_base: efforts::base_reactions(sys, &jac, &lambda),
        positions: pos,
        qd,
        qdd,
        joint_rates,
        joint_accels,
    })
}

/// The null space `N` of the joint constraints: the body velocities of unit platform rates
/// with every joint and guide held (`Φ_q N = (0; I₃)`).
fn null_space(
    sys: &system::System,
    lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
) -> Result<DMatrix<f64>, Error> {
    let mut nsp = DMatrix::zeros(sys.nq(), 3);
    for c in 0..3 {
        let mut e = DVector::zeros(sys.nq());
        e[sys.n_joint_rows() + c] = 1.0;
        nsp.set_column(c, &lu.solve(&e).ok_or_else(efforts::singular)?);
    }
    Ok(nsp)
}

/// Each leg's joint rates `∇q_j · q̇` and accelerations `∇q_j · q̈ + quadratic(q, q̇)`.
fn joint_motion(
    sys: &system::System,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    qdd: &DVector<f64>,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut grad = DMatrix::zeros(1, q.len());
    let mut rates = Vec::with_capacity(sys.n);
    let mut accels = Vec::with_capacity(sys.n);
    for leg in &sys.coords {
        let (mut r, mut a) = ([0.0; 3], [0.0; 3]);
        for (j, c) in leg.iter().enumerate() {
            grad.fill(0.0);
            c.f.gradient_into(q, &mut grad, 0);
            r[j] = grad.row(0).dot(&qd.transpose());
            a[j] = grad.row(0).dot(&qdd.transpose()) + c.f.quadratic(q, qd);
        }
        rates.push(r);
        accels.push(a);
    }
    (rates, accels)
}

/// The kinetic energy `Σ ½ m v_G² + ½ I ϑ̇²` of every body at rates `qd` (J).
pub fn kinetic_energy(model: &Mechanism, qd: &DVector<f64>) -> f64 {
    system::masses(model)
        .into_iter()
        .enumerate()
        .map(|(b, (m, i))| {
            0.5 * m * (qd[3 * b] * qd[3 * b] + qd[3 * b + 1] * qd[3 * b + 1])
                + 0.5 * i * qd[3 * b + 2] * qd[3 * b + 2]
        })
        .sum()
}

/// The potential energy `−Σ m g·x_G` of every body at coordinates `q` (J, zero at the origin).
pub fn potential_energy(model: &Mechanism, q: &DVector<f64>) -> f64 {
    system::masses(model)
        .into_iter()
        .enumerate()
        .map(|(b, (m, _))| -m * (model.gravity.x * q[3 * b] + model.gravity.y * q[3 * b + 1]))
        .sum()
}
