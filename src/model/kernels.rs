//! The two energy terms of docs/model.md as small kernels of bond vectors, apart from the loops over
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

/// A deformed bond: its vector `v`, length `len`, direction `dir = v / len` and extension
/// `ext = |b| - l`, computed once per evaluation and shared by its stretching term and the
/// bending terms of both its ends.
#[derive(Clone, Copy, Debug)]
pub struct Bond {
    pub v: V3,
    pub len: f64,
    pub dir: V3,
    pub ext: f64,
}

impl Bond {
    /// The bond of vector `v` and extension `ext`.
    #[inline]
    pub fn new(v: V3, ext: f64) -> Self {
        let len = v.norm();
        Bond {
            v,
            len,
            dir: v / len,
            ext,
        }
    }
}

/// A bond vector whose extension does not matter (bending only).
impl From<V3> for Bond {
    fn from(v: V3) -> Self {
        Bond::new(v, f64::NAN)
    }
}

/// The deformed bond of reference vector `b0` and rest length `l`.
///
/// `b0` is the exact reference vector (planar, `|b0| = l`), `gamma` the affine shear, `d` the
/// difference of the nonaffine displacements of the two end nodes. Then
/// `b = A(gamma) b0 + d` and `|b|^2 - l^2 = 2 gamma b0x b0y + gamma^2 b0y^2 + 2 (A b0).d + d.d`
/// exactly, which gives the extension without cancellation.
#[inline]
pub fn deformed_bond(b0: [f64; 2], l: f64, gamma: f64, d: V3) -> Bond {
    let ab0 = V3::new(b0[0] + gamma * b0[1], b0[1], 0.0);
    let v = ab0 + d;
    let q = gamma * b0[1] * (2.0 * b0[0] + gamma * b0[1]) + 2.0 * ab0.dot(&d) + d.dot(&d);
    let mut bond = Bond::new(v, 0.0);
    bond.ext = q / (bond.len + l);
    bond
}

/// A bond shorter than this fraction of its rest length meets the compression barrier.
pub const BARRIER_RATIO: f64 = 0.25;

/// Compression barrier of a bond at `r = |b| / l < BARRIER_RATIO = r0`:
/// `s u^3` with `u = r0/r - 1` and `s = mu l/2 + kappa/l`, zero above `r0` (and with its first
/// two derivatives continuous there). Returns the energy and its first two derivatives with
/// respect to `|b|`.
///
/// Why (not in docs/model.md): the harmonic law costs only `mu l/2` to shrink a bond to zero length,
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
pub fn stretch(mu: f64, kappa: f64, l: f64, b: &Bond) -> (f64, V3) {
    let (eb, db, _) = barrier(mu, kappa, l, b.len);
    let e = 0.5 * mu * b.ext * b.ext / l + eb;
    (e, b.v * ((mu * b.ext / l + db) / b.len))
}

/// Stretching energy of one bond alone.
#[inline]
pub fn stretch_energy(mu: f64, kappa: f64, l: f64, b: &Bond) -> f64 {
    0.5 * mu * b.ext * b.ext / l + barrier(mu, kappa, l, b.len).0
}

/// Hessian of the stretching energy with respect to `b`: for an energy `E(|b|)`,
/// `E'' t t^T + (E'/|b|)(I - t t^T)` with `t = b/|b|`; the harmonic part is
/// `(mu/l) [t t^T + (ext/|b|)(I - t t^T)]`. Its transverse part is negative for a compressed
/// bond.
#[inline]
pub fn stretch_hessian(mu: f64, kappa: f64, l: f64, b: &Bond) -> M3 {
    let tt = b.dir * b.dir.transpose();
    let (_, db, d2b) = barrier(mu, kappa, l, b.len);
    tt * (mu / l + d2b) + (M3::identity() - tt) * ((mu * b.ext / l + db) / b.len)
}

/// [`stretch_hessian`] with negative curvatures set to zero: `max(E'', 0) t t^T +
/// max(E'/|b|, 0) (I - t t^T)`. A compressed bond (`E' < 0`) keeps its axial stiffness and loses
/// the transverse softening that makes it buckle; the block is positive semidefinite.
#[inline]
pub fn stretch_hessian_projected(mu: f64, kappa: f64, l: f64, b: &Bond) -> M3 {
    let tt = b.dir * b.dir.transpose();
    let (_, db, d2b) = barrier(mu, kappa, l, b.len);
    tt * (mu / l + d2b).max(0.0) + (M3::identity() - tt) * ((mu * b.ext / l + db) / b.len).max(0.0)
}

/// Angle between two bonds, with the factors needed for smooth derivatives of theta^2.
struct Angle {
    theta: f64,
    c: f64,
    /// `t1 x t2`, and its length `sin(theta)`.
    cross: V3,
    s: f64,
}

#[inline]
fn angle(b1: &Bond, b2: &Bond) -> Angle {
    let cross = b1.dir.cross(&b2.dir);
    let s = cross.norm();
    let c = b1.dir.dot(&b2.dir);
    Angle {
        theta: libm::atan2(s, c),
        c,
        cross,
        s,
    }
}

impl Angle {
    /// `theta / sin(theta)` (1 when straight).
    #[inline]
    fn f(&self) -> f64 {
        if self.s > 0.0 {
            self.theta / self.s
        } else if self.c > 0.0 {
            1.0
        } else {
            0.0 // exactly folded back: theta^2 has a kink, take the zero subgradient
        }
    }
}

/// Below this bending angle the Hessian takes `theta / sin theta` and
/// `(1 - theta cot theta) / sin^2 theta` from their Taylor series to `theta^2`: the closed forms
/// cancel to rounding there, the series' next terms are below `1e-17` relative.
const SERIES_THETA: f64 = 1e-4;

/// Floor of `sin theta` in the Hessian near a fold (`theta -> pi`, where `theta^2` has a kink
/// and no Hessian describes it): caps `theta / sin theta` at `pi / S_MIN` instead of infinity.
const S_MIN: f64 = 1e-8;

/// Below this `|t1 x t2|` a triplet counts as straight: every plane through `t1` is a bending
/// plane, and the normal `cross / sin` would be rounding.
const STRAIGHT_SIN: f64 = 1e-150;

/// Bending energy `kappa theta^2 / (l_1 + l_2)` of the node between bonds `b1` and `b2` of rest
/// lengths `l1`, `l2`, with its gradients with respect to `b1` and `b2`. (`l_b`, elsewhere the
/// bending length `sqrt(kappa / mu)`, does not appear here: `kappa` is given.)
#[inline]
pub fn bend(kappa: f64, l1: f64, l2: f64, b1: &Bond, b2: &Bond) -> (f64, V3, V3) {
    let k = kappa / (l1 + l2);
    let a = angle(b1, b2);
    let f = a.f();
    // d theta^2 / d b1 = (2 f / r1)(c t1 - t2), and symmetrically for b2.
    let g1 = (b1.dir * a.c - b2.dir) * (2.0 * k * f / b1.len);
    let g2 = (b2.dir * a.c - b1.dir) * (2.0 * k * f / b2.len);
    (k * a.theta * a.theta, g1, g2)
}

/// Bending energy alone (as [`bend`]).
#[inline]
pub fn bend_energy(kappa: f64, l1: f64, l2: f64, b1: &Bond, b2: &Bond) -> f64 {
    let k = kappa / (l1 + l2);
    let theta = angle(b1, b2).theta;
    k * theta * theta
}

/// Hessian of the bending energy with respect to `(b1, b2)`: blocks `(H11, H12, H22)`, with
/// `H21 = H12^T`. Derived from `d theta / d b1 = -e1 / r1`, `e1 = (t2 - c t1)/sin theta`; the
/// singular parts combine into the bounded factors `f = theta/sin theta` and
/// `h = (1 - theta cot theta)/sin^2 theta`. Near a fold (theta -> pi) `f` diverges; it is capped
/// there (the energy has a kink, no Hessian describes it).
#[inline]
pub fn bend_hessian(kappa: f64, l1: f64, l2: f64, b1: &Bond, b2: &Bond) -> (M3, M3, M3) {
    let k = kappa / (l1 + l2);
    let a = angle(b1, b2);
    let (c, t1, t2) = (a.c, b1.dir, b2.dir);
    let s2 = (1.0 - c * c).max(0.0);
    let (f, h) = if a.theta < SERIES_THETA {
        let th2 = a.theta * a.theta;
        (1.0 + th2 / 6.0, 1.0 / 3.0 + 2.0 * th2 / 15.0)
    } else {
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
            * (2.0 * k / (b1.len * b1.len));
    let h22 =
        (u2 * u2.transpose() * h + p2 * (c * f) + (u2 * t2.transpose() + t2 * u2.transpose()) * f)
            * (2.0 * k / (b2.len * b2.len));
    let h12 = (u1 * u2.transpose() * h - p2 * f + t1 * u2.transpose() * f)
        * (2.0 * k / (b1.len * b2.len));
    (h11, h12, h22)
}

/// [`bend_hessian`] with its negative eigenvalues set to zero: the nearest positive
/// semidefinite matrix (in the Frobenius norm of the bond-vector space), blocks as there.
///
/// In the orthonormal frames `(t1, e1, n)` of `b1` and `(t2, e2, n)` of `b2`, with `n` the
/// normal of the bending plane and `e_i = n x t_i`, the Hessian splits into an in-plane 4x4
/// block and an out-of-plane 2x2 block (the energy is even in the out-of-plane components).
/// In-plane it is `2k (grad theta grad theta^T + theta hess theta)` with
/// `grad theta = (0, -1/r1, 0, 1/r2)` in `(t1, e1, t2, e2)`, and `hess theta` coupling each
/// radial direction to its own transverse one by `+1/r1^2` and `-1/r2^2`; out of plane it is
/// `2k (theta/sin theta) [[c/r1^2, -1/(r1 r2)], [-1/(r1 r2), c/r2^2]]`. Both blocks are
/// indefinite at every bend `theta > 0` (a radial direction has zero curvature but couples to
/// a transverse one), so every bent triplet is projected: the 4x4 block numerically, the 2x2
/// block in closed form.
#[inline]
pub fn bend_hessian_projected(kappa: f64, l1: f64, l2: f64, b1: &Bond, b2: &Bond) -> (M3, M3, M3) {
    bend_hessian_in_frames(kappa, l1, l2, b1, b2, true)
}

/// The bending Hessian assembled from its in-plane and out-of-plane blocks (see
/// [`bend_hessian_projected`]), each projected onto the positive semidefinite cone if
/// `project`. Unprojected it equals [`bend_hessian`] (tested).
fn bend_hessian_in_frames(
    kappa: f64,
    l1: f64,
    l2: f64,
    b1: &Bond,
    b2: &Bond,
    project: bool,
) -> (M3, M3, M3) {
    use nalgebra::{Matrix2, Matrix3x2, Matrix4};
    let k2 = 2.0 * kappa / (l1 + l2);
    let a = angle(b1, b2);
    let (t1, t2, r1, r2, c, th) = (b1.dir, b2.dir, b1.len, b2.len, a.c, a.theta);
    let (cross, sn) = (a.cross, a.s);
    // Straight: every plane through t1 is a bending plane.
    let n = if sn > STRAIGHT_SIN {
        cross / sn
    } else {
        perpendicular(&t1)
    };
    let (e1, e2) = (n.cross(&t1), n.cross(&t2));
    // theta / sin(theta), smooth when straight and capped near a fold as in `bend_hessian`.
    let f = if th < SERIES_THETA {
        1.0 + th * th / 6.0
    } else {
        th / sn.max(S_MIN)
    };
    let (q1, q2) = (1.0 / (r1 * r1), 1.0 / (r2 * r2));
    let q12 = 1.0 / (r1 * r2);
    #[rustfmt::skip]
    let inplane = Matrix4::new(
        0.0,     th * q1, 0.0,      0.0,
        th * q1, q1,      0.0,      -q12,
        0.0,     0.0,     0.0,      -th * q2,
        0.0,     -q12,    -th * q2, q2,
    ) * k2;
    let outplane = Matrix2::new(c * q1, -q12, -q12, c * q2) * (k2 * f);
    let (inplane, outplane) = if project {
        (psd_part4(inplane), psd_part2(outplane))
    } else {
        (inplane, outplane)
    };
    let f1 = Matrix3x2::from_columns(&[t1, e1]);
    let f2 = Matrix3x2::from_columns(&[t2, e2]);
    let nn = n * n.transpose();
    let h11 = f1 * inplane.fixed_view::<2, 2>(0, 0) * f1.transpose() + nn * outplane[(0, 0)];
    let h12 = f1 * inplane.fixed_view::<2, 2>(0, 2) * f2.transpose() + nn * outplane[(0, 1)];
    let h22 = f2 * inplane.fixed_view::<2, 2>(2, 2) * f2.transpose() + nn * outplane[(1, 1)];
    (h11, h12, h22)
}

/// A unit vector perpendicular to the unit vector `t`.
fn perpendicular(t: &V3) -> V3 {
    let axis = if t.x.abs() <= t.y.abs() && t.x.abs() <= t.z.abs() {
        V3::x()
    } else if t.y.abs() <= t.z.abs() {
        V3::y()
    } else {
        V3::z()
    };
    t.cross(&axis).normalize()
}

/// The positive semidefinite part `V max(Lambda, 0) V^T` of a symmetric 4x4 matrix.
fn psd_part4(m: nalgebra::Matrix4<f64>) -> nalgebra::Matrix4<f64> {
    let eig = nalgebra::SymmetricEigen::new(m);
    if eig.eigenvalues.iter().all(|&l| l >= 0.0) {
        return m;
    }
    let v = &eig.eigenvectors;
    v * nalgebra::Matrix4::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0))) * v.transpose()
}

/// The positive semidefinite part of the symmetric 2x2 matrix `m`, in closed form.
fn psd_part2(m: nalgebra::Matrix2<f64>) -> nalgebra::Matrix2<f64> {
    let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
    let mid = 0.5 * (a + c);
    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (mid + rad, mid - rad);
    if l2 >= 0.0 {
        return m;
    }
    if l1 <= 0.0 {
        return nalgebra::Matrix2::zeros();
    }
    // The eigenvector of l1 is (cos t, sin t) with tan 2t = 2b / (a - c).
    let t = 0.5 * libm::atan2(2.0 * b, a - c);
    let u = nalgebra::Vector2::new(libm::cos(t), libm::sin(t));
    u * u.transpose() * l1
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
                bend(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2)).0
            };
            let (b1, b2) = split(&x);
            let (_, g1, g2) = bend(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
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
            let (h11, h12, h22) = bend_hessian(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
            for j in 0..6 {
                let gj = |y: &[f64; 6]| {
                    let (b1, b2) = split(y);
                    let (_, g1, g2) = bend(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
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

    fn six(h11: &M3, h12: &M3, h22: &M3) -> nalgebra::Matrix6<f64> {
        let mut m = nalgebra::Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(h11);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(h12);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&h12.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(h22);
        m
    }

    /// Bond-vector pairs from straight to nearly folded, planar and not, short and long.
    fn bend_cases() -> Vec<(V3, V3)> {
        let mut cases = vec![
            (V3::new(0.3, 0.0, 0.0), V3::new(0.3, 1e-7, 0.0)),
            (V3::new(0.2, 0.1, 0.0), V3::new(0.4, 0.2, 0.0)),
            (V3::new(1.0, 0.1, 0.2), V3::new(0.7, -0.3, 0.4)),
            (V3::new(1.0, 0.0, 0.0), V3::new(-1.0, 0.3, 0.1)),
            (V3::new(1.0, 0.0, 0.0), V3::new(-1.0, 1e-5, 0.0)),
            (V3::new(1e-6, 2e-7, 0.0), V3::new(0.02, 0.0, 1e-3)),
        ];
        // Angles 1e-6 .. 3 rad in a tilted plane.
        for k in 0..12 {
            let th = 1e-6 * 4f64.powi(k);
            let th = th.min(3.0);
            let b1 = V3::new(0.3, 0.1, -0.2);
            let axis = V3::new(0.2, -0.5, 0.7).normalize();
            let rot =
                nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), th);
            cases.push((b1, rot * b1 * 1.7));
        }
        cases
    }

    /// Relative agreement two formulas of the bending Hessian can reach: 1e-9, worse near a
    /// fold and near straight, where the frames' axes and `theta / sin(theta)` amplify rounding
    /// by `1 / sin(theta)^2`.
    fn fold_tolerance(b1: &V3, b2: &V3) -> f64 {
        let s = b1.angle(b2).sin();
        1e-9 + 1e-15 / (s * s)
    }

    #[test]
    fn the_bending_hessian_in_frames_is_the_bending_hessian() {
        for (b1, b2) in bend_cases() {
            let (a11, a12, a22) = bend_hessian(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
            let (f11, f12, f22) =
                bend_hessian_in_frames(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2), false);
            let (a, f) = (six(&a11, &a12, &a22), six(&f11, &f12, &f22));
            assert!(
                (a - f).amax() <= fold_tolerance(&b1, &b2) * a.amax(),
                "{b1:?} {b2:?}: {:e} of {:e}",
                (a - f).amax(),
                a.amax()
            );
        }
    }

    #[test]
    fn the_projected_bending_hessian_is_the_psd_part_of_the_bending_hessian() {
        for (b1, b2) in bend_cases() {
            let (a11, a12, a22) = bend_hessian(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
            let eig = nalgebra::SymmetricEigen::new(six(&a11, &a12, &a22));
            let lam = eig.eigenvalues.map(|l| l.max(0.0));
            let v = &eig.eigenvectors;
            let want = v * nalgebra::Matrix6::from_diagonal(&lam) * v.transpose();
            let (p11, p12, p22) =
                bend_hessian_projected(2.0, 0.3, 0.5, &Bond::from(b1), &Bond::from(b2));
            let got = six(&p11, &p12, &p22);
            let scale = eig.eigenvalues.amax();
            assert!(
                (got - want).amax() <= fold_tolerance(&b1, &b2) * scale,
                "{b1:?} {b2:?}: {:e} of {scale:e}",
                (got - want).amax()
            );
            let lmin = nalgebra::SymmetricEigen::new(got).eigenvalues.min();
            assert!(lmin >= -1e-12 * scale, "{lmin:e}");
            // Bent triplets are indefinite, so the projection changed something.
            if b1.cross(&b2).norm() > 1e-3 * b1.norm() * b2.norm() {
                assert!(eig.eigenvalues.min() < 0.0);
            }
        }
    }

    #[test]
    fn the_projected_stretching_hessian_drops_only_negative_curvature() {
        let b0 = [0.3, 0.4];
        let l = 0.5;
        // Stretched; compressed (negative transverse curvature); compressed into the barrier
        // (whose push adds to the transverse softening and stiffens the axis).
        for (d, compressed, buckling) in [
            (V3::new(0.01, -0.02, 0.03), false, false),
            (V3::new(-0.1, -0.05, 0.0), true, true),
            (V3::new(-0.25, -0.34, 0.01), true, true),
        ] {
            let b = deformed_bond(b0, l, 0.05, d);
            let h = stretch_hessian(1.0, 1e-4, l, &b);
            let p = stretch_hessian_projected(1.0, 1e-4, l, &b);
            assert_eq!(compressed, b.ext < 0.0);
            let lh = nalgebra::SymmetricEigen::new(h).eigenvalues;
            let lp = nalgebra::SymmetricEigen::new(p).eigenvalues;
            assert_eq!(buckling, lh.min() < 0.0, "{lh:?}");
            if buckling {
                assert!(lp.min() >= -1e-12 * lp.amax(), "{lp:?}");
                // The axial stiffness is kept.
                let t = b.dir;
                assert!(((t.transpose() * p * t)[0] - (t.transpose() * h * t)[0]).abs() < 1e-12);
            } else {
                assert!((h - p).amax() <= 1e-12 * h.amax());
            }
        }
    }

    #[test]
    fn straight_bond_pair_has_no_energy_and_the_limit_hessian() {
        let b = V3::new(0.2, 0.1, 0.0);
        let (e, g1, g2) = bend(1.0, 0.5, 0.5, &Bond::from(b), &Bond::from(b * 2.0));
        assert_eq!(e, 0.0);
        assert!(g1.norm() < 1e-14 && g2.norm() < 1e-14);
        // theta^2 ~ |t2 - t1|^2: H11 -> 2 P / r1^2 (k = 1).
        let (h11, h12, _) = bend_hessian(1.0, 0.5, 0.5, &Bond::from(b), &Bond::from(b * 2.0));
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
        let Bond { v: b, ext, .. } = deformed_bond(b0, 1.0, gamma, V3::zeros());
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
            let g = |d: V3| stretch(1.0, 1e-4, l, &deformed_bond(b0, l, 0.05, d)).1;
            let b = deformed_bond(b0, l, 0.05, d);
            let h = stretch_hessian(1.0, 1e-4, l, &b);
            inside += usize::from(b.len < BARRIER_RATIO * l);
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
        let (e, g) = stretch(mu, kappa, l, &Bond::new(b, b.norm() - l));
        let most_bending = 2.0 * std::f64::consts::PI.powi(2) * kappa / l;
        assert!(e > most_bending, "{e} vs {most_bending}");
        // The force pushes the bond open.
        assert!(g[0] < 0.0);
    }
}
