//! `wrinkling`: generate networks, relax sheared states, sweep, find thresholds, verify claims.
//!
//! Every error is one line naming the problem; bad input exits with code 2 before anything is
//! written, other failures with code 1.

mod cmd;

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use wrinkling::error::{check_finite, check_positive};
use wrinkling::model::{Dims, Material};
use wrinkling::network::Network;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::relax;
use wrinkling::protocol::sweep::{self, PerturbWhen, Stepping, SweepSpec};
use wrinkling::protocol::threshold::{self, HessianSearch};
use wrinkling::scene::config::SolverConfig;
use wrinkling::solve::ldlt::Ordering;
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
        #[command(flatten)]
        minimiser: MinimiserFlags,
        #[arg(long)]
        out: PathBuf,
    },
    #[command(allow_negative_numbers = true)]
    /// Quasi-static shear sweep; writes DIR/rows.parquet (one row per strain, every parameter
    /// of the run in the file metadata) and state.json (the end state, as `relax` writes it).
    Sweep {
        /// Directory written by `wrinkling network`.
        #[arg(long)]
        network: PathBuf,
        /// Bending length l_b = sqrt(kappa/mu), in units of L.
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        lb: f64,
        #[arg(long, value_enum)]
        mode: Mode,
        /// Strains to record: A:B:STEP (inclusive range, STEP > 0, either direction) or a
        /// comma-separated list, visited in the order given.
        #[arg(long, value_parser = gammas, allow_hyphen_values = true)]
        gammas: Gammas,
        /// Visit the strains in decreasing order (a reverse sweep, e.g. from --from).
        #[arg(long)]
        down: bool,
        /// none, random:EPS or sine:EPS[:N] (wrinkled only).
        #[arg(long, default_value = "none", value_parser = perturbation)]
        perturb: Perturbation,
        /// Perturb before every minimisation or only before the first.
        #[arg(long, value_enum, default_value = "every")]
        perturb_when: When,
        /// Seed of the random perturbation (each step's stream is a hash of the seed, the first
        /// strain and the step).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        minimiser: MinimiserFlags,
        /// Smallest increment of the adaptive stepping (default: no refinement, the increments
        /// are the gaps between the recorded strains).
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        min_step: Option<f64>,
        /// Refine an increment that changes max|z| by more than this (with --min-step).
        #[arg(long, default_value_t = f64::INFINITY, value_parser = positive_or_inf, allow_hyphen_values = true)]
        max_dz: f64,
        /// Wrinkle modes n = 1..N tried by the fit.
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..))]
        n_max: u32,
        /// Take the tangent predictor's step first in every increment (off by default: see
        /// docs/solvers.md, "The tangent predictor").
        #[arg(long)]
        predictor: bool,
        /// Start from this directory's state.json (written by `relax` or `sweep`).
        #[arg(long)]
        from: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Every figure of a preset in one run: the union of their tasks as one graph on all
    /// cores (critical path first by the recorded costs), then every figure and the report.
    Figures(cmd::schedule::FiguresArgs),
    /// Writes the table of recorded task costs of a preset from a cache.
    Costs(cmd::schedule::CostsArgs),
    /// Prints the critical path and the expected wall time per core count (markdown).
    Plan(cmd::schedule::PlanArgs),
    /// The reproduction report: checks every claim of paper/claims.toml against the figures'
    /// JSON of a preset and writes REPORT.md; exits 1 when a must-hold claim differs.
    Verify {
        #[arg(long, default_value = "paper")]
        preset: String,
        #[arg(long, default_value = "paper/claims.toml")]
        claims: PathBuf,
        /// Directory of the figures' JSON (default: figures/<preset>).
        #[arg(long)]
        figures: Option<PathBuf>,
        /// Report file (default: paper/REPORT.md for the paper preset, else
        /// figures/<preset>/REPORT.md).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    #[command(allow_negative_numbers = true)]
    /// Wrinkling thresholds of one network: prints JSON with gamma_c_extrapolated (+ its
    /// standard error), gamma_c_hessian, gamma_c_cet (eq. (1)) and gamma_c_plate.
    Threshold {
        #[arg(long, value_enum)]
        kind: Kind,
        /// Density: random eta, triangular eta' (integer >= 3).
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        eta: f64,
        #[arg(long, value_parser = positive, allow_hyphen_values = true)]
        lb: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
        lx: f64,
        #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
        ly: f64,
        /// Amplitude of the sine perturbation (n = 1) of the extrapolation sweep.
        #[arg(long, default_value_t = 1e-6, value_parser = positive, allow_hyphen_values = true)]
        eps: f64,
        /// Largest strain searched, in units of gamma_c_cet (the sweep records 40 steps up to
        /// it; the Hessian search marches in steps of gamma_c_cet / 8 up to it).
        #[arg(long, default_value_t = 2.0, value_parser = positive, allow_hyphen_values = true)]
        range: f64,
        #[arg(long, default_value_t = 1e-10, value_parser = positive, allow_hyphen_values = true)]
        ftol: f64,
    },
}

/// The minimiser and its settings, as a figure's `solver` table names them (`relax`, `sweep`).
#[derive(Clone, Copy, clap::Args)]
struct MinimiserFlags {
    /// cg | fire | lbfgs | newton | default (= newton).
    #[arg(long, default_value = "default", value_parser = solver)]
    solver: SolverKind,
    /// Converged when max force <= max(ftol, 10 x gradient round-off floor).
    #[arg(long, default_value_t = 1e-8, value_parser = positive, allow_hyphen_values = true)]
    ftol: f64,
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..))]
    max_iter: u64,
    /// Wall-clock budget of each minimisation, in seconds.
    #[arg(long, default_value_t = 600.0, value_parser = positive, allow_hyphen_values = true)]
    max_seconds: f64,
    /// Newton: count a force below --ftol only where the factorisation has no negative
    /// pivot, so a saddle is not taken for a minimum (every figure sets it).
    #[arg(long)]
    confirm_minimum: bool,
    /// Newton: fill-reducing ordering, auto | amd | nested_dissection | fine_dissection
    /// (default auto; it changes the path, see docs/solvers.md, "Orderings").
    #[arg(long, value_parser = ordering)]
    ordering: Option<Ordering>,
}

impl MinimiserFlags {
    /// The settings, made the way a figure's `solver` table makes them.
    fn settings(&self) -> Result<Settings, Error> {
        SolverConfig {
            kind: self.solver,
            ftol: self.ftol,
            max_iter: self.max_iter as usize,
            max_seconds: self.max_seconds,
            tangent_predictor: false,
            confirm_minimum: self.confirm_minimum,
            ordering: self.ordering,
        }
        .settings()
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum When {
    /// Before every minimisation (the paper's protocol).
    Every,
    /// Only before the first minimisation.
    Once,
}

#[derive(Clone)]
struct Gammas(Vec<f64>);

/// `A:B:STEP` (inclusive, either direction) or a comma-separated list of strains.
fn gammas(s: &str) -> Result<Gammas, String> {
    gamma_list(s).map(Gammas)
}

fn gamma_list(s: &str) -> Result<Vec<f64>, String> {
    let num = |t: &str| -> Result<f64, String> {
        let v: f64 = t
            .trim()
            .parse()
            .map_err(|_| format!("'{t}' is not a number"))?;
        check_finite("gamma", v).map_err(|_| "must be finite".to_string())
    };
    let parts: Vec<&str> = s.split(':').collect();
    match parts.as_slice() {
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if step <= 0.0 {
                return Err("STEP of A:B:STEP must be > 0".into());
            }
            let n = ((b - a).abs() / step + 1e-9).floor();
            if n > 1e6 {
                return Err("A:B:STEP gives more than a million strains".into());
            }
            let dir = if b >= a { 1.0 } else { -1.0 };
            let mut v: Vec<f64> = (0..=n as usize)
                .map(|k| a + dir * step * k as f64)
                .collect();
            if (v[v.len() - 1] - b).abs() > 1e-9 * step {
                v.push(b);
            } else {
                let last = v.len() - 1;
                v[last] = b;
            }
            Ok(v)
        }
        [_] => s.split(',').map(num).collect(),
        _ => Err("must be A:B:STEP or a comma-separated list".into()),
    }
}

fn positive_or_inf(s: &str) -> Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_nan() || v <= 0.0 {
        return Err("must be > 0".into());
    }
    Ok(v)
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

/// The names of a figure configuration's `ordering` (a `-` for `_` accepted).
fn ordering(s: &str) -> Result<Ordering, String> {
    serde_json::from_value(serde_json::Value::String(s.replace('-', "_")))
        .map_err(|_| format!("`{s}`: must be auto, amd, nested_dissection or fine_dissection"))
}

/// A failure and the exit code it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        let code = match e {
            Error::Invalid { .. } | Error::Read { .. } | Error::Config(_) => 2,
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
        let code = if error.downcast_ref::<Error>().is_some_and(|e| {
            matches!(
                e,
                Error::Invalid { .. } | Error::Read { .. } | Error::Config(_)
            )
        }) {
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
        Command::Figures(args) => match cmd::schedule::figures(&args)? {
            Some(report) => run(Command::Verify {
                preset: args.select.preset,
                claims: PathBuf::from("paper/claims.toml"),
                figures: Some(report.figures),
                out: report.out,
            }),
            None => Ok(()),
        },
        Command::Costs(args) => Ok(cmd::schedule::costs(&args)?),
        Command::Plan(args) => Ok(cmd::schedule::plan(&args)?),
        Command::Verify {
            preset,
            claims,
            figures,
            out,
        } => {
            let claims = wrinkling::verify::load_claims(&claims)?;
            let fig_dir = figures.unwrap_or_else(|| PathBuf::from(format!("figures/{preset}")));
            let (default_out, prefix) = wrinkling::verify::default_report(&preset);
            let out = out.unwrap_or(default_out);
            let report = wrinkling::verify::report(&claims, &fig_dir, &preset, &prefix)?;
            io::write_atomic(&out, report.markdown.as_bytes())?;
            // The README's results table is the paper preset's, where the README is.
            if preset == "paper"
                && fig_dir == Path::new("figures/paper")
                && Path::new("README.md").exists()
            {
                wrinkling::verify::update_readme(Path::new("README.md"), &report.readme_block)?;
            }
            let checked = report.checked;
            for c in &checked {
                println!("{:<26} {:<13} {}", c.id, c.verdict.label(), c.reproduced);
            }
            println!("report: {}", out.display());
            let failed: Vec<&str> = checked
                .iter()
                .filter(|c| c.must_hold && c.verdict == wrinkling::verify::Verdict::Differs)
                .map(|c| c.id.as_str())
                .collect();
            if !failed.is_empty() {
                return Err(Failure {
                    code: 1,
                    error: anyhow::anyhow!("must-hold claims differ: {}", failed.join(", ")),
                });
            }
            Ok(())
        }
        Command::Network {
            kind,
            eta,
            seed,
            lx,
            ly,
            out,
        } => {
            let (net, generation) = generate(kind, eta, lx, ly, seed)?;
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
            minimiser,
            out,
        } => {
            let net = read_network(&network)?;
            let dims = dims_of(mode, perturb)?;
            warn_fold(perturb, &net);
            let settings = minimiser.settings()?;
            let mut run = relax::affine_relax(
                &net,
                Material::from_lb(lb),
                dims,
                gamma,
                perturb,
                seed,
                minimiser.solver,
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
        Command::Sweep {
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
        } => {
            let (net, net_bytes) = read_network_bytes(&network)?;
            let dims = dims_of(mode, perturb)?;
            warn_fold(perturb, &net);
            let material = Material::from_lb(lb);
            let mut from_hash = None;
            let start = match &from {
                Some(dir) => {
                    let (s, hash) = read_state(dir)?;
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
        Command::Threshold {
            kind,
            eta,
            lb,
            seed,
            lx,
            ly,
            eps,
            range,
            ftol,
        } => {
            let (net, _) = generate(kind, eta, lx, ly, seed)?;
            let material = Material::from_lb(lb);
            let cet = wrinkling::theory::Predictions::of(&net, lb)?;
            let (g, b, gc_cet, gc_plate) = (cet.g, cet.b, cet.gamma_c_eq1, cet.gamma_c_plate);
            let settings = Settings {
                ftol,
                ..Settings::default()
            };
            let search = HessianSearch {
                gamma_start: 0.0,
                start_halvings: 10,
                gamma_step: gc_cet / 8.0,
                gamma_max: range * gc_cet * 4.0,
                rtol: 1e-6,
                lanczos_steps: 40,
                solver: SolverKind::Newton,
                settings: settings.clone(),
            };
            let hess = threshold::hessian_threshold(&net, material, &search);
            let path: Vec<f64> = (0..=40).map(|k| range * gc_cet * k as f64 / 40.0).collect();
            let window =
                wrinkling::analysis::fits::OnsetWindow::relative_to_perturbation(eps, 10.0, 4)?;
            let ex = threshold::extrapolated(
                &net,
                material,
                &path,
                eps,
                window,
                SolverKind::Newton,
                &settings,
            );
            let report = serde_json::json!({
                "kind": net.kind,
                "eta": net.stats().eta,
                "lx": net.lx,
                "ly": net.ly,
                "seed": seed,
                "lb": lb,
                "shear_modulus": g,
                "bending_stiffness": b,
                "gamma_c_extrapolated": ex.as_ref().ok().map(|e| e.fit.gamma_c),
                "gamma_c_extrapolated_se": ex.as_ref().ok().map(|e| e.fit.se_gamma_c),
                "extrapolation_window": ex.as_ref().ok().map(|e| e.fit.window),
                "extrapolation_error": ex.as_ref().err().map(|e| e.to_string()),
                "gamma_c_hessian": hess.as_ref().ok().map(|h| h.gamma_c),
                "hessian_bracket": hess.as_ref().ok().map(|h| h.bracket),
                "hessian_lambda_min": hess.as_ref().ok().map(|h| (h.lambda_below, h.lambda_above)),
                "hessian_error": hess.as_ref().err().map(|e| e.to_string()),
                "gamma_c_cet": gc_cet,
                "gamma_c_plate": gc_plate,
                "eps": eps,
                "ftol": ftol,
            });
            println!(
                "{}",
                serde_json::to_string_pretty(&report).context("report")?
            );
            Ok(())
        }
    }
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

/// The state in `dir/state.json` and the blake3 hash of the file.
fn read_state(dir: &Path) -> Result<(relax::State, String), Error> {
    let path = dir.join("state.json");
    let bytes = std::fs::read(&path).map_err(|e| Error::read(&path, e))?;
    let state: relax::State = serde_json::from_slice(&bytes)
        .map_err(|e| Error::read(&path, format!("not a state file ({e})")))?;
    Ok((state, blake3::hash(&bytes).to_hex().to_string()))
}

/// Generates the network of `kind`; for triangular networks `eta` is `eta'`, an integer.
fn generate(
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

/// Says on stderr, before anything runs, when a kick is larger than the network's shortest
/// segments (it folds them, and the minimiser then starts from garbage).
fn warn_fold(perturb: Perturbation, net: &Network) {
    if let Some(w) = perturb.fold_warning(net) {
        eprintln!("warning: {w}");
    }
}

/// The degrees of freedom of a mode; a perturbation (it moves z) needs the wrinkled mode.
fn dims_of(mode: Mode, perturb: Perturbation) -> Result<Dims, Error> {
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

fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))
}

fn read_network(dir: &Path) -> Result<Network, Error> {
    read_network_bytes(dir).map(|(net, _)| net)
}

/// The network in `dir/network.json` and the file's bytes.
fn read_network_bytes(dir: &Path) -> Result<(Network, Vec<u8>), Error> {
    let path = dir.join("network.json");
    let bytes = std::fs::read(&path).map_err(|e| Error::read(&path, e))?;
    let net: Network = serde_json::from_slice(&bytes)
        .map_err(|e| Error::read(&path, format!("not a network file ({e})")))?;
    net.validate().map_err(|e| Error::read(&path, e))?;
    Ok((net, bytes))
}
