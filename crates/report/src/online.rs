//! The on-line kinematic redundancy section: the guide moved along the energy-optimal δ(t)
//! against the best offset held off-line (computed in [`pkm_agreement::online`]): a table of
//! the two, a figure of δ(t) against time with the held offset as a line, sized for a journal
//! column, and the series as CSV.

use super::markdown::{num, sig, table};
use super::sections::{csv_bytes, slug};
use super::Section;
use pkm_agreement::online::OnlineRun;
use pkm_agreement::Check;
use pkm_model::energy::Accounting;
use pkm_model::error::Error;
use pkm_model::redundancy::Resolution;
use pkm_scenario::tables::fmt;
use plotters::prelude::*;

/// Header of `online_delta.csv`: one row per kept instant, SI units.
pub const CSV_HEADER: [&str; 8] = [
    "time_s",
    "delta_m",
    "delta_rate_m_per_s",
    "delta_accel_m_per_s2",
    "power_w",
    "power_fixed_w",
    "energy_j",
    "energy_fixed_j",
];

/// Figure size (px at 96 px/in): 3.5 in wide, a journal column.
const FIGURE: (u32, u32) = (336, 224);
/// Tick labels and axis titles as asked of plotters (px); its SVG backend writes 0.806 of
/// them, 9.7 px and 10.5 px: 7.3 pt and 7.9 pt at 96 px/in (a journal's 7 pt floor).
const TICK_PX: u32 = 12;
const LABEL_PX: u32 = 13;
const FONT: &str = "sans-serif";

/// The section from every run (`(scenario, outcome)`, in report order) and their checks.
pub fn online_section(
    runs: &[(String, Result<OnlineRun, Error>)],
    checks: Vec<Check>,
) -> Result<Section, Error> {
    let mut s = Section::new("On-line kinematic redundancy: the guide moved during the motion");
    s.text(
        "The paper moves the (P)RRR's guide off-line: δ is set before the motion and held \
         (Table 2 sweeps it). Here the guide moves during the motion along δ(t), a clamped cubic \
         spline at rest at both ends whose B-spline control offsets minimise the primary \
         accounting's energy on the general path (`pkm_model::redundancy`; the guide's own \
         power f·δ̇ counted), against the best held δ under the same constraints: δ(t) inside \
         the sweep's δ range (the guide's stroke), every sample reachable, the leg and parallel \
         singularity measures at or above the collision section's thresholds, and no two bodies \
         on one of the scenario's layers touching at any segment's start and middle with its \
         δ(t). The search runs on the path sampled at a coarser step; both motions are then \
         evaluated at the path's own step, and the on-line one is kept only if it costs at most \
         the held one there.",
    );
    for (name, run) in runs {
        match run {
            Ok(r) => run_text(&mut s, r)?,
            Err(e) => {
                s.text(format!("`{name}`: not run: {e}"));
            }
        }
    }
    s.checks = checks;
    Ok(s)
}

/// One run's paragraph, table, figure and CSV.
fn run_text(s: &mut Section, run: &OnlineRun) -> Result<(), Error> {
    let r = &run.resolution;
    s.text(format!(
        "`{}` at φ = {}° ({}), `{}` accounting:",
        run.scenario,
        sig(run.phi.to_degrees(), 5),
        run.phi_source,
        r.accounting.name()
    ));
    s.text(table(&COLUMNS, &rows(run)));
    s.text(search_text(run));
    if let Some(end) = stroke_end(r) {
        s.text(format!(
            "The best held δ is the stroke's {end} end, and no knot of δ(t) moved inward from it \
             lowered the energy: within this stroke every part of the path wants the guide at \
             (or beyond) that end, so moving it on-line buys {}.",
            if run.saving().0 > 0.0 {
                "little"
            } else {
                "nothing"
            }
        ));
    }
    let dir = slug(&run.scenario);
    s.figure(
        format!("{dir}/online_delta.svg"),
        format!(
            "{}: the guide offset δ(t) moved on-line against the best held δ (line), φ = {}°",
            run.scenario,
            sig(run.phi.to_degrees(), 5)
        ),
        figure(run)?,
    );
    s.data(
        format!("{dir}/online_delta.csv"),
        format!(
            "the on-line δ(t), its rate and acceleration, and the accounted power and energy \
             so far (`{}`) of the on-line and the held motion, every {} s",
            r.accounting.name(),
            num(stride_seconds(run))
        ),
        csv_bytes(&CSV_HEADER, &csv_rows(run))?,
    );
    s.assume(
        format!("{}: on-line δ(t) search", run.scenario),
        settings_text(r),
    );
    Ok(())
}

/// The table's columns.
const COLUMNS: [&str; 7] = [
    "guide",
    "δ (m)",
    "energy (J)",
    "saving (J)",
    "saving",
    "peak guide force (N)",
    "min parallel measure",
];

/// The held and the on-line row.
fn rows(run: &OnlineRun) -> Vec<Vec<String>> {
    let r = &run.resolution;
    let (online, fixed) = run.energies();
    let (saved, frac) = run.saving();
    let (lo, hi) = r.delta_range();
    let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, f| m.max(f.abs()));
    vec![
        vec![
            "held off-line (best fixed δ)".into(),
            sig(r.fixed.delta, 5),
            num(fixed),
            "—".into(),
            "—".into(),
            num(peak(&r.fixed.totals.peak_guide_force)),
            num(r.fixed.totals.min_parallel_measure),
        ],
        vec![
            "moved on-line, δ(t)".into(),
            format!("{} … {}", sig(lo, 5), sig(hi, 5)),
            num(online),
            num(saved),
            format!("{:.3} %", 100.0 * frac),
            num(peak(&r.totals.peak_guide_force)),
            num(r.totals.min_parallel_measure),
        ],
    ]
}

/// Which end of the stroke the best held δ sits on (`"upper"`/`"lower"`), when it does and
/// the on-line search took no step from it.
fn stroke_end(r: &Resolution) -> Option<&'static str> {
    let (lo, hi) = r.settings.range;
    let tol = r.settings.delta_tol;
    let still = r.line_searches.1 == 0;
    match r.fixed.delta {
        d if still && d >= hi - tol => Some("upper"),
        d if still && d <= lo + tol => Some("lower"),
        _ => None,
    }
}

/// How the search went: steps, knots, counts, and whether it converged.
fn search_text(run: &OnlineRun) -> String {
    let r = &run.resolution;
    let (searches, accepted) = r.line_searches;
    let (evals, rejected) = r.evaluations;
    let net = |t: &pkm_model::energy::EnergyTotals| t.energy[Accounting::Net.index()];
    format!(
        "Search on the path sampled every {} s (evaluated at {} s): best held δ from {} held \
         offsets ({} admissible) and Brent's method; then {} coordinate-descent sweep(s) over \
         the {} control offsets of δ(t) ({} line searches, {} steps taken, {} Brent iterations \
         in all, {} energy evaluations of which {} inadmissible), {}. {} Collision checked at \
         {} poses per profile. Net energy (work–energy balance): held {} J, on-line {} J.",
        num(r.dt.0),
        num(r.dt.1),
        r.fixed.grid.0,
        r.fixed.grid.1,
        r.sweeps,
        r.settings.knots,
        searches,
        accepted,
        r.iterations,
        evals,
        rejected,
        if r.converged {
            "stopped when a sweep gained less than its tolerance"
        } else {
            "stopped at the sweep limit"
        },
        if r.fell_back {
            "The on-line profile cost more than the held one at the full step: the held \
             profile is kept."
        } else {
            "The on-line profile is kept at the full step."
        },
        run.collision_poses,
        sig(net(&r.fixed.totals), 4),
        sig(net(&r.totals), 4),
    )
}

/// The search's entry in the assumptions list.
fn settings_text(r: &Resolution) -> String {
    let s = &r.settings;
    format!(
        "{} knots at evenly spaced fractions of the duration; δ ∈ [{}, {}] m; singularity \
         thresholds leg {}, parallel {}; search step {} s (largest multiple of dt ≤ {} s); \
         held grid of {} points; at most {} sweeps, {} Brent iterations per line search, \
         offset tolerance {} m, sweep gain tolerance {} (relative)",
        s.knots,
        s.range.0,
        s.range.1,
        s.min_leg_measure,
        s.min_parallel_measure,
        num(r.dt.0),
        num(s.search_dt),
        s.fixed_grid,
        s.max_sweeps,
        s.max_line_iters,
        s.delta_tol,
        s.rel_tol
    )
}

/// The time between two kept instants of the series (s).
fn stride_seconds(run: &OnlineRun) -> f64 {
    match run.online.as_slice() {
        [a, b, ..] => b.time - a.time,
        _ => 0.0,
    }
}

/// The CSV rows, in [`CSV_HEADER`]'s order.
fn csv_rows(run: &OnlineRun) -> Vec<Vec<String>> {
    let k = run.resolution.accounting.index();
    run.online
        .iter()
        .zip(&run.fixed)
        .map(|(o, f)| {
            vec![
                fmt(o.time),
                fmt(o.guide.offset),
                fmt(o.guide.rate),
                fmt(o.guide.accel),
                fmt(o.power[k]),
                fmt(f.power[k]),
                fmt(o.energy[k]),
                fmt(f.energy[k]),
            ]
        })
        .collect()
}

/// δ(t) against time with the held δ as a dashed line, at [`FIGURE`]'s size.
fn figure(run: &OnlineRun) -> Result<String, Error> {
    let err = |e: &dyn std::fmt::Display| Error::Invalid(format!("online figure: {e}"));
    let pts: Vec<(f64, f64)> = run
        .online
        .iter()
        .filter(|p| p.time.is_finite() && p.guide.offset.is_finite())
        .map(|p| (p.time, p.guide.offset))
        .collect();
    let t_end = pts.last().map_or(1.0, |p| p.0).max(1e-9);
    let held = run.resolution.fixed.delta;
    let (lo, hi) = run.resolution.settings.range;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, FIGURE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc("guide offset δ (m)")
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, LABEL_PX))
            .x_labels(6)
            .y_labels(7)
            .x_label_formatter(&|v| sig(*v, 3))
            .y_label_formatter(&|v| sig(*v, 2))
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(WHITE)
            .draw()
            .map_err(|e| err(&e))?;
        let grey = RGBColor(127, 127, 127);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, held), (t_end, held)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(|e| err(&e))?
            .label(format!("held δ = {} m", sig(held, 4)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], grey));
        let blue = RGBColor(31, 119, 180);
        chart
            .draw_series(LineSeries::new(pts, blue.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label("on-line δ(t)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], blue));
        chart
            .configure_series_labels()
            .label_font((FONT, TICK_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(grey)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}
