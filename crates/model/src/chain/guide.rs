//! A guide moved during the motion (the (P)RRR's kinematic redundancy used on-line): the
//! offset δ(t) of one guide as a smooth profile, and its value, rate and acceleration at an
//! instant.

use crate::error::Error;

/// The motion of one guide at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GuideMotion {
    /// Offset δ along the guide's direction (m), eq. (10).
    pub offset: f64,
    /// Rate δ̇ (m/s).
    pub rate: f64,
    /// Acceleration δ̈ (m/s²).
    pub accel: f64,
}

impl GuideMotion {
    /// A guide held at `offset` (the paper's off-line case).
    pub fn held(offset: f64) -> Self {
        GuideMotion {
            offset,
            rate: 0.0,
            accel: 0.0,
        }
    }
}

/// δ(t) of one guide over a motion of duration `T`: the clamped cubic spline through knots
/// `(u_k T, δ_k)` with zero rate at both ends, so a rest-to-rest platform motion keeps its
/// guide at rest at both ends too. It is C² (continuous acceleration, hence finite actuator
/// forces) and passes through every knot.
#[derive(Clone, Debug, PartialEq)]
pub struct GuideProfile {
    /// Knot positions as fractions of the motion's duration, strictly increasing from 0 to 1.
    knots: Vec<f64>,
    /// Offsets δ_k at the knots (m).
    offsets: Vec<f64>,
    /// Second derivatives of δ with respect to the normalised time at the knots (m).
    curvature: Vec<f64>,
    /// Duration `T` of the motion (s).
    duration: f64,
}

impl GuideProfile {
    /// A guide held at `offset` for `duration` seconds.
    pub fn constant(offset: f64, duration: f64) -> Self {
        GuideProfile {
            knots: vec![0.0, 1.0],
            offsets: vec![offset, offset],
            curvature: vec![0.0, 0.0],
            duration,
        }
    }

    /// The profile through `offsets` (m) at `knots` (fractions of `duration`, s).
    ///
    /// Errors ([`Error::Invalid`]): fewer than two knots, lengths that differ, knots not
    /// strictly increasing from exactly 0 to exactly 1, a non-finite value or a non-positive
    /// duration.
    pub fn new(knots: Vec<f64>, offsets: Vec<f64>, duration: f64) -> Result<Self, Error> {
        check_knots(&knots, &offsets, duration)?;
        let curvature = clamped_curvatures(&knots, &offsets);
        Ok(GuideProfile {
            knots,
            offsets,
            curvature,
            duration,
        })
    }

    /// The knots (fractions of the duration).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The offsets at the knots (m).
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    /// The motion's duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Whether δ never moves (every knot at the same offset).
    pub fn is_constant(&self) -> bool {
        self.offsets.iter().all(|&d| d == self.offsets[0])
    }

    /// δ, δ̇, δ̈ at time `t` (s); before 0 and after `T` the guide is held at its end offsets.
    pub fn eval(&self, t: f64) -> GuideMotion {
        let u = (t / self.duration).clamp(0.0, 1.0);
        let k = match self.knots.iter().rposition(|&x| x <= u) {
            Some(k) if k + 1 < self.knots.len() => k,
            _ => self.knots.len() - 2,
        };
        let (u0, u1) = (self.knots[k], self.knots[k + 1]);
        let (y0, y1) = (self.offsets[k], self.offsets[k + 1]);
        let (m0, m1) = (self.curvature[k], self.curvature[k + 1]);
        let h = u1 - u0;
        let a = (u1 - u) / h;
        let b = (u - u0) / h;
        let value = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let slope = (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        let curv = a * m0 + b * m1;
        // On [0, T] the spline's own rate and acceleration (its rate is zero at both ends by
        // construction, its acceleration generally not); outside it the guide is held.
        let inside = (0.0..=self.duration).contains(&t);
        let td = 1.0 / self.duration;
        GuideMotion {
            offset: value,
            rate: if inside { slope * td } else { 0.0 },
            accel: if inside { curv * td * td } else { 0.0 },
        }
    }

    /// Smallest and largest offset along the profile (m), sampled at `samples + 1` evenly
    /// spaced instants (at least the knots' extremes).
    pub fn range(&self, samples: usize) -> (f64, f64) {
        let n = samples.max(1);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..=n {
            let d = self.eval(self.duration * i as f64 / n as f64).offset;
            lo = lo.min(d);
            hi = hi.max(d);
        }
        (lo, hi)
    }
}

fn check_knots(knots: &[f64], offsets: &[f64], duration: f64) -> Result<(), Error> {
    let bad = |why: String| Err(Error::Invalid(format!("guide profile: {why}")));
    if knots.len() < 2 || knots.len() != offsets.len() {
        return bad(format!(
            "needs at least two knots and one offset per knot, got {} knots and {} offsets",
            knots.len(),
            offsets.len()
        ));
    }
    if !(duration.is_finite() && duration > 0.0) {
        return bad(format!("duration must be positive, got {duration} s"));
    }
    if knots[0] != 0.0 || knots[knots.len() - 1] != 1.0 {
        return bad("knots must run from 0 to 1 (fractions of the motion's duration)".into());
    }
    if knots.windows(2).any(|w| !(w[1] > w[0])) {
        return bad("knots must be strictly increasing".into());
    }
    if let Some(k) = offsets.iter().position(|d| !d.is_finite()) {
        return bad(format!("offset {k} is not finite"));
    }
    Ok(())
}

/// Second derivatives `M_k` of the clamped cubic spline (zero slope at both ends) by the
/// tridiagonal (Thomas) solve of the continuity conditions.
fn clamped_curvatures(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    // Rows: end k = 0: 2h₀M₀ + h₀M₁ = 6((y₁−y₀)/h₀ − 0); end k = n−1 likewise; interior
    // h_{k−1}M_{k−1} + 2(h_{k−1}+h_k)M_k + h_kM_{k+1} = 6(Δ_k/h_k − Δ_{k−1}/h_{k−1}).
    let slope = |k: usize| (y[k + 1] - y[k]) / h[k];
    let (mut sub, mut diag, mut sup, mut rhs) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    diag[0] = 2.0 * h[0];
    sup[0] = h[0];
    rhs[0] = 6.0 * slope(0);
    for k in 1..n - 1 {
        sub[k] = h[k - 1];
        diag[k] = 2.0 * (h[k - 1] + h[k]);
        sup[k] = h[k];
        rhs[k] = 6.0 * (slope(k) - slope(k - 1));
    }
    sub[n - 1] = h[n - 2];
    diag[n - 1] = 2.0 * h[n - 2];
    rhs[n - 1] = -6.0 * slope(n - 2);
    for k in 1..n {
        let w = sub[k] / diag[k - 1];
        diag[k] -= w * sup[k - 1];
        rhs[k] -= w * rhs[k - 1];
    }
    let mut m = vec![0.0; n];
    m[n - 1] = rhs[n - 1] / diag[n - 1];
    for k in (0..n - 1).rev() {
        m[k] = (rhs[k] - sup[k] * m[k + 1]) / diag[k];
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profile passes through its knots, starts and ends at rest, and its rate and
    /// acceleration are the central differences of its offset and rate.
    #[test]
    fn profile_interpolates_and_differentiates() {
        let p = GuideProfile::new(vec![0.0, 0.3, 0.7, 1.0], vec![0.0, 0.1, -0.05, 0.02], 8.0)
            .expect("valid");
        for (u, d) in p.knots().iter().zip(p.offsets()) {
            assert!((p.eval(u * 8.0).offset - d).abs() < 1e-14);
        }
        let slope0 = (p.eval(1e-7).offset - p.eval(0.0).offset) / 1e-7;
        assert!(slope0.abs() < 1e-6, "{slope0}");
        let mut checked = 0;
        for i in 1..80 {
            let t = 0.1 * i as f64 + 0.013;
            let h = 1e-5;
            let (a, b, c) = (p.eval(t - h), p.eval(t), p.eval(t + h));
            assert!(((c.offset - a.offset) / (2.0 * h) - b.rate).abs() < 1e-8);
            assert!(((c.rate - a.rate) / (2.0 * h) - b.accel).abs() < 1e-6);
            checked += 1;
        }
        assert_eq!(checked, 79);
        assert!(GuideProfile::new(vec![0.0, 0.5], vec![0.0, 1.0], 1.0).is_err());
        assert!(GuideProfile::constant(0.1, 2.0).is_constant());
    }
}
