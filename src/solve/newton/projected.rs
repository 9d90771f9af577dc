//! Projected Newton with exact steps where the Hessian is positive definite (the default,
//! `newton`).
//!
//! Three steps `s = -M^{-1} g`, one factorisation each:
//! - **projected**, `M = H_p = sum_e [H_e]_+`: every energy term's Hessian block with its
//!   negative eigenvalues set to zero ([`crate::solve::Problem::projected_hessian`]), positive
//!   semidefinite by construction and exact for every convex term, factorised by unpivoted
//!   `LDL^T` (zero pivots raised to the floor). A compressed bond keeps its axial stiffness but
//!   loses the transverse softening that buckles it; a bent triplet keeps its bending stiffness
//!   but loses the coupling that makes it indefinite. So where an increment makes tens of
//!   segments unstable at once, the step is scaled by each term's own stiffness, where the
//!   flipped pivots of a modified factorisation are not (see [`super::modified`]);
//! - **exact**, `M = H`, where the modified `LBL^T` of the exact Hessian has no negative pivot:
//!   quadratic convergence at the end, and the test of a minimum for `confirm_minimum`;
//! - **modified**, `M = |H|` from the same factorisation, where it has at most
//!   [`NewtonOptions::few_negative`] negative pivots: a few unstable modes (a wrinkle changing
//!   its wave number, a state just off a saddle), which the flipped pivots leave fast and the
//!   projected step, blind to the negative curvature it removed, only crawls out of.
//!
//! The exact Hessian is factorised (tested) as [`ExactTest`] says, at every iterate of a run
//! that is near a minimum or off a few-mode saddle, and after 2, 4, then every 8 projected
//! steps while many segments are unstable; always where the force is within tolerance. A
//! caller that expects the start to be unstable ([`Settings::unstable_start`]: a sweep whose
//! last tested start was) skips the first test, which would fail; the report says what the
//! test at the start found where one was made. After
//! each factorised step, **chord steps** reuse the factorisation with the new gradient (a solve
//! instead of a factorisation) while each gains at least [`NewtonOptions::chord_gain`] of what
//! the factorised step gained, or cuts the max force to [`NewtonOptions::chord_contraction`]
//! of what it was (near a minimum, where gains fall as the force squared): on the long
//! shallow descents of an increment (a wrinkle pattern
//! sliding, segments snapping one by one) the Hessian changes slowly between iterates. Each
//! chord is a quasi-Newton step: the factorisation updated by the curvature pairs of the steps
//! since it was made ([`super::memory`], [`NewtonOptions::chord_memory`] of them), which
//! follows that drift where a plain chord shrinks.
//!
//! Every line search starts at the largest length that changes no bond vector by more than
//! [`NewtonOptions::step_fraction`] of its length, so no short segment is folded through zero
//! length by one step. Projected and modified steps accepted at full length are doubled while
//! the energy falls ([`search::expand`]): along an unstable mode the energy is concave. A run
//! that makes no progress for [`NewtonOptions::stall_iterations`] iterations takes a modified
//! step, and if that stalls too, steps out of the saddle along its most negative curvature;
//! so does one where neither a projected nor a modified step finds an acceptable length on an
//! indefinite Hessian (a saddle within rounding). Problems without a projected Hessian get modified steps in its place.
//!
//!
//! One run is a [`Projected`] state: each iteration asks it for a direction, searches along it
//! and accepts the step (or tries the other kind of direction, or escapes the saddle, or stops).
//!
//! [`NewtonOptions::few_negative`]: super::ProjectedOptions::few_negative
//! [`NewtonOptions::chord_gain`]: super::ProjectedOptions::chord_gain
//! [`NewtonOptions::chord_contraction`]: super::ProjectedOptions::chord_contraction
//! [`Settings::unstable_start`]: super::NewtonSettings::unstable_start
//! [`NewtonOptions::chord_memory`]: super::ProjectedOptions::chord_memory
//! [`NewtonOptions::step_fraction`]: super::ProjectedOptions::step_fraction
//! [`NewtonOptions::stall_iterations`]: super::SharedOptions::stall_iterations

use super::memory::Memory;
use super::search::{
    backtrack, expand, resolution, Accepted, Backtracking, Expansion, Line, Trial,
};
use super::{ExactTest, NewtonSolver, Outcome, ProjectedOptions, Run, StepKind, Walk};
use crate::numerics::{dot, max_abs};
use crate::solve::ldlt::{Ordering, PivotRule};
use crate::solve::{Problem, StopReason};
use std::time::Instant;

/// The longest wait between two tests of the exact Hessian.
const MAX_WAIT: usize = 8;

/// When the next exact test is due.
struct Schedule {
    policy: ExactTest,
    /// Projected steps to take before the next test, and the wait after the next failure.
    wait: usize,
    next_wait: usize,
}

impl Schedule {
    fn new(policy: ExactTest) -> Self {
        Schedule {
            policy,
            wait: 0,
            next_wait: 2,
        }
    }

    fn due(&self) -> bool {
        self.policy == ExactTest::Always || self.wait == 0
    }

    fn passed(&mut self) {
        self.wait = 0;
        self.next_wait = 2;
    }

    fn failed(&mut self) {
        self.wait = self.next_wait;
        self.next_wait = (2 * self.next_wait).min(MAX_WAIT);
    }

    /// After a projected step.
    fn stepped(&mut self) {
        self.wait = self.wait.saturating_sub(1);
    }
}

/// A direction and what made it.
#[derive(Clone, Copy)]
struct Direction {
    kind: StepKind,
    slope: f64,
    negative_pivots: usize,
    /// Solved with the factorisation of an earlier iterate.
    chord: bool,
}

/// Which factorisation made the last factorised step, for chord steps with it.
#[derive(Clone, Copy)]
struct Chord {
    kind: StepKind,
    negative_pivots: usize,
    /// Chord steps left before the next factorisation.
    left: usize,
    /// The energy decrease of the factorised step.
    gain: f64,
}

impl NewtonSolver {
    /// The projected step at `x` in `s`; `false` if the problem has no projected Hessian.
    fn projected_step(
        &mut self,
        p: &mut dyn Problem,
        x: &[f64],
        g: &[f64],
        s: &mut [f64],
        ordering: Ordering,
        out: &mut Outcome,
    ) -> Result<bool, crate::Error> {
        let t = Instant::now();
        let Some(h) = p.projected_hessian(x) else {
            return Ok(false);
        };
        out.hessian_evaluations += 1;
        self.stats.hessian_seconds += t.elapsed().as_secs_f64();
        let inertia = super::factor(
            &mut self.projected,
            &mut self.stats,
            self.options.shared(),
            h,
            PivotRule::Flip,
            ordering,
        )?;
        out.factorizations += 1;
        // Positive semidefinite: a negative or floored pivot is a zero mode's rounding.
        self.stats.regularized += inertia.negative.max(inertia.floored);
        super::solve(&mut self.projected, &mut self.stats, g, s);
        Ok(true)
    }
}

/// What the next iteration does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Next {
    /// Test the exact Hessian if the schedule says so, else a projected step.
    Auto,
    /// A projected step without a test (the tested direction failed).
    Projected,
    /// A modified step whatever the number of negative pivots (the projected steps stalled or
    /// failed).
    Modified,
}

/// One run of the projected method: the walk and everything its next step depends on.
struct Projected<'s, 'w> {
    solver: &'s mut NewtonSolver,
    opt: &'s ProjectedOptions,
    walk: Walk<'w>,
    run: &'s Run<'s>,
    ordering: Ordering,
    /// The floor-relaxed tolerance, raised where the run finds a higher floor than the start's.
    tol: f64,
    /// The direction, the trial point, and the iterate before the last step (for the
    /// curvature pairs of [`Memory`]).
    s: Vec<f64>,
    trial: Trial,
    x_prev: Vec<f64>,
    g_prev: Vec<f64>,
    schedule: Schedule,
    /// Consecutive exact full steps whose gain the energy did not resolve.
    resolved: usize,
    /// Whether the exact Hessian at the current `x` is positive definite, once tested.
    pd_here: Option<bool>,
    /// Negative pivots of the exact Hessian at `x` (0 until tested; `solver.ldlt` holds it).
    negative_here: usize,
    next: Next,
    /// The problem has a projected Hessian (until it says otherwise).
    projectable: bool,
    /// The previous direction failed (no descent, or no acceptable length) at this `x`.
    failed_here: bool,
    chord: Option<Chord>,
    memory: Memory,
}

/// What an iteration's step did, when it does not go on to the next iteration as usual.
enum Flow {
    /// Start the next iteration now (another kind of direction, or after an escape).
    Again,
    Stop(StopReason),
}

/// A direction searched: what made it, the longest step allowed, the step accepted on it.
struct Searched {
    dir: Direction,
    noisy: bool,
    alpha_max: f64,
    accepted: Accepted,
    evaluations: usize,
}

/// The iteration; leaves `x` at the last accepted iterate and `g` its gradient, and returns the
/// outcome and the energy.
pub(super) fn run(
    solver: &mut NewtonSolver,
    opt: &ProjectedOptions,
    walk: Walk,
    run: &Run,
) -> (Outcome, f64) {
    let n = walk.x.len();
    let mut schedule = Schedule::new(opt.exact_test);
    if run.settings.newton.unstable_start {
        // As after a failed test at the start.
        schedule.failed();
    }
    let mut state = Projected {
        ordering: run.settings.newton.ordering(),
        solver,
        opt,
        walk,
        run,
        tol: run.tol,
        s: vec![0.0; n],
        trial: Trial::new(n),
        x_prev: vec![0.0; n],
        g_prev: vec![0.0; n],
        schedule,
        resolved: 0,
        pd_here: None,
        negative_here: 0,
        next: Next::Auto,
        projectable: true,
        failed_here: false,
        chord: None,
        memory: Memory::new(opt.chord_memory),
    };
    let reason = loop {
        match state.iterate() {
            Ok(()) | Err(Flow::Again) => {}
            Err(Flow::Stop(reason)) => break reason,
        }
    };
    let mut out = state.walk.out;
    out.reason = reason;
    (out, state.walk.e)
}

impl Projected<'_, '_> {
    /// One iteration: stop, or a direction searched and its step accepted (or the other kind
    /// of direction next, or an escape from the saddle).
    fn iterate(&mut self) -> Result<(), Flow> {
        let settings = self.run.settings;
        let within_ftol = self.walk.fmax <= settings.ftol;
        if within_ftol && (!settings.newton.confirm_minimum || self.pd_here == Some(true)) {
            return Err(Flow::Stop(StopReason::Converged));
        }
        let confirm = self.walk.fmax <= self.tol;
        let (e, fmax) = (self.walk.e, self.walk.fmax);
        if let Some(reason) = self.walk.out.budget(e, fmax, settings, self.run.start) {
            return Err(Flow::Stop(reason));
        }
        let dir = self.direction(within_ftol, confirm)?;
        self.next = Next::Auto;
        let searched = self.search(dir, confirm)?;
        self.accept(searched)
    }

    /// The direction: a chord step while the last factorisation still serves; else from the
    /// modified factorisation of the exact Hessian where it is tested and has at most
    /// `few_negative` negative pivots (exact where none); else projected.
    fn direction(&mut self, within_ftol: bool, confirm: bool) -> Result<Direction, Flow> {
        let test = match self.next {
            Next::Auto => {
                self.pd_here.is_none() && (self.schedule.due() || confirm || !self.projectable)
            }
            Next::Projected => false,
            Next::Modified => true,
        };
        // A chord step: the last factorisation with the new gradient (a solve instead of a
        // factorisation), while it gains as much as the factorised step did.
        if let Some(c) = self
            .chord
            .filter(|c| c.left > 0 && self.next == Next::Auto && !confirm)
        {
            let slot = if c.kind == StepKind::Projected {
                &mut self.solver.projected
            } else {
                &mut self.solver.ldlt
            };
            let stats = &mut self.solver.stats;
            self.memory.direction(self.walk.g, &mut self.s, |q, s| {
                super::solve(slot, stats, q, s)
            });
            return Ok(Direction {
                kind: c.kind,
                slope: dot(&self.s, self.walk.g),
                negative_pivots: c.negative_pivots,
                chord: true,
            });
        }
        if test {
            if let Some(dir) = self.tested(within_ftol)? {
                return Ok(dir);
            }
        }
        self.projected()
    }

    /// Tests the exact Hessian at `x` (a modified factorisation, for its inertia): a confirmed
    /// minimum stops the run; few negative pivots (or a modified step asked for) give the
    /// modified step, exact where none; many give `None` (a projected step instead).
    fn tested(&mut self, within_ftol: bool) -> Result<Option<Direction>, Flow> {
        let linear_algebra = Flow::Stop(StopReason::LinearAlgebra);
        let t = Instant::now();
        let Some(h) = self.walk.p.hessian(self.walk.x) else {
            return Err(linear_algebra);
        };
        self.walk.out.hessian_evaluations += 1;
        self.solver.stats.hessian_seconds += t.elapsed().as_secs_f64();
        let rule = self.opt.shared.pivot_rule;
        let Ok(inertia) = self.solver.modified_factor(h, rule, self.ordering) else {
            return Err(linear_algebra);
        };
        let out = &mut self.walk.out;
        out.factorizations += 1;
        self.solver.stats.exact_tests += 1;
        self.pd_here = Some(inertia.negative == 0);
        self.negative_here = inertia.negative;
        if out.iterations == 0 && out.unstable_start.is_none() {
            out.unstable_start = Some(inertia.negative > self.opt.few_negative);
        }
        if inertia.negative == 0 && within_ftol {
            // A confirmed minimum: no step needed.
            return Err(Flow::Stop(StopReason::Converged));
        }
        if inertia.negative <= self.opt.few_negative
            || self.next == Next::Modified
            || !self.projectable
        {
            self.schedule.passed();
            self.solver.modified_step(self.walk.g, &mut self.s);
            let exact = inertia.negative == 0 && inertia.floored == 0;
            return Ok(Some(Direction {
                kind: if exact {
                    StepKind::Exact
                } else {
                    StepKind::Modified
                },
                slope: dot(&self.s, self.walk.g),
                negative_pivots: inertia.negative,
                chord: false,
            }));
        }
        self.solver.stats.failed_tests += 1;
        self.schedule.failed();
        Ok(None)
    }

    /// The projected step; without a projected Hessian, a modified step next instead.
    fn projected(&mut self) -> Result<Direction, Flow> {
        let w = &mut self.walk;
        match self
            .solver
            .projected_step(w.p, w.x, w.g, &mut self.s, self.ordering, &mut w.out)
        {
            Ok(true) => {}
            Ok(false) => {
                // Without a projected Hessian the modified step takes its place.
                self.projectable = false;
                self.next = Next::Modified;
                return Err(Flow::Again);
            }
            Err(_) => return Err(Flow::Stop(StopReason::LinearAlgebra)),
        }
        self.schedule.stepped();
        Ok(Direction {
            kind: StepKind::Projected,
            slope: dot(&self.s, self.walk.g),
            negative_pivots: 0,
            chord: false,
        })
    }

    /// Searches along `dir` from the largest length that changes no bond vector by more than
    /// `step_fraction` of its length; where no length is acceptable, the other kind of
    /// direction next, or (both failed here) an escape from the saddle, or the stop.
    fn search(&mut self, dir: Direction, confirm: bool) -> Result<Searched, Flow> {
        let (e, fmax) = (self.walk.e, self.walk.fmax);
        let noisy = -0.5 * dir.slope <= resolution(e);
        let descends = dir.slope.is_finite() && dir.slope < 0.0;
        if descends && noisy && dir.kind == StepKind::Exact && !dir.chord {
            // The energy no longer resolves a Newton step on a positive definite Hessian: the
            // state sits at its round-off floor, which can lie far above the start's (a
            // wrinkled minimum's above the flat affine state's). Judge the force against the
            // floor here.
            let converged = confirm || {
                let floor = self.walk.p.gradient_floor(self.walk.x);
                self.walk.out.end_floor = Some(floor);
                self.tol = self.tol.max(self.run.settings.effective_tol(floor));
                fmax <= self.tol
            };
            if converged {
                return Err(Flow::Stop(StopReason::Converged));
            }
        }
        let found = if descends {
            let alpha_max = self
                .walk
                .p
                .step_limit(self.walk.x, &self.s, self.opt.step_fraction);
            let line = Line {
                x: self.walk.x,
                s: &self.s,
                energy: e,
                max_force: fmax,
                slope: dir.slope,
            };
            let rule = Backtracking {
                c1: self.opt.shared.c1,
                max_backtracks: self.opt.shared.max_backtracks,
                refine: self.opt.refine,
            };
            let (found, evals) = backtrack(
                self.walk.p,
                &line,
                alpha_max.min(1.0),
                &rule,
                &mut self.trial,
            );
            self.walk.out.evaluations += evals;
            found.map(|accepted| Searched {
                dir,
                noisy,
                alpha_max,
                accepted,
                evaluations: evals,
            })
        } else {
            // Both matrices are positive (semi)definite, so only a breakdown of the
            // arithmetic lands here.
            None
        };
        if let Some(searched) = found {
            return Ok(searched);
        }
        if dir.chord {
            self.chord = None;
            return Err(Flow::Again);
        }
        // Try the other kind of direction once at this point; where both fail on an
        // indefinite Hessian, no change of the stable components is resolved: a saddle
        // within rounding, left along its most negative curvature.
        if self.failed_here {
            let (negative, otherwise) = if descends {
                (self.negative_here, StopReason::LineSearchFailed)
            } else {
                (0, StopReason::LinearAlgebra)
            };
            return Err(self.escape_or_stop(negative, otherwise));
        }
        self.failed_here = true;
        self.next = if dir.kind == StepKind::Projected {
            Next::Modified
        } else {
            Next::Projected
        };
        Err(Flow::Again)
    }

    /// Moves to the accepted point (doubling a full projected or indefinite modified step while
    /// the energy falls), updates the chord, the counts and the observer, and judges the
    /// progress: a stall asks for a modified step, or (one stalled) escapes the saddle.
    fn accept(&mut self, found: Searched) -> Result<(), Flow> {
        let Searched {
            dir,
            noisy,
            alpha_max,
            accepted: mut acc,
            evaluations: evals,
        } = found;
        let opt = self.opt;
        self.failed_here = false;
        let w = &mut self.walk;
        self.x_prev.copy_from_slice(w.x);
        self.g_prev.copy_from_slice(w.g);
        w.x.copy_from_slice(&self.trial.x);
        w.g.copy_from_slice(&self.trial.g);
        let expand_max = match dir.kind {
            StepKind::Projected => opt.max_expansions,
            StepKind::Modified if dir.negative_pivots > 0 => opt.shared.max_extrapolations,
            _ => 0,
        };
        if acc.alpha == 1.0 && expand_max > 0 && !noisy {
            let limits = Expansion {
                max: expand_max,
                alpha_max,
                start: self.run.start,
                max_seconds: self.run.settings.max_seconds,
            };
            let (a, k, doublings) = expand(w.p, w.x, w.g, &self.s, acc, &limits, &mut self.trial);
            acc = a;
            w.out.evaluations += k;
            self.solver.stats.extrapolated += doublings;
        }
        self.pd_here = None;
        w.out.iterations += 1;
        if !dir.chord {
            self.memory.clear();
        }
        self.memory.record(&self.x_prev, w.x, &self.g_prev, w.g);
        let gain = w.e - acc.energy;
        let fmax_new = max_abs(w.g);
        if dir.chord {
            self.solver.stats.chords += 1;
            let contracted = fmax_new <= opt.chord_contraction * w.fmax;
            self.chord = self
                .chord
                .map(|c| Chord {
                    left: if contracted || (!noisy && gain >= opt.chord_gain * c.gain) {
                        c.left - 1
                    } else {
                        0
                    },
                    ..c
                })
                .filter(|c| c.left > 0);
        } else {
            match dir.kind {
                StepKind::Exact => self.solver.stats.exact_steps += 1,
                StepKind::Projected => self.solver.stats.projected_steps += 1,
                _ => self.solver.stats.modified_steps += 1,
            }
            // Where the energy no longer resolves the step's gain, gains cannot tell a good
            // chord from a bad one: factorise (and converge quadratically) instead.
            self.chord = (opt.chord_steps > 0 && !noisy && gain > 0.0).then_some(Chord {
                kind: dir.kind,
                negative_pivots: dir.negative_pivots,
                left: opt.chord_steps,
                gain,
            });
        }
        w.e = acc.energy;
        w.fmax = fmax_new;
        self.resolved = if dir.kind == StepKind::Exact && !dir.chord && noisy && acc.alpha == 1.0 {
            self.resolved + 1
        } else {
            0
        };
        let kind = if dir.chord { StepKind::Chord } else { dir.kind };
        w.report(&acc, kind, dir.negative_pivots, &self.s, evals);
        if !w.progress.record(w.e, w.fmax) && w.progress.stalled >= opt.shared.stall_iterations {
            if dir.kind == StepKind::Projected {
                self.next = Next::Modified;
                return Err(Flow::Again);
            }
            // The modified step stalled too: a saddle within rounding.
            return Err(self.escape_or_stop(dir.negative_pivots, StopReason::Stagnated));
        }
        let limit = opt.shared.resolved_iterations;
        if limit > 0 && self.resolved >= limit && w.fmax > self.tol {
            return Err(Flow::Stop(StopReason::Resolved));
        }
        Ok(())
    }

    /// The one way out of a saddle within rounding ([`Walk::escape_or_stop`]): after a step
    /// out, the exact Hessian is untested at the new point.
    fn escape_or_stop(&mut self, negative: usize, otherwise: StopReason) -> Flow {
        match self.walk.escape_or_stop(self.solver, negative, otherwise) {
            Ok(()) => {
                self.pd_here = None;
                self.negative_here = 0;
                self.failed_here = false;
                Flow::Again
            }
            Err(reason) => Flow::Stop(reason),
        }
    }
}
