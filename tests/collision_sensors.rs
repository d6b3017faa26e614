//! Link collisions seen by Rapier's sensor colliders in the closed-chain simulation, against the
//! analytic verdicts at the same poses (`pkm_harness::simulation::sensors`).
//!
//! At the bundled scenarios' φ = 0 no pair ever collides, so the tests turn the 4RRR's raster to
//! φ = 45°, beyond its collision-free band (which ends near 39°): there its neighbouring distal
//! links overlap over parts of the path, and the overlaps start and stop along the motion.

use pkm_harness::agreement::sensors::check;
use pkm_harness::collision::{Body, Pair};
use pkm_harness::scenario::Scenario;
use pkm_harness::simulation::sensors::{compare, probe};
use pkm_harness::simulation::{self, run_with_sensors, RunKind};
use std::path::Path;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    Scenario::from_file(p).expect("bundled scenario loads")
}

const PHI: f64 = 45.0;
/// The first second of the raster: most of the first line, on which distal1/distal2 part at
/// t ≈ 0.21 s and distal3/distal4 meet at t ≈ 0.75 s while distal2/distal3 overlap throughout.
const DURATION: f64 = 1.0;

fn d(i: usize) -> Body {
    Body::Distal(i)
}

#[test]
fn four_rrr_at_45_deg_sensors_agree_with_analytic_sample_by_sample() {
    let sc = scenario("4rrr");
    let (run, a) = probe(&sc, PHI.to_radians(), DURATION).expect("probe runs");
    let contacts = run.contacts.as_ref().expect("sensors were on");
    assert_eq!(a.poses, run.steps.len());
    assert_eq!(a.samples, a.poses * a.pairs);
    assert_eq!(a.pairs, 28, "9 bodies, 8 jointed pairs: 36 − 8");
    assert_eq!(a.failures, 0, "disagreements: {:?}", a.listed);
    assert_eq!(a.agree + a.in_band, a.samples);
    assert!(check(&sc.name, "probe", &a).passed());
    assert_eq!(a.engine_intersections, contacts.len());
    // Not vacuous: intersections are seen, by both sides, and they change along the motion.
    assert!(a.engine_intersections > 0 && a.analytic_intersections > 0);
    let count = |p: Pair| a.per_pair.iter().find(|c| c.pair == p).map(|c| c.engine);
    let p12 = Pair::new(d(0), d(1), 4).unwrap();
    let p23 = Pair::new(d(1), d(2), 4).unwrap();
    let p34 = Pair::new(d(2), d(3), 4).unwrap();
    // Neighbouring distal links only (the platform and the proximal links stay clear at 45°).
    assert_eq!(a.per_pair.len(), 3, "{:?}", a.per_pair);
    assert_eq!(
        count(p23),
        Some(a.poses),
        "distal2/distal3 overlap all along"
    );
    let (c12, c34) = (count(p12).unwrap_or(0), count(p34).unwrap_or(0));
    assert!(
        c12 > 0 && c12 < a.poses,
        "distal1/distal2 part on the way: {c12}"
    );
    assert!(
        c34 > 0 && c34 < a.poses,
        "distal3/distal4 meet on the way: {c34}"
    );
    // The first pair parts once and stays apart: its intersecting samples are the first ones.
    let first12: Vec<usize> = contacts
        .iter()
        .filter(|c| c.1 == p12)
        .map(|c| c.0)
        .collect();
    assert_eq!(first12, (0..c12).collect::<Vec<_>>());
    for c in &a.per_pair {
        assert!(
            c.engine.abs_diff(c.analytic) <= a.in_band,
            "{}: sensors {} vs analytic {}",
            c.pair.name(),
            c.engine,
            c.analytic
        );
    }
}

#[test]
fn three_rrr_at_60_deg_sensors_agree_with_analytic() {
    // The 3RRR's collision-free band is narrower: at 60° two pairs of distal links overlap over
    // parts of the raster's first line.
    let sc = scenario("3rrr");
    let (_, a) = probe(&sc, 60f64.to_radians(), DURATION).expect("probe runs");
    assert_eq!(a.failures, 0, "disagreements: {:?}", a.listed);
    assert!(a.engine_intersections > 0);
    assert!(
        a.engine_poses < a.poses,
        "overlaps start or stop on the way"
    );
    assert!(
        a.per_pair.iter().all(|c| c.pair.a.index(3) >= 3),
        "distal links only"
    );
}

#[test]
fn a_one_step_misalignment_of_the_sensor_record_fails() {
    // The comparison must be able to fail: the same record read as if the narrow phase had run
    // on the configuration one step later (or earlier) disagrees where a pair parts or meets.
    let sc = scenario("4rrr");
    let (run, a) = probe(&sc, PHI.to_radians(), DURATION).expect("probe runs");
    assert_eq!(a.failures, 0);
    let contacts = run.contacts.expect("sensors were on");
    for shift in [-1i64, 1] {
        let moved: Vec<(usize, Pair)> = contacts
            .iter()
            .filter_map(|&(k, p)| usize::try_from(k as i64 + shift).ok().map(|k| (k, p)))
            .collect();
        let b = compare(&sc.mechanism, &sc.collision, &run.steps, &moved).expect("compares");
        assert!(b.failures >= 2, "shift {shift}: {} failures", b.failures);
        let c = check(&sc.name, "shifted", &b);
        assert!(!c.passed());
        let first = &b.listed[0];
        assert!(c.detail.contains(&first.pair.name()), "{}", c.detail);
        assert!(c.detail.contains("t = "), "{}", c.detail);
    }
}

#[test]
fn two_layers_remove_the_collision() {
    let mut sc = scenario("4rrr");
    sc.collision.distal_layers = vec![0, 1, 0, 1];
    let (run, a) = probe(&sc, PHI.to_radians(), DURATION).expect("probe runs");
    assert_eq!(
        run.contacts.as_deref(),
        Some(&[][..]),
        "no sensor intersection"
    );
    assert_eq!(a.failures, 0, "{:?}", a.listed);
    assert_eq!(a.engine_intersections, 0);
    assert_eq!(a.analytic_intersections, 0);
    assert!(a.same_layer_pairs < a.pairs);
    assert!(check(&sc.name, "probe", &a).passed());
    // …while in the plane the same poses do overlap: with every body on one layer the analytic
    // verdict collides, and the empty sensor record now disagrees with it.
    let mut one = sc.collision.clone();
    one.distal_layers = vec![0; 4];
    let b = compare(&sc.mechanism, &one, &run.steps, &[]).expect("compares");
    assert!(b.analytic_intersections > 0);
    assert_eq!(b.failures, b.analytic_intersections);
}

#[test]
fn sensors_do_not_change_measured_values() {
    // At 45° on one layer, where the sensors do intersect: every measured value of every sample
    // (torques, rates, angles, gaps, pose, energies) is bitwise the same with and without.
    let sc = scenario("4rrr");
    let mut with_phi = sc.clone();
    with_phi.trajectory = sc.trajectory.with_phi(PHI.to_radians());
    let traj = simulation::trajectory(&with_phi).expect("trajectory");
    let n = simulation::samples_for(0.5, traj.dt);
    let go = |sensors| {
        run_with_sensors(
            &sc.mechanism,
            &traj,
            n,
            &sc.simulation,
            RunKind::MotionDriven,
            &sc.name,
            sensors,
        )
        .expect("runs")
    };
    let off = go(None);
    let on = go(Some(&sc.collision));
    assert!(off.contacts.is_none());
    assert!(!on.contacts.as_ref().expect("sensors on").is_empty());
    assert_eq!(on.steps, off.steps);
    assert_eq!(on.summary, off.summary);
}

#[test]
fn validate_scenario_reports_the_sensor_comparison() {
    // The 3RRR's default run (φ = 0: no pair ever collides) carries the comparison, with
    // nothing intersecting on either side and its check among the simulation checks; switched
    // off, neither.
    let mut sc = scenario("3rrr");
    sc.simulation.duration = 0.3;
    sc.simulation.open_loop_horizon = 0.1;
    let r = simulation::validate_scenario(&sc).expect("runs");
    let a = r.sensors.as_ref().expect("sensors on by default");
    assert_eq!(a.poses, r.motion.steps.len());
    assert_eq!((a.failures, a.engine_intersections), (0, 0));
    assert_eq!(a.analytic_intersections, 0);
    let cs = pkm_harness::agreement::simulation::checks(&r);
    assert!(cs
        .iter()
        .any(|c| c.name.starts_with("collision verdicts Rapier sensors") && c.passed()));
    sc.simulation.sensors = false;
    let off = simulation::validate_scenario(&sc).expect("runs");
    assert!(off.sensors.is_none() && off.motion.contacts.is_none());
    assert_eq!(off.motion.steps, r.motion.steps);
    assert!(!pkm_harness::agreement::simulation::checks(&off)
        .iter()
        .any(|c| c.name.starts_with("collision verdicts Rapier sensors")));
}

#[test]
fn sensors_field_is_parsed() {
    let full =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/4rrr.toml"))
            .expect("read");
    let base = &full[..full.find("\n[simulation]").unwrap_or(full.len())];
    let sc = Scenario::from_toml(base, Path::new("x.toml")).expect("accepted");
    assert!(sc.simulation.sensors, "on by default");
    let off = format!("{base}\n[simulation]\nsensors = false\n");
    let sc = Scenario::from_toml(&off, Path::new("x.toml")).expect("accepted");
    assert!(!sc.simulation.sensors);
    let bad = format!("{base}\n[simulation]\nsensors = 1\n");
    let e = Scenario::from_toml(&bad, Path::new("x.toml")).expect_err("rejected");
    assert!(e.to_string().contains("sensors"), "{e}");
}
