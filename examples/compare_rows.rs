//! Two sweeps of the same strains side by side (two `rows.parquet`, e.g. one task computed
//! under two solver settings): per strain the total energies in full precision and their
//! relative difference, amplitudes, factorisations and seconds, then the totals.
//!
//! `cargo run --release --example compare_rows -- A/rows.parquet B/rows.parquet`
use anyhow::{bail, Context};
use std::path::Path;

fn column(frame: &polars::prelude::DataFrame, name: &str) -> anyhow::Result<Vec<f64>> {
    let c = frame.column(name).with_context(|| name.to_string())?;
    let c = c.cast(&polars::prelude::DataType::Float64)?;
    Ok(c.f64()?.into_no_null_iter().collect())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = &args[..] else {
        bail!("usage: compare_rows A.parquet B.parquet");
    };
    let read = |f: &str| -> anyhow::Result<polars::prelude::DataFrame> {
        Ok(wrinkling::io::parquet::read(Path::new(f))?.frame)
    };
    let (fa, fb) = (read(a)?, read(b)?);
    let get = |name: &str| -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
        Ok((column(&fa, name)?, column(&fb, name)?))
    };
    let (ga, gb) = get("gamma")?;
    if ga != gb {
        bail!("the two sweeps have different strains");
    }
    let (ea, eb) = get("e_total")?;
    let (aa, ab) = get("amplitude")?;
    let (ka, kb) = get("factorizations")?;
    let (sa, sb) = get("seconds")?;
    println!("gamma E_a E_b rel_diff A_a A_b fact_a fact_b s_a s_b");
    let mut worst = 0.0f64;
    for i in 0..ga.len() {
        let rel = (eb[i] - ea[i]) / ea[i].abs().max(f64::MIN_POSITIVE);
        worst = worst.max(rel.abs());
        println!(
            "{} {:.13e} {:.13e} {:.1e} {:.4e} {:.4e} {} {} {:.2} {:.2}",
            ga[i], ea[i], eb[i], rel, aa[i], ab[i], ka[i], kb[i], sa[i], sb[i]
        );
    }
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    println!(
        "total factorisations {} / {}, seconds {:.1} / {:.1}, largest |relative energy difference| {:.1e}",
        sum(&ka),
        sum(&kb),
        sum(&sa),
        sum(&sb),
        worst
    );
    Ok(())
}
