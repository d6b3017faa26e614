//! `validate` on the test scenario with two actuators in one leg
//! (`tests/data/3rrr_elbow_actuated.toml`): every check passes, and each of the four actuators,
//! the elbow's included, has its own torque checks.

use pkm_harness::report::Silent;
use pkm_harness::{validate, ValidateOptions};
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn validate_passes_on_the_elbow_actuated_3rrr() {
    let name = "3rrr_elbow_actuated";
    let opts = ValidateOptions {
        write: false,
        ..ValidateOptions::new(
            vec![root().join("tests/data").join(format!("{name}.toml"))],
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
