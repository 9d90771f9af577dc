//! How the default minimiser's cost grows with the network: one affine relaxation of random
//! `eta = 47` (seed 1, `l_b = 2.5e-3`, `gamma = 0.05`) in square cells of growing side, planar
//! from the affine state and 3D from the affine state with a `1e-3` sine in `z`. Per size and
//! embedding: degrees of freedom, iterations, factorisations, entries of the factor, seconds
//! per factorisation, the run's seconds and the process's peak memory (sizes run smallest
//! first, so the peak after a size is that size's). Writes `<out>/scaling.{md,json,svg}`.
//!
//! `cargo run --release --bin scaling -- --sides 1.5,3,6 --out docs`

use clap::Parser;
use plotters::prelude::*;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network;
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::solve::newton::{NewtonOptions, NewtonSettings, NewtonSolver};
use wrinkling::solve::Settings;

#[derive(Parser)]
#[command(about = "Cost of one affine relaxation against network size")]
struct Args {
    /// Cell sides (comma-separated), smallest first.
    #[arg(long, default_value = "1.5,3,6")]
    sides: String,
    /// Output directory.
    #[arg(long, default_value = "docs")]
    out: PathBuf,
    /// Passed by `cargo bench`; ignored.
    #[arg(long, hide = true)]
    bench: bool,
}

#[derive(Serialize)]
struct Row {
    side: f64,
    dims: &'static str,
    dof: usize,
    converged: bool,
    stop_reason: String,
    iterations: usize,
    factorizations: usize,
    nnz_l: usize,
    seconds: f64,
    seconds_per_factorization: f64,
    peak_rss_mb: f64,
}

/// The process's peak resident memory (`VmHWM` of `/proc/self/status`), in MB.
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    wrinkling::scene::plot::ensure_font()?;
    let sides: Vec<f64> = args
        .sides
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()?;
    std::fs::create_dir_all(&args.out)?;
    let settings = Settings {
        ftol: 1e-8,
        max_seconds: 36000.0,
        newton: NewtonSettings {
            confirm_minimum: true,
            ..NewtonSettings::default()
        },
        ..Settings::default()
    };
    let mut rows = Vec::new();
    for &side in &sides {
        let net = network::random::generate(47.0, side, side, 1)?;
        for dims in [Dims::Planar, Dims::Spatial] {
            let mut model = Model::new(&net, Material::from_lb(2.5e-3), dims);
            model.gamma = 0.05;
            let mut x = vec![0.0; model.dim()];
            if dims == Dims::Spatial {
                Perturbation::Sine { eps: 1e-3, n: 1 }.apply(&net, &model, &mut x, 1)?;
            }
            let mut solver = NewtonSolver::new(NewtonOptions::default());
            let t = Instant::now();
            let r = solver.minimize(&mut model, &mut x, &settings);
            let row = Row {
                side,
                dims: if dims == Dims::Planar { "planar" } else { "3D" },
                dof: model.dim(),
                converged: r.converged,
                stop_reason: r.stop_reason.name().into(),
                iterations: r.iterations,
                factorizations: r.factorizations,
                nnz_l: solver.stats.nnz_l,
                seconds: t.elapsed().as_secs_f64(),
                seconds_per_factorization: solver.stats.factor_seconds
                    / solver.stats.factorizations.max(1) as f64,
                peak_rss_mb: peak_rss_mb(),
            };
            eprintln!(
                "side {side} {}: {} DOF, {} after {} iterations, {} factorisations, L {}, \
                 {:.3} s/factorisation, {:.0} s, peak {:.0} MB",
                row.dims,
                row.dof,
                row.stop_reason,
                row.iterations,
                row.factorizations,
                row.nnz_l,
                row.seconds_per_factorization,
                row.seconds,
                row.peak_rss_mb
            );
            rows.push(row);
            write(&args.out, &rows)?;
        }
    }
    Ok(())
}

/// The least-squares slope of `log y` against `log x`.
fn slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.0.ln(), p.1.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    Some(sxy / sxx)
}

fn write(out: &std::path::Path, rows: &[Row]) -> anyhow::Result<()> {
    std::fs::write(
        out.join("scaling.json"),
        serde_json::to_string_pretty(rows)?,
    )?;
    let mut md = String::from(
        "# Cost against network size (generated by `benches/scaling.rs`)\n\n\
         One affine relaxation of random `eta = 47` (seed 1, `l_b = 2.5e-3`) to `gamma = 0.05` \
         in square cells, default minimiser, `ftol = 1e-8`, confirmed minimum, one core.\n\n\
         | side | embedding | DOF | result | iterations | factorisations | entries of L | \
         s / factorisation | s | peak memory (MB) |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.1} | {:.0} |\n",
            r.side,
            r.dims,
            r.dof,
            r.stop_reason,
            r.iterations,
            r.factorizations,
            r.nnz_l,
            r.seconds_per_factorization,
            r.seconds,
            r.peak_rss_mb
        ));
    }
    md.push_str(
        "\nLog-log slopes against DOF (the cost of a relaxation grows like `N^slope`):\n\n",
    );
    md.push_str(
        "| embedding | entries of L | s / factorisation | s per relaxation |\n|---|---|---|---|\n",
    );
    for dims in ["planar", "3D"] {
        let pick = |f: &dyn Fn(&Row) -> f64| -> String {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.dims == dims)
                .map(|r| (r.dof as f64, f(r)))
                .collect();
            slope(&pts).map_or("-".into(), |s| format!("{s:.2}"))
        };
        md.push_str(&format!(
            "| {dims} | {} | {} | {} |\n",
            pick(&|r| r.nnz_l as f64),
            pick(&|r| r.seconds_per_factorization),
            pick(&|r| r.seconds)
        ));
    }
    std::fs::write(out.join("scaling.md"), md)?;
    plot(&out.join("scaling.svg"), rows)
}

/// A plotted quantity: label, value of a row, colour.
type Series<'a> = (&'a str, &'a dyn Fn(&Row) -> f64, RGBColor);

fn plot(path: &std::path::Path, rows: &[Row]) -> anyhow::Result<()> {
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let (dmin, dmax) = rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.dof as f64), b.max(r.dof as f64))
    });
    let series: [Series; 3] = [
        ("entries of L / 1e6", &|r| r.nnz_l as f64 / 1e6, BLUE),
        ("s / factorisation", &|r| r.seconds_per_factorization, RED),
        ("s per relaxation", &|r| r.seconds, BLACK),
    ];
    let vals: Vec<f64> = rows
        .iter()
        .flat_map(|r| series.iter().map(move |s| (s.1)(r)))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let (vmin, vmax) = vals
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (dmin / 1.5..dmax * 1.5).log_scale(),
            (vmin / 2.0..vmax * 2.0).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("degrees of freedom")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (name, f, color) in series {
        for (dims, dashed) in [("planar", true), ("3D", false)] {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.dims == dims)
                .map(|r| (r.dof as f64, f(r)))
                .collect();
            if pts.is_empty() {
                continue;
            }
            let style = ShapeStyle::from(color).stroke_width(2);
            if dashed {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, style))?;
            } else {
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
            }
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
