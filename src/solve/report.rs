//! Solver settings and the report every solver returns.

use super::newton::NewtonSettings;
use serde::{Deserialize, Serialize};

/// Stopping criteria with the same meaning for every solver, and Newton's choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Converged when the max force (max-norm of the gradient) is at most
    /// `max(ftol, floor_factor * floor)`.
    pub ftol: f64,
    pub floor_factor: f64,
    pub max_iter: usize,
    /// Wall-clock budget in seconds.
    pub max_seconds: f64,
    /// Newton's own choices (confirming a minimum, the ordering); the other solvers refuse
    /// them ([`Settings::check_solver`]). Flattened: a task records them beside the stopping
    /// criteria, in one object.
    #[serde(flatten)]
    pub newton: NewtonSettings,
    /// CG only: the preconditioner ([`Preconditioner`]); none unless set, and then not
    /// written.
    #[serde(default, skip_serializing_if = "Preconditioner::is_none")]
    pub preconditioner: Preconditioner,
}

/// CG's preconditioner `M`: the search directions are built from `M^{-1} g` instead of `g`,
/// and the run still stops on the max force of `g` itself, so the convergence test is the same
/// with and without one. It changes the dynamics, the out-of-plane ones included
/// (docs/replay.md): `M^{-1}` scales each direction by the inverse of its curvature in `M`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preconditioner {
    /// Plain nonlinear CG, the paper's method.
    #[default]
    None,
    /// The diagonal of the projected Hessian at the start of the run: undoes the spread of
    /// local stiffness (the shortest segments' bending) and keeps soft collective modes soft.
    Jacobi,
    /// The projected Hessian ([`crate::solve::Problem::projected_hessian`]), factorised at
    /// the start and again every [`crate::solve::cg::HESSIAN_REFRESH`] iterations: scales
    /// soft collective modes up as a Newton step does, the unstable one among them.
    Hessian,
}

impl Preconditioner {
    pub fn is_none(&self) -> bool {
        *self == Preconditioner::None
    }

    pub fn name(self) -> &'static str {
        match self {
            Preconditioner::None => "none",
            Preconditioner::Jacobi => "jacobi",
            Preconditioner::Hessian => "hessian",
        }
    }

    /// Parses `none|jacobi|hessian`.
    pub fn parse(s: &str) -> Result<Self, crate::Error> {
        Ok(match s {
            "none" => Preconditioner::None,
            "jacobi" => Preconditioner::Jacobi,
            "hessian" => Preconditioner::Hessian,
            _ => {
                return Err(crate::Error::invalid(
                    "preconditioner",
                    s,
                    "must be one of none, jacobi, hessian",
                ))
            }
        })
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ftol: 1e-8,
            floor_factor: 10.0,
            max_iter: 100_000,
            max_seconds: 600.0,
            newton: NewtonSettings::default(),
            preconditioner: Preconditioner::None,
        }
    }
}

impl Settings {
    /// The tolerance actually applied, given the gradient floor.
    pub fn effective_tol(&self, floor: f64) -> f64 {
        self.ftol.max(self.floor_factor * floor)
    }

    /// Rejects Newton's options for another solver, which would ignore them.
    pub fn check_solver(&self, solver: super::SolverKind) -> Result<(), crate::Error> {
        let newton = &self.newton;
        if !solver.is_newton() && (newton.confirm_minimum || newton.ordering.is_some()) {
            return Err(crate::Error::invalid(
                "solver",
                solver.name(),
                "must be newton or newton-ldlt for confirm_minimum or ordering",
            ));
        }
        if solver != super::SolverKind::Cg && !self.preconditioner.is_none() {
            return Err(crate::Error::invalid(
                "solver",
                solver.name(),
                "must be cg for a preconditioner",
            ));
        }
        Ok(())
    }
}

/// Why a solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Converged,
    /// Newton only: on a positive definite Hessian the predicted decrease `-g.s/2` of full
    /// steps stayed below the energy's resolution (`16 eps |E|`) for
    /// [`crate::solve::newton::SharedOptions::resolved_iterations`] iterations: a minimum to
    /// machine precision whose max force is what the arithmetic reaches (above `ftol` when
    /// the linear solve's rounding, not the positions', limits it). Counts as converged.
    Resolved,
    MaxIterations,
    TimeLimit,
    /// No step along the search direction lowered the energy.
    LineSearchFailed,
    /// Progress stalled: steps no longer change the energy or the force.
    Stagnated,
    /// The energy or gradient became NaN or infinite.
    NonFinite,
    /// The linear algebra failed (e.g. a factorisation).
    LinearAlgebra,
    /// Set by the shear protocol, not a solver: the state has a bond shorter than a thousandth
    /// of its rest length (bending gradients grow like `1/|b|`, so the force and its round-off
    /// floor explode), not a state these strains can reach physically.
    Collapsed,
    /// Set by the shear protocol on a run that did not converge: a segment is folded back on
    /// itself (a bending angle above 135 degrees), where `theta^2` has its kink and the forces
    /// of the short segment dwarf the rest. A kick larger than the shortest segments does it.
    Folded,
    /// The problem's own test ([`crate::solve::Problem::interrupt`]) ended the run: a kick
    /// loop's minimiser whose state left the plane. Not a minimum.
    Interrupted,
}

impl StopReason {
    /// Whether the state is a minimum to the stated precision.
    pub fn converged(self) -> bool {
        matches!(self, StopReason::Converged | StopReason::Resolved)
    }

    pub fn name(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::Resolved => "resolved",
            StopReason::MaxIterations => "max_iterations",
            StopReason::TimeLimit => "time_limit",
            StopReason::LineSearchFailed => "line_search_failed",
            StopReason::Stagnated => "stagnated",
            StopReason::NonFinite => "non_finite",
            StopReason::LinearAlgebra => "linear_algebra",
            StopReason::Collapsed => "collapsed",
            StopReason::Folded => "folded",
            StopReason::Interrupted => "interrupted",
        }
    }
}

/// What a solver did and where it ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub solver: String,
    pub converged: bool,
    pub stop_reason: StopReason,
    pub iterations: usize,
    /// Energy (and gradient) evaluations.
    pub evaluations: usize,
    pub hessian_evaluations: usize,
    pub factorizations: usize,
    pub energy: f64,
    /// Max-norm of the gradient at the final state.
    pub max_force: f64,
    pub ftol: f64,
    /// Round-off floor of the gradient at the start (Newton: or where the run ended, if there
    /// it is higher: a stall, or an energy that no longer resolves the steps), and the
    /// tolerance it implied.
    pub gradient_floor: f64,
    pub effective_tol: f64,
    pub seconds: f64,
    /// Projected Newton only: whether the exact Hessian at the start point had more negative
    /// pivots than a Newton step handles ([`NewtonSettings::unstable_start`]); `None` where it was
    /// not tested there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unstable_start: Option<bool>,
}
