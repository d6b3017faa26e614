//! The constraint system of a mechanism at one instant: every joint of every leg as rows of
//! `Φ(q, t) = 0` on the absolute coordinates, the three driving rows of the prescribed platform
//! pose, and each joint's coordinate as a function of `q` (the actuator's conjugate
//! coordinate).
//!
//! Bodies are numbered leg by leg, `2i` the proximal and `2i + 1` the distal body of leg `i`
//! (as [`LegKind`]'s table defines them), then the platform `2n`; body `b`'s coordinates are
//! `q[3b..3b + 3] = (x_G, y_G, ϑ)`. A body's frame has its x axis along the body's axis and its
//! origin at the centre of mass, so the body's proximal end is the local point `(−c, 0)` and a
//! point `s` along its axis is `(s − c, 0)` (`c` = [`crate::mechanism::Link::com`]). The
//! platform's frame is the platform frame moved to its centre of mass.

use super::constraints::{Axis, Constraint, Function, Point, Target};
use crate::chain::GuideMotion;
use crate::error::Error;
use crate::kinematics::Motion;
use crate::mechanism::{perp, Leg, LegKind, Link, Mechanism};
use nalgebra::{Vector2, Vector3};

/// A joint coordinate `q_j = f(q) + offset` (rad or m), as [`LegKind`]'s table defines it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Coordinate {
    pub f: Function,
    pub offset: f64,
}

/// The rows of `Φ`, the joint coordinates, and where the guide rows sit.
pub(crate) struct System {
    /// `6n` joint rows (two per joint, leg by leg, base joint first), then three driving rows.
    pub rows: Vec<Constraint>,
    /// Per leg, its three joint coordinates.
    pub coords: Vec<[Coordinate; 3]>,
    /// Per leg, the row holding its guide's offset δ (the along-guide row), if it has a guide.
    pub guide_rows: Vec<Option<usize>>,
    /// Number of legs `n`.
    pub n: usize,
}

impl System {
    /// Number of absolute coordinates (and rows), `3(2n + 1)`.
    pub(crate) fn nq(&self) -> usize {
        3 * (2 * self.n + 1)
    }

    /// Number of joint rows (all rows but the three driving ones), `6n`.
    pub(crate) fn n_joint_rows(&self) -> usize {
        6 * self.n
    }

    /// The leg a row belongs to (`None` for the driving rows).
    pub(crate) fn row_leg(&self, row: usize) -> Option<usize> {
        (row < self.n_joint_rows()).then_some(row / 6)
    }
}

const EX: Vector2<f64> = Vector2::new(1.0, 0.0);
const EY: Vector2<f64> = Vector2::new(0.0, 1.0);

fn proximal_end(body: usize, link: &Link) -> Point {
    Point::Body(body, Vector2::new(-link.com, 0.0))
}

fn along(body: usize, link: &Link, s: f64) -> Point {
    Point::Body(body, Vector2::new(s - link.com, 0.0))
}

fn angle_of(v: Vector2<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// A revolute: points `a` and `b` coincide (two rows, on the base axes).
fn revolute(a: Point, b: Point) -> [Constraint; 2] {
    [EX, EY].map(|w| Constraint {
        f: Function::Projection {
            axis: Axis::Ground(w),
            a,
            b,
        },
        target: Target::held(0.0),
    })
}

/// A prismatic joint: body `b`'s rotation relative to `frame` (`None`: the ground) locked at
/// `angle` (rad), and its point `pb` on the slide through `pa` along the local direction `dir`
/// of `frame` (zero offset normal to the slide).
fn prismatic(
    frame: Option<usize>,
    dir: Vector2<f64>,
    pa: Point,
    b: usize,
    pb: Point,
    angle: f64,
) -> [Constraint; 2] {
    let normal = match frame {
        Some(f) => Axis::Body(f, perp(dir)),
        None => Axis::Ground(perp(dir)),
    };
    [
        Constraint {
            f: Function::Angle { a: frame, b },
            target: Target::held(angle),
        },
        Constraint {
            f: Function::Projection {
                axis: normal,
                a: pa,
                b: pb,
            },
            target: Target::held(0.0),
        },
    ]
}

/// The slide coordinate of `pb` from `pa` along the local direction `dir` of `frame` (m).
fn slide(frame: Option<usize>, dir: Vector2<f64>, pa: Point, pb: Point, offset: f64) -> Coordinate {
    let axis = match frame {
        Some(f) => Axis::Body(f, dir),
        None => Axis::Ground(dir),
    };
    Coordinate {
        f: Function::Projection { axis, a: pa, b: pb },
        offset,
    }
}

fn rotation(a: Option<usize>, b: usize, offset: f64) -> Coordinate {
    Coordinate {
        f: Function::Angle { a, b },
        offset,
    }
}

/// The slider's direction (unit; RPR's is unused: its slide runs along the cylinder).
fn slider_direction(leg: &Leg) -> Vector2<f64> {
    leg.slider.as_ref().map_or(EX, |s| s.direction)
}

/// The base joint's rows: a revolute at `A` on the ground, or on a guide (the point on the
/// guide's line through `A⁰`, and its offset along it prescribed as δ(t)).
fn base_revolute(leg: &Leg, body: Point, guide: Option<GuideMotion>) -> [Constraint; 2] {
    match (&leg.guide, guide) {
        (Some(g), Some(m)) => {
            let on = |w, target| Constraint {
                f: Function::Projection {
                    axis: Axis::Ground(w),
                    a: Point::Ground(leg.base),
                    b: body,
                },
                target,
            };
            [
                on(perp(g.direction), Target::held(0.0)),
                on(
                    g.direction,
                    Target {
                        value: m.offset,
                        rate: m.rate,
                        accel: m.accel,
                    },
                ),
            ]
        }
        _ => revolute(Point::Ground(leg.base_point()), body),
    }
}

/// Leg `i`'s six joint rows and three joint coordinates, `plat_b` its platform joint `B̄` in
/// the platform body's frame.
fn leg_rows(
    i: usize,
    leg: &Leg,
    plat: usize,
    plat_b: Point,
    guide: Option<GuideMotion>,
) -> (Vec<Constraint>, [Coordinate; 3]) {
    let (p, d) = (2 * i, 2 * i + 1);
    let (lp, ld) = (&leg.proximal, &leg.distal);
    let mut rows = Vec::with_capacity(6);
    let coords = match leg.kind {
        LegKind::Rrr => {
            rows.extend(base_revolute(leg, proximal_end(p, lp), guide));
            rows.extend(revolute(along(p, lp, lp.length), proximal_end(d, ld)));
            rows.extend(revolute(along(d, ld, ld.length), plat_b));
            [
                rotation(None, p, 0.0),
                rotation(Some(p), d, 0.0),
                rotation(Some(d), plat, 0.0),
            ]
        }
        LegKind::Prr => {
            let u = slider_direction(leg);
            let rail = Point::Ground(leg.base);
            rows.extend(prismatic(
                None,
                u,
                rail,
                p,
                proximal_end(p, lp),
                angle_of(u),
            ));
            rows.extend(revolute(proximal_end(p, lp), proximal_end(d, ld)));
            rows.extend(revolute(along(d, ld, ld.length), plat_b));
            let s = slide(None, u, rail, proximal_end(p, lp), 0.0);
            [
                s,
                rotation(Some(p), d, angle_of(u)),
                rotation(Some(d), plat, 0.0),
            ]
        }
        LegKind::Rpr => {
            let a = proximal_end(p, lp);
            rows.extend(revolute(Point::Ground(leg.base), a));
            rows.extend(prismatic(Some(p), EX, a, d, proximal_end(d, ld), 0.0));
            rows.extend(revolute(along(d, ld, ld.length), plat_b));
            let rho = slide(Some(p), EX, a, proximal_end(d, ld), ld.length);
            [rotation(None, p, 0.0), rho, rotation(Some(d), plat, 0.0)]
        }
        LegKind::Rrp => {
            let v = slider_direction(leg);
            rows.extend(revolute(Point::Ground(leg.base), proximal_end(p, lp)));
            rows.extend(revolute(along(p, lp, lp.length), proximal_end(d, ld)));
            rows.extend(prismatic(
                Some(plat),
                v,
                plat_b,
                d,
                proximal_end(d, ld),
                angle_of(v),
            ));
            let s = slide(Some(plat), v, plat_b, proximal_end(d, ld), 0.0);
            [
                rotation(None, p, 0.0),
                rotation(Some(p), d, -angle_of(v)),
                s,
            ]
        }
    };
    (rows, coords)
}

/// The three driving rows: the platform reference point `c = x_G − R(ϑ) c̄` at `(x, y)` and
/// the platform angle at `φ`, with the prescribed rates and accelerations.
fn driving(model: &Mechanism, plat: usize, m: &Motion) -> [Constraint; 3] {
    let c = Point::Body(plat, -model.platform.com);
    let target = |k: usize| Target {
        value: m.pos[k],
        rate: m.vel[k],
        accel: m.acc[k],
    };
    let on = |w| Function::Projection {
        axis: Axis::Ground(w),
        a: Point::Ground(Vector2::zeros()),
        b: c,
    };
    [
        Constraint {
            f: on(EX),
            target: target(0),
        },
        Constraint {
            f: on(EY),
            target: target(1),
        },
        Constraint {
            f: Function::Angle { a: None, b: plat },
            target: target(2),
        },
    ]
}

/// The constraint system of `model` following motion `m`, with guide `k` (in leg order)
/// following `guides[k]`.
///
/// Errors: [`Error::Invalid`] when `guides` does not hold one entry per guide.
pub(crate) fn build(
    model: &Mechanism,
    m: &Motion,
    guides: &[GuideMotion],
) -> Result<System, Error> {
    if guides.len() != model.n_guides() {
        return Err(Error::Invalid(format!(
            "Lagrange formulation: {} guide motions given for {} guides",
            guides.len(),
            model.n_guides()
        )));
    }
    let n = model.n_legs();
    let plat = 2 * n;
    let mut rows = Vec::with_capacity(6 * n + 3);
    let mut coords = Vec::with_capacity(n);
    let mut guide_rows = vec![None; n];
    let mut next_guide = guides.iter();
    for (i, leg) in model.legs.iter().enumerate() {
        let guide = leg.guide.as_ref().and_then(|_| next_guide.next().copied());
        if guide.is_some() {
            guide_rows[i] = Some(6 * i + 1);
        }
        let plat_b = Point::Body(plat, leg.attach - model.platform.com);
        let (r, c) = leg_rows(i, leg, plat, plat_b, guide);
        rows.extend(r);
        coords.push(c);
    }
    rows.extend(driving(model, plat, m));
    Ok(System {
        rows,
        coords,
        guide_rows,
        n,
    })
}

/// The platform joint `B = c + R(φ) B̄` of `leg` at pose `pos` (m).
pub(crate) fn platform_joint(leg: &Leg, pos: &Vector3<f64>) -> Vector2<f64> {
    Vector2::new(pos.x, pos.y) + super::constraints::rot(pos.z, leg.attach)
}

/// Each body's mass (kg) and moment of inertia about its centre of mass (kg·m²), in body
/// order.
pub(crate) fn masses(model: &Mechanism) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(2 * model.n_legs() + 1);
    for leg in &model.legs {
        out.push((leg.proximal.mass, leg.proximal.inertia));
        out.push((leg.distal.mass, leg.distal.inertia));
    }
    out.push((model.platform.mass, model.platform.inertia));
    out
}
