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
//!   negative pivot's direction ([`escape_saddle`]).
//!
//! The step is badly scaled wherever `H` is indefinite (a flipped pivot changes the matrix by
//! `2|d| l l^T`): accepted step lengths of 1e-4..1e-2 on most indefinite iterations, so an
//! increment that crosses many segment instabilities takes tens to hundreds of factorisations.
//! [`super::projected`] replaced it as the default; it is kept as its fallback and for
//! comparison.

use super::escape::escape;
use super::search::{backtrack, expand, largest, resolution};
use super::{Iterate, NewtonSolver, Outcome, Progress, Run, StepKind};
use crate::numerics::{dot, max_abs};
use crate::solve::ldlt::PivotRule;
use crate::solve::{Problem, StopReason};

/// The iteration; leaves `x` at the last accepted iterate and `g` its gradient, and returns the
/// outcome and the energy.
pub(super) fn run(
    solver: &mut NewtonSolver,
    p: &mut dyn Problem,
    x: &mut [f64],
    g: &mut [f64],
    run: &Run,
    observe: &mut dyn FnMut(&Iterate),
) -> (Outcome, f64) {
    let settings = run.settings;
    let ordering = settings.ordering.unwrap_or(solver.options.ordering);
    let mut rule = solver.options.pivot_rule;
    let (c1, max_backtracks) = (solver.options.c1, solver.options.max_backtracks);
    let n = x.len();
    let mut out = Outcome::new();
    let (mut e, mut fmax) = super::start(p, x, g, observe);
    let mut s = vec![0.0; n];
    let mut xt = vec![0.0; n];
    let mut gt = vec![0.0; n];
    let mut progress = Progress::new(e, fmax);
    let mut resolved = 0usize;
    // Saddle escapes of this run (a per-run budget: the solver outlives runs).
    let mut escapes = 0usize;
    // Negative pivots of the last factorisation of this run (`confirm_minimum`).
    let mut last_negative: Option<usize> = None;
    loop {
        if !e.is_finite() || !fmax.is_finite() {
            out.reason = StopReason::NonFinite;
            break;
        }
        if fmax <= settings.ftol && (!settings.confirm_minimum || last_negative == Some(0)) {
            out.reason = StopReason::Converged;
            break;
        }
        // Between `ftol` and the floor-relaxed `tol` the force is within rounding of zero,
        // which says nothing about a soft mode: near a wrinkling threshold an affine
        // increment leaves forces of 6e-5 against a tolerance of 3e-4, and accepting them
        // froze the amplitude over five increments. The Newton step decides (below).
        let confirm = fmax <= run.tol;
        if let Some(reason) = out.budget(e, fmax, settings, run.start) {
            out.reason = reason;
            break;
        }
        let t = std::time::Instant::now();
        let Some(h) = p.hessian(x) else {
            out.reason = StopReason::LinearAlgebra;
            break;
        };
        out.hessian_evaluations += 1;
        solver.stats.hessian_seconds += t.elapsed().as_secs_f64();
        let Ok(inertia) = solver.modified_factor(h, rule, ordering) else {
            out.reason = StopReason::LinearAlgebra;
            break;
        };
        out.factorizations += 1;
        solver.modified_step(g, &mut s);
        last_negative = Some(inertia.negative);
        let slope = dot(&s, g);
        if slope.is_nan() || slope >= 0.0 {
            // M is positive definite, so only a breakdown of the arithmetic lands here: a
            // zero 1x1 pivot of Bunch-Kaufman (its column is divided by it), say. The
            // unpivoted rule regularises such pivots, so retry this iteration with it.
            if rule == PivotRule::BunchKaufman {
                rule = PivotRule::Flip;
                solver.stats.fallbacks += 1;
                continue;
            }
            out.reason = StopReason::LinearAlgebra;
            break;
        }
        let noisy = -0.5 * slope <= resolution(e);
        if confirm && noisy && inertia.negative == 0 {
            out.reason = StopReason::Converged;
            break;
        }
        let (found, evals) = backtrack(
            p,
            x,
            &s,
            (e, fmax, slope),
            1.0,
            (c1, max_backtracks, false),
            &mut xt,
            &mut gt,
        );
        out.evaluations += evals;
        let Some(mut acc) = found else {
            // On an indefinite Hessian where no change of the step is resolved: a saddle
            // within rounding, left along its most negative curvature.
            let negative = inertia.negative;
            let escaped = escape(
                solver,
                p,
                (x, g),
                e,
                negative,
                &mut escapes,
                &mut out,
                observe,
            );
            let Some((energy, force)) = escaped else {
                out.reason = StopReason::LineSearchFailed;
                break;
            };
            (e, fmax) = (energy, force);
            progress.reset(e, fmax);
            continue;
        };
        x.copy_from_slice(&xt);
        g.copy_from_slice(&gt);
        // Out of a saddle region: the flipped step only mirrors the distance to the saddle.
        if acc.alpha == 1.0 && inertia.negative > 0 && !noisy {
            let (a, k, doublings) = expand(
                p,
                x,
                g,
                &s,
                acc,
                (solver.options.max_extrapolations, f64::INFINITY),
                (run.start, settings.max_seconds),
                &mut xt,
                &mut gt,
            );
            acc = a;
            out.evaluations += k;
            solver.stats.extrapolated += doublings;
        }
        out.iterations += 1;
        e = acc.energy;
        fmax = max_abs(g);
        let pd = inertia.negative == 0 && inertia.floored == 0;
        resolved = if pd && noisy && acc.alpha == 1.0 {
            resolved + 1
        } else {
            0
        };
        let (step_max, step_dof) = largest(&s, acc.alpha);
        observe(&Iterate {
            iteration: out.iterations,
            energy: e,
            max_force: fmax,
            alpha: acc.alpha,
            kind: StepKind::Modified,
            negative_pivots: inertia.negative,
            step_max,
            step_dof,
            evaluations: evals,
        });
        if !progress.record(e, fmax) && progress.stalled >= solver.options.stall_iterations {
            // Stalled on an indefinite Hessian: a saddle within rounding, which the modified
            // step leaves only by doubling the unstable component once per factorisation.
            // Step along the negative curvature instead.
            let negative = inertia.negative;
            let escaped = escape(
                solver,
                p,
                (x, g),
                e,
                negative,
                &mut escapes,
                &mut out,
                observe,
            );
            let Some((energy, force)) = escaped else {
                out.reason = StopReason::Stagnated;
                break;
            };
            (e, fmax) = (energy, force);
            progress.reset(e, fmax);
            continue;
        }
        let limit = solver.options.resolved_iterations;
        if limit > 0 && resolved >= limit && fmax > run.tol {
            out.reason = StopReason::Resolved;
            break;
        }
    }
    (out, e)
}
