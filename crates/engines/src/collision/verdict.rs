//! A graded collision verdict over a list of platform poses, for a caller that needs one number
//! (the calibration's feasibility penalty): is the mechanism collision-free under *some* layer
//! assignment of at most `max_layers` levels, and if not, by how much?
//!
//! The paper says the links "can be built at different levels of altitude", so two bodies that
//! overlap in the plane only collide when they are built on one level. The verdict therefore
//! does not use the scenario's own layers: it collects every pair that touches or overlaps in the
//! plane at any of the poses (the conflict graph), and asks [`layers::fewest_layers`] for the
//! fewest levels separating all of them — one assignment for every pose given, as a machine is
//! built once. Unreachable poses are skipped (and counted): the bodies do not exist there.
//!
//! **Violation.** Zero when the fewest layers fit in `max_layers`. Otherwise the least total
//! penetration depth the best assignment of at most `max_layers` levels leaves on one level:
//! `min over assignments Σ depth(p)` over the conflicting pairs `p` sharing a level, where
//! `depth(p)` is the pair's largest penetration depth over the poses ([`Rounded::penetration`]:
//! the shortest translation separating the two shapes, which keeps growing once the links'
//! centre lines cross). It falls continuously to zero as the offending pairs are pulled apart,
//! so a minimiser sees a slope back to feasibility; it is zero on the boundary where the pairs
//! that cannot be separated only touch.

use super::geometry::Rounded;
use super::layers;
use super::shapes::{self, Pair};
use super::sweep::MAX_ASSIGNMENTS;
use nalgebra::{Vector2, Vector3};
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::mechanism::Mechanism;
use pkm_scenario::collision::CollisionSpec;

/// Planar overlaps of one mechanism's bodies (any layers) accumulated over poses, possibly of
/// several mechanisms with the same number of legs (e.g. one machine at several guide offsets).
#[derive(Clone, Debug, PartialEq)]
pub struct Overlaps {
    /// Number of legs.
    pub n_legs: usize,
    /// Counted pairs, in mask-bit order ([`shapes::pairs`]).
    pub pairs: Vec<Pair>,
    /// Pairs (bits over `pairs`) touching or overlapping at some reachable pose.
    pub mask: u128,
    /// Largest penetration depth ([`Rounded::penetration`]) of each pair over the reachable
    /// poses (m; 0 when it only touches or never meets).
    pub depth: Vec<f64>,
    /// Poses given.
    pub poses: usize,
    /// Poses skipped because some leg cannot reach them.
    pub unreachable: usize,
}

/// The verdict: fewest layers needed and the graded violation against `max_layers`.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerVerdict {
    /// Fewest layers separating every conflicting pair.
    pub layers_needed: usize,
    /// An assignment (layer per body, index order) with `layers_needed` layers.
    pub assignment: Vec<u32>,
    /// The largest number of layers allowed.
    pub max_layers: usize,
    /// The pairs overlapping in the plane at some pose, in pair order.
    pub conflicts: Vec<Pair>,
    /// 0 when `layers_needed ≤ max_layers`; otherwise the least total penetration depth (m)
    /// left on one layer by an assignment of at most `max_layers` layers (see the module notes).
    pub violation: f64,
    /// Poses evaluated.
    pub poses: usize,
    /// Poses skipped as unreachable.
    pub unreachable: usize,
}

impl LayerVerdict {
    /// Whether some assignment of at most `max_layers` layers clears every pose.
    pub fn feasible(&self) -> bool {
        self.layers_needed <= self.max_layers
    }
}

/// Axis-aligned bounding box of a rounded shape: `(min, max)`.
fn aabb(s: &Rounded) -> (Vector2<f64>, Vector2<f64>) {
    let pts = s.core.points();
    let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for p in pts {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let r = Vector2::new(s.radius, s.radius);
    (lo - r, hi + r)
}

impl Overlaps {
    /// No pose yet, for an `n_legs`-leg mechanism.
    ///
    /// Errors: more than [`shapes::MAX_PAIRS`] pairs (over 7 legs).
    pub fn new(n_legs: usize) -> Result<Self, Error> {
        let pairs = shapes::pairs(n_legs)?;
        let depth = vec![0.0; pairs.len()];
        Ok(Overlaps {
            n_legs,
            pairs,
            mask: 0,
            depth,
            poses: 0,
            unreachable: 0,
        })
    }

    /// Adds the overlaps of `model`'s bodies (shapes from `spec`, layers ignored) at every pose
    /// `(x, y, φ)` of `poses`; unreachable poses are counted and skipped.
    ///
    /// Errors: `model` has another number of legs, or a distance is not finite (a pose with
    /// non-finite coordinates).
    pub fn add(
        &mut self,
        model: &Mechanism,
        spec: &CollisionSpec,
        poses: &[Vector3<f64>],
    ) -> Result<(), Error> {
        let n = model.n_legs();
        if n != self.n_legs {
            return Err(Error::Invalid(format!(
                "collision verdict: a {n}-leg mechanism added to {}-leg overlaps",
                self.n_legs
            )));
        }
        let mut data = Data::new(model);
        let mut shapes_buf = Vec::with_capacity(2 * n + 1);
        let mut boxes = Vec::with_capacity(2 * n + 1);
        for pos in poses {
            self.poses += 1;
            match shapes::position(model, &mut data, pos) {
                Ok(()) => {}
                Err(e) if shapes::cannot_reach(&e) => {
                    self.unreachable += 1;
                    continue;
                }
                Err(e) => return Err(e),
            }
            shapes::fill_body_shapes(model, spec, &data, &mut shapes_buf);
            boxes.clear();
            boxes.extend(shapes_buf.iter().map(aabb));
            for (k, p) in self.pairs.iter().enumerate() {
                let (a, b) = (p.a.index(n), p.b.index(n));
                let ((la, ha), (lb, hb)) = (boxes[a], boxes[b]);
                // Boxes strictly apart: the shapes are apart (a NaN fails the test and is
                // caught below).
                if la.x > hb.x || lb.x > ha.x || la.y > hb.y || lb.y > ha.y {
                    continue;
                }
                let d = shapes_buf[a].distance(&shapes_buf[b]);
                if !d.is_finite() {
                    return Err(Error::Invalid(format!(
                        "collision verdict: non-finite distance between {} and {} at (x = {}, y = {}, φ = {}°)",
                        p.a,
                        p.b,
                        pos.x,
                        pos.y,
                        pos.z.to_degrees()
                    )));
                }
                if d <= 0.0 {
                    self.mask |= 1u128 << k;
                    let depth = shapes_buf[a].penetration(&shapes_buf[b]);
                    self.depth[k] = self.depth[k].max(depth);
                }
            }
        }
        Ok(())
    }

    /// The verdict against `max_layers` (see the module notes).
    pub fn verdict(&self, max_layers: usize) -> LayerVerdict {
        let n = self.n_legs;
        let n_bodies = 2 * n + 1;
        let pair_index: Vec<(usize, usize)> = self
            .pairs
            .iter()
            .map(|p| (p.a.index(n), p.b.index(n)))
            .collect();
        let (layers_needed, assignment) = layers::fewest_layers(n_bodies, &pair_index, self.mask);
        let violation = if layers_needed <= max_layers {
            0.0
        } else {
            match layers::least_shared_weight(
                n_bodies,
                &pair_index,
                self.mask,
                &self.depth,
                max_layers,
                MAX_ASSIGNMENTS,
            ) {
                Some((_, w)) => w,
                // Too many assignments to enumerate (or no layer allowed): every conflict's
                // depth, an upper bound.
                None => self.depth.iter().sum(),
            }
        };
        LayerVerdict {
            layers_needed,
            assignment,
            max_layers,
            conflicts: self
                .pairs
                .iter()
                .enumerate()
                .filter(|(k, _)| self.mask & (1u128 << k) != 0)
                .map(|(_, p)| *p)
                .collect(),
            violation,
            poses: self.poses,
            unreachable: self.unreachable,
        }
    }
}

/// The verdict for one mechanism over `poses` with at most `spec.max_layers` layers: the
/// shapes of `spec` (widths, link shape, platform margin), its layers ignored.
///
/// Errors: as [`Overlaps::new`] and [`Overlaps::add`].
pub fn layered_verdict(
    model: &Mechanism,
    spec: &CollisionSpec,
    poses: &[Vector3<f64>],
) -> Result<LayerVerdict, Error> {
    let mut o = Overlaps::new(model.n_legs())?;
    o.add(model, spec, poses)?;
    Ok(o.verdict(spec.max_layers))
}
