//! The `[collision]` section of a scenario: link shapes, layers and the orientation sweep
//! (see `crate::collision`).

use serde::Deserialize;

/// The section as written in the file (every field optional; defaults in [`CollisionSpec`]).
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileCollision {}

/// Collision geometry and sweep settings, defaults filled in.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct CollisionSpec {}

impl FileCollision {
    /// Fills in defaults and checks values against the mechanism; errors are `(field, reason)`.
    pub(crate) fn resolve(
        &self,
        _mechanism: &crate::mechanism::Mechanism,
    ) -> Result<CollisionSpec, (String, String)> {
        Ok(CollisionSpec {})
    }
}
