//! The first-order solvers (CG, FIRE, L-BFGS) on problems with known minima, under impossible
//! budgets, on NaN-producing problems, and on a small triangular network.
//!
//! Distances to the minimum are judged against the bound a tolerance implies, not tuned
//! numbers: near a minimum with smallest Hessian eigenvalue `lambda_min`,
//! `|x - x*|_2 <= |g|_2 / lambda_min` and `E - E* <= |g|_2^2 / (2 lambda_min)` (exact for a
//! quadratic; for a non-quadratic problem we allow a factor 2 for the nonlinearity).

mod common;

use common::problems::Rosenbrock;
use nalgebra::{DMatrix, SymmetricEigen};
use proptest::prelude::*;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::numerics::max_abs;
use wrinkling::solve::linesearch::ENERGY_NOISE;
use wrinkling::solve::{cg, fire, lbfgs, Problem, Report, Settings, StopReason};

type Solver = fn(&mut dyn Problem, &mut [f64], &Settings) -> Report;
const SOLVERS: [(&str, Solver); 3] = [
    ("cg", cg::minimize),
    ("fire", fire::minimize),
    ("lbfgs", lbfgs::minimize),
];

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn smallest_eigenvalue(h: &[Vec<f64>]) -> f64 {
    let n = h.len();
    let m = DMatrix::from_fn(n, n, |i, j| h[i][j]);
    SymmetricEigen::new(m).eigenvalues.min()
}

/// `f = (x - c)^T A (x - c) / 2`.
struct Quadratic {
    a: Vec<Vec<f64>>,
    c: Vec<f64>,
}

impl Quadratic {
    /// Diagonal `10^(3 k / (n - 1))`: eigenvalues 1 to 1000.
    fn diagonal(n: usize) -> Self {
        let a = (0..n)
            .map(|i| {
                let mut row = vec![0.0; n];
                row[i] = 10f64.powf(3.0 * i as f64 / (n - 1) as f64);
                row
            })
            .collect();
        let c = (0..n).map(|i| (i as f64 + 0.5).sin()).collect();
        Quadratic { a, c }
    }

    /// `A = B^T B + I` with a fixed dense `B`: SPD, all eigenvalues >= 1.
    fn dense5() -> Self {
        let n = 5;
        let b: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| (((i + 1) * (j + 2)) as f64 * 0.37).cos() * 3.0)
                    .collect()
            })
            .collect();
        let a = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n).map(|k| b[k][i] * b[k][j]).sum::<f64>()
                            + if i == j { 1.0 } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        let c = vec![1.0, -2.0, 0.5, 3.0, -0.25];
        Quadratic { a, c }
    }

    fn lambda_min(&self) -> f64 {
        smallest_eigenvalue(&self.a)
    }
}

impl Problem for Quadratic {
    fn dim(&self) -> usize {
        self.c.len()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let d: Vec<f64> = x.iter().zip(&self.c).map(|(a, b)| a - b).collect();
        let mut f = 0.0;
        for (i, gi) in g.iter_mut().enumerate() {
            *gi = self.a[i].iter().zip(&d).map(|(a, b)| a * b).sum();
            f += 0.5 * d[i] * *gi;
        }
        f
    }
}

/// Counts the solver's evaluations; the gradient floor is forwarded uncounted.
struct Counted<P> {
    inner: P,
    calls: usize,
}

impl<P: Problem> Problem for Counted<P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        self.calls += 1;
        self.inner.energy(x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.calls += 1;
        self.inner.gradient(x, g)
    }
    fn gradient_floor(&mut self, x: &[f64]) -> f64 {
        self.inner.gradient_floor(x)
    }
}

/// Checks that the report describes the state left in `x`, and that its bookkeeping is whole.
fn check_report(p: &mut dyn Problem, x: &[f64], r: &Report, name: &str, settings: &Settings) {
    assert_eq!(r.solver, name);
    assert_eq!(r.converged, r.stop_reason.converged(), "{r:?}");
    let mut g = vec![0.0; x.len()];
    let e = p.gradient(x, &mut g);
    if r.energy.is_finite() {
        assert_eq!(
            e.to_bits(),
            r.energy.to_bits(),
            "{name}: energy of the final x"
        );
        assert_eq!(max_abs(&g), r.max_force, "{name}: max force of the final x");
    }
    assert_eq!(r.ftol, settings.ftol);
    assert_eq!(r.effective_tol, settings.effective_tol(r.gradient_floor));
    if r.converged {
        assert!(r.max_force <= r.effective_tol);
    }
}

fn solve_counted<P: Problem>(
    solver: Solver,
    p: P,
    x: &mut [f64],
    settings: &Settings,
) -> (Report, P) {
    let mut c = Counted { inner: p, calls: 0 };
    let r = solver(&mut c, x, settings);
    assert_eq!(r.evaluations, c.calls, "{}: evaluations counted", r.solver);
    (r, c.inner)
}

fn tight(ftol: f64) -> Settings {
    Settings {
        ftol,
        max_iter: 200_000,
        max_seconds: 60.0,
        ..Settings::default()
    }
}

#[test]
fn quadratics_reach_their_minimum() {
    let settings = tight(1e-9);
    for (label, make) in [
        (
            "diagonal, cond 1e3",
            (|| Quadratic::diagonal(10)) as fn() -> Quadratic,
        ),
        ("dense SPD 5x5", Quadratic::dense5),
    ] {
        for (name, solver) in SOLVERS {
            let q = make();
            let lmin = q.lambda_min();
            let mut x = vec![0.0; q.dim()];
            let (r, mut q) = solve_counted(solver, q, &mut x, &settings);
            check_report(&mut q, &x, &r, name, &settings);
            assert!(r.converged, "{name} on {label}: {r:?}");
            let mut g = vec![0.0; x.len()];
            q.gradient(&x, &mut g);
            let err: Vec<f64> = x.iter().zip(&q.c).map(|(a, b)| a - b).collect();
            assert!(norm(&err) <= norm(&g) / lmin, "{name} on {label}");
            assert!(
                r.energy <= norm(&g).powi(2) / (2.0 * lmin),
                "{name} on {label}"
            );
            println!(
                "{label:20} {name:6} iterations {:6} evaluations {:6} {:.2e} s",
                r.iterations, r.evaluations, r.seconds
            );
        }
    }
}

#[test]
fn rosenbrock_reaches_its_minimum() {
    let settings = tight(1e-10);
    for n in [2usize, 6] {
        let ones = vec![1.0; n];
        let lmin = smallest_eigenvalue(&Rosenbrock::new(n).hessian(&ones).unwrap().to_dense());
        assert!(lmin > 0.0);
        for (name, solver) in SOLVERS {
            let mut x: Vec<f64> = (0..n)
                .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
                .collect();
            let (r, mut p) = solve_counted(solver, Rosenbrock::new(n), &mut x, &settings);
            check_report(&mut p, &x, &r, name, &settings);
            assert!(r.converged, "{name} on Rosenbrock {n}: {r:?}");
            let mut g = vec![0.0; n];
            p.gradient(&x, &mut g);
            let err: Vec<f64> = x.iter().map(|v| v - 1.0).collect();
            assert!(
                norm(&err) <= 2.0 * norm(&g) / lmin,
                "{name} on Rosenbrock {n}: x = {x:?}"
            );
            println!(
                "Rosenbrock {n}        {name:6} iterations {:6} evaluations {:6} {:.2e} s",
                r.iterations, r.evaluations, r.seconds
            );
            // Deterministic: the same run again gives the same bits.
            let mut x2: Vec<f64> = (0..n)
                .map(|i| if i % 2 == 0 { -1.2 } else { 1.0 })
                .collect();
            let r2 = solver(&mut Rosenbrock::new(n), &mut x2, &settings);
            assert_eq!(x, x2, "{name}: deterministic");
            assert_eq!(
                (r.iterations, r.evaluations),
                (r2.iterations, r2.evaluations)
            );
        }
    }
}

/// Energies of the states a solver returns after `0, 1, ..., k_max` iterations from `x0`. The
/// solvers are deterministic, so the run capped at `k` iterations is the prefix of the longer
/// run: for CG and L-BFGS this is the energy along the accepted iterates; for FIRE, whose
/// trajectory is not monotone, the lowest energy visited so far (what it returns).
fn prefix_energies(solver: Solver, p: &mut dyn Problem, x0: &[f64], k_max: usize) -> Vec<f64> {
    (0..=k_max)
        .map(|k| {
            let mut x = x0.to_vec();
            let settings = Settings {
                ftol: 0.0,
                max_iter: k,
                ..Settings::default()
            };
            let r = solver(p, &mut x, &settings);
            assert!(r.iterations <= k);
            r.energy
        })
        .collect()
}

/// Non-increasing up to the energy's round-off, which is all the solvers promise where energy
/// differences no longer resolve (see `linesearch::ENERGY_NOISE`).
fn assert_monotone(e: &[f64], label: &str) {
    for w in e.windows(2) {
        assert!(
            w[1] <= w[0] + ENERGY_NOISE * w[0].abs(),
            "{label}: energy rose {} -> {}",
            w[0],
            w[1]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn energy_never_increases_along_accepted_steps(
        start in proptest::collection::vec(-2.0f64..2.0, 6),
    ) {
        for (name, solver) in SOLVERS {
            let k = if name == "fire" { 120 } else { 40 };
            let e = prefix_energies(solver, &mut Rosenbrock::new(6), &start, k);
            assert_monotone(&e, &format!("{name} on Rosenbrock 6 from {start:?}"));
            let mut q = Quadratic::diagonal(6);
            let e = prefix_energies(solver, &mut q, &start, k);
            assert_monotone(&e, &format!("{name} on the diagonal quadratic from {start:?}"));
        }
    }
}

#[test]
fn impossible_budgets_are_reported_as_such() {
    for (name, solver) in SOLVERS {
        let x0 = vec![-1.2, 1.0];
        let s = Settings {
            max_iter: 2,
            ..Settings::default()
        };
        let mut x = x0.clone();
        let (r, mut p) = solve_counted(solver, Rosenbrock::new(2), &mut x, &s);
        check_report(&mut p, &x, &r, name, &s);
        assert!(!r.converged);
        assert_eq!(r.stop_reason, StopReason::MaxIterations, "{name}");
        assert_eq!(r.iterations, 2);

        let s = Settings {
            max_seconds: 0.0,
            ..Settings::default()
        };
        let mut x = x0.clone();
        let (r, mut p) = solve_counted(solver, Rosenbrock::new(2), &mut x, &s);
        check_report(&mut p, &x, &r, name, &s);
        assert!(!r.converged);
        assert_eq!(r.stop_reason, StopReason::TimeLimit, "{name}");
        assert_eq!(r.iterations, 0);
        assert_eq!(x, x0);
    }
}

/// NaN everywhere.
struct AllNan;
impl Problem for AllNan {
    fn dim(&self) -> usize {
        3
    }
    fn energy(&mut self, _: &[f64]) -> f64 {
        f64::NAN
    }
    fn gradient(&mut self, _: &[f64], g: &mut [f64]) -> f64 {
        g.iter_mut().for_each(|v| *v = f64::NAN);
        f64::NAN
    }
}

/// The diagonal quadratic, which turns NaN for good after `after` evaluations.
struct NanAfter {
    q: Quadratic,
    after: usize,
    calls: usize,
}
impl Problem for NanAfter {
    fn dim(&self) -> usize {
        self.q.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.calls += 1;
        let f = self.q.gradient(x, g);
        if self.calls > self.after {
            g[0] = f64::NAN;
            return f64::NAN;
        }
        f
    }
    fn gradient_floor(&mut self, _: &[f64]) -> f64 {
        0.0
    }
}

/// The diagonal quadratic with minimum at `c` (inside the unit box), NaN outside the box
/// `|x_i| <= 1`: trial steps that leave it must be backed out of.
struct Boxed(Quadratic);
impl Problem for Boxed {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let f = self.0.gradient(x, g);
        if x.iter().any(|v| v.abs() > 1.0) {
            f64::NAN
        } else {
            f
        }
    }
}

#[test]
fn non_finite_values_stop_the_run_without_panicking() {
    let s = Settings::default();
    for (name, solver) in SOLVERS {
        let mut x = vec![0.5; 3];
        let r = solver(&mut AllNan, &mut x, &s);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{name}");
        assert!(!r.converged);

        let mut p = NanAfter {
            q: Quadratic::diagonal(10),
            after: 25,
            calls: 0,
        };
        let mut x = vec![0.0; 10];
        let r = solver(&mut p, &mut x, &s);
        assert_eq!(r.stop_reason, StopReason::NonFinite, "{name}: {r:?}");
        assert!(!r.converged);
        // The state left behind is a finite one that the report describes.
        let mut q = Quadratic::diagonal(10);
        let mut g = vec![0.0; 10];
        let e = q.gradient(&x, &mut g);
        assert_eq!(e, r.energy, "{name}");
        assert_eq!(max_abs(&g), r.max_force, "{name}");

        // A NaN region the trial steps run into is backed out of, and the run converges.
        let mut b = Boxed(Quadratic::diagonal(10));
        let mut x = vec![0.0; 10];
        let r = solver(&mut b, &mut x, &tight(1e-9));
        check_report(&mut b, &x, &r, name, &tight(1e-9));
        assert!(r.converged, "{name}: {r:?}");
    }
}

fn network() -> (Model, Vec<f64>) {
    let net = wrinkling::network::triangular::generate(8, 1.5, 1.5).unwrap();
    let mut model = Model::new(&net, Material::from_lb(0.01), Dims::Planar);
    model.gamma = 0.02;
    let x0 = (0..model.dim())
        .map(|i| 1e-3 * (1.7 * i as f64 + 0.3).sin())
        .collect();
    (model, x0)
}

#[test]
fn all_solvers_reach_the_same_network_minimum() {
    let settings = tight(1e-10);
    let mut results = Vec::new();
    for (name, solver) in SOLVERS {
        let (model, x0) = network();
        let mut x = x0.clone();
        let (r, mut model) = solve_counted(solver, model, &mut x, &settings);
        check_report(&mut model, &x, &r, name, &settings);
        assert!(r.converged, "{name}: {r:?}");
        println!(
            "network (dim {}) {name:6} iterations {:6} evaluations {:6} {:.3} s  E = {:.15e}  \
             max force {:.1e} (floor {:.1e})",
            x.len(),
            r.iterations,
            r.evaluations,
            r.seconds,
            r.energy,
            r.max_force,
            r.gradient_floor
        );
        let mut g = vec![0.0; x.len()];
        model.gradient(&x, &mut g);
        results.push((name, x, r, norm(&g)));
    }
    // A true minimum: positive definite Hessian at the CG state.
    let (mut model, _) = network();
    let lmin = smallest_eigenvalue(&model.hessian(&results[0].1).to_dense());
    println!("network: smallest Hessian eigenvalue at the minimum {lmin:.3e}");
    assert!(lmin > 0.0);
    let (_, xa, ra, ga) = &results[0];
    for (name, xb, rb, gb) in &results[1..] {
        let d: Vec<f64> = xa.iter().zip(xb).map(|(a, b)| a - b).collect();
        assert!(
            norm(&d) <= 2.0 * (ga + gb) / lmin,
            "{name} vs cg: |dx| = {}",
            norm(&d)
        );
        let de = (ra.energy - rb.energy).abs();
        assert!(de <= (ga * ga + gb * gb) / lmin, "{name} vs cg: dE = {de}");
    }
}

#[test]
fn impossible_budgets_on_the_network() {
    for (name, solver) in SOLVERS {
        for (s, reason) in [
            (
                Settings {
                    max_iter: 2,
                    ..Settings::default()
                },
                StopReason::MaxIterations,
            ),
            (
                Settings {
                    max_seconds: 0.0,
                    ..Settings::default()
                },
                StopReason::TimeLimit,
            ),
        ] {
            let (model, x0) = network();
            let mut x = x0.clone();
            let (r, mut model) = solve_counted(solver, model, &mut x, &s);
            check_report(&mut model, &x, &r, name, &s);
            assert!(!r.converged);
            assert_eq!(r.stop_reason, reason, "{name}");
        }
    }
}

/// Monotone energy on the network, both far from the minimum and in the round-off regime next
/// to it (a tiny perturbation of a converged state, with `ftol = 0` so that only the gradient
/// floor stops the run), where energy differences no longer resolve.
#[test]
fn energy_never_increases_on_the_network() {
    let (mut model, x0) = network();
    let mut xmin = x0.clone();
    let r = lbfgs::minimize(&mut model, &mut xmin, &tight(1e-10));
    assert!(r.converged);
    let near: Vec<f64> = xmin
        .iter()
        .enumerate()
        .map(|(i, v)| v + 1e-8 * (0.9 * i as f64).cos())
        .collect();
    for (name, solver) in SOLVERS {
        let e = prefix_energies(solver, &mut model, &x0, 25);
        assert_monotone(&e, &format!("{name} on the network from the start"));
        let e = prefix_energies(solver, &mut model, &near, 40);
        assert_monotone(&e, &format!("{name} on the network next to its minimum"));
        println!(
            "network next to the minimum, {name}: E after 0 and 40 iterations {:.17e} {:.17e}",
            e[0], e[40]
        );
    }
}

#[test]
fn solver_parameters_are_checked_and_honoured() {
    let settings = tight(1e-10);
    assert!(
        lbfgs::minimize_with_memory(&mut Rosenbrock::new(2), &mut [0.0, 0.0], &settings, 0)
            .is_err()
    );
    for m in [1, 3, 30] {
        let mut x = vec![-1.2, 1.0];
        let r = lbfgs::minimize_with_memory(&mut Rosenbrock::new(2), &mut x, &settings, m).unwrap();
        assert!(r.converged, "memory {m}: {r:?}");
        println!(
            "Rosenbrock 2, lbfgs memory {m:2}: iterations {}",
            r.iterations
        );
    }
    let bad = fire::FireParams {
        f_dec: 1.5,
        ..Default::default()
    };
    assert!(
        fire::minimize_with(&mut Rosenbrock::new(2), &mut [0.0, 0.0], &settings, &bad).is_err()
    );
    // An explicit time step replaces the curvature estimate (and its evaluations).
    let params = fire::FireParams {
        dt_max: Some(0.02),
        ..Default::default()
    };
    let mut x = vec![-1.2, 1.0];
    let mut c = Counted {
        inner: Rosenbrock::new(2),
        calls: 0,
    };
    let r = fire::minimize_with(&mut c, &mut x, &settings, &params).unwrap();
    assert_eq!(r.evaluations, c.calls);
    assert!(r.converged, "{r:?}");
    assert_eq!(r.evaluations, r.iterations + 1);
}

/// The diagonal quadratic plus `1`, with deterministic pseudo-random noise of `ENERGY_NOISE / 4`
/// on the energy only (the gradient is exact): below a max force of about `1e-6` the energy no
/// longer resolves the progress of a step, as on a network near its minimum.
struct NoisyEnergy(Quadratic);
impl Problem for NoisyEnergy {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let f = self.0.gradient(x, g);
        let h = x.iter().fold(0x243F_6A88_85A3_08D3u64, |h, v| {
            (h ^ v.to_bits()).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        });
        let noise = (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        1.0 + f + 0.25 * ENERGY_NOISE * noise
    }
}

#[test]
fn converges_below_the_resolution_of_the_energy() {
    let settings = tight(1e-10);
    for (name, solver) in SOLVERS {
        let mut p = NoisyEnergy(Quadratic::diagonal(10));
        let mut x = vec![0.0; 10];
        let r = solver(&mut p, &mut x, &settings);
        assert!(r.converged, "{name}: {r:?}");
        let mut g = vec![0.0; 10];
        let e = p.gradient(&x, &mut g);
        assert_eq!((e, max_abs(&g)), (r.energy, r.max_force), "{name}");
        let err: Vec<f64> = x.iter().zip(&p.0.c).map(|(a, b)| a - b).collect();
        assert!(norm(&err) <= norm(&g) / p.0.lambda_min(), "{name}");
        println!(
            "noisy energy         {name:6} iterations {:6} evaluations {:6}",
            r.iterations, r.evaluations
        );
    }
}
