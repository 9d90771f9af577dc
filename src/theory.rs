//! Continuum elasticity theory (CET) of a sheared, wrinkling plate: docs/model.md section
//! "Continuum elasticity theory (CET) predictions" and the paper's eqs. (1)-(4). At the crate
//! root: no layer's own, the protocol (the affine modulus), the analysis (the collapse) and the
//! figures all compare with it.
//!
//! Pure functions of the material and cell parameters, and [`Predictions`], the one place that
//! applies them to a realised network (units `L = mu = 1`). Besides the paper's closed forms, [`plate_threshold`] computes the *converged*
//! linear-stability threshold of the same continuum plate (Galerkin in `sin(m pi y/L_y)`), of
//! which eq. (1) is only an upper bound: a network's exact (Hessian) threshold should be
//! compared with the converged value.
//!
//! Units are the caller's: pass `mu`, `L`, lengths consistently (the crate uses `L = mu = 1`).

use std::f64::consts::PI;

use nalgebra::DMatrix;

use crate::error::{check_finite, check_positive};
use crate::network::{Network, NetworkKind};
use crate::Error;

/// Poisson ratio of both network types in CET (affine, central-force-like 2D solids).
pub const NU: f64 = 1.0 / 3.0;

/// Shear modulus of a triangular network with lattice constant `l_c`: `G = sqrt(3) mu/(4 l_c)`.
pub fn shear_modulus_triangular(mu: f64, l_c: f64) -> Result<f64, Error> {
    check_positive("mu", mu)?;
    check_positive("l_c", l_c)?;
    Ok(3f64.sqrt() * mu / (4.0 * l_c))
}

/// Affine shear modulus of a random (Mikado) network of rods of length `rod_length` at
/// density `eta = L/l_c`: `G = (pi/16)(mu/L)(eta + 2/eta - 3)`.
pub fn shear_modulus_random(mu: f64, rod_length: f64, eta: f64) -> Result<f64, Error> {
    check_positive("mu", mu)?;
    check_positive("rod_length", rod_length)?;
    check_positive("eta", eta)?;
    Ok(PI / 16.0 * mu / rod_length * (eta + 2.0 / eta - 3.0))
}

/// 2D Young modulus `Y = 8G/3` (isotropic, `nu = 1/3`: `Y = 2G(1+nu)`).
pub fn young_modulus(g: f64) -> f64 {
    8.0 * g / 3.0
}

/// Bending stiffness of the network as a plate, `B = 3 G kappa/mu` (so `B/3G = l_b^2`).
pub fn bending_stiffness(g: f64, kappa: f64, mu: f64) -> Result<f64, Error> {
    check_positive("G", g)?;
    check_positive("kappa", kappa)?;
    check_positive("mu", mu)?;
    Ok(3.0 * g * kappa / mu)
}

/// Lattice constant of a triangular network, `l_c = L_x/eta'`.
pub fn lattice_constant(l_x: f64, eta_prime: f64) -> Result<f64, Error> {
    check_positive("l_x", l_x)?;
    check_positive("eta_prime", eta_prime)?;
    Ok(l_x / eta_prime)
}

/// Random-network density `eta` with the same affine `G` as a triangular network of density
/// `eta'` in a cell of width `l_x` (rods of length `rod_length`): the larger root of
/// `eta + 2/eta - 3 = 4 sqrt(3) eta' L/(pi L_x)` (the smaller root is `< 1`, unphysical).
pub fn matched_random_density(eta_prime: f64, l_x: f64, rod_length: f64) -> Result<f64, Error> {
    let l_c = lattice_constant(l_x, eta_prime)?;
    check_positive("rod_length", rod_length)?;
    let g = shear_modulus_triangular(1.0, l_c)?;
    // (pi/16)(1/L)(eta + 2/eta - 3) = g  =>  eta^2 - (3 + r) eta + 2 = 0.
    let r = 16.0 * g * rod_length / PI;
    let s = 3.0 + r;
    Ok(0.5 * (s + (s * s - 8.0).sqrt()))
}

/// Triangular density `eta'` with the same affine `G` as a random network of density `eta`
/// (inverse of [`matched_random_density`]). `eta` must exceed 2 so that `G > 0`.
pub fn matched_triangular_density(eta: f64, l_x: f64, rod_length: f64) -> Result<f64, Error> {
    check_positive("l_x", l_x)?;
    if !(eta.is_finite() && eta > 2.0) {
        return Err(Error::invalid("eta", eta, "must be finite and > 2"));
    }
    let g = shear_modulus_random(1.0, rod_length, eta)?;
    // sqrt(3) eta'/(4 L_x) = g.
    Ok(4.0 * g * l_x / 3f64.sqrt())
}

/// Eq. (1) in units of `B/(G L_y^2)`: `4 pi^2 [2a^2 + 1 + a^{-2}/32]`, `a = L_y/L_x`.
pub fn eq1_reduced(a: f64) -> Result<f64, Error> {
    trial_mode_quotient(a, 1)
}

/// Eq. (1): `gamma_c = (4 pi^2 B/(G L_y^2)) [2a^2 + 1 + a^{-2}/32]`.
pub fn gamma_c_eq1(b: f64, g: f64, l_y: f64, a: f64) -> Result<f64, Error> {
    check_positive("B", b)?;
    check_positive("G", g)?;
    check_positive("l_y", l_y)?;
    Ok(eq1_reduced(a)? * b / (g * l_y * l_y))
}

/// Rayleigh quotient (threshold in units of `B/(G L_y^2)`) of the single trial mode
/// `w = sin(pi y/L_y) sin(2 pi n (x - y)/L_x)`: `4 pi^2 [2 n^2 a^2 + 1 + 1/(32 n^2 a^2)]`.
///
/// With `p = pi/L_y` and `k^2 = 2 (2 pi n/L_x)^2` (the wave vector of the 45-degree mode), the
/// cell averages are `<(lap w)^2> = (p^4 + 4 p^2 k^2 + k^4)/4` and `<w_x w_y> = -k^2/8`, so the
/// quotient is `(B/G)(k^2 + 4 p^2 + p^4/k^2)`; `n = 1` is eq. (1). It is an upper bound only:
/// the mode has `w_yy != 0` at the edges and is not the plate's eigenmode.
pub fn trial_mode_quotient(a: f64, n: u32) -> Result<f64, Error> {
    check_positive("a", a)?;
    if n == 0 {
        return Err(Error::invalid("n", n, "must be >= 1"));
    }
    let na2 = (n as f64 * a).powi(2);
    Ok(4.0 * PI * PI * (2.0 * na2 + 1.0 + 1.0 / (32.0 * na2)))
}

/// Converged linear-stability threshold of the continuum plate, in units of `B/(G L_y^2)`
/// (i.e. `gamma_c G L_y^2/B`), for aspect ratio `a = L_y/L_x`, `n` wavelengths across `L_x`,
/// and Galerkin modes `m = 1..=m_max`.
///
/// Plate: second-order energy `int [B/2 (lap w)^2 + sigma_xy w_x w_y]` with the simple-shear
/// pre-stress `sigma_xy = G gamma`, periodic in `x`, simply supported at `y = 0, L_y` (`w = 0`
/// is imposed by the basis; `w_yy = 0` is natural: boundary nodes clamp position, not rotation;
/// the Gaussian-curvature term integrates to zero for these edges). Trial field (real cos/sin
/// pairs, equivalent to a complex `c_m e^{ikx}`), `k = 2 pi n/L_x`, `phi_m = sin(m pi y/L_y)`:
/// `w = sum_m phi_m(y) [alpha_m cos kx + beta_m sin kx]`.
/// Averaging over `x` and integrating over `y` (with `int phi_m phi_m' = delta L_y/2`, and
/// `int phi_m phi'_m' dy = J_mm' = 2 m m'/(m^2 - m'^2)` if `m + m'` is odd, else 0):
/// `E/L_x = (B L_y/8) sum_m d_m^2 (alpha_m^2 + beta_m^2) + sigma k beta^T J alpha`,
/// `d_m = (m pi/L_y)^2 + k^2`. With `N = D^{-1/2} [[0, -J], [J, 0]] D^{-1/2}` (symmetric,
/// spectrum symmetric about 0, largest eigenvalue `nu_max`), positivity is lost at
/// `sigma_c = B L_y/(4 k nu_max)`. A single mode (`m_max = 1`) has no shear coupling (`J_11 = 0`)
/// and never buckles: the result is `+inf`. Eq. (1) is *not* a one-mode Galerkin result but the
/// Rayleigh quotient of [`trial_mode_quotient`]'s tilted mode, which lies in the closure of the
/// sine basis; the Galerkin value decreases monotonically in `m_max` (nested subspaces) to
/// `0.79263 x` eq. (1) at `a = 1` (error falling like `m_max^-5`; `m_max = 16` is within 1e-5).
/// Computed in reduced units (`L_y = 1`) as the largest singular value of the odd-even block
/// of `N` (see `coupling_block`), which equals `nu_max`.
pub fn plate_threshold(a: f64, n: u32, m_max: usize) -> Result<f64, Error> {
    check_positive("a", a)?;
    if n == 0 {
        return Err(Error::invalid("n", n, "must be >= 1"));
    }
    if m_max == 0 {
        return Err(Error::invalid("m_max", m_max, "must be >= 1"));
    }
    if m_max == 1 {
        return Ok(f64::INFINITY);
    }
    let k = 2.0 * PI * n as f64 * a;
    let nu_max = coupling_block(k, m_max).singular_values().max();
    if nu_max <= 0.0 {
        return Ok(f64::INFINITY);
    }
    Ok(1.0 / (4.0 * k * nu_max))
}

/// Odd-even block `X` of the scaled coupling `D^{-1/2} J D^{-1/2}` (reduced units `L_y = 1`,
/// `p = pi`): `J_mm'` vanishes unless `m + m'` is odd, so `[[0, -J], [J, 0]]` is, up to
/// permutation, built from `X` (rows odd `m`, columns even `m'`) and its eigenvalues are
/// `+-` the singular values of `X`, each twice. The largest singular value is `nu_max`.
fn coupling_block(k: f64, m_max: usize) -> DMatrix<f64> {
    let d = |m: usize| (m as f64 * PI).powi(2) + k * k;
    let odd: Vec<usize> = (1..=m_max).step_by(2).collect();
    let even: Vec<usize> = (2..=m_max).step_by(2).collect();
    DMatrix::from_fn(odd.len(), even.len(), |i, j| {
        let (m, mp) = (odd[i], even[j]);
        let (mf, mpf) = (m as f64, mp as f64);
        // D_m = d_m^2, so D^{-1/2} scales entry (m, m') by 1/(d_m d_m').
        2.0 * mf * mpf / (mf * mf - mpf * mpf) / (d(m) * d(mp))
    })
}

/// [`plate_threshold`] with `m_max` doubled from 8 until the relative change is below `rtol`
/// (at most `m_max = 1024`). Returns `(threshold, m_max used)`.
pub fn plate_threshold_converged(a: f64, n: u32, rtol: f64) -> Result<(f64, usize), Error> {
    check_positive("rtol", rtol)?;
    let mut m = 8;
    let mut prev = plate_threshold(a, n, m)?;
    while m < 1024 {
        m *= 2;
        let cur = plate_threshold(a, n, m)?;
        if ((prev - cur) / cur).abs() < rtol {
            return Ok((cur, m));
        }
        prev = cur;
    }
    Err(Error::invalid(
        "rtol",
        rtol,
        &format!("is not reached by the plate threshold at m_max = {m} (a = {a}, n = {n})"),
    ))
}

/// Converged plate threshold `gamma_c` in physical units (`n = 1`, relative tolerance 1e-9).
pub fn gamma_c_plate(b: f64, g: f64, l_x: f64, l_y: f64) -> Result<f64, Error> {
    check_positive("B", b)?;
    check_positive("G", g)?;
    check_positive("l_x", l_x)?;
    check_positive("l_y", l_y)?;
    let (reduced, _) = plate_threshold_converged(l_y / l_x, 1, 1e-9)?;
    Ok(reduced * b / (g * l_y * l_y))
}

/// Eq. (2): wavelength far above threshold, `lambda = (8 pi L_y)^{1/2} (B/Y)^{1/4} gamma^{-1/4}`.
pub fn wavelength_eq2(l_y: f64, b: f64, y: f64, gamma: f64) -> Result<f64, Error> {
    check_positive("l_y", l_y)?;
    check_positive("B", b)?;
    check_positive("Y", y)?;
    check_positive("gamma", gamma.abs())?;
    Ok((8.0 * PI * l_y).sqrt() * libm::pow(b / y, 0.25) * libm::pow(gamma.abs(), -0.25))
}

/// Allowed wavelengths of the periodic cell: `lambda_n = L_x/(n sqrt 2)` (45-degree wrinkles).
pub fn allowed_wavelength(l_x: f64, n: u32) -> Result<f64, Error> {
    check_positive("l_x", l_x)?;
    if n == 0 {
        return Err(Error::invalid("n", n, "must be >= 1"));
    }
    Ok(l_x / (n as f64 * 2f64.sqrt()))
}

/// The `n >= 1` whose `lambda_n` is closest to `lambda` **in log scale** (relative mismatch),
/// because eq. (2) is a power law: a factor in `lambda` is a factor `^4` in `gamma`, whatever
/// the scale. The continuous `n* = L_x/(sqrt 2 lambda)` rounds up iff `n* > sqrt(n(n+1))`.
pub fn closest_mode(l_x: f64, lambda: f64) -> Result<u32, Error> {
    check_positive("l_x", l_x)?;
    check_positive("lambda", lambda)?;
    let n_star = l_x / (2f64.sqrt() * lambda);
    if n_star <= 1.0 {
        return Ok(1);
    }
    let lo = n_star.floor();
    let n = if n_star > (lo * (lo + 1.0)).sqrt() {
        lo + 1.0
    } else {
        lo
    };
    if n > u32::MAX as f64 {
        return Err(Error::invalid("lambda", lambda, "gives n beyond u32"));
    }
    Ok(n as u32)
}

/// Eq. (3): amplitude far above threshold, `A = lambda (2 pi)^{-1} sqrt(2 (1 - nu) gamma)`.
pub fn amplitude_eq3(lambda: f64, nu: f64, gamma: f64) -> Result<f64, Error> {
    check_positive("lambda", lambda)?;
    check_finite("nu", nu)?;
    if nu >= 1.0 {
        return Err(Error::invalid("nu", nu, "must be < 1"));
    }
    check_finite("gamma", gamma)?;
    Ok(lambda / (2.0 * PI) * (2.0 * (1.0 - nu) * gamma.abs()).sqrt())
}

/// Eq. (4): the collapse scale `xi = (l_b/l_c)^2 sqrt(lambda/L_y)` (`gamma_max ~ xi`).
pub fn xi(l_b: f64, l_c: f64, lambda: f64, l_y: f64) -> Result<f64, Error> {
    check_positive("l_b", l_b)?;
    check_positive("l_c", l_c)?;
    check_positive("lambda", lambda)?;
    check_positive("l_y", l_y)?;
    Ok((l_b / l_c).powi(2) * (lambda / l_y).sqrt())
}

/// Affine shear modulus of a realised network (`L = mu = 1`): the random formula at its
/// measured `eta`, the triangular one at its measured lattice constant.
pub fn affine_shear_modulus(net: &Network) -> Result<f64, Error> {
    let st = net.stats();
    match net.kind {
        NetworkKind::Random => shear_modulus_random(1.0, 1.0, st.eta),
        NetworkKind::Triangular => shear_modulus_triangular(1.0, st.l_c),
    }
}

/// The continuum predictions for a realised network at bending length `l_b` (`L = mu = 1`,
/// `kappa = l_b^2`), with its realised cell and aspect ratio.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Predictions {
    /// Shear modulus `G`, Young's modulus `Y`, bending stiffness `B`.
    pub g: f64,
    pub y: f64,
    pub b: f64,
    /// Eq. (1) (an upper bound) and the converged plate threshold.
    pub gamma_c_eq1: f64,
    pub gamma_c_plate: f64,
}

impl Predictions {
    pub fn of(net: &Network, l_b: f64) -> Result<Self, Error> {
        check_positive("l_b", l_b)?;
        let g = affine_shear_modulus(net)?;
        let b = bending_stiffness(g, l_b * l_b, 1.0)?;
        Ok(Predictions {
            g,
            y: young_modulus(g),
            b,
            gamma_c_eq1: gamma_c_eq1(b, g, net.ly, net.aspect())?,
            gamma_c_plate: gamma_c_plate(b, g, net.lx, net.ly)?,
        })
    }
}

/// CET limit of `E_wr/E_pl` at large strain: `(1 + nu)/2` (wrinkling removes the compressive
/// principal stress; `2/3` for `nu = 1/3`).
pub fn energy_ratio_large_strain(nu: f64) -> f64 {
    (1.0 + nu) / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, rtol: f64) -> bool {
        (a - b).abs() <= rtol * b.abs().max(a.abs())
    }

    #[test]
    fn moduli_hand_values() {
        // l_c = 0.075 (eta' = 20, L_x = 1.5): G = 1.7320508/0.3 = 5.773502692.
        let g = shear_modulus_triangular(1.0, 0.075).unwrap();
        assert!(close(g, 5.773_502_691_896_258, 1e-14));
        // eta = 10: (pi/16)(10 + 0.2 - 3) = 7.2 pi/16 = 1.413716694.
        let gr = shear_modulus_random(1.0, 1.0, 10.0).unwrap();
        assert!(close(gr, 1.413_716_694_115_407, 1e-14));
        assert!(close(young_modulus(3.0), 8.0, 1e-15));
        assert!(close(young_modulus(g), 2.0 * g * (1.0 + NU), 1e-15));
        // B/3G = l_b^2 with kappa = l_b^2 mu.
        let b = bending_stiffness(g, 1e-6, 1.0).unwrap();
        assert!(close(b / (3.0 * g), 1e-6, 1e-14));
        // Paper: B/Y = 9 l_b^2/8.
        assert!(close(b / young_modulus(g), 9.0 / 8.0 * 1e-6, 1e-14));
        assert!(shear_modulus_random(1.0, 1.0, -1.0).is_err());
        assert!(shear_modulus_triangular(1.0, 0.0).is_err());
    }

    #[test]
    fn matched_densities_reproduce_model_md() {
        // docs/model.md: eta' = 20, 25, 30, 35 <-> eta = 32, 39, 47, 54 at L_x = 1.5.
        // Hand: r = 4 sqrt(3) eta'/(1.5 pi); eta = ((3+r) + sqrt((3+r)^2 - 8))/2.
        // eta' = 20: r = 29.40421, eta = 32.34237; 25: 39.70489; 30: 47.06382; 35: 54.42061.
        // So docs/model.md's 39 is 39.70 truncated (nearest integer 40); the other three round.
        let expected = [
            (20.0, 32.342_37),
            (25.0, 39.704_89),
            (30.0, 47.063_82),
            (35.0, 54.420_61),
        ];
        for (ep, eta_hand) in expected {
            let eta = matched_random_density(ep, 1.5, 1.0).unwrap();
            assert!((eta - eta_hand).abs() < 1e-5, "eta' = {ep}: eta = {eta}");
            let gt = shear_modulus_triangular(1.0, 1.5 / ep).unwrap();
            let gr = shear_modulus_random(1.0, 1.0, eta).unwrap();
            assert!(close(gt, gr, 1e-13));
            let back = matched_triangular_density(eta, 1.5, 1.0).unwrap();
            assert!(close(back, ep, 1e-13));
        }
        // eta = 47 pairs with eta' = 29.96 (docs/model.md: eta' = 30).
        let ep47 = matched_triangular_density(47.0, 1.5, 1.0).unwrap();
        assert!((ep47 - 29.96).abs() < 0.01, "{ep47}");
    }

    #[test]
    fn eq1_hand_value() {
        // a = 1: 4 pi^2 * (2 + 1 + 1/32) = 4 pi^2 * 3.03125 = 119.6685...
        let v = eq1_reduced(1.0).unwrap();
        assert!(close(v, 4.0 * PI * PI * 3.031_25, 1e-15));
        assert!((v - 119.668_5).abs() < 1e-3);
        // Physical: B = 3 G l_b^2, so gamma_c = 3 l_b^2 * v / L_y^2 independent of G.
        let g = 5.0;
        let lb = 1e-2;
        let b = bending_stiffness(g, lb * lb, 1.0).unwrap();
        let gc = gamma_c_eq1(b, g, 1.5, 1.0).unwrap();
        assert!(close(gc, 3.0 * lb * lb * v / 2.25, 1e-14));
        // a = 0.5: 4 pi^2 (0.5 + 1 + 4/32) = 4 pi^2 * 1.625.
        assert!(close(
            eq1_reduced(0.5).unwrap(),
            4.0 * PI * PI * 1.625,
            1e-15
        ));
    }

    /// Composite Simpson over `[0, l]` with `2 * half` intervals.
    fn simpson(f: impl Fn(f64) -> f64, l: f64, half: usize) -> f64 {
        let nint = 2 * half;
        let h = l / nint as f64;
        let mut s = f(0.0) + f(l);
        for i in 1..nint {
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
        }
        s * h / 3.0
    }

    /// `int int (lap w)^2/2` and `int int w_x w_y` over the cell for a field given by its
    /// derivatives `(w_x, w_y, lap w)` at `(x, y)`; uniform (exact for trigonometric
    /// polynomials) in the periodic `x`, Simpson in `y`.
    fn quadratic_forms(
        field: impl Fn(f64, f64) -> (f64, f64, f64),
        lx: f64,
        ly: f64,
    ) -> (f64, f64) {
        let nx = 64;
        let bend = simpson(
            |y| {
                (0..nx)
                    .map(|i| {
                        let (_, _, lap) = field(i as f64 * lx / nx as f64, y);
                        0.5 * lap * lap
                    })
                    .sum::<f64>()
                    * lx
                    / nx as f64
            },
            ly,
            2000,
        );
        let shear = simpson(
            |y| {
                (0..nx)
                    .map(|i| {
                        let (wx, wy, _) = field(i as f64 * lx / nx as f64, y);
                        wx * wy
                    })
                    .sum::<f64>()
                    * lx
                    / nx as f64
            },
            ly,
            2000,
        );
        (bend, shear)
    }

    #[test]
    fn eq1_is_rayleigh_quotient_of_tilted_trial_mode() {
        // Direct integration of the plate's quadratic form over
        // w = sin(pi y/L_y) sin(2 pi (x - y)/L_x): gamma_c = B * bend / (G * -shear).
        for (lx, ly) in [(1.5, 1.5), (2.0, 1.4), (1.0, 1.7)] {
            let (p, q) = (PI / ly, 2.0 * PI / lx);
            let field = |x: f64, y: f64| {
                let (s, c) = (p * y).sin_cos();
                let (ss, cc) = (q * (x - y)).sin_cos();
                let wx = q * s * cc;
                let wy = p * c * ss - q * s * cc;
                let lap = -(p * p + 2.0 * q * q) * s * ss - 2.0 * p * q * c * cc;
                (wx, wy, lap)
            };
            let (bend, shear) = quadratic_forms(field, lx, ly);
            assert!(shear < 0.0);
            let reduced = bend / (-shear) * ly * ly; // gamma_c G L_y^2 / B
            let a = ly / lx;
            assert!(
                close(reduced, eq1_reduced(a).unwrap(), 1e-10),
                "a = {a}: {reduced} vs {}",
                eq1_reduced(a).unwrap()
            );
        }
    }

    #[test]
    fn galerkin_matrices_match_direct_integration() {
        // For fixed coefficients (alpha_m, beta_m), the closed-form energy of plate_threshold's
        // derivation must equal the numerically integrated quadratic form.
        let (lx, ly, n) = (1.3, 1.5, 2u32);
        let (p, k) = (PI / ly, 2.0 * PI * n as f64 / lx);
        let alpha = [0.7, -0.3, 0.2, 0.05];
        let beta = [0.1, 0.4, -0.25, 0.15];
        let field = |x: f64, y: f64| {
            let (sk, ck) = (k * x).sin_cos();
            let (mut wx, mut wy, mut lap) = (0.0, 0.0, 0.0);
            for m in 0..4 {
                let mp = (m + 1) as f64 * p;
                let (s, c) = (mp * y).sin_cos();
                let g = alpha[m] * ck + beta[m] * sk;
                let gx = k * (-alpha[m] * sk + beta[m] * ck);
                wx += s * gx;
                wy += mp * c * g;
                lap += -(mp * mp + k * k) * s * g;
            }
            (wx, wy, lap)
        };
        let (bend, shear) = quadratic_forms(field, lx, ly);
        let mut bend_cf = 0.0;
        let mut shear_cf = 0.0;
        for m in 0..4 {
            let d = ((m + 1) as f64 * p).powi(2) + k * k;
            bend_cf += 0.5 * lx * ly / 4.0 * d * d * (alpha[m].powi(2) + beta[m].powi(2));
            for (mp, &alpha_mp) in alpha.iter().enumerate() {
                if (m + mp) % 2 == 1 {
                    let (a, b) = ((m + 1) as f64, (mp + 1) as f64);
                    let j = 2.0 * a * b / (a * a - b * b);
                    shear_cf += lx * k * beta[m] * j * alpha_mp;
                }
            }
        }
        assert!(close(bend, bend_cf, 1e-10), "{bend} vs {bend_cf}");
        assert!(close(shear, shear_cf, 1e-10), "{shear} vs {shear_cf}");
    }

    #[test]
    fn block_svd_equals_full_symmetric_eigenproblem() {
        // The 2M real symmetric matrix [[0, -J~], [J~, 0]] of the derivation, diagonalised
        // directly, has the same largest eigenvalue as the odd-even block's singular value.
        use nalgebra::SymmetricEigen;
        for (a, n, m_max) in [(1.0, 1, 2), (1.0, 1, 7), (0.8, 2, 12), (1.3, 1, 15)] {
            let k = 2.0 * PI * n as f64 * a;
            let d = |m: usize| (m as f64 * PI).powi(2) + k * k;
            let mut full = DMatrix::<f64>::zeros(2 * m_max, 2 * m_max);
            for i in 0..m_max {
                for j in 0..m_max {
                    if (i + j) % 2 == 1 {
                        let (m, mp) = ((i + 1) as f64, (j + 1) as f64);
                        let jt = 2.0 * m * mp / (m * m - mp * mp) / (d(i + 1) * d(j + 1));
                        full[(i, m_max + j)] = -jt;
                        full[(m_max + i, j)] = jt;
                    }
                }
            }
            let eig = SymmetricEigen::new(full).eigenvalues;
            let top = eig.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let bottom = eig.iter().cloned().fold(f64::INFINITY, f64::min);
            let via_block = 1.0 / (4.0 * k * top);
            let v = plate_threshold(a, n, m_max).unwrap();
            assert!(close(v, via_block, 1e-12), "{v} vs {via_block}");
            assert!(close(top, -bottom, 1e-12)); // spectrum symmetric: sign of gamma irrelevant
        }
    }

    #[test]
    fn plate_two_mode_hand_value_and_one_mode_infinite() {
        // m = 1 alone: no shear coupling, never buckles.
        assert_eq!(plate_threshold(1.0, 1, 1).unwrap(), f64::INFINITY);
        // m = 1, 2 at a = 1: k = 2 pi, d_1 = 5 pi^2, d_2 = 8 pi^2, J_12 = -4/3,
        // nu_max = (4/3)/(40 pi^4), threshold = 1/(4 k nu_max) = 3.75 pi^3.
        let v = plate_threshold(1.0, 1, 2).unwrap();
        assert!(close(v, 3.75 * PI.powi(3), 1e-13), "{v}");
        assert!(v < eq1_reduced(1.0).unwrap());
    }

    #[test]
    fn plate_threshold_converges_to_0793_of_eq1() {
        let (conv, m) = plate_threshold_converged(1.0, 1, 1e-9).unwrap();
        let ratio = conv / eq1_reduced(1.0).unwrap();
        println!(
            "a = 1: plate = {conv:.9} (m_max {m}), eq. (1) = {:.9}, ratio = {ratio:.9}",
            eq1_reduced(1.0).unwrap()
        );
        assert!((ratio - 0.793).abs() < 1e-3, "ratio {ratio} at m_max {m}");
        // Monotone decrease with m_max (nested Galerkin spaces), bounded below by the limit.
        let mut prev = f64::INFINITY;
        for mm in [2, 3, 4, 6, 8, 16, 32, 64, 128] {
            let v = plate_threshold(1.0, 1, mm).unwrap();
            println!(
                "m_max = {mm}: {v:.9} (ratio {:.6})",
                v / eq1_reduced(1.0).unwrap()
            );
            assert!(v <= prev * (1.0 + 1e-12) && v >= conv * (1.0 - 1e-9));
            prev = v;
        }
        // Always below the trial-mode upper bound, for other a too.
        for a in [0.5, 0.8, 1.2, 2.0] {
            let (v, _) = plate_threshold_converged(a, 1, 1e-9).unwrap();
            assert!(v < eq1_reduced(a).unwrap());
        }
    }

    #[test]
    fn gamma_c_plate_physical_units() {
        let g = 5.77;
        let b = bending_stiffness(g, 1e-6, 1.0).unwrap();
        let gc = gamma_c_plate(b, g, 1.5, 1.5).unwrap();
        let eq1 = gamma_c_eq1(b, g, 1.5, 1.0).unwrap();
        assert!((gc / eq1 - 0.793).abs() < 1e-3);
    }

    #[test]
    fn wavelength_amplitude_and_modes() {
        // lambda = sqrt(8 pi L_y) (B/Y)^{1/4} gamma^{-1/4}; paper: = (sqrt(72) pi L_y l_b)^{1/2}
        // gamma^{-1/4} when B/Y = 9 l_b^2/8.
        let (g, lb, ly, gamma) = (4.0, 1e-2, 1.5, 0.05);
        let b = bending_stiffness(g, lb * lb, 1.0).unwrap();
        let lam = wavelength_eq2(ly, b, young_modulus(g), gamma).unwrap();
        let paper = (72f64.sqrt() * PI * ly * lb).sqrt() * gamma.powf(-0.25);
        assert!(close(lam, paper, 1e-14));
        // Hand value: sqrt(8 pi 1.5) = 6.1400, (1.125e-4)^{1/4} = 0.10299, 0.05^{-1/4} = 2.1147.
        assert!((lam - 6.1400 * 0.102_99 * 2.1147).abs() < 1e-3);

        assert!(close(
            allowed_wavelength(1.5, 1).unwrap(),
            1.5 / 2f64.sqrt(),
            1e-15
        ));
        assert!(close(
            allowed_wavelength(1.5, 3).unwrap(),
            0.5 / 2f64.sqrt(),
            1e-15
        ));
        // Log-closest: lambda_n = 1/n for L_x = sqrt 2. n* = 1/lambda; boundary sqrt(2) = 1.414.
        let lx = 2f64.sqrt();
        assert_eq!(closest_mode(lx, 2.0).unwrap(), 1);
        assert_eq!(closest_mode(lx, 1.0 / 1.40).unwrap(), 1);
        assert_eq!(closest_mode(lx, 1.0 / 1.43).unwrap(), 2);
        // n* = 2.46: linear would say 2, log says 3 (sqrt 6 = 2.449).
        assert_eq!(closest_mode(lx, 1.0 / 2.46).unwrap(), 3);
        assert_eq!(closest_mode(lx, 1.0 / 2.44).unwrap(), 2);

        // A = lambda/(2 pi) sqrt(2 (2/3) gamma): lambda = 2 pi, gamma = 0.03 -> sqrt(0.04) = 0.2.
        assert!(close(
            amplitude_eq3(2.0 * PI, NU, 0.03).unwrap(),
            0.2,
            1e-14
        ));
        assert!(amplitude_eq3(1.0, 1.0, 0.1).is_err());
    }

    #[test]
    fn xi_and_energy_ratio() {
        // (1e-3/0.05)^2 sqrt(0.375/1.5) = 4e-4 * 0.5 = 2e-4.
        assert!(close(xi(1e-3, 0.05, 0.375, 1.5).unwrap(), 2e-4, 1e-14));
        assert!(close(energy_ratio_large_strain(NU), 2.0 / 3.0, 1e-15));
    }

    #[test]
    fn triangular_aspect_ratios() {
        // Realised a = L_y/L_x of triangular networks (L_x = L_y_target = 1.5); plate ratio there.
        for (ep, m_rows) in [(20.0, 23.0), (25.0, 29.0), (30.0, 35.0), (35.0, 40.0)] {
            let h = 3f64.sqrt() / 2.0 * 1.5 / ep;
            assert_eq!((1.5 / h).round(), m_rows);
            let a = m_rows * h / 1.5;
            let (v, _) = plate_threshold_converged(a, 1, 1e-9).unwrap();
            let ratio = v / eq1_reduced(a).unwrap();
            println!("eta' = {ep}: a = {a:.6}, plate = {v:.6}, ratio to eq. (1) = {ratio:.6}");
            assert!(
                (0.78..0.80).contains(&ratio),
                "eta' {ep}: a {a} ratio {ratio}"
            );
        }
    }
}
