//! FIRE 2.0 (Guénin-Chaumont, Bitzek et al. 2020), one of the first-order alternatives to the
//! paper's CG (docs/model.md, "Relaxation"): damped unit-mass dynamics with semi-implicit
//! Euler steps, velocity mixing toward the force, an adaptive time step (grown after
//! `n_delay` uphill-free steps, cut on `P = F.v <= 0`, bounded by `dt_max` and `dt_min`), and
//! the half-step back on `P <= 0`.
//!
//! FIRE is not monotone: the energy may rise along the trajectory. So the solver keeps the
//! lowest-energy state visited and, when it stops without converging, returns that state (and
//! reports its energy and max force). Hence the returned energy never exceeds the starting
//! energy on any non-converged stop; a converged run returns the converged state itself.
//!
//! The time scale is problem-dependent. Unless given, `dt_max = 1 / sqrt(lambda)` with
//! `lambda` the largest curvature magnitude estimated by a few power iterations on finite
//! differences of the gradient at the start (half the stability limit `2 / sqrt(lambda)` of the
//! integrator); `dt_start = dt_max / 10` and `dt_min = dt_start / 50`, the paper's ratios.

use super::linesearch::Run;
use super::{Problem, Report, Settings, StopReason};
use crate::error::{check_positive, Error};
use crate::numerics::{dot, max_abs};

/// FIRE 2.0 parameters; the defaults are those of Guénin-Chaumont et al. (2020).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FireParams {
    /// Largest time step; `None`: estimated from the curvature at the start.
    pub dt_max: Option<f64>,
    /// Initial and smallest step as fractions of `dt_max` and of the initial step.
    pub dt_start_ratio: f64,
    pub dt_min_ratio: f64,
    /// Steps with `P > 0` before the time step may grow (`N_delaymin`).
    pub n_delay: usize,
    /// Consecutive `P <= 0` steps after which the run has stalled.
    pub n_pneg_max: usize,
    pub f_inc: f64,
    pub f_dec: f64,
    pub alpha_start: f64,
    pub f_alpha: f64,
    /// Do not cut the time step during the first `n_delay` steps.
    pub initial_delay: bool,
    /// Power iterations for the curvature estimate.
    pub power_iterations: usize,
}

impl Default for FireParams {
    fn default() -> Self {
        FireParams {
            dt_max: None,
            dt_start_ratio: 0.1,
            dt_min_ratio: 0.02,
            n_delay: 20,
            n_pneg_max: 2000,
            f_inc: 1.1,
            f_dec: 0.5,
            alpha_start: 0.25,
            f_alpha: 0.99,
            initial_delay: true,
            power_iterations: 8,
        }
    }
}

impl FireParams {
    /// Checks that every ratio and step is in its meaningful range.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(dt) = self.dt_max {
            check_positive("fire.dt_max", dt)?;
        }
        check_positive("fire.dt_start_ratio", self.dt_start_ratio)?;
        check_positive("fire.dt_min_ratio", self.dt_min_ratio)?;
        check_positive("fire.alpha_start", self.alpha_start)?;
        let open_unit = |name: &str, v: f64| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(Error::invalid(name, v, "must lie in (0, 1)"))
            }
        };
        open_unit("fire.f_dec", self.f_dec)?;
        open_unit("fire.f_alpha", self.f_alpha)?;
        if self.alpha_start >= 1.0 {
            return Err(Error::invalid(
                "fire.alpha_start",
                self.alpha_start,
                "must be < 1",
            ));
        }
        if self.f_inc.is_nan() || self.f_inc <= 1.0 {
            return Err(Error::invalid("fire.f_inc", self.f_inc, "must be > 1"));
        }
        Ok(())
    }
}

/// Consecutive non-finite steps (each followed by a step back and a smaller time step) after
/// which the run gives up.
const MAX_NONFINITE: usize = 30;

pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
    solve(p, x, settings, &FireParams::default())
}

/// FIRE with explicit parameters (checked first).
pub fn minimize_with(
    p: &mut dyn Problem,
    x: &mut [f64],
    settings: &Settings,
    params: &FireParams,
) -> Result<Report, Error> {
    params.validate()?;
    Ok(solve(p, x, settings, params))
}

fn solve(p: &mut dyn Problem, x: &mut [f64], settings: &Settings, params: &FireParams) -> Report {
    let n = x.len();
    let mut run = Run::start("fire", p, x, settings);
    let mut g = vec![0.0; n];
    let mut v = vec![0.0; n];
    let mut work = vec![0.0; n];
    let mut f = p.gradient(x, &mut g);
    run.evaluations += 1;
    let mut fmax = max_abs(&g);
    // Lowest-energy state visited.
    let mut best_x = x.to_vec();
    let (mut best_f, mut best_fmax) = (f, fmax);

    let mut dt_max = params.dt_max.unwrap_or(f64::NAN);
    let reason = 'run: {
        if let Some(r) = run.check(f, fmax) {
            break 'run r;
        }
        if params.dt_max.is_none() {
            let (lambda, evals) = curvature(p, x, &g, &mut v, &mut work, params.power_iterations);
            run.evaluations += evals;
            dt_max = if lambda.is_finite() && lambda > 0.0 {
                1.0 / lambda.sqrt()
            } else {
                1.0
            };
            v.iter_mut().for_each(|vi| *vi = 0.0);
        }
        let dt_start = params.dt_start_ratio * dt_max;
        let dt_min = params.dt_min_ratio * dt_start;
        let mut dt = dt_start;
        let mut alpha = params.alpha_start;
        let (mut n_pos, mut n_neg, mut n_bad) = (0usize, 0usize, 0usize);
        loop {
            if let Some(r) = run.check(f, fmax) {
                break 'run r;
            }
            // P = F . v with F = -g.
            let power = -dot(&g, &v);
            if power > 0.0 {
                n_pos += 1;
                n_neg = 0;
                if n_pos > params.n_delay {
                    dt = (dt * params.f_inc).min(dt_max);
                    alpha *= params.f_alpha;
                }
            } else {
                n_pos = 0;
                n_neg += 1;
                if n_neg > params.n_pneg_max {
                    break 'run StopReason::Stagnated;
                }
                if !(params.initial_delay && run.iterations < params.n_delay) {
                    if dt * params.f_dec >= dt_min {
                        dt *= params.f_dec;
                    }
                    alpha = params.alpha_start;
                }
                // Step back half a step: the uphill motion overshot the valley.
                for (xi, vi) in x.iter_mut().zip(&v) {
                    *xi -= 0.5 * dt * vi;
                }
                v.iter_mut().for_each(|vi| *vi = 0.0);
            }
            // Semi-implicit Euler: velocity from the current force, then mixing, then position.
            for (vi, gi) in v.iter_mut().zip(&g) {
                *vi -= dt * gi;
            }
            let (vn, fnorm) = (dot(&v, &v).sqrt(), dot(&g, &g).sqrt());
            if fnorm > 0.0 {
                let c = alpha * vn / fnorm;
                for (vi, gi) in v.iter_mut().zip(&g) {
                    *vi = (1.0 - alpha) * *vi - c * gi;
                }
            }
            work.copy_from_slice(x);
            for (xi, vi) in x.iter_mut().zip(&v) {
                *xi += dt * vi;
            }
            run.iterations += 1;
            let fnew = p.gradient(x, &mut g);
            run.evaluations += 1;
            let fmax_new = max_abs(&g);
            if !fnew.is_finite() || !fmax_new.is_finite() {
                // Back to the last finite state, at rest, with a smaller step.
                n_bad += 1;
                if n_bad > MAX_NONFINITE {
                    break 'run StopReason::NonFinite;
                }
                x.copy_from_slice(&work);
                f = p.gradient(x, &mut g);
                run.evaluations += 1;
                fmax = max_abs(&g);
                v.iter_mut().for_each(|vi| *vi = 0.0);
                dt = (dt * params.f_dec).max(dt_min);
                alpha = params.alpha_start;
                n_pos = 0;
                continue;
            }
            n_bad = 0;
            f = fnew;
            fmax = fmax_new;
            if f < best_f {
                best_x.copy_from_slice(x);
                best_f = f;
                best_fmax = fmax;
            }
        }
    };
    // A non-converged run returns the lowest state visited, which the report then describes.
    if reason != StopReason::Converged && (best_f < f || reason == StopReason::NonFinite) {
        x.copy_from_slice(&best_x);
        f = best_f;
        fmax = best_fmax;
    }
    run.report(reason, f, fmax)
}

/// Largest curvature magnitude of the energy at `x` (gradient `g`), by power iteration on
/// finite differences `(g(x + h u) - g(x)) / h` starting along `g`. Returns the estimate and
/// the number of evaluations. `u` and `gu` are work vectors.
fn curvature(
    p: &mut dyn Problem,
    x: &[f64],
    g: &[f64],
    u: &mut [f64],
    gu: &mut [f64],
    iterations: usize,
) -> (f64, usize) {
    let h = f64::EPSILON.sqrt() * max_abs(x).max(1.0);
    let mut xh = x.to_vec();
    let norm = dot(g, g).sqrt();
    if norm.is_nan() || norm <= 0.0 {
        return (f64::NAN, 0);
    }
    for (ui, gi) in u.iter_mut().zip(g) {
        *ui = gi / norm;
    }
    let mut lambda = 0.0f64;
    let mut evals = 0;
    for _ in 0..iterations {
        for ((xi, &x0), ui) in xh.iter_mut().zip(x).zip(u.iter()) {
            *xi = x0 + h * ui;
        }
        p.gradient(&xh, gu);
        evals += 1;
        for (gi, &g0) in gu.iter_mut().zip(g) {
            *gi = (*gi - g0) / h;
        }
        let w = dot(gu, gu).sqrt();
        if !w.is_finite() {
            return (f64::NAN, evals);
        }
        if w == 0.0 {
            break;
        }
        lambda = lambda.max(w);
        for (ui, &gi) in u.iter_mut().zip(gu.iter()) {
            *ui = gi / w;
        }
    }
    (lambda, evals)
}
