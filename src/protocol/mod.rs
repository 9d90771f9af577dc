//! Shear protocol: relaxation of a sheared network, sweeps, perturbations, thresholds.

pub mod relax;
