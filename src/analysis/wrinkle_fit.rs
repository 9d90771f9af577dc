//! Wrinkle-mode fit of docs/model.md "Observables": for `n = 1..n_max`, least squares of
//! `z = sin(pi y/L_y) [a cos(2 pi n u/L_x) + b sin(2 pi n u/L_x)]` over the free nodes, with
//! `u = x - y` ([`Direction::Minus`], the 45-degree wrinkles of `gamma > 0`) or `u = x + y`
//! ([`Direction::Plus`], the mirror mode, which should explain nothing for `gamma > 0`).
//!
//! Choices:
//! - **Coordinates** are taken as given by the caller. docs/model.md's sine perturbation uses the
//!   node's `x` as coordinate; whether that is the reference or the current (sheared) `x` is the
//!   caller's decision and should match the perturbation. The basis is periodic in `x` with
//!   period `L_x` for integer `n`, so `x` need not be wrapped.
//! - **R^2** is `1 - SS_res/SS_tot` with `SS_tot = sum z^2` about **zero**, not about the mean:
//!   the model has no offset (the planar state is `z = 0`, and `z -> -z` is a symmetry), the
//!   fit has no intercept, so with this choice `0 <= R^2 <= 1` always and `R^2` is the fraction
//!   of `sum z^2` the mode carries. If `z == 0` everywhere, `R^2 = 0` and `A = 0`.
//! - The **best** mode is the one with the largest `R^2` (the lowest `n` on ties).

use std::f64::consts::PI;

use crate::Error;

/// Which diagonal the wrinkle phase runs along.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Direction {
    /// Phase `2 pi n (x - y)/L_x`: crests along `x = y`, the mode of `gamma > 0`.
    Minus,
    /// Phase `2 pi n (x + y)/L_x`: the mirror mode (wins for `gamma < 0`).
    Plus,
}

/// Fit of one mode `n`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModeFit {
    pub n: u32,
    /// Coefficient of `sin(pi y/L_y) cos(phase)`.
    pub a: f64,
    /// Coefficient of `sin(pi y/L_y) sin(phase)`.
    pub b: f64,
    /// `A = sqrt(a^2 + b^2)`.
    pub amplitude: f64,
    /// `lambda_n = L_x/(n sqrt 2)`.
    pub wavelength: f64,
    /// Explained fraction of `sum z^2` (see module doc).
    pub r2: f64,
}

/// Fits of all modes `1..=n_max` along one direction.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WrinkleFit {
    pub direction: Direction,
    /// `modes[i]` is mode `n = i + 1`.
    pub modes: Vec<ModeFit>,
    /// Index into `modes` of the best mode (largest `R^2`, lowest `n` on ties).
    pub best: usize,
}

impl WrinkleFit {
    /// The mode that explains most of `z`.
    pub fn best(&self) -> &ModeFit {
        &self.modes[self.best]
    }
}

/// Fit `z` at `positions` (free nodes only; `(x, y)` as the caller chooses, see module doc) to
/// each mode `n = 1..=n_max` along `direction`.
///
/// Errors: length mismatch, fewer than 2 nodes, non-positive or non-finite cell sizes,
/// `n_max = 0`, non-finite inputs, or a mode whose two basis functions are (numerically)
/// linearly dependent on these nodes (e.g. all nodes on a boundary row).
pub fn fit_wrinkles(
    positions: &[[f64; 2]],
    z: &[f64],
    l_x: f64,
    l_y: f64,
    n_max: u32,
    direction: Direction,
) -> Result<WrinkleFit, Error> {
    crate::error::check_positive("l_x", l_x)?;
    crate::error::check_positive("l_y", l_y)?;
    if positions.len() != z.len() {
        return Err(Error::invalid(
            "z",
            z.len(),
            &format!("must have one entry per position ({})", positions.len()),
        ));
    }
    if positions.len() < 2 {
        return Err(Error::invalid(
            "positions",
            positions.len(),
            "needs >= 2 nodes",
        ));
    }
    if n_max == 0 {
        return Err(Error::invalid("n_max", n_max, "must be >= 1"));
    }
    if positions
        .iter()
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        || z.iter().any(|v| !v.is_finite())
    {
        return Err(Error::invalid(
            "positions/z",
            "non-finite",
            "must be finite",
        ));
    }
    let ss_tot: f64 = z.iter().map(|v| v * v).sum();
    let sign = match direction {
        Direction::Minus => -1.0,
        Direction::Plus => 1.0,
    };
    let envelope: Vec<f64> = positions
        .iter()
        .map(|p| libm::sin(PI * p[1] / l_y))
        .collect();
    let mut modes = Vec::with_capacity(n_max as usize);
    for n in 1..=n_max {
        let kk = 2.0 * PI * n as f64 / l_x;
        let (a, b, r2) = fit_phase(positions, &envelope, z, ss_tot, |p| {
            kk * (p[0] + sign * p[1])
        })
        .ok_or_else(|| {
            Error::invalid(
                "positions",
                format!("mode n = {n}"),
                "must not make the two basis functions linearly dependent",
            )
        })?;
        modes.push(ModeFit {
            n,
            a,
            b,
            amplitude: libm::hypot(a, b),
            wavelength: l_x / (n as f64 * 2f64.sqrt()),
            r2,
        });
    }
    let mut best = 0;
    for (i, m) in modes.iter().enumerate() {
        if m.r2 > modes[best].r2 {
            best = i;
        }
    }
    Ok(WrinkleFit {
        direction,
        modes,
        best,
    })
}

/// Both directions at once: `(minus, plus)`.
pub fn fit_both(
    positions: &[[f64; 2]],
    z: &[f64],
    l_x: f64,
    l_y: f64,
    n_max: u32,
) -> Result<(WrinkleFit, WrinkleFit), Error> {
    Ok((
        fit_wrinkles(positions, z, l_x, l_y, n_max, Direction::Minus)?,
        fit_wrinkles(positions, z, l_x, l_y, n_max, Direction::Plus)?,
    ))
}

/// Least squares of `z = s [a cos(phi) + b sin(phi)]` over the nodes, `s` the envelope and
/// `phi` the phase of each position: `(a, b, R^2)`; `None` when the two basis functions are
/// (numerically) linearly dependent on these nodes.
fn fit_phase(
    positions: &[[f64; 2]],
    envelope: &[f64],
    z: &[f64],
    ss_tot: f64,
    phase: impl Fn(&[f64; 2]) -> f64,
) -> Option<(f64, f64, f64)> {
    // Basis values, normal equations [[scc, scs], [scs, sss]] (a, b) = (szc, szs).
    let (mut scc, mut scs, mut sss, mut szc, mut szs) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((p, &s), &zi) in positions.iter().zip(envelope).zip(z) {
        let (sn, cs) = libm::sincos(phase(p));
        let (fc, fs) = (s * cs, s * sn);
        scc += fc * fc;
        scs += fc * fs;
        sss += fs * fs;
        szc += zi * fc;
        szs += zi * fs;
    }
    let det = scc * sss - scs * scs;
    // Relative test: Gram determinant vs product of the diagonal (cos^2 of the angle).
    if det.is_nan() || det <= 1e-12 * scc * sss || scc <= 0.0 || sss <= 0.0 {
        return None;
    }
    let a = (sss * szc - scs * szs) / det;
    let b = (scc * szs - scs * szc) / det;
    let r2 = if ss_tot > 0.0 {
        let ss_res: f64 = positions
            .iter()
            .zip(envelope)
            .zip(z)
            .map(|((p, &s), &zi)| {
                let (sn, cs) = libm::sincos(phase(p));
                let r = zi - s * (a * cs + b * sn);
                r * r
            })
            .sum();
        (1.0 - ss_res / ss_tot).clamp(0.0, 1.0)
    } else {
        0.0
    };
    Some((a, b, r2))
}

/// The dominant out-of-plane wave with its direction free: the mode
/// `z = sin(pi y/L_y) [a cos(phi) + b sin(phi)]`, `phi = k_x x + k_y y`, with `k_x = 2 pi n/L_x`
/// (periodic in `x`) and crests at the angle `theta` to the `x` axis (`k_y = -k_x cot theta`:
/// 45 degrees is the `x - y` mode of [`fit_wrinkles`], 135 the mirror mode), that explains most
/// of `sum z^2`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FreeWave {
    pub n: u32,
    /// Crest angle to the shear direction `x`, in degrees.
    pub angle_deg: f64,
    /// `A = sqrt(a^2 + b^2)`.
    pub amplitude: f64,
    /// `2 pi / |k| = L_x sin(theta) / n`.
    pub wavelength: f64,
    pub r2: f64,
}

/// Crest angles scanned by [`fit_free_angle`], in degrees: every degree of
/// `[FREE_ANGLE_FROM, 180 - FREE_ANGLE_FROM]` (crests steeper than 10 degrees to `x` would put
/// more than five wavelengths across `L_y` for `n = 1` in a square cell), then steps of
/// [`FREE_ANGLE_FINE`] within a degree of the best.
pub const FREE_ANGLE_FROM: f64 = 10.0;
pub const FREE_ANGLE_FINE: f64 = 0.05;

/// [`FreeWave`] of `z` at `positions` (as [`fit_wrinkles`]), over `n = 1..=n_max` and the crest
/// angles of [`FREE_ANGLE_FROM`]; `Err` for the inputs [`fit_wrinkles`] rejects. An angle whose
/// basis functions are dependent on these nodes is skipped.
pub fn fit_free_angle(
    positions: &[[f64; 2]],
    z: &[f64],
    l_x: f64,
    l_y: f64,
    n_max: u32,
) -> Result<FreeWave, Error> {
    // The same checks as the fixed-direction fit, on its cheapest call.
    fit_wrinkles(positions, z, l_x, l_y, 1, Direction::Minus)?;
    let ss_tot: f64 = z.iter().map(|v| v * v).sum();
    let envelope: Vec<f64> = positions
        .iter()
        .map(|p| libm::sin(PI * p[1] / l_y))
        .collect();
    let wave = |n: u32, deg: f64| -> Option<FreeWave> {
        let theta = deg.to_radians();
        let kx = 2.0 * PI * n as f64 / l_x;
        let ky = -kx * libm::cos(theta) / libm::sin(theta);
        let (a, b, r2) = fit_phase(positions, &envelope, z, ss_tot, |p| kx * p[0] + ky * p[1])?;
        Some(FreeWave {
            n,
            angle_deg: deg,
            amplitude: libm::hypot(a, b),
            wavelength: l_x * libm::sin(theta) / n as f64,
            r2,
        })
    };
    let better = |best: Option<FreeWave>, w: Option<FreeWave>| match (best, w) {
        (Some(b), Some(w)) if w.r2 > b.r2 => Some(w),
        (None, w) => w,
        (b, _) => b,
    };
    let steps = (180.0 - 2.0 * FREE_ANGLE_FROM) as u32;
    let mut best = None;
    for n in 1..=n_max {
        for k in 0..=steps {
            best = better(best, wave(n, FREE_ANGLE_FROM + k as f64));
        }
    }
    let coarse: FreeWave = best.ok_or_else(|| {
        Error::invalid(
            "positions",
            positions.len(),
            "must allow a wave at some angle",
        )
    })?;
    let fine = (1.0 / FREE_ANGLE_FINE).round() as i32;
    for k in -fine..=fine {
        let deg = coarse.angle_deg + k as f64 * FREE_ANGLE_FINE;
        best = better(best, wave(coarse.n, deg));
    }
    Ok(best.unwrap_or(coarse))
}

/// Root mean square of `z`: `sqrt(sum z^2 / N)` (0 for no values).
pub fn rms(z: &[f64]) -> f64 {
    if z.is_empty() {
        return 0.0;
    }
    (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_nodes(count: usize, lx: f64, ly: f64, seed: u64) -> Vec<[f64; 2]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|_| [rng.random::<f64>() * lx, rng.random::<f64>() * ly])
            .collect()
    }

    fn field(p: &[[f64; 2]], f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        p.iter().map(|q| f(q[0], q[1])).collect()
    }

    #[test]
    fn recovers_synthetic_sine_exactly() {
        let (lx, ly) = (1.5, 1.4937);
        let nodes = random_nodes(400, lx, ly, 7);
        // z = 0.03 sin(pi y/L_y) sin(2 pi 2 (x - y)/L_x + 0.4): a = 0.03 sin 0.4, b = 0.03 cos 0.4.
        let z = field(&nodes, |x, y| {
            0.03 * (PI * y / ly).sin() * (4.0 * PI * (x - y) / lx + 0.4).sin()
        });
        let (minus, plus) = fit_both(&nodes, &z, lx, ly, 4).unwrap();
        let best = minus.best();
        assert_eq!(best.n, 2);
        assert!((best.amplitude - 0.03).abs() < 1e-14);
        assert!((best.a - 0.03 * 0.4f64.sin()).abs() < 1e-14);
        assert!((best.b - 0.03 * 0.4f64.cos()).abs() < 1e-14);
        assert!((best.r2 - 1.0).abs() < 1e-12);
        assert!((best.wavelength - lx / (2.0 * 2f64.sqrt())).abs() < 1e-15);
        // Other modes and the mirror direction explain little (random nodes: not exactly 0).
        for m in minus.modes.iter().filter(|m| m.n != 2) {
            assert!(m.r2 < 0.1, "n = {} r2 = {}", m.n, m.r2);
        }
        assert!(plus.best().r2 < 0.1, "plus r2 = {}", plus.best().r2);
    }

    #[test]
    fn model_md_perturbation_is_b_coefficient() {
        // The sine perturbation eps sin(pi y/L_y) sin(2 pi (x - y)/L_x) has a = 0, b = eps.
        let (lx, ly) = (1.5, 1.5);
        let nodes = random_nodes(200, lx, ly, 3);
        let z = field(&nodes, |x, y| {
            1e-4 * (PI * y / ly).sin() * (2.0 * PI * (x - y) / lx).sin()
        });
        let f = fit_wrinkles(&nodes, &z, lx, ly, 3, Direction::Minus).unwrap();
        assert_eq!(f.best().n, 1);
        assert!(f.best().a.abs() < 1e-17);
        assert!((f.best().b - 1e-4).abs() < 1e-17);
    }

    #[test]
    fn mirror_mode_wins_for_plus_field() {
        let (lx, ly) = (1.5, 1.5);
        let nodes = random_nodes(300, lx, ly, 11);
        let z = field(&nodes, |x, y| {
            0.01 * (PI * y / ly).sin() * (2.0 * PI * (x + y) / lx).cos()
        });
        let (minus, plus) = fit_both(&nodes, &z, lx, ly, 3).unwrap();
        assert_eq!(plus.best().n, 1);
        assert!((plus.best().r2 - 1.0).abs() < 1e-12);
        assert!((plus.best().a - 0.01).abs() < 1e-15);
        assert!(minus.best().r2 < 0.1);
    }

    #[test]
    fn x_wrapping_is_irrelevant() {
        let (lx, ly) = (1.5, 1.5);
        let nodes = random_nodes(100, lx, ly, 5);
        let z = field(&nodes, |x, y| {
            (PI * y / ly).sin() * (2.0 * PI * (x - y) / lx).sin()
        });
        let shifted: Vec<[f64; 2]> = nodes.iter().map(|p| [p[0] + 3.0 * lx, p[1]]).collect();
        let f0 = fit_wrinkles(&nodes, &z, lx, ly, 2, Direction::Minus).unwrap();
        let f1 = fit_wrinkles(&shifted, &z, lx, ly, 2, Direction::Minus).unwrap();
        assert!((f0.best().amplitude - f1.best().amplitude).abs() < 1e-12);
    }

    #[test]
    fn zero_field_is_robust() {
        let nodes = random_nodes(50, 1.5, 1.5, 1);
        let z = vec![0.0; 50];
        let f = fit_wrinkles(&nodes, &z, 1.5, 1.5, 3, Direction::Minus).unwrap();
        assert_eq!(f.best, 0);
        for m in &f.modes {
            assert_eq!(m.amplitude, 0.0);
            assert_eq!(m.r2, 0.0);
        }
    }

    #[test]
    fn partial_fit_r2_is_variance_fraction() {
        // z = mode 1 (amplitude 1) + mode 3 (amplitude 0.5) on a grid where the modes are
        // orthogonal: R^2_1 = 1/(1 + 0.25) = 0.8, R^2_3 = 0.2.
        let (lx, ly) = (1.0, 1.0);
        let (nx, ny) = (60, 40);
        let nodes: Vec<[f64; 2]> = (0..nx)
            .flat_map(|i| {
                (1..ny).map(move |j| [i as f64 * lx / nx as f64, j as f64 * ly / ny as f64])
            })
            .collect();
        let z = field(&nodes, |x, y| {
            let s = (PI * y / ly).sin();
            s * ((2.0 * PI * (x - y) / lx).sin() + 0.5 * (6.0 * PI * (x - y) / lx).cos())
        });
        let f = fit_wrinkles(&nodes, &z, lx, ly, 4, Direction::Minus).unwrap();
        assert_eq!(f.best().n, 1);
        assert!((f.modes[0].r2 - 0.8).abs() < 1e-12, "{}", f.modes[0].r2);
        assert!((f.modes[2].r2 - 0.2).abs() < 1e-12, "{}", f.modes[2].r2);
        assert!((f.modes[2].amplitude - 0.5).abs() < 1e-12);
        assert!(f.modes[1].r2 < 1e-20);
        // At a = 1 the mirror modes are orthogonal to the x - y modes in the continuum, and
        // this grid (uniform in x, trapezoid-exact in y for these frequencies) keeps that:
        // the x + y fit explains nothing up to round-off.
        let plus = fit_wrinkles(&nodes, &z, lx, ly, 4, Direction::Plus).unwrap();
        assert!(plus.best().r2 < 1e-20, "{}", plus.best().r2);
    }

    #[test]
    fn free_angle_finds_a_rotated_wave_and_the_45_degree_mode() {
        let (lx, ly) = (1.5, 1.5);
        let nodes = random_nodes(800, lx, ly, 13);
        // Crests at 40 degrees, n = 2: phase k_x x + k_y y with k_y = -k_x cot 40.
        let kx = 4.0 * PI / lx;
        let ky = -kx / 40f64.to_radians().tan();
        let z = field(&nodes, |x, y| {
            0.02 * (PI * y / ly).sin() * (kx * x + ky * y + 0.3).sin()
        });
        let w = fit_free_angle(&nodes, &z, lx, ly, 4).unwrap();
        assert_eq!(w.n, 2);
        assert!((w.angle_deg - 40.0).abs() < 1e-6, "{w:?}");
        assert!(
            (w.amplitude - 0.02).abs() < 1e-9 && w.r2 > 1.0 - 1e-9,
            "{w:?}"
        );
        // The fixed 45-degree fit of the same field explains less and finds a smaller A.
        let fixed = fit_wrinkles(&nodes, &z, lx, ly, 4, Direction::Minus).unwrap();
        assert!(fixed.best().r2 < w.r2 && fixed.best().amplitude < w.amplitude);
        // The x - y mode itself: 45 degrees, the fixed fit's amplitude.
        let z = field(&nodes, |x, y| {
            0.01 * (PI * y / ly).sin() * (2.0 * PI * (x - y) / lx).cos()
        });
        let w = fit_free_angle(&nodes, &z, lx, ly, 3).unwrap();
        assert_eq!((w.n, w.angle_deg), (1, 45.0));
        assert!((w.amplitude - 0.01).abs() < 1e-12, "{w:?}");
        assert!((w.wavelength - lx / 2f64.sqrt()).abs() < 1e-12);
        assert!((rms(&[3.0, -4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn errors() {
        let nodes = random_nodes(10, 1.0, 1.0, 2);
        let z = vec![0.0; 9];
        assert!(fit_wrinkles(&nodes, &z, 1.0, 1.0, 2, Direction::Minus).is_err());
        let z = vec![0.0; 10];
        assert!(fit_wrinkles(&nodes, &z, 1.0, 1.0, 0, Direction::Minus).is_err());
        assert!(fit_wrinkles(&nodes, &z, -1.0, 1.0, 2, Direction::Minus).is_err());
        // All nodes on the boundary row: sin(pi y/L_y) = 0, degenerate.
        let edge: Vec<[f64; 2]> = (0..10).map(|i| [i as f64 * 0.1, 0.0]).collect();
        assert!(fit_wrinkles(&edge, &z, 1.0, 1.0, 2, Direction::Minus).is_err());
    }
}
