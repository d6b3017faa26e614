//! `cargo xtask validate` on a scenario whose leg lists several actuated joints
//! (`actuated_joints = [1, 2]`): a joint listed twice, a joint index beyond the leg's three and
//! both `actuated_joint` and `actuated_joints` each exit 2 with one `error:` line naming the
//! file, the leg and the field, and write no output folder.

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

#[test]
fn bad_actuated_joints_exit_2_with_one_line_and_no_output_folder() {
    let tmp = tempfile::tempdir().expect("tempdir");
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
    let mut checked = 0;
    for (file, text, needles) in &cases {
        assert_ne!(text, &good, "{file}: the edit took");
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
