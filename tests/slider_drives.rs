//! Drives on the general path: ball screws at actuated sliders and moving guides, gears at
//! revolutes of any leg kind. A hand-solved hold against gravity, the reduction to the
//! mechanical accountings for ideal drives, the per-sample power balance, the work–energy
//! balance with losses and rotors, the screw rotor's force against the independent Lagrange
//! formulation, and the drive-set loader's refusals.

mod common;

use common::bundled;
use nalgebra::{Vector2, Vector3};
use pkm_harness::energy::Accounting;
use pkm_harness::scenario::drives as drive_file;
use pkm_harness::trajectory::{Profile, Trajectory};
use pkm_harness::{Data, Mechanism};
use pkm_model::chain::{self, GuideMotion};
use pkm_model::drives::{self, Actuator, Drive, Drives, Regeneration, Split, Transmission};
use pkm_model::mechanism::{Branch, Leg, LegKind, Link, Platform, Slider};
use std::path::Path;

const SERVO: &str = "scenarios/drives/servo.toml";

fn servo(model: &Mechanism) -> Drives {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(SERVO);
    drive_file::load(&p, model).unwrap_or_else(|e| panic!("{e}"))
}

/// Ideal drives of the right kind for every actuator of `model`.
fn ideal(model: &Mechanism, regeneration: Regeneration) -> Drives {
    Drives {
        actuators: drives::actuator_list(model)
            .into_iter()
            .map(|(_, _, j)| Drive::ideal_for(j))
            .collect(),
        regeneration,
        split: Split::MinimumNorm,
    }
}

/// A ball-screw drive with copper loss only (ideal amplifier, no friction, no rotor) and the
/// given screw efficiency.
fn lossy_screw(lead: f64, efficiency: f64, torque_constant: f64, resistance: f64) -> Drive {
    Drive {
        transmission: Transmission::Screw { lead, efficiency },
        torque_constant,
        resistance,
        ..Drive::ideal()
    }
}

/// A bundled general-path scenario's first cell: mechanism, trajectory, guide profiles.
fn first_cell(name: &str) -> (Mechanism, Trajectory, Vec<chain::GuideProfile>) {
    let sc = bundled(name);
    let cell = pkm_harness::sweep::cells(&sc)[0].clone();
    let model = sc.mechanism_at(cell.delta).unwrap();
    let traj = sc.trajectory.with_phi(cell.phi).build().unwrap();
    let profiles = sc.guide_profiles(traj.duration(), cell.delta).unwrap();
    (model, traj, profiles)
}

#[test]
fn ideal_drives_reduce_to_the_mechanical_accountings_on_the_general_path() {
    let pairs = [
        (Regeneration::Supply { efficiency: 1.0 }, Accounting::Net),
        (Regeneration::SharedBus, Accounting::SharedBus),
        (Regeneration::None, Accounting::NoRegeneration),
    ];
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for name in ["3prr", "3rpr", "prrr_2rrr_online"] {
        let (model, traj, profiles) = first_cell(name);
        let mech =
            chain::trajectory_energy(&model, &traj, &profiles, &mut Data::new(&model)).unwrap();
        let scale = mech.energy[Accounting::Absolute.index()];
        assert!(scale > 1.0, "{name}: the path does work ({scale} J)");
        for (regen, acc) in pairs {
            let drv = ideal(&model, regen);
            let e =
                drives::chain_electrical(&model, &traj, &profiles, &mut Data::new(&model), &drv)
                    .unwrap();
            let want = mech.energy[acc.index()];
            let rel = (e.supply - want).abs() / scale;
            worst = worst.max(rel);
            assert!(
                rel < 1e-12,
                "{name} {}: {} vs {want} J",
                acc.name(),
                e.supply
            );
            assert!(
                (e.losses() - e.regeneration_loss).abs() < 1e-12 * scale,
                "{name}: ideal drives lose only dumped regeneration"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 9);
    println!("ideal-set identity: worst |supply − mechanical| / Σ|work| = {worst:e}");
}

#[test]
fn per_sample_supply_is_effort_times_rate_plus_losses() {
    let mut checked = 0;
    for name in ["3prr", "3rpr", "prrr_2rrr_online"] {
        let (model, traj, profiles) = first_cell(name);
        let drv = servo(&model);
        let locked: Vec<bool> = profiles.iter().map(|p| p.is_constant()).collect();
        let mut data = Data::new(&model);
        let (mut efforts, mut rates) = (Vec::new(), Vec::new());
        let n = traj.n_samples();
        for k in 0..50 {
            let s = traj.sample((k * n / 50 + 3).min(n - 1));
            let motions: Vec<GuideMotion> = profiles.iter().map(|p| p.eval(s.time)).collect();
            chain::inverse_dynamics(&model, &mut data, &s.motion, &motions).unwrap();
            drives::chain_operating_points(
                &model,
                &data,
                &drv,
                &motions,
                &locked,
                &mut efforts,
                &mut rates,
            );
            let p = drives::sample_power(&drv, &efforts, &rates);
            assert_eq!(p.actuators.len(), drv.actuators.len());
            let mut sum = 0.0;
            let mut scale = 0.0;
            for ((a, &f), &v) in p.actuators.iter().zip(&efforts).zip(&rates) {
                assert_eq!(a.parts.mechanical, f * v, "{name}: mechanical part is f·v");
                for loss in [
                    a.parts.friction,
                    a.parts.gear,
                    a.parts.copper,
                    a.parts.amplifier,
                ] {
                    assert!(loss >= 0.0, "{name}: a loss is never negative ({loss} W)");
                }
                sum += a.parts.electrical();
                scale += a.parts.electrical().abs();
            }
            let rel = (p.supply + p.regeneration_loss - sum).abs() / scale.max(1e-300);
            assert!(rel < 1e-12, "{name} sample {}: {rel:e}", s.index);
            checked += 1;
        }
    }
    assert_eq!(checked, 150);
}

#[test]
fn supply_minus_losses_is_the_change_of_energy_on_the_general_path() {
    let mut checked = 0;
    for name in ["3prr", "3rpr", "prrr_2rrr_online"] {
        let (model, traj, profiles) = first_cell(name);
        // The servo set with gravity across the plane: the potential energy changes along the
        // path, the screws' rotors are heavy (N²J ≈ 14 kg each) and every loss is present.
        let model = common::with_gravity(&model, 9.81);
        let drv = servo(&model);
        let e = drives::chain_electrical(&model, &traj, &profiles, &mut Data::new(&model), &drv)
            .unwrap();
        let change = (e.kinetic.1 - e.kinetic.0) + (e.potential.1 - e.potential.0);
        let rel = (e.supply - e.losses() - change).abs() / e.supply.abs();
        assert!(
            rel < pkm_harness::agreement::drives::BALANCE_TOL,
            "{name}: {rel:e}"
        );
        let p = &e.parts;
        for loss in [p.friction, p.gear, p.copper, p.amplifier] {
            assert!(loss > 0.0, "{name}: every servo loss is present");
        }
        println!(
            "{name} (g = 9.81 m/s²): supply {} J, losses {} J, ΔKE + ΔPE {change} J, rel. {rel:e}",
            e.supply,
            e.losses()
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}

/// A link of the given length and mass, its centre of mass at mid-length.
fn link(length: f64, mass: f64) -> Link {
    Link {
        length,
        mass,
        com: 0.5 * length,
        inertia: mass * length * length / 12.0,
    }
}

/// A 3PRR holding its platform at the origin against gravity (−y): legs 1 and 2 on vertical
/// rails under the platform joints (−0.2, 0) and (0.2, 0), their links vertical; leg 3 on a
/// horizontal rail through the platform joint (0, −0.1), its link horizontal.
fn hanging_3prr(carriage: f64, rod: f64, platform: f64) -> Mechanism {
    let prr = |base: Vector2<f64>, attach: Vector2<f64>, dir: Vector2<f64>| {
        Leg::new(base, attach, link(0.1, carriage), link(0.4, rod))
            .kind(
                LegKind::Prr,
                Some(Slider {
                    direction: dir,
                    stroke: (0.0, 2.0),
                }),
            )
            .branch(Branch::Negative)
    };
    let up = Vector2::new(0.0, 1.0);
    let legs = vec![
        prr(Vector2::new(-0.2, -1.0), Vector2::new(-0.2, 0.0), up),
        prr(Vector2::new(0.2, -1.0), Vector2::new(0.2, 0.0), up),
        prr(
            Vector2::new(-1.0, -0.1),
            Vector2::new(0.0, -0.1),
            Vector2::new(1.0, 0.0),
        ),
    ];
    let pf = Platform {
        mass: platform,
        inertia: 1e-3,
        com: Vector2::zeros(),
    };
    Mechanism::new("hanging 3PRR", legs, pf, Vector2::new(0.0, -9.81)).unwrap()
}

#[test]
fn a_3prr_holding_its_platform_costs_the_screws_copper_loss_by_hand() {
    let (mc, ml, mp, g) = (1.5, 1.1735, 0.1421, 9.81);
    let model = hanging_3prr(mc, ml, mp);
    let pose = Vector3::zeros();
    let traj = Trajectory::through(&[pose, pose], &[2.0], Profile::Quintic, 0.01).unwrap();
    let mut data = Data::new(&model);
    chain::inverse_dynamics(&model, &mut data, &traj.sample(0).motion, &[]).unwrap();
    // The geometry the hand solution assumes: links 1 and 2 vertical, link 3 horizontal.
    for (i, c) in data.chain.iter().enumerate() {
        let axis = c.pose.bodies[1].axis();
        let along = if i < 2 { axis.y.abs() } else { axis.x.abs() };
        assert!((along - 1.0).abs() < 1e-12, "leg {i}: link axis {axis:?}");
    }
    // By hand. Link 3 is horizontal and pinned at both ends: the platform carries half its
    // weight; legs 1 and 2 share the platform's weight and that half equally (moments about
    // the platform's centre), and each carriage holds its own and its vertical link's weight.
    // Rail 3 is horizontal and nothing pushes along it: f₃ = 0.
    let f12 = (mc + ml) * g + 0.5 * (mp + 0.5 * ml) * g;
    let hand = [f12, f12, 0.0];
    for (k, (&f, h)) in data.tau.iter().zip(hand).enumerate() {
        assert!(
            (f.abs() - h).abs() < 1e-9 * f12,
            "actuator {k}: {f} N vs {h} N"
        );
    }
    // Screw p = 10 mm, η = 0.9, k_t = 0.45 N·m/A, R = 4.8 Ω: at rest the motor torque is
    // f p/(2π η) and the copper loss R (f p/(2π η k_t))² per actuator, for the 2 s hold.
    let (p, eta, kt, r) = (0.01, 0.9, 0.45, 4.8);
    let screw = Drive {
        rotor_inertia: 3.5e-5,
        coulomb_friction: 20.0,
        viscous_friction: 5.0,
        ..lossy_screw(p, eta, kt, r)
    };
    let drv = Drives {
        actuators: vec![screw; 3],
        regeneration: Regeneration::SharedBus,
        split: Split::MinimumNorm,
    };
    let e = drives::chain_electrical(&model, &traj, &[], &mut Data::new(&model), &drv).unwrap();
    let per_w: Vec<f64> = hand
        .iter()
        .map(|f| r * (f * p / (std::f64::consts::TAU * eta * kt)).powi(2))
        .collect();
    let want = 2.0 * per_w.iter().sum::<f64>();
    assert!(
        (e.parts.copper - want).abs() < 1e-9 * want,
        "{} vs {want} J",
        e.parts.copper
    );
    // Nothing moves: no mechanical, friction (Coulomb is zero at rest) or screw power; the
    // ideal amplifier passes the copper loss to the supply.
    assert!((e.supply - want).abs() < 1e-9 * want);
    assert_eq!(
        (e.parts.mechanical, e.parts.friction, e.parts.gear),
        (0.0, 0.0, 0.0)
    );
    assert_eq!(e.actuators[2].parts.copper, 0.0);
    println!(
        "hanging 3PRR: f₁ = f₂ = {f12} N, copper {} W per screw, {} J over 2 s (model {} J)",
        per_w[0], want, e.parts.copper
    );
}

#[test]
fn a_screws_rotor_force_is_that_of_its_mass_on_the_carriage_in_lagrange() {
    // On a 3PRR without gravity the screw's rotor N²J q̈ added by the drives equals N²J kg more
    // on each carriage (it only translates along its rail), in the independent Lagrange
    // formulation.
    let (model, traj, _) = first_cell("3prr");
    let drv = servo(&model);
    let mut heavy = model.clone();
    for (leg, d) in heavy.legs.iter_mut().zip(&drv.actuators) {
        leg.proximal.mass += d.reflected_inertia();
    }
    let mut data = Data::new(&model);
    let (mut efforts, mut rates) = (Vec::new(), Vec::new());
    let n = traj.n_samples();
    let mut rotor: f64 = 0.0;
    for k in 0..40 {
        let s = traj.sample((k * n / 40 + 11).min(n - 1));
        chain::inverse_dynamics(&model, &mut data, &s.motion, &[]).unwrap();
        drives::chain_operating_points(&model, &data, &drv, &[], &[], &mut efforts, &mut rates);
        let sol =
            pkm_harness::lagrange::inverse_dynamics(&heavy, &s.motion, &data.inv_weights).unwrap();
        let scale = sol.tau.iter().map(|t| t.abs()).fold(1e-9, f64::max);
        for (a, (&f, &l)) in efforts.iter().zip(&sol.tau).enumerate() {
            assert!(
                (f - l).abs() < 1e-8 * scale,
                "sample {} actuator {a}: drives {f} N, Lagrange {l} N",
                s.index
            );
        }
        rotor = rotor.max((efforts[0] - data.tau[0]).abs());
    }
    assert!(rotor > 1.0, "the rotors' force matters ({rotor} N)");
}

#[test]
fn the_drive_set_loader_refuses_what_a_machine_cannot_take() {
    let (prr, _, _) = first_cell("3prr");
    let d = servo(&prr);
    assert_eq!(d.actuators.len(), 3);
    for a in &d.actuators {
        assert_eq!(
            a.transmission,
            Transmission::Screw {
                lead: 0.01,
                efficiency: 0.9
            }
        );
        assert_eq!(a.rated_effort, Some(360.0));
    }
    let (online, _, _) = first_cell("prrr_2rrr_online");
    let list = drives::actuator_list(&online);
    assert_eq!(list.last().map(|x| x.1), Some(Actuator::Guide));
    let d = servo(&online);
    assert_eq!(d.actuators.len(), 4, "three gears and the guide's screw");
    assert!(matches!(
        d.actuators[3].transmission,
        Transmission::Screw { .. }
    ));

    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(SERVO)).unwrap();
    let no_screw = text.split("\n[screw]\n").next().unwrap().to_string();
    let elbow = bundled("3rrr").mechanism;
    let mut elbow_legs = elbow.legs.clone();
    elbow_legs[0] = elbow_legs[0].clone().actuated_joints(&[0, 1]);
    let elbow = Mechanism::new("elbow", elbow_legs, elbow.platform.clone(), elbow.gravity).unwrap();
    let cases = [
        (no_screw.clone(), &prr, "screw"),
        (
            text.replace("lead = 0.01", "lead = 0.01\ngear_ratio = 5.0"),
            &prr,
            "screw.gear_ratio",
        ),
        (
            text.replace("lead = 0.01", "lead = -0.01"),
            &prr,
            "screw.lead",
        ),
        (
            text.replace("screw_efficiency = 0.9", "screw_efficiency = 1.2"),
            &prr,
            "screw.screw_efficiency",
        ),
        (no_screw, &online, "screw"),
        (text.clone(), &elbow, "rotor_inertia"),
    ];
    for (body, model, field) in cases {
        let e = drive_file::parse(&body, SERVO, model)
            .expect_err(field)
            .to_string();
        assert!(
            e.contains(SERVO) && e.contains(field) && !e.contains('\n'),
            "{field}: {e}"
        );
    }
    let e = drive_file::parse(&text, SERVO, &elbow)
        .unwrap_err()
        .to_string();
    assert!(e.contains("leg 1 (RRR) joint 2"), "{e}");
}
