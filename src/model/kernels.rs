//! The two energy terms of MODEL.md as small kernels of bond vectors, apart from the loops over
//! bonds and triplets: value, gradient and Hessian with respect to the bond vectors.
//!
//! Stretching `(mu/2)(|b| - l)^2 / l` plus a compression barrier below `|b| = l/4` (see
//! [`barrier`]); bending `kappa theta^2 / (l_a + l_b)` with
//! `theta = atan2(|b_a x b_b|, b_a . b_b)`. Both are written so that they stay accurate where
//! naive formulas lose digits: the extension `|b| - l` is formed from the strain of the bond
//! (no cancellation of two nearly equal lengths), and `theta^2` near straight uses the smooth
//! factors `theta / sin(theta)` and `(1 - theta cot theta) / sin^2 theta` instead of
//! `1 / sin(theta)`.

use nalgebra::{Matrix3, Vector3};

pub type V3 = Vector3<f64>;
pub type M3 = Matrix3<f64>;

/// The deformed bond vector and its extension `|b| - l`.
///
/// `b0` is the exact reference vector (planar, `|b0| = l`), `gamma` the affine shear, `d` the
/// difference of the nonaffine displacements of the two end nodes. Then
/// `b = A(gamma) b0 + d` and `|b|^2 - l^2 = 2 gamma b0x b0y + gamma^2 b0y^2 + 2 (A b0).d + d.d`
/// exactly, which gives the extension without cancellation.
#[inline]
pub fn deformed_bond(b0: [f64; 2], l: f64, gamma: f64, d: V3) -> (V3, f64) {
    let ab0 = V3::new(b0[0] + gamma * b0[1], b0[1], 0.0);
    let b = ab0 + d;
    let q = gamma * b0[1] * (2.0 * b0[0] + gamma * b0[1]) + 2.0 * ab0.dot(&d) + d.dot(&d);
    let ext = q / (b.norm() + l);
    (b, ext)
}

/// A bond shorter than this fraction of its rest length meets the compression barrier.
pub const BARRIER_RATIO: f64 = 0.25;

/// Compression barrier of a bond at `r = |b| / l < BARRIER_RATIO = r0`:
/// `s u^3` with `u = r0/r - 1` and `s = mu l/2 + kappa/l`, zero above `r0` (and with its first
/// two derivatives continuous there). Returns the energy and its first two derivatives with
/// respect to `|b|`.
///
/// Why (not in MODEL.md): the harmonic law costs only `mu l/2` to shrink a bond to zero length,
/// while a bond of zero length has no direction, so its end nodes become free hinges. For a short
/// segment that is far cheaper than the bending `kappa theta^2/l` it relieves (`l = 1.4e-6`,
/// `l_b = 2.5e-3`: cheaper above `theta ~ 4e-4`), and minimisers found such states below the
/// real minima. The barrier's scale holds both channels: pushing a bond to `r0/11` costs
/// `1000 s`, more than any bend at its ends can pay (`< 2 pi^2 kappa/l`). Converged minima of
/// the harmonic model had every `r >= 0.67` (335 cached sweep end states, seven collapsed ones
/// apart), so they do not feel it.
#[inline]
pub fn barrier(mu: f64, kappa: f64, l: f64, len: f64) -> (f64, f64, f64) {
    let r = len / l;
    if r >= BARRIER_RATIO {
        return (0.0, 0.0, 0.0);
    }
    let s = 0.5 * mu * l + kappa / l;
    let q = BARRIER_RATIO / r;
    let u = q - 1.0;
    // du/dr = -q/r, d2u/dr2 = 2q/r^2; chain rule with dr/d|b| = 1/l.
    let e = s * u * u * u;
    let d1 = -3.0 * s * u * u * q / r;
    let d2 = 6.0 * s * u * q * (q + u) / (r * r);
    (e, d1 / l, d2 / (l * l))
}

/// Stretching energy of one bond and its gradient with respect to `b`.
#[inline]
pub fn stretch(mu: f64, kappa: f64, l: f64, b: &V3, ext: f64) -> (f64, V3) {
    let r = b.norm();
    let (eb, db, _) = barrier(mu, kappa, l, r);
    let e = 0.5 * mu * ext * ext / l + eb;
    (e, b * ((mu * ext / l + db) / r))
}

/// Hessian of the stretching energy with respect to `b`: for an energy `E(|b|)`,
/// `E'' t t^T + (E'/|b|)(I - t t^T)` with `t = b/|b|`; the harmonic part is
/// `(mu/l) [t t^T + (ext/|b|)(I - t t^T)]`. Its transverse part is negative for a compressed
/// bond.
#[inline]
pub fn stretch_hessian(mu: f64, kappa: f64, l: f64, b: &V3, ext: f64) -> M3 {
    let r = b.norm();
    let t = b / r;
    let tt = t * t.transpose();
    let (_, db, d2b) = barrier(mu, kappa, l, r);
    tt * (mu / l + d2b) + (M3::identity() - tt) * ((mu * ext / l + db) / r)
}

/// Angle between two bond vectors, with the factors needed for smooth derivatives of theta^2.
struct Angle {
    theta: f64,
    c: f64,
    /// `theta / sin(theta)` (1 when straight).
    f: f64,
    t1: V3,
    t2: V3,
    r1: f64,
    r2: f64,
}

#[inline]
fn angle(b1: &V3, b2: &V3) -> Angle {
    let (r1, r2) = (b1.norm(), b2.norm());
    let (t1, t2) = (b1 / r1, b2 / r2);
    let s = t1.cross(&t2).norm();
    let c = t1.dot(&t2);
    let theta = s.atan2(c);
    let f = if s > 0.0 {
        theta / s
    } else if c > 0.0 {
        1.0
    } else {
        0.0 // exactly folded back: theta^2 has a kink, take the zero subgradient
    };
    Angle {
        theta,
        c,
        f,
        t1,
        t2,
        r1,
        r2,
    }
}

/// Bending energy `kappa theta^2 / (l_a + l_b)` of the node between bonds `b1` and `b2`, with its
/// gradients with respect to `b1` and `b2`.
#[inline]
pub fn bend(kappa: f64, la: f64, lb: f64, b1: &V3, b2: &V3) -> (f64, V3, V3) {
    let k = kappa / (la + lb);
    let a = angle(b1, b2);
    // d theta^2 / d b1 = (2 f / r1)(c t1 - t2), and symmetrically for b2.
    let g1 = (a.t1 * a.c - a.t2) * (2.0 * k * a.f / a.r1);
    let g2 = (a.t2 * a.c - a.t1) * (2.0 * k * a.f / a.r2);
    (k * a.theta * a.theta, g1, g2)
}

/// Hessian of the bending energy with respect to `(b1, b2)`: blocks `(H11, H12, H22)`, with
/// `H21 = H12^T`. Derived from `d theta / d b1 = -e1 / r1`, `e1 = (t2 - c t1)/sin theta`; the
/// singular parts combine into the bounded factors `f = theta/sin theta` and
/// `h = (1 - theta cot theta)/sin^2 theta`. Near a fold (theta -> pi) `f` diverges; it is capped
/// there (the energy has a kink, no Hessian describes it).
#[inline]
pub fn bend_hessian(kappa: f64, la: f64, lb: f64, b1: &V3, b2: &V3) -> (M3, M3, M3) {
    let k = kappa / (la + lb);
    let a = angle(b1, b2);
    let (c, t1, t2) = (a.c, a.t1, a.t2);
    let s2 = (1.0 - c * c).max(0.0);
    let (f, h) = if a.theta < 1e-4 {
        let th2 = a.theta * a.theta;
        (1.0 + th2 / 6.0, 1.0 / 3.0 + 2.0 * th2 / 15.0)
    } else {
        const S_MIN: f64 = 1e-8;
        let s = s2.sqrt().max(S_MIN);
        let f = a.theta / s;
        (f, (1.0 - c * f) / (s * s))
    };
    let i3 = M3::identity();
    let p1 = i3 - t1 * t1.transpose();
    let p2 = i3 - t2 * t2.transpose();
    // u1 = sin(theta) e1, u2 = sin(theta) e2.
    let u1 = t2 - t1 * c;
    let u2 = t1 - t2 * c;
    let h11 =
        (u1 * u1.transpose() * h + p1 * (c * f) + (u1 * t1.transpose() + t1 * u1.transpose()) * f)
            * (2.0 * k / (a.r1 * a.r1));
    let h22 =
        (u2 * u2.transpose() * h + p2 * (c * f) + (u2 * t2.transpose() + t2 * u2.transpose()) * f)
            * (2.0 * k / (a.r2 * a.r2));
    let h12 =
        (u1 * u2.transpose() * h - p2 * f + t1 * u2.transpose() * f) * (2.0 * k / (a.r1 * a.r2));
    (h11, h12, h22)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num_grad(fun: &dyn Fn(&[f64; 6]) -> f64, x: &[f64; 6], h: f64) -> [f64; 6] {
        let mut g = [0.0; 6];
        for i in 0..6 {
            let (mut p, mut m) = (*x, *x);
            p[i] += h;
            m[i] -= h;
            g[i] = (fun(&p) - fun(&m)) / (2.0 * h);
        }
        g
    }

    fn split(x: &[f64; 6]) -> (V3, V3) {
        (V3::new(x[0], x[1], x[2]), V3::new(x[3], x[4], x[5]))
    }

    #[test]
    fn bend_derivatives_match_finite_differences() {
        let cases = [
            [1.0, 0.1, 0.2, 0.7, -0.3, 0.4],
            [0.3, 0.0, 0.0, 0.3, 1e-7, 0.0], // nearly straight
            [1.0, 0.0, 0.0, -1.0, 0.3, 0.1], // strongly bent
            [0.01, 0.002, 0.0, 0.02, 0.0, 1e-3],
        ];
        for x in cases {
            let e = |y: &[f64; 6]| {
                let (b1, b2) = split(y);
                bend(2.0, 0.3, 0.5, &b1, &b2).0
            };
            let (b1, b2) = split(&x);
            let (_, g1, g2) = bend(2.0, 0.3, 0.5, &b1, &b2);
            let scale = b1.norm().min(b2.norm());
            let ng = num_grad(&e, &x, 1e-6 * scale);
            let g = [g1[0], g1[1], g1[2], g2[0], g2[1], g2[2]];
            let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..6 {
                assert!(
                    (g[i] - ng[i]).abs() <= 1e-6 * gmax.max(1e-12),
                    "{x:?} grad {i}: {} vs {}",
                    g[i],
                    ng[i]
                );
            }
            let (h11, h12, h22) = bend_hessian(2.0, 0.3, 0.5, &b1, &b2);
            for j in 0..6 {
                let gj = |y: &[f64; 6]| {
                    let (b1, b2) = split(y);
                    let (_, g1, g2) = bend(2.0, 0.3, 0.5, &b1, &b2);
                    if j < 3 {
                        g1[j]
                    } else {
                        g2[j - 3]
                    }
                };
                let nh = num_grad(&gj, &x, 1e-6 * scale);
                for i in 0..6 {
                    let an = match (i < 3, j < 3) {
                        (true, true) => h11[(i, j)],
                        (true, false) => h12[(i, j - 3)],
                        (false, true) => h12[(j, i - 3)],
                        (false, false) => h22[(i - 3, j - 3)],
                    };
                    let hmax = h11.amax().max(h22.amax());
                    assert!(
                        (an - nh[i]).abs() <= 1e-5 * hmax,
                        "{x:?} H[{i},{j}]: {an} vs {}",
                        nh[i]
                    );
                }
            }
        }
    }

    #[test]
    fn straight_bond_pair_has_no_energy_and_the_limit_hessian() {
        let b = V3::new(0.2, 0.1, 0.0);
        let (e, g1, g2) = bend(1.0, 0.5, 0.5, &b, &(b * 2.0));
        assert_eq!(e, 0.0);
        assert!(g1.norm() < 1e-14 && g2.norm() < 1e-14);
        // theta^2 ~ |t2 - t1|^2: H11 -> 2 P / r1^2 (k = 1).
        let (h11, h12, _) = bend_hessian(1.0, 0.5, 0.5, &b, &(b * 2.0));
        let t = b.normalize();
        let p = M3::identity() - t * t.transpose();
        assert!((h11 - p * (2.0 / b.norm_squared())).amax() < 1e-12);
        assert!((h12 + p * (2.0 / (2.0 * b.norm_squared()))).amax() < 1e-12);
    }

    #[test]
    fn extension_is_exact_for_pure_shear() {
        // A bond along the diagonal under shear gamma: |b|^2 = (b0x + gamma b0y)^2 + b0y^2.
        let b0 = [0.6, 0.8];
        let gamma = 1e-9;
        let (b, ext) = deformed_bond(b0, 1.0, gamma, V3::zeros());
        let exact = (2.0 * gamma * 0.48 + gamma * gamma * 0.64) / (b.norm() + 1.0);
        assert!((ext - exact).abs() <= 4.0 * f64::EPSILON * exact);
        assert!((ext - 0.48e-9).abs() < 1e-18);
    }

    #[test]
    fn stretch_hessian_matches_finite_differences() {
        let b0 = [0.3, 0.4];
        let l = 0.5;
        // Stretched, compressed, and compressed into the barrier (|b| / l = 0.19).
        let cases = [
            V3::new(0.01, -0.02, 0.03),
            V3::new(-0.1, 0.05, 0.0),
            V3::new(-0.25, -0.34, 0.01),
        ];
        let mut inside = 0;
        for d in cases {
            let g = |d: V3| {
                let (b, ext) = deformed_bond(b0, l, 0.05, d);
                stretch(1.0, 1e-4, l, &b, ext).1
            };
            let (b, ext) = deformed_bond(b0, l, 0.05, d);
            let h = stretch_hessian(1.0, 1e-4, l, &b, ext);
            inside += usize::from(b.norm() < BARRIER_RATIO * l);
            for j in 0..3 {
                let mut e = V3::zeros();
                e[j] = 1e-6;
                let col = (g(d + e) - g(d - e)) / 2e-6;
                for i in 0..3 {
                    assert!((col[i] - h[(i, j)]).abs() < 1e-7);
                }
            }
        }
        assert_eq!(inside, 1, "one case in the barrier");
    }

    #[test]
    fn barrier_is_smooth_at_its_threshold_and_matches_finite_differences() {
        let (mu, kappa, l) = (1.0, 6.25e-6, 1.4e-6);
        let at = |r: f64| barrier(mu, kappa, l, r * l);
        assert_eq!(at(BARRIER_RATIO), (0.0, 0.0, 0.0));
        // C2 at r0: with u = 1e-4, energy s u^3, slope 12 s u^2 / l, curvature 96 s u / l^2.
        let (e, d1, d2) = at(BARRIER_RATIO * (1.0 - 1e-4));
        let s = 0.5 * mu * l + kappa / l;
        assert!(e < 1.1e-12 * s && d1.abs() * l < 1.3e-7 * s && d2.abs() * l * l < 1e-2 * s);
        for r in [0.2, 0.1, 0.03, 0.003] {
            let (_, d1, d2) = at(r);
            let h = 1e-7 * r * l;
            let fd1 = (at(r + h / l).0 - at(r - h / l).0) / (2.0 * h);
            let fd2 = (at(r + h / l).1 - at(r - h / l).1) / (2.0 * h);
            assert!((fd1 - d1).abs() <= 1e-6 * d1.abs(), "r {r}: {fd1} vs {d1}");
            assert!((fd2 - d2).abs() <= 1e-6 * d2.abs(), "r {r}: {fd2} vs {d2}");
        }
    }

    #[test]
    fn collapsing_a_short_bond_costs_more_than_the_bending_it_could_relieve() {
        // The paper's shortest half-bond at l_b = 2.5e-3: the harmonic law alone charges only
        // l/2 for zero length, less than one bend of 0.01 rad at the bond.
        let (mu, kappa, l) = (1.0, 6.25e-6, 1.35e-6);
        let harmonic = 0.5 * mu * l;
        assert!(harmonic < kappa * 0.01f64.powi(2) / (2.0 * l));
        let b = V3::new(l / 11.0 * BARRIER_RATIO, 0.0, 0.0);
        let (e, g) = stretch(mu, kappa, l, &b, b.norm() - l);
        let most_bending = 2.0 * std::f64::consts::PI.powi(2) * kappa / l;
        assert!(e > most_bending, "{e} vs {most_bending}");
        // The force pushes the bond open.
        assert!(g[0] < 0.0);
    }
}
