//! Fig. 1: a wrinkled random network seen from above at two strains, the out-of-plane
//! displacement `z/lambda` colour-coded, with a colour bar.

use crate::analysis::wrinkle_fit::{fit_free_angle, rms};
use crate::headlines::{self, extra, Snapshots};
use crate::model::{Dims, Material, Model};
use crate::protocol::sweep::in_plane;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, colormap, plot_err, Drawing};
use crate::scene::task::{NetworkSpec, Start, SweepConfig, Task};
use crate::{theory, Error};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    eta: f64,
    seed: u64,
    lx: f64,
    ly: f64,
    /// The two strains drawn; the sweep runs up to the first, then on to the second.
    snapshots: [f64; 2],
    sweep: SweepConfig,
}

pub struct Fig;

fn paths(cfg: &Config) -> Result<(Vec<f64>, Vec<f64>), Error> {
    let all = cfg.sweep.gammas.values()?;
    let [a, b] = cfg.snapshots;
    // Strains of the range are `from + k step`, rounded: match the snapshots to within a
    // millionth of a step.
    let tol = 1e-6 * cfg.sweep.gammas.step;
    let first: Vec<f64> = all.iter().copied().filter(|&g| g <= a + tol).collect();
    let second: Vec<f64> = all
        .iter()
        .copied()
        .filter(|&g| g > a + tol && g <= b + tol)
        .collect();
    let near = |v: &[f64], t: f64| v.last().is_some_and(|&g| (g - t).abs() <= tol);
    if !near(&first, a) || !near(&second, b) {
        return Err(Error::invalid(
            "snapshots",
            format!("{a}, {b}"),
            "must be increasing strains of the sweep's range",
        ));
    }
    Ok((first, second))
}

/// One panel: bonds of the network in the sheared cell, coloured by `z/lambda`.
struct Snapshot {
    title: String,
    segments: Vec<([f64; 2], [f64; 2], f64)>,
    lx: f64,
    ly: f64,
    zmax: f64,
}

impl Drawing for Snapshot {
    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), Error> {
        let (main, bar) = area.split_horizontally(area.dim_in_pixel().0 - 90);
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(0.0..self.lx, 0.0..self.ly)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x / L")
            .y_desc("y / L")
            .draw()
            .map_err(plot_err)?;
        let zmax = self.zmax.max(1e-300);
        chart
            .draw_series(self.segments.iter().map(|(a, b, z)| {
                let c = colormap(0.5 + 0.5 * z / zmax);
                PathElement::new(vec![(a[0], a[1]), (b[0], b[1])], c.stroke_width(1))
            }))
            .map_err(plot_err)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(46)
            .margin_right(8)
            .y_label_area_size(50)
            .caption("z/λ", ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, -zmax..zmax)
            .map_err(plot_err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&|v| format!("{v:.2}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        let steps = 64;
        cb.draw_series((0..steps).map(|k| {
            let z0 = -zmax + 2.0 * zmax * k as f64 / steps as f64;
            let z1 = z0 + 2.0 * zmax / steps as f64;
            Rectangle::new(
                [(0.0, z0), (1.0, z1)],
                colormap(0.5 + 0.5 * (z0 + z1) / (2.0 * zmax)).filled(),
            )
        }))
        .map_err(plot_err)?;
        Ok(())
    }
}

impl Figure for Fig {
    const NAME: &'static str = "fig1_snapshots";
    type Config = Config;
    type Headline = Snapshots;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, cfg.seed);
        let (first, second) = paths(cfg)?;
        let a = cfg
            .sweep
            .task(&net, Dims::Spatial, first, Start::Reference)?;
        let b = cfg.sweep.continued(&net, second, &a)?;
        Ok(vec![Task::Sweep(a), Task::Sweep(b)])
    }

    fn render(cfg: &Config, data: &Data) -> Result<Snapshots, Error> {
        let spec = data.tasks[0].network();
        let net = spec.build()?;
        let cet = Continuum::of(spec, cfg.sweep.lb)?;
        let mut panels = Vec::new();
        let mut heads = Vec::new();
        for out in data.outputs {
            let end = out.end()?;
            let row = out
                .rows()?
                .last()
                .cloned()
                .ok_or_else(|| Error::Other("empty sweep".into()))?;
            let mut model = Model::new(&net, Material::from_lb(cfg.sweep.lb), Dims::Spatial);
            model.gamma = end.gamma;
            let x = Model::convert(&end.x, end.dims, Dims::Spatial);
            let pos = model.positions(&net, &x);
            let lam = row.wavelength;
            let mut segments = Vec::new();
            let mut zmax = 0.0f64;
            for b in &net.bonds {
                let (p, q) = (pos[b.i], pos[b.j]);
                // Unsheared frame, folded into [0, L_x): a bond crossing the seam is drawn
                // whole from its first end (minimum image).
                let u = |r: [f64; 3]| r[0] - end.gamma * r[1];
                let px = u(p).rem_euclid(cfg.lx);
                let d = u(q) - u(p);
                let qx = px + d - (d / cfg.lx).round() * cfg.lx;
                let z = 0.5 * (p[2] + q[2]) / lam;
                zmax = zmax.max(z.abs());
                segments.push(([px, p[1]], [qx, q[1]], z));
            }
            panels.push(Snapshot {
                title: format!(
                    "γ = {:.3} (n = {}, drawn in the unsheared frame)",
                    row.gamma, row.mode_n
                ),
                segments,
                lx: cfg.lx,
                ly: cfg.ly,
                zmax,
            });
            // What eq. (2) expects in this cell: its wavelength and the closest allowed mode.
            let lambda_eq2 = theory::wavelength_eq2(cet.ly, cet.b, cet.y, row.gamma)?;
            // The dominant wave with its direction free, on the positions the sweep's fit uses.
            let zs = model.z(&x);
            let dominant = fit_free_angle(
                &in_plane(&net, &model, &x),
                &zs,
                net.lx,
                net.ly,
                cfg.sweep.n_max,
            )?;
            heads.push(headlines::Snapshot {
                gamma: row.gamma,
                mode_n: row.mode_n,
                mode_eq2: theory::closest_mode(cet.lx, lambda_eq2)?,
                wavelength: row.wavelength,
                wavelength_eq2: lambda_eq2,
                amplitude: row.amplitude,
                r2_minus: row.r2,
                r2_plus: row.r2_plus,
                max_z_over_lambda: zmax,
                dominant,
                rms_z: rms(&zs),
            });
        }
        let grows = heads
            .windows(2)
            .all(|w| w[1].dominant.amplitude > w[0].dominant.amplitude);
        plot::save(&plot::Row(&panels), data.canvas, (1500, 700))?;
        Ok(Snapshots {
            snapshots: heads,
            extra: extra(json!({ "eta_realised": net.stats().eta, "amplitude_grows": grows })),
        })
    }
}
