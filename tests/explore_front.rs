//! Design studies through the pipeline above pkm-explore: a front design run through the full
//! validation, and the validation report's design-study section rendered from a screening.

use pkm_explore::design;
use pkm_explore::shard::{self, ShardId};
use pkm_explore::study::Standing;
use pkm_explore::{merge, MergeOptions, Space};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A 40-design space over the bundled (P)RRR+2RRR, with the 3RRR and the 4RRR as references.
fn space(dir: &Path) -> Space {
    let sc = root().join("scenarios");
    let text = format!(
        r#"name = "t"
template = "{}"
objectives = ["energy", "conditioning"]
references = ["{}", "{}"]

[sampling]
method = "sobol"
designs = 40
seed = 7

[parameters]
base_radius = [0.45, 0.55]
platform_radius = [0.08, 0.12]
phi_deg = [0.0, 60.0]
delta = [-0.2, 0.2]

[screening]
dt = 0.01
groups = 5
error_sample = 2

[validation]
designs = 1
paper_table = "{}"
"#,
        sc.join("prrr_2rrr.toml").display(),
        sc.join("3rrr.toml").display(),
        sc.join("4rrr.toml").display(),
        root().join("data/paper_table2.csv").display()
    );
    let p = dir.join("space.toml");
    std::fs::write(&p, text).expect("write space");
    Space::from_file(&p).expect("space")
}

/// `pkm_harness::validate` on one front design's scenario file, as a verdict line.
fn validate_front(scenario: &Path, paper_table: &Path, out: &Path) -> String {
    let opts = pkm_harness::ValidateOptions::new(vec![scenario.to_path_buf()], out, paper_table);
    match pkm_harness::validate(&opts, &pkm_harness::report::Silent) {
        Ok(v) => format!("{} checks, passed: {}", v.report.checks().len(), v.passed()),
        Err(e) => format!("error: {e}"),
    }
}

/// The front's designs are scenario files `validate` accepts: one is run through the full
/// validation and its report written.
#[test]
fn front_design_runs_through_the_full_validation() {
    let tmp = tempfile::tempdir().expect("tmp");
    let space = space(tmp.path());
    let out = tmp.path().join("out");
    shard::run_shard(&space, ShardId::new(0, 1, "t").expect("id"), &out).expect("shard");
    let m = merge(&out, &MergeOptions::default(), &validate_front).expect("merge");
    assert_eq!(m.study.validated.len(), 1);
    let v = &m.study.validated[0];
    assert!(!v.verdict.starts_with("error"), "{}", v.verdict);
    let name = design::scenario_name("t", v.design);
    assert!(out
        .join("validation")
        .join(&name)
        .join("README.md")
        .is_file());
    let summary = std::fs::read_to_string(out.join("summary.md")).expect("summary");
    assert!(summary.contains(&v.verdict));
}

/// The report's section shows every front design, each reference machine's standing (checked
/// here against a brute-force dominance test over every feasible design), the shortcut's error
/// and the front plot; screening in-process equals the merged study.
#[test]
fn report_section_places_the_reference_machines_on_the_front() {
    let tmp = tempfile::tempdir().expect("tmp");
    let space = space(tmp.path());
    let st = pkm_explore::study::screen_all(&space).expect("screen");
    let out = tmp.path().join("out");
    shard::run_shard(&space, ShardId::new(0, 2, "t").expect("id"), &out).expect("shard");
    shard::run_shard(&space, ShardId::new(1, 2, "t").expect("id"), &out).expect("shard");
    let opts = MergeOptions {
        validate: Some(0),
        ..MergeOptions::default()
    };
    let m = merge(&out, &opts, &validate_front).expect("merge");
    assert_eq!(m.study.rows, st.rows);
    assert_eq!(m.study.front, st.front);
    assert_eq!(st.references.len(), 2);
    let obj = |s: &pkm_explore::screen::Screened| pkm_explore::study::objectives(&space, s);
    let mut compared = 0;
    for r in &st.references {
        let pkm_explore::screen::Outcome::Feasible(me) = &r.outcome else {
            assert!(matches!(r.standing, Standing::Infeasible(_)));
            continue;
        };
        let dominated_by_any = st.rows.iter().filter(|d| d.feasible()).any(|d| {
            pkm_explore::pareto::dominates(&obj(d.screened.as_ref().expect("measured")), &obj(me))
        });
        match r.standing {
            Standing::Dominated { by, count } => {
                assert!(dominated_by_any && count >= 1);
                assert!(st.front.contains(&by));
            }
            Standing::NonDominated => assert!(!dominated_by_any),
            Standing::Infeasible(_) => panic!("a feasible reference marked infeasible"),
        }
        compared += 1;
    }
    assert!(compared >= 1, "no reference compared");
    let sec = pkm_report::explore::design_study_section(&space, &st).expect("section");
    for &i in &st.front {
        assert!(sec.markdown.contains(&format!("| {} |", st.rows[i].design)));
    }
    for r in &st.references {
        assert!(sec.markdown.contains(&format!("`{}`", r.name)));
    }
    assert!(sec.markdown.contains("energy error at most"));
    assert!(!sec.markdown.contains("NaN"));
    let svg = sec
        .files
        .iter()
        .find(|f| f.path.ends_with("front.svg"))
        .expect("front plot");
    let svg = String::from_utf8_lossy(&svg.bytes);
    assert!(svg.contains("paper machine 3rrr") && svg.contains("paper machine 4rrr"));
}
