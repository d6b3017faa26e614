//! Benchmarks of the analytic model: one inverse-dynamics sample per mechanism, and the whole
//! Table-2 sweep (72 cells over the full raster path, both cores).

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::Vector3;
use pkm_harness::data::Data;
use pkm_harness::energy;
use pkm_harness::scenario::Scenario;
use pkm_harness::{dynamics, sweep, Motion};
use std::path::Path;
use std::time::Duration;

fn scenario(name: &str) -> Scenario {
    Scenario::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml")),
    )
    .expect("bundled scenario")
}

fn one_sample(c: &mut Criterion) {
    let mut g = c.benchmark_group("inverse_dynamics_sample");
    g.throughput(Throughput::Elements(1));
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let sc = scenario(name);
        let model = sc
            .mechanism_at(sc.sweep.delta.first().copied())
            .expect("model");
        let mut data = Data::new(&model);
        let m = Motion {
            pos: Vector3::new(0.03, -0.02, 0.4),
            vel: Vector3::new(0.2, -0.1, 0.3),
            acc: Vector3::new(1.0, 0.5, -2.0),
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                dynamics::inverse_dynamics(&model, &mut data, black_box(&m)).expect("sample");
                black_box(data.tau[0])
            })
        });
    }
    g.finish();
}

fn one_cell(c: &mut Criterion) {
    // One Table-2 cell: the full raster path (220 001 samples) on one core, energy included.
    let mut g = c.benchmark_group("raster_cell_one_core");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let sc = scenario(name);
        let model = sc
            .mechanism_at(sc.sweep.delta.first().copied())
            .expect("model");
        let traj = sc.trajectory.build().expect("trajectory");
        g.throughput(Throughput::Elements(traj.n_samples() as u64));
        let mut data = Data::new(&model);
        g.bench_function(name, |b| {
            b.iter(|| energy::trajectory_energy(&model, &traj, &mut data).expect("cell"))
        });
    }
    g.finish();
}

fn table2_sweep(c: &mut Criterion) {
    let scenarios: Vec<Scenario> = ["3rrr", "4rrr", "prrr_2rrr"]
        .iter()
        .map(|n| scenario(n))
        .collect();
    let samples: u64 = scenarios
        .iter()
        .map(|s| (sweep::cells(s).len() * s.trajectory.build().expect("t").n_samples()) as u64)
        .sum();
    let mut g = c.benchmark_group("table2_sweep_all_cores");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.throughput(Throughput::Elements(samples));
    g.bench_function("72_cells", |b| {
        b.iter(|| sweep::run(&scenarios).expect("sweep"))
    });
    g.finish();
}

criterion_group!(benches, one_sample, one_cell, table2_sweep);
criterion_main!(benches);
