//! Curvature pairs of the steps since the last factorisation, for quasi-Newton chord steps.
//!
//! A chord step solves with an earlier iterate's factorisation `M`; along a long shallow descent
//! (a wrinkle changing its wave number, segments snapping one by one) the Hessian drifts away
//! from `M` and plain chords shrink to short steps. The pairs `(s_k, y_k)` (step, change of the
//! gradient) of the accepted steps since `M` was made measure that drift along the path: the
//! L-BFGS two-loop recursion with `M` as its initial Hessian turns the chord into the step of a
//! matrix that agrees with `M` off the path and with the measured curvature along it (positive
//! definite as long as `M` is and every kept pair has `s.y > 0`).

use crate::numerics::dot;
use std::collections::VecDeque;

/// One pair: the step, the change of the gradient, and `1 / s.y`.
struct Pair {
    s: Vec<f64>,
    y: Vec<f64>,
    rho: f64,
}

/// The last `capacity` curvature pairs (none with capacity 0: plain chords).
pub(super) struct Memory {
    capacity: usize,
    pairs: VecDeque<Pair>,
    /// Coefficients of the first loop, reused by the second.
    a: Vec<f64>,
    /// The first loop's vector (kept to avoid an allocation per chord).
    q: Vec<f64>,
    /// Storage for the next pair, so that a rejected pair leaves the kept ones as they were.
    spare: Option<Pair>,
}

impl Memory {
    pub fn new(capacity: usize) -> Self {
        Memory {
            capacity,
            pairs: VecDeque::with_capacity(capacity),
            a: Vec::with_capacity(capacity),
            q: Vec::new(),
            spare: None,
        }
    }

    /// Forgets every pair (a new factorisation starts a new memory).
    pub fn clear(&mut self) {
        self.pairs.clear();
    }

    /// Records the step `x0 -> x1` with gradients `g0 -> g1`; a pair without positive
    /// curvature (`s.y <= 0`, negative curvature along the step) is not kept.
    pub fn record(&mut self, x0: &[f64], x1: &[f64], g0: &[f64], g1: &[f64]) {
        if self.capacity == 0 {
            return;
        }
        let mut p = self.spare.take().unwrap_or_else(|| Pair {
            s: vec![0.0; x0.len()],
            y: vec![0.0; x0.len()],
            rho: 0.0,
        });
        for (si, (a, b)) in p.s.iter_mut().zip(x1.iter().zip(x0)) {
            *si = a - b;
        }
        for (yi, (a, b)) in p.y.iter_mut().zip(g1.iter().zip(g0)) {
            *yi = a - b;
        }
        let sy = dot(&p.s, &p.y);
        if sy > 0.0 && sy.is_finite() {
            p.rho = 1.0 / sy;
            if self.pairs.len() == self.capacity {
                self.spare = self.pairs.pop_front();
            }
            self.pairs.push_back(p);
        } else {
            self.spare = Some(p);
        }
    }

    /// `s = -B^{-1} g`, `B` the L-BFGS update of `M` by the kept pairs; `solve(q, s)` must set
    /// `s = -M^{-1} q`.
    pub fn direction(&mut self, g: &[f64], s: &mut [f64], solve: impl FnOnce(&[f64], &mut [f64])) {
        let q = &mut self.q;
        q.clear();
        q.extend_from_slice(g);
        self.a.clear();
        for p in self.pairs.iter().rev() {
            let a = p.rho * dot(&p.s, q);
            for (qi, yi) in q.iter_mut().zip(&p.y) {
                *qi -= a * yi;
            }
            self.a.push(a);
        }
        // s = -r with r = M^{-1} q, then r += s_k (a_k - rho_k y_k.r), oldest pair first.
        solve(q, s);
        for (p, &a) in self.pairs.iter().zip(self.a.iter().rev()) {
            let b = -p.rho * dot(&p.y, s);
            for (si, pi) in s.iter_mut().zip(&p.s) {
                *si -= (a - b) * pi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direction satisfies the newest pair's secant equation: for `g = y_k` it is `-s_k`,
    /// whatever `M` and the older pairs; and it descends.
    #[test]
    fn the_newest_pair_holds_exactly() {
        let a = [[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]];
        let grad = |x: &[f64]| -> Vec<f64> {
            (0..3)
                .map(|i| (0..3).map(|j| a[i][j] * x[j]).sum::<f64>() - 1.0)
                .collect()
        };
        let mut m = Memory::new(2);
        let mut x = vec![0.0; 3];
        let mut last = (vec![], vec![]);
        for k in 0..3 {
            let mut x1 = x.clone();
            x1[k] += 0.5 + 0.1 * k as f64;
            x1[(k + 1) % 3] -= 0.2;
            let (g0, g1) = (grad(&x), grad(&x1));
            m.record(&x, &x1, &g0, &g1);
            last = (
                x1.iter().zip(&x).map(|(p, q)| p - q).collect::<Vec<f64>>(),
                g1.iter().zip(&g0).map(|(p, q)| p - q).collect::<Vec<f64>>(),
            );
            x = x1;
        }
        let plain = |q: &[f64], s: &mut [f64]| {
            for (si, qi) in s.iter_mut().zip(q) {
                *si = -0.5 * qi;
            }
        };
        let mut s = vec![0.0; 3];
        m.direction(&last.1, &mut s, plain);
        for (si, sk) in s.iter().zip(&last.0) {
            assert!((si + sk).abs() < 1e-12, "{si} vs -{sk}");
        }
        let g = grad(&x);
        m.direction(&g, &mut s, plain);
        assert!(dot(&g, &s) < 0.0);
    }

    /// Without pairs the direction is the plain chord `-M^{-1} g`; a pair of negative
    /// curvature is not kept.
    #[test]
    fn no_pairs_is_the_plain_chord() {
        let mut m = Memory::new(4);
        m.record(&[0.0, 0.0], &[1.0, 0.0], &[0.0, 0.0], &[-1.0, 0.0]);
        let mut s = vec![0.0; 2];
        m.direction(&[2.0, -4.0], &mut s, |q, s| {
            for (si, qi) in s.iter_mut().zip(q) {
                *si = -0.5 * qi;
            }
        });
        assert_eq!(s, vec![-1.0, 2.0]);
    }

    /// A rejected pair leaves a full memory as it was: the direction is the same to the bit
    /// before and after it.
    #[test]
    fn a_rejected_pair_keeps_a_full_memory() {
        let mut m = Memory::new(2);
        m.record(&[0.0, 0.0], &[1.0, 0.0], &[0.0, 0.0], &[2.0, 0.5]);
        m.record(&[1.0, 0.0], &[1.0, 1.0], &[2.0, 0.5], &[2.5, 3.5]);
        let chord = |q: &[f64], s: &mut [f64]| {
            for (si, qi) in s.iter_mut().zip(q) {
                *si = -0.5 * qi;
            }
        };
        let (mut before, mut after) = (vec![0.0; 2], vec![0.0; 2]);
        m.direction(&[1.0, -3.0], &mut before, chord);
        m.record(&[1.0, 1.0], &[2.0, 1.0], &[2.5, 3.5], &[1.0, 3.5]);
        assert_eq!(m.pairs.len(), 2);
        m.direction(&[1.0, -3.0], &mut after, chord);
        assert_eq!(before, after);
    }
}
