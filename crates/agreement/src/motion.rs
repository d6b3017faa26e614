//! The machine moving along its path, as plain data for an animation: at a few frames of the
//! trajectory (one orientation φ, the guides at the sweep cell's offset δ or moving with the
//! scenario's δ(t)), every body's collision shape, its clearance to the bodies it can hit, and
//! the pairs that collide.
//!
//! The bodies are the collision sweep's ([`pkm_engines::collision::shapes::Layout`]): each
//! leg's two moving bodies (links, a PRR's carriage, an RPR's cylinder and rod, an RRP's
//! block), placed from the same positions the sweep uses ([`shapes::position`]: every leg's
//! [`pkm_model::chain::leg_pose`], or the RRR fast path), the platform, then the ground rails.
//! Two bodies can hit each other when the layout counts their pair ([`shapes::Layout::pairs`]:
//! no shared joint, none of a rail's exclusions) and they sit on the same height level (the
//! scenario's `[collision]` layers; rails on the base's); a body's clearance is its smallest
//! distance (m, [`pkm_engines::collision::geometry::Rounded::distance`], negative when
//! overlapping) to such a body, `None` when it has none. The renderer
//! (`pkm_report::animation`) only draws what is here.

use pkm_engines::collision::geometry::Rounded;
use pkm_engines::collision::shapes::{self, Body, Layout};
use pkm_model::chain::GuideProfile;
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::mechanism::{LegKind, Mechanism};
use pkm_model::trajectory::Trajectory;
use pkm_scenario::kinds::GuideMotionSpec;
use pkm_scenario::Scenario;

/// One body at one frame: its shape's core (a point list, m) and rounding radius (m).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyShape {
    /// The core's points `(x, y)` (m): the two ends of a link, carriage, cylinder, rod, block
    /// or rail; the joints for the platform.
    pub core: Vec<[f64; 2]>,
    /// The radius the core is rounded by (m): half the body's width, or the platform margin.
    pub radius: f64,
    /// Smallest signed distance to a body it can hit (m), `None` when it can hit none.
    pub clearance: Option<f64>,
}

/// One frame of the animation.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Time along the trajectory (s).
    pub time: f64,
    /// Every body, in [`Motion::bodies`] order (proximal, distal, platform, rails).
    pub bodies: Vec<BodyShape>,
    /// The pairs (body indices) that overlap at this frame.
    pub colliding: Vec<(usize, usize)>,
    /// Each leg's base point at this frame (m): its ground joint `A_i`, or a PRR's rail origin,
    /// with its guide at δ(t) (the guide's slider).
    pub bases: Vec<[f64; 2]>,
}

/// One body's identity.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyInfo {
    /// Its name (`proximal1`, …, `platform`, `rail3`).
    pub name: String,
    /// Its height level (the scenario's `[collision]` layers).
    pub layer: u32,
    /// Whether it is a ground rail (fixed to the ground; drawn beneath the legs).
    pub rail: bool,
}

/// One leg's kind and guide, for the drawing of its ground side.
#[derive(Clone, Debug, PartialEq)]
pub struct LegInfo {
    /// Its joint kind.
    pub kind: LegKind,
    /// Its guide's unit direction, `None` without a guide.
    pub guide: Option<[f64; 2]>,
    /// The body index of its rail ([`Motion::bodies`]), `None` without one.
    pub rail: Option<usize>,
}

/// The machine moving along its path at one orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// The scenario.
    pub scenario: String,
    /// The orientation φ (rad).
    pub phi: f64,
    /// The offset δ (m) the held guides are at, `None` when held as written (or without a
    /// guide); a guide moving with δ(t) follows its profile instead.
    pub delta: Option<f64>,
    /// The trajectory's duration (s).
    pub duration: f64,
    /// The bodies, in index order: the moving ones, then the rails.
    pub bodies: Vec<BodyInfo>,
    /// The legs, in order.
    pub legs: Vec<LegInfo>,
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

    /// Whether a guide moves along its rail over the frames (its base point changes).
    pub fn guides_move(&self) -> bool {
        let Some(first) = self.frames.first() else {
            return false;
        };
        self.legs.iter().enumerate().any(|(i, l)| {
            l.guide.is_some() && self.frames.iter().any(|f| f.bases[i] != first.bases[i])
        })
    }
}

/// What every frame shares: the mechanism at the cell's δ, the layout, the counted same-level
/// pairs (body indices) and the guides' δ(t).
struct Setup<'a> {
    sc: &'a Scenario,
    model: Mechanism,
    layout: Layout,
    pairs: Vec<(usize, usize)>,
    /// The guides' δ(t); `None` when one is chosen by the optimiser (every guide then held at
    /// its offset, as the general path's pose checks hold it).
    profiles: Option<Vec<GuideProfile>>,
}

impl<'a> Setup<'a> {
    fn new(sc: &'a Scenario, delta: Option<f64>, traj: &Trajectory) -> Result<Self, Error> {
        let model = sc.mechanism_at(delta)?;
        let layout = Layout::new(&model, &sc.collision);
        let layer: Vec<u32> = layout
            .bodies
            .iter()
            .map(|b| b.layer(&sc.collision))
            .collect();
        let pairs = layout
            .pairs()?
            .iter()
            .map(|p| (layout.index(p.a), layout.index(p.b)))
            .filter(|&(a, b)| layer[a] == layer[b])
            .collect();
        let profiles = sc.guide_profiles(traj.duration(), delta).ok();
        Ok(Setup {
            sc,
            model,
            layout,
            pairs,
            profiles,
        })
    }

    /// The mechanism with its moving guides where δ(t) puts them at time `t` (s); a held
    /// guide stays exactly at its offset.
    fn model_at(&self, t: f64) -> Result<Mechanism, Error> {
        let Some(profiles) = self.profiles.as_ref().filter(|p| !p.is_empty()) else {
            return Ok(self.model.clone());
        };
        let offsets: Vec<f64> = profiles
            .iter()
            .zip(self.model.guide_offsets())
            .zip(&self.sc.guide_motions)
            .map(|((g, held), spec)| match spec {
                GuideMotionSpec::Fixed => held,
                _ => g.eval(t).offset,
            })
            .collect();
        self.model.with_guide_offsets(&offsets)
    }

    /// The frame at trajectory sample `index`; `Err` with the reason when its pose cannot be
    /// placed.
    fn frame(&self, traj: &Trajectory, index: usize, data: &mut Data) -> Result<Frame, Error> {
        let s = traj.sample(index);
        let spec = &self.sc.collision;
        let model = self.model_at(s.time)?;
        shapes::position(&model, data, &s.motion.pos)?;
        let mut shapes = shapes::body_shapes(&model, spec, data);
        // The rails of this frame's mechanism: fixed to the ground, unless a guide carries a
        // PRR's rail.
        Layout::new(&model, spec).push_rail_shapes(spec, &mut shapes);
        if shapes.len() != self.layout.bodies.len() {
            return Err(Error::Invalid(format!(
                "{}: {} body shapes for {} bodies",
                self.sc.name,
                shapes.len(),
                self.layout.bodies.len()
            )));
        }
        Ok(self.measure(s.time, &shapes, &model))
    }

    /// Every counted pair's distance at one frame, each body's clearance and the colliding
    /// pairs.
    fn measure(&self, time: f64, shapes: &[Rounded], model: &Mechanism) -> Frame {
        let dist: Vec<((usize, usize), f64)> = self
            .pairs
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
        Frame {
            time,
            bodies,
            colliding: dist
                .iter()
                .filter(|(_, d)| *d <= 0.0)
                .map(|(p, _)| *p)
                .collect(),
            bases: model
                .legs
                .iter()
                .map(|l| {
                    let b = l.base_point();
                    [b.x, b.y]
                })
                .collect(),
        }
    }

    /// The bodies' and legs' identities.
    fn info(&self) -> (Vec<BodyInfo>, Vec<LegInfo>) {
        let spec = &self.sc.collision;
        let bodies = self
            .layout
            .bodies
            .iter()
            .map(|b| BodyInfo {
                name: b.name(),
                layer: b.layer(spec),
                rail: matches!(b, Body::Rail(_)),
            })
            .collect();
        let legs = self
            .model
            .legs
            .iter()
            .enumerate()
            .map(|(i, l)| LegInfo {
                kind: l.kind,
                guide: l.guide.as_ref().map(|g| [g.direction.x, g.direction.y]),
                rail: self.layout.bodies.iter().position(|&b| b == Body::Rail(i)),
            })
            .collect();
        (bodies, legs)
    }
}

/// The scenario's machine along its trajectory at orientation `phi` (rad), its held guides at
/// offset `delta` (m; as written for `None`) and its moving guides at their δ(t), at most
/// `max_frames` frames (at least two: the first and last samples). A frame whose pose cannot be
/// placed (out of reach, a slider past its stroke) is left out and listed with its reason.
///
/// Errors: a trajectory or mechanism the scenario cannot build, more bodies than the collision
/// layer supports.
pub fn motion(
    sc: &Scenario,
    phi: f64,
    delta: Option<f64>,
    max_frames: usize,
) -> Result<Motion, Error> {
    let traj = sc.trajectory.with_phi(phi).build()?;
    let setup = Setup::new(sc, delta, &traj)?;
    let samples = traj.n_samples();
    let count = max_frames.clamp(2, samples.max(2));
    let mut data = Data::new(&setup.model);
    let mut frames = Vec::with_capacity(count);
    let mut unreachable = Vec::new();
    for k in 0..count {
        let index = ((k * (samples - 1)) / (count - 1).max(1)).min(samples - 1);
        match setup.frame(&traj, index, &mut data) {
            Ok(f) => frames.push(f),
            Err(e) => unreachable.push((traj.sample(index).time, e.to_string())),
        }
    }
    let (bodies, legs) = setup.info();
    Ok(Motion {
        scenario: sc.name.clone(),
        phi,
        delta,
        duration: traj.duration(),
        bodies,
        legs,
        frames,
        unreachable,
    })
}
