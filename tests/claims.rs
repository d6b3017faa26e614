//! One definition of the paper's claims: the calibration and the validation report give the
//! same verdicts on the same machines.
//!
//! A small calibration fits the machines on a coarse raster; its report carries the claims on
//! the fitted model's energies. The fitted scenario files it writes are then run through the
//! validation's own path (the Table-2 sweep of each scenario, then the paper comparison), as
//! `cargo xtask validate --fitted` does. Both must reach the same verdict on every claim, and
//! the comparison must have evaluated every claim (not a vacuous agreement).

use pkm_harness::agreement::paper::{self, EnergyTable, CLAIMS};
use pkm_harness::calibration::fit::{FitConfig, Silent};
use pkm_harness::calibration::paper::PaperTable;
use pkm_harness::calibration::params::Template;
use pkm_harness::calibration::{self, CalibrationConfig};
use pkm_harness::report::calibration as render;
use pkm_harness::scenario::Scenario;
use std::path::Path;
use std::time::Instant;

/// A small calibration on a coarse raster (all cells fitted), and the paper's table.
fn small_calibration() -> (calibration::CalibrationReport, PaperTable) {
    let s = |n: &str| Scenario::from_file(format!("scenarios/{n}.toml")).expect("bundled scenario");
    let mut t = Template::from_scenarios(&s("3rrr"), &s("4rrr"), &s("prrr_2rrr")).unwrap();
    // A coarse raster (4 lines 0.05 m apart, dt 20 ms): the claims do not need the fine one.
    t.raster.step = 0.05;
    t.dt = 0.02;
    let table = PaperTable::from_file("data/paper_table2.csv").unwrap();
    let mut cfg = CalibrationConfig::new(Path::new("."));
    cfg.fit = FitConfig {
        screen_starts: 2,
        candidates: 1,
        polish_starts: 1,
        max_iters: 15,
        restarts: 0,
        ..FitConfig::default()
    };
    cfg.profile_points = 3;
    cfg.heldout = false;
    let rep = calibration::run(&cfg, &table, t, &Silent, Instant::now()).unwrap();
    (rep, table)
}

#[test]
fn calibration_and_report_give_the_same_verdicts_on_the_fitted_machines() {
    let (rep, table) = small_calibration();
    let fit = rep.primary().unwrap();
    // The fitted machines as the validation sees them: scenario files, swept cell by cell.
    let scenarios: Vec<Scenario> = render::fitted_scenarios(&rep, fit)
        .into_iter()
        .map(|(name, text)| {
            Scenario::from_toml(&text, &Path::new("scenarios/fitted").join(&name)).unwrap()
        })
        .collect();
    assert_eq!(scenarios.len(), 3);
    let results = pkm_harness::sweep::run(&scenarios).unwrap();
    let accounting = scenarios[0].accounting;
    let cmp = paper::compare(&EnergyTable::from_paper(&table), &results, accounting);
    assert_eq!(cmp.unmatched, 0, "every Table-2 cell is compared");
    let report_claims = &cmp.claims.iter().find(|(a, _)| *a == accounting).unwrap().1;
    assert_eq!(report_claims.len(), CLAIMS.len());
    assert_eq!(fit.claims.len(), CLAIMS.len());
    for (r, c) in report_claims.iter().zip(&fit.claims) {
        assert_eq!(r.definition.id, c.definition.id);
        let check = r
            .outcome
            .as_ref()
            .unwrap_or_else(|e| panic!("{}: not evaluated by the report: {e}", r.id));
        assert!(
            c.model.evaluated,
            "{}: not evaluated by the calibration",
            r.id
        );
        assert_eq!(
            check.passed(),
            c.model.holds,
            "{}: report {} ({}), calibration {} ({})",
            r.id,
            check.verdict(),
            check.detail,
            c.model.verdict(),
            c.model.detail
        );
        // The paper's own table: both sides evaluate it the same way, and every claim holds.
        let p = cmp.paper_claims.iter().find(|p| p.id == r.id).unwrap();
        assert!(p.outcome.as_ref().is_ok_and(|ch| ch.passed()), "{}", r.id);
        assert!(c.paper.holds, "{}", r.id);
    }
}

/// `params.csv` is tidy: a fixed header, a number (and only a number) in `value`, anything else
/// in `text`, never both and never neither; each claim's verdict is text.
#[test]
fn calibration_params_csv_keeps_numbers_and_text_apart() {
    let (rep, _) = small_calibration();
    let csv = String::from_utf8(render::params_csv(&rep).unwrap()).unwrap();
    let mut rdr = csv::Reader::from_reader(csv.as_bytes());
    let head: Vec<String> = rdr.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(head, ["fit", "quantity", "value", "unit", "text", "note"]);
    let (mut numbers, mut texts, mut claims) = (0, 0, 0);
    for r in rdr.records() {
        let r = r.unwrap();
        let (value, text) = (&r[2], &r[4]);
        assert!(value.is_empty() != text.is_empty(), "{r:?}");
        if !value.is_empty() {
            let v: f64 = value.parse().unwrap_or_else(|_| panic!("{r:?}"));
            assert!(v.is_finite(), "{r:?}");
            numbers += 1;
        } else {
            assert!(text.parse::<f64>().is_err(), "{r:?}");
            assert!(r[3].is_empty(), "a text value has no unit: {r:?}");
            texts += 1;
        }
        if r[1].starts_with("claim: ") {
            assert!(
                ["HOLDS", "DIFFERS", "not evaluated"].contains(&text),
                "{r:?}"
            );
            claims += 1;
        }
    }
    // Two fits (the baseline and the fit on every cell), each with every claim.
    assert_eq!(claims, 2 * CLAIMS.len());
    assert!(
        numbers > 20 && texts > claims,
        "{numbers} numbers, {texts} texts"
    );
}
