//! Calibration: closed-form time scale against brute force, recovery of known parameters from a
//! synthetic Table 2, and the held-out split never reading the held-out cells.

use pkm_harness::calibration::eval::{cell_energies, Fidelity};
use pkm_harness::calibration::fit::{self, FitConfig, SearchSpace, Silent};
use pkm_harness::calibration::objective::{best_log_offset, Constraints, Objective};
use pkm_harness::calibration::paper::{Machine, PaperCell, PaperTable};
use pkm_harness::calibration::params::{InertiaRef, ParamId, Template};
use pkm_harness::calibration::{self, heldout, CalibrationConfig};
use pkm_harness::model::energy::Accounting;
use pkm_harness::model::mechanism::Mechanism;
use pkm_harness::model::trajectory::Raster;
use pkm_harness::report::calibration as render;
use pkm_harness::scenario::Scenario;
use std::path::Path;
use std::time::Instant;

fn template() -> Template {
    let s = |n: &str| Scenario::from_file(format!("scenarios/{n}.toml")).expect("bundled scenario");
    Template::from_scenarios(&s("3rrr"), &s("4rrr"), &s("prrr_2rrr")).expect("template")
}

/// The bundled template on a coarse raster: 4 lines 0.05 m apart, dt 20 ms.
fn coarse_template() -> Template {
    let mut t = template();
    t.raster.step = 0.05;
    t.dt = 0.02;
    t
}

fn paper() -> PaperTable {
    PaperTable::from_file("data/paper_table2.csv").expect("Table 2")
}

/// With every duration (and dt) scaled by s, the energy of every accounting scales as 1/s²
/// (no gravity), and the closed-form s* = exp(mean ln(E/P) / 2) is the brute-force minimiser of
/// Σ ln²(E(s)/P) over a grid of s, each point a fresh run of the model.
#[test]
fn closed_form_time_scale_matches_brute_force() {
    let t = coarse_template();
    let p = t.defaults;
    let d = t.default_discrete;
    let acc = Accounting::NoRegeneration;
    // A small case: the 3RRR at three orientations, with made-up targets of different ratios.
    let phis = [0.0_f64, 30.0, 60.0];
    let targets = [3.0, 2.2, 1.9];
    let energy_at = |s: f64, phi: f64| {
        let m = t.mechanism(Machine::ThreeRrr, &p, &d, None).unwrap();
        let mut r = t.raster(Machine::ThreeRrr, &p, phi.to_radians());
        r.horizontal_duration *= s;
        r.vertical_duration *= s;
        cell_energies(&m, &r, t.profile, &Fidelity::Full { dt: t.dt * s }, None).unwrap()
    };
    let e1: Vec<_> = phis.iter().map(|&f| energy_at(1.0, f)).collect();
    // Physics: E(s) s² = E(1) for every accounting but net (≈ 0).
    for (&f, e) in phis.iter().zip(&e1) {
        let e2 = energy_at(1.7, f);
        for a in [
            Accounting::Absolute,
            Accounting::NoRegeneration,
            Accounting::SharedBus,
        ] {
            let k = a.index();
            assert!(
                (e2[k] * 1.7 * 1.7 / e[k] - 1.0).abs() < 1e-9,
                "{a:?}: {} vs {}",
                e2[k] * 2.89,
                e[k]
            );
        }
    }
    let r: Vec<f64> = e1
        .iter()
        .zip(&targets)
        .map(|(e, p)| (e[acc.index()] / p).ln())
        .collect();
    let (mean, ss) = best_log_offset(&r);
    let s_star = (0.5 * mean).exp();
    // Brute force over s around s*.
    let grid: Vec<f64> = (0..=60).map(|i| s_star * (0.7 + 0.01 * i as f64)).collect();
    let obj = |s: f64| -> f64 {
        phis.iter()
            .zip(&targets)
            .map(|(&f, p)| (energy_at(s, f)[acc.index()] / p).ln().powi(2))
            .sum()
    };
    let vals: Vec<f64> = grid.iter().map(|&s| obj(s)).collect();
    let (ibest, _) = vals
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    assert!(
        (grid[ibest] / s_star - 1.0).abs() <= 0.0051,
        "brute force s = {} vs closed form {s_star}",
        grid[ibest]
    );
    // The closed-form residual equals the model's objective at s*, and no grid point beats it.
    assert!((obj(s_star) - ss).abs() < 1e-9 * (1.0 + ss));
    assert!(vals.iter().all(|&v| v >= ss - 1e-12));
}

fn synthetic_table(
    t: &Template,
    truth: &pkm_harness::calibration::params::Params,
    s: f64,
) -> PaperTable {
    let d = t.default_discrete;
    let cells = [0.0, 10.0, 20.0, 30.0, 45.0, 60.0, 70.0, 80.0, 90.0]
        .iter()
        .map(|&phi| {
            let m = t.mechanism(Machine::ThreeRrr, truth, &d, None).unwrap();
            let r = t.raster(Machine::ThreeRrr, truth, f64::to_radians(phi));
            let e = cell_energies(&m, &r, t.profile, &Fidelity::Full { dt: t.dt }, None).unwrap();
            PaperCell {
                machine: Machine::ThreeRrr,
                phi_deg: phi,
                delta: None,
                energy: e[Accounting::NoRegeneration.index()] / (s * s),
            }
        })
        .collect();
    PaperTable { cells }
}

/// A synthetic Table 2 made by the model from known parameters and a known time scale is fitted
/// back: the parameters, the time scale and a zero objective are recovered.
#[test]
fn recovers_known_parameters_from_a_synthetic_table() {
    let t = coarse_template();
    let mut truth = t.defaults;
    truth.set(ParamId::BaseRadius3, 0.46);
    truth.set(ParamId::PlatformRadius3, 0.125);
    truth.set(ParamId::CentreY3, 0.03);
    let s_true = 1.3;
    let table = synthetic_table(&t, &truth, s_true);
    let mask = vec![true; table.cells.len()];
    let obj = Objective::new(
        t.clone(),
        &table,
        &mask,
        Fidelity::Full { dt: t.dt },
        Constraints::default(),
    )
    .unwrap();
    let mut space = SearchSpace::full(&obj);
    space.free = vec![
        ParamId::BaseRadius3,
        ParamId::PlatformRadius3,
        ParamId::CentreY3,
    ];
    space.modes3 = vec![t.default_discrete.modes3];
    space.inertia_refs = vec![t.default_discrete.inertia_ref];
    space.accountings = vec![Accounting::NoRegeneration];
    let cfg = FitConfig {
        screen_starts: 6,
        candidates: 1,
        polish_starts: 2,
        max_iters: 300,
        restarts: 2,
        screen_fidelity: Fidelity::Full { dt: t.dt },
        ..FitConfig::default()
    };
    let res = fit::fit(&obj, &space, &cfg, &Silent).unwrap();
    let b = &res.best;
    assert!(b.score.objective < 1e-8, "objective {}", b.score.objective);
    for id in &space.free {
        assert!(
            (b.params.get(*id) - truth.get(*id)).abs() < 2e-3,
            "{}: fitted {} vs true {}",
            id.name(),
            b.params.get(*id),
            truth.get(*id)
        );
    }
    assert!((b.score.time_scale() / s_true - 1.0).abs() < 1e-3);
}

fn tiny_fit_config() -> FitConfig {
    FitConfig {
        screen_starts: 2,
        candidates: 1,
        polish_starts: 1,
        max_iters: 15,
        restarts: 0,
        ..FitConfig::default()
    }
}

/// The held-out split never reads a held-out cell: with every (P)RRR+2RRR energy poisoned
/// (NaN, negative, huge) the fit on the 3RRR and 4RRR columns is bit-for-bit the clean one. A
/// fit that looked at a poisoned cell would change, or fail on the NaN.
#[test]
fn heldout_fit_never_touches_heldout_cells() {
    let t = coarse_template();
    let clean = paper();
    let mut poisoned = clean.clone();
    for (k, c) in poisoned.cells.iter_mut().enumerate() {
        if c.machine == Machine::Prrr2Rrr {
            c.energy = match k % 3 {
                0 => f64::NAN,
                1 => -1.0,
                _ => 1e300,
            };
        }
    }
    let mask = heldout::heldout_fit_mask(&clean);
    assert_eq!(mask.iter().filter(|m| **m).count(), 18);
    let run = |table: &PaperTable| {
        let obj = Objective::new(
            t.clone(),
            table,
            &mask,
            Fidelity::search_default(),
            Constraints::default(),
        )
        .expect("held-out cells are not read");
        let mut space = SearchSpace::full(&obj);
        space.modes3.truncate(2);
        space.modes4.truncate(2);
        space.inertia_refs = vec![[InertiaRef::Com, InertiaRef::Proximal]];
        assert_eq!(space.guides.len(), 1, "no guide choice without (P)RRR data");
        fit::fit(&obj, &space, &tiny_fit_config(), &Silent).unwrap()
    };
    let a = run(&clean);
    let b = run(&poisoned);
    assert!(a.best.score.objective.is_finite());
    assert_eq!(a.best.params, b.best.params);
    assert_eq!(a.best.discrete, b.best.discrete);
    assert_eq!(
        a.best.score.objective.to_bits(),
        b.best.score.objective.to_bits()
    );
    // The poison is live: fitting a poisoned cell is refused.
    let all = heldout::all_mask(&poisoned);
    assert!(Objective::new(
        t.clone(),
        &poisoned,
        &all,
        Fidelity::search_default(),
        Constraints::default()
    )
    .is_err());
}

/// End to end on a coarse raster: both fits, the report renders, and every fitted scenario file
/// loads as an ordinary scenario whose energy is the report's model energy.
#[test]
fn pipeline_renders_and_fitted_scenarios_reproduce_the_report() {
    let t = coarse_template();
    let table = paper();
    let mut cfg = CalibrationConfig::new(Path::new("."));
    cfg.fit = tiny_fit_config();
    cfg.profile_points = 3;
    let rep = calibration::run(&cfg, &table, t, &Silent, Instant::now()).unwrap();
    let md = render::markdown(&rep);
    assert!(md.contains("## Calibration"));
    assert!(!md.contains("NaN"));
    let csv = String::from_utf8(render::cells_csv(&rep).unwrap()).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 72);
    let h = rep.heldout.as_ref().unwrap();
    assert!(h.held_out.is_some());
    assert_eq!(h.cells.iter().filter(|c| c.fitted).count(), 18);
    let f = rep.primary().unwrap();
    for (name, text) in render::fitted_scenarios(&rep, f) {
        let path = Path::new("scenarios/fitted").join(&name);
        let sc = Scenario::from_toml(&text, &path).unwrap();
        let machine = Machine::parse(sc.paper_column.as_deref().unwrap()).unwrap();
        let row = f.cells.iter().find(|c| c.cell.machine == machine).unwrap();
        let model = sc.mechanism_at(row.cell.delta).unwrap();
        let traj = sc.trajectory.with_phi(row.cell.phi()).build().unwrap();
        let mut data = pkm_harness::model::Data::new(&model);
        let e = pkm_harness::model::energy::trajectory_energy(&model, &traj, &mut data).unwrap();
        let want = row.model.unwrap();
        let got = e.energy[sc.accounting.index()];
        assert!((got / want - 1.0).abs() < 1e-6, "{name}: {got} vs {want}");
    }
}

/// What a recording collision check saw: per call, the machine, the φ of every cell (°) and the
/// violation it returned.
type Seen = std::sync::Arc<std::sync::Mutex<Vec<(Machine, Vec<f64>, f64)>>>;

/// The collision constraint as the command line wires it, with at most `max_layers` levels, each
/// call recorded in `seen`.
fn recording_check(
    max_layers: usize,
    seen: Seen,
) -> impl Fn(Machine, &[(Mechanism, Raster)]) -> f64 + Send + Sync {
    use pkm_harness::calibration::objective::grid_poses;
    use pkm_harness::engines::collision::Overlaps;
    let s = |n: &str| Scenario::from_file(format!("scenarios/{n}.toml")).unwrap();
    let specs = [
        (Machine::ThreeRrr, s("3rrr").collision),
        (Machine::FourRrr, s("4rrr").collision),
        (Machine::Prrr2Rrr, s("prrr_2rrr").collision),
    ];
    move |m: Machine, cells: &[(Mechanism, Raster)]| -> f64 {
        let spec = &specs.iter().find(|x| x.0 == m).unwrap().1;
        let mut o = Overlaps::new(cells[0].0.n_legs()).unwrap();
        for (model, raster) in cells {
            o.add(model, spec, &grid_poses(raster, 5)).unwrap();
        }
        let v = o.verdict(max_layers).violation / spec.distal_width;
        let phis = cells.iter().map(|(_, r)| r.phi.to_degrees()).collect();
        seen.lock().unwrap().push((m, phis, v));
        v
    }
}

/// The check was asked once per machine, with every Table-2 cell of that machine (δ included),
/// and found each collision-free.
fn assert_one_clear_call_per_machine(seen: &Seen, table: &PaperTable) {
    let calls = seen.lock().unwrap();
    let mut machines: Vec<Machine> = calls.iter().map(|c| c.0).collect();
    machines.sort();
    assert_eq!(
        machines,
        vec![Machine::ThreeRrr, Machine::FourRrr, Machine::Prrr2Rrr],
        "one call per machine"
    );
    for (m, phis, v) in calls.iter() {
        let want: Vec<f64> = table
            .cells
            .iter()
            .filter(|c| c.machine == *m)
            .map(|c| c.phi_deg)
            .collect();
        assert_eq!(phis.len(), want.len(), "{m:?}: every cell, δ included");
        assert!(phis.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-9));
        assert_eq!(*v, 0.0);
    }
}

/// The collision constraint as the command line wires it: the collision module's layered
/// verdict over the singularity check's pose grid. The check is asked once per machine with
/// every cell of that machine (one build serves every φ and δ); with the bundled geometry it
/// passes at the bundled three levels and adds 10 × its graded violation to the penalty when
/// only one level is allowed.
#[test]
fn collision_check_judges_each_machine_once_over_all_its_cells() {
    use pkm_harness::calibration::objective::{Block, CollisionCheck};
    use std::sync::Arc;

    let t = coarse_template();
    let table = paper();
    let mask = heldout::all_mask(&table);
    let (p, d) = (t.defaults, t.default_discrete);
    let objective = |c: Option<Arc<dyn CollisionCheck>>| {
        let constraints = Constraints {
            collision: c,
            ..Constraints::default()
        };
        Objective::new(
            t.clone(),
            &table,
            &mask,
            Fidelity::search_default(),
            constraints,
        )
        .unwrap()
    };
    let penalty = |o: &Objective| {
        [Block::Three, Block::Four].map(|b| {
            let (x, ok) = o.feasibility(b, &p, &d);
            assert!(ok);
            x
        })
    };
    let none = penalty(&objective(None));
    let seen: Seen = Arc::default();
    let three = objective(Some(Arc::new(recording_check(3, seen.clone()))));
    assert_eq!(
        penalty(&three),
        none,
        "three levels clear the bundled machines"
    );
    assert_one_clear_call_per_machine(&seen, &table);
    let at_fit = three.collision_at(&p, &d);
    assert_eq!(at_fit.len(), 3);
    assert!(at_fit.iter().all(|c| c.violation == Some(0.0)));
    // One level: the crossing distal links of every machine count, graded.
    let seen1: Seen = Arc::default();
    let one = penalty(&objective(Some(Arc::new(recording_check(
        1,
        seen1.clone(),
    )))));
    let calls = seen1.lock().unwrap();
    let sum = |b: Block| -> f64 { calls.iter().filter(|c| b.contains(c.0)).map(|c| c.2).sum() };
    assert!(calls.iter().all(|c| c.2 > 0.0));
    for (k, b) in [Block::Three, Block::Four].into_iter().enumerate() {
        assert!((one[k] - none[k] - 10.0 * sum(b)).abs() < 1e-9 * one[k].max(1.0));
    }
}

/// The template reads leg 1 and places the others by symmetry: a scenario whose other legs
/// differ (a moved base joint, a different link) is refused with an error naming the file and
/// the leg, instead of being silently replaced by the symmetric machine.
#[test]
fn asymmetric_template_is_refused() {
    let s = |n: &str| Scenario::from_file(format!("scenarios/{n}.toml")).expect("bundled scenario");
    let (s3, s4, sp) = (s("3rrr"), s("4rrr"), s("prrr_2rrr"));
    let mut moved = s3.clone();
    moved.mechanism.legs[2].base.x += 0.01;
    let e = Template::from_scenarios(&moved, &s4, &sp)
        .expect_err("a moved base joint must be refused")
        .to_string();
    assert!(
        e.contains("3rrr.toml") && e.contains("leg 3") && e.contains("base joint"),
        "{e}"
    );
    let mut relinked = s4.clone();
    relinked.mechanism.legs[1].distal.mass *= 2.0;
    let e = Template::from_scenarios(&s3, &relinked, &sp)
        .expect_err("a different link must be refused")
        .to_string();
    assert!(
        e.contains("4rrr.toml") && e.contains("leg 2") && e.contains("links"),
        "{e}"
    );
    let t = Template::from_scenarios(&s3, &s4, &sp).expect("the bundled machines are symmetric");
    assert_eq!(
        t.accounting, s3.accounting,
        "the baseline accounting is the scenario's"
    );
}
