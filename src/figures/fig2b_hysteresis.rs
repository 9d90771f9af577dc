//! Fig. 2(b): `E_wr/E_pl` of random networks swept up with a random perturbation and back
//! down from the wrinkled end state (hysteresis), and of the same networks preconditioned with
//! the wrinkled field of a regular network of matched moduli at `gamma_0`; and the onset
//! `gamma_c,r` of wrinkling under random kicks of several sizes, on a fine strain grid.

use crate::headlines::{
    extra, paired_difference, Hysteresis, Onset as OnsetBrackets, Paired, Preconditioned,
};
use crate::model::Dims;
use crate::protocol::perturb::Perturbation;
use crate::protocol::threshold::WrinkleCriterion;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{converged, energy_ratio, mean_curve, mean_std};
use crate::scene::task::{NetworkSpec, Output, Precondition, Start, SweepConfig, Task};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::sync::Arc;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    eta: f64,
    seeds: Vec<u64>,
    lx: f64,
    ly: f64,
    sweep: SweepConfig,
    precondition: Precondition,
    onset: Onset,
}

/// Up-sweeps from the flat state on a strain grid fine enough to bracket `gamma_c,r`, one per
/// random kick `perturb` (in increasing size) and seed of `seeds`, with their own `solver`;
/// otherwise as `sweep`.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Onset {
    seeds: Vec<u64>,
    gammas: crate::scene::config::Range,
    perturb: Vec<String>,
    solver: crate::scene::config::SolverConfig,
}

pub struct Fig;

/// Per seed: wrinkled up, planar, down, then one preconditioned sweep per `gamma0`.
fn per_seed(cfg: &Config) -> usize {
    3 + cfg.precondition.gamma0.len()
}

impl Figure for Fig {
    const NAME: &'static str = "fig2b_hysteresis";
    type Config = Config;
    type Headline = Hysteresis;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let path = cfg.sweep.gammas.values()?;
        let mut v = Vec::new();
        for &seed in &cfg.seeds {
            let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, seed);
            let [up, planar] = cfg.sweep.pair(&net)?;
            let Task::Sweep(up_t) = &up else {
                unreachable!()
            };
            let mut down_path: Vec<f64> = path.iter().rev().skip(1).copied().collect();
            if down_path.is_empty() {
                down_path.push(path[0]);
            }
            let down = cfg.sweep.continued(&net, down_path, up_t)?;
            v.extend([up, planar, Task::Sweep(down)]);
            v.extend(cfg.precondition.tasks(&net, &cfg.sweep)?);
        }
        // After every seed's block, so that the blocks keep their places (and cache keys).
        let fine = cfg.onset.gammas.values()?;
        for &seed in &cfg.onset.seeds {
            let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, seed);
            for p in &cfg.onset.perturb {
                let mut sweep = cfg.sweep.clone();
                sweep.perturb = p.clone();
                sweep.solver = cfg.onset.solver.clone();
                v.push(Task::Sweep(sweep.task(
                    &net,
                    Dims::Spatial,
                    fine.clone(),
                    Start::Reference,
                )?));
            }
        }
        Ok(v)
    }

    fn render(cfg: &Config, data: &Data) -> Result<Hysteresis, Error> {
        let (outputs, n) = (data.outputs, per_seed(cfg));
        let (mut up, mut down) = (Vec::new(), Vec::new());
        let mut pre: Vec<Vec<Vec<(f64, f64)>>> = vec![Vec::new(); cfg.precondition.gamma0.len()];
        // Per gamma0, per realisation: preconditioned - up of E_wr/E_pl at their common strains.
        let mut pre_minus_up: Vec<Vec<Vec<(f64, f64)>>> =
            vec![Vec::new(); cfg.precondition.gamma0.len()];
        let mut failed = Vec::new();
        for (s, &seed) in cfg.seeds.iter().enumerate() {
            let o = &outputs[s * n..(s + 1) * n];
            let planar = match converged(&o[1], "planar") {
                Ok(p) => p,
                Err(e) => {
                    failed.push(format!("seed {seed}: {e}"));
                    continue;
                }
            };
            match converged(&o[0], "up").and_then(|u| Ok((u, converged(&o[2], "down")?))) {
                Ok((u, d)) => {
                    up.push(energy_ratio(u, planar)?);
                    let mut d = energy_ratio(d, planar)?;
                    d.reverse();
                    down.push(d);
                }
                Err(e) => failed.push(format!("seed {seed}: {e}")),
            }
            let up_alone = match converged(&o[0], "up") {
                Ok(u) => Some(energy_ratio(u, planar)?),
                Err(_) => None,
            };
            for (k, out) in o[3..].iter().enumerate() {
                match converged(out, "preconditioned") {
                    Ok(r) => {
                        let r = energy_ratio(r, planar)?;
                        if let Some(u) = &up_alone {
                            pre_minus_up[k].push(
                                r.iter()
                                    .filter_map(|&(g, a)| {
                                        u.iter().find(|p| p.0 == g).map(|p| (g, a - p.1))
                                    })
                                    .collect(),
                            );
                        }
                        pre[k].push(r);
                    }
                    Err(e) => failed.push(format!("seed {seed}: {e}")),
                }
            }
        }
        let onset = onset_brackets(cfg, &outputs[cfg.seeds.len() * n..], &mut failed)?;
        let (mu, md) = (mean_curve(&up), mean_curve(&down));
        let mut chart = Chart {
            title: format!("hysteresis and preconditioning, random η = {}", cfg.eta),
            x_label: "γ".into(),
            y_label: "E_wr / E_pl".into(),
            ..Chart::default()
        };
        chart.series.push(Series::mean(
            "up (random perturbation) →",
            &mu,
            Style::LinePoints,
            1,
        ));
        chart.series.push(Series::mean(
            "down from the wrinkled state ←",
            &md,
            Style::Dashed,
            1,
        ));
        // Hysteresis: the paired difference up - down of each realisation, per strain.
        let paired = paired_difference(&up, &down);
        let differences: Vec<Vec<(f64, f64)>> = up
            .iter()
            .zip(&down)
            .map(|(u, d)| {
                u.iter()
                    .filter_map(|&(g, a)| d.iter().find(|p| p.0 == g).map(|p| (g, a - p.1)))
                    .collect()
            })
            .collect();
        let mut pre_json = Vec::new();
        for (k, &g0) in cfg.precondition.gamma0.iter().enumerate() {
            let mp = mean_curve(&pre[k]);
            chart.series.push(Series::mean(
                format!("preconditioned at γ_0 = {g0}"),
                &mp,
                Style::LinePoints,
                2 + k,
            ));
            let diffs: Vec<f64> = mp
                .iter()
                .filter_map(|p| mu.iter().find(|u| u.0 == p.0).map(|u| p.1 - u.1))
                .collect();
            pre_json.push(Preconditioned {
                gamma0: g0,
                fraction_lower_than_up: diffs.iter().filter(|d| **d < 0.0).count() as f64
                    / diffs.len().max(1) as f64,
                lower_at_highest_strain: diffs.last().map(|d| *d < 0.0),
                differences: std::mem::take(&mut pre_minus_up[k]),
                extra: extra(json!({ "curve": mp, "mean_ratio_minus_up": mean_std(&diffs).0 })),
            });
        }
        // The paired difference with its standard error: a loop is where it stands clear of 0.
        let mut diff = Chart {
            title: "paired difference up − down (same realisation)".into(),
            x_label: "γ".into(),
            y_label: "ΔE_wr / E_pl ± standard error".into(),
            ..Chart::default()
        };
        let with_se: Vec<&Paired> = paired.iter().filter(|p| p.se.is_some()).collect();
        diff.series.push(
            Series::new(
                format!("up − down, {} realisations", up.len()),
                with_se.iter().map(|p| (p.gamma, p.mean)).collect(),
                Style::LinePoints,
                1,
            )
            .with_err(
                with_se
                    .iter()
                    .map(|p| {
                        let se = p.se.unwrap_or(0.0);
                        (p.mean - se, p.mean + se)
                    })
                    .collect(),
            ),
        );
        if let (Some(a), Some(b)) = (paired.first(), paired.last()) {
            diff.series.push(Series::new(
                "0",
                vec![(a.gamma, 0.0), (b.gamma, 0.0)],
                Style::Dashed,
                0,
            ));
        }
        plot::save(&plot::Row(&[chart, diff]), data.canvas, (1500, 700))?;
        Ok(Hysteresis {
            realisations: up.len(),
            seeds: cfg.seeds.len(),
            onset,
            preconditioned: pre_json,
            paired,
            differences,
            failed,
            extra: extra(json!({ "eta": cfg.eta, "up": mu, "down": md })),
        })
    }
}

/// Per kick size: each realisation's bracket (last flat, first wrinkled strain] of
/// `gamma_c,r` over its continuum plate threshold.
fn onset_brackets(
    cfg: &Config,
    outputs: &[Arc<Output>],
    failed: &mut Vec<String>,
) -> Result<Vec<OnsetBrackets>, Error> {
    let criterion = WrinkleCriterion::default();
    let kinds = cfg.onset.perturb.len();
    let plates = cfg
        .onset
        .seeds
        .iter()
        .map(|&seed| {
            let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, seed);
            Ok(Continuum::of(&net, cfg.sweep.lb)?.gamma_c_plate)
        })
        .collect::<Result<Vec<f64>, Error>>()?;
    let mut v = Vec::new();
    for (k, p) in cfg.onset.perturb.iter().enumerate() {
        let eps = Perturbation::parse(p)?.eps();
        let mut brackets = Vec::new();
        for (s, &seed) in cfg.onset.seeds.iter().enumerate() {
            let rows = match converged(&outputs[s * kinds + k], &format!("onset {p}")) {
                Ok(r) => r,
                Err(e) => {
                    failed.push(format!("seed {seed}: {e}"));
                    continue;
                }
            };
            let plate = plates[s];
            // Flat over the whole grid: only a lower bound (null upper end).
            brackets.push(
                match rows.iter().position(|r| criterion.is_wrinkled(r, eps)) {
                    Some(i) => {
                        let flat = if i > 0 { rows[i - 1].gamma } else { 0.0 };
                        (Some(flat / plate), Some(rows[i].gamma / plate))
                    }
                    None => (rows.last().map(|r| r.gamma / plate), None),
                },
            );
        }
        v.push(OnsetBrackets {
            perturb: p.clone(),
            eps,
            brackets_over_plate: brackets,
        });
    }
    Ok(v)
}
