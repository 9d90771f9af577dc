//! Fill and factorisation time of the 3D (or, with `planar`, the in-plane) Hessian of random
//! or triangular networks (1.5 x 1.5, `l_b = 2.5e-3`, affine state at `gamma = 0.05`), per
//! ordering and pivot rule (the median of five numeric factorisations).
//!
//! `cargo run --release --example fill -- random [planar] ETA SEED...` or
//! `-- triangular [planar] ETA'`
use std::time::Instant;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network;
use wrinkling::solve::ldlt::{ModifiedLdlt, Ordering, PivotRule};

fn main() -> anyhow::Result<()> {
    let mut words: Vec<String> = std::env::args().skip(1).collect();
    let kind = if words.is_empty() {
        String::new()
    } else {
        words.remove(0)
    };
    let dims = if words.first().is_some_and(|w| w == "planar") {
        words.remove(0);
        Dims::Planar
    } else {
        Dims::Spatial
    };
    let args: Vec<f64> = words.iter().map(|s| s.parse()).collect::<Result<_, _>>()?;
    let (eta, seeds) = args
        .split_first()
        .ok_or_else(|| anyhow::anyhow!("random|triangular ETA SEED..."))?;
    let seeds = if seeds.is_empty() { &[1.0][..] } else { seeds };
    println!("seed dof ordering rule nnz_l analyse_s factor_s");
    for &seed in seeds {
        let net = match kind.as_str() {
            "random" => network::random::generate(*eta, 1.5, 1.5, seed as u64)?,
            "triangular" => network::triangular::generate(*eta as u32, 1.5, 1.5)?,
            _ => anyhow::bail!("kind must be random or triangular, not {kind:?}"),
        };
        let mut model = Model::new(&net, Material::from_lb(2.5e-3), dims);
        model.gamma = 0.05;
        let x = vec![0.0; model.dim()];
        let h = model.hessian(&x);
        for ordering in [
            Ordering::NestedDissection,
            Ordering::FineDissection,
            Ordering::Amd,
            Ordering::Metis,
        ] {
            for rule in [PivotRule::BunchKaufman, PivotRule::Flip] {
                let t = Instant::now();
                let mut l = ModifiedLdlt::analyse_with(h, rule, ordering)?;
                let analyse = t.elapsed().as_secs_f64();
                let mut seconds: Vec<f64> = (0..5)
                    .map(|_| {
                        let t = Instant::now();
                        l.factorize(h).map(|_| t.elapsed().as_secs_f64())
                    })
                    .collect::<Result<_, _>>()?;
                seconds.sort_by(f64::total_cmp);
                println!(
                    "{seed} {} {ordering:?} {rule:?} {} {analyse:.3} {:.3}",
                    x.len(),
                    l.nnz_l(),
                    seconds[2]
                );
            }
        }
    }
    Ok(())
}
