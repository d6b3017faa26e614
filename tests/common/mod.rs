//! Shared code of the integration tests: a deterministic random source, bounded rejection
//! sampling and small hand-built mechanisms.
#![allow(dead_code)]

use nalgebra::{Vector2, Vector3};
use pkm_harness::mechanism::{Branch, Leg, Link, Mechanism, Platform};
use pkm_harness::scenario::Scenario;
use std::path::Path;

/// Runs `attempt` until it has checked `want` samples (it returns `true` when its draw was
/// usable and checked, `false` when the draw was rejected, e.g. an unreachable pose), giving up
/// after `max_draws` draws: a rejection-sampling loop that can neither spin forever nor pass
/// having checked fewer than `want` samples. Panics naming `what` when too few were usable.
pub fn check_samples(what: &str, want: usize, max_draws: usize, mut attempt: impl FnMut() -> bool) {
    let mut checked = 0;
    for _ in 0..max_draws {
        if checked == want {
            break;
        }
        if attempt() {
            checked += 1;
        }
    }
    assert_eq!(
        checked, want,
        "{what}: only {checked} of {want} samples were usable in {max_draws} draws"
    );
}

/// SplitMix64: a tiny deterministic generator (tests must not depend on a random seed).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [a, b).
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec3(&mut self, a: f64, b: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(a, b), self.uniform(a, b), self.uniform(a, b))
    }
}

/// A bundled scenario by name.
pub fn bundled(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    Scenario::from_file(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// The three bundled paper machines, the (P)RRR+2RRR at δ = −0.2 m.
pub fn paper_machines() -> Vec<Mechanism> {
    vec![
        bundled("3rrr").mechanism,
        bundled("4rrr").mechanism,
        bundled("prrr_2rrr").mechanism_at(Some(-0.2)).unwrap(),
    ]
}

/// The same mechanism with gravity `g` (m/s²) along −y.
pub fn with_gravity(m: &Mechanism, g: f64) -> Mechanism {
    let mut m = m.clone();
    m.gravity = Vector2::new(0.0, -g);
    m
}

/// A random platform motion near the centre of the workspace.
pub fn random_motion(rng: &mut Rng) -> pkm_harness::Motion {
    pkm_harness::Motion {
        pos: Vector3::new(
            rng.uniform(-0.08, 0.08),
            rng.uniform(-0.08, 0.08),
            rng.uniform(-0.4, 1.2),
        ),
        vel: rng.vec3(-0.5, 0.5),
        acc: rng.vec3(-3.0, 3.0),
    }
}

fn link(mass: f64, inertia: f64) -> Link {
    Link {
        length: 0.4,
        mass,
        com: 0.2,
        inertia,
    }
}

/// A 3RRR built so that at the pose (0, 0, 0) every angle is a multiple of 90°:
/// leg 1: θ = 0, β = 90°; leg 2: θ = 90°, β = 180°; leg 3: θ = 180°, β = 270°; platform joints at
/// (0.1, 0), (0, 0.1), (−0.1, 0). Masses as given (links' and platform's).
pub fn right_angle_3rrr(m_prox: f64, m_dist: f64, m_plat: f64) -> Mechanism {
    let tiny = 1e-12;
    let legs = [
        ((-0.3, -0.4), (0.1, 0.0)),
        ((0.4, -0.3), (0.0, 0.1)),
        ((0.3, 0.4), (-0.1, 0.0)),
    ]
    .iter()
    .map(|&((ax, ay), (bx, by))| {
        Leg::new(
            Vector2::new(ax, ay),
            Vector2::new(bx, by),
            link(m_prox.max(tiny), tiny.max(m_prox * 0.01)),
            link(m_dist.max(tiny), tiny.max(m_dist * 0.01)),
        )
        .branch(Branch::Negative)
    })
    .collect();
    Mechanism::new(
        "right-angle 3RRR",
        legs,
        Platform {
            mass: m_plat.max(tiny),
            inertia: tiny.max(m_plat * 0.001),
            com: Vector2::zeros(),
        },
        Vector2::new(0.0, -9.81),
    )
    .expect("valid mechanism")
}
