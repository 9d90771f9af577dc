//! Minimiser work per strain increment of every cached sweep, grouped by network family,
//! dimension and the sweep's first strain step: `cargo run --release --example increment_cost -- DATA_DIR`. Prints a markdown
//! table of the median, 90th percentile and total of sparse factorisations per increment (a
//! row of a sweep records `steps` increments and their totals; each row's increments are
//! counted at its mean). Machine-independent, so runs on different machines compare.
use std::collections::BTreeMap;
use std::path::Path;

/// Per group: (factorisations per increment, increments at that rate) of every row, sweeps,
/// strain increments.
type Group = (Vec<(f64, usize)>, usize, Vec<f64>);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .ok_or("usage: increment_cost DATA_DIR")?;
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for entry in std::fs::read_dir(&dir)? {
        let entry = entry?.path();
        let (manifest, rows) = (entry.join("MANIFEST.json"), entry.join("rows.parquet"));
        if !manifest.exists() || !rows.exists() {
            continue;
        }
        let desc: serde_json::Value = serde_json::from_slice(&std::fs::read(&manifest)?)?;
        let Some(sweep) = desc.pointer("/task/task/sweep") else {
            continue;
        };
        let net = &sweep["network"];
        let path: Vec<f64> = sweep["sweep"]["path"]
            .as_array()
            .map(|p| p.iter().filter_map(|v| v.as_f64()).collect())
            .unwrap_or_default();
        let step = path.windows(2).next().map_or(0.0, |w| (w[1] - w[0]).abs());
        let group = format!(
            "{} eta={} {}, steps {:.0e}",
            net["kind"].as_str().unwrap_or("?"),
            net["eta"],
            sweep["sweep"]["dims"].as_str().unwrap_or("?"),
            step
        );
        let table = wrinkling::io::parquet::read(Path::new(&rows))?;
        let col = |name: &str| -> Result<Vec<f64>, Box<dyn std::error::Error>> {
            let s = table
                .frame
                .column(name)?
                .cast(&polars::prelude::DataType::Float64)?;
            Ok(s.f64()?.into_no_null_iter().collect())
        };
        let (gamma, steps, fact) = (col("gamma")?, col("steps")?, col("factorizations")?);
        let g = groups.entry(group).or_default();
        g.1 += 1;
        for i in 0..gamma.len() {
            let k = steps[i] as usize;
            if k == 0 {
                continue;
            }
            g.0.push((fact[i] / k as f64, k));
            if i > 0 {
                g.2.push((gamma[i] - gamma[i - 1]).abs() / k as f64);
            }
        }
    }
    println!("| sweeps of | sweeps | increments | median strain step | factorisations per increment: median | p90 | total |");
    println!("|---|---|---|---|---|---|---|");
    for (name, (mut per, sweeps, mut dg)) in groups {
        per.sort_by(|a, b| a.0.total_cmp(&b.0));
        dg.sort_by(f64::total_cmp);
        let n: usize = per.iter().map(|p| p.1).sum();
        let quantile = |q: f64| {
            let target = (q * n as f64).ceil().max(1.0) as usize;
            let mut seen = 0;
            per.iter()
                .find(|p| {
                    seen += p.1;
                    seen >= target
                })
                .map_or(f64::NAN, |p| p.0)
        };
        let total: f64 = per.iter().map(|p| p.0 * p.1 as f64).sum();
        let step = dg.get(dg.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "| {name} | {sweeps} | {n} | {step:.3e} | {:.1} | {:.1} | {total:.0} |",
            quantile(0.5),
            quantile(0.9)
        );
    }
    Ok(())
}
