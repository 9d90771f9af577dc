//! Supplement figure: the bending-to-stretching ratio `E_b/E_s` against `gamma`, planar and
//! wrinkled, for random networks of several densities (the same sweeps as Fig. 2(c)).

use crate::headlines::{extra, Crossover, CrossoverDensity};
use crate::protocol::sweep::SweepRow;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, means, Chart, Corner, Series, Style};
use crate::scene::stats::mean_curve;
use crate::scene::task::{Ensemble, Task};
use crate::Error;
use serde_json::json;

pub struct Fig;

fn bend_over_stretch(rows: &[SweepRow]) -> Vec<(f64, f64)> {
    rows.iter()
        .map(|r| (r.gamma, r.e_bend / r.e_stretch))
        .collect()
}

impl Figure for Fig {
    const NAME: &'static str = "figS_crossover";
    type Config = Ensemble;
    type Headline = Crossover;

    fn tasks(cfg: &Ensemble) -> Result<Vec<Task>, Error> {
        cfg.tasks()
    }

    fn render(cfg: &Ensemble, data: &Data) -> Result<Crossover, Error> {
        let mut chart = Chart {
            title: format!("bending vs stretching, l_b/L = {}", cfg.sweep.lb),
            x_label: "γ".into(),
            y_label: "E_b / E_s".into(),
            y_log: true,
            legend: Corner::LowerRight,
            ..Chart::default()
        };
        let mut densities = Vec::new();
        for (di, &eta) in cfg.densities.iter().enumerate() {
            let (mut wr, mut pl, mut failed) = (Vec::new(), Vec::new(), Vec::new());
            for (seed, pair) in cfg.pairs(data.outputs, di) {
                match pair {
                    Ok([w, p]) => {
                        wr.push(bend_over_stretch(w));
                        pl.push(bend_over_stretch(p));
                    }
                    Err(e) => failed.push(format!("seed {seed}: {e}")),
                }
            }
            let (mw, mp) = (mean_curve(&wr), mean_curve(&pl));
            // One colour per density; wrinkled solid with points, planar dashed.
            chart.series.push(Series::new(
                format!("η = {eta}, wrinkled"),
                means(&mw),
                Style::LinePoints,
                di,
            ));
            chart.series.push(Series::new(
                format!("η = {eta}, planar"),
                means(&mp),
                Style::Dashed,
                di,
            ));
            // Strains where the wrinkled network is less bending-dominated than the planar one.
            let lower: Vec<f64> = mw
                .iter()
                .zip(&mp)
                .filter(|(w, p)| w.1 < p.1)
                .map(|(w, _)| w.0)
                .collect();
            densities.push(CrossoverDensity {
                eta,
                fraction_wrinkled_less_bending: Some(lower.len() as f64 / mw.len().max(1) as f64),
                extra: extra(json!({
                    "realisations": wr.len(),
                    "failed": failed,
                    "wrinkled": mw,
                    "planar": mp,
                    "strains_wrinkled_less_bending": lower,
                })),
            });
        }
        plot::save(&chart, data.canvas, plot::SIZE)?;
        Ok(Crossover {
            densities,
            extra: Default::default(),
        })
    }
}
