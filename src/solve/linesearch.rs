//! Strong-Wolfe line search shared by CG and L-BFGS (the solver half of docs/model.md's
//! "Relaxation"), plus the bookkeeping all first-order solvers share (evaluation counting,
//! budgets, the final [`Report`]).
//!
//! The search is the classic bracketing phase followed by a zoom (Nocedal & Wright, ch. 3),
//! with safeguarded cubic, then quadratic, then bisection trial steps. It never panics: a
//! search that cannot satisfy the strong Wolfe conditions but found a point with sufficient
//! decrease returns that point as [`Outcome::Armijo`], so the caller can still make monotone
//! progress; otherwise it names why it failed and the caller's state is untouched.
//!
//! Near a minimum the energy stops resolving its own changes long before the gradient does
//! (a precision it cannot honestly claim): differences below [`ENERGY_RESOLUTION`]` |E|` are then
//! judged by the trapezoid rule on the slopes (Hager & Zhang's approximate Wolfe idea), and a
//! step is accepted only if the computed energy rose by no more than [`ENERGY_NOISE`]` |E|`
//! (so the energy is monotone up to its own round-off). Non-finite trial values are
//! treated as steps that were too long. Evaluations made by [`Run::start`] for the gradient
//! floor are not counted in [`Report::evaluations`]; every other energy or gradient call is.

use super::{Problem, Report, Settings, StopReason};
use crate::numerics::dot;
use std::time::Instant;

/// Parameters of the strong Wolfe conditions
/// `phi(a) <= phi(0) + c1 a phi'(0)` and `|phi'(a)| <= c2 |phi'(0)|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WolfeParams {
    pub c1: f64,
    pub c2: f64,
    /// Energy-and-gradient evaluations allowed per search.
    pub max_evals: usize,
}

impl WolfeParams {
    /// Tight curvature condition: CG needs near-exact searches for conjugacy.
    pub const CG: WolfeParams = WolfeParams {
        c1: 1e-4,
        c2: 0.1,
        max_evals: 40,
    };
    /// Loose curvature condition: a quasi-Newton step is usually accepted at `a = 1`.
    pub const LBFGS: WolfeParams = WolfeParams {
        c1: 1e-4,
        c2: 0.9,
        max_evals: 40,
    };
}

/// How a search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Both strong Wolfe conditions hold at the returned step.
    Wolfe,
    /// Only sufficient decrease holds (the evaluation budget or the resolution of the step ran
    /// out first); the energy still decreased.
    Armijo,
    /// `phi'(0) >= 0` (or is not finite): the direction does not descend.
    NotDescent,
    /// No trial step gave sufficient decrease.
    NoDecrease,
    /// No trial step gave sufficient decrease and some trial gave a non-finite value.
    NonFinite,
}

impl Outcome {
    /// Whether the workspace holds an accepted point (energy lower than at the start).
    pub fn accepted(self) -> bool {
        matches!(self, Outcome::Wolfe | Outcome::Armijo)
    }

    /// Why a minimiser must stop after this search, if it must.
    pub fn stop_reason(self) -> Option<StopReason> {
        match self {
            Outcome::Wolfe | Outcome::Armijo => None,
            Outcome::NonFinite => Some(StopReason::NonFinite),
            _ => Some(StopReason::LineSearchFailed),
        }
    }
}

/// The result of one search. When [`Outcome::accepted`], `alpha`, `energy` and `dphi`
/// describe the point in [`LineSearch::x`] / [`LineSearch::g`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchResult {
    pub outcome: Outcome,
    pub alpha: f64,
    pub energy: f64,
    /// Directional derivative `g(x + alpha d) . d`.
    pub dphi: f64,
    pub evaluations: usize,
}

/// A search line: from `x` (energy `energy`) along `dir`, directional derivative `slope`.
#[derive(Clone, Copy)]
pub struct Line<'a> {
    pub x: &'a [f64],
    pub dir: &'a [f64],
    pub energy: f64,
    pub slope: f64,
}

impl<'a> Line<'a> {
    pub fn new(x: &'a [f64], energy: f64, dir: &'a [f64], slope: f64) -> Self {
        Line {
            x,
            dir,
            energy,
            slope,
        }
    }
}

/// Workspace of the line search: the trial point and its gradient, allocated once.
pub struct LineSearch {
    pub x: Vec<f64>,
    pub g: Vec<f64>,
    /// The step whose point the buffers hold.
    at: f64,
}

/// Energy differences below `ENERGY_RESOLUTION |E|` are judged from the slopes instead of the
/// values. Deliberately loose (the round-off of a network energy is far above `eps |E|`: the
/// extensions of nearly unstretched bonds lose digits): it only decides how a step is judged,
/// and at such small differences the energy is quadratic along the step to high accuracy,
/// where the trapezoid rule is exact.
pub const ENERGY_RESOLUTION: f64 = 1e-10;

/// Where the slopes show a decrease the values cannot resolve, a step may raise the computed
/// energy by at most `ENERGY_NOISE |E|` (its round-off). Demanding no rise at all there would
/// select ever luckier roundings of the energy, and the run would stall far above the force the
/// gradient can resolve. Outside that regime accepted steps strictly lower the energy.
pub const ENERGY_NOISE: f64 = 1e-12;

/// One evaluated trial step.
#[derive(Clone, Copy, Debug)]
struct Trial {
    a: f64,
    f: f64,
    d: f64,
}

impl Trial {
    fn finite(&self) -> bool {
        self.f.is_finite() && self.d.is_finite()
    }
}

impl LineSearch {
    pub fn new(n: usize) -> Self {
        LineSearch {
            x: vec![0.0; n],
            g: vec![0.0; n],
            at: f64::NAN,
        }
    }

    fn eval(&mut self, p: &mut dyn Problem, x: &[f64], dir: &[f64], a: f64) -> Trial {
        for ((xt, &xi), &di) in self.x.iter_mut().zip(x).zip(dir) {
            *xt = xi + a * di;
        }
        let f = p.gradient(&self.x, &mut self.g);
        self.at = a;
        Trial {
            a,
            f,
            d: dot(&self.g, dir),
        }
    }

    /// Searches along `line` ([`Line`]), starting with step `alpha0`.
    pub fn search(
        &mut self,
        p: &mut dyn Problem,
        line: &Line,
        alpha0: f64,
        params: &WolfeParams,
    ) -> SearchResult {
        let Line {
            x,
            dir,
            energy: f0,
            slope: dphi0,
        } = *line;
        let mut evals = 0usize;
        let fail = |outcome, evaluations| SearchResult {
            outcome,
            alpha: 0.0,
            energy: f0,
            dphi: dphi0,
            evaluations,
        };
        if dphi0.is_nan() || dphi0 >= 0.0 || !f0.is_finite() {
            return fail(Outcome::NotDescent, 0);
        }
        let alpha0 = if alpha0.is_finite() && alpha0 > 0.0 {
            alpha0
        } else {
            1.0
        };
        let origin = Trial {
            a: 0.0,
            f: f0,
            d: dphi0,
        };
        // Energy differences below the resolution of the energy are judged by the trapezoid
        // rule on the slopes, which the gradient resolves far better near a minimum (exact for
        // a quadratic; the "approximate Wolfe" idea of Hager & Zhang).
        let eps_f = ENERGY_RESOLUTION * f0.abs();
        let diff = |t: &Trial, r: &Trial| {
            let df = t.f - r.f;
            if df.abs() <= eps_f {
                0.5 * (t.a - r.a) * (t.d + r.d)
            } else {
                df
            }
        };
        // Sufficient decrease (by value, or by slope where values do not resolve) steers the
        // bracket; a step is only returned if in addition its computed energy did not rise by
        // more than its round-off.
        let sufficient = |t: &Trial| diff(t, &origin) <= params.c1 * t.a * dphi0;
        let curvature = |t: &Trial| t.d.abs() <= -params.c2 * dphi0;
        let allowed = f0 + ENERGY_NOISE * f0.abs();
        let acceptable = |t: &Trial| sufficient(t) && t.f <= allowed;
        let done = |t: &Trial, outcome, evaluations| SearchResult {
            outcome,
            alpha: t.a,
            energy: t.f,
            dphi: t.d,
            evaluations,
        };
        let mut saw_nonfinite = false;
        // The best acceptable trial so far (lowest estimated energy), for the fallback.
        let mut best: Option<Trial> = None;
        let note = |t: &Trial, best: &mut Option<Trial>| {
            if acceptable(t) && best.is_none_or(|b| diff(t, &b) < 0.0) {
                *best = Some(*t);
            }
        };

        // Bracketing: grow the step until it is too long (no sufficient decrease, or higher
        // than the previous trial, or uphill); the minimiser then lies in between.
        let mut prev = origin;
        let mut a = alpha0;
        let (mut lo, mut hi);
        loop {
            let t = self.eval(p, x, dir, a);
            evals += 1;
            if !t.finite() {
                saw_nonfinite = true;
                lo = prev;
                hi = t;
                break;
            }
            note(&t, &mut best);
            if !sufficient(&t) || (prev.a > 0.0 && diff(&t, &prev) >= 0.0) {
                lo = prev;
                hi = t;
                break;
            }
            if curvature(&t) && t.f <= allowed {
                return done(&t, Outcome::Wolfe, evals);
            }
            if t.d >= 0.0 {
                lo = t;
                hi = prev;
                break;
            }
            if evals >= params.max_evals {
                lo = t;
                hi = t;
                break;
            }
            let width = t.a - prev.a;
            let next = cubic_min(&prev, &t)
                .unwrap_or(t.a + 4.0 * width)
                .clamp(t.a + width, t.a + 4.0 * width);
            prev = t;
            a = next;
        }

        // Zoom: `lo` has sufficient decrease and the lowest energy so far, and the minimiser
        // lies between `lo` and `hi`.
        while evals < params.max_evals {
            let (l, h) = (lo.a.min(hi.a), lo.a.max(hi.a));
            let w = h - l;
            if w <= f64::EPSILON * h {
                break;
            }
            // Interpolated trials are clamped (not rejected) to the middle 80% of the bracket:
            // rejecting them fell back to bisection, and a first bracket 1e14 times too long
            // (stiff random networks: 1/max force against curvatures up to 5e12) then took
            // more halvings than the evaluation budget; clamped, it shrinks 10x per trial.
            let inside = |t: f64| t.clamp(l + 0.1 * w, h - 0.1 * w);
            let mut a = 0.5 * (l + h);
            if hi.finite() && (hi.f - lo.f).abs() <= eps_f {
                // Values unresolved: secant on the slopes.
                if let Some(c) = secant_root(&lo, &hi).filter(|c| c.is_finite()) {
                    a = inside(c);
                }
            } else if hi.finite() {
                if let Some(c) = cubic_min(&lo, &hi).filter(|c| c.is_finite()) {
                    a = inside(c);
                } else if let Some(q) = quad_min(&lo, &hi).filter(|q| q.is_finite()) {
                    a = inside(q);
                }
            }
            let t = self.eval(p, x, dir, a);
            evals += 1;
            if !t.finite() {
                saw_nonfinite = true;
                hi = t;
                continue;
            }
            note(&t, &mut best);
            if !sufficient(&t) || diff(&t, &lo) >= 0.0 {
                hi = t;
            } else {
                if curvature(&t) && t.f <= allowed {
                    return done(&t, Outcome::Wolfe, evals);
                }
                if t.d * (hi.a - lo.a) >= 0.0 {
                    hi = lo;
                }
                lo = t;
            }
        }

        if let Some(b) = best {
            // Fall back to the best acceptable point (re-evaluated unless it is in the buffers).
            let t = if self.at == b.a {
                b
            } else {
                evals += 1;
                self.eval(p, x, dir, b.a)
            };
            if !t.finite() {
                return fail(Outcome::NonFinite, evals);
            }
            return done(&t, Outcome::Armijo, evals);
        }
        let outcome = if saw_nonfinite {
            Outcome::NonFinite
        } else {
            Outcome::NoDecrease
        };
        fail(outcome, evals)
    }
}

/// Zero of the secant through the slopes of two trials, if they differ.
fn secant_root(a: &Trial, b: &Trial) -> Option<f64> {
    let den = b.d - a.d;
    if den == 0.0 {
        return None;
    }
    let t = a.a - a.d * (b.a - a.a) / den;
    t.is_finite().then_some(t)
}

/// Minimiser of the cubic through two trials (values and slopes), if it exists and is finite.
fn cubic_min(a: &Trial, b: &Trial) -> Option<f64> {
    let h = b.a - a.a;
    if h == 0.0 {
        return None;
    }
    let d1 = a.d + b.d - 3.0 * (a.f - b.f) / (a.a - b.a);
    let disc = d1 * d1 - a.d * b.d;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let d2 = h.signum() * disc.sqrt();
    let den = b.d - a.d + 2.0 * d2;
    if den == 0.0 {
        return None;
    }
    let t = b.a - h * (b.d + d2 - d1) / den;
    t.is_finite().then_some(t)
}

/// Minimiser of the parabola through `a` (value and slope) and `b` (value), if convex.
fn quad_min(a: &Trial, b: &Trial) -> Option<f64> {
    let h = b.a - a.a;
    let curv = b.f - a.f - a.d * h;
    if curv.is_nan() || curv <= 0.0 {
        return None;
    }
    let t = a.a - a.d * h * h / (2.0 * curv);
    t.is_finite().then_some(t)
}

/// Counts evaluations, watches the budgets and assembles the [`Report`] the same way for
/// every first-order solver.
pub struct Run {
    solver: &'static str,
    start: Instant,
    pub evaluations: usize,
    pub iterations: usize,
    pub floor: f64,
    pub tol: f64,
    ftol: f64,
    max_iter: usize,
    max_seconds: f64,
    /// Lowest max force so far, and accepted steps since the last progress.
    best_fmax: f64,
    idle: usize,
}

/// Accepted steps in a row that neither lower the computed energy nor reach a new lowest max
/// force after which a run has stalled. Near a minimum the energy stops resolving before the
/// force does, so a step counts as progress if either improves.
pub const STALL_STEPS: usize = 100;

impl Run {
    /// Starts the clock and estimates the gradient floor at `x` (its evaluations are not
    /// counted: they are the same fixed overhead for every solver).
    pub fn start(
        solver: &'static str,
        p: &mut dyn Problem,
        x: &[f64],
        settings: &Settings,
    ) -> Self {
        let start = Instant::now();
        let floor = p.gradient_floor(x);
        Run {
            solver,
            start,
            evaluations: 0,
            iterations: 0,
            floor,
            tol: settings.effective_tol(floor),
            ftol: settings.ftol,
            max_iter: settings.max_iter,
            max_seconds: settings.max_seconds,
            best_fmax: f64::INFINITY,
            idle: 0,
        }
    }

    /// Records an accepted step (whether it lowered the energy, and the new max force);
    /// true once [`STALL_STEPS`] steps in a row made no progress.
    pub fn stalled(&mut self, decreased: bool, fmax: f64) -> bool {
        if decreased || fmax < self.best_fmax {
            self.idle = 0;
        } else {
            self.idle += 1;
        }
        self.best_fmax = self.best_fmax.min(fmax);
        self.idle >= STALL_STEPS
    }

    /// The reason to stop before the next iteration at a state of energy `f` and max force
    /// `fmax`, if any. Convergence takes precedence over the budgets.
    pub fn check(&self, f: f64, fmax: f64) -> Option<StopReason> {
        if !f.is_finite() || !fmax.is_finite() {
            Some(StopReason::NonFinite)
        } else if fmax <= self.tol {
            Some(StopReason::Converged)
        } else if self.iterations >= self.max_iter {
            Some(StopReason::MaxIterations)
        } else if self.start.elapsed().as_secs_f64() >= self.max_seconds {
            Some(StopReason::TimeLimit)
        } else {
            None
        }
    }

    /// The report for a final state of energy `f` and max force `fmax`.
    pub fn report(&self, reason: StopReason, f: f64, fmax: f64) -> Report {
        Report {
            solver: self.solver.to_string(),
            converged: reason.converged(),
            stop_reason: reason,
            iterations: self.iterations,
            evaluations: self.evaluations,
            hessian_evaluations: 0,
            factorizations: 0,
            energy: f,
            max_force: fmax,
            ftol: self.ftol,
            gradient_floor: self.floor,
            effective_tol: self.tol,
            seconds: self.start.elapsed().as_secs_f64(),
            unstable_start: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f(x) = sum c_i x_i^4 / 4 + x_i^2 / 2` — convex, non-quadratic.
    struct Quartic;
    impl Problem for Quartic {
        fn dim(&self) -> usize {
            2
        }
        fn energy(&mut self, x: &[f64]) -> f64 {
            x.iter().map(|v| 0.25 * v.powi(4) + 0.5 * v * v).sum()
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
            for (gi, v) in g.iter_mut().zip(x) {
                *gi = v.powi(3) + v;
            }
            self.energy(x)
        }
    }

    fn run(alpha0: f64, params: &WolfeParams) -> (SearchResult, Vec<f64>) {
        let mut p = Quartic;
        let x = [2.0, -1.0];
        let mut g = [0.0; 2];
        let f0 = p.gradient(&x, &mut g);
        let d = [-g[0], -g[1]];
        let dphi0 = dot(&g, &d);
        let mut ls = LineSearch::new(2);
        let r = ls.search(&mut p, &Line::new(&x, f0, &d, dphi0), alpha0, params);
        assert!(r.outcome.accepted());
        // The workspace holds the accepted point and its gradient.
        let mut g2 = [0.0; 2];
        assert_eq!(p.gradient(&ls.x, &mut g2), r.energy);
        assert_eq!(g2.to_vec(), ls.g);
        assert_eq!(dot(&g2, &d), r.dphi);
        assert!(r.energy <= f0 + params.c1 * r.alpha * dphi0);
        (r, ls.x.clone())
    }

    #[test]
    fn strong_wolfe_from_short_and_long_initial_steps() {
        for alpha0 in [1e-6, 1e-2, 0.1, 1.0, 10.0, 1e4] {
            for params in [WolfeParams::CG, WolfeParams::LBFGS] {
                let (r, _) = run(alpha0, &params);
                assert_eq!(r.outcome, Outcome::Wolfe, "alpha0 {alpha0}: {r:?}");
                // Strong curvature condition, against the slope at 0 of the start point.
                let g0 = [-(8.0 + 2.0), 2.0]; // -(x^3 + x) at (2, -1)
                let dphi0 = -(g0[0] * g0[0] + g0[1] * g0[1]);
                assert!(r.dphi.abs() <= -params.c2 * dphi0, "{r:?}");
            }
        }
    }

    #[test]
    fn not_descent_is_reported_without_evaluations() {
        let mut p = Quartic;
        let mut ls = LineSearch::new(2);
        let line = Line::new(&[1.0, 1.0], 1.5, &[1.0, 0.0], 2.0);
        let r = ls.search(&mut p, &line, 1.0, &WolfeParams::CG);
        assert_eq!(r.outcome, Outcome::NotDescent);
        assert_eq!(r.evaluations, 0);
    }

    /// Finite only inside the unit disc; the minimiser of the quadratic lies outside.
    struct Walled;
    impl Problem for Walled {
        fn dim(&self) -> usize {
            1
        }
        fn energy(&mut self, x: &[f64]) -> f64 {
            if x[0] > 1.0 {
                f64::NAN
            } else {
                (x[0] - 3.0).powi(2)
            }
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
            g[0] = 2.0 * (x[0] - 3.0);
            self.energy(x)
        }
    }

    #[test]
    fn non_finite_trials_are_backtracked() {
        let mut p = Walled;
        let mut ls = LineSearch::new(1);
        // Start at 0.9, direction +1, first trial far into the NaN region.
        let line = Line::new(&[0.9], 4.41, &[1.0], -4.2);
        let r = ls.search(&mut p, &line, 100.0, &WolfeParams::CG);
        assert!(r.outcome.accepted(), "{r:?}");
        assert!(ls.x[0] <= 1.0 && r.energy < 4.41);
        // At the wall itself nothing decreases.
        let f1 = p.energy(&[1.0]);
        let line = Line::new(&[1.0], f1, &[1.0], -4.0);
        let r = ls.search(&mut p, &line, 1.0, &WolfeParams::CG);
        assert_eq!(r.outcome, Outcome::NonFinite, "{r:?}");
    }
}
