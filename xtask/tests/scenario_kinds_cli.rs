//! `cargo xtask validate` on scenarios with legs of other kinds: each bad input exits 2 with one
//! `error:` line naming the file, the leg and the field, and writes no output folder.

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
    let tmp = tempfile::tempdir().expect("tempdir");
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
    let mut checked = 0;
    for (file, text, needles) in &cases {
        assert_ne!(text, &prr, "{file}: the edit took");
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
