//! Minimisers over any [`Problem`] (energy, gradient and, for Newton, a sparse Hessian).
//!
//! Every solver takes the same [`Settings`] and returns the same [`Report`], and stops for a
//! reason it names: converged (max force `<=` the effective tolerance), or out of iterations or
//! time, or stuck. The effective tolerance is `max(ftol, floor_factor * floor)` where `floor`
//! is the round-off floor of the gradient at the start ([`Problem::gradient_floor`]): a max force
//! below what the arithmetic can resolve is not a reachable criterion.

pub mod cg;
pub mod eigen;
pub mod fire;
pub mod lbfgs;
pub mod ldlt;
pub mod linesearch;
pub mod newton;
pub mod ordering;
pub mod problem;
pub mod report;

pub use problem::Problem;
pub use report::{Report, Settings, StopReason};

use serde::{Deserialize, Serialize};

/// The solvers, selectable by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// Nonlinear conjugate gradients (Polak-Ribiere+, strong Wolfe): the paper's method.
    Cg,
    Fire,
    Lbfgs,
    /// Sparse projected Newton with exact steps near minima: the default
    /// ([`newton::projected`]).
    Newton,
    /// Sparse Newton with a modified `LBL^T` ([`newton::modified`]).
    #[serde(rename = "newton-ldlt")]
    NewtonLdlt,
}

impl SolverKind {
    pub const DEFAULT: SolverKind = SolverKind::Newton;

    pub fn name(self) -> &'static str {
        match self {
            SolverKind::Cg => "cg",
            SolverKind::Fire => "fire",
            SolverKind::Lbfgs => "lbfgs",
            SolverKind::Newton => "newton",
            SolverKind::NewtonLdlt => "newton-ldlt",
        }
    }

    /// Whether the solver is one of the Newton methods (which take Newton's settings).
    pub fn is_newton(self) -> bool {
        matches!(self, SolverKind::Newton | SolverKind::NewtonLdlt)
    }

    /// Parses `cg|fire|lbfgs|newton|newton-ldlt|default`.
    pub fn parse(s: &str) -> Result<Self, crate::Error> {
        Ok(match s {
            "cg" => SolverKind::Cg,
            "fire" => SolverKind::Fire,
            "lbfgs" => SolverKind::Lbfgs,
            "newton" => SolverKind::Newton,
            "newton-ldlt" => SolverKind::NewtonLdlt,
            "default" => Self::DEFAULT,
            _ => {
                return Err(crate::Error::invalid(
                    "solver",
                    s,
                    "must be one of cg, fire, lbfgs, newton, newton-ldlt, default",
                ))
            }
        })
    }

    /// Minimises `p` from `x` in place.
    pub fn minimize(self, p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
        match self {
            SolverKind::Cg => cg::minimize(p, x, settings),
            SolverKind::Fire => fire::minimize(p, x, settings),
            SolverKind::Lbfgs => lbfgs::minimize(p, x, settings),
            SolverKind::Newton => newton::minimize(p, x, settings, newton::Method::Projected),
            SolverKind::NewtonLdlt => {
                newton::minimize(p, x, settings, newton::Method::ModifiedLdlt)
            }
        }
    }
}
