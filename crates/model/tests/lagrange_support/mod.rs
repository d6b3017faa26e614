//! Test machines of every leg kind and smooth rest-to-rest motions, shared by the Lagrange
//! formulation's tests.
#![allow(dead_code)]

use nalgebra::{Vector2, Vector3};
use pkm_model::chain::{GuideMotion, GuideProfile};
use pkm_model::mechanism::{Branch, Guide, Leg, LegKind, Link, Mechanism, Platform, Slider};
use pkm_model::Motion;

/// Unit vector at angle `deg` (degrees).
pub fn dir(deg: f64) -> Vector2<f64> {
    let a = deg.to_radians();
    Vector2::new(a.cos(), a.sin())
}

fn link(length: f64, mass: f64, com: f64, inertia: f64) -> Link {
    Link {
        length,
        mass,
        com,
        inertia,
    }
}

/// Leg `k` (of three, 120° apart) of kind `kind`: base on a circle of radius 0.5 m, platform
/// joint on a circle of 0.12 m turned 40° further (so no two leg forces meet at the centre),
/// its slide, if any, placed so the home pose is reachable in both working modes.
pub fn leg(kind: LegKind, k: usize, branch: Branch, actuated_joint: usize) -> Leg {
    let a = 90.0 + 120.0 * k as f64;
    let base = dir(a) * 0.5;
    let attach = dir(a + 40.0) * 0.12;
    let (proximal, distal, slider) = match kind {
        LegKind::Rrr => (
            link(0.35, 1.1, 0.14, 0.012),
            link(0.3, 0.8, 0.135, 0.009),
            None,
        ),
        LegKind::Prr => (
            link(0.1, 0.9, 0.03, 0.004),
            link(0.45, 0.8, 0.2, 0.011),
            Some(Slider {
                direction: dir(a + 230.0),
                stroke: (-1.0, 1.0),
            }),
        ),
        LegKind::Rpr => (
            link(0.3, 1.2, 0.11, 0.010),
            link(0.25, 0.6, 0.09, 0.004),
            Some(Slider {
                direction: Vector2::zeros(),
                stroke: (0.2, 0.8),
            }),
        ),
        LegKind::Rrp => (
            link(0.45, 1.0, 0.2, 0.013),
            link(0.08, 0.5, 0.02, 0.002),
            Some(Slider {
                direction: dir(a + 40.0),
                stroke: (-1.0, 1.0),
            }),
        ),
    };
    Leg::new(base, attach, proximal, distal)
        .kind(kind, slider)
        .branch(branch)
        .actuated_joint(actuated_joint)
}

fn platform() -> Platform {
    Platform {
        mass: 1.5,
        inertia: 0.02,
        com: Vector2::new(0.01, -0.02),
    }
}

/// A 3-leg machine of one kind, every leg in working mode `branch`, actuated at joint
/// `actuated_joint`, with gravity `g` (m/s²) along −y.
pub fn machine(kind: LegKind, branch: Branch, actuated_joint: usize, g: f64) -> Mechanism {
    let legs = (0..3)
        .map(|k| leg(kind, k, branch, actuated_joint))
        .collect();
    let name = format!("3{} actuated at joint {actuated_joint}", kind.name());
    Mechanism::new(name, legs, platform(), Vector2::new(0.0, -g)).expect("valid machine")
}

/// A 3RRR whose leg 0 sits on a guide along x (the (P)RRR), plus a fourth, redundant RRR leg
/// when `redundant`.
pub fn guided_rrr(g: f64, redundant: bool) -> Mechanism {
    let mut legs: Vec<Leg> = (0..3)
        .map(|k| leg(LegKind::Rrr, k, Branch::Positive, 0))
        .collect();
    legs[0] = legs[0].clone().guide(Some(Guide {
        direction: Vector2::new(1.0, 0.0),
        offset: 0.02,
        actuated: true,
    }));
    if redundant {
        let extra = Leg::new(
            Vector2::new(0.45, 0.25),
            Vector2::new(0.1, 0.03),
            link(0.3, 0.9, 0.12, 0.01),
            link(0.3, 0.7, 0.15, 0.008),
        );
        legs.push(extra);
    }
    Mechanism::new("guided RRR", legs, platform(), Vector2::new(0.0, -g)).expect("valid")
}

/// The quintic rest-to-rest blend `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` with its first two
/// derivatives with respect to τ.
fn blend(tau: f64) -> (f64, f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    (
        t * t * t * (10.0 + t * (-15.0 + 6.0 * t)),
        30.0 * t * t * (1.0 - t) * (1.0 - t),
        60.0 * t * (1.0 - t) * (1.0 - 2.0 * t),
    )
}

/// The platform's rest-to-rest motion from `p0` to `p1` over `duration` seconds, at time `t`.
pub fn motion(p0: Vector3<f64>, p1: Vector3<f64>, duration: f64, t: f64) -> Motion {
    let (s, sd, sdd) = blend(t / duration);
    let d = p1 - p0;
    Motion {
        pos: p0 + d * s,
        vel: d * (sd / duration),
        acc: d * (sdd / (duration * duration)),
    }
}

/// The test motion's end pose (m, m, rad) from the home pose `(0, 0, 0)`.
pub fn end_pose() -> Vector3<f64> {
    Vector3::new(0.04, -0.03, 0.15)
}

/// A guide profile moving the guide from 0.02 m through 0.06 m and back to 0.0 m.
pub fn guide_profile(duration: f64) -> GuideProfile {
    GuideProfile::new(vec![0.0, 0.4, 1.0], vec![0.02, 0.06, 0.0], duration).expect("valid")
}

/// Held guides at each guide's own offset.
pub fn held(model: &Mechanism) -> Vec<GuideMotion> {
    model
        .guide_offsets()
        .into_iter()
        .map(GuideMotion::held)
        .collect()
}

/// A deterministic pseudo-random number in [0, 1) (xorshift).
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A value in `[-a, a]`.
    pub fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.next() - 1.0)
    }

    /// A random motion sample near the home pose.
    pub fn motion(&mut self) -> Motion {
        Motion {
            pos: Vector3::new(self.sym(0.05), self.sym(0.05), self.sym(0.2)),
            vel: Vector3::new(self.sym(0.3), self.sym(0.3), self.sym(1.0)),
            acc: Vector3::new(self.sym(2.0), self.sym(2.0), self.sym(5.0)),
        }
    }
}

/// The work–energy residual along a motion of `duration` seconds: `sample(t)` gives the
/// actuators' power (W) and the mechanical energy (J) at `t`; the work is integrated by
/// Simpson's rule over `steps` (even) intervals. Returns the largest `|∫₀ᵗ P dt − (E(t) −
/// E(0))|` at the even nodes relative to the largest `|E(t) − E(0)|`, and that largest energy
/// change (J).
pub fn work_energy_residual(
    duration: f64,
    steps: usize,
    mut sample: impl FnMut(f64) -> (f64, f64),
) -> (f64, f64) {
    let h = duration / steps as f64;
    let (p0, e0) = sample(0.0);
    let (mut work, mut prev, mut gap, mut scale) = (0.0, p0, 0.0_f64, 0.0_f64);
    for k in 1..=steps / 2 {
        let (pm, _) = sample((2 * k - 1) as f64 * h);
        let (p, e) = sample((2 * k) as f64 * h);
        work += h / 3.0 * (prev + 4.0 * pm + p);
        prev = p;
        gap = gap.max((work - (e - e0)).abs());
        scale = scale.max((e - e0).abs());
    }
    (gap / scale, scale)
}
