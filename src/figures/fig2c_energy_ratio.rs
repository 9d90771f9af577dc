//! Fig. 2(c): `E_wr/E_pl` against `gamma` for random networks of several densities, mean and
//! spread over realisations (wrinkled and planar up-sweeps of the same networks).

use crate::headlines::{extra, finite, Density, EnergyRatio};
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{energy_ratio, mean_curve, mean_std};
use crate::scene::task::{Ensemble, NetworkSpec, Task};
use crate::Error;
use serde_json::json;

pub struct Fig;

impl Figure for Fig {
    const NAME: &'static str = "fig2c_energy_ratio";
    type Config = Ensemble;
    type Headline = EnergyRatio;

    fn tasks(cfg: &Ensemble) -> Result<Vec<Task>, Error> {
        cfg.tasks()
    }

    fn render(cfg: &Ensemble, data: &Data) -> Result<EnergyRatio, Error> {
        let mut chart = Chart {
            title: format!("energy gain by wrinkling, l_b/L = {}", cfg.sweep.lb),
            x_label: "γ".into(),
            y_label: "E_wr / E_pl".into(),
            ..Chart::default()
        };
        let mut densities = Vec::new();
        for (di, &eta) in cfg.densities.iter().enumerate() {
            let mut curves = Vec::new();
            let mut failed = Vec::new();
            let mut g_ratio = Vec::new();
            for (seed, pair) in cfg.pairs(data.outputs, di) {
                let [w, p] = match pair {
                    Ok(pair) => pair,
                    Err(e) => {
                        failed.push(format!("seed {seed}: {e}"));
                        continue;
                    }
                };
                curves.push(energy_ratio(w, p)?);
                // Shear modulus at the smallest strain, E/(L_x L_y) = G gamma^2 / 2, against
                // the affine formula with the realised density.
                let c = Continuum::of(
                    &NetworkSpec::random(eta, cfg.lx, cfg.ly, seed),
                    cfg.sweep.lb,
                )?;
                if let Some(r) = p.first() {
                    let g = 2.0 * r.e_total / (c.lx * c.ly * r.gamma * r.gamma);
                    g_ratio.push(g / c.g);
                }
            }
            let mean = mean_curve(&curves);
            chart.series.push(Series::mean(
                format!("η = {eta}"),
                &mean,
                Style::LinePoints,
                di,
            ));
            let best = mean
                .iter()
                .copied()
                .filter(|p| p.1.is_finite())
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let max_ratio = mean.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            densities.push(Density {
                eta,
                realisations: curves.len(),
                shear_modulus_ratio: finite(mean_std(&g_ratio).0),
                max_gain: best.map(|b| 1.0 - b.1),
                max_gain_spread: best.and_then(|b| finite(b.2)),
                gamma_of_max_gain: best.map(|b| b.0),
                ratio_at_last_strain: mean.last().and_then(|l| finite(l.1)),
                gamma_last: mean.last().map(|l| l.0),
                extra: extra(json!({ "failed": failed, "max_ratio": max_ratio })),
                curve: mean,
            });
        }
        let gains: Vec<f64> = densities
            .iter()
            .map(|d| d.max_gain.unwrap_or(f64::NAN))
            .collect();
        plot::save(&chart, data.canvas, plot::SIZE)?;
        Ok(EnergyRatio {
            densities,
            extra: extra(json!({ "denser_gain_more": gains.windows(2).all(|w| w[1] > w[0]) })),
        })
    }
}
