//! The design-study section: a space's screening (pkm-explore's study, computed by the
//! pipeline), its Pareto front plotted with the reference machines on it, a table of the front,
//! where each reference machine stands, and the screening shortcut's measured error. Renders
//! only; the front plot is the study's own (`pkm_explore::summary::svg`), so the report and
//! `cargo xtask explore` draw the same figure.

use crate::markdown::{num, table};
use crate::Section;
use pkm_explore::screen::{Outcome, Screened};
use pkm_explore::study::{ShortcutSummary, Standing, Study};
use pkm_explore::Space;
use pkm_model::error::Error;

/// Folder of the section's files in the report.
pub const DIR: &str = "design_study";

/// The section of `study`, the screening of every design of `space`.
pub fn design_study_section(space: &Space, study: &Study) -> Result<Section, Error> {
    let mut sec = Section::new(format!("Design study `{}`", space.name));
    sec.text(overview(space, study));
    sec.figure(
        format!("{DIR}/front.svg"),
        format!(
            "Energy ({}) against the worst parallel measure of the {} feasible designs, the Pareto front, and the reference machines screened on their own scenarios",
            space.accounting.name(),
            study.rows.iter().filter(|r| r.feasible()).count()
        ),
        pkm_explore::summary::svg(space, study)?,
    );
    sec.text(front_table(space, study));
    sec.text(references_table(space, study));
    sec.text(shortcut_text(space, study));
    let front_rows: Vec<_> = study.front.iter().map(|&i| study.rows[i].clone()).collect();
    sec.data(
        format!("{DIR}/front.csv"),
        "The front's designs (the study's results columns)",
        pkm_explore::results::to_csv(space, &front_rows)?,
    );
    sec.assume(
        format!("design study `{}`: screening", space.name),
        format!(
            "the shortcut (middle period of {} groups of the raster at dt = {} s, weighted by group size); constraints: leg measure ≥ {}, parallel measure ≥ {}; no simulation or collision sweep per design (`cargo xtask explore` validates the front fully)",
            space.screening.groups, space.screening.dt, space.min_leg_measure, space.min_parallel_measure
        ),
    );
    Ok(sec)
}

/// The space, the sample and the feasibility counts.
fn overview(space: &Space, st: &Study) -> String {
    let feasible = st.rows.iter().filter(|r| r.feasible()).count();
    let mut codes: Vec<(String, usize)> = Vec::new();
    for r in st.rows.iter().filter(|r| !r.feasible()) {
        match codes.iter_mut().find(|(c, _)| *c == r.status) {
            Some(e) => e.1 += 1,
            None => codes.push((r.status.clone(), 1)),
        }
    }
    codes.sort();
    let ranges: Vec<Vec<String>> = space
        .ranges
        .iter()
        .map(|r| vec![format!("`{}`", r.param.column()), num(r.low), num(r.high)])
        .collect();
    let mut s = format!(
        "The space `{}` (hash `{}`): the template `{}` with the geometry below varied over {} designs of a `{}` sample (seed {}), each screened analytically on the template's path; energy under the `{}` accounting. Objectives: least energy, largest worst parallel measure along the path.\n\n",
        space.path.display(),
        space.hash,
        space.scenario.name,
        st.rows.len(),
        space.method.name(),
        space.seed,
        space.accounting.name()
    );
    s += &table(&["parameter", "low", "high"], &ranges);
    s += &format!(
        "\n**{feasible}** of {} designs feasible; the Pareto front has **{}** designs.",
        st.rows.len(),
        st.front.len()
    );
    for (c, n) in &codes {
        s += &format!(" `{c}`: {n}.");
    }
    s
}

fn energy(space: &Space, s: &Screened) -> f64 {
    s.energy[space.accounting.index()]
}

/// The front's designs, by increasing energy.
fn front_table(space: &Space, st: &Study) -> String {
    let mut head: Vec<&str> = vec!["design"];
    head.extend(space.ranges.iter().map(|r| r.param.column()));
    head.extend(["energy (J)", "min parallel measure", "min leg measure"]);
    let rows: Vec<Vec<String>> = st
        .front
        .iter()
        .map(|&i| {
            let r = &st.rows[i];
            let mut v = vec![r.design.to_string()];
            v.extend(r.values.iter().map(|&x| num(x)));
            if let Some(s) = &r.screened {
                v.extend([
                    num(energy(space, s)),
                    num(s.min_parallel_measure),
                    num(s.min_leg_measure),
                ]);
            }
            v
        })
        .collect();
    format!("### The front\n\n{}", table(&head, &rows))
}

/// Each reference machine's objectives and standing against the front.
fn references_table(space: &Space, st: &Study) -> String {
    let rows: Vec<Vec<String>> = st
        .references
        .iter()
        .map(|r| {
            let s = match &r.outcome {
                Outcome::Feasible(s) => Some(s),
                Outcome::Infeasible { screened, .. } => screened.as_ref(),
            };
            let standing = match &r.standing {
                Standing::NonDominated => "not dominated by any design".to_string(),
                Standing::Dominated { by, count } => format!(
                    "dominated by design {} ({} front design{} dominate it)",
                    st.rows[*by].design,
                    count,
                    if *count == 1 { "" } else { "s" }
                ),
                Standing::Infeasible(code) => format!("infeasible (`{code}`), not compared"),
            };
            vec![
                format!("`{}`", r.name),
                s.map(|s| num(energy(space, s)))
                    .unwrap_or_else(|| "—".into()),
                s.map(|s| num(s.min_parallel_measure))
                    .unwrap_or_else(|| "—".into()),
                standing,
            ]
        })
        .collect();
    format!(
        "### The reference machines on the front\n\nEach screened by the same shortcut on its own scenario (its own path, φ and δ as written).\n\n{}",
        table(
            &["machine", "energy (J)", "min parallel measure", "standing"],
            &rows
        )
    )
}

/// The shortcut's measured error against the full path.
fn shortcut_text(space: &Space, st: &Study) -> String {
    let mut s = format!(
        "### Screening shortcut\n\nThe middle period of each of {} groups of the raster, at dt = {} s (the template: {} s), weighted by its group's size, against the full path at the template's step on the first {} feasible designs: ",
        space.screening.groups,
        space.screening.dt,
        space.scenario.trajectory.dt(),
        st.shortcut.len()
    );
    let Some(e) = ShortcutSummary::of(&st.shortcut) else {
        return s + "no design measured.";
    };
    s += &format!(
        "energy error at most {} (mean {}), worst parallel measure within {} (relative).",
        num(e.max_energy),
        num(e.mean_energy),
        num(e.max_parallel)
    );
    s
}
