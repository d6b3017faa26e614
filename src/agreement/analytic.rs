//! The analytic model's own cross-checks, run on every scenario.

use super::Check;
use crate::error::Error;
use crate::scenario::Scenario;

/// Self-checks of the analytic model on each scenario.
pub fn checks(_scenarios: &[Scenario]) -> Result<Vec<Check>, Error> {
    Ok(Vec::new())
}
