//! Velocity and acceleration of every leg kind (eq. 11–12 generalised), with a guide under
//! the base that may move.
//!
//! Planar twists are written at the base frame's origin `O`: `T = (v_Ox, v_Oy, ω)` (m/s, m/s,
//! rad/s), where `v_O` is the velocity of the body point passing through `O`, so a body point
//! `p` moves at `v_O + ω p⊥`. In this form the twists of a serial chain add: body `k` of a leg
//! moves with `T_k = T_g δ̇ + Σ_{j≤k} S_j q̇_j`, where `T_g = (u, 0)` is the unit twist of the
//! guide carriage (`A = A⁰ + δu`, eq. 10) and `S_j` the unit twist of joint `j`: `(−P⊥, 1)`
//! for a revolute at point `P`, `(d, 0)` for a prismatic joint along the world direction `d`.
//! The platform closes the chain, `G q̇ = T_p − T_g δ̇` with `G = [S₁ S₂ S₃]`, and its time
//! derivative gives the accelerations, `G q̈ = Ṫ_p − T_g δ̈ − Σ_j Ṡ_j q̇_j`.

use super::{GuideMotion, LegPose};
use crate::error::{Error, Singularity};
use crate::kinematics::Motion;
use crate::mechanism::{perp, Leg, LegKind};
use nalgebra::{Matrix3, Vector2, Vector3};

/// A planar twist `(v_Ox, v_Oy, ω)` at the base frame's origin (m/s, m/s, rad/s), or its time
/// derivative (m/s², m/s², rad/s²).
pub type Twist = Vector3<f64>;

/// Velocity (m/s) of the point `p` (m) of a body moving with twist `t`: `v_O + ω p⊥`.
pub fn point_velocity(t: &Twist, p: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(t.x, t.y) + perp(p) * t.z
}

/// Acceleration (m/s²) of the point `p` of a body with twist `t` and twist rate `a`:
/// `v̇_O + ω̇ p⊥ + ω v_p⊥` (the last term from `ṗ = v_p`).
pub fn point_acceleration(t: &Twist, a: &Twist, p: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(a.x, a.y) + perp(p) * a.z + perp(point_velocity(t, p)) * t.z
}

/// The unit twist of a revolute joint at point `p` (m).
fn revolute(p: Vector2<f64>) -> Twist {
    let q = -perp(p);
    Twist::new(q.x, q.y, 1.0)
}

/// The unit twist of a prismatic joint along the unit world direction `d`.
fn prismatic(d: Vector2<f64>) -> Twist {
    Twist::new(d.x, d.y, 0.0)
}

/// The platform's twist and twist rate at `O` from its motion (`c = (x, y)`, `φ`):
/// `T_p = (ẋ + φ̇y, ẏ − φ̇x, φ̇)` and its time derivative.
pub fn platform_twist(m: &Motion) -> (Twist, Twist) {
    let (p, v, a) = (&m.pos, &m.vel, &m.acc);
    let t = Twist::new(v.x + v.z * p.y, v.y - v.z * p.x, v.z);
    let dt = Twist::new(
        a.x + a.z * p.y + v.z * v.y,
        a.y - a.z * p.x - v.z * v.x,
        a.z,
    );
    (t, dt)
}

/// The unit twist `T_g = (u, 0)` of leg `leg`'s guide carriage (zero without a guide).
pub fn guide_twist(leg: &Leg) -> Twist {
    leg.guide
        .as_ref()
        .map_or(Twist::zeros(), |g| prismatic(g.direction))
}

/// The three joints' unit twists at `pose`, from the base to the platform. Per [`LegKind`]:
/// PRR's rail `u` is fixed in the base, RPR's rod slides along the cylinder's `e_θ`, and RRP's
/// platform slides on the block along `−v` (`M = B + s v`, `v` turning with both).
pub fn joint_twists(leg: &Leg, pose: &LegPose) -> [Twist; 3] {
    let [b1, b2] = pose.bodies;
    match leg.kind {
        LegKind::Rrr => [
            revolute(pose.base),
            revolute(b2.origin),
            revolute(pose.joint_b),
        ],
        LegKind::Prr => [
            prismatic(b1.axis()),
            revolute(b1.origin),
            revolute(pose.joint_b),
        ],
        LegKind::Rpr => [
            revolute(pose.base),
            prismatic(b1.axis()),
            revolute(pose.joint_b),
        ],
        LegKind::Rrp => [
            revolute(pose.base),
            revolute(b2.origin),
            prismatic(-b2.axis()),
        ],
    }
}

/// The time derivative of joint `j`'s unit twist `s`, the joint riding on the body before it
/// (twist `before`): `(−Ṗ⊥, 0)` for a revolute at `P` (`Ṗ` its velocity), `(ω d⊥, 0)` for a
/// prismatic joint whose direction `d` turns with that body.
fn twist_rate(s: &Twist, before: &Twist) -> Twist {
    if s.z != 0.0 {
        // The revolute's point, recovered from `s = (−P⊥, 1) = (P_y, −P_x, 1)`.
        let p = Vector2::new(-s.y, s.x);
        let v = -perp(point_velocity(before, p));
        Twist::new(v.x, v.y, 0.0)
    } else {
        let d = perp(Vector2::new(s.x, s.y)) * before.z;
        Twist::new(d.x, d.y, 0.0)
    }
}

/// One leg's velocity and acceleration state at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegMotion {
    /// The joints' unit twists `S_j` (see the module).
    pub joints: [Twist; 3],
    /// `G⁻¹` with `G = [S₁ S₂ S₃]`: row `j` is the wrench at `O` (N, N, N·m per unit effort)
    /// that only joint `j` resists.
    pub g_inv: Matrix3<f64>,
    /// The guide carriage's unit twist `T_g` (zero without a guide).
    pub guide: Twist,
    /// Joint rates `q̇` (rad/s or m/s).
    pub qd: [f64; 3],
    /// Joint accelerations `q̈` (rad/s² or m/s²).
    pub qdd: [f64; 3],
    /// Twists of the leg's two bodies.
    pub body_twist: [Twist; 2],
    /// Twist rates of the leg's two bodies.
    pub body_accel: [Twist; 2],
}

/// Joint rates and accelerations of leg `leg_index` at `pose` for the platform twist `tp` and
/// twist rate `tp_dot` ([`platform_twist`]), with its guide moving as `guide` (ignored without
/// a guide): `q̇ = G⁻¹(T_p − T_g δ̇)`, `q̈ = G⁻¹(Ṫ_p − T_g δ̈ − Σ Ṡ_j q̇_j)`.
///
/// Errors: [`Error::Singular`] of kind [`Singularity::Leg`] naming the leg when
/// [`LegPose::measure`] is below `threshold` or `G` cannot be inverted.
pub fn leg_motion(
    leg_index: usize,
    leg: &Leg,
    pose: &LegPose,
    (tp, tp_dot): (&Twist, &Twist),
    guide: GuideMotion,
    threshold: f64,
) -> Result<LegMotion, Error> {
    let singular = || Error::Singular {
        kind: Singularity::Leg,
        leg: Some(leg_index),
        measure: pose.measure,
        threshold,
        at: None,
    };
    if !(pose.measure >= threshold) {
        return Err(singular());
    }
    let joints = joint_twists(leg, pose);
    let g_inv = Matrix3::from_columns(&joints)
        .try_inverse()
        .ok_or_else(singular)?;
    let tg = guide_twist(leg);
    let t0 = tg * guide.rate;
    let qd_v = g_inv * (tp - t0);
    let qd = [qd_v.x, qd_v.y, qd_v.z];
    let t1 = t0 + joints[0] * qd[0];
    let t2 = t1 + joints[1] * qd[1];
    let rates = [
        twist_rate(&joints[0], &t0),
        twist_rate(&joints[1], &t1),
        twist_rate(&joints[2], &t2),
    ];
    let a0 = tg * guide.accel;
    let bias = rates[0] * qd[0] + rates[1] * qd[1] + rates[2] * qd[2];
    let qdd_v = g_inv * (tp_dot - a0 - bias);
    let qdd = [qdd_v.x, qdd_v.y, qdd_v.z];
    let a1 = a0 + joints[0] * qdd[0] + rates[0] * qd[0];
    let a2 = a1 + joints[1] * qdd[1] + rates[1] * qd[1];
    Ok(LegMotion {
        joints,
        g_inv,
        guide: tg,
        qd,
        qdd,
        body_twist: [t1, t2],
        body_accel: [a1, a2],
    })
}

/// The two bodies' twists from the joint rates alone: `T₁ = T_g δ̇ + S₁q̇₁`, `T₂ = T₁ + S₂q̇₂`
/// (for the kinetic energy of a stored state).
pub fn body_twists(leg: &Leg, pose: &LegPose, qd: &[f64; 3], guide_rate: f64) -> [Twist; 2] {
    let s = joint_twists(leg, pose);
    let t1 = guide_twist(leg) * guide_rate + s[0] * qd[0];
    [t1, t1 + s[1] * qd[1]]
}
