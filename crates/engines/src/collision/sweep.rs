//! The orientation sweep: every orientation φ of the spec's range at every position of the grid
//! over the trajectory's square and along the trajectory itself, classified as reachable,
//! non-singular and collision-free, with both determinations (analytic and parry) of every
//! (pose, pair) sample compared.
//!
//! Orientations are spread over the cores with rayon; each is computed independently and
//! collected in order, so the result does not depend on the thread count.

use super::engine::EngineBodies;
use super::geometry::Rounded;
use super::layers;
use super::shapes::{self, Pair};
use nalgebra::{Vector2, Vector3};
use parry2d_f64::math::Pose;
use pkm_model::data::Data;
use pkm_model::error::Error;
use pkm_model::mechanism::Mechanism;
use pkm_scenario::collision::CollisionSpec;
use pkm_scenario::{Scenario, TrajectorySpec};
use rayon::prelude::*;

/// Disagreements listed in full (the rest are counted).
pub const MAX_LISTED: usize = 20;

/// Largest number of assignments the best-range search enumerates per `k`.
pub const MAX_ASSIGNMENTS: usize = 2_000_000;

/// A closed interval of orientations (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhiInterval {
    /// Lower end (rad).
    pub lo: f64,
    /// Upper end (rad).
    pub hi: f64,
}

impl PhiInterval {
    /// `[lo°, hi°]` for a person.
    pub fn degrees(&self) -> String {
        format!(
            "[{:.0}°, {:.0}°]",
            self.lo.to_degrees(),
            self.hi.to_degrees()
        )
    }

    /// Width `hi − lo` (rad).
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

/// A (pose, pair) sample where the two determinations disagree outside the band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disagreement {
    /// Platform pose `(x, y, φ)` (m, m, rad).
    pub pose: Vector3<f64>,
    /// The pair.
    pub pair: Pair,
    /// Analytic signed distance (m).
    pub analytic: f64,
    /// parry's distance (m; 0 when touching or overlapping), where it was computed (within the
    /// distance window of contact).
    pub parry: Option<f64>,
}

/// Analytic-vs-parry agreement over (pose, pair) samples.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Agreement {
    /// Samples compared (reachable poses × pairs, every layer): the analytic distance's sign
    /// against parry's intersection test.
    pub samples: usize,
    /// Samples where parry's distance was computed too (analytic distance within the distance
    /// window of contact).
    pub distance_samples: usize,
    /// Samples with the same verdict (both apart, or both touching/overlapping).
    pub agree: usize,
    /// Samples with different verdicts but the analytic distance within the band of contact.
    pub in_band: usize,
    /// Samples with different verdicts outside the band: failed checks.
    pub failures: usize,
    /// The first [`MAX_LISTED`] failures, in sweep order.
    pub listed: Vec<Disagreement>,
    /// Largest |analytic − parry| distance over the distance samples both call apart (m).
    pub max_separated_error: f64,
    /// Where that largest difference occurred.
    pub worst_separated: Option<Disagreement>,
    /// Samples both call overlapping, where the analytic signed distance
    /// ([`Rounded::signed_distance`], minus the penetration depth) was compared with parry's
    /// contact query (its negative depth).
    pub penetration_samples: usize,
    /// Largest |analytic − parry| signed distance over those samples (m).
    pub max_penetration_error: f64,
    /// Where that largest difference occurred (`analytic`, `parry`: the two signed distances).
    pub worst_penetration: Option<Disagreement>,
}

impl Agreement {
    fn merge(&mut self, o: &Agreement) {
        self.samples += o.samples;
        self.distance_samples += o.distance_samples;
        self.agree += o.agree;
        self.in_band += o.in_band;
        self.failures += o.failures;
        for d in &o.listed {
            if self.listed.len() < MAX_LISTED {
                self.listed.push(*d);
            }
        }
        if o.worst_separated.is_some() && !(o.max_separated_error <= self.max_separated_error) {
            self.max_separated_error = o.max_separated_error;
            self.worst_separated = o.worst_separated;
        }
        self.penetration_samples += o.penetration_samples;
        if o.worst_penetration.is_some() && !(o.max_penetration_error <= self.max_penetration_error)
        {
            self.max_penetration_error = o.max_penetration_error;
            self.worst_penetration = o.worst_penetration;
        }
    }
}

/// Results at one orientation, over every position.
#[derive(Clone, Debug, PartialEq)]
pub struct PhiRow {
    /// Orientation φ (rad).
    pub phi: f64,
    /// Positions evaluated.
    pub poses: usize,
    /// Positions some leg cannot reach.
    pub unreachable: usize,
    /// Reachable positions below a conditioning threshold.
    pub singular: usize,
    /// Reachable positions where a pair on one layer touches or overlaps.
    pub colliding: usize,
    /// Smallest leg measure `|sin(β−θ)|` over the reachable positions (`None`: none reachable).
    pub min_leg: Option<f64>,
    /// Smallest parallel measure over the reachable positions.
    pub min_parallel: Option<f64>,
    /// Smallest analytic signed distance ([`Rounded::signed_distance`]: below zero, minus the
    /// penetration depth) between two bodies on one layer, with the pair and position.
    pub min_clearance: Option<(f64, Pair, Vector2<f64>)>,
    /// Smallest analytic signed distance of each pair (in [`CollisionReport::pairs`] order) over
    /// the reachable positions, on any layers (m; `None`: no position reachable).
    pub pair_min: Vec<Option<f64>>,
    /// Smallest same-layer signed distance under each of [`CollisionReport::curves`]'
    /// assignments (m, in their order): the minimum of `pair_min` over the pairs the
    /// assignment puts on one layer.
    pub clearance: Vec<Option<f64>>,
    /// Pairs (bits in [`CollisionReport::pairs`] order) touching or overlapping in the plane at
    /// some reachable position, on any layers.
    pub overlap_mask: u128,
    /// The first position (in position order) where each overlapping pair overlaps: `(pair
    /// index, position)`, by pair index.
    pub first_overlap: Vec<(usize, Vector2<f64>)>,
    /// Agreement at this orientation.
    pub agreement: Agreement,
}

/// What ends a feasible band on one side.
#[derive(Clone, Debug, PartialEq)]
pub struct SideLimit {
    /// The first infeasible orientation beyond the band (rad); `None` when the band reaches the
    /// end of the sweep.
    pub phi: Option<f64>,
    /// Unreachable positions there.
    pub unreachable: usize,
    /// Singular positions there.
    pub singular: usize,
    /// Pairs on one layer colliding there.
    pub pairs: Vec<Pair>,
}

/// A pair that limits φ: the first orientation, going outward from the anchor, at which any
/// same-layer pair collides, and the first colliding pose of this pair there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairLimit {
    /// The pair.
    pub pair: Pair,
    /// `+1` above the anchor, `−1` below.
    pub side: i8,
    /// The colliding pose `(x, y, φ)`.
    pub pose: Vector3<f64>,
}

/// A layer for every body.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerAssignment {
    /// Number of distinct layers used.
    pub layers: usize,
    /// Layer of each leg's proximal link.
    pub proximal: Vec<u32>,
    /// Layer of each leg's distal link.
    pub distal: Vec<u32>,
    /// Layer of the platform.
    pub platform: u32,
    /// Layer of each rail, in rail order ([`shapes::Layout`]; empty without rails).
    pub rails: Vec<u32>,
}

impl LayerAssignment {
    fn from_bodies(n: usize, layers: &[u32], used: usize) -> Self {
        LayerAssignment {
            layers: used,
            proximal: layers[..n].to_vec(),
            distal: layers[n..2 * n].to_vec(),
            platform: layers[2 * n],
            rails: layers[2 * n + 1..].to_vec(),
        }
    }

    /// `proximal [..] distal [..] platform l` (and `, rails [..]` when there are rails).
    pub fn describe(&self) -> String {
        let rails = if self.rails.is_empty() {
            String::new()
        } else {
            format!(", rails {:?}", self.rails)
        };
        format!(
            "proximal {:?}, distal {:?}, platform {}{rails}",
            self.proximal, self.distal, self.platform
        )
    }

    /// The layer of every body, in index order (moving bodies, then rails).
    pub fn per_body(&self) -> Vec<u32> {
        let mut v = self.proximal.clone();
        v.extend(&self.distal);
        v.push(self.platform);
        v.extend(&self.rails);
        v
    }
}

/// The best band reachable with at most `k` layers.
#[derive(Clone, Debug, PartialEq)]
pub struct BestRange {
    /// Largest number of layers allowed.
    pub k: usize,
    /// The assignment (`None`: too many assignments to enumerate).
    pub assignment: Option<LayerAssignment>,
    /// Feasible band around the anchor under it (`None`: the anchor itself is infeasible).
    pub band: Option<PhiInterval>,
}

/// The layer-assignment results.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerResult {
    /// The requested range, on the sweep's grid.
    pub requested: PhiInterval,
    /// Whether every pose of the requested range is reachable and non-singular (layers cannot
    /// help otherwise).
    pub kinematically_feasible: bool,
    /// Pairs overlapping in the plane somewhere in the requested range.
    pub conflicts: Vec<Pair>,
    /// Fewest layers (and an assignment) making the requested range collision-free.
    pub fewest: LayerAssignment,
    /// Best band around the anchor with `k = 1 … max_layers` layers.
    pub best: Vec<BestRange>,
}

/// A layer assignment whose same-layer clearance is reported at every orientation
/// ([`PhiRow::clearance`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ClearanceCurve {
    /// What it is, for a reader: `1 layer`, `best ≤2 layers`, `best ≤3 layers`.
    pub name: String,
    /// The assignment (`None` for all bodies on one layer).
    pub assignment: Option<LayerAssignment>,
    /// The pairs (bits over [`CollisionReport::pairs`]) it puts on one layer.
    pub same_layer: u128,
}

/// The full result of a scenario's collision sweep: a plain structure for the report.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionReport {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's Table-2 column, if any.
    pub paper_column: Option<String>,
    /// The spec used.
    pub spec: CollisionSpec,
    /// The mechanism (guide offsets as written).
    pub mechanism: Mechanism,
    /// Positions evaluated at every orientation: the grid, then the trajectory points.
    pub positions: Vec<Vector2<f64>>,
    /// Positions of the grid (the first ones of `positions`).
    pub grid_positions: usize,
    /// Counted pairs, in mask-bit order.
    pub pairs: Vec<Pair>,
    /// One row per orientation, in order.
    pub rows: Vec<PhiRow>,
    /// Maximal runs of orientations feasible at every position (reachable, non-singular,
    /// collision-free under the scenario's layers). Runs touching −180° and 180° are not merged.
    pub feasible: Vec<PhiInterval>,
    /// Maximal runs collision-free under the scenario's layers (conditioning ignored).
    pub collision_free: Vec<PhiInterval>,
    /// The requested range on the sweep's grid.
    pub requested: PhiInterval,
    /// The feasible run containing the whole requested range, if any.
    pub band: Option<PhiInterval>,
    /// The feasible run containing the anchor (the requested range's lower end, by default 0°).
    pub anchor_band: Option<PhiInterval>,
    /// What ends `anchor_band` below (`[0]`) and above (`[1]`).
    pub limits: [SideLimit; 2],
    /// The limiting pairs on each side of the anchor with their first colliding pose.
    pub limiting: Vec<PairLimit>,
    /// Layer assignment results.
    pub layers: LayerResult,
    /// The assignments whose clearance every row carries ([`PhiRow::clearance`]): every body on
    /// one layer, then the best assignment of [`LayerResult::best`] with at most 2, 3, …
    /// layers.
    pub curves: Vec<ClearanceCurve>,
    /// Analytic-vs-parry agreement over every sample.
    pub agreement: Agreement,
}

impl CollisionReport {
    /// Largest φ such that every orientation from the anchor up to it is feasible (rad).
    pub fn reach(&self) -> Option<f64> {
        self.anchor_band.map(|b| b.hi)
    }
}

/// Positions of the sweep: a `grid × grid` lattice over the trajectory's square (a raster's
/// centre and side; the bounding box of a segment path's waypoints), then `path_points` points
/// along the trajectory evenly spaced in time. Returns the positions and the grid's count.
pub fn positions(scenario: &Scenario) -> Result<(Vec<Vector2<f64>>, usize), Error> {
    let spec = &scenario.collision;
    let (lo, hi) = match &scenario.trajectory {
        TrajectorySpec::Raster { raster, .. } => {
            let h = Vector2::new(0.5 * raster.side, 0.5 * raster.side);
            (raster.centre - h, raster.centre + h)
        }
        TrajectorySpec::Segments { poses, .. } => {
            let mut lo = Vector2::new(f64::INFINITY, f64::INFINITY);
            let mut hi = -lo;
            for p in poses {
                lo = lo.inf(&p.xy());
                hi = hi.sup(&p.xy());
            }
            (lo, hi)
        }
    };
    let g = spec.grid;
    let mut out = Vec::with_capacity(g * g + spec.path_points);
    for j in 0..g {
        for i in 0..g {
            let u = i as f64 / (g - 1) as f64;
            let v = j as f64 / (g - 1) as f64;
            out.push(Vector2::new(
                lo.x + u * (hi.x - lo.x),
                lo.y + v * (hi.y - lo.y),
            ));
        }
    }
    let n_grid = out.len();
    if spec.path_points > 0 {
        let traj = scenario.trajectory.build()?;
        let t_end = traj.duration();
        let n = spec.path_points;
        for k in 0..n {
            let t = if n > 1 {
                t_end * k as f64 / (n - 1) as f64
            } else {
                0.0
            };
            out.push(traj.eval(t).pos.xy());
        }
    }
    Ok((out, n_grid))
}

/// What every orientation of the sweep shares: the model, the spec, parry's bodies, the counted
/// pairs with their body indices, and the mask of pairs on one layer.
struct Ctx<'a> {
    model: &'a Mechanism,
    spec: &'a CollisionSpec,
    layout: shapes::Layout,
    engine: EngineBodies,
    pairs: Vec<Pair>,
    pair_index: Vec<(usize, usize)>,
    same_layer: u128,
}

impl<'a> Ctx<'a> {
    /// The shared context of `model` under `spec`; an error for more than
    /// [`shapes::MAX_PAIRS`] pairs.
    fn new(model: &'a Mechanism, spec: &'a CollisionSpec) -> Result<Self, Error> {
        let layout = shapes::Layout::new(model, spec);
        let pairs = layout.pairs()?;
        let pair_index = pairs
            .iter()
            .map(|p| (layout.index(p.a), layout.index(p.b)))
            .collect();
        let same_layer = pairs.iter().enumerate().fold(0u128, |m, (k, p)| {
            if p.a.layer(spec) == p.b.layer(spec) {
                m | (1u128 << k)
            } else {
                m
            }
        });
        Ok(Ctx {
            model,
            spec,
            layout,
            engine: EngineBodies::new(model, spec),
            pairs,
            pair_index,
            same_layer,
        })
    }
}

/// Scratch space of one orientation: the model's workspace and the two shape/pose buffers.
struct Scratch {
    data: Data,
    shapes: Vec<Rounded>,
    poses: Vec<Pose>,
}

/// Every position at orientation `phi`: reachability, conditioning, and every pair's distance by
/// both determinations, gathered in one [`PhiRow`].
fn run_phi(ctx: &Ctx, positions: &[Vector2<f64>], phi: f64) -> Result<PhiRow, Error> {
    let mut scratch = Scratch {
        data: Data::new(ctx.model),
        shapes: Vec::new(),
        poses: Vec::new(),
    };
    let mut row = PhiRow {
        phi,
        poses: positions.len(),
        unreachable: 0,
        singular: 0,
        colliding: 0,
        min_leg: None,
        min_parallel: None,
        min_clearance: None,
        pair_min: vec![None; ctx.pairs.len()],
        clearance: Vec::new(),
        overlap_mask: 0,
        first_overlap: Vec::new(),
        agreement: Agreement::default(),
    };
    for p in positions {
        sample_position(ctx, &mut scratch, &mut row, *p)?;
    }
    row.first_overlap.sort_by_key(|&(k, _)| k);
    Ok(row)
}

/// One position `p` at the row's orientation: solves the inverse kinematics (an unreachable pose
/// is counted and skipped), records its conditioning, then samples every pair.
fn sample_position(
    ctx: &Ctx,
    s: &mut Scratch,
    row: &mut PhiRow,
    p: Vector2<f64>,
) -> Result<(), Error> {
    let spec = ctx.spec;
    let pos = Vector3::new(p.x, p.y, row.phi);
    match shapes::position(ctx.model, &mut s.data, &pos) {
        Ok(()) => {}
        Err(e) if shapes::cannot_reach(&e) => {
            row.unreachable += 1;
            return Ok(());
        }
        Err(e) => return Err(e),
    }
    // A pose on the very edge of a slider's stroke has a neighbour of the central differences
    // outside it: at the limit of the workspace, counted with the unreachable poses.
    let c = match shapes::conditioning(ctx.model, &s.data, &pos) {
        Ok(c) => c,
        Err(e) if shapes::cannot_reach(&e) => {
            row.unreachable += 1;
            return Ok(());
        }
        Err(e) => return Err(e),
    };
    if c.leg < spec.min_leg_measure || c.parallel < spec.min_parallel_measure {
        row.singular += 1;
    }
    row.min_leg = Some(row.min_leg.map_or(c.leg, |m| m.min(c.leg)));
    row.min_parallel = Some(row.min_parallel.map_or(c.parallel, |m| m.min(c.parallel)));
    shapes::fill_body_shapes(ctx.model, spec, &s.data, &mut s.shapes);
    ctx.layout.push_rail_shapes(spec, &mut s.shapes);
    ctx.engine.fill_poses(&s.data, &pos, &mut s.poses);
    let mut collides = false;
    for (k, (&(a, b), pair)) in ctx.pair_index.iter().zip(&ctx.pairs).enumerate() {
        let signed = s.shapes[a].signed_distance(&s.shapes[b]);
        // The verdict's distance (as [`Rounded::distance`]): the same sign, floored at minus
        // both radii.
        let da = signed.max(-(s.shapes[a].radius + s.shapes[b].radius));
        if !signed.is_finite() {
            return Err(Error::Invalid(format!(
                "collision: non-finite distance between {} and {} at (x = {}, y = {}, φ = {}°)",
                pair.a,
                pair.b,
                p.x,
                p.y,
                row.phi.to_degrees()
            )));
        }
        let sample = PairSample {
            k,
            pair: *pair,
            pos,
            analytic: da,
            signed,
        };
        let m = &mut row.pair_min[k];
        if m.is_none_or(|v| signed < v) {
            *m = Some(signed);
        }
        compare_with_parry(ctx, &s.poses, (a, b), &sample, &mut row.agreement)?;
        collides |= record_overlap(ctx, row, &sample);
    }
    if collides {
        row.colliding += 1;
    }
    Ok(())
}

/// One (pose, pair) sample: the pair's index `k` (its mask bit), the pose `(x, y, φ)`, the
/// analytic distance (m, floored at minus both radii: the verdict's) and the true signed
/// distance (m, minus the penetration depth when overlapping).
struct PairSample {
    k: usize,
    pair: Pair,
    pos: Vector3<f64>,
    analytic: f64,
    signed: f64,
}

/// parry's verdict on the sample (its intersection test, and its distance near contact) against
/// the analytic one, counted into `ag`: agreeing, within the band of contact, or a failure.
fn compare_with_parry(
    ctx: &Ctx,
    poses: &[Pose],
    (a, b): (usize, usize),
    s: &PairSample,
    ag: &mut Agreement,
) -> Result<(), Error> {
    let spec = ctx.spec;
    let da = s.analytic;
    ag.samples += 1;
    let va = da <= 0.0;
    let vp = ctx.engine.intersects(poses, a, b)?;
    // parry's distance too where it matters: near contact.
    let dp = if da.abs() <= spec.distance_window {
        let d = ctx.engine.distance(poses, a, b)?;
        ag.distance_samples += 1;
        if !va && !vp {
            let e = (da - d).abs();
            if !(e <= ag.max_separated_error) {
                ag.max_separated_error = e;
                ag.worst_separated = Some(Disagreement {
                    pose: s.pos,
                    pair: s.pair,
                    analytic: da,
                    parry: Some(d),
                });
            }
        }
        Some(d)
    } else {
        None
    };
    if va && vp {
        // Both overlap: the penetration depths, from parry's contact query.
        if let Some(d) = ctx.engine.signed_distance(poses, a, b, 0.0)? {
            ag.penetration_samples += 1;
            let e = (s.signed - d).abs();
            if !(e <= ag.max_penetration_error) {
                ag.max_penetration_error = e;
                ag.worst_penetration = Some(Disagreement {
                    pose: s.pos,
                    pair: s.pair,
                    analytic: s.signed,
                    parry: Some(d),
                });
            }
        }
    }
    if va == vp {
        ag.agree += 1;
    } else if da.abs() <= spec.agreement_band {
        ag.in_band += 1;
    } else {
        ag.failures += 1;
        if ag.listed.len() < MAX_LISTED {
            ag.listed.push(Disagreement {
                pose: s.pos,
                pair: s.pair,
                analytic: da,
                parry: dp,
            });
        }
    }
    Ok(())
}

/// Records the sample's overlap in the row (mask bit, first overlapping position) and, for a pair
/// on one layer, its clearance; returns whether the pair collides (overlaps on one layer).
fn record_overlap(ctx: &Ctx, row: &mut PhiRow, s: &PairSample) -> bool {
    let p = s.pos.xy();
    let overlaps = s.analytic <= 0.0;
    let bit = 1u128 << s.k;
    if overlaps {
        if row.overlap_mask & bit == 0 {
            row.first_overlap.push((s.k, p));
        }
        row.overlap_mask |= bit;
    }
    if ctx.same_layer & bit == 0 {
        return false;
    }
    if row.min_clearance.is_none_or(|(m, _, _)| s.signed < m) {
        row.min_clearance = Some((s.signed, s.pair, p));
    }
    overlaps
}

fn runs(phis: &[f64], ok: impl Fn(usize) -> bool) -> Vec<PhiInterval> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..=phis.len() {
        let good = i < phis.len() && ok(i);
        match (good, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(PhiInterval {
                    lo: phis[s],
                    hi: phis[i - 1],
                });
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Runs the sweep of `scenario` (its `[collision]` section) and assembles the report.
///
/// Errors: a mechanism with more than 7 legs, a non-finite distance, a trajectory that cannot be
/// built, or a requested range that holds no orientation of the sweep.
pub fn run(scenario: &Scenario) -> Result<CollisionReport, Error> {
    let model = &scenario.mechanism;
    let spec = &scenario.collision;
    let ctx = Ctx::new(model, spec)?;
    let (positions, grid_positions) = positions(scenario)?;
    let phis = spec.phis();
    let rows: Vec<PhiRow> = phis
        .par_iter()
        .map(|&phi| run_phi(&ctx, &positions, phi))
        .collect::<Result<_, _>>()?;

    let kin_ok: Vec<bool> = rows
        .iter()
        .map(|r| r.unreachable == 0 && r.singular == 0)
        .collect();
    let feasible_at = |i: usize| kin_ok[i] && rows[i].colliding == 0 && rows[i].poses > 0;
    let feasible = runs(&phis, feasible_at);
    let collision_free = runs(&phis, |i| rows[i].colliding == 0);

    let (i_lo, i_hi) = requested_indices(scenario, &phis)?;
    let requested = PhiInterval {
        lo: phis[i_lo],
        hi: phis[i_hi],
    };
    let anchor_run = layers::run_around(phis.len(), i_lo, feasible_at);
    let anchor_band = anchor_run.map(|r| interval(&phis, r));
    let band = anchor_run
        .filter(|&(_, b)| b >= i_hi)
        .map(|r| interval(&phis, r));
    let limits = side_limits(&ctx, &rows, &phis, anchor_run, i_lo);
    let limiting = limiting_pairs(&ctx, &rows, &phis, i_lo);
    let layer_result = layer_result(&ctx, &rows, &kin_ok, &phis, (i_lo, i_hi));
    let curves = clearance_curves(&ctx, &layer_result);
    let mut rows = rows;
    for r in &mut rows {
        r.clearance = curves
            .iter()
            .map(|c| min_over(&r.pair_min, c.same_layer))
            .collect();
    }

    let mut agreement = Agreement::default();
    for r in &rows {
        agreement.merge(&r.agreement);
    }

    Ok(CollisionReport {
        scenario: scenario.name.clone(),
        paper_column: scenario.paper_column.clone(),
        spec: spec.clone(),
        mechanism: model.clone(),
        positions,
        grid_positions,
        pairs: ctx.pairs,
        rows,
        feasible,
        collision_free,
        requested,
        band,
        anchor_band,
        limits,
        limiting,
        layers: layer_result,
        curves,
        agreement,
    })
}

/// The assignments whose clearance is reported per orientation: every body on one layer, then
/// the best assignment with at most `k` layers for `k = 2 … max_layers` (those the search
/// enumerated).
fn clearance_curves(ctx: &Ctx, layers: &LayerResult) -> Vec<ClearanceCurve> {
    let all = if ctx.pairs.len() >= 128 {
        u128::MAX
    } else {
        (1u128 << ctx.pairs.len()) - 1
    };
    let mut out = vec![ClearanceCurve {
        name: "1 layer".into(),
        assignment: None,
        same_layer: all,
    }];
    for b in layers.best.iter().filter(|b| b.k >= 2) {
        let Some(a) = &b.assignment else { continue };
        let per_body = a.per_body();
        let same = ctx
            .pair_index
            .iter()
            .enumerate()
            .filter(|(_, &(i, j))| per_body.get(i) == per_body.get(j))
            .fold(0u128, |m, (k, _)| m | (1u128 << k));
        out.push(ClearanceCurve {
            name: format!("best ≤{} layers", b.k),
            assignment: Some(a.clone()),
            same_layer: same,
        });
    }
    out
}

/// The smallest of `values` over the bits of `mask` (`None` when none is known).
fn min_over(values: &[Option<f64>], mask: u128) -> Option<f64> {
    values
        .iter()
        .enumerate()
        .filter(|(k, _)| mask & (1u128 << k) != 0)
        .filter_map(|(_, v)| *v)
        .reduce(f64::min)
}

/// The orientations `phis[a] … phis[b]` as an interval.
fn interval(phis: &[f64], (a, b): (usize, usize)) -> PhiInterval {
    PhiInterval {
        lo: phis[a],
        hi: phis[b],
    }
}

/// Indices of the first and last orientations of the sweep inside the requested range (to 1e-9
/// of a step); an error when the range holds none.
fn requested_indices(scenario: &Scenario, phis: &[f64]) -> Result<(usize, usize), Error> {
    let spec = &scenario.collision;
    let tol = 1e-9 * spec.phi_step;
    let req_lo = phis.iter().position(|&p| p >= spec.requested_phi[0] - tol);
    let req_hi = phis.iter().rposition(|&p| p <= spec.requested_phi[1] + tol);
    match (req_lo, req_hi) {
        (Some(a), Some(b)) if a <= b => Ok((a, b)),
        _ => Err(Error::Scenario {
            file: scenario.path.display().to_string(),
            field: "collision.requested_phi_deg".into(),
            reason: "holds no orientation of the sweep's grid".into(),
        }),
    }
}

/// The same-layer pairs among the mask's bits, in pair order.
fn same_layer_pairs(ctx: &Ctx, mask: u128) -> Vec<Pair> {
    ctx.pairs
        .iter()
        .enumerate()
        .filter(|(k, _)| mask & ctx.same_layer & (1u128 << k) != 0)
        .map(|(_, p)| *p)
        .collect()
}

/// What ends the anchor's feasible run below and above: the first orientation beyond it on each
/// side, with its unreachable and singular counts and its colliding same-layer pairs (the anchor
/// itself on both sides when it is infeasible).
fn side_limits(
    ctx: &Ctx,
    rows: &[PhiRow],
    phis: &[f64],
    anchor_run: Option<(usize, usize)>,
    i_lo: usize,
) -> [SideLimit; 2] {
    let side_limit = |i: Option<usize>| match i {
        None => SideLimit {
            phi: None,
            unreachable: 0,
            singular: 0,
            pairs: Vec::new(),
        },
        Some(i) => SideLimit {
            phi: Some(phis[i]),
            unreachable: rows[i].unreachable,
            singular: rows[i].singular,
            pairs: same_layer_pairs(ctx, rows[i].overlap_mask),
        },
    };
    let (below, above) = match anchor_run {
        Some((a, b)) => (a.checked_sub(1), Some(b + 1).filter(|&j| j < phis.len())),
        None => (Some(i_lo), Some(i_lo)),
    };
    [side_limit(below), side_limit(above)]
}

/// Going outward from the anchor `i_lo` on each side, the first orientation where a same-layer
/// pair overlaps, and each such pair with its first overlapping pose there.
fn limiting_pairs(ctx: &Ctx, rows: &[PhiRow], phis: &[f64], i_lo: usize) -> Vec<PairLimit> {
    let mut limiting = Vec::new();
    let down: Vec<usize> = (0..=i_lo).rev().collect();
    let up: Vec<usize> = (i_lo..phis.len()).collect();
    for (side, order) in [(-1i8, down), (1i8, up)] {
        let Some(&i) = order
            .iter()
            .find(|&&i| rows[i].overlap_mask & ctx.same_layer != 0)
        else {
            continue;
        };
        for &(k, p) in &rows[i].first_overlap {
            if ctx.same_layer & (1u128 << k) != 0 {
                limiting.push(PairLimit {
                    pair: ctx.pairs[k],
                    side,
                    pose: Vector3::new(p.x, p.y, phis[i]),
                });
            }
        }
    }
    limiting
}

/// The layer results over the requested range `(i_lo, i_hi)`: the pairs overlapping in it, the
/// fewest layers separating them, and the best band around the anchor with `k = 1 … max_layers`
/// layers.
fn layer_result(
    ctx: &Ctx,
    rows: &[PhiRow],
    kin_ok: &[bool],
    phis: &[f64],
    (i_lo, i_hi): (usize, usize),
) -> LayerResult {
    let n = ctx.model.n_legs();
    let n_bodies = ctx.layout.bodies.len();
    let conflicts_mask = rows[i_lo..=i_hi]
        .iter()
        .fold(0u128, |m, r| m | r.overlap_mask);
    let (k_min, assign) = layers::fewest_layers(n_bodies, &ctx.pair_index, conflicts_mask);
    let masks: Vec<u128> = rows.iter().map(|r| r.overlap_mask).collect();
    let best = (1..=ctx.spec.max_layers)
        .map(|k| {
            match layers::best_range(
                n_bodies,
                &ctx.pair_index,
                &masks,
                kin_ok,
                i_lo,
                k,
                MAX_ASSIGNMENTS,
            ) {
                None => BestRange {
                    k,
                    assignment: None,
                    band: None,
                },
                Some((l, used, run)) => BestRange {
                    k,
                    assignment: Some(LayerAssignment::from_bodies(n, &l, used)),
                    band: run.map(|r| interval(phis, r)),
                },
            }
        })
        .collect();
    LayerResult {
        requested: interval(phis, (i_lo, i_hi)),
        kinematically_feasible: kin_ok[i_lo..=i_hi].iter().all(|&b| b),
        conflicts: ctx
            .pairs
            .iter()
            .enumerate()
            .filter(|(k, _)| conflicts_mask & (1u128 << k) != 0)
            .map(|(_, p)| *p)
            .collect(),
        fewest: LayerAssignment::from_bodies(n, &assign, k_min),
        best,
    }
}
