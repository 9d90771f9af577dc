//! Amplitude collapse of docs/model.md "Observables" (paper eq. (4) and Fig. 4): rescale strains to
//! `gamma~ = gamma/xi` and amplitudes to `A~ = A/sqrt(xi)`, `xi = (l_b/l_c)^2 sqrt(lambda/L_y)`,
//! and locate the maximum of `A~/lambda` against `sqrt(gamma~)` (paper: `sqrt(gamma~_max) ~ 5.4`).
//!
//! `xi` depends on `lambda`. The paper does not say which `lambda` enters when the selected mode
//! changes along a sweep; [`collapse`] takes `lambda` per point and uses it for both `xi` and
//! `A~/lambda` (the caller can pass a constant `lambda` to use one `xi` per curve).

use crate::theory;
use crate::Error;

/// One rescaled point of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapsePoint {
    pub xi: f64,
    /// `gamma~ = gamma/xi`.
    pub gamma_t: f64,
    /// `A~ = A/sqrt(xi)`.
    pub amp_t: f64,
    /// The plotted abscissa `sqrt(gamma~)`.
    pub sqrt_gamma_t: f64,
    /// The plotted ordinate `A~/lambda`.
    pub amp_t_over_lambda: f64,
}

/// Rescale a sweep of `(gamma, A, lambda)` for a network with `l_b`, `l_c` and height `l_y`.
pub fn collapse(
    gamma: &[f64],
    amplitude: &[f64],
    lambda: &[f64],
    l_b: f64,
    l_c: f64,
    l_y: f64,
) -> Result<Vec<CollapsePoint>, Error> {
    if gamma.len() != amplitude.len() || gamma.len() != lambda.len() {
        return Err(Error::invalid(
            "gamma/amplitude/lambda",
            format!("{}/{}/{}", gamma.len(), amplitude.len(), lambda.len()),
            "must have equal lengths",
        ));
    }
    gamma
        .iter()
        .zip(amplitude)
        .zip(lambda)
        .map(|((&g, &a), &lam)| {
            crate::error::check_finite("gamma", g)?;
            crate::error::check_finite("amplitude", a)?;
            let xi = theory::xi(l_b, l_c, lam, l_y)?;
            let gamma_t = g / xi;
            let amp_t = a / xi.sqrt();
            Ok(CollapsePoint {
                xi,
                gamma_t,
                amp_t,
                sqrt_gamma_t: gamma_t.abs().sqrt(),
                amp_t_over_lambda: amp_t / lam,
            })
        })
        .collect()
}

/// Location of the maximum of a sampled curve `y(x)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Maximum {
    /// Abscissa of the maximum: the vertex of the parabola through the largest sample and its
    /// two neighbours (in `x` order), or the largest sample itself when it is at an end.
    pub x: f64,
    pub y: f64,
    /// Index (in `x` order) of the largest sample.
    pub index: usize,
    /// False if the largest sample is the first or last one: the maximum may lie outside the
    /// sampled range and `x` is only a bound.
    pub interior: bool,
}

/// Maximum of `y` against `x` (e.g. `A~/lambda` against `sqrt(gamma~)`). Points are sorted by
/// `x`; the 3-point parabola (exact for quadratic data, any spacing) refines the location.
pub fn maximum(x: &[f64], y: &[f64]) -> Result<Maximum, Error> {
    if x.len() != y.len() || x.is_empty() {
        return Err(Error::invalid(
            "x/y",
            format!("{}/{}", x.len(), y.len()),
            "must be non-empty and of equal length",
        ));
    }
    if x.iter().chain(y).any(|v| !v.is_finite()) {
        return Err(Error::invalid("x/y", "non-finite", "must be finite"));
    }
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
    let xs: Vec<f64> = order.iter().map(|&i| x[i]).collect();
    let ys: Vec<f64> = order.iter().map(|&i| y[i]).collect();
    let mut k = 0;
    for i in 1..ys.len() {
        if ys[i] > ys[k] {
            k = i;
        }
    }
    if k == 0 || k + 1 == ys.len() {
        return Ok(Maximum {
            x: xs[k],
            y: ys[k],
            index: k,
            interior: false,
        });
    }
    let (x0, x1, x2) = (xs[k - 1], xs[k], xs[k + 1]);
    let (y0, y1, y2) = (ys[k - 1], ys[k], ys[k + 1]);
    // Divided differences: y = y1 + d1 (x - x1) + d2 (x - x1)(x - x0)... written symmetric:
    let d01 = (y1 - y0) / (x1 - x0);
    let d12 = (y2 - y1) / (x2 - x1);
    let curv = (d12 - d01) / (x2 - x0); // leading coefficient of the parabola
    let proper = curv < 0.0 && x0 < x1 && x1 < x2;
    if !proper {
        // Flat top or repeated abscissae: keep the sample.
        return Ok(Maximum {
            x: x1,
            y: y1,
            index: k,
            interior: true,
        });
    }
    // p(x) = y1 + d01 (x - x1) + curv (x - x1)(x - x0); p'(x) = 0.
    let xv = 0.5 * (x1 + x0) - d01 / (2.0 * curv);
    let yv = y1 + d01 * (xv - x1) + curv * (xv - x1) * (xv - x0);
    Ok(Maximum {
        x: xv,
        y: yv,
        index: k,
        interior: true,
    })
}

/// The collapse maximum of one sweep: maximum of `A~/lambda` against `sqrt(gamma~)`.
pub fn collapse_maximum(points: &[CollapsePoint]) -> Result<Maximum, Error> {
    let x: Vec<f64> = points.iter().map(|p| p.sqrt_gamma_t).collect();
    let y: Vec<f64> = points.iter().map(|p| p.amp_t_over_lambda).collect();
    maximum(&x, &y)
}

/// The maximum of one collapsed curve read three ways: over the whole curve, within the mode
/// branch that holds the largest sample (the run of consecutive points of one mode `n`), and
/// within the first run of `n = 1`. A reading is `None` where its largest sample is the first
/// or last of its points: the maximum lies outside them (for a branch, at the mode jump).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peaks {
    /// Index (in sweep order) of the curve's largest `A~/lambda`.
    pub largest: usize,
    pub overall: Option<f64>,
    /// Whether the whole curve's parabola runs through points of more than one mode.
    pub overall_spans_modes: bool,
    pub branch: Option<f64>,
    pub n1: Option<f64>,
}

/// [`Peaks`] of `points` (in sweep order) whose states selected `modes`.
pub fn peaks(points: &[CollapsePoint], modes: &[u32]) -> Result<Peaks, Error> {
    if points.len() != modes.len() {
        return Err(Error::invalid(
            "modes",
            modes.len(),
            &format!("must have one entry per point ({})", points.len()),
        ));
    }
    let all = collapse_maximum(points)?;
    // The largest sample in sweep order, and the modes of the parabola's points.
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&i, &j| points[i].sqrt_gamma_t.total_cmp(&points[j].sqrt_gamma_t));
    let largest = order[all.index];
    let overall_spans_modes = all.interior
        && order[all.index - 1..=all.index + 1]
            .iter()
            .any(|&i| modes[i] != modes[largest]);
    // The run of consecutive points of one mode around `i`.
    let run = |i: usize| {
        let (mut a, mut b) = (i, i);
        while a > 0 && modes[a - 1] == modes[i] {
            a -= 1;
        }
        while b + 1 < modes.len() && modes[b + 1] == modes[i] {
            b += 1;
        }
        a..b + 1
    };
    let interior_max = |r: std::ops::Range<usize>| -> Result<Option<f64>, Error> {
        let m = collapse_maximum(&points[r])?;
        Ok(m.interior.then_some(m.x))
    };
    let branch = interior_max(run(largest))?;
    let n1 = match modes.iter().position(|&n| n == 1) {
        Some(i) => interior_max(run(i))?,
        None => None,
    };
    Ok(Peaks {
        largest,
        overall: all.interior.then_some(all.x),
        overall_spans_modes,
        branch,
        n1,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rescaling_hand_values() {
        // l_b = 1e-3, l_c = 0.05, lambda = 0.375, L_y = 1.5: xi = 4e-4 * 0.5 = 2e-4.
        // gamma = 0.0058 -> gamma~ = 29, A = 0.01 -> A~ = 0.01/sqrt(2e-4) = 0.70711,
        // A~/lambda = 1.88562.
        let p = collapse(&[0.0058], &[0.01], &[0.375], 1e-3, 0.05, 1.5).unwrap();
        let p = p[0];
        assert!((p.xi - 2e-4).abs() < 1e-18);
        assert!((p.gamma_t - 29.0).abs() < 1e-12);
        assert!((p.sqrt_gamma_t - 29f64.sqrt()).abs() < 1e-12);
        assert!((p.amp_t - 0.01 / 2e-4f64.sqrt()).abs() < 1e-12);
        assert!((p.amp_t_over_lambda - 0.01 / 2e-4f64.sqrt() / 0.375).abs() < 1e-12);
        assert!(collapse(&[0.1], &[0.1, 0.2], &[0.3], 1e-3, 0.05, 1.5).is_err());
    }

    #[test]
    fn eq3_is_a_collapse_line() {
        // Eq. (3) A/lambda = sqrt(2 (1 - nu) gamma)/(2 pi) gives A~/lambda proportional to
        // sqrt(gamma~) with the same slope for any xi.
        let slope = (2.0 * (1.0 - theory::NU)).sqrt() / (2.0 * std::f64::consts::PI);
        for (lb, lam) in [(1e-3, 0.3), (3e-3, 0.5)] {
            let g = [0.001, 0.004, 0.02];
            let a: Vec<f64> = g
                .iter()
                .map(|&x| theory::amplitude_eq3(lam, theory::NU, x).unwrap())
                .collect();
            let pts = collapse(&g, &a, &[lam; 3], lb, 0.075, 1.5).unwrap();
            for p in pts {
                assert!((p.amp_t_over_lambda / p.sqrt_gamma_t - slope).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn parabola_vertex_exact_on_uneven_samples() {
        // y = 2 - 0.3 (x - 5.4)^2 sampled unevenly: vertex at 5.4, height 2.
        let x = [6.3, 3.0, 4.1, 5.0, 5.9, 7.5];
        let y: Vec<f64> = x
            .iter()
            .map(|v| 2.0 - 0.3 * (v - 5.4) * (v - 5.4))
            .collect();
        let m = maximum(&x, &y).unwrap();
        assert!(m.interior);
        assert!((m.x - 5.4).abs() < 1e-12, "{}", m.x);
        assert!((m.y - 2.0).abs() < 1e-12);
        // The largest sample in x order is x = 5.0 (index 2 of 3.0, 4.1, 5.0, 5.9, ...).
        assert_eq!(m.index, 2);
    }

    #[test]
    fn peaks_within_a_mode_branch_ignore_the_jump() {
        // n = 1 rises to a maximum at x = 3 then falls; at x = 5 the mode jumps to n = 2, whose
        // first point is the curve's largest sample and falls from there.
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        let ys = [1.0, 1.8, 2.0, 1.8, 2.5, 2.3, 2.0];
        let modes = [1, 1, 1, 1, 2, 2, 2];
        let pts: Vec<CollapsePoint> = xs
            .iter()
            .zip(&ys)
            .map(|(&x, &y)| CollapsePoint {
                xi: 1.0,
                gamma_t: x * x,
                amp_t: y,
                sqrt_gamma_t: x,
                amp_t_over_lambda: y,
            })
            .collect();
        let p = peaks(&pts, &modes).unwrap();
        assert_eq!(p.largest, 4);
        // The whole curve's parabola spans the jump (points 4, 5, 6 of modes 1, 2, 2).
        assert!(p.overall.is_some() && p.overall_spans_modes);
        // Its branch starts at the largest sample: the maximum is the jump, not a peak.
        assert_eq!(p.branch, None);
        // The n = 1 branch has its own peak at x = 3.
        assert!((p.n1.unwrap() - 3.0).abs() < 1e-12, "{p:?}");
        assert!(peaks(&pts, &modes[1..]).is_err());
    }

    #[test]
    fn edge_maximum_is_flagged() {
        let m = maximum(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]).unwrap();
        assert!(!m.interior);
        assert_eq!(m.x, 3.0);
        assert!(maximum(&[], &[]).is_err());
    }
}
