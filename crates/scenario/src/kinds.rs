//! A leg's joint kind (`joints = "PRR"`), its actuated joint, its prismatic joint
//! (`[legs.slider]`) and the motion of a guide (`[legs.guide] motion = …`), and the check of
//! the path's poses for legs of the general path (strokes, reachability, leg singularities).
//!
//! Fields of a `[[legs]]` entry read here (SI units):
//! - `joints`: the joint string from the base to the platform, `"RRR"` (default), `"PRR"`,
//!   `"RPR"` or `"RRP"` ([`LegKind`]); the leg's `proximal` and `distal` bodies are what
//!   [`LegKind`]'s table says (PRR: carriage and link; RPR: cylinder and rod; RRP: link and
//!   block).
//! - `actuated_joint`: which joint carries the leg's actuator, counted from 1 at the base
//!   (default 1, the base joint); only on an actuated leg.
//! - `actuated_joints = [1, 2]`: instead of `actuated_joint`, a leg with an actuator on each
//!   listed joint (1-based, each once); the further actuators' efforts follow the legs' (see
//!   [`Mechanism::actuators`]).
//! - `[legs.slider]`: `direction = [x, y]` (PRR: in the base frame; RRP: in the platform
//!   frame; refused for RPR, whose slide runs along the leg; a non-unit direction is
//!   normalised, a zero or non-finite one refused) and `stroke = [min, max]` (m, min < max;
//!   PRR/RRP: the slider coordinate `s`, RPR: the leg's length `ρ`). Required exactly when
//!   the kind has a P.
//! - `[legs.guide] motion`: `"fixed"` (default: held at `offset`), `"profile"` (δ(t) through
//!   `offsets` (m) at `knots`, fractions of the motion's duration from 0 to 1; `offset` is not
//!   given, the profile starts at `offsets[0]`) or `"optimal"` (δ(t) of least energy through
//!   `knots`, chosen by the harness inside `range`).
//! - `[legs.guide] range = [lo, hi]` (m, lo < hi, finite): the offsets an `"optimal"` guide's
//!   δ(t) may take (its stroke for the optimiser); required for `"optimal"`, refused for the
//!   other motions. `offset` (required too) is where the guide sits before the resolution (the
//!   load-time pose checks hold it there) and must lie inside `range`; the resolved δ(t)
//!   starts where the least energy puts it. The resolution
//!   (`pkm_agreement::online::resolve_scenario`) runs at the trajectory's `phi_deg` and turns
//!   the guide into a profile before any energy is computed; `sweep.delta` is refused, as for
//!   every moving guide.

use crate::{check_value, check_values, field_err, FieldError};
use nalgebra::{Vector2, Vector3};
use pkm_model::chain::{self, GuideProfile};
use pkm_model::error::Error;
use pkm_model::mechanism::{LegKind, Mechanism, Slider};
use pkm_model::trajectory::TrajectorySpec;
use serde::Deserialize;

/// `[legs.slider]` as written.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileSlider {
    #[serde(default)]
    direction: Option<[f64; 2]>,
    stroke: [f64; 2],
}

/// The motion of one guide during the trajectory, as the scenario asks for it.
#[derive(Clone, Debug, PartialEq)]
pub enum GuideMotionSpec {
    /// Held at the guide's offset (the paper's off-line case).
    Fixed,
    /// δ(t) through `offsets` (m) at `knots` (fractions of the motion's duration, 0 to 1): a
    /// [`GuideProfile`].
    Profile {
        /// Knot positions, strictly increasing from 0 to 1.
        knots: Vec<f64>,
        /// Offsets at the knots (m).
        offsets: Vec<f64>,
    },
    /// δ(t) of least energy through `knots`, chosen by the harness inside `range` (the
    /// on-line use of the kinematic redundancy); the guide's offset is where it sits before
    /// the resolution.
    Optimal {
        /// Knot positions, strictly increasing from 0 to 1.
        knots: Vec<f64>,
        /// The offsets δ(t) may take, `(lo, hi)` (m), lo < hi.
        range: (f64, f64),
    },
}

impl GuideMotionSpec {
    /// The spec's name as written (`"fixed"`, `"profile"`, `"optimal"`).
    pub fn name(&self) -> &'static str {
        match self {
            GuideMotionSpec::Fixed => "fixed",
            GuideMotionSpec::Profile { .. } => "profile",
            GuideMotionSpec::Optimal { .. } => "optimal",
        }
    }
}

/// The accepted joint strings, for messages.
fn accepted() -> String {
    LegKind::ALL.map(|k| format!("\"{}\"", k.name())).join(", ")
}

/// `joints = "…"` of leg `p` (default RRR).
pub(crate) fn parse_kind(p: &str, joints: Option<&str>) -> Result<LegKind, FieldError> {
    let Some(s) = joints else {
        return Ok(LegKind::Rrr);
    };
    LegKind::parse(s).ok_or_else(|| {
        field_err(
            format!("{p}.joints"),
            format!(
                "unknown joint kind `{}`: use one of {} (joints from the base to the platform)",
                crate::tables::excerpt(s),
                accepted()
            ),
        )
    })
}

/// `actuated_joint` (1-based) of leg `p` into the model's 0-based index.
pub(crate) fn parse_actuated_joint(
    p: &str,
    actuated: bool,
    joint: Option<i64>,
) -> Result<usize, FieldError> {
    match joint {
        None => Ok(0),
        Some(_) if !actuated => Err(field_err(
            format!("{p}.actuated_joint"),
            "names the actuated joint of an actuated leg: this leg has actuated = false",
        )),
        Some(j @ 1..=3) => Ok((j - 1) as usize),
        Some(j) => Err(field_err(
            format!("{p}.actuated_joint"),
            format!("must be 1, 2 or 3 (joints counted from the base), got {j}"),
        )),
    }
}

/// The actuated joints of leg `p` (0-based, ascending): `actuated_joints = [1, 2]` (1-based,
/// each joint once) or `actuated_joint = 2` (one joint; default the base joint), never both.
pub(crate) fn parse_actuated_joints(
    p: &str,
    actuated: bool,
    joint: Option<i64>,
    joints: Option<&[i64]>,
) -> Result<Vec<usize>, FieldError> {
    let Some(list) = joints else {
        return parse_actuated_joint(p, actuated, joint).map(|j| vec![j]);
    };
    let field = format!("{p}.actuated_joints");
    if joint.is_some() {
        return Err(field_err(
            field,
            "give either actuated_joint (one joint) or actuated_joints (a list), not both",
        ));
    }
    if !actuated {
        return Err(field_err(
            field,
            "names the actuated joints of an actuated leg: this leg has actuated = false",
        ));
    }
    if list.is_empty() {
        return Err(field_err(
            field,
            "lists no joint: name at least one (1, 2 or 3), or set actuated = false",
        ));
    }
    let mut out = Vec::with_capacity(list.len());
    for &j in list {
        if !(1..=3).contains(&j) {
            return Err(field_err(
                field,
                format!("each entry must be 1, 2 or 3 (joints counted from the base), got {j}"),
            ));
        }
        let j0 = (j - 1) as usize;
        if out.contains(&j0) {
            return Err(field_err(
                field,
                format!("joint {j} is listed twice: each joint carries at most one actuator"),
            ));
        }
        out.push(j0);
    }
    out.sort_unstable();
    Ok(out)
}

/// `[legs.slider]` of leg `p` of kind `kind`: the direction normalised, the stroke ordered.
/// Whether a slider is required is the mechanism's check (it names `legs[i].slider`).
pub(crate) fn parse_slider(
    p: &str,
    kind: LegKind,
    s: Option<&FileSlider>,
) -> Result<Option<Slider>, FieldError> {
    let Some(s) = s else {
        return Ok(None);
    };
    if kind.prismatic_joint().is_none() {
        return Err(field_err(
            format!("{p}.slider"),
            format!(
                "an {} leg has no prismatic joint: remove [legs.slider] or set joints",
                kind.name()
            ),
        ));
    }
    check_values(&format!("{p}.slider.stroke"), &s.stroke)?;
    let [lo, hi] = s.stroke;
    if lo >= hi {
        return Err(field_err(
            format!("{p}.slider.stroke"),
            format!("must be [min, max] with min < max (m), got [{lo}, {hi}]"),
        ));
    }
    let direction = match (kind, s.direction) {
        (LegKind::Rpr, None) => Vector2::zeros(),
        (LegKind::Rpr, Some(_)) => {
            return Err(field_err(
                format!("{p}.slider.direction"),
                "an RPR leg slides along its own axis A → B: remove direction",
            ))
        }
        (_, None) => {
            return Err(field_err(
                format!("{p}.slider.direction"),
                format!(
                    "missing: a {} leg's slide needs its direction [x, y]",
                    kind.name()
                ),
            ))
        }
        (_, Some(d)) => {
            check_values(&format!("{p}.slider.direction"), &d)?;
            let v = Vector2::from(d);
            let n = v.norm();
            if !(n.is_finite() && n > 1e-12) {
                return Err(field_err(
                    format!("{p}.slider.direction"),
                    format!("has zero (or non-finite) length: {d:?}"),
                ));
            }
            v / n
        }
    };
    Ok(Some(Slider {
        direction,
        stroke: (lo, hi),
    }))
}

/// The guide's motion fields as written.
pub(crate) struct FileGuideMotion<'a> {
    pub motion: Option<&'a str>,
    pub offset: Option<f64>,
    pub knots: Option<&'a [f64]>,
    pub offsets: Option<&'a [f64]>,
    pub range: Option<[f64; 2]>,
}

/// The guide's motion of leg `p` and the offset the mechanism holds it at (the start of a
/// profile).
pub(crate) fn parse_guide_motion(
    p: &str,
    g: &FileGuideMotion,
) -> Result<(GuideMotionSpec, f64), FieldError> {
    let f = |name: &str| format!("{p}.guide.{name}");
    let need_offset = || {
        g.offset
            .ok_or_else(|| field_err(f("offset"), "missing: the guide's offset δ (m)"))
    };
    let no = |name: &str, present: bool, why: &str| {
        if present {
            Err(field_err(f(name), format!("not used {why}: remove it")))
        } else {
            Ok(())
        }
    };
    match g.motion.unwrap_or("fixed") {
        "fixed" => {
            no("knots", g.knots.is_some(), "by a fixed guide")?;
            no("offsets", g.offsets.is_some(), "by a fixed guide")?;
            no(
                "range",
                g.range.is_some(),
                "by a fixed guide (only an optimal one is given a range)",
            )?;
            Ok((GuideMotionSpec::Fixed, need_offset()?))
        }
        "profile" => {
            no(
                "offset",
                g.offset.is_some(),
                "by a profile (it starts at offsets[0])",
            )?;
            no(
                "range",
                g.range.is_some(),
                "by a profile (only an optimal guide is given a range)",
            )?;
            let knots = g
                .knots
                .ok_or_else(|| field_err(f("knots"), "missing: a profile needs its knots"))?;
            let offsets = g
                .offsets
                .ok_or_else(|| field_err(f("offsets"), "missing: one offset (m) per knot"))?;
            check_values(&f("knots"), knots)?;
            check_values(&f("offsets"), offsets)?;
            check_profile(&f("knots"), knots, offsets)?;
            let spec = GuideMotionSpec::Profile {
                knots: knots.to_vec(),
                offsets: offsets.to_vec(),
            };
            Ok((spec, offsets[0]))
        }
        "optimal" => {
            no(
                "offsets",
                g.offsets.is_some(),
                "by an optimal motion (it is chosen)",
            )?;
            let knots = g.knots.ok_or_else(|| {
                field_err(f("knots"), "missing: the optimal profile's knots (0 to 1)")
            })?;
            check_values(&f("knots"), knots)?;
            check_profile(&f("knots"), knots, &vec![0.0; knots.len()])?;
            let offset = need_offset()?;
            let range = parse_range(&f("range"), g.range, offset)?;
            let spec = GuideMotionSpec::Optimal {
                knots: knots.to_vec(),
                range,
            };
            Ok((spec, offset))
        }
        other => Err(field_err(
            f("motion"),
            format!(
                "unknown guide motion `{}`: use \"fixed\", \"profile\" or \"optimal\"",
                crate::tables::excerpt(other)
            ),
        )),
    }
}

/// `range = [lo, hi]` of an optimal guide (`field` names it): given, finite, lo < hi, and
/// holding the guide's `offset` (m).
fn parse_range(
    field: &str,
    range: Option<[f64; 2]>,
    offset: f64,
) -> Result<(f64, f64), FieldError> {
    let [lo, hi] = range.ok_or_else(|| {
        field_err(
            field,
            "missing: an optimal guide needs the offsets [lo, hi] (m) its δ(t) may take",
        )
    })?;
    check_values(field, &[lo, hi])?;
    if !(lo < hi) {
        return Err(field_err(
            field,
            format!("must be [lo, hi] with lo < hi (m), got [{lo}, {hi}]"),
        ));
    }
    if !(lo..=hi).contains(&offset) {
        return Err(field_err(
            field,
            format!(
                "[{lo}, {hi}] m does not hold the guide's offset = {offset} m (where it sits \
                 before the resolution)"
            ),
        ));
    }
    Ok((lo, hi))
}

/// The knots and offsets make a [`GuideProfile`] (over a unit duration: the knots are
/// fractions of it).
fn check_profile(field: &str, knots: &[f64], offsets: &[f64]) -> Result<(), FieldError> {
    GuideProfile::new(knots.to_vec(), offsets.to_vec(), 1.0)
        .map(|_| ())
        .map_err(|e| field_err(field, e.to_string()))
}

/// Whether `mechanism` with `guides` needs the general path: a leg that is not a
/// base-actuated RRR leg, or a guide that moves.
pub fn needs_general_path(mechanism: &Mechanism, guides: &[GuideMotionSpec]) -> bool {
    !mechanism.is_base_actuated_rrr() || guides.iter().any(|g| *g != GuideMotionSpec::Fixed)
}

/// The platform poses a load-time check visits: a raster's four corners, a segment path's
/// waypoints, at orientation `phi` (rad).
fn corner_poses(traj: &TrajectorySpec, phi: f64) -> Vec<Vector3<f64>> {
    match traj.with_phi(phi) {
        TrajectorySpec::Raster { raster, .. } => {
            let h = 0.5 * raster.side;
            [(-h, -h), (h, -h), (h, h), (-h, h)]
                .iter()
                .map(|&(dx, dy)| Vector3::new(raster.centre.x + dx, raster.centre.y + dy, phi))
                .collect()
        }
        TrajectorySpec::Segments { poses, .. } => poses,
    }
}

/// One pose of one leg of `mechanism` (guides at `offsets`, one per guide in leg order): the
/// leg reaches it, its slider stays in its stroke, and its leg-singularity measure is at least
/// `min_measure`; its pose. The error is (field, reason) naming the leg.
pub fn check_leg_pose(
    mechanism: &Mechanism,
    leg_index: usize,
    offsets: &[f64],
    pos: &Vector3<f64>,
    min_measure: f64,
) -> Result<chain::LegPose, FieldError> {
    let leg = &mechanism.legs[leg_index];
    let p = format!("legs[{leg_index}]");
    let guide_k = mechanism.legs[..leg_index]
        .iter()
        .filter(|l| l.guide.is_some())
        .count();
    let base = match (&leg.guide, offsets.get(guide_k)) {
        (Some(g), Some(&d)) => leg.base + g.direction * d,
        _ => leg.base_point(),
    };
    let at = format!(
        "at the pose (x = {:.4} m, y = {:.4} m, φ = {:.2}°)",
        pos.x,
        pos.y,
        pos.z.to_degrees()
    );
    let lp = chain::leg_pose_from(leg_index, leg, base, pos).map_err(|e| match e {
        Error::Stroke { .. } => field_err(format!("{p}.slider.stroke"), format!("{e} {at}")),
        other => field_err(p.clone(), format!("{other} {at}")),
    })?;
    if !(lp.measure >= min_measure) {
        return Err(field_err(
            p,
            format!(
                "the {} leg is singular {at}: leg measure {:.4} below collision.min_leg_measure = {min_measure}",
                leg.kind.name(),
                lp.measure
            ),
        ));
    }
    Ok(lp)
}

/// Every leg at the trajectory's corner poses, for every orientation of the sweep and every
/// held guide offset of it (a moving guide at each of its knots' offsets).
pub(crate) fn check_corner_poses(
    mechanism: &Mechanism,
    guides: &[GuideMotionSpec],
    traj: &TrajectorySpec,
    sweep: &pkm_model::sweep::SweepSpec,
    min_measure: f64,
) -> Result<(), FieldError> {
    let held = mechanism.guide_offsets();
    let deltas: Vec<Option<f64>> = if sweep.delta.is_empty() {
        vec![None]
    } else {
        sweep.delta.iter().copied().map(Some).collect()
    };
    // The offsets each guide takes: its profile's knots, or the sweep's δ (or as written).
    let mut sets: Vec<Vec<f64>> = Vec::new();
    for d in &deltas {
        let base: Vec<f64> = held.iter().map(|&h| d.unwrap_or(h)).collect();
        sets.push(base.clone());
        for (k, g) in guides.iter().enumerate() {
            if let GuideMotionSpec::Profile { offsets, .. } = g {
                for &o in offsets {
                    let mut s = base.clone();
                    s[k] = o;
                    sets.push(s);
                }
            }
        }
    }
    for &phi in &sweep.phi {
        for pos in corner_poses(traj, phi) {
            for offsets in &sets {
                for i in 0..mechanism.n_legs() {
                    check_leg_pose(mechanism, i, offsets, &pos, min_measure)?;
                }
            }
        }
    }
    Ok(())
}

/// The guides' δ(t) over a motion of `duration` seconds, one per guide in leg order; a fixed
/// guide is held at `delta` (or its written offset). Errors: a guide whose motion is
/// `"optimal"` and not yet resolved (its δ(t) is chosen by the harness's optimiser,
/// `pkm_agreement::online::resolve_scenario`, not given).
pub fn guide_profiles(
    mechanism: &Mechanism,
    guides: &[GuideMotionSpec],
    duration: f64,
    delta: Option<f64>,
) -> Result<Vec<GuideProfile>, Error> {
    mechanism
        .guide_offsets()
        .iter()
        .zip(guides)
        .enumerate()
        .map(|(k, (&held, g))| match g {
            GuideMotionSpec::Fixed => Ok(GuideProfile::constant(delta.unwrap_or(held), duration)),
            GuideMotionSpec::Profile { knots, offsets } => {
                GuideProfile::new(knots.clone(), offsets.clone(), duration)
            }
            GuideMotionSpec::Optimal { .. } => Err(Error::Invalid(format!(
                "guide {k}: motion = \"optimal\": its δ(t) is chosen by the least-energy \
                 optimiser, not given"
            ))),
        })
        .collect()
}

/// Finiteness and magnitude of a leg's new numbers.
pub(crate) fn check_slider_numbers(p: &str, s: &FileSlider) -> Result<(), FieldError> {
    if let Some(d) = &s.direction {
        check_values(&format!("{p}.slider.direction"), d)?;
    }
    check_values(&format!("{p}.slider.stroke"), &s.stroke)?;
    Ok(())
}

/// Finiteness of an optional offset.
pub(crate) fn check_offset(p: &str, offset: Option<f64>) -> Result<(), FieldError> {
    match offset {
        Some(v) => check_value(&format!("{p}.guide.offset"), v),
        None => Ok(()),
    }
}
