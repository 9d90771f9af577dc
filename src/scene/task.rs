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
use crate::protocol::kick::{self, KickSpec};
use crate::protocol::precondition;
use crate::protocol::sweep::{self, SweepRow, SweepSpec};
use crate::protocol::threshold::{self, HessianSearch};
use crate::solve::{Settings, SolverKind};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

// A task's network and its output, under the names figures take a task's parts by.
pub use super::output::Output;
pub use crate::network::NetworkSpec;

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

    /// One line for progress bars and task lists: the network, `l_b`, what the task does and
    /// the minimiser that does it (not part of the key, which is the whole description).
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
                    "{} l_b={} {dims} {} sweep {a}..{b}{start} by {}",
                    t.network.label(),
                    t.lb,
                    t.sweep.perturb.label(),
                    minimiser(t.sweep.solver, &t.sweep.settings)
                )
            }
            Task::Hessian(t) => format!(
                "{} l_b={} Hessian threshold by {}",
                t.network.label(),
                t.lb,
                minimiser(t.search.solver, &t.search.settings)
            ),
            Task::Kick(t) => {
                let m = &t.spec.minimiser;
                let pc = m.settings.preconditioner;
                format!(
                    "{} l_b={} kick loop {} by {}{}{}",
                    t.network.label(),
                    t.lb,
                    t.spec.kick.label(),
                    minimiser(m.solver, &m.settings),
                    if pc.is_none() {
                        String::new()
                    } else {
                        format!(" with the {} preconditioner", pc.name())
                    },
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
                    Ok((result, end)) => Output::Kick {
                        result: Box::new(result),
                        end,
                    },
                    Err(e) => Output::Failed(e.to_string()),
                })
            }
        }
    }
}

/// `newton ftol 1e-8`, `cg ftol 1e-2 cap 300`: the minimiser, its tolerance and (for the
/// first-order ones, which the paper ran with a cap) its iteration cap.
fn minimiser(kind: SolverKind, settings: &Settings) -> String {
    let name = kind.name();
    if kind.is_newton() {
        format!("{name} ftol {:e}", settings.ftol)
    } else {
        format!("{name} ftol {:e} cap {}", settings.ftol, settings.max_iter)
    }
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

    /// A task read back from its description (a cache entry's manifest, where an infinite
    /// `max_dz` is `null`) is the same task, so the entries of a cache can be listed by label.
    #[test]
    fn a_task_is_read_back_from_its_description() {
        let cfg: SweepConfig = toml::from_str(
            "lb = 2.5e-3\nperturb = \"random:1e-10\"\nn_max = 4\n\
             gammas = { from = 0.01, to = 0.03, step = 0.01 }\n\
             solver = { kind = \"newton\", ftol = 1e-8, max_iter = 10, max_seconds = 5.0, \
             confirm_minimum = true }",
        )
        .unwrap();
        let net = NetworkSpec::random(47.0, 1.5, 1.5, 3);
        let [up, planar] = cfg.pair(&net).unwrap();
        let Task::Sweep(up_task) = &up else {
            panic!("a sweep")
        };
        let down = Task::Sweep(cfg.continued(&net, vec![0.03, 0.02], up_task).unwrap());
        let hessian = Task::Hessian(HessianTask::around_plate(net, 2.5e-3, &cfg.solver).unwrap());
        for t in [up, planar, down, hessian] {
            let description = serde_json::to_value(&t).unwrap();
            if matches!(t, Task::Sweep(_)) {
                assert!(description.to_string().contains("\"max_dz\":null"));
            }
            let back: Task = serde_json::from_value(description).unwrap();
            assert_eq!(back, t);
            assert_eq!(
                crate::io::cache::Key::of(&back).unwrap().hex(),
                crate::io::cache::Key::of(&t).unwrap().hex()
            );
        }
    }
}
