//! The `[collision]` section of a scenario: link shapes, layers and the orientation sweep
//! (see `crate::collision`).
//!
//! None of these values is in the paper, which only says that some orientations cannot be reached
//! "due to contact between links" and that "the links can be built at different levels of
//! altitude". Every field is optional; the defaults are documented on [`CollisionSpec`] and in the
//! commented `[collision]` block of each bundled scenario.

use pkm_model::mechanism::Mechanism;
use pkm_model::trajectory::num;
use serde::Deserialize;

/// The section as written in the file (every field optional; defaults in [`CollisionSpec`]).
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileCollision {
    proximal_width: Option<f64>,
    distal_width: Option<f64>,
    link_shape: Option<String>,
    corner_radius: Option<f64>,
    end_margin: Option<f64>,
    platform_margin: Option<f64>,
    proximal_layers: Option<Vec<u32>>,
    distal_layers: Option<Vec<u32>>,
    platform_layer: Option<u32>,
    phi_min_deg: Option<f64>,
    phi_max_deg: Option<f64>,
    phi_step_deg: Option<f64>,
    grid: Option<usize>,
    path_points: Option<usize>,
    min_leg_measure: Option<f64>,
    min_parallel_measure: Option<f64>,
    agreement_band: Option<f64>,
    distance_tolerance: Option<f64>,
    distance_window: Option<f64>,
    requested_phi_deg: Option<[f64; 2]>,
    max_layers: Option<usize>,
    guide_travel: Option<[f64; 2]>,
}

/// Planar shape of every link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkShape {
    /// The segment between the link's two joints, grown by half the link width (a stadium).
    Capsule,
    /// A rectangle of the link's width along the segment between its joints, extended by
    /// `end_margin` beyond each joint, with corners rounded by `corner_radius` (m).
    RoundedRectangle {
        /// Corner radius (m), `0 ≤ r < width/2`.
        corner_radius: f64,
        /// Length the rectangle extends beyond each joint (m), `≥ corner_radius`.
        end_margin: f64,
    },
}

/// Collision geometry and sweep settings, defaults filled in (SI units, radians).
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionSpec {
    /// Width of every proximal link (m). Default 0.05 m: a 0.4 m link of the paper's 7.0067 kg is
    /// about a 47 mm square steel bar.
    pub proximal_width: f64,
    /// Width of every distal link (m). Default 0.03 m: a 0.4 m aluminium bar of the paper's
    /// 1.1735 kg is about 33 mm square.
    pub distal_width: f64,
    /// Shape of the links. Default [`LinkShape::Capsule`].
    pub link_shape: LinkShape,
    /// The platform is the convex hull of its attachment points grown by this margin (m), i.e.
    /// the hull's Minkowski sum with a disc. Default 0.02 m (room around the joint pins).
    pub platform_margin: f64,
    /// Layer (height level) of each leg's proximal link (a missing entry is layer 0). Default:
    /// every body on layer 0.
    pub proximal_layers: Vec<u32>,
    /// Layer of each leg's distal link (a missing entry is layer 0).
    pub distal_layers: Vec<u32>,
    /// Layer of the platform. Default 0 (every body on one level: the machine as drawn).
    pub platform_layer: u32,
    /// Smallest orientation of the sweep (rad). Default −180°.
    pub phi_min: f64,
    /// Largest orientation of the sweep (rad). Default 180°.
    pub phi_max: f64,
    /// Orientation step (rad). Default 1°.
    pub phi_step: f64,
    /// Positions per side of the grid over the trajectory's square (corners included).
    /// Default 11 (a 20 mm pitch on the paper's 0.2 m square).
    pub grid: usize,
    /// Positions taken along the trajectory itself, evenly spaced in time. Default 200.
    pub path_points: usize,
    /// Smallest `|sin(β_i − θ_i)|` of any leg for a pose to count as non-singular
    /// ([`pkm_model::kinematics::Conditioning::leg`]). Default 0.05 (about 3° from a stretched or
    /// folded leg).
    pub min_leg_measure: f64,
    /// Smallest inverse condition number of the actuated `A`
    /// ([`pkm_model::kinematics::Conditioning::parallel`]) for a pose to count as non-singular.
    /// Default 0.02 (condition number 50).
    pub min_parallel_measure: f64,
    /// Distance band of contact (m): a (pose, pair) sample where the analytic and parry verdicts
    /// differ is accepted (and counted) when the analytic distance lies within ±band of 0.
    /// Default 1e-6 m, far below any build tolerance and far above rounding.
    pub agreement_band: f64,
    /// Largest accepted |analytic − parry| distance where both say the pair is apart (m).
    /// Default 1e-6 m.
    pub distance_tolerance: f64,
    /// parry's verdict comes from its intersection test at every sample; its distance query is
    /// run too where the analytic distance is within this window of contact (m), and compared
    /// with `distance_tolerance`. Default 0.01 m (distances far from contact decide nothing).
    pub distance_window: f64,
    /// Orientation range the layer search must make collision-free (rad). Default the paper's
    /// Table-2 grid, 0°…90°.
    pub requested_phi: [f64; 2],
    /// Largest number of layers the best-range search tries. Default 3.
    pub max_layers: usize,
    /// Extent of a linear guide's rail, as the lowest and highest offset δ it carries the base
    /// joint to (m; the offset as written is always inside). Default [−0.3, 0.3] m: the
    /// paper's off-line grid for the (P)RRR+2RRR (Table 2) takes δ up to ±0.3 m.
    pub guide_travel: [f64; 2],
}

impl Default for CollisionSpec {
    fn default() -> Self {
        CollisionSpec {
            proximal_width: 0.05,
            distal_width: 0.03,
            link_shape: LinkShape::Capsule,
            platform_margin: 0.02,
            proximal_layers: Vec::new(),
            distal_layers: Vec::new(),
            platform_layer: 0,
            phi_min: (-180.0f64).to_radians(),
            phi_max: 180.0f64.to_radians(),
            phi_step: 1.0f64.to_radians(),
            grid: 11,
            path_points: 200,
            min_leg_measure: 0.05,
            min_parallel_measure: 0.02,
            agreement_band: 1e-6,
            distance_tolerance: 1e-6,
            distance_window: 0.01,
            requested_phi: [0.0, 90.0f64.to_radians()],
            max_layers: 3,
            guide_travel: [-0.3, 0.3],
        }
    }
}

impl CollisionSpec {
    /// Layer of leg `i`'s proximal link.
    pub fn proximal_layer(&self, i: usize) -> u32 {
        self.proximal_layers.get(i).copied().unwrap_or(0)
    }

    /// Layer of leg `i`'s distal link.
    pub fn distal_layer(&self, i: usize) -> u32 {
        self.distal_layers.get(i).copied().unwrap_or(0)
    }

    /// The orientations of the sweep (rad): `phi_min`, `phi_min + step`, …, up to `phi_max`
    /// (included when the range is a whole number of steps, to 1e-9 of a step).
    pub fn phis(&self) -> Vec<f64> {
        let n = ((self.phi_max - self.phi_min) / self.phi_step + 1e-9).floor() as usize;
        (0..=n)
            .map(|k| self.phi_min + k as f64 * self.phi_step)
            .collect()
    }
}

fn positive(field: &str, v: f64) -> Result<f64, (String, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err((
            field.into(),
            format!("must be a positive finite number, got {}", num(v)),
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<f64, (String, String)> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err((
            field.into(),
            format!("must be a finite number ≥ 0, got {}", num(v)),
        ))
    }
}

impl FileCollision {
    /// Fills in defaults and checks values against the mechanism; errors are `(field, reason)`.
    pub(crate) fn resolve(&self, mechanism: &Mechanism) -> Result<CollisionSpec, (String, String)> {
        let d = CollisionSpec::default();
        let n = mechanism.n_legs();
        let proximal_width = positive(
            "proximal_width",
            self.proximal_width.unwrap_or(d.proximal_width),
        )?;
        let distal_width = positive("distal_width", self.distal_width.unwrap_or(d.distal_width))?;
        let link_shape = self.link_shape(0.5 * proximal_width.min(distal_width))?;
        let or =
            |field: &str, v: Option<f64>, default: f64| non_negative(field, v.unwrap_or(default));
        let platform_margin = or("platform_margin", self.platform_margin, d.platform_margin)?;
        let proximal_layers = layers("proximal_layers", &self.proximal_layers, n)?;
        let distal_layers = layers("distal_layers", &self.distal_layers, n)?;
        let (phi_min, phi_max, phi_step) = self.orientations(&d)?;
        let (grid, path_points) = self.positions(&d)?;
        let min_leg_measure = or("min_leg_measure", self.min_leg_measure, d.min_leg_measure)?;
        let min_parallel_measure = or(
            "min_parallel_measure",
            self.min_parallel_measure,
            d.min_parallel_measure,
        )?;
        let agreement_band = or("agreement_band", self.agreement_band, d.agreement_band)?;
        let distance_tolerance = or(
            "distance_tolerance",
            self.distance_tolerance,
            d.distance_tolerance,
        )?;
        let distance_window = or("distance_window", self.distance_window, d.distance_window)?;
        let requested_phi = self.requested_phi(&d, (phi_min, phi_max, phi_step))?;
        let max_layers = self.max_layers.unwrap_or(d.max_layers);
        if !(1..=8).contains(&max_layers) {
            return Err((
                "max_layers".into(),
                format!("must be between 1 and 8, got {max_layers}"),
            ));
        }
        let guide_travel = self.guide_travel.unwrap_or(d.guide_travel);
        if !guide_travel.iter().all(|v| v.is_finite()) || guide_travel[0] > guide_travel[1] {
            return Err((
                "guide_travel".into(),
                format!(
                    "must be two finite offsets (m), the lower first, got [{}, {}]",
                    num(guide_travel[0]),
                    num(guide_travel[1])
                ),
            ));
        }
        Ok(CollisionSpec {
            guide_travel,
            proximal_width,
            distal_width,
            link_shape,
            platform_margin,
            proximal_layers,
            distal_layers,
            platform_layer: self.platform_layer.unwrap_or(0),
            phi_min,
            phi_max,
            phi_step,
            grid,
            path_points,
            min_leg_measure,
            min_parallel_measure,
            agreement_band,
            distance_tolerance,
            distance_window,
            requested_phi,
            max_layers,
        })
    }

    /// The link shape; a rounded rectangle's corner radius must stay below `half_min`, half the
    /// narrowest link width (m), and its end margin at least the corner radius. The two
    /// rectangle fields are refused for capsules.
    fn link_shape(&self, half_min: f64) -> Result<LinkShape, (String, String)> {
        match self.link_shape.as_deref().unwrap_or("capsule") {
            "capsule" => {
                for (f, v) in [
                    ("corner_radius", self.corner_radius),
                    ("end_margin", self.end_margin),
                ] {
                    if v.is_some() {
                        return Err((
                            f.into(),
                            "applies to link_shape = \"rounded_rectangle\" only".into(),
                        ));
                    }
                }
                Ok(LinkShape::Capsule)
            }
            "rounded_rectangle" => {
                let corner_radius =
                    non_negative("corner_radius", self.corner_radius.unwrap_or(0.005))?;
                if corner_radius >= half_min {
                    return Err((
                        "corner_radius".into(),
                        format!(
                            "must be below half the narrowest link width ({half_min} m), got {}",
                            num(corner_radius)
                        ),
                    ));
                }
                let end_margin = non_negative("end_margin", self.end_margin.unwrap_or(half_min))?;
                if end_margin < corner_radius {
                    return Err((
                        "end_margin".into(),
                        format!(
                            "must be at least corner_radius ({corner_radius} m), got {}",
                            num(end_margin)
                        ),
                    ));
                }
                Ok(LinkShape::RoundedRectangle {
                    corner_radius,
                    end_margin,
                })
            }
            other => Err((
                "link_shape".into(),
                format!("unknown shape `{other}`: use \"capsule\" or \"rounded_rectangle\""),
            )),
        }
    }

    /// The sweep's `(φ_min, φ_max, step)` (rad, written in degrees): finite, a non-empty range,
    /// a positive step, at most a million orientations.
    fn orientations(&self, d: &CollisionSpec) -> Result<(f64, f64, f64), (String, String)> {
        let deg = |field: &str, v: Option<f64>, def: f64| -> Result<f64, (String, String)> {
            match v {
                None => Ok(def),
                Some(x) if x.is_finite() => Ok(x.to_radians()),
                Some(x) => Err((field.into(), format!("must be finite, got {}", num(x)))),
            }
        };
        let phi_min = deg("phi_min_deg", self.phi_min_deg, d.phi_min)?;
        let phi_max = deg("phi_max_deg", self.phi_max_deg, d.phi_max)?;
        if phi_max <= phi_min {
            return Err((
                "phi_max_deg".into(),
                "must be larger than phi_min_deg".into(),
            ));
        }
        let phi_step = deg("phi_step_deg", self.phi_step_deg, d.phi_step)?;
        if phi_step <= 0.0 {
            return Err(("phi_step_deg".into(), "must be positive".into()));
        }
        if (phi_max - phi_min) / phi_step > 1e6 {
            return Err((
                "phi_step_deg".into(),
                "gives more than a million orientations".into(),
            ));
        }
        Ok((phi_min, phi_max, phi_step))
    }

    /// Positions per side of the grid (2…1000) and along the path (at most a million).
    fn positions(&self, d: &CollisionSpec) -> Result<(usize, usize), (String, String)> {
        let grid = self.grid.unwrap_or(d.grid);
        if !(2..=1000).contains(&grid) {
            return Err((
                "grid".into(),
                format!("must be between 2 and 1000 positions per side, got {grid}"),
            ));
        }
        let path_points = self.path_points.unwrap_or(d.path_points);
        if path_points > 1_000_000 {
            return Err((
                "path_points".into(),
                format!("must be at most 1000000, got {path_points}"),
            ));
        }
        Ok((grid, path_points))
    }

    /// The requested range (rad, written in degrees): `[low, high]` with `low ≤ high`, inside the
    /// sweep `(φ_min, φ_max, step)` to 1e-9 of a step.
    fn requested_phi(
        &self,
        d: &CollisionSpec,
        (phi_min, phi_max, phi_step): (f64, f64, f64),
    ) -> Result<[f64; 2], (String, String)> {
        let requested_phi = match self.requested_phi_deg {
            None => d.requested_phi,
            Some([a, b]) => {
                if !(a.is_finite() && b.is_finite() && a <= b) {
                    return Err((
                        "requested_phi_deg".into(),
                        format!(
                            "must be [low, high] with low ≤ high, got [{}, {}]",
                            num(a),
                            num(b)
                        ),
                    ));
                }
                [a.to_radians(), b.to_radians()]
            }
        };
        let tol = 1e-9 * phi_step;
        if requested_phi[0] < phi_min - tol || requested_phi[1] > phi_max + tol {
            return Err((
                "requested_phi_deg".into(),
                format!(
                    "[{}, {}]° lies outside the sweep [{}, {}]°",
                    requested_phi[0].to_degrees(),
                    requested_phi[1].to_degrees(),
                    phi_min.to_degrees(),
                    phi_max.to_degrees()
                ),
            ));
        }
        Ok(requested_phi)
    }
}

/// One layer per leg (every leg on layer 0 when not given); an error naming `field` for a list of
/// the wrong length.
fn layers(field: &str, v: &Option<Vec<u32>>, n: usize) -> Result<Vec<u32>, (String, String)> {
    match v {
        None => Ok(vec![0; n]),
        Some(l) if l.len() == n => Ok(l.clone()),
        Some(l) => Err((
            field.into(),
            format!("{} layers for {n} legs: give one per leg", l.len()),
        )),
    }
}
