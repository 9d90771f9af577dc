//! Shear protocol: relaxation of a sheared network, sweeps, perturbations, thresholds.

pub mod perturb;
pub mod relax;
pub mod sweep;
