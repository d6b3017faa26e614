//! The bodies of a mechanism, which pairs of them can collide, their layers, and their analytic
//! shapes at a pose (from the joints that [`pkm_model::kinematics::position`] fills: `A_i`, `M_i`,
//! `B_i`).
//!
//! Bodies are numbered: proximal links `0..n`, distal links `n..2n`, the platform `2n`, then the
//! rails ([`Body::Rail`], one per leg with a prismatic joint on the ground, in leg order; see
//! [`Layout`]). A pair that shares a joint (proximal–distal of one leg at `M_i`,
//! distal–platform at `B_i`) is never counted: the two always overlap at the pin and are built
//! to. The rails' own exclusions are in [`Layout::counted`].

use super::geometry::Rounded;
use crate::kinds::body_segment;
use nalgebra::Vector3;
use pkm_model::chain;
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::kinematics::{self, Conditioning};
use pkm_model::mechanism::{LegKind, Mechanism};
use pkm_scenario::collision::{CollisionSpec, LinkShape};
use std::fmt;

/// One rigid body of the mechanism.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Body {
    /// Proximal link `A_i M_i` of leg `i` (0-based).
    Proximal(usize),
    /// Distal link `M_i B_i` of leg `i`.
    Distal(usize),
    /// The moving platform.
    Platform,
    /// The ground rail of leg `i`: a PRR's carriage rail, or the linear guide of a leg whose
    /// base joint rides on one ((P)RRR). Fixed to the ground, on layer 0 (the base's level) in
    /// the scenario's assignment; see [`rail_segment`] for its extent.
    Rail(usize),
}

impl Body {
    /// The body's index for a mechanism of `n` legs (proximal `i`, distal `n + i`, platform `2n`).
    /// A rail's is `2n + 1 + i`, an ordering key only: its position among the bodies of a
    /// mechanism whose legs do not all carry a rail is [`Layout::index`].
    pub fn index(self, n: usize) -> usize {
        match self {
            Body::Proximal(i) => i,
            Body::Distal(i) => n + i,
            Body::Platform => 2 * n,
            Body::Rail(i) => 2 * n + 1 + i,
        }
    }

    /// The moving body of index `k` for `n` legs (`k ≤ 2n`; rails are placed by [`Layout`]).
    pub fn from_index(k: usize, n: usize) -> Body {
        if k < n {
            Body::Proximal(k)
        } else if k < 2 * n {
            Body::Distal(k - n)
        } else {
            Body::Platform
        }
    }

    /// Every moving body of an `n`-leg mechanism, in index order (no rails: see [`Layout`]).
    pub fn all(n: usize) -> Vec<Body> {
        (0..=2 * n).map(|k| Body::from_index(k, n)).collect()
    }

    /// The joints of the body: `A_i` = `3i`, `M_i` = `3i+1`, `B_i` = `3i+2`.
    fn joints(self, n: usize) -> Vec<usize> {
        match self {
            Body::Proximal(i) => vec![3 * i, 3 * i + 1],
            Body::Distal(i) => vec![3 * i + 1, 3 * i + 2],
            Body::Platform => (0..n).map(|i| 3 * i + 2).collect(),
            // The rail carries the base joint `A_i` (a PRR's carriage and a guided leg's base).
            Body::Rail(i) => vec![3 * i],
        }
    }

    /// The body's layer in `spec`.
    pub fn layer(self, spec: &CollisionSpec) -> u32 {
        match self {
            Body::Proximal(i) => spec.proximal_layer(i),
            Body::Distal(i) => spec.distal_layer(i),
            Body::Platform => spec.platform_layer,
            Body::Rail(_) => 0,
        }
    }

    /// Short name without spaces, legs 1-based as in the paper: `proximal1`, `distal3`,
    /// `platform`.
    pub fn name(self) -> String {
        match self {
            Body::Proximal(i) => format!("proximal{}", i + 1),
            Body::Distal(i) => format!("distal{}", i + 1),
            Body::Platform => "platform".into(),
            Body::Rail(i) => format!("rail{}", i + 1),
        }
    }
}

impl fmt::Display for Body {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// Whether two bodies of an `n`-leg mechanism share a joint (such pairs are never counted).
pub fn shares_joint(a: Body, b: Body, n: usize) -> bool {
    let ja = a.joints(n);
    b.joints(n).iter().any(|j| ja.contains(j))
}

/// A pair of bodies that may collide (they share no joint), `a` before `b` in index order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Pair {
    /// First body.
    pub a: Body,
    /// Second body.
    pub b: Body,
}

impl Pair {
    /// The pair of bodies `x` and `y` in index order, or `None` when they are the same body or
    /// share a joint (such pairs are never counted), for an `n`-leg mechanism.
    pub fn new(x: Body, y: Body, n: usize) -> Option<Pair> {
        if x == y || shares_joint(x, y, n) {
            return None;
        }
        let (a, b) = if x.index(n) < y.index(n) {
            (x, y)
        } else {
            (y, x)
        };
        Some(Pair { a, b })
    }

    /// `a/b`, e.g. `distal1/distal2`.
    pub fn name(&self) -> String {
        format!("{}/{}", self.a.name(), self.b.name())
    }
}

impl fmt::Display for Pair {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} × {}", self.a, self.b)
    }
}

/// Largest number of pairs a pair mask ([`u128`]) holds.
pub const MAX_PAIRS: usize = 128;

/// Every pair of bodies of an `n`-leg mechanism that shares no joint, in index order (the order
/// of the bits of a pair mask).
///
/// Errors: more than [`MAX_PAIRS`] pairs (over 7 legs).
pub fn pairs(n: usize) -> Result<Vec<Pair>, Error> {
    let bodies = Body::all(n);
    let mut out = Vec::new();
    for (k, &a) in bodies.iter().enumerate() {
        for &b in &bodies[k + 1..] {
            if !shares_joint(a, b, n) {
                out.push(Pair { a, b });
            }
        }
    }
    if out.len() > MAX_PAIRS {
        return Err(Error::Invalid(format!(
            "collision: {n} legs give {} body pairs, more than the {MAX_PAIRS} supported",
            out.len()
        )));
    }
    Ok(out)
}

/// Bit mask of the pairs (in [`pairs`] order) whose two bodies sit on the same layer under
/// `layer_of` (body index → layer).
pub fn same_layer_mask(pairs: &[Pair], n: usize, layer_of: &dyn Fn(usize) -> u32) -> u128 {
    pairs.iter().enumerate().fold(0u128, |m, (k, p)| {
        if layer_of(p.a.index(n)) == layer_of(p.b.index(n)) {
            m | (1u128 << k)
        } else {
            m
        }
    })
}

/// Rapier/parry collision groups for body `k` of an `n`-leg mechanism (≤ 15 legs): a membership
/// bit per body, and a filter holding every body on the same layer that shares no joint with it.
/// Two colliders interact iff `(m1 & f2) != 0 && (m2 & f1) != 0`, so these groups encode both
/// rules (different layers never collide; jointed pairs are never counted) and a sensor's
/// intersection events need no further filtering. Returns `(memberships, filter)`.
///
/// Errors: more than 32 bodies.
pub fn collision_groups(spec: &CollisionSpec, n: usize, k: usize) -> Result<(u32, u32), Error> {
    if 2 * n + 1 > 32 {
        return Err(Error::Invalid(format!(
            "collision groups: {} bodies do not fit 32 group bits",
            2 * n + 1
        )));
    }
    let me = Body::from_index(k, n);
    let mut filter = 0u32;
    for j in 0..=2 * n {
        let other = Body::from_index(j, n);
        if j != k && !shares_joint(me, other, n) && other.layer(spec) == me.layer(spec) {
            filter |= 1 << j;
        }
    }
    Ok((1 << k, filter))
}

/// Whether every leg of `model` is an RRR leg: its joints then come from
/// [`pkm_model::kinematics::position`] (into [`Data::legs`]); any other mechanism's from
/// [`pkm_model::chain::leg_pose`] (into [`Data::chain`]), see [`position`].
pub fn all_rrr(model: &Mechanism) -> bool {
    model.legs.iter().all(|l| l.kind == LegKind::Rrr)
}

/// The mechanism's positions at platform pose `pos` for the collision layer: an all-RRR
/// mechanism by [`pkm_model::kinematics::position`], any other by every leg's
/// [`pkm_model::chain::leg_pose`] (its body frames into `data.chain[i].pose`).
///
/// Errors: [`Error::Unreachable`], or [`Error::Stroke`] for a slider outside its stroke (both
/// are poses the mechanism cannot take, see [`cannot_reach`]).
pub fn position(model: &Mechanism, data: &mut Data, pos: &Vector3<f64>) -> Result<(), Error> {
    if all_rrr(model) {
        kinematics::position(model, data, pos)?;
        // An RRR leg actuated at another joint than its base: its conditioning needs the
        // general path's poses too (see [`conditioning`]).
        if model.is_base_actuated_rrr() {
            return Ok(());
        }
    }
    data.check(model)?;
    for (i, leg) in model.legs.iter().enumerate() {
        data.chain[i].pose = chain::leg_pose(i, leg, pos)?;
    }
    Ok(())
}

/// Whether `e` says the pose cannot be taken (unreachable, or a slider past its stroke).
pub fn cannot_reach(e: &Error) -> bool {
    matches!(e, Error::Unreachable { .. } | Error::Stroke { .. })
}

/// Singularity measures at the pose last given to [`position`]:
/// [`pkm_model::kinematics::conditioning`] for base-actuated RRR legs, [`crate::kinds::conditioning`]
/// otherwise (every actuator's row).
///
/// Errors: a pose next to the one given that leaves the workspace (the central differences).
pub fn conditioning(
    model: &Mechanism,
    data: &Data,
    pos: &Vector3<f64>,
) -> Result<Conditioning, Error> {
    if model.is_base_actuated_rrr() {
        return Ok(kinematics::conditioning(model, data));
    }
    let poses: Vec<_> = data.chain.iter().map(|c| c.pose).collect();
    crate::kinds::conditioning(model, &poses, pos)
}

/// Analytic shape of every body at the pose last given to [`position`], in body index order:
/// each moving body a capsule or rounded rectangle over its span ([`crate::kinds::body_span`]), the platform
/// its rounded hull.
pub fn body_shapes(model: &Mechanism, spec: &CollisionSpec, data: &Data) -> Vec<Rounded> {
    let mut out = Vec::with_capacity(2 * model.n_legs() + 1);
    fill_body_shapes(model, spec, data, &mut out);
    out
}

/// [`body_shapes`] into a reused vector.
pub fn fill_body_shapes(
    model: &Mechanism,
    spec: &CollisionSpec,
    data: &Data,
    out: &mut Vec<Rounded>,
) {
    out.clear();
    let link = |a, b, width: f64| link_shape(spec, a, b, width);
    if !all_rrr(model) {
        let seg = |i: usize, k: usize| body_segment(&model.legs[i], &data.chain[i].pose, k);
        for i in 0..model.n_legs() {
            let (a, b) = seg(i, 0);
            out.push(link(a, b, spec.proximal_width));
        }
        for i in 0..model.n_legs() {
            let (a, b) = seg(i, 1);
            out.push(link(a, b, spec.distal_width));
        }
        let joints: Vec<_> = data.chain.iter().map(|c| c.pose.joint_b).collect();
        out.push(Rounded::polygon(&joints, spec.platform_margin));
        return;
    }
    for st in &data.legs {
        out.push(link(st.base, st.elbow, spec.proximal_width));
    }
    for st in &data.legs {
        out.push(link(st.elbow, st.joint_b, spec.distal_width));
    }
    let joints: Vec<_> = data.legs.iter().map(|st| st.joint_b).collect();
    out.push(Rounded::polygon(&joints, spec.platform_margin));
    debug_assert_eq!(out.len(), 2 * model.n_legs() + 1);
}

/// The ground segment of leg `leg`'s rail (m), `None` for a leg without one:
///
/// - a PRR's carriage rail, through the rail origin `A⁰` (its guide offset applied) along the
///   slider's direction over the carriage's whole travel: the stroke, extended by half the
///   carriage's length at each end;
/// - the linear guide of any other leg with a guide ((P)RRR), through `A_i⁰` along the guide's
///   direction over [`CollisionSpec::guide_travel`] (widened to hold the offset as written).
///
/// Its width is [`CollisionSpec::proximal_width`] (a rail as wide as the carriage or link base
/// it carries), its shape the links' ([`CollisionSpec::link_shape`]).
pub fn rail_segment(
    leg: &pkm_model::mechanism::Leg,
    spec: &CollisionSpec,
) -> Option<(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)> {
    let offset = leg.guide.as_ref().map_or(0.0, |g| g.offset);
    match (leg.kind, &leg.slider, &leg.guide) {
        (LegKind::Prr, Some(sl), _) => {
            let origin = crate::kinds::base_at(leg, offset);
            let half = 0.5 * leg.proximal.length;
            let d = sl.direction;
            Some((
                origin + d * (sl.stroke.0 - half),
                origin + d * (sl.stroke.1 + half),
            ))
        }
        (_, _, Some(g)) => {
            let [lo, hi] = spec.guide_travel;
            let u = g.direction;
            Some((leg.base + u * lo.min(offset), leg.base + u * hi.max(offset)))
        }
        _ => None,
    }
}

/// The bodies of one mechanism in index order: the moving ones ([`Body::all`]), then a
/// [`Body::Rail`] for every leg with a [`rail_segment`], in leg order.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Number of legs.
    pub n: usize,
    /// Every body, in index order.
    pub bodies: Vec<Body>,
    /// Whether each leg is a PRR (its link rides on the carriage: see [`Layout::counted`]).
    prr: Vec<bool>,
    /// Each rail's ground segment, in the order of the rails in `bodies`.
    pub rails: Vec<(nalgebra::Vector2<f64>, nalgebra::Vector2<f64>)>,
}

impl Layout {
    /// The layout of `model` under `spec` (rails from [`rail_segment`]).
    pub fn new(model: &Mechanism, spec: &CollisionSpec) -> Layout {
        let n = model.n_legs();
        let mut bodies = Body::all(n);
        let mut rails = Vec::new();
        for (i, leg) in model.legs.iter().enumerate() {
            if let Some(seg) = rail_segment(leg, spec) {
                bodies.push(Body::Rail(i));
                rails.push(seg);
            }
        }
        Layout {
            n,
            bodies,
            prr: model.legs.iter().map(|l| l.kind == LegKind::Prr).collect(),
            rails,
        }
    }

    /// Position of `body` in [`Layout::bodies`] (a body of another mechanism: past the end).
    pub fn index(&self, body: Body) -> usize {
        match body {
            Body::Rail(_) => self
                .bodies
                .iter()
                .position(|&b| b == body)
                .unwrap_or(self.bodies.len()),
            b => b.index(self.n),
        }
    }

    /// Whether the pair `a`, `b` is counted. Never counted: a body with itself, two bodies
    /// sharing a joint ([`shares_joint`]), and for the rails:
    ///
    /// - a rail and its own leg's first body (a PRR's carriage rides on it; a guided leg's
    ///   proximal link has its base joint on it): they touch by construction;
    /// - a PRR's rail and its own link (body 2), pinned to the carriage at `A_i` on the rail: it
    ///   overlaps the rail at that pin always; folding onto the rail is the leg singularity,
    ///   which the conditioning threshold catches;
    /// - two rails: both are fixed to the ground, built once as one frame (where they cross they
    ///   are mounted at different heights), so their overlap does not depend on the pose.
    ///
    /// A rail and any other leg's bodies, the platform, or a guided leg's distal link are
    /// counted.
    pub fn counted(&self, a: Body, b: Body) -> bool {
        if a == b || shares_joint(a, b, self.n) {
            return false;
        }
        match (a, b) {
            (Body::Rail(_), Body::Rail(_)) => false,
            (Body::Rail(i), Body::Distal(j)) | (Body::Distal(j), Body::Rail(i)) => {
                !(i == j && self.prr.get(i).copied().unwrap_or(false))
            }
            _ => true,
        }
    }

    /// Every counted pair ([`Layout::counted`]), in index order (the order of the bits of a
    /// pair mask); without rails the same as [`pairs`].
    ///
    /// Errors: more than [`MAX_PAIRS`] pairs.
    pub fn pairs(&self) -> Result<Vec<Pair>, Error> {
        let mut out = Vec::new();
        for (k, &a) in self.bodies.iter().enumerate() {
            for &b in &self.bodies[k + 1..] {
                if self.counted(a, b) {
                    out.push(Pair { a, b });
                }
            }
        }
        if out.len() > MAX_PAIRS {
            return Err(Error::Invalid(format!(
                "collision: {} bodies give {} body pairs, more than the {MAX_PAIRS} supported",
                self.bodies.len(),
                out.len()
            )));
        }
        Ok(out)
    }

    /// The rails' analytic shapes (the links' shape, [`CollisionSpec::proximal_width`] wide),
    /// appended to `out` in rail order.
    pub fn push_rail_shapes(&self, spec: &CollisionSpec, out: &mut Vec<Rounded>) {
        for &(a, b) in &self.rails {
            out.push(link_shape(spec, a, b, spec.proximal_width));
        }
    }
}

/// The analytic shape of a link (or rail) of width `width` (m) over the segment `a b`.
fn link_shape(
    spec: &CollisionSpec,
    a: nalgebra::Vector2<f64>,
    b: nalgebra::Vector2<f64>,
    width: f64,
) -> Rounded {
    match spec.link_shape {
        LinkShape::Capsule => Rounded::capsule(a, b, 0.5 * width),
        LinkShape::RoundedRectangle {
            corner_radius,
            end_margin,
        } => Rounded::rounded_rectangle(a, b, width, end_margin, corner_radius),
    }
}
