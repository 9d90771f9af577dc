//! Newton's method with a modified `LBL^T` factorisation of the exact Hessian (`newton-ldlt`).
//!
//! Each iteration factorises `H(x)` as `P^T L B L^T P` ([`crate::solve::ldlt`]), replaces the
//! pivots (eigenvalues of the 1x1 and 2x2 blocks of `B`) by their magnitude, giving a positive
//! definite `M` that equals `H` where `H` is positive definite, and searches along
//! `s = -M^{-1} g`:
//! - first the full step, Armijo or safeguarded quadratic backtracking ([`search::backtrack`]);
//! - when the Hessian was indefinite and the full step was accepted, it is doubled while the
//!   energy keeps falling ([`search::expand`]): near a saddle the flipped step only mirrors the
//!   distance to the saddle;
//! - a run that stalls on an indefinite Hessian (a saddle within rounding, where the modified
//!   step only doubles the unstable component per factorisation) steps out along the most
//!   negative pivot's direction ([`super::Walk::escape_or_stop`]).
//!
//! The step is badly scaled wherever `H` is indefinite (a flipped pivot changes the matrix by
//! `2|d| l l^T`): accepted step lengths of 1e-4..1e-2 on most indefinite iterations, so an
//! increment that crosses many segment instabilities takes tens to hundreds of factorisations.
//! [`super::projected`] replaced it as the default; it is kept as its fallback and for
//! comparison.

use super::search::{backtrack, expand, resolution, Backtracking, Expansion, Line, Trial};
use super::{ModifiedOptions, NewtonSolver, Outcome, Run, StepKind, Walk};
use crate::numerics::{dot, max_abs};
use crate::solve::ldlt::PivotRule;
use crate::solve::StopReason;

/// The iteration; leaves `x` at the last accepted iterate and `g` its gradient, and returns the
/// outcome and the energy.
pub(super) fn run(
    solver: &mut NewtonSolver,
    opt: &ModifiedOptions,
    mut w: Walk,
    run: &Run,
) -> (Outcome, f64) {
    let reason = iterate(solver, opt, &mut w, run);
    w.out.reason = reason;
    (w.out, w.e)
}

/// Iterates until a stop, which it returns.
fn iterate(
    solver: &mut NewtonSolver,
    opt: &ModifiedOptions,
    w: &mut Walk,
    run: &Run,
) -> StopReason {
    let settings = run.settings;
    let opt = &opt.shared;
    let ordering = settings.newton.ordering();
    let mut rule = opt.pivot_rule;
    let rules = Backtracking {
        c1: opt.c1,
        max_backtracks: opt.max_backtracks,
        refine: false,
    };
    let n = w.x.len();
    let mut s = vec![0.0; n];
    let mut trial = Trial::new(n);
    let mut resolved = 0usize;
    // Negative pivots of the last factorisation of this run (`confirm_minimum`).
    let mut last_negative: Option<usize> = None;
    loop {
        if !w.e.is_finite() || !w.fmax.is_finite() {
            return StopReason::NonFinite;
        }
        if w.fmax <= settings.ftol && (!settings.newton.confirm_minimum || last_negative == Some(0))
        {
            return StopReason::Converged;
        }
        // Between `ftol` and the floor-relaxed `tol` the force is within rounding of zero,
        // which says nothing about a soft mode: near a wrinkling threshold an affine
        // increment leaves forces of 6e-5 against a tolerance of 3e-4, and accepting them
        // froze the amplitude over five increments. The Newton step decides (below).
        let confirm = w.fmax <= run.tol;
        if let Some(reason) = w.out.budget(w.e, w.fmax, settings, run.start) {
            return reason;
        }
        let t = std::time::Instant::now();
        let Some(h) = w.p.hessian(w.x) else {
            return StopReason::LinearAlgebra;
        };
        w.out.hessian_evaluations += 1;
        solver.stats.hessian_seconds += t.elapsed().as_secs_f64();
        let Ok(inertia) = solver.modified_factor(h, rule, ordering) else {
            return StopReason::LinearAlgebra;
        };
        w.out.factorizations += 1;
        solver.modified_step(w.g, &mut s);
        last_negative = Some(inertia.negative);
        let slope = dot(&s, w.g);
        if slope.is_nan() || slope >= 0.0 {
            // M is positive definite, so only a breakdown of the arithmetic lands here: a
            // zero 1x1 pivot of Bunch-Kaufman (its column is divided by it), say. The
            // unpivoted rule regularises such pivots, so retry this iteration with it.
            if rule == PivotRule::BunchKaufman {
                rule = PivotRule::Flip;
                solver.stats.fallbacks += 1;
                continue;
            }
            return StopReason::LinearAlgebra;
        }
        let noisy = -0.5 * slope <= resolution(w.e);
        if confirm && noisy && inertia.negative == 0 {
            return StopReason::Converged;
        }
        let line = Line {
            x: w.x,
            s: &s,
            energy: w.e,
            max_force: w.fmax,
            slope,
        };
        let (found, evals) = backtrack(w.p, &line, 1.0, &rules, &mut trial);
        w.out.evaluations += evals;
        let Some(mut acc) = found else {
            // On an indefinite Hessian where no change of the step is resolved: a saddle
            // within rounding, left along its most negative curvature.
            match w.escape_or_stop(solver, inertia.negative, StopReason::LineSearchFailed) {
                Ok(()) => continue,
                Err(reason) => return reason,
            }
        };
        w.x.copy_from_slice(&trial.x);
        w.g.copy_from_slice(&trial.g);
        // Out of a saddle region: the flipped step only mirrors the distance to the saddle.
        if acc.alpha == 1.0 && inertia.negative > 0 && !noisy {
            let limits = Expansion {
                max: opt.max_extrapolations,
                alpha_max: f64::INFINITY,
                start: run.start,
                max_seconds: settings.max_seconds,
            };
            let (a, k, doublings) = expand(w.p, w.x, w.g, &s, acc, &limits, &mut trial);
            acc = a;
            w.out.evaluations += k;
            solver.stats.extrapolated += doublings;
        }
        w.out.iterations += 1;
        w.e = acc.energy;
        w.fmax = max_abs(w.g);
        let pd = inertia.negative == 0 && inertia.floored == 0;
        resolved = if pd && noisy && acc.alpha == 1.0 {
            resolved + 1
        } else {
            0
        };
        w.report(&acc, StepKind::Modified, inertia.negative, &s, evals);
        if !w.progress.record(w.e, w.fmax) && w.progress.stalled >= opt.stall_iterations {
            // Stalled on an indefinite Hessian: a saddle within rounding, which the modified
            // step leaves only by doubling the unstable component once per factorisation.
            // Step along the negative curvature instead.
            match w.escape_or_stop(solver, inertia.negative, StopReason::Stagnated) {
                Ok(()) => continue,
                Err(reason) => return reason,
            }
        }
        let limit = opt.resolved_iterations;
        if limit > 0 && resolved >= limit && w.fmax > run.tol {
            return StopReason::Resolved;
        }
    }
}
