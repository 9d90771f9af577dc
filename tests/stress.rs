//! Numerical stress: extreme stiffness ratios, densities, strains and
//! perturbations never produce NaN or infinity, neither in energies nor in whole sweeps (rows and
//! end states); gradients stay accurate near straight filaments (theta from 0 to 1e-2) and on
//! segments far shorter than `1e-6 L`; folded angles (theta -> pi) stay finite; a solver that
//! cannot make progress stops and says so; sums of 10^5 terms are accurate to 1e-13.

mod common;

use proptest::prelude::*;
use wrinkling::model::kernels::{bend, bend_hessian, Bond, V3};
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::{build, random, NetworkKind, Node, NodeKind, RawFilament};

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    #[test]
    fn no_nan_anywhere_in_the_parameter_range(
        eta in 8.0f64..100.0, seed in 0u64..1000, log_lb in -5.0f64..-1.0,
        gamma in -0.5f64..0.5, amp in 0.0f64..0.1,
    ) {
        let net = match random::generate(eta, 1.0, 1.0, seed) {
            Ok(net) => net,
            // Low densities in a small cell may miss the 2% density rule: a refusal, not a NaN.
            Err(_) => return Err(TestCaseError::reject("realisation refused")),
        };
        let mut model = Model::new(&net, Material::from_lb(10f64.powf(log_lb)), Dims::Spatial);
        model.gamma = gamma;
        let x: Vec<f64> = (0..model.dim()).map(|k| amp * ((k as f64 * 1.618 + seed as f64).sin())).collect();
        let mut g = vec![0.0; x.len()];
        let e = model.gradient(&x, &mut g);
        prop_assert!(e.is_finite() && e >= 0.0);
        prop_assert!(finite(&g));
        prop_assert!(finite(&model.hessian(&x).values));
    }
}

#[test]
fn folded_angles_stay_finite() {
    // b2 almost antiparallel to b1: theta -> pi, where theta^2 has a kink.
    for delta in [0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-4] {
        let b1 = V3::new(1e-3, 0.0, 0.0);
        let b2 = V3::new(-1e-3, delta * 1e-3, 0.0);
        let (e, g1, g2) = bend(1e-6, 1e-3, 1e-3, &Bond::from(b1), &Bond::from(b2));
        let (h11, h12, h22) = bend_hessian(1e-6, 1e-3, 1e-3, &Bond::from(b1), &Bond::from(b2));
        assert!(e.is_finite() && e <= 1e-6 * std::f64::consts::PI.powi(2) / 2e-3 * (1.0 + 1e-12));
        assert!(
            finite(g1.as_slice()) && finite(g2.as_slice()),
            "delta {delta}"
        );
        // |d theta^2/d b1| <= 2 theta k / r1.
        let bound = 2.0 * std::f64::consts::PI * (1e-6 / 2e-3) / 1e-3;
        assert!(
            g1.norm() <= bound * (1.0 + 1e-9),
            "delta {delta}: {} > {bound}",
            g1.norm()
        );
        assert!(finite(h11.as_slice()) && finite(h12.as_slice()) && finite(h22.as_slice()));
    }
}

/// A vertical rod crossed by two rods whose intersections are `gap` apart: the segment between
/// them (and its two half-bonds) is far shorter than any other.
fn network_with_short_segment(gap: f64) -> wrinkling::network::Network {
    let (lx, ly) = (1.0, 1.0);
    let mut nodes = vec![
        Node {
            pos: [0.5, 0.0],
            kind: NodeKind::Boundary,
        },
        Node {
            pos: [0.5, 1.0],
            kind: NodeKind::Boundary,
        },
        Node {
            pos: [0.5, 0.5],
            kind: NodeKind::Crosslink,
        },
        Node {
            pos: [0.5, 0.5 + gap],
            kind: NodeKind::Crosslink,
        },
    ];
    // Two inclined rods through the two cross-links, each clamped at both boundaries.
    let mut rods = vec![RawFilament {
        dir: [0.0, 1.0],
        stops: vec![(0.0, 0), (0.5, 2), (0.5 + gap, 3), (1.0, 1)],
        period: None,
    }];
    for (c, slope) in [(2usize, 1.0f64), (3, -1.0)] {
        let y0 = nodes[c].pos[1];
        let dir = [1.0 / 2f64.sqrt(), slope / 2f64.sqrt()];
        // Where the rod meets y = 0 and y = 1, measured along the rod from the cross-link.
        let (s_lo, s_hi) = if slope > 0.0 {
            (-y0 * 2f64.sqrt(), (1.0 - y0) * 2f64.sqrt())
        } else {
            ((y0 - 1.0) * 2f64.sqrt(), y0 * 2f64.sqrt())
        };
        let lo = nodes.len();
        for s in [s_lo, s_hi] {
            let p = [(0.5 + s * dir[0]).rem_euclid(lx), y0 + s * dir[1]];
            nodes.push(Node {
                pos: [p[0], p[1].clamp(0.0, ly)],
                kind: NodeKind::Boundary,
            });
        }
        rods.push(RawFilament {
            dir,
            stops: vec![(s_lo, lo), (0.0, c), (s_hi, lo + 1)],
            period: None,
        });
    }
    build(NetworkKind::Random, lx, ly, nodes, rods)
}

#[test]
fn gradients_stay_accurate_on_segments_shorter_than_1e6() {
    for gap in [1e-6, 1e-8] {
        let net = network_with_short_segment(gap);
        net.validate().unwrap();
        // (The stop 0.5 + gap is rounded, so the segment is gap to ~1e-16 absolute.)
        assert!((net.stats().min_bond - gap / 2.0).abs() <= 1e-16);
        for dims in [Dims::Planar, Dims::Spatial] {
            let mut model = Model::new(&net, Material::from_lb(1e-3), dims);
            model.gamma = 0.05;
            // Displacements of the size of the short segment, so it bends and stretches.
            let x: Vec<f64> = (0..model.dim())
                .map(|k| 0.3 * gap * ((k as f64) * 2.3).sin())
                .collect();
            let label = format!("gap {gap} {dims:?}");
            common::fd::assert_gradient(&mut model, &x, 1e-4 * gap, (1e-4, 0.0), &label);
        }
    }
}

#[test]
fn near_straight_filaments_have_accurate_gradients() {
    let net = wrinkling::network::triangular::generate(6, 1.5, 1.5).unwrap();
    let mut model = Model::new(&net, Material::from_lb(1e-2), Dims::Spatial);
    model.gamma = 1e-9;
    // Angles of order 1e-9 rad everywhere.
    let x: Vec<f64> = (0..model.dim())
        .map(|k| 1e-10 * ((k as f64) * 0.77).cos())
        .collect();
    let mut g = vec![0.0; x.len()];
    model.gradient(&x, &mut g);
    let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(gmax > 0.0);
    let h = 1e-12;
    let mut y = x.clone();
    // Central differences of the energy lose digits at this scale; compare the directional
    // derivative along the gradient instead, where the signal is largest.
    let norm2: f64 = g.iter().map(|v| v * v).sum();
    for (yi, (xi, gi)) in y.iter_mut().zip(x.iter().zip(&g)) {
        *yi = xi + h * gi / norm2.sqrt();
    }
    let ep = model.energy(&y);
    for (yi, (xi, gi)) in y.iter_mut().zip(x.iter().zip(&g)) {
        *yi = xi - h * gi / norm2.sqrt();
    }
    let em = model.energy(&y);
    let fd = (ep - em) / (2.0 * h);
    assert!(
        (fd - norm2.sqrt()).abs() <= 1e-3 * norm2.sqrt(),
        "directional {fd} vs |g| {}",
        norm2.sqrt()
    );
}

/// Every float of a sweep row.
fn row_floats(r: &wrinkling::protocol::sweep::SweepRow) -> [f64; 11] {
    [
        r.gamma,
        r.e_stretch,
        r.e_bend,
        r.e_total,
        r.amplitude,
        r.wavelength,
        r.r2,
        r.r2_plus,
        r.max_z,
        r.max_force,
        r.gradient_floor,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, failure_persistence: None, .. ProptestConfig::default() })]

    /// Whole sweeps (affine step, perturbation, Newton, wrinkle fit) at the edges of the
    /// parameter range: whatever the solver manages within its small budget, every number of
    /// every row and of the end state is finite, and a row that is not converged says why.
    #[test]
    fn sweeps_at_extreme_parameters_give_finite_results(
        eta in 8.0f64..30.0, seed in 0u64..1000, log_lb in -5.0f64..-1.0,
        gamma in 0.05f64..0.5, sign in prop::bool::ANY, eps in 1e-8f64..0.1,
    ) {
        use wrinkling::protocol::perturb::Perturbation;
        use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
        use wrinkling::solve::{Settings, SolverKind};
        let net = match random::generate(eta, 1.0, 1.0, seed) {
            Ok(net) => net,
            Err(_) => return Err(TestCaseError::reject("realisation refused")),
        };
        let g = if sign { gamma } else { -gamma };
        let spec = SweepSpec {
            dims: Dims::Spatial,
            path: vec![0.5 * g, g],
            stepping: Stepping::fixed(0.5 * gamma),
            perturb: Perturbation::Random { eps },
            perturb_when: PerturbWhen::EveryStep,
            seed,
            solver: SolverKind::Newton,
            settings: Settings { ftol: 1e-10, max_iter: 40, max_seconds: 1.0, ..Settings::default() },
            n_max: 4,
            tangent_predictor: false,
        };
        let run = sweep::run(&net, Material::from_lb(10f64.powf(log_lb)), &spec, None, &mut |_| {});
        // The compression barrier keeps every bond open: no sweep may stop at a collapse.
        let res = run.map_err(|e| TestCaseError::fail(e.to_string()))?;
        for r in &res.rows {
            prop_assert!(row_floats(r).iter().all(|v| v.is_finite()), "{r:?}");
            prop_assert!(r.converged == (r.stop_reason == "converged"), "{r:?}");
        }
        prop_assert!(finite(&res.end.x));
    }
}

#[test]
fn sweeps_of_a_network_with_sub_1e6_segments_stay_finite() {
    use wrinkling::protocol::perturb::Perturbation;
    use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
    use wrinkling::solve::{Settings, SolverKind};
    for gap in [1e-6, 1e-8] {
        let net = network_with_short_segment(gap);
        for (lb, eps) in [(1e-5, 1e-3), (1e-1, 0.1)] {
            let spec = SweepSpec {
                dims: Dims::Spatial,
                path: vec![0.1, 0.3],
                stepping: Stepping::fixed(0.1),
                perturb: Perturbation::Random { eps },
                perturb_when: PerturbWhen::EveryStep,
                seed: 3,
                solver: SolverKind::Newton,
                settings: Settings {
                    ftol: 1e-10,
                    max_iter: 200,
                    max_seconds: 5.0,
                    ..Settings::default()
                },
                n_max: 2,
                tangent_predictor: false,
            };
            let run = sweep::run(&net, Material::from_lb(lb), &spec, None, &mut |_| {});
            let res = run.unwrap_or_else(|e| panic!("gap {gap} l_b {lb} eps {eps}: {e}"));
            for r in &res.rows {
                println!(
                    "gap {gap} l_b {lb} eps {eps}: gamma {} E {:.3e} |F| {:.2e} {}",
                    r.gamma, r.e_total, r.max_force, r.stop_reason
                );
                assert!(row_floats(r).iter().all(|v| v.is_finite()), "{r:?}");
            }
            assert!(finite(&res.end.x));
        }
    }
}

#[test]
fn straight_and_nearly_straight_angles_have_exact_gradients() {
    // theta from exactly 0 to 1e-2, in and out of plane: energy exact, gradient finite and
    // against central differences of the energy (theta^2 is smooth at 0: no digits lost).
    let (k, la, lb) = (1e-6, 1e-3, 2e-3);
    // Axis-aligned, so that the angle of the constructed pair is theta to full precision.
    let b1 = V3::new(1e-3, 0.0, 0.0);
    for (theta, out_of_plane) in [0.0, 1e-300, 1e-12, 1e-8, 1e-6, 1e-4, 1e-2]
        .into_iter()
        .flat_map(|t| [(t, false), (t, true)])
    {
        let (c, s) = (2e-3 * f64::cos(theta), 2e-3 * f64::sin(theta));
        let b2 = if out_of_plane {
            V3::new(c, 0.0, s)
        } else {
            V3::new(c, s, 0.0)
        };
        let (e, g1, g2) = bend(k, la, lb, &Bond::from(b1), &Bond::from(b2));
        let (h11, h12, h22) = bend_hessian(k, la, lb, &Bond::from(b1), &Bond::from(b2));
        assert!(e.is_finite() && finite(g1.as_slice()) && finite(g2.as_slice()));
        assert!(finite(h11.as_slice()) && finite(h12.as_slice()) && finite(h22.as_slice()));
        let want = k * theta * theta / (la + lb);
        assert!(
            (e - want).abs() <= 1e-12 * want + 1e-300,
            "theta {theta}: {e} vs {want}"
        );
        if theta < 1e-8 {
            // |g| = 2 k theta / ((la + lb) r): vanishes with theta.
            assert!(g1.norm() <= 2.0 * k * 1e-8 / ((la + lb) * b1.norm()) * 1.01);
            continue;
        }
        let h = 1e-3 * theta * b1.norm();
        for c in 0..3 {
            let mut d = V3::zeros();
            d[c] = h;
            let fd = (bend(k, la, lb, &Bond::from(b1 + d), &Bond::from(b2)).0
                - bend(k, la, lb, &Bond::from(b1 - d), &Bond::from(b2)).0)
                / (2.0 * h);
            assert!(
                (fd - g1[c]).abs() <= 1e-6 * g1.norm(),
                "theta {theta} component {c}: {} vs {fd}",
                g1[c]
            );
        }
    }
}

/// The sum of `v` exactly (Shewchuk's expansion, as in Python's `math.fsum`), rounded once.
fn exact_sum(v: &[f64]) -> f64 {
    let mut partials: Vec<f64> = Vec::new();
    for &x in v {
        let mut x = x;
        let mut i = 0;
        for j in 0..partials.len() {
            let mut y = partials[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            let lo = y - (hi - x);
            if lo != 0.0 {
                partials[i] = lo;
                i += 1;
            }
            x = hi;
        }
        partials.truncate(i);
        partials.push(x);
    }
    // The partials are non-overlapping and increasing: their float sum from the top is within
    // one rounding of the exact value, which is all a 1e-13 check needs.
    partials.iter().rev().fold(0.0, |s, p| s + p)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, failure_persistence: None, .. ProptestConfig::default() })]

    /// 10^5 positive terms spread over `decades` orders of magnitude (energies are sums of
    /// non-negative terms of very different sizes): the compensated sum is within 1e-13 of the
    /// exact sum, relative.
    #[test]
    fn sums_of_1e5_terms_are_accurate_to_1e13(seed in 0u64..1_000_000, decades in 1.0f64..30.0) {
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let v: Vec<f64> = (0..100_000)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                10f64.powf(-decades * u)
            })
            .collect();
        let exact = exact_sum(&v);
        let ours = wrinkling::numerics::sum(&v);
        let naive: f64 = v.iter().sum();
        prop_assert!((ours - exact).abs() <= 1e-13 * exact, "ours {ours} exact {exact} naive {naive}");
    }
}

#[test]
fn model_energy_of_1e5_terms_is_the_exact_sum_of_its_terms() {
    // A triangular lattice with ~1.2e5 bonds under shear and a smooth out-of-plane field,
    // kappa = 0 so that bond_energies are exactly the stretching terms.
    let net = wrinkling::network::triangular::generate(200, 1.0, 1.0).unwrap();
    let mut model = Model::new(&net, Material::from_lb(1e-300), Dims::Spatial);
    assert_eq!(model.material.kappa, 0.0);
    model.gamma = 0.05;
    let x: Vec<f64> = (0..model.dim())
        .map(|k| 1e-3 * ((k as f64) * 0.37).sin() * if k % 3 == 2 { 10.0 } else { 1.0 })
        .collect();
    let terms = model.bond_energies(&x);
    assert!(terms.len() >= 100_000, "{} terms", terms.len());
    let exact = exact_sum(&terms);
    let e = model.energies(&x);
    assert_eq!(e.bend, 0.0);
    let naive: f64 = terms.iter().sum();
    println!(
        "{} terms: energy rel. error {:.2e}, naive sum {:.2e}",
        terms.len(),
        (e.stretch - exact).abs() / exact,
        (naive - exact).abs() / exact
    );
    assert!((e.stretch - exact).abs() <= 1e-13 * exact);
    assert!((model.energy(&x) - exact).abs() <= 1e-13 * exact);
}

/// `E = sum |x_i| + x_i^2 / 2` with the one-sided gradient `sign+(x_i) + x_i` (`sign+(0) = 1`):
/// bounded below, minimal at 0, but `max |g| >= 1` everywhere (a kink, like a folded angle),
/// so no solver can converge and every one must notice that it stopped making progress.
struct Kink {
    hessian: wrinkling::sparse::SymCsc,
}

impl Kink {
    fn new(n: usize) -> Self {
        Kink {
            hessian: wrinkling::sparse::SymCsc {
                n,
                col_ptr: (0..=n).collect(),
                row_idx: (0..n).collect(),
                values: vec![1.0; n],
            },
        }
    }
}

impl wrinkling::solve::Problem for Kink {
    fn dim(&self) -> usize {
        self.hessian.n
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        wrinkling::numerics::sum(&x.iter().map(|v| v.abs() + 0.5 * v * v).collect::<Vec<_>>())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        for (gi, xi) in g.iter_mut().zip(x) {
            *gi = if *xi >= 0.0 { 1.0 } else { -1.0 } + xi;
        }
        self.energy(x)
    }
    fn hessian(&mut self, _x: &[f64]) -> Option<&wrinkling::sparse::SymCsc> {
        Some(&self.hessian)
    }
}

/// Minimises [`Kink`] with `solver`: the report must say `converged = false` with a stagnation
/// or line-search reason, reached by the solver's own detection well before the budgets.
fn check_stagnation(solver: wrinkling::solve::SolverKind, max_seconds: f64) {
    use wrinkling::solve::{Settings, StopReason};
    let settings = Settings {
        ftol: 1e-8,
        max_iter: 100_000,
        max_seconds,
        ..Settings::default()
    };
    let mut p = Kink::new(10);
    let mut x: Vec<f64> = (0..10).map(|i| 0.5 + 0.1 * i as f64).collect();
    let r = solver.minimize(&mut p, &mut x, &settings);
    let e = wrinkling::solve::Problem::energy(&mut p, &x);
    println!(
        "{}: {:?} after {} iterations, {} evaluations, {:.3} s; E {e:.2e}, max force {:.2e}",
        solver.name(),
        r.stop_reason,
        r.iterations,
        r.evaluations,
        r.seconds,
        r.max_force
    );
    assert!(!r.converged, "{}: {r:?}", solver.name());
    assert!(r.max_force >= 1.0);
    assert!(
        matches!(
            r.stop_reason,
            StopReason::Stagnated | StopReason::LineSearchFailed
        ),
        "{}: {:?}",
        solver.name(),
        r.stop_reason
    );
    assert!(r.iterations < settings.max_iter && r.seconds < 0.5 * settings.max_seconds);
    assert!(
        e < 1.0,
        "{}: stopped at E {e}, far from the minimum",
        solver.name()
    );
}

#[test]
fn a_solver_that_cannot_make_progress_says_so() {
    use wrinkling::solve::SolverKind;
    for solver in [
        SolverKind::Newton,
        SolverKind::Cg,
        SolverKind::Lbfgs,
        SolverKind::Fire,
    ] {
        check_stagnation(solver, 20.0);
    }
}

/// A model whose energy is resolved only to `quantum` (gradient and Hessian exact), like an
/// energy near its round-off: near the minimum no step shows a decrease.
struct Coarse {
    model: Model,
    quantum: f64,
}

impl wrinkling::solve::Problem for Coarse {
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        (self.model.energy(x) / self.quantum).round() * self.quantum
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.model.gradient(x, g);
        self.energy(x)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&wrinkling::sparse::SymCsc> {
        Some(self.model.hessian(x))
    }
    fn gradient_floor(&mut self, x: &[f64]) -> f64 {
        wrinkling::protocol::relax::gradient_floor(&mut self.model, x, false)
    }
}

/// On an energy resolved only to `1e-6 E`, every solver reaches the minimum on the exact
/// gradient: the line searches judge steps whose energy did not change by the force.
#[test]
fn solvers_on_an_unresolvable_energy_converge() {
    use wrinkling::solve::{Settings, SolverKind};
    let net = wrinkling::network::triangular::generate(6, 1.0, 1.0).unwrap();
    let settings = Settings {
        ftol: 1e-13,
        max_seconds: 10.0,
        ..Settings::default()
    };
    for solver in [
        SolverKind::Cg,
        SolverKind::Lbfgs,
        SolverKind::Fire,
        SolverKind::Newton,
        SolverKind::NewtonLdlt,
    ] {
        let mut model = Model::new(&net, Material::from_lb(1e-2), Dims::Planar);
        model.gamma = 0.05;
        // The affine state of a lattice is an equilibrium: start away from it.
        let mut x: Vec<f64> = (0..model.dim())
            .map(|k| 1e-2 * ((k as f64) * 1.3).sin())
            .collect();
        let quantum = 1e-6 * model.energy(&x);
        let mut p = Coarse { model, quantum };
        let r = solver.minimize(&mut p, &mut x, &settings);
        println!(
            "{}: {:?} after {} iterations, {:.2} s, max force {:.2e}",
            solver.name(),
            r.stop_reason,
            r.iterations,
            r.seconds,
            r.max_force
        );
        assert!(
            r.converged,
            "{}: {:?} after {} iterations",
            solver.name(),
            r.stop_reason,
            r.iterations
        );
        let mut g = vec![0.0; x.len()];
        p.model.gradient(&x, &mut g);
        assert!(wrinkling::numerics::max_abs(&g) <= r.effective_tol);
    }
}
