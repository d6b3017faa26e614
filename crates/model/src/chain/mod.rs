//! Legs of any kind ([`LegKind`]: RRR, PRR, RPR, RRP) as serial chains of three joints.
//!
//! The fast paths ([`crate::kinematics`], [`crate::dynamics`], [`crate::batch`]) handle the
//! paper's base-actuated RRR legs; this module is the general path for every kind. Its
//! position stage, [`leg_pose`], solves each kind's loop closure in closed form (one quadratic
//! per leg; eq. 1–10 for RRR) and places the leg's two moving bodies; [`leg_forward`] is the
//! inverse map, the serial forward kinematics of one leg, used to check the round trip. The
//! velocity stage ([`velocity`]) gives every joint's rate and acceleration from the platform's
//! motion and the guides' (a guide may move, δ(t)); [`dynamics`] the actuator efforts and guide
//! forces by virtual work (eq. 13); [`energy`] the energies and eq. (15)'s totals.

use crate::error::Error;
use crate::mechanism::{Leg, LegKind};
use nalgebra::{Vector2, Vector3};

pub mod dynamics;
pub mod energy;
pub mod guide;
pub mod measures;
pub mod position;
pub mod velocity;

pub use dynamics::inverse_dynamics;
pub use energy::{
    actuator_powers, extra_powers, kinetic_energy, potential_energy, trajectory_energy,
};
pub use guide::{GuideMotion, GuideProfile};
pub use measures::conditioning;
pub use position::{leg_forward, leg_pose, leg_pose_from, poses};
pub use velocity::{leg_motion, LegMotion, Twist};

/// A rigid body's placement in the base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Frame {
    /// The body's proximal end (m): the point its centre of mass ([`crate::mechanism::Link::com`])
    /// is measured from.
    pub origin: Vector2<f64>,
    /// Direction of the body's axis (rad, from the base x axis).
    pub angle: f64,
}

impl Frame {
    /// Unit vector along the body's axis.
    pub fn axis(&self) -> Vector2<f64> {
        Vector2::new(self.angle.cos(), self.angle.sin())
    }

    /// The point `distance` along the axis from the origin (m), e.g. the centre of mass.
    pub fn point(&self, distance: f64) -> Vector2<f64> {
        self.origin + self.axis() * distance
    }
}

/// The position of one leg at a platform pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegPose {
    /// Joint coordinates `q = (q₁, q₂, q₃)` as [`LegKind`]'s table defines them (rad or m).
    pub q: [f64; 3],
    /// The base joint `A` (RRR, RPR, RRP; guide offset included) or the rail's origin `A⁰`
    /// (PRR), in the base frame (m).
    pub base: Vector2<f64>,
    /// The platform joint `B` in the base frame (m).
    pub joint_b: Vector2<f64>,
    /// `B − c`, the platform joint relative to the platform reference point, `R(φ) B̄` (m).
    pub r: Vector2<f64>,
    /// The two moving bodies (`proximal`, `distal`).
    pub bodies: [Frame; 2],
    /// Leg-singularity measure in [0, 1] (dimensionless): `|sin(β − θ)|` (RRR), `|u · e_β|`
    /// (PRR: the link across the rail), `|v · e_θ|` (RRP: the link across the platform's
    /// rail), `1` (RPR, singular only at zero length, which its stroke excludes).
    pub measure: f64,
}

pub(crate) use crate::mechanism::rotate;

/// Angle of a vector (rad, in (−π, π]).
pub(crate) fn angle_of(v: Vector2<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// A slider coordinate outside the stroke is an error naming the leg.
pub(crate) fn check_stroke(leg_index: usize, leg: &Leg, value: f64) -> Result<(), Error> {
    let Some(sl) = &leg.slider else {
        return Ok(());
    };
    let (min, max) = sl.stroke;
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(Error::Stroke {
            leg: leg_index,
            kind: leg.kind.name(),
            value,
            min,
            max,
            at: None,
        })
    }
}

/// Whether `kind`'s coordinate `j` is a length (m) rather than an angle (rad).
pub fn is_length(kind: LegKind, j: usize) -> bool {
    kind.prismatic_joint() == Some(j)
}

/// The platform pose vector `(x, y, φ)` from a centre and an angle.
pub(crate) fn pose(centre: Vector2<f64>, phi: f64) -> Vector3<f64> {
    Vector3::new(centre.x, centre.y, phi)
}
