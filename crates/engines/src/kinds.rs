//! Positions and inverse-Jacobian rows of legs of any kind ([`LegKind`]), shared by the
//! general rig ([`crate::simulation`]) and the collision layer ([`crate::collision`]): both
//! place bodies from [`pkm_model::chain::leg_pose`].
//!
//! A leg's four chain bodies are its base (the ground, or a guide's slider: it never turns),
//! its two moving bodies (the [`pkm_model::chain::Frame`]s of `leg_pose`) and the platform. A joint's coordinate
//! as Rapier reads it is the relative rotation of its two bodies (revolute, rad) or the slider
//! coordinate `q_j` (prismatic, m).

use nalgebra::{Matrix3, Vector2, Vector3};
use pkm_model::chain::{self, LegPose};
use pkm_model::error::Error;
use pkm_model::kinematics::Conditioning;
use pkm_model::mechanism::{Joint, Leg, LegKind, Mechanism};

/// Wraps an angle to (−π, π].
pub(crate) fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut x = a % TAU;
    if x > PI {
        x -= TAU;
    }
    if x <= -PI {
        x += TAU;
    }
    x
}

/// The base joint (RRR, RPR, RRP) or rail origin (PRR) of `leg` with its guide at `offset`
/// (m; ignored without a guide), eq. (10).
pub(crate) fn base_at(leg: &Leg, offset: f64) -> Vector2<f64> {
    match &leg.guide {
        Some(g) => leg.base + g.direction * offset,
        None => leg.base,
    }
}

/// Every leg's pose at platform pose `pos` with leg `i`'s guide at `offsets[i]` (m).
pub(crate) fn leg_poses(
    model: &Mechanism,
    pos: &Vector3<f64>,
    offsets: &[f64],
) -> Result<Vec<LegPose>, Error> {
    model
        .legs
        .iter()
        .enumerate()
        .map(|(i, leg)| chain::leg_pose_from(i, leg, base_at(leg, offsets[i]), pos))
        .collect()
}

/// Rapier's coordinate of joint `j` of `leg` at pose `lp` (platform angle `phi`): the bodies'
/// relative rotation (rad, wrapped to (−π, π]) for a revolute, `q_j` (m) for a prismatic.
pub(crate) fn joint_coordinate(leg: &Leg, lp: &LegPose, phi: f64, j: usize) -> f64 {
    match leg.kind.joints()[j] {
        Joint::Revolute => {
            let a = [0.0, lp.bodies[0].angle, lp.bodies[1].angle, phi];
            wrap_pi(a[j + 1] - a[j])
        }
        Joint::Prismatic => lp.q[j],
    }
}

/// Difference of two joint coordinates, a revolute's wrapped to (−π, π].
pub(crate) fn coordinate_change(joint: Joint, from: f64, to: f64) -> f64 {
    match joint {
        Joint::Revolute => wrap_pi(to - from),
        Joint::Prismatic => to - from,
    }
}

/// Row `∂q_j/∂(x, y, φ)` of the inverse Jacobian of joint `j` of leg `i` at pose `pos`, its
/// base (or rail origin) at `base`, by central differences of `leg_pose` (step 1e-7).
pub(crate) fn joint_jacobian(
    leg: &Leg,
    i: usize,
    pos: &Vector3<f64>,
    base: Vector2<f64>,
    j: usize,
) -> Result<Vector3<f64>, Error> {
    let h = 1e-7;
    let mut row = Vector3::zeros();
    for c in 0..3 {
        let mut dp = Vector3::zeros();
        dp[c] = h;
        let (pa, pb) = (pos - dp, pos + dp);
        let a = joint_coordinate(leg, &chain::leg_pose_from(i, leg, base, &pa)?, pa.z, j);
        let b = joint_coordinate(leg, &chain::leg_pose_from(i, leg, base, &pb)?, pb.z, j);
        row[c] = coordinate_change(leg.kind.joints()[j], a, b) / (2.0 * h);
    }
    Ok(row)
}

/// The two ends of leg `i`'s body `k` (0 or 1) along its axis, in its frame (m): links run
/// from their proximal joint (`0 … length`); a PRR's carriage and an RRP's block are centred
/// on their joint (`±length/2`).
pub fn body_span(leg: &Leg, k: usize) -> (f64, f64) {
    let length = if k == 0 {
        leg.proximal.length
    } else {
        leg.distal.length
    };
    match (leg.kind, k) {
        (LegKind::Prr, 0) | (LegKind::Rrp, 1) => (-0.5 * length, 0.5 * length),
        _ => (0.0, length),
    }
}

/// The world segment of leg `i`'s body `k` at pose `lp`: its span's two ends.
pub fn body_segment(leg: &Leg, lp: &LegPose, k: usize) -> (Vector2<f64>, Vector2<f64>) {
    let (x0, x1) = body_span(leg, k);
    let f = &lp.bodies[k];
    (f.point(x0), f.point(x1))
}

/// The leg's three joint points in the world: base joint (PRR: the carriage's), middle joint
/// (RRR, RRP: `M`; PRR: the carriage's revolute, at `A`; RPR: the rod's end inside the
/// cylinder) and `B`.
pub fn joint_points(lp: &LegPose) -> [Vector2<f64>; 3] {
    [lp.bodies[0].origin, lp.bodies[1].origin, lp.joint_b]
}

/// Singularity measures at pose `pos` from every leg's pose: the smallest leg measure
/// ([`LegPose::measure`]) and the inverse condition number `σ_min/σ_max` of every actuated
/// joint's inverse-Jacobian row (all of a leg's actuators), each scaled to a unit force part and its φ column divided
/// by [`Mechanism::length_scale`] (for base-actuated RRR legs these rows are eq. 11's `A_i`,
/// so the measure is [`pkm_model::kinematics::conditioning`]'s).
pub fn conditioning(
    model: &Mechanism,
    poses: &[LegPose],
    pos: &Vector3<f64>,
) -> Result<Conditioning, Error> {
    let inv_len = 1.0 / model.length_scale();
    let mut ata = Matrix3::zeros();
    let mut leg_min = f64::INFINITY;
    for lp in poses {
        leg_min = leg_min.min(lp.measure);
    }
    // Every actuator's row, a leg's further actuators after the legs' (slot order).
    for (_, i, jt) in model.actuators() {
        let (leg, lp) = (&model.legs[i], &poses[i]);
        let j = joint_jacobian(leg, i, pos, lp.base, jt)?;
        let f = j.x.hypot(j.y);
        let scale = if f > 1e-12 { f } else { j.norm().max(1e-300) };
        let a = Vector3::new(j.x / scale, j.y / scale, j.z * inv_len / scale);
        ata += a * a.transpose();
    }
    let eig = ata.symmetric_eigenvalues();
    let (max, min) = (eig.max().max(0.0), eig.min().max(0.0));
    Ok(Conditioning {
        leg: leg_min,
        parallel: if max > 0.0 { (min / max).sqrt() } else { 0.0 },
        parallel_sigma_min: min.sqrt(),
    })
}
