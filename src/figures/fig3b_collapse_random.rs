//! Fig. 3(b): the amplitude collapse of Fig. 3(a) for random networks preconditioned at
//! several strains `gamma_0` (the wrinkled field of a matched regular network transferred).

use crate::analysis::collapse::collapse;
use crate::headlines::{extra, CollapseRandom};
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::task::{NetworkSpec, Precondition, SweepConfig, Task};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    eta: f64,
    seed: u64,
    lx: f64,
    ly: f64,
    sweep: SweepConfig,
    precondition: Precondition,
}

pub struct Fig;

impl Figure for Fig {
    const NAME: &'static str = "fig3b_collapse_random";
    type Config = Config;
    type Headline = CollapseRandom;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, cfg.seed);
        cfg.precondition.tasks(&net, &cfg.sweep)
    }

    fn render(cfg: &Config, data: &Data) -> Result<CollapseRandom, Error> {
        let c = Continuum::of(data.tasks[0].network(), cfg.sweep.lb)?;
        let mut chart = Chart {
            title: format!("amplitude collapse, preconditioned random η = {}", cfg.eta),
            x_label: "(γ/ξ)^1/2".into(),
            y_label: "A~ / λ".into(),
            ..Chart::default()
        };
        let mut curves: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut json = Vec::new();
        for (k, (&g0, out)) in cfg.precondition.gamma0.iter().zip(data.outputs).enumerate() {
            let rows = match out.rows() {
                Ok(r) => r,
                Err(e) => {
                    json.push(json!({"gamma0": g0, "failed": e.to_string()}));
                    curves.push(Vec::new());
                    continue;
                }
            };
            let g: Vec<f64> = rows.iter().map(|r| r.gamma).collect();
            let a: Vec<f64> = rows.iter().map(|r| r.amplitude).collect();
            let l: Vec<f64> = rows.iter().map(|r| r.wavelength).collect();
            let pts = collapse(&g, &a, &l, cfg.sweep.lb, c.l_c, c.ly)?;
            let xy: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.sqrt_gamma_t, p.amp_t_over_lambda))
                .collect();
            chart.series.push(Series::new(
                format!("γ_0 = {g0}"),
                xy.clone(),
                Style::LinePoints,
                k,
            ));
            json.push(json!({
                "gamma0": g0,
                "points": xy,
                "modes": rows.iter().map(|r| r.mode_n).collect::<Vec<_>>(),
                "gammas": g,
            }));
            curves.push(
                rows.iter()
                    .map(|r| (r.gamma, r.amplitude / r.wavelength))
                    .collect(),
            );
        }
        // Spread between curves at the strains they share: max/min of A/lambda minus one.
        let mut spread = 0.0f64;
        if let Some(first) = curves.iter().find(|c| !c.is_empty()) {
            for &(g, _) in first {
                let v: Vec<f64> = curves
                    .iter()
                    .filter_map(|c| c.iter().find(|p| p.0 == g).map(|p| p.1))
                    .collect();
                if v.len() >= 2 {
                    let (lo, hi) = v
                        .iter()
                        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
                    if lo > 0.0 {
                        spread = spread.max(hi / lo - 1.0);
                    }
                }
            }
        }
        plot::save(&chart, data.canvas, plot::SIZE)?;
        Ok(CollapseRandom {
            max_relative_spread_between_gamma0: spread,
            extra: extra(json!({
                "eta": cfg.eta,
                "eta_realised": c.eta,
                "l_c": c.l_c,
                "curves": json,
            })),
        })
    }
}
