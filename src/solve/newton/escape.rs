//! A step out of a saddle along the most negative curvature of a modified `LBL^T` factorisation.

use super::search::resolution;
use super::{Iterate, NewtonSolver, Outcome, StepKind};
use crate::numerics::{axpy, max_abs};
use crate::solve::ldlt::ModifiedLdlt;
use crate::solve::Problem;

/// Saddle escapes per run before a stall is final.
pub const MAX_ESCAPES: usize = 100;

/// An accepted [`escape_saddle`] step: its length along the direction, the energy reached,
/// and its largest component with that component's index.
pub struct Escape {
    pub alpha: f64,
    pub energy: f64,
    pub step_max: f64,
    pub step_dof: usize,
}

/// One step from a saddle along the most negative eigen-direction `d` of the last
/// factorisation (Bunch-Kaufman only): first the length whose predicted decrease
/// `|lambda| a^2 / 2` is 1e4 times the energy's resolution (halved while that does not lower
/// the energy), then doubled while the energy keeps falling: energy evaluations instead of
/// the one factorisation per doubling the modified step takes. Returns the step, with `x`
/// and `g` moved there, or `None` (and `x`, `g` untouched); and the evaluations made.
/// Measured on a stagnated planar sweep (random `eta = 32` seed 3, 0.07 -> 0.08): the modified
/// step grew the unstable component from 7e-16 to 7e-10 over 21 factorisations, energy
/// unchanged in 13 digits, and stopped as stagnated.
pub fn escape_saddle(
    p: &mut dyn Problem,
    ldlt: &mut ModifiedLdlt,
    x: &mut [f64],
    g: &mut [f64],
    e: f64,
    xt: &mut [f64],
    gt: &mut [f64],
) -> (Option<Escape>, usize) {
    if !ldlt.can_split() {
        return (None, 0);
    }
    let n = x.len();
    let (mut w, mut z, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    ldlt.forward(g, &mut w);
    let Some(lambda) = ldlt.most_negative_direction(&w, &mut z) else {
        return (None, 0);
    };
    ldlt.backward(&mut z, &mut d);
    let mut evals = 0;
    let mut trial = |a: f64, xt: &mut [f64]| {
        axpy(xt, x, a, &d);
        evals += 1;
        p.energy(xt)
    };
    let mut a = (2e4 * resolution(e) / -lambda).sqrt();
    let mut best = None;
    for _ in 0..20 {
        let et = trial(a, xt);
        if et.is_finite() && et < e {
            best = Some((a, et));
            break;
        }
        a *= 0.5;
    }
    let Some((mut a, mut eb)) = best else {
        return (None, evals);
    };
    for _ in 0..60 {
        let et = trial(2.0 * a, xt);
        if !(et.is_finite() && et < eb) {
            break;
        }
        a *= 2.0;
        eb = et;
    }
    axpy(xt, x, a, &d);
    let energy = p.gradient(xt, gt);
    x.copy_from_slice(xt);
    g.copy_from_slice(gt);
    let (step_max, step_dof) = super::search::largest(&d, a);
    let step = Escape {
        alpha: a,
        energy,
        step_max,
        step_dof,
    };
    (Some(step), evals + 1)
}

/// A step out of a saddle along the most negative curvature of the exact Hessian factorised
/// in `solver.ldlt` at `x`, where that Hessian has `negative_pivots > 0` and the run has
/// escaped fewer than [`MAX_ESCAPES`] times (`escapes`, counted here). Moves `x`, `g` and
/// returns the new energy and max force, or `None` where no such step is taken.
#[allow(clippy::too_many_arguments)]
pub(super) fn escape(
    solver: &mut NewtonSolver,
    p: &mut dyn Problem,
    (x, g): (&mut [f64], &mut [f64]),
    e: f64,
    negative_pivots: usize,
    escapes: &mut usize,
    out: &mut Outcome,
    observe: &mut dyn FnMut(&Iterate),
) -> Option<(f64, f64)> {
    if negative_pivots == 0 || *escapes >= MAX_ESCAPES {
        return None;
    }
    let ldlt = solver.ldlt.as_mut()?;
    let (mut xt, mut gt) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    let (step, evals) = escape_saddle(p, ldlt, x, g, e, &mut xt, &mut gt);
    out.evaluations += evals;
    let step = step?;
    out.iterations += 1;
    solver.stats.escapes += 1;
    *escapes += 1;
    let fmax = max_abs(g);
    observe(&Iterate {
        iteration: out.iterations,
        energy: step.energy,
        max_force: fmax,
        alpha: step.alpha,
        kind: StepKind::Escape,
        negative_pivots,
        step_max: step.step_max,
        step_dof: step.step_dof,
        evaluations: evals,
    });
    Some((step.energy, fmax))
}
