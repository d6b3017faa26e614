//! SVG drawings of a mechanism at a pose: links and platform as their collision shapes, coloured
//! by layer, joints, the trajectory's square, and one pair highlighted (hand-written SVG text,
//! millimetres, deterministic).
//!
//! A rounded shape (core ⊕ disc) is drawn exactly as its core stroked with round caps and joins
//! at twice the radius.

use super::geometry::Rounded;
use super::shapes::{self, Body, Pair};
use super::sweep::CollisionReport;
use nalgebra::{Vector2, Vector3};
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::mechanism::{LegKind, Mechanism};
use pkm_scenario::collision::CollisionSpec;
use std::fmt::Write;

/// Colours of layers 0, 1, … (cycled).
pub const LAYER_COLOURS: [&str; 6] = [
    "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf",
];

/// Colour of the highlighted pair.
pub const HIGHLIGHT: &str = "#d62728";

fn mm(v: f64) -> String {
    format!("{:.3}", v * 1000.0)
}

fn shape_svg(out: &mut String, s: &Rounded, colour: &str, opacity: f64) {
    let pts = s.core.points();
    let w = mm(2.0 * s.radius);
    if pts.len() <= 2 {
        let (a, b) = (pts[0], pts[pts.len() - 1]);
        let _ = writeln!(
            out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{colour}" stroke-opacity="{opacity}" stroke-width="{w}" stroke-linecap="round"/>"#,
            mm(a.x),
            mm(a.y),
            mm(b.x),
            mm(b.y)
        );
    } else {
        let list: Vec<String> = pts
            .iter()
            .map(|p| format!("{},{}", mm(p.x), mm(p.y)))
            .collect();
        let _ = writeln!(
            out,
            r#"<polygon points="{}" fill="{colour}" fill-opacity="{opacity}" stroke="{colour}" stroke-opacity="{opacity}" stroke-width="{w}" stroke-linejoin="round"/>"#,
            list.join(" ")
        );
    }
}

/// The mechanism at `pose` with the pairs of `highlight` drawn in [`HIGHLIGHT`] and a
/// [`CONTACT`] marker at each one's contact point (parry's contact query: the middle of its two
/// witness points); `square` (lower-left, upper-right corners) is drawn dashed when given.
/// Axes in m with ticks every 0.1 m, leg numbers at the base joints, and a legend (links by
/// layer, rails, contact).
///
/// Errors: an unreachable pose.
pub fn draw(
    model: &Mechanism,
    spec: &CollisionSpec,
    pose: &Vector3<f64>,
    highlight: &[Pair],
    square: Option<(Vector2<f64>, Vector2<f64>)>,
    title: &str,
) -> Result<String, Error> {
    let n = model.n_legs();
    let mut data = Data::new(model);
    shapes::position(model, &mut data, pose)?;
    let bodies = shapes::body_shapes(model, spec, &data);
    let joints = leg_joints(model, &data);
    let layout = shapes::Layout::new(model, spec);
    let contacts = contact_points(model, spec, &layout, &data, pose, highlight)?;
    let (lo, hi) = bounds(&joints, &layout.rails, spec, square);
    let layers = layers_used(spec, n);
    // The legend's lines: the title's `; `-separated parts, the colliding pairs, the key.
    let legend_h = 0.025 * (title.split("; ").count() + 2) as f64 + 0.01;
    let axis_w = 0.06;
    let (lo, hi) = (lo - Vector2::new(axis_w, axis_w), hi);
    let (w, h) = (hi.x - lo.x, hi.y - lo.y + legend_h);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="{:.0}" height="{:.0}" font-family="sans-serif">"#,
        mm(lo.x),
        mm(-hi.y - legend_h),
        mm(w),
        mm(h),
        800.0,
        800.0 * h / w
    );
    let _ = writeln!(out, "<title>{}</title>", escape(title));
    legend_svg(
        &mut out,
        Vector2::new(lo.x, -hi.y - legend_h),
        title,
        highlight,
        &layers,
        !layout.rails.is_empty(),
    );
    axes_svg(&mut out, lo + Vector2::new(axis_w, axis_w), hi);
    let _ = writeln!(out, r#"<g transform="scale(1,-1)">"#);
    if let Some((a, b)) = square {
        let _ = writeln!(
            out,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#888" stroke-dasharray="4 3" stroke-width="0.8"/>"##,
            mm(a.x),
            mm(a.y),
            mm(b.x - a.x),
            mm(b.y - a.y)
        );
    }
    ground_rails_svg(&mut out, model, spec, highlight);
    rails_svg(&mut out, model, &data, pose);
    bodies_svg(&mut out, &bodies, spec, n, highlight);
    joints_svg(&mut out, &joints, pose);
    for c in &contacts {
        let _ = writeln!(
            out,
            r#"<circle cx="{}" cy="{}" r="{}" fill="none" stroke="{CONTACT}" stroke-width="2.5"/>"#,
            mm(c.x),
            mm(c.y),
            mm(0.012)
        );
    }
    out.push_str("</g>\n");
    leg_numbers_svg(&mut out, &joints);
    out.push_str("</svg>\n");
    Ok(out)
}

/// Colour of the contact markers.
pub const CONTACT: &str = "#000000";

/// parry's contact point of each pair of `highlight` that overlaps at `pose` (world, m).
fn contact_points(
    model: &Mechanism,
    spec: &CollisionSpec,
    layout: &shapes::Layout,
    data: &Data,
    pose: &Vector3<f64>,
    highlight: &[Pair],
) -> Result<Vec<Vector2<f64>>, Error> {
    let engine = super::engine::EngineBodies::new(model, spec);
    let mut poses = Vec::new();
    engine.fill_poses(data, pose, &mut poses);
    let mut out = Vec::new();
    for p in highlight {
        let (a, b) = (layout.index(p.a), layout.index(p.b));
        if a.max(b) >= poses.len() {
            continue;
        }
        if let Some(c) = engine.contact_point(&poses, a, b)? {
            out.push(c);
        }
    }
    Ok(out)
}

/// x and y axes along the bottom and left of the drawing area from `lo` to `hi` (m), ticks and
/// labels every 0.1 m (in unflipped SVG coordinates).
fn axes_svg(out: &mut String, lo: Vector2<f64>, hi: Vector2<f64>) {
    let fs = mm(0.018);
    let ink = r##"stroke="#333" stroke-width="0.8""##;
    let (x0, y0) = (lo.x, lo.y);
    let _ = writeln!(
        out,
        r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {ink}/>"#,
        mm(x0),
        mm(-y0),
        mm(hi.x),
        mm(-y0)
    );
    let _ = writeln!(
        out,
        r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {ink}/>"#,
        mm(x0),
        mm(-y0),
        mm(x0),
        mm(-hi.y)
    );
    let ticks = |a: f64, b: f64| {
        let (k0, k1) = ((a * 10.0).ceil() as i64, (b * 10.0).floor() as i64);
        (k0..=k1).map(|k| k as f64 / 10.0).collect::<Vec<_>>()
    };
    for x in ticks(x0, hi.x) {
        let _ = writeln!(
            out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {ink}/><text x="{}" y="{}" font-size="{fs}" text-anchor="middle">{x:.1}</text>"#,
            mm(x),
            mm(-y0),
            mm(x),
            mm(-y0 + 0.006),
            mm(x),
            mm(-y0 + 0.025)
        );
    }
    for y in ticks(y0, hi.y) {
        let _ = writeln!(
            out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {ink}/><text x="{}" y="{}" font-size="{fs}" text-anchor="end">{y:.1}</text>"#,
            mm(x0),
            mm(-y),
            mm(x0 - 0.006),
            mm(-y),
            mm(x0 - 0.009),
            mm(-y + 0.006)
        );
    }
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="{fs}" text-anchor="end">x (m)</text>"#,
        mm(hi.x),
        mm(-y0 - 0.008)
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="{fs}">y (m)</text>"#,
        mm(x0 + 0.008),
        mm(-hi.y + 0.02)
    );
}

/// Each leg's number (1-based, as in the paper) beside its base joint (unflipped coordinates).
fn leg_numbers_svg(out: &mut String, joints: &[[Vector2<f64>; 3]]) {
    for (i, &[base, _, _]) in joints.iter().enumerate() {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="{}" font-weight="bold">{}</text>"#,
            mm(base.x + 0.008),
            mm(-base.y - 0.008),
            mm(0.022),
            i + 1
        );
    }
}

/// Lower-left and upper-right corners of everything drawn (every joint and the square), padded
/// by the widest link, the platform margin and 20 mm (m).
fn bounds(
    joints: &[[Vector2<f64>; 3]],
    rails: &[(Vector2<f64>, Vector2<f64>)],
    spec: &CollisionSpec,
    square: Option<(Vector2<f64>, Vector2<f64>)>,
) -> (Vector2<f64>, Vector2<f64>) {
    let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    let grow = spec.proximal_width.max(spec.distal_width) + spec.platform_margin;
    for leg in joints {
        for &p in leg {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
    }
    for &(a, b) in rails {
        lo = lo.inf(&a).inf(&b);
        hi = hi.sup(&a).sup(&b);
    }
    if let Some((a, b)) = square {
        lo = lo.inf(&a);
        hi = hi.sup(&b);
    }
    let pad = grow + 0.02;
    (lo - Vector2::new(pad, pad), hi + Vector2::new(pad, pad))
}

/// The legend (in unflipped SVG coordinates, from the top-left `corner`, m): the title, the
/// highlighted pairs, one line per layer in its colour, the rails (when there are any) and the
/// contact marker.
fn legend_svg(
    out: &mut String,
    corner: Vector2<f64>,
    title: &str,
    highlight: &[Pair],
    layers: &[u32],
    rails: bool,
) {
    let fs = mm(0.018);
    let x = mm(corner.x + 0.005);
    let mut y = corner.y - 0.005;
    for part in title.split("; ") {
        y += 0.025;
        let _ = writeln!(
            out,
            r#"<text x="{x}" y="{}" font-size="{fs}">{}</text>"#,
            mm(y),
            escape(part)
        );
    }
    y += 0.025;
    if !highlight.is_empty() {
        let names: Vec<String> = highlight.iter().map(|p| p.to_string()).collect();
        let _ = writeln!(
            out,
            r#"<text x="{x}" y="{}" font-size="{fs}" fill="{HIGHLIGHT}">colliding (red, ○ contact point): {}</text>"#,
            mm(y),
            escape(&names.join(", "))
        );
    }
    y += 0.025;
    let mut items: Vec<String> = layers
        .iter()
        .map(|&l| {
            format!(
                r#"<tspan fill="{}">■ links on layer {l}</tspan>"#,
                LAYER_COLOURS[l as usize % LAYER_COLOURS.len()]
            )
        })
        .collect();
    if rails {
        items.push(format!(r#"<tspan fill="{RAIL}">■ rails (layer 0)</tspan>"#));
    }
    items.push("■ base joint, ○ joints".into());
    let _ = writeln!(
        out,
        r#"<text x="{x}" y="{}" font-size="{fs}">{}</text>"#,
        mm(y),
        items.join("  ")
    );
}

/// Every body's shape, lower layers first and the highlighted pair last (in [`HIGHLIGHT`]).
fn bodies_svg(
    out: &mut String,
    bodies: &[Rounded],
    spec: &CollisionSpec,
    n: usize,
    highlight: &[Pair],
) {
    let hl = |b: Body| highlight.iter().any(|p| p.a == b || p.b == b);
    let mut order: Vec<usize> = (0..=2 * n).collect();
    order.sort_by_key(|&k| {
        let b = Body::from_index(k, n);
        (hl(b), b.layer(spec), k)
    });
    for k in order {
        let b = Body::from_index(k, n);
        let colour = if hl(b) {
            HIGHLIGHT
        } else {
            LAYER_COLOURS[b.layer(spec) as usize % LAYER_COLOURS.len()]
        };
        shape_svg(out, &bodies[k], colour, if hl(b) { 0.85 } else { 0.55 });
    }
}

/// The joints: a black square at each base revolute, white circles at the elbows and platform
/// revolutes, and a dot at the platform's reference point.
fn joints_svg(out: &mut String, joints: &[[Vector2<f64>; 3]], pose: &Vector3<f64>) {
    for &[base, elbow, joint_b] in joints {
        let s = 0.008;
        let _ = writeln!(
            out,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="black"/>"#,
            mm(base.x - 0.5 * s),
            mm(base.y - 0.5 * s),
            mm(s),
            mm(s)
        );
        for p in [elbow, joint_b] {
            let _ = writeln!(
                out,
                r#"<circle cx="{}" cy="{}" r="{}" fill="white" stroke="black" stroke-width="0.8"/>"#,
                mm(p.x),
                mm(p.y),
                mm(0.004)
            );
        }
    }
    let _ = writeln!(
        out,
        r#"<circle cx="{}" cy="{}" r="{}" fill="black"/>"#,
        mm(pose.x),
        mm(pose.y),
        mm(0.002)
    );
}

/// Every leg's base joint, middle joint and platform joint at the pose last given to
/// [`shapes::position`] (RRR: `A_i`, `M_i`, `B_i`; other kinds: [`crate::kinds::joint_points`]).
fn leg_joints(model: &Mechanism, data: &Data) -> Vec<[Vector2<f64>; 3]> {
    if shapes::all_rrr(model) {
        return data
            .legs
            .iter()
            .map(|st| [st.base, st.elbow, st.joint_b])
            .collect();
    }
    data.chain
        .iter()
        .map(|c| crate::kinds::joint_points(&c.pose))
        .collect()
}

/// Colour of the ground rails.
pub const RAIL: &str = "#999999";

/// The ground rails ([`shapes::Layout`]: a PRR's carriage rail, a guided leg's linear guide) as
/// their collision shapes, in [`RAIL`] grey (or [`HIGHLIGHT`] when one of the pair).
fn ground_rails_svg(out: &mut String, model: &Mechanism, spec: &CollisionSpec, highlight: &[Pair]) {
    let layout = shapes::Layout::new(model, spec);
    let mut rails = Vec::new();
    layout.push_rail_shapes(spec, &mut rails);
    let rail_bodies = layout.bodies.iter().filter(|b| matches!(b, Body::Rail(_)));
    for (shape, &body) in rails.iter().zip(rail_bodies) {
        let hl = highlight.iter().any(|p| p.a == body || p.b == body);
        let colour = if hl { HIGHLIGHT } else { RAIL };
        shape_svg(out, shape, colour, if hl { 0.85 } else { 0.45 });
    }
}

/// The rails of the platform's prismatic joints, as thick grey lines over the stroke: an RRP's
/// on the platform through `B` along `R(φ)v̄` (the ground rails are bodies: see
/// [`ground_rails_svg`]). Nothing for RRR and RPR legs (an RPR's slide is its cylinder).
fn rails_svg(out: &mut String, model: &Mechanism, data: &Data, pose: &Vector3<f64>) {
    for (leg, c) in model.legs.iter().zip(&data.chain) {
        let Some(sl) = &leg.slider else { continue };
        let (lo, hi) = sl.stroke;
        let (origin, dir, half) = match leg.kind {
            LegKind::Rrp => {
                let (s, co) = pose.z.sin_cos();
                let d = sl.direction;
                let v = Vector2::new(co * d.x - s * d.y, s * d.x + co * d.y);
                (c.pose.joint_b, v, 0.5 * leg.distal.length)
            }
            LegKind::Rrr | LegKind::Rpr | LegKind::Prr => continue,
        };
        let (a, b) = (origin + dir * (lo - half), origin + dir * (hi + half));
        let _ = writeln!(
            out,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#999" stroke-width="3" stroke-linecap="square"/>"##,
            mm(a.x),
            mm(a.y),
            mm(b.x),
            mm(b.y)
        );
    }
}

fn layers_used(spec: &CollisionSpec, n: usize) -> Vec<u32> {
    let mut v: Vec<u32> = Body::all(n).into_iter().map(|b| b.layer(spec)).collect();
    v.sort_unstable();
    v.dedup();
    v
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// One drawing per distinct limit of `report`'s band around the anchor: for each side (above,
/// below), among the first colliding poses of that side's limiting pairs, the pose where the
/// most of them overlap (ties: the first), with those pairs highlighted and every limiting pair
/// of the side named; a side whose pose is the other's is drawn once. `(file stem, SVG)`, the
/// stem `<scenario>_<side>_<pair>` with side `pos`/`neg` and the first highlighted pair's
/// bodies joined by `-`.
///
/// Errors: an unreachable pose (none: every limiting pose was reached by the sweep).
pub fn limiting_drawings(report: &CollisionReport) -> Result<Vec<(String, String)>, Error> {
    let square = {
        let g = &report.positions[..report.grid_positions];
        g.first().zip(g.last()).map(|(a, b)| (*a, *b))
    };
    let mut out: Vec<(String, String)> = Vec::new();
    let mut drawn: Vec<Vector3<f64>> = Vec::new();
    for side in [1i8, -1] {
        let limits: Vec<_> = report.limiting.iter().filter(|l| l.side == side).collect();
        let side_pairs: Vec<Pair> = limits.iter().map(|l| l.pair).collect();
        let mut best: Option<(Vector3<f64>, Vec<Pair>)> = None;
        for l in &limits {
            let hit = overlapping(report, &l.pose, &side_pairs)?;
            if best.as_ref().is_none_or(|(_, b)| hit.len() > b.len()) {
                best = Some((l.pose, hit));
            }
        }
        let Some((pose, hit)) = best else { continue };
        if drawn.contains(&pose) || hit.is_empty() {
            continue;
        }
        drawn.push(pose);
        let tag = if side > 0 { "pos" } else { "neg" };
        let stem = format!(
            "{}_{tag}_{}-{}",
            report.scenario,
            hit[0].a.name(),
            hit[0].b.name()
        );
        let names: Vec<String> = side_pairs.iter().map(|p| p.to_string()).collect();
        let title = format!(
            "{}: limit {} the band at φ = {:.0}°; limiting pairs: {}; drawn at x = {:.3} m, y = {:.3} m",
            report.scenario,
            if side > 0 { "above" } else { "below" },
            pose.z.to_degrees(),
            names.join(", "),
            pose.x,
            pose.y
        );
        out.push((
            stem,
            draw(&report.mechanism, &report.spec, &pose, &hit, square, &title)?,
        ));
    }
    Ok(out)
}

/// The pairs of `pairs` whose analytic shapes touch or overlap at `pose`.
fn overlapping(
    report: &CollisionReport,
    pose: &Vector3<f64>,
    pairs: &[Pair],
) -> Result<Vec<Pair>, Error> {
    let (model, spec) = (&report.mechanism, &report.spec);
    let mut data = Data::new(model);
    shapes::position(model, &mut data, pose)?;
    let layout = shapes::Layout::new(model, spec);
    let mut bodies = shapes::body_shapes(model, spec, &data);
    layout.push_rail_shapes(spec, &mut bodies);
    Ok(pairs
        .iter()
        .filter(|p| {
            let (a, b) = (layout.index(p.a), layout.index(p.b));
            a.max(b) < bodies.len() && bodies[a].distance(&bodies[b]) <= 0.0
        })
        .copied()
        .collect())
}
