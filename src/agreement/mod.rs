//! Agreement: compares plain results (analytic model, simulation, collision sweeps, the paper)
//! and turns each comparison into a [`Check`] with a value, a tolerance and a verdict.

pub mod analytic;
pub mod simulation;

/// How a check's value is judged against its tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Comparison {
    /// Passes when `value ≤ tolerance` (errors, gaps, drifts).
    AtMost,
    /// Passes when `value ≥ tolerance` (margins, correlations).
    AtLeast,
    /// Passes when `value` is 1 (a yes/no claim; the tolerance is unused).
    True,
}

/// One line of the harness's verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Scenario (or `"paper"` for cross-scenario claims).
    pub scenario: String,
    /// Short name of the check, e.g. `torque rel. max error (motion-driven)`.
    pub name: String,
    /// Measured value (a NaN always fails).
    pub value: f64,
    /// Tolerance.
    pub tolerance: f64,
    /// How `value` is judged against `tolerance`.
    pub comparison: Comparison,
    /// Unit of value and tolerance (`""` for dimensionless).
    pub unit: String,
    /// One line on where and why, shown with the verdict.
    pub detail: String,
}

impl Check {
    /// A check that passes when `value ≤ tolerance`.
    pub fn at_most(
        scenario: impl Into<String>,
        name: impl Into<String>,
        value: f64,
        tolerance: f64,
        unit: impl Into<String>,
        detail: impl Into<String>,
    ) -> Self {
        Check {
            scenario: scenario.into(),
            name: name.into(),
            value,
            tolerance,
            comparison: Comparison::AtMost,
            unit: unit.into(),
            detail: detail.into(),
        }
    }

    /// A check that passes when `value ≥ tolerance`.
    pub fn at_least(
        scenario: impl Into<String>,
        name: impl Into<String>,
        value: f64,
        tolerance: f64,
        unit: impl Into<String>,
        detail: impl Into<String>,
    ) -> Self {
        Check {
            comparison: Comparison::AtLeast,
            ..Check::at_most(scenario, name, value, tolerance, unit, detail)
        }
    }

    /// A yes/no check.
    pub fn claim(
        scenario: impl Into<String>,
        name: impl Into<String>,
        holds: bool,
        detail: impl Into<String>,
    ) -> Self {
        Check {
            comparison: Comparison::True,
            ..Check::at_most(
                scenario,
                name,
                if holds { 1.0 } else { 0.0 },
                1.0,
                "",
                detail,
            )
        }
    }

    /// Whether the check passes. A NaN or infinite value fails.
    pub fn passed(&self) -> bool {
        if !self.value.is_finite() {
            return false;
        }
        match self.comparison {
            Comparison::AtMost => self.value <= self.tolerance,
            Comparison::AtLeast => self.value >= self.tolerance,
            Comparison::True => self.value == 1.0,
        }
    }
}
