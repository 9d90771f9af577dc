//! Limited-memory BFGS with a strong-Wolfe line search (`c2 = 0.9`), one of the first-order
//! alternatives to the paper's CG (docs/model.md, "Relaxation").
//!
//! The direction is `-H g` by the two-loop recursion over the last `m` pairs
//! `s = x_new - x_old`, `y = g_new - g_old`, with initial matrix `gamma I`,
//! `gamma = s.y / y.y` of the newest pair. A pair with `s.y <= eps |s| |y|` would break the
//! positive definiteness of `H` and is skipped. A direction that does not descend, or a failed
//! line search, clears the memory and retries along steepest descent once. Monotonicity (up to
//! the energy's round-off, [`super::linesearch::ENERGY_NOISE`]) and stall detection are as in
//! [`super::cg`].

use super::linesearch::{Line, LineSearch, Run, WolfeParams};
use super::{Problem, Report, Settings, StopReason};
use crate::error::Error;
use crate::numerics::{dot, max_abs};

/// Default number of stored pairs.
pub const DEFAULT_MEMORY: usize = 10;

pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
    solve(p, x, settings, DEFAULT_MEMORY)
}

/// L-BFGS keeping `m >= 1` pairs.
pub fn minimize_with_memory(
    p: &mut dyn Problem,
    x: &mut [f64],
    settings: &Settings,
    m: usize,
) -> Result<Report, Error> {
    if m == 0 {
        return Err(Error::invalid("lbfgs.memory", m, "must be at least 1"));
    }
    Ok(solve(p, x, settings, m))
}

fn solve(p: &mut dyn Problem, x: &mut [f64], settings: &Settings, m: usize) -> Report {
    let n = x.len();
    let mut run = Run::start("lbfgs", p, x, settings);
    let mut hist = History::new(n, m);
    let mut g = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut ls = LineSearch::new(n);
    let mut f = p.gradient(x, &mut g);
    run.evaluations += 1;
    let mut fmax = max_abs(&g);
    let reason = loop {
        if let Some(r) = run.check(f, fmax) {
            break r;
        }
        hist.direction(&g, &mut d);
        let mut dphi0 = dot(&g, &d);
        if dphi0.is_nan() || dphi0 >= 0.0 {
            hist.clear();
            hist.direction(&g, &mut d);
            dphi0 = dot(&g, &d);
        }
        let line = Line::new(x, f, &d, dphi0);
        let mut r = ls.search(p, &line, hist.alpha0(fmax), &WolfeParams::LBFGS);
        run.evaluations += r.evaluations;
        if !r.outcome.accepted() && hist.len > 0 {
            // A stale curvature model can point badly: retry once from steepest descent.
            hist.clear();
            hist.direction(&g, &mut d);
            dphi0 = dot(&g, &d);
            let line = Line::new(x, f, &d, dphi0);
            r = ls.search(p, &line, hist.alpha0(fmax), &WolfeParams::LBFGS);
            run.evaluations += r.evaluations;
        }
        if let Some(reason) = r.outcome.stop_reason() {
            break reason;
        }
        run.iterations += 1;
        let decreased = r.energy < f;
        hist.push(x, &ls.x, &g, &ls.g);
        x.copy_from_slice(&ls.x);
        std::mem::swap(&mut g, &mut ls.g);
        f = r.energy;
        fmax = max_abs(&g);
        if run.stalled(decreased, fmax) && fmax > run.tol {
            break StopReason::Stagnated;
        }
    };
    run.report(reason, f, fmax)
}

/// The last `m` pairs in a ring buffer, allocated once.
struct History {
    n: usize,
    m: usize,
    s: Vec<f64>,
    y: Vec<f64>,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    /// Slot of the newest pair, and how many are stored.
    head: usize,
    len: usize,
}

impl History {
    fn new(n: usize, m: usize) -> Self {
        History {
            n,
            m,
            s: vec![0.0; n * m],
            y: vec![0.0; n * m],
            rho: vec![0.0; m],
            alpha: vec![0.0; m],
            head: 0,
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    /// Stores the pair of the step `x0 -> x1` unless its curvature `s.y` is not safely
    /// positive.
    fn push(&mut self, x0: &[f64], x1: &[f64], g0: &[f64], g1: &[f64]) {
        let k = if self.len == 0 {
            0
        } else {
            (self.head + 1) % self.m
        };
        let range = k * self.n..(k + 1) * self.n;
        let (s, y) = (&mut self.s[range.clone()], &mut self.y[range]);
        for i in 0..self.n {
            s[i] = x1[i] - x0[i];
            y[i] = g1[i] - g0[i];
        }
        let sy = dot(s, y);
        let (ss, yy) = (dot(s, s), dot(y, y));
        if !sy.is_finite() || sy <= f64::EPSILON * (ss * yy).sqrt() {
            // Slot `k` held the oldest pair when the memory was full: it is gone now.
            if self.len == self.m {
                self.len -= 1;
            }
            return;
        }
        self.rho[k] = 1.0 / sy;
        self.head = k;
        self.len = (self.len + 1).min(self.m);
    }

    /// `d = -H g` by the two-loop recursion (`d = -g` with no pairs).
    fn direction(&mut self, g: &[f64], d: &mut [f64]) {
        for (di, gi) in d.iter_mut().zip(g) {
            *di = -gi;
        }
        if self.len == 0 {
            return;
        }
        let n = self.n;
        // Newest to oldest.
        for j in 0..self.len {
            let k = (self.head + self.m - j) % self.m;
            let (s, y) = (&self.s[k * n..(k + 1) * n], &self.y[k * n..(k + 1) * n]);
            let a = self.rho[k] * dot(s, d);
            self.alpha[k] = a;
            for (di, yi) in d.iter_mut().zip(y) {
                *di -= a * yi;
            }
        }
        let (s, y) = (
            &self.s[self.head * n..(self.head + 1) * n],
            &self.y[self.head * n..(self.head + 1) * n],
        );
        let gamma = dot(s, y) / dot(y, y);
        for di in d.iter_mut() {
            *di *= gamma;
        }
        // Oldest to newest.
        for j in (0..self.len).rev() {
            let k = (self.head + self.m - j) % self.m;
            let (s, y) = (&self.s[k * n..(k + 1) * n], &self.y[k * n..(k + 1) * n]);
            let b = self.rho[k] * dot(y, d);
            let a = self.alpha[k];
            for (di, si) in d.iter_mut().zip(s) {
                *di += (a - b) * si;
            }
        }
    }

    /// Initial step: the quasi-Newton step itself once there is a curvature model, otherwise
    /// a steepest-descent step of at most 1 in the largest component.
    fn alpha0(&self, fmax: f64) -> f64 {
        if self.len > 0 {
            1.0
        } else {
            (1.0 / fmax).min(1.0)
        }
    }
}
