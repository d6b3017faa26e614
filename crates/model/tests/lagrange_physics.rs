//! The Lagrange formulation checked by physics on every leg kind and actuated joint: the
//! work–energy theorem along a smooth motion with gravity (moving guides included), a
//! hand-solved static case, and, on RRR machines, agreement with the fast virtual-work path.

mod lagrange_support;

use lagrange_support::{
    end_pose, guide_profile, guided_rrr, machine, motion, work_energy_residual, Rng,
};
use nalgebra::{Vector2, Vector3};
use pkm_model::chain::GuideMotion;
use pkm_model::lagrange;
use pkm_model::mechanism::{Branch, Leg, LegKind, Link, Mechanism, Platform, Slider};
use pkm_model::{dynamics, Data};

/// Steps of the work–energy integration (Simpson's rule, even) over the motion.
const STEPS: usize = 1000;

/// Largest `|∫₀ᵗ P dt − (E(t) − E(0))|` over the motion, relative to the largest `|E(t) −
/// E(0)|`, with `P = Σ τ_i q̇_{a,i} + Σ f_k δ̇_k` the actuators' power and `E` the kinetic
/// energy (from the formulation's own body velocities) plus the potential energy; and that
/// largest energy change (J). `guided`: guide 0 follows [`guide_profile`]; `guide_work`: its
/// power counts.
fn work_energy_gap(model: &Mechanism, guided: bool, guide_work: bool, duration: f64) -> (f64, f64) {
    let profile = guide_profile(duration);
    let w = vec![1.0; model.n_legs()];
    let sample = |t: f64| {
        let m = motion(Vector3::zeros(), end_pose(), duration, t);
        let guides: Vec<GuideMotion> = if guided {
            vec![profile.eval(t)]
        } else {
            vec![]
        };
        let s = lagrange::inverse_dynamics_guided(model, &m, &guides, &w).expect("solvable");
        let mut power = 0.0;
        for (i, leg) in model.legs.iter().enumerate() {
            power += s.tau[i] * s.joint_rates[i][leg.actuated_joint];
        }
        for (k, i) in model.guided_legs().enumerate().filter(|_| guide_work) {
            power += s.guide_force[i] * guides[k].rate;
        }
        let energy = lagrange::kinetic_energy(model, &s.qd)
            + lagrange::potential_energy(model, &s.positions.q);
        (power, energy)
    };
    work_energy_residual(duration, STEPS, sample)
}

/// Every kind, actuated at each of its three joints, with gravity: the actuators' work along a
/// 1 s rest-to-rest motion is the change of kinetic plus potential energy at every instant.
#[test]
fn work_energy_theorem_for_every_kind_and_actuated_joint() {
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for kind in LegKind::ALL {
        for joint in 0..3 {
            let model = machine(kind, Branch::Positive, joint, 9.81);
            let (gap, scale) = work_energy_gap(&model, false, false, 1.0);
            println!("{}: work–energy gap {gap:.3e} of {scale:.3e} J", model.name);
            assert!(
                scale > 0.05,
                "{}: the motion changes the energy",
                model.name
            );
            assert!(gap < 1e-9, "{}: {gap:e}", model.name);
            worst = worst.max(gap);
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
    println!("worst work–energy gap {worst:.3e}");
}

/// A guide moved by δ(t) during the motion (its force does work `f δ̇`), with three and with
/// four (redundant) legs: the work–energy theorem still holds.
#[test]
fn work_energy_theorem_with_a_moving_guide() {
    let mut checked = 0;
    for redundant in [false, true] {
        let model = guided_rrr(9.81, redundant);
        let (gap, scale) = work_energy_gap(&model, true, true, 1.0);
        println!(
            "{} ({} legs), moving guide: gap {gap:.3e} of {scale:.3e} J",
            model.name,
            model.n_legs()
        );
        assert!(scale > 0.05);
        assert!(gap < 1e-9, "{gap:e}");
        // Without the guide's work the balance fails: the moving guide does work.
        let (without, _) = work_energy_gap(&model, true, false, 1.0);
        assert!(without > 1e-3, "the guide's work counts: {without:e}");
        checked += 1;
    }
    assert_eq!(checked, 2);
}

fn link(length: f64, mass: f64, com: f64) -> Link {
    Link {
        length,
        mass,
        com,
        inertia: 0.01,
    }
}

/// A 3PRR in a vertical plane: legs 0 and 1 slide on vertical rails under vertical links to
/// `B̄ = (∓0.2, 0)`, leg 2 on a horizontal rail with a horizontal link to `B̄ = (0, −0.1)`.
fn vertical_3prr(mc: f64, ml: f64, ml2: f64, c2: f64, mp: f64) -> Mechanism {
    let up = Vector2::new(0.0, 1.0);
    let right = Vector2::new(1.0, 0.0);
    let leg = |base: Vector2<f64>, attach, dir, distal| {
        Leg::new(base, attach, link(0.1, mc, 0.02), distal)
            .kind(
                LegKind::Prr,
                Some(Slider {
                    direction: dir,
                    stroke: (-1.0, 1.0),
                }),
            )
            .branch(Branch::Negative)
    };
    let legs = vec![
        leg(
            Vector2::new(-0.2, -0.5),
            Vector2::new(-0.2, 0.0),
            up,
            link(0.3, ml, 0.15),
        ),
        leg(
            Vector2::new(0.2, -0.5),
            Vector2::new(0.2, 0.0),
            up,
            link(0.3, ml, 0.15),
        ),
        leg(
            Vector2::new(-0.6, -0.1),
            Vector2::new(0.0, -0.1),
            right,
            link(0.3, ml2, c2),
        ),
    ];
    let platform = Platform {
        mass: mp,
        inertia: 0.03,
        com: Vector2::zeros(),
    };
    Mechanism::new("vertical 3PRR", legs, platform, Vector2::new(0.0, -9.81)).expect("valid")
}

/// Holding the vertical 3PRR at rest: by virtual work, a platform rise `δy` lifts the platform,
/// legs 0 and 1 entirely and leg 2's link's centre of mass by `c₂/l₂ δy`, while a sideways move
/// or a turn lifts nothing; so `f₀ = f₁ = g (m_P + 2(m_c + m_l) + m_l2 c₂/l₂) / 2` and `f₂ = 0`.
#[test]
fn vertical_3prr_holds_its_platform_with_hand_solved_slider_forces() {
    let (mc, ml, ml2, c2, mp) = (0.7, 0.4, 0.5, 0.1, 2.0);
    let model = vertical_3prr(mc, ml, ml2, c2, mp);
    let s = lagrange::inverse_dynamics(
        &model,
        &pkm_model::Motion::at_rest(Vector3::zeros()),
        &[1.0; 3],
    )
    .expect("solvable");
    let f = 9.81 * (mp + 2.0 * (mc + ml) + ml2 * c2 / 0.3) / 2.0;
    println!("3PRR slider forces {:?}, by hand ({f}, {f}, 0)", s.tau);
    assert!((s.tau[0] - f).abs() < 1e-12 * f, "{:?} vs {f}", s.tau);
    assert!((s.tau[1] - f).abs() < 1e-12 * f, "{:?} vs {f}", s.tau);
    assert!(s.tau[2].abs() < 1e-12 * f, "{:?}", s.tau);
    // The positions are the hand-placed ones: carriages at s = 0.2, 0.2 and 0.3 m.
    for (i, s_hand) in [0.2, 0.2, 0.3].into_iter().enumerate() {
        assert!(
            (s.positions.joints[i][0] - s_hand).abs() < 1e-12,
            "{:?}",
            s.positions.joints
        );
    }
}

/// The fast virtual-work path and the multiplier formulation agree on RRR machines, in both
/// working modes, with and without gravity, and with a held guide and a redundant leg under
/// unequal weights (torques and guide force).
#[test]
fn rrr_machines_agree_with_the_fast_path() {
    let mut rng = Rng(2024);
    let mut models = Vec::new();
    for g in [0.0, 9.81] {
        models.push(machine(LegKind::Rrr, Branch::Positive, 0, g));
        models.push(machine(LegKind::Rrr, Branch::Negative, 0, g));
        models.push(guided_rrr(g, true));
    }
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for model in &models {
        let mut data = Data::new(model);
        if model.n_legs() == 4 {
            dynamics::set_weights(&mut data, &[1.0, 2.0, 0.5, 4.0]).expect("weights");
        }
        for _ in 0..50 {
            let m = rng.motion();
            dynamics::inverse_dynamics(model, &mut data, &m).expect("fast path");
            let s = lagrange::inverse_dynamics(model, &m, &data.inv_weights).expect("Lagrange");
            let scale = data.tau.iter().fold(0.0_f64, |a, t| a.max(t.abs()));
            for (a, b) in data
                .tau
                .iter()
                .zip(&s.tau)
                .chain(data.guide_force.iter().zip(&s.guide_force))
            {
                let e = (a - b).abs() / scale;
                assert!(e < 1e-9, "{}: {a} vs {b}", model.name);
                worst = worst.max(e);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 300);
    assert!(models[2].n_guides() == 1);
    println!(
        "RRR fast path vs Lagrange: worst relative difference {worst:.3e} over {checked} samples"
    );
}
