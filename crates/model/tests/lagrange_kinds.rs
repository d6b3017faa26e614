//! The multiplier formulation ([`pkm_model::lagrange`]) against the general analytic path
//! ([`pkm_model::chain`], and [`pkm_model::dynamics::torques`], which routes to it) for every
//! leg kind, working mode and actuated joint, with and without gravity, and with a moving
//! guide: two independent formulations of the same inverse dynamics, agreeing to round-off.

mod lagrange_support;

use lagrange_support::{guide_profile, guided_rrr, held, machine, Rng};
use pkm_model::chain::{self, GuideMotion};
use pkm_model::mechanism::{Branch, LegKind, Mechanism};
use pkm_model::{dynamics, lagrange, Data, Error};

/// Relative tolerance of the agreement.
const TOL: f64 = 1e-9;

/// Largest difference of the efforts (and guide forces) relative to the largest effort of
/// the same unit (N·m or N) over `samples` random samples, and the number of samples compared;
/// `guides(rng)` gives each sample's guide motions.
fn worst_gap(
    model: &Mechanism,
    samples: usize,
    rng: &mut Rng,
    mut guides: impl FnMut(&mut Rng) -> Vec<GuideMotion>,
) -> (f64, usize) {
    let mut data = Data::new(model);
    let (mut worst, mut checked) = (0.0_f64, 0);
    for _ in 0..samples {
        let m = rng.motion();
        let g = guides(rng);
        match chain::inverse_dynamics(model, &mut data, &m, &g) {
            Ok(()) => checked += 1,
            // A random sample next to a singularity (its measure below the general path's
            // threshold) compares nothing; the callers bound how many may be skipped.
            Err(Error::Singular { .. }) => continue,
            Err(e) => panic!("{}: {e}", model.name),
        }
        let s =
            lagrange::inverse_dynamics_guided(model, &m, &g, &data.inv_weights).expect("Lagrange");
        let scale = data
            .tau
            .iter()
            .fold(0.0_f64, |a, t| a.max(t.abs()))
            .max(1e-300);
        for (a, b) in data.tau.iter().zip(&s.tau) {
            worst = worst.max((a - b).abs() / scale);
        }
        let fscale = data.guide_force.iter().fold(0.0_f64, |a, t| a.max(t.abs()));
        for (a, b) in data.guide_force.iter().zip(&s.guide_force) {
            worst = worst.max((a - b).abs() / fscale.max(scale));
        }
        // The joint rates of both paths are the same quantities.
        for (c, r) in data.chain.iter().zip(&s.joint_rates) {
            for (a, b) in c.qd.iter().zip(r) {
                worst = worst.max((a - b).abs() / (1.0 + b.abs()));
            }
        }
    }
    (worst, checked)
}

/// Every kind, both working modes, the actuator on each joint, with and without gravity.
#[test]
fn every_kind_agrees_with_the_general_path() {
    let mut rng = Rng(31);
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for kind in LegKind::ALL {
        for branch in [Branch::Positive, Branch::Negative] {
            if !kind.has_two_modes() && branch == Branch::Negative {
                continue;
            }
            for joint in 0..3 {
                for g in [0.0, 9.81] {
                    let model = machine(kind, branch, joint, g);
                    let (e, n) = worst_gap(&model, 20, &mut rng, |_| Vec::new());
                    assert!(e <= TOL, "{} {branch:?} g = {g}: {e:e}", model.name);
                    assert!(n >= 18, "{}: {n} of 20 samples compared", model.name);
                    worst = worst.max(e);
                    checked += n;
                }
            }
        }
    }
    assert!(checked >= 7 * 3 * 2 * 19, "{checked} samples");
    println!("Lagrange vs chain, every kind: worst relative difference {worst:.3e} over {checked} samples");
}

/// `dynamics::torques` (the general path for a non-RRR machine) gives the same efforts.
#[test]
fn dynamics_torques_agrees_for_every_kind() {
    let mut rng = Rng(32);
    let mut checked = 0;
    for kind in LegKind::ALL {
        let model = machine(kind, Branch::Positive, 1, 9.81);
        for _ in 0..10 {
            let m = rng.motion();
            let t = dynamics::torques(&model, &m).expect("general path");
            let s = lagrange::inverse_dynamics(&model, &m, &[1.0; 3]).expect("Lagrange");
            let scale = t.amax();
            for (a, b) in t.iter().zip(&s.tau) {
                assert!((a - b).abs() <= TOL * scale, "{}: {a} vs {b}", model.name);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 40);
}

/// A guide moving by δ(t) (held and moving, three and four legs, with and without gravity):
/// the efforts and the guide force agree.
#[test]
fn a_moving_guide_agrees_with_the_general_path() {
    let mut rng = Rng(33);
    let profile = guide_profile(2.0);
    let mut checked = 0;
    let mut worst = 0.0_f64;
    for redundant in [false, true] {
        for g in [0.0, 9.81] {
            let model = guided_rrr(g, redundant);
            let fixed = held(&model);
            let (e_held, n_held) = worst_gap(&model, 20, &mut rng, |_| fixed.clone());
            let (e_moving, n_moving) =
                worst_gap(&model, 20, &mut rng, |r| vec![profile.eval(2.0 * r.next())]);
            assert!(
                e_held <= TOL && e_moving <= TOL,
                "{}: {e_held:e} {e_moving:e}",
                model.name
            );
            assert!(
                n_held >= 18 && n_moving >= 18,
                "{n_held} {n_moving} of 20 compared"
            );
            worst = worst.max(e_held).max(e_moving);
            checked += n_held + n_moving;
        }
    }
    assert!(checked >= 4 * 36, "{checked} samples");
    println!(
        "Lagrange vs chain, guides: worst relative difference {worst:.3e} over {checked} samples"
    );
}
