//! Fig. 2(a): the critical shear `gamma_c` against `l_b/L` for random and regular networks,
//! the paper's extrapolation (`A^2 -> 0` of a sine-perturbed sweep) and the exact threshold of
//! the discrete network (lowest eigenvalue of `H_zz`), with power-law fits and eq. (1).

use crate::analysis::fits::{extrapolate_gamma_c, power_law_fit, OnsetWindow};
use crate::headlines::{self, extra, finite, CriticalShear};
use crate::model::Dims;
use crate::network::NetworkKind;
use crate::scene::config::{sweep_spec, SolverConfig};
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::mean_std;
use crate::scene::task::{HessianTask, NetworkSpec, Start, SweepTask, Task};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Family {
    kind: NetworkKind,
    eta: f64,
    lx: f64,
    ly: f64,
    /// Realisations (random networks); triangular networks take `[0]`.
    seeds: Vec<u64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    lb: Vec<f64>,
    families: Vec<Family>,
    /// Amplitude of the sine perturbation (`n = 1`), applied before every minimisation.
    sine_eps: f64,
    /// The extrapolation sweep visits `path_points` strains from `path_from` to `path_to`
    /// times the continuum plate threshold of the realised network.
    path_from: f64,
    path_to: f64,
    path_points: usize,
    /// Onset window: the first `onset_points` strains with `A > onset_factor * sine_eps`.
    onset_points: usize,
    onset_factor: f64,
    /// Also compute the exact (Hessian) threshold of every realisation.
    hessian: bool,
    solver: SolverConfig,
}

pub struct Fig;

impl Fig {
    fn realisations(cfg: &Config) -> Vec<(usize, NetworkSpec, f64)> {
        let mut v = Vec::new();
        for (fi, f) in cfg.families.iter().enumerate() {
            for &lb in &cfg.lb {
                for &seed in &f.seeds {
                    let spec = match f.kind {
                        NetworkKind::Random => NetworkSpec::random(f.eta, f.lx, f.ly, seed),
                        NetworkKind::Triangular => {
                            NetworkSpec::triangular(f.eta as u32, f.lx, f.ly)
                        }
                    };
                    v.push((fi, spec, lb));
                }
            }
        }
        v
    }
}

impl Figure for Fig {
    const NAME: &'static str = "fig2a_critical_shear";
    type Config = Config;
    type Headline = CriticalShear;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let ordered = cfg.path_to.partial_cmp(&cfg.path_from) == Some(std::cmp::Ordering::Greater);
        if cfg.path_points < cfg.onset_points + 2 || !ordered {
            return Err(Error::invalid(
                "path_points",
                cfg.path_points,
                "needs path_to > path_from and room for the onset window",
            ));
        }
        for &lb in &cfg.lb {
            crate::error::check_positive("lb", lb)?;
        }
        let mut tasks = Vec::new();
        for (_, spec, lb) in Self::realisations(cfg) {
            let guess = Continuum::of(&spec, lb)?.gamma_c_plate;
            let path: Vec<f64> = (0..cfg.path_points)
                .map(|k| {
                    let t = k as f64 / (cfg.path_points - 1) as f64;
                    guess * (cfg.path_from + t * (cfg.path_to - cfg.path_from))
                })
                .collect();
            let perturb = format!("sine:{}", cfg.sine_eps);
            tasks.push(Task::Sweep(SweepTask {
                network: spec.clone(),
                lb,
                sweep: sweep_spec(Dims::Spatial, path, &perturb, 0, &cfg.solver, 4)?,
                start: Start::Reference,
            }));
            if cfg.hessian {
                tasks.push(Task::Hessian(HessianTask::around_plate(
                    spec,
                    lb,
                    &cfg.solver,
                )?));
            }
        }
        Ok(tasks)
    }

    fn render(cfg: &Config, data: &Data) -> Result<CriticalShear, Error> {
        let outputs = data.outputs;
        let window = OnsetWindow::relative_to_perturbation(
            cfg.sine_eps,
            cfg.onset_factor,
            cfg.onset_points,
        )?;
        let mut chart = Chart {
            title: "critical shear".into(),
            x_label: "l_b / L".into(),
            y_label: "γ_c".into(),
            x_log: true,
            y_log: true,
            ..Chart::default()
        };
        let per = if cfg.hessian { 2 } else { 1 };
        let reals = Self::realisations(cfg);
        let mut families = Vec::new();
        let mut cet_drawn: Vec<(u64, u64)> = Vec::new();
        for (fi, f) in cfg.families.iter().enumerate() {
            let mut ext_pts = Vec::new();
            let mut ext_err = Vec::new();
            let mut hes_pts = Vec::new();
            let mut failures = Vec::new();
            let mut ratio_eq1 = Vec::new();
            let mut ratio_plate = Vec::new();
            let mut ratio_ext_hess = Vec::new();
            let mut cet = Vec::new();
            for &lb in &cfg.lb {
                let mut ext = Vec::new();
                let mut hes = Vec::new();
                for (ri, (rf, spec, rlb)) in reals.iter().enumerate() {
                    if *rf != fi || *rlb != lb {
                        continue;
                    }
                    let c = Continuum::of(spec, lb)?;
                    let fit = outputs[per * ri].rows().and_then(|rows| {
                        let g: Vec<f64> = rows.iter().map(|r| r.gamma).collect();
                        let a: Vec<f64> = rows.iter().map(|r| r.amplitude).collect();
                        extrapolate_gamma_c(&g, &a, window)
                    });
                    match &fit {
                        Ok(fit) => {
                            ext.push(fit.gamma_c);
                            ratio_eq1.push(fit.gamma_c / c.gamma_c_eq1);
                        }
                        Err(e) => failures.push(format!("{} l_b={lb}: {e}", spec.label())),
                    }
                    if cfg.hessian {
                        match outputs[per * ri + 1].threshold() {
                            Ok(h) => {
                                hes.push(h.gamma_c);
                                ratio_plate.push(h.gamma_c / c.gamma_c_plate);
                                if let Ok(fit) = &fit {
                                    ratio_ext_hess.push(fit.gamma_c / h.gamma_c);
                                }
                            }
                            Err(e) => {
                                failures.push(format!("{} l_b={lb} Hessian: {e}", spec.label()))
                            }
                        }
                    }
                    if cet.last().map(|p: &(f64, f64)| p.0) != Some(lb) {
                        cet.push((lb, c.gamma_c_eq1));
                    }
                }
                if !ext.is_empty() {
                    let (m, s) = mean_std(&ext);
                    ext_pts.push((lb, m));
                    ext_err.push((m - s, m + s));
                }
                if !hes.is_empty() {
                    hes_pts.push((lb, mean_std(&hes).0));
                }
            }
            let fit = fit_of(&ext_pts);
            let fit_h = fit_of(&hes_pts);
            let name = match f.kind {
                NetworkKind::Random => format!("random η={}", f.eta),
                NetworkKind::Triangular => format!("regular η'={}", f.eta),
            };
            let alpha = fit.as_ref().map(|p| p.exponent);
            // The extrapolated thresholds and their power-law fit: one legend entry.
            let mut ext = Series::new(
                match alpha {
                    Some(a) => format!("{name}: A² → 0, fit α = {a:.3}"),
                    None => format!("{name}: A² → 0"),
                },
                ext_pts.clone(),
                Style::Points,
                fi,
            )
            .with_err(ext_err);
            if let Some(p) = &fit {
                ext = ext.with_fit(
                    cfg.lb
                        .iter()
                        .map(|&l| (l, p.prefactor * l.powf(p.exponent)))
                        .collect(),
                );
            }
            chart.series.push(ext);
            if !hes_pts.is_empty() {
                chart.series.push(Series::new(
                    format!("{name}: exact (Hessian)"),
                    hes_pts.clone(),
                    Style::Hollow,
                    fi,
                ));
            }
            let key = (f.ly.to_bits(), f.lx.to_bits());
            // One continuum line per cell, each cell's in its own dash pattern.
            if !cet_drawn.contains(&key) {
                let style = [Style::Dashed, Style::Dotted][cet_drawn.len() % 2];
                cet_drawn.push(key);
                chart.series.push(Series::new(
                    format!("continuum eq. (1), L_y = {}", f.ly),
                    cet,
                    style,
                    6,
                ));
            }
            let pair = |v: &[f64]| {
                let (m, s) = mean_std(v);
                (finite(m), finite(s))
            };
            families.push(headlines::Family {
                kind: f.kind,
                eta: f.eta,
                realisations: f.seeds.len(),
                alpha,
                alpha_se: fit.as_ref().map(|p| p.se_exponent),
                ratio_to_eq1: pair(&ratio_eq1),
                ratio_hessian_to_plate: pair(&ratio_plate),
                extra: extra(json!({
                    "lx": f.lx,
                    "ly": f.ly,
                    "points": ext_pts,
                    "hessian_points": hes_pts,
                    "alpha_hessian": fit_h.as_ref().map(|p| p.exponent),
                    "alpha_hessian_se": fit_h.as_ref().map(|p| p.se_exponent),
                    "ratio_extrapolated_to_hessian": mean_std(&ratio_ext_hess),
                    "failed_extrapolations": failures,
                })),
            });
        }
        plot::save(&chart, data.canvas, plot::SIZE)?;
        Ok(CriticalShear {
            families,
            extra: Default::default(),
        })
    }
}

fn fit_of(pts: &[(f64, f64)]) -> Option<crate::analysis::fits::PowerLawFit> {
    if pts.len() < 2 {
        return None;
    }
    let (x, y): (Vec<f64>, Vec<f64>) = pts.iter().copied().unzip();
    power_law_fit(&x, &y).ok()
}
