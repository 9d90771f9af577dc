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

use super::linesearch::{Line, LineSearch, Run, WolfeParams};
use super::{Problem, Report, Settings, StopReason};
use crate::numerics::{dot, max_abs};

pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
    let n = x.len();
    let mut run = Run::start("cg", p, x, settings);
    let mut g = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut ls = LineSearch::new(n);
    let mut f = p.gradient(x, &mut g);
    run.evaluations += 1;
    let mut fmax = max_abs(&g);
    for (di, gi) in d.iter_mut().zip(&g) {
        *di = -gi;
    }
    let mut gg = dot(&g, &g);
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
            restart(&mut d, &g);
            dphi0 = -gg;
            steepest = true;
        }
        // Initial step (Nocedal & Wright 3.60): the same first-order decrease as the previous
        // step; on the first iteration a step of at most 1 in the largest component.
        let guess = |dphi0: f64| match last {
            Some((a, dp)) => a * dp / dphi0,
            None => (1.0 / fmax).min(1.0),
        };
        let alpha0 = guess(dphi0);
        let mut r = ls.search(p, &Line::new(x, f, &d, dphi0), alpha0, &WolfeParams::CG);
        run.evaluations += r.evaluations;
        if !r.outcome.accepted() && !steepest {
            restart(&mut d, &g);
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
        let gg_new = dot(&ls.g, &ls.g);
        let g_new_old = dot(&ls.g, &g);
        x.copy_from_slice(&ls.x);
        std::mem::swap(&mut g, &mut ls.g);
        f = r.energy;
        fmax = max_abs(&g);
        let beta = ((gg_new - g_new_old) / gg).max(0.0);
        gg = gg_new;
        since_restart = if steepest { 1 } else { since_restart + 1 };
        if since_restart >= n.max(1) || !beta.is_finite() {
            restart(&mut d, &g);
            since_restart = 0;
        } else {
            for (di, gi) in d.iter_mut().zip(&g) {
                *di = beta * *di - gi;
            }
        }
        if run.stalled(decreased, fmax) && fmax > run.tol {
            break StopReason::Stagnated;
        }
    };
    run.report(reason, f, fmax)
}

fn restart(d: &mut [f64], g: &[f64]) {
    for (di, gi) in d.iter_mut().zip(g) {
        *di = -gi;
    }
}
