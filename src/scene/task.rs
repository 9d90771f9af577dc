//! Tasks: the unit of work of a figure (issue 5, "How they run"). A task is one network
//! realisation times one sweep or one threshold search, described completely by a serde value,
//! so its cache key ([`crate::io::cache::Key`]) covers everything that determines its result.
//!
//! A sweep may start where another sweep ended ([`Start::Continue`]: reverse sweeps,
//! hysteresis) or from the wrinkled field of another network transferred onto this one
//! ([`Start::Precondition`]); the parent task is part of the description, so a changed parent
//! changes the key of everything built on it.

use crate::error::{check_positive, Error};
use crate::model::{Dims, Material};
use crate::network::{random, triangular, Network, NetworkKind};
use crate::protocol::precondition;
use crate::protocol::relax::State;
use crate::protocol::sweep::{self, SweepRow, SweepSpec};
use crate::protocol::threshold::{self, HessianSearch, HessianThreshold};
use serde::{Deserialize, Serialize};

/// A network realisation: a pure function of these fields (MODEL.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkSpec {
    pub kind: NetworkKind,
    /// Random: `eta`; triangular: `eta'` (an integer).
    pub eta: f64,
    pub lx: f64,
    pub ly: f64,
    /// Seed of a random network (0 for triangular ones, which have none).
    pub seed: u64,
}

impl NetworkSpec {
    pub fn random(eta: f64, lx: f64, ly: f64, seed: u64) -> Self {
        NetworkSpec {
            kind: NetworkKind::Random,
            eta,
            lx,
            ly,
            seed,
        }
    }

    pub fn triangular(eta_prime: u32, lx: f64, ly: f64) -> Self {
        NetworkSpec {
            kind: NetworkKind::Triangular,
            eta: eta_prime as f64,
            lx,
            ly,
            seed: 0,
        }
    }

    pub fn build(&self) -> Result<Network, Error> {
        match self.kind {
            NetworkKind::Random => random::generate(self.eta, self.lx, self.ly, self.seed),
            NetworkKind::Triangular => {
                if self.eta.fract() != 0.0 || self.eta < 3.0 || self.eta > 1e6 {
                    return Err(Error::invalid("eta'", self.eta, "must be an integer >= 3"));
                }
                triangular::generate(self.eta as u32, self.lx, self.ly)
            }
        }
    }

    /// A short label: `random eta=47 seed 3`, `triangular eta'=30`.
    pub fn label(&self) -> String {
        match self.kind {
            NetworkKind::Random => format!("random eta={} seed {}", self.eta, self.seed),
            NetworkKind::Triangular => format!("triangular eta'={}", self.eta),
        }
    }
}

/// Where a sweep starts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// The unsheared reference state.
    Reference,
    /// The end state of another sweep of the same network.
    Continue(Box<SweepTask>),
    /// The end state of a sweep of another network (a triangular one), its displacement field
    /// transferred onto this network at the parent's final strain (MODEL.md,
    /// "Preconditioning").
    Precondition(Box<SweepTask>),
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepTask {
    pub network: NetworkSpec,
    pub lb: f64,
    pub sweep: SweepSpec,
    pub start: Start,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HessianTask {
    pub network: NetworkSpec,
    pub lb: f64,
    pub search: HessianSearch,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    Sweep(SweepTask),
    Hessian(HessianTask),
}

/// What a task produced.
#[derive(Clone, Debug)]
pub enum Output {
    Sweep {
        rows: Vec<SweepRow>,
        end: State,
    },
    Hessian(HessianThreshold),
    /// The task failed with this error (deterministically: a failure is a result too, cached
    /// like any other so a rerun does not repeat it; figures report it).
    Failed(String),
}

impl Output {
    pub fn rows(&self) -> Result<&[SweepRow], Error> {
        match self {
            Output::Sweep { rows, .. } => Ok(rows),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            Output::Hessian(_) => Err(Error::Other("a threshold task has no sweep rows".into())),
        }
    }

    pub fn end(&self) -> Result<&State, Error> {
        match self {
            Output::Sweep { end, .. } => Ok(end),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            Output::Hessian(_) => Err(Error::Other("a threshold task has no end state".into())),
        }
    }

    pub fn threshold(&self) -> Result<&HessianThreshold, Error> {
        match self {
            Output::Hessian(t) => Ok(t),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            Output::Sweep { .. } => {
                Err(Error::Other("a sweep task has no Hessian threshold".into()))
            }
        }
    }
}

impl Task {
    /// The task this one starts from, if any (it must be computed first).
    pub fn parent(&self) -> Option<Task> {
        match self {
            Task::Sweep(SweepTask {
                start: Start::Continue(p) | Start::Precondition(p),
                ..
            }) => Some(Task::Sweep((**p).clone())),
            _ => None,
        }
    }

    pub fn network(&self) -> &NetworkSpec {
        match self {
            Task::Sweep(t) => &t.network,
            Task::Hessian(t) => &t.network,
        }
    }

    /// One line for progress bars and task lists.
    pub fn label(&self) -> String {
        match self {
            Task::Sweep(t) => {
                let dims = match t.sweep.dims {
                    Dims::Planar => "planar",
                    Dims::Spatial => "3D",
                };
                let (a, b) = (
                    t.sweep.path.first().copied().unwrap_or(0.0),
                    t.sweep.path.last().copied().unwrap_or(0.0),
                );
                let start = match &t.start {
                    Start::Reference => "",
                    Start::Continue(_) => " (continued)",
                    Start::Precondition(_) => " (preconditioned)",
                };
                format!(
                    "{} l_b={} {dims} {} sweep {a}..{b}{start}",
                    t.network.label(),
                    t.lb,
                    t.sweep.perturb.label()
                )
            }
            Task::Hessian(t) => format!("{} l_b={} Hessian threshold", t.network.label(), t.lb),
        }
    }

    /// Runs the task. `parent` is the output of [`Task::parent`]; `progress` is told the
    /// current strain. Bad parameters (the network, `l_b`) are errors; a failure of the
    /// protocol itself (no threshold in range, a failed parent) is the output
    /// [`Output::Failed`], which figures report.
    pub fn compute(
        &self,
        parent: Option<&Output>,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Output, Error> {
        match self {
            Task::Sweep(t) => {
                let net = t.network.build()?;
                let material = Material::from_lb(check_positive("l_b", t.lb)?);
                if let Some(Output::Failed(e)) = parent {
                    return Ok(Output::Failed(format!("parent task failed: {e}")));
                }
                let start = match (&t.start, parent) {
                    (Start::Reference, _) => None,
                    (Start::Continue(_), Some(p)) => Some(p.end()?.clone()),
                    (Start::Precondition(src), Some(p)) => {
                        let src_net = src.network.build()?;
                        let end = p.end()?;
                        let x = crate::model::Model::convert(&end.x, end.dims, Dims::Spatial);
                        match precondition::transfer(&src_net, &x, end.gamma, &net, material) {
                            Ok(s) => Some(s),
                            Err(e) => return Ok(Output::Failed(e.to_string())),
                        }
                    }
                    (_, None) => {
                        return Err(Error::Other(format!(
                            "task `{}` needs its parent's result",
                            self.label()
                        )))
                    }
                };
                Ok(
                    match sweep::run(&net, material, &t.sweep, start.as_ref(), progress) {
                        Ok(res) => Output::Sweep {
                            rows: res.rows,
                            end: res.end,
                        },
                        Err(e) => Output::Failed(e.to_string()),
                    },
                )
            }
            Task::Hessian(t) => {
                let net = t.network.build()?;
                let material = Material::from_lb(check_positive("l_b", t.lb)?);
                Ok(
                    match threshold::hessian_threshold(&net, material, &t.search) {
                        Ok(h) => Output::Hessian(h),
                        Err(e) => Output::Failed(e.to_string()),
                    },
                )
            }
        }
    }
}

/// Payload file names in a cache entry.
pub const ROWS_FILE: &str = "rows.parquet";
pub const STATE_FILE: &str = "state.bin";
pub const THRESHOLD_FILE: &str = "threshold.json";
pub const FAILED_FILE: &str = "failed.txt";

const STATE_MAGIC: &[u8; 8] = b"WRKSTAT1";

/// The cache payload of an output; `params` (the task description) goes into the Parquet
/// metadata so a table found on disk says how it was made.
pub fn encode(out: &Output, params: &serde_json::Value) -> Result<Vec<(String, Vec<u8>)>, Error> {
    Ok(match out {
        Output::Sweep { rows, end } => vec![
            (
                ROWS_FILE.into(),
                crate::io::parquet::to_bytes(rows, params)?,
            ),
            (STATE_FILE.into(), encode_state(end)),
        ],
        Output::Hessian(t) => {
            let mut b = serde_json::to_vec_pretty(t)
                .map_err(|e| Error::Other(format!("threshold encoding: {e}")))?;
            b.push(b'\n');
            vec![(THRESHOLD_FILE.into(), b)]
        }
        Output::Failed(e) => vec![(FAILED_FILE.into(), e.as_bytes().to_vec())],
    })
}

/// Decodes a payload written by [`encode`]; any mismatch is an error naming the file.
pub fn decode(entry: &crate::io::cache::Entry) -> Result<Output, Error> {
    if let Some(b) = entry.file(FAILED_FILE) {
        return Ok(Output::Failed(String::from_utf8_lossy(b).into_owned()));
    }
    if let Some(b) = entry.file(THRESHOLD_FILE) {
        let t = serde_json::from_slice(b)
            .map_err(|e| Error::Other(format!("{THRESHOLD_FILE}: {e}")))?;
        return Ok(Output::Hessian(t));
    }
    let rows = entry
        .file(ROWS_FILE)
        .ok_or_else(|| Error::Other(format!("cache entry without {ROWS_FILE}")))?;
    let table = crate::io::parquet::from_bytes(rows)?;
    let rows = crate::io::parquet::rows(&table.frame)?;
    let state = entry
        .file(STATE_FILE)
        .ok_or_else(|| Error::Other(format!("cache entry without {STATE_FILE}")))?;
    Ok(Output::Sweep {
        rows,
        end: decode_state(state)?,
    })
}

/// Exact binary form of a state: magic, dims, `gamma`, `mu`, `kappa`, `n`, then `n` floats,
/// all little-endian.
fn encode_state(s: &State) -> Vec<u8> {
    let mut b = Vec::with_capacity(8 + 1 + 32 + 8 * s.x.len());
    b.extend_from_slice(STATE_MAGIC);
    b.push(s.dims.per_node() as u8);
    for v in [s.gamma, s.material.mu, s.material.kappa] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&(s.x.len() as u64).to_le_bytes());
    for v in &s.x {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

fn decode_state(b: &[u8]) -> Result<State, Error> {
    let bad = |why: &str| Error::Other(format!("{STATE_FILE}: {why}"));
    if b.len() < 41 || &b[..8] != STATE_MAGIC {
        return Err(bad("not a state (magic or length)"));
    }
    let dims = match b[8] {
        2 => Dims::Planar,
        3 => Dims::Spatial,
        _ => return Err(bad("unknown dimension")),
    };
    let f = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
    let n = u64::from_le_bytes(b[33..41].try_into().expect("8 bytes")) as usize;
    if b.len() != 41 + 8 * n {
        return Err(bad("length does not match its count"));
    }
    Ok(State {
        dims,
        gamma: f(9),
        material: Material {
            mu: f(17),
            kappa: f(25),
        },
        x: (0..n).map(|k| f(41 + 8 * k)).collect(),
    })
}

/// The shared sweep settings of the energy-ratio figures (2b, 2c, S, 1): random networks swept
/// up over one path, wrinkled (perturbation before every step) and planar.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    pub lb: f64,
    pub gammas: super::config::Range,
    /// `random:EPS` or `sine:EPS[:N]` (spatial runs only).
    pub perturb: String,
    pub n_max: u32,
    pub solver: super::config::SolverConfig,
}

impl SweepConfig {
    /// The sweep task of `network` over `path` in `dims`, from `start`; the perturbation's seed
    /// is the network's seed.
    pub fn task(
        &self,
        network: &NetworkSpec,
        dims: Dims,
        path: Vec<f64>,
        start: Start,
    ) -> Result<SweepTask, Error> {
        check_positive("lb", self.lb)?;
        Ok(SweepTask {
            network: network.clone(),
            lb: self.lb,
            sweep: super::config::sweep_spec(
                dims,
                path,
                &self.perturb,
                network.seed,
                &self.solver,
                self.n_max,
            )?,
            start,
        })
    }

    /// Wrinkled and planar up-sweeps of `network` over the configured strains.
    pub fn pair(&self, network: &NetworkSpec) -> Result<[Task; 2], Error> {
        let path = self.gammas.values()?;
        Ok([
            Task::Sweep(self.task(network, Dims::Spatial, path.clone(), Start::Reference)?),
            Task::Sweep(self.task(network, Dims::Planar, path, Start::Reference)?),
        ])
    }
}

/// Random networks of several densities and realisations, each swept up wrinkled and planar
/// over the same strains: the configuration of Figs. 2(c) and S, which share these tasks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ensemble {
    pub densities: Vec<f64>,
    pub seeds: Vec<u64>,
    pub lx: f64,
    pub ly: f64,
    pub sweep: SweepConfig,
}

impl Ensemble {
    /// Per density, per seed: the wrinkled then the planar sweep.
    pub fn tasks(&self) -> Result<Vec<Task>, Error> {
        let mut v = Vec::new();
        for &eta in &self.densities {
            for &seed in &self.seeds {
                v.extend(
                    self.sweep
                        .pair(&NetworkSpec::random(eta, self.lx, self.ly, seed))?,
                );
            }
        }
        Ok(v)
    }
}
