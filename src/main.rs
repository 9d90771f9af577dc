//! `wrinkling`: generate networks, relax sheared states, sweep, find thresholds, verify claims.
//!
//! Every error is one line naming the problem; bad input exits with code 2 before anything is
//! written, other failures with code 1.

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wrinkling::error::{check_finite, check_positive};
use wrinkling::model::{Dims, Material};
use wrinkling::network::Network;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::relax;
use wrinkling::solve::{Settings, SolverKind};
use wrinkling::{io, Error};

#[derive(Parser)]
#[command(
    name = "wrinkling",
    version,
    about = "Wrinkling of random and regular semiflexible polymer networks under shear",
    long_about = "Reproduces Mueller & Kierfeld, 'Wrinkling of random and regular semiflexible \
polymer networks'. Units: rod length L = 1, stretching modulus mu = 1, so kappa = l_b^2 and \
energies are in mu*L.\n\nTypical use:\n  wrinkling network --kind random --eta 47 --seed 1 --out net\n  \
wrinkling relax --network net --gamma 0.05 --mode wrinkled --perturb sine:1e-3 --lb 2.5e-3 --out relaxed"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Kind {
    Random,
    Triangular,
}

#[derive(Clone, Copy, ValueEnum)]
enum Mode {
    /// z = 0 for every node: 2 degrees of freedom per node.
    Planar,
    /// Nodes move in 3D and may wrinkle.
    Wrinkled,
}

#[derive(Subcommand)]
enum Command {
    #[command(allow_negative_numbers = true)]
    /// Generate a network; writes DIR/network.json, network.lmp (+ in.network), network.vtk
    /// and summary.json.
    Network {
        /// random (Mikado rods) or triangular (regular lattice).
        #[arg(long, value_enum)]
        kind: Kind,
        /// Density: random eta = L/l_c (> 6 to be rigid); triangular eta' = L_x/l_c, an
        /// integer >= 3.
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        eta: f64,
        /// Seed of the random network (ignored by triangular networks).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Cell width (periodic direction), in units of L.
        #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
        lx: f64,
        /// Cell height (clamped boundaries at y = 0 and y = L_y), in units of L.
        #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
        ly: f64,
        /// Output directory (created; existing files in it are replaced).
        #[arg(long)]
        out: PathBuf,
    },
    #[command(allow_negative_numbers = true)]
    /// Shear a network affinely to --gamma in one step, perturb, minimise; writes
    /// DIR2/state.lmp (+ in.state), state.vtk, state.json and summary.json.
    Relax {
        /// Directory written by `wrinkling network`.
        #[arg(long)]
        network: PathBuf,
        /// Shear strain gamma.
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        gamma: f64,
        #[arg(long, value_enum)]
        mode: Mode,
        /// none, random:EPS (z += EPS N(0,1)) or sine:EPS[:N] (EPS in units of L; wrinkled only).
        #[arg(long, default_value = "none", value_parser = perturbation)]
        perturb: Perturbation,
        /// Seed of the random perturbation.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Bending length l_b = sqrt(kappa/mu), in units of L.
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        lb: f64,
        /// cg | fire | lbfgs | newton | default (= newton).
        #[arg(long, default_value = "default", value_parser = solver)]
        solver: SolverKind,
        /// Converged when max force <= max(ftol, 10 x gradient round-off floor).
        #[arg(long, default_value_t = 1e-8, value_parser = positive, allow_hyphen_values = true)]
        ftol: f64,
        #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..))]
        max_iter: u64,
        /// Wall-clock budget of the minimisation, in seconds.
        #[arg(long, default_value_t = 600.0, value_parser = positive, allow_hyphen_values = true)]
        max_seconds: f64,
        #[arg(long)]
        out: PathBuf,
    },
}

fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    check_positive("value", v).map_err(|_| "must be finite and > 0".to_string())
}

fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    check_finite("value", v).map_err(|_| "must be finite".to_string())
}

fn perturbation(s: &str) -> Result<Perturbation, String> {
    Perturbation::parse(s).map_err(|e| e.to_string())
}

fn solver(s: &str) -> Result<SolverKind, String> {
    SolverKind::parse(s).map_err(|e| e.to_string())
}

/// A failure and the exit code it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        let code = match e {
            Error::Invalid { .. } | Error::Read { .. } => 2,
            _ => 1,
        };
        Failure {
            code,
            error: e.into(),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        let code = if error
            .downcast_ref::<Error>()
            .is_some_and(|e| matches!(e, Error::Invalid { .. } | Error::Read { .. }))
        {
            2
        } else {
            1
        };
        Failure { code, error }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return ExitCode::from(
                    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                        2
                    } else {
                        0
                    },
                );
            }
            let text = e.to_string();
            eprintln!(
                "{}",
                text.lines().next().unwrap_or("error: invalid arguments")
            );
            return ExitCode::from(2);
        }
    };
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn run(cmd: Command) -> Result<(), Failure> {
    match cmd {
        Command::Network {
            kind,
            eta,
            seed,
            lx,
            ly,
            out,
        } => {
            let (net, generation) = match kind {
                Kind::Random => {
                    let (net, report) =
                        wrinkling::network::random::generate_with_report(eta, lx, ly, seed)?;
                    (net, Some(report))
                }
                Kind::Triangular => {
                    if eta.fract() != 0.0 || eta > u32::MAX as f64 {
                        return Err(Error::invalid(
                            "eta",
                            eta,
                            "of a triangular network (eta') must be an integer >= 3",
                        )
                        .into());
                    }
                    (
                        wrinkling::network::triangular::generate(eta as u32, lx, ly)?,
                        None,
                    )
                }
            };
            let summary = relax::network_summary(&net, eta, seed, generation)?;
            create_dir(&out)?;
            io::write_json_atomic(&out.join("network.json"), &net)?;
            let mut model =
                wrinkling::model::Model::new(&net, Material::from_lb(1.0), Dims::Spatial);
            let x = vec![0.0; model.dim()];
            io::export_state(&out, "network", &net, &mut model, &x)?;
            io::write_json_atomic(&out.join("summary.json"), &summary)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&summary).context("summary")?
            );
            Ok(())
        }
        Command::Relax {
            network,
            gamma,
            mode,
            perturb,
            seed,
            lb,
            solver,
            ftol,
            max_iter,
            max_seconds,
            out,
        } => {
            let net = read_network(&network)?;
            let dims = match mode {
                Mode::Planar => Dims::Planar,
                Mode::Wrinkled => Dims::Spatial,
            };
            if dims == Dims::Planar && perturb != Perturbation::None {
                return Err(Error::invalid(
                    "perturb",
                    perturb.label(),
                    "moves z; use --mode wrinkled",
                )
                .into());
            }
            let settings = Settings {
                ftol,
                max_iter: max_iter as usize,
                max_seconds,
                ..Settings::default()
            };
            let mut run = relax::affine_relax(
                &net,
                Material::from_lb(lb),
                dims,
                gamma,
                perturb,
                seed,
                solver,
                &settings,
            )?;
            create_dir(&out)?;
            io::export_state(&out, "state", &net, &mut run.model, &run.x)?;
            io::write_json_atomic(&out.join("state.json"), &run.state())?;
            let summary = run.summary(lb, perturb, seed, &settings);
            io::write_json_atomic(&out.join("summary.json"), &summary)?;
            println!(
                "{}",
                serde_json::to_string_pretty(&summary).context("summary")?
            );
            Ok(())
        }
    }
}

fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))
}

fn read_network(dir: &Path) -> Result<Network, Error> {
    let path = dir.join("network.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::read(&path, e))?;
    let net: Network = serde_json::from_str(&text)
        .map_err(|e| Error::read(&path, format!("not a network file ({e})")))?;
    net.validate().map_err(|e| Error::read(&path, e))?;
    Ok(net)
}
