//! The line search along a Newton direction and its expansion, shared by both Newton methods.

use crate::numerics::{axpy, max_abs};
use crate::solve::Problem;
use std::time::Instant;

/// Energy changes below this cannot be resolved.
pub fn resolution(e: f64) -> f64 {
    16.0 * f64::EPSILON * e.abs().max(f64::MIN_POSITIVE)
}

/// A point accepted by [`backtrack`] or [`expand`]: the step length and the energy there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Accepted {
    pub alpha: f64,
    pub energy: f64,
}

/// A search line: from `x` (its energy and max force) along `s`, whose slope `g.s` is `slope`.
#[derive(Clone, Copy)]
pub struct Line<'a> {
    pub x: &'a [f64],
    pub s: &'a [f64],
    pub energy: f64,
    pub max_force: f64,
    pub slope: f64,
}

/// How [`backtrack`] accepts and cuts.
#[derive(Clone, Copy)]
pub struct Backtracking {
    /// Armijo constant.
    pub c1: f64,
    /// Cuts before the search fails.
    pub max_backtracks: usize,
    /// Try the minimum of the parabola through a point accepted after a cut.
    pub refine: bool,
}

/// A trial point and its gradient (storage reused across searches).
pub struct Trial {
    pub x: Vec<f64>,
    pub g: Vec<f64>,
}

impl Trial {
    pub fn new(n: usize) -> Self {
        Trial {
            x: vec![0.0; n],
            g: vec![0.0; n],
        }
    }
}

/// How far [`expand`] doubles a step.
#[derive(Clone, Copy)]
pub struct Expansion {
    /// Doublings at most.
    pub max: usize,
    /// Never beyond this step length.
    pub alpha_max: f64,
    /// The run's start and its budget in seconds: no doubling after it.
    pub start: Instant,
    pub max_seconds: f64,
}

/// Backtracking from `alpha0` along `s` (slope `g.s < 0`): Armijo with constant `c1`, or,
/// when the predicted decrease `-g.s/2` is below what the energy resolves (or the trial energy
/// equals the start's to the bit), an energy within that resolution with a lower max force
/// (rounding cannot pass the Armijo test there).
/// Trial lengths shrink by safeguarded quadratic interpolation (to `[0.1, 0.5]` of the last),
/// by 10 after a non-finite energy. With `refine`, a point accepted after a cut is one past the
/// minimum of the parabola through it (the cut to a tenth overshoots where the energy is far
/// from quadratic along `s`): that minimum is tried too, and kept if lower. Leaves the accepted
/// point in `trial`; returns it (or `None`) and the evaluations made.
pub fn backtrack(
    p: &mut dyn Problem,
    line: &Line,
    alpha0: f64,
    rule: &Backtracking,
    trial: &mut Trial,
) -> (Option<Accepted>, usize) {
    let Line {
        x,
        s,
        energy: e,
        max_force: fmax,
        slope,
    } = *line;
    let Backtracking {
        c1,
        max_backtracks,
        refine,
    } = *rule;
    let (xt, gt) = (&mut trial.x, &mut trial.g);
    let res = resolution(e);
    let noisy = -0.5 * slope <= res;
    let mut alpha = alpha0;
    let mut evals = 0;
    for _ in 0..=max_backtracks {
        axpy(xt, x, alpha, s);
        let et = p.gradient(xt, gt);
        evals += 1;
        if et.is_finite() {
            // As a difference: `e + c1 alpha slope` rounds to `e` once the predicted decrease
            // is below an ulp of `e`, and an unchanged energy would pass.
            let armijo = et - e <= c1 * alpha * slope;
            // An energy that did not change at all resolves nothing about the step (here or on
            // an energy resolved more coarsely than `res`): the force decides.
            let unresolved = noisy || et == e;
            let tiny = unresolved && et <= e + res && max_abs(gt) < fmax;
            let curv = et - e - slope * alpha;
            if armijo || tiny {
                let acc = Accepted { alpha, energy: et };
                if refine && armijo && alpha < alpha0 && curv > 0.0 {
                    let (better, k) = parabola_minimum(
                        p,
                        line,
                        acc,
                        -slope * alpha * alpha / (2.0 * curv),
                        trial,
                    );
                    return (Some(better), evals + k);
                }
                return (Some(acc), evals);
            }
            let next = if curv > 0.0 {
                -slope * alpha * alpha / (2.0 * curv)
            } else {
                0.5 * alpha
            };
            alpha = next.clamp(0.1 * alpha, 0.5 * alpha);
        } else {
            alpha *= 0.1;
        }
    }
    (None, evals)
}

/// Tries `alpha_q` (the minimum of the parabola through an accepted point) if it lies well
/// short of the accepted `acc.alpha`; keeps whichever is lower, in `trial`.
fn parabola_minimum(
    p: &mut dyn Problem,
    &Line { x, s, .. }: &Line,
    acc: Accepted,
    alpha_q: f64,
    trial: &mut Trial,
) -> (Accepted, usize) {
    if !(alpha_q > 0.05 * acc.alpha && alpha_q < 0.8 * acc.alpha) {
        return (acc, 0);
    }
    let (mut xq, mut gq) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    axpy(&mut xq, x, alpha_q, s);
    let eq = p.gradient(&xq, &mut gq);
    if eq.is_finite() && eq < acc.energy {
        trial.x.copy_from_slice(&xq);
        trial.g.copy_from_slice(&gq);
        return (
            Accepted {
                alpha: alpha_q,
                energy: eq,
            },
            1,
        );
    }
    (acc, 1)
}

/// Doubles an accepted step along `s` while the energy keeps falling, up to `max` times and
/// never beyond `alpha_max`: where the energy is concave along `s` (leaving a saddle) a step
/// computed from curvature undershoots, and each doubling costs one evaluation instead of a
/// factorisation. `x`, `g` hold the accepted point `x0 + acc.alpha s` and are moved on; returns
/// the final point, the evaluations made and the doublings accepted.
pub fn expand(
    p: &mut dyn Problem,
    x: &mut [f64],
    g: &mut [f64],
    s: &[f64],
    mut acc: Accepted,
    limits: &Expansion,
    trial: &mut Trial,
) -> (Accepted, usize, usize) {
    let (xt, gt) = (&mut trial.x, &mut trial.g);
    let (mut evals, mut doublings) = (0, 0);
    for _ in 0..limits.max {
        if limits.start.elapsed().as_secs_f64() >= limits.max_seconds {
            break;
        }
        let a2 = (2.0 * acc.alpha).min(limits.alpha_max);
        if a2 <= acc.alpha {
            break;
        }
        // x sits at x0 + alpha s; step on by (a2 - alpha) s.
        axpy(xt, x, a2 - acc.alpha, s);
        let e2 = p.gradient(xt, gt);
        evals += 1;
        if !(e2.is_finite() && e2 < acc.energy) {
            break;
        }
        acc = Accepted {
            alpha: a2,
            energy: e2,
        };
        x.copy_from_slice(xt);
        g.copy_from_slice(gt);
        doublings += 1;
    }
    (acc, evals, doublings)
}

/// The largest `|alpha s_i|` and its index.
pub fn largest(s: &[f64], alpha: f64) -> (f64, usize) {
    s.iter().enumerate().fold((0.0, 0), |(m, k), (i, v)| {
        let a = (alpha * v).abs();
        if a > m {
            (a, i)
        } else {
            (m, k)
        }
    })
}
