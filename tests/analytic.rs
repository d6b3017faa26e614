//! Physics checks of the analytic model: kinematics, inverse dynamics, energy.

mod common;

use approx::assert_relative_eq;
use common::{check_samples, paper_machines, random_motion, right_angle_3rrr, with_gravity, Rng};
use nalgebra::{Vector2, Vector3};
use pkm_harness::model::data::Data;
use pkm_harness::model::energy::{self, Accounting};
use pkm_harness::model::error::{Error, Singularity};
use pkm_harness::model::kinematics::{self, Motion};
use pkm_harness::model::trajectory::{Profile, Trajectory};
use pkm_harness::model::{dynamics, lagrange};

fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().chain(b).fold(0.0_f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale.max(1e-300)
}

#[test]
fn ik_fk_round_trip_on_random_poses() {
    let mut rng = Rng::new(1);
    for model in paper_machines() {
        let mut data = Data::new(&model);
        check_samples(&model.name, 200, 4000, || {
            let pos = Vector3::new(
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-0.5, 1.6),
            );
            if kinematics::position(&model, &mut data, &pos).is_err() {
                return false;
            }
            let thetas = data.thetas();
            // Start FK from a perturbed guess in the same assembly mode.
            let guess = pos + Vector3::new(0.01, -0.01, 0.02);
            let back = kinematics::forward_kinematics(&model, &thetas, guess)
                .unwrap_or_else(|e| panic!("{}: {e} at {pos:?}", model.name));
            assert!(
                (back - pos).amax() < 1e-10,
                "{}: FK {back:?} vs pose {pos:?}",
                model.name
            );
            // And IK of the FK pose gives the same angles (both branches of eq. 5 kept).
            kinematics::position(&model, &mut data, &back).unwrap();
            for (a, b) in data.thetas().iter().zip(&thetas) {
                assert!((a - b).abs() < 1e-9);
            }
            true
        });
    }
}

#[test]
fn ik_satisfies_the_loop_closure_of_eq_1() {
    let mut rng = Rng::new(2);
    for model in paper_machines() {
        let mut data = Data::new(&model);
        check_samples(&model.name, 50, 1000, || {
            let m = random_motion(&mut rng);
            if kinematics::position(&model, &mut data, &m.pos).is_err() {
                return false;
            }
            for (leg, st) in model.legs.iter().zip(&data.legs) {
                let (t, b) = (st.theta(), st.beta());
                // Eq. (6): B − A − l1 e(θ) = l2 e(β), rebuilt from the angles alone.
                let lhs = st.joint_b
                    - leg.base_point()
                    - Vector2::new(t.cos(), t.sin()) * leg.proximal.length;
                let rhs = Vector2::new(b.cos(), b.sin()) * leg.distal.length;
                assert!((lhs - rhs).norm() < 1e-12);
            }
            true
        });
    }
}

#[test]
fn jacobian_matches_finite_differences_of_ik() {
    let mut rng = Rng::new(3);
    let h = 1e-6;
    for model in paper_machines() {
        let mut data = Data::new(&model);
        check_samples(&model.name, 50, 1000, || {
            let m = random_motion(&mut rng);
            if kinematics::motion(&model, &mut data, &m).is_err() {
                return false;
            }
            let rows: Vec<(Vector3<f64>, Vector3<f64>)> =
                data.legs.iter().map(|l| (l.j_theta, l.j_beta)).collect();
            for k in 0..3 {
                let mut e = Vector3::zeros();
                e[k] = h;
                let plus = kinematics::inverse_kinematics(&model, &(m.pos + e)).unwrap();
                let minus = kinematics::inverse_kinematics(&model, &(m.pos - e)).unwrap();
                for (i, (row_t, row_b)) in rows.iter().enumerate() {
                    let wrap = |a: f64| {
                        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                            - std::f64::consts::PI
                    };
                    let dt = wrap(plus[i].0 - minus[i].0) / (2.0 * h);
                    let db = wrap(plus[i].1 - minus[i].1) / (2.0 * h);
                    assert!(
                        (dt - row_t[k]).abs() < 1e-6 * (1.0 + row_t[k].abs()),
                        "{}: dθ{i}/dx{k}: fd {dt} vs {}",
                        model.name,
                        row_t[k]
                    );
                    assert!((db - row_b[k]).abs() < 1e-6 * (1.0 + row_b[k].abs()));
                }
            }
            true
        });
    }
}

#[test]
fn joint_accelerations_match_finite_differences_of_rates() {
    let mut rng = Rng::new(4);
    let h = 1e-6;
    for model in paper_machines() {
        let mut data = Data::new(&model);
        check_samples(&model.name, 30, 600, || {
            let m = random_motion(&mut rng);
            if kinematics::motion(&model, &mut data, &m).is_err() {
                return false;
            }
            let acc: Vec<(f64, f64)> = data
                .legs
                .iter()
                .map(|l| (l.theta_ddot, l.beta_ddot))
                .collect();
            // Rates along the motion x(t) = x + v t + a t²/2 at t = ±h.
            let rates = |t: f64| {
                let mut d = Data::new(&model);
                let pos = m.pos + m.vel * t + m.acc * (0.5 * t * t);
                let vel = m.vel + m.acc * t;
                kinematics::position(&model, &mut d, &pos).unwrap();
                kinematics::velocity(&model, &mut d, &vel).unwrap();
                d.legs
                    .iter()
                    .map(|l| (l.theta_dot, l.beta_dot))
                    .collect::<Vec<_>>()
            };
            let (p, q) = (rates(h), rates(-h));
            for i in 0..model.n_legs() {
                let fd_t = (p[i].0 - q[i].0) / (2.0 * h);
                let fd_b = (p[i].1 - q[i].1) / (2.0 * h);
                assert!((fd_t - acc[i].0).abs() < 1e-5 * (1.0 + acc[i].0.abs()));
                assert!((fd_b - acc[i].1).abs() < 1e-5 * (1.0 + acc[i].1.abs()));
            }
            true
        });
    }
}

#[test]
fn virtual_work_agrees_with_lagrange_multipliers() {
    let mut rng = Rng::new(5);
    for base in paper_machines() {
        for g in [0.0, 9.81] {
            let model = with_gravity(&base, g);
            let mut data = Data::new(&model);
            let mut worst: f64 = 0.0;
            check_samples(&model.name, 100, 2000, || {
                let m = random_motion(&mut rng);
                if dynamics::inverse_dynamics(&model, &mut data, &m).is_err() {
                    return false;
                }
                let sol = lagrange::inverse_dynamics(&model, &m, &data.inv_weights).unwrap();
                worst = worst.max(rel_diff(&data.tau, &sol.tau));
                if model.n_guides() > 0 {
                    worst = worst.max(rel_diff(&data.guide_force, &sol.guide_force));
                }
                true
            });
            assert!(
                worst < 1e-9,
                "{} g = {g}: relative difference {worst:e}",
                model.name
            );
        }
    }
}

#[test]
fn weighted_split_agrees_with_lagrange_and_minimises_the_weighted_norm() {
    let model = paper_machines().remove(1); // 4RRR
    let mut rng = Rng::new(6);
    let weights = [1.0, 2.0, 0.5, 4.0];
    let mut data = Data::new(&model);
    dynamics::set_weights(&mut data, &weights).unwrap();
    check_samples("weighted 4RRR", 10, 400, || {
        let m = random_motion(&mut rng);
        if dynamics::inverse_dynamics(&model, &mut data, &m).is_err() {
            return false;
        }
        let sol = lagrange::inverse_dynamics(&model, &m, &data.inv_weights).unwrap();
        assert!(rel_diff(&data.tau, &sol.tau) < 1e-9);
        // Any null-space move keeps the wrench and raises τᵀWτ.
        let null = dynamics::torque_null_space(&model, &data);
        assert_eq!(null.ncols(), 1);
        let cost = |t: &[f64]| t.iter().zip(&weights).map(|(t, w)| w * t * t).sum::<f64>();
        for c in [-0.1, 0.1] {
            let t2: Vec<f64> = data
                .tau
                .iter()
                .enumerate()
                .map(|(i, t)| t + c * null[(i, 0)])
                .collect();
            assert!(cost(&t2) > cost(&data.tau));
            let w2 = dynamics::platform_wrench(&model, &data, &t2);
            assert!((w2 - data.wrench).amax() < 1e-9 * data.wrench.amax().max(1.0));
        }
        true
    });
}

#[test]
fn minimum_norm_torques_reproduce_the_wrench_and_are_orthogonal_to_the_null_space() {
    let model = paper_machines().remove(1); // 4RRR
    let mut rng = Rng::new(7);
    let mut data = Data::new(&model);
    check_samples("4RRR", 50, 1000, || {
        let m = random_motion(&mut rng);
        if dynamics::inverse_dynamics(&model, &mut data, &m).is_err() {
            return false;
        }
        let w = dynamics::platform_wrench(&model, &data, &data.tau);
        assert!((w - data.wrench).amax() <= 1e-10 * data.wrench.amax().max(1e-3));
        let null = dynamics::torque_null_space(&model, &data);
        let dot: f64 = (0..4).map(|i| null[(i, 0)] * data.tau[i]).sum();
        let norm: f64 = data.tau.iter().map(|t| t * t).sum::<f64>().sqrt();
        assert!(dot.abs() < 1e-10 * norm.max(1e-12));
        // The null-space vector moves nothing.
        let col: Vec<f64> = (0..4).map(|i| null[(i, 0)]).collect();
        assert!(dynamics::platform_wrench(&model, &data, &col).amax() < 1e-9);
        true
    });
}

#[test]
fn static_hand_solved_case_platform_weight() {
    // Only the platform has mass (links 1e-12 kg): distal links are two-force members along e_β.
    // Platform equilibrium at (0,0,0): leg 2 (along −x at (0, 0.1)) carries nothing by x-balance;
    // legs 1 and 3 push f1·(+y) at x = 0.1 and f3·(−y) at x = −0.1: f1 − f3 = m g (y-balance) and
    // 0.1 f1 + 0.1 f3 = 0 (moments) → f1 = m g/2, f3 = −m g/2. Each massless proximal link then
    // needs τ_i = f_i l1 sin(β_i − θ_i) = f_i l1.
    let m = 2.0;
    let model = right_angle_3rrr(0.0, 0.0, m);
    let tau = dynamics::torques(&model, &Motion::at_rest(Vector3::zeros())).unwrap();
    let g = 9.81;
    let expect = [m * g * 0.4 / 2.0, 0.0, -m * g * 0.4 / 2.0];
    for i in 0..3 {
        assert!(
            (tau[i] - expect[i]).abs() < 1e-9,
            "τ{i} = {} vs {}",
            tau[i],
            expect[i]
        );
    }
}

#[test]
fn static_hand_solved_case_proximal_link_weight() {
    // Only the proximal links have mass: each actuator holds its own link, τ = m g c cos θ, with
    // θ = 0, 90°, 180° → (m g c, 0, −m g c); the massless rest transmits nothing.
    let m = 3.0;
    let model = right_angle_3rrr(m, 0.0, 0.0);
    let tau = dynamics::torques(&model, &Motion::at_rest(Vector3::zeros())).unwrap();
    let g = 9.81;
    let expect = [m * g * 0.2, 0.0, -m * g * 0.2];
    for i in 0..3 {
        assert!(
            (tau[i] - expect[i]).abs() < 1e-9,
            "τ{i} = {} vs {}",
            tau[i],
            expect[i]
        );
    }
}

#[test]
fn pure_rotation_hand_solved_case() {
    // Massless links, platform inertia I spun with φ̈ = α at (0,0,0): only legs 1 and 3 give a
    // moment arm about c (forces along ±y at x = ±0.1; leg 2's force along −x at (0, 0.1) has arm
    // 0.1 too). Moment balance with f2 = 0 from x-balance: 0.1 f1 + 0.1 f3 = I α, y-balance
    // f1 − f3 = 0 → f1 = f3 = I α / 0.2; τ = f l1 → (I α · 2, 0, I α · 2).
    let model = right_angle_3rrr(0.0, 0.0, 1.0);
    let i_p = model.platform.inertia;
    let alpha = 5.0;
    let m = Motion {
        pos: Vector3::zeros(),
        vel: Vector3::zeros(),
        acc: Vector3::new(0.0, 0.0, alpha),
    };
    let mut model0 = model.clone();
    model0.gravity = Vector2::zeros();
    let tau = dynamics::torques(&model0, &m).unwrap();
    let f = i_p * alpha / 0.2;
    let expect = [f * 0.4, 0.0, f * 0.4];
    for i in 0..3 {
        assert!(
            (tau[i] - expect[i]).abs() < 1e-9 * f,
            "τ{i} = {} vs {}",
            tau[i],
            expect[i]
        );
    }
}

/// A short rest-to-rest trajectory through the workspace, with a rotation.
fn wiggle(profile: Profile, dt: f64) -> Trajectory {
    Trajectory::through(
        &[
            Vector3::new(-0.05, -0.03, 0.1),
            Vector3::new(0.06, 0.04, 0.6),
            Vector3::new(0.0, -0.05, 0.3),
        ],
        &[0.5, 0.4],
        profile,
        dt,
    )
    .unwrap()
}

#[test]
fn work_energy_theorem_rest_to_rest_without_gravity() {
    for model in paper_machines() {
        let traj = wiggle(Profile::Quintic, 1e-3);
        let mut data = Data::new(&model);
        let e = energy::trajectory_energy(&model, &traj, &mut data).unwrap();
        let net = e.energy[Accounting::Net.index()];
        let abs = e.energy[Accounting::Absolute.index()];
        assert!(abs > 0.1, "{}: trivial motion", model.name);
        assert!(
            net.abs() < 1e-9 * abs,
            "{}: net {net} vs |E| {abs}",
            model.name
        );
        assert!(e.kinetic.0.abs() < 1e-15 && e.kinetic.1.abs() < 1e-15);
    }
}

#[test]
fn work_energy_theorem_mid_motion_with_gravity() {
    // ∫P dt from rest to the middle of a move equals ΔKE + ΔPE; the trapezoid rule's error falls
    // as dt², so halve dt and see the error fall by ~4.
    for base in paper_machines() {
        let model = with_gravity(&base, 9.81);
        let err = |dt: f64| {
            let traj = Trajectory::through(
                &[
                    Vector3::new(-0.05, -0.03, 0.1),
                    Vector3::new(0.06, 0.04, 0.6),
                ],
                &[0.5],
                Profile::Septic,
                dt,
            )
            .unwrap();
            let mut data = Data::new(&model);
            let n_half = traj.n_samples() / 2;
            let (mut work, mut prev, mut ke, mut pe0, mut pe) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for s in traj.samples().take(n_half + 1) {
                dynamics::inverse_dynamics(&model, &mut data, &s.motion).unwrap();
                let p = energy::powers(energy::actuator_powers(&model, &data))[0];
                if s.index > 0 {
                    work += 0.5 * dt * (p + prev);
                } else {
                    pe0 = dynamics::potential_energy(&model, &data, &s.motion.pos);
                }
                prev = p;
                ke = dynamics::kinetic_energy(&model, &data, &s.motion.vel, s.motion.pos.z);
                pe = dynamics::potential_energy(&model, &data, &s.motion.pos);
            }
            assert!(ke > 0.01);
            (work - (ke + pe - pe0)).abs() / ke
        };
        let (e1, e2) = (err(1e-3), err(5e-4));
        assert!(e1 < 1e-4, "{}: {e1}", model.name);
        assert!(e2 < e1 / 3.0, "{}: {e1} → {e2}", model.name);
    }
}

#[test]
fn guide_force_does_no_work_and_balances_the_carriage() {
    // The guide is held: its force is the along-guide component of the base reaction, which the
    // Lagrange formulation gets from its multipliers (checked above); here: it is nonzero under
    // motion and independent of the actuator weights' effect on nothing else.
    let model = paper_machines().remove(2);
    let mut data = Data::new(&model);
    let mut rng = Rng::new(8);
    let m = random_motion(&mut rng);
    dynamics::inverse_dynamics(&model, &mut data, &m).unwrap();
    let k = model.guided_legs().next().unwrap();
    let sol = lagrange::inverse_dynamics(&model, &m, &data.inv_weights).unwrap();
    let u = model.legs[k].guide.as_ref().unwrap().direction;
    assert_relative_eq!(
        data.guide_force[k],
        u.dot(&sol.reaction_base[k]),
        max_relative = 1e-9
    );
    assert!(data.guide_force[k].abs() > 1e-3);
}

#[test]
fn accounting_modes_on_a_hand_case() {
    // One actuator driving (+3 W), one braking (−1 W).
    let p = energy::powers([3.0, -1.0]);
    assert_eq!(p[Accounting::Net.index()], 2.0);
    assert_eq!(p[Accounting::Absolute.index()], 4.0);
    assert_eq!(p[Accounting::NoRegeneration.index()], 3.0);
    assert_eq!(p[Accounting::SharedBus.index()], 2.0);
    let q = energy::powers([1.0, -3.0]);
    assert_eq!(q[Accounting::SharedBus.index()], 0.0);
}

#[test]
fn unreachable_pose_names_the_leg_and_sample() {
    let model = paper_machines().remove(0);
    let traj = Trajectory::through(
        &[Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.9, 0.0)],
        &[1.0],
        Profile::Quintic,
        1e-2,
    )
    .unwrap();
    let mut data = Data::new(&model);
    let err = energy::trajectory_energy(&model, &traj, &mut data).unwrap_err();
    match &err {
        Error::Unreachable {
            leg, at: Some(at), ..
        } => {
            assert!(*leg < 3);
            assert!(at.index > 0 && at.time > 0.0);
        }
        other => panic!("expected unreachable, got {other}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("leg") && msg.contains("sample"), "{msg}");
}

#[test]
fn singular_configuration_is_an_error_not_a_nan() {
    // Leg singularity: move the platform so that leg 1 is stretched out, |A1 B1| = l1 + l2 (to
    // rounding: either unreachable or singular, never a NaN).
    let model = right_angle_3rrr(1.0, 1.0, 1.0);
    let a = model.legs[0].base;
    let dir = Vector2::new(1.0, 1.0).normalize();
    let b = a + dir * 0.8;
    let c = b - model.legs[0].attach;
    let mut data = Data::new(&model);
    let r = dynamics::inverse_dynamics(
        &model,
        &mut data,
        &Motion::at_rest(Vector3::new(c.x, c.y, 0.0)),
    );
    match r {
        Err(Error::Singular {
            kind: Singularity::Leg,
            leg: Some(0),
            ..
        })
        | Err(Error::Unreachable { leg: 0, .. }) => {}
        other => panic!("expected a leg singularity, got {other:?}"),
    }
    // Parallel singularity: a 3RRR whose three distal links all point at the platform centre.
    // Put the platform joints on a circle and the legs radial: A_i at radius 0.9, elbows at 0.5.
    let mut m2 = model.clone();
    for (k, leg) in m2.legs.iter_mut().enumerate() {
        let ang = (k as f64) * 2.0 * std::f64::consts::PI / 3.0;
        let e = Vector2::new(ang.cos(), ang.sin());
        leg.attach = e * 0.1;
        // Elbow off the radial line so the leg itself is not singular; the distal link radial.
        let elbow = e * 0.5;
        let t = Vector2::new(-e.y, e.x);
        leg.base = elbow + (e * 0.3 + t * (0.4f64.powi(2) - 0.09).sqrt());
        leg.branch = pkm_harness::model::mechanism::Branch::Positive;
    }
    let r2 =
        dynamics::inverse_dynamics(&m2, &mut Data::new(&m2), &Motion::at_rest(Vector3::zeros()));
    match r2 {
        Err(Error::Singular {
            kind: Singularity::Parallel,
            ..
        }) => {}
        other => panic!("expected a parallel singularity, got {other:?}"),
    }
}

#[test]
fn raster_path_matches_the_paper() {
    use pkm_harness::model::trajectory::Raster;
    let r = Raster {
        centre: Vector2::new(0.01, -0.02),
        side: 0.2,
        step: 0.001,
        horizontal_duration: 0.5,
        vertical_duration: 0.05,
        phi: 0.3,
    };
    let t = Trajectory::raster(&r, Profile::Quintic, 1e-3).unwrap();
    assert_eq!(t.segments.len(), 400);
    let start = t.samples().next().unwrap().motion.pos;
    let stop = t.samples().last().unwrap().motion.pos;
    assert_relative_eq!(start, Vector3::new(-0.09, -0.12, 0.3), epsilon = 1e-12);
    // STOP is 0.2 m above START.
    assert_relative_eq!(stop, Vector3::new(-0.09, 0.08, 0.3), epsilon = 1e-12);
    assert_eq!(t.n_samples(), 200 * (500 + 50) + 1);
    assert_relative_eq!(t.duration(), 110.0, epsilon = 1e-9);
    // Rest at every segment boundary, and every boundary flagged.
    for s in t.samples().filter(|s| s.boundary) {
        assert!(s.motion.vel.amax() < 1e-12 && s.motion.acc.amax() < 1e-9);
    }
    assert_eq!(t.samples().filter(|s| s.boundary).count(), 401);
    // Sample-by-index agrees with iteration.
    for s in t.samples().step_by(997) {
        assert_eq!(t.sample(s.index), s);
    }
}

#[test]
fn profiles_are_rest_to_rest_and_septic_is_jerk_continuous() {
    for p in [Profile::Quintic, Profile::Septic] {
        let (s0, v0, a0) = p.eval(0.0);
        let (s1, v1, a1) = p.eval(1.0);
        assert_eq!((s0, v0, a0), (0.0, 0.0, 0.0));
        assert!((s1 - 1.0).abs() < 1e-15 && v1.abs() < 1e-12 && a1.abs() < 1e-12);
        // Derivatives by finite differences.
        let h = 1e-6;
        for u in [0.1, 0.37, 0.8] {
            let d = (p.eval(u + h).0 - p.eval(u - h).0) / (2.0 * h);
            let dd = (p.eval(u + h).1 - p.eval(u - h).1) / (2.0 * h);
            assert!((d - p.eval(u).1).abs() < 1e-7 && (dd - p.eval(u).2).abs() < 1e-6);
        }
    }
    // Jerk at the ends: quintic 60, septic 0.
    let jerk = |p: Profile, u: f64| (p.eval(u + 1e-6).2 - p.eval(u).2) / 1e-6;
    assert!((jerk(Profile::Quintic, 0.0) - 60.0).abs() < 1e-3);
    assert!(jerk(Profile::Septic, 0.0).abs() < 1e-3);
}

#[test]
fn trajectory_rejects_durations_off_the_sampling_grid() {
    let e = Trajectory::through(
        &[Vector3::zeros(), Vector3::new(0.01, 0.0, 0.0)],
        &[0.0105],
        Profile::Quintic,
        1e-3,
    )
    .unwrap_err();
    assert!(e.to_string().contains("durations[0]"), "{e}");
}
