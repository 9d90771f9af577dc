//! Sparse Newton minimisers: the default, projected Newton with exact steps near minima
//! ([`projected`]), and the modified-`LBL^T` Newton it replaced ([`modified`]), kept as
//! `newton-ldlt` so that both can be run on any problem.
//!
//! Both share the stopping rules: converged when the max force is at most `ftol` (with
//! [`Settings::confirm_minimum`], only where the exact Hessian is positive definite); between
//! `ftol` and the floor-relaxed tolerance `max(ftol, floor_factor * floor)` only when the exact
//! Newton step would gain less than the energy resolves; a run that stalls is judged against
//! the gradient floor where it ended. Both cache their symbolic analyses in a [`NewtonSolver`]
//! across iterations and calls (the Hessian pattern is fixed); every factorisation runs
//! sequentially, so results do not depend on the thread count. The ordering does change the
//! path (it decides which pivots are modified, and the rounding), so it is part of a task's key.

mod escape;
mod memory;
pub mod modified;
pub mod projected;
pub mod search;

use super::ldlt::{Inertia, ModifiedLdlt, Ordering, PivotRule};
use super::{Problem, Report, Settings, StopReason};
use crate::numerics::max_abs;
use crate::sparse::SymCsc;
use search::Accepted;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::time::Instant;

/// Which Newton method a [`NewtonSolver`] runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Exact steps where the Hessian is positive definite, projected steps elsewhere
    /// ([`projected`]).
    #[default]
    Projected,
    /// Modified-`LBL^T` steps throughout ([`modified`]).
    ModifiedLdlt,
}

/// When the projected method factorises the exact Hessian (Bunch-Kaufman, for its inertia).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExactTest {
    /// Every iteration.
    Always,
    /// After a failed test, wait 2, 4, then 8 iterations (projected steps) before the next;
    /// a passed test resets the wait.
    #[default]
    Backoff,
}

/// What a task chooses for a Newton run beside the stopping criteria: recorded in its
/// description, within [`Settings`] (as [`Settings::newton`]); the other solvers refuse them
/// ([`Settings::check_solver`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NewtonSettings {
    /// A force below `ftol` counts only when the last factorisation had no negative pivot
    /// (with none yet, one is made first), so that a saddle whose unstable component is tiny is
    /// not taken for a minimum. Measured: just above a wrinkling threshold a sine-kicked flat
    /// state is left with forces of 5e-11 < `ftol` after one step along the negative curvature,
    /// and the tangent predictor's linear step leaves 8e-12. Off unless set, and then not
    /// written (docs/solvers.md, "Saddles below `ftol`").
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub confirm_minimum: bool,
    /// The fill-reducing ordering of every factorisation (and the tangent predictor's); unset,
    /// [`Ordering::default`]. It changes the path (it decides which pivots get modified), so it
    /// is part of a task's key; unset, it is not written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordering: Option<Ordering>,
    /// Projected method only, a hint from the caller, never written: the start point is
    /// expected to have more negative curvature than a Newton step handles (a sweep's
    /// increments start after an affine step; where the last tested start was so, the next
    /// one is too), so the run begins with projected steps instead of a test of the exact
    /// Hessian that would fail and cost a factorisation. Where the test would have failed the
    /// path is the same.
    #[serde(skip)]
    pub unstable_start: bool,
}

impl NewtonSettings {
    /// The ordering of this run's factorisations.
    pub fn ordering(&self) -> Ordering {
        self.ordering.unwrap_or_default()
    }
}

/// The constants both Newton methods share (a solver's, never part of a task's description).
#[derive(Clone, Debug, PartialEq)]
pub struct SharedOptions {
    /// Armijo constant: accept when `E(x + a s) <= E(x) + c1 a g.s`.
    pub c1: f64,
    /// Backtracking steps before the line search fails.
    pub max_backtracks: usize,
    /// Doublings of an accepted full step from the modified factorisation on an indefinite
    /// Hessian (0: off).
    pub max_extrapolations: usize,
    /// Pivot floor relative to the largest diagonal entry of the matrix factorised. Must sit
    /// far below the softest physical curvature: on random `eta = 47` (`max |diag H| ~ 5e12`
    /// from the shortest segments) 1e-12 raised 1150 soft positive pivots (down to 0.06) to
    /// 5.5 and made the modified Newton converge linearly (339 iterations for the increment
    /// `0 -> 0.005`, 4 with 1e-18).
    pub rel_pivot_floor: f64,
    /// Iterations without any decrease of energy or max force before `Stagnated` (or, first,
    /// a step out of the saddle).
    pub stall_iterations: usize,
    /// Consecutive full steps on a positive definite Hessian whose predicted decrease is below
    /// the energy's resolution before `Resolved` (0: off). On random networks the max force
    /// then hovers at 5e-6..2e-5 (the ill-conditioned solve's rounding; the position-rounding
    /// floor estimate is 5e-9): measured on a 3D `eta = 47` increment, 40 of 142 iterations.
    pub resolved_iterations: usize,
    /// How the exact Hessian's indefinite factorisation is made.
    pub pivot_rule: PivotRule,
}

impl Default for SharedOptions {
    fn default() -> Self {
        SharedOptions {
            c1: 1e-4,
            max_backtracks: 60,
            max_extrapolations: 10,
            rel_pivot_floor: 1e-18,
            stall_iterations: 20,
            resolved_iterations: 3,
            pivot_rule: PivotRule::default(),
        }
    }
}

impl SharedOptions {
    /// Gives `ldlt` these options' pivot floor.
    pub fn set_floors(&self, ldlt: &mut ModifiedLdlt) {
        ldlt.rel_floor = self.rel_pivot_floor;
    }
}

/// The constants of the projected method ([`projected`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedOptions {
    pub shared: SharedOptions,
    /// No step changes any bond vector by more than this fraction of its length (so no
    /// segment, however short, is folded through zero length by one step).
    pub step_fraction: f64,
    /// Doublings of an accepted projected step while the energy falls.
    pub max_expansions: usize,
    /// When to test the exact Hessian.
    pub exact_test: ExactTest,
    /// After a cut, also try the minimum of the parabola through the accepted point
    /// ([`search::backtrack`]).
    pub refine: bool,
    /// Chord steps (the last factorisation with the new gradient) after each factorised step,
    /// at most this many, each kept up only while it lowers the energy by at least
    /// `chord_gain` times what the factorised step did.
    pub chord_steps: usize,
    pub chord_gain: f64,
    /// A chord step is also kept up while it cuts the max force to at most this fraction (0:
    /// off). Near a minimum every step gains far less than the factorised one before it (gains
    /// fall as the force squared), so the gain rule stops chords that still converge fast, and
    /// where the gain is below the energy's resolution it says nothing at all.
    pub chord_contraction: f64,
    /// Curvature pairs of the steps since the last factorisation that turn a chord step into a
    /// quasi-Newton step with that factorisation as its initial Hessian ([`memory`]); 0: plain
    /// chords.
    pub chord_memory: usize,
    /// A tested Hessian with at most this many negative pivots gives a modified step (a few
    /// unstable modes, which the flipped pivots leave fast); with more, a projected step (many
    /// local instabilities, where flipped pivots scale the step badly).
    pub few_negative: usize,
}

impl Default for ProjectedOptions {
    fn default() -> Self {
        ProjectedOptions {
            shared: SharedOptions::default(),
            step_fraction: 0.3,
            max_expansions: 60,
            exact_test: ExactTest::default(),
            few_negative: 4,
            refine: true,
            chord_steps: 16,
            chord_gain: 0.1,
            chord_contraction: 0.25,
            chord_memory: 8,
        }
    }
}

/// The constants of the modified method ([`modified`]): the shared ones only.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModifiedOptions {
    pub shared: SharedOptions,
}

/// A Newton method and its constants: one options type per method.
#[derive(Clone, Debug, PartialEq)]
pub enum NewtonOptions {
    Projected(ProjectedOptions),
    Modified(ModifiedOptions),
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions::Projected(ProjectedOptions::default())
    }
}

impl From<ProjectedOptions> for NewtonOptions {
    fn from(o: ProjectedOptions) -> Self {
        NewtonOptions::Projected(o)
    }
}

impl From<ModifiedOptions> for NewtonOptions {
    fn from(o: ModifiedOptions) -> Self {
        NewtonOptions::Modified(o)
    }
}

impl NewtonOptions {
    /// `method` with its defaults.
    pub fn of(method: Method) -> Self {
        match method {
            Method::Projected => ProjectedOptions::default().into(),
            Method::ModifiedLdlt => ModifiedOptions::default().into(),
        }
    }

    pub fn method(&self) -> Method {
        match self {
            NewtonOptions::Projected(_) => Method::Projected,
            NewtonOptions::Modified(_) => Method::ModifiedLdlt,
        }
    }

    pub fn shared(&self) -> &SharedOptions {
        match self {
            NewtonOptions::Projected(o) => &o.shared,
            NewtonOptions::Modified(o) => &o.shared,
        }
    }
}

/// Cumulative work counters of a [`NewtonSolver`] (over all its calls).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NewtonStats {
    /// Symbolic analyses (one per new pattern and factorisation kind).
    pub analyses: usize,
    /// Numeric factorisations of every kind, failed Cholesky tests included.
    pub factorizations: usize,
    pub analysis_seconds: f64,
    pub factor_seconds: f64,
    pub solve_seconds: f64,
    pub hessian_seconds: f64,
    /// Entries of `L` of the current analysis.
    pub nnz_l: usize,
    /// Modified factorisations that found negative pivots.
    pub indefinite: usize,
    /// Modified method: switches from Bunch-Kaufman to the regularised unpivoted rule after a
    /// breakdown (e.g. an exactly zero pivot).
    pub fallbacks: usize,
    /// Projected method: Cholesky tests of the exact Hessian, and those that failed.
    pub exact_tests: usize,
    pub failed_tests: usize,
    /// Projected method: steps of each kind.
    pub exact_steps: usize,
    pub projected_steps: usize,
    pub modified_steps: usize,
    /// Projected method: pivots of the projected Hessian raised to the floor.
    pub regularized: usize,
    /// Projected method: accepted chord steps.
    pub chords: usize,
    /// Accepted doublings of a step (`alpha > 1`).
    pub extrapolated: usize,
    /// Steps out of a saddle along negative curvature.
    pub escapes: usize,
    /// Inertia of the last modified factorisation.
    pub last_inertia: Inertia,
}

/// What made an accepted step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StepKind {
    /// The start point (iteration 0).
    #[default]
    Start,
    /// The exact Hessian, positive definite.
    Exact,
    /// The projected Hessian.
    Projected,
    /// The modified `LBL^T` factorisation of the exact Hessian.
    Modified,
    /// The escape from a saddle along its most negative curvature.
    Escape,
    /// An earlier iterate's factorisation with the new gradient.
    Chord,
}

/// One accepted iterate, for observers (tests, logs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iterate {
    pub iteration: usize,
    pub energy: f64,
    pub max_force: f64,
    /// Step length along the direction.
    pub alpha: f64,
    pub kind: StepKind,
    /// Negative pivots of the modified factorisation that produced the step (0 otherwise).
    pub negative_pivots: usize,
    /// Largest component of the accepted step `alpha s`, and its index.
    pub step_max: f64,
    pub step_dof: usize,
    /// Energy evaluations of this iteration's line search.
    pub evaluations: usize,
}

/// A Newton minimiser that keeps the symbolic analyses of the last Hessian pattern.
#[derive(Default)]
pub struct NewtonSolver {
    pub options: NewtonOptions,
    /// The modified factorisation of the exact Hessian.
    ldlt: Option<ModifiedLdlt>,
    /// The factorisation of the projected Hessian (unpivoted `LDL^T`, exact on a positive
    /// semidefinite matrix but for its zero pivots, which are raised to the floor).
    projected: Option<ModifiedLdlt>,
    pub stats: NewtonStats,
}

thread_local! {
    static SOLVERS: RefCell<[NewtonSolver; 2]> = RefCell::new([
        NewtonSolver::new(NewtonOptions::of(Method::Projected)),
        NewtonSolver::new(NewtonOptions::of(Method::ModifiedLdlt)),
    ]);
}

/// Minimises `p` from `x` in place with `method` and this thread's cached [`NewtonSolver`] for
/// it (default options). A nested call on the same thread (a problem that itself minimises)
/// gets a fresh solver.
pub fn minimize(p: &mut dyn Problem, x: &mut [f64], settings: &Settings, method: Method) -> Report {
    let k = usize::from(method == Method::ModifiedLdlt);
    SOLVERS.with(|s| match s.try_borrow_mut() {
        Ok(mut solvers) => solvers[k].minimize(p, x, settings),
        Err(_) => NewtonSolver::new(NewtonOptions::of(method)).minimize(p, x, settings),
    })
}

/// How a run ended, and what it cost.
pub(crate) struct Outcome {
    pub reason: StopReason,
    pub iterations: usize,
    pub evaluations: usize,
    pub hessian_evaluations: usize,
    pub factorizations: usize,
    /// The exact Hessian at the start had more than `few_negative` negative pivots (`None`:
    /// not tested there).
    pub unstable_start: Option<bool>,
    /// The gradient floor estimated where the energy stopped resolving the steps, if it was.
    pub end_floor: Option<f64>,
}

impl Outcome {
    fn new() -> Self {
        Outcome {
            reason: StopReason::MaxIterations,
            iterations: 0,
            evaluations: 1,
            hessian_evaluations: 0,
            factorizations: 0,
            unstable_start: None,
            end_floor: None,
        }
    }

    /// The stop for a non-finite state or an exhausted budget, checked before every iteration.
    fn budget(&self, e: f64, fmax: f64, settings: &Settings, start: Instant) -> Option<StopReason> {
        if !e.is_finite() || !fmax.is_finite() {
            Some(StopReason::NonFinite)
        } else if self.iterations >= settings.max_iter {
            Some(StopReason::MaxIterations)
        } else if start.elapsed().as_secs_f64() >= settings.max_seconds {
            Some(StopReason::TimeLimit)
        } else {
            None
        }
    }
}

/// The lowest energy and max force seen, and the iterations since either fell.
pub(crate) struct Progress {
    best: (f64, f64),
    pub stalled: usize,
}

impl Progress {
    fn new(e: f64, fmax: f64) -> Self {
        Progress {
            best: (e, fmax),
            stalled: 0,
        }
    }

    /// Records an iterate; `true` if it lowered the energy or the max force.
    fn record(&mut self, e: f64, fmax: f64) -> bool {
        if e < self.best.0 || fmax < self.best.1 {
            self.best = (self.best.0.min(e), self.best.1.min(fmax));
            self.stalled = 0;
            true
        } else {
            self.stalled += 1;
            false
        }
    }

    /// After a step that must count as progress (a saddle escape).
    fn reset(&mut self, e: f64, fmax: f64) {
        self.best = (self.best.0.min(e), self.best.1.min(fmax));
        self.stalled = 0;
    }
}

impl NewtonSolver {
    pub fn new(options: impl Into<NewtonOptions>) -> Self {
        NewtonSolver {
            options: options.into(),
            ..Default::default()
        }
    }

    /// Entries of `L` of the cached analysis (0 before the first call).
    pub fn nnz_l(&self) -> usize {
        let f = match self.options.method() {
            Method::Projected => &self.projected,
            Method::ModifiedLdlt => &self.ldlt,
        };
        f.as_ref().map_or(0, |l| l.nnz_l())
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
        let run = Run {
            settings,
            tol,
            start,
        };
        let walk = Walk::start(p, x, &mut g, observe);
        let (mut out, energy) = match self.options.clone() {
            NewtonOptions::Projected(opt) => projected::run(self, &opt, walk, &run),
            NewtonOptions::Modified(opt) => modified::run(self, &opt, walk, &run),
        };
        // The floor is a property of the state: one estimated at the start (an affine state,
        // say) can be far below the floor at the minimum, where folded short segments amplify
        // the rounding. A run that stalls is judged against the floor where it ended, one whose
        // energy stopped resolving its Newton steps against the floor there.
        let (mut floor, mut tol) = (floor, tol);
        if let Some(end) = out.end_floor.filter(|&f| f > floor) {
            floor = end;
            tol = settings.effective_tol(floor);
        }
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
            solver: match self.options.method() {
                Method::Projected => "newton",
                Method::ModifiedLdlt => "newton-ldlt",
            }
            .into(),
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
            unstable_start: out.unstable_start,
        }
    }

    /// The modified factorisation of the exact Hessian `h` under `rule` and `ordering`.
    fn modified_factor(
        &mut self,
        h: &SymCsc,
        rule: PivotRule,
        ordering: Ordering,
    ) -> Result<Inertia, crate::Error> {
        let inertia = factor(
            &mut self.ldlt,
            &mut self.stats,
            self.options.shared(),
            h,
            rule,
            ordering,
        )?;
        self.stats.last_inertia = inertia;
        if inertia.negative > 0 {
            self.stats.indefinite += 1;
        }
        Ok(inertia)
    }

    /// `s = -M^{-1} g` with the last modified factorisation.
    fn modified_step(&mut self, g: &[f64], s: &mut [f64]) {
        solve(&mut self.ldlt, &mut self.stats, g, s);
    }
}

/// The iterate of a run and what both methods keep about it: the problem, the position and
/// its gradient, energy and max force, the counts, the progress, the observer.
pub(crate) struct Walk<'a> {
    pub p: &'a mut dyn Problem,
    pub x: &'a mut [f64],
    pub g: &'a mut [f64],
    pub e: f64,
    pub fmax: f64,
    pub out: Outcome,
    pub progress: Progress,
    /// Saddle escapes of this run (a per-run budget: the solver outlives runs).
    escapes: usize,
    pub observe: &'a mut dyn FnMut(&Iterate),
}

impl<'a> Walk<'a> {
    /// The walk at the start `x` (gradient into `g`), reported as iterate 0.
    fn start(
        p: &'a mut dyn Problem,
        x: &'a mut [f64],
        g: &'a mut [f64],
        observe: &'a mut dyn FnMut(&Iterate),
    ) -> Self {
        let e = p.gradient(x, g);
        let fmax = max_abs(g);
        observe(&Iterate {
            iteration: 0,
            energy: e,
            max_force: fmax,
            alpha: 0.0,
            kind: StepKind::Start,
            negative_pivots: 0,
            step_max: 0.0,
            step_dof: 0,
            evaluations: 1,
        });
        Walk {
            p,
            x,
            g,
            e,
            fmax,
            out: Outcome::new(),
            progress: Progress::new(e, fmax),
            escapes: 0,
            observe,
        }
    }

    /// Out of a saddle within rounding (a stall, or no acceptable step length on an indefinite
    /// Hessian): a step along the most negative curvature of the exact Hessian factorised last
    /// in `solver` at `x`, which has `negative` negative pivots ([`escape::escape_saddle`]),
    /// counted as progress; `Err(otherwise)` where none is taken (no negative pivot, or
    /// [`escape::MAX_ESCAPES`] of them this run, or no lower energy along it).
    fn escape_or_stop(
        &mut self,
        solver: &mut NewtonSolver,
        negative: usize,
        otherwise: StopReason,
    ) -> Result<(), StopReason> {
        if negative == 0 || self.escapes >= escape::MAX_ESCAPES {
            return Err(otherwise);
        }
        let Some(ldlt) = solver.ldlt.as_mut() else {
            return Err(otherwise);
        };
        let mut trial = search::Trial::new(self.x.len());
        let (step, evals) = escape::escape_saddle(self.p, ldlt, self.x, self.g, self.e, &mut trial);
        self.out.evaluations += evals;
        let step = step.ok_or(otherwise)?;
        self.out.iterations += 1;
        solver.stats.escapes += 1;
        self.escapes += 1;
        self.e = step.energy;
        self.fmax = max_abs(self.g);
        (self.observe)(&Iterate {
            iteration: self.out.iterations,
            energy: self.e,
            max_force: self.fmax,
            alpha: step.alpha,
            kind: StepKind::Escape,
            negative_pivots: negative,
            step_max: step.step_max,
            step_dof: step.step_dof,
            evaluations: evals,
        });
        self.progress.reset(self.e, self.fmax);
        Ok(())
    }

    /// Records an accepted iterate with the observer.
    fn report(
        &mut self,
        step: &Accepted,
        kind: StepKind,
        negative_pivots: usize,
        s: &[f64],
        evals: usize,
    ) {
        let (step_max, step_dof) = search::largest(s, step.alpha);
        (self.observe)(&Iterate {
            iteration: self.out.iterations,
            energy: self.e,
            max_force: self.fmax,
            alpha: step.alpha,
            kind,
            negative_pivots,
            step_max,
            step_dof,
            evaluations: evals,
        });
    }
}

/// Factorises `h` into `slot` (analysed first if the pattern, rule or ordering changed).
fn factor(
    slot: &mut Option<ModifiedLdlt>,
    stats: &mut NewtonStats,
    options: &SharedOptions,
    h: &SymCsc,
    rule: PivotRule,
    ordering: Ordering,
) -> Result<Inertia, crate::Error> {
    if !slot.as_ref().is_some_and(|l| l.matches(h, rule, ordering)) {
        let t = Instant::now();
        *slot = None;
        let l = ModifiedLdlt::analyse_with(h, rule, ordering)?;
        stats.analyses += 1;
        stats.nnz_l = l.nnz_l();
        *slot = Some(l);
        stats.analysis_seconds += t.elapsed().as_secs_f64();
    }
    let ldlt = slot.as_mut().expect("analysed above");
    options.set_floors(ldlt);
    let t = Instant::now();
    let inertia = ldlt.factorize(h)?;
    stats.factorizations += 1;
    stats.factor_seconds += t.elapsed().as_secs_f64();
    Ok(inertia)
}

/// `s = -M^{-1} g` with the factorisation in `slot`.
fn solve(slot: &mut Option<ModifiedLdlt>, stats: &mut NewtonStats, g: &[f64], s: &mut [f64]) {
    let t = Instant::now();
    for (si, gi) in s.iter_mut().zip(g) {
        *si = -gi;
    }
    slot.as_mut().expect("factorised").solve_in_place(s);
    stats.solve_seconds += t.elapsed().as_secs_f64();
}

/// The settings and budget of one run.
pub(crate) struct Run<'a> {
    pub settings: &'a Settings,
    /// The floor-relaxed tolerance.
    pub tol: f64,
    pub start: Instant,
}
