//! # pkm-model
//!
//! The analytic model of planar parallel kinematic machines, after Gómez Ruiz, Fontes and
//! da Silva: the immutable [`Mechanism`] and its reusable workspace [`Data`], inverse kinematics
//! (eq. 1–10) and the Jacobian (eq. 11–12) in [`kinematics`], inverse dynamics by virtual work
//! (eq. 13) in [`dynamics`], an independent Lagrange-multiplier formulation in [`lagrange`],
//! trajectories in [`trajectory`], power and energy (eq. 14–16) in [`energy`] (its totals by the
//! batch kernel in [`batch`]), the Table-2
//! [`sweep`] and the energy-optimal orientation in [`optimum`].
//!
//! **Architecture invariant:** this crate knows nothing of files, engines or reports; its
//! functions take plain data and return plain data.

pub mod batch;
pub mod chain;
pub mod data;
pub mod drives;
pub mod dynamics;
pub mod energy;
pub mod error;
pub mod kinematics;
pub mod lagrange;
mod lanes;
pub mod mechanism;
pub mod optimum;
pub mod redundancy;
pub mod sweep;
pub mod trajectory;

pub use data::Data;
pub use error::{Error, Result};
pub use kinematics::Motion;
pub use mechanism::Mechanism;
