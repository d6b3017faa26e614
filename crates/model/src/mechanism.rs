//! The immutable model of a planar parallel manipulator with `n ≥ 2` RRR legs.
//!
//! Every leg `i` is a chain *base revolute A_i → proximal link (l1) → elbow revolute M_i → distal
//! link (l2) → platform revolute B_i*. The base revolute may sit on a linear guide (the paper's
//! (P)RRR leg, Fig. 3): then `A_i = A_i⁰ + δ_i u_i` with unit direction `u_i` and offset `δ_i`
//! held fixed during the motion (the paper's *off-line* case).
//!
//! The model follows Pinocchio's split: [`Mechanism`] is plain, validated, immutable data; every
//! algorithm that needs scratch space takes a separate workspace (see
//! [`crate::data::Data`]).

use crate::error::Error;
use nalgebra::Vector2;

/// `v` turned by +90° (`(−v_y, v_x)`): the direction of a point's velocity on a body turning
/// about the origin at unit rate.
#[inline(always)]
pub fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// The planar cross product `a_x b_y − a_y b_x` (the z component of `a × b`).
#[inline(always)]
pub fn cross(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Sign choosing one of the two working modes (eq. 5's `±`) of a leg.
///
/// With `ψ = atan2(b_i, a_i)` the direction from `A_i` to `B_i` and `α = acos(…)` the elbow angle
/// from eq. (3), the proximal angle is `θ_i = ψ + branch·α`: `+1` puts the elbow `M_i` on the
/// counter-clockwise (left) side of the line `A_i → B_i`, `−1` on the clockwise side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Branch {
    /// Elbow to the left of `A_i → B_i` (`θ = ψ + α`).
    Positive,
    /// Elbow to the right of `A_i → B_i` (`θ = ψ − α`).
    Negative,
}

impl Branch {
    /// `+1.0` or `−1.0`.
    pub fn sign(self) -> f64 {
        match self {
            Branch::Positive => 1.0,
            Branch::Negative => -1.0,
        }
    }

    /// Branch from an integer sign (`+1` / `−1`); any other value is `None`.
    pub fn from_sign(sign: i64) -> Option<Self> {
        match sign {
            1 => Some(Branch::Positive),
            -1 => Some(Branch::Negative),
            _ => None,
        }
    }
}

/// A rigid link between two revolute joints, with its mass properties.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// Distance between the link's two joints (m).
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass as a distance from the proximal joint along the link axis (m).
    pub com: f64,
    /// Moment of inertia about the centre of mass (kg·m²).
    pub inertia: f64,
}

impl Link {
    /// Moment of inertia about the proximal joint, `I_G + m c²` (kg·m²).
    pub fn inertia_about_proximal(&self) -> f64 {
        self.inertia + self.mass * self.com * self.com
    }
}

/// A linear guide carrying a leg's base revolute (the `P` of (P)RRR, eq. 10).
#[derive(Clone, Debug, PartialEq)]
pub struct Guide {
    /// Unit direction `u` of the guide in the base frame.
    pub direction: Vector2<f64>,
    /// Offset δ along `direction` (m), held fixed during a motion.
    pub offset: f64,
    /// Whether the guide has an actuator (it holds the offset; a fixed guide does no work).
    pub actuated: bool,
}

/// One RRR leg.
///
/// Built with [`Leg::new`] and its builder methods ([`Leg::branch`], [`Leg::actuated`],
/// [`Leg::guide`]); its values are checked when the leg joins a [`Mechanism`] (see
/// [`Mechanism::new`]).
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Leg {
    /// Base joint position `A_i⁰` in the base frame at zero guide offset (m).
    pub base: Vector2<f64>,
    /// Platform joint position `B̄_i` in the platform frame, relative to the platform's
    /// reference point `c` (m), eq. (2).
    pub attach: Vector2<f64>,
    /// Proximal link `A_i M_i` (length `l1`).
    pub proximal: Link,
    /// Distal link `M_i B_i` (length `l2`).
    pub distal: Link,
    /// Working mode of the leg (eq. 5's sign).
    pub branch: Branch,
    /// Whether the base revolute is actuated.
    pub actuated: bool,
    /// Optional linear guide under the base revolute.
    pub guide: Option<Guide>,
}

impl Leg {
    /// An actuated leg without a guide, in the [`Branch::Positive`] working mode: base joint
    /// `A_i⁰` and platform joint `B̄_i` (m, as documented on the fields), proximal and distal
    /// links.
    #[must_use]
    pub fn new(base: Vector2<f64>, attach: Vector2<f64>, proximal: Link, distal: Link) -> Self {
        Leg {
            base,
            attach,
            proximal,
            distal,
            branch: Branch::Positive,
            actuated: true,
            guide: None,
        }
    }

    /// The leg in working mode `branch` (eq. 5's sign).
    #[must_use]
    pub fn branch(mut self, branch: Branch) -> Self {
        self.branch = branch;
        self
    }

    /// The leg with its base revolute actuated (`true`) or passive (`false`).
    #[must_use]
    pub fn actuated(mut self, actuated: bool) -> Self {
        self.actuated = actuated;
        self
    }

    /// The leg with its base revolute on `guide` (`None`: on the ground).
    #[must_use]
    pub fn guide(mut self, guide: Option<Guide>) -> Self {
        self.guide = guide;
        self
    }

    /// Base joint position `A_i = A_i⁰ + δ_i u_i` (eq. 10) for the guide's current offset.
    pub fn base_point(&self) -> Vector2<f64> {
        match &self.guide {
            Some(g) => self.base + g.direction * g.offset,
            None => self.base,
        }
    }
}

/// The moving platform (end-effector).
#[derive(Clone, Debug, PartialEq)]
pub struct Platform {
    /// Mass (kg).
    pub mass: f64,
    /// Moment of inertia about the centre of mass (kg·m²).
    pub inertia: f64,
    /// Centre of mass in the platform frame, relative to the reference point `c` (m).
    pub com: Vector2<f64>,
}

/// A validated planar parallel manipulator: legs, platform and gravity.
///
/// Built only by [`Mechanism::new`] (or derived from one, e.g. by
/// [`Mechanism::with_guide_offsets`]), which checks it; the fields stay readable.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct Mechanism {
    /// Human-readable name (the scenario's `name`).
    pub name: String,
    /// The legs, in order; actuator `i` is leg `i`'s base revolute.
    pub legs: Vec<Leg>,
    /// The moving platform.
    pub platform: Platform,
    /// Gravity acceleration in the plane (m/s²); zero for a machine working in a horizontal plane.
    pub gravity: Vector2<f64>,
}

fn check_positive(field: String, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::model(
            field,
            format!("must be a positive finite number, got {value}"),
        ))
    }
}

fn check_finite(field: String, value: f64) -> Result<(), Error> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::model(field, format!("must be finite, got {value}")))
    }
}

fn check_link(prefix: &str, link: &Link) -> Result<(), Error> {
    check_positive(format!("{prefix}.length"), link.length)?;
    check_positive(format!("{prefix}.mass"), link.mass)?;
    check_positive(format!("{prefix}.inertia"), link.inertia)?;
    check_finite(format!("{prefix}.com"), link.com)
}

impl Mechanism {
    /// Builds a mechanism after checking it: at least two legs, positive lengths, masses and
    /// inertias, finite geometry, unit guide directions, and at least three actuated base
    /// revolutes (a planar platform has three degrees of freedom).
    pub fn new(
        name: impl Into<String>,
        legs: Vec<Leg>,
        platform: Platform,
        gravity: Vector2<f64>,
    ) -> Result<Self, Error> {
        let m = Mechanism {
            name: name.into(),
            legs,
            platform,
            gravity,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks the invariants documented on [`Mechanism::new`].
    pub fn validate(&self) -> Result<(), Error> {
        if self.legs.len() < 2 {
            return Err(Error::model(
                "legs",
                format!("need at least 2 legs, got {}", self.legs.len()),
            ));
        }
        for (i, leg) in self.legs.iter().enumerate() {
            let p = format!("legs[{i}]");
            for (name, v) in [("base", leg.base), ("attach", leg.attach)] {
                if !(v.x.is_finite() && v.y.is_finite()) {
                    return Err(Error::model(format!("{p}.{name}"), "must be finite"));
                }
            }
            check_link(&format!("{p}.proximal"), &leg.proximal)?;
            check_link(&format!("{p}.distal"), &leg.distal)?;
            if let Some(g) = &leg.guide {
                let n = g.direction.norm();
                if !n.is_finite() || (n - 1.0).abs() > 1e-9 {
                    return Err(Error::model(
                        format!("{p}.guide.direction"),
                        format!("must be a unit vector, has length {n}"),
                    ));
                }
                check_finite(format!("{p}.guide.offset"), g.offset)?;
            }
        }
        let actuated = self.legs.iter().filter(|l| l.actuated).count();
        if actuated < 3 {
            return Err(Error::model(
                "legs[].actuated",
                format!("a planar platform needs at least 3 actuated base joints, got {actuated}"),
            ));
        }
        check_positive("platform.mass".into(), self.platform.mass)?;
        check_positive("platform.inertia".into(), self.platform.inertia)?;
        if !(self.platform.com.x.is_finite() && self.platform.com.y.is_finite()) {
            return Err(Error::model("platform.com", "must be finite"));
        }
        if !(self.gravity.x.is_finite() && self.gravity.y.is_finite()) {
            return Err(Error::model("gravity", "must be finite"));
        }
        Ok(())
    }

    /// Number of legs `n`.
    pub fn n_legs(&self) -> usize {
        self.legs.len()
    }

    /// Indices of the legs whose base revolute is actuated.
    pub fn actuated_legs(&self) -> impl Iterator<Item = usize> + '_ {
        self.legs
            .iter()
            .enumerate()
            .filter(|(_, l)| l.actuated)
            .map(|(i, _)| i)
    }

    /// Indices of the legs that sit on a linear guide.
    pub fn guided_legs(&self) -> impl Iterator<Item = usize> + '_ {
        self.legs
            .iter()
            .enumerate()
            .filter(|(_, l)| l.guide.is_some())
            .map(|(i, _)| i)
    }

    /// Number of linear guides.
    pub fn n_guides(&self) -> usize {
        self.guided_legs().count()
    }

    /// A copy with the guide offsets set to `offsets` (one per guide, in leg order).
    pub fn with_guide_offsets(&self, offsets: &[f64]) -> Result<Self, Error> {
        if offsets.len() != self.n_guides() {
            return Err(Error::model(
                "guide offsets",
                format!(
                    "{} offsets given for {} guides",
                    offsets.len(),
                    self.n_guides()
                ),
            ));
        }
        let mut m = self.clone();
        let guides = m.legs.iter_mut().filter_map(|l| l.guide.as_mut());
        for (k, (g, &d)) in guides.zip(offsets).enumerate() {
            check_finite(format!("guide offsets[{k}]"), d)?;
            g.offset = d;
        }
        Ok(m)
    }

    /// The guide offsets δ (one per guide, in leg order).
    pub fn guide_offsets(&self) -> Vec<f64> {
        self.legs
            .iter()
            .filter_map(|l| l.guide.as_ref().map(|g| g.offset))
            .collect()
    }

    /// A length scale of the mechanism used to make singularity measures dimensionless: the
    /// largest distance of a platform joint from the platform reference point, or the mean link
    /// length when the platform joints coincide.
    pub fn length_scale(&self) -> f64 {
        let r = self
            .legs
            .iter()
            .map(|l| l.attach.norm())
            .fold(0.0_f64, f64::max);
        if r > 1e-9 {
            r
        } else {
            self.legs
                .iter()
                .map(|l| 0.5 * (l.proximal.length + l.distal.length))
                .sum::<f64>()
                / self.legs.len() as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link() -> Link {
        Link {
            length: 0.4,
            mass: 1.0,
            com: 0.2,
            inertia: 0.01,
        }
    }

    fn build(legs: Vec<Leg>) -> Result<Mechanism, Error> {
        let platform = Platform {
            mass: 1.0,
            inertia: 0.01,
            com: Vector2::zeros(),
        };
        Mechanism::new("test", legs, platform, Vector2::zeros())
    }

    fn field(e: Error) -> String {
        match e {
            Error::Model { field, .. } => field,
            other => panic!("not a model error: {other}"),
        }
    }

    /// A leg built by `Leg::new` is actuated, unguided and in the positive mode; its builder
    /// values are checked when it joins a mechanism, each refusal naming the leg's field.
    #[test]
    fn built_legs_are_checked_by_the_mechanism() {
        let leg = |x: f64| {
            Leg::new(
                Vector2::new(x, -0.3),
                Vector2::new(0.1, 0.0),
                link(),
                link(),
            )
        };
        let legs = vec![leg(-0.3), leg(0.3), leg(0.0)];
        assert!(legs
            .iter()
            .all(|l| l.actuated && l.guide.is_none() && l.branch == Branch::Positive));
        let m = build(legs.clone()).expect("a valid 3RRR");
        assert_eq!(m.actuated_legs().count(), 3);

        let mut passive = legs.clone();
        passive[2] = passive[2].clone().actuated(false);
        assert_eq!(field(build(passive).unwrap_err()), "legs[].actuated");

        let mut guided = legs.clone();
        guided[1] = guided[1].clone().guide(Some(Guide {
            direction: Vector2::new(2.0, 0.0),
            offset: 0.0,
            actuated: false,
        }));
        assert_eq!(field(build(guided).unwrap_err()), "legs[1].guide.direction");

        let mut heavy = legs;
        let mut bad = link();
        bad.mass = f64::NAN;
        heavy[0] = Leg::new(heavy[0].base, heavy[0].attach, bad, link()).branch(Branch::Negative);
        assert_eq!(field(build(heavy).unwrap_err()), "legs[0].proximal.mass");
    }
}
