//! The `Scenario` class: a loaded scenario file and the batch functions on its mechanism.

use crate::batch;
use crate::py_err;
use crate::records;
use numpy::ndarray::{Array, ArrayD, IxDyn};
use numpy::{AllowTypeChange, PyArray, PyArrayLike2, PyUntypedArrayMethods};
use pkm_harness::scenario::{mjcf, Scenario};
use pkm_harness::sweep::{self, Cell};
use pkm_harness::{tables, Error, Mechanism};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// The bundled scenarios, compiled in so that `load("3rrr")` works wherever the package is
/// installed; a `scenarios/NAME.toml` in the working directory takes precedence, as for the
/// command line.
const BUNDLED: [(&str, &str); 5] = [
    ("3rrr", include_str!("../../../scenarios/3rrr.toml")),
    ("3prr", include_str!("../../../scenarios/3prr.toml")),
    ("3rpr", include_str!("../../../scenarios/3rpr.toml")),
    ("4rrr", include_str!("../../../scenarios/4rrr.toml")),
    (
        "prrr_2rrr",
        include_str!("../../../scenarios/prrr_2rrr.toml"),
    ),
];

/// Resolves a scenario argument as the command line does: an existing file, else
/// `scenarios/NAME.toml` in the working directory, else a bundled scenario of that name.
pub(crate) fn resolve(source: &Path) -> Result<Scenario, Error> {
    if source.is_file() {
        return Scenario::from_file(source);
    }
    let name = source.to_string_lossy();
    let named = Path::new("scenarios").join(format!("{name}.toml"));
    if named.is_file() {
        return Scenario::from_file(&named);
    }
    match BUNDLED.iter().find(|(n, _)| *n == name) {
        Some((_, text)) => Scenario::from_toml(text, &named),
        None => Err(Error::Invalid(format!(
            "scenario {name}: no such file, and no bundled scenario of that name"
        ))),
    }
}

/// Loads a scenario: a path to a TOML file, or a bundled name (`"3rrr"`, `"3prr"`, `"3rpr"`,
/// `"4rrr"`, `"prrr_2rrr"`). Raises `PkmError` naming the file, field and reason when it is malformed.
#[pyfunction]
pub fn load(source: PathBuf) -> PyResult<PyScenario> {
    Ok(PyScenario {
        sc: resolve(&source).map_err(py_err)?,
    })
}

/// The names of the bundled scenarios.
#[pyfunction]
pub fn bundled() -> Vec<&'static str> {
    BUNDLED.iter().map(|(n, _)| *n).collect()
}

/// Seconds spent in Rust on every state row, `repeats` times: the library's per-sample
/// inverse dynamics writing nothing out, or with `outputs=True` the batch kernel behind
/// `Scenario.inverse_dynamics` (angles and every output, no Python objects). The benchmark's
/// reference figures.
#[pyfunction]
#[pyo3(signature = (scenario, states, repeats = 1, outputs = false))]
pub fn time_inverse_dynamics(
    py: Python<'_>,
    scenario: &PyScenario,
    states: PyArrayLike2<'_, f64, AllowTypeChange>,
    repeats: usize,
    outputs: bool,
) -> PyResult<f64> {
    let rows = states_slice(&states, &[9])?;
    let model = &scenario.sc.mechanism;
    py.detach(|| batch::time_inverse_dynamics(model, &rows.0, repeats, outputs))
        .map_err(py_err)
}

/// A state array's rows as one contiguous slice (copied only when not C-contiguous), and its
/// width; the width must be one of `widths`.
fn states_slice<'a>(
    states: &'a PyArrayLike2<'_, f64, AllowTypeChange>,
    widths: &[usize],
) -> PyResult<(Cow<'a, [f64]>, usize)> {
    let shape = states.shape();
    if !widths.contains(&shape[1]) {
        let want: Vec<String> = widths.iter().map(|w| format!("N×{w}")).collect();
        return Err(py_err(Error::Invalid(format!(
            "states: expected an {} array (columns {}), got shape ({}, {})",
            want.join(" or "),
            batch::STATE_COLUMNS.join(", "),
            shape[0],
            shape[1]
        ))));
    }
    let v: Cow<'a, [f64]> = match states.as_slice() {
        Ok(s) => Cow::Borrowed(s),
        Err(_) => Cow::Owned(states.as_array().iter().copied().collect()),
    };
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(py_err(Error::Invalid(format!(
            "states row {}: column `{}` is not a finite number",
            k / shape[1],
            batch::STATE_COLUMNS[k % shape[1]]
        ))));
    }
    Ok((v, shape[1]))
}

/// A flat row-major vector as a numpy array of `shape`.
fn array<'py>(py: Python<'py>, shape: &[usize], v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let a: ArrayD<f64> = Array::from_shape_vec(IxDyn(shape), v)
        .map_err(|e| py_err(Error::Invalid(format!("array shape: {e}"))))?;
    Ok(PyArray::from_owned_array(py, a).into_any())
}

/// Energies of one cell: the fast path's sweep cell, or on the general path
/// [`pkm_harness::agreement::analytic::general_cell`] (the guides following the scenario's
/// δ(t)).
pub(crate) fn energy_cell(sc: &Scenario, cell: &Cell) -> Result<sweep::CellResult, Error> {
    if sc.needs_general_path() {
        pkm_harness::agreement::analytic::general_cell(sc, cell)
    } else {
        sweep::run_cell(sc, cell)
    }
}

/// A loaded scenario: its mechanism, trajectory, sweep grid and settings.
#[pyclass(name = "Scenario", module = "pkm_harness", frozen)]
pub struct PyScenario {
    pub(crate) sc: Scenario,
}

impl PyScenario {
    fn model(&self) -> &Mechanism {
        &self.sc.mechanism
    }
}

#[pymethods]
impl PyScenario {
    /// The scenario's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.sc.name
    }

    /// The file it was read from (a bundled scenario: `scenarios/NAME.toml`).
    #[getter]
    fn path(&self) -> String {
        self.sc.path.display().to_string()
    }

    /// The paper's Table-2 column it stands for, if any.
    #[getter]
    fn paper_column(&self) -> Option<&str> {
        self.sc.paper_column.as_deref()
    }

    /// Number of legs.
    #[getter]
    fn n_legs(&self) -> usize {
        self.model().n_legs()
    }

    /// Whether each leg is actuated (on its joint [`Self::actuated_joints`]).
    #[getter]
    fn actuated(&self) -> Vec<bool> {
        self.model().legs.iter().map(|l| l.actuated).collect()
    }

    /// Each leg's joint string from the base to the platform: `"RRR"`, `"PRR"`, `"RPR"` or
    /// `"RRP"`.
    #[getter]
    fn leg_kinds(&self) -> Vec<&'static str> {
        self.model().legs.iter().map(|l| l.kind.name()).collect()
    }

    /// Each leg's actuated joint (0-based from the base; the index into `q`), `None` for an
    /// unactuated leg.
    #[getter]
    fn actuated_joints(&self) -> Vec<Option<usize>> {
        let legs = &self.model().legs;
        legs.iter()
            .map(|l| l.actuated.then_some(l.actuated_joint))
            .collect()
    }

    /// Whether the scenario takes the general path (a leg that is not a base-actuated RRR leg,
    /// or a guide that moves), where `tau` holds forces (N) for sliders.
    #[getter]
    fn general(&self) -> bool {
        self.sc.needs_general_path()
    }

    /// Indices (0-based) of the legs on a linear guide; the columns of `guide_force`.
    #[getter]
    fn guided(&self) -> Vec<usize> {
        self.model().guided_legs().collect()
    }

    /// The guide offsets δ (m), one per guide.
    #[getter]
    fn guide_offsets(&self) -> Vec<f64> {
        self.model().guide_offsets()
    }

    /// The primary energy accounting the scenario names.
    #[getter]
    fn accounting(&self) -> &'static str {
        self.sc.accounting.name()
    }

    /// A copy with every guide at offset `delta` (m).
    fn with_guide_offset(&self, delta: f64) -> PyResult<PyScenario> {
        let mut sc = self.sc.clone();
        sc.mechanism = sc.mechanism_at(Some(delta)).map_err(py_err)?;
        Ok(PyScenario { sc })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, legs={}, path={:?})",
            self.sc.name,
            self.model().n_legs(),
            self.path()
        )
    }

    /// Inverse dynamics (eq. 11–13) of an N×9 array of platform states.
    #[pyo3(signature = (states))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        states: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (rows, _) = states_slice(&states, &[9])?;
        let model = self.model();
        let d = py
            .detach(|| batch::inverse_dynamics(model, &rows))
            .map_err(py_err)?;
        let (n, g, k) = (rows.len() / 9, model.n_legs(), model.n_guides());
        let out = PyDict::new(py);
        out.set_item("theta", array(py, &[n, g], d.theta)?)?;
        out.set_item("theta_dot", array(py, &[n, g], d.theta_dot)?)?;
        out.set_item("tau", array(py, &[n, g], d.tau)?)?;
        out.set_item("guide_force", array(py, &[n, k], d.guide_force)?)?;
        out.set_item("q", array(py, &[n, g, 3], d.q)?)?;
        out.set_item("q_dot", array(py, &[n, g, 3], d.q_dot)?)?;
        out.set_item("q_ddot", array(py, &[n, g, 3], d.q_ddot)?)?;
        out.set_item("actuated_rate", array(py, &[n, g], d.actuated_rate)?)?;
        Ok(out)
    }

    /// Inverse kinematics of an N×3 array of poses or an N×9 array of states.
    fn inverse_kinematics<'py>(
        &self,
        py: Python<'py>,
        states: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (rows, w) = states_slice(&states, &[3, 9])?;
        let model = self.model();
        let k = py
            .detach(|| batch::inverse_kinematics(model, &rows, w))
            .map_err(py_err)?;
        let shape = [rows.len() / w, model.n_legs()];
        let out = PyDict::new(py);
        let joints = [shape[0], shape[1], 3];
        out.set_item("theta", array(py, &shape, k.theta)?)?;
        out.set_item("beta", array(py, &shape, k.beta)?)?;
        out.set_item("q", array(py, &joints, k.q)?)?;
        if w == 9 {
            out.set_item("q_dot", array(py, &joints, k.q_dot)?)?;
            out.set_item("q_ddot", array(py, &joints, k.q_ddot)?)?;
            out.set_item("theta_dot", array(py, &shape, k.theta_dot)?)?;
            out.set_item("beta_dot", array(py, &shape, k.beta_dot)?)?;
            out.set_item("theta_ddot", array(py, &shape, k.theta_ddot)?)?;
            out.set_item("beta_ddot", array(py, &shape, k.beta_ddot)?)?;
        }
        Ok(out)
    }

    /// The Jacobian relation `A ẋ = B θ̇` (eq. 11–12) at every pose of an N×3 or N×9 array.
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        states: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (rows, w) = states_slice(&states, &[3, 9])?;
        let model = self.model();
        let j = py
            .detach(|| batch::jacobian(model, &rows, w))
            .map_err(py_err)?;
        let (n, g) = (rows.len() / w, model.n_legs());
        let out = PyDict::new(py);
        out.set_item(
            "inverse_jacobian",
            array(py, &[n, g, 3], j.inverse_jacobian)?,
        )?;
        out.set_item("a", array(py, &[n, g, 3], j.a)?)?;
        out.set_item("b", array(py, &[n, g], j.b)?)?;
        Ok(out)
    }

    /// The trajectory's samples, at orientation `phi_deg` (degrees) when given.
    #[pyo3(signature = (phi_deg = None))]
    fn trajectory<'py>(
        &self,
        py: Python<'py>,
        phi_deg: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let spec = match phi_deg {
            Some(p) => self.sc.trajectory.with_phi(p.to_radians()),
            None => self.sc.trajectory.clone(),
        };
        let traj = spec.build().map_err(py_err)?;
        let n = traj.n_samples();
        let (mut time, mut states) = (Vec::with_capacity(n), Vec::with_capacity(9 * n));
        let (mut segment, mut boundary) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for s in traj.samples() {
            time.push(s.time);
            let m = &s.motion;
            states.extend(m.pos.iter().chain(m.vel.iter()).chain(m.acc.iter()));
            segment.push(s.segment as i64);
            boundary.push(s.boundary);
        }
        let out = PyDict::new(py);
        out.set_item("time", array(py, &[n], time)?)?;
        out.set_item("states", array(py, &[n, 9], states)?)?;
        out.set_item("segment", PyArray::from_vec(py, segment))?;
        out.set_item("boundary", PyArray::from_vec(py, boundary))?;
        out.set_item("dt", traj.dt)?;
        Ok(out)
    }

    /// Energy (eq. 14–16) along the trajectory under every accounting, at orientation
    /// `phi_deg` (default: the trajectory's) and guide offset `delta` (default: as loaded).
    #[pyo3(signature = (phi_deg = None, delta = None))]
    fn energy<'py>(
        &self,
        py: Python<'py>,
        phi_deg: Option<f64>,
        delta: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let cell = Cell {
            phi: phi_deg
                .map(f64::to_radians)
                .unwrap_or_else(|| self.sc.trajectory.phi()),
            delta,
        };
        let sc = &self.sc;
        let r = py.detach(|| energy_cell(sc, &cell)).map_err(py_err)?;
        records::energy_record(py, &r)
    }

    /// The scenario's Table-2 sweep (every φ and δ of its grid) as a list of records.
    fn sweep<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        records::sweep_records(py, std::slice::from_ref(&self.sc))
    }

    /// The mechanism as MJCF text at `pose = (x, y, phi_deg)` (m, m, degrees), default the
    /// start of the trajectory.
    #[pyo3(signature = (pose = None))]
    fn to_mjcf(&self, pose: Option<(f64, f64, f64)>) -> PyResult<String> {
        let pose = pose.map(|(x, y, p)| [x, y, p.to_radians()]);
        mjcf::scenario_mjcf(&self.sc, pose).map_err(py_err)
    }

    /// Writes [`Self::to_mjcf`] to `path` (atomically); returns the path.
    #[pyo3(signature = (path, pose = None))]
    fn export_mjcf(&self, path: PathBuf, pose: Option<(f64, f64, f64)>) -> PyResult<String> {
        let xml = self.to_mjcf(pose)?;
        tables::write_atomic(&path, xml.as_bytes()).map_err(py_err)?;
        Ok(path.display().to_string())
    }
}
