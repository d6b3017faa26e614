//! Simulation settings that certify themselves (`pkm_harness::agreement::study`): the order of
//! accuracy on a hand-checkable case, the convergence study reaching a tolerance the defaults
//! miss, an unreachable tolerance ending in a one-line error, and `validate` at default
//! settings on machines nobody tuned for.

use nalgebra::Vector2;
use pkm_harness::agreement::benchmarks::observed_order;
use pkm_harness::agreement::study::{self, certify};
use pkm_harness::agreement::{simulation::checks, CheckKind};
use pkm_harness::mechanism::Link;
use pkm_harness::report::Silent;
use pkm_harness::scenario::simulation::Study;
use pkm_harness::scenario::Scenario;
use pkm_harness::simulation::{self, link::drive_link};
use pkm_harness::trajectory::Profile;
use pkm_harness::{validate, ValidateOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bundled(name: &str) -> Scenario {
    Scenario::from_file(root().join("scenarios").join(format!("{name}.toml")))
        .expect("bundled scenario loads")
}

/// Largest interior |τ − I_O θ̈| / peak of a single link driven on a quintic at step `dt`.
fn single_link_error(dt: f64) -> f64 {
    let l = Link {
        length: 0.4,
        mass: 7.0067,
        com: 0.2,
        inertia: 0.0779,
    };
    let (th0, dth, tt) = (0.3, 1.2, 0.5);
    let prof = |t: f64| Profile::Quintic.eval((t / tt).clamp(0.0, 1.0));
    let acc = |t: f64| dth * prof(t).2 / (tt * tt);
    let n = (tt / dt).round() as usize;
    let i_o = l.inertia + l.mass * l.com * l.com;
    let spec = pkm_harness::scenario::SimulationSpec::default();
    let tau = drive_link(
        &l,
        Vector2::zeros(),
        |t| th0 + dth * prof(t).0,
        |t| dth * prof(t).1 / tt,
        n + 1,
        dt,
        &spec,
    )
    .expect("single link runs");
    let peak = (0..=n)
        .map(|k| (i_o * acc(k as f64 * dt)).abs())
        .fold(0.0, f64::max);
    // Interior: the end samples carry the O(dt) jerk jump of the rest-to-rest quintic.
    let e = tau
        .iter()
        .enumerate()
        .take(n - 1)
        .skip(2)
        .map(|(k, t)| (t - i_o * acc(k as f64 * dt)).abs() / peak)
        .fold(0.0, f64::max);
    assert!(n > 100 && e > 0.0, "{n} samples, error {e:e}");
    e
}

#[test]
fn order_of_accuracy_on_a_single_link_quintic_is_two() {
    // τ = I_O θ̈ by hand; the hard motor's second difference leaves (dt²/12) I_O θ⁗.
    let pairs: Vec<(f64, f64)> = [2e-3, 1e-3, 5e-4]
        .iter()
        .map(|&dt| (dt, single_link_error(dt)))
        .collect();
    let p = observed_order(&pairs);
    assert!(
        (p - 2.0).abs() <= 0.1,
        "observed order {p:.3} from {pairs:?}"
    );
}

#[test]
fn study_reaches_a_tolerance_the_defaults_miss() {
    let mut sc = bundled("3rrr");
    sc.simulation.duration = 0.6;
    sc.simulation.torque_rel_max = 1e-6;
    // At the starting settings (the trajectory's 1 ms) the tightened check fails.
    let fixed = simulation::validate_scenario(&sc).expect("runs");
    let name = "actuator 1 torque rel. max error";
    let at_start = checks(&fixed)
        .into_iter()
        .find(|c| c.name == name)
        .expect("torque check");
    assert!(
        !at_start.passed(),
        "{name} already passes: {:e}",
        at_start.value
    );
    let c = certify(&sc).expect("the study reaches the tolerance");
    let failed: Vec<String> = checks(&c.report)
        .iter()
        .filter(|c| c.kind == CheckKind::Agreement && !c.passed())
        .map(|c| format!("{} = {:e} > {:e}", c.name, c.value, c.tolerance))
        .collect();
    assert!(failed.is_empty(), "after the study: {failed:?}");
    assert!(c.levels.len() >= 2, "no refinement: {:?}", c.levels);
    assert!(c.levels.len() <= 5, "{:?}", c.levels);
    assert!(c.settings().dt < 1e-3, "{:?}", c.settings());
    // Predicted from the measured order, not halved blindly: 1 ms / a whole number.
    let m = 1e-3 / c.settings().dt;
    assert!((m - m.round()).abs() < 1e-9, "dt {} s", c.settings().dt);
    // The budget: every scored quantity has one, the torque's is discretisation-dominated
    // and its observed order checked.
    assert!(c.budget.len() >= 10);
    let b = c
        .budget
        .iter()
        .find(|b| b.name == name)
        .expect("budget row");
    assert!(b.discretisation > b.solver, "{b:?}");
    let order = study::checks(&c);
    assert_eq!(order.len(), 1);
    assert!(order[0].passed(), "{:?}", order[0]);
}

#[test]
fn unreachable_tolerance_ends_with_an_error_naming_the_quantity() {
    let mut sc = bundled("3rrr");
    sc.simulation.duration = 0.3;
    sc.simulation.torque_rel_max = 1e-12;
    sc.simulation.study = Some(Study {
        min_dt: Some(1e-4),
        ..Study::default()
    });
    let t0 = std::time::Instant::now();
    let e = certify(&sc).expect_err("1e-12 is out of reach at dt ≥ 1e-4 s");
    let msg = e.to_string();
    assert!(
        msg.contains("3rrr")
            && msg.contains("torque rel. max error")
            && msg.contains("simulation.settings")
            && msg.contains("min_dt")
            && !msg.contains('\n'),
        "{msg}"
    );
    // Not a hang: the study gives up at the first settings whose budget shows it.
    assert!(t0.elapsed().as_secs() < 120, "{:?}", t0.elapsed());
}

#[test]
fn fixed_settings_run_as_given_and_still_get_a_budget() {
    let mut sc = bundled("3rrr");
    sc.simulation.duration = 0.3;
    sc.simulation.study = None;
    let c = certify(&sc).expect("runs");
    assert!(!c.auto);
    assert_eq!(c.levels.len(), 1);
    assert_eq!(c.settings().dt, 1e-3);
    assert_eq!(c.coarse.dt, 2e-3);
    assert_eq!(c.fewer.pgs, sc.simulation.pgs_iterations / 2);
    assert!(!c.budget.is_empty());
}

/// Machines nobody tuned the defaults for, all at default `[simulation]` settings.
const HIDDEN: [&str; 3] = ["asym_4rrr", "mixed_modes_3rrr", "heavy_4rrr"];

#[test]
fn validate_passes_at_default_settings_on_untuned_machines() {
    validate_passes_on(&HIDDEN);
}

#[test]
fn validate_passes_at_default_settings_on_a_5rrr() {
    validate_passes_on(&["five_rrr"]);
}

/// The test machine with two actuators in one leg (`tests/data/3rrr_elbow_actuated.toml`, leg
/// 1's elbow actuated too) at default settings: every check passes, and each of the four
/// actuators, the elbow's included, has its own torque checks.
#[test]
fn validate_passes_at_default_settings_on_an_elbow_actuated_3rrr() {
    let name = "3rrr_elbow_actuated";
    let v = validate_passes_on(&[name]);
    let checks = v.report.checks();
    for a in 1..=4 {
        let label = format!("actuator {a} torque rel. max error");
        let n = checks
            .iter()
            .filter(|c| c.scenario == name && c.name == label)
            .count();
        assert_eq!(n, 1, "{label}");
    }
    assert!(
        !checks
            .iter()
            .any(|c| c.scenario == name && c.name.starts_with("actuator 5")),
        "four actuators, four effort slots"
    );
}

/// `validate` on the `tests/data` scenarios `names` passes, with torque checks for every one;
/// returns the run for further checks.
fn validate_passes_on(names: &[&str]) -> pkm_harness::Validation {
    let opts = ValidateOptions {
        write: false,
        ..ValidateOptions::new(
            names
                .iter()
                .map(|s| root().join("tests/data").join(format!("{s}.toml")))
                .collect(),
            "unused",
            root().join("data/paper_table2.csv"),
        )
    };
    let v = validate(&opts, &Silent).expect("validate runs");
    let checks = v.report.checks();
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| c.fails_run())
        .map(|c| {
            format!(
                "{}: {} = {:e} > {:e} ({})",
                c.scenario, c.name, c.value, c.tolerance, c.detail
            )
        })
        .collect();
    assert!(failed.is_empty(), "failed:\n{}", failed.join("\n"));
    for &s in names {
        let n = checks
            .iter()
            .filter(|c| c.scenario == s && c.name.contains("torque rel. max error"))
            .count();
        assert!(n >= 3, "{s}: only {n} torque checks");
    }
    v
}

#[test]
fn settings_field_is_validated() {
    let full = std::fs::read_to_string(root().join("scenarios/3rrr.toml")).expect("read");
    let base = &full[..full.find("\n[simulation]").unwrap_or(full.len())];
    let with = |sim: &str| {
        Scenario::from_toml(
            &format!("{base}\n[simulation]\n{sim}\n"),
            Path::new("x.toml"),
        )
    };
    let auto = with("dt = 0.0005").expect("accepted");
    let st = auto.simulation.study.expect("auto is the default");
    assert!(
        !st.dt && st.pgs && st.split_pgs,
        "a written dt is kept: {st:?}"
    );
    let fixed = with("settings = \"fixed\"").expect("accepted");
    assert_eq!(fixed.simulation.study, None);
    let e = with("settings = \"sometimes\"").expect_err("rejected");
    assert!(e.to_string().contains("simulation.settings"), "{e}");
    let e = with("settings = \"fixed\"\nmax_refinements = 3").expect_err("rejected");
    assert!(e.to_string().contains("simulation.max_refinements"), "{e}");
    let e = with("min_dt = -1.0").expect_err("rejected");
    assert!(e.to_string().contains("simulation.min_dt"), "{e}");
}
