//! The reusable workspace of the analytic algorithms (Pinocchio's `Data`).
//!
//! A [`Data`] is sized once for a [`Mechanism`]; the algorithms in [`crate::kinematics`] and
//! [`crate::dynamics`] fill it in place, so the per-sample hot loop allocates nothing.

use crate::error::Error;
use crate::mechanism::Mechanism;
use nalgebra::{Matrix3, Vector2, Vector3};

/// Per-leg kinematic and dynamic state at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LegState {
    /// Base joint `A_i` in the base frame (m), guide offset included (eq. 10).
    pub base: Vector2<f64>,
    /// Platform joint relative to the platform reference point, `R(φ) B̄_i` (m).
    pub r: Vector2<f64>,
    /// Platform joint `B_i` in the base frame (m).
    pub joint_b: Vector2<f64>,
    /// Elbow joint `M_i` in the base frame (m).
    pub elbow: Vector2<f64>,
    /// Unit vector along the proximal link, `(cos θ_i, sin θ_i)`.
    pub e_theta: Vector2<f64>,
    /// Unit vector along the distal link, `(cos β_i, sin β_i)` (eq. 6).
    pub e_beta: Vector2<f64>,
    /// `sin(β_i − θ_i)`: zero at a leg (type-1) singularity.
    pub sin_bt: f64,
    /// `cos(β_i − θ_i)`.
    pub cos_bt: f64,
    /// Row of the inverse Jacobian: `θ̇_i = j_theta · (ẋ, ẏ, φ̇)` (eq. 11: row `i` of `B⁻¹A`). On
    /// the general path ([`crate::chain`]) the actuated joint's row: `q̇_a = j_theta · (ẋ, ẏ, φ̇)`
    /// with the guides held.
    pub j_theta: Vector3<f64>,
    /// `β̇_i = j_beta · (ẋ, ẏ, φ̇)`.
    pub j_beta: Vector3<f64>,
    /// Proximal joint rate `θ̇_i` (rad/s).
    pub theta_dot: f64,
    /// Distal link rate `β̇_i` (rad/s).
    pub beta_dot: f64,
    /// Proximal joint acceleration `θ̈_i` (rad/s²).
    pub theta_ddot: f64,
    /// Distal link acceleration `β̈_i` (rad/s²).
    pub beta_ddot: f64,
    /// Generalised inertia/gravity force conjugate to `θ_i` (N·m), from eq. (13)'s `Ωp`.
    pub gen_theta: f64,
    /// Generalised inertia/gravity force conjugate to `β_i` (N·m).
    pub gen_beta: f64,
    /// Net inertia-minus-gravity force on the proximal link, `m₁(a_G − g)` (N).
    pub force_proximal: Vector2<f64>,
    /// Net inertia-minus-gravity force on the distal link, `m₂(a_G − g)` (N).
    pub force_distal: Vector2<f64>,
}

impl LegState {
    /// Proximal (actuated) joint angle `θ_i` in (−π, π] (eq. 5).
    pub fn theta(&self) -> f64 {
        self.e_theta.y.atan2(self.e_theta.x)
    }

    /// Distal link angle `β_i` in (−π, π] (eq. 7).
    pub fn beta(&self) -> f64 {
        self.e_beta.y.atan2(self.e_beta.x)
    }
}

/// Singularity thresholds applied by the algorithms (dimensionless measures, see
/// [`crate::kinematics::Conditioning`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Smallest admissible `|sin(β_i − θ_i)|` of any leg (on the general path, of
    /// [`crate::chain::LegPose::measure`]).
    pub leg: f64,
    /// Smallest admissible normalised determinant of the scaled `AᵀA` over the actuated legs.
    pub parallel: f64,
}

impl Default for Thresholds {
    /// `1e-6` for both: only (numerically) exact singularities are errors by default.
    fn default() -> Self {
        Thresholds {
            leg: 1e-6,
            parallel: 1e-6,
        }
    }
}

/// Workspace for one mechanism: make it with [`Data::new`] for the model it is used with (its
/// sizes and cached constants belong to that model; guide offsets may differ).
#[derive(Clone, Debug)]
pub struct Data {
    /// Per-leg state.
    pub legs: Vec<LegState>,
    /// Each leg's actuator effort: the torque of its base revolute (N·m) on the fast path, of its
    /// (first) actuated joint on the general path (N·m for a revolute, N for a prismatic); zero
    /// for unactuated legs. A leg with several actuated joints has its further actuators'
    /// efforts after the `n` legs' ([`Mechanism::actuators`] gives every slot's leg and joint).
    pub tau: Vec<f64>,
    /// Force each leg's guide must hold along its direction (N); zero for legs without a guide.
    pub guide_force: Vec<f64>,
    /// Generalised platform force `Jᵀτ` the actuators must supply (N, N, N·m), eq. (13).
    pub wrench: Vector3<f64>,
    /// Inverse actuator weights `1/w_i` for the weighted minimum-norm torque split, one per
    /// slot of [`Data::tau`].
    pub inv_weights: Vec<f64>,
    /// Scaled `ÃᵀÃ` over the actuated legs (parallel-singularity measure).
    pub ata: Matrix3<f64>,
    /// Normalised determinant `det(ÃᵀÃ) / (tr(ÃᵀÃ)/3)³` of the last sample, in [0, 1].
    pub parallel_measure: f64,
    /// Smallest `|sin(β_i − θ_i)|` of the last sample.
    pub leg_measure: f64,
    /// Singularity thresholds.
    pub thresholds: Thresholds,
    /// `(cos φ, sin φ)` of the last [`crate::kinematics::position`] call.
    pub rotation: (f64, f64),
    /// The φ that `rotation` belongs to (a raster holds φ constant: no trigonometry per sample).
    pub rotation_phi: f64,
    /// `1 /` [`Mechanism::length_scale`] of the model this workspace was made for.
    pub inv_length_scale: f64,
    /// Per-leg state of the general path ([`crate::chain`]), for legs of any kind; the fast
    /// RRR path leaves it untouched.
    pub chain: Vec<ChainLeg>,
}

/// One leg's state on the general path ([`crate::chain`]) at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChainLeg {
    /// Positions: joint coordinates, joints and bodies.
    pub pose: crate::chain::LegPose,
    /// Joint rates `q̇` (rad/s or m/s, as [`crate::mechanism::LegKind`]'s table).
    pub qd: [f64; 3],
    /// Joint accelerations `q̈` (rad/s² or m/s²).
    pub qdd: [f64; 3],
    /// Each joint's rate per unit platform rate with the guide held, `q̇_j = rows[j]·(ẋ, ẏ, φ̇)`
    /// (rad or m per m, m, rad): an actuated joint's row is its column of the actuation map,
    /// `Σ τ_a rows_a = ` [`Data::wrench`].
    pub rows: [Vector3<f64>; 3],
}

impl Data {
    /// A workspace sized for `model`, with unit actuator weights and default thresholds.
    pub fn new(model: &Mechanism) -> Self {
        let n = model.n_legs();
        let slots = model.n_effort_slots();
        Data {
            legs: vec![LegState::default(); n],
            tau: vec![0.0; slots],
            guide_force: vec![0.0; n],
            wrench: Vector3::zeros(),
            inv_weights: vec![1.0; slots],
            ata: Matrix3::zeros(),
            parallel_measure: 1.0,
            leg_measure: 1.0,
            thresholds: Thresholds::default(),
            rotation: (1.0, 0.0),
            rotation_phi: 0.0,
            inv_length_scale: 1.0 / model.length_scale(),
            chain: vec![ChainLeg::default(); n],
        }
    }

    /// Refuses a workspace made for another mechanism (Pinocchio's `data.check(model)`): its
    /// per-leg vectors must have one entry per leg of `model` and its cached length scale must
    /// be `model`'s. Guide offsets may differ (they change neither).
    pub fn check(&self, model: &Mechanism) -> Result<(), Error> {
        self.check_sizes(model)?;
        let inv_len = 1.0 / model.length_scale();
        if self.inv_length_scale != inv_len {
            return Err(Error::Invalid(format!(
                "workspace made for a mechanism of length scale {:.6} m used with `{}` of \
                 length scale {:.6} m (use `Data::new`)",
                1.0 / self.inv_length_scale,
                model.name,
                1.0 / inv_len
            )));
        }
        Ok(())
    }

    /// The size part of [`Data::check`], cheap enough for every sample of the per-sample
    /// algorithms.
    #[inline]
    pub(crate) fn check_sizes(&self, model: &Mechanism) -> Result<(), Error> {
        let n = model.n_legs();
        let slots = model.n_effort_slots();
        let sizes = [
            ("legs", self.legs.len(), n),
            ("tau", self.tau.len(), slots),
            ("guide_force", self.guide_force.len(), n),
            ("inv_weights", self.inv_weights.len(), slots),
        ];
        if let Some((field, len, want)) = sizes.iter().find(|(_, len, want)| len != want) {
            return Err(Error::Invalid(format!(
                "workspace field `{field}` has {len} entries but mechanism `{}` needs {want} \
                 ({n} legs, {slots} effort slots): the workspace was made for another mechanism \
                 (use `Data::new`)",
                model.name
            )));
        }
        Ok(())
    }

    /// `(cos φ, sin φ)`, recomputed only when φ differs from the last call's.
    #[inline(always)]
    pub fn rotation_for(&mut self, phi: f64) -> (f64, f64) {
        if phi != self.rotation_phi {
            let (s, c) = phi.sin_cos();
            self.rotation = (c, s);
            self.rotation_phi = phi;
        }
        self.rotation
    }

    /// Proximal joint angles `θ_i` of the last sample.
    pub fn thetas(&self) -> Vec<f64> {
        self.legs.iter().map(LegState::theta).collect()
    }
}
