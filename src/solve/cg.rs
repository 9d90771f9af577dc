//! Nonlinear conjugate gradients, Polak-Ribiere+ with a strong-Wolfe line search: the method
//! the paper relaxed every state with (docs/model.md, "Relaxation"), kept as the reference.
//!
//! `beta = max(0, g_new . (g_new - g_old) / g_old . g_old)`; the direction restarts as steepest
//! descent every `n` iterations (`n` = number of unknowns) and whenever it is not a descent
//! direction; a failed line search is retried once along steepest descent before the run stops
//! with [`StopReason::LineSearchFailed`]. Every accepted step satisfies sufficient decrease, so
//! the energy never increases along the iterates; where energy differences fall below the
//! energy's resolution, steps are judged by their slopes and may raise the computed energy by
//! at most its round-off ([`super::linesearch::ENERGY_NOISE`]).
//! A run with no energy decrease and no new lowest max force for
//! [`super::linesearch::STALL_STEPS`] steps stops as [`StopReason::Stagnated`].
//!
//! With a [`Preconditioner`] `M` the directions are built from `y = M^{-1} g` (`beta =
//! max(0, g_new . (y_new - y_old) / g_old . y_old)`, restarts along `-y`, a first step of 1),
//! and the run still stops on the max force of `g`: the same convergence test as without one.
//! Without a preconditioner every step is the same as before the option existed.

use super::ldlt::{ModifiedLdlt, PivotRule};
use super::linesearch::{Line, LineSearch, Run, WolfeParams};
use super::report::Preconditioner;
use super::{Problem, Report, Settings, StopReason};
use crate::numerics::{dot, max_abs};

/// Iterations after which the [`Preconditioner::Hessian`] is factorised again at the current
/// state (and the direction restarted): the state moves away from where `M` was made, most
/// when it leaves the plane. Measured on a wrinkling random `eta = 47` network at `gamma =
/// 0.01` from its planar minimum: 191 iterations and 10 factorisations with 20, 425 and 5 with
/// 100, about the same time; never refreshed, 1 843 iterations at `gamma = 0.004`.
pub const HESSIAN_REFRESH: usize = 20;

/// Iterations between two questions to [`Problem::interrupt`].
pub const INTERRUPT_EVERY: usize = 100;

/// Jacobi pivots below this fraction of the largest diagonal entry are raised to it (the
/// projected Hessian's diagonal is `>= 0`; a free tilt with no stiffness has a zero there).
const JACOBI_FLOOR: f64 = 1e-12;

/// `y = M^{-1} g` for one run.
enum Precond {
    Identity,
    Diagonal(Vec<f64>),
    Factor(Box<ModifiedLdlt>),
}

impl Precond {
    /// `M` at `x`, with the factorisations it took; `None` where the problem has no projected
    /// Hessian or it cannot be factorised.
    fn at(
        kind: Preconditioner,
        p: &mut dyn Problem,
        x: &[f64],
        old: Option<ModifiedLdlt>,
    ) -> Option<(Self, usize)> {
        match kind {
            Preconditioner::None => Some((Precond::Identity, 0)),
            Preconditioner::Jacobi => {
                let h = p.projected_hessian(x)?;
                let mut d = vec![0.0; h.n];
                for (c, dc) in d.iter_mut().enumerate() {
                    let end = h.col_ptr[c + 1];
                    if end > h.col_ptr[c] && h.row_idx[end - 1] == c {
                        *dc = h.values[end - 1];
                    }
                }
                let floor = JACOBI_FLOOR * d.iter().fold(0.0f64, |m, v| m.max(*v));
                if !(floor > 0.0 && floor.is_finite()) {
                    return None;
                }
                for v in &mut d {
                    *v = v.max(floor);
                }
                Some((Precond::Diagonal(d), 0))
            }
            Preconditioner::Hessian => {
                let h = p.projected_hessian(x)?;
                let mut f = match old {
                    Some(f) if f.matches(h, PivotRule::BunchKaufman, f.ordering()) => f,
                    _ => ModifiedLdlt::analyse(h, PivotRule::BunchKaufman).ok()?,
                };
                f.factorize(h).ok()?;
                Some((Precond::Factor(Box::new(f)), 1))
            }
        }
    }

    fn apply(&mut self, g: &[f64], y: &mut [f64]) {
        match self {
            Precond::Identity => y.copy_from_slice(g),
            Precond::Diagonal(d) => {
                for ((yi, gi), di) in y.iter_mut().zip(g).zip(d.iter()) {
                    *yi = gi / di;
                }
            }
            Precond::Factor(f) => {
                y.copy_from_slice(g);
                f.solve_in_place(y);
            }
        }
    }

    fn into_factor(self) -> Option<ModifiedLdlt> {
        match self {
            Precond::Factor(f) => Some(*f),
            _ => None,
        }
    }
}

pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
    let n = x.len();
    let mut run = Run::start("cg", p, x, settings);
    let kind = settings.preconditioner;
    let mut factorizations = 0usize;
    let Some((mut pc, k)) = Precond::at(kind, p, x, None) else {
        let f = p.energy(x);
        return run.report(StopReason::LinearAlgebra, f, f64::NAN);
    };
    factorizations += k;
    let mut g = vec![0.0; n];
    let mut y = vec![0.0; n];
    let mut y_new = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut ls = LineSearch::new(n);
    let mut f = p.gradient(x, &mut g);
    run.evaluations += 1;
    let mut fmax = max_abs(&g);
    pc.apply(&g, &mut y);
    for (di, yi) in d.iter_mut().zip(&y) {
        *di = -yi;
    }
    // g . M^{-1} g (g . g without a preconditioner).
    let mut gg = dot(&g, &y);
    // Iterations since the last restart, and the previous step's (alpha, phi'(0)) for the
    // initial step guess.
    let mut since_restart = 0usize;
    let mut last: Option<(f64, f64)> = None;
    let reason = loop {
        if let Some(r) = run.check(f, fmax) {
            break r;
        }
        let mut dphi0 = dot(&g, &d);
        let mut steepest = since_restart == 0;
        if dphi0.is_nan() || dphi0 >= 0.0 {
            restart(&mut d, &y);
            dphi0 = -gg;
            steepest = true;
        }
        // Initial step (Nocedal & Wright 3.60): the same first-order decrease as the previous
        // step; on the first iteration a step of at most 1 in the largest component, or the
        // preconditioned (Newton-like) step 1.
        let guess = |dphi0: f64| match last {
            Some((a, dp)) => a * dp / dphi0,
            None if !kind.is_none() => 1.0,
            None => (1.0 / fmax).min(1.0),
        };
        let alpha0 = guess(dphi0);
        let mut r = ls.search(p, &Line::new(x, f, &d, dphi0), alpha0, &WolfeParams::CG);
        run.evaluations += r.evaluations;
        if !r.outcome.accepted() && !steepest {
            restart(&mut d, &y);
            dphi0 = -gg;
            steepest = true;
            r = ls.search(
                p,
                &Line::new(x, f, &d, dphi0),
                guess(dphi0),
                &WolfeParams::CG,
            );
            run.evaluations += r.evaluations;
        }
        if let Some(reason) = r.outcome.stop_reason() {
            break reason;
        }
        run.iterations += 1;
        let decreased = r.energy < f;
        last = Some((r.alpha, dphi0));
        // Polak-Ribiere+ from the new and old gradients, before the old one is replaced.
        pc.apply(&ls.g, &mut y_new);
        let gg_new = dot(&ls.g, &y_new);
        let g_new_old = dot(&y_new, &g);
        x.copy_from_slice(&ls.x);
        std::mem::swap(&mut g, &mut ls.g);
        std::mem::swap(&mut y, &mut y_new);
        f = r.energy;
        fmax = max_abs(&g);
        let beta = ((gg_new - g_new_old) / gg).max(0.0);
        gg = gg_new;
        since_restart = if steepest { 1 } else { since_restart + 1 };
        if kind == Preconditioner::Hessian && run.iterations.is_multiple_of(HESSIAN_REFRESH) {
            let old = std::mem::replace(&mut pc, Precond::Identity).into_factor();
            let Some((q, k)) = Precond::at(kind, p, x, old) else {
                break StopReason::LinearAlgebra;
            };
            pc = q;
            factorizations += k;
            pc.apply(&g, &mut y);
            gg = dot(&g, &y);
            restart(&mut d, &y);
            since_restart = 0;
        } else if since_restart >= n.max(1) || !beta.is_finite() {
            restart(&mut d, &y);
            since_restart = 0;
        } else {
            for (di, yi) in d.iter_mut().zip(&y) {
                *di = beta * *di - yi;
            }
        }
        if run.stalled(decreased, fmax) && fmax > run.tol {
            break StopReason::Stagnated;
        }
        if run.iterations.is_multiple_of(INTERRUPT_EVERY) && fmax > run.tol && p.interrupt(x) {
            break StopReason::Interrupted;
        }
    };
    let mut report = run.report(reason, f, fmax);
    report.factorizations = factorizations;
    report
}

/// Steepest descent in the preconditioned metric: `d = -M^{-1} g`.
fn restart(d: &mut [f64], y: &[f64]) {
    for (di, yi) in d.iter_mut().zip(y) {
        *di = -yi;
    }
}
