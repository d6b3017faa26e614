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
use super::shapes::Body;
use super::shapes::{self, Pair};
use super::sweep::MAX_ASSIGNMENTS;
use crate::calibration::objective::{grid_poses, CollisionCheck};
use crate::calibration::paper::Machine;
use crate::data::Data;
use crate::error::Error;
use crate::kinematics;
use crate::mechanism::Mechanism;
use crate::scenario::collision::CollisionSpec;
use crate::scenario::collision::LinkShape;
use crate::trajectory::Raster;
use nalgebra::{Vector2, Vector3};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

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
            match kinematics::position(model, &mut data, pos) {
                Ok(()) => {}
                Err(Error::Unreachable { .. }) => {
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

/// Violation reported when the verdict itself fails (a non-finite distance): a hundred link
/// widths of penetration, so the search leaves such points.
const FAILED_VERDICT: f64 = 100.0;

/// The calibration's collision constraint: per machine, the collision module's layered verdict
/// ([`Overlaps::verdict`]) over the singularity check's pose grid of every cell of the machine,
/// with the link shapes and `max_layers` of the bundled scenario's `[collision]` section. The
/// violation is the least penetration depth left on one layer divided by the narrowest link
/// width. Counts its calls and their time (shared by the search threads).
pub struct LayeredCollision {
    specs: Vec<(Machine, CollisionSpec)>,
    grid: usize,
    calls: AtomicU64,
    violated: AtomicU64,
    nanos: AtomicU64,
}

impl LayeredCollision {
    /// The check with each machine's `[collision]` spec (shapes and `max_layers`) and the
    /// calibration's `grid × grid` pose grid per cell.
    pub fn new(specs: Vec<(Machine, CollisionSpec)>, grid: usize) -> Self {
        LayeredCollision {
            specs,
            grid,
            calls: AtomicU64::new(0),
            violated: AtomicU64::new(0),
            nanos: AtomicU64::new(0),
        }
    }

    /// Verdicts computed so far.
    pub fn calls(&self) -> u64 {
        self.calls.load(Ordering::Relaxed)
    }

    /// Verdicts with a positive violation so far.
    pub fn violated(&self) -> u64 {
        self.violated.load(Ordering::Relaxed)
    }

    /// Thread time spent in the verdicts so far (s).
    pub fn seconds(&self) -> f64 {
        self.nanos.load(Ordering::Relaxed) as f64 * 1e-9
    }

    fn spec(&self, machine: Machine) -> Option<&CollisionSpec> {
        self.specs
            .iter()
            .find(|(m, _)| *m == machine)
            .map(|(_, s)| s)
    }

    fn verdict(
        &self,
        machine: Machine,
        cells: &[(Mechanism, Raster)],
    ) -> Result<Option<(LayerVerdict, f64)>, Error> {
        let (Some(spec), Some((first, _))) = (self.spec(machine), cells.first()) else {
            return Ok(None);
        };
        let mut o = Overlaps::new(first.n_legs())?;
        for (model, raster) in cells {
            o.add(model, spec, &grid_poses(raster, self.grid))?;
        }
        let width = spec.proximal_width.min(spec.distal_width);
        Ok(Some((o.verdict(spec.max_layers), width)))
    }
}

fn shape(spec: &CollisionSpec) -> String {
    let kind = match spec.link_shape {
        LinkShape::Capsule => "capsule".to_string(),
        LinkShape::RoundedRectangle {
            corner_radius,
            end_margin,
        } => format!(
            "rounded-rectangle (corner radius {corner_radius} m, {end_margin} m beyond each joint)"
        ),
    };
    format!(
        "{kind} links {} m (proximal) / {} m (distal) wide, platform hull grown by {} m, at most {} layer(s)",
        spec.proximal_width, spec.distal_width, spec.platform_margin, spec.max_layers
    )
}

impl CollisionCheck for LayeredCollision {
    fn violation(&self, machine: Machine, cells: &[(Mechanism, Raster)]) -> f64 {
        let t0 = Instant::now();
        let v = match self.verdict(machine, cells) {
            Ok(Some((v, width))) => v.violation / width,
            Ok(None) => 0.0,
            Err(_) => FAILED_VERDICT,
        };
        let v = if v.is_finite() { v } else { FAILED_VERDICT };
        self.calls.fetch_add(1, Ordering::Relaxed);
        if v > 0.0 {
            self.violated.fetch_add(1, Ordering::Relaxed);
        }
        let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(ns, Ordering::Relaxed);
        v
    }

    fn describe(&self) -> String {
        let per: Vec<String> = self
            .specs
            .iter()
            .map(|(m, s)| format!("{}: {}", m.label(), shape(s)))
            .collect();
        format!(
            "per machine, every pose of the {g}×{g} grid of every cell (all its φ, and δ) collision-free in the plane under one layer assignment of at most `max_layers` levels (the fewest-layers search over the pairs that touch or overlap at any of those poses; the scenarios' own layers are not used, as the links \"can be built at different levels of altitude\"), with the bundled scenarios' `[collision]` shapes — {}; violation = least total penetration depth the best such assignment leaves on one level ÷ the narrowest link width, added to the singularity excess",
            per.join("; "),
            g = self.grid.max(2)
        )
    }

    fn detail(&self, machine: Machine, cells: &[(Mechanism, Raster)]) -> Option<String> {
        let (v, _) = self.verdict(machine, cells).ok()??;
        let n = cells.first()?.0.n_legs();
        let layer = |k: usize| v.assignment.get(k).copied().unwrap_or(0);
        let conflicts: Vec<String> = v.conflicts.iter().map(|p| p.to_string()).collect();
        Some(format!(
            "needs {} of at most {} layer(s) (proximal {:?}, distal {:?}, platform {}); {} pair(s) overlap in the plane at some pose{}{}",
            v.layers_needed,
            v.max_layers,
            (0..n).map(|i| layer(Body::Proximal(i).index(n))).collect::<Vec<_>>(),
            (0..n).map(|i| layer(Body::Distal(i).index(n))).collect::<Vec<_>>(),
            layer(Body::Platform.index(n)),
            conflicts.len(),
            if conflicts.is_empty() {
                String::new()
            } else {
                format!(": {}", conflicts.join(", "))
            },
            if v.unreachable > 0 {
                format!("; {} of {} poses unreachable, skipped", v.unreachable, v.poses)
            } else {
                String::new()
            }
        ))
    }
}
