//! The command line on scenarios with legs of other kinds: each bad input exits 2 with one
//! `error:` line naming the file, the leg and the field, and writes no output; every command
//! (`energy`, `simulate`, `collisions`, `torques`) runs a 3PRR and writes its files; a leg with
//! several actuated joints is refused the same way when its list is wrong.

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

fn bundled(name: &str) -> String {
    std::fs::read_to_string(workspace().join(format!("scenarios/{name}.toml"))).expect("read")
}

#[test]
fn bad_kind_input_exits_2_with_one_line_and_no_output_folder() {
    let prr = bundled("3prr");
    let cases: [(&str, String, &[&str]); 5] = [
        (
            "kind.toml",
            prr.replacen("joints = \"PRR\"", "joints = \"PPR\"", 1),
            &[
                "legs[0].joints",
                "PPR",
                "\"RRR\", \"PRR\", \"RPR\", \"RRP\"",
            ],
        ),
        (
            "direction.toml",
            prr.replacen("direction = [1.0, 0.0]", "direction = [0.0, 0.0]", 1),
            &["legs[2].slider.direction", "zero"],
        ),
        (
            "order.toml",
            prr.replacen("stroke = [0.0, 0.65]", "stroke = [0.5, 0.1]", 1),
            &["legs[0].slider.stroke", "min < max"],
        ),
        (
            "leaves.toml",
            prr.replacen("stroke = [0.0, 0.65]", "stroke = [0.0, 0.3]", 1),
            &["legs[0].slider.stroke", "pose"],
        ),
        (
            "singular.toml",
            prr.replacen("length = 0.4\n", "length = 0.27\n", 1),
            &["legs[", "φ"],
        ),
    ];
    assert_refused(&prr, &cases);
}

/// Each case `(file, text, needles)` — `base` edited — written to a temporary file and given to
/// `validate`: exit 2, one `error:` line naming the file and containing every needle, and no
/// output folder.
fn assert_refused(base: &str, cases: &[(&str, String, &[&str])]) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut checked = 0;
    for (file, text, needles) in cases {
        assert_ne!(text, base, "{file}: the edit took");
        let path = tmp.path().join(file);
        std::fs::write(&path, text).expect("write");
        let out = tmp.path().join(format!("out-{file}"));
        let o = xtask(&[
            "validate",
            "--quiet",
            "--scenario",
            path.to_str().expect("utf-8"),
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{file}: {err}");
        assert!(err.starts_with("error: ") && err.contains(file), "{err}");
        for n in *needles {
            assert!(err.contains(n), "{file}: `{n}` missing: {err}");
        }
        assert!(!out.exists(), "{file}: an output folder was written");
        checked += 1;
    }
    assert_eq!(checked, cases.len());
}

/// The rows of a CSV file: its header and its records, split on commas (the files here hold
/// numbers and plain names only).
fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("read csv");
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<String>>());
    let header = lines.next().expect("a header");
    (header, lines.collect())
}

#[test]
fn every_command_runs_a_3prr_and_writes_its_files() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let s = |p: &Path| p.to_str().expect("utf-8").to_string();
    // Two states: one at rest without gravity (every force is zero: nothing moves, nothing
    // weighs), one moving.
    let states = dir.join("states.csv");
    std::fs::write(
        &states,
        "x,y,phi,xd,yd,phid,xdd,ydd,phidd\n0,0,0,0,0,0,0,0,0\n0.05,0.02,0.1,0,0.1,0,0,1,0.5\n",
    )
    .expect("write states");
    let (energy, sim, col, torques) = (
        dir.join("energy.csv"),
        dir.join("sim"),
        dir.join("col"),
        dir.join("torques.csv"),
    );
    let runs: [Vec<String>; 4] = [
        vec!["energy".into(), "--out".into(), s(&energy)],
        vec!["simulate".into(), "--out".into(), s(&sim)],
        vec!["collisions".into(), "--out".into(), s(&col)],
        vec![
            "torques".into(),
            "--states".into(),
            s(&states),
            "--out".into(),
            s(&torques),
        ],
    ];
    for args in &runs {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        a.extend(["--scenario", "3prr"]);
        let o = xtask(&a);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}: {}",
            args[0],
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // The sweep: one row per cell of the scenario's sweep, every energy finite and positive
    // under the absolute accounting.
    let (head, rows) = csv_rows(&energy);
    let abs = head
        .iter()
        .position(|h| h == "energy_absolute_j")
        .expect("absolute energy column");
    assert_eq!(rows.len(), 7, "the 3prr sweep has 7 orientations");
    for r in &rows {
        let e: f64 = r[abs].parse().expect("a number");
        assert!(e.is_finite() && e > 0.0, "absolute energy {e}");
    }
    assert!(sim.join("3prr_series.csv").is_file());
    assert!(col.join("3prr.csv").is_file());
    // The torques table names slider forces in N and positions in m; at rest without gravity
    // every force is zero, and each carriage sits inside its stroke [0, 0.65] m.
    let (head, rows) = csv_rows(&torques);
    for i in 1..=3 {
        for h in [format!("f_{i}_n"), format!("q_act_{i}_m")] {
            assert!(head.contains(&h), "`{h}` missing from {head:?}");
        }
    }
    assert!(head.iter().all(|h| !h.starts_with("tau_")), "{head:?}");
    let col_of = |name: &str| head.iter().position(|h| h == name).expect("column");
    assert_eq!(rows.len(), 2);
    let mut checked = 0;
    for i in 1..=3 {
        let f: f64 = rows[0][col_of(&format!("f_{i}_n"))]
            .parse()
            .expect("number");
        assert!(f.abs() < 1e-12, "force {f} N at rest");
        for r in &rows {
            let q: f64 = r[col_of(&format!("q_act_{i}_m"))].parse().expect("number");
            assert!((0.0..=0.65).contains(&q), "carriage {i} at {q} m");
            checked += 1;
        }
        let f: f64 = rows[1][col_of(&format!("f_{i}_n"))]
            .parse()
            .expect("number");
        assert!(
            f.is_finite() && f.abs() > 1e-6,
            "a moving platform needs a force: {f} N"
        );
    }
    assert_eq!(checked, 6);
}

#[test]
fn a_3prr_out_of_its_stroke_exits_2_from_every_command_and_writes_nothing() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path();
    let bad = dir.join("leaves.toml");
    let text = bundled("3prr").replacen("stroke = [0.0, 0.65]", "stroke = [0.0, 0.3]", 1);
    std::fs::write(&bad, text).expect("write");
    let states = dir.join("states.csv");
    std::fs::write(
        &states,
        "x,y,phi,xd,yd,phid,xdd,ydd,phidd\n0,0,0,0,0,0,0,0,0\n",
    )
    .expect("write states");
    let s = |p: &Path| p.to_str().expect("utf-8").to_string();
    let outs = [
        ("energy", dir.join("energy.csv")),
        ("simulate", dir.join("sim")),
        ("collisions", dir.join("col")),
        ("torques", dir.join("torques.csv")),
    ];
    let mut checked = 0;
    for (cmd, out) in &outs {
        let mut a = vec![
            cmd.to_string(),
            "--scenario".into(),
            s(&bad),
            "--out".into(),
            s(out),
        ];
        if *cmd == "torques" {
            a.extend(["--states".into(), s(&states)]);
        }
        let o = xtask(&a.iter().map(String::as_str).collect::<Vec<_>>());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{cmd}: {err}");
        assert!(
            err.starts_with("error: ")
                && err.contains("leaves.toml")
                && err.contains("slider.stroke"),
            "{cmd}: {err}"
        );
        assert!(!out.exists(), "{cmd}: {} was written", out.display());
        checked += 1;
    }
    assert_eq!(checked, outs.len());
}

/// A leg listing several actuated joints (`actuated_joints = [1, 2]`): a joint listed twice, a
/// joint index beyond the leg's three, both `actuated_joint` and `actuated_joints`, and a
/// passive leg with a list are each refused.
#[test]
fn bad_actuated_joints_exit_2_with_one_line_and_no_output_folder() {
    let good = std::fs::read_to_string(workspace().join("tests/data/3rrr_elbow_actuated.toml"))
        .expect("read the test scenario");
    let list = "actuated_joints = [1, 2]";
    assert_eq!(
        good.matches(list).count(),
        1,
        "the scenario lists leg 1's joints once"
    );
    let cases: [(&str, String, &[&str]); 4] = [
        (
            "duplicate.toml",
            good.replacen(list, "actuated_joints = [2, 2]", 1),
            &["legs[0].actuated_joints", "joint 2 is listed twice"],
        ),
        (
            "index.toml",
            good.replacen(list, "actuated_joints = [1, 4]", 1),
            &["legs[0].actuated_joints", "1, 2 or 3", "got 4"],
        ),
        (
            "both.toml",
            good.replacen(list, "actuated_joints = [1, 2]\nactuated_joint = 2", 1),
            &["legs[0].actuated_joints", "not both"],
        ),
        (
            "passive.toml",
            good.replacen("actuated = true\n#", "actuated = false\n#", 1),
            &["legs[0].actuated_joints", "actuated = false"],
        ),
    ];
    assert_refused(&good, &cases);
}

/// A guide asking for `motion = "optimal"` (`tests/data/prrr_2rrr_optimal.toml`): a bad
/// `range` exits 2 naming the file, the leg and the field, writing nothing; `validate` and
/// `energy` run it (exit 0), `energy` saying at which φ its δ(t) was chosen and writing one
/// row per orientation of its sweep.
#[test]
fn optimal_guide_runs_and_its_bad_range_is_refused() {
    let base = std::fs::read_to_string(workspace().join("tests/data/prrr_2rrr_optimal.toml"))
        .expect("read");
    let line = "range = [0.0, 0.6]\n";
    let cases: [(&str, String, &[&str]); 3] = [
        (
            "no_range.toml",
            base.replacen(line, "", 1),
            &["legs[2].guide.range", "missing"],
        ),
        (
            "outside.toml",
            base.replacen(line, "range = [0.35, 0.6]\n", 1),
            &["legs[2].guide.range", "offset"],
        ),
        (
            "fixed_range.toml",
            base.replacen(
                "motion = \"optimal\"\nknots = [0.0, 0.25, 0.5, 0.75, 1.0]\n",
                "motion = \"fixed\"\n",
                1,
            ),
            &["legs[2].guide.range", "fixed"],
        ),
    ];
    assert_refused(&base, &cases);
    let tmp = tempfile::tempdir().expect("tempdir");
    let file = workspace().join("tests/data/prrr_2rrr_optimal.toml");
    let file = file.to_str().expect("utf-8");
    let (rep, energy) = (tmp.path().join("rep"), tmp.path().join("energy.csv"));
    let s = |p: &Path| p.to_str().expect("utf-8").to_string();
    let o = xtask(&["validate", "--quiet", "--scenario", file, "--out", &s(&rep)]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(rep.join("prrr_2rrr_optimal/guide_knots.csv").is_file());
    let o = xtask(&["energy", "--scenario", file, "--out", &s(&energy)]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("guide δ(t) chosen by the least-energy optimiser at φ = 0.00°"),
        "{out}"
    );
    let (_, rows) = csv_rows(&energy);
    assert_eq!(rows.len(), 2, "the sweep's two orientations");
}
