//! Quasi-static shear sweeps (docs/model.md, "Shear protocol").
//!
//! Each increment: affine step (at fixed nonaffine displacement `w`, raising `gamma` moves every
//! node by `delta_gamma * y` and re-clamps the boundary nodes, see [`crate::model`]), perturb
//! `z` (spatial runs: every step or only the first), minimise from the previous state, first
//! along the tangent of the equilibrium branch if asked ([`Predictor`]). Rows are
//! recorded at the strains of the path; between them the sweep takes increments of at most
//! `max_step`, refined where the state changes fast (see [`Stepping`]). A sweep may start from
//! the end state of another (reverse sweeps, hysteresis, preconditioning).

use crate::analysis::wrinkle_fit;
use crate::error::{check_finite, check_positive, Error};
use crate::model::{Dims, Material, Model};
use crate::network::Network;
use crate::protocol::perturb::Perturbation;
use crate::protocol::predictor::{Prediction, Predictor};
use crate::protocol::relax::{flag_collapse, State};
use crate::solve::{Report, Settings, SolverKind, StopReason};
use serde::{Deserialize, Serialize};

/// The seed of the random perturbation at step `step` of a sweep of the realisation seeded
/// `seed` that starts towards strain `first` (the first strain of its path): a hash of the
/// three, so that no two realisations, directions or steps share a stream (with `seed + step`,
/// realisation `k`'s second kick was realisation `k + 1`'s first). Independent of the solver
/// and of where the path ends, so sweeps run with other minimisers, or a prefix of a sweep
/// replayed, get the same kicks.
pub fn perturbation_stream(seed: u64, first: f64, step: u64) -> u64 {
    let mut h = blake3::Hasher::new();
    h.update(b"wrinkling perturbation stream");
    h.update(&seed.to_le_bytes());
    h.update(&first.to_bits().to_le_bytes());
    h.update(&step.to_le_bytes());
    let bytes = h.finalize();
    u64::from_le_bytes(bytes.as_bytes()[..8].try_into().expect("8 bytes"))
}

/// How increments between recorded strains are chosen.
///
/// A step is **rejected and halved** (down to `min_step`) when it changes the out-of-plane
/// amplitude `max |z|` by more than `max_dz`, or when the minimiser fails to converge; after an
/// accepted step that changed `max |z|` by less than `max_dz / 4` the next step doubles, up to
/// `max_step`. Near a wrinkling threshold `max |z|` grows fast, so steps are fine there and
/// coarse elsewhere. With `min_step == max_step` the stepping is fixed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stepping {
    pub max_step: f64,
    pub min_step: f64,
    /// Infinite (no refinement) is written as `null`, JSON having no infinity, and read back.
    #[serde(deserialize_with = "infinite_if_null")]
    pub max_dz: f64,
}

fn infinite_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

impl Stepping {
    pub fn fixed(step: f64) -> Self {
        Stepping {
            max_step: step,
            min_step: step,
            max_dz: f64::INFINITY,
        }
    }

    fn validate(&self) -> Result<(), Error> {
        check_positive("max_step", self.max_step)?;
        check_positive("min_step", self.min_step)?;
        if self.min_step > self.max_step {
            return Err(Error::invalid(
                "min_step",
                self.min_step,
                "must not exceed max_step",
            ));
        }
        if self.max_dz.is_nan() || self.max_dz <= 0.0 {
            return Err(Error::invalid("max_dz", self.max_dz, "must be > 0"));
        }
        Ok(())
    }
}

/// When the perturbation is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PerturbWhen {
    /// Before every minimisation (the paper's protocol).
    EveryStep,
    /// Only before the first minimisation of the sweep.
    Once,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    pub dims: Dims,
    /// Strains at which rows are recorded, in the order visited (up, then down for hysteresis).
    pub path: Vec<f64>,
    pub stepping: Stepping,
    pub perturb: Perturbation,
    pub perturb_when: PerturbWhen,
    /// Seed of the random perturbation (the realisation's); step `k` draws from
    /// [`perturbation_stream`]`(seed, path[0], k)`.
    pub seed: u64,
    pub solver: SolverKind,
    pub settings: Settings,
    /// Wrinkle modes `n = 1..n_max` tried by the fit.
    pub n_max: u32,
    /// Start each minimisation with the [`Predictor`] step (the minimiser's counts include it).
    /// Off in every figure configuration: see docs/solvers.md, "The tangent predictor".
    pub tangent_predictor: bool,
}

/// One recorded strain of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub gamma: f64,
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_total: f64,
    /// Wrinkle fit along `x - y`: amplitude, mode, wavelength, explained variance.
    pub amplitude: f64,
    pub mode_n: u32,
    pub wavelength: f64,
    pub r2: f64,
    /// Explained variance of the best mode along `x + y` (the wrong diagonal for `gamma > 0`).
    pub r2_plus: f64,
    pub max_z: f64,
    /// Increments taken since the previous row, and their solver totals.
    pub steps: usize,
    pub iterations: usize,
    pub evaluations: usize,
    pub factorizations: usize,
    pub seconds: f64,
    /// The last minimisation's report.
    pub converged: bool,
    pub stop_reason: String,
    pub max_force: f64,
    pub gradient_floor: f64,
}

#[derive(Clone, Debug)]
pub struct SweepResult {
    pub rows: Vec<SweepRow>,
    pub end: State,
    /// The hint the next increment would get ([`crate::solve::newton::NewtonSettings::unstable_start`]).
    pub unstable_start: bool,
}

/// Runs a sweep on `net` from `start` (or the unsheared reference state). `progress` is told
/// the current strain after every increment.
pub fn run(
    net: &Network,
    material: Material,
    spec: &SweepSpec,
    start: Option<&State>,
    progress: &mut dyn FnMut(f64),
) -> Result<SweepResult, Error> {
    spec.stepping.validate()?;
    spec.settings.check_solver(spec.solver)?;
    if spec.dims == Dims::Planar && spec.perturb != Perturbation::None {
        return Err(Error::invalid(
            "perturb",
            spec.perturb.label(),
            "moves z; a planar sweep has no z",
        ));
    }
    if spec.path.is_empty() {
        return Err(Error::invalid("path", "empty", "needs at least one strain"));
    }
    for &g in &spec.path {
        check_finite("gamma", g)?;
    }
    let mut model = Model::new(net, material, spec.dims);
    let mut x = match start {
        Some(s) => {
            if s.x.len() != s.dims.per_node() * model.free_nodes() {
                return Err(Error::invalid(
                    "start state",
                    s.x.len(),
                    "does not match the network's free nodes",
                ));
            }
            model.gamma = s.gamma;
            Model::convert(&s.x, s.dims, spec.dims)
        }
        None => vec![0.0; model.dim()],
    };
    let mut rows = Vec::with_capacity(spec.path.len());
    let mut step_index: u64 = 0;
    let mut step = spec.stepping.max_step;
    let mut dz_prev = crate::numerics::max_abs(&model.z(&x));
    let mut predictor = Predictor::with_ordering(spec.settings.newton.ordering());
    // Whether the last start the minimiser tested was unstable: after an affine step the next
    // start most likely is too (3D random networks: 42-76 negative pivots at every start).
    let mut unstable_start = false;
    for &target in &spec.path {
        let mut acc = Totals::default();
        let mut last: Option<Report> = None;
        loop {
            let remaining = target - model.gamma;
            let first = step_index == 0;
            if remaining == 0.0 && !first && last.is_some() {
                break;
            }
            let dg = remaining.signum() * remaining.abs().min(step);
            let (gamma0, x0) = (model.gamma, x.clone());
            model.gamma = if remaining.abs() <= step {
                target
            } else {
                gamma0 + dg
            };
            let perturb_now = match spec.perturb_when {
                PerturbWhen::EveryStep => true,
                PerturbWhen::Once => first,
            };
            if perturb_now && spec.dims == Dims::Spatial {
                let first = spec.path.first().copied().unwrap_or(0.0);
                let stream = perturbation_stream(spec.seed, first, step_index);
                spec.perturb.apply(net, &model, &mut x, stream)?;
            }
            let predicted = spec.tangent_predictor && model.gamma != gamma0;
            if predicted {
                acc.add_prediction(&predictor.apply(&mut model, &mut x, gamma0));
            }
            let mut settings = spec.settings.clone();
            settings.newton.confirm_minimum |= predicted;
            settings.newton.unstable_start = unstable_start;
            let mut report = spec.solver.minimize(&mut model, &mut x, &settings);
            unstable_start = report.unstable_start.unwrap_or(unstable_start);
            flag_collapse(&model, &x, &mut report);
            acc.add(&report);
            let dz = crate::numerics::max_abs(&model.z(&x));
            let too_fast = (dz - dz_prev).abs() > spec.stepping.max_dz || !report.converged;
            if too_fast && step > spec.stepping.min_step {
                // Reject: back to the previous state, smaller step.
                model.gamma = gamma0;
                x = x0;
                step = (0.5 * step).max(spec.stepping.min_step);
                continue;
            }
            if report.stop_reason == StopReason::Collapsed {
                // Past a collapsed bond the energy has no meaning (bending of a zero-length
                // segment) and every later increment starts from it: stop, do not record.
                return Err(Error::Collapsed {
                    ratio: model.min_length_ratio(&x),
                    gamma: model.gamma,
                    max_force: report.max_force,
                });
            }
            step_index += 1;
            acc.steps += 1;
            if (dz - dz_prev).abs() < 0.25 * spec.stepping.max_dz {
                step = (2.0 * step).min(spec.stepping.max_step);
            }
            dz_prev = dz;
            progress(model.gamma);
            last = Some(report);
            if model.gamma == target {
                break;
            }
        }
        rows.push(record(
            net,
            &mut model,
            &x,
            spec.n_max,
            &acc,
            last.as_ref().expect("one step"),
        )?);
    }
    let end = State {
        dims: spec.dims,
        gamma: model.gamma,
        material,
        x,
    };
    Ok(SweepResult {
        rows,
        end,
        unstable_start,
    })
}

#[derive(Default)]
struct Totals {
    steps: usize,
    iterations: usize,
    evaluations: usize,
    factorizations: usize,
    seconds: f64,
}

impl Totals {
    fn add(&mut self, r: &Report) {
        self.iterations += r.iterations;
        self.evaluations += r.evaluations;
        self.factorizations += r.factorizations;
        self.seconds += r.seconds;
    }

    fn add_prediction(&mut self, p: &Prediction) {
        self.evaluations += p.evaluations;
        self.factorizations += p.factorizations;
        self.seconds += p.seconds;
    }
}

/// Largest gap between consecutive strains of `path`, counting the first strain's distance
/// from zero: the step with which a fixed stepping visits exactly the path's strains.
pub fn largest_gap(path: &[f64]) -> f64 {
    let mut m = path.first().map_or(0.0, |g| g.abs());
    for w in path.windows(2) {
        m = m.max((w[1] - w[0]).abs());
    }
    m
}

/// The current (sheared) in-plane positions of the free nodes of state `x`: where the wrinkle
/// fits evaluate their modes.
pub fn in_plane(net: &Network, model: &Model, x: &[f64]) -> Vec<[f64; 2]> {
    let d = model.dims.per_node();
    (0..model.free_nodes())
        .map(|f| {
            let p = net.nodes[model.node_of(f)].pos;
            [p[0] + model.gamma * p[1] + x[d * f], p[1] + x[d * f + 1]]
        })
        .collect()
}

/// The wrinkle fits of state `x` along `x - y` and `x + y`, on the current (sheared) in-plane
/// positions of the free nodes ([`in_plane`]).
pub fn wrinkle_fits(
    net: &Network,
    model: &Model,
    x: &[f64],
    n_max: u32,
) -> Result<(wrinkle_fit::WrinkleFit, wrinkle_fit::WrinkleFit), Error> {
    let xy = in_plane(net, model, x);
    wrinkle_fit::fit_both(&xy, &model.z(x), net.lx, net.ly, n_max)
}

/// The row of a state `x` reached by one minimisation (`report`), as a sweep records it.
pub(crate) fn row_of(
    net: &Network,
    model: &mut Model,
    x: &[f64],
    n_max: u32,
    report: &Report,
) -> Result<SweepRow, Error> {
    let mut acc = Totals {
        steps: 1,
        ..Totals::default()
    };
    acc.add(report);
    record(net, model, x, n_max, &acc, report)
}

fn record(
    net: &Network,
    model: &mut Model,
    x: &[f64],
    n_max: u32,
    acc: &Totals,
    last: &Report,
) -> Result<SweepRow, Error> {
    let e = model.energies(x);
    let zs = model.z(x);
    let (minus, plus) = wrinkle_fits(net, model, x, n_max)?;
    let (minus, plus) = (minus.best(), plus.best());
    Ok(SweepRow {
        gamma: model.gamma,
        e_stretch: e.stretch,
        e_bend: e.bend,
        e_total: e.total(),
        amplitude: minus.amplitude,
        mode_n: minus.n,
        wavelength: minus.wavelength,
        r2: minus.r2,
        r2_plus: plus.r2,
        max_z: crate::numerics::max_abs(&zs),
        steps: acc.steps,
        iterations: acc.iterations,
        evaluations: acc.evaluations,
        factorizations: acc.factorizations,
        seconds: acc.seconds,
        converged: last.converged,
        stop_reason: last.stop_reason.name().into(),
        max_force: last.max_force,
        gradient_floor: last.gradient_floor,
    })
}
