//! Shear protocol: relaxation of a sheared network, sweeps, perturbations, thresholds,
//! preconditioning, the onset under kicks of a minimiser judged by its force test (docs/model.md, "Shear protocol").

pub mod kick;
pub mod perturb;
pub mod precondition;
pub mod predictor;
pub mod relax;
pub mod sweep;
pub mod threshold;
