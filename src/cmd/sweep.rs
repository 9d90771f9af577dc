//! `wrinkling sweep`: a quasi-static shear sweep into `rows.parquet` and its end state.

use super::args::{
    create_dir, dims_of, perturbation, positive, positive_or_inf, read_network_bytes, warn_fold,
    MinimiserFlags, Mode,
};
use super::Failure;
use anyhow::Context;
use std::path::{Path, PathBuf};
use wrinkling::model::{Dims, Material};
use wrinkling::network::Network;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::relax;
use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
use wrinkling::scene::config;
use wrinkling::{io, Error};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Directory written by `wrinkling network`.
    #[arg(long)]
    pub network: PathBuf,
    /// Bending length l_b = sqrt(kappa/mu), in units of L.
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub lb: f64,
    #[arg(long, value_enum)]
    pub mode: Mode,
    /// Strains to record: FROM:TO:STEP (FROM, FROM + STEP, ... up to TO, TO included when it
    /// is on the grid, FROM <= TO; the strains a figure configuration's range gives) or a
    /// comma-separated list, visited in the order given (decreasing with --down).
    #[arg(long, value_parser = gammas, allow_hyphen_values = true)]
    pub gammas: Gammas,
    /// Visit the strains in decreasing order (a reverse sweep, e.g. from --from).
    #[arg(long)]
    pub down: bool,
    /// none, random:EPS or sine:EPS[:N] (wrinkled only).
    #[arg(long, default_value = "none", value_parser = perturbation)]
    pub perturb: Perturbation,
    /// Perturb before every minimisation or only before the first.
    #[arg(long, value_enum, default_value = "every")]
    pub perturb_when: When,
    /// Seed of the random perturbation (each step's stream is a hash of the seed, the first
    /// strain and the step).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub minimiser: MinimiserFlags,
    /// Smallest increment of the adaptive stepping (default: no refinement, the increments
    /// are the gaps between the recorded strains).
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub min_step: Option<f64>,
    /// Refine an increment that changes max|z| by more than this (with --min-step).
    #[arg(long, default_value_t = f64::INFINITY, value_parser = positive_or_inf, allow_hyphen_values = true)]
    pub max_dz: f64,
    /// Wrinkle modes n = 1..N tried by the fit.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..))]
    pub n_max: u32,
    /// Take the tangent predictor's step first in every increment (off by default: see
    /// docs/solvers.md, "The tangent predictor").
    #[arg(long)]
    pub predictor: bool,
    /// Start from this directory's state.json (written by `relax` or `sweep`).
    #[arg(long)]
    pub from: Option<PathBuf>,
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum When {
    /// Before every minimisation (the paper's protocol).
    Every,
    /// Only before the first minimisation.
    Once,
}

#[derive(Clone)]
pub struct Gammas(Vec<f64>);

/// `FROM:TO:STEP` or a comma-separated list of strains ([`config::strains`]).
fn gammas(s: &str) -> Result<Gammas, String> {
    config::strains(s).map(Gammas).map_err(|e| e.to_string())
}

pub fn run(a: SweepArgs) -> Result<(), Failure> {
    let SweepArgs {
        network,
        lb,
        mode,
        gammas: Gammas(mut path),
        down,
        perturb,
        perturb_when,
        seed,
        minimiser,
        min_step,
        max_dz,
        n_max,
        predictor,
        from,
        out,
    } = a;
    let (net, net_bytes) = read_network_bytes(&network)?;
    let dims = dims_of(mode, perturb)?;
    warn_fold(perturb, &net);
    let material = Material::from_lb(lb);
    let mut from_hash = None;
    let start = match &from {
        Some(dir) => {
            let (s, hash) = read_state(dir, &net)?;
            from_hash = Some(hash);
            if s.material != material {
                return Err(Error::invalid(
                    "lb",
                    lb,
                    "differs from the material of the --from state",
                )
                .into());
            }
            Some(s)
        }
        None => None,
    };
    if down {
        path.sort_by(|a, b| b.total_cmp(a));
    }
    let g0 = start.as_ref().map_or(0.0, |s| s.gamma);
    let mut max_step = (path[0] - g0).abs();
    for w in path.windows(2) {
        max_step = max_step.max((w[1] - w[0]).abs());
    }
    if max_step == 0.0 {
        max_step = 1.0;
    }
    let min_step = min_step.unwrap_or(max_step).min(max_step);
    let spec = SweepSpec {
        dims,
        path,
        stepping: Stepping {
            max_step,
            min_step,
            max_dz,
        },
        perturb,
        perturb_when: match perturb_when {
            When::Every => PerturbWhen::EveryStep,
            When::Once => PerturbWhen::Once,
        },
        seed,
        solver: minimiser.solver,
        settings: minimiser.settings()?,
        n_max,
        tangent_predictor: predictor,
    };
    let result = sweep::run(&net, material, &spec, start.as_ref(), &mut |g| {
        eprintln!("gamma = {g:.6e}");
    })?;
    let record = SweepRecord {
        code_version: env!("CARGO_PKG_VERSION"),
        model_version: io::cache::MODEL_VERSION,
        network: network_record(&network, &net, &net_bytes)?,
        lb,
        from: start
            .as_ref()
            .zip(from.as_deref())
            .map(|(s, dir)| FromRecord {
                dir,
                gamma: s.gamma,
                dims: s.dims,
                blake3: from_hash.clone().unwrap_or_default(),
            }),
        spec: &spec,
    };
    let params = serde_json::to_value(&record)
        .map_err(|e| Error::Other(format!("sweep parameters: {e}")))?;
    create_dir(&out)?;
    // The end state first: rows.parquet, written last, marks a finished sweep.
    io::write_json_atomic(&out.join("state.json"), &result.end)?;
    io::parquet::write_rows(&out.join("rows.parquet"), &result.rows, &params)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&result.rows).context("rows")?
    );
    Ok(())
}

/// Every parameter of a sweep: the metadata of its `rows.parquet` (under
/// [`io::parquet::PARAMS_KEY`]). An infinite `max_dz` (no refinement) is stored as `null`.
#[derive(serde::Serialize)]
struct SweepRecord<'a> {
    code_version: &'static str,
    model_version: &'static str,
    network: NetworkRecord<'a>,
    lb: f64,
    from: Option<FromRecord<'a>>,
    spec: &'a SweepSpec,
}

/// The network a sweep ran on: its directory, what `wrinkling network` recorded about it
/// (kind, target and realised density, seed, cell) and the blake3 hash of `network.json`.
#[derive(serde::Serialize)]
struct NetworkRecord<'a> {
    dir: &'a Path,
    kind: wrinkling::network::NetworkKind,
    lx: f64,
    ly: f64,
    /// Realised density (random `eta`, triangular `eta'`).
    eta: f64,
    /// From `summary.json` when the directory has one.
    eta_target: Option<f64>,
    seed: Option<u64>,
    free_nodes: usize,
    bonds: usize,
    blake3: String,
}

/// The state a sweep started from (`--from`).
#[derive(serde::Serialize)]
struct FromRecord<'a> {
    dir: &'a Path,
    gamma: f64,
    dims: Dims,
    /// blake3 hash of its `state.json`.
    blake3: String,
}

fn network_record<'a>(
    dir: &'a Path,
    net: &Network,
    bytes: &[u8],
) -> Result<NetworkRecord<'a>, Error> {
    let summary = dir.join("summary.json");
    let (eta_target, seed) = if summary.is_file() {
        let text = std::fs::read_to_string(&summary).map_err(|e| Error::read(&summary, e))?;
        let s: relax::NetworkSummary = serde_json::from_str(&text)
            .map_err(|e| Error::read(&summary, format!("not a network summary ({e})")))?;
        if s.kind != net.kind || s.lx != net.lx || s.ly != net.ly {
            return Err(Error::read(
                &summary,
                "describes another network than network.json",
            ));
        }
        (Some(s.eta_target), Some(s.seed))
    } else {
        (None, None)
    };
    Ok(NetworkRecord {
        dir,
        kind: net.kind,
        lx: net.lx,
        ly: net.ly,
        eta: net.stats().eta,
        eta_target,
        seed,
        free_nodes: net.free_nodes(),
        bonds: net.bonds.len(),
        blake3: blake3::hash(bytes).to_hex().to_string(),
    })
}

/// The state in `dir/state.json`, checked against `net` ([`relax::State::check`]), and the
/// blake3 hash of the file.
fn read_state(dir: &Path, net: &Network) -> Result<(relax::State, String), Error> {
    let path = dir.join("state.json");
    let bytes = std::fs::read(&path).map_err(|e| Error::read(&path, e))?;
    let state: relax::State = serde_json::from_slice(&bytes)
        .map_err(|e| Error::read(&path, format!("not a state file ({e})")))?;
    state.check(net).map_err(|e| Error::read(&path, e))?;
    Ok((state, blake3::hash(&bytes).to_hex().to_string()))
}
