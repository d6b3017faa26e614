//! The general path ([`pkm_harness::model::chain`]) on the paper's three RRR machines agrees
//! with the fast RRR path: torques, guide forces, kinetic and potential energies per sample,
//! and the energy totals of each scenario's trajectory under every accounting.

mod common;

use common::{bundled, check_samples, paper_machines, random_motion, with_gravity, Rng};
use pkm_harness::model::chain::{self, GuideMotion};
use pkm_harness::{dynamics, energy, Data, Mechanism};

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(1e-300)
}

fn held(m: &Mechanism) -> Vec<GuideMotion> {
    m.guide_offsets()
        .into_iter()
        .map(GuideMotion::held)
        .collect()
}

/// Per sample: efforts and guide forces relative to the largest of the sample, energies
/// relative to their own size, all ≤ 1e-10.
#[test]
fn general_path_matches_the_fast_path_per_sample() {
    let mut worst: f64 = 0.0;
    for (k, base) in paper_machines().iter().enumerate() {
        let m = with_gravity(base, 9.81);
        let (mut fast, mut gen) = (Data::new(&m), Data::new(&m));
        let guides = held(&m);
        let mut rng = Rng::new(17 + k as u64);
        check_samples(&m.name, 200, 5000, || {
            let mo = random_motion(&mut rng);
            if dynamics::inverse_dynamics(&m, &mut fast, &mo).is_err() {
                return false;
            }
            chain::inverse_dynamics(&m, &mut gen, &mo, &guides).expect("fast path solved it");
            let scale = fast
                .tau
                .iter()
                .chain(&fast.guide_force)
                .fold(1e-9_f64, |a, v| a.max(v.abs()));
            for (a, b) in fast
                .tau
                .iter()
                .zip(&gen.tau)
                .chain(fast.guide_force.iter().zip(&gen.guide_force))
            {
                worst = worst.max(rel(*a, *b, scale));
            }
            let ke_f = dynamics::kinetic_energy(&m, &fast, &mo.vel, mo.pos.z);
            let ke_g = chain::kinetic_energy(&m, &gen, &mo.vel, mo.pos.z, &guides).unwrap();
            let pe_f = dynamics::potential_energy(&m, &fast, &mo.pos);
            let pe_g = chain::potential_energy(&m, &gen, &mo.pos);
            worst = worst.max(rel(ke_f, ke_g, ke_f.abs()));
            worst = worst.max(rel(pe_f, pe_g, pe_f.abs().max(1e-3)));
            worst = worst.max(rel(fast.parallel_measure, gen.parallel_measure, 1.0));
            worst = worst.max(rel(fast.leg_measure, gen.leg_measure, 1.0));
            for (a, b) in fast.chain.iter().zip(&gen.chain) {
                assert_eq!(
                    a,
                    &Default::default(),
                    "the fast path leaves the chain state alone"
                );
                assert!(b.qd.iter().all(|v| v.is_finite()));
            }
            true
        });
    }
    println!("general vs fast path, worst relative difference per sample: {worst:.3e}");
    assert!(worst <= 1e-10, "{worst:e}");
}

/// Each scenario's trajectory: every total of `EnergyTotals` within 1e-10 relative.
#[test]
fn general_path_energy_totals_match_the_fast_path() {
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let sc = bundled(name);
        let m = if name == "prrr_2rrr" {
            sc.mechanism_at(Some(-0.2)).unwrap()
        } else {
            sc.mechanism.clone()
        };
        for g in [0.0, 9.81] {
            let m = with_gravity(&m, g);
            let traj = sc.trajectory.build().unwrap();
            let fast = energy::trajectory_energy(&m, &traj, &mut Data::new(&m)).unwrap();
            let profiles = energy::held_profiles(&m, &traj);
            let gen = chain::trajectory_energy(&m, &traj, &profiles, &mut Data::new(&m)).unwrap();
            let e_scale = fast.energy.iter().fold(1e-9_f64, |a, v| a.max(v.abs()));
            for (a, b) in fast.energy.iter().zip(&gen.energy) {
                worst = worst.max(rel(*a, *b, e_scale));
            }
            let w_scale = fast
                .positive_work
                .iter()
                .fold(1e-9_f64, |a, v| a.max(v.abs()));
            for (a, b) in fast.positive_work.iter().zip(&gen.positive_work) {
                worst = worst.max(rel(*a, *b, w_scale));
            }
            let t_scale = fast
                .peak_torque
                .iter()
                .chain(&fast.peak_guide_force)
                .fold(1e-9_f64, |a, v| a.max(v.abs()));
            for (a, b) in fast
                .peak_torque
                .iter()
                .zip(&gen.peak_torque)
                .chain(fast.peak_guide_force.iter().zip(&gen.peak_guide_force))
            {
                worst = worst.max(rel(*a, *b, t_scale));
            }
            for (a, b) in [
                (fast.kinetic.0, gen.kinetic.0),
                (fast.kinetic.1, gen.kinetic.1),
                (fast.potential.0, gen.potential.0),
                (fast.potential.1, gen.potential.1),
            ] {
                worst = worst.max(rel(a, b, a.abs().max(1e-6)));
            }
            worst = worst.max(rel(
                fast.min_parallel_measure,
                gen.min_parallel_measure,
                1.0,
            ));
            worst = worst.max(rel(fast.min_leg_measure, gen.min_leg_measure, 1.0));
            assert_eq!(fast.samples, gen.samples);
            compared += 1;
        }
    }
    assert_eq!(compared, 6);
    println!("general vs fast path energy totals, worst relative difference: {worst:.3e}");
    assert!(worst <= 1e-10, "{worst:e}");
}
