//! `wrinkling relax`: shear a network affinely in one step, perturb, minimise.

use super::args::{
    create_dir, dims_of, finite, perturbation, positive, read_network, warn_fold, MinimiserFlags,
    Mode,
};
use super::Failure;
use anyhow::Context;
use std::path::PathBuf;
use wrinkling::io;
use wrinkling::model::Material;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::relax;

#[derive(clap::Args)]
pub struct RelaxArgs {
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
}

pub fn run(a: &RelaxArgs) -> Result<(), Failure> {
    let net = read_network(&a.network)?;
    let dims = dims_of(a.mode, a.perturb)?;
    warn_fold(a.perturb, &net);
    let settings = a.minimiser.settings()?;
    let shear = relax::AffineShear {
        dims,
        gamma: a.gamma,
        perturb: a.perturb,
        seed: a.seed,
    };
    let mut run = relax::affine_relax(
        &net,
        Material::from_lb(a.lb),
        &shear,
        a.minimiser.solver,
        &settings,
    )?;
    create_dir(&a.out)?;
    io::export_state(&a.out, "state", &net, &mut run.model, &run.x)?;
    io::write_json_atomic(&a.out.join("state.json"), &run.state())?;
    let summary = run.summary(a.lb, a.perturb, a.seed, &settings);
    io::write_json_atomic(&a.out.join("summary.json"), &summary)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&summary).context("summary")?
    );
    Ok(())
}
