//! An animated SVG of the machine moving along its path ([`pkm_agreement::motion::Motion`]):
//! every body drawn as its collision shape, coloured by its clearance to the bodies it can hit,
//! red while it collides; SMIL animation only (no script), so any browser plays it from the
//! file alone. Renders only: every position and clearance comes from the motion.
//!
//! Drawing units are millimetres, y up (the group is flipped); numbers are printed to 0.1 mm,
//! so the file is deterministic and small.

use pkm_agreement::motion::Motion;
use pkm_model::mechanism::{Joint, LegKind};
use std::fmt::Write;

/// Colour of a body while it collides.
pub const COLLIDING: &str = "#d62728";
/// Colour of a body that can hit no other (alone on its height level).
pub const ALONE: &str = "#7f7f7f";
/// Clearance (m) at and above which a body is drawn in the last colour of [`RAMP`].
pub const CLEAR: f64 = 0.02;
/// Colours from touching (first) to [`CLEAR`] or more (last).
pub const RAMP: [&str; 5] = ["#ff7f0e", "#dba21b", "#b0b927", "#6fad2b", "#2ca02c"];
/// Playback length of one pass along the path (s).
pub const PLAYBACK: f64 = 20.0;

/// The colour of a body with clearance `c` (m), red when `colliding`.
pub fn clearance_colour(c: Option<f64>, colliding: bool) -> &'static str {
    match c {
        _ if colliding => COLLIDING,
        None => ALONE,
        Some(c) if c <= 0.0 => COLLIDING,
        Some(c) => {
            let k = ((c / CLEAR) * (RAMP.len() - 1) as f64).floor() as usize;
            RAMP[k.min(RAMP.len() - 1)]
        }
    }
}

fn mm(v: f64) -> String {
    let s = format!("{:.1}", v * 1000.0);
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// The `<animate>` element of one attribute over every frame.
fn animate(out: &mut String, attr: &str, values: &[String], key_times: &str, discrete: bool) {
    let _ = write!(
        out,
        r#"<animate attributeName="{attr}" dur="{PLAYBACK}s" repeatCount="indefinite" keyTimes="{key_times}" values="{}"{}/>"#,
        values.join(";"),
        if discrete {
            r#" calcMode="discrete""#
        } else {
            ""
        }
    );
}

/// The animated SVG of `m`; `title` names it for a reader.
pub fn svg(m: &Motion, title: &str) -> String {
    let mut out = String::new();
    let Some(first) = m.frames.first() else {
        let _ = write!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 400 40" width="400" height="40"><text x="4" y="24" font-size="14">{}: no reachable pose</text></svg>"#,
            escape(title)
        );
        return out;
    };
    let (x0, y0, w, h) = view_box(m);
    let legend = 0.1 * w.max(h);
    let width = 600.0;
    let height = width * (h + legend) / w;
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{} {} {} {}" width="{width:.0}" height="{height:.0}" font-family="sans-serif">"#,
        mm(x0),
        mm(-(y0 + h) - legend),
        mm(w),
        mm(h + legend)
    );
    let _ = writeln!(out, "<title>{}</title>", escape(title));
    let _ = writeln!(
        out,
        r#"<rect x="{}" y="{}" width="{}" height="{}" fill="white"/>"#,
        mm(x0),
        mm(-(y0 + h) - legend),
        mm(w),
        mm(h + legend)
    );
    legend_svg(&mut out, m, x0, -(y0 + h) - legend, w, legend);
    let t0 = first.time;
    let span = (m.frames[m.frames.len() - 1].time - t0).max(f64::MIN_POSITIVE);
    let key_times: Vec<String> = m
        .frames
        .iter()
        .map(|f| format!("{:.4}", ((f.time - t0) / span).clamp(0.0, 1.0)))
        .collect();
    let key_times = key_times.join(";");
    let _ = writeln!(out, r#"<g transform="scale(1,-1)">"#);
    // Ground first: the rails beneath everything, then the path, the guides' sliders on their
    // rails, the moving bodies, and the ground pivots on top.
    for (i, _) in m.bodies.iter().enumerate().filter(|(_, b)| b.rail) {
        rail_svg(&mut out, m, i, &key_times);
    }
    centre_path_svg(&mut out, m);
    sliders_svg(&mut out, m, &key_times);
    for (i, _) in m.bodies.iter().enumerate().filter(|(_, b)| !b.rail) {
        body_svg(&mut out, m, i, &key_times, MOVING);
    }
    pivots_svg(&mut out, m, &key_times);
    let _ = writeln!(out, "</g>");
    // Progress bar along the bottom edge: one pass of the path.
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="0" height="{}" fill="#555555"><animate attributeName="width" dur="{PLAYBACK}s" repeatCount="indefinite" values="0;{}"/></rect>"##,
        mm(x0),
        mm(-y0 - 0.006),
        mm(0.006),
        mm(w)
    );
    out.push_str("</svg>\n");
    out
}

/// The region every frame's shapes cover, padded by the widest shape's radius and 2 cm:
/// `(x0, y0, width, height)` (m).
fn view_box(m: &Motion) -> (f64, f64, f64, f64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut pad: f64 = 0.0;
    for f in &m.frames {
        for b in &f.bodies {
            pad = pad.max(b.radius);
            for p in &b.core {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
    }
    let pad = pad + 0.02;
    (
        lo[0] - pad,
        lo[1] - pad,
        hi[0] - lo[0] + 2.0 * pad,
        hi[1] - lo[1] + 2.0 * pad,
    )
}

/// The platform centre's path over the frames, dashed.
fn centre_path_svg(out: &mut String, m: &Motion) {
    // The platform is the last moving body (the rails follow it).
    let platform = m.bodies.iter().rposition(|b| !b.rail).unwrap_or(0);
    let centre: Vec<String> = m
        .frames
        .iter()
        .map(|f| {
            let c = &f.bodies[platform].core;
            let n = c.len().max(1) as f64;
            let (x, y) = c.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
            format!("{},{}", mm(x / n), mm(y / n))
        })
        .collect();
    let _ = writeln!(
        out,
        r##"<polyline points="{}" fill="none" stroke="#bbbbbb" stroke-width="1" stroke-dasharray="4 3"/>"##,
        centre.join(" ")
    );
}

/// How a body is drawn: its stroke opacity, and whether its geometry is animated (a rail that
/// stays put is drawn once).
#[derive(Clone, Copy)]
struct Style {
    opacity: &'static str,
    moves: bool,
}

/// A moving body: opaque enough to read its colour, geometry animated.
const MOVING: Style = Style {
    opacity: "0.85",
    moves: true,
};

/// Whether body `i` has the same core in every frame.
fn fixed_body(m: &Motion, i: usize) -> bool {
    let f0 = &m.frames[0].bodies[i].core;
    m.frames.iter().all(|f| &f.bodies[i].core == f0)
}

/// A ground rail: its shape, lighter than the moving bodies and coloured by its clearance,
/// with a thin dark line along its axis so it reads as a track; drawn once when it stays put.
fn rail_svg(out: &mut String, m: &Motion, i: usize, key_times: &str) {
    let moves = !fixed_body(m, i);
    body_svg(
        out,
        m,
        i,
        key_times,
        Style {
            opacity: "0.45",
            moves,
        },
    );
    let core = &m.frames[0].bodies[i].core;
    let (a, b) = (core[0], core[core.len() - 1]);
    let _ = write!(
        out,
        r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#333333" stroke-width="2">"##,
        mm(a[0]),
        mm(a[1]),
        mm(b[0]),
        mm(b[1])
    );
    if moves {
        animate_segment(out, m, key_times, |f| {
            let c = &f.bodies[i].core;
            (c[0], c[c.len() - 1])
        });
    }
    let _ = writeln!(out, "</line>");
}

/// The four `<animate>` elements of a `<line>` whose ends `ends(frame)` gives (m).
fn animate_segment(
    out: &mut String,
    m: &Motion,
    key_times: &str,
    ends: impl Fn(&pkm_agreement::motion::Frame) -> ([f64; 2], [f64; 2]),
) {
    for (attr, k, c) in [("x1", 0, 0), ("y1", 0, 1), ("x2", 1, 0), ("y2", 1, 1)] {
        let v: Vec<String> = m
            .frames
            .iter()
            .map(|f| {
                let e = ends(f);
                mm(if k == 0 { e.0[c] } else { e.1[c] })
            })
            .collect();
        animate(out, attr, &v, key_times, false);
    }
}

/// Length of a guide's slider drawn on its rail (m).
pub const SLIDER_LENGTH: f64 = 0.08;

/// Each guide's slider: a dark block on its rail centred on the leg's base joint, moving with
/// δ(t) when the guide moves.
fn sliders_svg(out: &mut String, m: &Motion, key_times: &str) {
    for (i, leg) in m.legs.iter().enumerate() {
        let Some(u) = leg.guide else { continue };
        // As wide as its rail and a little more, so it shows on top of it.
        let width = leg
            .rail
            .map_or(0.03, |r| 2.0 * m.frames[0].bodies[r].radius + 0.008);
        let ends = |f: &pkm_agreement::motion::Frame| {
            let c = f.bases[i];
            let h = 0.5 * SLIDER_LENGTH;
            (
                [c[0] - h * u[0], c[1] - h * u[1]],
                [c[0] + h * u[0], c[1] + h * u[1]],
            )
        };
        let (a, b) = ends(&m.frames[0]);
        let _ = write!(
            out,
            r##"<line data-slider="guide{}" x1="{}" y1="{}" x2="{}" y2="{}" stroke="#444444" stroke-width="{}">"##,
            i + 1,
            mm(a[0]),
            mm(a[1]),
            mm(b[0]),
            mm(b[1]),
            mm(width)
        );
        if m.frames.iter().any(|f| f.bases[i] != m.frames[0].bases[i]) {
            animate_segment(out, m, key_times, ends);
        }
        let _ = writeln!(out, "</line>");
    }
}

/// A black square on each leg's ground revolute (RRR, RPR, RRP legs; a PRR's ground joint is
/// its carriage on the rail), following its guide's slider when that moves.
fn pivots_svg(out: &mut String, m: &Motion, key_times: &str) {
    for (i, leg) in m.legs.iter().enumerate() {
        if leg.kind.joints()[0] != Joint::Revolute {
            continue;
        }
        let b = m.frames[0].bases[i];
        let moves = m.frames.iter().any(|f| f.bases[i] != b);
        let _ = write!(
            out,
            r#"<rect x="{}" y="{}" width="12" height="12" fill="black""#,
            mm(b[0] - 0.006),
            mm(b[1] - 0.006)
        );
        if !moves {
            let _ = writeln!(out, "/>");
            continue;
        }
        out.push('>');
        for (attr, c) in [("x", 0), ("y", 1)] {
            let v: Vec<String> = m.frames.iter().map(|f| mm(f.bases[i][c] - 0.006)).collect();
            animate(out, attr, &v, key_times, false);
        }
        let _ = writeln!(out, "</rect>");
    }
}

/// One body: its shape at the first frame, animated through every frame (geometry linear
/// unless `style` says it stays put, colour discrete).
fn body_svg(out: &mut String, m: &Motion, i: usize, key_times: &str, style: Style) {
    let f0 = &m.frames[0].bodies[i];
    let colours: Vec<String> = m
        .frames
        .iter()
        .map(|f| {
            let hit = f.colliding.iter().any(|&(a, b)| a == i || b == i);
            clearance_colour(f.bodies[i].clearance, hit).to_string()
        })
        .collect();
    let w = mm(2.0 * f0.radius);
    let name = &m.bodies[i].name;
    if f0.core.len() <= 2 {
        let end = |b: &pkm_agreement::motion::BodyShape, k: usize, c: usize| {
            let p = if k == 0 {
                b.core[0]
            } else {
                b.core[b.core.len() - 1]
            };
            mm(p[c])
        };
        let _ = write!(
            out,
            r#"<line data-body="{name}" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-opacity="{}" stroke-width="{w}" stroke-linecap="round">"#,
            end(f0, 0, 0),
            end(f0, 0, 1),
            end(f0, 1, 0),
            end(f0, 1, 1),
            colours[0],
            style.opacity
        );
        if style.moves {
            for (attr, k, c) in [("x1", 0, 0), ("y1", 0, 1), ("x2", 1, 0), ("y2", 1, 1)] {
                let v: Vec<String> = m.frames.iter().map(|f| end(&f.bodies[i], k, c)).collect();
                animate(out, attr, &v, key_times, false);
            }
        }
        animate(out, "stroke", &colours, key_times, true);
        let _ = writeln!(out, "</line>");
    } else {
        let pts = |b: &pkm_agreement::motion::BodyShape| {
            b.core
                .iter()
                .map(|p| format!("{},{}", mm(p[0]), mm(p[1])))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = write!(
            out,
            r#"<polygon data-body="{name}" points="{}" fill="{}" fill-opacity="0.5" stroke="{}" stroke-opacity="{}" stroke-width="{w}" stroke-linejoin="round">"#,
            pts(f0),
            colours[0],
            colours[0],
            style.opacity
        );
        if style.moves {
            let v: Vec<String> = m.frames.iter().map(|f| pts(&f.bodies[i])).collect();
            animate(out, "points", &v, key_times, false);
        }
        animate(out, "stroke", &colours, key_times, true);
        animate(out, "fill", &colours, key_times, true);
        let _ = writeln!(out, "</polygon>");
    }
}

/// The legend band above the drawing: what the colours mean, φ, δ and the playback speed.
fn legend_svg(out: &mut String, m: &Motion, x: f64, y: f64, w: f64, h: f64) {
    let fs = mm(0.28 * h);
    let line1 = format!(
        "{}: φ = {}°{}; {} frames, {:.1} s of path in {PLAYBACK} s",
        m.scenario,
        crate::markdown::num(m.phi.to_degrees()),
        m.delta
            .map(|d| format!(", δ = {} m", crate::markdown::num(d)))
            .unwrap_or_default(),
        m.frames.len(),
        m.duration
    );
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-size="{fs}">{}</text>"#,
        mm(x + 0.01 * w),
        mm(y + 0.38 * h),
        escape(&line1)
    );
    let sw = 0.06 * w;
    let mut cx = x + 0.01 * w;
    let items: Vec<(&str, String)> = [
        (COLLIDING, "colliding".to_string()),
        (RAMP[0], "0 mm".to_string()),
        (
            RAMP[RAMP.len() - 1],
            format!("≥ {} mm clearance", mm(CLEAR)),
        ),
        (ALONE, "alone on its level".to_string()),
    ]
    .into_iter()
    .collect();
    for (c, label) in items {
        let _ = writeln!(
            out,
            r#"<rect x="{}" y="{}" width="{}" height="{}" fill="{c}"/><text x="{}" y="{}" font-size="{fs}">{}</text>"#,
            mm(cx),
            mm(y + 0.55 * h),
            mm(sw * 0.5),
            mm(0.3 * h),
            mm(cx + sw * 0.6),
            mm(y + 0.8 * h),
            escape(&label)
        );
        // A sans-serif character is about 0.55 em wide.
        cx += sw * 0.6 + 0.55 * 0.28 * h * label.chars().count() as f64 + 0.03 * w;
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// What the animation draws besides the ground, for the section's text: `link and the
/// platform` for RRR legs, the other kinds' bodies named (`link, carriage and the platform`).
fn bodies_phrase(m: &Motion) -> String {
    let has = |k: LegKind| m.legs.iter().any(|l| l.kind == k);
    let mut names = Vec::new();
    for (name, present) in [
        (
            "link",
            has(LegKind::Rrr) || has(LegKind::Prr) || has(LegKind::Rrp),
        ),
        ("carriage", has(LegKind::Prr)),
        ("cylinder", has(LegKind::Rpr)),
        ("rod", has(LegKind::Rpr)),
        ("block", has(LegKind::Rrp)),
    ] {
        if present {
            names.push(name);
        }
    }
    names.push("the platform");
    let last = names.pop().unwrap_or_default();
    if names.is_empty() {
        last.to_string()
    } else {
        format!("{} and {last}", names.join(", "))
    }
}

/// The sentence on the ground rails and guides' sliders (empty without rails).
fn ground_sentence(m: &Motion) -> String {
    let rails = m.bodies.iter().filter(|b| b.rail).count();
    if rails == 0 {
        return String::new();
    }
    let guides = m.legs.iter().filter(|l| l.guide.is_some()).count();
    let slider = match (guides, m.guides_move()) {
        (0, _) => "",
        (_, true) => "; a guide's slider (dark grey) moves along its rail with δ(t)",
        (_, false) => "; a guide's slider (dark grey) is held on its rail",
    };
    format!(
        " The {} ground rail{} {} drawn beneath the legs, fixed to the ground and coloured by \
         {} clearance like the moving bodies{slider}.",
        rails,
        if rails == 1 { "" } else { "s" },
        if rails == 1 { "is" } else { "are" },
        if rails == 1 { "its" } else { "their" },
    )
}

/// The frames of an animation (a bound on the file's size).
pub const FRAMES: usize = 120;

/// The animation subsection of one scenario: the animated SVG, linked and shown, with what it
/// shows; or why it could not be made.
pub fn section(scenario: &str, motion: &Result<Motion, pkm_model::error::Error>) -> crate::Section {
    let mut s = crate::Section::new("Animation");
    match motion {
        Ok(m) => {
            let file = format!("{scenario}/animation.svg");
            s.text(format!(
                "The machine moving along its path at φ = {}°{} (the sweep's first cell){}, {} \
                 frames spaced evenly along the path, played in {PLAYBACK} s: every {} drawn \
                 as its collision shape and coloured by its clearance to the \
                 bodies on its height level (orange touching, green {} mm or more, grey alone \
                 on its level), red while it collides.{} {} of {} frames have a colliding pair; \
                 the smallest clearance is {}. [Open the animation]({file}) (an SVG that \
                 plays in any browser, no script).",
                crate::markdown::num(m.phi.to_degrees()),
                m.delta
                    .map(|d| format!(", δ = {} m", crate::markdown::num(d)))
                    .unwrap_or_default(),
                if m.guides_move() {
                    ", the guide following its δ(t)"
                } else {
                    ""
                },
                m.frames.len(),
                bodies_phrase(m),
                mm(CLEAR),
                ground_sentence(m),
                m.colliding_frames(),
                m.frames.len(),
                m.min_clearance()
                    .map(|c| format!("{} mm", crate::markdown::num(c * 1000.0)))
                    .unwrap_or_else(|| "— (no two bodies share a level)".into()),
            ));
            if !m.unreachable.is_empty() {
                s.text(format!(
                    "{} frames are unreachable and left out (first at t = {} s: {}).",
                    m.unreachable.len(),
                    crate::markdown::num(m.unreachable[0].0),
                    crate::markdown::cell(&m.unreachable[0].1)
                ));
            }
            s.figure(
                file,
                format!("`{scenario}` moving along its path, links coloured by clearance"),
                svg(m, &format!("{scenario} along its path")),
            );
        }
        Err(e) => {
            s.text(format!(
                "No animation: {}",
                crate::markdown::cell(&e.to_string())
            ));
        }
    }
    s
}
