//! The general rig with two actuators in one leg: the 3RRR test machine whose leg 1 also
//! actuates its elbow (four actuators, redundant), simulated by `validate_scenario`. Its
//! redundancy-split runs feed one actuator its analytic minimum-norm effort and hold the other
//! three as position motors; the motors' measured efforts must then be the split's remaining
//! components, within the torque tolerance.

use pkm_engines::simulation::{validate_scenario, Actuation, RunKind};
use pkm_scenario::Scenario;
use std::path::Path;

/// The test machine at fixed settings fine enough for its split runs (this crate runs no
/// convergence study; `validate` chooses its own with `settings = "auto"`): the split runs'
/// errors are the solver's and fall as dt² (with 2048 sweeps, worst rel. max about 4x smaller
/// per halving of the step), so 0.25 ms and 2048 split sweeps meet the default 1e-4.
fn scenario() -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/3rrr_elbow_actuated.toml");
    let mut sc = Scenario::from_file(p).expect("test scenario loads");
    sc.simulation.dt = Some(2.5e-4);
    sc.simulation.split_pgs_iterations = 2048;
    sc
}

#[test]
fn split_runs_measure_the_minimum_norm_split_of_four_actuators_on_three_legs() {
    let sc = scenario();
    let m = &sc.mechanism;
    assert_eq!((m.n_legs(), m.n_actuators()), (3, 4));
    let r = validate_scenario(&sc).expect("the simulation runs");
    assert!(r.redundant());
    // Four rotations, each feeding one effort slot; none skipped on this well-conditioned path.
    assert_eq!(r.splits.len() + r.skipped_splits.len(), 4);
    assert!(r.skipped_splits.is_empty(), "{:?}", r.skipped_splits);
    let tol = 1e-4;
    let mut scored = [0usize; 4];
    let mut worst = [0.0_f64; 4];
    for run in &r.splits {
        let RunKind::Split { fed } = &run.kind else {
            panic!("a split run");
        };
        assert_eq!(run.actuation.len(), 4, "one actuation per effort slot");
        for (slot, e) in run.summary.torque.iter().enumerate() {
            let driven = run.actuation[slot] == Actuation::Position;
            assert_eq!(e.is_some(), driven, "slot {slot} scored iff a motor");
            assert_eq!(fed.contains(&slot), !driven);
            if let Some(e) = e {
                println!(
                    "{}: actuator {} peak {:.4} N·m rel. max {:.3e} rel. RMS {:.3e}",
                    run.kind.label(),
                    slot + 1,
                    e.peak,
                    e.rel_max,
                    e.rel_rms
                );
                assert!(e.scored > 100, "scored samples: {}", e.scored);
                assert!(e.peak > 1e-2, "actuator {} carries effort", slot + 1);
                scored[slot] += 1;
                worst[slot] = worst[slot].max(e.rel_max);
            }
        }
    }
    for (slot, w) in worst.iter().enumerate() {
        assert!(*w <= tol, "actuator {}: {w:e}", slot + 1);
    }
    // Every actuator, the elbow's included, is a motor in three of the four rotations.
    assert_eq!(scored, [3; 4]);
    println!("worst rel. max per actuator: {worst:?}");
    // The motion-driven run with all four motors: the platform wrench they produce is physics.
    for (c, w) in r.motion.summary.wrench.iter().enumerate() {
        assert!(w.rel_max <= 1e-3, "wrench component {c}: {:e}", w.rel_max);
    }
}
