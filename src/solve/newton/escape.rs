//! A step out of a saddle along the most negative curvature of a modified `LBL^T` factorisation.

use super::search::{resolution, Trial};
use crate::numerics::axpy;
use crate::solve::ldlt::ModifiedLdlt;
use crate::solve::Problem;

/// Saddle escapes per run before a stall is final.
pub const MAX_ESCAPES: usize = 100;

/// The first trial length's predicted decrease `|lambda| a^2 / 2`, in units of the energy's
/// resolution: far enough above the rounding that a real decrease shows.
const FIRST_DECREASE: f64 = 1e4;

/// Halvings of the first length before the escape gives up: `2^-20` of it predicts a decrease
/// far below the resolution.
const MAX_HALVINGS: usize = 20;

/// Doublings of an accepted length while the energy falls: `2^60` of it is beyond any length
/// the cell allows, so the energy stops the doubling, not this count.
const MAX_DOUBLINGS: usize = 60;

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
/// `|lambda| a^2 / 2` is [`FIRST_DECREASE`] times the energy's resolution (halved while that
/// does not lower the energy), then doubled while the energy keeps falling: energy evaluations instead of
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
    trial: &mut Trial,
) -> (Option<Escape>, usize) {
    let (xt, gt) = (&mut trial.x, &mut trial.g);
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
    let mut a = (2.0 * FIRST_DECREASE * resolution(e) / -lambda).sqrt();
    let mut best = None;
    for _ in 0..MAX_HALVINGS {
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
    for _ in 0..MAX_DOUBLINGS {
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
