//! Closed-chain Rapier2D simulation of a mechanism, driven by the analytic model, from which
//! joint torques and energies are measured.
