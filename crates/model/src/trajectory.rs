//! Platform trajectories: rest-to-rest straight segments with a quintic (the paper's Fig. 6) or
//! septic (jerk-continuous) time profile, the paper's raster path (Fig. 4–5), and uniform
//! sampling.
//!
//! Sampling is per segment: every segment's duration must be a whole number of sampling steps,
//! so samples fall exactly on segment boundaries (where a quintic's jerk jumps) and the sample
//! index alone tells whether a sample is a boundary.

use crate::error::Error;
use crate::kinematics::Motion;
use nalgebra::{Vector2, Vector3};

/// Normalised time profile `s(u)`, `u ∈ [0, 1]`, of a rest-to-rest segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Profile {
    /// `s = 10u³ − 15u⁴ + 6u⁵`: zero velocity and acceleration at both ends (the paper's choice).
    Quintic,
    /// `s = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷`: zero velocity, acceleration and jerk at both ends.
    Septic,
}

impl Profile {
    /// `(s, ds/du, d²s/du²)` at `u`.
    #[inline]
    pub fn eval(self, u: f64) -> (f64, f64, f64) {
        let u2 = u * u;
        let u3 = u2 * u;
        match self {
            Profile::Quintic => (
                u3 * (10.0 + u * (-15.0 + 6.0 * u)),
                u2 * (30.0 + u * (-60.0 + 30.0 * u)),
                u * (60.0 + u * (-180.0 + 120.0 * u)),
            ),
            Profile::Septic => {
                let u4 = u3 * u;
                (
                    u4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u))),
                    u3 * (140.0 + u * (-420.0 + u * (420.0 - 140.0 * u))),
                    u2 * (420.0 + u * (-1680.0 + u * (2100.0 - 840.0 * u))),
                )
            }
        }
    }

    /// Parses `"quintic"` or `"septic"`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "quintic" => Some(Profile::Quintic),
            "septic" => Some(Profile::Septic),
            _ => None,
        }
    }

    /// The profile's name as written in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Quintic => "quintic",
            Profile::Septic => "septic",
        }
    }
}

/// A straight rest-to-rest move of the platform pose `(x, y, φ)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Pose at the start (m, m, rad).
    pub start: Vector3<f64>,
    /// Pose at the end.
    pub end: Vector3<f64>,
    /// Duration (s).
    pub duration: f64,
    /// Number of sampling steps in the segment (`duration / dt`).
    pub steps: usize,
}

/// The paper's raster path (Fig. 4): from START at the lower-left corner of a square, horizontal
/// lines of length `side` alternately to the right and to the left, each followed by a vertical
/// step of `step`, until STOP, `side` above START. With the paper's 0.2 m and 0.001 m this is
/// 200 horizontal lines and 200 vertical steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Raster {
    /// Centre of the square (m).
    pub centre: Vector2<f64>,
    /// Side of the square = length of a horizontal line (m).
    pub side: f64,
    /// Vertical step between lines (m).
    pub step: f64,
    /// Duration of one horizontal line (s).
    pub horizontal_duration: f64,
    /// Duration of one vertical step (s).
    pub vertical_duration: f64,
    /// Constant platform orientation φ (rad).
    pub phi: f64,
}

/// Largest number of segments a trajectory may have (a raster has two per line). A hard bound of
/// the model, far above any real path (the paper's raster has 400): beyond it the segment list
/// alone would take gigabytes.
pub const MAX_SEGMENTS: usize = 10_000_000;

/// Largest number of sampling steps a trajectory may have. A hard bound of the model (sample
/// indices and times stay exact far below it); scenario loaders state a much lower working limit.
pub const MAX_STEPS: usize = 1_000_000_000_000;

/// The size of a trajectory, computed without building it: what sampling it implies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Number of segments.
    pub segments: usize,
    /// Number of samples, both ends included.
    pub samples: usize,
    /// Total duration (s).
    pub duration: f64,
}

/// A sampled platform trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// The segments, in order; each starts where the previous one ended.
    pub segments: Vec<Segment>,
    /// Time profile of every segment.
    pub profile: Profile,
    /// Sampling step (s).
    pub dt: f64,
    /// Time at the start of each segment (s).
    starts: Vec<f64>,
    /// Index of the first sample of each segment.
    first_sample: Vec<usize>,
}

/// One trajectory sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Sample index.
    pub index: usize,
    /// Time (s).
    pub time: f64,
    /// Segment the sample belongs to (the last sample belongs to the last segment).
    pub segment: usize,
    /// Whether the sample lies on a segment boundary (including the first and last sample).
    pub boundary: bool,
    /// Platform pose, velocity and acceleration.
    pub motion: Motion,
}

impl Trajectory {
    /// Builds a trajectory through `poses` (at least two), with one duration per move.
    ///
    /// Errors name the field: fewer than two poses, a duration count that does not match,
    /// a non-positive duration or `dt`, or a duration that is not a whole number of `dt`.
    pub fn through(
        poses: &[Vector3<f64>],
        durations: &[f64],
        profile: Profile,
        dt: f64,
    ) -> Result<Self, Error> {
        if poses.len() < 2 {
            return Err(Error::trajectory(
                "waypoints",
                "need a start and at least one more pose",
            ));
        }
        if durations.len() != poses.len() - 1 {
            return Err(Error::trajectory(
                "durations",
                format!(
                    "{} durations for {} moves",
                    durations.len(),
                    poses.len() - 1
                ),
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::trajectory(
                "dt",
                format!("must be positive, got {dt}"),
            ));
        }
        if let Some(k) = poses.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(Error::trajectory(
                format!("waypoints[{k}]"),
                "must be finite",
            ));
        }
        let steps = segment_steps(durations, dt)?;
        let segments = poses
            .windows(2)
            .zip(durations)
            .zip(steps)
            .map(|((w, &t), steps)| Segment {
                start: w[0],
                end: w[1],
                duration: t,
                steps,
            })
            .collect();
        Ok(Self::from_segments(segments, profile, dt))
    }

    fn from_segments(segments: Vec<Segment>, profile: Profile, dt: f64) -> Self {
        let mut starts = Vec::with_capacity(segments.len());
        let mut first_sample = Vec::with_capacity(segments.len());
        let (mut t, mut k) = (0.0, 0);
        for s in &segments {
            starts.push(t);
            first_sample.push(k);
            t += s.duration;
            k += s.steps;
        }
        Trajectory {
            segments,
            profile,
            dt,
            starts,
            first_sample,
        }
    }

    /// The paper's raster path (see [`Raster`]) sampled every `dt`.
    pub fn raster(r: &Raster, profile: Profile, dt: f64) -> Result<Self, Error> {
        let (lines, nh, nv) = raster_counts(r, dt)?;
        let x0 = r.centre.x - 0.5 * r.side;
        let y0 = r.centre.y - 0.5 * r.side;
        let mut segments = Vec::with_capacity(2 * lines);
        for k in 0..lines {
            let y = y0 + k as f64 * r.step;
            let (xa, xb) = if k % 2 == 0 {
                (x0, x0 + r.side)
            } else {
                (x0 + r.side, x0)
            };
            segments.push(Segment {
                start: Vector3::new(xa, y, r.phi),
                end: Vector3::new(xb, y, r.phi),
                duration: r.horizontal_duration,
                steps: nh,
            });
            segments.push(Segment {
                start: Vector3::new(xb, y, r.phi),
                end: Vector3::new(xb, y0 + (k + 1) as f64 * r.step, r.phi),
                duration: r.vertical_duration,
                steps: nv,
            });
        }
        Ok(Self::from_segments(segments, profile, dt))
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.segments.iter().map(|s| s.duration).sum()
    }

    /// Number of samples, both ends included.
    pub fn n_samples(&self) -> usize {
        self.segments.iter().map(|s| s.steps).sum::<usize>() + 1
    }

    /// Motion of segment `k` at local step `j` (exact on the sampling grid).
    #[inline]
    fn motion_in(&self, k: usize, u: f64) -> Motion {
        let s = &self.segments[k];
        let (p, dp, ddp) = self.profile.eval(u);
        let d = s.end - s.start;
        let inv_t = 1.0 / s.duration;
        Motion {
            pos: s.start + d * p,
            vel: d * (dp * inv_t),
            acc: d * (ddp * inv_t * inv_t),
        }
    }

    /// Motion at any time `t` (clamped to the trajectory's time span).
    pub fn eval(&self, t: f64) -> Motion {
        let k = match self.starts.binary_search_by(|s| s.total_cmp(&t)) {
            Ok(k) => k,
            Err(0) => 0,
            Err(k) => k - 1,
        }
        .min(self.segments.len() - 1);
        let u = ((t - self.starts[k]) / self.segments[k].duration).clamp(0.0, 1.0);
        self.motion_in(k, u)
    }

    /// Sample `index` (0 ≤ index < [`Trajectory::n_samples`]).
    pub fn sample(&self, index: usize) -> Sample {
        let k = match self.first_sample.binary_search(&index) {
            Ok(k) => k,
            Err(k) => k - 1,
        }
        .min(self.segments.len() - 1);
        let j = index - self.first_sample[k];
        let seg = &self.segments[k];
        Sample {
            index,
            time: self.starts[k] + j as f64 * self.dt,
            segment: k,
            boundary: j == 0 || j == seg.steps,
            motion: self.motion_in(k, j as f64 / seg.steps as f64),
        }
    }

    /// Iterates over every sample in order.
    pub fn samples(&self) -> Samples<'_> {
        Samples {
            traj: self,
            seg: 0,
            j: 0,
            index: 0,
            done: false,
        }
    }
}

/// Iterator over a trajectory's samples (see [`Trajectory::samples`]).
pub struct Samples<'a> {
    traj: &'a Trajectory,
    seg: usize,
    j: usize,
    index: usize,
    done: bool,
}

impl Iterator for Samples<'_> {
    type Item = Sample;

    #[inline(always)]
    fn next(&mut self) -> Option<Sample> {
        if self.done {
            return None;
        }
        let t = self.traj;
        let seg = &t.segments[self.seg];
        let last_seg = self.seg + 1 == t.segments.len();
        let s = Sample {
            index: self.index,
            time: t.starts[self.seg] + self.j as f64 * t.dt,
            segment: self.seg,
            boundary: self.j == 0 || self.j == seg.steps,
            motion: t.motion_in(self.seg, self.j as f64 / seg.steps as f64),
        };
        self.index += 1;
        self.j += 1;
        if self.j == seg.steps && !last_seg {
            self.seg += 1;
            self.j = 0;
        } else if self.j > seg.steps {
            self.done = true;
        }
        Some(s)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = if self.done {
            0
        } else {
            self.traj.n_samples() - self.index
        };
        (n, Some(n))
    }
}

/// A number for a message: plain when short, in exponent form when very large or small (never
/// hundreds of digits).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e9).contains(&a) || !a.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn positive(field: &str, v: f64) -> Result<f64, Error> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::trajectory(
            field,
            format!("must be a positive finite number, got {}", num(v)),
        ))
    }
}

/// Lines of a raster and steps per horizontal line and per vertical step, checked against the
/// model's hard bounds before anything is allocated.
fn raster_counts(r: &Raster, dt: f64) -> Result<(usize, usize, usize), Error> {
    positive("side", r.side)?;
    positive("step", r.step)?;
    positive("horizontal_duration", r.horizontal_duration)?;
    positive("vertical_duration", r.vertical_duration)?;
    positive("dt", dt)?;
    if !(r.centre.x.is_finite() && r.centre.y.is_finite()) {
        return Err(Error::trajectory("centre", "must be finite"));
    }
    if !r.phi.is_finite() {
        return Err(Error::trajectory("phi_deg", "must be finite"));
    }
    let lines_f = r.side / r.step;
    if !(lines_f >= 0.5) {
        return Err(Error::trajectory(
            "step",
            format!(
                "side / step = {} gives no line: the step must not exceed the side",
                num(lines_f)
            ),
        ));
    }
    if !(2.0 * lines_f <= MAX_SEGMENTS as f64) {
        return Err(Error::trajectory(
            "step",
            format!(
                "side / step = {} lines, more than the {} segments a trajectory may have",
                num(lines_f),
                MAX_SEGMENTS
            ),
        ));
    }
    let lines = lines_f.round();
    if (lines_f - lines).abs() > 1e-6 * lines_f.max(1.0) {
        return Err(Error::trajectory(
            "step",
            format!(
                "side / step = {} is not a whole number of lines",
                num(lines_f)
            ),
        ));
    }
    let lines = lines as usize;
    let nh = whole_steps("horizontal_duration", r.horizontal_duration, dt)?;
    let nv = whole_steps("vertical_duration", r.vertical_duration, dt)?;
    let total = (lines as f64) * (nh as f64 + nv as f64);
    if !(total <= MAX_STEPS as f64) {
        return Err(Error::trajectory(
            "dt",
            format!(
                "the raster has {} sampling steps, more than the model's bound of {}",
                num(total),
                num(MAX_STEPS as f64)
            ),
        ));
    }
    Ok((lines, nh, nv))
}

/// Steps of each segment of a waypoint path, checked against the model's hard bounds.
fn segment_steps(durations: &[f64], dt: f64) -> Result<Vec<usize>, Error> {
    if durations.len() > MAX_SEGMENTS {
        return Err(Error::trajectory(
            "durations",
            format!(
                "{} moves, more than the {MAX_SEGMENTS} segments a trajectory may have",
                durations.len()
            ),
        ));
    }
    let mut total = 0usize;
    let mut out = Vec::with_capacity(durations.len());
    for (k, &t) in durations.iter().enumerate() {
        let n = whole_steps(&format!("durations[{k}]"), t, dt)?;
        total = total.saturating_add(n);
        if total > MAX_STEPS {
            return Err(Error::trajectory(
                "dt",
                format!(
                    "the path has more than the model's bound of {} sampling steps",
                    num(MAX_STEPS as f64)
                ),
            ));
        }
        out.push(n);
    }
    Ok(out)
}

fn whole_steps(field: &str, duration: f64, dt: f64) -> Result<usize, Error> {
    positive(field, duration)?;
    positive("dt", dt)?;
    let n = duration / dt;
    if !(n <= MAX_STEPS as f64) {
        return Err(Error::trajectory(
            field,
            format!(
                "{} s at dt = {} s is {} sampling steps, more than the model's bound of {}",
                num(duration),
                num(dt),
                num(n),
                num(MAX_STEPS as f64)
            ),
        ));
    }
    let r = n.round();
    if r < 1.0 || (n - r).abs() > 1e-6 {
        return Err(Error::trajectory(
            field,
            format!(
                "{} s is not a whole number of sampling steps dt = {} s",
                num(duration),
                num(dt)
            ),
        ));
    }
    Ok(r as usize)
}

/// The trajectory a scenario describes, before sampling.
#[derive(Clone, Debug, PartialEq)]
pub enum TrajectorySpec {
    /// The paper's raster path.
    Raster {
        /// Geometry, timing and orientation of the raster.
        raster: Raster,
        /// Segment time profile.
        profile: Profile,
        /// Sampling step (s).
        dt: f64,
    },
    /// Straight moves through poses `(x, y, φ)` (φ in radians).
    Segments {
        /// The poses, start first.
        poses: Vec<Vector3<f64>>,
        /// One duration per move (s).
        durations: Vec<f64>,
        /// Segment time profile.
        profile: Profile,
        /// Sampling step (s).
        dt: f64,
    },
}

impl TrajectorySpec {
    /// The size of the trajectory as written, with every check [`TrajectorySpec::build`] makes,
    /// without allocating anything proportional to it.
    pub fn plan(&self) -> Result<Plan, Error> {
        match self {
            TrajectorySpec::Raster { raster, dt, .. } => {
                let (lines, nh, nv) = raster_counts(raster, *dt)?;
                Ok(Plan {
                    segments: 2 * lines,
                    samples: lines * (nh + nv) + 1,
                    duration: lines as f64
                        * (raster.horizontal_duration + raster.vertical_duration),
                })
            }
            TrajectorySpec::Segments {
                poses,
                durations,
                dt,
                ..
            } => {
                if poses.len() < 2 {
                    return Err(Error::trajectory(
                        "waypoints",
                        "need a start and at least one more pose",
                    ));
                }
                if durations.len() != poses.len() - 1 {
                    return Err(Error::trajectory(
                        "durations",
                        format!(
                            "{} durations for {} moves",
                            durations.len(),
                            poses.len() - 1
                        ),
                    ));
                }
                if let Some(k) = poses.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
                    return Err(Error::trajectory(
                        format!("waypoints[{k}]"),
                        "must be finite",
                    ));
                }
                positive("dt", *dt)?;
                let steps = segment_steps(durations, *dt)?;
                Ok(Plan {
                    segments: durations.len(),
                    samples: steps.iter().sum::<usize>() + 1,
                    duration: durations.iter().sum(),
                })
            }
        }
    }

    /// Samples the trajectory as written.
    pub fn build(&self) -> Result<Trajectory, Error> {
        match self {
            TrajectorySpec::Raster {
                raster,
                profile,
                dt,
            } => Trajectory::raster(raster, *profile, *dt),
            TrajectorySpec::Segments {
                poses,
                durations,
                profile,
                dt,
            } => Trajectory::through(poses, durations, *profile, *dt),
        }
    }

    /// The same trajectory at constant orientation `phi` (rad): a raster's φ is replaced, a
    /// segment path is rotated in place (every waypoint's φ shifted by `phi` minus the first's).
    pub fn with_phi(&self, phi: f64) -> Self {
        let mut out = self.clone();
        match &mut out {
            TrajectorySpec::Raster { raster, .. } => raster.phi = phi,
            TrajectorySpec::Segments { poses, .. } => {
                let shift = phi - poses[0].z;
                for p in poses.iter_mut() {
                    p.z += shift;
                }
            }
        }
        out
    }

    /// The sampling step (s).
    pub fn dt(&self) -> f64 {
        match self {
            TrajectorySpec::Raster { dt, .. } | TrajectorySpec::Segments { dt, .. } => *dt,
        }
    }

    /// The platform orientation at the start (rad).
    pub fn phi(&self) -> f64 {
        match self {
            TrajectorySpec::Raster { raster, .. } => raster.phi,
            TrajectorySpec::Segments { poses, .. } => poses[0].z,
        }
    }
}
