//! Building the Rapier model of a mechanism: one rigid body per link, per guide slider and for
//! the platform; impulse joints at every `A_i`, `M_i`, `B_i` and along every guide; initial
//! pose and velocities from the analytic inverse kinematics at the first sample.
//!
//! Conventions (those of rapier2d-f64 0.36):
//! * every link body has its origin at its proximal joint and its local x axis along the link,
//!   so its rotation *is* the absolute link angle (θ_i or β_i) and the base revolute's angle is
//!   θ_i (the ground and the guide sliders never rotate);
//! * bodies have no colliders (mass properties given directly) and never sleep;
//! * all joints are impulse joints: loops are closed by real joints, and multibody motors write
//!   back no impulse;
//! * one substep, `num_internal_stabilization_iterations = 0` (it adds an O(dt) torque error),
//!   gravity set explicitly (Rapier's default is (0, −9.81)).

use pkm_model::data::Data;
use pkm_model::mechanism::{perp, Mechanism};
use pkm_scenario::SimulationSpec;
use rapier2d_f64::prelude::*;

/// How one leg's base revolute is driven.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Actuation {
    /// A hard position motor (ForceBased, stiffness [`SimulationSpec::motor_stiffness`],
    /// damping 0) aimed at θ_i(t_{n+1}); its impulse is the measured torque.
    Position,
    /// No motor: the analytic torque τ_i(t_n) is applied to the proximal link (and its
    /// reaction to the parent body) during step n.
    Torque,
    /// An unactuated (free) revolute.
    Free,
}

/// A body of the rig with the mass properties given to Rapier (for the kinetic energy).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Body {
    pub handle: RigidBodyHandle,
    pub mass: f64,
    pub inertia: f64,
}

/// The Rapier handles of one leg.
#[derive(Clone, Debug)]
pub(crate) struct LegRig {
    /// Guide slider (a (P)RRR leg only).
    pub slider: Option<RigidBodyHandle>,
    /// Prismatic joint ground → slider (a (P)RRR leg only).
    pub guide_joint: Option<ImpulseJointHandle>,
    /// Guide direction (world).
    pub guide_dir: Vector,
    /// Proximal link body.
    pub proximal: RigidBodyHandle,
    /// Distal link body.
    pub distal: RigidBodyHandle,
    /// Base revolute `A_i` (ground or slider → proximal).
    pub base_joint: ImpulseJointHandle,
}

/// A closing or chain joint whose gap is measured.
#[derive(Clone, Debug)]
pub(crate) struct GapJoint {
    pub handle: ImpulseJointHandle,
    /// Human-readable name, e.g. `B_2 (leg 2 distal–platform)` (1-based leg numbers).
    pub name: String,
    /// For a prismatic joint: its axis in body 1's frame (only the perpendicular part of the
    /// anchor offset is a gap).
    pub axis: Option<Vector>,
}

/// The simulated mechanism.
pub(crate) struct Rig {
    pub world: PhysicsWorld,
    pub legs: Vec<LegRig>,
    pub platform: RigidBodyHandle,
    pub bodies: Vec<Body>,
    pub gaps: Vec<GapJoint>,
}

/// `nalgebra` 2-vector to Rapier's glam vector.
#[inline]
pub(crate) fn v(x: nalgebra::Vector2<f64>) -> Vector {
    Vector::new(x.x, x.y)
}

/// Wraps an angle to (−π, π]: Rapier's motor folds the error by one turn only.
pub(crate) fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut x = a % TAU;
    if x > PI {
        x -= TAU;
    }
    if x <= -PI {
        x += TAU;
    }
    x
}

/// A dynamic body at `origin` (m) turned by `angle` (rad), with its mass (kg), centre of mass
/// `com` (body frame, m) and inertia about it (kg·m²) given directly, never sleeping.
pub(crate) fn dynamic_body(
    world: &mut PhysicsWorld,
    origin: Vector,
    angle: f64,
    com: Vector,
    mass: f64,
    inertia: f64,
    gravity_scale: f64,
) -> RigidBodyHandle {
    let rb = RigidBodyBuilder::dynamic()
        .translation(origin)
        .rotation(angle)
        .additional_mass_properties(MassProperties::new(com, mass, inertia))
        .gravity_scale(gravity_scale)
        .can_sleep(false)
        .build();
    world.bodies.insert(rb)
}

/// What [`build`] builds a rig at, besides the mechanism.
pub(crate) struct RigSetup<'a> {
    /// The analytic state at the initial pose: positions from [`pkm_model::kinematics::position`]
    /// and velocities from [`pkm_model::kinematics::velocity`] at the twist `vel`.
    pub data: &'a Data,
    /// The platform pose `(x, y, φ)` (m, m, rad).
    pub pose: nalgebra::Vector3<f64>,
    /// The platform twist `(ẋ, ẏ, φ̇)` (m/s, m/s, rad/s): the caller passes the twist half a
    /// step *before* the first sample, `ẋ(t₀) − ẍ(t₀) dt/2`, because Rapier's symplectic Euler
    /// carries velocities at half steps.
    pub vel: nalgebra::Vector3<f64>,
    /// Solver settings (warm start, motor stiffness, slider mass).
    pub spec: &'a SimulationSpec,
    /// Time step (s).
    pub dt: f64,
    /// PGS iterations per step.
    pub pgs_iterations: usize,
    /// How each leg's base revolute is driven (missing legs: free).
    pub actuation: &'a [Actuation],
}

/// Builds the rig of `model` at `setup`: one rigid body per link, slider and the platform,
/// the impulse joints that close the loops, motors at their initial targets.
pub(crate) fn build(model: &Mechanism, setup: &RigSetup) -> Rig {
    let mut world = physics_world(model, setup.spec, setup.dt, setup.pgs_iterations);
    let ground = world.bodies.insert(RigidBodyBuilder::fixed().build());
    let platform = add_platform(&mut world, model, &setup.pose, &setup.vel);
    let mut rig = Rig {
        world,
        legs: Vec::with_capacity(model.n_legs()),
        platform: platform.handle,
        bodies: vec![platform],
        gaps: Vec::new(),
    };
    for i in 0..model.n_legs() {
        let act = setup.actuation.get(i).copied().unwrap_or(Actuation::Free);
        add_leg(&mut rig, model, setup, ground, i, act);
    }
    rig
}

/// An empty world with the run's integration parameters and the mechanism's gravity.
pub(crate) fn physics_world(
    model: &Mechanism,
    spec: &SimulationSpec,
    dt: f64,
    pgs: usize,
) -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = v(model.gravity);
    let p = &mut world.integration_parameters;
    p.dt = dt;
    p.num_solver_iterations = 1;
    p.num_internal_pgs_iterations = pgs;
    p.num_internal_stabilization_iterations = 0;
    p.warmstart_joints = spec.warmstart;
    world
}

/// The platform body at `pose`, moving with the twist `vel`.
pub(crate) fn add_platform(
    world: &mut PhysicsWorld,
    model: &Mechanism,
    pose: &nalgebra::Vector3<f64>,
    vel: &nalgebra::Vector3<f64>,
) -> Body {
    let pf = &model.platform;
    let platform = dynamic_body(
        world,
        Vector::new(pose.x, pose.y),
        pose.z,
        v(pf.com),
        pf.mass,
        pf.inertia,
        1.0,
    );
    let (s, c) = pose.z.sin_cos();
    let rg = nalgebra::Vector2::new(c * pf.com.x - s * pf.com.y, s * pf.com.x + c * pf.com.y);
    let vc = nalgebra::Vector2::new(vel.x, vel.y) + perp(rg) * vel.z;
    let b = &mut world.bodies[platform];
    b.set_linvel(v(vc), false);
    b.set_angvel(vel.z, false);
    Body {
        handle: platform,
        mass: pf.mass,
        inertia: pf.inertia,
    }
}

/// Where a leg's base revolute sits: its parent body, the anchor in the parent's frame, and
/// the guide's slider, prismatic joint and direction (a (P)RRR leg only).
struct Base {
    parent: RigidBodyHandle,
    anchor: Vector,
    slider: Option<RigidBodyHandle>,
    guide_joint: Option<ImpulseJointHandle>,
    guide_dir: Vector,
}

/// Leg `i`'s base: the ground at `A_i`, or a weightless slider on a prismatic joint held at
/// the guide offset δ by a position motor.
fn add_base(
    rig: &mut Rig,
    model: &Mechanism,
    setup: &RigSetup,
    ground: RigidBodyHandle,
    i: usize,
) -> Base {
    let leg = &model.legs[i];
    let st = &setup.data.legs[i];
    let p = &leg.proximal;
    let Some(g) = &leg.guide else {
        return Base {
            parent: ground,
            anchor: v(st.base),
            slider: None,
            guide_joint: None,
            guide_dir: Vector::ZERO,
        };
    };
    let spec = setup.spec;
    let m = spec.slider_mass.unwrap_or(p.mass);
    let inertia = spec.slider_inertia.unwrap_or(p.inertia);
    // Weightless: the analytic guide force has no slider (it does not move).
    let s = dynamic_body(
        &mut rig.world,
        v(st.base),
        0.0,
        Vector::ZERO,
        m,
        inertia,
        0.0,
    );
    rig.bodies.push(Body {
        handle: s,
        mass: m,
        inertia,
    });
    let joint = PrismaticJointBuilder::new(v(g.direction))
        .local_anchor1(v(leg.base))
        .local_anchor2(Vector::ZERO)
        .motor_model(MotorModel::ForceBased)
        .motor_position(g.offset, spec.motor_stiffness, 0.0)
        .build();
    let h = rig.world.impulse_joints.insert(ground, s, joint, true);
    rig.gaps.push(GapJoint {
        handle: h,
        name: format!("guide {} (ground–slider)", i + 1),
        axis: Some(v(g.direction)),
    });
    Base {
        parent: s,
        anchor: Vector::ZERO,
        slider: Some(s),
        guide_joint: Some(h),
        guide_dir: v(g.direction),
    }
}

/// Leg `i`: its base, proximal and distal link bodies at the state of `setup.data` (velocities
/// included), the base revolute (a position motor at θ_i for [`Actuation::Position`]), the
/// elbow `M_i` and the platform revolute `B_i`.
fn add_leg(
    rig: &mut Rig,
    model: &Mechanism,
    setup: &RigSetup,
    ground: RigidBodyHandle,
    i: usize,
    act: Actuation,
) {
    let n = i + 1;
    let base = add_base(rig, model, setup, ground, i);
    let (prox, dist) = leg_bodies(rig, model, setup, i);
    let (base_joint, elbow, top) = leg_joints(rig, model, setup, i, &base, (prox, dist), act);
    for (handle, name) in [
        (base_joint, format!("A_{n} (leg {n} base revolute)")),
        (elbow, format!("M_{n} (leg {n} elbow)")),
        (top, format!("B_{n} (leg {n} platform revolute)")),
    ] {
        rig.gaps.push(GapJoint {
            handle,
            name,
            axis: None,
        });
    }
    rig.legs.push(LegRig {
        slider: base.slider,
        guide_joint: base.guide_joint,
        guide_dir: base.guide_dir,
        proximal: prox,
        distal: dist,
        base_joint,
    });
}

/// Leg `i`'s proximal and distal bodies at the initial pose and velocities of `setup`.
fn leg_bodies(
    rig: &mut Rig,
    model: &Mechanism,
    setup: &RigSetup,
    i: usize,
) -> (RigidBodyHandle, RigidBodyHandle) {
    let leg = &model.legs[i];
    let st = &setup.data.legs[i];
    let (p, d) = (&leg.proximal, &leg.distal);
    let world = &mut rig.world;
    let prox = dynamic_body(
        world,
        v(st.base),
        st.theta(),
        Vector::new(p.com, 0.0),
        p.mass,
        p.inertia,
        1.0,
    );
    let dist = dynamic_body(
        world,
        v(st.elbow),
        st.beta(),
        Vector::new(d.com, 0.0),
        d.mass,
        d.inertia,
        1.0,
    );
    let b = &mut world.bodies[prox];
    b.set_linvel(v(perp(st.e_theta) * (p.com * st.theta_dot)), false);
    b.set_angvel(st.theta_dot, false);
    let b = &mut world.bodies[dist];
    let vg = perp(st.e_theta) * (p.length * st.theta_dot) + perp(st.e_beta) * (d.com * st.beta_dot);
    b.set_linvel(v(vg), false);
    b.set_angvel(st.beta_dot, false);
    for (handle, l) in [(prox, p), (dist, d)] {
        rig.bodies.push(Body {
            handle,
            mass: l.mass,
            inertia: l.inertia,
        });
    }
    (prox, dist)
}

/// Leg `i`'s base revolute (a position motor for [`Actuation::Position`]), elbow and platform
/// revolute.
fn leg_joints(
    rig: &mut Rig,
    model: &Mechanism,
    setup: &RigSetup,
    i: usize,
    base: &Base,
    (prox, dist): (RigidBodyHandle, RigidBodyHandle),
    act: Actuation,
) -> (ImpulseJointHandle, ImpulseJointHandle, ImpulseJointHandle) {
    let leg = &model.legs[i];
    let (p, d) = (&leg.proximal, &leg.distal);
    let theta = setup.data.legs[i].theta();
    let world = &mut rig.world;
    let base_builder = RevoluteJointBuilder::new()
        .local_anchor1(base.anchor)
        .local_anchor2(Vector::ZERO);
    let base_joint = match act {
        Actuation::Position => base_builder
            .motor_model(MotorModel::ForceBased)
            .motor_position(wrap_pi(theta), setup.spec.motor_stiffness, 0.0)
            .build(),
        Actuation::Torque | Actuation::Free => base_builder.build(),
    };
    let base_joint = world
        .impulse_joints
        .insert(base.parent, prox, base_joint, true);
    let elbow = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(p.length, 0.0))
        .local_anchor2(Vector::ZERO)
        .build();
    let elbow = world.impulse_joints.insert(prox, dist, elbow, true);
    let top = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(d.length, 0.0))
        .local_anchor2(v(leg.attach))
        .build();
    let top = world.impulse_joints.insert(dist, rig.platform, top, true);
    (base_joint, elbow, top)
}

impl Rig {
    fn joint(&self, h: ImpulseJointHandle) -> &ImpulseJoint {
        self.world
            .impulse_joints
            .get(h)
            .expect("joint handle created by this rig")
    }

    /// Retargets leg `i`'s base position motor.
    pub fn set_base_target(&mut self, i: usize, theta: f64, stiffness: f64) {
        if let Some(j) = self
            .world
            .impulse_joints
            .get_mut(self.legs[i].base_joint, false)
        {
            j.data
                .set_motor_position(JointAxis::AngX, wrap_pi(theta), stiffness, 0.0);
        }
    }

    /// Applies torque `tau` to leg `i`'s proximal link and `−tau` to its parent (slider).
    pub fn set_base_torque(&mut self, i: usize, tau: f64) {
        let l = &self.legs[i];
        let b = &mut self.world.bodies[l.proximal];
        b.reset_torques(false);
        b.add_torque(tau, false);
        if let Some(s) = l.slider {
            let b = &mut self.world.bodies[s];
            b.reset_torques(false);
            b.add_torque(-tau, false);
        }
    }

    /// Torque the base motor of leg `i` applied to the proximal link during the last step
    /// (N·m): `−impulse / dt` on body 2 (one substep).
    pub fn base_motor_torque(&self, i: usize, dt: f64) -> f64 {
        -self.joint(self.legs[i].base_joint).data.motors[JointAxis::AngX as usize].impulse / dt
    }

    /// Force the guide motor of leg `i` applied to the slider along the guide during the last
    /// step (N), or 0 without a guide.
    pub fn guide_force(&self, i: usize, dt: f64) -> f64 {
        match self.legs[i].guide_joint {
            Some(h) => -self.joint(h).data.motors[JointAxis::LinX as usize].impulse / dt,
            None => 0.0,
        }
    }

    /// The gap of joint `g`: distance between its two world anchors (perpendicular part for a
    /// prismatic joint).
    pub fn gap(&self, g: &GapJoint) -> f64 {
        let j = self.joint(g.handle);
        let b1 = &self.world.bodies[j.body1()];
        let b2 = &self.world.bodies[j.body2()];
        let p1 = b1
            .position()
            .transform_point(j.data.local_frame1.translation);
        let p2 = b2
            .position()
            .transform_point(j.data.local_frame2.translation);
        let d = p2 - p1;
        match g.axis {
            Some(a) => {
                let aw = b1.rotation().transform_vector(a);
                (d - aw * d.dot(aw)).length()
            }
            None => d.length(),
        }
    }
}
