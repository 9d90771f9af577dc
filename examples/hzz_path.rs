//! The out-of-plane block `H_zz` along a random network's planar path, as the Hessian
//! threshold search of Fig. 2(a) sees it: every evaluated strain with the lowest eigenvalue of
//! the Jacobi-scaled block, its Lanczos error, the unstable-mode count and the planar energy.
//!
//! `cargo run --release --example hzz_path -- ETA SEED [LB [LANCZOS_STEPS [ORDERING]]]`
//! (1.5 x 1.5 cell; `LB` default 2.5e-3; `ORDERING` one of auto, fine_dissection, amd,
//! nested_dissection).

use wrinkling::model::Material;
use wrinkling::network::NetworkSpec;
use wrinkling::protocol::threshold::{self, HessianSearch};
use wrinkling::scene::continuum::Continuum;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        anyhow::bail!("usage: hzz_path ETA SEED [LB [LANCZOS_STEPS [ORDERING]]]");
    }
    let eta: f64 = args[0].parse()?;
    let seed: u64 = args[1].parse()?;
    let lb: f64 = args.get(2).map_or(Ok(2.5e-3), |s| s.parse())?;
    let spec = NetworkSpec::random(eta, 1.5, 1.5, seed);
    let net = spec.build()?;
    let plate = Continuum::of(&spec, lb)?.gamma_c_plate;
    // Fig. 2(a)'s search: start one march step in.
    let mut search = HessianSearch::around(plate);
    search.gamma_start = search.gamma_step;
    if let Some(s) = args.get(3) {
        search.lanczos_steps = s.parse()?;
    }
    if let Some(o) = args.get(4) {
        search.settings.newton.ordering = Some(serde_json::from_value(serde_json::json!(o))?);
    }
    let ordering = search.settings.newton.ordering();
    let h = threshold::hessian_threshold(&net, Material::from_lb(lb), &search)?;
    println!(
        "eta {eta} seed {seed} l_b {lb} ({ordering:?}): gamma_c {:.6e} = {:.4} plate ({plate:.4e}), {:.1} s",
        h.gamma_c,
        h.gamma_c / plate,
        h.seconds
    );
    println!("gamma lambda_min lambda_error unstable_modes planar_energy converged");
    for p in &h.points {
        println!(
            "{:.6e} {:.3e} {:.1e} {} {:.9e} {}",
            p.gamma, p.lambda_min, p.lambda_error, p.negative, p.energy, p.converged
        );
    }
    Ok(())
}
