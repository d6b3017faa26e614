//! The `[simulation]` section of a scenario: Rapier solver settings and agreement tolerances
//! for the closed-chain simulation (see `crate::simulation`).

use serde::Deserialize;

/// The section as written in the file (every field optional; defaults in [`SimulationSpec`]).
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileSimulation {}

/// Simulation settings and tolerances, defaults filled in.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SimulationSpec {}

impl FileSimulation {
    /// Fills in defaults and checks values; errors are `(field, reason)`.
    pub(crate) fn resolve(&self) -> Result<SimulationSpec, (String, String)> {
        Ok(SimulationSpec {})
    }
}
