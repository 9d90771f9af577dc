//! `wrinkling network`: generate a network and write it in every format.

use super::args::{create_dir, generate, positive, Kind};
use super::Failure;
use anyhow::Context;
use std::path::PathBuf;
use wrinkling::io;
use wrinkling::model::{Dims, Material};
use wrinkling::protocol::relax;

#[derive(clap::Args)]
pub struct NetworkArgs {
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
}

pub fn run(a: &NetworkArgs) -> Result<(), Failure> {
    let (net, generation) = generate(a.kind, a.eta, a.lx, a.ly, a.seed)?;
    let summary = relax::network_summary(&net, a.eta, a.seed, generation)?;
    create_dir(&a.out)?;
    io::write_json_atomic(&a.out.join("network.json"), &net)?;
    let mut model = wrinkling::model::Model::new(&net, Material::from_lb(1.0), Dims::Spatial);
    let x = vec![0.0; model.dim()];
    io::export_state(&a.out, "network", &net, &mut model, &x)?;
    io::write_json_atomic(&a.out.join("summary.json"), &summary)?;
    println!(
        "{}",
        serde_json::to_string_pretty(&summary).context("summary")?
    );
    Ok(())
}
