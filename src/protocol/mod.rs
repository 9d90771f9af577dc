//! Shear protocol: relaxation of a sheared network, sweeps, perturbations, thresholds,
//! preconditioning (docs/model.md, "Shear protocol").

pub mod perturb;
pub mod precondition;
pub mod predictor;
pub mod relax;
pub mod sweep;
pub mod threshold;
