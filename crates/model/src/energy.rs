//! Actuator power and energy (paper eq. 14–16) along a trajectory, with the accounting explicit.
//!
//! Eq. (14) sums `f_j v_j` over linear and `τ_i ω_i` over rotary actuators. Whether negative
//! (regenerated) power is credited is not said in the paper, so every total is computed under
//! four accountings ([`Accounting`]). Totals integrate the power with the **trapezoid rule**
//! over the uniform samples; eq. (16)'s per-sample energy `E(n) = P(n)·Δt` is what the per-sample
//! maps show. On rest-to-rest segments both rules agree to `O(Δt²)`.

use crate::chain::GuideProfile;
use crate::data::Data;
use crate::dynamics;
use crate::error::{At, Error};
use crate::mechanism::Mechanism;
use crate::trajectory::{Sample, Trajectory};

/// How the actuators' powers `p_k` are turned into the power drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Accounting {
    /// Signed net power `Σ p_k`: regeneration fully credited. Over a rest-to-rest motion without
    /// gravity it integrates to zero (work–energy theorem).
    Net,
    /// Absolute power `Σ |p_k|`: braking costs as much as driving.
    Absolute,
    /// Per-actuator no regeneration `Σ max(p_k, 0)`: braking is free but recovers nothing.
    NoRegeneration,
    /// Shared DC bus `max(Σ p_k, 0)`: actuators exchange power, the supply recovers nothing.
    SharedBus,
}

impl Accounting {
    /// All accountings, in a fixed order (the index of [`Energies`]).
    pub const ALL: [Accounting; 4] = [
        Accounting::Net,
        Accounting::Absolute,
        Accounting::NoRegeneration,
        Accounting::SharedBus,
    ];

    /// Name as written in a scenario file and a report.
    pub fn name(self) -> &'static str {
        match self {
            Accounting::Net => "net",
            Accounting::Absolute => "absolute",
            Accounting::NoRegeneration => "no_regeneration",
            Accounting::SharedBus => "shared_bus",
        }
    }

    /// Parses a name written by [`Accounting::name`].
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == s)
    }

    /// Position in [`Accounting::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// One value per [`Accounting`], indexed by [`Accounting::index`].
pub type Energies = [f64; 4];

/// Power drawn under every accounting from the actuators' powers `p_k` (W), eq. (14).
#[inline]
pub fn powers(actuator_powers: impl IntoIterator<Item = f64>) -> Energies {
    let (mut net, mut abs, mut pos) = (0.0, 0.0, 0.0);
    for p in actuator_powers {
        net += p;
        abs += p.abs();
        pos += p.max(0.0);
    }
    [net, abs, pos, net.max(0.0)]
}

/// Actuator powers at the last inverse-dynamics sample: `τ_i θ̇_i` for each actuated base
/// revolute (on the general path, [`crate::chain`], each actuated joint's effort times its rate
/// `q̇_a`, the further actuators of a leg with several after the legs', as
/// [`crate::mechanism::Mechanism::actuators`] orders them), then `f_k v_k` for each actuated
/// guide (`v_k = 0`: guides are held fixed).
pub fn actuator_powers<'a>(model: &'a Mechanism, data: &'a Data) -> impl Iterator<Item = f64> + 'a {
    let general = !model.is_base_actuated_rrr();
    let rotary = model
        .legs
        .iter()
        .zip(&data.legs)
        .zip(&data.tau)
        .zip(&data.chain)
        .filter(|(((l, _), _), _)| l.actuated)
        .map(move |(((l, st), &t), c)| {
            if general {
                t * c.qd[l.actuated_joint]
            } else {
                t * st.theta_dot
            }
        });
    let linear = model
        .legs
        .iter()
        .zip(&data.guide_force)
        .filter(|(l, _)| l.guide.as_ref().is_some_and(|g| g.actuated))
        // A fixed guide does not move: f·v = 0 (the paper neglects holding it, too).
        .map(|(_, &f)| f * 0.0);
    rotary
        .chain(crate::chain::extra_powers(model, data))
        .chain(linear)
}

/// Runs the inverse dynamics at every sample of `traj` and hands each sample and the filled
/// workspace to `visit`. Errors carry the sample index and time.
pub fn for_each_sample(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    mut visit: impl FnMut(&Sample, &Data),
) -> Result<(), Error> {
    data.check(model)?;
    for s in traj.samples() {
        dynamics::inverse_dynamics(model, data, &s.motion).map_err(|e| {
            e.at(At {
                index: s.index,
                time: s.time,
            })
        })?;
        visit(&s, data);
    }
    Ok(())
}

/// Totals of one trajectory run by the analytic model.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyTotals {
    /// Energy under each accounting (J), trapezoid rule.
    pub energy: Energies,
    /// Positive work of each actuator, `∫ max(τω, 0) dt` (J), one per leg.
    pub positive_work: Vec<f64>,
    /// Peak `|τ_i|` of each leg (N·m).
    pub peak_torque: Vec<f64>,
    /// Peak `|f|` each leg's guide holds (N).
    pub peak_guide_force: Vec<f64>,
    /// Kinetic energy at the first and last sample (J).
    pub kinetic: (f64, f64),
    /// Gravitational potential energy at the first and last sample (J).
    pub potential: (f64, f64),
    /// Smallest leg-singularity measure met (`|sin(β−θ)|`).
    pub min_leg_measure: f64,
    /// Smallest parallel-singularity measure met (normalised determinant).
    pub min_parallel_measure: f64,
    /// Number of samples.
    pub samples: usize,
}

/// `max(x, 0)`, NaN mapped to 0 as by `f64::max`, as one compare-and-select.
#[inline(always)]
fn pos_part(x: f64) -> f64 {
    if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// `*m = m.max(x)` for a non-NaN `*m` (a NaN `x` is ignored, as by `f64::max`).
#[inline(always)]
fn raise(m: &mut f64, x: f64) {
    if x > *m {
        *m = x;
    }
}

/// `*m = m.min(x)` for a non-NaN `*m` (a NaN `x` is ignored, as by `f64::min`).
#[inline(always)]
fn lower(m: &mut f64, x: f64) {
    if x < *m {
        *m = x;
    }
}

/// Integrates eq. (15) along `traj` under every accounting, by the batch kernel
/// ([`crate::batch`]) on the widest instruction set the processor has. The result is
/// [`trajectory_energy_scalar`]'s to the last bit; errors name the same sample.
pub fn trajectory_energy(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<EnergyTotals, Error> {
    crate::batch::trajectory_energy(model, traj, data)
}

/// [`trajectory_energy`] on the scalar path: [`dynamics::inverse_dynamics`] at every sample,
/// the reference the batch kernel is held to. A mechanism that is not
/// [`Mechanism::is_base_actuated_rrr`] takes [`crate::chain::trajectory_energy`] with its
/// guides held ([`held_profiles`]).
pub fn trajectory_energy_scalar(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
) -> Result<EnergyTotals, Error> {
    if !model.is_base_actuated_rrr() {
        return crate::chain::trajectory_energy(model, traj, &held_profiles(model, traj), data);
    }
    data.check(model)?;
    let n = model.n_legs();
    let dt = traj.dt;
    let last = traj.n_samples() - 1;
    let mut e = [0.0; 4];
    let mut pos_work = vec![0.0; n];
    let mut peak = vec![0.0_f64; n];
    let mut peak_f = vec![0.0_f64; n];
    let mut ke = (0.0, 0.0);
    let mut pe = (0.0, 0.0);
    let (mut min_leg, mut min_par) = (f64::INFINITY, f64::INFINITY);
    for_each_sample(model, traj, data, |s, d| {
        let w = if s.index == 0 || s.index == last {
            0.5 * dt
        } else {
            dt
        };
        // Eq. (14)'s powers under every accounting, then each leg's positive work and peaks.
        let p = powers(actuator_powers(model, d));
        let per_leg = pos_work
            .iter_mut()
            .zip(peak.iter_mut())
            .zip(peak_f.iter_mut());
        let state = d.legs.iter().zip(d.tau.iter().zip(&d.guide_force));
        for ((st, (&tau, &f)), ((pw, pk), pkf)) in state.zip(per_leg) {
            *pw += w * pos_part(tau * st.theta_dot);
            raise(pk, tau.abs());
            raise(pkf, f.abs());
        }
        for k in 0..4 {
            e[k] += w * p[k];
        }
        lower(&mut min_leg, d.leg_measure);
        lower(&mut min_par, d.parallel_measure);
        if s.index == 0 || s.index == last {
            let k = dynamics::kinetic_energy(model, d, &s.motion.vel, s.motion.pos.z);
            let u = dynamics::potential_energy(model, d, &s.motion.pos);
            if s.index == 0 {
                (ke.0, pe.0) = (k, u);
            } else {
                (ke.1, pe.1) = (k, u);
            }
        }
    })?;
    Ok(EnergyTotals {
        energy: e,
        positive_work: pos_work,
        peak_torque: peak,
        peak_guide_force: peak_f,
        kinetic: ke,
        potential: pe,
        min_leg_measure: min_leg,
        min_parallel_measure: min_par,
        samples: traj.n_samples(),
    })
}

/// One constant [`GuideProfile`] per guide of `model` (in leg order) at its own offset,
/// lasting `traj`'s duration: the guides held, as the fast paths assume.
pub fn held_profiles(model: &Mechanism, traj: &Trajectory) -> Vec<GuideProfile> {
    let t = traj.duration();
    model
        .legs
        .iter()
        .filter_map(|l| l.guide.as_ref())
        .map(|g| GuideProfile::constant(g.offset, t))
        .collect()
}

/// Eq. (16)'s per-sample energy `E(n) = P(n)·Δt` (J) at every sample, with the platform
/// position, under one accounting: `(x, y, E)` rows for the paper's energy maps (Fig. 7–10).
pub fn energy_map(
    model: &Mechanism,
    traj: &Trajectory,
    data: &mut Data,
    accounting: Accounting,
) -> Result<Vec<(f64, f64, f64)>, Error> {
    let mut out = Vec::with_capacity(traj.n_samples());
    for_each_sample(model, traj, data, |s, d| {
        let p = powers(actuator_powers(model, d))[accounting.index()];
        out.push((s.motion.pos.x, s.motion.pos.y, p * traj.dt));
    })?;
    Ok(out)
}
