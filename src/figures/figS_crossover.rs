//! Supplement figure: the bending-to-stretching ratio `E_b/E_s` against `gamma`, planar and
//! wrinkled, for random networks of several densities (the same sweeps as Fig. 2(c)).

use crate::protocol::sweep::SweepRow;
use crate::scene::figure::Figure;
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{check_converged, mean_curve};
use crate::scene::task::{Ensemble, Output, Task};
use crate::Error;
use std::sync::Arc;

pub struct Fig;

fn bend_over_stretch(rows: &[SweepRow]) -> Vec<(f64, f64)> {
    rows.iter()
        .map(|r| (r.gamma, r.e_bend / r.e_stretch))
        .collect()
}

impl Figure for Fig {
    const NAME: &'static str = "figS_crossover";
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
            title: format!("bending vs stretching, l_b/L = {}", cfg.sweep.lb),
            x_label: "γ".into(),
            y_label: "E_b / E_s".into(),
            y_log: true,
            ..Chart::default()
        };
        let mut per_density = Vec::new();
        let mut k = 0;
        for (di, &eta) in cfg.densities.iter().enumerate() {
            let (mut wr, mut pl, mut failed) = (Vec::new(), Vec::new(), Vec::new());
            for _ in &cfg.seeds {
                if let (Ok(w), Ok(p)) = (outputs[k].rows(), outputs[k + 1].rows()) {
                    match check_converged(w).and(check_converged(p)) {
                        Ok(()) => {
                            wr.push(bend_over_stretch(w));
                            pl.push(bend_over_stretch(p));
                        }
                        Err(e) => failed.push(e),
                    }
                }
                k += 2;
            }
            let (mw, mp) = (mean_curve(&wr), mean_curve(&pl));
            chart.series.push(Series::new(
                format!("η = {eta} wrinkled"),
                mw.iter().map(|&(g, m, _)| (g, m)).collect(),
                Style::LinePoints,
                di,
            ));
            chart.series.push(Series::new(
                format!("η = {eta} planar"),
                mp.iter().map(|&(g, m, _)| (g, m)).collect(),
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
            per_density.push(serde_json::json!({
                "eta": eta,
                "realisations": wr.len(),
                "failed": failed,
                "wrinkled": mw,
                "planar": mp,
                "strains_wrinkled_less_bending": lower,
                "fraction_wrinkled_less_bending": lower.len() as f64 / mw.len().max(1) as f64,
            }));
        }
        plot::save(&chart, canvas, plot::SIZE)?;
        Ok(serde_json::json!({ "densities": per_density }))
    }
}
