//! Benchmarks of the general path (`pkm_model::chain`, legs of any kind) beside the fast path:
//! one inverse-dynamics sample of the 3PRR and 3RPR on the general path and of the 3RRR on the
//! fast path, and one full raster cell, `chain::trajectory_energy` for the 3PRR and 3RPR against
//! the fast path's `energy::trajectory_energy` for the 3RRR, in the same run so that the ratio
//! is measured on one machine state.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use pkm_harness::data::Data;
use pkm_harness::model::chain::{self, GuideMotion};
use pkm_harness::scenario::Scenario;
use pkm_harness::{dynamics, energy, Motion};
use std::path::Path;
use std::time::Duration;

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml")),
    )
    .expect("bundled scenario")
}

/// A state inside every bundled machine's workspace, with every velocity term non-zero.
fn sample_motion() -> Motion {
    Motion {
        pos: Vector3::new(0.03, -0.02, 0.2),
        vel: Vector3::new(0.2, -0.1, 0.3),
        acc: Vector3::new(1.0, 0.5, -2.0),
    }
}

fn one_sample(c: &mut Criterion) {
    let mut g = c.benchmark_group("general_inverse_dynamics_sample");
    g.throughput(Throughput::Elements(1));
    let m = sample_motion();
    for name in ["3prr", "3rpr"] {
        let model = scenario(name).mechanism;
        let mut data = Data::new(&model);
        let held: Vec<GuideMotion> = Vec::new();
        g.bench_function(format!("{name}/chain"), |b| {
            b.iter(|| {
                chain::inverse_dynamics(&model, &mut data, black_box(&m), &held).expect("sample");
                black_box(data.tau[0])
            })
        });
    }
    let model = scenario("3rrr").mechanism;
    let mut data = Data::new(&model);
    g.bench_function("3rrr/fast", |b| {
        b.iter(|| {
            dynamics::inverse_dynamics(&model, &mut data, black_box(&m)).expect("sample");
            black_box(data.tau[0])
        })
    });
    g.finish();
}

fn one_cell(c: &mut Criterion) {
    // One raster cell (the full path, every total), one core.
    let mut g = c.benchmark_group("general_raster_cell_one_core");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for name in ["3prr", "3rpr"] {
        let sc = scenario(name);
        let model = sc.mechanism.clone();
        let traj = sc.trajectory.build().expect("trajectory");
        let profiles = sc.guide_profiles(traj.duration(), None).expect("profiles");
        g.throughput(Throughput::Elements(traj.n_samples() as u64));
        let mut data = Data::new(&model);
        g.bench_function(format!("{name}/chain"), |b| {
            b.iter(|| chain::trajectory_energy(&model, &traj, &profiles, &mut data).expect("cell"))
        });
    }
    let sc = scenario("3rrr");
    let traj = sc.trajectory.build().expect("trajectory");
    g.throughput(Throughput::Elements(traj.n_samples() as u64));
    let mut data = Data::new(&sc.mechanism);
    g.bench_function("3rrr/fast", |b| {
        b.iter(|| energy::trajectory_energy(&sc.mechanism, &traj, &mut data).expect("cell"))
    });
    g.finish();
}

criterion_group!(benches, one_sample, one_cell);
criterion_main!(benches);
