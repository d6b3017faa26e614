//! The rig of a mechanism with legs of any kind ([`pkm_model::mechanism::LegKind`]: RRR,
//! PRR, RPR, RRP), guides held or moving: the general path beside [`super::build`]'s RRR rig.
//!
//! Every leg is a chain of four bodies, `0` its base (the ground, or the slider of a (P)RRR
//! guide), `1` and `2` its two moving bodies as [`pkm_model::chain::leg_pose`] places them
//! ([`Frame`]: origin at the body's proximal end, local x along its axis, so a body's rotation
//! is its frame's angle), `3` the platform; joint `j` joins body `j` to body `j + 1` and has
//! the type `kind.joints()[j]`:
//!
//! * a revolute joint's anchors are the joint's world point in both bodies' frames; its Rapier
//!   angle is the difference of the two bodies' rotations;
//! * a prismatic joint has its axis along the slide (PRR: the rail `u`; RPR: the leg `A → B`;
//!   RRP: `−v`, from the block to the platform's joint) and its anchors on the slide's line, so
//!   its Rapier coordinate, `(anchor₂ − anchor₁)·axis`, is the leg's slider coordinate `q_j`
//!   (`s`, `ρ` or `s`) and the force on body 2 along the axis is the actuator force conjugate
//!   to it.
//!
//! A guide's slider is a weightless body on a prismatic joint along the guide, held at δ(t) by
//! a position motor; its own inertia is taken out of the measured guide force
//! ([`super::chain_drive`]), since the analytic model has no slider. Rates that the rig starts
//! with are directional central differences of `leg_pose` along the twist (an independent
//! formulation of the velocity kinematics).

use super::build::{v, wrap_pi, Actuation, LegPlan, Plan, Rig};
pub(crate) use crate::kinds::{base_at, coordinate_change, joint_coordinate, leg_poses};
use crate::multibody::{self, Motor, Point};
use nalgebra::{Vector2, Vector3};
use pkm_model::chain::{Frame, LegPose};
use pkm_model::error::Error;
use pkm_model::mechanism::{rotate, Joint, Leg, LegKind, Mechanism};
use pkm_scenario::SimulationSpec;
use rapier2d_f64::prelude::*;

/// Time step of the directional central differences of [`State`] (s).
const RATE_STEP: f64 = 1e-6;

/// One joint of a leg in the world at a pose: its type, the points that anchor it on its two
/// bodies (the same point for a revolute) and a prismatic joint's axis.
struct JointGeom {
    joint: Joint,
    p1: Vector2<f64>,
    p2: Vector2<f64>,
    axis: Vector2<f64>,
}

/// The three joints of `leg` at pose `lp` (see the module documentation for the axes).
fn joint_geometry(leg: &Leg, lp: &LegPose) -> [JointGeom; 3] {
    let [f1, f2] = lp.bodies;
    let rev = |p: Vector2<f64>| JointGeom {
        joint: Joint::Revolute,
        p1: p,
        p2: p,
        axis: Vector2::zeros(),
    };
    let pri = |p1, p2, axis| JointGeom {
        joint: Joint::Prismatic,
        p1,
        p2,
        axis,
    };
    let (a, b) = (lp.base, lp.joint_b);
    match leg.kind {
        LegKind::Rrr => [rev(a), rev(f2.origin), rev(b)],
        LegKind::Prr => [pri(a, f1.origin, f1.axis()), rev(f1.origin), rev(b)],
        LegKind::Rpr => [rev(a), pri(a, b, f1.axis()), rev(b)],
        LegKind::Rrp => [rev(a), rev(f2.origin), pri(f2.origin, b, -f2.axis())],
    }
}

/// The mechanism's position and its directional central differences along a motion: enough
/// for every body's velocity and every joint's rate at one instant.
pub(crate) struct State {
    /// Every leg's pose.
    pub poses: Vec<LegPose>,
    /// At `t − h` and `t + h`, and their platform angles.
    minus: (Vec<LegPose>, f64),
    plus: (Vec<LegPose>, f64),
}

impl State {
    /// The state at platform pose `pos` and twist `vel`, leg `i`'s guide at `offsets[i]` (m)
    /// moving at `rates[i]` (m/s).
    pub(crate) fn new(
        model: &Mechanism,
        pos: &Vector3<f64>,
        vel: &Vector3<f64>,
        offsets: &[f64],
        rates: &[f64],
    ) -> Result<State, Error> {
        let h = RATE_STEP;
        let shifted = |s: f64| -> Result<(Vec<LegPose>, f64), Error> {
            let p = pos + vel * (s * h);
            let d: Vec<f64> = offsets
                .iter()
                .zip(rates)
                .map(|(o, r)| o + r * s * h)
                .collect();
            Ok((leg_poses(model, &p, &d)?, p.z))
        };
        Ok(State {
            poses: leg_poses(model, pos, offsets)?,
            minus: shifted(-1.0)?,
            plus: shifted(1.0)?,
        })
    }

    /// Velocity (m/s) of the point `dist` along body `k` (0 or 1) of leg `i`, and the body's
    /// angular rate (rad/s).
    pub(crate) fn body_velocity(&self, i: usize, k: usize, dist: f64) -> (Vector2<f64>, f64) {
        let (a, b) = (&self.minus.0[i].bodies[k], &self.plus.0[i].bodies[k]);
        frame_rate(a, b, dist)
    }

    /// Rate of joint `j` of leg `i` (rad/s or m/s).
    pub(crate) fn joint_rate(&self, leg: &Leg, i: usize, j: usize) -> f64 {
        let a = joint_coordinate(leg, &self.minus.0[i], self.minus.1, j);
        let b = joint_coordinate(leg, &self.plus.0[i], self.plus.1, j);
        coordinate_change(leg.kind.joints()[j], a, b) / (2.0 * RATE_STEP)
    }
}

/// Velocity of the point `dist` along a body and its angular rate from its frames at `t − h`
/// and `t + h`.
fn frame_rate(a: &Frame, b: &Frame, dist: f64) -> (Vector2<f64>, f64) {
    let h2 = 2.0 * RATE_STEP;
    (
        (b.point(dist) - a.point(dist)) / h2,
        wrap_pi(b.angle - a.angle) / h2,
    )
}

/// The general-path rig: the common [`Rig`] (its [`LegRig`]s hold body 1 as `proximal`, body 2
/// as `distal` and joint 0 as `base_joint`) and every leg's three chain joints.
pub(crate) struct ChainRig {
    pub rig: Rig,
    /// Every leg's joints 0, 1, 2.
    pub joints: Vec<[ImpulseJointHandle; 3]>,
    /// Every leg's guide slider mass (kg; 0 without a guide).
    pub slider_mass: Vec<f64>,
}

/// What [`build`] builds a general rig at, besides the mechanism.
pub(crate) struct ChainSetup<'a> {
    /// Positions and rates at the start (platform twist and guide rates half a step before
    /// the first sample, see [`super::build::RigSetup::vel`]).
    pub state: &'a State,
    /// Platform pose and twist.
    pub pose: Vector3<f64>,
    pub vel: Vector3<f64>,
    /// Every leg's guide offset δ (m) and rate (m/s); 0 without a guide.
    pub offsets: &'a [f64],
    pub rates: &'a [f64],
    /// Every actuator's motor target (Rapier's coordinate), by effort slot
    /// ([`Mechanism::actuators`]).
    pub targets: &'a [f64],
    pub spec: &'a SimulationSpec,
    pub dt: f64,
    pub pgs_iterations: usize,
    /// Every effort slot's actuation.
    pub actuation: &'a [Actuation],
}

/// Builds the general rig of `model` at `setup`: the mechanism as a [`multibody::System`]
/// (the platform, then every leg's guide slider and two bodies; every leg's guide and three
/// chain joints), built by [`multibody::model`].
pub(crate) fn build(model: &Mechanism, setup: &ChainSetup) -> ChainRig {
    let mut plan = Plan::new(model);
    plan.platform(model, &setup.pose, &setup.vel);
    // Every leg's motor targets: joint j's when one of the leg's actuators is a position motor.
    let mut motors = vec![[None; 3]; model.n_legs()];
    for (slot, i, j) in model.actuators() {
        if setup.actuation.get(slot) == Some(&Actuation::Position) {
            motors[i][j] = setup.targets.get(slot).copied();
        }
    }
    let mut slider_mass = vec![0.0; model.n_legs()];
    let legs: Vec<(LegPlan, [usize; 3])> = motors
        .iter()
        .enumerate()
        .map(|(i, m)| add_leg(&mut plan, &mut slider_mass, model, setup, i, m))
        .collect();
    let (mut rig, bodies, joints) = plan.build(setup.spec, setup.dt, setup.pgs_iterations);
    rig.legs = legs.iter().map(|(l, _)| l.rig(&bodies, &joints)).collect();
    let joints = legs.iter().map(|(_, js)| js.map(|j| joints[j])).collect();
    ChainRig {
        rig,
        joints,
        slider_mass,
    }
}

/// A placed body of a leg's chain: its index in the [`Plan`] (`None`: the ground) and world
/// pose (origin, rotation).
#[derive(Clone, Copy)]
struct Placed {
    body: Option<usize>,
    origin: Vector2<f64>,
    angle: f64,
}

impl Placed {
    /// World point `p` as a point of the body's frame.
    fn local(&self, p: Vector2<f64>) -> Point {
        Point {
            body: self.body,
            local: rotate(-self.angle, p - self.origin),
        }
    }
}

/// Leg `i`: its base (ground or guide slider), its two bodies and its three joints, joint `j`
/// with a position motor at `motors[j]` when given.
fn add_leg(
    plan: &mut Plan,
    slider_mass: &mut [f64],
    model: &Mechanism,
    setup: &ChainSetup,
    i: usize,
    motors: &[Option<f64>; 3],
) -> (LegPlan, [usize; 3]) {
    let n = i + 1;
    let leg = &model.legs[i];
    let lp = &setup.state.poses[i];
    let (base, guide_joint) = add_base(plan, slider_mass, model, setup, i);
    let mut chain = [base, base, base, base];
    for (k, (f, link)) in lp
        .bodies
        .iter()
        .zip([&leg.proximal, &leg.distal])
        .enumerate()
    {
        let body = multibody::Body::at_rest(
            format!("leg {n} body {}", k + 1),
            link.mass,
            link.inertia,
            Vector2::new(link.com, 0.0),
            f.origin,
            f.angle,
        );
        let (vg, w) = setup.state.body_velocity(i, k, link.com);
        chain[k + 1] = Placed {
            body: Some(plan.body(body, vg, w)),
            origin: f.origin,
            angle: f.angle,
        };
    }
    chain[3] = Placed {
        body: Some(0),
        origin: Vector2::new(setup.pose.x, setup.pose.y),
        angle: setup.pose.z,
    };
    let geom = joint_geometry(leg, lp);
    let mut joints = [0; 3];
    for (j, g) in geom.iter().enumerate() {
        let kind = if g.joint == Joint::Prismatic {
            'P'
        } else {
            'R'
        };
        let name = format!("leg {n} joint {} ({kind}, {})", j + 1, leg.kind.name());
        joints[j] = plan.joint(chain_joint(
            name,
            (chain[j], chain[j + 1]),
            g,
            motors[j],
            setup.spec,
        ));
    }
    let body = |p: &Placed| p.body.unwrap_or_default();
    let leg_plan = LegPlan {
        slider: guide_joint.and(base.body),
        guide_joint,
        guide_dir: leg.guide.as_ref().map_or(Vector::ZERO, |g| v(g.direction)),
        proximal: body(&chain[1]),
        distal: body(&chain[2]),
        base_joint: joints[0],
    };
    (leg_plan, joints)
}

/// Joint `g` between `b1` and `b2`, a position motor at `motor` when given (a revolute's
/// target wrapped to (−π, π]).
fn chain_joint(
    name: String,
    (b1, b2): (Placed, Placed),
    g: &JointGeom,
    motor: Option<f64>,
    spec: &SimulationSpec,
) -> multibody::Joint {
    let k = spec.motor_stiffness;
    let (a1, a2) = (b1.local(g.p1), b2.local(g.p2));
    let (joint, target) = match g.joint {
        Joint::Revolute => (multibody::Joint::revolute(name, a1, a2), motor.map(wrap_pi)),
        Joint::Prismatic => {
            let ax1 = rotate(-b1.angle, g.axis);
            let ax2 = rotate(-b2.angle, g.axis);
            (
                multibody::Joint::prismatic(name, a1, a2, ax1).axis2(ax2),
                motor,
            )
        }
    };
    match target {
        Some(t) => joint.with_motor(Motor::position(t, k)),
        None => joint,
    }
}

/// Leg `i`'s base: the ground, or a weightless slider on a prismatic joint along the guide
/// held at the guide's offset by a position motor (moving at the guide's rate); the base and
/// the guide joint's index.
fn add_base(
    plan: &mut Plan,
    slider_mass: &mut [f64],
    model: &Mechanism,
    setup: &ChainSetup,
    i: usize,
) -> (Placed, Option<usize>) {
    let leg = &model.legs[i];
    let Some(g) = &leg.guide else {
        let p = Placed {
            body: None,
            origin: Vector2::zeros(),
            angle: 0.0,
        };
        return (p, None);
    };
    let spec = setup.spec;
    let m = spec.slider_mass.unwrap_or(leg.proximal.mass);
    let inertia = spec.slider_inertia.unwrap_or(leg.proximal.inertia);
    let at = base_at(leg, setup.offsets[i]);
    let slider = multibody::Body::at_rest(
        format!("leg {} slider", i + 1),
        m,
        inertia,
        Vector2::zeros(),
        at,
        0.0,
    )
    .gravity_scale(0.0);
    let s = plan.body(slider, g.direction * setup.rates[i], 0.0);
    slider_mass[i] = m;
    let joint = multibody::Joint::prismatic(
        format!("guide {} (ground–slider)", i + 1),
        Point::ground(leg.base.x, leg.base.y),
        Point::on(s, 0.0, 0.0),
        g.direction,
    )
    .with_motor(Motor::position(setup.offsets[i], spec.motor_stiffness));
    let h = plan.joint(joint);
    let p = Placed {
        body: Some(s),
        origin: at,
        angle: 0.0,
    };
    (p, Some(h))
}

impl ChainRig {
    fn joint(&self, h: ImpulseJointHandle) -> &ImpulseJoint {
        self.rig
            .world
            .impulse_joints
            .get(h)
            .expect("joint handle created by this rig")
    }

    /// The Rapier coordinate of joint `j` of leg `i` now (rad or m).
    pub(crate) fn coordinate(&self, i: usize, j: usize, joint: Joint) -> f64 {
        let jt = self.joint(self.joints[i][j]);
        let b1 = &self.rig.world.bodies[jt.body1()];
        let b2 = &self.rig.world.bodies[jt.body2()];
        let f1 = *b1.position() * jt.data.local_frame1;
        let f2 = *b2.position() * jt.data.local_frame2;
        match joint {
            Joint::Revolute => wrap_pi(f2.rotation.angle() - f1.rotation.angle()),
            Joint::Prismatic => {
                let axis = f1.rotation.transform_vector(Vector::X);
                (f2.translation - f1.translation).dot(axis)
            }
        }
    }

    /// Retargets the position motor of joint `j` of leg `i`.
    pub(crate) fn set_target(&mut self, i: usize, j: usize, joint: Joint, target: f64, k: f64) {
        let h = self.joints[i][j];
        if let Some(jt) = self.rig.world.impulse_joints.get_mut(h, false) {
            match joint {
                Joint::Revolute => {
                    jt.data
                        .set_motor_position(JointAxis::AngX, wrap_pi(target), k, 0.0)
                }
                Joint::Prismatic => jt.data.set_motor_position(JointAxis::LinX, target, k, 0.0),
            };
        }
    }

    /// Retargets leg `i`'s guide motor at offset `delta` (m).
    pub(crate) fn set_guide_target(&mut self, i: usize, delta: f64, k: f64) {
        if let Some(h) = self.rig.legs[i].guide_joint {
            if let Some(jt) = self.rig.world.impulse_joints.get_mut(h, false) {
                jt.data.set_motor_position(JointAxis::LinX, delta, k, 0.0);
            }
        }
    }

    /// The effort of joint `j` of leg `i`'s motor during the last step: `−impulse / dt`, the
    /// torque (N·m) or force (N) on body 2 conjugate to the joint's coordinate.
    pub(crate) fn motor_effort(&self, i: usize, j: usize, joint: Joint, dt: f64) -> f64 {
        let axis = match joint {
            Joint::Revolute => JointAxis::AngX,
            Joint::Prismatic => JointAxis::LinX,
        };
        -self.joint(self.joints[i][j]).data.motors[axis as usize].impulse / dt
    }

    /// Applies effort `e` to joint `j` of leg `i`: a torque `e` on body 2 and `−e` on body 1
    /// (revolute), or a force `e` along the axis on body 2 and `−e` on body 1 at body 2's
    /// anchor (prismatic: collinear, no net moment). Forces accumulate until
    /// [`ChainRig::reset_efforts`].
    pub(crate) fn apply_effort(&mut self, i: usize, j: usize, joint: Joint, e: f64) {
        let jt = self.joint(self.joints[i][j]);
        let (h1, h2) = (jt.body1(), jt.body2());
        let b1 = &self.rig.world.bodies[h1];
        let f1 = *b1.position() * jt.data.local_frame1;
        let f2 = *self.rig.world.bodies[h2].position() * jt.data.local_frame2;
        match joint {
            Joint::Revolute => {
                self.rig.world.bodies[h2].add_torque(e, false);
                self.rig.world.bodies[h1].add_torque(-e, false);
            }
            Joint::Prismatic => {
                let force = f1.rotation.transform_vector(Vector::X) * e;
                let at = f2.translation;
                self.rig.world.bodies[h2].add_force_at_point(force, at, false);
                self.rig.world.bodies[h1].add_force_at_point(-force, at, false);
            }
        }
    }

    /// Clears every applied force and torque.
    pub(crate) fn reset_efforts(&mut self) {
        for b in &self.rig.bodies {
            let rb = &mut self.rig.world.bodies[b.handle];
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
    }

    /// The guide motor's force on leg `i`'s slider during the last step (N), 0 without a guide.
    pub(crate) fn guide_motor_force(&self, i: usize, dt: f64) -> f64 {
        match self.rig.legs[i].guide_joint {
            Some(h) => -self.joint(h).data.motors[JointAxis::LinX as usize].impulse / dt,
            None => 0.0,
        }
    }
}
