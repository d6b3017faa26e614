//! Simulation steps per second for each bundled mechanism at its starting settings (the
//! convergence study's start, where the 3RRR and the (P)RRR+2RRR already meet every tolerance;
//! motion-driven run, single thread; the split runs use `split_pgs_iterations`), and the cost
//! of the sensor colliders: the motion-driven run with sensors (at the scenario's φ = 0, and for
//! the 4RRR at φ = 45° where they intersect) and the comparison with the analytic verdicts.

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use pkm_harness::scenario::Scenario;
use pkm_harness::simulation::{self, RunKind};
use pkm_harness::trajectory::Trajectory;
use std::path::Path;

/// Steps per measured run.
const STEPS: usize = 1000;

type Group<'a> = BenchmarkGroup<'a, WallTime>;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulation");
    g.sample_size(10);
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(format!("{name}.toml"));
        let sc = Scenario::from_file(path).expect("bundled scenario");
        let traj = simulation::trajectory(&sc).expect("trajectory");
        g.throughput(Throughput::Elements(STEPS as u64));
        motion(&mut g, name, &sc, &traj);
        if name == "4rrr" {
            sensors_at_45(&mut g, name, &sc);
        }
        split(&mut g, name, &sc, &traj);
    }
    g.finish();
}

/// The motion-driven run without and with sensors.
fn motion(g: &mut Group, name: &str, sc: &Scenario, traj: &Trajectory) {
    for (label, sensors) in [("motion", None), ("motion+sensors", Some(&sc.collision))] {
        g.bench_function(format!("{name}/{label}"), |b| {
            b.iter(|| {
                simulation::run_with_sensors(
                    &sc.mechanism,
                    traj,
                    STEPS,
                    &sc.simulation,
                    RunKind::MotionDriven,
                    name,
                    sensors,
                )
                .expect("run")
            })
        });
    }
}

/// At φ = 45°, where the 4RRR's sensors intersect: the motion-driven run without and with
/// sensors, and the comparison with the analytic verdicts.
fn sensors_at_45(g: &mut Group, name: &str, sc: &Scenario) {
    let mut turned = sc.clone();
    turned.trajectory = sc.trajectory.with_phi(45f64.to_radians());
    let t45 = simulation::trajectory(&turned).expect("trajectory");
    for (label, sensors) in [
        ("motion@45", None),
        ("motion+sensors@45", Some(&sc.collision)),
    ] {
        g.bench_function(format!("{name}/{label}"), |b| {
            b.iter(|| {
                simulation::run_with_sensors(
                    &sc.mechanism,
                    &t45,
                    STEPS,
                    &sc.simulation,
                    RunKind::MotionDriven,
                    name,
                    sensors,
                )
                .expect("run")
            })
        });
    }
    let run = simulation::run_with_sensors(
        &sc.mechanism,
        &t45,
        STEPS,
        &sc.simulation,
        RunKind::MotionDriven,
        name,
        Some(&sc.collision),
    )
    .expect("run");
    let contacts = run.contacts.clone().unwrap_or_default();
    g.bench_function(format!("{name}/sensor-compare@45"), |b| {
        b.iter(|| {
            simulation::sensors::compare(&sc.mechanism, &sc.collision, &run.steps, &contacts)
                .expect("compare")
        })
    });
}

/// The first redundancy-split run (redundant actuation only).
fn split(g: &mut Group, name: &str, sc: &Scenario, traj: &Trajectory) {
    if let Some(fed) = simulation::rotations(&sc.mechanism).into_iter().next() {
        g.bench_function(format!("{name}/split"), |b| {
            b.iter(|| {
                simulation::run(
                    &sc.mechanism,
                    traj,
                    STEPS,
                    &sc.simulation,
                    RunKind::Split { fed: fed.clone() },
                    name,
                )
                .expect("run")
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
