//! Traces Newton's iterations on one strain increment of a cached sweep task of any figure:
//! reruns the sweep its `MANIFEST.json` describes up to the recorded strain `INDEX - 1` (none for
//! `INDEX` 0: the reference state), then
//! prints every accepted iterate of the increment to strain `INDEX` as the sweep makes it (the
//! same perturbation and seed, predictor and settings), so the count of iterations equals the
//! cached row's `iterations`. Sweeps that start from the reference state, one step per
//! recorded strain (every figure's fixed stepping).
//!
//! `cargo run --release --example trace_task -- data/<key> INDEX [OPTION=VALUE ...]`
//!
//! Options change the projected Newton's knobs for the traced increment only (the sweep up to
//! it runs as the task did): `chord_steps`, `chord_gain`, `chord_contraction`, `chord_memory`.
//!
//! Columns: iteration, energy, max force, step length, negative pivots of the factorisation
//! that made the step, largest step component and its degree of freedom, energy evaluations.
use anyhow::{bail, ensure, Context};
use std::path::Path;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::protocol::predictor::Predictor;
use wrinkling::protocol::sweep::{self, PerturbWhen, SweepSpec};
use wrinkling::scene::task::{Start, Task};
use wrinkling::solve::newton::{Method, NewtonOptions, NewtonSolver, ProjectedOptions};
use wrinkling::solve::SolverKind;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dir, index, options @ ..] = &args[..] else {
        bail!("usage: trace_task DATA/KEY INDEX [OPTION=VALUE ...]");
    };
    let k: usize = index.parse().context("INDEX")?;
    let file = Path::new(dir).join("MANIFEST.json");
    let text = std::fs::read_to_string(&file).with_context(|| format!("{}", file.display()))?;
    let manifest: serde_json::Value = serde_json::from_str(&text).context("MANIFEST.json")?;
    let mut description = manifest["task"]["task"].clone();
    // JSON has no infinity: an unlimited `max_dz` is written as null. Any bound above every
    // change of max|z| acts the same.
    if let Some(dz) = description.pointer_mut("/sweep/sweep/stepping/max_dz") {
        if dz.is_null() {
            *dz = serde_json::json!(f64::MAX);
        }
    }
    let task: Task = serde_json::from_value(description)
        .context("MANIFEST.json: not a task of this model version")?;
    let Task::Sweep(t) = task else {
        bail!("{dir} is a threshold search, not a sweep");
    };
    if t.start != Start::Reference {
        bail!("{dir} starts from another task's end state (not supported)");
    }
    let spec = &t.sweep;
    ensure!(
        spec.solver.is_newton(),
        "the sweep's solver is not a Newton method"
    );
    ensure!(
        k < spec.path.len(),
        "INDEX must be in 0..{}",
        spec.path.len()
    );
    let net = t.network.build()?;
    let material = Material::from_lb(t.lb);
    // The state before the traced increment: the reference for the first, else the sweep's
    // end state after the strains before it.
    let (x0, gamma0, unstable_start) = if k == 0 {
        let model = Model::new(&net, material, spec.dims);
        (vec![0.0; model.dim()], 0.0, false)
    } else {
        let head = SweepSpec {
            path: spec.path[..k].to_vec(),
            ..spec.clone()
        };
        let done = sweep::run(&net, material, &head, None, &mut |_| {})?;
        ensure!(
            done.rows.iter().all(|r| r.steps == 1),
            "adaptive steps: the increment to strain {k} is not one step"
        );
        eprintln!(
            "swept {} strains to gamma {} ({} iterations)",
            k,
            done.end.gamma,
            done.rows.iter().map(|r| r.iterations).sum::<usize>()
        );
        (done.end.x, done.end.gamma, done.unstable_start)
    };
    let mut model = Model::new(&net, material, spec.dims);
    let mut x = x0;
    model.gamma = spec.path[k];
    if spec.dims == Dims::Spatial && spec.perturb_when == PerturbWhen::EveryStep {
        spec.perturb.apply(
            &net,
            &model,
            &mut x,
            sweep::perturbation_stream(spec.seed, spec.path[0], k as u64),
        )?;
    }
    let ordering = spec.settings.newton.ordering();
    if spec.tangent_predictor {
        Predictor::with_ordering(ordering).apply(&mut model, &mut x, gamma0);
    }
    let mut settings = spec.settings.clone();
    settings.newton.confirm_minimum |= spec.tangent_predictor;
    settings.newton.unstable_start = unstable_start;
    let mut opt = ProjectedOptions::default();
    if spec.solver == SolverKind::NewtonLdlt && !options.is_empty() {
        bail!("the options KEY=VALUE are the projected method's");
    }
    for o in options {
        let (key, value) = o.split_once('=').context("an option is KEY=VALUE")?;
        match key {
            "chord_steps" => opt.chord_steps = value.parse().context("chord_steps")?,
            "chord_gain" => opt.chord_gain = value.parse().context("chord_gain")?,
            "chord_contraction" => {
                opt.chord_contraction = value.parse().context("chord_contraction")?
            }
            "chord_memory" => opt.chord_memory = value.parse().context("chord_memory")?,
            _ => bail!("unknown option {key}"),
        }
    }
    let mut solver = NewtonSolver::new(match spec.solver {
        SolverKind::NewtonLdlt => NewtonOptions::of(Method::ModifiedLdlt),
        _ => opt.into(),
    });
    println!("it E fmax alpha kind neg step_max step_dof evals");
    let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
        println!(
            "{} {:.12e} {:.2e} {:.2e} {:?} {} {:.2e} {} {}",
            it.iteration,
            it.energy,
            it.max_force,
            it.alpha,
            it.kind,
            it.negative_pivots,
            it.step_max,
            it.step_dof,
            it.evaluations
        )
    });
    eprintln!(
        "gamma {gamma0} -> {}: {}, {} iterations, {} factorisations, {:.2} s",
        model.gamma,
        r.stop_reason.name(),
        r.iterations,
        r.factorizations,
        r.seconds
    );
    eprintln!("stats {:?}", solver.stats);
    Ok(())
}
