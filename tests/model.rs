//! The energy model against finite differences, a slow reference path, symmetries and the
//! affine limit of the triangular lattice (docs/model.md, "Energy" and "Checks of the model").

mod common;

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
    common::fd::assert_gradient(model, x, 1e-7, (1e-5, 1e-12), "model");
}

fn check_hessian(model: &mut Model, x: &[f64], columns: &[usize]) {
    let hess = model.hessian(x).clone();
    common::fd::assert_hessian_columns(model, &hess, x, columns, 1e-7, 1e-5);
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
        unstable_start: None,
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

/// A small network of either kind: random (`1 x 1` cell, `eta = 2 density`; where the seed
/// cannot realise that density within 2%, the next seed that can) or triangular.
fn any_net(random: bool, density: u32, seed: u64) -> Network {
    if random {
        (0..20)
            .find_map(|k| {
                wrinkling::network::random::generate(
                    2.0 * density as f64,
                    1.0,
                    1.0,
                    seed + 1000 * k,
                )
                .ok()
            })
            .expect("a realisable seed among 20")
    } else {
        triangular::generate(density, 1.0, 1.0).unwrap()
    }
}

/// `net` moved rigidly by `(sx, sy)` in its plane (`x` wrapped): the same bonds.
fn shifted(net: &Network, sx: f64, sy: f64) -> Network {
    let mut s = net.clone();
    for n in &mut s.nodes {
        n.pos = [(n.pos[0] + sx).rem_euclid(net.lx), n.pos[1] + sy];
    }
    s
}

/// `net` mirrored by `x -> -x`: shear `gamma` of the mirror is shear `-gamma` of `net`.
fn mirrored(net: &Network) -> Network {
    let mut m = net.clone();
    for n in &mut m.nodes {
        n.pos[0] = (-n.pos[0]).rem_euclid(net.lx);
    }
    for b in &mut m.bonds {
        b.b0[0] = -b.b0[0];
    }
    m
}

/// `net` with every node free (no clamped edges), rotated by `phi` about `z`.
fn free_and_rotated(net: &Network, phi: f64) -> (Network, Network) {
    let mut free = net.clone();
    for n in &mut free.nodes {
        n.kind = wrinkling::network::NodeKind::Crosslink;
    }
    let (c, s) = (phi.cos(), phi.sin());
    let mut rot = free.clone();
    for n in &mut rot.nodes {
        n.pos = [c * n.pos[0] - s * n.pos[1], s * n.pos[0] + c * n.pos[1]];
    }
    for b in &mut rot.bonds {
        b.b0 = [c * b.b0[0] - s * b.b0[1], s * b.b0[0] + c * b.b0[1]];
    }
    (free, rot)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, .. ProptestConfig::default() })]

    #[test]
    fn energy_and_gradient_do_not_depend_on_where_the_network_sits(
        random in any::<bool>(), density in 6u32..14, seed in 1u64..50,
        gamma in -0.2f64..0.2, lb in 1e-3f64..3e-2, sx in -2.0f64..2.0, sy in -2.0f64..2.0,
    ) {
        let net = any_net(random, density, seed);
        let moved = shifted(&net, sx, sy);
        let (mut a, mut b) = (
            Model::new(&net, Material::from_lb(lb), Dims::Spatial),
            Model::new(&moved, Material::from_lb(lb), Dims::Spatial),
        );
        a.gamma = gamma;
        b.gamma = gamma;
        let x = state(a.dim(), 0.01, seed);
        let (mut ga, mut gb) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let (ea, eb) = (a.gradient(&x, &mut ga), b.gradient(&x, &mut gb));
        prop_assert_eq!(ea.to_bits(), eb.to_bits());
        prop_assert_eq!(ga, gb);
    }

    #[test]
    fn the_mirror_image_under_minus_gamma_has_the_same_energy(
        random in any::<bool>(), density in 6u32..14, seed in 1u64..50,
        gamma in -0.2f64..0.2, lb in 1e-3f64..3e-2,
    ) {
        let net = any_net(random, density, seed);
        let mirror = mirrored(&net);
        let (mut a, mut b) = (
            Model::new(&net, Material::from_lb(lb), Dims::Spatial),
            Model::new(&mirror, Material::from_lb(lb), Dims::Spatial),
        );
        a.gamma = gamma;
        b.gamma = -gamma;
        let x = state(a.dim(), 0.01, seed);
        let mut xm = x.clone();
        for f in 0..a.free_nodes() {
            xm[3 * f] = -xm[3 * f];
        }
        let (mut ga, mut gb) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let (ea, eb) = (a.gradient(&x, &mut ga), b.gradient(&xm, &mut gb));
        // Negation is exact, so the mirror's terms are the same numbers: bit for bit.
        prop_assert_eq!(ea.to_bits(), eb.to_bits());
        for f in 0..a.free_nodes() {
            prop_assert_eq!(ga[3 * f], -gb[3 * f]);
            prop_assert_eq!(ga[3 * f + 1], gb[3 * f + 1]);
            prop_assert_eq!(ga[3 * f + 2], gb[3 * f + 2]);
        }
    }

    #[test]
    fn a_free_network_rotated_about_z_has_the_same_energy_and_rotated_forces(
        random in any::<bool>(), density in 6u32..14, seed in 1u64..50,
        lb in 1e-3f64..3e-2, phi in 0.0f64..6.3,
    ) {
        let (free, rot) = free_and_rotated(&any_net(random, density, seed), phi);
        let (mut a, mut b) = (
            Model::new(&free, Material::from_lb(lb), Dims::Spatial),
            Model::new(&rot, Material::from_lb(lb), Dims::Spatial),
        );
        let x = state(a.dim(), 0.01, seed);
        let (c, s) = (phi.cos(), phi.sin());
        let mut xr = x.clone();
        for f in 0..a.free_nodes() {
            xr[3 * f] = c * x[3 * f] - s * x[3 * f + 1];
            xr[3 * f + 1] = s * x[3 * f] + c * x[3 * f + 1];
        }
        let (mut ga, mut gb) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        let (ea, eb) = (a.gradient(&x, &mut ga), b.gradient(&xr, &mut gb));
        println!("deviation rotE {:e}", (ea - eb).abs() / ea);
        prop_assert!((ea - eb).abs() <= ROTATION_ENERGY_TOL * ea, "E {ea} vs {eb}");
        let mut diff = vec![0.0; x.len()];
        for f in 0..a.free_nodes() {
            diff[3 * f] = c * ga[3 * f] - s * ga[3 * f + 1] - gb[3 * f];
            diff[3 * f + 1] = s * ga[3 * f] + c * ga[3 * f + 1] - gb[3 * f + 1];
            diff[3 * f + 2] = ga[3 * f + 2] - gb[3 * f + 2];
        }
        let scale = max_abs(&ga);
        println!("deviation rotF {:e}", max_abs(&diff) / scale);
        prop_assert!(max_abs(&diff) <= ROTATION_FORCE_TOL * scale, "{} of {scale}", max_abs(&diff));
    }

    #[test]
    fn the_affine_small_strain_energy_of_a_triangular_network_is_g_gamma_squared_area_over_two(
        eta_prime in 4u32..30, gamma in 1e-6f64..1e-4, sign in any::<bool>(), lb in 1e-4f64..3e-2,
    ) {
        let net = triangular::generate(eta_prime, 1.5, 1.5).unwrap();
        let gamma = if sign { gamma } else { -gamma };
        let g_mod = wrinkling::theory::affine_shear_modulus(&net).unwrap();
        let mut model = Model::new(&net, Material::from_lb(lb), Dims::Spatial);
        model.gamma = gamma;
        let x = vec![0.0; model.dim()];
        let mut g = vec![0.0; x.len()];
        let e = model.gradient(&x, &mut g);
        let want = 0.5 * g_mod * gamma * gamma * net.lx * net.ly;
        println!("deviation affE {:e} {gamma:e}", ((e - want) / want).abs());
        println!("deviation affF {:e}", max_abs(&g));
        prop_assert!(((e - want) / want).abs() < AFFINE_ENERGY_TOL, "E {e} vs {want}");
        // The affine state is an equilibrium: no force beyond round-off of the bond terms.
        prop_assert!(max_abs(&g) < AFFINE_FORCE_TOL, "max force {}", max_abs(&g));
    }

    #[test]
    fn a_planar_state_feels_no_force_out_of_plane(
        random in any::<bool>(), density in 6u32..14, seed in 1u64..50,
        gamma in -0.2f64..0.2, lb in 1e-3f64..3e-2,
    ) {
        let net = any_net(random, density, seed);
        let mut model = Model::new(&net, Material::from_lb(lb), Dims::Spatial);
        model.gamma = gamma;
        let planar = state(model.free_nodes() * 2, 0.01, seed);
        let x = Model::convert(&planar, Dims::Planar, Dims::Spatial);
        let mut g = vec![0.0; x.len()];
        model.gradient(&x, &mut g);
        for f in 0..model.free_nodes() {
            prop_assert_eq!(g[3 * f + 2], 0.0);
        }
    }

    #[test]
    fn the_plate_threshold_scales_as_the_bending_length_squared(
        random in any::<bool>(), density in 6u32..14, seed in 1u64..50,
        lb in 1e-4f64..3e-2, factor in 0.1f64..10.0,
    ) {
        let net = any_net(random, density, seed);
        let p1 = wrinkling::theory::Predictions::of(&net, lb).unwrap();
        let p2 = wrinkling::theory::Predictions::of(&net, factor * lb).unwrap();
        for (a, b) in [(p1.gamma_c_plate, p2.gamma_c_plate), (p1.gamma_c_eq1, p2.gamma_c_eq1)] {
            let ratio = b / (a * factor * factor);
            println!("deviation plate {:e}", (ratio - 1.0).abs());
            prop_assert!((ratio - 1.0).abs() < 1e-13, "ratio {ratio}");
        }
    }
}

/// Bounds of the proptests above from the error scale of each check (rotation: rounding of a
/// few thousand terms; affine energy: the relative O(gamma) correction with gamma <= 1e-4).
/// Each test prints its deviation (`-- --nocapture`); to be tightened to the largest one
/// measured over many cases, with a margin.
const ROTATION_ENERGY_TOL: f64 = 1e-12;
const ROTATION_FORCE_TOL: f64 = 1e-9;
const AFFINE_ENERGY_TOL: f64 = 1e-3;
const AFFINE_FORCE_TOL: f64 = 1e-12;

#[test]
fn a_triplet_whose_end_nodes_coincide_is_refused_with_a_clear_error() {
    // A crafted network.json: the second bond of a triplet folds back onto the first one's
    // start node. The bending angle of such a pair is undefined at rest (`theta = pi` from a
    // reference of zero length between its ends).
    let mut net = small_net();
    assert!(net.validate().is_ok());
    let t = net.bends[0].clone();
    let a = net.bonds[t.a].clone();
    net.bonds[t.b] = wrinkling::network::Bond {
        i: a.j,
        j: a.i,
        b0: [-a.b0[0], -a.b0[1]],
        l0: a.l0,
    };
    let err = net.validate().unwrap_err();
    assert!(
        err.contains("bending triplet 0 starts and ends at node"),
        "{err}"
    );
    assert!(!err.contains('\n'), "one line: {err}");
}
