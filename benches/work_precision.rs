//! Work-precision benchmark of the minimisers.
//!
//! Reference problems (a)-(g); every solver over a ladder of force tolerances, each
//! run from the same start; `E*` is the energy of the tightest converged run (Newton preferred
//! on ties); wall time is plotted against `|E - E*| / |E*|` and, for 3D problems, against the
//! relative error of the fitted wrinkle amplitude. Writes `<out>/work_precision.{md,json}` and
//! one SVG per measure. A solver that does not converge at a tolerance within its time budget
//! is not run at tighter ones (it would only burn the budget again); the table says so.
//! A solver named `<solver>+tangent` first takes the sweep's tangent-predictor step
//! ([`wrinkling::protocol::predictor`], its cost included) on the increments (a) and (b), whose
//! previous minimum it needs; `<newton method>+nd` uses [`Ordering::NestedDissection`] instead
//! of the automatic one (combinable, in this
//! order: `newton+nd+tangent`). Problems (a), (b) and (d) start from minima prepared by the
//! default solver, so their starts change when it does.

use clap::Parser;
use plotters::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::{self, Network};
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::predictor::Predictor;
use wrinkling::solve::ldlt::Ordering;
use wrinkling::solve::newton::NewtonSettings;
use wrinkling::solve::{Settings, SolverKind};

#[derive(Parser)]
#[command(about = "Work-precision benchmark of the minimisers")]
struct Args {
    /// Quick mode: problems a,c,e, three tolerances, 20 s budget.
    #[arg(long)]
    quick: bool,
    /// Problems to run (comma-separated subset of a,b,c,d,e,f,g).
    #[arg(long)]
    problems: Option<String>,
    /// Solvers to run (comma-separated subset of cg,fire,lbfgs,newton,newton-ldlt, each
    /// optionally with `+tangent`; the Newton methods also with `+nd`).
    #[arg(long)]
    solvers: Option<String>,
    /// Force tolerances (comma-separated), loosest first.
    #[arg(long)]
    tolerances: Option<String>,
    /// Wall-clock budget per run, seconds (default 600, quick 20).
    #[arg(long)]
    max_seconds: Option<f64>,
    /// Output directory.
    #[arg(long, default_value = "paper")]
    out: PathBuf,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

/// One reference problem: a model at its strain and the start state.
struct Case {
    id: char,
    title: String,
    net: Network,
    model: Model,
    x0: Vec<f64>,
    /// Strain of the minimum `x0` is (increments only): the tangent predictor's start.
    gamma_prev: Option<f64>,
    seconds_to_prepare: f64,
}

/// A solver, optionally preceded by the tangent predictor.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Method {
    kind: SolverKind,
    tangent: bool,
    /// Newton with [`Ordering::NestedDissection`] instead of [`Ordering::Auto`], for
    /// side-by-side comparisons.
    coarse: bool,
}

impl Method {
    fn parse(s: &str) -> anyhow::Result<Self> {
        let (name, tangent) = match s.strip_suffix("+tangent") {
            Some(n) => (n, true),
            None => (s, false),
        };
        let (name, coarse) = match name.strip_suffix("+nd") {
            Some(n) => (n, true),
            None => (name, false),
        };
        let kind = SolverKind::parse(name)?;
        if coarse && !kind.is_newton() {
            anyhow::bail!("`+nd` is a Newton option, not one of {name}");
        }
        Ok(Method {
            kind,
            tangent,
            coarse,
        })
    }

    fn name(&self) -> String {
        let coarse = if self.coarse { "+nd" } else { "" };
        let tangent = if self.tangent { "+tangent" } else { "" };
        format!("{}{coarse}{tangent}", self.kind.name())
    }

    fn ordering(&self) -> Option<Ordering> {
        self.coarse.then_some(Ordering::NestedDissection)
    }
}

#[derive(Clone, Debug, Serialize)]
struct Run {
    problem: char,
    solver: String,
    ftol: f64,
    converged: bool,
    stop_reason: String,
    iterations: usize,
    evaluations: usize,
    factorizations: usize,
    seconds: f64,
    energy: f64,
    max_force: f64,
    gradient_floor: f64,
    effective_tol: f64,
    /// Fitted wrinkle amplitude (3D only).
    amplitude: Option<f64>,
    rel_energy_error: Option<f64>,
    rel_amplitude_error: Option<f64>,
}

#[derive(Serialize)]
struct ProblemSummary {
    problem: char,
    title: String,
    dof: usize,
    seconds_to_prepare: f64,
    e_star: Option<f64>,
    amplitude_star: Option<f64>,
    reference: Option<String>,
    /// Per solver, its cheapest run with `|E - E*|/|E*| <= 1e-10`: seconds and factorisations.
    to_1e10: Vec<(String, Option<(f64, usize)>)>,
    /// Per solver, its converged run at the tightest tolerance it converged at: time,
    /// factorisations and `|E - E*|/|E*|`. On random networks 1e-10 can lie below what the
    /// gradient's round-off floor resolves, so this is the comparison that always exists.
    converged: Vec<(String, f64, usize, Option<f64>)>,
}

const LB: f64 = 2.5e-3;
const N_MAX: u32 = 8;

fn tight() -> Settings {
    Settings {
        ftol: 1e-10,
        max_seconds: 1800.0,
        ..Settings::default()
    }
}

fn random_net(eta: f64) -> anyhow::Result<Network> {
    Ok(network::random::generate(eta, 1.5, 1.5, 1)?)
}

fn relax(model: &mut Model, x: &mut [f64]) {
    let r = SolverKind::Newton.minimize(model, x, &tight());
    eprintln!(
        "  prepared at gamma {}: {} {} iterations, max force {:.1e}, {:.1} s",
        model.gamma,
        r.stop_reason.name(),
        r.iterations,
        r.max_force,
        r.seconds
    );
}

/// The planar minimum of random `eta = 47` at `gamma` from the affine start.
fn planar_min(net: &Network, gamma: f64) -> (Model, Vec<f64>) {
    let mut m = Model::new(net, Material::from_lb(LB), Dims::Planar);
    m.gamma = gamma;
    let mut x = vec![0.0; m.dim()];
    relax(&mut m, &mut x);
    (m, x)
}

fn lift_sine(net: &Network, gamma: f64, xp: &[f64]) -> anyhow::Result<(Model, Vec<f64>)> {
    let mut m = Model::new(net, Material::from_lb(LB), Dims::Spatial);
    m.gamma = gamma;
    let mut x = Model::convert(xp, Dims::Planar, Dims::Spatial);
    Perturbation::Sine { eps: 1e-3, n: 1 }.apply(net, &m, &mut x, 1)?;
    Ok((m, x))
}

fn build(id: char) -> anyhow::Result<Case> {
    let t = Instant::now();
    let gamma_prev = matches!(id, 'a' | 'b').then_some(0.045);
    let (title, net, model, x0) = match id {
        'a' => {
            let net = random_net(47.0)?;
            let (mut m, x) = planar_min(&net, 0.045);
            m.gamma = 0.05;
            (
                "random eta=47, planar, increment 0.045 -> 0.05".to_string(),
                net,
                m,
                x,
            )
        }
        'b' => {
            let net = random_net(47.0)?;
            let (_, xp) = planar_min(&net, 0.045);
            let (mut m, mut x) = lift_sine(&net, 0.045, &xp)?;
            relax(&mut m, &mut x);
            m.gamma = 0.05;
            (
                "random eta=47, 3D wrinkled, increment 0.045 -> 0.05".to_string(),
                net,
                m,
                x,
            )
        }
        'c' => {
            let net = random_net(47.0)?;
            let mut m = Model::new(&net, Material::from_lb(LB), Dims::Planar);
            m.gamma = 0.05;
            let x = vec![0.0; m.dim()];
            (
                "random eta=47, planar, affine jump to 0.05".to_string(),
                net,
                m,
                x,
            )
        }
        'd' => {
            let net = random_net(47.0)?;
            let (_, xp) = planar_min(&net, 0.05);
            let (m, x) = lift_sine(&net, 0.05, &xp)?;
            (
                "random eta=47, 3D from planar min + sine 1e-3".to_string(),
                net,
                m,
                x,
            )
        }
        'e' => {
            let net = network::triangular::generate(30, 1.5, 1.5)?;
            let mut m = Model::new(&net, Material::from_lb(LB), Dims::Spatial);
            m.gamma = 0.05;
            let mut x = vec![0.0; m.dim()];
            Perturbation::Random { eps: 1e-3 }.apply(&net, &m, &mut x, 1)?;
            (
                "triangular eta'=30, 3D, gamma 0.05, random z 1e-3".to_string(),
                net,
                m,
                x,
            )
        }
        'g' => {
            // A kick 74 times the shortest half-bond: short segments start folded.
            let net = network::random::generate(41.0, 1.5, 1.5, 1)?;
            let mut m = Model::new(&net, Material::from_lb(2e-3), Dims::Spatial);
            m.gamma = 0.07;
            let mut x = vec![0.0; m.dim()];
            let kick = Perturbation::Random { eps: 1e-4 };
            if let Some(w) = kick.fold_warning(&net) {
                eprintln!("  (g) warning: {w}");
            }
            kick.apply(&net, &m, &mut x, 1)?;
            (
                "random eta=41, l_b=2e-3, 3D, affine jump to 0.07, random z 1e-4".to_string(),
                net,
                m,
                x,
            )
        }
        'f' => {
            let net = random_net(54.0)?;
            let mut m = Model::new(&net, Material::from_lb(1.4e-4), Dims::Planar);
            m.gamma = 0.05;
            let x = vec![0.0; m.dim()];
            (
                "random eta=54, l_b=1.4e-4, planar, affine jump to 0.05".to_string(),
                net,
                m,
                x,
            )
        }
        _ => anyhow::bail!("unknown problem {id}"),
    };
    Ok(Case {
        id,
        title,
        net,
        model,
        x0,
        gamma_prev,
        seconds_to_prepare: t.elapsed().as_secs_f64(),
    })
}

/// Wrinkle amplitude of a 3D state (best mode of the minus direction), positions as the sweep
/// records them.
fn amplitude(net: &Network, model: &Model, x: &[f64]) -> Option<f64> {
    if model.dims != Dims::Spatial {
        return None;
    }
    let (minus, _) = wrinkling::protocol::sweep::wrinkle_fits(net, model, x, N_MAX).ok()?;
    Some(minus.best().amplitude)
}

fn list<T>(s: &str, f: impl Fn(&str) -> anyhow::Result<T>) -> anyhow::Result<Vec<T>> {
    s.split(',').map(|t| f(t.trim())).collect()
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    wrinkling::scene::plot::ensure_font()?;
    let problems: Vec<char> = list(
        args.problems
            .as_deref()
            .unwrap_or(if args.quick { "a,c,e" } else { "a,b,c,d,e,f,g" }),
        |t| {
            t.chars()
                .next()
                .ok_or_else(|| anyhow::anyhow!("empty problem"))
        },
    )?;
    let solvers: Vec<Method> = list(
        args.solvers.as_deref().unwrap_or("newton,newton-ldlt,cg"),
        Method::parse,
    )?;
    let tols: Vec<f64> = list(
        args.tolerances.as_deref().unwrap_or(if args.quick {
            "1e-4,1e-7,1e-10"
        } else {
            "1e-2,1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10"
        }),
        |t| Ok(t.parse::<f64>()?),
    )?;
    let budget = args
        .max_seconds
        .unwrap_or(if args.quick { 20.0 } else { 600.0 });
    std::fs::create_dir_all(&args.out)?;

    let mut runs: Vec<Run> = Vec::new();
    let mut summaries = Vec::new();
    for &id in &problems {
        eprintln!("problem ({id})");
        let mut case = build(id)?;
        eprintln!("  ({}) {} ({} DOF)", case.id, case.title, case.model.dim());
        let first = runs.len();
        for &solver in &solvers {
            if solver.tangent && case.gamma_prev.is_none() {
                continue;
            }
            for &ftol in &tols {
                let mut x = case.x0.clone();
                let settings = Settings {
                    ftol,
                    max_seconds: budget,
                    newton: NewtonSettings {
                        confirm_minimum: solver.tangent,
                        ordering: solver.ordering(),
                        ..NewtonSettings::default()
                    },
                    ..Settings::default()
                };
                let predicted = match case.gamma_prev {
                    Some(g) if solver.tangent => Predictor::with_ordering(
                        solver.ordering().unwrap_or_default(),
                    )
                    .apply(&mut case.model, &mut x, g),
                    _ => Default::default(),
                };
                let mut r = solver.kind.minimize(&mut case.model, &mut x, &settings);
                r.evaluations += predicted.evaluations;
                r.factorizations += predicted.factorizations;
                r.seconds += predicted.seconds;
                let amp = amplitude(&case.net, &case.model, &x);
                eprintln!(
                    "  {:6} ftol {:.0e}: {} after {} it, {:.2} s, E {:.12e}, max force {:.1e}",
                    solver.name(),
                    ftol,
                    r.stop_reason.name(),
                    r.iterations,
                    r.seconds,
                    r.energy,
                    r.max_force
                );
                runs.push(Run {
                    problem: id,
                    solver: solver.name(),
                    ftol,
                    converged: r.converged,
                    stop_reason: r.stop_reason.name().into(),
                    iterations: r.iterations,
                    evaluations: r.evaluations,
                    factorizations: r.factorizations,
                    seconds: r.seconds,
                    energy: r.energy,
                    max_force: r.max_force,
                    gradient_floor: r.gradient_floor,
                    effective_tol: r.effective_tol,
                    amplitude: amp,
                    rel_energy_error: None,
                    rel_amplitude_error: None,
                });
                if !r.converged {
                    break;
                }
            }
        }
        // E*: the converged run with the smallest effective tolerance, Newton on ties.
        let reference = runs[first..]
            .iter()
            .filter(|r| r.converged)
            .min_by(|a, b| {
                a.effective_tol
                    .total_cmp(&b.effective_tol)
                    .then_with(|| (a.solver != "newton").cmp(&(b.solver != "newton")))
            })
            .cloned();
        let (e_star, a_star) = match &reference {
            Some(r) => (Some(r.energy), r.amplitude),
            None => (None, None),
        };
        for r in &mut runs[first..] {
            if let Some(es) = e_star {
                r.rel_energy_error = Some(((r.energy - es) / es).abs());
            }
            if let (Some(a), Some(a0)) = (r.amplitude, a_star) {
                r.rel_amplitude_error = Some(((a - a0) / a0).abs());
            }
        }
        let to_1e10 = solvers
            .iter()
            .map(|m| {
                let best = runs[first..]
                    .iter()
                    .filter(|r| {
                        r.solver == m.name() && r.rel_energy_error.is_some_and(|e| e <= 1e-10)
                    })
                    .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
                    .map(|r| (r.seconds, r.factorizations));
                (m.name(), best)
            })
            .collect();
        let converged = solvers
            .iter()
            .filter_map(|m| {
                runs[first..]
                    .iter()
                    .filter(|r| r.solver == m.name() && r.converged)
                    .min_by(|a, b| a.ftol.total_cmp(&b.ftol))
                    .map(|r| {
                        (
                            r.solver.clone(),
                            r.seconds,
                            r.factorizations,
                            r.rel_energy_error,
                        )
                    })
            })
            .collect();
        summaries.push(ProblemSummary {
            problem: id,
            title: case.title.clone(),
            dof: case.model.dim(),
            seconds_to_prepare: case.seconds_to_prepare,
            e_star,
            amplitude_star: a_star,
            reference: reference.map(|r| format!("{} ftol {:.0e}", r.solver, r.ftol)),
            to_1e10,
            converged,
        });
        write_outputs(&args, budget, &runs, &summaries, &solvers)?;
    }
    Ok(())
}

fn write_outputs(
    args: &Args,
    budget: f64,
    runs: &[Run],
    summaries: &[ProblemSummary],
    solvers: &[Method],
) -> anyhow::Result<()> {
    let json = serde_json::json!({ "budget_seconds": budget, "problems": summaries, "runs": runs });
    std::fs::write(
        args.out.join("work_precision.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    let mut md = String::new();
    md.push_str("# Work-precision benchmark (generated by `benches/work_precision.rs`)\n\n");
    md.push_str(&format!(
        "One core per run (the machine is shared: wall times are indicative), budget {budget} s \
         per run, `l_b = {LB}` unless stated. `E*` is the energy of the tightest converged run. \
         Generated with `cargo bench --bench work_precision -- {}`.\n\n",
        std::env::args()
            .skip(1)
            .filter(|a| a != "--bench")
            .collect::<Vec<_>>()
            .join(" ")
    ));
    md.push_str(
        "## To |E - E*|/|E*| <= 1e-10: factorisations and seconds of the cheapest such run \
         (`-`: none within the budget)\n\n| problem | DOF | E* |",
    );
    for m in solvers {
        md.push_str(&format!(" {} |", m.name()));
    }
    md.push_str(&format!(
        "\n|---|---|---|{}\n",
        "---|".repeat(solvers.len())
    ));
    for s in summaries {
        md.push_str(&format!(
            "| ({}) {} | {} | {} |",
            s.problem,
            s.title,
            s.dof,
            s.e_star.map_or("-".into(), |e| format!("{e:.10}")),
        ));
        for (_, best) in &s.to_1e10 {
            md.push_str(&match best {
                Some((secs, f)) => format!(" {f} / {secs:.2} s |"),
                None => " - |".into(),
            });
        }
        md.push('\n');
    }
    md.push_str(
        "\n## Converged runs (tightest tolerance each solver met; max force at the round-off \
         floor where the floor is above ftol)\n\n| problem | solver | factorisations | seconds | \
         rel. E error |\n|---|---|---|---|---|\n",
    );
    for s in summaries {
        for (name, secs, f, err) in &s.converged {
            md.push_str(&format!(
                "| ({}) | {name} | {f} | {secs:.2} | {} |\n",
                s.problem,
                err.map_or("-".to_string(), |e| format!("{e:.1e}"))
            ));
        }
    }
    md.push_str("\n## All runs\n\n| problem | solver | ftol | result | iterations | factorisations | seconds | E | max force | floor | rel. E error | rel. amplitude error |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let sci = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1e}"));
    for r in runs {
        let result = if r.converged {
            "converged".to_string()
        } else if r.stop_reason == "time_limit" {
            format!("did not converge in {budget} s")
        } else {
            format!("did not converge ({})", r.stop_reason)
        };
        md.push_str(&format!(
            "| ({}) | {} | {:.0e} | {} | {} | {} | {:.2} | {:.12} | {:.1e} | {:.1e} | {} | {} |\n",
            r.problem,
            r.solver,
            r.ftol,
            result,
            r.iterations,
            r.factorizations,
            r.seconds,
            r.energy,
            r.max_force,
            r.gradient_floor,
            sci(r.rel_energy_error),
            sci(r.rel_amplitude_error)
        ));
    }
    std::fs::write(args.out.join("work_precision.md"), md)?;
    plot(
        &args.out.join("work_precision_energy.svg"),
        runs,
        summaries,
        solvers,
        "|E - E*| / |E*|",
        |r| r.rel_energy_error,
    )?;
    plot(
        &args.out.join("work_precision_amplitude.svg"),
        runs,
        summaries,
        solvers,
        "|A - A*| / |A*|",
        |r| r.rel_amplitude_error,
    )?;
    Ok(())
}

/// One panel per problem: wall time (log) against the error (log), one series per solver;
/// runs that did not converge are drawn hollow.
fn plot(
    path: &std::path::Path,
    runs: &[Run],
    summaries: &[ProblemSummary],
    solvers: &[Method],
    label: &str,
    err: impl Fn(&Run) -> Option<f64>,
) -> anyhow::Result<()> {
    let panels: Vec<&ProblemSummary> = summaries
        .iter()
        .filter(|s| {
            runs.iter()
                .any(|r| r.problem == s.problem && err(r).is_some())
        })
        .collect();
    if panels.is_empty() {
        return Ok(());
    }
    let cols = panels.len().min(3);
    let rows = panels.len().div_ceil(cols);
    let root = SVGBackend::new(path, (460 * cols as u32, 360 * rows as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let areas = root.split_evenly((rows, cols));
    let colors = [BLUE, RED, GREEN, MAGENTA, BLACK];
    for (s, area) in panels.iter().zip(areas.iter()) {
        let pts: Vec<(&Run, f64)> = runs
            .iter()
            .filter(|r| r.problem == s.problem)
            .filter_map(|r| err(r).map(|e| (r, e.max(1e-16))))
            .collect();
        let (emin, emax) = pts
            .iter()
            .fold((1e-16f64, 1.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let (tmin, tmax) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.0.seconds), b.max(p.0.seconds))
        });
        let (tmin, tmax) = (tmin.max(1e-3) / 2.0, tmax.max(1e-2) * 2.0);
        let mut chart = ChartBuilder::on(area)
            .caption(format!("({}) {}", s.problem, s.title), ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(
                (emin / 2.0..emax * 2.0).log_scale(),
                (tmin..tmax).log_scale(),
            )?;
        chart
            .configure_mesh()
            .x_desc(label)
            .y_desc("wall time [s]")
            .x_label_formatter(&|v| format!("{v:.0e}"))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (k, solver) in solvers.iter().enumerate() {
            let c = colors[k % colors.len()];
            let mut series: Vec<(f64, f64, bool)> = pts
                .iter()
                .filter(|p| p.0.solver == solver.name())
                .map(|p| (p.1, p.0.seconds, p.0.converged))
                .collect();
            if series.is_empty() {
                continue;
            }
            series.sort_by(|a, b| b.0.total_cmp(&a.0));
            chart
                .draw_series(LineSeries::new(series.iter().map(|p| (p.0, p.1)), c))?
                .label(solver.name())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c));
            chart.draw_series(
                series
                    .iter()
                    .map(|p| Circle::new((p.0, p.1), 4, if p.2 { c.filled() } else { c.into() })),
            )?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
