//! Numerical stress (issue 7): extreme stiffness ratios, densities, strains and perturbations
//! never produce NaN or infinity; gradients stay accurate near straight filaments and on
//! segments far shorter than `1e-6 L`; folded angles (theta -> pi) stay finite.

use proptest::prelude::*;
use wrinkling::model::kernels::{bend, bend_hessian, V3};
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
        let (e, g1, g2) = bend(1e-6, 1e-3, 1e-3, &b1, &b2);
        let (h11, h12, h22) = bend_hessian(1e-6, 1e-3, 1e-3, &b1, &b2);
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
            let mut g = vec![0.0; x.len()];
            model.gradient(&x, &mut g);
            let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let h = 1e-4 * gap;
            let mut y = x.clone();
            for i in 0..x.len() {
                y[i] = x[i] + h;
                let ep = model.energy(&y);
                y[i] = x[i] - h;
                let em = model.energy(&y);
                y[i] = x[i];
                let fd = (ep - em) / (2.0 * h);
                assert!(
                    (fd - g[i]).abs() <= 1e-4 * gmax,
                    "gap {gap} {dims:?} dof {i}: {} vs {fd}",
                    g[i]
                );
            }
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
