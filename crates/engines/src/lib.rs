//! # pkm-engines
//!
//! Engine adapters: the closed-chain Rapier2D simulation driven by the analytic model
//! ([`simulation`]) and link-collision geometry computed in closed form and with parry2d
//! ([`collision`]).
//!
//! **Architecture invariant:** engines are reached only through this crate; it takes the model
//! and the scenario as plain data and returns measurements, never verdicts.

pub mod collision;
pub mod kinds;
pub mod multibody;
pub mod simulation;
