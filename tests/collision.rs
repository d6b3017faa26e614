//! Link collisions: hand-solved distances, poses built to collide and to clear, analytic vs
//! parry on random poses, and a layer assignment that removes a known collision.

use nalgebra::{Vector2, Vector3};
use pkm_harness::collision::engine::EngineBodies;
use pkm_harness::collision::geometry::{
    convex_hull, core_penetration, point_segment_distance, segment_polygon_distance,
    segment_segment_distance, segments_intersect, Rounded,
};
use pkm_harness::collision::shapes::{self, Body, Pair};
use pkm_harness::collision::{self, layers};
use pkm_harness::data::Data;
use pkm_harness::kinematics;
use pkm_harness::scenario::collision::{CollisionSpec, LinkShape};
use pkm_harness::scenario::Scenario;
use proptest::prelude::*;
use std::path::Path;

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

const EPS: f64 = 1e-12;

#[test]
fn segment_distances_hand_solved() {
    // Parallel, facing: 1 apart.
    assert!(
        (segment_segment_distance(v(0., 0.), v(1., 0.), v(0., 1.), v(1., 1.)) - 1.0).abs() < EPS
    );
    // Parallel, offset past the end: corner (1,0) to corner (2,1), √2.
    let d = segment_segment_distance(v(0., 0.), v(1., 0.), v(2., 1.), v(3., 1.));
    assert!((d - 2f64.sqrt()).abs() < EPS);
    // Crossing diagonals of the unit square.
    assert!(segments_intersect(
        v(0., 0.),
        v(1., 1.),
        v(0., 1.),
        v(1., 0.)
    ));
    assert_eq!(
        segment_segment_distance(v(0., 0.), v(1., 1.), v(0., 1.), v(1., 0.)),
        0.0
    );
    // Touching: a T whose stem ends on the bar; and two segments sharing an endpoint.
    assert!(segments_intersect(
        v(0., 0.),
        v(2., 0.),
        v(1., 0.),
        v(1., 1.)
    ));
    assert_eq!(
        segment_segment_distance(v(0., 0.), v(2., 0.), v(1., 0.), v(1., 1.)),
        0.0
    );
    assert_eq!(
        segment_segment_distance(v(0., 0.), v(1., 0.), v(1., 0.), v(1., 5.)),
        0.0
    );
    // End to end on one line: gap 2; overlapping on one line: 0.
    assert!(
        (segment_segment_distance(v(0., 0.), v(1., 0.), v(3., 0.), v(4., 0.)) - 2.0).abs() < EPS
    );
    assert!(!segments_intersect(
        v(0., 0.),
        v(1., 0.),
        v(3., 0.),
        v(4., 0.)
    ));
    assert_eq!(
        segment_segment_distance(v(0., 0.), v(2., 0.), v(1., 0.), v(3., 0.)),
        0.0
    );
    // A T that stops short by 0.25.
    let d = segment_segment_distance(v(0., 0.), v(2., 0.), v(1., 0.25), v(1., 1.));
    assert!((d - 0.25).abs() < EPS);
    // Point–segment: above the interior, beyond the end, degenerate segment.
    assert!((point_segment_distance(v(0.5, 2.), v(0., 0.), v(1., 0.)) - 2.0).abs() < EPS);
    assert!((point_segment_distance(v(2., 1.), v(0., 0.), v(1., 0.)) - 2f64.sqrt()).abs() < EPS);
    assert!((point_segment_distance(v(3., 4.), v(0., 0.), v(0., 0.)) - 5.0).abs() < EPS);
}

#[test]
fn capsule_against_polygon_edge_and_vertex() {
    let square = convex_hull(&[v(1., 1.), v(-1., -1.), v(1., -1.), v(-1., 1.), v(0., 0.)]);
    assert_eq!(square.len(), 4, "interior point dropped: {square:?}");
    let plate = Rounded::polygon(&square, 0.0);
    // Edge: a vertical capsule at x = 3, radius 0.5, faces the edge x = 1: 2 − 0.5.
    let c = Rounded::capsule(v(3., -0.5), v(3., 0.5), 0.5);
    assert!((c.distance(&plate) - 1.5).abs() < EPS);
    // Vertex: a capsule along the diagonal from (2,2), radius 0.1: √2 − 0.1 from corner (1,1).
    let c = Rounded::capsule(v(2., 2.), v(3., 3.), 0.1);
    assert!((c.distance(&plate) - (2f64.sqrt() - 0.1)).abs() < EPS);
    // Grown plate (margin 0.25) against the same capsule: √2 − 0.35.
    let grown = Rounded::polygon(&square, 0.25);
    assert!((c.distance(&grown) - (2f64.sqrt() - 0.35)).abs() < EPS);
    // A capsule entirely inside the plate collides; one crossing an edge too.
    assert!(Rounded::capsule(v(-0.5, 0.), v(0.5, 0.), 0.1).collides(&plate));
    assert_eq!(
        segment_polygon_distance(v(0.5, 0.), v(3., 0.), &square),
        0.0
    );
    // Touching exactly (distance 0) counts as a collision.
    let t = Rounded::capsule(v(2., -1.), v(2., 1.), 1.0);
    assert_eq!(t.distance(&plate), 0.0);
    assert!(t.collides(&plate));
    // Rounded rectangle along (0,0)–(1,0), width 0.2, 0.1 past the joints, corners 0.05: spans
    // x ∈ [−0.1, 1.1], y ∈ [−0.1, 0.1]; a plate from x = 1.5 is 0.4 away, one above at y = 0.3
    // is 0.2 away.
    let r = Rounded::rounded_rectangle(v(0., 0.), v(1., 0.), 0.2, 0.1, 0.05);
    let right = Rounded::polygon(&[v(1.5, -1.), v(2.5, -1.), v(2.5, 1.), v(1.5, 1.)], 0.0);
    assert!((r.distance(&right) - 0.4).abs() < EPS);
    let above = Rounded::polygon(&[v(0.2, 0.3), v(0.8, 0.3), v(0.8, 1.), v(0.2, 1.)], 0.0);
    assert!((r.distance(&above) - 0.2).abs() < EPS);
    // Its rounded corner: the corner disc centre is (1.05, 0.05), radius 0.05; a point plate at
    // (1.05 + 0.3, 0.05 + 0.4) is 0.5 − 0.05 away.
    let dot = Rounded::polygon(&[v(1.35, 0.45)], 0.0);
    assert!((r.distance(&dot) - 0.45).abs() < EPS);
}

/// Two crossed legs and a third far below. Legs 0 and 1 pull their platform joints across each
/// other along the x axis: A0 = (−0.4, 0) → B0 = (0.2, 0), A1 = (0.4, 0) → B1 = (−0.2, 0), with
/// |AB| = 0.6 and l1 = l2 = 0.4, so each elbow sits h = √(0.4² − 0.3²) = √0.07 off the axis at
/// x = ∓0.1. With `branch1 = -1` both elbows are above the axis: the distal links are mirror
/// images about x = 0 and cross at (0, 2h/3). With `branch1 = 1` leg 1's elbow is below: the legs
/// are point-symmetric about the origin and the distal links are 2·dist(origin, M0B0) = h apart.
/// Leg 3 only completes the machine (it crosses the others' region): [`LEG3_APART`] builds it on
/// its own level.
fn crossed_toml(branch1: i32, extra: &str) -> String {
    format!(
        r#"
name = "crossed"
[links.proximal]
length = 0.4
mass = 1.0
com = 0.2
inertia = 0.01
inertia_about = "com"
[links.distal]
length = 0.4
mass = 1.0
com = 0.2
inertia = 0.01
inertia_about = "com"
[platform]
mass = 0.1
inertia = 0.001
com = [0.0, 0.0]
attachments = [[0.2, 0.0], [-0.2, 0.0], [0.0, -0.1]]
[[legs]]
base = [-0.4, 0.0]
branch = 1
actuated = true
[[legs]]
base = [0.4, 0.0]
branch = {branch1}
actuated = true
[[legs]]
base = [0.0, -0.75]
branch = 1
actuated = true
[trajectory]
kind = "raster"
centre = [0.0, 0.0]
side = 0.002
step = 0.001
horizontal_duration = 0.01
vertical_duration = 0.01
phi_deg = 0.0
profile = "quintic"
dt = 0.001
[energy]
accounting = "net"
[collision]
phi_min_deg = -1.0
phi_max_deg = 1.0
grid = 2
path_points = 0
requested_phi_deg = [0.0, 1.0]
min_leg_measure = 0.0
min_parallel_measure = 0.0
{extra}
"#
    )
}

fn crossed(branch1: i32, extra: &str) -> Scenario {
    Scenario::from_toml(&crossed_toml(branch1, extra), Path::new("crossed.toml"))
        .expect("valid scenario")
}

/// Leg 3 on a level of its own.
const LEG3_APART: &str = "proximal_layers = [0, 0, 2]\ndistal_layers = [0, 0, 2]";

const D01: Pair = Pair {
    a: Body::Distal(0),
    b: Body::Distal(1),
};

/// Analytic and parry distances of `pair` at `pose`.
fn both(s: &Scenario, pose: Vector3<f64>, pair: Pair) -> (f64, f64, bool) {
    let m = &s.mechanism;
    let n = m.n_legs();
    let mut data = Data::new(m);
    kinematics::position(m, &mut data, &pose).expect("reachable");
    let sh = shapes::body_shapes(m, &s.collision, &data);
    let eng = EngineBodies::new(m, &s.collision);
    let mut poses = Vec::new();
    eng.fill_poses(&data, &pose, &mut poses);
    let (a, b) = (pair.a.index(n), pair.b.index(n));
    (
        sh[a].distance(&sh[b]),
        eng.distance(&poses, a, b).unwrap(),
        eng.intersects(&poses, a, b).unwrap(),
    )
}

#[test]
fn pose_built_to_collide() {
    let s = crossed(-1, "");
    let h = 0.07f64.sqrt();
    let mut data = Data::new(&s.mechanism);
    kinematics::position(&s.mechanism, &mut data, &Vector3::zeros()).unwrap();
    assert!((data.legs[0].elbow - v(-0.1, h)).norm() < 1e-12);
    assert!((data.legs[1].elbow - v(0.1, h)).norm() < 1e-12);
    // The distal segments cross: analytic distance is −(r + r) = −0.03 exactly; parry intersects.
    let (da, dp, hit) = both(&s, Vector3::zeros(), D01);
    assert!((da + 0.03).abs() < 1e-12, "{da}");
    assert_eq!(dp, 0.0);
    assert!(hit);
    let r = collision::validate_scenario(&s).unwrap();
    assert!(
        r.rows.iter().all(|row| row.colliding == row.poses),
        "every pose collides"
    );
    assert!(r.feasible.is_empty());
    let k = r.pairs.iter().position(|p| *p == D01).unwrap();
    assert!(r.rows.iter().all(|row| row.overlap_mask & (1 << k) != 0));
    assert!(r.limiting.iter().any(|l| l.pair == D01));
    assert_eq!(r.agreement.failures, 0);
}

#[test]
fn pose_built_to_clear() {
    let s = crossed(1, LEG3_APART);
    let h = 0.07f64.sqrt();
    // Point-symmetric legs: the distal links are h apart, the capsules h − 0.03.
    let (da, dp, hit) = both(&s, Vector3::zeros(), D01);
    assert!((da - (h - 0.03)).abs() < 1e-12, "{da}");
    assert!((dp - (h - 0.03)).abs() < 1e-9, "{dp}");
    assert!(!hit);
    // Nothing else of legs 1 and 2 meets either (the proximal links are 0.4 long from
    // A = (∓0.4, 0) to M = (∓0.1, ±h), far from the other leg and the platform).
    let r = collision::validate_scenario(&s).unwrap();
    let home = r.rows.iter().find(|row| row.phi.abs() < 1e-12).unwrap();
    assert_eq!(home.colliding, 0);
    assert!(home.min_clearance.unwrap().0 > 0.0);
}

#[test]
fn layer_assignment_removes_a_known_collision() {
    // One level for legs 1 and 2: their crossed distal links collide everywhere, and nothing else.
    let r1 = collision::validate_scenario(&crossed(-1, LEG3_APART)).unwrap();
    assert!(r1.feasible.is_empty());
    assert_eq!(r1.limits[1].pairs, vec![D01]);
    assert!(r1.limiting.iter().all(|l| l.pair == D01));
    let k = r1.pairs.iter().position(|p| *p == D01).unwrap();
    // Distal link 2 on a level of its own clears every pose; the pair still overlaps in the
    // plane, it just no longer counts.
    let apart = "proximal_layers = [0, 0, 2]\ndistal_layers = [0, 1, 2]";
    let r2 = collision::validate_scenario(&crossed(-1, apart)).unwrap();
    assert!(r2.rows.iter().all(|row| row.colliding == 0));
    assert_eq!(r2.feasible.len(), 1);
    assert!(r2.rows.iter().all(|row| row.overlap_mask & (1 << k) != 0));
    // The search's own fix (over every planar overlap, leg 3's included) separates the pair and,
    // built that way, clears every pose too.
    let fix = &r1.layers.fewest;
    assert!(fix.layers >= 2);
    assert_ne!(fix.distal[0], fix.distal[1]);
    let layers = format!(
        "proximal_layers = {:?}\ndistal_layers = {:?}\nplatform_layer = {}",
        fix.proximal, fix.distal, fix.platform
    );
    let r3 = collision::validate_scenario(&crossed(-1, &layers)).unwrap();
    assert!(r3.rows.iter().all(|row| row.colliding == 0));
    // With one level no band exists; with the fix's count, the whole sweep.
    assert!(r1.layers.best[0].band.is_none());
    let best = &r1.layers.best[fix.layers - 1];
    assert_eq!(best.band.map(|b| b.degrees()), Some("[-1°, 1°]".into()));
}

#[test]
fn layer_search_on_hand_made_graphs() {
    // A triangle of conflicts among bodies 0, 1, 2 needs three layers; a 4-cycle needs two.
    let pairs = [(0, 1), (1, 2), (0, 2), (2, 3), (0, 3)];
    let tri = 0b00111;
    let (k, l) = layers::fewest_layers(4, &pairs, tri);
    assert_eq!(k, 3);
    assert!(l[0] != l[1] && l[1] != l[2] && l[0] != l[2]);
    let cycle = 0b11011; // 0-1, 1-2, 2-3, 3-0
    let (k, l) = layers::fewest_layers(4, &pairs, cycle);
    assert_eq!(k, 2);
    assert_eq!(l, vec![0, 1, 0, 1]);
    assert_eq!(layers::fewest_layers(4, &pairs, 0).0, 1);
    // Stirling sums: 7 bodies in ≤ 2 layers = 1 + 63 assignments.
    assert_eq!(layers::count_assignments(7, 2), 64.0);
}

#[test]
fn collision_groups_encode_layers_and_joints() {
    let spec = CollisionSpec {
        distal_layers: vec![0, 1, 0],
        ..CollisionSpec::default()
    };
    let n = 3;
    let g: Vec<(u32, u32)> = (0..7)
        .map(|k| shapes::collision_groups(&spec, n, k).unwrap())
        .collect();
    let interact = |a: Body, b: Body| {
        let (ma, fa) = g[a.index(n)];
        let (mb, fb) = g[b.index(n)];
        ma & fb != 0 && mb & fa != 0
    };
    assert!(
        !interact(Body::Proximal(0), Body::Distal(0)),
        "share the elbow"
    );
    assert!(!interact(Body::Distal(2), Body::Platform), "share B3");
    assert!(
        !interact(Body::Distal(0), Body::Distal(1)),
        "different layers"
    );
    assert!(interact(Body::Distal(0), Body::Distal(2)));
    assert!(interact(Body::Proximal(1), Body::Platform));
    // Symmetric, and exactly the counted same-layer pairs.
    let pairs = shapes::pairs(n).unwrap();
    let counted = (0..7)
        .flat_map(|a| (0..7).map(move |b| (a, b)))
        .filter(|&(a, b)| a < b && interact(Body::from_index(a, n), Body::from_index(b, n)))
        .count();
    let same = pairs
        .iter()
        .filter(|p| p.a.layer(&spec) == p.b.layer(&spec))
        .count();
    assert_eq!(counted, same);
}

fn bundled(name: &str) -> Scenario {
    Scenario::from_file(format!("scenarios/{name}.toml")).unwrap()
}

fn check_agreement(
    s: &Scenario,
    spec: &CollisionSpec,
    pose: Vector3<f64>,
) -> Result<(), TestCaseError> {
    let m = &s.mechanism;
    let mut data = Data::new(m);
    kinematics::position(m, &mut data, &pose).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let sh = shapes::body_shapes(m, spec, &data);
    let eng = EngineBodies::new(m, spec);
    let mut poses = Vec::new();
    eng.fill_poses(&data, &pose, &mut poses);
    for p in shapes::pairs(m.n_legs()).unwrap() {
        let (a, b) = (p.a.index(m.n_legs()), p.b.index(m.n_legs()));
        let da = sh[a].distance(&sh[b]);
        let dp = eng.distance(&poses, a, b).unwrap();
        let hit = eng.intersects(&poses, a, b).unwrap();
        if da.abs() > 1e-9 {
            prop_assert_eq!(da <= 0.0, hit, "{} at {:?}: analytic {}", p, pose, da);
            prop_assert_eq!(
                da <= 0.0,
                dp == 0.0,
                "{} at {:?}: analytic {}, parry {}",
                p,
                pose,
                da,
                dp
            );
        }
        if da > 0.0 {
            prop_assert!(
                (da - dp).abs() < 1e-6,
                "{} at {:?}: analytic {}, parry {}",
                p,
                pose,
                da,
                dp
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn analytic_agrees_with_parry_on_random_poses(
        which in 0usize..3,
        x in -0.1f64..0.1,
        y in -0.1f64..0.1,
        phi in -std::f64::consts::PI..std::f64::consts::PI,
        wide in 0.01f64..0.12,
        rect in any::<bool>(),
    ) {
        let s = bundled(["3rrr", "4rrr", "prrr_2rrr"][which]);
        let spec = CollisionSpec {
            proximal_width: wide,
            distal_width: 0.8 * wide,
            link_shape: if rect {
                LinkShape::RoundedRectangle { corner_radius: 0.2 * wide, end_margin: 0.5 * wide }
            } else {
                LinkShape::Capsule
            },
            platform_margin: 0.5 * wide,
            ..s.collision.clone()
        };
        check_agreement(&s, &spec, Vector3::new(x, y, phi))?;
    }
}

#[test]
fn documented_block_matches_the_defaults() {
    // Uncommenting each bundled scenario's `[collision]` block must change nothing.
    for name in ["3rrr", "4rrr", "prrr_2rrr"] {
        let path = format!("scenarios/{name}.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let start = text.find("# [collision]").expect("commented block");
        let mut out = text[..start].to_string();
        for line in text[start..].lines() {
            let l = line.trim_start_matches("# ");
            let is_field = l == "[collision]"
                || l.split_once(" = ")
                    .is_some_and(|(k, _)| k.chars().all(|c| c.is_ascii_lowercase() || c == '_'));
            out.push_str(if is_field { l } else { line });
            out.push('\n');
        }
        let plain = Scenario::from_file(&path).unwrap();
        let spelled = Scenario::from_toml(&out, Path::new(&path)).unwrap();
        assert_eq!(plain.collision, spelled.collision, "{name}");
        assert_eq!(
            plain.collision.proximal_layers,
            vec![0; plain.mechanism.n_legs()]
        );
    }
}

#[test]
fn bad_collision_fields_are_named() {
    let bad = [
        ("link_shape = \"oval\"", "collision.link_shape"),
        ("distal_layers = [0, 1]", "collision.distal_layers"),
        ("proximal_width = -0.01", "collision.proximal_width"),
        ("phi_step_deg = 0.0", "collision.phi_step_deg"),
        ("max_layers = 0", "collision.max_layers"),
        ("platform_margin = nan", "collision.platform_margin"),
        (
            "link_shape = \"rounded_rectangle\"\ncorner_radius = 0.02",
            "collision.corner_radius",
        ),
        ("corner_radius = 0.001", "collision.corner_radius"),
    ];
    for (extra, field) in bad {
        let e = Scenario::from_toml(&crossed_toml(1, extra), Path::new("bad.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(field), "{extra}: {msg}");
        assert!(msg.starts_with("bad.toml"), "{msg}");
    }
}

#[test]
fn requested_range_must_lie_in_the_sweep() {
    let text = crossed_toml(1, "").replace(
        "requested_phi_deg = [0.0, 1.0]",
        "requested_phi_deg = [0.0, 5.0]",
    );
    let e = Scenario::from_toml(&text, Path::new("bad.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("collision.requested_phi_deg") && e.contains("outside the sweep"),
        "{e}"
    );
}

#[test]
fn outputs_are_deterministic() {
    let s = crossed(-1, LEG3_APART);
    let a = collision::validate_scenario(&s).unwrap();
    let b = collision::validate_scenario(&s).unwrap();
    assert_eq!(a, b);
    let csv = collision::table::csv(&a).unwrap();
    assert_eq!(csv, collision::table::csv(&b).unwrap());
    let text = String::from_utf8(csv).unwrap();
    assert_eq!(text.lines().count(), 1 + a.rows.len());
    let pairs = String::from_utf8(collision::table::pairs_csv(&a).unwrap()).unwrap();
    assert_eq!(
        pairs,
        String::from_utf8(collision::table::pairs_csv(&b).unwrap()).unwrap()
    );
    assert!(pairs.contains("distal1/distal2"));
    // One row per (φ, pair) overlapping in the plane.
    let overlaps: u32 = a.rows.iter().map(|r| r.overlap_mask.count_ones()).sum();
    assert_eq!(pairs.lines().count(), 1 + overlaps as usize);
    let svgs = collision::svg::limiting_drawings(&a).unwrap();
    assert!(!svgs.is_empty());
    let (stem, svg) = svgs
        .iter()
        .find(|(s, _)| s.contains("distal1-distal2"))
        .unwrap();
    assert!(stem.starts_with("crossed_"));
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains(collision::svg::HIGHLIGHT));
    assert_eq!(svgs, collision::svg::limiting_drawings(&b).unwrap());
}

#[test]
fn sensor_specs_place_the_engine_shapes_on_simulation_bodies() {
    // A simulation link body has its origin at the proximal joint and x along the link; the
    // sensor's local pose must put the shape where the sweep's engine puts it.
    use parry2d_f64::math::{Pose, Vector};
    use pkm_harness::collision::engine::{body_pose, sensors};
    let s = bundled("4rrr");
    let m = &s.mechanism;
    let pose = Vector3::new(0.03, -0.02, 0.4);
    let mut data = Data::new(m);
    kinematics::position(m, &mut data, &pose).unwrap();
    for sp in sensors(m, &s.collision).unwrap() {
        let frame = match sp.body {
            Body::Proximal(i) => {
                let st = &data.legs[i];
                Pose::new(Vector::new(st.base.x, st.base.y), st.theta())
            }
            Body::Distal(i) => {
                let st = &data.legs[i];
                Pose::new(Vector::new(st.elbow.x, st.elbow.y), st.beta())
            }
            Body::Platform => Pose::new(Vector::new(pose.x, pose.y), pose.z),
            Body::Rail(_) => unreachable!("the RRR sensors list no rail"),
        };
        let world = frame * sp.local_pose;
        let want = body_pose(&data, &pose, sp.body);
        assert!(
            (world.translation - want.translation).length() < 1e-12,
            "{}",
            sp.body
        );
        assert!(
            (world.rotation.angle() - want.rotation.angle()).abs() < 1e-12,
            "{}",
            sp.body
        );
        let n = m.n_legs();
        assert_eq!(sp.memberships, 1 << sp.body.index(n));
        for other in Body::all(n) {
            let counted = Pair::new(sp.body, other, n).is_some();
            assert_eq!(
                sp.filter & (1 << other.index(n)) != 0,
                counted,
                "{} / {}",
                sp.body,
                other
            );
        }
    }
}

#[test]
fn penetration_depth_hand_solved_and_shortest() {
    // A plus: the horizontal core (−1, 0)–(1, 0) and the vertical (0, −0.5)–(0, 2). Their
    // Minkowski difference is a parallelogram whose nearest edge is 0.5 from the origin (the
    // vertical segment's lower end above the horizontal line), so the cores need 0.5 to part.
    let (a, b) = ([v(-1., 0.), v(1., 0.)], [v(0., -0.5), v(0., 2.)]);
    assert!((core_penetration(&a, &b) - 0.5).abs() < EPS);
    // Grown by 0.1 each: 0.7. Touching capsules: 0; apart by 0.05 between cores: 0.15.
    let h = Rounded::capsule(a[0], a[1], 0.1);
    assert!((h.penetration(&Rounded::capsule(b[0], b[1], 0.1)) - 0.7).abs() < EPS);
    assert_eq!(
        h.penetration(&Rounded::capsule(v(0., 0.2), v(0., 1.), 0.1)),
        0.0
    );
    assert!((h.penetration(&Rounded::capsule(v(0., 0.05), v(0., 1.), 0.1)) - 0.15).abs() < EPS);
    // Shortest: moving the vertical capsule by 0.7 + 1e-9 straight up separates the two; by
    // 0.7 − 1e-6 in any of 720 directions it still overlaps.
    let moved = |d: Vector2<f64>| Rounded::capsule(b[0] + d, b[1] + d, 0.1);
    assert!(h.distance(&moved(v(0., 0.7 + 1e-9))) > 0.0);
    for k in 0..720 {
        let t = (k as f64 * 0.5).to_radians();
        let d = v(t.cos(), t.sin()) * (0.7 - 1e-6);
        assert!(
            h.distance(&moved(d)) <= 0.0,
            "direction {}°",
            k as f64 * 0.5
        );
    }
    // A segment inside a square 0.2 from its right edge, 1.8 from its left: 0.2 (exact SAT).
    let square = [v(-1., -1.), v(1., -1.), v(1., 1.), v(-1., 1.)];
    assert!((core_penetration(&[v(0.8, -2.), v(0.8, 2.)], &square) - 0.2).abs() < EPS);
    // Sliding one capsule across another, the depth keeps growing past the point where the
    // centre lines meet (−distance would stay at r₁ + r₂ = 0.2 from there on).
    let depth_at = |y: f64| h.penetration(&Rounded::capsule(v(0., y), v(0., y + 3.), 0.1));
    let ys = [0.3, 0.15, 0.0, -0.2, -0.4];
    let depths: Vec<f64> = ys.iter().map(|&y| depth_at(y)).collect();
    assert!(depths.windows(2).all(|w| w[1] > w[0]), "{depths:?}");
    assert!((depths[0] - 0.0).abs() < EPS && (depths[4] - 0.6).abs() < EPS);
}

/// Penetration depth of two rounded convex cores from their support functions alone (no
/// separating axes): `min over unit n of h_P(n) + h_Q(−n) + r_P + r_Q`, the distance from the
/// origin to the boundary of the grown Minkowski difference when it contains the origin. A grid
/// of directions, then a ternary search around the best one (the minimum sits at a kink of the
/// piecewise-sinusoidal sum, which the search brackets).
fn support_depth(p: &Rounded, q: &Rounded) -> f64 {
    let h = |s: &[Vector2<f64>], n: Vector2<f64>| {
        s.iter()
            .map(|x| x.dot(&n))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let f = |a: f64| {
        let n = v(a.cos(), a.sin());
        h(p.core.points(), n) + h(q.core.points(), -n) + p.radius + q.radius
    };
    const GRID: usize = 20_000;
    let step = std::f64::consts::TAU / GRID as f64;
    let (mut best, mut at) = (f64::INFINITY, 0.0);
    for k in 0..GRID {
        let a = k as f64 * step;
        if f(a) < best {
            (best, at) = (f(a), a);
        }
    }
    let (mut lo, mut hi) = (at - step, at + step);
    for _ in 0..200 {
        let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if f(m1) < f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    best.min(f(0.5 * (lo + hi)))
}

/// The closed form's signed distance of overlapping shapes (separating axes on both cores'
/// edge normals, `geometry::core_penetration`) is minus the depth the support functions give,
/// over random capsules, rounded rectangles and rounded triangles (the platform's shape), many
/// with overlapping cores: two independent formulations of the same depth.
#[test]
fn penetration_depth_equals_the_support_function_minimum() {
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pt = |s: f64| v(s * (rnd() - 0.5), s * (rnd() - 0.5));
    let mut shapes = Vec::new();
    for k in 0..300 {
        shapes.push(match k % 3 {
            0 => Rounded::capsule(pt(0.6), pt(0.6), 0.01 + 0.03 * (k % 7) as f64 / 7.0),
            1 => Rounded::rounded_rectangle(pt(0.6), pt(0.6), 0.04, 0.01, 0.005),
            _ => Rounded::polygon(&[pt(0.3), pt(0.3), pt(0.3)], 0.02),
        });
    }
    let (mut checked, mut cores_overlap, mut worst) = (0, 0, 0.0_f64);
    for (a, b) in shapes.iter().zip(shapes.iter().skip(1)) {
        if a.distance(b) > 0.0 {
            continue;
        }
        let e = (a.signed_distance(b) + support_depth(a, b)).abs();
        worst = worst.max(e);
        checked += 1;
        if pkm_harness::collision::geometry::core_distance(a.core.points(), b.core.points()) <= 0.0
        {
            cores_overlap += 1;
        }
    }
    println!(
        "{checked} overlapping pairs ({cores_overlap} with overlapping cores): worst {worst:e} m"
    );
    assert!(
        checked >= 50 && cores_overlap >= 20,
        "{checked}, {cores_overlap}"
    );
    assert!(worst < 1e-12, "worst difference {worst:e} m");
}

#[test]
fn least_shared_weight_on_hand_made_graphs() {
    // A triangle of conflicts 0-1, 1-2, 0-2 weighted 3, 1, 2: two layers must leave one edge
    // on a level, the lightest (1-2); three separate all; one leaves all three (6).
    let pairs = [(0, 1), (1, 2), (0, 2), (2, 3)];
    let (tri, w) = (0b0111, [3.0, 1.0, 2.0, 5.0]);
    let (l, x) = layers::least_shared_weight(4, &pairs, tri, &w, 2, 1000).unwrap();
    assert_eq!(x, 1.0);
    assert_eq!(l[1], l[2]);
    assert_ne!(l[0], l[1]);
    assert_eq!(
        layers::least_shared_weight(4, &pairs, tri, &w, 3, 1000)
            .unwrap()
            .1,
        0.0
    );
    assert_eq!(
        layers::least_shared_weight(4, &pairs, tri, &w, 1, 1000)
            .unwrap()
            .1,
        6.0
    );
    // Pair 2-3 is not a conflict: its weight never counts. Too many assignments: None.
    assert_eq!(
        layers::least_shared_weight(4, &pairs, 0b1000, &w, 1, 1000)
            .unwrap()
            .1,
        5.0
    );
    assert_eq!(
        layers::least_shared_weight(4, &pairs, 0, &w, 1, 1000)
            .unwrap()
            .1,
        0.0
    );
    assert!(layers::least_shared_weight(4, &pairs, tri, &w, 2, 3).is_none());
}

#[test]
fn verdict_one_extra_layer_fixes_the_crossed_legs() {
    // The pose built to collide: only the crossed distal links meet (the scenario's layers are
    // ignored: the verdict searches its own assignment).
    let s = crossed(-1, "");
    let h = 0.07f64.sqrt();
    let mut spec = s.collision.clone();
    spec.max_layers = 1;
    let one = collision::layered_verdict(&s.mechanism, &spec, &[Vector3::zeros()]).unwrap();
    assert_eq!(one.conflicts, vec![D01]);
    assert_eq!(one.layers_needed, 2);
    assert!(!one.feasible());
    // Graded by the penetration: the other distal's far end lies h from each centre line, its
    // elbow h/2 (the lines are 0.4 long and cross at 2h/3), so the centre lines part after h/2,
    // the capsules after h/2 + 2 × 0.015.
    assert!(
        (one.violation - (h / 2.0 + 0.03)).abs() < 1e-12,
        "{}",
        one.violation
    );
    // One more level separates them: violation 0, the two distal links on different levels.
    spec.max_layers = 2;
    let two = collision::layered_verdict(&s.mechanism, &spec, &[Vector3::zeros()]).unwrap();
    assert!(two.feasible());
    assert_eq!(two.violation, 0.0);
    let n = 3;
    assert_ne!(
        two.assignment[Body::Distal(0).index(n)],
        two.assignment[Body::Distal(1).index(n)]
    );
    // Built that way (the assignment as the scenario's layers), the sweep agrees: no collision.
    let l = &two.assignment;
    let layers = format!(
        "proximal_layers = {:?}\ndistal_layers = {:?}\nplatform_layer = {}",
        &l[..n],
        &l[n..2 * n],
        l[2 * n]
    );
    let r = collision::validate_scenario(&crossed(-1, &layers)).unwrap();
    let home = r.rows.iter().find(|row| row.phi.abs() < 1e-12).unwrap();
    assert_eq!(home.colliding, 0);
    // The point-symmetric legs: their distal links clear (h − 0.03 apart), and only leg 3's
    // distal link, rising from below, meets leg 2's (now below the axis); an unreachable pose
    // is skipped and counted.
    let clear = crossed(1, "");
    let far = Vector3::new(5.0, 0.0, 0.0);
    let c = collision::layered_verdict(&clear.mechanism, &spec, &[Vector3::zeros(), far]).unwrap();
    let d12 = Pair {
        a: Body::Distal(1),
        b: Body::Distal(2),
    };
    assert_eq!(c.conflicts, vec![d12]);
    assert_eq!((c.layers_needed, c.violation), (2, 0.0));
    assert_eq!((c.poses, c.unreachable), (2, 1));
}

#[test]
fn verdict_over_the_bundled_3rrr_needs_three_levels_for_the_whole_range() {
    // The bundled 3RRR over its 11 × 11 grid at φ = 0°, 10°, …, 90°: one build must serve every
    // orientation, so the conflicts of all of them count together (the sweep's own result:
    // three levels for [0°, 90°], the distal links each on its own).
    let s = bundled("3rrr");
    let (positions, n_grid) = collision::sweep::positions(&s).unwrap();
    let poses_at = |deg: f64| -> Vec<Vector3<f64>> {
        positions[..n_grid]
            .iter()
            .map(|p| Vector3::new(p.x, p.y, deg.to_radians()))
            .collect()
    };
    let all: Vec<Vector3<f64>> = (0..=9).flat_map(|k| poses_at(10.0 * k as f64)).collect();
    let v = collision::layered_verdict(&s.mechanism, &s.collision, &all).unwrap();
    assert_eq!(s.collision.max_layers, 3);
    assert_eq!(v.layers_needed, 3);
    assert_eq!(v.violation, 0.0);
    let distal = |i, j| Pair {
        a: Body::Distal(i),
        b: Body::Distal(j),
    };
    assert_eq!(v.conflicts, vec![distal(0, 1), distal(0, 2), distal(1, 2)]);
    // The sweep's single-level band around 0° reaches 50°: there one level suffices.
    let low = collision::layered_verdict(&s.mechanism, &s.collision, &poses_at(40.0)).unwrap();
    assert_eq!((low.layers_needed, low.violation), (1, 0.0));
    // With two levels allowed the triangle cannot be separated: the violation is the least
    // depth of the three pairs (the one left on a shared level), and positive.
    let mut two = s.collision.clone();
    two.max_layers = 2;
    let mut o = collision::Overlaps::new(3).unwrap();
    o.add(&s.mechanism, &two, &all).unwrap();
    let v2 = o.verdict(2);
    let least = o
        .depth
        .iter()
        .copied()
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    assert!(!v2.feasible() && v2.violation > 0.0);
    assert!(
        (v2.violation - least).abs() < 1e-15,
        "{} vs {least}",
        v2.violation
    );
}

/// The layered-feasibility check fails when the fewest layers that clear the requested range
/// exceed what the scenario allows: the 3RRR needs three layers over 0…90°, so allowing two
/// must fail it, and allowing three must pass it.
#[test]
fn layered_feasibility_check_can_fail() {
    let mut r = collision::validate_scenario(&bundled("3rrr")).unwrap();
    let find = |r: &collision::CollisionReport| {
        pkm_harness::agreement::collision::checks(r)
            .into_iter()
            .find(|c| c.name.contains("feasible with layers"))
            .expect("the layered-feasibility check")
    };
    let needed = r.layers.fewest.layers;
    assert!(needed >= 2, "the 3RRR needs more than one layer over 0…90°");
    r.spec.max_layers = needed;
    assert!(find(&r).passed(), "{}", find(&r).detail);
    r.spec.max_layers = needed - 1;
    let c = find(&r);
    assert!(!c.passed(), "{}", c.detail);
    assert!(c.detail.contains("max_layers"), "{}", c.detail);
}
