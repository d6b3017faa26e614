//! Energy as the drives spend it: gear, motor, friction and amplifier losses on top of the
//! mechanical power of eq. (14), and the choice of torque split for actuation redundancy.
//!
//! The paper gives no drives; every value here is the user's. Per actuated base revolute `i`,
//! with the joint torque `τ` the mechanism needs ([`crate::dynamics`]) and the joint rate `ω`:
//!
//! - joint friction (viscous `b` and Coulomb `c`): the drive delivers `τ_out = τ + bω + c·sgn ω`,
//!   friction power `p_f = bω² + c|ω| ≥ 0`;
//! - gear of ratio `N` (motor turns per joint turn) and efficiency `η_g`: motor torque
//!   `τ_m = τ_out/(N η_g)` when the motor drives (`τ_out ω ≥ 0`), `τ_m = τ_out η_g / N` when the
//!   joint drives the motor; gear loss `p_g = τ_m N ω − τ_out ω ≥ 0`;
//! - motor of torque constant `k_t` and winding resistance `R`: current `i = τ_m/k_t`, copper
//!   (Joule) loss `p_cu = R i²` (with an ideal gear `R (τ_out/(k_t N))²`), electrical power at
//!   the terminals `p_e = τ_m N ω + p_cu`;
//! - amplifier of efficiency `η_a`: it draws `p_e/η_a` from the bus when `p_e ≥ 0` and returns
//!   `η_a p_e` when `p_e < 0`; the difference is its loss `p_a ≥ 0`;
//! - the supply ([`Regeneration`]): what reaches it of the regenerated power, the rest
//!   dissipated (a brake resistor) and counted as the regeneration loss `p_r ≥ 0`.
//!
//! At every sample `supply = Σ(τω + p_f + p_g + p_cu + p_a) + p_r` exactly (up to round-off).
//! Energies integrate the powers with the trapezoid rule over the uniform samples, as
//! [`crate::energy`] does. Actuated guides are held fixed (zero velocity, as in
//! [`crate::energy::actuator_powers`]): they carry no drive here.
//!
//! A motor's rotor (and the gear's input stage) of inertia `J` at the motor shaft turns at
//! `N θ̇` when the joint turns at `θ̇` (the base does not rotate; a guide only translates it), so
//! its kinetic energy `½ J N² θ̇²` is that of an inertia `N² J` turning with the proximal link
//! about its base joint. [`reflect_rotors`] adds `N² J` to each actuated proximal link's
//! inertia: the one effective mechanism the analytic model, the Lagrange cross-check and the
//! Rapier model all use (a scenario with `[drives]` stores it). The rotor's inertial torque is
//! then part of the joint torque `τ` and passes through the gear efficiency with the rest (a
//! rotor sits before the gear, so this slightly overstates the gear loss on it).
//!
//! With `R = 0`, ideal gears and amplifiers and no friction the supply power equals the
//! mechanical accounting with the same regeneration setting: [`Regeneration::Supply`] at
//! efficiency 1 ↔ [`crate::energy::Accounting::Net`], [`Regeneration::SharedBus`] ↔
//! [`crate::energy::Accounting::SharedBus`], [`Regeneration::None`] ↔
//! [`crate::energy::Accounting::NoRegeneration`].

use crate::data::Data;
use crate::dynamics;
use crate::error::{At, Error};
use crate::mechanism::Mechanism;
use crate::trajectory::Trajectory;
use nalgebra::DMatrix;

/// One actuator's gear, motor and joint friction. Every value is at the joint unless said.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    /// Gear ratio `N`: motor turns per joint turn (dimensionless, > 0).
    pub gear_ratio: f64,
    /// Gear efficiency `η_g` in (0, 1], the same in both directions of power flow.
    pub gear_efficiency: f64,
    /// Motor torque constant `k_t` (N·m/A, > 0).
    pub torque_constant: f64,
    /// Winding resistance `R` (Ω, ≥ 0).
    pub resistance: f64,
    /// Viscous friction coefficient `b` at the joint (N·m·s/rad, ≥ 0).
    pub viscous_friction: f64,
    /// Coulomb friction torque `c` at the joint (N·m, ≥ 0); zero at rest (`sgn 0 = 0`).
    pub coulomb_friction: f64,
    /// Amplifier efficiency `η_a` in (0, 1], the same in both directions of power flow.
    pub amplifier_efficiency: f64,
    /// Largest admissible joint torque `|τ|` (N·m) for [`Split::PeakLimited`]; `None`: unlimited.
    pub rated_torque: Option<f64>,
    /// Rotor inertia `J` at the motor shaft, gear input included (kg·m², ≥ 0); reflected to the
    /// joint as `N² J` by [`reflect_rotors`].
    pub rotor_inertia: f64,
}

impl Drive {
    /// An ideal drive: `N = 1`, `k_t = 1 N·m/A`, no resistance, friction or losses, unlimited.
    pub fn ideal() -> Self {
        Drive {
            gear_ratio: 1.0,
            gear_efficiency: 1.0,
            torque_constant: 1.0,
            resistance: 0.0,
            viscous_friction: 0.0,
            coulomb_friction: 0.0,
            amplifier_efficiency: 1.0,
            rated_torque: None,
            rotor_inertia: 0.0,
        }
    }

    /// Rotor inertia reflected to the joint, `N² J` (kg·m²).
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.rotor_inertia
    }

    /// Copper-loss weight `R/(k_t N)²` (Ω·A²/(N·m)² = W/(N·m)²): `p_cu = w τ²` for an ideal
    /// gear and no friction.
    pub fn copper_weight(&self) -> f64 {
        let k = self.torque_constant * self.gear_ratio;
        self.resistance / (k * k)
    }

    /// Checks every field's range; errors name the field (`prefix.field`).
    pub fn check(&self, prefix: &str) -> Result<(), Error> {
        let positive = [
            ("gear_ratio", self.gear_ratio),
            ("torque_constant", self.torque_constant),
        ];
        for (f, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::model(
                    format!("{prefix}.{f}"),
                    format!("must be positive, got {v}"),
                ));
            }
        }
        let unit = [
            ("gear_efficiency", self.gear_efficiency),
            ("amplifier_efficiency", self.amplifier_efficiency),
        ];
        for (f, v) in unit {
            if !(v > 0.0 && v <= 1.0) {
                return Err(Error::model(
                    format!("{prefix}.{f}"),
                    format!("must lie in (0, 1], got {v}"),
                ));
            }
        }
        let non_negative = [
            ("resistance", self.resistance),
            ("viscous_friction", self.viscous_friction),
            ("coulomb_friction", self.coulomb_friction),
            ("rotor_inertia", self.rotor_inertia),
        ];
        for (f, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::model(
                    format!("{prefix}.{f}"),
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        if let Some(v) = self.rated_torque {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::model(
                    format!("{prefix}.rated_torque"),
                    format!("must be positive, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Where regenerated power goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Regeneration {
    /// The drives share a DC bus that feeds regenerated power back to the supply, which
    /// recovers the given fraction of it (efficiency in [0, 1]).
    Supply {
        /// Fraction of the bus's returned power the supply recovers.
        efficiency: f64,
    },
    /// The drives share a DC bus and exchange power over it; a surplus is burnt in a brake
    /// resistor.
    SharedBus,
    /// Each drive burns its own regenerated power (no shared bus).
    None,
}

impl Regeneration {
    /// Name as written in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Regeneration::Supply { .. } => "supply",
            Regeneration::SharedBus => "shared_bus",
            Regeneration::None => "none",
        }
    }
}

/// How the torques of a redundantly actuated machine are split (a non-redundant machine has
/// one solution; every split gives it, [`Split::PeakLimited`] then only checks the limits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Minimum `Σ τ_i²`, the paper's split.
    MinimumNorm,
    /// Weighted minimum norm `Σ w_i τ_i²` with `w_i = R_i/(k_t,i N_i)²`: minimum copper loss
    /// for unlike motors (ideal gears, friction aside). Needs `R_i > 0` on every actuator.
    Weighted,
    /// [`Split::Weighted`] subject to `|τ_i| ≤ τ_rated,i`, solved exactly on the null-space
    /// line; at most one redundant actuator. Fails naming the sample when no split fits.
    PeakLimited,
}

impl Split {
    /// All splits, in a fixed order.
    pub const ALL: [Split; 3] = [Split::MinimumNorm, Split::Weighted, Split::PeakLimited];

    /// Name as written in a scenario file.
    pub fn name(self) -> &'static str {
        match self {
            Split::MinimumNorm => "minimum_norm",
            Split::Weighted => "weighted",
            Split::PeakLimited => "peak_limited",
        }
    }

    /// Parses a name written by [`Split::name`].
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|x| x.name() == s)
    }
}

/// The drives of one machine: one [`Drive`] per actuated base revolute, in leg order.
#[derive(Clone, Debug, PartialEq)]
pub struct Drives {
    /// One drive per actuated base revolute, in leg order.
    pub actuators: Vec<Drive>,
    /// Where regenerated power goes.
    pub regeneration: Regeneration,
    /// The redundancy split.
    pub split: Split,
}

impl Drives {
    /// Checks the drives against `model`: RRR legs actuated at the base (others are refused),
    /// one drive per actuated base revolute, every value in range.
    pub fn check(&self, model: &Mechanism) -> Result<(), Error> {
        if let Some(i) = model.legs.iter().position(|l| !l.is_base_actuated_rrr()) {
            let leg = &model.legs[i];
            return Err(Error::model(
                format!("legs[{i}]"),
                format!(
                    "drives model motors on RRR legs' base revolutes; this leg is {} actuated at \
                     joint {}",
                    leg.kind.name(),
                    leg.actuated_joint
                ),
            ));
        }
        let n_act = model.actuated_legs().count();
        if self.actuators.len() != n_act {
            return Err(Error::model(
                "drives.actuators",
                format!(
                    "{} drives for {} actuated legs: give one per actuated leg",
                    self.actuators.len(),
                    n_act
                ),
            ));
        }
        for (k, d) in self.actuators.iter().enumerate() {
            d.check(&format!("drives.actuators[{k}]"))?;
        }
        if let Regeneration::Supply { efficiency } = self.regeneration {
            if !(0.0..=1.0).contains(&efficiency) {
                return Err(Error::model(
                    "drives.regeneration_efficiency",
                    format!("must lie in [0, 1], got {efficiency}"),
                ));
            }
        }
        Ok(())
    }
}

/// The effective mechanism of `model` driven by `drives`: each actuated proximal link's
/// inertia raised by its drive's reflected rotor inertia `N² J` ([`Drive::reflected_inertia`];
/// added to the inertia about the centre of mass, so the inertia about the base joint rises by
/// the same amount and the mass and centre of mass are unchanged). Drives are matched to the
/// actuated legs in leg order; a model without rotor inertia comes back unchanged.
pub fn reflect_rotors(model: &Mechanism, drives: &Drives) -> Mechanism {
    let mut m = model.clone();
    let act: Vec<usize> = model.actuated_legs().collect();
    for (&leg, d) in act.iter().zip(&drives.actuators) {
        m.legs[leg].proximal.inertia += d.reflected_inertia();
    }
    m
}

/// Power (W) of one actuator's parts at one sample; every loss is ≥ 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Parts {
    /// Mechanical power `τω` the mechanism takes (signed).
    pub mechanical: f64,
    /// Joint friction `bω² + c|ω|`.
    pub friction: f64,
    /// Gear loss.
    pub gear: f64,
    /// Copper loss `R i²`.
    pub copper: f64,
    /// Amplifier loss.
    pub amplifier: f64,
}

impl Parts {
    /// The power the amplifier draws from the bus (signed): the sum of the parts.
    pub fn electrical(&self) -> f64 {
        self.mechanical + self.friction + self.gear + self.copper + self.amplifier
    }

    fn add_scaled(&mut self, o: &Parts, w: f64) {
        self.mechanical += w * o.mechanical;
        self.friction += w * o.friction;
        self.gear += w * o.gear;
        self.copper += w * o.copper;
        self.amplifier += w * o.amplifier;
    }
}

/// One actuator at one sample: its power parts, motor current (A) and motor torque (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorPower {
    /// Power of each part (W).
    pub parts: Parts,
    /// Motor current `i = τ_m/k_t` (A).
    pub current: f64,
    /// Motor shaft torque `τ_m` (N·m).
    pub motor_torque: f64,
}

/// One actuator's drive chain at joint torque `tau` (N·m) and joint rate `omega` (rad/s).
pub fn actuator_power(d: &Drive, tau: f64, omega: f64) -> ActuatorPower {
    let sgn = if omega > 0.0 {
        1.0
    } else if omega < 0.0 {
        -1.0
    } else {
        0.0
    };
    let tau_f = d.viscous_friction * omega + d.coulomb_friction * sgn;
    let tau_out = tau + tau_f;
    let p_out = tau_out * omega;
    let n = d.gear_ratio;
    let tau_m = if p_out >= 0.0 {
        tau_out / (n * d.gear_efficiency)
    } else {
        tau_out * d.gear_efficiency / n
    };
    let p_shaft = tau_m * n * omega;
    let current = tau_m / d.torque_constant;
    let copper = d.resistance * current * current;
    let p_e = p_shaft + copper;
    let p_bus = if p_e >= 0.0 {
        p_e / d.amplifier_efficiency
    } else {
        p_e * d.amplifier_efficiency
    };
    ActuatorPower {
        parts: Parts {
            mechanical: tau * omega,
            friction: tau_f * omega,
            gear: p_shaft - p_out,
            copper,
            amplifier: p_bus - p_e,
        },
        current,
        motor_torque: tau_m,
    }
}

/// The supply's power at one sample: what it delivers (signed) and what the regeneration
/// setting dissipates, from each drive's bus power `p_bus` (W).
pub fn supply_power(regeneration: Regeneration, bus_powers: &[f64]) -> (f64, f64) {
    match regeneration {
        Regeneration::None => {
            let drawn: f64 = bus_powers.iter().map(|&p| p.max(0.0)).sum();
            let dumped: f64 = bus_powers.iter().map(|&p| (-p).max(0.0)).sum();
            (drawn, dumped)
        }
        Regeneration::SharedBus => {
            let p: f64 = bus_powers.iter().sum();
            if p >= 0.0 {
                (p, 0.0)
            } else {
                (0.0, -p)
            }
        }
        Regeneration::Supply { efficiency } => {
            let p: f64 = bus_powers.iter().sum();
            if p >= 0.0 {
                (p, 0.0)
            } else {
                (efficiency * p, (1.0 - efficiency) * -p)
            }
        }
    }
}

/// Every drive's power and the supply's at one sample, from the actuated legs' joint torques
/// `torques` (N·m) and rates `rates` (rad/s), one per drive in leg order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SamplePower {
    /// One per drive.
    pub actuators: Vec<ActuatorPower>,
    /// Power the supply delivers (W, negative when it takes power back).
    pub supply: f64,
    /// Regenerated power dissipated instead of returned (W, ≥ 0).
    pub regeneration_loss: f64,
}

/// [`SamplePower`] of `drives` at joint torques `torques` and rates `rates` (one per drive).
pub fn sample_power(drives: &Drives, torques: &[f64], rates: &[f64]) -> SamplePower {
    let actuators: Vec<ActuatorPower> = drives
        .actuators
        .iter()
        .zip(torques.iter().zip(rates))
        .map(|(d, (&t, &w))| actuator_power(d, t, w))
        .collect();
    let bus: Vec<f64> = actuators.iter().map(|a| a.parts.electrical()).collect();
    let (supply, regeneration_loss) = supply_power(drives.regeneration, &bus);
    SamplePower {
        actuators,
        supply,
        regeneration_loss,
    }
}

/// Energies (J) of one actuator along a trajectory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ActuatorEnergy {
    /// Leg index of the actuator.
    pub leg: usize,
    /// Energy of each part (J); `parts.electrical()` is what the amplifier drew from the bus.
    pub parts: Parts,
    /// Peak `|i|` (A).
    pub peak_current: f64,
    /// Peak `|τ|` at the joint (N·m), the split's.
    pub peak_torque: f64,
}

/// The `electrical` accounting of one trajectory run: supply energy and its breakdown.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElectricalTotals {
    /// Energy drawn from the supply (J), net of what it took back.
    pub supply: f64,
    /// Sum over the drives of each part (J).
    pub parts: Parts,
    /// Regenerated energy dissipated instead of returned (J).
    pub regeneration_loss: f64,
    /// One per drive, in leg order.
    pub actuators: Vec<ActuatorEnergy>,
    /// Kinetic energy at the first and last sample (J).
    pub kinetic: (f64, f64),
    /// Gravitational potential energy at the first and last sample (J).
    pub potential: (f64, f64),
    /// Number of samples.
    pub samples: usize,
}

impl ElectricalTotals {
    /// Sum of every loss (J): friction, gear, copper, amplifier and regeneration.
    pub fn losses(&self) -> f64 {
        let p = &self.parts;
        p.friction + p.gear + p.copper + p.amplifier + self.regeneration_loss
    }
}

/// Sets the actuator weights of `data` for `split` (unit weights for the minimum norm,
/// `R/(k_t N)²` otherwise). Errors name the actuator whose weight is not positive.
pub fn set_split_weights(model: &Mechanism, drives: &Drives, data: &mut Data) -> Result<(), Error> {
    let mut weights = vec![1.0; model.n_legs()];
    if drives.split != Split::MinimumNorm {
        for (k, (leg, d)) in model.actuated_legs().zip(&drives.actuators).enumerate() {
            let w = d.copper_weight();
            if !(w.is_finite() && w > 0.0) {
                return Err(Error::model(
                    format!("drives.actuators[{k}].resistance"),
                    format!("the {} split weighs actuators by R/(k_t N)², which must be positive: got {w} (leg {leg})", drives.split.name()),
                ));
            }
            weights[leg] = w;
        }
    }
    dynamics::set_weights(data, &weights)
}

/// The peak-limited split at one sample: moves the weighted minimum-norm torques `tau` (one per
/// leg) along the null space `null` (one row per leg, at most one column) to the point of least
/// `Σ w_i τ_i²` with every `|τ_i| ≤ limits[i]` (`None`: unlimited).
///
/// The weighted minimum-norm solution is `W`-orthogonal to the null space, so along the line
/// `τ + s n` the loss is `const + s² Σ w_i n_i²`: the optimum is `s = 0` clamped to the
/// interval where every limit holds. Errors (a reason without the sample) when the interval is
/// empty or the null space has more than one dimension.
pub fn peak_limited(
    tau: &mut [f64],
    null: &DMatrix<f64>,
    limits: &[Option<f64>],
) -> Result<(), String> {
    if null.ncols() > 1 {
        return Err(format!(
            "the peak-limited split handles one redundant actuator, the machine has {}",
            null.ncols()
        ));
    }
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, (&t, lim)) in tau.iter().zip(limits).enumerate() {
        let Some(r) = *lim else { continue };
        let n = if null.ncols() == 1 { null[(i, 0)] } else { 0.0 };
        if n.abs() <= 1e-12 {
            if t.abs() > r {
                return Err(format!(
                    "leg {i} needs |τ| = {:.6} N·m above its rated {r:.6} N·m whatever the split",
                    t.abs()
                ));
            }
            continue;
        }
        let (a, b) = ((-r - t) / n, (r - t) / n);
        lo = lo.max(a.min(b));
        hi = hi.min(a.max(b));
    }
    if !(lo <= hi) {
        return Err(format!("no split keeps every actuator within its rated torque (null-space interval [{lo:.6e}, {hi:.6e}] is empty)"));
    }
    let s = 0.0_f64.clamp(lo, hi);
    if s != 0.0 {
        for (i, t) in tau.iter_mut().enumerate() {
            *t += s * null[(i, 0)];
        }
    }
    Ok(())
}

/// Joint torques of every leg at the current sample of `data` under `drives.split`, after
/// [`dynamics::inverse_dynamics`] with the weights of [`set_split_weights`].
fn split_torques(
    model: &Mechanism,
    drives: &Drives,
    data: &Data,
    limits: &[Option<f64>],
    tau: &mut Vec<f64>,
) -> Result<(), String> {
    tau.clear();
    tau.extend_from_slice(&data.tau);
    if drives.split == Split::PeakLimited {
        let null = dynamics::torque_null_space(model, data);
        peak_limited(tau, &null, limits)?;
    }
    Ok(())
}

/// The joint torques (N·m, one per leg) of the first `samples` samples of `traj` under
/// `drives.split`: the series a simulation feeds and scores a split against. Errors name the
/// sample.
pub fn split_series(
    model: &Mechanism,
    traj: &Trajectory,
    samples: usize,
    drives: &Drives,
) -> Result<Vec<Vec<f64>>, Error> {
    drives.check(model)?;
    let mut data = Data::new(model);
    set_split_weights(model, drives, &mut data)?;
    let limits = rated_limits(model, drives);
    let mut out = Vec::with_capacity(samples.min(traj.n_samples()));
    for k in 0..samples.min(traj.n_samples()) {
        let s = traj.sample(k);
        let at = At {
            index: s.index,
            time: s.time,
        };
        dynamics::inverse_dynamics(model, &mut data, &s.motion).map_err(|e| e.at(at))?;
        let mut tau = Vec::with_capacity(model.n_legs());
        split_torques(model, drives, &data, &limits, &mut tau)
            .map_err(|r| Error::Invalid(format!("{} split at {at}: {r}", drives.split.name())))?;
        out.push(tau);
    }
    Ok(out)
}

/// Each leg's rated torque (`None`: unlimited or not actuated).
fn rated_limits(model: &Mechanism, drives: &Drives) -> Vec<Option<f64>> {
    let mut limits = vec![None; model.n_legs()];
    for (leg, d) in model.actuated_legs().zip(&drives.actuators) {
        limits[leg] = d.rated_torque;
    }
    limits
}

/// Integrates the `electrical` accounting along `traj`: the inverse dynamics at every sample
/// under `drives.split`, then [`sample_power`], trapezoid rule as [`crate::energy`]. Errors name
/// the sample. `data`'s actuator weights are set by the split (see [`set_split_weights`]).
pub fn trajectory_electrical(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    drives: &Drives,
) -> Result<ElectricalTotals, Error> {
    data.check(model)?;
    drives.check(model)?;
    set_split_weights(model, drives, data)?;
    let act: Vec<usize> = model.actuated_legs().collect();
    let limits = rated_limits(model, drives);
    let mut out = ElectricalTotals {
        actuators: act
            .iter()
            .map(|&leg| ActuatorEnergy {
                leg,
                ..Default::default()
            })
            .collect(),
        samples: traj.n_samples(),
        ..Default::default()
    };
    let last = traj.n_samples() - 1;
    let (mut tau, mut torques, mut rates) = (Vec::new(), Vec::new(), Vec::new());
    for s in traj.samples() {
        let at = At {
            index: s.index,
            time: s.time,
        };
        dynamics::inverse_dynamics(model, data, &s.motion).map_err(|e| e.at(at))?;
        split_torques(model, drives, data, &limits, &mut tau)
            .map_err(|r| Error::Invalid(format!("{} split at {at}: {r}", drives.split.name())))?;
        torques.clear();
        rates.clear();
        torques.extend(act.iter().map(|&i| tau[i]));
        rates.extend(act.iter().map(|&i| data.legs[i].theta_dot));
        let p = sample_power(drives, &torques, &rates);
        let w = if s.index == 0 || s.index == last {
            0.5 * traj.dt
        } else {
            traj.dt
        };
        out.supply += w * p.supply;
        out.regeneration_loss += w * p.regeneration_loss;
        for ((a, e), &t) in p
            .actuators
            .iter()
            .zip(out.actuators.iter_mut())
            .zip(&torques)
        {
            e.parts.add_scaled(&a.parts, w);
            out.parts.add_scaled(&a.parts, w);
            e.peak_current = e.peak_current.max(a.current.abs());
            e.peak_torque = e.peak_torque.max(t.abs());
        }
        if s.index == 0 || s.index == last {
            let k = dynamics::kinetic_energy(model, data, &s.motion.vel, s.motion.pos.z);
            let u = dynamics::potential_energy(model, data, &s.motion.pos);
            if s.index == 0 {
                (out.kinetic.0, out.potential.0) = (k, u);
            } else {
                (out.kinetic.1, out.potential.1) = (k, u);
            }
        }
    }
    Ok(out)
}
