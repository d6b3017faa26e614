//! Legs with several actuated joints, checked by physics: the general path against the
//! independent Lagrange formulation (every effort slot, with and without gravity), the
//! work–energy theorem along a rest-to-rest move, the minimum-norm property of the redundant
//! split (orthogonal to the null space of the actuation map, weighted too), and the
//! mechanism's refusals of impossible actuator sets.

mod lagrange_support;

use lagrange_support::{end_pose, leg, machine, motion, work_energy_residual, Rng};
use nalgebra::{DMatrix, DVector, Vector2, Vector3};
use pkm_model::chain;
use pkm_model::error::Error;
use pkm_model::lagrange;
use pkm_model::mechanism::{Branch, LegKind, Mechanism, Platform};
use pkm_model::{dynamics, energy, Data};

/// A 3RRR (the test machine of `lagrange_support`) whose leg 0 also actuates its elbow: four
/// actuators on a 3-DOF platform, redundant.
fn elbow_3rrr(g: f64) -> Mechanism {
    let mut m = machine(LegKind::Rrr, Branch::Positive, 0, g);
    m.legs[0] = m.legs[0].clone().actuated_joints(&[0, 1]);
    Mechanism::new("3RRR, leg 1 elbow actuated", m.legs, m.platform, m.gravity).expect("valid")
}

/// A machine of one kind whose leg 0 actuates joints 0 and 2 and the others joint 0: four
/// actuators (for PRR, RPR, RRP one of leg 0's is a slider or the platform revolute).
fn two_in_leg_0(kind: LegKind, g: f64) -> Mechanism {
    let mut m = machine(kind, Branch::Positive, 0, g);
    m.legs[0] = m.legs[0].clone().actuated_joints(&[2, 0]);
    let name = format!("3{}, leg 1 at joints 1 and 3", kind.name());
    Mechanism::new(name, m.legs, m.platform, m.gravity).expect("valid")
}

/// Two RRR legs: leg 0 actuated at its base and elbow, leg 1 at its base: three actuators on
/// a 3-DOF platform, not redundant.
fn two_leg(g: f64) -> Mechanism {
    let legs = vec![
        leg(LegKind::Rrr, 0, Branch::Positive, 0).actuated_joints(&[0, 1]),
        leg(LegKind::Rrr, 1, Branch::Positive, 0),
    ];
    let platform = Platform {
        mass: 1.5,
        inertia: 0.02,
        com: Vector2::new(0.01, -0.02),
    };
    Mechanism::new("2 legs, 3 actuators", legs, platform, Vector2::new(0.0, -g)).expect("valid")
}

/// Every test machine with a leg of several actuators.
fn machines(g: f64) -> Vec<Mechanism> {
    let mut out = vec![elbow_3rrr(g), two_leg(g)];
    out.extend(LegKind::ALL.into_iter().map(|k| two_in_leg_0(k, g)));
    out
}

#[test]
fn effort_slots_follow_the_legs_in_leg_then_joint_order() {
    let m = elbow_3rrr(0.0);
    let slots: Vec<_> = m.actuators().collect();
    assert_eq!(slots, vec![(0, 0, 0), (1, 1, 0), (2, 2, 0), (3, 0, 1)]);
    assert_eq!((m.n_actuators(), m.n_effort_slots()), (4, 4));
    assert!(!m.is_base_actuated_rrr());
    let d = Data::new(&m);
    assert_eq!(
        (d.tau.len(), d.inv_weights.len(), d.guide_force.len()),
        (4, 4, 3)
    );
    let m2 = two_in_leg_0(LegKind::Rpr, 0.0);
    assert_eq!(m2.legs[0].actuated_joint, 0);
    assert_eq!(m2.legs[0].extra_actuated, vec![2]);
    // A leg with one actuator keeps the paper's layout: slot i is leg i.
    let one = machine(LegKind::Rrr, Branch::Positive, 0, 0.0);
    assert!(one.is_base_actuated_rrr());
    assert_eq!(one.n_effort_slots(), one.n_legs());
}

/// The largest difference between the general path's and the Lagrange formulation's efforts
/// (every slot) and guide forces over random samples, relative to the largest effort, and
/// the number of samples compared.
fn general_vs_lagrange(model: &Mechanism, samples: usize) -> (f64, usize) {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut data = Data::new(model);
    let (mut worst, mut scale, mut n) = (0.0_f64, 0.0_f64, 0);
    for _ in 0..samples {
        let m = rng.motion();
        dynamics::inverse_dynamics(model, &mut data, &m).expect("general path");
        let s = lagrange::inverse_dynamics(model, &m, &data.inv_weights).expect("Lagrange");
        assert_eq!(s.tau.len(), data.tau.len());
        for (a, b) in data.tau.iter().zip(&s.tau) {
            worst = worst.max((a - b).abs());
            scale = scale.max(a.abs());
        }
        for (a, b) in data.guide_force.iter().zip(&s.guide_force) {
            worst = worst.max((a - b).abs());
        }
        n += 1;
    }
    (worst / scale.max(1e-300), n)
}

#[test]
fn general_path_agrees_with_lagrange_with_and_without_gravity() {
    let mut checked = 0;
    for g in [0.0, 9.81] {
        for model in machines(g) {
            let (rel, n) = general_vs_lagrange(&model, 40);
            println!(
                "{} (g = {g}): general vs Lagrange {rel:.3e} over {n} samples",
                model.name
            );
            assert_eq!(n, 40);
            assert!(rel <= 1e-9, "{}: {rel:e}", model.name);
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
}

/// Steps of the Simpson integration over the move (even).
const STEPS: usize = 1000;

/// Largest `|∫₀ᵗ ΣP dt − ΔE(t)|` along a 1 s rest-to-rest move from home to
/// [`end_pose`], relative to the largest `|ΔE|`, with the general path's actuator powers
/// ([`energy::actuator_powers`], every actuator) and energies; and that largest `|ΔE|` (J).
fn work_energy_gap(model: &Mechanism) -> (f64, f64) {
    let mut data = Data::new(model);
    let sample = |t: f64| {
        let m = motion(Vector3::zeros(), end_pose(), 1.0, t);
        dynamics::inverse_dynamics(model, &mut data, &m).expect("general path");
        let p: Vec<f64> = energy::actuator_powers(model, &data).collect();
        let q = chain::actuator_powers(model, &data, &[]).expect("no guides");
        assert_eq!(p, q, "the two power lists agree");
        assert_eq!(p.len(), model.n_actuators());
        let e = dynamics::kinetic_energy(model, &data, &m.vel, m.pos.z)
            + dynamics::potential_energy(model, &data, &m.pos);
        (p.iter().sum::<f64>(), e)
    };
    work_energy_residual(1.0, STEPS, sample)
}

#[test]
fn work_energy_theorem_holds_with_several_actuators_in_a_leg() {
    let mut checked = 0;
    for model in machines(9.81) {
        let (gap, scale) = work_energy_gap(&model);
        println!("{}: work–energy gap {gap:.3e} of {scale:.3e} J", model.name);
        assert!(scale > 0.05, "{}: the move changes the energy", model.name);
        assert!(gap < 1e-9, "{}: {gap:e}", model.name);
        checked += 1;
    }
    assert_eq!(checked, 6);
}

/// The actuation map `A` (3 × actuators, column `a` the actuator's row `∂q_a/∂(x, y, φ)`) and
/// the efforts in the same column order, after an inverse-dynamics call.
fn actuation_map(model: &Mechanism, data: &Data) -> (DMatrix<f64>, DVector<f64>) {
    let act: Vec<_> = model.actuators().collect();
    let mut a = DMatrix::zeros(3, act.len());
    let mut tau = DVector::zeros(act.len());
    for (c, &(slot, i, j)) in act.iter().enumerate() {
        a.set_column(c, &data.chain[i].rows[j]);
        tau[c] = data.tau[slot];
    }
    (a, tau)
}

/// The redundant split balances the platform (`A τ = w`) and is the weighted minimum norm:
/// `W τ` is orthogonal to the null space of `A` (unit and unequal weights), while a
/// null-space move keeps the balance and lengthens the weighted norm.
#[test]
fn redundant_split_is_the_weighted_minimum_norm() {
    let model = elbow_3rrr(9.81);
    let mut rng = Rng(7);
    let mut checked = 0;
    for weights in [vec![1.0; 4], vec![1.0, 2.0, 0.5, 3.0]] {
        let mut data = Data::new(&model);
        dynamics::set_weights(&mut data, &weights).expect("positive weights");
        for _ in 0..20 {
            let m = rng.motion();
            dynamics::inverse_dynamics(&model, &mut data, &m).expect("general path");
            let (a, tau) = actuation_map(&model, &data);
            let w = DVector::from_column_slice(data.wrench.as_slice());
            let balance = (&a * &tau - &w).norm() / w.norm();
            assert!(balance < 1e-12, "A τ = w: {balance:e}");
            // The projector onto null(A), I − Aᵀ(AAᵀ)⁻¹A (rank 1 here): its largest column.
            let aat_inv = (&a * a.transpose()).try_inverse().expect("A has full rank");
            let proj = DMatrix::identity(4, 4) - a.transpose() * aat_inv * &a;
            let c = (0..4)
                .max_by(|&x, &y| proj.column(x).norm().total_cmp(&proj.column(y).norm()))
                .expect("four columns");
            let null = proj.column(c).normalize();
            assert!((&a * &null).norm() < 1e-12, "a null vector of A");
            let wt = DVector::from_iterator(4, tau.iter().zip(&weights).map(|(t, w)| t * w));
            let along = wt.dot(&null).abs() / wt.norm();
            assert!(along < 1e-12, "W τ ⟂ null(A): {along:e}");
            let norm = |t: &DVector<f64>| t.iter().zip(&weights).map(|(x, w)| w * x * x).sum();
            let moved: f64 = norm(&(&tau + &null * 0.1));
            assert!(moved > norm(&tau), "a null-space move costs more");
            checked += 1;
        }
    }
    assert_eq!(checked, 40);
}

fn model_field(e: Error) -> (String, String) {
    match e {
        Error::Model { field, reason } => (field, reason),
        other => panic!("not a model error: {other}"),
    }
}

#[test]
fn impossible_actuator_sets_are_refused_naming_the_leg() {
    let base = machine(LegKind::Rrr, Branch::Positive, 0, 0.0);
    let with = |i: usize, joints: &[usize]| {
        let mut legs = base.legs.clone();
        legs[i] = legs[i].clone().actuated_joints(joints);
        Mechanism::new("bad", legs, base.platform.clone(), base.gravity)
    };
    let (field, reason) = model_field(with(1, &[0, 3]).unwrap_err());
    assert_eq!(field, "legs[1].actuated_joint");
    assert!(reason.contains("got 3"), "{reason}");
    let (field, reason) = model_field(with(2, &[1, 1]).unwrap_err());
    assert_eq!(field, "legs[2].actuated_joint");
    assert!(reason.contains("twice"), "{reason}");
    // Two legs with two actuators in all: fewer than the platform's three degrees of freedom.
    let mut legs = two_leg(0.0).legs;
    legs[1] = legs[1].clone().actuated(false);
    let e = Mechanism::new("short", legs, base.platform.clone(), base.gravity).unwrap_err();
    let (field, reason) = model_field(e);
    assert_eq!(field, "legs[].actuated");
    assert!(reason.contains("got 2"), "{reason}");
    // A workspace made for a machine with fewer slots is refused, not indexed out of bounds.
    let elbow = elbow_3rrr(0.0);
    let mut small = Data::new(&base);
    let m = Rng(3).motion();
    let e = dynamics::inverse_dynamics(&elbow, &mut small, &m).unwrap_err();
    assert!(e.to_string().contains("tau"), "{e}");
}
