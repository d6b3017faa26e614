//! Simulation steps per second for each bundled mechanism at the default settings
//! (motion-driven run, single thread; the split runs use `split_pgs_iterations`).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use pkm_harness::scenario::Scenario;
use pkm_harness::simulation::{self, RunKind};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulation");
    g.sample_size(10);
    const STEPS: usize = 1000;
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenarios")
            .join(format!("{name}.toml"));
        let sc = Scenario::from_file(path).expect("bundled scenario");
        let traj = simulation::trajectory(&sc).expect("trajectory");
        g.throughput(Throughput::Elements(STEPS as u64));
        g.bench_function(format!("{name}/motion"), |b| {
            b.iter(|| {
                simulation::run(
                    &sc.mechanism,
                    &traj,
                    STEPS,
                    &sc.simulation,
                    RunKind::MotionDriven,
                    name,
                )
                .expect("run")
            })
        });
        if let Some(fed) = simulation::rotations(&sc.mechanism).into_iter().next() {
            g.bench_function(format!("{name}/split"), |b| {
                b.iter(|| {
                    simulation::run(
                        &sc.mechanism,
                        &traj,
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
