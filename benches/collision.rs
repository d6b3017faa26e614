//! The default collision sweep (grid × φ at 1°, analytic and parry on every sample) of the three
//! bundled mechanisms, spread over the cores with rayon.

use criterion::{criterion_group, criterion_main, Criterion};
use pkm_harness::collision;
use pkm_harness::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let scenarios: Vec<Scenario> = [
        "scenarios/3rrr.toml",
        "scenarios/4rrr.toml",
        "scenarios/prrr_2rrr.toml",
    ]
    .iter()
    .map(|p| Scenario::from_file(p).expect("bundled scenario"))
    .collect();
    let mut g = c.benchmark_group("collision");
    g.sample_size(10);
    g.bench_function("default sweep, all three mechanisms", |b| {
        b.iter(|| {
            for s in &scenarios {
                let r = collision::validate_scenario(s).expect("sweep");
                std::hint::black_box(r.feasible.len());
            }
        })
    });
    for s in &scenarios {
        g.bench_function(format!("default sweep, {}", s.name), |b| {
            b.iter(|| {
                std::hint::black_box(collision::validate_scenario(s).expect("sweep").rows.len())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
