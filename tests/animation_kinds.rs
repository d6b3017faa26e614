//! The animation on legs of every kind, rails and moving guides: the bodies
//! `agreement::motion` places against the model's own joint positions (a 3PRR's carriages on
//! their rails at the slider coordinates of `chain::leg_pose`, the links' ends on the joints and
//! the platform's attachments), a moving guide's slider at its δ(t) at the profile's knots, the
//! rails' clearances against the collision module's closed form and parry's queries at the
//! same pose, the colliding frames against parry's intersection test, and the SVG as
//! well-formed XML whose every SMIL animation has one value per key time.

use nalgebra::{Vector2, Vector3};
use pkm_harness::agreement::motion::{self, Motion};
use pkm_harness::collision::engine::EngineBodies;
use pkm_harness::collision::shapes::{self, Layout};
use pkm_harness::data::Data;
use pkm_harness::mechanism::Mechanism;
use pkm_harness::model::chain::{self, GuideProfile};
use pkm_harness::report::animation;
use pkm_harness::scenario::Scenario;

fn bundled(name: &str) -> Scenario {
    Scenario::from_file(format!("scenarios/{name}.toml")).expect("bundled scenario")
}

fn v(p: [f64; 2]) -> Vector2<f64> {
    Vector2::new(p[0], p[1])
}

fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The platform pose `(x, y, φ)` at time `t` of the scenario's path at orientation `phi`.
fn pose_at(sc: &Scenario, phi: f64, t: f64) -> Vector3<f64> {
    sc.trajectory.with_phi(phi).build().unwrap().eval(t).pos
}

/// The platform joint `B_i = c + R(φ) B̄_i` of leg `i` at pose `pos`, from the attachment.
fn platform_joint(model: &Mechanism, i: usize, pos: &Vector3<f64>) -> Vector2<f64> {
    let a = model.legs[i].attach;
    let (s, c) = pos.z.sin_cos();
    Vector2::new(pos.x + c * a.x - s * a.y, pos.y + s * a.x + c * a.y)
}

/// Whether the platform's core holds the point `p` among its corners (to 1e-12 m).
fn platform_has(m: &Motion, f: &motion::Frame, p: Vector2<f64>) -> bool {
    let platform = m.bodies.iter().position(|b| b.name == "platform").unwrap();
    f.bodies[platform]
        .core
        .iter()
        .any(|&q| (v(q) - p).norm() < 1e-12)
}

#[test]
fn prr_carriages_ride_their_rails_at_the_model_slider_coordinate() {
    let sc = bundled("3prr");
    let phi = (-30f64).to_radians();
    let m = motion::motion(&sc, phi, None, 9).unwrap();
    assert_eq!(
        m.frames.len(),
        9,
        "every frame reachable: {:?}",
        m.unreachable
    );
    let n = sc.mechanism.n_legs();
    let mut checked = 0;
    for f in &m.frames {
        let pos = pose_at(&sc, phi, f.time);
        for (i, leg) in sc.mechanism.legs.iter().enumerate() {
            let lp = chain::leg_pose(i, leg, &pos).unwrap();
            let sl = leg.slider.as_ref().unwrap();
            let u = sl.direction;
            // The rail: through the rail origin along the slider, over the stroke widened by
            // half the carriage at each end.
            let rail = &f.bodies[m.legs[i].rail.expect("a PRR leg has a rail")].core;
            let half = 0.5 * leg.proximal.length;
            assert!((v(rail[0]) - (leg.base + u * (sl.stroke.0 - half))).norm() < 1e-12);
            assert!((v(rail[1]) - (leg.base + u * (sl.stroke.1 + half))).norm() < 1e-12);
            // The carriage: both ends on the rail's line, centred at the slider coordinate
            // q₁ along it, as long as the carriage.
            let car = &f.bodies[i].core;
            for &p in car {
                let off = cross(v(p) - leg.base, u);
                assert!(off.abs() < 1e-12, "leg {i}: carriage {off} m off its rail");
            }
            let centre = 0.5 * (v(car[0]) + v(car[1]));
            let along = (centre - leg.base).dot(&u);
            assert!(
                (along - lp.q[0]).abs() < 1e-12,
                "leg {i}: {along} vs q₁ {}",
                lp.q[0]
            );
            assert!(((v(car[1]) - v(car[0])).norm() - leg.proximal.length).abs() < 1e-12);
            // The link: from the carriage's revolute (its centre) to the platform joint.
            let link = &f.bodies[n + i].core;
            let b = platform_joint(&sc.mechanism, i, &pos);
            assert!(
                (v(link[0]) - centre).norm() < 1e-12,
                "leg {i}: link off the carriage"
            );
            assert!((v(link[1]) - b).norm() < 1e-9, "leg {i}: link end off B");
            assert!(((b - centre).norm() - leg.distal.length).abs() < 1e-9);
            assert!(
                platform_has(&m, f, v(link[1])),
                "leg {i}: B not a platform corner"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 9 * n);
}

#[test]
fn rpr_cylinder_and_rod_meet_the_base_and_the_platform_on_one_line() {
    let sc = bundled("3rpr");
    let phi = (-30f64).to_radians();
    let m = motion::motion(&sc, phi, None, 7).unwrap();
    assert_eq!(m.frames.len(), 7, "{:?}", m.unreachable);
    let n = sc.mechanism.n_legs();
    assert!(m.bodies.iter().all(|b| !b.rail), "an RPR leg has no rail");
    for f in &m.frames {
        let pos = pose_at(&sc, phi, f.time);
        for (i, leg) in sc.mechanism.legs.iter().enumerate() {
            let (cyl, rod) = (&f.bodies[i].core, &f.bodies[n + i].core);
            let b = platform_joint(&sc.mechanism, i, &pos);
            // The cylinder pivots on the ground joint (drawn there), the rod ends at B.
            assert!((v(cyl[0]) - leg.base).norm() < 1e-12);
            assert!((v(f.bases[i]) - leg.base).norm() < 1e-12);
            assert!((v(rod[1]) - b).norm() < 1e-9);
            assert!(((v(cyl[1]) - v(cyl[0])).norm() - leg.proximal.length).abs() < 1e-12);
            assert!(((v(rod[1]) - v(rod[0])).norm() - leg.distal.length).abs() < 1e-9);
            // Both on the line A B: the rod slides inside the cylinder.
            let e = (b - leg.base).normalize();
            for p in [cyl[1], rod[0]] {
                assert!(
                    cross(v(p) - leg.base, e).abs() < 1e-9,
                    "leg {i} off its axis"
                );
            }
            assert!(platform_has(&m, f, v(rod[1])));
        }
    }
}

/// The on-line scenario's δ(t), written out as in its file (knots, offsets) over `duration`.
fn online_profile(duration: f64) -> GuideProfile {
    GuideProfile::new(
        vec![0.0, 0.25, 0.5, 0.75, 1.0],
        vec![0.0, 0.05, 0.1, 0.05, 0.0],
        duration,
    )
    .unwrap()
}

#[test]
fn a_moving_guide_slider_sits_at_its_offset_along_the_guide() {
    let sc = bundled("prrr_2rrr_online");
    // Five frames: the path's samples at 0, ¼, ½, ¾ and the whole duration, the profile's
    // knots, where δ(t) is the file's offsets.
    let m = motion::motion(&sc, 0.0, None, 5).unwrap();
    assert_eq!(m.frames.len(), 5);
    assert!(m.guides_move());
    let leg = &sc.mechanism.legs[2];
    let u = leg.guide.as_ref().unwrap().direction;
    let origin = leg.base;
    let rail = m.legs[2].rail.expect("the guide has a rail");
    for (f, want) in m.frames.iter().zip([0.0, 0.05, 0.1, 0.05, 0.0]) {
        let at = v(f.bases[2]);
        assert!(
            (at - (origin + u * want)).norm() < 1e-9,
            "t = {} s: slider at {at:?}, δ = {want} m",
            f.time
        );
        // The proximal link's base joint rides on the slider; the rail stays put and holds it.
        assert!((v(f.bodies[2].core[0]) - at).norm() < 1e-12);
        assert_eq!(f.bodies[rail].core, m.frames[0].bodies[rail].core);
        let r = &f.bodies[rail].core;
        assert!(cross(at - v(r[0]), v(r[1]) - v(r[0])).abs() < 1e-12);
    }
    // Between the knots too, at every frame of the full animation.
    let m = motion::motion(&sc, 0.0, None, animation::FRAMES).unwrap();
    let profile = online_profile(m.duration);
    for f in &m.frames {
        let want = origin + u * profile.eval(f.time).offset;
        assert!((v(f.bases[2]) - want).norm() < 1e-12, "t = {} s", f.time);
    }
    // A held guide's slider does not move.
    let held = motion::motion(&bundled("prrr_2rrr"), 0.0, Some(-0.1), 20).unwrap();
    assert!(!held.guides_move());
    assert!((v(held.frames[7].bases[2]) - (origin + u * -0.1)).norm() < 1e-12);
}

/// The collision module at the pose of frame `f` of `m` (guides at `offsets`): every counted
/// pair on one level (body indices), its closed-form distance, parry's distance (0 when
/// touching), parry's signed distance when they overlap, and parry's intersection test.
#[allow(clippy::type_complexity)]
fn collision_at(
    sc: &Scenario,
    phi: f64,
    offsets: &[f64],
    t: f64,
) -> Vec<((usize, usize), f64, f64, Option<f64>, bool)> {
    let model = sc.mechanism.with_guide_offsets(offsets).unwrap();
    let spec = &sc.collision;
    let pos = pose_at(sc, phi, t);
    let mut data = Data::new(&model);
    shapes::position(&model, &mut data, &pos).unwrap();
    let layout = Layout::new(&model, spec);
    let mut analytic = shapes::body_shapes(&model, spec, &data);
    layout.push_rail_shapes(spec, &mut analytic);
    let engine = EngineBodies::new(&model, spec);
    let mut poses = Vec::new();
    engine.fill_poses(&data, &pos, &mut poses);
    layout
        .pairs()
        .unwrap()
        .iter()
        .filter(|p| p.a.layer(spec) == p.b.layer(spec))
        .map(|p| {
            let (a, b) = (layout.index(p.a), layout.index(p.b));
            (
                (a, b),
                analytic[a].distance(&analytic[b]),
                engine.distance(&poses, a, b).unwrap(),
                engine.signed_distance(&poses, a, b, 0.0).unwrap(),
                engine.intersects(&poses, a, b).unwrap(),
            )
        })
        .collect()
}

#[test]
fn rail_clearances_are_the_collision_modules_distances_and_collisions_are_parrys() {
    // The moving guide: its rail against every body it can hit, at every frame.
    let sc = bundled("prrr_2rrr_online");
    let m = motion::motion(&sc, 0.0, None, animation::FRAMES).unwrap();
    let profile = online_profile(m.duration);
    let rail = m.legs[2].rail.unwrap();
    let (mut rail_checked, mut hits) = (0, 0);
    for (k, f) in m.frames.iter().enumerate() {
        let pairs = collision_at(&sc, 0.0, &[profile.eval(f.time).offset], f.time);
        let mut closed = f64::INFINITY;
        for &((a, b), d, parry, signed, touching) in &pairs {
            if a == rail || b == rail {
                closed = closed.min(d);
                rail_checked += 1;
            }
            // Apart: parry's distance is the closed form's (to 1 nm near contact; its GJK
            // stops at a relative tolerance far away); overlapping: its depth is.
            if d > 0.0 {
                let tol = 1e-9 + 1e-7 * d;
                assert!((parry - d).abs() < tol, "frame {k}: {d} vs parry {parry}");
            } else {
                let s = signed.expect("overlapping bodies have a contact");
                assert!((s - d).abs() < 1e-9, "frame {k}: {d} vs parry {s}");
            }
            // The animation marks the pair exactly when parry finds the two intersecting
            // (away from the touching band).
            let marked = f.colliding.contains(&(a, b));
            if d.abs() > 1e-9 {
                assert_eq!(marked, touching, "frame {k}: pair ({a}, {b}) at {d} m");
            }
            if marked {
                hits += 1;
                assert!(touching);
            }
        }
        // The same number (the pose rebuilt from the frame's time, to round-off).
        let c = f.bodies[rail].clearance.expect("the rail can hit bodies");
        assert!((c - closed).abs() < 1e-12, "frame {k}: {c} vs {closed}");
    }
    assert!(
        rail_checked >= 4 * m.frames.len(),
        "{rail_checked} rail samples"
    );
    assert!(
        hits > 0,
        "the on-line path's guide brings distal3 onto its rail somewhere"
    );

    // The 3PRR's three carriage rails, at a few frames.
    let sc = bundled("3prr");
    let phi = (-30f64).to_radians();
    let m = motion::motion(&sc, phi, None, 6).unwrap();
    let rails: Vec<usize> = m.legs.iter().filter_map(|l| l.rail).collect();
    assert_eq!(rails.len(), 3);
    for f in &m.frames {
        let pairs = collision_at(&sc, phi, &[], f.time);
        for &r in &rails {
            let near = pairs
                .iter()
                .filter(|p| p.0 .0 == r || p.0 .1 == r)
                .map(|p| (p.1, p.2))
                .reduce(|x, y| if y.0 < x.0 { y } else { x })
                .expect("a rail faces other legs' bodies");
            let c = f.bodies[r].clearance.expect("the rail can hit bodies");
            assert!((c - near.0).abs() < 1e-12, "{c} vs {near:?}");
            assert!(near.0 > 0.0, "{near:?}");
            assert!((near.1 - near.0).abs() < 1e-9 + 1e-7 * near.0, "{near:?}");
        }
    }
}

#[test]
fn the_animation_marks_the_colliding_pair_at_its_frame() {
    let sc = bundled("prrr_2rrr_online");
    let m = motion::motion(&sc, 0.0, None, animation::FRAMES).unwrap();
    let (k, f) = m
        .frames
        .iter()
        .enumerate()
        .find(|(_, f)| !f.colliding.is_empty())
        .expect("the on-line path collides somewhere (the test above checks where with parry)");
    let svg = animation::svg(&m, "online");
    for &(a, b) in &f.colliding {
        for body in [a, b] {
            let colours = stroke_values(&svg, &m.bodies[body].name);
            assert_eq!(colours.len(), m.frames.len());
            assert_eq!(
                colours[k],
                animation::COLLIDING,
                "{} at frame {k}",
                m.bodies[body].name
            );
            // Red only while it collides.
            let red = colours
                .iter()
                .filter(|c| *c == animation::COLLIDING)
                .count();
            let colliding = m
                .frames
                .iter()
                .filter(|f| f.colliding.iter().any(|&(x, y)| x == body || y == body))
                .count();
            assert_eq!(red, colliding);
        }
    }
}

/// The discrete stroke colours of the body named `name` in `svg`, one per frame.
fn stroke_values(svg: &str, name: &str) -> Vec<String> {
    let start = svg
        .find(&format!("data-body=\"{name}\""))
        .unwrap_or_else(|| panic!("{name} drawn"));
    let rest = &svg[start..];
    let at = rest
        .find("attributeName=\"stroke\"")
        .expect("an animated stroke");
    let values = &rest[at..];
    let k = values.find("values=\"").unwrap() + 8;
    values[k..]
        .split('"')
        .next()
        .unwrap()
        .split(';')
        .map(String::from)
        .collect()
}

/// Well-formedness of an XML document as the animation writes it (elements, quoted attributes,
/// text, the five predefined entities; no comments, CDATA or processing instructions): every
/// tag closed in order, one root, no bare `<` or `&`. Returns the elements and the SMIL
/// animations whose value count was checked against their key times.
fn check_xml(doc: &str) -> (usize, usize) {
    let entity_ok = |s: &str| {
        s.split('&').skip(1).all(|t| {
            ["amp;", "lt;", "gt;", "quot;", "apos;"]
                .iter()
                .any(|e| t.starts_with(e))
        })
    };
    let mut stack: Vec<String> = Vec::new();
    let (mut elements, mut animations, mut roots) = (0, 0, 0);
    let mut rest = doc;
    // Each round consumes one tag and the text before it: at most one round per byte.
    for _ in 0..=doc.len() {
        let Some(open) = rest.find('<') else {
            assert!(
                rest.trim().is_empty() && entity_ok(rest),
                "text after the root"
            );
            break;
        };
        let text = &rest[..open];
        assert!(entity_ok(text), "bare & in text {text:?}");
        assert!(
            !stack.is_empty() || text.trim().is_empty(),
            "text outside the root"
        );
        let close = rest[open..].find('>').expect("tag closed") + open;
        let tag = &rest[open + 1..close];
        assert!(!tag.contains('<'), "< inside a tag: {tag:?}");
        rest = &rest[close + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
            continue;
        }
        let empty = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name = body.split_whitespace().next().expect("element name");
        let attrs = attributes(&body[name.len()..]);
        for (_, value) in &attrs {
            assert!(entity_ok(value), "bare & in an attribute of <{name}>");
        }
        if name == "animate" {
            let get = |k: &str| attrs.iter().find(|(a, _)| a == k).map(|(_, v)| v.clone());
            if let (Some(values), Some(keys)) = (get("values"), get("keyTimes")) {
                assert_eq!(
                    values.split(';').count(),
                    keys.split(';').count(),
                    "<animate {:?}>: one value per key time",
                    get("attributeName")
                );
                animations += 1;
            }
        }
        if stack.is_empty() {
            roots += 1;
        }
        elements += 1;
        if !empty {
            stack.push(name.to_string());
        }
    }
    assert!(stack.is_empty(), "unclosed {stack:?}");
    assert_eq!(roots, 1, "one root element");
    (elements, animations)
}

/// `name="value"` pairs of a tag (after its name), each quoted, names unique.
fn attributes(s: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let mut rest = s.trim_start();
    for _ in 0..=s.len() {
        if rest.is_empty() {
            return out;
        }
        let eq = rest
            .find('=')
            .unwrap_or_else(|| panic!("attribute without =: {rest:?}"));
        let name = rest[..eq].trim().to_string();
        assert!(
            !name.is_empty() && !name.contains(char::is_whitespace),
            "attribute name {name:?}"
        );
        let after = rest[eq + 1..].trim_start();
        let q = after.chars().next().expect("quoted value");
        assert!(q == '"' || q == '\'', "unquoted value of {name}");
        let end = after[1..].find(q).expect("closing quote") + 1;
        assert!(!out.iter().any(|(n, _)| n == &name), "{name} repeated");
        out.push((name, after[1..end].to_string()));
        rest = after[end + 1..].trim_start();
    }
    out
}

#[test]
fn every_kinds_animation_is_well_formed_xml() {
    let cases = [
        ("3prr", -30.0, None),
        ("3rpr", -30.0, None),
        ("prrr_2rrr_online", 0.0, None),
        ("prrr_2rrr", 0.0, Some(-0.1)),
        ("3rrr", 0.0, None),
    ];
    for (name, phi, delta) in cases {
        let sc = bundled(name);
        let m = motion::motion(&sc, f64::to_radians(phi), delta, animation::FRAMES).unwrap();
        let svg = animation::svg(&m, &format!("{name} <&> along its path"));
        let (elements, animations) = check_xml(&svg);
        let bodies = m.bodies.len();
        assert!(elements > bodies, "{name}: {elements} elements");
        // Every moving body animates its geometry and colour; a rail its colour.
        assert!(animations >= bodies, "{name}: {animations} animations");
        let rails = m.bodies.iter().filter(|b| b.rail).count();
        assert_eq!(svg.matches("data-body=\"rail").count(), rails, "{name}");
        let guides = m.legs.iter().filter(|l| l.guide.is_some()).count();
        assert_eq!(svg.matches("data-slider=").count(), guides, "{name}");
    }
    // The checker refuses what it should.
    for bad in [
        "<svg><g></svg>",
        "<svg a=1/>",
        "<svg>&x</svg>",
        "<svg/><svg/>",
    ] {
        assert!(
            std::panic::catch_unwind(|| check_xml(bad)).is_err(),
            "{bad}"
        );
    }
}
