//! Tasks: the unit of work of a figure. A task is one network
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
use crate::protocol::kick::{self, KickLoop, KickSpec};
use crate::protocol::precondition;
use crate::protocol::relax::State;
use crate::protocol::sweep::{self, SweepRow, SweepSpec};
use crate::protocol::threshold::{self, HessianSearch, HessianThreshold};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A network realisation: a pure function of these fields (docs/model.md).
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
    /// transferred onto this network at the parent's final strain (docs/model.md,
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

impl HessianTask {
    /// The exact threshold search of `network` at `lb`, marching around its continuum plate
    /// threshold with `solver`'s minimiser and settings for the planar equilibria.
    pub fn around_plate(
        network: NetworkSpec,
        lb: f64,
        solver: &super::config::SolverConfig,
    ) -> Result<Self, Error> {
        let guess = super::continuum::Continuum::of(&network, lb)?.gamma_c_plate;
        let mut search = HessianSearch::around(guess);
        // At zero strain H_zz of a random network can be singular (unstressed rods with free
        // tilts): start one march step in.
        search.gamma_start = search.gamma_step;
        search.solver = solver.kind;
        search.settings = solver.settings()?;
        Ok(HessianTask {
            network,
            lb,
            search,
        })
    }
}

/// A loop up and down a strain grid under kicks, with a minimiser judged by its force test
/// ([`crate::protocol::kick`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KickTask {
    pub network: NetworkSpec,
    pub lb: f64,
    pub spec: KickSpec,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    Sweep(SweepTask),
    Hessian(HessianTask),
    Kick(KickTask),
}

/// What a task produced.
#[derive(Clone, Debug)]
pub enum Output {
    Sweep {
        rows: Vec<SweepRow>,
        end: State,
    },
    Hessian(HessianThreshold),
    Kick {
        result: KickLoop,
        end: State,
    },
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
            Output::Kick { .. } => Err(Error::Other("a kick loop has no sweep rows".into())),
        }
    }

    pub fn end(&self) -> Result<&State, Error> {
        match self {
            Output::Sweep { end, .. } => Ok(end),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            Output::Hessian(_) => Err(Error::Other("a threshold task has no end state".into())),
            Output::Kick { end, .. } => Ok(end),
        }
    }

    pub fn threshold(&self) -> Result<&HessianThreshold, Error> {
        match self {
            Output::Hessian(t) => Ok(t),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            Output::Sweep { .. } | Output::Kick { .. } => Err(Error::Other(
                "only a threshold task has a Hessian threshold".into(),
            )),
        }
    }

    pub fn kick_loop(&self) -> Result<&KickLoop, Error> {
        match self {
            Output::Kick { result, .. } => Ok(result),
            Output::Failed(e) => Err(Error::Other(format!("the task failed: {e}"))),
            _ => Err(Error::Other("only a kick task has a kick loop".into())),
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
            Task::Kick(t) => &t.network,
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
            Task::Kick(t) => {
                let m = &t.spec.minimiser;
                let pc = m.settings.preconditioner;
                format!(
                    "{} l_b={} kick loop {} {}{} ftol {:e}{}",
                    t.network.label(),
                    t.lb,
                    t.spec.kick.label(),
                    m.solver.name(),
                    if pc.is_none() {
                        String::new()
                    } else {
                        format!(" ({} preconditioner)", pc.name())
                    },
                    m.settings.ftol,
                    match t.spec.flat_start {
                        kick::FlatStart::Planar => ", flat states from the planar minimum",
                        kick::FlatStart::Affine => "",
                    }
                )
            }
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
            Task::Kick(t) => {
                let net = t.network.build()?;
                let material = Material::from_lb(check_positive("l_b", t.lb)?);
                Ok(match kick::run(&net, material, &t.spec) {
                    Ok((result, end)) => Output::Kick { result, end },
                    Err(e) => Output::Failed(e.to_string()),
                })
            }
        }
    }
}

/// Payload file names in a cache entry.
pub const ROWS_FILE: &str = "rows.parquet";
pub const STATE_FILE: &str = "state.bin";
pub const THRESHOLD_FILE: &str = "threshold.json";
pub const FAILED_FILE: &str = "failed.txt";
/// A kick loop: its tables (up, planar reference, reverse sweep; absent where empty) and the
/// rest of [`KickLoop`].
pub const KICK_UP_FILE: &str = "up.parquet";
pub const KICK_PLANAR_FILE: &str = "planar.parquet";
pub const KICK_DOWN_FILE: &str = "down.parquet";
pub const KICK_FILE: &str = "kick.json";

/// [`KickLoop`] but its tables.
#[derive(Serialize, Deserialize)]
struct KickRest {
    onset: Option<usize>,
    escape: Option<SweepRow>,
    kick_amplitude: Vec<f64>,
}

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
        Output::Kick { result, end } => {
            let mut files = Vec::new();
            for (name, rows) in [
                (KICK_UP_FILE, &result.up),
                (KICK_PLANAR_FILE, &result.planar),
                (KICK_DOWN_FILE, &result.down),
            ] {
                if !rows.is_empty() {
                    files.push((name.into(), crate::io::parquet::to_bytes(rows, params)?));
                }
            }
            let rest = KickRest {
                onset: result.onset,
                escape: result.escape.clone(),
                kick_amplitude: result.kick_amplitude.clone(),
            };
            let mut b = serde_json::to_vec_pretty(&rest)
                .map_err(|e| Error::Other(format!("kick loop encoding: {e}")))?;
            b.push(b'\n');
            files.push((KICK_FILE.into(), b));
            files.push((STATE_FILE.into(), encode_state(end)));
            files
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
    if let Some(b) = entry.file(KICK_FILE) {
        let rest: KickRest =
            serde_json::from_slice(b).map_err(|e| Error::Other(format!("{KICK_FILE}: {e}")))?;
        let table = |name: &str| -> Result<Vec<SweepRow>, Error> {
            match entry.file(name) {
                Some(b) => crate::io::parquet::rows(&crate::io::parquet::from_bytes(b)?.frame),
                None => Ok(Vec::new()),
            }
        };
        let state = entry
            .file(STATE_FILE)
            .ok_or_else(|| Error::Other(format!("cache entry without {STATE_FILE}")))?;
        return Ok(Output::Kick {
            result: KickLoop {
                up: table(KICK_UP_FILE)?,
                planar: table(KICK_PLANAR_FILE)?,
                onset: rest.onset,
                escape: rest.escape,
                down: table(KICK_DOWN_FILE)?,
                kick_amplitude: rest.kick_amplitude,
            },
            end: decode_state(state)?,
        });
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

/// Decodes [`STATE_FILE`] as written by [`encode`]; a malformed file is an error naming it.
pub fn decode_state(b: &[u8]) -> Result<State, Error> {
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

    /// The wrinkled (3D) sweep of `network` over `path` from the end state of `from`.
    pub fn continued(
        &self,
        network: &NetworkSpec,
        path: Vec<f64>,
        from: &SweepTask,
    ) -> Result<SweepTask, Error> {
        self.task(
            network,
            Dims::Spatial,
            path,
            Start::Continue(Box::new(from.clone())),
        )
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

/// A seed and its wrinkled and planar rows, or why the pair is left out.
pub type SeedPair<'a> = (u64, Result<[&'a [SweepRow]; 2], String>);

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

    /// Per seed of density `densities[di]`, from the outputs of [`Ensemble::tasks`]: the seed
    /// and its wrinkled and planar rows, or why the pair is left out (a failed task, a strain
    /// at which the minimiser did not converge).
    pub fn pairs<'a>(&self, outputs: &'a [Arc<Output>], di: usize) -> Vec<SeedPair<'a>> {
        let first = 2 * di * self.seeds.len();
        self.seeds
            .iter()
            .zip(outputs[first..].chunks(2))
            .map(|(&seed, o)| {
                let pair = super::stats::converged(&o[0], "wrinkled")
                    .and_then(|w| Ok([w, super::stats::converged(&o[1], "planar")?]));
                (seed, pair)
            })
            .collect()
    }
}

/// Preconditioning (docs/model.md): a regular source network is swept up to each `gamma0` with its
/// own perturbation; its wrinkled field is transferred onto a random network, which is swept on
/// from there without perturbation (Figs. 2(b) and 3(b) share these tasks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Precondition {
    /// Regular source network `eta'` and cell.
    pub eta_prime: u32,
    pub lx: f64,
    pub ly: f64,
    /// Strains at which the source's wrinkled state is transferred (strains of the sweep).
    pub gamma0: Vec<f64>,
    /// Perturbation of the source's own up-sweep.
    pub perturb: String,
}

impl Precondition {
    /// Per `gamma0`: the sweep of `net` over the strains of `sweep` from `gamma0` on, started
    /// from the source's state there.
    pub fn tasks(&self, net: &NetworkSpec, sweep: &SweepConfig) -> Result<Vec<Task>, Error> {
        let path = sweep.gammas.values()?;
        let source = NetworkSpec::triangular(self.eta_prime, self.lx, self.ly);
        let mut quiet = sweep.clone();
        quiet.perturb = "none".into();
        let mut src_cfg = sweep.clone();
        src_cfg.perturb = self.perturb.clone();
        self.gamma0
            .iter()
            .map(|&g0| {
                let src_path: Vec<f64> = path.iter().copied().filter(|&g| g <= g0).collect();
                if src_path.last() != Some(&g0) {
                    return Err(Error::invalid(
                        "gamma0",
                        g0,
                        "must be one of the sweep's strains",
                    ));
                }
                let rest = path.iter().copied().filter(|&g| g >= g0).collect();
                let src = src_cfg.task(&source, Dims::Spatial, src_path, Start::Reference)?;
                let start = Start::Precondition(Box::new(src));
                Ok(Task::Sweep(quiet.task(net, Dims::Spatial, rest, start)?))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cache::Entry;
    use crate::protocol::threshold::HzzPoint;

    /// A cached threshold must decode to the bits that were computed (JSON parsing is exact
    /// only with serde_json's `float_roundtrip`; without it this value came back 1 ulp off).
    #[test]
    fn cached_outputs_decode_to_the_computed_bits() {
        // Thresholds the quick fig2a computed (gamma_c, lambda_below, bracket start), and
        // extremes.
        let awkward = [
            0.00028536183876885654,
            1.1148119910530292e-17,
            0.00028536181995066664,
            0.0010215423510091942,
            1.8506304553187382e-16,
            0.0010215420499224289,
            8.09426128715991e-05,
            1.6323487909531617e-16,
            8.094258269002257e-05,
            0.000341782466813885,
            4.964329359689834e-16,
            0.00034178240277138564,
            3.114554607958957e-05,
            5.9973814960153766e-12,
            3.114553725349193e-05,
            0.00012459212833654674,
            5.3503055651734295e-12,
            0.00012459209683731662,
            9.956630183087614e-05,
            1.7000840139680057e-16,
            9.95662774741246e-05,
            3.132016361515666e-05,
            2.0285178628923085e-16,
            3.1320163615097604e-05,
            0.0004985277575847293,
            3.130360004307253e-12,
            0.0004985276838295091,
            0.0001252907603764507,
            1.0599194256558951e-10,
            0.00012529063693655261,
            0.0005013248796127959,
            2.446812378399636e-16,
            0.0005013248796116556,
            0.0012532551086812795,
            1.448895069970763e-16,
            0.0012532545108807128,
            1.0 / 3.0,
            -7.1e-300,
        ];
        let t = HessianThreshold {
            gamma_c: awkward[0],
            bracket: (awkward[1], awkward[2]),
            lambda_below: awkward[3],
            lambda_above: f64::MIN_POSITIVE,
            points: awkward
                .iter()
                .map(|&v| HzzPoint {
                    gamma: v,
                    lambda_min: -v,
                    lambda_error: v * 1e-3,
                    negative: 3,
                    energy: v,
                    converged: true,
                })
                .collect(),
            seconds: 0.1,
            factorizations: 17,
        };
        let files = encode(&Output::Hessian(t.clone()), &serde_json::json!({})).unwrap();
        let Output::Hessian(back) = decode(&Entry { files }).unwrap() else {
            panic!("not a threshold")
        };
        let bits = |h: &HessianThreshold| {
            let mut b = vec![
                h.gamma_c,
                h.bracket.0,
                h.bracket.1,
                h.lambda_below,
                h.lambda_above,
            ];
            for p in &h.points {
                b.extend([p.gamma, p.lambda_min, p.lambda_error, p.energy]);
            }
            b.into_iter().map(f64::to_bits).collect::<Vec<_>>()
        };
        assert_eq!(bits(&back), bits(&t));
        assert_eq!(back.factorizations, 17);
        // An entry recorded before the count decodes with none.
        let mut old = serde_json::to_value(&t).unwrap();
        old.as_object_mut().unwrap().remove("factorizations");
        let old: HessianThreshold = serde_json::from_value(old).unwrap();
        assert_eq!((old.factorizations, old.gamma_c), (0, t.gamma_c));

        let end = State {
            dims: Dims::Spatial,
            gamma: awkward[0],
            material: Material::from_lb(2.5e-3),
            x: awkward.to_vec(),
        };
        let back = decode_state(&encode_state(&end)).unwrap();
        assert_eq!(
            back.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            end.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(back.gamma.to_bits(), end.gamma.to_bits());
        assert!(
            decode_state(&encode_state(&end)[..40]).is_err(),
            "truncated state refused"
        );
    }
}
