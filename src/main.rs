//! `wrinkling`: generate networks, relax sheared states, sweep, find thresholds, verify claims,
//! run every figure on this machine or submit them to Slurm.
//!
//! Every error is one line naming the problem; bad input exits with code 2 before anything is
//! written, other failures with code 1. Each subcommand is a function in `cmd/`; this file
//! parses the command line and dispatches.

mod cmd;

use clap::{Parser, Subcommand};
use cmd::Failure;
use std::path::PathBuf;
use std::process::ExitCode;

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

#[derive(Subcommand)]
enum Command {
    #[command(allow_negative_numbers = true)]
    /// Generate a network; writes DIR/network.json, network.lmp (+ in.network), network.vtk
    /// and summary.json.
    Network(cmd::network::NetworkArgs),
    #[command(allow_negative_numbers = true)]
    /// Shear a network affinely to --gamma in one step, perturb, minimise; writes
    /// DIR2/state.lmp (+ in.state), state.vtk, state.json and summary.json.
    Relax(cmd::relax::RelaxArgs),
    #[command(allow_negative_numbers = true)]
    /// Quasi-static shear sweep; writes DIR/rows.parquet (one row per strain, every parameter
    /// of the run in the file's and the Arrow schema's metadata) and state.json (the end
    /// state, as `relax` writes it).
    Sweep(cmd::sweep::SweepArgs),
    /// Every figure of a preset in one run: the union of their tasks as one graph on all
    /// cores (critical path first by the recorded costs), then every figure and the report.
    Figures(cmd::schedule::FiguresArgs),
    /// Writes the table of recorded task costs of a preset from a cache.
    Costs(cmd::schedule::CostsArgs),
    /// Lists the entries of a task cache with their labels (directory, label, files), those
    /// whose label has every word given: `wrinkling cache eta 47 seed 3 3D`.
    Cache(cmd::cache::CacheArgs),
    /// Prints the critical path and the expected wall time per core count (markdown).
    Plan(cmd::schedule::PlanArgs),
    /// Submits every figure of a preset to Slurm: one job array per level of the task graph,
    /// the tasks missing from the cache packed into its elements, then a job drawing the
    /// figures and the report.
    Slurm(cmd::slurm::SlurmArgs),
    /// Runs one element of a job array written by `wrinkling slurm`: its line of task keys,
    /// into the cache (tasks already cached are skipped).
    #[command(hide = true)]
    RunTasks(cmd::run_tasks::RunTasksArgs),
    /// The reproduction report: checks every claim of paper/claims.toml against the figures'
    /// JSON of a preset and writes REPORT.md; exits 1 when a must-hold claim differs.
    Verify(cmd::verify::VerifyArgs),
    #[command(allow_negative_numbers = true)]
    /// Wrinkling thresholds of one network: prints JSON with gamma_c_extrapolated (+ its
    /// standard error), gamma_c_hessian, gamma_c_cet (eq. (1)) and gamma_c_plate.
    Threshold(cmd::threshold::ThresholdArgs),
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

fn run(command: Command) -> Result<(), Failure> {
    match command {
        Command::Network(a) => cmd::network::run(&a),
        Command::Relax(a) => cmd::relax::run(&a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Figures(a) => match cmd::schedule::figures(&a)? {
            Some(report) => cmd::verify::run(cmd::verify::VerifyArgs {
                preset: a.select.preset,
                claims: PathBuf::from("paper/claims.toml"),
                figures: Some(report.figures),
                out: report.out,
            }),
            None => Ok(()),
        },
        Command::Costs(a) => Ok(cmd::schedule::costs(&a)?),
        Command::Cache(a) => Ok(cmd::cache::run(&a)?),
        Command::Plan(a) => Ok(cmd::schedule::plan(&a)?),
        Command::Slurm(a) => Ok(cmd::slurm::submit(&a)?),
        Command::RunTasks(a) => Ok(cmd::run_tasks::run(&a)?),
        Command::Verify(a) => cmd::verify::run(a),
        Command::Threshold(a) => cmd::threshold::run(a),
    }
}
