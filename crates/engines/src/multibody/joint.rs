//! The joints of a [`super::System`]: revolute and prismatic, each optionally driven by a
//! position motor.

use super::Point;
use nalgebra::Vector2;

/// What a joint leaves free between its two bodies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// The two points coincide; the relative rotation is free. Its coordinate is body 2's
    /// rotation minus body 1's (rad).
    Revolute,
    /// The two points stay on the line through the first along `axis1`, and the bodies keep
    /// their relative rotation. Its coordinate is `(b − a)·axis1` in the world (m).
    Prismatic {
        /// The slide's direction in the first point's frame (body 1's, or the world for the
        /// ground); non-zero (Rapier normalises it).
        axis1: Vector2<f64>,
        /// The same direction in the second point's frame (equal to `axis1` when the two
        /// frames start with the same orientation).
        axis2: Vector2<f64>,
    },
}

/// A position motor on a joint's free coordinate, Rapier's `ForceBased` model: an implicit
/// spring–damper of stiffness `stiffness` and damping `damping` towards `target`, whose
/// impulse over a step divided by the step is the effort it applied (torque in N·m on a
/// revolute, force in N on a prismatic joint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motor {
    /// The target coordinate (rad, in (−π, π] for a revolute — Rapier folds the error by one
    /// turn only; m for a prismatic joint). Passed to Rapier as given.
    pub target: f64,
    /// Stiffness (N·m/rad or N/m), non-negative.
    pub stiffness: f64,
    /// Damping (N·m·s/rad or N·s/m), non-negative.
    pub damping: f64,
}

impl Motor {
    /// A position motor aimed at `target` with `stiffness` and no damping.
    #[must_use]
    pub fn position(target: f64, stiffness: f64) -> Self {
        Motor {
            target,
            stiffness,
            damping: 0.0,
        }
    }
}

/// A joint between two points (at least one on a body).
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name used in errors and outputs.
    pub name: String,
    /// First point (Rapier's body 1 and its anchor).
    pub a: Point,
    /// Second point (Rapier's body 2 and its anchor).
    pub b: Point,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// A position motor on the joint's coordinate, if any.
    pub motor: Option<Motor>,
}

impl Joint {
    /// A free revolute joint: `a` and `b` coincide.
    #[must_use]
    pub fn revolute(name: impl Into<String>, a: Point, b: Point) -> Self {
        Joint {
            name: name.into(),
            a,
            b,
            kind: JointKind::Revolute,
            motor: None,
        }
    }

    /// A free prismatic joint along `axis` (the same direction in both points' frames; see
    /// [`Joint::axis2`] otherwise).
    #[must_use]
    pub fn prismatic(name: impl Into<String>, a: Point, b: Point, axis: Vector2<f64>) -> Self {
        Joint {
            name: name.into(),
            a,
            b,
            kind: JointKind::Prismatic {
                axis1: axis,
                axis2: axis,
            },
            motor: None,
        }
    }

    /// A prismatic joint's slide direction in the second point's frame (no effect on a
    /// revolute).
    #[must_use]
    pub fn axis2(mut self, axis: Vector2<f64>) -> Self {
        if let JointKind::Prismatic { axis2, .. } = &mut self.kind {
            *axis2 = axis;
        }
        self
    }

    /// The joint driven by `motor`.
    #[must_use]
    pub fn with_motor(mut self, motor: Motor) -> Self {
        self.motor = Some(motor);
        self
    }

    /// The slide direction in the first point's frame, for a prismatic joint.
    pub fn axis(&self) -> Option<Vector2<f64>> {
        match self.kind {
            JointKind::Revolute => None,
            JointKind::Prismatic { axis1, .. } => Some(axis1),
        }
    }
}
