//! `cargo xtask validate` as a user runs it: exit codes (0 pass, 1 a check failed, 2 bad input),
//! the lines it prints, and nothing written on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask sits in the workspace")
        .to_path_buf()
}

fn xtask(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .current_dir(workspace())
        .output()
        .expect("run xtask")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn passing_scenario_exits_0_and_writes_the_report() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = xtask(&[
        "validate",
        "--scenario",
        "tests/data/small.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    // Not a terminal: quiet, no check lines, only the summary.
    let s = text(&o.stdout);
    assert!(s.contains(" passed, 0 failed"), "{s}");
    assert!(!s.contains("PASS "), "{s}");
    assert!(out.join("README.md").is_file());
}

#[test]
fn wrong_mass_exits_1_naming_the_torque_check() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = xtask(&[
        "validate",
        "--quiet",
        "--scenario",
        "tests/data/small_wrong_mass.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let s = text(&o.stdout);
    assert!(s.contains("failing checks:"), "{s}");
    let failing = s.split("failing checks:").nth(1).unwrap_or("");
    assert!(
        failing.contains("FAIL") && failing.contains("torque rel. max error"),
        "{s}"
    );
    assert!(failing.contains("small_wrong_mass"), "{s}");
    // The report is still written, saying FAIL.
    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    assert!(readme.contains("**Verdict: FAIL.**"));
}

fn assert_bad_input(args: &[&str], out: &Path, needle: &str) {
    let o = xtask(args);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    let err = text(&o.stderr);
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one-line error expected: {err}"
    );
    assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
    assert!(!out.join("README.md").exists(), "a report was written");
}

#[test]
fn bad_input_exits_2_with_one_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = out.to_str().unwrap();
    assert_bad_input(
        &["validate", "--scenario", "no_such_scenario", "--out", o],
        &out,
        "no_such_scenario",
    );
    assert!(!out.exists());
    let bad = tmp.path().join("broken.toml");
    std::fs::write(&bad, "name = 3\n").unwrap();
    assert_bad_input(
        &["validate", "--scenario", bad.to_str().unwrap(), "--out", o],
        &out,
        "broken.toml",
    );
    assert!(!out.exists());
    let blocker = tmp.path().join("a_file");
    std::fs::write(&blocker, "x").unwrap();
    let under = blocker.join("reports");
    assert_bad_input(
        &[
            "validate",
            "--scenario",
            "tests/data/small.toml",
            "--out",
            under.to_str().unwrap(),
        ],
        &under,
        "a_file",
    );
}

#[test]
fn help_documents_the_flags() {
    let o = xtask(&["validate", "--help"]);
    assert_eq!(o.status.code(), Some(0));
    let s = text(&o.stdout);
    for f in [
        "--scenario",
        "--out",
        "--quiet",
        "--full",
        "--paper-table",
        "--fitted",
        "--no-fitted",
    ] {
        assert!(s.contains(f), "{f} missing from --help: {s}");
    }
    // Every subcommand answers --help.
    for sub in ["torques", "energy", "simulate", "collisions", "calibrate"] {
        let o = xtask(&[sub, "--help"]);
        assert_eq!(o.status.code(), Some(0), "{sub} --help");
        assert!(text(&o.stdout).contains("Usage:"), "{sub} --help");
    }
}

#[test]
fn simulate_writes_the_series_and_fails_on_a_wrong_mass() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    let o = xtask(&[
        "simulate",
        "--scenario",
        "tests/data/small.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stdout));
    let csv = std::fs::read_to_string(out.join("small_series.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("run,t,sample,boundary,tau_analytic_1,tau_measured_1"));
    // One row per sample of each run: the motion-driven and the open-loop run.
    assert!(csv.lines().any(|l| l.starts_with("motion,")));
    assert!(csv.lines().any(|l| l.starts_with("open-loop,")));
    let o = xtask(&[
        "simulate",
        "--scenario",
        "tests/data/small_wrong_mass.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("[FAIL] small_wrong_mass actuator 1 torque rel. max error"));
}
