//! The sensor colliders of a rig: one massless, solver-disabled collider on every body, and
//! the pairs Rapier's narrow phase finds intersecting after each step.
//!
//! # The colliders
//! Every proximal link, distal link and the platform gets one collider, attached to its rigid
//! body, from [`crate::collision::engine::sensors`]: the parry shape of the scenario's
//! `[collision]` section (a capsule or rounded rectangle along the link, the platform's rounded
//! hull), at its pose in the body frame (link bodies have their origin at the proximal joint and
//! x along the link, see [`super::build`]), and collision groups that encode both rules of the
//! sweep: bodies on different layers never interact, pairs sharing a joint are never counted
//! ([`crate::collision::shapes::collision_groups`]). The colliders are *sensors* (the solver never
//! sees them) and massless, their zero mass placed at the body origin: the rig's mass properties
//! are given directly, and with that placement Rapier's sum leaves them bitwise unchanged, so
//! every measured value of the run is too (tested).
//!
//! # Timing
//! Rapier's `step` runs collision detection first, on the colliders where the previous step left
//! them, then solves and integrates. So the intersection pairs read after the step
//! `t_k → t_{k+1}` are those of the configuration at `t_k`, the one [`super::Step`] `k` records.

use super::build::Rig;
use crate::collision::engine;
use crate::collision::shapes::{Body, Pair};
use pkm_model::error::Error;
use pkm_model::mechanism::Mechanism;
use pkm_scenario::collision::CollisionSpec;
use rapier2d_f64::prelude::*;

/// The sensor colliders of a rig, with the body each belongs to.
pub(crate) struct Sensors {
    n: usize,
    colliders: Vec<(ColliderHandle, Body)>,
}

impl Sensors {
    /// Attaches a sensor collider to every body of `rig` (the shapes, poses and groups of
    /// [`engine::sensors`] for `spec`).
    ///
    /// Errors: more bodies than the 32 collision-group bits.
    pub(crate) fn attach(
        rig: &mut Rig,
        model: &Mechanism,
        spec: &CollisionSpec,
    ) -> Result<Sensors, Error> {
        let n = model.n_legs();
        let mut colliders = Vec::with_capacity(2 * n + 1);
        for sp in engine::sensors(model, spec)? {
            let parent = match sp.body {
                Body::Proximal(i) => rig.legs[i].proximal,
                Body::Distal(i) => rig.legs[i].distal,
                Body::Platform => rig.platform,
                // The ground rails carry no sensor ([`engine::sensors`] lists moving bodies).
                Body::Rail(_) => continue,
            };
            let groups = InteractionGroups::new(
                Group::from_bits_truncate(sp.memberships),
                Group::from_bits_truncate(sp.filter),
                InteractionTestMode::And,
            );
            // Massless, with its (zero) centre of mass at the body origin: Rapier sums the
            // colliders' mass properties with the rig's given ones, and a zero-mass term
            // anywhere else (`density(0.0)` puts it at the collider's origin) makes it
            // re-derive the centre of mass as (m c)/m and the inertia through two reciprocals,
            // which changes their last bits. A zero term at the origin is skipped, so the rig
            // is bitwise the same.
            let com = sp.local_pose.inverse_transform_point(Vector::ZERO);
            let c = ColliderBuilder::new(sp.shape.clone())
                .position(sp.local_pose)
                .sensor(true)
                .mass_properties(MassProperties::new(com, 0.0, 0.0))
                .collision_groups(groups)
                .active_events(ActiveEvents::COLLISION_EVENTS)
                .build();
            let h = rig
                .world
                .colliders
                .insert_with_parent(c, parent, &mut rig.world.bodies);
            colliders.push((h, sp.body));
        }
        Ok(Sensors { n, colliders })
    }

    /// The body a collider belongs to.
    fn body(&self, h: ColliderHandle) -> Option<Body> {
        self.colliders.iter().find(|c| c.0 == h).map(|c| c.1)
    }

    /// Appends `(k, pair)` for every pair the narrow phase found intersecting in the last step
    /// (the configuration at sample `k`), pairs in index order.
    pub(crate) fn read(&self, rig: &Rig, k: usize, out: &mut Vec<(usize, Pair)>) {
        let start = out.len();
        for (h1, h2, hit) in rig.world.narrow_phase.intersection_pairs() {
            if !hit {
                continue;
            }
            if let (Some(x), Some(y)) = (self.body(h1), self.body(h2)) {
                // Not `Pair::new`: a jointed pair reported here (a groups bug) must reach the
                // comparison and fail there, not vanish.
                let (a, b) = if x.index(self.n) <= y.index(self.n) {
                    (x, y)
                } else {
                    (y, x)
                };
                out.push((k, Pair { a, b }));
            }
        }
        out[start..].sort();
    }
}
