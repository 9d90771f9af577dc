//! The Newton minimisers: known minima, monotone energy, honest failure reports, negative
//! curvature followed out of saddles and maxima, the projected Hessian of the model, and the
//! wrinkling of a small triangular network above its threshold. Every behaviour both methods
//! share is tested for both (`newton`, the projected default, and `newton-ldlt`).

mod common;

use common::problems::Rosenbrock;
use proptest::prelude::*;
use wrinkling::model::{Curvature, Dims, Material, Model};
use wrinkling::network::{random, triangular};
use wrinkling::solve::ldlt::{ModifiedLdlt, Ordering, PivotRule};
use wrinkling::solve::newton::{
    Iterate, Method, NewtonOptions, NewtonSettings, NewtonSolver, ProjectedOptions, StepKind,
};
use wrinkling::solve::{Problem, Settings, StopReason};
use wrinkling::sparse::SymCsc;

const METHODS: [Method; 2] = [Method::Projected, Method::ModifiedLdlt];

fn solver(method: Method) -> NewtonSolver {
    NewtonSolver::new(NewtonOptions::of(method))
}

/// `E = x^T A x / 2 - b^T x` with a tridiagonal SPD `A` and `b = A x*`.
struct Quadratic {
    a: SymCsc,
    b: Vec<f64>,
}

impl Quadratic {
    fn new(xstar: &[f64]) -> Self {
        let n = xstar.len();
        let (mut col_ptr, mut row_idx, mut values) = (vec![0], vec![], vec![]);
        for c in 0..n {
            if c > 0 {
                row_idx.push(c - 1);
                values.push(-1.0);
            }
            row_idx.push(c);
            values.push(2.5 + c as f64);
            col_ptr.push(row_idx.len());
        }
        let a = SymCsc {
            n,
            col_ptr,
            row_idx,
            values,
        };
        let mut b = vec![0.0; n];
        a.mul_vec(xstar, &mut b);
        Quadratic { a, b }
    }
}

impl Problem for Quadratic {
    fn dim(&self) -> usize {
        self.b.len()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.a.mul_vec(x, g);
        let mut e = 0.0;
        for i in 0..x.len() {
            e += 0.5 * x[i] * g[i] - self.b[i] * x[i];
            g[i] -= self.b[i];
        }
        e
    }
    fn hessian(&mut self, _x: &[f64]) -> Option<&SymCsc> {
        Some(&self.a)
    }
}

/// Coupled double wells `sum (x_i^2 - 1)^2 + c sum (x_{i+1} - x_i)^2`: the origin is a
/// maximum, so Newton must follow negative curvature to get anywhere.
struct DoubleWells {
    c: f64,
    h: SymCsc,
}

impl DoubleWells {
    fn new(n: usize, c: f64) -> Self {
        let (mut col_ptr, mut row_idx) = (vec![0], vec![]);
        for j in 0..n {
            if j > 0 {
                row_idx.push(j - 1);
            }
            row_idx.push(j);
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        DoubleWells {
            c,
            h: SymCsc {
                n,
                col_ptr,
                row_idx,
                values: vec![0.0; nnz],
            },
        }
    }
}

impl Problem for DoubleWells {
    fn dim(&self) -> usize {
        self.h.n
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = vec![0.0; x.len()];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let n = x.len();
        let mut e = 0.0;
        for i in 0..n {
            let w = x[i] * x[i] - 1.0;
            e += w * w;
            g[i] = 4.0 * x[i] * w;
        }
        for i in 0..n - 1 {
            let d = x[i + 1] - x[i];
            e += self.c * d * d;
            g[i] -= 2.0 * self.c * d;
            g[i + 1] += 2.0 * self.c * d;
        }
        e
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        let n = x.len();
        let mut k = 0;
        for (j, &xj) in x.iter().enumerate() {
            if j > 0 {
                self.h.values[k] = -2.0 * self.c;
                k += 1;
            }
            let links = if j == 0 || j == n - 1 { 1.0 } else { 2.0 };
            self.h.values[k] = 12.0 * xj * xj - 4.0 + 2.0 * self.c * links;
            k += 1;
        }
        Some(&self.h)
    }
    /// Each well's curvature `12 x^2 - 4` clamped at zero; the couplings are convex.
    fn projected_hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        self.hessian(x);
        let n = x.len();
        let mut k = 0;
        for (j, &xj) in x.iter().enumerate() {
            if j > 0 {
                k += 1;
            }
            let links = if j == 0 || j == n - 1 { 1.0 } else { 2.0 };
            self.h.values[k] = (12.0 * xj * xj - 4.0).max(0.0) + 2.0 * self.c * links;
            k += 1;
        }
        Some(&self.h)
    }
}

/// A problem without a Hessian.
struct NoHessian;

impl Problem for NoHessian {
    fn dim(&self) -> usize {
        1
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        x[0] * x[0]
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        g[0] = 2.0 * x[0];
        x[0] * x[0]
    }
}

/// Accepted energies never increase, beyond the round-off the solvers document for their final
/// iterations (`16 eps |E|`, where energy differences are not resolvable).
fn monotone(seen: &[Iterate]) -> bool {
    seen.windows(2)
        .all(|w| w[1].energy <= w[0].energy + 16.0 * f64::EPSILON * w[0].energy.abs())
}

fn tight() -> Settings {
    Settings {
        ftol: 1e-10,
        ..Settings::default()
    }
}

/// Runs a fresh solver and returns the report and the accepted iterates.
fn run_observed(
    method: Method,
    p: &mut dyn Problem,
    x: &mut [f64],
    settings: &Settings,
) -> (wrinkling::solve::Report, Vec<Iterate>) {
    let mut seen = Vec::new();
    let r = solver(method).minimize_observed(p, x, settings, &mut |it| seen.push(*it));
    (r, seen)
}

#[test]
fn quadratic_is_solved_in_one_step() {
    let xstar = [1.0, -2.0, 0.5, 3.0, -0.25, 7.0];
    for (method, name) in METHODS.into_iter().zip(["newton", "newton-ldlt"]) {
        let mut p = Quadratic::new(&xstar);
        let mut x = vec![0.0; xstar.len()];
        let r = wrinkling::solve::newton::minimize(&mut p, &mut x, &tight(), method);
        assert!(r.converged, "{r:?}");
        assert_eq!(r.solver, name);
        assert_eq!(r.iterations, 1, "{r:?}");
        assert_eq!(r.factorizations, 1);
        assert_eq!(r.hessian_evaluations, 1);
        for (a, b) in x.iter().zip(&xstar) {
            assert!((a - b).abs() < 1e-12, "{x:?}");
        }
        assert!(r.max_force <= r.effective_tol);
    }
}

#[test]
fn rosenbrock_reaches_its_minimum() {
    for method in METHODS {
        let mut p = Rosenbrock::new(2);
        let mut x = vec![-1.2, 1.0];
        let (r, seen) = run_observed(method, &mut p, &mut x, &tight());
        assert!(r.converged, "{method:?}: {r:?}");
        assert!(
            (x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8,
            "{method:?}: {x:?}"
        );
        assert!(r.energy < 1e-16);
        assert!(monotone(&seen));
        assert_eq!(seen.len(), r.iterations + 1);
    }
}

/// Near the origin of the double wells every eigenvalue is negative: the modified step
/// follows the flipped curvature, the projected one the wells' clamped curvature.
#[test]
fn negative_curvature_is_followed_out_of_a_maximum() {
    let n = 8;
    for method in METHODS {
        let mut p = DoubleWells::new(n, 0.1);
        let mut x: Vec<f64> = (0..n).map(|i| 1e-3 * (1.0 + i as f64)).collect();
        let (r, seen) = run_observed(method, &mut p, &mut x, &tight());
        assert!(r.converged, "{method:?}: {r:?}");
        // The minimum with all wells on the side of the start: x_i = 1 exactly (no coupling
        // strain).
        for xi in &x {
            assert!((xi - 1.0).abs() < 1e-8, "{method:?}: {x:?}");
        }
        assert!(monotone(&seen), "{method:?}");
        let first = seen[1].kind;
        let expect = match method {
            Method::Projected => StepKind::Projected,
            Method::ModifiedLdlt => StepKind::Modified,
        };
        assert_eq!(first, expect, "{method:?}");
        // The last factorised step (chords after it reuse its factorisation).
        assert_eq!(
            seen.iter()
                .rev()
                .map(|it| it.kind)
                .find(|&k| k != StepKind::Chord),
            Some(match method {
                Method::Projected => StepKind::Exact,
                Method::ModifiedLdlt => StepKind::Modified,
            })
        );
    }
}

#[test]
fn impossible_budgets_are_reported() {
    for method in METHODS {
        let mut p = Rosenbrock::new(2);
        let mut x = vec![-1.2, 1.0];
        let budget = Settings {
            max_iter: 2,
            ..tight()
        };
        let r = solver(method).minimize(&mut p, &mut x, &budget);
        assert!(!r.converged);
        assert_eq!(r.stop_reason, StopReason::MaxIterations);
        assert_eq!(r.iterations, 2);
        assert!(r.max_force > r.effective_tol);

        let mut x = vec![-1.2, 1.0];
        let budget = Settings {
            max_seconds: 0.0,
            ..tight()
        };
        let r = solver(method).minimize(&mut p, &mut x, &budget);
        assert!(!r.converged);
        assert_eq!(r.stop_reason, StopReason::TimeLimit);
        assert_eq!(x, vec![-1.2, 1.0]);
    }
}

#[test]
fn missing_hessian_is_an_error_report() {
    for method in METHODS {
        let mut x = vec![1.0];
        let r = solver(method).minimize(&mut NoHessian, &mut x, &tight());
        assert!(!r.converged);
        assert_eq!(r.stop_reason, StopReason::LinearAlgebra);
        assert_eq!(r.energy, 1.0);
        assert_eq!(r.max_force, 2.0);
        assert_eq!(x, vec![1.0]);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// From any start the accepted energies never increase and the minimum is reached.
    #[test]
    fn energy_never_increases(x0 in -2.0f64..2.0, y0 in -1.0f64..3.0, seed in 0u64..1000) {
        for method in METHODS {
            let mut p = Rosenbrock::new(2);
            let mut x = vec![x0, y0];
            let (r, seen) = run_observed(method, &mut p, &mut x, &tight());
            prop_assert!(r.converged, "{:?} {:?}", method, r);
            prop_assert!(monotone(&seen));

            let n = 6;
            let mut p = DoubleWells::new(n, 0.3);
            let mut x: Vec<f64> = (0..n)
                .map(|i| (((seed + 7 * i as u64) % 13) as f64 / 6.0 - 1.0) * 1.5)
                .collect();
            let (r, seen) = run_observed(method, &mut p, &mut x, &tight());
            prop_assert!(r.converged, "{:?} {:?}", method, r);
            prop_assert!(monotone(&seen));
        }
    }
}

/// A 3D start with a fixed pseudo-random `z` in `[-1e-3, 1e-3]` on every free node.
fn pseudo_random_z(model: &Model) -> Vec<f64> {
    let mut x = vec![0.0; model.dim()];
    for f in 0..model.free_nodes() {
        let h = (f as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
        x[3 * f + 2] = 1e-3 * (2.0 * (h as f64 / (1u64 << 53) as f64) - 1.0);
    }
    x
}

/// Negative pivots of the modified factorisation of the model's Hessian at `x`.
fn negative_pivots(model: &mut Model, x: &[f64]) -> usize {
    let h = model.hessian(x).clone();
    let mut l = ModifiedLdlt::analyse(&h, PivotRule::BunchKaufman).unwrap();
    l.factorize(&h).unwrap().negative
}

/// On a triangular network above its wrinkling threshold, from a small random `z`, both methods
/// leave the planar saddle for a wrinkled minimum (no negative pivot there, no bond
/// collapsed), never raising the energy; with `confirm_minimum` the minimum they report is
/// one.
#[test]
fn both_methods_reach_a_wrinkled_minimum() {
    let net = triangular::generate(10, 1.5, 1.5).unwrap();
    let mut energies = Vec::new();
    for method in METHODS {
        let mut model = Model::new(&net, Material::from_lb(5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let mut x = pseudo_random_z(&model);
        let settings = Settings {
            newton: NewtonSettings {
                confirm_minimum: true,
                ..NewtonSettings::default()
            },
            ..tight()
        };
        let (r, seen) = run_observed(method, &mut model, &mut x, &settings);
        assert!(r.converged, "{method:?}: {r:?}");
        assert!(monotone(&seen), "{method:?}");
        let zmax = model.z(&x).iter().fold(0.0f64, |m, z| m.max(z.abs()));
        assert!(zmax > 1e-2, "{method:?}: wrinkled, max |z| = {zmax}");
        assert!(model.min_length_ratio(&x) > 0.5, "{method:?}");
        assert_eq!(negative_pivots(&mut model, &x), 0, "{method:?}: a minimum");
        energies.push(r.energy);
    }
    // The same wrinkled minimum (measured: equal to 13 digits).
    assert!(
        (energies[0] - energies[1]).abs() <= 1e-12 * energies[0],
        "{energies:?}"
    );
}

/// Relaxes the triangular `eta' = 10` network at `gamma = 0.05`, `l_b = 5e-3` in 3D from a
/// pseudo-random `z` with `options`, the minimum confirmed; checks that it converged to a
/// minimum with the energy never raised, and returns the report and the solver's counters.
fn relax_small_triangular(
    options: ProjectedOptions,
    label: &str,
) -> (
    wrinkling::solve::Report,
    wrinkling::solve::newton::NewtonStats,
) {
    let net = triangular::generate(10, 1.5, 1.5).unwrap();
    let settings = Settings {
        newton: NewtonSettings {
            confirm_minimum: true,
            ..NewtonSettings::default()
        },
        ..tight()
    };
    let mut model = Model::new(&net, Material::from_lb(5e-3), Dims::Spatial);
    model.gamma = 0.05;
    let mut x = pseudo_random_z(&model);
    let mut solver = NewtonSolver::new(options);
    let mut seen = Vec::new();
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| seen.push(*it));
    assert!(r.converged, "{label}: {r:?}");
    assert!(monotone(&seen), "{label}");
    assert_eq!(negative_pivots(&mut model, &x), 0, "{label}");
    (r, solver.stats)
}

/// Quasi-Newton chords (the factorisation updated by the curvature pairs of the steps since it
/// was made) reach the minimum plain chords reach, with chord steps taken, the energy never
/// raised and no more factorisations.
#[test]
fn quasi_newton_chords_reach_the_minimum_of_plain_chords() {
    let mut runs = Vec::new();
    for memory in [0, 8] {
        let label = format!("memory {memory}");
        let options = ProjectedOptions {
            chord_memory: memory,
            ..ProjectedOptions::default()
        };
        let (r, stats) = relax_small_triangular(options, &label);
        assert!(stats.chords > 0, "{label}: no chord step");
        runs.push((r.energy, r.factorizations));
    }
    let (plain, quasi) = (runs[0], runs[1]);
    assert!((plain.0 - quasi.0).abs() <= 1e-12 * plain.0, "{runs:?}");
    assert!(quasi.1 <= plain.1, "factorisations {runs:?}");
}

/// Chords kept up while they cut the max force (`chord_contraction`), where the gain rule would
/// stop them near the minimum, reach the same minimum with no more factorisations.
#[test]
fn chords_kept_up_by_a_falling_force_reach_the_same_minimum() {
    let mut runs = Vec::new();
    for contraction in [0.0, 0.25] {
        let options = ProjectedOptions {
            chord_contraction: contraction,
            ..ProjectedOptions::default()
        };
        let (r, stats) = relax_small_triangular(options, &format!("contraction {contraction}"));
        runs.push((r.energy, r.factorizations, stats.chords));
    }
    let (off, on) = (runs[0], runs[1]);
    assert!((off.0 - on.0).abs() <= 1e-12 * off.0, "{runs:?}");
    assert!(on.1 < off.1, "factorisations {runs:?}");
}

/// Told that the start is unstable (as a sweep is after an unstable start), projected Newton
/// skips the test of the exact Hessian there that would fail: the same iterates, one
/// factorisation fewer. Untold, it reports what the test found.
#[test]
fn an_unstable_start_hint_saves_the_failing_test_and_keeps_the_path() {
    let net = triangular::generate(10, 1.5, 1.5).unwrap();
    let mut runs = Vec::new();
    for hint in [false, true] {
        let mut model = Model::new(&net, Material::from_lb(5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let mut x = pseudo_random_z(&model);
        if !hint {
            let negative = negative_pivots(&mut model, &x);
            assert!(
                negative > ProjectedOptions::default().few_negative,
                "{negative}"
            );
        }
        let settings = Settings {
            newton: NewtonSettings {
                confirm_minimum: true,
                unstable_start: hint,
                ..NewtonSettings::default()
            },
            ..tight()
        };
        let mut seen = Vec::new();
        let r = NewtonSolver::new(NewtonOptions::default()).minimize_observed(
            &mut model,
            &mut x,
            &settings,
            &mut |it| seen.push(*it),
        );
        assert!(r.converged, "hint {hint}: {r:?}");
        runs.push((r, seen));
    }
    let ((told, told_path), (untold, untold_path)) = (&runs[1], &runs[0]);
    assert_eq!(untold.unstable_start, Some(true));
    assert_eq!(told.unstable_start, None);
    assert_eq!(told_path, untold_path);
    assert_eq!(told.energy.to_bits(), untold.energy.to_bits());
    assert_eq!(told.factorizations + 1, untold.factorizations);
}

/// Relaxes the triangular `eta' = 12` network at `gamma = 0.05`, `l_b = 0.003`: planar from
/// the affine state, spatial from a `1e-3` sine in `z`.
fn triangular_states(method: Method) -> (f64, f64, f64) {
    let net = triangular::generate(12, 1.5, 1.5).unwrap();
    let settings = Settings {
        ftol: 1e-9,
        ..Settings::default()
    };
    let mut planar = Model::new(&net, Material::from_lb(0.003), Dims::Planar);
    planar.gamma = 0.05;
    let mut xp = vec![0.0; planar.dim()];
    let rp = solver(method).minimize(&mut planar, &mut xp, &settings);
    assert!(rp.converged, "planar: {rp:?}");

    let mut model = Model::new(&net, Material::from_lb(0.003), Dims::Spatial);
    model.gamma = 0.05;
    let mut x = vec![0.0; model.dim()];
    let (lx, ly) = (net.lx, net.ly);
    let pi = std::f64::consts::PI;
    for f in 0..model.free_nodes() {
        let [px, py] = net.nodes[model.node_of(f)].pos;
        x[3 * f + 2] = 1e-3 * (pi * py / ly).sin() * (2.0 * pi * (px - py) / lx).sin();
    }
    let r = solver(method).minimize(&mut model, &mut x, &settings);
    assert!(r.converged, "spatial: {r:?}");
    let zmax = model.z(&x).iter().fold(0.0f64, |m, z| m.max(z.abs()));
    (rp.energy, r.energy, zmax)
}

#[test]
fn triangular_network_wrinkles_above_threshold() {
    for method in METHODS {
        let (e_planar, e_wrinkled, zmax) = triangular_states(method);
        assert!(
            e_wrinkled < e_planar,
            "{method:?}: wrinkled {e_wrinkled} vs planar {e_planar}"
        );
        assert!(zmax > 10.0 * 1e-3, "{method:?}: max |z| = {zmax}");
    }
}

#[test]
fn results_do_not_depend_on_the_cache() {
    for method in METHODS {
        // A fresh solver vs the thread's cached one used twice: the same bits.
        let run = |cached: bool| {
            let mut p = DoubleWells::new(10, 0.2);
            let mut x: Vec<f64> = (0..10).map(|i| 0.05 * (i as f64 - 4.5)).collect();
            let r = if cached {
                wrinkling::solve::newton::minimize(&mut p, &mut x, &tight(), method)
            } else {
                solver(method).minimize(&mut p, &mut x, &tight())
            };
            (r.energy.to_bits(), r.iterations, x)
        };
        let a = run(false);
        let b = run(true);
        let c = run(true);
        assert_eq!(a, b);
        assert_eq!(b, c);
    }
}

/// One analysis per factorisation kind the method uses, reused over calls.
#[test]
fn symbolic_analyses_are_reused_across_calls() {
    for (method, kinds) in METHODS.into_iter().zip([2, 1]) {
        let mut s = solver(method);
        let mut p = DoubleWells::new(12, 0.2);
        for k in 0..3 {
            let mut x: Vec<f64> = (0..12).map(|i| 0.1 * (i as f64 - 5.0 + k as f64)).collect();
            let r = s.minimize(&mut p, &mut x, &tight());
            assert!(r.converged, "{r:?}");
        }
        assert_eq!(s.stats.analyses, kinds, "{method:?}");
        assert!(s.stats.factorizations >= 3);
    }
}

/// Newton's convergence rests on the model's Hessian: `H v` against central differences of the
/// gradient on a buckled 3D state.
#[test]
fn model_hessian_matches_gradient_differences() {
    let net = triangular::generate(6, 1.5, 1.5).unwrap();
    let mut model = Model::new(&net, Material::from_lb(0.003), Dims::Spatial);
    model.gamma = 0.05;
    let n = model.dim();
    let wobble = |k: usize, a: f64| a * ((k as f64 * 0.7311).sin() + 0.3 * (k as f64 * 2.1).cos());
    let x: Vec<f64> = (0..n).map(|k| wobble(k, 0.01)).collect();
    let v: Vec<f64> = (0..n).map(|k| wobble(k + 17, 1.0)).collect();
    let mut hv = vec![0.0; n];
    model.hessian(&x).mul_vec(&v, &mut hv);
    let fd = common::fd::hessian_times(&mut model, &x, &v, 1e-6);
    let scale = hv.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let err = (0..n).map(|k| (fd[k] - hv[k]).abs()).fold(0.0f64, f64::max);
    assert!(err <= 1e-6 * scale, "max error {err} vs scale {scale}");
}

/// The smallest eigenvalue of a small symmetric matrix given by its upper triangle.
fn lowest_eigenvalue(h: &SymCsc) -> f64 {
    let d = h.to_dense();
    let m = nalgebra::DMatrix::from_fn(h.n, h.n, |i, j| d[i][j]);
    m.symmetric_eigen().eigenvalues.min()
}

/// The model's projected Hessian is positive semidefinite on any state, never below the exact
/// one (`H_p - H` is the sum of the terms' negative parts), and equal to it where every term
/// is convex (the unstrained reference state).
#[test]
fn the_projected_hessian_is_positive_semidefinite_and_bounds_the_exact_one() {
    let net = random::generate(12.0, 0.8, 0.8, 3).unwrap();
    for dims in [Dims::Planar, Dims::Spatial] {
        let mut model = Model::new(&net, Material::from_lb(2.5e-3), dims);
        let x0 = vec![0.0; model.dim()];
        let h0 = model.hessian(&x0).clone();
        let hp0 = model.hessian_of(&x0, Curvature::Projected).clone();
        let scale0 = h0.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let off = h0
            .values
            .iter()
            .zip(&hp0.values)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(off <= 1e-12 * scale0, "{dims:?}: {off:e} of {scale0:e}");
        model.gamma = 0.08;
        let n = model.dim();
        let x: Vec<f64> = (0..n)
            .map(|k| 2e-3 * ((k as f64 * 0.7311).sin() + 0.3 * (k as f64 * 2.1).cos()))
            .collect();
        let h = model.hessian(&x).clone();
        let hp = model.hessian_of(&x, Curvature::Projected).clone();
        let scale = hp.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            lowest_eigenvalue(&h) < -1e-6 * scale,
            "{dims:?}: H is indefinite here"
        );
        assert!(lowest_eigenvalue(&hp) >= -1e-12 * scale, "{dims:?}");
        let diff = SymCsc {
            values: hp
                .values
                .iter()
                .zip(&h.values)
                .map(|(a, b)| a - b)
                .collect(),
            ..hp.clone()
        };
        assert!(lowest_eigenvalue(&diff) >= -1e-12 * scale, "{dims:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// No step within the step limit changes a bond vector by more than the fraction of its
    /// length, and the limit is attained by one bond.
    #[test]
    fn the_step_limit_bounds_every_bond_change(
        seed in 1u64..50,
        gamma in 0.0f64..0.2,
        fraction in 0.05f64..1.0,
        scale in -6.0f64..0.0,
    ) {
        // Not every seed realises the density within its tolerance in a 1 x 1 cell.
        let net = random::generate(20.0, 1.0, 1.0, seed);
        prop_assume!(net.is_ok());
        let net = net.unwrap();
        let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
        model.gamma = gamma;
        let n = model.dim();
        let wobble = |k: u64, a: f64| a * ((k as f64 * 0.7311 + seed as f64).sin());
        let x: Vec<f64> = (0..n as u64).map(|k| wobble(k, 1e-3)).collect();
        let s: Vec<f64> = (0..n as u64).map(|k| wobble(k + 99, 10f64.powf(scale))).collect();
        let alpha = model.step_limit(&x, &s, fraction);
        let moved: Vec<f64> = x.iter().zip(&s).map(|(a, b)| a + alpha * b).collect();
        let (b0, b1) = (model.bond_vectors(&x), model.bond_vectors(&moved));
        let mut worst = 0.0f64;
        for (u, v) in b0.iter().zip(&b1) {
            let len = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let d = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2) + (u[2] - v[2]).powi(2)).sqrt();
            worst = worst.max(d / (fraction * len));
        }
        prop_assert!(worst <= 1.0 + 1e-9, "{}", worst);
        prop_assert!(worst >= 1.0 - 1e-6, "{}", worst);
    }
}

/// The modified factorisation on matrices whose `|H|` is known by hand.
#[test]
fn modified_factorisations_flip_negative_curvature() {
    let solve = |h: &SymCsc, rule: PivotRule, b: &[f64]| {
        let mut f = ModifiedLdlt::analyse(h, rule).unwrap();
        let inertia = f.factorize(h).unwrap();
        let mut x = b.to_vec();
        f.solve_in_place(&mut x);
        (x, inertia)
    };
    // Diagonal: M = |H| for both rules.
    let diag = SymCsc {
        n: 3,
        col_ptr: vec![0, 1, 2, 3],
        row_idx: vec![0, 1, 2],
        values: vec![2.0, -4.0, 0.5],
    };
    for rule in [PivotRule::Flip, PivotRule::BunchKaufman] {
        let (x, inertia) = solve(&diag, rule, &[2.0, 2.0, 2.0]);
        assert_eq!(inertia.negative, 1);
        for (a, b) in x.iter().zip([1.0, 0.5, 4.0]) {
            assert!((a - b).abs() < 1e-14, "{rule:?}: {x:?}");
        }
    }
    // [[1, 2], [2, 1]]: eigenvalues 3 and -1, |H| = [[2, 1], [1, 2]] (Bunch-Kaufman takes the
    // 2x2 pivot); the unpivoted LDL^T has d = (1, -3), L = [[1, 0], [2, 1]], so
    // M = L diag(1, 3) L^T = [[1, 2], [2, 7]].
    let pair = SymCsc {
        n: 2,
        col_ptr: vec![0, 1, 3],
        row_idx: vec![0, 0, 1],
        values: vec![1.0, 2.0, 1.0],
    };
    let check = |rule: PivotRule, m: [[f64; 2]; 2]| {
        let b = [1.0, -0.5];
        let (x, inertia) = solve(&pair, rule, &b);
        assert_eq!(inertia.negative, 1, "{rule:?}");
        for r in 0..2 {
            let mx = m[r][0] * x[0] + m[r][1] * x[1];
            assert!(
                (mx - b[r]).abs() < 1e-14,
                "{rule:?}: M x = {mx} vs {}",
                b[r]
            );
        }
    };
    check(PivotRule::BunchKaufman, [[2.0, 1.0], [1.0, 2.0]]);
    check(PivotRule::Flip, [[1.0, 2.0], [2.0, 7.0]]);
}

/// The nested dissections, ours and METIS's, are permutations that keep node blocks together;
/// on a triangular sheet ours fill less than AMD and the fine one less than the coarse one
/// (measured at eta' = 20: 0.76e6, 1.09e6 and 1.65e6 entries of L). METIS's is the same on
/// every call, also with calls from other threads at the same time (its generator is global).
#[test]
fn nested_dissection_orders_nodes_with_less_fill() {
    use wrinkling::solve::ordering::{metis_dissection, nested_dissection, Dissection};
    let net = triangular::generate(20, 1.5, 1.5).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
    let x = vec![0.0; model.dim()];
    let h = model.hessian(&x).clone();
    let metis = metis_dissection(&h).unwrap();
    for perm in [
        nested_dissection(&h, Dissection::COARSE),
        nested_dissection(&h, Dissection::FINE),
        metis.clone(),
    ] {
        let mut seen = vec![false; h.n];
        for (k, &p) in perm.iter().enumerate() {
            assert!(!seen[p]);
            seen[p] = true;
            assert_eq!(p % 3, k % 3, "node blocks stay together");
        }
        assert!(seen.iter().all(|&s| s));
    }
    let again: Vec<Vec<usize>> = std::thread::scope(|scope| {
        let calls: Vec<_> = (0..4)
            .map(|_| scope.spawn(|| metis_dissection(&h).unwrap()))
            .collect();
        calls.into_iter().map(|c| c.join().unwrap()).collect()
    });
    assert!(again.iter().all(|p| *p == metis));
    let nnz = |o| {
        ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, o)
            .unwrap()
            .nnz_l()
    };
    let (fine, coarse, amd) = (
        nnz(Ordering::FineDissection),
        nnz(Ordering::NestedDissection),
        nnz(Ordering::Amd),
    );
    assert!(fine < coarse && coarse < amd, "{fine}, {coarse}, {amd}");
}

/// `Ordering::Auto` keeps whichever of METIS, the fine dissection and AMD fills least (on
/// both networks here METIS, with fewer entries than either of ours: 0.55e6 against 0.76e6 and
/// 1.65e6 on the triangular sheet, `examples/fill`); and `Settings::ordering` selects the
/// solver's.
#[test]
fn the_automatic_ordering_keeps_the_one_with_less_fill() {
    let tri = triangular::generate(20, 1.5, 1.5).unwrap();
    let rnd = random::generate(32.0, 1.0, 1.0, 1).unwrap();
    for net in [&tri, &rnd] {
        let mut model = Model::new(net, Material::from_lb(2.5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let x = vec![0.0; model.dim()];
        let h = model.hessian(&x).clone();
        let nnz = |o| {
            ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, o)
                .unwrap()
                .nnz_l()
        };
        let (metis, fine, amd) = (
            nnz(Ordering::Metis),
            nnz(Ordering::FineDissection),
            nnz(Ordering::Amd),
        );
        assert!(metis < fine.min(amd), "{metis}, {fine}, {amd}");
        let mut auto =
            ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, Ordering::Auto).unwrap();
        assert_eq!(auto.ordering(), Ordering::Metis);
        assert_eq!(auto.nnz_l(), metis);
        assert!(auto.matches(&h, PivotRule::BunchKaufman, Ordering::Auto));
        assert!(!auto.matches(&h, PivotRule::BunchKaufman, Ordering::Metis));
        assert!(auto.factorize(&h).is_ok());
    }
    // `Settings::ordering` reaches the solver: its analysis is the one asked for. (The
    // minima differ: from random z on triangular eta' = 10 the two reach energies 3e-4 apart,
    // the ordering decides which pivots get modified.)
    let net = triangular::generate(10, 1.0, 1.0).unwrap();
    for ordering in [
        Ordering::NestedDissection,
        Ordering::FineDissection,
        Ordering::Amd,
        Ordering::Metis,
        Ordering::Auto,
    ] {
        let mut m = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
        m.gamma = 0.05;
        let mut x = pseudo_random_z(&m);
        let h = m.hessian(&x).clone();
        let expect = ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, ordering)
            .unwrap()
            .nnz_l();
        let settings = Settings {
            ftol: 1e-10,
            newton: NewtonSettings {
                ordering: Some(ordering),
                ..NewtonSettings::default()
            },
            ..Settings::default()
        };
        let mut solver = solver(Method::ModifiedLdlt);
        let r = solver.minimize(&mut m, &mut x, &settings);
        assert!(r.converged, "{ordering:?}: {:?}", r.stop_reason);
        assert_eq!(solver.nnz_l(), expect, "{ordering:?}");
    }
}

/// `x0^2 + x1^4 + x2^2 + (x0 - x2)^2` from `x1 = 0`: the Hessian has an exactly zero row and
/// column, which the floor must absorb without NaN.
struct ZeroColumn {
    h: SymCsc,
}

impl Problem for ZeroColumn {
    fn dim(&self) -> usize {
        3
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        let mut g = [0.0; 3];
        self.gradient(x, &mut g)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let d = x[0] - x[2];
        g[0] = 2.0 * x[0] + 2.0 * d;
        g[1] = 4.0 * x[1].powi(3);
        g[2] = 2.0 * x[2] - 2.0 * d;
        x[0] * x[0] + x[1].powi(4) + x[2] * x[2] + d * d
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        self.h = SymCsc {
            n: 3,
            col_ptr: vec![0, 1, 3, 6],
            row_idx: vec![0, 0, 1, 0, 1, 2],
            values: vec![4.0, 0.0, 12.0 * x[1] * x[1], -2.0, 0.0, 4.0],
        };
        Some(&self.h)
    }
}

#[test]
fn a_zero_pivot_is_floored() {
    for method in METHODS {
        let mut p = ZeroColumn {
            h: SymCsc::default(),
        };
        let mut x = vec![1.0, 0.0, -0.5];
        let r = solver(method).minimize(&mut p, &mut x, &tight());
        assert!(r.converged, "{method:?}: {r:?}");
        assert!(x.iter().all(|v| v.abs() < 1e-10), "{method:?}: {x:?}");
    }
}

/// `E = 1 + (k/2)(x0 - 1)^2 + x1^2/2` with a soft `k = 1e-6` and a claimed round-off floor of
/// 1e-3: the force at `x0 = 0` (1e-6) is far below the floor-relaxed tolerance, yet the minimum
/// is a unit away, as on a wrinkling soft mode.
struct SoftMode {
    h: SymCsc,
}

impl SoftMode {
    const K: f64 = 1e-6;
    fn new() -> Self {
        SoftMode {
            h: SymCsc {
                n: 2,
                col_ptr: vec![0, 1, 2],
                row_idx: vec![0, 1],
                values: vec![Self::K, 1.0],
            },
        }
    }
}

impl Problem for SoftMode {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        1.0 + 0.5 * Self::K * (x[0] - 1.0).powi(2) + 0.5 * x[1] * x[1]
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        g[0] = Self::K * (x[0] - 1.0);
        g[1] = x[1];
        self.energy(x)
    }
    fn hessian(&mut self, _x: &[f64]) -> Option<&SymCsc> {
        Some(&self.h)
    }
    fn gradient_floor(&mut self, _x: &[f64]) -> f64 {
        1e-3
    }
}

/// A force under the floor-relaxed tolerance but above `ftol` is not taken as converged until
/// the Newton step confirms it: the soft mode is followed to its minimum, while a state whose
/// step would gain less than the energy's resolution is accepted without moving.
#[test]
fn a_soft_mode_below_the_rounding_floor_is_still_followed() {
    let settings = Settings {
        ftol: 1e-14,
        ..tight()
    };
    for method in METHODS {
        let mut x = vec![0.0, 0.0];
        let r = solver(method).minimize(&mut SoftMode::new(), &mut x, &settings);
        assert!(r.converged, "{method:?}: {r:?}");
        assert!(
            r.iterations >= 1 && (x[0] - 1.0).abs() < 1e-9,
            "{method:?}: {r:?} x {x:?}"
        );
        // At the minimum but for 1e-6 in x0: the step would gain 5e-19 < 16 eps E = 3.6e-15.
        let mut x = vec![1.0 + 1e-6, 0.0];
        let r = solver(method).minimize(&mut SoftMode::new(), &mut x, &settings);
        assert!(r.converged && r.iterations == 0, "{method:?}: {r:?}");
        assert_eq!(x, vec![1.0 + 1e-6, 0.0]);
    }
}

/// A saddle at the origin, `E = offset + x1^2/2 - A x0^2/2 + B x0^4/4`, with minima at
/// `x0 = +-sqrt(A/B) = +-0.1`: a flat wrinkling mode just above its threshold.
struct Saddle {
    offset: f64,
    h: SymCsc,
}

impl Saddle {
    const A: f64 = 1e-2;
    const B: f64 = 1.0;
    fn new() -> Self {
        Self::with_offset(0.0)
    }
    /// With an energy offset of 1, changes below `3.5e-15` (`x0 < 8e-7`) are not resolved.
    fn with_offset(offset: f64) -> Self {
        Saddle {
            offset,
            h: SymCsc {
                n: 2,
                col_ptr: vec![0, 1, 2],
                row_idx: vec![0, 1],
                values: vec![-Self::A, 1.0],
            },
        }
    }
}

impl Problem for Saddle {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        self.offset + 0.5 * x[1] * x[1] - 0.5 * Self::A * x[0] * x[0]
            + 0.25 * Self::B * x[0].powi(4)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        g[0] = -Self::A * x[0] + Self::B * x[0].powi(3);
        g[1] = x[1];
        self.energy(x)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        self.h.values[0] = -Self::A + 3.0 * Self::B * x[0] * x[0];
        Some(&self.h)
    }
    fn gradient_floor(&mut self, _x: &[f64]) -> f64 {
        0.0
    }
}

/// Where no change of the unstable component is resolved, no step length passes the line
/// search on the indefinite Hessian; both methods then step out along its most negative
/// curvature.
#[test]
fn a_saddle_within_rounding_is_left_along_negative_curvature() {
    for method in METHODS {
        let mut p = Saddle::with_offset(1.0);
        let mut x = vec![1e-20, 0.5];
        let settings = Settings {
            newton: NewtonSettings {
                confirm_minimum: true,
                ..NewtonSettings::default()
            },
            ..tight()
        };
        let mut seen = Vec::new();
        let mut s = solver(method);
        let r = s.minimize_observed(&mut p, &mut x, &settings, &mut |it| seen.push(*it));
        assert!(r.converged, "{method:?}: {r:?}");
        assert_eq!(s.stats.escapes, 1, "{method:?}");
        let e_min = 1.0 - Saddle::A * Saddle::A / (4.0 * Saddle::B);
        assert!((r.energy - e_min).abs() < 1e-15, "{r:?}");
        // Within the force tolerance over the curvature at the minimum, -A + 3 B x0^2 = 0.02.
        let curvature = -Saddle::A + 3.0 * Saddle::B * 0.01;
        assert!(
            (x[0].abs() - 0.1).abs() <= settings.ftol / curvature && x[1].abs() < 1e-12,
            "{method:?}: {x:?}"
        );
        assert!(monotone(&seen));
        // No iteration on the indefinite Hessian that left the energy as it was: where no
        // step length is accepted there, the escape comes at once instead of after a stall.
        let flat = seen
            .windows(2)
            .filter(|w| w[1].negative_pivots > 0 && w[1].energy == w[0].energy)
            .count();
        assert_eq!(flat, 0, "{method:?}");
    }
}

/// A state a hair off a saddle has a force below `ftol` (here 1e-11 against 1e-10): taken on
/// its force it passes for a minimum; with `confirm_minimum` the factorisation's negative pivot
/// sends Newton down the unstable direction to the minimum.
#[test]
fn a_saddle_below_ftol_is_left_when_the_minimum_must_be_confirmed() {
    for method in METHODS {
        let start = vec![1e-9, 0.0];
        let mut x = start.clone();
        let r = solver(method).minimize(&mut Saddle::new(), &mut x, &tight());
        assert!(r.converged && r.iterations == 0, "{method:?}: {r:?}");
        assert_eq!(x, start, "accepted where it started");
        let settings = Settings {
            newton: NewtonSettings {
                confirm_minimum: true,
                ..NewtonSettings::default()
            },
            ..tight()
        };
        let mut x = start.clone();
        let r = solver(method).minimize(&mut Saddle::new(), &mut x, &settings);
        assert!(r.converged, "{method:?}: {r:?}");
        assert!(
            (x[0] - 0.1).abs() < 1e-9 && x[1].abs() < 1e-9,
            "{method:?}: {r:?} x {x:?}"
        );
        // At a true minimum the confirmation costs one factorisation and moves nothing.
        let mut x = vec![0.1, 0.0];
        let r = solver(method).minimize(&mut Saddle::new(), &mut x, &settings);
        assert!(r.converged && r.factorizations == 1, "{method:?}: {r:?}");
        assert!((x[0] - 0.1).abs() < 1e-12, "{x:?}");
    }
}

/// METIS orders patterns without edges (a diagonal matrix, one unknown) too, and the automatic
/// ordering factorises them.
#[test]
fn metis_orders_patterns_without_edges() {
    use wrinkling::solve::ordering::metis_dissection;
    for n in [1usize, 2, 7] {
        let h = SymCsc {
            n,
            col_ptr: (0..=n).collect(),
            row_idx: (0..n).collect(),
            values: (0..n).map(|i| 1.0 + i as f64).collect(),
        };
        let mut perm = metis_dissection(&h).unwrap();
        perm.sort_unstable();
        assert_eq!(perm, (0..n).collect::<Vec<_>>());
        let mut auto =
            ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, Ordering::Auto).unwrap();
        let inertia = auto.factorize(&h).unwrap();
        assert_eq!(inertia.negative, 0);
    }
}
