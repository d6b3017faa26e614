//! The Table-2 sweep: total energy of the raster path over a grid of orientations φ and guide
//! offsets δ, spread over all cores with rayon (results do not depend on the thread count: each
//! cell is computed independently and collected in grid order).

use crate::data::Data;
use crate::energy::{self, EnergyTotals};
use crate::error::Error;
use crate::scenario::Scenario;
use rayon::prelude::*;

/// One cell of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Platform orientation φ (rad).
    pub phi: f64,
    /// Guide offset δ (m), `None` for a mechanism without guides.
    pub delta: Option<f64>,
}

/// A cell and the analytic energies along the scenario's trajectory there.
#[derive(Clone, Debug, PartialEq)]
pub struct CellResult {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's Table-2 column, if any.
    pub paper_column: Option<String>,
    /// The cell.
    pub cell: Cell,
    /// Energies and peaks.
    pub totals: EnergyTotals,
}

/// Energies of one cell of `scenario`.
pub fn run_cell(scenario: &Scenario, cell: &Cell) -> Result<CellResult, Error> {
    let model = scenario.mechanism_at(cell.delta)?;
    let traj = scenario.trajectory.with_phi(cell.phi).build()?;
    let mut data = Data::new(&model);
    let totals = energy::trajectory_energy(&model, &traj, &mut data).map_err(|e| {
        Error::Invalid(format!(
            "{}: cell φ = {:.3}°{}: {e}",
            scenario.path.display(),
            cell.phi.to_degrees(),
            cell.delta
                .map(|d| format!(", δ = {d} m"))
                .unwrap_or_default()
        ))
    })?;
    Ok(CellResult {
        scenario: scenario.name.clone(),
        paper_column: scenario.paper_column.clone(),
        cell: cell.clone(),
        totals,
    })
}

/// The scenario's sweep grid, φ-major.
pub fn cells(scenario: &Scenario) -> Vec<Cell> {
    scenario
        .sweep_cells()
        .into_iter()
        .map(|(phi, delta)| Cell { phi, delta })
        .collect()
}

/// Every cell of every scenario's sweep, in parallel; results in scenario, then grid order.
pub fn run(scenarios: &[Scenario]) -> Result<Vec<CellResult>, Error> {
    let jobs: Vec<(&Scenario, Cell)> = scenarios
        .iter()
        .flat_map(|s| cells(s).into_iter().map(move |c| (s, c)))
        .collect();
    jobs.par_iter().map(|(s, c)| run_cell(s, c)).collect()
}

/// Every cell of every scenario's sweep, in parallel, each with its own outcome (a cell that is
/// unreachable or singular does not stop the others). In scenario, then grid order; the `usize`
/// is the scenario's index in `scenarios`.
pub fn run_each(scenarios: &[Scenario]) -> Vec<(usize, Cell, Result<CellResult, Error>)> {
    let jobs: Vec<(usize, Cell)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(k, s)| cells(s).into_iter().map(move |c| (k, c)))
        .collect();
    jobs.into_par_iter()
        .map(|(k, c)| {
            let r = run_cell(&scenarios[k], &c);
            (k, c, r)
        })
        .collect()
}
