//! Collision shapes of legs with a prismatic joint (a PRR's carriage, an RPR's cylinder and
//! rod, an RRP's block), placed from `chain::leg_pose`: the closed-form distances against
//! parry's over a grid of poses, and a constructed pose where two carriages overlap, found by
//! both.

use nalgebra::{Vector2, Vector3};
use pkm_engines::collision::engine::EngineBodies;
use pkm_engines::collision::shapes;
use pkm_model::data::Data;
use pkm_model::mechanism::{Branch, Leg, LegKind, Link, Mechanism, Platform, Slider};
use pkm_scenario::collision::{CollisionSpec, LinkShape};

fn link(length: f64) -> Link {
    Link {
        length,
        mass: 0.5,
        com: 0.5 * length,
        inertia: 0.005,
    }
}

/// One leg of each prismatic kind plus a PRR on a slanted rail.
fn mixed() -> Mechanism {
    let s = |d: Vector2<f64>, lo, hi| {
        Some(Slider {
            direction: d,
            stroke: (lo, hi),
        })
    };
    let legs = vec![
        Leg::new(
            Vector2::new(-0.4, -0.5),
            Vector2::new(-0.1, 0.0),
            link(0.1),
            link(0.5),
        )
        .kind(LegKind::Prr, s(Vector2::new(0.0, 1.0), -1.0, 1.0))
        .branch(Branch::Negative),
        Leg::new(
            Vector2::new(0.5, -0.3),
            Vector2::new(0.1, 0.0),
            link(0.25),
            link(0.25),
        )
        .kind(LegKind::Rpr, s(Vector2::zeros(), 0.1, 0.9))
        .actuated_joint(1),
        Leg::new(
            Vector2::new(0.0, 0.6),
            Vector2::new(0.0, 0.1),
            link(0.45),
            link(0.08),
        )
        .kind(LegKind::Rrp, s(Vector2::new(1.0, 0.0), -0.4, 0.4))
        .actuated_joint(0),
        Leg::new(
            Vector2::new(-0.6, 0.2),
            Vector2::new(-0.05, 0.08),
            link(0.1),
            link(0.4),
        )
        .kind(LegKind::Prr, s(Vector2::new(0.8, 0.6), -1.0, 1.0)),
    ];
    let platform = Platform {
        mass: 1.0,
        inertia: 0.01,
        com: Vector2::zeros(),
    };
    Mechanism::new("mixed P legs", legs, platform, Vector2::zeros()).expect("valid")
}

/// Closed-form distance (clamped at 0: overlap) against parry's for every pair at `pos`;
/// returns the number of pairs compared, or `None` for a pose the mechanism cannot take.
fn compare_at(
    model: &Mechanism,
    spec: &CollisionSpec,
    engine: &EngineBodies,
    pos: &Vector3<f64>,
) -> Option<usize> {
    let mut data = Data::new(model);
    match shapes::position(model, &mut data, pos) {
        Ok(()) => {}
        Err(e) if shapes::cannot_reach(&e) => return None,
        Err(e) => panic!("{e}"),
    }
    let bodies = shapes::body_shapes(model, spec, &data);
    let mut poses = Vec::new();
    engine.fill_poses(&data, pos, &mut poses);
    let n = model.n_legs();
    let pairs = shapes::pairs(n).expect("pairs");
    for p in &pairs {
        let (a, b) = (p.a.index(n), p.b.index(n));
        let closed = bodies[a].distance(&bodies[b]).max(0.0);
        let parry = engine.distance(&poses, a, b).expect("parry distance");
        // parry's distance between rounded shapes comes from GJK, whose tolerance leaves
        // errors of order 1e-8 m (the RRR sweep's agreement test allows 1e-6 m).
        assert!(
            (closed - parry).abs() <= 1e-7,
            "{p} at {pos:?}: closed form {closed} m, parry {parry} m"
        );
    }
    Some(pairs.len())
}

#[test]
fn prismatic_bodies_closed_form_and_parry_agree() {
    let model = mixed();
    let mut checked = 0;
    let mut reached = 0;
    for shape in [
        LinkShape::Capsule,
        LinkShape::RoundedRectangle {
            corner_radius: 0.005,
            end_margin: 0.01,
        },
    ] {
        let spec = CollisionSpec {
            link_shape: shape,
            ..CollisionSpec::default()
        };
        let engine = EngineBodies::new(&model, &spec);
        for i in 0..7 {
            for j in 0..7 {
                for k in 0..5 {
                    let pos = Vector3::new(
                        -0.06 + 0.02 * i as f64,
                        -0.06 + 0.02 * j as f64,
                        -0.3 + 0.15 * k as f64,
                    );
                    if let Some(c) = compare_at(&model, &spec, &engine, &pos) {
                        checked += c;
                        reached += 1;
                    }
                }
            }
        }
    }
    assert!(reached > 50, "{reached} poses reached");
    assert!(checked > 500, "{checked} pairs compared");
}

/// Two PRR legs on one rail, their platform joints side by side: level, both carriages sit at
/// the same height and overlap; both determinations see it. Turned by 1 rad the platform lifts
/// one joint 0.17 m above the other, more than a carriage's length and width (0.15 m), and the
/// pair is clear for both.
#[test]
fn two_carriages_on_one_rail_collide_for_both_determinations() {
    let rail = Some(Slider {
        direction: Vector2::new(0.0, 1.0),
        stroke: (-1.0, 1.0),
    });
    let prr = |base: Vector2<f64>, attach: Vector2<f64>| {
        Leg::new(base, attach, link(0.1), link(0.5))
            .kind(LegKind::Prr, rail.clone())
            .branch(Branch::Negative)
    };
    let legs = vec![
        prr(Vector2::new(0.0, -0.6), Vector2::new(-0.1, 0.0)),
        prr(Vector2::new(0.0, -0.6), Vector2::new(0.1, 0.0)),
        prr(Vector2::new(0.4, -0.6), Vector2::new(0.1, 0.05)),
    ];
    let platform = Platform {
        mass: 1.0,
        inertia: 0.01,
        com: Vector2::zeros(),
    };
    let model = Mechanism::new("shared rail", legs, platform, Vector2::zeros()).expect("valid");
    let spec = CollisionSpec::default();
    let engine = EngineBodies::new(&model, &spec);
    let n = model.n_legs();
    let (c0, c1) = (0, 1); // the two carriages (body 1 of legs 1 and 2)
    let mut found = 0;
    for (pos, overlapping) in [
        (Vector3::new(0.0, 0.0, 0.0), true),
        (Vector3::new(0.0, 0.0, 1.0), false),
    ] {
        let mut data = Data::new(&model);
        shapes::position(&model, &mut data, &pos).expect("reachable");
        let bodies = shapes::body_shapes(&model, &spec, &data);
        let mut poses = Vec::new();
        engine.fill_poses(&data, &pos, &mut poses);
        let closed = bodies[c0].distance(&bodies[c1]);
        let parry = engine.distance(&poses, c0, c1).expect("parry");
        let hit = engine.intersects(&poses, c0, c1).expect("parry");
        assert_eq!(
            closed <= 0.0,
            overlapping,
            "closed form {closed} m at {pos:?}"
        );
        assert_eq!(hit, overlapping, "parry intersection at {pos:?}");
        assert!(
            (closed.max(0.0) - parry).abs() <= 1e-7,
            "{closed} vs {parry}"
        );
        found += usize::from(overlapping);
        assert!(compare_at(&model, &spec, &engine, &pos).is_some());
    }
    assert_eq!(found, 1);
    assert!(!shapes::pairs(n).expect("pairs").is_empty());
}
