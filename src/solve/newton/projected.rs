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
//! [`NewtonOptions::few_negative`]: super::NewtonOptions::few_negative
//! [`NewtonOptions::chord_gain`]: super::NewtonOptions::chord_gain
//! [`NewtonOptions::chord_contraction`]: super::NewtonOptions::chord_contraction
//! [`Settings::unstable_start`]: crate::solve::Settings::unstable_start
//! [`NewtonOptions::chord_memory`]: super::NewtonOptions::chord_memory
//! [`NewtonOptions::step_fraction`]: super::NewtonOptions::step_fraction
//! [`NewtonOptions::stall_iterations`]: super::NewtonOptions::stall_iterations

use super::escape::escape;
use super::memory::Memory;
use super::search::{backtrack, expand, largest, resolution, Accepted};
use super::{ExactTest, Iterate, NewtonSolver, Outcome, Progress, Run, StepKind};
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
            &self.options,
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

/// The iteration; leaves `x` at the last accepted iterate and `g` its gradient, and returns the
/// outcome and the energy.
pub(super) fn run(
    solver: &mut NewtonSolver,
    p: &mut dyn Problem,
    x: &mut [f64],
    g: &mut [f64],
    run: &Run,
    observe: &mut dyn FnMut(&Iterate),
) -> (Outcome, f64) {
    let settings = run.settings;
    let opt = solver.options.clone();
    let ordering = settings.ordering.unwrap_or(opt.ordering);
    let n = x.len();
    let mut out = Outcome::new();
    let (mut e, mut fmax) = super::start(p, x, g, observe);
    let mut s = vec![0.0; n];
    let mut xt = vec![0.0; n];
    let mut gt = vec![0.0; n];
    let mut progress = Progress::new(e, fmax);
    // The floor-relaxed tolerance, raised where the run finds a higher floor than the start's.
    let mut tol = run.tol;
    let mut schedule = Schedule::new(opt.exact_test);
    if settings.unstable_start {
        // As after a failed test at the start.
        schedule.failed();
    }
    let mut resolved = 0usize;
    let mut escapes = 0usize;
    // Whether the exact Hessian at the current `x` is positive definite, once tested.
    let mut pd_here: Option<bool> = None;
    // Negative pivots of the exact Hessian at `x` (0 until tested; `solver.ldlt` holds it).
    let mut negative_here = 0usize;
    let mut next = Next::Auto;
    // The problem has a projected Hessian (until it says otherwise).
    let mut projectable = true;
    // The previous direction failed (no descent, or no acceptable length) at this `x`.
    let mut failed_here = false;
    let mut chord: Option<Chord> = None;
    let mut memory = Memory::new(opt.chord_memory);
    let (mut x_prev, mut g_prev) = (vec![0.0; n], vec![0.0; n]);
    loop {
        let within_ftol = fmax <= settings.ftol;
        if within_ftol && (!settings.confirm_minimum || pd_here == Some(true)) {
            out.reason = StopReason::Converged;
            break;
        }
        let confirm = fmax <= tol;
        if let Some(reason) = out.budget(e, fmax, settings, run.start) {
            out.reason = reason;
            break;
        }
        // The direction: from the modified factorisation of the exact Hessian where it has at
        // most `few_negative` negative pivots (exact where none), else projected.
        let test = match next {
            Next::Auto => pd_here.is_none() && (schedule.due() || confirm || !projectable),
            Next::Projected => false,
            Next::Modified => true,
        };
        let mut dir = None;
        // A chord step: the last factorisation with the new gradient (a solve instead of a
        // factorisation), while it gains as much as the factorised step did.
        if let Some(c) = chord.filter(|c| c.left > 0 && next == Next::Auto && !confirm) {
            let slot = if c.kind == StepKind::Projected {
                &mut solver.projected
            } else {
                &mut solver.ldlt
            };
            let stats = &mut solver.stats;
            memory.direction(g, &mut s, |q, s| super::solve(slot, stats, q, s));
            dir = Some(Direction {
                kind: c.kind,
                slope: dot(&s, g),
                negative_pivots: c.negative_pivots,
                chord: true,
            });
        } else if test {
            let t = Instant::now();
            let Some(h) = p.hessian(x) else {
                out.reason = StopReason::LinearAlgebra;
                break;
            };
            out.hessian_evaluations += 1;
            solver.stats.hessian_seconds += t.elapsed().as_secs_f64();
            let Ok(inertia) = solver.modified_factor(h, opt.pivot_rule, ordering) else {
                out.reason = StopReason::LinearAlgebra;
                break;
            };
            out.factorizations += 1;
            solver.stats.exact_tests += 1;
            pd_here = Some(inertia.negative == 0);
            negative_here = inertia.negative;
            if out.iterations == 0 && out.unstable_start.is_none() {
                out.unstable_start = Some(inertia.negative > opt.few_negative);
            }
            if inertia.negative == 0 && within_ftol {
                // A confirmed minimum: no step needed.
                out.reason = StopReason::Converged;
                break;
            }
            if inertia.negative <= opt.few_negative || next == Next::Modified || !projectable {
                schedule.passed();
                solver.modified_step(g, &mut s);
                let exact = inertia.negative == 0 && inertia.floored == 0;
                dir = Some(Direction {
                    kind: if exact {
                        StepKind::Exact
                    } else {
                        StepKind::Modified
                    },
                    slope: dot(&s, g),
                    negative_pivots: inertia.negative,
                    chord: false,
                });
            } else {
                solver.stats.failed_tests += 1;
                schedule.failed();
            }
        }
        let dir = match dir {
            Some(d) => d,
            None => {
                match solver.projected_step(p, x, g, &mut s, ordering, &mut out) {
                    Ok(true) => {}
                    Ok(false) => {
                        // Without a projected Hessian the modified step takes its place.
                        projectable = false;
                        next = Next::Modified;
                        continue;
                    }
                    Err(_) => {
                        out.reason = StopReason::LinearAlgebra;
                        break;
                    }
                }
                schedule.stepped();
                Direction {
                    kind: StepKind::Projected,
                    slope: dot(&s, g),
                    negative_pivots: 0,
                    chord: false,
                }
            }
        };
        next = Next::Auto;
        let noisy = -0.5 * dir.slope <= resolution(e);
        let descends = dir.slope.is_finite() && dir.slope < 0.0;
        if descends && noisy && dir.kind == StepKind::Exact && !dir.chord {
            // The energy no longer resolves a Newton step on a positive definite Hessian: the
            // state sits at its round-off floor, which can lie far above the start's (a
            // wrinkled minimum's above the flat affine state's). Judge the force against the
            // floor here.
            let converged = confirm || {
                let floor = p.gradient_floor(x);
                out.end_floor = Some(floor);
                tol = tol.max(settings.effective_tol(floor));
                fmax <= tol
            };
            if converged {
                out.reason = StopReason::Converged;
                break;
            }
        }
        // No bond vector changes by more than `step_fraction` of its length.
        let found = if descends {
            let alpha_max = p.step_limit(x, &s, opt.step_fraction);
            let (found, evals) = backtrack(
                p,
                x,
                &s,
                (e, fmax, dir.slope),
                alpha_max.min(1.0),
                (opt.c1, opt.max_backtracks, opt.refine),
                &mut xt,
                &mut gt,
            );
            out.evaluations += evals;
            found.map(|acc| (acc, alpha_max, evals))
        } else {
            // Both matrices are positive (semi)definite, so only a breakdown of the
            // arithmetic lands here.
            None
        };
        let Some((mut acc, alpha_max, evals)) = found else {
            if dir.chord {
                chord = None;
                continue;
            }
            // Try the other kind of direction once at this point; where both fail on an
            // indefinite Hessian, no change of the stable components is resolved: a saddle
            // within rounding, left along its most negative curvature.
            if failed_here {
                let negative = if descends { negative_here } else { 0 };
                let escaped = escape(
                    solver,
                    p,
                    (x, g),
                    e,
                    negative,
                    &mut escapes,
                    &mut out,
                    observe,
                );
                if let Some((energy, force)) = escaped {
                    (e, fmax) = (energy, force);
                    pd_here = None;
                    negative_here = 0;
                    failed_here = false;
                    progress.reset(e, fmax);
                    continue;
                }
                out.reason = if descends {
                    StopReason::LineSearchFailed
                } else {
                    StopReason::LinearAlgebra
                };
                break;
            }
            failed_here = true;
            next = if dir.kind == StepKind::Projected {
                Next::Modified
            } else {
                Next::Projected
            };
            continue;
        };
        failed_here = false;
        x_prev.copy_from_slice(x);
        g_prev.copy_from_slice(g);
        x.copy_from_slice(&xt);
        g.copy_from_slice(&gt);
        let expand_max = match dir.kind {
            StepKind::Projected => opt.max_expansions,
            StepKind::Modified if dir.negative_pivots > 0 => opt.max_extrapolations,
            _ => 0,
        };
        if acc.alpha == 1.0 && expand_max > 0 && !noisy {
            let (a, k, doublings) = expand(
                p,
                x,
                g,
                &s,
                acc,
                (expand_max, alpha_max),
                (run.start, settings.max_seconds),
                &mut xt,
                &mut gt,
            );
            acc = a;
            out.evaluations += k;
            solver.stats.extrapolated += doublings;
        }
        pd_here = None;
        out.iterations += 1;
        if !dir.chord {
            memory.clear();
        }
        memory.record(&x_prev, x, &g_prev, g);
        let gain = e - acc.energy;
        let fmax_new = max_abs(g);
        if dir.chord {
            solver.stats.chords += 1;
            let contracted = fmax_new <= opt.chord_contraction * fmax;
            chord = chord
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
                StepKind::Exact => solver.stats.exact_steps += 1,
                StepKind::Projected => solver.stats.projected_steps += 1,
                _ => solver.stats.modified_steps += 1,
            }
            // Where the energy no longer resolves the step's gain, gains cannot tell a good
            // chord from a bad one: factorise (and converge quadratically) instead.
            chord = (opt.chord_steps > 0 && !noisy && gain > 0.0).then_some(Chord {
                kind: dir.kind,
                negative_pivots: dir.negative_pivots,
                left: opt.chord_steps,
                gain,
            });
        }
        e = acc.energy;
        fmax = fmax_new;
        resolved = if dir.kind == StepKind::Exact && !dir.chord && noisy && acc.alpha == 1.0 {
            resolved + 1
        } else {
            0
        };
        report(observe, &out, e, fmax, acc, &dir, &s, evals);
        if !progress.record(e, fmax) && progress.stalled >= opt.stall_iterations {
            if dir.kind == StepKind::Projected {
                next = Next::Modified;
                continue;
            }
            // The modified step stalled too: a saddle within rounding.
            let negative = dir.negative_pivots;
            let escaped = escape(
                solver,
                p,
                (x, g),
                e,
                negative,
                &mut escapes,
                &mut out,
                observe,
            );
            let Some((energy, force)) = escaped else {
                out.reason = StopReason::Stagnated;
                break;
            };
            (e, fmax) = (energy, force);
            pd_here = None;
            progress.reset(e, fmax);
            continue;
        }
        let limit = opt.resolved_iterations;
        if limit > 0 && resolved >= limit && fmax > tol {
            out.reason = StopReason::Resolved;
            break;
        }
    }
    (out, e)
}

#[allow(clippy::too_many_arguments)]
fn report(
    observe: &mut dyn FnMut(&Iterate),
    out: &Outcome,
    e: f64,
    fmax: f64,
    acc: Accepted,
    dir: &Direction,
    s: &[f64],
    evals: usize,
) {
    let (step_max, step_dof) = largest(s, acc.alpha);
    observe(&Iterate {
        iteration: out.iterations,
        energy: e,
        max_force: fmax,
        alpha: acc.alpha,
        kind: if dir.chord { StepKind::Chord } else { dir.kind },
        negative_pivots: dir.negative_pivots,
        step_max,
        step_dof,
        evaluations: evals,
    });
}
