//! The Newton solver (issue 3): known minima, monotone energy, honest failure reports, and the
//! wrinkling of a small triangular network above its threshold.

use proptest::prelude::*;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::triangular;
use wrinkling::solve::ldlt::{ModifiedLdlt, PivotRule};
use wrinkling::solve::newton::{self, Iterate, NewtonSolver};
use wrinkling::solve::{Problem, Settings, StopReason};
use wrinkling::sparse::SymCsc;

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

/// Rosenbrock `(1 - x)^2 + 100 (y - x^2)^2`, minimum 0 at `(1, 1)`; indefinite away from the
/// valley.
#[derive(Default)]
struct Rosenbrock {
    h: SymCsc,
}

impl Problem for Rosenbrock {
    fn dim(&self) -> usize {
        2
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let r = x[1] - x[0] * x[0];
        g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * r;
        g[1] = 200.0 * r;
        self.energy(x)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        self.h = SymCsc {
            n: 2,
            col_ptr: vec![0, 1, 3],
            row_idx: vec![0, 0, 1],
            values: vec![
                2.0 - 400.0 * (x[1] - 3.0 * x[0] * x[0]),
                -400.0 * x[0],
                200.0,
            ],
        };
        Some(&self.h)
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

/// Accepted energies never increase, beyond the round-off the solver documents for its final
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

/// Runs a fresh solver and returns the report and the accepted energies.
fn run_observed(
    p: &mut dyn Problem,
    x: &mut [f64],
    settings: &Settings,
) -> (wrinkling::solve::Report, Vec<Iterate>) {
    let mut seen = Vec::new();
    let mut solver = NewtonSolver::default();
    let r = solver.minimize_observed(p, x, settings, &mut |it| seen.push(*it));
    (r, seen)
}

#[test]
fn quadratic_is_solved_in_one_step() {
    let xstar = [1.0, -2.0, 0.5, 3.0, -0.25, 7.0];
    let mut p = Quadratic::new(&xstar);
    let mut x = vec![0.0; xstar.len()];
    let r = newton::minimize(&mut p, &mut x, &tight());
    assert!(r.converged, "{r:?}");
    assert_eq!(r.solver, "newton");
    assert_eq!(r.iterations, 1, "{r:?}");
    assert_eq!(r.factorizations, 1);
    assert_eq!(r.hessian_evaluations, 1);
    for (a, b) in x.iter().zip(&xstar) {
        assert!((a - b).abs() < 1e-12, "{x:?}");
    }
    assert!(r.max_force <= r.effective_tol);
}

#[test]
fn rosenbrock_reaches_its_minimum() {
    let mut p = Rosenbrock::default();
    let mut x = vec![-1.2, 1.0];
    let (r, seen) = run_observed(&mut p, &mut x, &tight());
    assert!(r.converged, "{r:?}");
    assert!(
        (x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8,
        "{x:?}"
    );
    assert!(r.energy < 1e-16);
    assert!(monotone(&seen));
    assert_eq!(seen.len(), r.iterations + 1);
}

/// `split_negative`: positive- and negative-curvature parts searched one after the other.
fn split_solver() -> NewtonSolver {
    NewtonSolver::new(wrinkling::solve::newton::NewtonOptions {
        split_negative: true,
        ..Default::default()
    })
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

/// On a triangular network above its wrinkling threshold, from a small random `z`, the split
/// search escapes the planar saddle into a minimum (no negative pivot there), never raising
/// the energy, like the default search.
#[test]
fn split_step_reaches_a_wrinkled_minimum() {
    let net = triangular::generate(10, 1.5, 1.5).unwrap();
    for split in [false, true] {
        let mut model = Model::new(&net, Material::from_lb(5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let mut x = pseudo_random_z(&model);
        let mut seen = Vec::new();
        let mut solver = if split {
            split_solver()
        } else {
            NewtonSolver::default()
        };
        let r = solver.minimize_observed(&mut model, &mut x, &tight(), &mut |it| seen.push(*it));
        assert!(r.converged, "split {split}: {r:?}");
        assert!(monotone(&seen), "split {split}");
        assert!(
            seen.iter().any(|it| it.negative_pivots > 0),
            "a saddle on the way"
        );
        let zmax = model.z(&x).iter().fold(0.0f64, |m, z| m.max(z.abs()));
        assert!(zmax > 1e-2, "split {split}: wrinkled, max |z| = {zmax}");
        assert!(
            model.min_length_ratio(&x) > 0.5,
            "split {split}: no bond collapsed"
        );
        let h = model.hessian(&x).clone();
        let mut l = ModifiedLdlt::analyse(&h, PivotRule::BunchKaufman).unwrap();
        assert_eq!(
            l.factorize(&h).unwrap().negative,
            0,
            "split {split}: a minimum"
        );
        println!(
            "split {split}: {} iterations, E {:.15e}",
            r.iterations, r.energy
        );
    }
}

/// Both searches (joint step and `split_negative`).
#[test]
fn negative_curvature_is_followed_out_of_a_maximum() {
    let n = 8;
    for mut solver in [NewtonSolver::default(), split_solver()] {
        let mut p = DoubleWells::new(n, 0.1);
        // Near the origin, a maximum: every pivot is negative at the start.
        let mut x: Vec<f64> = (0..n).map(|i| 1e-3 * (1.0 + i as f64)).collect();
        let mut seen = Vec::new();
        let r = solver.minimize_observed(&mut p, &mut x, &tight(), &mut |it| seen.push(*it));
        let split = solver.options.split_negative;
        assert!(r.converged, "split {split}: {r:?}");
        assert!(seen[1].negative_pivots > 0, "{:?}", seen[1]);
        // The minimum with all wells on the side of the start: x_i = 1 exactly (no coupling
        // strain).
        for xi in &x {
            assert!((xi - 1.0).abs() < 1e-8, "split {split}: {x:?}");
        }
        assert!(monotone(&seen), "split {split}");
    }
}

#[test]
fn impossible_budgets_are_reported() {
    let mut p = Rosenbrock::default();
    let mut x = vec![-1.2, 1.0];
    let r = newton::minimize(
        &mut p,
        &mut x,
        &Settings {
            max_iter: 2,
            ..tight()
        },
    );
    assert!(!r.converged);
    assert_eq!(r.stop_reason, StopReason::MaxIterations);
    assert_eq!(r.iterations, 2);
    assert!(r.max_force > r.effective_tol);

    let mut x = vec![-1.2, 1.0];
    let r = newton::minimize(
        &mut p,
        &mut x,
        &Settings {
            max_seconds: 0.0,
            ..tight()
        },
    );
    assert!(!r.converged);
    assert_eq!(r.stop_reason, StopReason::TimeLimit);
    assert_eq!(x, vec![-1.2, 1.0]);
}

#[test]
fn missing_hessian_is_an_error_report() {
    let mut x = vec![1.0];
    let r = newton::minimize(&mut NoHessian, &mut x, &tight());
    assert!(!r.converged);
    assert_eq!(r.stop_reason, StopReason::LinearAlgebra);
    assert_eq!(r.energy, 1.0);
    assert_eq!(r.max_force, 2.0);
    assert_eq!(x, vec![1.0]);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// From any start the accepted energies never increase and the minimum is reached.
    #[test]
    fn energy_never_increases(x0 in -2.0f64..2.0, y0 in -1.0f64..3.0, seed in 0u64..1000) {
        let mut p = Rosenbrock::default();
        let mut x = vec![x0, y0];
        let (r, seen) = run_observed(&mut p, &mut x, &tight());
        prop_assert!(r.converged, "{:?}", r);
        prop_assert!(monotone(&seen));

        let n = 6;
        let mut p = DoubleWells::new(n, 0.3);
        let mut x: Vec<f64> = (0..n)
            .map(|i| (((seed + 7 * i as u64) % 13) as f64 / 6.0 - 1.0) * 1.5)
            .collect();
        let (r, seen) = run_observed(&mut p, &mut x, &tight());
        prop_assert!(r.converged, "{:?}", r);
        prop_assert!(monotone(&seen));
    }
}

/// Relaxes the triangular `eta' = 12` network at `gamma = 0.05`, `l_b = 0.003`: planar from
/// the affine state, spatial from a `1e-3` sine in `z`.
fn triangular_states() -> (f64, f64, f64, usize) {
    let net = triangular::generate(12, 1.5, 1.5).unwrap();
    let settings = Settings {
        ftol: 1e-9,
        ..Settings::default()
    };
    let mut planar = Model::new(&net, Material::from_lb(0.003), Dims::Planar);
    planar.gamma = 0.05;
    let mut xp = vec![0.0; planar.dim()];
    let rp = newton::minimize(&mut planar, &mut xp, &settings);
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
    let mut solver = NewtonSolver::default();
    let r = solver.minimize(&mut model, &mut x, &settings);
    assert!(r.converged, "spatial: {r:?}");
    let zmax = model.z(&x).iter().fold(0.0f64, |m, z| m.max(z.abs()));
    (rp.energy, r.energy, zmax, r.iterations)
}

#[test]
fn triangular_network_wrinkles_above_threshold() {
    let (e_planar, e_wrinkled, zmax, iterations) = triangular_states();
    println!(
        "E_planar {e_planar:.12e} E_wrinkled {e_wrinkled:.12e} max|z| {zmax:.4e}, {iterations} it"
    );
    assert!(
        e_wrinkled < e_planar,
        "wrinkled {e_wrinkled} vs planar {e_planar}"
    );
    assert!(zmax > 10.0 * 1e-3, "max |z| = {zmax}");
}

#[test]
fn results_do_not_depend_on_the_cache() {
    // Fresh solver vs the thread's cached one used twice: same bits.
    let run = |cached: bool| {
        let mut p = DoubleWells::new(10, 0.2);
        let mut x: Vec<f64> = (0..10).map(|i| 0.05 * (i as f64 - 4.5)).collect();
        let r = if cached {
            newton::minimize(&mut p, &mut x, &tight())
        } else {
            NewtonSolver::default().minimize(&mut p, &mut x, &tight())
        };
        (r.energy.to_bits(), r.iterations, x)
    };
    let a = run(false);
    let b = run(true);
    let c = run(true);
    assert_eq!(a, b);
    assert_eq!(b, c);
}

#[test]
fn symbolic_analysis_is_reused_across_calls() {
    let mut solver = NewtonSolver::default();
    let mut p = DoubleWells::new(12, 0.2);
    for k in 0..3 {
        let mut x: Vec<f64> = (0..12).map(|i| 0.1 * (i as f64 - 5.0 + k as f64)).collect();
        let r = solver.minimize(&mut p, &mut x, &tight());
        assert!(r.converged, "{r:?}");
    }
    assert_eq!(solver.stats.analyses, 1);
    assert!(solver.stats.factorizations >= 3);
}

/// Measurements for the report (not a check): `cargo test --release --test newton --
/// --ignored --nocapture`.
#[test]
#[ignore]
fn measure_triangular() {
    use wrinkling::solve::newton::NewtonOptions;
    let extrap: usize = std::env::var("NEWTON_EXTRAP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let etas: Vec<u32> = std::env::var("NEWTON_ETAS")
        .ok()
        .map(|s| s.split(',').map(|t| t.parse().unwrap()).collect())
        .unwrap_or(vec![30]);
    for eta in etas {
        let net = triangular::generate(eta, 1.5, 1.5).unwrap();
        let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let mut x = pseudo_random_z(&model);
        let mut solver = NewtonSolver::new(NewtonOptions {
            max_extrapolations: extrap,
            reuse_iterations: std::env::var("NEWTON_REUSE")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(NewtonOptions::default().reuse_iterations),
            ordering: if std::env::var("NEWTON_ORDER").is_ok_and(|r| r == "amd") {
                wrinkling::solve::ldlt::Ordering::Amd
            } else {
                wrinkling::solve::ldlt::Ordering::NestedDissection
            },
            rel_pivot_floor: std::env::var("NEWTON_FLOOR")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(NewtonOptions::default().rel_pivot_floor),
            pivot_rule: if std::env::var("NEWTON_RULE").is_ok_and(|r| r == "flip") {
                wrinkling::solve::ldlt::PivotRule::Flip
            } else {
                wrinkling::solve::ldlt::PivotRule::BunchKaufman
            },
            ..NewtonOptions::default()
        });
        let mut last = 0usize;
        let r = solver.minimize_observed(
            &mut model,
            &mut x,
            &Settings {
                ftol: 1e-10,
                ..Settings::default()
            },
            &mut |it| {
                if std::env::var("NEWTON_TRACE").is_ok() {
                    eprintln!(
                        "  it {:4} E {:.12e} fmax {:.3e} alpha {} neg {}",
                        it.iteration, it.energy, it.max_force, it.alpha, it.negative_pivots
                    );
                }
                last = it.iteration;
            },
        );
        let s = &solver.stats;
        let zmax = model.z(&x).iter().fold(0.0f64, |m, z| m.max(z.abs()));
        let e_affine = {
            let mut planar = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
            planar.gamma = 0.05;
            let xp = vec![0.0; planar.dim()];
            planar.energy(&xp)
        };
        println!(
            "eta'={eta} dof={} nnzH={} nnzL={} supernodal={} | {} {} it={} evals={} fact={} \
             indefinite={} reused={} extrapolated={} | E={:.12e} E/E_affine={:.6} fmax={:.2e} floor={:.2e} \
             zmax={:.4} | total {:.3}s, analysis {:.3}s, factor {:.3}s ({:.1} ms each), \
             solve {:.3}s, hessian {:.3}s",
            model.dim(),
            model.hessian(&x).values.len(),
            solver.nnz_l(),
            r.factorizations > 0,
            r.stop_reason.name(),
            r.converged,
            r.iterations,
            r.evaluations,
            r.factorizations,
            s.indefinite,
            s.reused,
            s.extrapolated,
            r.energy,
            r.energy / e_affine,
            r.max_force,
            r.gradient_floor,
            zmax,
            r.seconds,
            s.analysis_seconds,
            s.factor_seconds,
            1e3 * s.factor_seconds / s.factorizations.max(1) as f64,
            s.solve_seconds,
            s.hessian_seconds,
        );
        assert_eq!(last, r.iterations);
        if std::env::var("NEWTON_INCREMENT").is_ok() {
            // A quasi-static increment from the converged state, with the same solver.
            let before = solver.stats.clone();
            model.gamma += 0.005;
            let r2 = solver.minimize(
                &mut model,
                &mut x,
                &Settings {
                    ftol: 1e-10,
                    ..Settings::default()
                },
            );
            let s = &solver.stats;
            println!(
                "  increment to gamma={:.3}: {} it={} fact={} reused={} E={:.12e} fmax={:.2e} \
                 total {:.3}s, factor {:.3}s, solve {:.3}s",
                model.gamma,
                r2.stop_reason.name(),
                r2.iterations,
                r2.factorizations,
                s.reused - before.reused,
                r2.energy,
                r2.max_force,
                r2.seconds,
                s.factor_seconds - before.factor_seconds,
                s.solve_seconds - before.solve_seconds,
            );
        }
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
    let h = 1e-6;
    let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
    let xp: Vec<f64> = x.iter().zip(&v).map(|(a, b)| a + h * b).collect();
    let xm: Vec<f64> = x.iter().zip(&v).map(|(a, b)| a - h * b).collect();
    model.gradient(&xp, &mut gp);
    model.gradient(&xm, &mut gm);
    let scale = hv.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let err = (0..n)
        .map(|k| ((gp[k] - gm[k]) / (2.0 * h) - hv[k]).abs())
        .fold(0.0f64, f64::max);
    assert!(err <= 1e-6 * scale, "max error {err} vs scale {scale}");
}

/// The modified factorisation on matrices whose `|H|` is known by hand.
#[test]
fn modified_factorisations_flip_negative_curvature() {
    use wrinkling::solve::ldlt::{ModifiedLdlt, PivotRule};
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

/// Both nested dissections are permutations that keep node blocks together; on a triangular
/// sheet they fill less than AMD and the fine one less than the coarse one (measured at
/// eta' = 20: 0.76e6, 1.09e6 and 1.65e6 entries of L).
#[test]
fn nested_dissection_orders_nodes_with_less_fill() {
    use wrinkling::solve::ldlt::{
        nested_dissection, Dissection, ModifiedLdlt, Ordering, PivotRule,
    };
    let net = triangular::generate(20, 1.5, 1.5).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
    let x = vec![0.0; model.dim()];
    let h = model.hessian(&x).clone();
    for cut in [Dissection::COARSE, Dissection::FINE] {
        let perm = nested_dissection(&h, cut);
        let mut seen = vec![false; h.n];
        for (k, &p) in perm.iter().enumerate() {
            assert!(!seen[p]);
            seen[p] = true;
            assert_eq!(p % 3, k % 3, "node blocks stay together");
        }
        assert!(seen.iter().all(|&s| s), "{cut:?}");
    }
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

/// `Ordering::Auto` keeps whichever of the fine dissection and AMD fills less: the dissection
/// on a triangular sheet, AMD on a small random one (random `eta = 32` in 1 x 1); and
/// `Settings::ordering` selects the solver's.
#[test]
fn the_automatic_ordering_keeps_the_one_with_less_fill() {
    use wrinkling::network::random;
    use wrinkling::solve::ldlt::Ordering;
    let tri = triangular::generate(20, 1.5, 1.5).unwrap();
    let rnd = random::generate(32.0, 1.0, 1.0, 1).unwrap();
    for (net, expect) in [(&tri, Ordering::FineDissection), (&rnd, Ordering::Amd)] {
        let mut model = Model::new(net, Material::from_lb(2.5e-3), Dims::Spatial);
        model.gamma = 0.05;
        let x = vec![0.0; model.dim()];
        let h = model.hessian(&x).clone();
        let nnz = |o| {
            ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, o)
                .unwrap()
                .nnz_l()
        };
        let mut auto =
            ModifiedLdlt::analyse_with(&h, PivotRule::BunchKaufman, Ordering::Auto).unwrap();
        assert_eq!(auto.ordering(), expect);
        assert_eq!(
            auto.nnz_l(),
            nnz(Ordering::FineDissection).min(nnz(Ordering::Amd))
        );
        assert!(auto.matches(&h, PivotRule::BunchKaufman, Ordering::Auto));
        assert!(!auto.matches(&h, PivotRule::BunchKaufman, expect));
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
            ordering: Some(ordering),
            ..Settings::default()
        };
        let mut solver = NewtonSolver::default();
        let r = solver.minimize(&mut m, &mut x, &settings);
        assert!(r.converged, "{ordering:?}: {:?}", r.stop_reason);
        assert_eq!(solver.nnz_l(), expect, "{ordering:?}");
    }
}

/// Fill and factorisation time against size (report, not a check).
#[test]
#[ignore]
fn measure_factorisation_scaling() {
    use std::time::Instant;
    use wrinkling::solve::ldlt::{ModifiedLdlt, Ordering, PivotRule};
    let etas: Vec<u32> = std::env::var("NEWTON_ETAS")
        .ok()
        .map(|s| s.split(',').map(|t| t.parse().unwrap()).collect())
        .unwrap_or(vec![12, 20, 30, 40]);
    for dims in [Dims::Planar, Dims::Spatial] {
        for &eta in &etas {
            let net = triangular::generate(eta, 1.5, 1.5).unwrap();
            let mut model = Model::new(&net, Material::from_lb(2.5e-3), dims);
            model.gamma = 0.05;
            let x = vec![0.0; model.dim()];
            let h = model.hessian(&x).clone();
            for ordering in [Ordering::NestedDissection, Ordering::Amd] {
                for rule in [PivotRule::BunchKaufman, PivotRule::Flip] {
                    let t = Instant::now();
                    let mut f = ModifiedLdlt::analyse_with(&h, rule, ordering).unwrap();
                    let ta = t.elapsed().as_secs_f64();
                    let t = Instant::now();
                    let reps = 3;
                    for _ in 0..reps {
                        f.factorize(&h).unwrap();
                    }
                    let tf = t.elapsed().as_secs_f64() / reps as f64;
                    println!(
                        "{dims:?} eta'={eta} dof={} nnzH={} {ordering:?} {rule:?}: nnzL={} \
                         analysis {:.1} ms, factorisation {:.1} ms",
                        h.n,
                        h.values.len(),
                        f.nnz_l(),
                        1e3 * ta,
                        1e3 * tf
                    );
                }
            }
        }
    }
}

/// Preconditioned CG with an old positive definite factorisation (off by default: measured no
/// faster on networks) reaches the same minima with fewer factorisations.
#[test]
fn reused_factorisation_as_preconditioner_reaches_the_minimum() {
    use wrinkling::solve::newton::NewtonOptions;
    let mut solver = NewtonSolver::new(NewtonOptions {
        reuse_iterations: 10,
        ..NewtonOptions::default()
    });
    let mut p = Rosenbrock::default();
    let mut x = vec![-1.2, 1.0];
    let mut seen = Vec::new();
    let r = solver.minimize_observed(&mut p, &mut x, &tight(), &mut |it| seen.push(*it));
    assert!(r.converged, "{r:?}");
    assert!(
        (x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8,
        "{x:?}"
    );
    assert!(monotone(&seen));
    assert!(solver.stats.reused > 0, "{:?}", solver.stats);
    assert_eq!(r.factorizations + solver.stats.reused, r.iterations);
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
    let mut p = ZeroColumn {
        h: SymCsc::default(),
    };
    let mut x = vec![1.0, 0.0, -0.5];
    let r = NewtonSolver::default().minimize(&mut p, &mut x, &tight());
    assert!(r.converged, "{r:?}");
    assert!(x.iter().all(|v| v.abs() < 1e-10), "{x:?}");
}

/// Issue 3 problem (c): random `eta = 47` seed 1, planar, affine jump to `gamma = 0.05`,
/// `l_b = 2.5e-3`. Knobs from the environment ([`env_options`]; `NEWTON_3D` for 3D) so
/// variants can be compared side by side; prints one line.
#[test]
#[ignore]
fn measure_random_affine() {
    let opt = env_options();
    let env = |k: &str| std::env::var(k).ok();
    let dims = if env("NEWTON_3D").is_some() {
        Dims::Spatial
    } else {
        Dims::Planar
    };
    let net = wrinkling::network::random::generate(47.0, 1.5, 1.5, 1).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), dims);
    model.gamma = 0.05;
    let mut x = vec![0.0; model.dim()];
    let mut solver = NewtonSolver::new(opt.clone());
    let settings = Settings {
        ftol: 1e-9,
        max_seconds: 120.0,
        ..Settings::default()
    };
    let mut alphas = Vec::new();
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
        alphas.push((it.alpha, it.negative_pivots))
    });
    let short = alphas.iter().filter(|a| a.0 < 0.5).count();
    let indef = alphas.iter().filter(|a| a.1 > 0).count();
    println!(
        "{opt:?}\n  -> {:?} iters {} evals {} facts {} E {:.10} fmax {:.2e} floor {:.2e} {:.2} s \
         (factor {:.2} s, hessian {:.2} s, solve {:.2} s); alpha<0.5: {short}, indefinite: {indef}",
        r.stop_reason,
        r.iterations,
        r.evaluations,
        r.factorizations,
        r.energy,
        r.max_force,
        r.gradient_floor,
        r.seconds,
        solver.stats.factor_seconds,
        solver.stats.hessian_seconds,
        solver.stats.solve_seconds,
    );
}

/// Issue 3: which degree of freedom dominates the gradient floor of problem (c) at its minimum,
/// and the bending angles at that node (a fold `theta -> pi` is a kink of `theta^2`).
#[test]
#[ignore]
fn measure_floor_culprit() {
    use wrinkling::protocol::relax::gradient_floor;
    use wrinkling::solve::problem::next_float;
    let net = wrinkling::network::random::generate(47.0, 1.5, 1.5, 1).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
    model.gamma = 0.05;
    let mut x = vec![0.0; model.dim()];
    let f_aff = [
        gradient_floor(&mut model, &x, false),
        gradient_floor(&mut model, &x, true),
    ];
    let settings = Settings {
        ftol: 1e-9,
        max_seconds: 300.0,
        ..Settings::default()
    };
    let r = newton::minimize(&mut model, &mut x, &settings);
    let f_min = [
        gradient_floor(&mut model, &x, false),
        gradient_floor(&mut model, &x, true),
    ];
    println!(
        "(c) {:?} E {:.10} floor at affine start: displacements {:.2e}, absolute {:.2e}; at the \
         minimum: {:.2e}, {:.2e}",
        r.stop_reason, r.energy, f_aff[0], f_aff[1], f_min[0], f_min[1]
    );
    // Per-component spread, same perturbations as `gradient_floor(.., false)`.
    let n = x.len();
    let mut g0 = vec![0.0; n];
    let mut g1 = vec![0.0; n];
    model.gradient(&x, &mut g0);
    let mut spread = vec![0.0f64; n];
    for round in 0..3u64 {
        let y: Vec<f64> = (0..n)
            .map(|i| {
                let h = (i as u64 ^ (round << 40)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let d = (f64::EPSILON * model.rounding_scale(i, false))
                    .max((next_float(x[i], true) - x[i]).abs());
                if (h >> 63) == 1 {
                    x[i] + d
                } else {
                    x[i] - d
                }
            })
            .collect();
        model.gradient(&y, &mut g1);
        for i in 0..n {
            spread[i] = spread[i].max((g0[i] - g1[i]).abs());
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| spread[b].total_cmp(&spread[a]));
    let pos = model.positions(&net, &x);
    for &i in order.iter().take(4) {
        let node = model.node_of(i / 2);
        print!("  dof {i} (node {node}) spread {:.2e}:", spread[i]);
        for bend in &net.bends {
            let (ba, bb) = (&net.bonds[bend.a], &net.bonds[bend.b]);
            if ![ba.i, ba.j, bb.j].contains(&node) {
                continue;
            }
            let v = |p: usize, q: usize| {
                let mut d = [0.0; 3];
                for c in 0..3 {
                    d[c] = pos[q][c] - pos[p][c];
                }
                // Minimum image in x (periodic).
                d[0] -= net.lx * (d[0] / net.lx).round();
                d
            };
            let (u, w) = (v(ba.i, ba.j), v(bb.i, bb.j));
            let dotp = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
            let cr = u[0] * w[1] - u[1] * w[0];
            let theta = cr.abs().atan2(dotp);
            print!(" [theta {theta:.4} l0 {:.1e},{:.1e}]", ba.l0, bb.l0);
        }
        println!();
    }
}

/// Options for the measurement tests from the environment (`NEWTON_RULE=flip|bk`,
/// `NEWTON_FLOOR`, `NEWTON_NEG`, `NEWTON_CHORD`), so variants can be compared side by side.
fn env_options() -> wrinkling::solve::newton::NewtonOptions {
    use wrinkling::solve::ldlt::PivotRule;
    let env = |k: &str| std::env::var(k).ok();
    let mut opt = wrinkling::solve::newton::NewtonOptions::default();
    if let Some(r) = env("NEWTON_RULE") {
        opt.pivot_rule = if r == "flip" {
            PivotRule::Flip
        } else {
            PivotRule::BunchKaufman
        };
    }
    if let Some(f) = env("NEWTON_FLOOR") {
        opt.rel_pivot_floor = f.parse().unwrap();
    }
    if let Some(f) = env("NEWTON_NEG") {
        opt.neg_pivot_floor = f.parse().unwrap();
    }
    if let Some(f) = env("NEWTON_CHORD") {
        opt.chord_steps = f.parse().unwrap();
    }
    if let Some(f) = env("NEWTON_NB") {
        opt.negative_to_boundary = f != "0";
    }
    if let Some(f) = env("TR_SHRINK") {
        opt.trust_shrink = f.parse().unwrap();
    }
    if let Some(f) = env("TR_GROW") {
        opt.trust_grow = f.parse().unwrap();
    }
    if let Some(f) = env("TR_GOOD") {
        opt.trust_good = f.parse().unwrap();
    }
    if let Some(f) = env("NEWTON_TR") {
        opt.trust_region = f != "0";
    }
    opt
}

/// The state of `n` coordinates stored at `path` (little-endian f64, a temp-dir cache of the
/// measurement tests), or `prepare`'s, which is then stored there.
fn cached_state(path: &std::path::Path, n: usize, prepare: impl FnOnce() -> Vec<f64>) -> Vec<f64> {
    if let Ok(b) = std::fs::read(path) {
        if b.len() == 8 * n {
            return b
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect();
        }
    }
    let x = prepare();
    let b: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, b).unwrap();
    x
}

/// Issue 3 problem (a): one increment `0.045 -> 0.05` of random `eta = 47` seed 1, planar,
/// `l_b = 2.5e-3`, from the converged state at 0.045 (cached in the temp dir: preparing it
/// takes a minute). Prints every iterate: alpha, negative pivots, line-search evaluations,
/// energy, max force, the largest step component and the shortest half-bond at its node.
#[test]
#[ignore]
fn measure_increment() {
    let var = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse::<f64>().unwrap());
    let net = wrinkling::network::random::generate(var("ETA", 47.0), 1.5, 1.5, 1).unwrap();
    let mut model = Model::new(&net, Material::from_lb(var("LB", 2.5e-3)), Dims::Planar);
    let (gamma0, gamma1) = (var("GAMMA0", 0.045), var("GAMMA1", 0.05));
    let cache = std::env::temp_dir().join(format!(
        "wrinkling_eta{}_lb{}_planar_{gamma0}.bin",
        var("ETA", 47.0),
        var("LB", 2.5e-3)
    ));
    let n = model.dim();
    let mut x = if gamma0 == 0.0 {
        vec![0.0; n]
    } else {
        cached_state(&cache, n, || {
            model.gamma = gamma0;
            let settings = Settings {
                ftol: 1e-10,
                ..Settings::default()
            };
            let mut x = vec![0.0; n];
            let r = NewtonSolver::default().minimize(&mut model, &mut x, &settings);
            println!("prepared: {r:?}");
            assert!(r.max_force < 1e-3);
            x
        })
    };
    let mut shortest = vec![f64::INFINITY; net.nodes.len()];
    for b in &net.bonds {
        shortest[b.i] = shortest[b.i].min(b.l0);
        shortest[b.j] = shortest[b.j].min(b.l0);
    }
    model.gamma = gamma1;
    let opt = env_options();
    let mut solver = NewtonSolver::new(opt.clone());
    let settings = Settings {
        ftol: 1e-10,
        max_seconds: var("SECONDS", 120.0),
        ..Settings::default()
    };
    let per = Dims::Planar.per_node();
    let node_of: Vec<usize> = (0..model.free_nodes()).map(|f| model.node_of(f)).collect();
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
        let node = node_of[it.step_dof / per];
        println!(
            "{:4} a {:.2e} neg {:3} ev {:2} E {:.12e} f {:.2e} step {:.2e} (dof {}, l0 {:.1e})",
            it.iteration,
            it.alpha,
            it.negative_pivots,
            it.evaluations,
            it.energy,
            it.max_force,
            it.step_max,
            it.step_dof,
            shortest[node],
        )
    });
    println!("{opt:?}\n -> {r:?}\n {:?}", solver.stats);
}

/// A 3D sweep increment as the figure presets take it: random `eta` (47) seed 1 in 1.5 x 1.5,
/// `l_b = 2.5e-3`, from the converged wrinkled state at `GAMMA0` (0.04; reached by a sweep in
/// steps of `GAMMA1 - GAMMA0`, cached in the temp dir) to `GAMMA1` (0.05), random kick `EPS`
/// (1e-7), `ftol = 1e-8`. Prints every iterate, then the report and the work counters.
#[test]
#[ignore]
fn measure_spatial_increment() {
    use wrinkling::protocol::perturb::Perturbation;
    use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
    let var = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse::<f64>().unwrap());
    let (eta, lb, eps) = (var("ETA", 47.0), var("LB", 2.5e-3), var("EPS", 1e-7));
    let (gamma0, gamma1) = (var("GAMMA0", 0.04), var("GAMMA1", 0.05));
    let net = wrinkling::network::random::generate(eta, 1.5, 1.5, 1).unwrap();
    let mat = Material::from_lb(lb);
    let settings = Settings {
        ftol: 1e-8,
        max_iter: 5000,
        max_seconds: var("SECONDS", 600.0),
        ..Settings::default()
    };
    let step = gamma1 - gamma0;
    let perturb = Perturbation::Random { eps };
    let cache = std::env::temp_dir().join(format!(
        "wrinkling_eta{eta}_lb{lb}_eps{eps}_spatial_{gamma0}_step{step}.bin"
    ));
    let mut model = Model::new(&net, mat, Dims::Spatial);
    let mut x = if gamma0 == 0.0 {
        vec![0.0; model.dim()]
    } else {
        cached_state(&cache, model.dim(), || {
            let spec = SweepSpec {
                dims: Dims::Spatial,
                path: vec![gamma0],
                stepping: Stepping::fixed(step),
                perturb,
                perturb_when: PerturbWhen::EveryStep,
                seed: 1,
                solver: wrinkling::solve::SolverKind::Newton,
                settings: settings.clone(),
                n_max: 8,
                tangent_predictor: false,
            };
            let t = std::time::Instant::now();
            let res = sweep::run(&net, mat, &spec, None, &mut |g| {
                println!(
                    "  prepared gamma {g:.4} at {:.1} s",
                    t.elapsed().as_secs_f64()
                )
            })
            .unwrap();
            println!("prepared: {:?}", res.rows.last().unwrap());
            res.end.x
        })
    };
    model.gamma = gamma1;
    perturb.apply(&net, &model, &mut x, 99).unwrap();
    let opt = env_options();
    let mut solver = NewtonSolver::new(opt.clone());
    let t = std::time::Instant::now();
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
        println!(
            "{:4} {:6.2} s a {:.2e} neg {:3} ev {:2} E {:.12e} f {:.2e} step {:.2e}",
            it.iteration,
            t.elapsed().as_secs_f64(),
            it.alpha,
            it.negative_pivots,
            it.evaluations,
            it.energy,
            it.max_force,
            it.step_max,
        )
    });
    println!("{opt:?}\n -> {r:?}\n {:?}", solver.stats);
    // The most compressed bonds: a collapsing short segment shows as |b|/l0 -> 0.
    let bv = model.bond_vectors(&x);
    let mut ratio: Vec<(f64, usize)> = bv
        .iter()
        .zip(&net.bonds)
        .map(|(v, b)| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / b.l0)
        .enumerate()
        .map(|(k, r)| (r, k))
        .collect();
    ratio.sort_by(|a, b| a.0.total_cmp(&b.0));
    for &(r, k) in ratio.iter().take(5) {
        let b = &net.bonds[k];
        println!(
            "bond {k} ({}-{}): l0 {:.2e}, |b|/l0 {r:.3e}, b {:?}",
            b.i, b.j, b.l0, bv[k]
        );
    }
}

/// Experiment: the first direction of an increment from the previous minimum's Hessian
/// (linear response to the strain step) instead of the affinely stepped state's, then Newton.
#[test]
#[ignore]
fn measure_predictor() {
    use wrinkling::protocol::perturb::Perturbation;
    use wrinkling::solve::ldlt::{ModifiedLdlt, PivotRule};
    let var = |k: &str, d: f64| std::env::var(k).map_or(d, |v| v.parse::<f64>().unwrap());
    let (gamma0, gamma1) = (var("GAMMA0", 0.02), var("GAMMA1", 0.03));
    let net = wrinkling::network::random::generate(47.0, 1.5, 1.5, 1).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Spatial);
    let path = std::env::var("STATE").unwrap();
    let mut x = cached_state(std::path::Path::new(&path), model.dim(), || {
        panic!("no state")
    });
    let settings = Settings {
        ftol: 1e-8,
        max_iter: 5000,
        max_seconds: 600.0,
        ..Settings::default()
    };
    let t = std::time::Instant::now();
    let predict = std::env::var("PREDICT").is_ok();
    let mut ldlt = None;
    if predict {
        model.gamma = gamma0;
        let h = model.hessian(&x).clone();
        let mut l = ModifiedLdlt::analyse(&h, PivotRule::default()).unwrap();
        l.rel_floor = 1e-18;
        let inertia = l.factorize(&h).unwrap();
        println!(
            "previous minimum: {inertia:?} at {:.2} s",
            t.elapsed().as_secs_f64()
        );
        ldlt = Some(l);
    }
    model.gamma = gamma1;
    Perturbation::Random { eps: 1e-10 }
        .apply(&net, &model, &mut x, 99)
        .unwrap();
    if let Some(mut l) = ldlt {
        let mut g = vec![0.0; x.len()];
        let e0 = model.gradient(&x, &mut g);
        let mut s: Vec<f64> = g.iter().map(|v| -v).collect();
        l.solve_in_place(&mut s);
        let mut alpha = 1.0;
        loop {
            let xt: Vec<f64> = x.iter().zip(&s).map(|(a, b)| a + alpha * b).collect();
            let e = model.energy(&xt);
            println!("predictor alpha {alpha}: E {e:.12e} (from {e0:.12e})");
            if e < e0 {
                x = xt;
                break;
            }
            alpha *= 0.5;
        }
    }
    let mut solver = NewtonSolver::default();
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
        if it.iteration % 10 == 0 || it.negative_pivots > 0 && it.iteration < 5 {
            println!(
                "{:4} a {:.2e} neg {:3} E {:.12e} f {:.2e}",
                it.iteration, it.alpha, it.negative_pivots, it.energy, it.max_force
            )
        }
    });
    println!(
        "predict {predict}: {} iterations, E {:.12e}, {:?}, total {:.2} s",
        r.iterations,
        r.energy,
        r.stop_reason,
        t.elapsed().as_secs_f64()
    );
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
    let mut x = vec![0.0, 0.0];
    let r = newton::minimize(&mut SoftMode::new(), &mut x, &settings);
    assert!(r.converged, "{r:?}");
    assert!(
        r.iterations >= 1 && (x[0] - 1.0).abs() < 1e-9,
        "{r:?} x {x:?}"
    );
    // At the minimum but for 1e-6 in x0: the step would gain 5e-19 < 16 eps E = 3.6e-15.
    let mut x = vec![1.0 + 1e-6, 0.0];
    let r = newton::minimize(&mut SoftMode::new(), &mut x, &settings);
    assert!(r.converged && r.iterations == 0, "{r:?}");
    assert_eq!(x, vec![1.0 + 1e-6, 0.0]);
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

/// Where no change of the unstable component is resolved, the modified step doubles it once
/// per factorisation and the run stalls; it then steps out along the negative pivot's
/// direction (the one stagnated paper sweep, README "Saddles within rounding").
#[test]
fn a_saddle_within_rounding_is_left_along_negative_curvature() {
    let mut p = Saddle::with_offset(1.0);
    let mut x = vec![1e-20, 0.5];
    let settings = Settings {
        confirm_minimum: true,
        ..tight()
    };
    let mut seen = Vec::new();
    let mut solver = NewtonSolver::default();
    let r = solver.minimize_observed(&mut p, &mut x, &settings, &mut |it| seen.push(*it));
    assert!(r.converged, "{r:?}");
    assert_eq!(solver.stats.escapes, 1);
    let e_min = 1.0 - Saddle::A * Saddle::A / (4.0 * Saddle::B);
    assert!((r.energy - e_min).abs() < 1e-15, "{r:?}");
    assert!(
        (x[0].abs() - 0.1).abs() < 1e-9 && x[1].abs() < 1e-12,
        "{x:?}"
    );
    assert!(monotone(&seen));
    // The stall before it: iterations on an indefinite Hessian that left the energy as it was.
    let flat = seen
        .windows(2)
        .filter(|w| w[1].negative_pivots > 0 && w[1].energy == w[0].energy)
        .count();
    assert!(flat >= 20, "{flat} unresolved iterations");
}

/// A state a hair off a saddle has a force below `ftol` (here 1e-11 against 1e-10): taken on
/// its force it passes for a minimum; with `confirm_minimum` the factorisation's negative pivot
/// sends Newton down the unstable direction to the minimum.
#[test]
fn a_saddle_below_ftol_is_left_when_the_minimum_must_be_confirmed() {
    let start = vec![1e-9, 0.0];
    let mut x = start.clone();
    let r = newton::minimize(&mut Saddle::new(), &mut x, &tight());
    assert!(r.converged && r.iterations == 0, "{r:?}");
    assert_eq!(x, start, "accepted where it started");
    let settings = Settings {
        confirm_minimum: true,
        ..tight()
    };
    let mut x = start.clone();
    let r = newton::minimize(&mut Saddle::new(), &mut x, &settings);
    assert!(r.converged, "{r:?}");
    assert!(
        (x[0] - 0.1).abs() < 1e-9 && x[1].abs() < 1e-9,
        "{r:?} x {x:?}"
    );
    // At a true minimum the confirmation costs one factorisation and moves nothing.
    let mut x = vec![0.1, 0.0];
    let r = newton::minimize(&mut Saddle::new(), &mut x, &settings);
    assert!(r.converged && r.factorizations == 1, "{r:?}");
    assert!((x[0] - 0.1).abs() < 1e-12, "{x:?}");
}
