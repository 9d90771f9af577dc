//! What a minimiser needs to know about the function it minimises.

use crate::sparse::SymCsc;

pub trait Problem {
    /// Number of unknowns.
    fn dim(&self) -> usize;

    /// The function value at `x`.
    fn energy(&mut self, x: &[f64]) -> f64;

    /// The value at `x`, and its gradient written to `g`.
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64;

    /// The Hessian at `x` (upper triangle; the sparsity pattern must be the same on every
    /// call, so that a symbolic factorisation can be reused). `None` if not available.
    fn hessian(&mut self, _x: &[f64]) -> Option<&SymCsc> {
        None
    }

    /// A positive semidefinite approximation of the Hessian at `x` with its pattern: the sum
    /// of every energy term's Hessian block with the block's negative eigenvalues set to zero.
    /// It equals the Hessian wherever every term is convex. `None` if not available.
    fn projected_hessian(&mut self, _x: &[f64]) -> Option<&SymCsc> {
        None
    }

    /// The largest step length `alpha` for which `x + alpha s` moves no part of the problem by
    /// more than `fraction` of its own size (for a network: no bond vector by more than that
    /// fraction of its length). Infinite where the problem has no such scale.
    fn step_limit(&mut self, _x: &[f64], _s: &[f64], _fraction: f64) -> f64 {
        f64::INFINITY
    }

    /// The round-off floor of the gradient at `x` in the max norm: how much the computed
    /// gradient changes under perturbations of `x` by one unit in the last place. A max force
    /// below a small multiple of it cannot be resolved.
    fn gradient_floor(&mut self, x: &[f64]) -> f64 {
        ulp_spread(self, x)
    }

    /// The caller's own reason to end a run at `x`, asked by CG every
    /// [`crate::solve::cg::INTERRUPT_EVERY`] iterations: true ends it as
    /// [`crate::solve::StopReason::Interrupted`]. A kick loop asks whether the state has left
    /// the plane, which answers what it runs the minimiser for. Never, unless overridden.
    fn interrupt(&mut self, _x: &[f64]) -> bool {
        false
    }
}

/// The spread of the gradient under three 1-ulp perturbations of every component of `x`, with
/// fixed pseudo-random signs (deterministic).
pub fn ulp_spread<P: Problem + ?Sized>(p: &mut P, x: &[f64]) -> f64 {
    spread_under(p, x, &|_, xi, up| next_float(xi, up))
}

/// The spread of the gradient under three perturbations `x_i -> perturb(i, x_i, up)` with fixed
/// pseudo-random directions `up` (deterministic): the largest change of any gradient component.
pub fn spread_under<P: Problem + ?Sized>(
    p: &mut P,
    x: &[f64],
    perturb: &dyn Fn(usize, f64, bool) -> f64,
) -> f64 {
    let n = x.len();
    let mut g0 = vec![0.0; n];
    let mut g1 = vec![0.0; n];
    p.gradient(x, &mut g0);
    let mut y = x.to_vec();
    let mut spread = 0.0f64;
    for round in 0..3u64 {
        for (i, (yi, &xi)) in y.iter_mut().zip(x).enumerate() {
            let h = (i as u64 ^ (round << 40)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let up = (h >> 63) == 1;
            *yi = perturb(i, xi, up);
        }
        p.gradient(&y, &mut g1);
        for (a, b) in g0.iter().zip(&g1) {
            spread = spread.max((a - b).abs());
        }
    }
    spread
}

/// The neighbouring float of `x` toward `+inf` (`up`) or `-inf`.
pub fn next_float(x: f64, up: bool) -> f64 {
    if x.is_nan() || x.is_infinite() {
        return x;
    }
    if x == 0.0 {
        let tiny = f64::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    let away = (x > 0.0) == up;
    f64::from_bits(if away { bits + 1 } else { bits - 1 })
}

#[cfg(test)]
mod tests {
    use super::next_float;

    #[test]
    fn next_float_steps_one_ulp() {
        assert_eq!(next_float(1.0, true), 1.0 + f64::EPSILON);
        assert_eq!(next_float(1.0, false), 1.0 - f64::EPSILON / 2.0);
        assert_eq!(next_float(-1.0, true), -1.0 + f64::EPSILON / 2.0);
        assert!(next_float(0.0, false) < 0.0);
    }
}
