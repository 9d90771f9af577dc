//! Fig. B: is there a barrier behind hysteresis? A barrier between the wrinkled and the planar
//! state needs both to be minima at the same strain. The planar state is a minimum exactly
//! below its Hessian threshold `gamma_c`; this figure sweeps each realisation up past `gamma_c`
//! with the protocol's kick, then back down on a fine grid without one, and asks how far below
//! `gamma_c` the out-of-plane minimum survives. It also extrapolates the reverse sweep's `A^2`
//! (linear just above a continuous onset) to zero: at `gamma_c` for a supercritical
//! bifurcation, where the wrinkled branch is born from the planar state and no window exists.
//! Against the up-sweep's own onset `gamma_c,r` it measures the paper's hysteresis: where the
//! reverse sweep stays wrinkled at a strain at which the up-sweep was still flat.

use crate::analysis::fits::{extrapolate_gamma_c, GammaCFit, OnsetWindow};
use crate::headlines::{extra, finite, Barrier, Bistability, Persisting};
use crate::model::Dims;
use crate::protocol::perturb::Perturbation;
use crate::protocol::sweep::SweepRow;
use crate::protocol::threshold::WrinkleCriterion;
use crate::scene::config::{Range, SolverConfig};
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Corner, Series, Style};
use crate::scene::stats::converged;
use crate::scene::task::{HessianTask, NetworkSpec, Start, SweepConfig, Task};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    eta: f64,
    lx: f64,
    ly: f64,
    seeds: Vec<u64>,
    /// The up-sweep from the flat state, past `gamma_c`.
    sweep: SweepConfig,
    /// Strains of the reverse sweep (visited downwards, those below the up-sweep's last), from
    /// its end state, without perturbation.
    down: Range,
    /// Minimiser of the planar equilibria in the Hessian threshold search.
    hessian_solver: SolverConfig,
    /// A state is flat when max|z| is at most this.
    flat_z: f64,
    /// Points of the `A^2` extrapolation: the lowest this many out-of-plane strains.
    fit_points: usize,
}

pub struct Fig;

/// Per seed: the Hessian threshold, the up-sweep, the reverse sweep.
const PER_SEED: usize = 3;

impl Config {
    fn down_path(&self) -> Result<Vec<f64>, Error> {
        let top = *self
            .sweep
            .gammas
            .values()?
            .last()
            .ok_or_else(|| Error::Other("the up-sweep has no strains".into()))?;
        let mut path: Vec<f64> = self
            .down
            .values()?
            .into_iter()
            .filter(|&g| g < top)
            .collect();
        if path.is_empty() {
            return Err(Error::invalid(
                "down",
                self.down.from,
                "needs strains below the up-sweep's last",
            ));
        }
        path.reverse();
        Ok(path)
    }
}

impl Figure for Fig {
    const NAME: &'static str = "figB_barrier";
    type Config = Config;
    type Headline = Barrier;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let up_path = cfg.sweep.gammas.values()?;
        let down_path = cfg.down_path()?;
        let mut still = cfg.sweep.clone();
        still.perturb = "none".into();
        let mut v = Vec::new();
        for &seed in &cfg.seeds {
            let net = NetworkSpec::random(cfg.eta, cfg.lx, cfg.ly, seed);
            let hessian =
                HessianTask::around_plate(net.clone(), cfg.sweep.lb, &cfg.hessian_solver)?;
            let up = cfg
                .sweep
                .task(&net, Dims::Spatial, up_path.clone(), Start::Reference)?;
            let down = still.continued(&net, down_path.clone(), &up)?;
            v.extend([Task::Hessian(hessian), Task::Sweep(up), Task::Sweep(down)]);
        }
        Ok(v)
    }

    fn render(cfg: &Config, data: &Data) -> Result<Barrier, Error> {
        let mut realisations = Vec::new();
        let mut failed = Vec::new();
        let mut heights = Chart {
            title: format!(
                "random η = {}: max|z| swept up (open) and back down (line)",
                cfg.eta
            ),
            x_label: "γ / γ_c (γ_c: planar state's Hessian threshold; up to 2.5)".into(),
            y_label: "max |z| (values below 1e-12 not drawn)".into(),
            y_log: true,
            legend: Corner::LowerRight,
            ..Chart::default()
        };
        let mut squares = Chart {
            title: "reverse sweep near γ_c: A² and its linear extrapolation".into(),
            x_label: "γ / γ_c".into(),
            y_label: "A² (fitted wrinkle amplitude squared)".into(),
            legend: Corner::UpperLeft,
            ..Chart::default()
        };
        let window = OnsetWindow {
            amp_threshold: cfg.flat_z,
            points: cfg.fit_points,
        };
        let eps = Perturbation::parse(&cfg.sweep.perturb)?.eps();
        for (s, &seed) in cfg.seeds.iter().enumerate() {
            let o = &data.outputs[s * PER_SEED..(s + 1) * PER_SEED];
            let gamma_c = match o[0].threshold() {
                Ok(t) => t.gamma_c,
                Err(e) => {
                    failed.push(format!("seed {seed}: Hessian threshold: {e}"));
                    continue;
                }
            };
            let (up, down) =
                match converged(&o[1], "up").and_then(|u| Ok((u, converged(&o[2], "down")?))) {
                    Ok(p) => p,
                    Err(e) => {
                        failed.push(format!("seed {seed}: {e}"));
                        continue;
                    }
                };
            let fit = a2_fit(down, window);
            let b = bistability(seed, gamma_c, up, down, cfg, fit, eps);
            let drawn = |rows: &[SweepRow]| -> Vec<(f64, f64)> {
                rows.iter()
                    .filter(|r| r.max_z >= 1e-12 && r.gamma <= 2.5 * gamma_c)
                    .map(|r| (r.gamma / gamma_c, r.max_z))
                    .collect()
            };
            heights.series.push(Series::new(
                format!("seed {seed} down"),
                drawn(down),
                Style::LinePoints,
                s + 1,
            ));
            heights.series.push(Series::new(
                format!("seed {seed} up"),
                drawn(up),
                Style::Hollow,
                s + 1,
            ));
            let near: Vec<(f64, f64)> = down
                .iter()
                .filter(|r| (0.8 * gamma_c..=1.3 * gamma_c).contains(&r.gamma))
                .map(|r| (r.gamma / gamma_c, r.amplitude * r.amplitude))
                .collect();
            let mut series = Series::new(format!("seed {seed}"), near, Style::Points, s + 1);
            if let Some(fit) = fit {
                let at = |g: f64| fit.fit.intercept + fit.fit.slope * g;
                let (g0, g1) = (fit.gamma_c, fit.window.1);
                series = series.with_fit(vec![(g0 / gamma_c, at(g0)), (g1 / gamma_c, at(g1))]);
            }
            squares.series.push(series);
            realisations.push(b);
        }
        // The planar state's instability, as high as each chart's data.
        for (chart, floor) in [(&mut heights, 1e-12), (&mut squares, 0.0)] {
            let top = chart
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .fold(floor, f64::max);
            chart.series.push(Series::new(
                "γ = γ_c",
                vec![(1.0, floor), (1.0, top)],
                Style::Dashed,
                0,
            ));
        }
        plot::save(&plot::Row(&[heights, squares]), data.canvas, (1500, 700))?;
        Ok(Barrier {
            realisations,
            seeds: cfg.seeds.len(),
            failed,
            down_step: cfg.down.step,
            up_step: cfg.sweep.gammas.step,
            flat_z: cfg.flat_z,
            extra: extra(json!({ "eta": cfg.eta })),
        })
    }
}

/// The `A^2` extrapolation over the lowest out-of-plane strains of a reverse sweep.
fn a2_fit(down: &[SweepRow], window: OnsetWindow) -> Option<GammaCFit> {
    let (g, a): (Vec<f64>, Vec<f64>) = down
        .iter()
        .map(|r| {
            (
                r.gamma,
                if r.max_z > window.amp_threshold {
                    r.amplitude
                } else {
                    0.0
                },
            )
        })
        .unzip();
    extrapolate_gamma_c(&g, &a, window).ok()
}

/// Where the planar and the out-of-plane states of one realisation are minima, from its sweeps
/// and the reverse sweep's `A^2` fit; and where wrinkles persist below the up-sweep's onset
/// (wrinkled by Fig. 2(b)'s criterion for the up-sweep's kick `eps`).
fn bistability(
    seed: u64,
    gamma_c: f64,
    up: &[SweepRow],
    down: &[SweepRow],
    cfg: &Config,
    fit: Option<GammaCFit>,
    eps: f64,
) -> Bistability {
    let criterion = WrinkleCriterion::default();
    let wrinkled = |r: &&SweepRow| criterion.is_wrinkled(r, eps);
    let onset = up.iter().position(|r| wrinkled(&r));
    // Strains of the up grid lie on the reverse sweep's finer grid: matched to a millionth of
    // its step.
    let same = |a: f64, b: f64| (a - b).abs() <= 1e-6 * cfg.down.step;
    let persists = up
        .iter()
        .filter(|r| !wrinkled(r))
        .filter_map(|u| {
            let d = down.iter().find(|d| same(d.gamma, u.gamma))?;
            wrinkled(&d).then_some(Persisting {
                gamma: u.gamma,
                amplitude: d.amplitude,
                max_z: d.max_z,
                e_up_minus_down: u.e_total - d.e_total,
            })
        })
        .collect();
    let out_of_plane = |r: &&SweepRow| r.max_z > cfg.flat_z;
    let lowest_wrinkled = down
        .iter()
        .filter(out_of_plane)
        .map(|r| r.gamma)
        .reduce(f64::min);
    let highest_flat = down
        .iter()
        .filter(|r| !out_of_plane(r))
        .map(|r| r.gamma)
        .reduce(f64::max);
    Bistability {
        seed,
        gamma_c,
        first_wrinkled_up: up.iter().find(out_of_plane).map(|r| r.gamma),
        lowest_wrinkled,
        highest_flat,
        window_steps: lowest_wrinkled.map(|g| (gamma_c - g) / cfg.down.step),
        a2_zero_over_gamma_c: fit.and_then(|f| finite(f.gamma_c / gamma_c)),
        a2_zero_se: fit.and_then(|f| finite(f.se_gamma_c / gamma_c)),
        // Flat over the whole sweep: its last strain.
        up_last_flat: match onset {
            Some(i) => i.checked_sub(1).map(|j| up[j].gamma),
            None => up.last().map(|r| r.gamma),
        },
        up_first_wrinkled: onset.map(|i| up[i].gamma),
        onset_amplitude: onset.map(|i| up[i].amplitude),
        down_lowest_wrinkled: down
            .iter()
            .filter(wrinkled)
            .map(|r| r.gamma)
            .reduce(f64::min),
        persists,
    }
}
