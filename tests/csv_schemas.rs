//! The schemas of the report's tidy CSVs, on a real run of the small scenarios: one
//! observation per row, units in every header, numbers that parse.

use pkm_harness::report::Silent;
use pkm_harness::{validate, ValidateOptions};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The header and the rows of a CSV file.
fn read(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (head, rows)
}

fn number(v: &str, what: &str) -> f64 {
    let x: f64 = v
        .parse()
        .unwrap_or_else(|_| panic!("{what}: `{v}` is not a number"));
    assert!(x.is_finite(), "{what}: {v}");
    x
}

#[test]
fn energy_maps_and_profiles_are_long_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let opts = ValidateOptions::new(
        vec![root().join("tests/data/small.toml")],
        &out,
        root().join("data/paper_table2.csv"),
    );
    validate(&opts, &Silent).unwrap();
    // energy_vs_y.csv: one row per (φ, line), φ in degrees, y in m, energy in J.
    let (head, rows) = read(&out.join("small/energy_vs_y.csv"));
    assert_eq!(head, ["phi_deg", "y_m", "line_energy_j"]);
    let mut phis: Vec<f64> = rows.iter().map(|r| number(&r[0], "phi_deg")).collect();
    phis.dedup();
    assert!(phis.len() >= 2, "{phis:?}");
    assert_eq!(rows.len() % phis.len(), 0, "every φ has every line");
    for r in &rows {
        assert_eq!(r.len(), 3);
        number(&r[1], "y_m");
        number(&r[2], "line_energy_j");
    }
    // energy_map_phi*.csv: φ as a column, equal to the φ in the file's name.
    let mut maps = 0;
    for e in std::fs::read_dir(out.join("small")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let Some(phi) = name
            .strip_prefix("energy_map_phi")
            .and_then(|n| n.strip_suffix(".csv"))
        else {
            continue;
        };
        let phi = number(phi, &name);
        let (head, rows) = read(&p);
        assert_eq!(head, ["phi_deg", "x_m", "y_m", "mean_power_w"]);
        assert!(!rows.is_empty(), "{name}");
        for r in &rows {
            assert!(
                (number(&r[0], "phi_deg") - phi).abs() < 1e-9,
                "{name}: {r:?}"
            );
            number(&r[1], "x_m");
            number(&r[2], "y_m");
            if !r[3].is_empty() {
                number(&r[3], "mean_power_w");
            }
        }
        maps += 1;
    }
    assert!(maps >= 2, "{maps} maps");
    assert_figures_print_at_7_pt(&out);
    // The animation: an SVG that plays without a script.
    let svg = std::fs::read_to_string(out.join("small/animation.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<animate") && !svg.contains("<script"));
}

/// Every chart of the report (the figures of `pkm_report::plots`: not the animation and the
/// collision pose drawings, drawn elsewhere at their own scale) prints its smallest text at
/// ≥ 7 pt when it is one 3.5 in journal column wide.
fn assert_figures_print_at_7_pt(out: &Path) {
    let attr = |s: &str, name: &str| -> Option<f64> {
        let k = s.find(&format!("{name}=\""))? + name.len() + 2;
        s[k..].split('"').next()?.parse().ok()
    };
    let mut checked = 0;
    let mut dirs = vec![out.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                dirs.push(p);
                continue;
            }
            let drawn_elsewhere = name == "animation.svg"
                || name == "front.svg"
                || (name.starts_with("collision_") && name != "collision_clearance.svg");
            if !name.ends_with(".svg") || drawn_elsewhere {
                continue;
            }
            let svg = std::fs::read_to_string(&p).unwrap();
            let width = attr(&svg, "width").unwrap_or_else(|| panic!("{name}: no width"));
            let fonts: Vec<f64> = svg
                .match_indices("font-size=\"")
                .filter_map(|(k, _)| attr(&svg[k..], "font-size"))
                .collect();
            let min = fonts.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(min.is_finite(), "{name}: no text");
            let pt = min * 3.5 * 72.0 / width;
            assert!(
                pt >= 7.0,
                "{name}: smallest text {min} px of {width} px prints at {pt:.2} pt"
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} figures checked");
}
