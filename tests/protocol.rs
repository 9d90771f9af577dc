//! Sweeps, thresholds, preconditioning (docs/model.md "Shear protocol", "Observables",
//! "Checks of the model that need no fitting"). Small networks; every test prints its numbers.
//!
//! Contents:
//! - `triangular_thresholds_agree`: sine sweep wrinkles with n = 1; extrapolated vs Hessian
//!   threshold; Hessian vs converged plate threshold; eq. (1) for reference.
//! - `wrinkled_energy_never_exceeds_planar` (triangular) and `..._random_network` (proptests
//!   over seeds and l_b).
//! - `diagonal_of_the_wrinkles_follows_the_sign_of_shear`.
//! - `reverse_sweep_stays_wrinkled_below_random_onset` (random network; what "wrinkled" means
//!   there is in its doc).
//! - `preconditioning_reproduces_the_source_field`.
//! - `sweep_from_saved_state_continues_the_path`, `sweep_rejects_bad_input`.

use proptest::prelude::*;
use wrinkling::analysis::fits::OnsetWindow;
use wrinkling::analysis::wrinkle_fit;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::NetworkSpec;
use wrinkling::network::{random, triangular, Network};
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::precondition::{self, LatticeField};
use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
use wrinkling::protocol::threshold::{self, HessianSearch, WrinkleCriterion};
use wrinkling::scene::continuum::Continuum;
use wrinkling::solve::{Settings, SolverKind};
use wrinkling::theory;

fn spec(dims: Dims, path: Vec<f64>, perturb: Perturbation, when: PerturbWhen) -> SweepSpec {
    let step = path
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(path[0].abs(), f64::max);
    SweepSpec {
        dims,
        path,
        stepping: Stepping::fixed(step),
        perturb,
        perturb_when: when,
        seed: 1,
        solver: SolverKind::Newton,
        // An iteration budget (no time budget: that would make results machine-dependent), so
        // that a hard draw fails instead of running for the default 600 s per relaxation.
        settings: Settings {
            ftol: 1e-10,
            max_iter: 2000,
            ..Settings::default()
        },
        n_max: 4,
        tangent_predictor: false,
    }
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

#[test]
fn triangular_thresholds_agree() {
    let lb = 1e-3;
    let net = triangular::generate(20, 1.5, 1.5).unwrap();
    let mat = Material::from_lb(lb);
    let cet = theory::Predictions::of(&net, lb).unwrap();
    let (gc_eq1, gc_plate) = (cet.gamma_c_eq1, cet.gamma_c_plate);
    let t = std::time::Instant::now();
    let hess = threshold::hessian_threshold(&net, mat, &HessianSearch::around(gc_plate)).unwrap();
    let t_hess = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let eps = 1e-6;
    let path = linspace(0.0, 2.0 * gc_plate, 41);
    let window = OnsetWindow::relative_to_perturbation(eps, 10.0, 4).unwrap();
    let ex = threshold::extrapolated(
        &net,
        mat,
        &path,
        eps,
        window,
        SolverKind::Newton,
        &Settings {
            ftol: 1e-10,
            ..Settings::default()
        },
    )
    .unwrap();
    let t_sweep = t.elapsed().as_secs_f64();
    println!(
        "eta'=20 l_b=1e-3: gamma_c hessian {:.6e} (bracket {:?}, lambda {:.3e}/{:.3e}, {} evals, {:.1} s)",
        hess.gamma_c,
        hess.bracket,
        hess.lambda_below,
        hess.lambda_above,
        hess.points.len(),
        t_hess
    );
    println!(
        "  extrapolated {:.6e} +- {:.2e} (window {:?}), sweep {:.1} s; plate {:.6e}, eq1 {:.6e}",
        ex.fit.gamma_c, ex.fit.se_gamma_c, ex.fit.window, t_sweep, gc_plate, gc_eq1
    );
    for r in &ex.rows {
        println!(
            "  gamma {:.4e} A {:.3e} n {} r2 {:.4} r2+ {:.4} E {:.6e} iters {}",
            r.gamma, r.amplitude, r.mode_n, r.r2, r.r2_plus, r.e_total, r.iterations
        );
    }
    // Onset: the first rows of the fit window wrinkle with n = 1.
    let first = ex.rows.iter().find(|r| r.gamma >= ex.fit.window.0).unwrap();
    assert_eq!(first.mode_n, 1, "mode at onset");
    // The single trial mode sin(pi y/L_y) sin(2 pi (x-y)/L_x) explains ~82% of z at onset, not
    // all of it: the discrete buckling mode carries higher sin(m pi y/L_y) harmonics (the plate
    // Galerkin needs m >= 3 to converge, which is why eq. (1) is ~20% too high). It still runs
    // along x - y, not x + y.
    assert!(
        first.r2 > 10.0 * first.r2_plus,
        "onset: R2 {} along x-y vs {} along x+y",
        first.r2,
        first.r2_plus
    );
    // Measured: extrapolated / Hessian 1.0008, Hessian / plate 1.0125 (docs/solvers.md,
    // "Threshold search"); the bounds keep a margin of about 3 and 2.
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    println!(
        "extrapolated / hessian - 1 = {:.3e}, hessian / plate - 1 = {:.3e}",
        ex.fit.gamma_c / hess.gamma_c - 1.0,
        hess.gamma_c / gc_plate - 1.0
    );
    assert!(
        rel(ex.fit.gamma_c, hess.gamma_c) < 2.5e-3,
        "extrapolated {} vs hessian {}",
        ex.fit.gamma_c,
        hess.gamma_c
    );
    assert!(
        rel(hess.gamma_c, gc_plate) < 0.025,
        "hessian {} vs plate {}",
        hess.gamma_c,
        gc_plate
    );
    assert!(hess.gamma_c < gc_eq1, "below the eq. (1) upper bound");
}

/// A search that starts above the threshold halves its start until `H_zz` is positive definite
/// and finds the same threshold as one marching from below; without halvings it refuses.
#[test]
fn hessian_search_started_above_threshold_halves_its_start() {
    let lb = 1e-3;
    let net = triangular::generate(20, 1.5, 1.5).unwrap();
    let mat = Material::from_lb(lb);
    let gc_plate = theory::Predictions::of(&net, lb).unwrap().gamma_c_plate;
    let below = threshold::hessian_threshold(&net, mat, &HessianSearch::around(gc_plate)).unwrap();
    let mut search = HessianSearch::around(gc_plate);
    search.gamma_start = 3.0 * gc_plate;
    let above = threshold::hessian_threshold(&net, mat, &search).unwrap();
    assert!(
        above.bracket.0 < 1.5 * gc_plate && above.bracket.1 <= 3.0 * gc_plate,
        "bracket {:?}",
        above.bracket
    );
    let rel = (above.gamma_c - below.gamma_c).abs() / below.gamma_c;
    assert!(
        rel < 1e-4,
        "from above {} vs from below {}",
        above.gamma_c,
        below.gamma_c
    );
    search.start_halvings = 0;
    let err = threshold::hessian_threshold(&net, mat, &search).unwrap_err();
    assert!(err.to_string().contains("gamma_start"), "{err}");
}

/// Random `eta = 47` seed 2 (the paper's 1.5 x 1.5 cell, `l_b = 2.5e-3`) has an exact zero mode
/// out of plane at every strain below its threshold. The inertia of `H_zz` counted it negative
/// or not depending on the fill-reducing ordering, and the search bisected onto rounding (plate
/// / 22 with the nested dissection, plate / 4.9 with the automatic ordering). The threshold must
/// not depend on the ordering of any factorisation, and must lie in its bracket with a resolved
/// stable end.
#[test]
fn random_hessian_threshold_does_not_depend_on_the_ordering() {
    use wrinkling::solve::ldlt::Ordering;
    let lb = 2.5e-3;
    let spec = NetworkSpec::random(47.0, 1.5, 1.5, 2);
    let net = spec.build().unwrap();
    // The guess Fig. 2(a) uses.
    let plate = Continuum::of(&spec, lb).unwrap().gamma_c_plate;
    let mut found = Vec::new();
    for ordering in [Ordering::Auto, Ordering::NestedDissection] {
        let mut search = HessianSearch::around(plate);
        search.gamma_start = search.gamma_step;
        search.settings.newton.ordering = Some(ordering);
        let t = std::time::Instant::now();
        let h = threshold::hessian_threshold(&net, Material::from_lb(lb), &search).unwrap();
        println!(
            "{ordering:?}: gamma_c {:.6e} (bracket {:?}, lambda {:.3e} / {:.3e}), plate {plate:.4e}, {} points, {:.1} s",
            h.gamma_c,
            h.bracket,
            h.lambda_below,
            h.lambda_above,
            h.points.len(),
            t.elapsed().as_secs_f64()
        );
        assert!(
            h.bracket.0 <= h.gamma_c && h.gamma_c <= h.bracket.1,
            "gamma_c {} outside its bracket {:?}",
            h.gamma_c,
            h.bracket
        );
        assert!(h.lambda_below > -threshold::MARGINAL, "{}", h.lambda_below);
        found.push(h.gamma_c);
    }
    // Measured 1.8e-4: the lowest eigenvalue's rounding, 2e-16, over its slope.
    let rel = (found[0] - found[1]).abs() / found[0];
    assert!(rel < 1e-3, "{found:?}");
    // Where the fig. 2(b) onset sweeps of this network wrinkle, (0.76, 1.01] plate thresholds.
    assert!(
        (0.5 * plate..1.5 * plate).contains(&found[0]),
        "{} vs plate {plate}",
        found[0]
    );
}

/// Planar and wrinkled sweeps over the same path; `E_wr <= E_pl (1 + 1e-9)` at every strain.
fn check_energies(net: &Network, lb: f64, eps: f64, seed: u64, path: Vec<f64>) -> (usize, f64) {
    let mat = Material::from_lb(lb);
    let pl = sweep::run(
        net,
        mat,
        &spec(
            Dims::Planar,
            path.clone(),
            Perturbation::None,
            PerturbWhen::Once,
        ),
        None,
        &mut |_| {},
    )
    .unwrap();
    let mut s = spec(
        Dims::Spatial,
        path,
        Perturbation::Random { eps },
        PerturbWhen::EveryStep,
    );
    s.seed = seed;
    let wr = sweep::run(net, mat, &s, None, &mut |_| {}).unwrap();
    let mut wrinkled = 0;
    let mut min_ratio = f64::INFINITY;
    for (p, w) in pl.rows.iter().zip(&wr.rows) {
        assert_eq!(p.gamma, w.gamma);
        for r in [p, w] {
            assert!(
                r.converged,
                "l_b {lb} seed {seed} gamma {}: Newton stopped unconverged ({}, max force {:.2e})",
                r.gamma, r.stop_reason, r.max_force
            );
        }
        assert!(
            w.e_total <= p.e_total * (1.0 + 1e-9),
            "l_b {lb} seed {seed} gamma {}: E_wr {} > E_pl {}",
            p.gamma,
            w.e_total,
            p.e_total
        );
        if w.max_z > 1e-3 {
            wrinkled += 1;
        }
        if p.e_total > 0.0 {
            min_ratio = min_ratio.min(w.e_total / p.e_total);
        }
    }
    (wrinkled, min_ratio)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn wrinkled_energy_never_exceeds_planar(seed in 0u64..1000, lb in 1e-3f64..4e-3) {
        let net = triangular::generate(10, 1.0, 1.0).unwrap();
        let gc = theory::Predictions::of(&net, lb).unwrap().gamma_c_plate;
        let (wrinkled, ratio) = check_energies(&net, lb, 1e-6, seed, linspace(0.5 * gc, 4.0 * gc, 6));
        println!("triangular 10, l_b {lb:.3e}, seed {seed}: {wrinkled}/6 wrinkled, min E_wr/E_pl {ratio:.4}");
        prop_assert!(wrinkled > 0, "some strain above threshold wrinkles");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, failure_persistence: None, ..ProptestConfig::default() })]
    /// Two random networks in 1 x 1 cells, over perturbation seeds and l_b, with the kick of
    /// the figure presets (1e-7, below the shortest half-bonds): measured 1.2-1.8 s per case
    /// over 8 draws. With 1e-6 the kick folds short segments and one draw ran for 20 minutes;
    /// drawing the network as well (eta 24..32, any seed) ran for over 15 minutes on some draw.
    #[test]
    fn wrinkled_energy_never_exceeds_planar_random_network(
        which in 0usize..2, seed in 0u64..1000, lb in 3e-3f64..6e-3,
    ) {
        let (eta, net_seed) = [(24.0, 1), (30.0, 3)][which];
        let net = random::generate(eta, 1.0, 1.0, net_seed).unwrap();
        let (wrinkled, ratio) = check_energies(&net, lb, 1e-7, seed, linspace(0.01, 0.04, 4));
        println!("random eta {eta} seed {net_seed} in 1x1, l_b {lb:.3e}, perturbation seed {seed}: {wrinkled}/4 wrinkled, min E_wr/E_pl {ratio:.4}");
        prop_assert!(wrinkled > 0, "some strain above threshold wrinkles");
    }
}

/// Above threshold the wrinkles run along `x - y` for `gamma > 0` and along `x + y` for
/// `gamma < 0`: the winning diagonal's mode explains >= 90% of `sum z^2`, the other < 10%, at
/// every strain from 2 `gamma_c` (plate) on. Closer to onset the single trial mode explains
/// less (measured on eta' = 12: R2 0.81 at `gamma_c`, 0.89 at 1.5 `gamma_c`, 0.97 at 3): the
/// buckling mode carries higher `sin(m pi y / L_y)` harmonics.
/// The lattice is mirror-symmetric, so the `x + y` wrinkle at `-gamma` has the amplitude and
/// mode of the `x - y` wrinkle at `gamma`.
#[test]
fn diagonal_of_the_wrinkles_follows_the_sign_of_shear() {
    let lb = 2e-3;
    let net = triangular::generate(12, 1.0, 1.0).unwrap();
    let gc = theory::Predictions::of(&net, lb).unwrap().gamma_c_plate;
    let mut ends = Vec::new();
    for sign in [1.0, -1.0] {
        let path: Vec<f64> = linspace(0.5 * gc, 3.0 * gc, 6)
            .into_iter()
            .map(|g| sign * g)
            .collect();
        let res = sweep::run(
            &net,
            Material::from_lb(lb),
            &spec(
                Dims::Spatial,
                path,
                Perturbation::Random { eps: 1e-6 },
                PerturbWhen::EveryStep,
            ),
            None,
            &mut |_| {},
        )
        .unwrap();
        let mut checked = 0;
        for r in &res.rows {
            println!(
                "sign {sign}: gamma/gc {:.2} A(x-y) {:.3e} n {} R2(x-y) {:.4} R2(x+y) {:.4} max|z| {:.3e}",
                r.gamma / gc, r.amplitude, r.mode_n, r.r2, r.r2_plus, r.max_z
            );
            if r.gamma.abs() < 2.0 * (1.0 - 1e-12) * gc {
                continue;
            }
            let (win, lose) = if sign > 0.0 {
                (r.r2, r.r2_plus)
            } else {
                (r.r2_plus, r.r2)
            };
            assert!(
                r.max_z > 1e-3,
                "wrinkled at {}: max|z| {}",
                r.gamma,
                r.max_z
            );
            assert!(
                win >= 0.9,
                "gamma {}: winning diagonal explains {win}",
                r.gamma
            );
            assert!(
                lose < 0.1,
                "gamma {}: other diagonal explains {lose}",
                r.gamma
            );
            checked += 1;
        }
        assert!(checked >= 3, "{checked} strains from 2 gamma_c");
        let mut model = Model::new(&net, Material::from_lb(lb), Dims::Spatial);
        model.gamma = res.end.gamma;
        let (minus, plus) = sweep::wrinkle_fits(&net, &model, &res.end.x, 4).unwrap();
        ends.push(if sign > 0.0 { minus } else { plus });
    }
    let (a, b) = (ends[0].best(), ends[1].best());
    println!(
        "end: x-y at +gamma A {:.6e} n {} R2 {:.5}; x+y at -gamma A {:.6e} n {} R2 {:.5}",
        a.amplitude, a.n, a.r2, b.amplitude, b.n, b.r2
    );
    assert_eq!(a.n, b.n);
    assert!((a.amplitude / b.amplitude - 1.0).abs() < 1e-3);
}

/// Measured (eta 24, seed 1, l_b 3e-3): gamma_c (Hessian) 1.205e-3, gamma_c,r 5.0e-3. Coming
/// down from 1.5 gamma_c,r the state stays a coherent x - y wrinkle (n = 1, R2 0.72-0.77) down
/// to 0.75 gamma_c,r; below that it stays out of plane (max|z| 1.6e-3 .. 9e-3) but no longer as
/// one global mode (R2 0.26 at 0.63 gamma_c,r, 0.03 near gamma_c): the buckles localise. It
/// flattens only below the exact threshold (two orders down in max|z| at 0.5 gamma_c). So gamma_c,r overestimates the threshold (the
/// random perturbation needs time to grow past 10 eps), and the reverse sweep follows the
/// out-of-plane branch down to the Hessian threshold, not a coherent wrinkle.
/// (The earlier failure was the Hessian search refusing gamma = 0: H_zz's diagonal spans 12
/// decades here and the unscaled inertia test called it singular; see `jacobi_scaled`.)
#[test]
fn reverse_sweep_stays_wrinkled_below_random_onset() {
    // Random network eta = 24 in a 1 x 1 cell (about 1/2 the nodes of the 1.5 cell at eta 32).
    let lb = 3e-3;
    let net = random::generate(24.0, 1.0, 1.0, 1).unwrap();
    let mat = Material::from_lb(lb);
    let eps = 1e-6;
    let settings = Settings {
        ftol: 1e-10,
        ..Settings::default()
    };
    let t = std::time::Instant::now();
    let hess = threshold::hessian_threshold(&net, mat, &HessianSearch::around(0.01)).unwrap();
    let up_path = linspace(0.0025, 0.08, 32);
    let search = threshold::OnsetSearch {
        path: &up_path,
        eps,
        seed: 1,
        criterion: WrinkleCriterion::default(),
    };
    let onset = threshold::random_onset(&net, mat, &search, SolverKind::Newton, &settings).unwrap();
    let gcr = onset.gamma_cr.expect("wrinkles on the path");
    println!(
        "random eta 24 1x1 l_b 3e-3: gamma_c hessian {:.4e}, gamma_c,r {:.4e} (eps {eps}), {:.1} s",
        hess.gamma_c,
        gcr,
        t.elapsed().as_secs_f64()
    );
    // Continue up to 1.5 gamma_c,r, then down without perturbation.
    let top = sweep::run(
        &net,
        mat,
        &spec(
            Dims::Spatial,
            vec![1.5 * gcr],
            Perturbation::None,
            PerturbWhen::Once,
        ),
        Some(&onset.end),
        &mut |_| {},
    )
    .unwrap();
    let mut down: Vec<f64> = linspace(1.5 * gcr, 0.25 * gcr, 11);
    down.push(0.5 * hess.gamma_c);
    let rev = sweep::run(
        &net,
        mat,
        &spec(Dims::Spatial, down, Perturbation::None, PerturbWhen::Once),
        Some(&top.end),
        &mut |_| {},
    )
    .unwrap();
    for r in &rev.rows {
        println!(
            "  down gamma {:.4e} A {:.3e} n {} r2 {:.3} max|z| {:.3e}",
            r.gamma, r.amplitude, r.mode_n, r.r2, r.max_z
        );
    }
    let crit = WrinkleCriterion::default();
    let coherent: Vec<_> = rev
        .rows
        .iter()
        .filter(|r| r.gamma < gcr && r.gamma >= 0.7 * gcr)
        .collect();
    assert!(!coherent.is_empty());
    for r in coherent {
        assert!(
            crit.is_wrinkled(r, eps),
            "not a coherent wrinkle at {} < gamma_c,r {gcr}: A {} R2 {}",
            r.gamma,
            r.amplitude,
            r.r2
        );
    }
    let above: Vec<_> = rev
        .rows
        .iter()
        .filter(|r| r.gamma < gcr && r.gamma > 1.02 * hess.gamma_c)
        .collect();
    assert!(above.len() >= 5);
    for r in above {
        assert!(
            r.max_z > 100.0 * eps,
            "flat at {} above gamma_c {}: max|z| {}",
            r.gamma,
            hess.gamma_c,
            r.max_z
        );
    }
    // Below the exact threshold the planar state is stable: the wrinkle is gone and max|z|
    // drops by two orders (measured 1.6e-3 -> 1.6e-5); the rest sits in a nearly free
    // out-of-plane mode (Jacobi-scaled lambda_min ~2e-13 at gamma = 0) whose force is below ftol.
    let (prev, last) = (&rev.rows[rev.rows.len() - 2], rev.rows.last().unwrap());
    assert!(!crit.is_wrinkled(last, eps), "wrinkled at {}", last.gamma);
    assert!(
        last.max_z < 0.1 * prev.max_z,
        "below the exact threshold max|z| {} at {} vs {} at {}",
        last.max_z,
        last.gamma,
        prev.max_z,
        prev.gamma
    );
}

/// The field `w = (0.01 s, -0.02 s, 0.05 s) sin(pi y/L_y)`, `s = sin(2 pi (x - y)/L_x)`.
fn smooth_field(x: f64, y: f64, lx: f64, ly: f64) -> [f64; 3] {
    let e =
        (std::f64::consts::PI * y / ly).sin() * (2.0 * std::f64::consts::PI * (x - y) / lx).sin();
    [0.01 * e, -0.02 * e, 0.05 * e]
}

#[test]
fn preconditioning_reproduces_the_source_field() {
    let target = random::generate(24.0, 1.0, 1.0, 1).unwrap();
    let mat = Material::from_lb(3e-3);
    // 1. A smooth field on lattices of two spacings: the error at the random nodes is within
    //    the linear-interpolation bound and falls like l_c^2.
    let mut errs = Vec::new();
    for eta_p in [10u32, 20] {
        let src = triangular::generate(eta_p, 1.0, 1.0).unwrap();
        let m = Model::new(&src, mat, Dims::Spatial);
        let mut x = vec![0.0; m.dim()];
        for f in 0..m.free_nodes() {
            let p = src.nodes[m.node_of(f)].pos;
            x[3 * f..3 * f + 3].copy_from_slice(&smooth_field(p[0], p[1], src.lx, src.ly));
        }
        let st = precondition::transfer(&src, &x, 0.01, &target, mat).unwrap();
        assert_eq!(st.gamma, 0.01);
        let tm = Model::new(&target, mat, Dims::Spatial);
        let (sx, sy) = (src.lx / target.lx, src.ly / target.ly);
        let mut err = 0.0f64;
        for f in 0..tm.free_nodes() {
            let p = target.nodes[tm.node_of(f)].pos;
            let want = smooth_field(p[0] * sx, p[1] * sy, src.lx, src.ly);
            for (c, w) in want.iter().enumerate() {
                err = err.max((st.x[3 * f + c] - w).abs());
            }
        }
        // |f - I f| <= (1/2) |D^2 f| h^2 with h the edge length: |D^2 f| <= 0.05 (pi + 2 sqrt2 pi)^2.
        let l_c = 1.0 / eta_p as f64;
        let bound =
            0.5 * 0.05 * (std::f64::consts::PI * (1.0 + 2.0 * 2f64.sqrt())).powi(2) * l_c * l_c;
        println!("eta' {eta_p}: max interpolation error {err:.3e} (bound {bound:.3e})");
        assert!(
            err <= bound,
            "error {err} above the interpolation bound {bound}"
        );
        errs.push(err);
    }
    let order = (errs[0] / errs[1]).log2();
    println!("convergence order {order:.2}");
    assert!(order > 1.6, "second-order interpolation: order {order}");

    // 2. A real wrinkled state: the transferred z has the source's wrinkle (fit on the
    //    target's nodes, reference positions plus the interpolated displacement).
    let lb = 3e-3;
    let src = triangular::generate(12, 1.0, 1.0).unwrap();
    let gc = theory::Predictions::of(&src, lb).unwrap().gamma_c_plate;
    let gamma = 3.0 * gc;
    let res = sweep::run(
        &src,
        Material::from_lb(lb),
        &spec(
            Dims::Spatial,
            linspace(gc, gamma, 5),
            Perturbation::Sine { eps: 1e-4, n: 1 },
            PerturbWhen::EveryStep,
        ),
        None,
        &mut |_| {},
    )
    .unwrap();
    let s_row = res.rows.last().unwrap();
    // A target cell of the source's realised height, so that no rescaling shifts the phase.
    let target = random::generate(24.0, src.lx, src.ly, 1).unwrap();
    let st =
        precondition::transfer(&src, &res.end.x, gamma, &target, Material::from_lb(lb)).unwrap();
    let field = LatticeField::new(&src, &res.end.x).unwrap();
    assert_eq!(field.cell(), (src.lx, src.ly));
    let tm = Model::new(&target, Material::from_lb(lb), Dims::Spatial);
    let xy: Vec<[f64; 2]> = (0..tm.free_nodes())
        .map(|f| {
            let p = target.nodes[tm.node_of(f)].pos;
            [p[0] + gamma * p[1] + st.x[3 * f], p[1] + st.x[3 * f + 1]]
        })
        .collect();
    let z = tm.z(&st.x);
    let fit = wrinkle_fit::fit_wrinkles(
        &xy,
        &z,
        target.lx,
        target.ly,
        4,
        wrinkle_fit::Direction::Minus,
    )
    .unwrap();
    println!(
        "source A {:.4e} n {} R2 {:.4}; transferred A {:.4e} n {} R2 {:.4}",
        s_row.amplitude,
        s_row.mode_n,
        s_row.r2,
        fit.best().amplitude,
        fit.best().n,
        fit.best().r2
    );
    assert!(s_row.max_z > 1e-3, "source is wrinkled");
    assert_eq!(fit.best().n, s_row.mode_n);
    assert!((fit.best().amplitude / s_row.amplitude - 1.0).abs() < 0.05);
}

#[test]
fn sweep_from_saved_state_continues_the_path() {
    // Up in one sweep = up in two sweeps, the second from the first's end state (same bits).
    let lb = 2e-3;
    let net = triangular::generate(8, 1.0, 1.0).unwrap();
    let gc = theory::Predictions::of(&net, lb).unwrap().gamma_c_plate;
    let mat = Material::from_lb(lb);
    let path = linspace(0.5 * gc, 3.0 * gc, 6);
    let sp = |p: Vec<f64>| {
        spec(
            Dims::Spatial,
            p,
            Perturbation::Sine { eps: 1e-5, n: 1 },
            PerturbWhen::Once,
        )
    };
    let whole = sweep::run(&net, mat, &sp(path.clone()), None, &mut |_| {}).unwrap();
    let first = sweep::run(&net, mat, &sp(path[..3].to_vec()), None, &mut |_| {}).unwrap();
    let mut second_spec = sp(path[3..].to_vec());
    second_spec.perturb = Perturbation::None;
    let json = serde_json::to_string(&first.end).unwrap();
    let saved: wrinkling::protocol::relax::State = serde_json::from_str(&json).unwrap();
    let second = sweep::run(&net, mat, &second_spec, Some(&saved), &mut |_| {}).unwrap();
    for (a, b) in whole.rows[3..].iter().zip(&second.rows) {
        assert_eq!(a.gamma, b.gamma);
        assert_eq!(
            a.e_total.to_bits(),
            b.e_total.to_bits(),
            "gamma {}",
            a.gamma
        );
    }
    // A planar start state lifts to a spatial sweep; the reverse sweep ends where asked.
    let pl = sweep::run(
        &net,
        mat,
        &spec(
            Dims::Planar,
            vec![gc],
            Perturbation::None,
            PerturbWhen::Once,
        ),
        None,
        &mut |_| {},
    )
    .unwrap();
    let back = sweep::run(
        &net,
        mat,
        &sp(vec![0.5 * gc, 0.0]),
        Some(&pl.end),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(back.end.gamma, 0.0);
    assert_eq!(back.rows.len(), 2);
    assert!(
        back.rows[1].e_total.abs() < 1e-16,
        "unsheared energy {}",
        back.rows[1].e_total
    );
}

#[test]
fn adaptive_stepping_refines_near_onset() {
    let lb = 2e-3;
    let net = triangular::generate(8, 1.0, 1.0).unwrap();
    let gc = theory::Predictions::of(&net, lb).unwrap().gamma_c_plate;
    let mut s = spec(
        Dims::Spatial,
        vec![0.5 * gc, 3.0 * gc],
        Perturbation::Sine { eps: 1e-5, n: 1 },
        PerturbWhen::EveryStep,
    );
    s.stepping = Stepping {
        max_step: 2.5 * gc,
        min_step: 0.05 * gc,
        max_dz: 1e-3,
    };
    let r = sweep::run(&net, Material::from_lb(lb), &s, None, &mut |_| {}).unwrap();
    println!(
        "adaptive: steps {:?}, max|z| {:?}",
        r.rows.iter().map(|r| r.steps).collect::<Vec<_>>(),
        r.rows.iter().map(|r| r.max_z).collect::<Vec<_>>()
    );
    assert!(r.rows[1].max_z > 1e-3, "wrinkled at 3 gamma_c");
    assert!(r.rows[1].steps > 1, "the jump through onset was refined");
}

#[test]
fn sweep_rejects_bad_input() {
    let net = triangular::generate(6, 1.0, 1.0).unwrap();
    let mat = Material::from_lb(1e-2);
    let bad = [
        spec(
            Dims::Planar,
            vec![0.01],
            Perturbation::Random { eps: 1e-3 },
            PerturbWhen::Once,
        ),
        spec(
            Dims::Spatial,
            vec![f64::NAN],
            Perturbation::None,
            PerturbWhen::Once,
        ),
        SweepSpec {
            path: vec![],
            ..spec(
                Dims::Spatial,
                vec![0.01],
                Perturbation::None,
                PerturbWhen::Once,
            )
        },
        SweepSpec {
            stepping: Stepping {
                max_step: 0.01,
                min_step: 0.02,
                max_dz: 1.0,
            },
            ..spec(
                Dims::Spatial,
                vec![0.01],
                Perturbation::None,
                PerturbWhen::Once,
            )
        },
    ];
    for (k, s) in bad.iter().enumerate() {
        assert!(
            sweep::run(&net, mat, s, None, &mut |_| {}).is_err(),
            "case {k}"
        );
    }
    let wrong = wrinkling::protocol::relax::State {
        dims: Dims::Spatial,
        gamma: 0.0,
        material: mat,
        x: vec![0.0; 5],
    };
    let s = spec(
        Dims::Spatial,
        vec![0.01],
        Perturbation::None,
        PerturbWhen::Once,
    );
    assert!(sweep::run(&net, mat, &s, Some(&wrong), &mut |_| {}).is_err());
}

/// The tangent predictor changes the path to a minimum, not the minimum: on a planar random
/// network at small strain (one minimum per strain, smooth branch) sweeps with and without it
/// agree in energy and nonaffine state, and the predictor's sweep needs fewer Newton iterations
/// (iteration counts are deterministic).
#[test]
fn tangent_predictor_keeps_the_minima_and_saves_iterations() {
    let net = random::generate(24.0, 1.0, 1.0, 1).unwrap();
    let mat = Material::from_lb(2.5e-3);
    let path = linspace(0.002, 0.02, 10);
    let mut without = spec(
        Dims::Planar,
        path.clone(),
        Perturbation::None,
        PerturbWhen::Once,
    );
    // Two minima lie 5e-4 apart at 0.006 on this network, and which one the sweep without the
    // predictor reaches depends on the rounding of its factorisations: with METIS's ordering
    // (the default) it stops in the higher one, with the fine dissection both sweeps stay on
    // one branch, which is what this test compares.
    without.settings.newton.ordering = Some(wrinkling::solve::ldlt::Ordering::FineDissection);
    let with = SweepSpec {
        tangent_predictor: true,
        ..without.clone()
    };
    let a = sweep::run(&net, mat, &with, None, &mut |_| {}).unwrap();
    let b = sweep::run(&net, mat, &without, None, &mut |_| {}).unwrap();
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        assert!(ra.converged && rb.converged, "gamma {}", ra.gamma);
        let rel = (ra.e_total - rb.e_total).abs() / rb.e_total;
        assert!(
            rel < 1e-9,
            "gamma {}: E {} vs {}",
            ra.gamma,
            ra.e_total,
            rb.e_total
        );
    }
    let dx = a
        .end
        .x
        .iter()
        .zip(&b.end.x)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(dx < 1e-6, "end states differ by {dx}");
    let iterations = |r: &sweep::SweepResult| r.rows.iter().map(|r| r.iterations).sum::<usize>();
    let (ia, ib) = (iterations(&a), iterations(&b));
    println!("Newton iterations: {ia} with the predictor, {ib} without; end states {dx:.1e} apart");
    assert!(ia < ib, "{ia} with the predictor vs {ib} without");
}
