//! Fig. 2(c): `E_wr/E_pl` against `gamma` for random networks of several densities, mean and
//! spread over realisations (wrinkled and planar up-sweeps of the same networks).

use crate::scene::continuum::Continuum;
use crate::scene::figure::Figure;
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{check_converged, energy_ratio, mean_curve, mean_std};
use crate::scene::task::{Ensemble, NetworkSpec, Output, Task};
use crate::Error;
use std::sync::Arc;

pub struct Fig;

impl Figure for Fig {
    const NAME: &'static str = "fig2c_energy_ratio";
    type Config = Ensemble;

    fn tasks(cfg: &Ensemble) -> Result<Vec<Task>, Error> {
        cfg.tasks()
    }

    fn render(
        cfg: &Ensemble,
        _tasks: &[Task],
        outputs: &[Arc<Output>],
        canvas: &plot::Canvas,
    ) -> Result<serde_json::Value, Error> {
        let mut chart = Chart {
            title: format!("energy gain by wrinkling, l_b/L = {}", cfg.sweep.lb),
            x_label: "γ".into(),
            y_label: "E_wr / E_pl".into(),
            ..Chart::default()
        };
        let mut per_density = Vec::new();
        let mut k = 0;
        for (di, &eta) in cfg.densities.iter().enumerate() {
            let mut curves = Vec::new();
            let mut failed = Vec::new();
            let mut g_ratio = Vec::new();
            for &seed in &cfg.seeds {
                let (w, p) = (&outputs[k], &outputs[k + 1]);
                k += 2;
                let rows = w
                    .rows()
                    .and_then(|w| Ok((w, p.rows()?)))
                    .map_err(|e| e.to_string());
                let rows = rows.and_then(|(w, p)| {
                    check_converged(w).map_err(|e| format!("wrinkled {e}"))?;
                    check_converged(p).map_err(|e| format!("planar {e}"))?;
                    Ok((w, p))
                });
                match rows {
                    Ok((w, p)) => {
                        curves.push(energy_ratio(w, p)?);
                        // Shear modulus at the smallest strain, E/(L_x L_y) = G gamma^2 / 2,
                        // against the affine formula with the realised density.
                        let spec = NetworkSpec::random(eta, cfg.lx, cfg.ly, seed);
                        let c = Continuum::of(&spec, cfg.sweep.lb)?;
                        if let Some(r) = p.first() {
                            let g = 2.0 * r.e_total / (c.lx * c.ly * r.gamma * r.gamma);
                            g_ratio.push(g / c.g);
                        }
                    }
                    Err(e) => failed.push(format!("seed {seed}: {e}")),
                }
            }
            let mean = mean_curve(&curves);
            let pts: Vec<(f64, f64)> = mean.iter().map(|&(g, m, _)| (g, m)).collect();
            let err = mean.iter().map(|&(_, m, s)| (m - s, m + s)).collect();
            chart
                .series
                .push(Series::new(format!("η = {eta}"), pts, Style::LinePoints, di).with_err(err));
            let best = mean
                .iter()
                .copied()
                .filter(|p| p.1.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1));
            per_density.push(serde_json::json!({
                "eta": eta,
                "realisations": curves.len(),
                "shear_modulus_ratio": mean_std(&g_ratio).0,
                "failed": failed,
                "max_gain": best.map(|b| 1.0 - b.1),
                "max_gain_spread": best.map(|b| b.2),
                "gamma_of_max_gain": best.map(|b| b.0),
                "ratio_at_last_strain": mean.last().map(|l| l.1),
                "gamma_last": mean.last().map(|l| l.0),
                "max_ratio": mean.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max),
                "curve": mean,
            }));
        }
        let gains: Vec<f64> = per_density
            .iter()
            .map(|d| d["max_gain"].as_f64().unwrap_or(f64::NAN))
            .collect();
        let denser_gain_more = gains.windows(2).all(|w| w[1] > w[0]);
        plot::save(&chart, canvas, plot::SIZE)?;
        Ok(serde_json::json!({
            "densities": per_density,
            "denser_gain_more": denser_gain_more,
        }))
    }
}
