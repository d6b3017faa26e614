//! The Table-2 sweep: total energy of the raster path over a grid of orientations φ and guide
//! offsets δ, spread over all cores with rayon (results do not depend on the thread count: each
//! cell is computed independently and collected in grid order).

use crate::data::Data;
use crate::drives::{self, Drives, ElectricalTotals};
use crate::energy::{self, EnergyTotals};
use crate::error::Error;
use crate::mechanism::Mechanism;
use crate::trajectory::TrajectorySpec;
use rayon::prelude::*;

/// The grid of a Table-2-style sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// Platform orientations φ (rad).
    pub phi: Vec<f64>,
    /// Guide offsets δ (m), applied to every guide; empty for a mechanism without guides.
    pub delta: Vec<f64>,
}

impl SweepSpec {
    /// Every cell of the grid, φ-major: each φ with every δ, or with `None` when the grid has
    /// no offsets.
    pub fn cells(&self) -> Vec<Cell> {
        let deltas: Vec<Option<f64>> = if self.delta.is_empty() {
            vec![None]
        } else {
            self.delta.iter().copied().map(Some).collect()
        };
        self.phi
            .iter()
            .flat_map(|&phi| deltas.iter().map(move |&delta| Cell { phi, delta }))
            .collect()
    }
}

/// What a sweep needs to know of a study: its name, its grid, its trajectory and its mechanism
/// at a guide offset. A loaded scenario file is one (`pkm_scenario::Scenario`).
pub trait Study: Sync {
    /// Short name, for results and messages.
    fn name(&self) -> &str;
    /// Where the study came from (a file name), for messages.
    fn source(&self) -> String;
    /// The paper's Table-2 column this study stands for, if any.
    fn paper_column(&self) -> Option<&str>;
    /// The trajectory, at its written orientation.
    fn trajectory(&self) -> &TrajectorySpec;
    /// The grid of orientations and offsets.
    fn grid(&self) -> &SweepSpec;
    /// The mechanism with every guide at offset `delta` (m), or as written for `None`.
    fn mechanism_at(&self, delta: Option<f64>) -> Result<Mechanism, Error>;
    /// The drives, whose `electrical` accounting every cell then carries; `None` (the default):
    /// mechanical energies only.
    fn drives(&self) -> Option<&Drives> {
        None
    }
}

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
    /// The `electrical` accounting (supply energy and its parts) when the study has drives.
    pub electrical: Option<ElectricalTotals>,
}

/// Energies of one cell of `scenario`.
pub fn run_cell<S: Study + ?Sized>(scenario: &S, cell: &Cell) -> Result<CellResult, Error> {
    let model = scenario.mechanism_at(cell.delta)?;
    let traj = scenario.trajectory().with_phi(cell.phi).build()?;
    let mut data = Data::new(&model);
    let at_cell = |e: Error| {
        Error::Invalid(format!(
            "{}: cell φ = {:.3}°{}: {e}",
            scenario.source(),
            cell.phi.to_degrees(),
            cell.delta
                .map(|d| format!(", δ = {d} m"))
                .unwrap_or_default()
        ))
    };
    let totals = energy::trajectory_energy(&model, &traj, &mut data).map_err(at_cell)?;
    // The drives' split sets its own actuator weights: a fresh workspace.
    let electrical = scenario
        .drives()
        .map(|d| drives::trajectory_electrical(&model, &traj, &mut Data::new(&model), d))
        .transpose()
        .map_err(at_cell)?;
    Ok(CellResult {
        scenario: scenario.name().to_string(),
        paper_column: scenario.paper_column().map(str::to_string),
        cell: cell.clone(),
        totals,
        electrical,
    })
}

/// The study's sweep grid, φ-major.
pub fn cells<S: Study + ?Sized>(scenario: &S) -> Vec<Cell> {
    scenario.grid().cells()
}

/// Every cell of every scenario's sweep, in parallel; results in scenario, then grid order.
pub fn run<S: Study>(scenarios: &[S]) -> Result<Vec<CellResult>, Error> {
    let jobs: Vec<(&S, Cell)> = scenarios
        .iter()
        .flat_map(|s| cells(s).into_iter().map(move |c| (s, c)))
        .collect();
    jobs.par_iter().map(|(s, c)| run_cell(*s, c)).collect()
}
