use pkm_harness::optimum::*;
use pkm_harness::scenario::Scenario;
use pkm_harness::energy::Accounting;
fn main() {
    let sc = Scenario::from_file("scenarios/prrr_2rrr.toml").unwrap();
    let (spec, _) = coarse_trajectory(&sc.trajectory);
    let t = std::time::Instant::now();
    for p in [80.0f64, 85.0, 90.0, 95.0, 100.0, 110.0, 120.0] {
        for d in [0.2, 0.25, 0.3] {
            print!("{p} {d} {:?}  ", energy_at(&sc, &spec, Accounting::NoRegeneration, &always, p.to_radians(), Some(d)));
        }
        println!();
    }
    println!("{:?}", t.elapsed()/21);
}
