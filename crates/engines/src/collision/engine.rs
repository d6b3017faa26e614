//! The second, independent determination: parry2d shapes built once in each body's own frame
//! (a capsule or rounded cuboid along the link's x axis, the platform's rounded convex hull in
//! the platform frame), placed at each pose by a rigid transform, and parry's distance query.
//!
//! Nothing here uses the analytic shapes of [`super::shapes`]: only the joint positions and link
//! directions that [`pkm_model::kinematics::position`] fills, the mechanism and the spec. These are
//! also the shapes a Rapier simulation should give its sensor colliders ([`body_shape`],
//! [`body_pose`]).

use super::shapes::Body;
use crate::kinds::body_span;
use nalgebra::Vector3;
use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query;
use parry2d_f64::shape::SharedShape;
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::mechanism::{LegKind, Mechanism};
use pkm_scenario::collision::{CollisionSpec, LinkShape};

fn link_shape(spec: &CollisionSpec, length: f64, width: f64) -> SharedShape {
    let half = 0.5 * length;
    match spec.link_shape {
        LinkShape::Capsule => SharedShape::capsule_x(half, 0.5 * width),
        LinkShape::RoundedRectangle {
            corner_radius,
            end_margin,
        } => {
            let hx = half + end_margin - corner_radius;
            let hy = 0.5 * width - corner_radius;
            if corner_radius > 0.0 {
                SharedShape::round_cuboid(hx, hy, corner_radius)
            } else {
                SharedShape::cuboid(hx, hy)
            }
        }
    }
}

fn platform_shape(model: &Mechanism, spec: &CollisionSpec) -> SharedShape {
    let pts: Vec<Vector> = model
        .legs
        .iter()
        .map(|l| Vector::new(l.attach.x, l.attach.y))
        .collect();
    let m = spec.platform_margin;
    let hull = if m > 0.0 {
        SharedShape::round_convex_hull(&pts, m)
    } else {
        SharedShape::convex_hull(&pts)
    };
    hull.unwrap_or_else(|| {
        // Collinear or coincident attachment points: the segment between the two farthest.
        let mut best = (pts[0], pts[0], -1.0);
        for (k, &p) in pts.iter().enumerate() {
            for &q in &pts[k..] {
                let d = (p - q).length_squared();
                if d > best.2 {
                    best = (p, q, d);
                }
            }
        }
        if m > 0.0 {
            SharedShape::capsule(best.0, best.1, m)
        } else {
            SharedShape::segment(best.0, best.1)
        }
    })
}

/// The parry shape of `body` in its own frame (links: centred on the link's midpoint, x along the
/// link; platform: the platform frame of `B̄_i`).
pub fn body_shape(model: &Mechanism, spec: &CollisionSpec, body: Body) -> SharedShape {
    match body {
        Body::Proximal(i) => link_shape(spec, model.legs[i].proximal.length, spec.proximal_width),
        Body::Distal(i) => link_shape(spec, model.legs[i].distal.length, spec.distal_width),
        Body::Platform => platform_shape(model, spec),
        Body::Rail(i) => match super::shapes::rail_segment(&model.legs[i], spec) {
            Some((a, b)) => link_shape(spec, (b - a).norm(), spec.proximal_width),
            // A leg without a rail: an empty body far from everything would be wrong, a point
            // at its base joint is the nearest honest shape (never used: see `Layout`).
            None => SharedShape::ball(0.0),
        },
    }
}

/// World pose of a rail's frame: the middle of its segment `a b`, x along it.
fn rail_pose(a: nalgebra::Vector2<f64>, b: nalgebra::Vector2<f64>) -> Pose {
    let m = 0.5 * (a + b);
    let d = b - a;
    Pose::new(Vector::new(m.x, m.y), d.y.atan2(d.x))
}

/// World pose of `body`'s frame at the platform pose `pos = (x, y, φ)`, from the joints of the
/// last [`pkm_model::kinematics::position`] call on `data` at that pose: all-RRR mechanisms
/// only ([`EngineBodies::fill_poses`] places the bodies of every kind).
pub fn body_pose(data: &Data, pos: &Vector3<f64>, body: Body) -> Pose {
    let link = |a: nalgebra::Vector2<f64>, e: nalgebra::Vector2<f64>, half: f64| {
        let m = a + e * half;
        Pose::new(Vector::new(m.x, m.y), e.y.atan2(e.x))
    };
    match body {
        Body::Proximal(i) => {
            let st = &data.legs[i];
            link(st.base, st.e_theta, 0.5 * (st.elbow - st.base).norm())
        }
        Body::Distal(i) => {
            let st = &data.legs[i];
            link(st.elbow, st.e_beta, 0.5 * (st.joint_b - st.elbow).norm())
        }
        Body::Platform => Pose::new(Vector::new(pos.x, pos.y), pos.z),
        // Rails are fixed to the ground: [`EngineBodies::fill_poses`] places them.
        Body::Rail(_) => Pose::IDENTITY,
    }
}

/// Every body's parry shape, built once for a mechanism: the moving bodies, then the rails
/// ([`super::shapes::Layout`]), each rail's world pose fixed.
#[derive(Clone)]
pub struct EngineBodies {
    n: usize,
    bodies: Vec<Body>,
    shapes: Vec<SharedShape>,
    rail_poses: Vec<Pose>,
    /// For a mechanism that is not all RRR: every leg's two bodies' spans ([`body_span`]);
    /// their poses then come from `Data::chain`.
    spans: Option<Vec<[(f64, f64); 2]>>,
}

impl EngineBodies {
    /// Shapes of every body of `model` (body index order).
    pub fn new(model: &Mechanism, spec: &CollisionSpec) -> Self {
        let n = model.n_legs();
        let layout = super::shapes::Layout::new(model, spec);
        EngineBodies {
            n,
            shapes: layout
                .bodies
                .iter()
                .map(|&b| body_shape(model, spec, b))
                .collect(),
            rail_poses: layout.rails.iter().map(|&(a, b)| rail_pose(a, b)).collect(),
            bodies: layout.bodies,
            spans: (!super::shapes::all_rrr(model)).then(|| {
                model
                    .legs
                    .iter()
                    .map(|l| [body_span(l, 0), body_span(l, 1)])
                    .collect()
            }),
        }
    }

    /// World poses of every body at `pos` (after [`super::shapes::position`] on `data`: a
    /// link's frame at its span's middle, x along its axis; the platform frame).
    pub fn fill_poses(&self, data: &Data, pos: &Vector3<f64>, out: &mut Vec<Pose>) {
        out.clear();
        if let Some(spans) = &self.spans {
            let frame = |i: usize, k: usize| {
                let f = &data.chain[i].pose.bodies[k];
                let (x0, x1) = spans[i][k];
                let m = f.point(0.5 * (x0 + x1));
                Pose::new(Vector::new(m.x, m.y), f.angle)
            };
            out.extend((0..self.n).map(|i| frame(i, 0)));
            out.extend((0..self.n).map(|i| frame(i, 1)));
            out.push(Pose::new(Vector::new(pos.x, pos.y), pos.z));
            out.extend_from_slice(&self.rail_poses);
            return;
        }
        out.extend((0..=2 * self.n).map(|k| body_pose(data, pos, Body::from_index(k, self.n))));
        out.extend_from_slice(&self.rail_poses);
    }

    /// The body at index `k` (for messages).
    fn body(&self, k: usize) -> Body {
        self.bodies.get(k).copied().unwrap_or(Body::Platform)
    }

    /// parry's signed distance between bodies `i` and `j` at `poses` (m): its contact query,
    /// negative by the penetration depth when they overlap, the distance when apart (within
    /// `window`, m; `None` beyond it).
    ///
    /// Errors: a shape pair parry does not support (none of the shapes used here).
    pub fn signed_distance(
        &self,
        poses: &[Pose],
        i: usize,
        j: usize,
        window: f64,
    ) -> Result<Option<f64>, Error> {
        query::contact(
            &poses[i],
            self.shapes[i].as_ref(),
            &poses[j],
            self.shapes[j].as_ref(),
            window,
        )
        .map(|c| c.map(|c| c.dist))
        .map_err(|_| {
            Error::Invalid(format!(
                "parry: no contact query between {} and {}",
                self.body(i),
                self.body(j)
            ))
        })
    }

    /// parry's contact point between overlapping bodies `i` and `j` at `poses`: the middle of
    /// its two witness points (world frame, m); `None` when they are apart.
    ///
    /// Errors: a shape pair parry does not support (none of the shapes used here).
    pub fn contact_point(
        &self,
        poses: &[Pose],
        i: usize,
        j: usize,
    ) -> Result<Option<nalgebra::Vector2<f64>>, Error> {
        query::contact(
            &poses[i],
            self.shapes[i].as_ref(),
            &poses[j],
            self.shapes[j].as_ref(),
            0.0,
        )
        .map(|c| {
            c.map(|c| {
                let m = 0.5 * (c.point1 + c.point2);
                nalgebra::Vector2::new(m.x, m.y)
            })
        })
        .map_err(|_| {
            Error::Invalid(format!(
                "parry: no contact query between {} and {}",
                self.body(i),
                self.body(j)
            ))
        })
    }

    /// parry's distance between bodies `i` and `j` at `poses` (m; 0 when touching or overlapping).
    ///
    /// Errors: a shape pair parry does not support (none of the shapes used here).
    pub fn distance(&self, poses: &[Pose], i: usize, j: usize) -> Result<f64, Error> {
        query::distance(
            &poses[i],
            self.shapes[i].as_ref(),
            &poses[j],
            self.shapes[j].as_ref(),
        )
        .map(|d| d.distance)
        .map_err(|_| {
            Error::Invalid(format!(
                "parry: no distance query between {} and {}",
                self.body(i),
                self.body(j)
            ))
        })
    }
}

impl EngineBodies {
    /// parry's intersection test between bodies `i` and `j` at `poses` (touching counts).
    ///
    /// Errors: a shape pair parry does not support (none of the shapes used here).
    pub fn intersects(&self, poses: &[Pose], i: usize, j: usize) -> Result<bool, Error> {
        query::intersection_test(
            &poses[i],
            self.shapes[i].as_ref(),
            &poses[j],
            self.shapes[j].as_ref(),
        )
        .map(|d| d.intersecting)
        .map_err(|_| {
            Error::Invalid(format!(
                "parry: no intersection test between {} and {}",
                self.body(i),
                self.body(j)
            ))
        })
    }
}

/// What a Rapier simulation needs to give one body a sensor collider: the shape, its pose in the
/// simulation body's frame, and the collision groups (see [`super::shapes::collision_groups`]).
#[derive(Clone)]
pub struct SensorSpec {
    /// The body.
    pub body: Body,
    /// Its parry shape (Rapier takes a `SharedShape` as is).
    pub shape: SharedShape,
    /// Pose of the shape in a body frame whose origin is the link's proximal joint (`A_i` for a
    /// proximal link, `M_i` for a distal one) with x along the link — the simulation's link-body
    /// convention — or, for the platform, the platform frame (origin `c`, rotated by φ).
    pub local_pose: Pose,
    /// Group memberships (one bit per body index).
    pub memberships: u32,
    /// Group filter (the bodies on the same layer that share no joint with this one).
    pub filter: u32,
}

/// Sensor specifications of every body of `model`, in body index order.
///
/// Errors: more than 32 bodies (15 legs).
pub fn sensors(model: &Mechanism, spec: &CollisionSpec) -> Result<Vec<SensorSpec>, Error> {
    let n = model.n_legs();
    Body::all(n)
        .into_iter()
        .map(|body| {
            let (memberships, filter) = super::shapes::collision_groups(spec, n, body.index(n))?;
            // The shape's centre along the body's axis from its origin (the middle of its span).
            let half = match body {
                Body::Proximal(i) if model.legs[i].kind == LegKind::Rrr => {
                    0.5 * model.legs[i].proximal.length
                }
                Body::Distal(i) if model.legs[i].kind == LegKind::Rrr => {
                    0.5 * model.legs[i].distal.length
                }
                Body::Proximal(i) | Body::Distal(i) => {
                    let k = usize::from(matches!(body, Body::Distal(_)));
                    let (x0, x1) = body_span(&model.legs[i], k);
                    0.5 * (x0 + x1)
                }
                Body::Platform | Body::Rail(_) => 0.0,
            };
            Ok(SensorSpec {
                body,
                shape: body_shape(model, spec, body),
                local_pose: Pose::new(Vector::new(half, 0.0), 0.0),
                memberships,
                filter,
            })
        })
        .collect()
}
