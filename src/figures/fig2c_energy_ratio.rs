//! Fig. 2(c): `E_wr/E_pl` against `gamma` for random networks of several densities, mean and
//! spread over realisations (wrinkled and planar up-sweeps of the same networks); and the
//! planar shear modulus of the same networks in the linear regime, against the affine formula.

use crate::headlines::{extra, finite, Density, EnergyRatio, LinearModulus};
use crate::model::{Dims, Material, Model};
use crate::scene::config::Range;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{converged, energy_ratio, mean_curve, mean_std};
use crate::scene::task::{Ensemble, NetworkSpec, Start, SweepConfig, Task};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

/// The ensemble of Figs. 2(c) and S, and the strains of the small-strain planar sweeps.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    densities: Vec<f64>,
    seeds: Vec<u64>,
    lx: f64,
    ly: f64,
    sweep: SweepConfig,
    /// Strains of a planar sweep from the reference state per density and seed, where `G` is
    /// measured (linear regime).
    linear: Range,
}

impl Config {
    fn ensemble(&self) -> Ensemble {
        Ensemble {
            densities: self.densities.clone(),
            seeds: self.seeds.clone(),
            lx: self.lx,
            ly: self.ly,
            sweep: self.sweep.clone(),
        }
    }

    /// Per density, per seed: the planar sweep over the `linear` strains.
    fn linear_tasks(&self) -> Result<Vec<Task>, Error> {
        let path = self.linear.values()?;
        let mut v = Vec::new();
        for &eta in &self.densities {
            for &seed in &self.seeds {
                let net = NetworkSpec::random(eta, self.lx, self.ly, seed);
                let t = self
                    .sweep
                    .task(&net, Dims::Planar, path.clone(), Start::Reference)?;
                v.push(Task::Sweep(t));
            }
        }
        Ok(v)
    }
}

pub struct Fig;

impl Figure for Fig {
    const NAME: &'static str = "fig2c_energy_ratio";
    type Config = Config;
    type Headline = EnergyRatio;

    /// The ensemble's sweeps, then the small-strain planar sweeps.
    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let mut v = cfg.ensemble().tasks()?;
        v.extend(cfg.linear_tasks()?);
        Ok(v)
    }

    fn render(config: &Config, data: &Data) -> Result<EnergyRatio, Error> {
        let cfg = &config.ensemble();
        let linear_outputs = &data.outputs[2 * cfg.densities.len() * cfg.seeds.len()..];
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
            let mut linear = Vec::new();
            for (&seed, out) in cfg
                .seeds
                .iter()
                .zip(&linear_outputs[di * cfg.seeds.len()..])
            {
                match converged(out, "linear planar") {
                    Ok(rows) => {
                        let spec = NetworkSpec::random(eta, cfg.lx, cfg.ly, seed);
                        let c = Continuum::of(&spec, cfg.sweep.lb)?;
                        let g = |e: f64, gamma: f64| 2.0 * e / (c.lx * c.ly * gamma * gamma);
                        if let (Some(a), Some(b)) = (rows.first(), rows.last()) {
                            // The same network sheared affinely to the first strain, unrelaxed.
                            let net = spec.build()?;
                            let mut model =
                                Model::new(&net, Material::from_lb(cfg.sweep.lb), Dims::Planar);
                            model.gamma = a.gamma;
                            let affine = model.energies(&vec![0.0; model.dim()]).total();
                            let ga = g(a.e_total, a.gamma);
                            linear.push((
                                ga / c.g,
                                g(b.e_total, b.gamma) / ga - 1.0,
                                a.gamma,
                                b.gamma,
                                g(affine, a.gamma) / c.g,
                            ));
                        }
                    }
                    Err(e) => failed.push(format!("seed {seed}: {e}")),
                }
            }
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
            let linear_modulus = linear.first().map(|&(_, _, lo, hi, _)| {
                let ratios: Vec<f64> = linear.iter().map(|l| l.0).collect();
                let drifts: Vec<f64> = linear.iter().map(|l| l.1).collect();
                let unrelaxed: Vec<f64> = linear.iter().map(|l| l.4).collect();
                let (ratio, spread) = mean_std(&ratios);
                LinearModulus {
                    gamma: (lo, hi),
                    realisations: ratios.len(),
                    ratio,
                    se: (ratios.len() >= 2).then(|| spread / (ratios.len() as f64).sqrt()),
                    drift: mean_std(&drifts).0,
                    unrelaxed_ratio: mean_std(&unrelaxed).0,
                }
            });
            densities.push(Density {
                eta,
                realisations: curves.len(),
                seeds: cfg.seeds.len(),
                shear_modulus_ratio: finite(mean_std(&g_ratio).0),
                linear_modulus,
                max_gain: best.map(|b| 1.0 - b.1),
                max_gain_spread: best.and_then(|b| finite(b.2)),
                gamma_of_max_gain: best.map(|b| b.0),
                ratio_at_last_strain: mean.last().and_then(|l| finite(l.1)),
                gamma_last: mean.last().map(|l| l.0),
                failed,
                extra: extra(json!({ "max_ratio": max_ratio })),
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
