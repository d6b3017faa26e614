//! Inverse dynamics of legs of any kind by virtual work (eq. 13 generalised), guides moving or
//! held.
//!
//! The generalised coordinates are the platform pose `(x, y, φ)` and the offset δ_k of every
//! guide. Every body's twist is linear in their rates ([`super::velocity`]); the power of the
//! bodies' inertia-minus-gravity wrenches through them is `wᵀ(ẋ, ẏ, φ̇, δ̇)`. The actuators
//! supply the same power: `Σ τ_a q̇_a + Σ f_k δ̇_k` over every actuator `a` (a leg may have
//! several, [`Mechanism::actuators`]), where an actuated joint's rate is
//! `q̇_a = a_aᵀ(ẋ, ẏ, φ̇) + b_a δ̇_i` (`i` its leg). Matching the `(x, y, φ)` components gives
//! `Σ τ_a a_a = w_xyz` (one column `a_a` of the actuation map per actuator), solved with the
//! weighted minimum norm under redundancy as [`crate::dynamics`] does; the δ_k component then
//! gives the force along guide k, `f_k = w_δk − Σ τ_a b_a` over its leg's actuators: the
//! actuator force of a moving guide, the reaction a held guide supplies.

use super::velocity::{leg_motion, platform_twist, point_acceleration, LegMotion, Twist};
use super::{leg_pose_from, rotate, GuideMotion, LegPose};
use crate::data::{ChainLeg, Data, LegState};
use crate::error::{Error, Singularity};
use crate::kinematics::{Motion, Sym3};
use crate::mechanism::{cross, perp, Leg, Link, Mechanism};
use nalgebra::{Matrix3, Vector2, Vector3};

pub use super::energy::trajectory_energy;

/// How the guides move at one sample: one [`GuideMotion`] per guide in leg order, or every
/// guide held at its own offset ([`crate::mechanism::Guide::offset`]).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Guides<'a> {
    /// Held at the mechanism's offsets (the paper's off-line case).
    Held,
    /// Guide `k` moving as `motions[k]`.
    Moving(&'a [GuideMotion]),
}

impl Guides<'_> {
    /// Checks a moving set has one motion per guide of `model`.
    pub(crate) fn check(&self, model: &Mechanism) -> Result<(), Error> {
        match self {
            Guides::Moving(g) if g.len() != model.n_guides() => Err(Error::Invalid(format!(
                "{} guide motions given for the {} guides of `{}`",
                g.len(),
                model.n_guides(),
                model.name
            ))),
            _ => Ok(()),
        }
    }

    /// The motion of guide `k` under `leg` (held: the leg's own offset at rest).
    pub(crate) fn motion(&self, leg: &Leg, k: usize) -> GuideMotion {
        match (self, &leg.guide) {
            (Guides::Moving(g), Some(_)) => g[k],
            (Guides::Held, Some(g)) => GuideMotion::held(g.offset),
            (_, None) => GuideMotion::default(),
        }
    }
}

/// The base joint (or rail origin) of `leg` with its guide at offset δ: `A⁰ + δu` (eq. 10).
pub(crate) fn base_at(leg: &Leg, gm: &GuideMotion) -> Vector2<f64> {
    match &leg.guide {
        Some(g) => leg.base + g.direction * gm.offset,
        None => leg.base,
    }
}

/// Newton–Euler inertia-minus-gravity wrench of one body at `O` (N, N, N·m): force
/// `F = m(a_G − g)` at the centre of mass `G` and moment `I_G α`, moved to `O` as
/// `(F, I_G α + G × F)`, so that its power through a twist `T` is `W·T`.
fn body_wrench(link: &Link, g_point: Vector2<f64>, t: &Twist, a: &Twist, g: Vector2<f64>) -> Twist {
    let f = (point_acceleration(t, a, g_point) - g) * link.mass;
    Twist::new(f.x, f.y, link.inertia * a.z + cross(g_point, f))
}

/// The platform's wrench as a generalised force on `(x, y, φ)` (N, N, N·m): force `m(a_G − g)`
/// and moment about `c`, `I φ̈ + r_G × F` (eq. 13's platform term).
fn platform_force(model: &Mechanism, m: &Motion) -> Vector3<f64> {
    let pf = &model.platform;
    let rg = rotate(m.pos.z, pf.com);
    let a_g = Vector2::new(m.acc.x, m.acc.y) + perp(rg) * m.acc.z - rg * (m.vel.z * m.vel.z);
    let f = (a_g - model.gravity) * pf.mass;
    Vector3::new(f.x, f.y, cross(rg, f) + pf.inertia * m.acc.z)
}

/// `Pᵀ h`: a wrench `h` at `O` as a generalised force on `(x, y, φ)`, i.e. its moment taken
/// about the platform's reference point `c = (x, y)`: `(h_x, h_y, h_z − c × h_F)`.
fn at_reference(h: &Twist, pos: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(h.x, h.y, h.z - (pos.x * h.y - pos.y * h.x))
}

/// One leg's share of the virtual-work balance at one sample.
struct LegShare {
    /// Its bodies' generalised force on `(x, y, φ)` (N, N, N·m).
    w_xyz: Vector3<f64>,
    /// Its bodies' generalised force on its guide's δ (N; zero without a guide).
    w_delta: f64,
    /// `a_j` for each joint `j`: the joint's rate per unit platform rate,
    /// `q̇_j = a_j·(ẋ, ẏ, φ̇) + b_j δ̇`; an actuated joint's is its column of the actuation map.
    rows: [Vector3<f64>; 3],
    /// `b_j`: each joint's rate per unit guide rate (zero without a guide).
    guide_gains: [f64; 3],
}

/// The leg's bodies' wrenches mapped to the generalised coordinates: with joint-space forces
/// `g_j = S_j·Σ_{k≥j} W_k` (bodies outboard of joint j), `w_xyz = Pᵀ G⁻ᵀ g` and
/// `w_δ = T_g·ΣW_k − (G⁻¹T_g)·g`.
fn leg_share(
    leg: &Leg,
    pose: &LegPose,
    lm: &LegMotion,
    pos: &Vector3<f64>,
    g: Vector2<f64>,
) -> LegShare {
    let links = [&leg.proximal, &leg.distal];
    let w: [Twist; 2] = std::array::from_fn(|k| {
        let gp = pose.bodies[k].point(links[k].com);
        body_wrench(links[k], gp, &lm.body_twist[k], &lm.body_accel[k], g)
    });
    let outboard = w[0] + w[1];
    let gen = Vector3::new(lm.joints[0].dot(&outboard), lm.joints[1].dot(&w[1]), 0.0);
    let h = lm.g_inv.transpose() * gen;
    let zeta: [Vector3<f64>; 3] = std::array::from_fn(|j| lm.g_inv.row(j).transpose());
    LegShare {
        w_xyz: at_reference(&h, pos),
        w_delta: lm.guide.dot(&outboard) - (lm.g_inv * lm.guide).dot(&gen),
        rows: zeta.map(|z| at_reference(&z, pos)),
        guide_gains: zeta.map(|z| -z.dot(&lm.guide)),
    }
}

/// Inverse dynamics of one sample on the general path: every leg's pose, joint rates and
/// accelerations into `data.chain`, each actuator's effort into its slot of `data.tau` (N·m
/// for an actuated R, N for an actuated P; see [`Mechanism::actuators`]; the weighted
/// minimum-norm split under redundancy), each guide's force into `data.guide_force` (N), and
/// the singularity measures. `guides` holds
/// one [`GuideMotion`] per guide in leg order.
///
/// Also fills, per leg, `data.legs[i]`'s `base`, `r`, `joint_b` and `j_theta` (the first
/// actuated joint's row `a_i`, so [`crate::dynamics::torque_null_space`] and
/// [`crate::dynamics::platform_wrench`] hold for any kind); its other fields are zeroed.
///
/// Errors: [`Error::Unreachable`] or [`Error::Stroke`] naming the leg, [`Error::Singular`] for
/// a leg below [`crate::data::Thresholds::leg`] or the actuated rows below
/// [`crate::data::Thresholds::parallel`], [`Error::Invalid`] for a wrong number of guide
/// motions or a workspace made for another mechanism.
pub fn inverse_dynamics(
    model: &Mechanism,
    data: &mut Data,
    m: &Motion,
    guides: &[GuideMotion],
) -> Result<(), Error> {
    solve_guides(model, data, m, Guides::Moving(guides))
}

/// [`inverse_dynamics`] with every guide held at its own offset.
pub(crate) fn inverse_dynamics_held(
    model: &Mechanism,
    data: &mut Data,
    m: &Motion,
) -> Result<(), Error> {
    solve_guides(model, data, m, Guides::Held)
}

/// The leg stage of [`inverse_dynamics`]: kinematics of every leg in order (errors name the
/// first failing leg), their shares of the balance, and the workspace's chain state.
fn legs_stage(
    model: &Mechanism,
    data: &mut Data,
    m: &Motion,
    guides: Guides,
) -> Result<Vec<LegShare>, Error> {
    let tp = platform_twist(m);
    let threshold = data.thresholds.leg;
    let mut shares = Vec::with_capacity(model.n_legs());
    let mut k = 0;
    for (i, leg) in model.legs.iter().enumerate() {
        let gm = guides.motion(leg, k);
        k += usize::from(leg.guide.is_some());
        let pose = leg_pose_from(i, leg, base_at(leg, &gm), &m.pos)?;
        let lm = leg_motion(i, leg, &pose, (&tp.0, &tp.1), gm, threshold)?;
        let share = leg_share(leg, &pose, &lm, &m.pos, model.gravity);
        data.chain[i] = ChainLeg {
            pose,
            qd: lm.qd,
            qdd: lm.qdd,
            rows: share.rows,
        };
        data.legs[i] = LegState {
            base: pose.base,
            r: pose.r,
            joint_b: pose.joint_b,
            j_theta: share.rows[leg.actuated_joint.min(2)],
            ..LegState::default()
        };
        shares.push(share);
    }
    Ok(shares)
}

/// The parallel-singularity measure over the actuators: each actuator's row `a_j` scaled to
/// a unit force (its φ entry divided by [`Mechanism::length_scale`]) into `ÃᵀÃ`, measured as
/// [`crate::kinematics`] does by `det(ÃᵀÃ)/(tr(ÃᵀÃ)/3)³`; for an RRR leg actuated at its base
/// the scaled row is eq. (11)'s row of `A`.
fn parallel_measure(model: &Mechanism, shares: &[LegShare], inv_len: f64) -> (Matrix3<f64>, f64) {
    actuation_measure(
        model.actuators().map(|(_, i, j)| shares[i].rows[j]),
        inv_len,
    )
}

/// The parallel-singularity measure of a set of actuator rows `(f_x, f_y, m)` (a unit effort's
/// wrench on the platform, N and N·m per N or N·m): each row scaled to a unit force, its moment
/// divided by the length scale (`inv_len` = 1 / [`Mechanism::length_scale`]), summed into
/// `ÃᵀÃ`; returns `ÃᵀÃ` and `det(ÃᵀÃ)/(tr(ÃᵀÃ)/3)³` (1 when the rows are orthogonal and of
/// equal weight, 0 at a parallel singularity).
pub fn actuation_measure(
    rows: impl IntoIterator<Item = Vector3<f64>>,
    inv_len: f64,
) -> (Matrix3<f64>, f64) {
    let mut ata = Matrix3::zeros();
    for row in rows {
        let f = Vector2::new(row.x, row.y).norm();
        if f > 0.0 {
            let a = Vector3::new(row.x, row.y, row.z * inv_len) / f;
            ata += a * a.transpose();
        }
    }
    let tr = ata.trace() / 3.0;
    let measure = if tr > 0.0 {
        (ata.determinant() / (tr * tr * tr)).max(0.0)
    } else {
        0.0
    };
    (ata, measure)
}

/// [`inverse_dynamics`] for any [`Guides`]: the leg stage, the parallel measure, the
/// weighted minimum-norm solve of `Σ τ_a a_a = w_xyz` over every actuator `a`, then each
/// guide's force `f_k = w_δk − Σ τ_a b_a` over its leg's actuators.
pub(crate) fn solve_guides(
    model: &Mechanism,
    data: &mut Data,
    m: &Motion,
    guides: Guides,
) -> Result<(), Error> {
    data.check_sizes(model)?;
    guides.check(model)?;
    if data.chain.len() != model.n_legs() {
        return Err(Error::Invalid(format!(
            "workspace field `chain` has {} entries but mechanism `{}` has {} legs (use `Data::new`)",
            data.chain.len(),
            model.name,
            model.n_legs()
        )));
    }
    let shares = legs_stage(model, data, m, guides)?;
    let (ata, measure) = parallel_measure(model, &shares, data.inv_length_scale);
    data.ata = ata;
    data.leg_measure = data
        .chain
        .iter()
        .map(|c| c.pose.measure)
        .fold(f64::INFINITY, f64::min);
    data.parallel_measure = measure;
    let parallel = Error::Singular {
        kind: Singularity::Parallel,
        leg: None,
        measure,
        threshold: data.thresholds.parallel,
        at: None,
    };
    if !(measure >= data.thresholds.parallel) {
        return Err(parallel);
    }
    let w = shares
        .iter()
        .fold(platform_force(model, m), |w, s| w + s.w_xyz);
    data.wrench = w;
    let mut gram = Sym3::default();
    for (slot, i, j) in model.actuators() {
        gram.add_outer_weighted(&shares[i].rows[j], data.inv_weights[slot]);
    }
    let y = crate::dynamics::solve_spd3(&gram, &w).ok_or(parallel)?;
    data.tau.fill(0.0);
    for (slot, i, j) in model.actuators() {
        data.tau[slot] = data.inv_weights[slot] * shares[i].rows[j].dot(&y);
    }
    for (f, s) in data.guide_force.iter_mut().zip(&shares) {
        *f = s.w_delta;
    }
    for (slot, i, j) in model.actuators() {
        data.guide_force[i] -= data.tau[slot] * shares[i].guide_gains[j];
    }
    for (f, leg) in data.guide_force.iter_mut().zip(&model.legs) {
        if leg.guide.is_none() {
            *f = 0.0;
        }
    }
    Ok(())
}
