//! # pkm-harness
//!
//! A validation harness for the dynamics and energy use of planar parallel kinematic machines
//! (PKMs), after Gómez Ruiz, Fontes and da Silva, *The Impact of Kinematic and Actuation
//! Redundancy on the Energy Efficiency of Planar Parallel Kinematic Machines*.
//!
//! The layers are crates, each importing only those before it:
//! 1. [`model`] (`pkm-model`) — the analytic model (eq. 1–16), no I/O;
//! 2. [`scenario`] (`pkm-scenario`) — scenario files (TOML) and tables (CSV);
//! 3. [`engines`] (`pkm-engines`) — the Rapier simulation and the parry collision queries;
//! 4. [`agreement`] (`pkm-agreement`) — plain results turned into checks, and the calibration;
//! 5. [`report`] (`pkm-report`) — renders sections, figures and CSVs;
//! 6. this crate — [`validate()`], the pipeline that runs every stage and writes the report;
//! 7. `xtask` — the command line.
//!
//! A user needs the [`prelude`]; everything else is reached through the layer modules.
//!
//! **Architecture invariant:** this crate composes the layers; it computes nothing itself that a
//! layer below could own, and writes only through
//! [`scenario::tables::write_atomic`].

pub mod validate;

/// What a user of the harness needs, in one import (`use pkm_harness::prelude::*;`):
///
/// - load a scenario: [`Scenario::from_file`](prelude::Scenario::from_file), its model
///   [`Scenario::mechanism_at`](prelude::Scenario::mechanism_at) and path
///   `scenario.trajectory.build()`;
/// - inverse dynamics on states: [`inverse_dynamics`](prelude::inverse_dynamics) of a
///   [`Mechanism`] at a [`Motion`], the torques stored in
///   [`Data::tau`](prelude::Data::tau) (N·m), energy along a path with
///   [`trajectory_energy`](prelude::trajectory_energy);
/// - the Table-2 sweep: [`sweep`](prelude::sweep) (every cell of every scenario, in parallel);
/// - simulate: [`simulate`](prelude::simulate) (every run of a scenario) or one run with
///   [`RunBuilder`](prelude::RunBuilder);
/// - the link-collision sweep: [`sweep_collisions`](prelude::sweep_collisions);
/// - validate loaded scenarios: [`Suite::new`](prelude::Suite::new) and
///   [`validate_suite`] (or [`validate`](prelude::validate) on files);
/// - render the report: [`Report::write`](prelude::Report::write) into a folder.
pub mod prelude {
    pub use crate::validate::{validate, validate_suite, Suite, ValidateOptions, Validation};
    pub use nalgebra::Vector3;
    pub use pkm_agreement::paper::EnergyTable;
    pub use pkm_agreement::Check;
    pub use pkm_engines::collision::{validate_scenario as sweep_collisions, CollisionReport};
    pub use pkm_engines::simulation::{validate_scenario as simulate, RunBuilder, RunKind};
    pub use pkm_engines::simulation::{Run, SimulationReport};
    pub use pkm_model::dynamics::inverse_dynamics;
    pub use pkm_model::energy::{trajectory_energy, Accounting};
    pub use pkm_model::sweep::{run as sweep, CellResult};
    pub use pkm_model::{Data, Error, Mechanism, Motion, Result};
    pub use pkm_report::{Progress, Report, Silent};
    pub use pkm_scenario::Scenario;
}

/// Layer 1, the analytic model (eq. 1–16): mechanisms, kinematics, inverse dynamics, energy,
/// the Table-2 sweep and the optimum search; no I/O.
pub use pkm_model as model;

/// Layer 2, the inputs and outputs: scenario files (TOML), tables (CSV), atomic file output.
pub use pkm_scenario as scenario;

/// Layer 3, the engine adapters: the closed-chain Rapier simulation and the parry collision
/// queries.
pub use pkm_engines as engines;

/// Layer 4, the checks: every stage's plain results scored against tolerances and the paper,
/// and the calibration of the paper's machines.
pub use pkm_agreement as agreement;

/// Layer 5, the report: sections, tables, figures and CSVs rendered from computed results.
pub use pkm_report as report;

pub use validate::{validate, validate_suite, Suite, ValidateOptions, Validation};

// Short paths to the layers' modules, kept for the command line, the Python bindings and the
// tests that use them; the documented paths are the layer modules above and the prelude.
#[doc(hidden)]
pub use pkm_agreement::calibration;
#[doc(hidden)]
pub use pkm_engines::{collision, simulation};
#[doc(hidden)]
pub use pkm_model::{data, dynamics, energy, error, kinematics, lagrange, mechanism};
#[doc(hidden)]
pub use pkm_model::{optimum, sweep, trajectory};
#[doc(hidden)]
pub use pkm_model::{Data, Error, Mechanism, Motion, Result};
#[doc(hidden)]
pub use pkm_scenario::tables;
