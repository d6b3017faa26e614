//! The machine moving along its path, as plain data for an animation: at a few frames of the
//! trajectory (one orientation φ, one guide offset δ), every body's collision shape, its
//! clearance to the bodies it can hit, and the pairs that collide.
//!
//! Two bodies can hit each other when they share no joint and sit on the same height level
//! (the scenario's `[collision]` layers); a body's clearance is its smallest signed distance
//! (m, negative when overlapping) to such a body, `None` when it has none. The renderer
//! (`pkm_report::animation`) only draws what is here.

use pkm_engines::collision::shapes::{self, Body};
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::kinematics;
use pkm_scenario::Scenario;

/// One body at one frame: its shape's core (a point list, m) and rounding radius (m).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyShape {
    /// The core's points `(x, y)` (m): two for a link, the joints for the platform.
    pub core: Vec<[f64; 2]>,
    /// The radius the core is rounded by (m): half the link width, or the platform margin.
    pub radius: f64,
    /// Smallest signed distance to a body it can hit (m), `None` when it can hit none.
    pub clearance: Option<f64>,
}

/// One frame of the animation.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time along the trajectory (s).
    pub time: f64,
    /// Every body, in the collision module's index order (proximal, distal, platform).
    pub bodies: Vec<BodyShape>,
    /// The pairs (body indices) that overlap at this frame.
    pub colliding: Vec<(usize, usize)>,
}

/// The machine moving along its path at one orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// The scenario.
    pub scenario: String,
    /// The orientation φ (rad).
    pub phi: f64,
    /// The guide offset δ (m), `None` without a guide.
    pub delta: Option<f64>,
    /// The trajectory's duration (s).
    pub duration: f64,
    /// The bodies' names (`proximal1`, …, `platform`) and height levels.
    pub bodies: Vec<(String, u32)>,
    /// The fixed base points `A_i` at the first frame (m).
    pub bases: Vec<[f64; 2]>,
    /// The frames, evenly spaced in sample index, the last sample included.
    pub frames: Vec<Frame>,
    /// Frames whose pose could not be reached (the pose is left out), with the reason.
    pub unreachable: Vec<(f64, String)>,
}

impl Motion {
    /// Frames with at least one colliding pair.
    pub fn colliding_frames(&self) -> usize {
        self.frames
            .iter()
            .filter(|f| !f.colliding.is_empty())
            .count()
    }

    /// The smallest clearance over every body and frame (m).
    pub fn min_clearance(&self) -> Option<f64> {
        self.frames
            .iter()
            .flat_map(|f| f.bodies.iter().filter_map(|b| b.clearance))
            .reduce(f64::min)
    }
}

/// The scenario's machine along its trajectory at orientation `phi` (rad) and offset `delta`,
/// at most `max_frames` frames (at least two: the first and last samples).
pub fn motion(
    sc: &Scenario,
    phi: f64,
    delta: Option<f64>,
    max_frames: usize,
) -> Result<Motion, Error> {
    let model = sc.mechanism_at(delta)?;
    let traj = sc.trajectory.with_phi(phi).build()?;
    let n = model.n_legs();
    let spec = &sc.collision;
    let all = Body::all(n);
    let layer: Vec<u32> = all.iter().map(|b| b.layer(spec)).collect();
    let pairs: Vec<(usize, usize)> = shapes::pairs(n)?
        .iter()
        .map(|p| (p.a.index(n), p.b.index(n)))
        .filter(|&(a, b)| layer[a] == layer[b])
        .collect();
    let samples = traj.n_samples();
    let count = max_frames.clamp(2, samples.max(2));
    let mut data = Data::new(&model);
    let mut frames = Vec::with_capacity(count);
    let mut unreachable = Vec::new();
    let mut bases = Vec::new();
    for k in 0..count {
        let index = (k * (samples - 1)) / (count - 1).max(1);
        let s = traj.sample(index.min(samples - 1));
        if let Err(e) = kinematics::position(&model, &mut data, &s.motion.pos) {
            unreachable.push((s.time, e.to_string()));
            continue;
        }
        let shapes = shapes::body_shapes(&model, spec, &data);
        if bases.is_empty() {
            bases = data.legs.iter().map(|l| [l.base.x, l.base.y]).collect();
        }
        let dist: Vec<((usize, usize), f64)> = pairs
            .iter()
            .map(|&(a, b)| ((a, b), shapes[a].distance(&shapes[b])))
            .collect();
        let bodies = shapes
            .iter()
            .enumerate()
            .map(|(i, sh)| BodyShape {
                core: sh.core.points().iter().map(|p| [p.x, p.y]).collect(),
                radius: sh.radius,
                clearance: dist
                    .iter()
                    .filter(|((a, b), _)| *a == i || *b == i)
                    .map(|(_, d)| *d)
                    .reduce(f64::min),
            })
            .collect();
        frames.push(Frame {
            time: s.time,
            bodies,
            colliding: dist
                .iter()
                .filter(|(_, d)| *d <= 0.0)
                .map(|(p, _)| *p)
                .collect(),
        });
    }
    Ok(Motion {
        scenario: sc.name.clone(),
        phi,
        delta,
        duration: traj.duration(),
        bodies: all
            .iter()
            .zip(&layer)
            .map(|(b, l)| (b.name(), *l))
            .collect(),
        bases,
        frames,
        unreachable,
    })
}
