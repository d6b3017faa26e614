//! Hand-built machines of every leg kind for the general path's tests.
#![allow(dead_code)]

use nalgebra::{Vector2, Vector3};
use pkm_model::mechanism::{Branch, Guide, Leg, LegKind, Link, Mechanism, Platform, Slider};

pub fn link(length: f64, mass: f64, com: f64, inertia: f64) -> Link {
    Link {
        length,
        mass,
        com,
        inertia,
    }
}

/// Unit vector at `deg` degrees.
pub fn dir(deg: f64) -> Vector2<f64> {
    let a = deg.to_radians();
    Vector2::new(a.cos(), a.sin())
}

fn platform() -> Platform {
    Platform {
        mass: 1.5,
        inertia: 0.02,
        com: Vector2::new(0.01, -0.02),
    }
}

/// The legs' directions from the centre (degrees): one at the bottom, two above.
pub const ANGLES: [f64; 3] = [-90.0, 30.0, 150.0];

/// One leg of `kind` at angle `a` (degrees) from the base centre, in working mode `branch`:
/// - RRR: base at 0.5 m, platform joint at 0.1 m (same angle), links 0.4 m, actuated at its
///   base revolute;
/// - PRR: rail from 0.55 m pointing to the centre, platform joint at 0.1 m turned 40°, link
///   0.3 m, actuated carriage;
/// - RPR: base at 0.5 m, platform joint at 0.1 m turned 40°, cylinder and rod 0.25 m,
///   actuated prismatic;
/// - RRP: base at 0.5 m, link 0.36 m, platform joint at 0.1 m with the platform's rail at 30°
///   from the radial direction, actuated base revolute.
pub fn leg(kind: LegKind, a: f64, branch: Branch) -> Leg {
    let prox = link(0.3, 2.0, 0.14, 0.015);
    let dist = link(0.3, 1.2, 0.13, 0.01);
    let (base, attach, slider, joint) = match kind {
        LegKind::Rrr => (dir(a) * 0.5, dir(a) * 0.1, None, 0),
        LegKind::Prr => (
            dir(a) * 0.55,
            dir(a + 40.0) * 0.1,
            Some(Slider {
                direction: -dir(a),
                stroke: (-1.0, 1.5),
            }),
            0,
        ),
        LegKind::Rpr => (
            dir(a) * 0.5,
            dir(a + 40.0) * 0.1,
            Some(Slider {
                direction: Vector2::zeros(),
                stroke: (0.1, 0.9),
            }),
            1,
        ),
        LegKind::Rrp => (
            dir(a) * 0.5,
            dir(a) * 0.1,
            Some(Slider {
                direction: dir(a + 30.0),
                stroke: (-0.2, 0.9),
            }),
            0,
        ),
    };
    let (prox, dist) = match kind {
        LegKind::Rrr => (link(0.4, 2.0, 0.2, 0.02), link(0.4, 1.2, 0.18, 0.015)),
        LegKind::Rpr => (link(0.25, 2.0, 0.12, 0.012), link(0.25, 1.2, 0.1, 0.008)),
        LegKind::Rrp => (link(0.36, 2.0, 0.16, 0.015), dist),
        _ => (prox, dist),
    };
    Leg::new(base, attach, prox, dist)
        .kind(kind, slider)
        .branch(branch)
        .actuated_joint(joint)
}

/// A three-legged machine of one kind, every leg in working mode `branch`, gravity −y.
pub fn machine(kind: LegKind, branch: Branch) -> Mechanism {
    let legs = ANGLES.iter().map(|&a| leg(kind, a, branch)).collect();
    Mechanism::new(
        format!("3{}", kind.name()),
        legs,
        platform(),
        Vector2::new(0.0, -9.81),
    )
    .expect("valid machine")
}

/// The (P)RRR+2RRR: the paper's geometry (bases at 0.5 m and platform joints at 0.1 m at 30°,
/// 150°, 270°) and links, the bottom leg's base revolute on an actuated guide along +x at
/// offset `delta`, gravity −y.
pub fn prrr_2rrr(delta: f64) -> Mechanism {
    let prox = link(0.4, 7.0067, 0.2, 0.0779);
    let dist = link(0.4, 1.1735, 0.2, 0.0208);
    let legs = [30.0, 150.0, 270.0]
        .iter()
        .map(|&a| {
            let l = Leg::new(dir(a) * 0.5, dir(a) * 0.1, prox.clone(), dist.clone());
            if a == 270.0 {
                l.guide(Some(Guide {
                    direction: Vector2::new(1.0, 0.0),
                    offset: delta,
                    actuated: true,
                }))
            } else {
                l
            }
        })
        .collect();
    Mechanism::new(
        "prrr_2rrr",
        legs,
        Platform {
            mass: 0.1421,
            inertia: 0.000563,
            com: Vector2::zeros(),
        },
        Vector2::new(0.0, -9.81),
    )
    .expect("valid machine")
}

/// A pose near the centre, a few degrees turned.
pub fn home() -> Vector3<f64> {
    Vector3::new(0.01, -0.015, 0.1)
}
