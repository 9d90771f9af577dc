//! The energy model against finite differences, a slow reference path, symmetries and the
//! affine limit of the triangular lattice (docs/model.md, "Energy" and "Checks of the model").

use proptest::prelude::*;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::{triangular, Network};

/// A deterministic pseudo-random state of amplitude `amp` (splitmix64).
fn state(n: usize, amp: f64, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            amp * ((z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0)
        })
        .collect()
}

/// Energy straight from absolute positions, with the naive formulas: the slow reference path.
fn reference_energy(net: &Network, pos: &[[f64; 3]], m: Material) -> (f64, f64) {
    let vec = |i: usize, j: usize| {
        let mut d = [
            pos[j][0] - pos[i][0],
            pos[j][1] - pos[i][1],
            pos[j][2] - pos[i][2],
        ];
        d[0] -= net.lx * (d[0] / net.lx).round();
        d
    };
    let norm = |d: [f64; 3]| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let mut es = 0.0;
    for b in &net.bonds {
        let r = norm(vec(b.i, b.j));
        es += 0.5 * m.mu * (r - b.l0).powi(2) / b.l0;
    }
    let mut eb = 0.0;
    for t in &net.bends {
        let (ba, bb) = (&net.bonds[t.a], &net.bonds[t.b]);
        let (u, v) = (vec(ba.i, ba.j), vec(bb.i, bb.j));
        let cross = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
        let theta = norm(cross).atan2(dot);
        eb += m.kappa * theta * theta / (ba.l0 + bb.l0);
    }
    (es, eb)
}

fn small_net() -> Network {
    triangular::generate(6, 1.5, 1.5).unwrap()
}

fn check_gradient(model: &mut Model, x: &[f64]) {
    let n = x.len();
    let mut g = vec![0.0; n];
    model.gradient(x, &mut g);
    let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let h = 1e-7;
    let mut y = x.to_vec();
    for i in 0..n {
        y[i] = x[i] + h;
        let ep = model.energy(&y);
        y[i] = x[i] - h;
        let em = model.energy(&y);
        y[i] = x[i];
        let fd = (ep - em) / (2.0 * h);
        assert!(
            (fd - g[i]).abs() <= 1e-5 * gmax + 1e-12,
            "dof {i}: analytic {} vs fd {fd}",
            g[i]
        );
    }
}

fn check_hessian(model: &mut Model, x: &[f64], columns: &[usize]) {
    let n = x.len();
    let hess = model.hessian(x).clone();
    let hmax = hess.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let h = 1e-7;
    let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
    let mut y = x.to_vec();
    for &j in columns {
        y[j] = x[j] + h;
        model.gradient(&y, &mut gp);
        y[j] = x[j] - h;
        model.gradient(&y, &mut gm);
        y[j] = x[j];
        for i in 0..n {
            let fd = (gp[i] - gm[i]) / (2.0 * h);
            let an = hess.get(i, j);
            assert!(
                (fd - an).abs() <= 1e-5 * hmax,
                "H[{i},{j}]: analytic {an} vs fd {fd}"
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    #[test]
    fn gradient_and_hessian_match_finite_differences(
        seed in 0u64..1000, gamma in -0.1f64..0.1, lb in 1e-3f64..3e-2, spatial in any::<bool>(),
    ) {
        let net = small_net();
        let dims = if spatial { Dims::Spatial } else { Dims::Planar };
        let mut model = Model::new(&net, Material::from_lb(lb), dims);
        model.gamma = gamma;
        let x = state(model.dim(), 0.02, seed);
        check_gradient(&mut model, &x);
        let cols: Vec<usize> = (0..6).map(|k| (seed as usize * 7 + k * 31) % model.dim()).collect();
        check_hessian(&mut model, &x, &cols);
    }

    #[test]
    fn fast_path_equals_reference_path_and_is_shift_invariant(
        seed in 0u64..1000, gamma in -0.2f64..0.2, shift in 0.0f64..1.5,
    ) {
        let net = small_net();
        let mat = Material::from_lb(0.01);
        let mut model = Model::new(&net, mat, Dims::Spatial);
        model.gamma = gamma;
        let x = state(model.dim(), 0.01, seed);
        let e = model.energies(&x);
        let pos = model.positions(&net, &x);
        let (es, eb) = reference_energy(&net, &pos, mat);
        prop_assert!((es - e.stretch).abs() <= 1e-9 * e.stretch);
        prop_assert!((eb - e.bend).abs() <= 1e-9 * e.bend);
        // The same physical state shifted along x (periodic): the reference energy is unchanged.
        let shifted: Vec<[f64; 3]> = pos.iter().map(|p| [(p[0] + shift).rem_euclid(net.lx), p[1], p[2]]).collect();
        let (es2, eb2) = reference_energy(&net, &shifted, mat);
        prop_assert!((es2 - es).abs() <= 1e-9 * es && (eb2 - eb).abs() <= 1e-9 * eb);
    }
}

#[test]
fn mirror_z_leaves_energy_and_flips_z_forces() {
    let net = small_net();
    let mut model = Model::new(&net, Material::from_lb(0.01), Dims::Spatial);
    model.gamma = 0.07;
    let x = state(model.dim(), 0.02, 3);
    let mut xm = x.clone();
    for f in 0..model.free_nodes() {
        xm[3 * f + 2] = -xm[3 * f + 2];
    }
    let (mut g, mut gm) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    let e = model.gradient(&x, &mut g);
    let em = model.gradient(&xm, &mut gm);
    assert!((e - em).abs() <= 1e-15 * e);
    for f in 0..model.free_nodes() {
        for c in 0..3 {
            let s = if c == 2 { -1.0 } else { 1.0 };
            assert!((g[3 * f + c] - s * gm[3 * f + c]).abs() <= 1e-12 * (1.0 + g[3 * f + c].abs()));
        }
    }
}

#[test]
fn planar_state_is_spatial_equilibrium_in_z_and_hessian_decouples() {
    let net = small_net();
    let mut model = Model::new(&net, Material::from_lb(0.01), Dims::Spatial);
    model.gamma = 0.05;
    let planar = state(model.free_nodes() * 2, 0.01, 9);
    let x = Model::convert(&planar, Dims::Planar, Dims::Spatial);
    let mut g = vec![0.0; x.len()];
    model.gradient(&x, &mut g);
    let h = model.hessian(&x).clone();
    for f in 0..model.free_nodes() {
        assert_eq!(g[3 * f + 2], 0.0, "no z force on a planar state");
    }
    for c in 0..h.n {
        for k in h.col_ptr[c]..h.col_ptr[c + 1] {
            let r = h.row_idx[k];
            if (r % 3 == 2) != (c % 3 == 2) {
                assert_eq!(
                    h.values[k], 0.0,
                    "in-plane/out-of-plane coupling at ({r},{c})"
                );
            }
        }
    }
}

#[test]
fn triangular_lattice_under_small_shear_is_affine_with_modulus_g() {
    // G = sqrt(3) mu / (4 l_c); E / (L_x L_y) = G gamma^2 / 2 up to O(gamma^2) corrections.
    let net = triangular::generate(20, 1.5, 1.5).unwrap();
    let l_c = 1.5 / 20.0;
    let g_mod = 3f64.sqrt() / (4.0 * l_c);
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
    let gamma = 1e-4;
    model.gamma = gamma;
    let x = vec![0.0; model.dim()];
    let mut g = vec![0.0; x.len()];
    let e = model.gradient(&x, &mut g);
    let want = 0.5 * g_mod * gamma * gamma * net.lx * net.ly;
    assert!(
        ((e - want) / want).abs() < 1e-6,
        "E = {e}, G gamma^2 A / 2 = {want}"
    );
    // The affine state is an equilibrium: forces vanish to round-off.
    let fmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(fmax < 1e-14, "max force at the affine state {fmax}");
}

#[test]
fn evaluation_is_bitwise_identical_with_one_and_two_threads() {
    let net = triangular::generate(40, 1.5, 1.5).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut model = Model::new(&net, Material::from_lb(0.003), Dims::Spatial);
            model.gamma = 0.04;
            let x = state(model.dim(), 0.003, 5);
            let mut g = vec![0.0; x.len()];
            let e = model.gradient(&x, &mut g);
            let h = model.hessian(&x).values.clone();
            (
                e.to_bits(),
                g.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                h.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            )
        })
    };
    assert!(
        net.bonds.len() > 4 * 2048,
        "large enough to be split over threads"
    );
    assert_eq!(run(1), run(2));
}

/// `min_length_ratio` is 1 in the affine reference state and sees a folded bond; the barrier
/// charges for it; the collapse flag marks it below 1e-3.
#[test]
fn a_folded_bond_is_seen_charged_and_flagged() {
    let net = wrinkling::network::triangular::generate(10, 1.0, 1.0).unwrap();
    let mut model = Model::new(&net, Material::from_lb(1e-3), Dims::Spatial);
    let mut x = vec![0.0; model.dim()];
    assert!((model.min_length_ratio(&x) - 1.0).abs() < 1e-12);
    let free: std::collections::HashMap<usize, usize> = (0..model.free_nodes())
        .map(|f| (model.node_of(f), f))
        .collect();
    let bond = net
        .bonds
        .iter()
        .find(|b| free.contains_key(&b.i) && free.contains_key(&b.j))
        .unwrap();
    let (pi, pj) = (net.nodes[bond.i].pos, net.nodes[bond.j].pos);
    let fj = free[&bond.j];
    // Move j 90% of the way onto i: |b| = 0.1 l0.
    x[3 * fj] = -0.9 * (pj[0] - pi[0]);
    x[3 * fj + 1] = -0.9 * (pj[1] - pi[1]);
    let r = model.min_length_ratio(&x);
    assert!((r - 0.1).abs() < 1e-9, "ratio {r}");
    // Beyond the harmonic law, exactly the barrier s u^3 of that bond: u = 0.25/0.1 - 1,
    // s = mu l0/2 + kappa/l0.
    let harmonic: f64 = model
        .bond_vectors(&x)
        .iter()
        .zip(&net.bonds)
        .map(|(v, b)| {
            0.5 * ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - b.l0).powi(2) / b.l0
        })
        .sum();
    let barrier = (0.5 * bond.l0 + 1e-6 / bond.l0) * 1.5f64.powi(3);
    let extra = model.energies(&x).stretch - harmonic;
    assert!(
        (extra - barrier).abs() < 1e-9 * barrier,
        "{extra} vs {barrier}"
    );
    // Below 1e-3 of its rest length the bond counts as collapsed: a converged report is not.
    let converged = wrinkling::solve::Report {
        solver: "newton".into(),
        converged: true,
        stop_reason: wrinkling::solve::StopReason::Converged,
        iterations: 1,
        evaluations: 1,
        hessian_evaluations: 1,
        factorizations: 1,
        energy: 0.0,
        max_force: 0.0,
        ftol: 1e-8,
        gradient_floor: 0.0,
        effective_tol: 1e-8,
        seconds: 0.0,
    };
    let mut report = converged.clone();
    wrinkling::protocol::relax::flag_collapse(&model, &x, &mut report);
    assert_eq!(report, converged, "0.1 l0 is compressed, not collapsed");
    x[3 * fj] = -0.9995 * (pj[0] - pi[0]);
    x[3 * fj + 1] = -0.9995 * (pj[1] - pi[1]);
    wrinkling::protocol::relax::flag_collapse(&model, &x, &mut report);
    assert!(!report.converged);
    assert_eq!(report.stop_reason, wrinkling::solve::StopReason::Collapsed);
}
