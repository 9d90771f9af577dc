//! Least-squares fits of docs/model.md "Observables": straight lines with standard errors, power
//! laws `gamma_c ~ l_b^alpha` in log-log, and the paper's `gamma_c` extrapolation (fit `A^2`
//! linearly in `gamma` just above onset and extrapolate to `A^2 = 0`).
//!
//! Sums are centred (two passes) so exact data are recovered to round-off; results depend only
//! on the order of the inputs.

use crate::Error;

/// `y = intercept + slope x` by ordinary least squares.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearFit {
    pub intercept: f64,
    pub slope: f64,
    /// Standard errors from the residual variance `SS_res/(n - 2)`.
    pub se_intercept: f64,
    pub se_slope: f64,
    /// `cov(intercept, slope)`, needed to propagate errors into derived quantities.
    pub cov: f64,
    /// `1 - SS_res/SS_tot` about the mean of `y` (1 if `y` is constant and fitted exactly).
    pub r2: f64,
    pub points: usize,
}

/// Fit `y = a + b x`. Needs at least 3 points (standard errors need a residual degree of
/// freedom), finite data and at least two distinct `x`.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LinearFit, Error> {
    if x.len() != y.len() {
        return Err(Error::invalid(
            "y",
            y.len(),
            &format!("must have as many points as x ({})", x.len()),
        ));
    }
    let n = x.len();
    if n < 3 {
        return Err(Error::invalid(
            "points",
            n,
            "needs >= 3 for standard errors",
        ));
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(Error::invalid("x/y", "non-finite", "must be finite"));
    }
    let nf = n as f64;
    let xm = x.iter().sum::<f64>() / nf;
    let ym = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        let (dx, dy) = (xi - xm, yi - ym);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx <= 0.0 {
        return Err(Error::invalid("x", "constant", "needs two distinct values"));
    }
    let slope = sxy / sxx;
    let intercept = ym - slope * xm;
    let ss_res: f64 = x
        .iter()
        .zip(y)
        .map(|(&xi, &yi)| {
            let r = yi - intercept - slope * xi;
            r * r
        })
        .sum();
    let s2 = ss_res / (nf - 2.0);
    let var_slope = s2 / sxx;
    let var_intercept = s2 * (1.0 / nf + xm * xm / sxx);
    let r2 = if syy > 0.0 {
        1.0 - ss_res / syy
    } else if ss_res == 0.0 {
        1.0
    } else {
        0.0
    };
    Ok(LinearFit {
        intercept,
        slope,
        se_intercept: var_intercept.sqrt(),
        se_slope: var_slope.sqrt(),
        cov: -xm * var_slope,
        r2,
        points: n,
    })
}

/// `y = prefactor * x^exponent`, fitted as a line in `(ln x, ln y)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PowerLawFit {
    pub prefactor: f64,
    pub exponent: f64,
    /// Standard error of the exponent (of the log-log slope).
    pub se_exponent: f64,
    /// Standard error of `ln(prefactor)`.
    pub se_ln_prefactor: f64,
    /// `R^2` of the log-log line.
    pub r2: f64,
    pub points: usize,
}

/// Power-law fit by least squares in log-log; all `x, y` must be > 0.
pub fn power_law_fit(x: &[f64], y: &[f64]) -> Result<PowerLawFit, Error> {
    if let Some(v) = x.iter().find(|v| v.is_nan() || **v <= 0.0) {
        return Err(Error::invalid("x", v, "must be > 0 for a log-log fit"));
    }
    if let Some(v) = y.iter().find(|v| v.is_nan() || **v <= 0.0) {
        return Err(Error::invalid("y", v, "must be > 0 for a log-log fit"));
    }
    let lx: Vec<f64> = x.iter().map(|&v| libm::log(v)).collect();
    let ly: Vec<f64> = y.iter().map(|&v| libm::log(v)).collect();
    let f = linear_fit(&lx, &ly)?;
    Ok(PowerLawFit {
        prefactor: libm::exp(f.intercept),
        exponent: f.slope,
        se_exponent: f.se_slope,
        se_ln_prefactor: f.se_intercept,
        r2: f.r2,
        points: f.points,
    })
}

/// Which points of a sine-perturbed sweep enter the `A^2`-vs-`gamma` fit.
///
/// Below onset the minimiser relaxes the perturbation away, so `A` stays at or below the order
/// of the perturbation `eps`; above onset `A ~ sqrt(gamma - gamma_c)` grows far beyond it. The
/// window is the first `points` consecutive points (in increasing `gamma`) that **all** have
/// `A > amp_threshold`: requiring a run, not a single point, keeps one noisy spike below onset
/// from starting the window. Keep `points` small (3-5): the `A^2` line holds only near onset.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OnsetWindow {
    pub amp_threshold: f64,
    pub points: usize,
}

impl OnsetWindow {
    /// Threshold `factor * eps` for a perturbation of amplitude `eps` (e.g. `factor = 10`).
    pub fn relative_to_perturbation(eps: f64, factor: f64, points: usize) -> Result<Self, Error> {
        crate::error::check_positive("eps", eps)?;
        crate::error::check_positive("factor", factor)?;
        Ok(OnsetWindow {
            amp_threshold: eps * factor,
            points,
        })
    }
}

/// Result of the `gamma_c` extrapolation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GammaCFit {
    /// `gamma` where the fitted `A^2` line reaches zero.
    pub gamma_c: f64,
    /// Its standard error, propagated from the fit covariance (delta method).
    pub se_gamma_c: f64,
    /// The `A^2 = intercept + slope gamma` fit over the window.
    pub fit: LinearFit,
    /// First and last `gamma` of the window.
    pub window: (f64, f64),
    /// Largest `gamma` below the window (`None` if the window starts at the first point); a
    /// sane extrapolation lies between this and `window.0`.
    pub gamma_below: Option<f64>,
}

/// The paper's `gamma_c`: fit `A^2` linearly in `gamma` over the onset window and extrapolate
/// to `A^2 = 0`, `gamma_c = -intercept/slope`, with
/// `var = (var_a + gamma_c^2 var_b + 2 gamma_c cov_ab)/b^2`.
///
/// The points are sorted by `gamma` (ties keep input order). Errors: length mismatch,
/// `window.points < 3`, non-finite data, no run of `window.points` points above threshold,
/// or a non-positive slope (no supercritical growth).
pub fn extrapolate_gamma_c(
    gamma: &[f64],
    amplitude: &[f64],
    window: OnsetWindow,
) -> Result<GammaCFit, Error> {
    if gamma.len() != amplitude.len() {
        return Err(Error::invalid(
            "amplitude",
            amplitude.len(),
            &format!("must have one entry per gamma ({})", gamma.len()),
        ));
    }
    if window.points < 3 {
        return Err(Error::invalid(
            "window.points",
            window.points,
            "must be >= 3",
        ));
    }
    crate::error::check_positive("window.amp_threshold", window.amp_threshold)?;
    if gamma.iter().chain(amplitude).any(|v| !v.is_finite()) {
        return Err(Error::invalid(
            "gamma/amplitude",
            "non-finite",
            "must be finite",
        ));
    }
    let mut order: Vec<usize> = (0..gamma.len()).collect();
    order.sort_by(|&i, &j| gamma[i].total_cmp(&gamma[j]));
    let g: Vec<f64> = order.iter().map(|&i| gamma[i]).collect();
    let a: Vec<f64> = order.iter().map(|&i| amplitude[i].abs()).collect();
    let k = window.points;
    let start = (0..g.len().saturating_sub(k - 1))
        .find(|&s| a[s..s + k].iter().all(|&v| v > window.amp_threshold))
        .ok_or_else(|| {
            Error::invalid(
                "amplitude",
                format!("{} points", g.len()),
                &format!(
                    "needs {k} consecutive points with A > {} (onset window)",
                    window.amp_threshold
                ),
            )
        })?;
    let gw = &g[start..start + k];
    let a2: Vec<f64> = a[start..start + k].iter().map(|v| v * v).collect();
    let fit = linear_fit(gw, &a2)?;
    if fit.slope.is_nan() || fit.slope <= 0.0 {
        return Err(Error::invalid(
            "A^2 slope",
            fit.slope,
            "must be > 0 above onset (supercritical growth)",
        ));
    }
    let gamma_c = -fit.intercept / fit.slope;
    let var = (fit.se_intercept.powi(2)
        + gamma_c * gamma_c * fit.se_slope.powi(2)
        + 2.0 * gamma_c * fit.cov)
        / (fit.slope * fit.slope);
    Ok(GammaCFit {
        gamma_c,
        se_gamma_c: var.max(0.0).sqrt(),
        fit,
        window: (gw[0], gw[k - 1]),
        gamma_below: if start > 0 { Some(g[start - 1]) } else { None },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    #[test]
    fn linear_exact_data() {
        let x: Vec<f64> = (0..7).map(|i| 0.3 * i as f64 - 0.5).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.5 - 1.75 * v).collect();
        let f = linear_fit(&x, &y).unwrap();
        assert!((f.intercept - 2.5).abs() < 1e-12);
        assert!((f.slope + 1.75).abs() < 1e-12);
        assert!(f.se_slope < 1e-12 && f.se_intercept < 1e-12);
        assert!((f.r2 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn linear_hand_computed_errors() {
        // x = 0,1,2,3; y = 0,1,1,3. Hand: xm = 1.5, ym = 1.25, Sxx = 5, Sxy = 4.5,
        // b = 0.9, a = -0.1, residuals 0.1, 0.2, -0.7, 0.4 -> SS_res = 0.7, s^2 = 0.35,
        // se_b = sqrt(0.07), se_a = sqrt(0.35 (1/4 + 2.25/5)) = sqrt(0.245),
        // cov = -1.5 * 0.07 = -0.105, SS_tot = 4.75, R^2 = 1 - 0.7/4.75.
        let f = linear_fit(&[0.0, 1.0, 2.0, 3.0], &[0.0, 1.0, 1.0, 3.0]).unwrap();
        assert!((f.slope - 0.9).abs() < 1e-14);
        assert!((f.intercept + 0.1).abs() < 1e-14);
        assert!((f.se_slope - 0.07f64.sqrt()).abs() < 1e-14);
        assert!((f.se_intercept - 0.245f64.sqrt()).abs() < 1e-14);
        assert!((f.cov + 0.105).abs() < 1e-14);
        assert!((f.r2 - (1.0 - 0.7 / 4.75)).abs() < 1e-14);
    }

    #[test]
    fn linear_errors() {
        assert!(linear_fit(&[1.0, 2.0], &[1.0, 2.0]).is_err());
        assert!(linear_fit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_err());
        assert!(linear_fit(&[1.0, 2.0, 3.0], &[1.0, 2.0]).is_err());
        assert!(linear_fit(&[1.0, 2.0, f64::NAN], &[1.0, 2.0, 3.0]).is_err());
        let c = linear_fit(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).unwrap();
        assert_eq!((c.slope, c.r2), (0.0, 1.0));
    }

    #[test]
    fn power_law_exact() {
        // gamma_c = 3.2 l_b^1.93 over two decades.
        let lb = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2];
        let gc: Vec<f64> = lb.iter().map(|l: &f64| 3.2 * l.powf(1.93)).collect();
        let f = power_law_fit(&lb, &gc).unwrap();
        assert!((f.exponent - 1.93).abs() < 1e-12);
        assert!((f.prefactor / 3.2 - 1.0).abs() < 1e-11);
        assert!(f.se_exponent < 1e-12);
        assert!(power_law_fit(&[1.0, 0.0, 2.0], &[1.0, 1.0, 1.0]).is_err());
    }

    /// Synthetic sine-perturbed sweep: `A = eps/2` below `gc`, `sqrt(c (gamma - gc))` above.
    fn sweep(gc: f64, c: f64, eps: f64) -> (Vec<f64>, Vec<f64>) {
        let g: Vec<f64> = (0..30).map(|i| 0.001 * i as f64).collect();
        let a = g
            .iter()
            .map(|&x| {
                if x > gc {
                    (c * (x - gc)).sqrt()
                } else {
                    0.5 * eps
                }
            })
            .collect();
        (g, a)
    }

    #[test]
    fn gamma_c_exact_extrapolation() {
        let (g, a) = sweep(0.0123, 2.0, 1e-4);
        let w = OnsetWindow::relative_to_perturbation(1e-4, 10.0, 4).unwrap();
        let f = extrapolate_gamma_c(&g, &a, w).unwrap();
        assert!((f.gamma_c - 0.0123).abs() < 1e-12, "{}", f.gamma_c);
        assert!(f.se_gamma_c < 1e-10);
        // First point above: gamma = 0.013 (A = sqrt(1.4e-3) = 0.037 > 1e-3).
        assert!((f.window.0 - 0.013).abs() < 1e-15);
        assert!((f.window.1 - 0.016).abs() < 1e-15);
        assert!((f.gamma_below.unwrap() - 0.012).abs() < 1e-15);
        // Input order does not matter.
        let (gr, ar): (Vec<f64>, Vec<f64>) = g.iter().rev().zip(a.iter().rev()).unzip();
        let fr = extrapolate_gamma_c(&gr, &ar, w).unwrap();
        assert_eq!(fr.gamma_c.to_bits(), f.gamma_c.to_bits());
    }

    #[test]
    fn gamma_c_window_skips_isolated_spike() {
        let (g, mut a) = sweep(0.0123, 2.0, 1e-4);
        a[3] = 0.05; // one spurious large amplitude far below onset
        let w = OnsetWindow::relative_to_perturbation(1e-4, 10.0, 3).unwrap();
        let f = extrapolate_gamma_c(&g, &a, w).unwrap();
        assert!((f.gamma_c - 0.0123).abs() < 1e-12);
    }

    #[test]
    fn gamma_c_uncertainty_matches_scatter() {
        // Noise of sd 1e-4 in A^2: the propagated se must match the spread of gamma_c over
        // many realisations (delta method; expect agreement within ~10% for 2000 samples).
        let (gc, c, sd) = (0.0123, 2.0, 1e-4);
        let g: Vec<f64> = (0..6).map(|i| 0.013 + 0.001 * i as f64).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let w = OnsetWindow {
            amp_threshold: 1e-3,
            points: 6,
        };
        let (mut s, mut s2, mut se_sum) = (0.0, 0.0, 0.0);
        let trials = 2000;
        for _ in 0..trials {
            let a: Vec<f64> = g
                .iter()
                .map(|&x| {
                    let noise: f64 = rng.sample(StandardNormal);
                    (c * (x - gc) + sd * noise).sqrt()
                })
                .collect();
            let f = extrapolate_gamma_c(&g, &a, w).unwrap();
            s += f.gamma_c;
            s2 += f.gamma_c * f.gamma_c;
            se_sum += f.se_gamma_c;
        }
        let mean = s / trials as f64;
        let sd_emp = (s2 / trials as f64 - mean * mean).sqrt();
        let se_mean = se_sum / trials as f64;
        assert!((mean - gc).abs() < 3.0 * sd_emp / (trials as f64).sqrt() + 1e-9);
        // E[s] is below sigma by ~c4 (1-2% at 4 dof): allow 10%.
        assert!(
            (se_mean / sd_emp - 1.0).abs() < 0.1,
            "se {se_mean} vs scatter {sd_emp}"
        );
    }

    #[test]
    fn gamma_c_errors() {
        let (g, a) = sweep(0.0123, 2.0, 1e-4);
        let w = OnsetWindow::relative_to_perturbation(1e-4, 10.0, 2).unwrap();
        assert!(extrapolate_gamma_c(&g, &a, w).is_err()); // points < 3
        let w = OnsetWindow::relative_to_perturbation(1e-4, 10.0, 3).unwrap();
        let flat = vec![1e-5; g.len()];
        assert!(extrapolate_gamma_c(&g, &flat, w).is_err()); // never wrinkles
        let shrinking: Vec<f64> = g.iter().map(|x| 1.0 - x).collect();
        assert!(extrapolate_gamma_c(&g, &shrinking, w).is_err()); // slope < 0
        assert!(extrapolate_gamma_c(&g[..5], &a, w).is_err()); // length mismatch
    }
}
