//! Ground rails as collision bodies and the true signed distance: a rail's extent from the
//! scenario, a link placed by hand across and beside it (both determinations), the pairs a
//! rail is excluded from, hand-solved penetration depths of crossing capsules (closed form and
//! parry's contact query), and the per-assignment clearance against the pair distances.

use nalgebra::{Vector2, Vector3};
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query;
use pkm_harness::collision::engine::{body_shape, EngineBodies};
use pkm_harness::collision::geometry::Rounded;
use pkm_harness::collision::shapes::{Body, Layout};
use pkm_harness::collision::{self};
use pkm_harness::data::Data;
use pkm_harness::scenario::Scenario;

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

fn bundled(name: &str) -> Scenario {
    Scenario::from_file(format!("scenarios/{name}.toml")).expect("bundled scenario")
}

/// parry's signed distance (its contact query, any separation) between two placed shapes.
fn parry_signed(
    p1: &Pose,
    s1: &dyn parry2d_f64::shape::Shape,
    p2: &Pose,
    s2: &dyn parry2d_f64::shape::Shape,
) -> f64 {
    query::contact(p1, s1, p2, s2, 1.0)
        .expect("supported")
        .expect("within the prediction")
        .dist
}

#[test]
fn guide_rail_spans_the_guide_travel_and_skips_its_own_proximal_link() {
    let s = bundled("prrr_2rrr");
    let layout = Layout::new(&s.mechanism, &s.collision);
    // Leg 3 rides on a guide along x through (0, −0.5) m, δ ∈ [−0.3, 0.3] m by default.
    assert_eq!(layout.bodies.last(), Some(&Body::Rail(2)));
    assert_eq!(layout.rails.len(), 1);
    let (a, b) = layout.rails[0];
    assert!((a - v(-0.3, -0.5)).norm() < 1e-12, "{a:?}");
    assert!((b - v(0.3, -0.5)).norm() < 1e-12, "{b:?}");
    let pairs = layout.pairs().unwrap();
    let has = |x: Body, y: Body| {
        pairs
            .iter()
            .any(|p| (p.a, p.b) == (x, y) || (p.a, p.b) == (y, x))
    };
    // Its own proximal link has its base joint on it: not counted; everything else is.
    assert!(!has(Body::Rail(2), Body::Proximal(2)));
    assert!(has(Body::Rail(2), Body::Distal(2)));
    assert!(has(Body::Rail(2), Body::Distal(0)));
    assert!(has(Body::Rail(2), Body::Proximal(1)));
    assert!(has(Body::Rail(2), Body::Platform));
    // The RRR scenarios have no rails: the same pairs as before.
    let r = bundled("3rrr");
    let l3 = Layout::new(&r.mechanism, &r.collision);
    assert_eq!(l3.pairs().unwrap(), collision::shapes::pairs(3).unwrap());
}

#[test]
fn prr_rails_skip_their_own_leg_and_each_other() {
    let s = bundled("3prr");
    let layout = Layout::new(&s.mechanism, &s.collision);
    assert_eq!(layout.rails.len(), 3);
    let pairs = layout.pairs().unwrap();
    for i in 0..3 {
        for p in &pairs {
            let other = match (p.a, p.b) {
                (Body::Rail(j), o) | (o, Body::Rail(j)) if j == i => o,
                _ => continue,
            };
            assert!(!matches!(other, Body::Rail(_)), "{p}");
            assert_ne!(other, Body::Proximal(i), "{p}: the carriage rides on it");
            assert_ne!(
                other,
                Body::Distal(i),
                "{p}: the link pinned to the carriage"
            );
        }
        // Each rail meets the other two legs' carriages and links and the platform: 5 pairs.
        let n = pairs
            .iter()
            .filter(|p| p.a == Body::Rail(i) || p.b == Body::Rail(i))
            .count();
        assert_eq!(n, 5, "rail{}", i + 1);
    }
}

/// A distal link laid by hand parallel to the guide rail at centre-line offset `h` (m),
/// overlapping it along x: the closed form and parry against the hand-solved signed distance
/// `h − (r_rail + r_link)`.
fn distal_beside_rail(h: f64) -> (f64, f64, f64) {
    let s = bundled("prrr_2rrr");
    let spec = &s.collision;
    let layout = Layout::new(&s.mechanism, spec);
    let mut rails = Vec::new();
    layout.push_rail_shapes(spec, &mut rails);
    let l2 = s.mechanism.legs[0].distal.length;
    let (a, b) = (v(-0.1, -0.5 + h), v(-0.1 + l2, -0.5 + h));
    let link = Rounded::capsule(a, b, 0.5 * spec.distal_width);
    let closed = rails[0].signed_distance(&link);
    let engine = EngineBodies::new(&s.mechanism, spec);
    let mut data = Data::new(&s.mechanism);
    let pos = Vector3::new(0.0, 0.0, 0.0);
    collision::shapes::position(&s.mechanism, &mut data, &pos).unwrap();
    let mut poses = Vec::new();
    engine.fill_poses(&data, &pos, &mut poses);
    let rail_pose = poses[layout.index(Body::Rail(2))];
    let link_pose = Pose::new(Vector::new(0.5 * (a.x + b.x), a.y), 0.0);
    let link_shape = body_shape(&s.mechanism, spec, Body::Distal(0));
    let rail_shape = body_shape(&s.mechanism, spec, Body::Rail(2));
    let parry = parry_signed(
        &rail_pose,
        rail_shape.as_ref(),
        &link_pose,
        link_shape.as_ref(),
    );
    let hand = h - 0.5 * (spec.proximal_width + spec.distal_width);
    (closed, parry, hand)
}

#[test]
fn link_across_and_beside_a_rail_both_determinations() {
    let mut checked = 0;
    // Clear by 5 mm, touching, overlapping by 10 mm (cores apart), and the centre lines 4 mm
    // apart.
    for h in [0.045, 0.040, 0.030, 0.004] {
        let (closed, parry, hand) = distal_beside_rail(h);
        assert!((closed - hand).abs() < 1e-12, "h = {h}: {closed} vs {hand}");
        // The engines' distance tolerance (CollisionSpec::distance_tolerance, 1e-6 m).
        assert!(
            (parry - hand).abs() < 1e-6,
            "h = {h}: parry {parry} vs {hand}"
        );
        assert_eq!(closed > 0.0, h > 0.0405, "h = {h}");
        checked += 1;
    }
    assert_eq!(checked, 4);
}

#[test]
fn crossing_capsules_penetration_hand_solved() {
    // A bar from (−1, 0) to (1, 0) and a post from (0, −d) up to (0, 1), both of radius r: the
    // post's lower end is d below the bar's centre line, so the shortest separation lifts the
    // post by d + 2r (the bar's normal); sideways would take 1 + 2r.
    for (r, d) in [(0.02, 0.01), (0.015, 0.3), (0.025, 0.0)] {
        let bar = Rounded::capsule(v(-1.0, 0.0), v(1.0, 0.0), r);
        let post = Rounded::capsule(v(0.0, -d), v(0.0, 1.0), r);
        let want = -(d + 2.0 * r);
        let closed = bar.signed_distance(&post);
        assert!((closed - want).abs() < 1e-12, "r = {r}, d = {d}: {closed}");
        assert!((post.signed_distance(&bar) - want).abs() < 1e-12);
        // The verdict's distance keeps its floor at −2r, the same sign.
        assert!((bar.distance(&post) + 2.0 * r).abs() < 1e-12);
        let (bs, ps) = (
            parry2d_f64::shape::Capsule::new_x(1.0, r),
            parry2d_f64::shape::Capsule::new_y(0.5 * (1.0 + d), r),
        );
        let parry = parry_signed(
            &Pose::IDENTITY,
            &bs,
            &Pose::new(Vector::new(0.0, 0.5 * (1.0 - d)), 0.0),
            &ps,
        );
        assert!(
            (parry - want).abs() < 1e-6,
            "r = {r}, d = {d}: parry {parry}"
        );
    }
}

#[test]
fn sweep_covers_rail_pairs_and_per_assignment_clearance_is_the_pair_minimum() {
    let s = bundled("3prr");
    let r = collision::validate_scenario(&s).unwrap();
    let rail_pairs: Vec<usize> = r
        .pairs
        .iter()
        .enumerate()
        .filter(|(_, p)| matches!(p.b, Body::Rail(_)))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(rail_pairs.len(), 15);
    // The agreement covers them: every pair is sampled at every reachable pose.
    assert!(r.agreement.samples > 0);
    assert_eq!(r.agreement.failures, 0, "{:?}", r.agreement.listed.first());
    assert!(r.agreement.max_separated_error <= s.collision.distance_tolerance);
    assert!(r.agreement.penetration_samples > 0);
    assert!(r.agreement.max_penetration_error <= s.collision.distance_tolerance);
    // The 1-layer curve is the minimum over every pair; each curve at most the 1-layer value.
    assert_eq!(r.curves[0].name, "1 layer");
    let mut checked = 0;
    for row in &r.rows {
        let all = row.pair_min.iter().filter_map(|v| *v).reduce(f64::min);
        assert_eq!(row.clearance[0], all);
        for c in &row.clearance[1..] {
            if let (Some(c), Some(a)) = (c, all) {
                assert!(*c >= a);
                checked += 1;
            }
        }
    }
    assert!(checked > 0);
}
