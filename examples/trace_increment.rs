//! Traces Newton's iterations on one strain increment of a random-kick 3D sweep (the unit of
//! work of Figs. 2(b), 2(c), S): sweeps random `eta` (1.5 x 1.5, `l_b = 2.5e-3`, kick 1e-10,
//! steps of `step`, the paper Fig. 2(c) solver, built by the figures' own `sweep_spec`) up to
//! `gamma - step`, then prints every accepted iterate of the increment to `gamma`, optionally
//! cut into `SUB` equal sub-increments (totals per sub-increment then).
//!
//! `cargo run --release --example trace_increment -- ETA SEED GAMMA [STEP [SUB [PREDICT [SOLVER]]]]`
//! with `SOLVER` `newton` (default) or `newton-ldlt`, for the sweep and the traced increment.
use std::time::Instant;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network;
use wrinkling::protocol::predictor::Predictor;
use wrinkling::protocol::sweep;
use wrinkling::scene::config::{sweep_spec, SolverConfig};
use wrinkling::solve::newton::{Method, NewtonOptions, NewtonSolver};
use wrinkling::solve::SolverKind;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let num = |i: usize, d: f64| -> anyhow::Result<f64> {
        Ok(args.get(i).map(|s| s.parse()).transpose()?.unwrap_or(d))
    };
    let (eta, seed, gamma, step) = (
        num(0, 39.0)?,
        num(1, 1.0)? as u64,
        num(2, 0.04)?,
        num(3, 0.01)?,
    );
    let sub = num(4, 1.0)? as usize;
    let predict = num(5, 0.0)? != 0.0;
    let kind = SolverKind::parse(args.get(6).map_or("newton", |s| s.as_str()))?;
    let net = network::random::generate(eta, 1.5, 1.5, seed)?;
    let material = Material::from_lb(2.5e-3);
    let solver_config = SolverConfig {
        kind,
        ftol: 1e-8,
        max_iter: 1000,
        max_seconds: 36000.0,
        tangent_predictor: false,
        confirm_minimum: false,
        ordering: None,
        preconditioner: Default::default(),
    };
    let n = ((gamma - step) / step).round() as usize;
    let path: Vec<f64> = (1..=n).map(|k| k as f64 * step).collect();
    let t = Instant::now();
    let spec = sweep_spec(Dims::Spatial, path, "random:1e-10", seed, &solver_config, 8)?;
    let (perturb, settings) = (spec.perturb, spec.settings.clone());
    let res = sweep::run(&net, material, &spec, None, &mut |_| {})?;
    eprintln!(
        "swept to {} in {:.1} s",
        res.end.gamma,
        t.elapsed().as_secs_f64()
    );
    let mut model = Model::new(&net, material, Dims::Spatial);
    let mut x = res.end.x.clone();
    let mut solver = NewtonSolver::new(match kind {
        SolverKind::NewtonLdlt => NewtonOptions::of(Method::ModifiedLdlt),
        _ => NewtonOptions::default(),
    });
    let g0 = res.end.gamma;
    let mut predictor = Predictor::default();
    model.gamma = g0;
    println!("it E fmax alpha kind neg step_max evals");
    for k in 1..=sub {
        let prev = model.gamma;
        model.gamma = g0 + (gamma - g0) * k as f64 / sub as f64;
        perturb.apply(&net, &model, &mut x, seed + 1000 + k as u64)?;
        if predict {
            predictor.apply(&mut model, &mut x, if k == 1 { g0 } else { prev });
        }
        let r = solver.minimize_observed(&mut model, &mut x, &settings, &mut |it| {
            if sub == 1 {
                println!(
                    "{} {:.12e} {:.2e} {:.2e} {:?} {} {:.2e} {}",
                    it.iteration,
                    it.energy,
                    it.max_force,
                    it.alpha,
                    it.kind,
                    it.negative_pivots,
                    it.step_max,
                    it.evaluations
                )
            }
        });
        eprintln!(
            "gamma {:.5}: {} E {:.12e}, {} iterations, {} factorisations, {:.2} s, tol {:.1e}",
            model.gamma,
            r.stop_reason.name(),
            r.energy,
            r.iterations,
            r.factorizations,
            r.seconds,
            r.effective_tol,
        );
    }
    eprintln!("stats {:?}", solver.stats);
    Ok(())
}
