//! Link collisions seen by Rapier, compared with the analytic collision verdicts: the third
//! determination of link collisions, after the closed form of [`crate::collision::geometry`]
//! and parry's queries of [`crate::collision::engine`]. The sensor colliders themselves (and
//! when their pairs are read) are described in the `colliders` module.
//!
//! # Which pose the analytic verdict is taken at
//! The *simulated* platform pose [`super::Step::pose`] at `t_k`, through the analytic inverse
//! kinematics and [`crate::collision::shapes::body_shapes`]. Rapier's colliders sit where the
//! simulated bodies are; the simulated platform departs from the prescribed pose by the tracking
//! error that [`super::Step::pose_error`] scores (plus the deliberate `target_correction`
//! offset), so comparing at the prescribed pose would mix a dynamics error into a geometry
//! check. At the simulated platform pose the two geometries differ only by the joint gaps of
//! the closed chain, and the analytic side is exactly the function the sweep uses.

use super::drive::RunBuilder;
use super::measure::Step;
use super::{samples_for, trajectory, Run, RunKind};
use crate::collision::shapes::{self, Pair};
use nalgebra::Vector3;
use pkm_model::data::Data;
use pkm_model::error::{At, Error};
use pkm_model::mechanism::Mechanism;
use pkm_scenario::collision::CollisionSpec;
use pkm_scenario::Scenario;
use rapier2d_f64::prelude::*;

/// Disagreements listed in full in a [`SensorAgreement`] (the rest are counted).
pub const MAX_LISTED: usize = 10;

/// A (pose, pair) sample where Rapier's sensors and the analytic verdict disagree outside the
/// band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorDisagreement {
    /// Sample index.
    pub sample: usize,
    /// Time (s).
    pub time: f64,
    /// Simulated platform pose `(x, y, φ)` (m, m, rad).
    pub pose: Vector3<f64>,
    /// The pair.
    pub pair: Pair,
    /// Analytic signed distance of the pair in the plane (m; ≤ 0 touching or overlapping).
    pub analytic: f64,
    /// Whether the two bodies are on the same layer (otherwise they can never collide).
    pub same_layer: bool,
    /// Whether Rapier's sensors reported the pair intersecting.
    pub engine: bool,
}

/// Intersecting samples of one pair, as seen by each determination.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairCount {
    /// The pair.
    pub pair: Pair,
    /// Samples at which Rapier's sensors report it intersecting.
    pub engine: usize,
    /// Samples at which the analytic verdict is "colliding" (same layer, distance ≤ 0).
    pub analytic: usize,
}

/// Rapier's sensor verdicts against the analytic collision verdicts, over every (sample, pair)
/// of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorAgreement {
    /// The distance band of contact (m), [`CollisionSpec::agreement_band`].
    pub band: f64,
    /// Samples (poses) compared.
    pub poses: usize,
    /// Pairs compared at every pose (every pair sharing no joint, on any layers).
    pub pairs: usize,
    /// Of those, the pairs whose bodies share a layer (the only ones that can collide).
    pub same_layer_pairs: usize,
    /// (pose, pair) samples compared: `poses × pairs`.
    pub samples: usize,
    /// Samples with the same verdict.
    pub agree: usize,
    /// Samples with different verdicts, the analytic distance within ±`band` of contact.
    pub in_band: usize,
    /// Samples with different verdicts outside the band (failures).
    pub failures: usize,
    /// The first [`MAX_LISTED`] failures, in sample order.
    pub listed: Vec<SensorDisagreement>,
    /// (sample, pair) intersections reported by Rapier's sensors.
    pub engine_intersections: usize,
    /// (sample, pair) collisions of the analytic verdict.
    pub analytic_intersections: usize,
    /// Samples at which the sensors report at least one intersection.
    pub engine_poses: usize,
    /// Samples at which the analytic verdict has at least one collision.
    pub analytic_poses: usize,
    /// Per pair with any intersection (either side), in pair order.
    pub per_pair: Vec<PairCount>,
    /// Smallest |analytic distance| of a same-layer pair over the run, with its sample and pair:
    /// how close any sample came to the band (`None`: no same-layer pair).
    pub closest: Option<(f64, usize, Pair)>,
}

/// Compares the sensor `contacts` of a run ([`super::Run::contacts`]) with the analytic
/// verdicts at each step's simulated platform pose (see the module documentation for why that
/// pose), pair by pair: the verdicts agree, or differ within `spec.agreement_band` of contact
/// (counted), or differ outside it (a failure, listed).
///
/// Errors: a simulated pose the analytic inverse kinematics cannot reach (with its sample), a
/// non-finite distance, a mechanism with too many pairs.
pub fn compare(
    model: &Mechanism,
    spec: &CollisionSpec,
    steps: &[Step],
    contacts: &[(usize, Pair)],
) -> Result<SensorAgreement, Error> {
    let n = model.n_legs();
    let pairs = shapes::pairs(n)?;
    let same: Vec<bool> = pairs
        .iter()
        .map(|p| p.a.layer(spec) == p.b.layer(spec))
        .collect();
    let mut out = empty_agreement(spec, steps.len(), pairs.len(), &same);
    let mut counts = vec![(0usize, 0usize); pairs.len()];
    let mut data = Data::new(model);
    let mut bodies = Vec::new();
    let mut j = 0;
    for s in steps {
        let here = contacts_at(contacts, &mut j, s.index);
        let pose = Vector3::new(s.pose[0], s.pose[1], s.pose[2]);
        shapes::position(model, &mut data, &pose).map_err(|e| {
            e.at(At {
                index: s.index,
                time: s.time,
            })
        })?;
        shapes::fill_body_shapes(model, spec, &data, &mut bodies);
        let sample = Sample {
            step: s,
            pose,
            here,
            bodies: &bodies,
            n,
        };
        uncounted_pairs(&mut out, &sample, &pairs);
        compare_sample(&mut out, &mut counts, &sample, &pairs, &same, spec)?;
    }
    out.per_pair = pairs
        .iter()
        .zip(&counts)
        .filter(|(_, c)| c.0 + c.1 > 0)
        .map(|(p, c)| PairCount {
            pair: *p,
            engine: c.0,
            analytic: c.1,
        })
        .collect();
    Ok(out)
}

/// The agreement before any sample is compared.
fn empty_agreement(
    spec: &CollisionSpec,
    poses: usize,
    pairs: usize,
    same: &[bool],
) -> SensorAgreement {
    SensorAgreement {
        band: spec.agreement_band,
        poses,
        pairs,
        same_layer_pairs: same.iter().filter(|&&s| s).count(),
        samples: 0,
        agree: 0,
        in_band: 0,
        failures: 0,
        listed: Vec::new(),
        engine_intersections: 0,
        analytic_intersections: 0,
        engine_poses: 0,
        analytic_poses: 0,
        per_pair: Vec::new(),
        closest: None,
    }
}

/// The contacts of sample `index`, advancing the cursor `j` past them (contacts are in sample
/// order; those of samples not compared are skipped).
fn contacts_at<'a>(
    contacts: &'a [(usize, Pair)],
    j: &mut usize,
    index: usize,
) -> &'a [(usize, Pair)] {
    while *j < contacts.len() && contacts[*j].0 < index {
        *j += 1;
    }
    let first = *j;
    while *j < contacts.len() && contacts[*j].0 == index {
        *j += 1;
    }
    &contacts[first..*j]
}

/// One sample being compared: its record, pose, Rapier's pairs and the analytic shapes.
struct Sample<'a> {
    step: &'a Step,
    pose: Vector3<f64>,
    here: &'a [(usize, Pair)],
    bodies: &'a [crate::collision::geometry::Rounded],
    n: usize,
}

impl Sample<'_> {
    /// The analytic signed distance of pair `p` (m).
    fn distance(&self, p: &Pair) -> f64 {
        self.bodies[p.a.index(self.n)].distance(&self.bodies[p.b.index(self.n)])
    }
}

/// A pair Rapier reports that is not a counted pair (it shares a joint): always a failure.
fn uncounted_pairs(out: &mut SensorAgreement, x: &Sample, pairs: &[Pair]) {
    for &(_, p) in x.here {
        if !pairs.contains(&p) {
            out.failures += 1;
            out.engine_intersections += 1;
            let d = x.distance(&p);
            push_listed(&mut out.listed, x.step, x.pose, p, d, false, true);
        }
    }
}

/// Every counted pair's verdicts at one sample into `out` and `counts`.
fn compare_sample(
    out: &mut SensorAgreement,
    counts: &mut [(usize, usize)],
    x: &Sample,
    pairs: &[Pair],
    same: &[bool],
    spec: &CollisionSpec,
) -> Result<(), Error> {
    let s = x.step;
    let (mut any_e, mut any_a) = (!x.here.is_empty(), false);
    for (k, (p, &sl)) in pairs.iter().zip(same).enumerate() {
        let ve = x.here.iter().any(|c| c.1 == *p);
        let d = if sl || ve {
            x.distance(p)
        } else {
            f64::INFINITY
        };
        if d.is_nan() {
            return Err(Error::Invalid(format!(
                "sensors: non-finite analytic distance between {} and {} at t = {} s",
                p.a, p.b, s.time
            )));
        }
        if sl && out.closest.is_none_or(|c| d.abs() < c.0) {
            out.closest = Some((d.abs(), s.index, *p));
        }
        let va = sl && d <= 0.0;
        out.samples += 1;
        counts[k].0 += usize::from(ve);
        counts[k].1 += usize::from(va);
        out.engine_intersections += usize::from(ve);
        out.analytic_intersections += usize::from(va);
        any_a |= va;
        any_e |= ve;
        if ve == va {
            out.agree += 1;
        } else if sl && d.abs() <= spec.agreement_band {
            out.in_band += 1;
        } else {
            out.failures += 1;
            push_listed(&mut out.listed, s, x.pose, *p, d, sl, ve);
        }
    }
    out.engine_poses += usize::from(any_e);
    out.analytic_poses += usize::from(any_a);
    Ok(())
}

fn push_listed(
    listed: &mut Vec<SensorDisagreement>,
    s: &Step,
    pose: Vector3<f64>,
    pair: Pair,
    analytic: f64,
    same_layer: bool,
    engine: bool,
) {
    if listed.len() < MAX_LISTED {
        listed.push(SensorDisagreement {
            sample: s.index,
            time: s.time,
            pose,
            pair,
            analytic,
            same_layer,
            engine,
        });
    }
}

/// A short collision probe: the motion-driven run of `scenario` (its `[simulation]` settings and
/// `[collision]` geometry and layers) along the first `duration` seconds of its trajectory
/// turned to the orientation `phi` (rad), with sensors, and the comparison of their verdicts
/// with the analytic ones. At the bundled scenarios' φ = 0 no pair ever collides; this runs the
/// sensors where they matter (e.g. the 4RRR at 45°, beyond its collision-free band).
///
/// Errors: an unreachable or singular pose on the way, a diverging run, those of [`compare`].
pub fn probe(
    scenario: &Scenario,
    phi: f64,
    duration: f64,
) -> Result<(Run, SensorAgreement), Error> {
    let mut sc = scenario.clone();
    sc.trajectory = sc.trajectory.with_phi(phi);
    let traj = trajectory(&sc)?;
    let n = samples_for(duration, traj.dt).min(traj.n_samples());
    let run = RunBuilder::new(&sc.mechanism, &traj, &sc.simulation)
        .samples(n)
        .kind(RunKind::MotionDriven)
        .scenario(&sc.name)
        .sensors(Some(&sc.collision))
        .run()?;
    let agreement = compare(
        &sc.mechanism,
        &sc.collision,
        &run.steps,
        run.contacts.as_deref().unwrap_or(&[]),
    )?;
    Ok((run, agreement))
}
