//! The study's Markdown summary and the SVG of its front (plotters' SVG backend, text as SVG
//! `<text>`: no fonts needed). Every number is computed from the merged rows; counts are counted.

use crate::screen::Outcome;
use crate::space::Space;
use crate::study::{ShortcutSummary, Study};
use pkm_model::error::Error;
use plotters::prelude::*;

fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:.4e}")
    }
}

/// The summary page (`summary.md`).
pub fn markdown(space: &Space, st: &Study) -> String {
    let mut s = header_text(space, st);
    s += &front_table(space, st);
    s += &references_table(space, st);
    s += &shortcut_section(space, st);
    s
}

/// The title, the space, the feasibility counts and the front's heading and objectives.
fn header_text(space: &Space, st: &Study) -> String {
    let acc = space.accounting;
    let feasible = st.rows.iter().filter(|r| r.feasible()).count();
    let mut codes: Vec<(String, usize)> = Vec::new();
    for r in st.rows.iter().filter(|r| !r.feasible()) {
        match codes.iter_mut().find(|(c, _)| *c == r.status) {
            Some(e) => e.1 += 1,
            None => codes.push((r.status.clone(), 1)),
        }
    }
    codes.sort();
    let mut s = format!("# Design study `{}`\n\n", space.name);
    s += &format!(
        "Space `{}` (hash `{}`), template `{}`. {} designs (`{}` sample, seed {}); energy under the `{}` accounting.\n\n",
        space.path.display(), space.hash, space.scenario.name, st.rows.len(), space.method.name(), space.seed, acc.name()
    );
    s += "| parameter | low | high |\n|---|---|---|\n";
    for r in &space.ranges {
        s += &format!("| `{}` | {} | {} |\n", r.param.column(), r.low, r.high);
    }
    s += &format!(
        "\n**{feasible}** of {} designs feasible (reachable at every segment end, no singularity, leg measure ≥ {}, parallel measure ≥ {}).",
        st.rows.len(), space.min_leg_measure, space.min_parallel_measure
    );
    for (c, n) in &codes {
        s += &format!(" `{c}`: {n}.");
    }
    s += &format!(
        "\n\n## Pareto front ({} designs)\n\n![front](front.svg)\n\n",
        st.front.len()
    );
    s += "Objectives: ";
    s += &space
        .objectives
        .iter()
        .map(|o| format!("`{}`", o.name()))
        .collect::<Vec<_>>()
        .join(", ");
    s += " (energy minimised, the worst parallel measure along the path maximised). The collision-free φ range is not screened; the validated designs' reports hold their collision sweep.\n\n";
    s
}

/// The front's designs as a table: parameters, screened objectives, validation verdict.
fn front_table(space: &Space, st: &Study) -> String {
    let acc = space.accounting;
    let mut s = String::new();
    let head: Vec<&str> = space.ranges.iter().map(|r| r.param.column()).collect();
    s += &format!(
        "| design | {} | energy (J) | min parallel measure | min leg measure | validation |\n|---|{}---|---|---|---|\n",
        head.join(" | "),
        "---|".repeat(head.len())
    );
    for &i in &st.front {
        let r = &st.rows[i];
        let sc = r.screened.as_ref();
        let v = st
            .validated
            .iter()
            .find(|v| v.design == r.design)
            .map(|v| {
                format!(
                    "{} — [report](validation/{}/README.md)",
                    v.verdict,
                    crate::design::scenario_name(&space.name, r.design)
                )
            })
            .unwrap_or_else(|| "not run".into());
        s += &format!(
            "| [{}](front/{}.toml) | {} | {} | {} | {} | {v} |\n",
            r.design,
            crate::design::scenario_name(&space.name, r.design),
            r.values
                .iter()
                .zip(&space.ranges)
                .map(|(&x, range)| if range.param.discrete() {
                    format!("{x}")
                } else {
                    format!("{x:.4}")
                })
                .collect::<Vec<_>>()
                .join(" | "),
            sc.map(|s| sig(s.energy[acc.index()])).unwrap_or_default(),
            sc.map(|s| sig(s.min_parallel_measure)).unwrap_or_default(),
            sc.map(|s| sig(s.min_leg_measure)).unwrap_or_default(),
        );
    }
    s
}

/// The reference machines screened with the same shortcut.
fn references_table(space: &Space, st: &Study) -> String {
    let acc = space.accounting;
    let mut s = String::new();
    s += "\n## Reference machines\n\nScreened with the same shortcut at their written φ and δ.\n\n| machine | energy (J) | min parallel measure | verdict |\n|---|---|---|---|\n";
    for r in &st.references {
        match &r.outcome {
            Outcome::Feasible(m) => {
                s += &format!(
                    "| `{}` | {} | {} | feasible |\n",
                    r.name,
                    sig(m.energy[acc.index()]),
                    sig(m.min_parallel_measure)
                )
            }
            Outcome::Infeasible { code, screened, .. } => {
                s += &format!(
                    "| `{}` | {} | {} | {code} |\n",
                    r.name,
                    screened
                        .as_ref()
                        .map(|m| sig(m.energy[acc.index()]))
                        .unwrap_or_default(),
                    screened
                        .as_ref()
                        .map(|m| sig(m.min_parallel_measure))
                        .unwrap_or_default(),
                )
            }
        }
    }
    s
}

fn shortcut_section(space: &Space, st: &Study) -> String {
    let mut s = format!(
        "\n## Screening shortcut\n\nThe middle period of each of {} groups of the raster, at dt = {} s (the template: {} s), weighted by its group's size. Measured against the full path on the first {} feasible designs:\n\n",
        space.screening.groups,
        space.screening.dt,
        space.scenario.trajectory.dt(),
        st.shortcut.len()
    );
    let Some(e) = ShortcutSummary::of(&st.shortcut) else {
        return s + "no design measured.\n";
    };
    s += &format!(
        "| quantity | max relative error | mean |\n|---|---|---|\n| energy | {} | {} |\n| min parallel measure | {} | |\n| min leg measure | {} | |\n\n",
        sig(e.max_energy), sig(e.mean_energy), sig(e.max_parallel), sig(e.max_leg)
    );
    s += "| design | shortcut energy (J) | full-path energy (J) | relative error |\n|---|---|---|---|\n";
    for e in &st.shortcut {
        s += &format!(
            "| {} | {} | {} | {} |\n",
            e.design,
            sig(e.shortcut),
            sig(e.full),
            sig(e.energy_rel())
        );
    }
    s
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The front plot (`front.svg`): every feasible design, the front, and the reference machines,
/// energy against the worst parallel measure.
pub fn svg(space: &Space, st: &Study) -> Result<String, Error> {
    let mut buf = String::new();
    draw(space, st, &mut buf).map_err(|e| Error::Invalid(format!("front plot: {e}")))?;
    Ok(buf)
}

/// The plotted points: every feasible design, the front (in front order) and the named
/// reference machines, each as (energy (J), worst parallel measure).
struct Points {
    cloud: Vec<(f64, f64)>,
    front: Vec<(f64, f64)>,
    refs: Vec<(String, (f64, f64))>,
}

fn points(space: &Space, st: &Study) -> Points {
    let acc = space.accounting.index();
    let pt = |s: &crate::screen::Screened| (s.energy[acc], s.min_parallel_measure);
    let cloud: Vec<(f64, f64)> = st
        .rows
        .iter()
        .filter(|r| r.feasible())
        .filter_map(|r| r.screened.as_ref().map(pt))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let front: Vec<(f64, f64)> = st
        .front
        .iter()
        .filter_map(|&i| st.rows[i].screened.as_ref().map(pt))
        .collect();
    let refs: Vec<(String, (f64, f64))> = st
        .references
        .iter()
        .filter_map(|r| match &r.outcome {
            Outcome::Feasible(s) => Some((r.name.clone(), pt(s))),
            Outcome::Infeasible {
                screened: Some(s), ..
            } => Some((r.name.clone(), pt(s))),
            _ => None,
        })
        .collect();
    Points { cloud, front, refs }
}

/// The axes' ranges `(x0, x1, y0, y1)`: the points' bounds padded by 5 % (a unit box without
/// finite points).
fn bounds(p: &Points) -> (f64, f64, f64, f64) {
    let (cloud, refs) = (&p.cloud, &p.refs);
    let all: Vec<(f64, f64)> = cloud
        .iter()
        .chain(refs.iter().map(|(_, p)| p))
        .copied()
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.05 * a.abs().max(1e-9)
        };
        (a - d, b + d)
    };
    let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
    (x0, x1, y0, y1)
}

fn draw(space: &Space, st: &Study, buf: &mut String) -> DrawResult {
    let p = points(space, st);
    let (x0, x1, y0, y1) = bounds(&p);
    let Points { cloud, front, refs } = p;
    {
        let root = SVGBackend::with_string(buf, (820, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Design study `{}`: Pareto front", space.name),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(format!("energy, {} (J)", space.accounting.name()))
            .y_desc("worst parallel measure along the path (1)")
            .draw()?;
        chart
            .draw_series(
                cloud
                    .iter()
                    .map(|&p| Circle::new(p, 2, RGBColor(170, 170, 170).filled())),
            )?
            .label("feasible designs")
            .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(170, 170, 170).filled()));
        chart
            .draw_series(LineSeries::new(front.iter().copied(), RED.stroke_width(2)))?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], RED.stroke_width(2)));
        chart.draw_series(front.iter().map(|&p| Circle::new(p, 4, RED.filled())))?;
        for (k, (name, p)) in refs.iter().enumerate() {
            let c = Palette99::pick(k + 1).to_rgba();
            chart
                .draw_series(std::iter::once(TriangleMarker::new(*p, 8, c.filled())))?
                .label(format!("paper machine {name}"))
                .legend(move |(x, y)| TriangleMarker::new((x, y), 6, c.filled()));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    Ok(())
}
