//! The optional `[drives]` section of a scenario, or a drive-set file of the same fields at its
//! top level ([`load`]): gears, motors, joint friction, amplifiers, the regeneration setting and
//! the redundancy split of [`pkm_model::drives`].
//!
//! ```toml
//! [drives]
//! regeneration = "shared_bus"     # "supply", "shared_bus" or "none"
//! regeneration_efficiency = 0.9   # with "supply" only: fraction the supply recovers (default 1)
//! split = "minimum_norm"          # "minimum_norm", "weighted" or "peak_limited"
//! [drives.motor]                  # every actuator's drive
//! gear_ratio = 20.0               # motor turns per joint turn
//! torque_constant = 0.36          # N·m/A
//! resistance = 2.3                # Ω
//! rotor_inertia = 3e-5            # kg·m² at the motor shaft (optional, default 0)
//! [[drives.actuators]]            # optional: one per actuated leg, in leg order, each field
//! resistance = 1.2                # overriding `motor`'s
//! ```
//!
//! Without the section a scenario has no drives and every result is the mechanical one. With
//! it, the scenario's mechanism carries the drives' reflected rotor inertia
//! ([`pkm_model::drives::reflect_rotors`]); a drive set loaded beside a scenario is joined to
//! it the same way by [`attach`].

use crate::Scenario;
use pkm_model::drives::{reflect_rotors, Drive, Drives, Regeneration, Split};
use pkm_model::error::Error;
use pkm_model::mechanism::Mechanism;
use serde::Deserialize;
use std::path::Path;

/// One drive as written: every field optional, so an actuator's entry overrides `motor`'s.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileDrive {
    /// Gear ratio: motor turns per joint turn (dimensionless). Required.
    gear_ratio: Option<f64>,
    /// Gear efficiency in (0, 1] (dimensionless). Default 1.
    gear_efficiency: Option<f64>,
    /// Motor torque constant (N·m/A). Required.
    torque_constant: Option<f64>,
    /// Winding resistance (Ω). Required.
    resistance: Option<f64>,
    /// Viscous friction at the joint (N·m·s/rad). Default 0.
    viscous_friction: Option<f64>,
    /// Coulomb friction at the joint (N·m). Default 0.
    coulomb_friction: Option<f64>,
    /// Amplifier efficiency in (0, 1] (dimensionless). Default 1.
    amplifier_efficiency: Option<f64>,
    /// Largest joint torque for the peak-limited split (N·m). Default: unlimited.
    rated_torque: Option<f64>,
    /// Rotor inertia at the motor shaft, gear input included (kg·m²). Default 0.
    rotor_inertia: Option<f64>,
}

impl FileDrive {
    /// `self`'s fields where given, else `base`'s.
    fn over(&self, base: &FileDrive) -> FileDrive {
        FileDrive {
            gear_ratio: self.gear_ratio.or(base.gear_ratio),
            gear_efficiency: self.gear_efficiency.or(base.gear_efficiency),
            torque_constant: self.torque_constant.or(base.torque_constant),
            resistance: self.resistance.or(base.resistance),
            viscous_friction: self.viscous_friction.or(base.viscous_friction),
            coulomb_friction: self.coulomb_friction.or(base.coulomb_friction),
            amplifier_efficiency: self.amplifier_efficiency.or(base.amplifier_efficiency),
            rated_torque: self.rated_torque.or(base.rated_torque),
            rotor_inertia: self.rotor_inertia.or(base.rotor_inertia),
        }
    }

    /// The drive, required fields checked and every value range-checked; errors are
    /// (field under `prefix`, reason).
    fn resolve(&self, prefix: &str) -> Result<Drive, (String, String)> {
        let need = |v: Option<f64>, f: &str| {
            v.ok_or_else(|| {
                (
                    format!("{prefix}.{f}"),
                    "missing: give it here or in `motor`".to_string(),
                )
            })
        };
        let d = Drive {
            gear_ratio: need(self.gear_ratio, "gear_ratio")?,
            gear_efficiency: self.gear_efficiency.unwrap_or(1.0),
            torque_constant: need(self.torque_constant, "torque_constant")?,
            resistance: need(self.resistance, "resistance")?,
            viscous_friction: self.viscous_friction.unwrap_or(0.0),
            coulomb_friction: self.coulomb_friction.unwrap_or(0.0),
            amplifier_efficiency: self.amplifier_efficiency.unwrap_or(1.0),
            rated_torque: self.rated_torque,
            rotor_inertia: self.rotor_inertia.unwrap_or(0.0),
        };
        d.check(prefix).map_err(|e| match e {
            Error::Model { field, reason } => (field, reason),
            other => (prefix.to_string(), other.to_string()),
        })?;
        Ok(d)
    }
}

/// The section (or a drive-set file) as written.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileDrives {
    /// Where regenerated power goes: "supply", "shared_bus" or "none". Required.
    regeneration: String,
    /// With "supply": the fraction of returned power the supply recovers, in [0, 1]
    /// (dimensionless). Default 1.
    regeneration_efficiency: Option<f64>,
    /// The redundancy split: "minimum_norm" (default), "weighted" or "peak_limited".
    split: Option<String>,
    /// Every actuator's drive.
    #[serde(default)]
    motor: FileDrive,
    /// Optional per-actuator overrides of `motor`, one per actuated leg in leg order.
    actuators: Option<Vec<FileDrive>>,
}

/// Resolves the section against `mechanism`; `None` stays `None`. Errors are (field under
/// `drives`, reason).
pub(crate) fn resolve(
    raw: Option<FileDrives>,
    mechanism: &Mechanism,
) -> Result<Option<Drives>, (String, String)> {
    let Some(raw) = raw else { return Ok(None) };
    let bad = |f: &str, r: String| (f.to_string(), r);
    let regeneration = match (raw.regeneration.as_str(), raw.regeneration_efficiency) {
        ("supply", eff) => {
            let efficiency = eff.unwrap_or(1.0);
            if !(0.0..=1.0).contains(&efficiency) {
                return Err(bad(
                    "regeneration_efficiency",
                    format!("must lie in [0, 1], got {efficiency}"),
                ));
            }
            Regeneration::Supply { efficiency }
        }
        (other, Some(_)) if other == "shared_bus" || other == "none" => {
            return Err(bad(
                "regeneration_efficiency",
                format!("applies to regeneration = \"supply\" only, not \"{other}\""),
            ))
        }
        ("shared_bus", None) => Regeneration::SharedBus,
        ("none", None) => Regeneration::None,
        (other, _) => {
            return Err(bad(
                "regeneration",
                format!("unknown setting `{other}`: use \"supply\", \"shared_bus\" or \"none\""),
            ))
        }
    };
    let split = match raw.split.as_deref() {
        None => Split::MinimumNorm,
        Some(s) => Split::parse(s).ok_or_else(|| {
            bad(
                "split",
                format!(
                    "unknown split `{s}`: use one of {}",
                    Split::ALL.map(|x| x.name()).join(", ")
                ),
            )
        })?,
    };
    let n_act = mechanism.actuated_legs().count();
    let actuators = match &raw.actuators {
        None => {
            let d = raw.motor.resolve("motor")?;
            vec![d; n_act]
        }
        Some(list) => {
            if list.len() != n_act {
                return Err(bad(
                    "actuators",
                    format!("{} entries for {n_act} actuated legs: give one per actuated leg, in leg order", list.len()),
                ));
            }
            let mut out = Vec::with_capacity(n_act);
            for (k, a) in list.iter().enumerate() {
                out.push(a.over(&raw.motor).resolve(&format!("actuators[{k}]"))?);
            }
            out
        }
    };
    Ok(Some(Drives {
        actuators,
        regeneration,
        split,
    }))
}

/// Reads a drive-set file (the `[drives]` fields at its top level) for `mechanism`. Errors name
/// the file and the field.
pub fn load(path: impl AsRef<Path>, mechanism: &Mechanism) -> Result<Drives, Error> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse(&text, &path.display().to_string(), mechanism)
}

/// A drive set from its text `text` (the `[drives]` fields at its top level) for `mechanism`;
/// `file` names it in errors, which name the field too.
pub fn parse(text: &str, file: &str, mechanism: &Mechanism) -> Result<Drives, Error> {
    let err = |field: String, reason: String| Error::Scenario {
        file: file.to_string(),
        field,
        reason,
    };
    let raw: FileDrives = toml::from_str(text).map_err(|e| {
        let (field, reason) = super::describe_toml_error(text, &e);
        err(field, reason)
    })?;
    match resolve(Some(raw), mechanism) {
        Ok(Some(d)) => Ok(d),
        Ok(None) => Err(err("(document)".into(), "no drives".into())),
        Err((f, r)) => Err(err(f, r)),
    }
}

/// `scenario` driven by `drives` (a drive set loaded beside it): the drives set and the
/// mechanism given their reflected rotor inertia, as if they were the scenario's `[drives]`
/// section. A scenario that has drives already is refused (its mechanism carries its own rotors).
pub fn attach(scenario: &Scenario, drives: Drives) -> Result<Scenario, Error> {
    if scenario.drives.is_some() {
        return Err(Error::Scenario {
            file: scenario.path.display().to_string(),
            field: "drives".into(),
            reason: "the scenario has its own drives: a drive set cannot be attached as well"
                .into(),
        });
    }
    drives.check(&scenario.mechanism)?;
    let mut sc = scenario.clone();
    sc.mechanism = reflect_rotors(&scenario.mechanism, &drives);
    sc.drives = Some(drives);
    Ok(sc)
}
