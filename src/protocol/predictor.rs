//! Tangent predictor: the first step of a strain increment along the equilibrium branch.
//!
//! After the affine step `gamma_0 -> gamma_1` the state `w` (nonaffine displacement of the
//! minimum at `gamma_0`) is far off the branch: the affine step overcompresses long segments, so
//! the Hessian at `(w, gamma_1)` is indefinite (~50-70 negative pivots on random `eta = 47` in
//! 3D) and Newton crawls past saddles with short steps. The Hessian of the previous minimum
//! `H(w, gamma_0)` is positive definite, and `g(w, gamma_1) ~ (dg/dgamma) delta_gamma` since
//! `g(w, gamma_0) = 0`, so `s = -H(w, gamma_0)^{-1} g(w, gamma_1)` is the linear response of the
//! minimum to the strain step (the tangent of the branch, as in continuation methods). The
//! minimisation still starts at the affine state: `s` is its first search direction, accepted
//! only where it lowers both energy and max force ([`Predictor::apply`]). Measured with an
//! energy-only acceptance on the 3D increment `0.02 -> 0.03` of random `eta = 47` seed 1 in
//! 1.5 x 1.5 (`l_b = 2.5e-3`, eps 1e-10, one core): Newton needed 16 iterations after the
//! predictor instead of 57, and both reached `E = 5.301775361306e-3`.

use crate::model::Model;
use crate::numerics::max_abs;
use crate::solve::ldlt::{ModifiedLdlt, Ordering};
use crate::solve::newton::SharedOptions;
use std::time::Instant;

/// Halvings of the predicted step before it is given up (the state stays affine).
const MAX_HALVINGS: usize = 30;

/// What one prediction cost and did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Prediction {
    pub evaluations: usize,
    pub factorizations: usize,
    pub seconds: f64,
}

/// A tangent predictor that keeps its symbolic analysis across the increments of a sweep.
#[derive(Default)]
pub struct Predictor {
    ldlt: Option<ModifiedLdlt>,
    ordering: Ordering,
}

impl Predictor {
    /// A predictor whose factorisations use `ordering` (as the sweep's Newton solver does).
    pub fn with_ordering(ordering: Ordering) -> Self {
        Predictor {
            ldlt: None,
            ordering,
        }
    }

    /// Moves `x` (the previous minimum, at `model.gamma` after the affine step to it) along
    /// `-H(x, gamma_prev)^{-1} g(x, gamma)`, halving the step until both the energy and the max
    /// force fall. The pivots are modified as in Newton's method ([`SharedOptions`] defaults), so
    /// the direction descends even if the previous state was not a minimum. The force test
    /// matters: from the flat reference state `H_zz` is singular, the floored pivots turn the
    /// random kick's forces into huge `z` steps, and a step cut until only the energy falls
    /// can still fold a short segment (random `eta = 32` seed 2 in 1.5 x 1.5, kick seed 2:
    /// max force 7e4 after 1000 Newton iterations at `gamma = 0.01`, 1e11 at 0.02).
    pub fn apply(&mut self, model: &mut Model, x: &mut [f64], gamma_prev: f64) -> Prediction {
        let t = Instant::now();
        let opt = SharedOptions::default();
        let gamma = model.gamma;
        model.gamma = gamma_prev;
        let h = model.hessian(x);
        if !self
            .ldlt
            .as_ref()
            .is_some_and(|l| l.matches(h, opt.pivot_rule, self.ordering))
        {
            self.ldlt = ModifiedLdlt::analyse_with(h, opt.pivot_rule, self.ordering).ok();
        }
        let mut out = Prediction::default();
        let Some(ldlt) = self.ldlt.as_mut() else {
            model.gamma = gamma;
            return out;
        };
        opt.set_floors(ldlt);
        let factored = ldlt.factorize(h).is_ok();
        model.gamma = gamma;
        if !factored {
            return out;
        }
        out.factorizations = 1;
        let mut s = vec![0.0; x.len()];
        let e0 = model.gradient(x, &mut s);
        let f0 = max_abs(&s);
        out.evaluations = 1;
        for v in s.iter_mut() {
            *v = -*v;
        }
        ldlt.solve_in_place(&mut s);
        let mut xt = vec![0.0; x.len()];
        let mut gt = vec![0.0; x.len()];
        let mut alpha = 1.0;
        for _ in 0..MAX_HALVINGS {
            for ((t, &xi), &si) in xt.iter_mut().zip(x.iter()).zip(&s) {
                *t = xi + alpha * si;
            }
            let e = model.gradient(&xt, &mut gt);
            out.evaluations += 1;
            if e < e0 && max_abs(&gt) < f0 {
                x.copy_from_slice(&xt);
                break;
            }
            alpha *= 0.5;
        }
        out.seconds = t.elapsed().as_secs_f64();
        out
    }
}
