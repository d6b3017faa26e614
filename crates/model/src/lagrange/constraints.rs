//! The two primitive constraint functions every joint, guide, driving constraint and joint
//! coordinate of the formulation is built from, evaluated on the absolute coordinates
//! `q = (x_G, y_G, ϑ)` per body: their value, their gradient (one row of `Φ_q`), and the
//! velocity-dependent part of their second time derivative (`γ` of `Φ_q q̈ = γ`).
//!
//! A point of body `b` at the local offset `p` from its centre of mass (in the body's frame)
//! is `r = x_b + R(ϑ_b) p`; its velocity `ẋ_b + ϑ̇_b R(ϑ_b) p⊥` and its acceleration
//! `ẍ_b + ϑ̈_b R p⊥ − ϑ̇_b² R p`: the last term is the only one outside `Φ_q q̈`.

use crate::mechanism::perp;
use nalgebra::{DMatrix, DVector, Vector2};

/// `v` rotated by `a` (rad).
#[inline]
pub(crate) fn rot(a: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// A point fixed in the ground (m, base frame) or in a body (index, local offset from its
/// centre of mass in m).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Point {
    Ground(Vector2<f64>),
    Body(usize, Vector2<f64>),
}

/// A unit direction fixed in the ground (base frame) or in a body (index, local direction).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Axis {
    Ground(Vector2<f64>),
    Body(usize, Vector2<f64>),
}

/// A scalar function of the absolute coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Function {
    /// `w · (r_b − r_a)` (m): the offset of point `b` from point `a` along axis `w`. Two of
    /// them on ground axes make a revolute (coincident points), one normal to a slide makes
    /// the slide's straightness, one along it is a slider's coordinate.
    Projection { axis: Axis, a: Point, b: Point },
    /// `ϑ_b − ϑ_a` (rad; `a = None`: the ground): a relative rotation.
    Angle { a: Option<usize>, b: usize },
}

/// Position, velocity and the velocity-only part of the acceleration of a point.
struct PointState {
    /// Position (m).
    r: Vector2<f64>,
    /// Velocity (m/s).
    v: Vector2<f64>,
    /// `−ϑ̇² R p` (m/s²): the centripetal acceleration of a body point.
    centripetal: Vector2<f64>,
}

fn point_state(q: &DVector<f64>, qd: Option<&DVector<f64>>, p: Point) -> PointState {
    match p {
        Point::Ground(r) => PointState {
            r,
            v: Vector2::zeros(),
            centripetal: Vector2::zeros(),
        },
        Point::Body(b, local) => {
            let rp = rot(q[3 * b + 2], local);
            let r = Vector2::new(q[3 * b], q[3 * b + 1]) + rp;
            let (v, centripetal) = match qd {
                Some(qd) => {
                    let w = qd[3 * b + 2];
                    (
                        Vector2::new(qd[3 * b], qd[3 * b + 1]) + perp(rp) * w,
                        -rp * (w * w),
                    )
                }
                None => (Vector2::zeros(), Vector2::zeros()),
            };
            PointState { r, v, centripetal }
        }
    }
}

/// The axis in the base frame and its body's angular rate (rad/s; zero for the ground).
fn axis_state(q: &DVector<f64>, qd: Option<&DVector<f64>>, axis: Axis) -> (Vector2<f64>, f64) {
    match axis {
        Axis::Ground(w) => (w, 0.0),
        Axis::Body(f, local) => (rot(q[3 * f + 2], local), qd.map_or(0.0, |qd| qd[3 * f + 2])),
    }
}

fn angle_of(q: &DVector<f64>, body: Option<usize>) -> f64 {
    body.map_or(0.0, |b| q[3 * b + 2])
}

impl Function {
    /// The function's value at `q` (m or rad).
    pub(crate) fn value(&self, q: &DVector<f64>) -> f64 {
        match *self {
            Function::Projection { axis, a, b } => {
                let (w, _) = axis_state(q, None, axis);
                w.dot(&(point_state(q, None, b).r - point_state(q, None, a).r))
            }
            Function::Angle { a, b } => q[3 * b + 2] - angle_of(q, a),
        }
    }

    /// Adds the gradient `∂f/∂q` to row `row` of `jac`.
    pub(crate) fn gradient_into(&self, q: &DVector<f64>, jac: &mut DMatrix<f64>, row: usize) {
        match *self {
            Function::Projection { axis, a, b } => {
                let (w, _) = axis_state(q, None, axis);
                let d = point_state(q, None, b).r - point_state(q, None, a).r;
                for (p, sign) in [(a, -1.0), (b, 1.0)] {
                    if let Point::Body(k, local) = p {
                        let rp = rot(q[3 * k + 2], local);
                        jac[(row, 3 * k)] += sign * w.x;
                        jac[(row, 3 * k + 1)] += sign * w.y;
                        jac[(row, 3 * k + 2)] += sign * w.dot(&perp(rp));
                    }
                }
                if let Axis::Body(f, _) = axis {
                    jac[(row, 3 * f + 2)] += perp(w).dot(&d);
                }
            }
            Function::Angle { a, b } => {
                jac[(row, 3 * b + 2)] += 1.0;
                if let Some(a) = a {
                    jac[(row, 3 * a + 2)] -= 1.0;
                }
            }
        }
    }

    /// The part of `f̈` that does not multiply `q̈`, at rates `qd` (m/s² or rad/s²): `f̈ =
    /// ∂f/∂q · q̈ + quadratic(q, q̇)`.
    pub(crate) fn quadratic(&self, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
        match *self {
            Function::Projection { axis, a, b } => {
                let (w, wf) = axis_state(q, Some(qd), axis);
                let (sa, sb) = (point_state(q, Some(qd), a), point_state(q, Some(qd), b));
                let d = sb.r - sa.r;
                let dd = sb.v - sa.v;
                // f = w·d, ẇ = ω_f w⊥, ẅ = ω̇_f w⊥ − ω_f² w (the ω̇_f term is in ∂f/∂q · q̈).
                w.dot(&(sb.centripetal - sa.centripetal)) + 2.0 * wf * perp(w).dot(&dd)
                    - wf * wf * w.dot(&d)
            }
            Function::Angle { .. } => 0.0,
        }
    }
}

/// What a constraint row prescribes at one instant: `f(q) = value(t)`, with its rate and
/// acceleration (m, m/s, m/s² or rad, rad/s, rad/s²). Zero rates for a scleronomic joint; a
/// moving guide's offset δ(t) and the prescribed platform pose are rheonomic.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Target {
    pub value: f64,
    pub rate: f64,
    pub accel: f64,
}

impl Target {
    /// A constant target.
    pub(crate) fn held(value: f64) -> Self {
        Target {
            value,
            rate: 0.0,
            accel: 0.0,
        }
    }
}

/// One row of `Φ(q, t) = f(q) − c(t) = 0`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Constraint {
    pub f: Function,
    pub target: Target,
}

impl Constraint {
    /// `Φ = f(q) − c(t)` (m or rad).
    pub(crate) fn residual(&self, q: &DVector<f64>) -> f64 {
        self.f.value(q) - self.target.value
    }

    /// `γ` of `Φ_q q̈ = γ`: `c̈ − quadratic(q, q̇)`.
    pub(crate) fn gamma(&self, q: &DVector<f64>, qd: &DVector<f64>) -> f64 {
        self.target.accel - self.f.quadratic(q, qd)
    }
}
