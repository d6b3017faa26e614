//! Inverse dynamics and energy of legs of any kind, guides moving or held (eq. 13–15
//! generalised).

use super::{GuideMotion, GuideProfile};
use crate::data::Data;
use crate::energy::EnergyTotals;
use crate::error::Error;
use crate::kinematics::Motion;
use crate::mechanism::Mechanism;
use crate::trajectory::Trajectory;

/// Inverse dynamics of one sample on the general path: every leg's pose, joint rates and
/// accelerations into `data.chain`, each leg's actuator effort into `data.tau` (N·m for an
/// actuated R, N for an actuated P; the weighted minimum-norm split under redundancy), each
/// guide's force into `data.guide_force` (N), and the singularity measures. `guides` holds
/// one [`GuideMotion`] per guide in leg order.
pub fn inverse_dynamics(
    model: &Mechanism,
    data: &mut Data,
    m: &Motion,
    guides: &[GuideMotion],
) -> Result<(), Error> {
    let _ = (model, data, m, guides);
    Err(Error::Invalid(
        "the general chain dynamics is not built yet".into(),
    ))
}

/// Eq. (15) along `traj` on the general path under every accounting, with guide `k` following
/// `guides[k]` (the power of an actuated guide is `f·δ̇`).
pub fn trajectory_energy(
    model: &Mechanism,
    traj: &Trajectory,
    guides: &[GuideProfile],
    data: &mut Data,
) -> Result<EnergyTotals, Error> {
    let _ = (model, traj, guides, data);
    Err(Error::Invalid(
        "the general chain energy is not built yet".into(),
    ))
}
