//! Argument types and value parsers shared by several subcommands.

use wrinkling::error::{check_finite, check_positive};
use wrinkling::model::Dims;
use wrinkling::network::Network;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::scene::config::SolverConfig;
use wrinkling::solve::ldlt::Ordering;
use wrinkling::solve::report::Preconditioner;
use wrinkling::solve::{Settings, SolverKind};
use wrinkling::Error;

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Kind {
    Random,
    Triangular,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Mode {
    /// z = 0 for every node: 2 degrees of freedom per node.
    Planar,
    /// Nodes move in 3D and may wrinkle.
    Wrinkled,
}

/// The minimiser and its settings, as a figure's `solver` table names them (`relax`, `sweep`).
#[derive(Clone, Copy, clap::Args)]
pub struct MinimiserFlags {
    /// cg | fire | lbfgs | newton | default (= newton).
    #[arg(long, default_value = "default", value_parser = solver)]
    pub solver: SolverKind,
    /// Converged when max force <= max(ftol, 10 x gradient round-off floor).
    #[arg(long, default_value_t = 1e-8, value_parser = positive, allow_hyphen_values = true)]
    pub ftol: f64,
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_iter: u64,
    /// Wall-clock budget of each minimisation, in seconds.
    #[arg(long, default_value_t = 600.0, value_parser = positive, allow_hyphen_values = true)]
    pub max_seconds: f64,
    /// Newton: count a force below --ftol only where the factorisation has no negative
    /// pivot, so a saddle is not taken for a minimum (every figure sets it).
    #[arg(long)]
    pub confirm_minimum: bool,
    /// Newton: fill-reducing ordering, auto | metis | amd | nested_dissection | fine_dissection
    /// (default auto; it changes the path, see docs/solvers.md, "Orderings").
    #[arg(long, value_parser = ordering)]
    pub ordering: Option<Ordering>,
    /// CG: preconditioner, none | jacobi | hessian (the projected Hessian, refactorised every
    /// 20 iterations); it changes the out-of-plane dynamics, see docs/replay.md.
    #[arg(long, default_value = "none", value_parser = preconditioner)]
    pub preconditioner: Preconditioner,
}

impl MinimiserFlags {
    /// The settings, made the way a figure's `solver` table makes them.
    pub fn settings(&self) -> Result<Settings, Error> {
        SolverConfig {
            kind: self.solver,
            ftol: self.ftol,
            max_iter: self.max_iter as usize,
            max_seconds: self.max_seconds,
            tangent_predictor: false,
            confirm_minimum: self.confirm_minimum,
            ordering: self.ordering,
            preconditioner: self.preconditioner,
        }
        .settings()
    }
}

pub fn positive_or_inf(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_nan() || v <= 0.0 {
        return Err("must be > 0".into());
    }
    Ok(v)
}

pub fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    check_positive("value", v).map_err(|_| "must be finite and > 0".to_string())
}

pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    check_finite("value", v).map_err(|_| "must be finite".to_string())
}

pub fn perturbation(s: &str) -> Result<Perturbation, String> {
    Perturbation::parse(s).map_err(|e| e.to_string())
}

fn solver(s: &str) -> Result<SolverKind, String> {
    SolverKind::parse(s).map_err(|e| e.to_string())
}

fn preconditioner(s: &str) -> Result<Preconditioner, String> {
    Preconditioner::parse(s).map_err(|e| e.to_string())
}

/// The names of a figure configuration's `ordering` (a `-` for `_` accepted).
fn ordering(s: &str) -> Result<Ordering, String> {
    serde_json::from_value(serde_json::Value::String(s.replace('-', "_"))).map_err(|_| {
        format!("`{s}`: must be auto, metis, amd, nested_dissection or fine_dissection")
    })
}

/// Says on stderr, before anything runs, when a kick is larger than the network's shortest
/// segments (it folds them, and the minimiser then starts from garbage).
pub fn warn_fold(perturb: Perturbation, net: &Network) {
    if let Some(w) = perturb.fold_warning(net) {
        eprintln!("warning: {w}");
    }
}

/// The degrees of freedom of a mode; a perturbation (it moves z) needs the wrinkled mode.
pub fn dims_of(mode: Mode, perturb: Perturbation) -> Result<Dims, Error> {
    match mode {
        Mode::Planar if perturb != Perturbation::None => Err(Error::invalid(
            "perturb",
            perturb.label(),
            "moves z; use --mode wrinkled",
        )),
        Mode::Planar => Ok(Dims::Planar),
        Mode::Wrinkled => Ok(Dims::Spatial),
    }
}

pub fn create_dir(dir: &std::path::Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))
}

pub fn read_network(dir: &std::path::Path) -> Result<Network, Error> {
    read_network_bytes(dir).map(|(net, _)| net)
}

/// The network in `dir/network.json` and the file's bytes.
pub fn read_network_bytes(dir: &std::path::Path) -> Result<(Network, Vec<u8>), Error> {
    let path = dir.join("network.json");
    let bytes = std::fs::read(&path).map_err(|e| Error::read(&path, e))?;
    let net: Network = serde_json::from_slice(&bytes)
        .map_err(|e| Error::read(&path, format!("not a network file ({e})")))?;
    net.validate().map_err(|e| Error::read(&path, e))?;
    Ok((net, bytes))
}

/// Generates the network of `kind`; for triangular networks `eta` is `eta'`, an integer.
pub fn generate(
    kind: Kind,
    eta: f64,
    lx: f64,
    ly: f64,
    seed: u64,
) -> Result<(Network, Option<wrinkling::network::random::Report>), Error> {
    match kind {
        Kind::Random => {
            let (net, report) =
                wrinkling::network::random::generate_with_report(eta, lx, ly, seed)?;
            Ok((net, Some(report)))
        }
        Kind::Triangular => {
            if eta.fract() != 0.0 || eta > u32::MAX as f64 {
                return Err(Error::invalid(
                    "eta",
                    eta,
                    "of a triangular network (eta') must be an integer >= 3",
                ));
            }
            Ok((
                wrinkling::network::triangular::generate(eta as u32, lx, ly)?,
                None,
            ))
        }
    }
}
