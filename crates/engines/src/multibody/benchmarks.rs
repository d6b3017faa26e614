//! The systems of the public multibody benchmarks, as [`System`]s.
//!
//! * [`andrews`] — Andrews' squeezing mechanism (Hairer & Wanner, *Solving Ordinary
//!   Differential Equations II*, §VII.7; IVP test set for ODE/DAE solvers, problem `andrews`;
//!   IFToMM benchmark A03): seven bodies, ten revolute joints, one spring, a driving torque,
//!   no gravity. Its published formulation is in relative coordinates
//!   `q = (β, Θ, γ, Φ, δ, Ω, ε)`; [`andrews_poses`] derives the absolute pose of every body from
//!   them (see [`andrews`] for the geometry) and [`andrews_coordinates`] maps the body angles
//!   back.
//! * [`pendulum`] — a rigid pendulum on a ground revolute (IFToMM A01, simple pendulum).
//! * [`four_bar`] — the N-four-bar chain (IFToMM A02).

use super::{Body, Joint, Point, Spring, System, Torque};
use nalgebra::Vector2;

/// The parameters of Andrews' squeezing mechanism (SI units), names as in the test set.
///
/// Points in the ground frame: `O = (0, 0)` (crank pivot), `A = (xa, ya)` (pivot of bodies 5
/// and 7), `B = (xb, yb)` (pivot of body 3), `C = (xc, yc)` (spring anchor).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)] // the test set's names, documented on the struct and in `andrews`
pub struct AndrewsParameters {
    pub m: [f64; 7],
    pub i: [f64; 7],
    pub xa: f64,
    pub ya: f64,
    pub xb: f64,
    pub yb: f64,
    pub xc: f64,
    pub yc: f64,
    /// Spring stiffness (N/m).
    pub c0: f64,
    /// Spring rest length (m).
    pub l0: f64,
    pub d: f64,
    pub da: f64,
    pub e: f64,
    pub ea: f64,
    pub rr: f64,
    pub ra: f64,
    pub ss: f64,
    pub sa: f64,
    pub sb: f64,
    pub sc: f64,
    pub sd: f64,
    pub ta: f64,
    pub tb: f64,
    pub u: f64,
    pub ua: f64,
    pub ub: f64,
    pub zf: f64,
    pub zt: f64,
    pub fa: f64,
    /// Driving torque on body 1 (N·m).
    pub mom: f64,
}

impl Default for AndrewsParameters {
    /// The published values (Hairer & Wanner §VII.7; IVP test set `andrews`).
    fn default() -> Self {
        AndrewsParameters {
            m: [
                0.04325, 0.00365, 0.02373, 0.00706, 0.07050, 0.00706, 0.05498,
            ],
            i: [
                2.194e-6, 4.410e-7, 5.255e-6, 5.667e-7, 1.169e-5, 5.667e-7, 1.912e-5,
            ],
            xa: -0.06934,
            ya: -0.00227,
            xb: -0.03635,
            yb: 0.03273,
            xc: 0.014,
            yc: 0.072,
            c0: 4530.0,
            l0: 0.07785,
            d: 0.028,
            da: 0.0115,
            e: 0.02,
            ea: 0.01421,
            rr: 0.007,
            ra: 0.00092,
            ss: 0.035,
            sa: 0.01874,
            sb: 0.01043,
            sc: 0.018,
            sd: 0.02,
            ta: 0.02308,
            tb: 0.00916,
            u: 0.04,
            ua: 0.01228,
            ub: 0.00449,
            zf: 0.02,
            zt: 0.04,
            fa: 0.01421,
            mom: 0.033,
        }
    }
}

/// The consistent initial coordinates `q(0) = (β, Θ, γ, Φ, δ, Ω, ε)` (rad) of the test set;
/// the mechanism starts at rest.
#[allow(clippy::excessive_precision)] // the digits as published
pub const ANDREWS_Q0: [f64; 7] = [
    -0.0617138900142764496358948458001,
    0.0,
    0.455279819163070380255912382449,
    0.222668390165885884674473185609,
    0.487364979543842550225598953530,
    -0.222668390165885884674473185609,
    1.23054744454982119249735015568,
];

/// Names of the relative coordinates, in order.
pub const ANDREWS_COORDINATES: [&str; 7] =
    ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"];

fn rot(a: f64, x: f64, y: f64) -> Vector2<f64> {
    Body::point_at(Vector2::zeros(), a, Vector2::new(x, y))
}

/// The absolute pose (body-frame origin, angle) of the seven bodies at relative coordinates
/// `q = (β, Θ, γ, Φ, δ, Ω, ε)`, in the body order of [`andrews`]:
/// 1 crank (origin O, angle β), 2 rod (origin P = O + rr(cos β, sin β), angle β + Θ),
/// 3 (origin B, angle γ), 4 (origin Q = A + zt(cos δ, sin δ), angle Φ + δ),
/// 5 (origin A, angle δ), 6 (origin H = A + u(sin ε, −cos ε), angle Ω + ε), 7 (origin A,
/// angle ε).
pub fn andrews_poses(p: &AndrewsParameters, q: &[f64; 7]) -> [(Vector2<f64>, f64); 7] {
    let [beta, theta, gamma, phi, delta, omega, eps] = *q;
    let o = Vector2::zeros();
    let a = Vector2::new(p.xa, p.ya);
    let b = Vector2::new(p.xb, p.yb);
    [
        (o, beta),
        (rot(beta, p.rr, 0.0), beta + theta),
        (b, gamma),
        (a + rot(delta, p.zt, 0.0), phi + delta),
        (a, delta),
        (a + rot(eps, 0.0, -p.u), omega + eps),
        (a, eps),
    ]
}

/// The relative coordinates `(β, Θ, γ, Φ, δ, Ω, ε)` from the seven body angles (the inverse
/// of the angle part of [`andrews_poses`]).
pub fn andrews_coordinates(angles: &[f64]) -> [f64; 7] {
    let a = |i: usize| angles.get(i).copied().unwrap_or(f64::NAN);
    [
        a(0),
        a(1) - a(0),
        a(2),
        a(3) - a(4),
        a(4),
        a(5) - a(6),
        a(6),
    ]
}

/// Andrews' squeezing mechanism at rest at coordinates `q`, derived from the relative-coordinate
/// formulation (its mass matrix, constraints and forces fix every point; only the distance of
/// a grounded body's centre of mass from its pivot enters the dynamics, so those centres are
/// put at the published offsets along the body axes):
///
/// | body | frame origin | points in the body frame |
/// |---|---|---|
/// | 1 crank | O | P = (rr, 0), centre (ra, 0) |
/// | 2 rod | P | E = (−d, 0), centre (−da, 0) |
/// | 3 | B | E = (0, −ss), spring point D = (sd, −sc), centre (sa, sb) |
/// | 4 | Q | E = (0, −e), centre (0, −(e − ea)) |
/// | 5 | A | Q = (zt, 0), centre (ta, tb) |
/// | 6 | H | E = (zf, 0), centre (zf − fa, 0) |
/// | 7 | A | H = (0, −u), centre (ua, ub) |
///
/// Joints: O (ground–1), P (1–2), E (2–3, 2–4, 2–6: the three loops closing at E), B
/// (ground–3), Q (4–5), A (ground–5, ground–7), H (6–7). The spring (c0, l0) joins D to the
/// ground point C; the torque `mom` drives body 1 against the ground.
pub fn andrews(p: &AndrewsParameters, q: &[f64; 7]) -> System {
    let poses = andrews_poses(p, q);
    let com = [
        (p.ra, 0.0),
        (-p.da, 0.0),
        (p.sa, p.sb),
        (0.0, -(p.e - p.ea)),
        (p.ta, p.tb),
        (p.zf - p.fa, 0.0),
        (p.ua, p.ub),
    ];
    let bodies = (0..7)
        .map(|k| {
            Body::at_rest(
                format!("body {}", k + 1),
                p.m[k],
                p.i[k],
                Vector2::new(com[k].0, com[k].1),
                poses[k].0,
                poses[k].1,
            )
        })
        .collect();
    let joint = Joint::revolute;
    let joints = vec![
        joint(
            "O (ground-1)",
            Point::ground(0.0, 0.0),
            Point::on(0, 0.0, 0.0),
        ),
        joint("P (1-2)", Point::on(0, p.rr, 0.0), Point::on(1, 0.0, 0.0)),
        joint("E (2-3)", Point::on(1, -p.d, 0.0), Point::on(2, 0.0, -p.ss)),
        joint(
            "B (ground-3)",
            Point::ground(p.xb, p.yb),
            Point::on(2, 0.0, 0.0),
        ),
        joint("E (2-4)", Point::on(1, -p.d, 0.0), Point::on(3, 0.0, -p.e)),
        joint("Q (4-5)", Point::on(3, 0.0, 0.0), Point::on(4, p.zt, 0.0)),
        joint(
            "A (ground-5)",
            Point::ground(p.xa, p.ya),
            Point::on(4, 0.0, 0.0),
        ),
        joint("E (2-6)", Point::on(1, -p.d, 0.0), Point::on(5, p.zf, 0.0)),
        joint("H (6-7)", Point::on(5, 0.0, 0.0), Point::on(6, 0.0, -p.u)),
        joint(
            "A (ground-7)",
            Point::ground(p.xa, p.ya),
            Point::on(6, 0.0, 0.0),
        ),
    ];
    System {
        name: "andrews".into(),
        bodies,
        joints,
        springs: vec![Spring {
            a: Point::ground(p.xc, p.yc),
            b: Point::on(2, p.sd, -p.sc),
            stiffness: p.c0,
            rest_length: p.l0,
        }],
        torques: vec![Torque {
            body: 0,
            reaction: None,
            torque: p.mom,
        }],
        gravity: Vector2::zeros(),
    }
}

/// A rigid pendulum: one body of mass `mass` whose frame origin is the ground pivot O = (0, 0)
/// and whose centre of mass is at distance `com` along its x axis, rotary inertia `inertia`
/// about that centre, released at rest at angle `angle` (rad from the +x axis) under gravity
/// `g` along −y. Its equation of motion is `θ̈ = −(m g c / I_O) cos θ`, `I_O = I + m c²`.
pub fn pendulum(mass: f64, com: f64, inertia: f64, angle: f64, g: f64) -> System {
    System {
        name: "pendulum".into(),
        bodies: vec![Body::at_rest(
            "pendulum",
            mass,
            inertia,
            Vector2::new(com, 0.0),
            Vector2::zeros(),
            angle,
        )],
        joints: vec![Joint::revolute(
            "O (ground pivot)",
            Point::ground(0.0, 0.0),
            Point::on(0, 0.0, 0.0),
        )],
        springs: Vec::new(),
        torques: Vec::new(),
        gravity: Vector2::new(0.0, -g),
    }
}

/// The N-four-bar chain (IFToMM A02): `N + 1` vertical cranks of length `length` pinned to the
/// ground at `x = k·length` (k = 0..N), their tips joined by `N` couplers of the same length;
/// every bar a uniform rod of mass `mass` (inertia `m L²/12` about its centre). All cranks start
/// at angle `angle` (rad from +x; π/2 is vertical) with angular velocity `rate`, the couplers
/// horizontal and translating with the crank tips. Gravity `g` along −y.
///
/// Body order: cranks `0..=N` (frame origin at the ground pivot, x axis to the tip), then
/// couplers `N+1..=2N` (frame origin at the left crank's tip, x axis to the right).
pub fn four_bar(n: usize, length: f64, mass: f64, angle: f64, rate: f64, g: f64) -> System {
    let inertia = mass * length * length / 12.0;
    let tip = rot(angle, length, 0.0);
    let tip_velocity = rot(angle, 0.0, length) * rate;
    let mut bodies = Vec::with_capacity(2 * n + 1);
    for k in 0..=n {
        let mut b = Body::at_rest(
            format!("crank {k}"),
            mass,
            inertia,
            Vector2::new(0.5 * length, 0.0),
            Vector2::new(k as f64 * length, 0.0),
            angle,
        );
        b.angular_velocity = rate;
        bodies.push(b);
    }
    for k in 0..n {
        let mut b = Body::at_rest(
            format!("coupler {}", k + 1),
            mass,
            inertia,
            Vector2::new(0.5 * length, 0.0),
            Vector2::new(k as f64 * length, 0.0) + tip,
            0.0,
        );
        b.velocity = tip_velocity;
        bodies.push(b);
    }
    let mut joints = Vec::with_capacity(3 * n + 1);
    for k in 0..=n {
        joints.push(Joint::revolute(
            format!("ground-crank {k}"),
            Point::ground(k as f64 * length, 0.0),
            Point::on(k, 0.0, 0.0),
        ));
    }
    for k in 0..n {
        let c = n + 1 + k;
        joints.push(Joint::revolute(
            format!("crank {k}-coupler {}", k + 1),
            Point::on(k, length, 0.0),
            Point::on(c, 0.0, 0.0),
        ));
        joints.push(Joint::revolute(
            format!("coupler {}-crank {}", k + 1, k + 1),
            Point::on(c, length, 0.0),
            Point::on(k + 1, length, 0.0),
        ));
    }
    System {
        name: format!("{n}-four-bar"),
        bodies,
        joints,
        springs: Vec::new(),
        torques: Vec::new(),
        gravity: Vector2::new(0.0, -g),
    }
}
