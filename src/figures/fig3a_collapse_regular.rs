//! Fig. 3(a): rescaled wrinkle amplitude `A~/lambda` against `sqrt(gamma~)` for regular
//! networks of several densities and bending lengths (MODEL.md, "Amplitude collapse"), with
//! eq. (3); also the selected wavelength against eq. (2).

use crate::analysis::collapse::{collapse, collapse_maximum, peaks};
use crate::headlines::{extra, finite, CollapseRegular, CurvePeaks};
use crate::model::Dims;
use crate::scene::config::Range;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::mean_std;
use crate::scene::task::{NetworkSpec, Start, SweepConfig, Task};
use crate::theory;
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    eta_primes: Vec<u32>,
    lbs: Vec<f64>,
    lx: f64,
    ly: f64,
    /// Strains as `sqrt(gamma / xi_1)` (`xi_1` with `lambda_1 = L_x/sqrt 2`), so every curve
    /// covers the same range of the collapse variable.
    sqrt_gamma_t: Range,
    perturb: String,
    /// A state counts as wrinkled when `A > wrinkled_factor * eps`.
    wrinkled_factor: f64,
    n_max: u32,
    solver: crate::scene::config::SolverConfig,
}

pub struct Fig;

fn sweep_cfg(cfg: &Config, lb: f64) -> SweepConfig {
    SweepConfig {
        lb,
        gammas: cfg.sqrt_gamma_t,
        perturb: cfg.perturb.clone(),
        n_max: cfg.n_max,
        solver: cfg.solver.clone(),
    }
}

impl Figure for Fig {
    const NAME: &'static str = "fig3a_collapse_regular";
    type Config = Config;
    type Headline = CollapseRegular;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let mut v = Vec::new();
        for &e in &cfg.eta_primes {
            for &lb in &cfg.lbs {
                let net = NetworkSpec::triangular(e, cfg.lx, cfg.ly);
                let c = Continuum::of(&net, lb)?;
                let xi1 = theory::xi(lb, c.l_c, theory::allowed_wavelength(c.lx, 1)?, c.ly)?;
                let path = cfg
                    .sqrt_gamma_t
                    .values()?
                    .iter()
                    .map(|s| xi1 * s * s)
                    .collect();
                let t = sweep_cfg(cfg, lb).task(&net, Dims::Spatial, path, Start::Reference)?;
                v.push(Task::Sweep(t));
            }
        }
        Ok(v)
    }

    fn render(cfg: &Config, data: &Data) -> Result<CollapseRegular, Error> {
        let eps = crate::protocol::perturb::Perturbation::parse(&cfg.perturb)?.eps();
        let mut chart = Chart {
            title: "amplitude collapse, regular networks".into(),
            x_label: "(γ/ξ)^1/2".into(),
            y_label: "A~ / λ".into(),
            ..Chart::default()
        };
        let mut curves = Vec::new();
        let mut failed = Vec::new();
        let mut curve_peaks = Vec::new();
        let mut maxima = Vec::new();
        let (mut xi_min, mut xi_max) = (f64::INFINITY, 0.0f64);
        let (mut modes_ok, mut modes_total) = (0usize, 0usize);
        let mut x_end = 0.0f64;
        let mut labelled = vec![false; cfg.eta_primes.len()];
        for (i, (task, out)) in data.tasks.iter().zip(data.outputs).enumerate() {
            let Task::Sweep(t) = task else { continue };
            let rows = match out.rows() {
                Ok(r) => r,
                Err(e) => {
                    failed.push(format!("{}, l_b {}: {e}", t.network.label(), t.lb));
                    continue;
                }
            };
            let c = Continuum::of(&t.network, t.lb)?;
            let w: Vec<_> = rows
                .iter()
                .filter(|r| r.amplitude > cfg.wrinkled_factor * eps && r.gamma > 0.0)
                .collect();
            if w.is_empty() {
                continue;
            }
            for r in &w {
                let lam = theory::wavelength_eq2(c.ly, c.b, c.y, r.gamma)?;
                let n_eq2 = theory::closest_mode(c.lx, lam)?;
                modes_total += 1;
                if r.mode_n.abs_diff(n_eq2) <= 1 {
                    modes_ok += 1;
                }
            }
            let g: Vec<f64> = w.iter().map(|r| r.gamma).collect();
            let a: Vec<f64> = w.iter().map(|r| r.amplitude).collect();
            let l: Vec<f64> = w.iter().map(|r| r.wavelength).collect();
            let pts = collapse(&g, &a, &l, t.lb, c.l_c, c.ly)?;
            for p in &pts {
                xi_min = xi_min.min(p.xi);
                xi_max = xi_max.max(p.xi);
                x_end = x_end.max(p.sqrt_gamma_t);
            }
            let modes: Vec<u32> = w.iter().map(|r| r.mode_n).collect();
            let p = peaks(&pts, &modes)?;
            curve_peaks.push(CurvePeaks {
                eta_prime: t.network.eta,
                lb: t.lb,
                n_at_largest: modes[p.largest],
                xi_at_largest: pts[p.largest].xi,
                overall: p.overall,
                overall_spans_modes: p.overall_spans_modes,
                branch: p.branch,
                n1: p.n1,
            });
            let m = collapse_maximum(&pts).ok();
            if let Some(m) = &m {
                if m.interior {
                    maxima.push(m.x);
                }
            }
            // Tasks run eta'-major over l_b: one colour and one legend entry per eta'.
            let nl = cfg.lbs.len();
            let label = if !std::mem::replace(&mut labelled[i / nl], true) {
                format!(
                    "η'={}, l_b = {:.1e} .. {:.1e}",
                    t.network.eta,
                    cfg.lbs[0],
                    cfg.lbs[nl - 1]
                )
            } else {
                String::new()
            };
            chart.series.push(Series::new(
                label,
                pts.iter()
                    .map(|p| (p.sqrt_gamma_t, p.amp_t_over_lambda))
                    .collect(),
                Style::LinePoints,
                i / nl,
            ));
            curves.push(json!({
                "eta_prime": t.network.eta,
                "lb": t.lb,
                "points": pts.iter().map(|p| (p.sqrt_gamma_t, p.amp_t_over_lambda)).collect::<Vec<_>>(),
                "maximum": m.map(|m| json!({"sqrt_gamma_t": m.x, "amp_t_over_lambda": m.y, "interior": m.interior})),
                "modes": w.iter().map(|r| r.mode_n).collect::<Vec<_>>(),
            }));
        }
        // Eq. (3) in rescaled form: A~/lambda = sqrt(2 (1 - nu)) / (2 pi) * sqrt(gamma~).
        let slope = (2.0f64 * (1.0 - 1.0 / 3.0)).sqrt() / (2.0 * std::f64::consts::PI);
        chart.series.push(Series::new(
            "continuum eq. (3)",
            vec![(0.0, 0.0), (x_end, slope * x_end)],
            Style::Dashed,
            6,
        ));
        plot::save(&chart, data.canvas, plot::SIZE)?;
        let (m, s) = mean_std(&maxima);
        Ok(CollapseRegular {
            curves_with_interior_maximum: maxima.len(),
            sqrt_gamma_t_max_mean: finite(m),
            sqrt_gamma_t_max_spread: finite(s),
            xi_range: (finite(xi_min), finite(xi_max)),
            modes_within_one_of_eq2: modes_ok,
            modes_total,
            peaks: curve_peaks,
            failed,
            extra: extra(json!({ "curves": curves, "eq3_slope": slope })),
        })
    }
}
