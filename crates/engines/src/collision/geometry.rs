//! Closed-form planar distances: point–segment, segment–segment, segment–convex polygon and
//! polygon–polygon, and the rounded shapes built on them (capsule, rounded rectangle, rounded
//! polygon: a convex core grown by a radius).
//!
//! In the plane two convex sets that do not intersect are closest at a vertex of one of them
//! against an edge of the other, so every distance here is a minimum of point–segment distances
//! once an intersection test has ruled out overlap. No iteration, no tolerance.

use nalgebra::Vector2;
use pkm_model::mechanism::cross;

type V = Vector2<f64>;

/// Distance from point `p` to the segment `a b` (a point when `a = b`).
pub fn point_segment_distance(p: V, a: V, b: V) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Whether the closed segments `a b` and `c d` share a point (crossing, touching or collinear
/// overlap). Exact orientation signs; a degenerate segment is a point.
pub fn segments_intersect(a: V, b: V, c: V, d: V) -> bool {
    let d1 = cross(b - a, c - a);
    let d2 = cross(b - a, d - a);
    let d3 = cross(d - c, a - c);
    let d4 = cross(d - c, b - c);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: V, q: V, r: V, o: f64| {
        o == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(a, b, c, d1) || on(a, b, d, d2) || on(c, d, a, d3) || on(c, d, b, d4)
}

/// Distance between the segments `a b` and `c d`: 0 when they intersect, otherwise the smallest
/// of the four endpoint-to-segment distances.
pub fn segment_segment_distance(a: V, b: V, c: V, d: V) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Whether `p` lies inside or on the convex polygon `poly` (counter-clockwise, ≥ 3 vertices).
pub fn polygon_contains(poly: &[V], p: V) -> bool {
    let n = poly.len();
    (0..n).all(|i| cross(poly[(i + 1) % n] - poly[i], p - poly[i]) >= 0.0)
}

#[inline(always)]
fn n_edges(s: &[V]) -> usize {
    match s.len() {
        0..=2 => usize::from(!s.is_empty()),
        n => n,
    }
}

#[inline(always)]
fn edge(s: &[V], i: usize) -> (V, V) {
    match s.len() {
        1 | 2 => (s[0], s[s.len() - 1]),
        n => (s[i], s[(i + 1) % n]),
    }
}

/// Distance between two convex cores, each a point (1 vertex), a segment (2) or a convex polygon
/// (≥ 3, counter-clockwise): 0 when they overlap.
pub fn core_distance(p: &[V], q: &[V]) -> f64 {
    if p.len() >= 3 && q.iter().any(|&v| polygon_contains(p, v)) {
        return 0.0;
    }
    if q.len() >= 3 && p.iter().any(|&v| polygon_contains(q, v)) {
        return 0.0;
    }
    let mut best = f64::INFINITY;
    for i in 0..n_edges(p) {
        let (a, b) = edge(p, i);
        for j in 0..n_edges(q) {
            let (c, d) = edge(q, j);
            best = best.min(segment_segment_distance(a, b, c, d));
        }
    }
    best
}

/// Distance from the segment `a b` to the convex polygon `poly` (counter-clockwise, ≥ 3
/// vertices): 0 when the segment touches or enters it.
pub fn segment_polygon_distance(a: V, b: V, poly: &[V]) -> f64 {
    core_distance(&[a, b], poly)
}

/// Convex hull of `points`, counter-clockwise, collinear points dropped (Andrew's monotone
/// chain). One point for coincident input, two for collinear input.
pub fn convex_hull(points: &[V]) -> Vec<V> {
    let mut pts: Vec<V> = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<V> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &V>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(
                    hull[hull.len() - 1] - hull[hull.len() - 2],
                    p - hull[hull.len() - 2],
                ) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    if hull.len() < 3 {
        // All collinear: the two extremes.
        return vec![pts[0], pts[pts.len() - 1]];
    }
    hull
}

/// The convex core of a rounded shape: a point, a segment or a convex polygon.
#[derive(Clone, Debug, PartialEq)]
pub enum Core {
    /// A segment between two points (a point when they coincide).
    Segment([V; 2]),
    /// A convex quadrilateral, counter-clockwise.
    Quad([V; 4]),
    /// A convex polygon, counter-clockwise (any vertex count; 1 or 2 are a point or a segment).
    Polygon(Vec<V>),
}

impl Core {
    /// The core's vertices.
    pub fn points(&self) -> &[V] {
        match self {
            Core::Segment(p) => p,
            Core::Quad(p) => p,
            Core::Polygon(p) => p,
        }
    }
}

/// A convex core grown by a radius (its Minkowski sum with a disc).
#[derive(Clone, Debug, PartialEq)]
pub struct Rounded {
    /// The core.
    pub core: Core,
    /// The radius (m), ≥ 0.
    pub radius: f64,
}

impl Rounded {
    /// A capsule: the segment `a b` grown by `radius`.
    pub fn capsule(a: V, b: V, radius: f64) -> Self {
        Rounded {
            core: Core::Segment([a, b]),
            radius,
        }
    }

    /// A rectangle of width `width` along the segment `a b`, extending `end_margin` beyond
    /// each end, with corners rounded by `corner_radius` (< width/2, ≤ end_margin).
    pub fn rounded_rectangle(a: V, b: V, width: f64, end_margin: f64, corner_radius: f64) -> Self {
        let ab = b - a;
        let len = ab.norm();
        let u = if len > 0.0 {
            ab / len
        } else {
            V::new(1.0, 0.0)
        };
        let n = V::new(-u.y, u.x);
        let ext = end_margin - corner_radius;
        let hw = 0.5 * width - corner_radius;
        let p0 = a - u * ext;
        let p1 = b + u * ext;
        Rounded {
            core: Core::Quad([p0 - n * hw, p1 - n * hw, p1 + n * hw, p0 + n * hw]),
            radius: corner_radius,
        }
    }

    /// A convex polygon (the hull of `points`) grown by `margin`.
    pub fn polygon(points: &[V], margin: f64) -> Self {
        Rounded {
            core: Core::Polygon(convex_hull(points)),
            radius: margin,
        }
    }

    /// Signed distance to `other` (m): the cores' distance minus both radii. Positive when apart,
    /// zero when touching, negative when overlapping (then its size is a lower bound on the
    /// penetration, exact for two capsules whose segments are apart).
    pub fn distance(&self, other: &Rounded) -> f64 {
        core_distance(self.core.points(), other.core.points()) - self.radius - other.radius
    }

    /// True signed distance to `other` (m): the distance when apart (as [`Rounded::distance`]),
    /// minus the penetration depth ([`Rounded::penetration`]) when they overlap — the shortest
    /// translation of one shape after which the two only touch. Unlike [`Rounded::distance`] it
    /// keeps falling once the cores overlap. `distance = signed_distance.max(−r₁ − r₂)`.
    pub fn signed_distance(&self, other: &Rounded) -> f64 {
        let (p, q) = (self.core.points(), other.core.points());
        let d = core_distance(p, q);
        let r = self.radius + other.radius;
        if d > 0.0 {
            d - r
        } else {
            -(core_penetration(p, q).max(0.0) + r)
        }
    }

    /// Whether the two shapes touch or overlap (distance ≤ 0).
    pub fn collides(&self, other: &Rounded) -> bool {
        self.distance(other) <= 0.0
    }
}

/// Penetration depth of two convex cores (each a point, a segment or a convex polygon, as in
/// [`core_distance`]): the shortest translation of one that separates them, by the separating
/// axis theorem — the smallest overlap of their projections on the edge normals of both (the
/// edge normals of their Minkowski difference, so the result is exact in the plane). Zero when
/// they only touch; negative or zero when they are apart (use [`core_distance`] there). Two
/// points give 0.
pub fn core_penetration(p: &[V], q: &[V]) -> f64 {
    let mut best = f64::INFINITY;
    let mut axis = |n: V| {
        let l = n.norm();
        if !(l > 0.0) {
            return;
        }
        let n = n / l;
        let span = |s: &[V]| {
            s.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    let x = v.dot(&n);
                    (lo.min(x), hi.max(x))
                })
        };
        let (p0, p1) = span(p);
        let (q0, q1) = span(q);
        best = best.min((p1 - q0).min(q1 - p0));
    };
    for s in [p, q] {
        for i in 0..n_edges(s) {
            let (a, b) = edge(s, i);
            axis(V::new(-(b - a).y, (b - a).x));
        }
    }
    if best.is_finite() {
        best
    } else {
        0.0
    }
}

impl Rounded {
    /// Penetration depth with `other` (m): the shortest translation of one shape after which
    /// the two only touch. Zero when apart or touching; `r₁ + r₂ − core distance` while the
    /// cores are apart; the cores' [`core_penetration`] plus both radii once they overlap. Both
    /// are exact for convex cores grown by discs (the grown Minkowski difference's boundary lies
    /// `r₁ + r₂` beyond the cores'). Continuous, and still growing once the cores overlap, where
    /// `−`[`Rounded::distance`] stops at `r₁ + r₂`.
    pub fn penetration(&self, other: &Rounded) -> f64 {
        let (p, q) = (self.core.points(), other.core.points());
        let d = core_distance(p, q);
        let r = self.radius + other.radius;
        if d > 0.0 {
            (r - d).max(0.0)
        } else {
            core_penetration(p, q).max(0.0) + r
        }
    }
}
