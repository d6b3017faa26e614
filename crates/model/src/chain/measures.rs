//! Singularity measures of legs of any kind at the last [`super::inverse_dynamics`] sample.

use crate::data::Data;
use crate::kinematics::Conditioning;
use crate::mechanism::Mechanism;
use nalgebra::{Matrix3, Vector3};

/// The measures of [`crate::kinematics::conditioning`] for legs of any kind, from the state
/// [`super::inverse_dynamics`] left in `data`: the smallest [`super::LegPose::measure`], and
/// the inverse condition number `σ_min/σ_max` of the actuated rows `a_i` (stored in
/// [`crate::data::LegState::j_theta`]), each scaled to a unit force with its φ entry divided by
/// [`Mechanism::length_scale`] (for an RRR leg, eq. 11's row of `A`).
pub fn conditioning(model: &Mechanism, data: &Data) -> Conditioning {
    let inv_len = 1.0 / model.length_scale();
    let leg = data
        .chain
        .iter()
        .map(|c| c.pose.measure)
        .fold(f64::INFINITY, f64::min);
    let mut ata = Matrix3::zeros();
    for (l, st) in model.legs.iter().zip(&data.legs) {
        let a = st.j_theta;
        let f = a.xy().norm();
        if l.actuated && f > 0.0 {
            let a = Vector3::new(a.x, a.y, a.z * inv_len) / f;
            ata += a * a.transpose();
        }
    }
    let eig = ata.symmetric_eigenvalues();
    let max = eig.max().max(0.0);
    let min = eig.min().max(0.0);
    Conditioning {
        leg,
        parallel: if max > 0.0 { (min / max).sqrt() } else { 0.0 },
        parallel_sigma_min: min.sqrt(),
    }
}
