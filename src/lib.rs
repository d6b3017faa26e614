//! # pkm-harness
//!
//! A validation harness for the dynamics and energy use of planar parallel kinematic machines
//! (PKMs), after Gómez Ruiz, Fontes and da Silva, *The Impact of Kinematic and Actuation
//! Redundancy on the Energy Efficiency of Planar Parallel Kinematic Machines*.
//!
//! Layers, each importing only those before it:
//! 1. the analytic model — [`mechanism`], [`data`], [`kinematics`] (eq. 1–12), [`dynamics`]
//!    (eq. 13), [`lagrange`] (an independent second formulation), [`trajectory`], [`energy`]
//!    (eq. 14–16), [`sweep`], [`optimum`] (energy-optimal φ, δ) — and the [`scenario`] loader;
//! 2. engine adapters (Rapier simulation, parry collisions);
//! 3. agreement (compares plain results);
//! 4. [`report`] (renders; [`report::validate`] is the `validate` command);
//! 5. `xtask` (the command line).

// Checks are written `!(x >= bound)` on purpose: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod agreement;
pub mod calibration;
pub mod collision;
pub mod data;
pub mod dynamics;
pub mod energy;
pub mod error;
pub mod kinematics;
pub mod lagrange;
pub mod mechanism;
pub mod optimum;
pub mod report;
pub mod scenario;
pub mod simulation;
pub mod sweep;
pub mod tables;
pub mod trajectory;

pub use data::Data;
pub use error::{Error, Result};
pub use kinematics::Motion;
pub use mechanism::Mechanism;
