//! The default minimiser: Newton's method on the sparse Hessian with a modified `LDL^T`
//! ([`super::ldlt`]) and a backtracking line search (issue 3; MODEL.md only asks for a relaxed
//! state, the method is ours).
//!
//! Each iteration factorises `H(x)` as `P^T L B L^T P` (Bunch-Kaufman inside supernodes, or
//! unpivoted `LDL^T`, see [`PivotRule`]), replaces the pivots (eigenvalues of the 1x1 and 2x2
//! blocks of `B`) by their magnitude, giving a positive definite `M` that equals `H` where `H` is
//! positive definite, and searches along `s = -M^{-1} g`:
//! - first the full step `alpha = 1`; Armijo sufficient decrease, else safeguarded quadratic
//!   backtracking;
//! - when the Hessian was indefinite and the full step was accepted, it is **extrapolated**
//!   (`alpha = 2, 4, ...` while the energy keeps falling): near a saddle the flipped step only
//!   mirrors the distance to the saddle, and doubling it escapes faster (counted in
//!   [`NewtonStats::extrapolated`]); optionally ([`NewtonOptions::split_negative`]) the step is
//!   instead split into its positive- and negative-curvature parts, searched one after the
//!   other with their own lengths;
//! - when the predicted decrease `-g.s/2` is below what the energy can resolve,
//!   `16 eps |E|` (the last iterations of a converging run), a step that lowers the max force
//!   and changes the energy by no more than that resolution is accepted instead of the Armijo
//!   test, which rounding cannot pass there. So accepted energies never increase by more than
//!   `16 eps |E|`, and never at all outside that regime.
//!
//! - a run that stalls on an indefinite Hessian (a saddle within rounding, where the modified
//!   step only doubles the unstable component per factorisation) steps out along the most
//!   negative pivot's direction instead of stopping ([`escape_saddle`]).
//!
//! The symbolic analysis is cached in a [`NewtonSolver`] and reused while the Hessian pattern
//! stays the same, across iterations and across calls (e.g. strain steps). The free function
//! [`minimize`] keeps one `NewtonSolver` per thread (a `thread_local`), so the dispatcher gets
//! the reuse without a handle; callers that want explicit control or statistics own a
//! `NewtonSolver`. The cache does not change results: the analysis is deterministic (our nested
//! dissection or faer's AMD, no randomness) and every factorisation runs sequentially
//! (`Par::Seq`). The ordering does change results, as any change of the path does in a glassy
//! landscape: it decides which pivots get modified.
//!
//! Optionally ([`NewtonOptions::reuse_iterations`]) a positive definite factorisation is reused
//! as the preconditioner of CG on the next Newton systems (inexact Newton, forcing term
//! `min(0.5, |g|^(1/2))`), refactorising only when CG meets negative curvature or does not
//! converge. Off by default: measured no faster on triangular networks (issue 3 report).

use super::ldlt::{Inertia, ModifiedLdlt, Ordering, PivotRule};
use super::{Problem, Report, Settings, StopReason};
use crate::numerics::max_abs;
use std::cell::RefCell;
use std::time::Instant;

/// Newton-specific knobs (the stopping criteria are the common [`Settings`]).
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Armijo constant: accept when `E(x + a s) <= E(x) + c1 a g.s`.
    pub c1: f64,
    /// Backtracking steps before the line search fails.
    pub max_backtracks: usize,
    /// Doublings of an accepted full step on an indefinite Hessian (0: off).
    pub max_extrapolations: usize,
    /// Pivot floor relative to the largest diagonal entry of `H`. Must sit far below the
    /// softest physical curvature: on random `eta = 47` (`max |diag H| ~ 5e12` from the
    /// shortest segments) 1e-12 raised 1150 soft positive pivots (down to 0.06) to 5.5 and
    /// made Newton converge linearly (339 iterations for the increment `0 -> 0.005`, 4 with
    /// 1e-18; the 0.005..0.05 sweep 130 s -> 9 s). On triangular networks 1e-12 to 1e-4
    /// measured alike.
    pub rel_pivot_floor: f64,
    /// Iterations without any decrease of energy or max force before `Stagnated`.
    pub stall_iterations: usize,
    /// Consecutive full steps on a positive definite Hessian whose predicted decrease is below
    /// the energy's resolution before `Resolved` (0: off). On random networks the max force
    /// then hovers at 5e-6..2e-5 (the ill-conditioned solve's rounding; the position-rounding
    /// floor estimate is 5e-9): measured on a 3D `eta = 47` increment, 40 of 142 iterations.
    pub resolved_iterations: usize,
    pub pivot_rule: PivotRule,
    pub ordering: Ordering,
    /// Preconditioned CG iterations allowed with the last positive definite factorisation
    /// before refactorising (0: always refactorise).
    pub reuse_iterations: usize,
    /// Floor of negative pivot magnitudes relative to `max |diag H|` (0: only
    /// `rel_pivot_floor`), see [`ModifiedLdlt::neg_rel_floor`].
    pub neg_pivot_floor: f64,
    /// Chord steps: after each factorisation, up to this many further steps
    /// `s = -M^{-1} g(x_new)` with the same factor (a solve instead of a factorisation);
    /// a chord step whose line search fails is dropped and the Hessian refactorised.
    pub chord_steps: usize,
    /// Trust region in factor coordinates instead of the line search (Bunch-Kaufman only),
    /// see [`trust_search`]. Off: measured slower than the line search with extrapolation on
    /// random `eta = 47` (problem (c): 336 vs 147 iterations; (a): 12 vs 10).
    pub trust_region: bool,
    /// In the trust region, negative-curvature directions step to the boundary.
    pub negative_to_boundary: bool,
    /// Radius factor after a rejected trial step.
    pub trust_shrink: f64,
    /// Radius factor after a clipped step whose decrease matched the model to a ratio above
    /// `trust_good`.
    pub trust_grow: f64,
    pub trust_good: f64,
    /// On an indefinite Hessian, search the positive- and negative-curvature parts of the
    /// modified step one after the other, each with its own step length (Bunch-Kaufman only,
    /// see [`ModifiedLdlt::split_step`]; no extrapolation then): one shared length is set by
    /// whichever part overshoots most, measured 1e2-1e4 too long right after an affine strain
    /// step, which stalls the other part too. Measured (issue 3 problems, iterations, on vs
    /// off, `wrinkling-7`): (a) 7 / 7, (b) 26 / 32, (c) 115 / 129, (d) 150 / 200 but to a
    /// minimum 0.64% higher, (e) 38 / 60. Off by default: not a clear gain. (Under the
    /// harmonic model, before the compression barrier, it collapsed a half-bond to
    /// `|b|/l0 = 2.4e-8` from the preparation of problem (b), a state 18% below the minimum.)
    pub split_negative: bool,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            c1: 1e-4,
            max_backtracks: 60,
            max_extrapolations: 10,
            rel_pivot_floor: 1e-18,
            stall_iterations: 20,
            resolved_iterations: 3,
            pivot_rule: PivotRule::default(),
            ordering: Ordering::default(),
            reuse_iterations: 0,
            neg_pivot_floor: 0.0,
            // 2 measured faster on problem (c) (73 s converged vs > 120 s); not yet the
            // default: the test suite has not been run with it.
            chord_steps: 0,
            trust_region: false,
            negative_to_boundary: false,
            trust_shrink: 0.25,
            trust_grow: 2.0,
            trust_good: 0.75,
            split_negative: false,
        }
    }
}

impl NewtonOptions {
    /// Gives `ldlt` these options' pivot modification (floors, negative-curvature handling).
    pub fn set_floors(&self, ldlt: &mut ModifiedLdlt) {
        ldlt.rel_floor = self.rel_pivot_floor;
        ldlt.neg_rel_floor = self.neg_pivot_floor;
        ldlt.neg_to_boundary = self.negative_to_boundary;
    }
}

/// Cumulative work counters of a [`NewtonSolver`] (over all its calls).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NewtonStats {
    /// Symbolic analyses (one per new pattern).
    pub analyses: usize,
    pub factorizations: usize,
    pub analysis_seconds: f64,
    pub factor_seconds: f64,
    pub solve_seconds: f64,
    pub hessian_seconds: f64,
    /// Entries of `L` of the current analysis.
    pub nnz_l: usize,
    /// Factorisations that found negative pivots.
    pub indefinite: usize,
    /// Calls that switched from Bunch-Kaufman to the regularised unpivoted rule after a
    /// breakdown (e.g. an exactly zero pivot).
    pub fallbacks: usize,
    /// Newton systems solved by preconditioned CG with an old factorisation.
    pub reused: usize,
    /// Accepted chord steps (old factorisation, new gradient).
    pub chords: usize,
    /// Accepted extrapolated steps (`alpha > 1`).
    pub extrapolated: usize,
    /// Steps out of a saddle along negative curvature (see [`escape_saddle`]).
    pub escapes: usize,
    /// Inertia of the last factorisation.
    pub last_inertia: Inertia,
}

/// One accepted iterate, for observers (tests, logs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterate {
    pub iteration: usize,
    pub energy: f64,
    pub max_force: f64,
    /// Step length along the Newton direction.
    pub alpha: f64,
    /// Negative pivots of the factorisation that produced the step.
    pub negative_pivots: usize,
    /// Largest component of the accepted step `alpha s`, and its index.
    pub step_max: f64,
    pub step_dof: usize,
    /// Energy evaluations of this iteration's line search.
    pub evaluations: usize,
}

/// A Newton minimiser that keeps the symbolic factorisation of the last Hessian pattern.
#[derive(Default)]
pub struct NewtonSolver {
    pub options: NewtonOptions,
    ldlt: Option<ModifiedLdlt>,
    /// The cached numeric factorisation is of a positive definite Hessian (no pivot modified),
    /// so it may precondition the next Newton systems.
    pd_factor: bool,
    pub stats: NewtonStats,
}

thread_local! {
    static SOLVER: RefCell<NewtonSolver> = RefCell::new(NewtonSolver::default());
}

/// Minimises `p` from `x` in place with this thread's cached [`NewtonSolver`].
/// A nested call on the same thread (a problem that itself minimises) gets a fresh solver.
pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
    SOLVER.with(|s| match s.try_borrow_mut() {
        Ok(mut solver) => solver.minimize(p, x, settings),
        Err(_) => NewtonSolver::default().minimize(p, x, settings),
    })
}

struct Outcome {
    reason: StopReason,
    iterations: usize,
    evaluations: usize,
    hessian_evaluations: usize,
    factorizations: usize,
}

impl NewtonSolver {
    pub fn new(options: NewtonOptions) -> Self {
        NewtonSolver {
            options,
            ..Default::default()
        }
    }

    /// Entries of `L` of the cached analysis (0 before the first call).
    pub fn nnz_l(&self) -> usize {
        self.ldlt.as_ref().map_or(0, |l| l.nnz_l())
    }

    pub fn minimize(&mut self, p: &mut dyn Problem, x: &mut [f64], settings: &Settings) -> Report {
        self.minimize_observed(p, x, settings, &mut |_| {})
    }

    /// As [`NewtonSolver::minimize`], calling `observe` at the start point (iteration 0) and at
    /// every accepted iterate.
    pub fn minimize_observed(
        &mut self,
        p: &mut dyn Problem,
        x: &mut [f64],
        settings: &Settings,
        observe: &mut dyn FnMut(&Iterate),
    ) -> Report {
        let start = Instant::now();
        let floor = p.gradient_floor(x);
        let tol = settings.effective_tol(floor);
        let mut g = vec![0.0; x.len()];
        let (mut out, energy) = self.run(p, x, &mut g, settings, tol, start, observe);
        // The floor is a property of the state: one estimated at the start (an affine state,
        // say) can be far below the floor at the minimum, where folded short segments amplify
        // the rounding (issue 3). A run that stalls is judged against the floor where it ended.
        let (mut floor, mut tol) = (floor, tol);
        if matches!(
            out.reason,
            StopReason::Stagnated | StopReason::LineSearchFailed
        ) {
            let end_floor = p.gradient_floor(x);
            if end_floor > floor {
                floor = end_floor;
                tol = settings.effective_tol(floor);
                if max_abs(&g) <= tol {
                    out.reason = StopReason::Converged;
                }
            }
        }
        Report {
            solver: "newton".into(),
            converged: out.reason.converged(),
            stop_reason: out.reason,
            iterations: out.iterations,
            evaluations: out.evaluations,
            hessian_evaluations: out.hessian_evaluations,
            factorizations: out.factorizations,
            energy,
            max_force: max_abs(&g),
            ftol: settings.ftol,
            gradient_floor: floor,
            effective_tol: tol,
            seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// The iteration; leaves `x` at the last accepted iterate and `g` its gradient, and returns
    /// its energy.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        p: &mut dyn Problem,
        x: &mut [f64],
        g: &mut [f64],
        settings: &Settings,
        tol: f64,
        start: Instant,
        observe: &mut dyn FnMut(&Iterate),
    ) -> (Outcome, f64) {
        let n = x.len();
        let mut opt = self.options.clone();
        if let Some(ordering) = settings.ordering {
            opt.ordering = ordering;
        }
        let mut out = Outcome {
            reason: StopReason::MaxIterations,
            iterations: 0,
            evaluations: 1,
            hessian_evaluations: 0,
            factorizations: 0,
        };
        let mut e = p.gradient(x, g);
        let mut fmax = max_abs(g);
        observe(&Iterate {
            iteration: 0,
            energy: e,
            max_force: fmax,
            alpha: 0.0,
            negative_pivots: 0,
            step_max: 0.0,
            step_dof: 0,
            evaluations: 1,
        });
        let mut s = vec![0.0; n];
        let mut xt = vec![0.0; n];
        let mut gt = vec![0.0; n];
        let mut best = (e, fmax);
        let mut pcg_work = PcgWork::default();
        let mut stalled = 0usize;
        let mut resolved = 0usize;
        let mut chords_left = 0usize;
        // Saddle escapes of this run (a per-run budget: the solver outlives runs).
        let mut escapes = 0usize;
        let mut tr = Trust {
            delta: f64::INFINITY,
            w: vec![0.0; n],
            z: vec![0.0; n],
        };
        let mut split = Split::default();
        // Negative pivots of the last factorisation of this run (`confirm_minimum`).
        let mut last_negative: Option<usize> = None;
        loop {
            if !e.is_finite() || !fmax.is_finite() {
                out.reason = StopReason::NonFinite;
                break;
            }
            if fmax <= settings.ftol && (!settings.confirm_minimum || last_negative == Some(0)) {
                out.reason = StopReason::Converged;
                break;
            }
            // Between `ftol` and the floor-relaxed `tol` the force is within rounding of zero,
            // which says nothing about a soft mode: near a wrinkling threshold an affine
            // increment leaves forces of 6e-5 against a tolerance of 3e-4, and accepting them
            // froze the amplitude over five increments. The Newton step decides (below).
            let confirm = fmax <= tol;
            if out.iterations >= settings.max_iter {
                out.reason = StopReason::MaxIterations;
                break;
            }
            if start.elapsed().as_secs_f64() >= settings.max_seconds {
                out.reason = StopReason::TimeLimit;
                break;
            }
            if chords_left > 0 && self.ldlt.as_ref().is_some_and(|l| l.is_factored()) {
                chords_left -= 1;
                let ldlt = self.ldlt.as_mut().expect("checked");
                for (si, gi) in s.iter_mut().zip(g.iter()) {
                    *si = -gi;
                }
                let t = Instant::now();
                ldlt.solve_in_place(&mut s);
                self.stats.solve_seconds += t.elapsed().as_secs_f64();
                let slope = crate::numerics::sum(s.iter().zip(g.iter()).map(|(a, b)| a * b));
                if slope.is_finite() && slope < 0.0 {
                    let ls = line_search(p, x, &s, e, fmax, slope, &opt, &mut xt, &mut gt);
                    out.evaluations += ls.1;
                    if let Some((alpha, et)) = ls.0 {
                        self.stats.chords += 1;
                        x.copy_from_slice(&xt);
                        g.copy_from_slice(&gt);
                        out.iterations += 1;
                        e = et;
                        fmax = max_abs(g);
                        let (step_max, step_dof) = largest(&s, alpha);
                        observe(&Iterate {
                            iteration: out.iterations,
                            energy: e,
                            max_force: fmax,
                            alpha,
                            negative_pivots: 0,
                            step_max,
                            step_dof,
                            evaluations: ls.1,
                        });
                        if e < best.0 || fmax < best.1 {
                            best = (best.0.min(e), best.1.min(fmax));
                            stalled = 0;
                        }
                        continue;
                    }
                }
                chords_left = 0;
            }
            // Newton direction from the modified factorisation.
            let t0 = Instant::now();
            let Some(h) = p.hessian(x) else {
                out.reason = StopReason::LinearAlgebra;
                break;
            };
            out.hessian_evaluations += 1;
            let t1 = Instant::now();
            self.stats.hessian_seconds += (t1 - t0).as_secs_f64();
            if !self
                .ldlt
                .as_ref()
                .is_some_and(|l| l.matches(h, opt.pivot_rule, opt.ordering))
            {
                match ModifiedLdlt::analyse_with(h, opt.pivot_rule, opt.ordering) {
                    Ok(l) => {
                        self.pd_factor = false;
                        self.stats.analyses += 1;
                        self.stats.nnz_l = l.nnz_l();
                        self.ldlt = Some(l);
                    }
                    Err(_) => {
                        self.ldlt = None;
                        out.reason = StopReason::LinearAlgebra;
                        break;
                    }
                }
                self.stats.analysis_seconds += t1.elapsed().as_secs_f64();
            }
            let ldlt = self.ldlt.as_mut().expect("analysed above");
            opt.set_floors(ldlt);
            // Inexact Newton with the last positive definite factorisation as preconditioner.
            let t2 = Instant::now();
            let mut reused = false;
            if opt.reuse_iterations > 0 && self.pd_factor {
                let forcing = (l2(g).sqrt()).min(0.5);
                reused = pcg(
                    h,
                    ldlt,
                    g,
                    &mut s,
                    forcing,
                    opt.reuse_iterations,
                    &mut pcg_work,
                );
                self.stats.solve_seconds += t2.elapsed().as_secs_f64();
                if reused {
                    self.stats.reused += 1;
                }
            }
            let inertia = if reused {
                self.stats.last_inertia
            } else {
                let t2 = Instant::now();
                let inertia = match ldlt.factorize(h) {
                    Ok(i) => i,
                    Err(_) => {
                        self.pd_factor = false;
                        out.reason = StopReason::LinearAlgebra;
                        break;
                    }
                };
                out.factorizations += 1;
                self.stats.factorizations += 1;
                self.stats.last_inertia = inertia;
                self.pd_factor = inertia.negative == 0 && inertia.floored == 0;
                if inertia.negative > 0 {
                    self.stats.indefinite += 1;
                }
                let t3 = Instant::now();
                self.stats.factor_seconds += (t3 - t2).as_secs_f64();
                for (si, gi) in s.iter_mut().zip(g.iter()) {
                    *si = -gi;
                }
                ldlt.solve_in_place(&mut s);
                self.stats.solve_seconds += t3.elapsed().as_secs_f64();
                inertia
            };
            last_negative = Some(inertia.negative);
            let slope = crate::numerics::sum(s.iter().zip(g.iter()).map(|(a, b)| a * b));
            if slope.is_nan() || slope >= 0.0 {
                // M is positive definite, so only a breakdown of the arithmetic lands here: a
                // zero 1x1 pivot of Bunch-Kaufman (its column is divided by it), say. The
                // unpivoted rule regularises such pivots, so retry this iteration with it.
                self.pd_factor = false;
                if reused {
                    continue;
                }
                if opt.pivot_rule == PivotRule::BunchKaufman {
                    opt.pivot_rule = PivotRule::Flip;
                    self.stats.fallbacks += 1;
                    continue;
                }
                out.reason = StopReason::LinearAlgebra;
                break;
            }
            let noisy = -0.5 * slope <= resolution(e);
            if confirm && noisy && inertia.negative == 0 && !reused {
                out.reason = StopReason::Converged;
                break;
            }
            let trust = opt.trust_region && !reused && ldlt.can_split();
            let split_now =
                opt.split_negative && !trust && !reused && inertia.negative > 0 && ldlt.can_split();
            let ls = if trust {
                let t = Instant::now();
                ldlt.forward(g, &mut tr.w);
                self.stats.solve_seconds += t.elapsed().as_secs_f64();
                trust_search(p, ldlt, x, e, fmax, &opt, &mut tr, &mut s, &mut xt, &mut gt)
            } else if split_now {
                let t = Instant::now();
                split.directions(ldlt, g);
                self.stats.solve_seconds += t.elapsed().as_secs_f64();
                split.search(p, x, g, e, fmax, &opt, &mut s, &mut xt, &mut gt)
            } else {
                line_search(p, x, &s, e, fmax, slope, &opt, &mut xt, &mut gt)
            };
            out.evaluations += ls.1;
            let Some((mut alpha, mut et)) = ls.0 else {
                out.reason = StopReason::LineSearchFailed;
                break;
            };
            chords_left = opt.chord_steps;
            // Swap the accepted trial in: x <- xt, g <- gt.
            x.copy_from_slice(&xt);
            g.copy_from_slice(&gt);
            // Extrapolation out of a saddle region.
            if !trust && !split_now && alpha == 1.0 && inertia.negative > 0 && !noisy {
                for _ in 0..opt.max_extrapolations {
                    if start.elapsed().as_secs_f64() >= settings.max_seconds {
                        break;
                    }
                    let a2 = 2.0 * alpha;
                    // x currently sits at x0 + alpha s; step on by alpha s more.
                    axpy(&mut xt, x, alpha, &s);
                    let e2 = p.gradient(&xt, &mut gt);
                    out.evaluations += 1;
                    if e2.is_finite() && e2 < et {
                        alpha = a2;
                        et = e2;
                        x.copy_from_slice(&xt);
                        g.copy_from_slice(&gt);
                        self.stats.extrapolated += 1;
                    } else {
                        break;
                    }
                }
            }
            out.iterations += 1;
            e = et;
            fmax = max_abs(g);
            let pd = inertia.negative == 0 && inertia.floored == 0;
            resolved = if pd && noisy && alpha == 1.0 {
                resolved + 1
            } else {
                0
            };
            let (step_max, step_dof) = largest(&s, alpha);
            observe(&Iterate {
                iteration: out.iterations,
                energy: e,
                max_force: fmax,
                alpha,
                negative_pivots: inertia.negative,
                step_max,
                step_dof,
                evaluations: ls.1,
            });
            if e < best.0 || fmax < best.1 {
                best = (best.0.min(e), best.1.min(fmax));
                stalled = 0;
            } else {
                stalled += 1;
                if stalled >= opt.stall_iterations {
                    // Stalled on an indefinite Hessian: a saddle within rounding, which the
                    // modified step leaves only by doubling the unstable component once per
                    // factorisation. Step along the negative curvature instead. (Only here, so
                    // every run that did not end stagnated takes the same path as before.)
                    let esc = (inertia.negative > 0 && escapes < MAX_ESCAPES).then(|| {
                        let ldlt = self.ldlt.as_mut().expect("factorised above");
                        escape_saddle(p, ldlt, x, g, e, &mut xt, &mut gt)
                    });
                    let (esc, evals) = esc.unwrap_or((None, 0));
                    out.evaluations += evals;
                    if let Some(step) = esc {
                        out.iterations += 1;
                        self.stats.escapes += 1;
                        escapes += 1;
                        e = step.energy;
                        fmax = max_abs(g);
                        observe(&Iterate {
                            iteration: out.iterations,
                            energy: e,
                            max_force: fmax,
                            alpha: step.alpha,
                            negative_pivots: inertia.negative,
                            step_max: step.step_max,
                            step_dof: step.step_dof,
                            evaluations: evals,
                        });
                        best = (best.0.min(e), best.1.min(fmax));
                        stalled = 0;
                        continue;
                    }
                    out.reason = StopReason::Stagnated;
                    break;
                }
            }
            if opt.resolved_iterations > 0 && resolved >= opt.resolved_iterations && fmax > tol {
                out.reason = StopReason::Resolved;
                break;
            }
        }
        (out, e)
    }
}

#[derive(Default)]
struct PcgWork {
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    hp: Vec<f64>,
}

fn l2(v: &[f64]) -> f64 {
    crate::numerics::sum(v.iter().map(|a| a * a)).sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    crate::numerics::sum(a.iter().zip(b).map(|(x, y)| x * y))
}

/// Solves `H s = -g` to relative residual `forcing` by CG preconditioned with the cached
/// factorisation, in at most `max_iter` iterations. `false` (and `s` unusable) on negative
/// curvature or no convergence: then the caller refactorises.
#[allow(clippy::too_many_arguments)]
fn pcg(
    h: &crate::sparse::SymCsc,
    m: &mut ModifiedLdlt,
    g: &[f64],
    s: &mut [f64],
    forcing: f64,
    max_iter: usize,
    w: &mut PcgWork,
) -> bool {
    let n = g.len();
    w.r.resize(n, 0.0);
    w.z.resize(n, 0.0);
    w.p.resize(n, 0.0);
    w.hp.resize(n, 0.0);
    s.iter_mut().for_each(|v| *v = 0.0);
    for (r, gi) in w.r.iter_mut().zip(g) {
        *r = -gi;
    }
    let target = forcing * l2(g);
    w.z.copy_from_slice(&w.r);
    m.solve_in_place(&mut w.z);
    w.p.copy_from_slice(&w.z);
    let mut rz = dot(&w.r, &w.z);
    for _ in 0..max_iter {
        h.mul_vec(&w.p, &mut w.hp);
        let php = dot(&w.p, &w.hp);
        if php.is_nan() || php <= 0.0 || rz.is_nan() || rz <= 0.0 {
            return false;
        }
        let a = rz / php;
        for (sk, pk) in s.iter_mut().zip(&w.p) {
            *sk += a * pk;
        }
        for (rk, hk) in w.r.iter_mut().zip(&w.hp) {
            *rk -= a * hk;
        }
        if l2(&w.r) <= target {
            return true;
        }
        w.z.copy_from_slice(&w.r);
        m.solve_in_place(&mut w.z);
        let rz_new = dot(&w.r, &w.z);
        let beta = rz_new / rz;
        rz = rz_new;
        for (pk, zk) in w.p.iter_mut().zip(&w.z) {
            *pk = zk + beta * *pk;
        }
    }
    false
}

/// Saddle escapes per run before a stall is final.
const MAX_ESCAPES: usize = 100;

/// An accepted [`escape_saddle`] step: its length along the direction, the energy reached,
/// and its largest component with that component's index.
struct Escape {
    alpha: f64,
    energy: f64,
    step_max: f64,
    step_dof: usize,
}

/// One step from a saddle along the most negative eigen-direction `d` of the last
/// factorisation (Bunch-Kaufman only): first the length whose predicted decrease
/// `|lambda| a^2 / 2` is 1e4 times the energy's resolution (halved while that does not lower
/// the energy), then doubled while the energy keeps falling: energy evaluations instead of
/// the one factorisation per doubling the modified step takes. Returns the step, with `x`
/// and `g` moved there, or `None` (and `x`, `g` untouched); and the evaluations made.
/// Measured on the one stagnated paper sweep (random `eta = 32` seed 3, planar,
/// 0.07 -> 0.08): the modified step grew the unstable component from 7e-16 to 7e-10 over 21
/// factorisations, energy unchanged in 13 digits, and stopped as stagnated.
fn escape_saddle(
    p: &mut dyn Problem,
    ldlt: &mut ModifiedLdlt,
    x: &mut [f64],
    g: &mut [f64],
    e: f64,
    xt: &mut [f64],
    gt: &mut [f64],
) -> (Option<Escape>, usize) {
    if !ldlt.can_split() {
        return (None, 0);
    }
    let n = x.len();
    let (mut w, mut z, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    ldlt.forward(g, &mut w);
    let Some(lambda) = ldlt.most_negative_direction(&w, &mut z) else {
        return (None, 0);
    };
    ldlt.backward(&mut z, &mut d);
    let mut evals = 0;
    let mut trial = |a: f64, xt: &mut [f64]| {
        axpy(xt, x, a, &d);
        evals += 1;
        p.energy(xt)
    };
    let mut a = (2e4 * resolution(e) / -lambda).sqrt();
    let mut best = None;
    for _ in 0..20 {
        let et = trial(a, xt);
        if et.is_finite() && et < e {
            best = Some((a, et));
            break;
        }
        a *= 0.5;
    }
    let Some((mut a, mut eb)) = best else {
        return (None, evals);
    };
    for _ in 0..60 {
        let et = trial(2.0 * a, xt);
        if !(et.is_finite() && et < eb) {
            break;
        }
        a *= 2.0;
        eb = et;
    }
    axpy(xt, x, a, &d);
    let energy = p.gradient(xt, gt);
    x.copy_from_slice(xt);
    g.copy_from_slice(gt);
    let (step_max, step_dof) = largest(&d, a);
    let step = Escape {
        alpha: a,
        energy,
        step_max,
        step_dof,
    };
    (Some(step), evals + 1)
}

/// Energy changes below this cannot be resolved.
fn resolution(e: f64) -> f64 {
    16.0 * f64::EPSILON * e.abs().max(f64::MIN_POSITIVE)
}

/// Backtracking from the full step along `s` (slope `g.s < 0`): Armijo, or within the
/// energy's resolution with a lower max force when the predicted decrease is below it.
/// Returns the accepted `(alpha, E)` with `xt`, `gt` its point and gradient, and the number of
/// evaluations.
#[allow(clippy::too_many_arguments)]
fn line_search(
    p: &mut dyn Problem,
    x: &[f64],
    s: &[f64],
    e: f64,
    fmax: f64,
    slope: f64,
    opt: &NewtonOptions,
    xt: &mut [f64],
    gt: &mut [f64],
) -> (Option<(f64, f64)>, usize) {
    let res = resolution(e);
    let noisy = -0.5 * slope <= res;
    let mut alpha = 1.0;
    let mut evals = 0;
    for _ in 0..=opt.max_backtracks {
        axpy(xt, x, alpha, s);
        let et = p.gradient(xt, gt);
        evals += 1;
        if et.is_finite() {
            let armijo = et <= e + opt.c1 * alpha * slope;
            let tiny = noisy && et <= e + res && max_abs(gt) < fmax;
            if armijo || tiny {
                return (Some((alpha, et)), evals);
            }
            let curv = et - e - slope * alpha;
            let next = if curv > 0.0 {
                -slope * alpha * alpha / (2.0 * curv)
            } else {
                0.5 * alpha
            };
            alpha = next.clamp(0.1 * alpha, 0.5 * alpha);
        } else {
            alpha *= 0.1;
        }
    }
    (None, evals)
}

/// The two parts of a modified step on an indefinite Hessian ([`NewtonOptions::split_negative`]).
#[derive(Default)]
struct Split {
    w: Vec<f64>,
    z_pos: Vec<f64>,
    z_neg: Vec<f64>,
    pos: Vec<f64>,
    neg: Vec<f64>,
    x1: Vec<f64>,
    g1: Vec<f64>,
}

impl Split {
    fn directions(&mut self, ldlt: &mut ModifiedLdlt, g: &[f64]) {
        let n = g.len();
        for v in [
            &mut self.w,
            &mut self.z_pos,
            &mut self.z_neg,
            &mut self.pos,
            &mut self.neg,
        ] {
            v.resize(n, 0.0);
        }
        ldlt.forward(g, &mut self.w);
        ldlt.split_step(&self.w, &mut self.z_pos, &mut self.z_neg);
        ldlt.backward(&mut self.z_pos, &mut self.pos);
        ldlt.backward(&mut self.z_neg, &mut self.neg);
    }

    /// Line search along the positive part from `x`, then along the negative part from there;
    /// either may be skipped (not a descent direction, or no acceptable length). Leaves the
    /// accepted point in `xt`, `gt` and the combined step in `s`, and returns `(1, E)` like
    /// [`line_search`] (`s` already holds the lengths).
    #[allow(clippy::too_many_arguments)]
    fn search(
        &mut self,
        p: &mut dyn Problem,
        x: &[f64],
        g: &[f64],
        e: f64,
        fmax: f64,
        opt: &NewtonOptions,
        s: &mut [f64],
        xt: &mut [f64],
        gt: &mut [f64],
    ) -> (Option<(f64, f64)>, usize) {
        self.x1.clear();
        self.x1.extend_from_slice(x);
        self.g1.clear();
        self.g1.extend_from_slice(g);
        let (mut e1, mut f1, mut evals, mut moved) = (e, fmax, 0, false);
        s.fill(0.0);
        for part in [&self.pos, &self.neg] {
            let slope = dot(part, &self.g1);
            if slope.is_nan() || slope >= 0.0 {
                continue;
            }
            let (found, k) = line_search(p, &self.x1, part, e1, f1, slope, opt, xt, gt);
            evals += k;
            let Some((alpha, et)) = found else {
                continue;
            };
            for (si, di) in s.iter_mut().zip(part.iter()) {
                *si += alpha * di;
            }
            self.x1.copy_from_slice(xt);
            self.g1.copy_from_slice(gt);
            (e1, f1, moved) = (et, max_abs(gt), true);
        }
        if !moved {
            return (None, evals);
        }
        xt.copy_from_slice(&self.x1);
        gt.copy_from_slice(&self.g1);
        (Some((1.0, e1)), evals)
    }
}

/// State of the trust region in factor coordinates (see [`trust_search`]).
struct Trust {
    /// Radius: the bound on every `|z_j|` (infinite until a step fails).
    delta: f64,
    /// `L^{-1} P g` of the current iterate.
    w: Vec<f64>,
    z: Vec<f64>,
}

/// Trust-region step on the factorisation `H = P^T L B L^T P`: in the coordinates
/// `z = L^T P s` the quadratic model of `H` is block diagonal, so each eigen-direction of each
/// pivot block takes its modified Newton component clipped to the radius (see
/// [`ModifiedLdlt::box_step`]). Unlike backtracking along one direction, a failed step shrinks
/// only the components that exceed the new radius: a soft mode whose flipped or tiny pivot
/// asks for a huge move is clipped while the well-modelled rest keeps its full Newton step.
/// Acceptance as in [`line_search`] (Armijo on the slope `g.s = w.z`, or the resolution test);
/// the radius is shrunk to a quarter of the step on rejection, halved when the model
/// predicted poorly (`rho < 1/4`), doubled when a clipped step was predicted well
/// (`rho > 3/4`). Returns the accepted `(1, E)` with `s`, `xt`, `gt` the step, point and
/// gradient, and the number of evaluations.
#[allow(clippy::too_many_arguments)]
fn trust_search(
    p: &mut dyn Problem,
    ldlt: &mut ModifiedLdlt,
    x: &[f64],
    e: f64,
    fmax: f64,
    opt: &NewtonOptions,
    tr: &mut Trust,
    s: &mut [f64],
    xt: &mut [f64],
    gt: &mut [f64],
) -> (Option<(f64, f64)>, usize) {
    let res = resolution(e);
    let mut evals = 0;
    for _ in 0..=opt.max_backtracks {
        let (wz, zbz, umax) = ldlt.box_step(&tr.w, tr.delta, &mut tr.z);
        let zmax = umax.min(tr.delta);
        if wz.is_nan() || wz >= 0.0 || zmax == 0.0 {
            return (None, evals);
        }
        let pred = -(wz + 0.5 * zbz);
        ldlt.backward(&mut tr.z, s);
        axpy(xt, x, 1.0, s);
        let et = p.gradient(xt, gt);
        evals += 1;
        if et.is_finite() {
            let noisy = -0.5 * wz <= res;
            let armijo = et <= e + opt.c1 * wz;
            let tiny = noisy && et <= e + res && max_abs(gt) < fmax;
            if armijo || tiny {
                let rho = (e - et) / pred;
                if rho < 0.25 {
                    tr.delta = 0.5 * zmax;
                } else if rho > opt.trust_good && umax > tr.delta {
                    tr.delta *= opt.trust_grow;
                }
                return (Some((1.0, et)), evals);
            }
        }
        tr.delta = opt.trust_shrink * zmax;
    }
    (None, evals)
}

/// The largest `|alpha s_i|` and its index.
fn largest(s: &[f64], alpha: f64) -> (f64, usize) {
    s.iter().enumerate().fold((0.0, 0), |(m, k), (i, v)| {
        let a = (alpha * v).abs();
        if a > m {
            (a, i)
        } else {
            (m, k)
        }
    })
}

/// `out = x + a s`.
fn axpy(out: &mut [f64], x: &[f64], a: f64, s: &[f64]) {
    for ((o, xi), si) in out.iter_mut().zip(x).zip(s) {
        *o = xi + a * si;
    }
}
