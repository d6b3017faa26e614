use pkm_harness::calibration::{eval::*, objective::*, paper::*, params::*};
use pkm_harness::scenario::Scenario;
use std::time::Instant;
fn main() {
    let s3 = Scenario::from_file("scenarios/3rrr.toml").unwrap();
    let s4 = Scenario::from_file("scenarios/4rrr.toml").unwrap();
    let sp = Scenario::from_file("scenarios/prrr_2rrr.toml").unwrap();
    let t = Template::from_scenarios(&s3, &s4, &sp).unwrap();
    let table = PaperTable::from_file("data/paper_table2.csv").unwrap();
    let p = t.defaults; let d = t.default_discrete;
    println!("{:?}\n{:?}", p, d);
    let lines = 200;
    for fid in [Fidelity::Lines{nodes:5,line_steps:24,step_steps:8}, Fidelity::Lines{nodes:7,line_steps:48,step_steps:12}, Fidelity::Lines{nodes:9,line_steps:96,step_steps:16}] {
        let q = LineQuadrature::new(lines, t.raster.step, &fid).unwrap();
        let mut maxerr = [0.0f64;4];
        let (mut tf, mut tfull) = (0.0, 0.0);
        for c in table.cells.iter().step_by(5) {
            let m = t.mechanism(c.machine, &p, &d, c.delta).unwrap();
            let r = t.raster(c.machine, &p, c.phi());
            let a = Instant::now();
            let ef = cell_energies(&m, &r, t.profile, &fid, Some(&q)).unwrap();
            tf += a.elapsed().as_secs_f64();
            let a = Instant::now();
            let e = cell_energies(&m, &r, t.profile, &Fidelity::Full{dt: t.dt}, None).unwrap();
            tfull += a.elapsed().as_secs_f64();
            for k in 1..4 { maxerr[k] = maxerr[k].max((ef[k]/e[k]-1.0).abs()); }
            if c.phi_deg == 0.0 { println!("{} full {:?} fast {:?}", c.label(), e, ef); }
        }
        println!("{:?}: samples/cell {} maxrel {:?} fast {:.4}s full {:.4}s", fid, q.samples_per_cell(), maxerr, tf, tfull);
    }
    let mask = vec![true; table.cells.len()];
    let obj = Objective::new(t.clone(), &table, &mask, Fidelity::search_default(), Constraints::default()).unwrap();
    let a = Instant::now();
    for acc in pkm_harness::energy::Accounting::ALL { println!("{:?} {:?}", acc, obj.evaluate(&p, &d, acc)); }
    println!("4 evals {:.3}s", a.elapsed().as_secs_f64());
    let a = Instant::now();
    println!("{:?}", obj.feasibility(Block::Three, &p, &d)); println!("feas {:.4}s", a.elapsed().as_secs_f64());
}
