//! A second, independent formulation of the inverse dynamics: absolute coordinates with Lagrange
//! multipliers on the loop-closure constraints.
//!
//! Every body (each leg's two links and the platform) gets its own coordinates `(x_G, y_G, ϑ)`;
//! the revolutes at `A_i`, `M_i`, `B_i` are algebraic constraints `Φ(q) = 0`, and the prescribed
//! platform motion adds three driving constraints. Body velocities and accelerations come from
//! a generic linear solve of `Φ_q q̇ = …` and `Φ_q q̈ = γ` (no closed-form leg formulas), the
//! equations of motion are `M q̈ = Q_g + S τ − Φ_jᵀ λ`, and projecting them on the null space
//! `N` of the joint constraints (`Φ_j N = 0`) eliminates `λ`: `NᵀS τ = Nᵀ(M q̈ − Q_g)`.
//! The multipliers then give every joint reaction, and the guide force.
//!
//! This is slow (dense `O(n³)` solves per sample) and exists to cross-check
//! [`crate::dynamics`]; the two must agree to round-off.

use crate::data::Data;
use crate::error::Error;
use crate::kinematics::{self, Motion};
use crate::mechanism::Mechanism;
use nalgebra::{DMatrix, DVector, Vector2};

/// Result of the multiplier formulation at one sample.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Actuator torques (N·m), one per leg, zero for unactuated legs (weighted minimum norm).
    pub tau: Vec<f64>,
    /// Force each leg's guide holds along its direction (N); zero without a guide.
    pub guide_force: Vec<f64>,
    /// Reaction force on the proximal link at `A_i`, from the ground or guide carriage (N).
    pub reaction_base: Vec<Vector2<f64>>,
    /// Absolute coordinate rates `q̇` (per body `ẋ_G, ẏ_G, ϑ̇`; proximal, distal per leg, then the
    /// platform).
    pub qd: DVector<f64>,
    /// Absolute coordinate accelerations `q̈`.
    pub qdd: DVector<f64>,
}

#[inline]
fn rot(a: f64, p: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y)
}

/// A revolute joint between body `a` and body `b` (or the ground), at local points.
struct Joint {
    a: usize,
    pa: Vector2<f64>,
    b: Option<(usize, Vector2<f64>)>,
}

/// Sizes of the absolute-coordinate system: `n` legs, `2n + 1` bodies (each leg's proximal and
/// distal link, then the platform), `3(2n + 1)` coordinates, `2·3n` joint-constraint rows.
struct Layout {
    n: usize,
    nq: usize,
    nj: usize,
    plat: usize,
}

impl Layout {
    fn of(model: &Mechanism) -> Self {
        let n = model.n_legs();
        let nb = 2 * n + 1;
        Layout {
            n,
            nq: 3 * nb,
            nj: 2 * 3 * n,
            plat: 2 * n,
        }
    }
}

/// Inverse dynamics of one motion sample by Lagrange multipliers; `inv_weights` as in
/// [`Data::inv_weights`] (one per leg). Positions come from the inverse kinematics.
pub fn inverse_dynamics(
    model: &Mechanism,
    m: &Motion,
    inv_weights: &[f64],
) -> Result<Solution, Error> {
    let lay = Layout::of(model);
    let mut data = Data::new(model);
    kinematics::position(model, &mut data, &m.pos)?;
    let ang = body_angles(&lay, &data, m);
    let joints = joints(model, &lay);
    let phi_q = constraint_jacobian(model, &lay, &joints, &ang);
    let rc = rot(ang[lay.plat], model.platform.com);

    let lu = phi_q.clone().lu();
    // Velocities: Φ_q q̇ = (0, ẋ, ẏ, φ̇).
    let mut rhs = DVector::zeros(lay.nq);
    rhs[lay.nj] = m.vel.x;
    rhs[lay.nj + 1] = m.vel.y;
    rhs[lay.nj + 2] = m.vel.z;
    let qd = lu.solve(&rhs).ok_or_else(singular)?;
    // Accelerations: Φ_q q̈ = γ.
    let gamma = gamma(&lay, &joints, &ang, rc, &qd, m);
    let qdd = lu.solve(&gamma).ok_or_else(singular)?;

    // Null space of the joint constraints: the velocities of unit platform rates.
    let mut nsp = DMatrix::zeros(lay.nq, 3);
    for c in 0..3 {
        let mut e = DVector::zeros(lay.nq);
        e[lay.nj + c] = 1.0;
        nsp.set_column(c, &lu.solve(&e).ok_or_else(singular)?);
    }

    let inertial = inertial_forces(model, &lay, &qdd);
    let tau = weighted_torques(model, &nsp, &inertial, inv_weights)?;
    let (reaction_base, guide_force) = reactions(model, &lay, &phi_q, -inertial, &tau)?;
    Ok(Solution {
        tau,
        guide_force,
        reaction_base,
        qd,
        qdd,
    })
}

/// The error of a singular solve (the formulation has no leg to name).
fn singular() -> Error {
    Error::Singular {
        kind: crate::error::Singularity::Leg,
        leg: None,
        measure: 0.0,
        threshold: 0.0,
        at: None,
    }
}

/// Body angles (rad) from the inverse kinematics in `data`: `θ_i`, `β_i` per leg, then `φ`.
fn body_angles(lay: &Layout, data: &Data, m: &Motion) -> Vec<f64> {
    let mut ang = vec![0.0; lay.plat + 1];
    for (i, st) in data.legs.iter().enumerate() {
        ang[2 * i] = st.theta();
        ang[2 * i + 1] = st.beta();
    }
    ang[lay.plat] = m.pos.z;
    ang
}

/// The revolutes of every leg, at local points relative to each body's centre of mass: `A_i`
/// (proximal to ground), `M_i` (proximal to distal), `B_i` (distal to platform).
fn joints(model: &Mechanism, lay: &Layout) -> Vec<Joint> {
    let mut joints = Vec::with_capacity(3 * lay.n);
    for (i, leg) in model.legs.iter().enumerate() {
        let (p, d) = (&leg.proximal, &leg.distal);
        joints.push(Joint {
            a: 2 * i,
            pa: Vector2::new(-p.com, 0.0),
            b: None,
        });
        joints.push(Joint {
            a: 2 * i,
            pa: Vector2::new(p.length - p.com, 0.0),
            b: Some((2 * i + 1, Vector2::new(-d.com, 0.0))),
        });
        joints.push(Joint {
            a: 2 * i + 1,
            pa: Vector2::new(d.length - d.com, 0.0),
            b: Some((lay.plat, leg.attach - model.platform.com)),
        });
    }
    joints
}

/// The constraint Jacobian `Φ_q` (`nq × nq`): two rows per joint, then the three driving rows of
/// the platform reference point `(x, y, φ)`.
fn constraint_jacobian(
    model: &Mechanism,
    lay: &Layout,
    joints: &[Joint],
    ang: &[f64],
) -> DMatrix<f64> {
    let (nj, plat) = (lay.nj, lay.plat);
    let mut phi_q = DMatrix::zeros(lay.nq, lay.nq);
    let put = |phi_q: &mut DMatrix<f64>, row: usize, body: usize, p: Vector2<f64>, sign: f64| {
        let rp = rot(ang[body], p);
        phi_q[(row, 3 * body)] += sign;
        phi_q[(row + 1, 3 * body + 1)] += sign;
        phi_q[(row, 3 * body + 2)] += -sign * rp.y;
        phi_q[(row + 1, 3 * body + 2)] += sign * rp.x;
    };
    for (k, j) in joints.iter().enumerate() {
        put(&mut phi_q, 2 * k, j.a, j.pa, 1.0);
        if let Some((b, pb)) = j.b {
            put(&mut phi_q, 2 * k, b, pb, -1.0);
        }
    }
    let rc = rot(ang[plat], model.platform.com);
    phi_q[(nj, 3 * plat)] = 1.0;
    phi_q[(nj + 1, 3 * plat + 1)] = 1.0;
    phi_q[(nj, 3 * plat + 2)] = rc.y;
    phi_q[(nj + 1, 3 * plat + 2)] = -rc.x;
    phi_q[(nj + 2, 3 * plat + 2)] = 1.0;
    phi_q
}

/// The acceleration right-hand side `γ` of `Φ_q q̈ = γ` at rates `qd`: the joints' centripetal
/// terms, then the prescribed platform acceleration less its centripetal term at the centre of
/// mass offset `rc` (m/s², rad/s²).
fn gamma(
    lay: &Layout,
    joints: &[Joint],
    ang: &[f64],
    rc: Vector2<f64>,
    qd: &DVector<f64>,
    m: &Motion,
) -> DVector<f64> {
    let (nj, plat) = (lay.nj, lay.plat);
    let mut gamma = DVector::zeros(lay.nq);
    for (k, j) in joints.iter().enumerate() {
        let wa = qd[3 * j.a + 2];
        let mut g = rot(ang[j.a], j.pa) * (wa * wa);
        if let Some((b, pb)) = j.b {
            let wb = qd[3 * b + 2];
            g -= rot(ang[b], pb) * (wb * wb);
        }
        gamma[2 * k] = g.x;
        gamma[2 * k + 1] = g.y;
    }
    let wp = qd[3 * plat + 2];
    gamma[nj] = m.acc.x - rc.x * wp * wp;
    gamma[nj + 1] = m.acc.y - rc.y * wp * wp;
    gamma[nj + 2] = m.acc.z;
    gamma
}

/// `M q̈ − Q_g` per coordinate: each body's mass times its acceleration less gravity (N), and its
/// inertia times its angular acceleration (N·m).
fn inertial_forces(model: &Mechanism, lay: &Layout, qdd: &DVector<f64>) -> DVector<f64> {
    let mut mass = vec![(0.0, 0.0); lay.plat + 1];
    for (i, leg) in model.legs.iter().enumerate() {
        mass[2 * i] = (leg.proximal.mass, leg.proximal.inertia);
        mass[2 * i + 1] = (leg.distal.mass, leg.distal.inertia);
    }
    mass[lay.plat] = (model.platform.mass, model.platform.inertia);
    let mut inertial = DVector::zeros(lay.nq);
    for (b, &(mb, ib)) in mass.iter().enumerate() {
        inertial[3 * b] = mb * (qdd[3 * b] - model.gravity.x);
        inertial[3 * b + 1] = mb * (qdd[3 * b + 1] - model.gravity.y);
        inertial[3 * b + 2] = ib * qdd[3 * b + 2];
    }
    inertial
}

/// The actuator torques (N·m, zero for unactuated legs) solving `Nᵀ S τ = Nᵀ (M q̈ − Q_g)` with
/// the weighted minimum norm over the actuated legs.
fn weighted_torques(
    model: &Mechanism,
    nsp: &DMatrix<f64>,
    inertial: &DVector<f64>,
    inv_weights: &[f64],
) -> Result<Vec<f64>, Error> {
    let act: Vec<usize> = model.actuated_legs().collect();
    let mut nts = DMatrix::zeros(3, act.len());
    for (c, &i) in act.iter().enumerate() {
        for r in 0..3 {
            nts[(r, c)] = nsp[(3 * (2 * i) + 2, r)];
        }
    }
    let b = nsp.transpose() * inertial;
    let winv = DMatrix::from_diagonal(&DVector::from_iterator(
        act.len(),
        act.iter().map(|&i| inv_weights[i]),
    ));
    let gram = &nts * &winv * nts.transpose();
    let y = gram.lu().solve(&b).ok_or_else(singular)?;
    let tau_a = &winv * nts.transpose() * y;
    let mut tau = vec![0.0; model.n_legs()];
    for (c, &i) in act.iter().enumerate() {
        tau[i] = tau_a[c];
    }
    Ok(tau)
}

/// The multipliers of `Φ_jᵀ λ = S τ − (M q̈ − Q_g)` (a consistent over-determined system; `st`
/// holds `−(M q̈ − Q_g)` on entry), turned into each leg's base reaction (N) and the force its
/// guide holds along its direction (N).
fn reactions(
    model: &Mechanism,
    lay: &Layout,
    phi_q: &DMatrix<f64>,
    mut st: DVector<f64>,
    tau: &[f64],
) -> Result<(Vec<Vector2<f64>>, Vec<f64>), Error> {
    let phi_j = phi_q.rows(0, lay.nj).into_owned();
    for (i, &t) in tau.iter().enumerate() {
        st[3 * (2 * i) + 2] += t;
    }
    let lambda = (&phi_j * phi_j.transpose())
        .lu()
        .solve(&(&phi_j * st))
        .ok_or_else(singular)?;
    let mut reaction_base = Vec::with_capacity(lay.n);
    let mut guide_force = vec![0.0; lay.n];
    for (i, leg) in model.legs.iter().enumerate() {
        // Generalised constraint force on the proximal link from joint A is −λ_A.
        let f = -Vector2::new(lambda[6 * i], lambda[6 * i + 1]);
        reaction_base.push(f);
        if let Some(g) = &leg.guide {
            guide_force[i] = g.direction.dot(&f);
        }
    }
    Ok((reaction_base, guide_force))
}
