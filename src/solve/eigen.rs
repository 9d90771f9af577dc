//! The lowest eigenvalue of a sparse symmetric matrix: shift-invert Lanczos on a Bunch-Kaufman
//! `LBL^T` factorisation, and the matrix's inertia below a margin. Sequential, with a fixed
//! start vector and dot products summed in a fixed order, so the bits are reproducible.

use crate::error::Error;
use crate::numerics::add_scaled;
use crate::solve::ldlt::{ModifiedLdlt, Ordering, PivotRule};
use crate::sparse::SymCsc;

/// The scale of "zero" for an eigenvalue, relative to `max |a_ii|`: the first shift sits this far
/// below zero, and the second pass's shift at least this far below the first estimate (the
/// pivot floor of the factorisation lies far below, at 1e-18).
const ZERO_SCALE: f64 = 1e-8;

/// The shift is lowered by factors of 10 from `-ZERO_SCALE max |a_ii|` down to this multiple of
/// `-max |a_ii|`, then the search gives up ([`Error::NoDefiniteShift`]): the Gershgorin discs of
/// a Hessian with a few neighbours per row reach only a few `max |a_ii|` below zero.
const LOWEST_SHIFT: f64 = 1e8;

/// An estimate is resolved when its error is below this fraction of its magnitude (or below the
/// absolute resolution asked for); the second pass also keeps its shift this fraction below it.
const RELATIVE_RESOLUTION: f64 = 1e-3;

/// Lanczos runs are extended by doublings up to this multiple of the steps asked for.
const MAX_EXTENSION: usize = 16;

/// Tries of the second pass's shift, its distance quadrupled each time (`4^60`: any gap).
const MAX_RESHIFTS: usize = 60;

/// A residual below this fraction of its step's Rayleigh quotient: the Krylov space is
/// invariant to rounding, and Lanczos stops.
const BREAKDOWN: f64 = 1e-14;

/// The irregular part of the fixed start vector: the fractional parts of multiples of the golden
/// ratio's inverse, which no symmetry of a lattice makes orthogonal to the lowest mode.
const GOLDEN: f64 = 0.618_033_988_75;

/// Lowest eigenvalue of a symmetric matrix with a full diagonal pattern.
pub struct LowestEigen {
    ldlt: ModifiedLdlt,
    shifted: SymCsc,
    diag_at: Vec<usize>,
    steps: usize,
    resolution: f64,
    /// Numeric factorisations made so far (inertia counts and shift-invert).
    pub factorizations: usize,
}

impl LowestEigen {
    /// Analyses `a`'s pattern for `steps` Lanczos steps (doubled up to [`MAX_EXTENSION`] times
    /// until an estimate's error is below `resolution` or [`RELATIVE_RESOLUTION`] of its
    /// magnitude), factorising with `ordering`.
    pub fn new(
        a: &SymCsc,
        steps: usize,
        resolution: f64,
        ordering: Ordering,
    ) -> Result<Self, Error> {
        let mut diag_at = Vec::with_capacity(a.n);
        for c in 0..a.n {
            let end = a.col_ptr[c + 1];
            if end == a.col_ptr[c] || a.row_idx[end - 1] != c {
                return Err(Error::NoDiagonal { column: c });
            }
            diag_at.push(end - 1);
        }
        Ok(LowestEigen {
            ldlt: ModifiedLdlt::analyse_with(a, PivotRule::BunchKaufman, ordering)?,
            shifted: a.clone(),
            diag_at,
            steps: steps.max(2),
            resolution,
            factorizations: 0,
        })
    }

    /// Factorises `a - sigma I`; returns its negative inertia (`usize::MAX` if a pivot had to
    /// be floored: numerically singular).
    fn factor(&mut self, a: &SymCsc, sigma: f64) -> Result<usize, Error> {
        self.shifted.values.copy_from_slice(&a.values);
        for &k in &self.diag_at {
            self.shifted.values[k] -= sigma;
        }
        let inertia = self.ldlt.factorize(&self.shifted)?;
        self.factorizations += 1;
        Ok(if inertia.floored > 0 {
            usize::MAX
        } else {
            inertia.negative
        })
    }

    /// Eigenvalues of `a` below `-margin` (the inertia of `a + margin I`; `usize::MAX`:
    /// singular to the pivot floor).
    pub fn count_below(&mut self, a: &SymCsc, margin: f64) -> Result<usize, Error> {
        self.factor(a, -margin)
    }

    /// `(lambda_min, error estimate)` of `a` (same pattern as at construction).
    ///
    /// Shift-invert: `sigma` is lowered from `-ZERO_SCALE max|a_ii|` by factors of 10 until
    /// `a - sigma I` is positive definite (inertia), so every eigenvalue lies above `sigma` and
    /// the largest eigenvalue `theta` of `(a - sigma I)^{-1}` gives `lambda_min = sigma +
    /// 1/theta`. `theta` comes from Lanczos with full reorthogonalisation from a fixed start
    /// vector; the error estimate is the Ritz residual `|beta_m s_m|` mapped back,
    /// `|beta_m s_m| / theta^2`.
    pub fn lowest(&mut self, a: &SymCsc) -> Result<(f64, f64), Error> {
        let n = a.n;
        let dmax = self
            .diag_at
            .iter()
            .map(|&k| a.values[k].abs())
            .fold(0.0f64, f64::max);
        if dmax == 0.0 || !dmax.is_finite() {
            return Err(Error::BadDiagonal);
        }
        let mut sigma = -ZERO_SCALE * dmax;
        while self.factor(a, sigma)? != 0 {
            sigma *= 10.0;
            if sigma < -LOWEST_SHIFT * dmax {
                return Err(Error::NoDefiniteShift);
            }
        }
        let (lam, err) = self.resolved_lanczos(n, sigma);
        // Second pass with the shift just below the first estimate (an upper bound of
        // lambda_min), where shift-invert separates the lowest eigenvalue far better.
        if lam - sigma > RELATIVE_RESOLUTION * (lam.abs() + ZERO_SCALE * dmax) {
            let mut delta = RELATIVE_RESOLUTION * lam.abs() + ZERO_SCALE * dmax + err;
            for _ in 0..MAX_RESHIFTS {
                let s2 = lam - delta;
                if s2 <= sigma {
                    break;
                }
                if self.factor(a, s2)? == 0 {
                    return Ok(self.resolved_lanczos(n, s2));
                }
                delta *= 4.0;
            }
        }
        Ok((lam, err))
    }

    /// Lanczos on `(a - sigma I)^{-1}` (factor in store) with `steps` steps, extended (up to
    /// [`MAX_EXTENSION`] times) by doublings until the estimate is resolved: its error below
    /// `resolution` or [`RELATIVE_RESOLUTION`] of its magnitude. One run is extended rather than restarted: the first `m` steps of
    /// a longer run are those of an `m`-step run, so each checkpoint's estimate is the `m`-step
    /// estimate, at the cost of the longest run only.
    fn resolved_lanczos(&mut self, n: usize, sigma: f64) -> (f64, f64) {
        let mut run = Lanczos::start(n);
        let mut m = self.steps.min(n);
        loop {
            run.extend_to(&mut self.ldlt, m);
            let (lam, err) = run.estimate(sigma);
            if err <= self.resolution.max(RELATIVE_RESOLUTION * lam.abs())
                || m >= n
                || m >= MAX_EXTENSION * self.steps
                || run.broke_down
            {
                return (lam, err);
            }
            m = (2 * m).min(n);
        }
    }
}

/// A Lanczos run on the inverse of a factorised matrix, with full reorthogonalisation, from a
/// fixed start vector.
struct Lanczos {
    /// The orthonormal basis so far.
    q: Vec<Vec<f64>>,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    /// The last step's residual, not yet normalised into the next basis vector.
    next: Option<Vec<f64>>,
    /// The Krylov space is invariant (a residual below rounding): no further steps.
    broke_down: bool,
}

impl Lanczos {
    fn start(n: usize) -> Self {
        // Fixed start vector: smooth plus a deterministic irregular part, so it is not
        // orthogonal to the lowest mode by symmetry.
        let mut v: Vec<f64> = (0..n)
            .map(|i| 1.0 + 0.5 * ((i as f64) * GOLDEN).fract())
            .collect();
        normalize(&mut v);
        Lanczos {
            q: vec![v],
            alpha: Vec::new(),
            beta: Vec::new(),
            next: None,
            broke_down: false,
        }
    }

    /// Steps until there are `m` (or the space is invariant).
    fn extend_to(&mut self, ldlt: &mut ModifiedLdlt, m: usize) {
        while self.alpha.len() < m && !self.broke_down {
            if let Some(mut w) = self.next.take() {
                let bj = *self.beta.last().expect("a residual follows a step");
                w.iter_mut().for_each(|x| *x /= bj);
                self.q.push(w);
            }
            let j = self.alpha.len();
            let mut w = self.q[j].clone();
            ldlt.solve_in_place(&mut w);
            let aj = dot(&w, &self.q[j]);
            self.alpha.push(aj);
            // The three-term recurrence, then full reorthogonalisation against the whole basis,
            // repeated only where it removed more than 1 - 1/sqrt(2) of the residual's norm
            // (the Daniel-Gragg-Kaufman-Stewart test: twice is enough, and once is enough
            // unless the residual was nearly in the span).
            add_scaled(&mut w, -aj, &self.q[j]);
            if j > 0 {
                add_scaled(&mut w, -self.beta[j - 1], &self.q[j - 1]);
            }
            let mut norm2 = dot(&w, &w);
            for _ in 0..2 {
                let before = norm2;
                for qi in &self.q {
                    let c = dot(&w, qi);
                    add_scaled(&mut w, -c, qi);
                }
                norm2 = dot(&w, &w);
                if norm2 >= 0.5 * before {
                    break;
                }
            }
            let bj = norm2.sqrt();
            self.beta.push(bj);
            if bj <= BREAKDOWN * aj.abs() {
                self.broke_down = true;
            } else {
                self.next = Some(w);
            }
        }
    }

    /// `(lambda_min, error)`: the largest Ritz value `theta` of the tridiagonal matrix maps to
    /// `sigma + 1/theta`; the Ritz residual `|beta_m s_m|` maps to `|beta_m s_m| / theta^2`.
    fn estimate(&self, sigma: f64) -> (f64, f64) {
        let (alpha, beta) = (&self.alpha, &self.beta);
        let k = alpha.len();
        let t = nalgebra::DMatrix::from_fn(k, k, |i, j| {
            if i == j {
                alpha[i]
            } else if i + 1 == j {
                beta[i]
            } else if j + 1 == i {
                beta[j]
            } else {
                0.0
            }
        });
        let eig = nalgebra::SymmetricEigen::new(t);
        let best = (0..k)
            .max_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]))
            .expect("k >= 1");
        let theta = eig.eigenvalues[best];
        let resid = (beta[k - 1] * eig.eigenvectors[(k - 1, best)]).abs();
        (sigma + 1.0 / theta, resid / (theta * theta))
    }
}

fn normalize(v: &mut [f64]) {
    let n = dot(v, v).sqrt();
    v.iter_mut().for_each(|x| *x /= n);
}

/// Inner product in eight interleaved partial sums added in a fixed order: the compiler can
/// vectorise it without reordering anything, so the bits are the same on every machine.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = 8;
    let mut acc = [0.0f64; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..LANES {
            acc[k] += x[k] * y[k];
        }
    }
    let half = |a: &[f64]| (a[0] + a[1]) + (a[2] + a[3]);
    (half(&acc[..4]) + half(&acc[4..])) + tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::tridiag;

    #[test]
    fn lowest_eigenvalue_of_a_known_spectrum() {
        // Eigenvalues of tridiag(-1, d, -1): d - 2 cos(k pi/(n+1)), k = 1..n.
        let n = 200;
        for d in [2.5, 2.0, 1.9] {
            let a = tridiag(n, d);
            let mut e = LowestEigen::new(&a, 60, 0.0, Ordering::default()).unwrap();
            let (l, err) = e.lowest(&a).unwrap();
            let want = d - 2.0 * (std::f64::consts::PI / (n as f64 + 1.0)).cos();
            assert!(
                (l - want).abs() < 1e-9,
                "d = {d}: {l} vs {want} (err {err})"
            );
            let neg = e.count_below(&a, 0.0).unwrap();
            let count = (1..=n)
                .filter(|&k| {
                    d - 2.0 * (k as f64 * std::f64::consts::PI / (n as f64 + 1.0)).cos() < 0.0
                })
                .count();
            assert_eq!(neg, count, "d = {d}");
        }
    }

    /// The basis stays orthonormal to rounding over a long run (the second reorthogonalisation
    /// pass is made only where the first removed much), on a spectrum whose lowest eigenvalues
    /// cluster (where Lanczos loses orthogonality fastest); the fixed-order dot is the plain
    /// one up to rounding.
    #[test]
    fn the_basis_stays_orthonormal() {
        let n = 400;
        let a = tridiag(n, 2.0);
        let mut ldlt =
            ModifiedLdlt::analyse_with(&a, PivotRule::BunchKaufman, Ordering::default()).unwrap();
        ldlt.factorize(&a).unwrap();
        let mut run = Lanczos::start(n);
        run.extend_to(&mut ldlt, 150);
        assert_eq!(run.q.len(), 150);
        let mut worst = 0.0f64;
        for (i, qi) in run.q.iter().enumerate() {
            for qj in &run.q[..=i] {
                let want = if std::ptr::eq(qi, qj) { 1.0 } else { 0.0 };
                worst = worst.max((dot(qi, qj) - want).abs());
            }
        }
        assert!(
            worst < 1e-12,
            "largest departure from orthonormality {worst:e}"
        );
        let (x, y): (Vec<f64>, Vec<f64>) = (0..1001)
            .map(|i| ((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos()))
            .unzip();
        let plain: f64 = x.iter().zip(&y).map(|(p, q)| p * q).sum();
        assert!((dot(&x, &y) - plain).abs() < 1e-12 * plain.abs().max(1.0));
    }
}
