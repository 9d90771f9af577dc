//! What several test files share: scratch directories, finite-difference checks of a
//! [`Problem`]'s derivatives, and test problems with known minima. Each test file is its own
//! crate and uses part of this, hence the `dead_code` allowance.
#![allow(dead_code)]

use std::path::PathBuf;
use wrinkling::solve::Problem;
use wrinkling::sparse::SymCsc;

/// `<tmp>/wrinkling-<group>-<pid>-<name>`, removed if it exists (tests run in parallel, each
/// with a name of its own).
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("wrinkling-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// [`scratch`], created empty.
pub fn scratch_dir(group: &str, name: &str) -> PathBuf {
    let d = scratch(group, name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Finite-difference checks.
pub mod fd {
    use super::*;

    /// Asserts that every component of `p`'s gradient at `x` matches the central difference
    /// of the energy with step `h`, within `rel * max|g| + abs`; returns the gradient.
    pub fn assert_gradient(
        p: &mut dyn Problem,
        x: &[f64],
        h: f64,
        (rel, abs): (f64, f64),
        label: &str,
    ) -> Vec<f64> {
        let n = x.len();
        let mut g = vec![0.0; n];
        p.gradient(x, &mut g);
        let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut y = x.to_vec();
        for i in 0..n {
            y[i] = x[i] + h;
            let ep = p.energy(&y);
            y[i] = x[i] - h;
            let em = p.energy(&y);
            y[i] = x[i];
            let fd = (ep - em) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= rel * gmax + abs,
                "{label} dof {i}: analytic {} vs fd {fd}",
                g[i]
            );
        }
        g
    }

    /// Asserts that the given columns of the Hessian `hess` at `x` match the central
    /// differences of `p`'s gradient with step `h`, within `rel * max|H_ij|`.
    pub fn assert_hessian_columns(
        p: &mut dyn Problem,
        hess: &SymCsc,
        x: &[f64],
        columns: &[usize],
        h: f64,
        rel: f64,
    ) {
        let n = x.len();
        let hmax = hess.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        let mut y = x.to_vec();
        for &j in columns {
            y[j] = x[j] + h;
            p.gradient(&y, &mut gp);
            y[j] = x[j] - h;
            p.gradient(&y, &mut gm);
            y[j] = x[j];
            for i in 0..n {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                let an = hess.get(i, j);
                assert!(
                    (fd - an).abs() <= rel * hmax,
                    "H[{i},{j}]: analytic {an} vs fd {fd}"
                );
            }
        }
    }

    /// `H v` by central differences of `p`'s gradient along `v` with step `h`.
    pub fn hessian_times(p: &mut dyn Problem, x: &[f64], v: &[f64], h: f64) -> Vec<f64> {
        let n = x.len();
        let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
        let xp: Vec<f64> = x.iter().zip(v).map(|(a, b)| a + h * b).collect();
        let xm: Vec<f64> = x.iter().zip(v).map(|(a, b)| a - h * b).collect();
        p.gradient(&xp, &mut gp);
        p.gradient(&xm, &mut gm);
        (0..n).map(|k| (gp[k] - gm[k]) / (2.0 * h)).collect()
    }
}

/// Test problems with known minima.
pub mod problems {
    use super::*;

    /// The chained Rosenbrock function `sum_i (1 - x_i)^2 + 100 (x_{i+1} - x_i^2)^2` in `n`
    /// dimensions, minimum 0 at `x = 1`, indefinite away from the valley; with its sparse
    /// Hessian and its projected Hessian (every term's Hessian with its negative eigenvalues set
    /// to zero).
    pub struct Rosenbrock {
        pub n: usize,
        h: SymCsc,
    }

    impl Rosenbrock {
        pub fn new(n: usize) -> Self {
            assert!(n >= 2);
            Rosenbrock {
                n,
                h: SymCsc::default(),
            }
        }

        /// The tridiagonal pattern with `diag(i)` and `off(i)` (entry `(i, i + 1)`) filled in.
        fn tridiagonal(&mut self, diag: impl Fn(usize) -> f64, off: impl Fn(usize) -> f64) {
            let (mut col_ptr, mut row_idx, mut values) = (vec![0], vec![], vec![]);
            for c in 0..self.n {
                if c > 0 {
                    row_idx.push(c - 1);
                    values.push(off(c - 1));
                }
                row_idx.push(c);
                values.push(diag(c));
                col_ptr.push(row_idx.len());
            }
            self.h = SymCsc {
                n: self.n,
                col_ptr,
                row_idx,
                values,
            };
        }
    }

    impl Problem for Rosenbrock {
        fn dim(&self) -> usize {
            self.n
        }
        fn energy(&mut self, x: &[f64]) -> f64 {
            (0..self.n - 1)
                .map(|i| (1.0 - x[i]).powi(2) + 100.0 * (x[i + 1] - x[i] * x[i]).powi(2))
                .sum()
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
            g.iter_mut().for_each(|v| *v = 0.0);
            for i in 0..self.n - 1 {
                let r = x[i + 1] - x[i] * x[i];
                g[i] += -2.0 * (1.0 - x[i]) - 400.0 * x[i] * r;
                g[i + 1] += 200.0 * r;
            }
            self.energy(x)
        }
        fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
            let n = self.n;
            // Term i: (1 - x_i)^2 + 100 (x_{i+1} - x_i^2)^2 on (i, i + 1).
            let diag = |c: usize| {
                let own = (c + 1 < n).then(|| 2.0 - 400.0 * (x[c + 1] - 3.0 * x[c] * x[c]));
                let prev = (c > 0).then_some(200.0);
                match (own, prev) {
                    (Some(a), Some(b)) => a + b,
                    (Some(a), None) | (None, Some(a)) => a,
                    (None, None) => 0.0,
                }
            };
            self.tridiagonal(diag, |i| -400.0 * x[i]);
            Some(&self.h)
        }
        fn projected_hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
            // (1 - x_i)^2: 2 at (i, i); 100 r^2 with r = x_{i+1} - x_i^2:
            // 200 [[4 x_i^2 - 2r, -2 x_i], [-2 x_i, 1]], projected.
            let n = self.n;
            let parts: Vec<[f64; 3]> = (0..n - 1)
                .map(|i| {
                    let r = x[i + 1] - x[i] * x[i];
                    psd2(200.0 * (4.0 * x[i] * x[i] - 2.0 * r), -400.0 * x[i], 200.0)
                })
                .collect();
            let diag = |c: usize| {
                let own = (c + 1 < n).then(|| 2.0 + parts[c][0]);
                let prev = (c > 0).then(|| parts[c - 1][2]);
                match (own, prev) {
                    (Some(a), Some(b)) => a + b,
                    (Some(a), None) | (None, Some(a)) => a,
                    (None, None) => 0.0,
                }
            };
            self.tridiagonal(diag, |i| parts[i][1]);
            Some(&self.h)
        }
    }

    /// The positive semidefinite part of `[[a, b], [b, c]]`, as `[a', b', c']`.
    pub fn psd2(a: f64, b: f64, c: f64) -> [f64; 3] {
        let mid = 0.5 * (a + c);
        let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
        let (l1, l2) = (mid + rad, mid - rad);
        if l2 >= 0.0 {
            return [a, b, c];
        }
        if l1 <= 0.0 {
            return [0.0; 3];
        }
        let t = 0.5 * (2.0 * b).atan2(a - c);
        let (sn, cs) = t.sin_cos();
        [l1 * cs * cs, l1 * cs * sn, l1 * sn * sn]
    }
}
