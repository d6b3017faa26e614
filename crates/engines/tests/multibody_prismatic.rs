//! Prismatic joints and position motors of the generic multibody description, checked against
//! hand-solved mechanics: a free slider on an inclined rail follows the discrete solution of
//! symplectic Euler under constant acceleration, and a position motor holding a mass on a rail
//! measures the weight's component along the rail.

use nalgebra::Vector2;
use pkm_engines::multibody::{self, simulate, Body, Joint, Motor, Point, Settings, System};

const G: f64 = 9.81;
const MASS: f64 = 2.0;

/// One body (centre of mass at its frame origin) on a prismatic joint from the ground origin
/// along `axis`, under gravity `(0, −G)`.
fn slider(axis: Vector2<f64>, motor: Option<Motor>) -> System {
    let mut joint = Joint::prismatic(
        "rail",
        Point::ground(0.0, 0.0),
        Point::on(0, 0.0, 0.0),
        axis,
    );
    if let Some(m) = motor {
        joint = joint.with_motor(m);
    }
    System {
        name: "slider".into(),
        bodies: vec![Body::at_rest(
            "block",
            MASS,
            0.05,
            Vector2::zeros(),
            Vector2::zeros(),
            0.0,
        )],
        joints: vec![joint],
        springs: Vec::new(),
        torques: Vec::new(),
        gravity: Vector2::new(0.0, -G),
    }
}

/// Released at rest on a rail inclined by α, the block accelerates at `a = g sin α` along it.
/// Rapier's symplectic Euler (`v_{n+1} = v_n + a dt`, `s_{n+1} = s_n + v_{n+1} dt`) from rest
/// gives `s_n = a dt² n(n+1)/2 = ½ a t² + ½ a dt t`: first order in dt. Started half a step
/// early (`v = −a dt/2`, [`Settings::half_step_start`]) it gives `s_n = a dt² n²/2 = ½ a t²`
/// exactly. Both are checked to round-off, the block never leaves the rail or turns.
#[test]
fn free_slider_on_an_incline_follows_symplectic_euler() {
    let alpha = 30f64.to_radians();
    let axis = Vector2::new(alpha.cos(), -alpha.sin());
    let a = G * alpha.sin();
    let dt = 1e-3;
    let duration = 0.5;
    let mut checked = 0;
    for half_step_start in [false, true] {
        let settings = Settings {
            half_step_start,
            ..Settings::with(dt, 4)
        };
        let motion = simulate(&slider(axis, None), &settings, duration, 1).expect("run");
        assert_eq!(motion.steps, 500);
        assert!(
            motion.max_gap < 1e-12,
            "off the rail by {:e} m",
            motion.max_gap
        );
        for s in &motion.samples {
            let t = s.time;
            let along = s.positions[0].dot(&axis);
            let across = s.positions[0].dot(&Vector2::new(axis.y, -axis.x));
            let expected = if half_step_start {
                0.5 * a * t * t
            } else {
                0.5 * a * t * t + 0.5 * a * dt * t
            };
            assert!(
                (along - expected).abs() <= 1e-12 * (1.0 + expected),
                "half step {half_step_start}, t = {t}: s = {along} m, expected {expected} m"
            );
            assert!(across.abs() < 1e-12, "t = {t}: {across} m across the rail");
            assert!(
                s.angles[0].abs() < 1e-12,
                "t = {t}: turned {} rad",
                s.angles[0]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * 501);
    // The first-order start error is what the half-step start removes: ½ a dt T at T.
    let last = |half_step_start| {
        let settings = Settings {
            half_step_start,
            ..Settings::with(dt, 4)
        };
        let m = simulate(&slider(axis, None), &settings, duration, 100).expect("run");
        m.last().expect("samples").positions[0].dot(&axis)
    };
    let offset = last(false) - last(true);
    let predicted = 0.5 * a * dt * duration;
    assert!(
        (offset - predicted).abs() < 1e-12,
        "start offset {offset:e} m vs ½ a dt T = {predicted:e} m"
    );
}

/// A hard position motor holding the block still on a rail inclined by α must push along the
/// rail with the weight's component `m g sin α` (the rail's normal reaction takes
/// `m g cos α`): the motor's impulse over a step, divided by the step, measures it. The block
/// stays at the target within the spring's static deflection `m g sin α / k`.
#[test]
fn position_motor_holds_the_weight_along_the_rail() {
    let dt = 1e-3;
    let stiffness = 1e12;
    let settings = Settings::with(dt, 4);
    let mut checked = 0;
    for deg in [90.0f64, 60.0, 30.0] {
        let alpha = deg.to_radians();
        // Pointing up the rail: the motor pushes the block uphill, a positive effort.
        let axis = Vector2::new(alpha.cos(), alpha.sin());
        let system = slider(axis, Some(Motor::position(0.0, stiffness)));
        multibody::check(&system).expect("valid system");
        let mut m = multibody::model(&system, &settings, dt, &[], &[]);
        let weight = MASS * G * alpha.sin();
        for k in 1..=200 {
            m.world.step();
            let force = m
                .motor_effort(&system, 0, dt)
                .expect("the rail has a motor");
            let s = m.pose(0).0.dot(&axis);
            // The first steps settle the implicit spring; after them the force is static.
            if k > 20 {
                assert!(
                    (force - weight).abs() <= 1e-6 * weight,
                    "α = {deg}°, step {k}: motor force {force} N vs m g sin α = {weight} N"
                );
                checked += 1;
            }
            assert!(
                s.abs() <= 10.0 * weight / stiffness + 1e-12,
                "α = {deg}°, step {k}: {s:e} m off the target"
            );
        }
        assert_eq!(m.motor_effort(&system, 1, dt), None, "no joint 1");
    }
    assert_eq!(checked, 3 * 180);
}

/// A prismatic joint without a direction, or a motor without a finite target, is refused
/// naming the joint.
#[test]
fn bad_prismatic_joints_are_refused() {
    let cases = [
        (slider(Vector2::zeros(), None), "rail"),
        (
            slider(Vector2::new(1.0, 0.0), Some(Motor::position(f64::NAN, 1.0))),
            "motor",
        ),
        (
            slider(Vector2::new(1.0, 0.0), Some(Motor::position(0.0, -1.0))),
            "motor",
        ),
    ];
    for (system, needle) in &cases {
        let err = simulate(system, &Settings::default(), 0.01, 1)
            .expect_err("refused")
            .to_string();
        assert!(err.contains(needle), "{err}");
    }
}
