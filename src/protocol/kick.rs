//! The wrinkling onset and loop of a minimiser judged by its force test alone
//! (docs/replay.md): the paper's protocol, a kick of `z` before every minimisation and a
//! minimiser stopped once the max force is at most its tolerance, swept up a strain grid until
//! the state wrinkles and back down again.
//!
//! A state whose forces are below the tolerance is accepted whatever its curvature, so past the
//! planar state's instability a flat state is kept wherever the kick and what the minimiser
//! makes of it leave out-of-plane forces below the tolerance: a saddle taken for a minimum. The
//! first grid strain at which the minimiser leaves the plane is its `gamma_{c,r}`.
//!
//! Each up-increment sets the strain (the affine step: the state holds nonaffine
//! displacements), kicks `z` and minimises with the minimiser under test. With
//! [`FlatStart::Planar`] the in-plane part of each flat state is first replaced by the converged
//! planar minimum of the same strain (the planar reference path), so that only the
//! out-of-plane relaxation is left to the minimiser: on random networks plain CG cannot relax
//! the in-plane response to an affine step in practical time. Once wrinkled, the state is
//! relaxed by the `wrinkled` minimiser (the same one unless set), which also takes the reverse
//! sweep from the last up strain down the grid, kicked as on the way up, until it has been flat
//! for `after` strains.

use crate::analysis::wrinkle_fit::WrinkleFit;
use crate::error::{check_finite, Error};
use crate::model::{Dims, Material, Model};
use crate::network::Network;
use crate::protocol::perturb::Perturbation;
use crate::protocol::relax::flag_collapse;
use crate::protocol::relax::State;
use crate::protocol::sweep::{self, PerturbWhen, Stepping, SweepRow, SweepSpec};
use crate::protocol::threshold::WrinkleCriterion;
use crate::solve::{Problem, Settings, SolverKind, StopReason};
use crate::sparse::SymCsc;
use serde::{Deserialize, Serialize};

/// A minimiser and its stopping rules.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Minimiser {
    pub solver: SolverKind,
    pub settings: Settings,
}

/// Where a flat up-increment starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlatStart {
    /// The previous state at the new strain (the paper's protocol).
    Affine,
    /// The converged planar minimum of the new strain in plane, the previous state's `z`.
    Planar,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickSpec {
    /// Ascending strains of the up sweep; the reverse sweep visits them downwards.
    pub grid: Vec<f64>,
    /// Added to `z` before every minimisation (not before the `wrinkled` minimiser's first
    /// relaxation of the escaped state, which is the same strain and state).
    pub kick: Perturbation,
    /// Seed of the kicks: strain `g` of the up sweep draws from
    /// [`sweep::perturbation_stream`]`(seed, g, 0)`, of the reverse sweep `(seed, g, 1)`.
    pub seed: u64,
    /// The minimiser under test.
    pub minimiser: Minimiser,
    pub flat_start: FlatStart,
    /// Relaxes every state from the onset on; `None`: the minimiser under test.
    pub wrinkled: Option<Minimiser>,
    /// The converged planar reference (its energies give `E_pl`).
    pub planar: Minimiser,
    /// Up strains recorded past the onset, and flat strains of the reverse sweep before it
    /// stops.
    pub after: usize,
    pub criterion: WrinkleCriterion,
    pub n_max: u32,
}

/// What a kick loop found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickLoop {
    /// One row per up strain: the minimiser under test's state up to the onset, the
    /// `wrinkled` minimiser's from the onset on.
    pub up: Vec<SweepRow>,
    /// The converged planar reference at the strains of `up`.
    pub planar: Vec<SweepRow>,
    /// Index into `up` of the first wrinkled strain (`gamma_{c,r}`); `None`: flat over the grid.
    pub onset: Option<usize>,
    /// The minimiser under test's own state at the onset, before the `wrinkled` minimiser
    /// relaxed it (only where that is another minimiser).
    pub escape: Option<SweepRow>,
    /// The reverse sweep from the last up strain, one row per grid strain below it.
    pub down: Vec<SweepRow>,
    /// The amplitude the kicks alone would have given each row's state (the best mode of
    /// their sum), which [`KickSpec::criterion`] compares with: `up` then `down`.
    pub kick_amplitude: Vec<f64>,
}

impl KickLoop {
    /// Whether `row` is wrinkled: its best mode is a coherent wrinkle more than
    /// `criterion.amp_factor` times larger than the kick amplitude `reference`
    /// ([`KickLoop::kick_amplitude`], at least the kick's `eps`).
    pub fn wrinkled(criterion: &WrinkleCriterion, row: &SweepRow, reference: f64) -> bool {
        row.amplitude > criterion.amp_factor * reference && row.r2 >= criterion.min_r2
    }
}

/// Runs the loop on `net`; also returns the end state.
pub fn run(net: &Network, material: Material, spec: &KickSpec) -> Result<(KickLoop, State), Error> {
    if spec.grid.is_empty() {
        return Err(Error::invalid("grid", "empty", "needs at least one strain"));
    }
    for w in spec.grid.windows(2) {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::invalid("grid", w[1], "must be ascending"));
        }
    }
    for &g in &spec.grid {
        check_finite("grid strain", g)?;
    }
    if spec.grid[0] <= 0.0 {
        return Err(Error::invalid(
            "grid",
            spec.grid[0],
            "must start above zero",
        ));
    }
    if spec.kick == Perturbation::None {
        return Err(Error::invalid("kick", "none", "a kick loop needs a kick"));
    }
    let wrinkled_minimiser = spec.wrinkled.as_ref().unwrap_or(&spec.minimiser);
    for m in [&spec.minimiser, wrinkled_minimiser, &spec.planar] {
        m.settings.check_solver(m.solver)?;
    }
    let mut model = Model::new(net, material, Dims::Spatial);
    let mut kicks = vec![0.0; model.dim()];
    let mut x = vec![0.0; model.dim()];
    let mut planar = State {
        dims: Dims::Planar,
        gamma: 0.0,
        material,
        x: vec![0.0; 2 * model.free_nodes()],
    };
    let mut out = KickLoop {
        up: Vec::new(),
        planar: Vec::new(),
        onset: None,
        escape: None,
        down: Vec::new(),
        kick_amplitude: Vec::new(),
    };
    let mut gamma = 0.0;
    for &g in &spec.grid {
        let (prow, pend) = relax(net, material, &spec.planar, &planar, g, spec.n_max)?;
        planar = pend;
        out.planar.push(prow);
        let flat = out.onset.is_none();
        if flat && spec.flat_start == FlatStart::Planar {
            for (f, p) in planar.x.chunks_exact(2).enumerate() {
                x[3 * f] = p[0];
                x[3 * f + 1] = p[1];
            }
        }
        let m = if flat {
            &spec.minimiser
        } else {
            wrinkled_minimiser
        };
        let stream = sweep::perturbation_stream(spec.seed, g, 0);
        let start = kicked(net, &mut model, spec.kick, &mut kicks, &x, g, stream)?;
        let reference = kick_amplitude(net, &model, &kicks, spec.n_max)?.max(spec.kick.eps());
        // Watched only where another minimiser takes over the wrinkled state.
        let (mut row, mut end) = if flat && spec.wrinkled.is_some() {
            let watch = Watch {
                criterion: spec.criterion,
                reference,
                n_max: spec.n_max,
            };
            watched(net, &mut model, m, start, watch)?
        } else {
            relax(net, material, m, &start, g, spec.n_max)?
        };
        if flat && KickLoop::wrinkled(&spec.criterion, &row, reference) {
            out.onset = Some(out.up.len());
            if spec.wrinkled.is_some() {
                let (r, e) = relax(net, material, wrinkled_minimiser, &end, g, spec.n_max)?;
                out.escape = Some(std::mem::replace(&mut row, r));
                end = e;
            }
        }
        x = end.x;
        gamma = g;
        out.up.push(row);
        out.kick_amplitude.push(reference);
        if let Some(o) = out.onset {
            if out.up.len() > o + spec.after {
                break;
            }
        }
    }
    if out.onset.is_some() {
        let mut flat_run = 0;
        let top = gamma;
        for &g in spec.grid.iter().rev().filter(|&&g| g < top) {
            let stream = sweep::perturbation_stream(spec.seed, g, 1);
            let start = kicked(net, &mut model, spec.kick, &mut kicks, &x, g, stream)?;
            let (row, end) = relax(net, material, wrinkled_minimiser, &start, g, spec.n_max)?;
            let reference = kick_amplitude(net, &model, &kicks, spec.n_max)?.max(spec.kick.eps());
            flat_run = if KickLoop::wrinkled(&spec.criterion, &row, reference) {
                0
            } else {
                flat_run + 1
            };
            x = end.x;
            gamma = g;
            out.down.push(row);
            out.kick_amplitude.push(reference);
            if flat_run >= spec.after {
                break;
            }
        }
    }
    let end = State {
        dims: Dims::Spatial,
        gamma,
        material,
        x,
    };
    Ok((out, end))
}

/// `x` at strain `g` with the kick drawn from `stream` added to its `z` (and to the running
/// sum `kicks`), exactly as a sweep adds it.
fn kicked(
    net: &Network,
    model: &mut Model,
    kick: Perturbation,
    kicks: &mut [f64],
    x: &[f64],
    g: f64,
    stream: u64,
) -> Result<State, Error> {
    model.gamma = g;
    let mut y = x.to_vec();
    kick.apply(net, model, &mut y, stream)?;
    // The kick alone, on the same in-plane positions (a sine kick reads them).
    let mut alone: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| if i % 3 == 2 { 0.0 } else { v })
        .collect();
    kick.apply(net, model, &mut alone, stream)?;
    for (k, a) in kicks.iter_mut().zip(&alone).skip(2).step_by(3) {
        *k += a;
    }
    Ok(State {
        dims: Dims::Spatial,
        gamma: g,
        material: model.material,
        x: y,
    })
}

/// The largest mode amplitude of the summed kicks alone (on the reference positions).
fn kick_amplitude(net: &Network, model: &Model, kicks: &[f64], n_max: u32) -> Result<f64, Error> {
    let (minus, _): (WrinkleFit, WrinkleFit) = sweep::wrinkle_fits(net, model, kicks, n_max)?;
    Ok(minus.modes.iter().map(|m| m.amplitude).fold(0.0, f64::max))
}

/// What ends a flat state's minimisation early: the state has left the plane
/// ([`KickLoop::wrinkled`] against the kick amplitude `reference`), which answers what the
/// minimiser under test is run for (it did not accept the flat state). Plain CG on a random
/// network that has left the plane does not converge in practical time (50 000 iterations at
/// `gamma = 0.01` without meeting 1e-8), and the `wrinkled` minimiser relaxes it from there.
#[derive(Clone, Copy)]
struct Watch {
    criterion: WrinkleCriterion,
    reference: f64,
    n_max: u32,
}

/// The model at a fixed strain as a [`Problem`] whose runs [`Watch`] may end.
struct Watched<'a> {
    net: &'a Network,
    model: &'a mut Model,
    watch: Watch,
}

impl Problem for Watched<'_> {
    fn dim(&self) -> usize {
        self.model.dim()
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        Problem::energy(self.model, x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        Problem::gradient(self.model, x, g)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        Problem::hessian(self.model, x)
    }
    fn projected_hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        Problem::projected_hessian(self.model, x)
    }
    fn step_limit(&mut self, x: &[f64], s: &[f64], fraction: f64) -> f64 {
        Problem::step_limit(self.model, x, s, fraction)
    }
    fn gradient_floor(&mut self, x: &[f64]) -> f64 {
        Problem::gradient_floor(self.model, x)
    }
    fn interrupt(&mut self, x: &[f64]) -> bool {
        match sweep::wrinkle_fits(self.net, self.model, x, self.watch.n_max) {
            Ok((minus, _)) => {
                let b = minus.best();
                b.amplitude > self.watch.criterion.amp_factor * self.watch.reference
                    && b.r2 >= self.watch.criterion.min_r2
            }
            Err(_) => false,
        }
    }
}

/// One minimisation by `m` of `start` at its own strain, which [`Watch`] ends once the state
/// has left the plane; recorded and flagged as a sweep's.
fn watched(
    net: &Network,
    model: &mut Model,
    m: &Minimiser,
    start: State,
    watch: Watch,
) -> Result<(SweepRow, State), Error> {
    model.gamma = start.gamma;
    let mut x = start.x;
    let mut report = {
        let mut p = Watched { net, model, watch };
        m.solver.minimize(&mut p, &mut x, &m.settings)
    };
    flag_collapse(model, &x, &mut report);
    if report.stop_reason == StopReason::Collapsed {
        return Err(Error::Collapsed {
            ratio: model.min_length_ratio(&x),
            gamma: model.gamma,
            max_force: report.max_force,
        });
    }
    let row = sweep::row_of(net, model, &x, watch.n_max, &report)?;
    Ok((
        row,
        State {
            dims: Dims::Spatial,
            gamma: start.gamma,
            material: start.material,
            x,
        },
    ))
}

/// One minimisation by `m` of `start` taken to strain `g` in one increment, as a single-strain
/// sweep without a kick, so that its row is recorded and flagged as every sweep's.
fn relax(
    net: &Network,
    material: Material,
    m: &Minimiser,
    start: &State,
    g: f64,
    n_max: u32,
) -> Result<(SweepRow, State), Error> {
    let gap = (g - start.gamma).abs();
    let spec = SweepSpec {
        dims: start.dims,
        path: vec![g],
        stepping: Stepping::fixed(if gap > 0.0 { gap } else { g.abs() }),
        perturb: Perturbation::None,
        perturb_when: PerturbWhen::EveryStep,
        seed: 0,
        solver: m.solver,
        settings: m.settings.clone(),
        n_max,
        tangent_predictor: false,
    };
    let res = sweep::run(net, material, &spec, Some(start), &mut |_| {})?;
    let row = res.rows.into_iter().next().expect("one strain");
    Ok((row, res.end))
}
