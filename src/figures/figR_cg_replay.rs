//! Replay of the paper's protocol with the paper's minimiser: the networks and strains of
//! Figs. 2(b)/(c) swept up (and, at Fig. 2(b)'s density, back down) with nonlinear conjugate
//! gradients stopped by a force tolerance or an iteration cap per increment, `z` kicked before
//! every increment, side by side with the converged (Newton) sweeps of the same networks.
//!
//! The observables are those of the claims the converged runs do not reproduce: `E_wr/E_pl`
//! against strain and its maximal gain, the first wrinkled strain of the grid (onset), the
//! paired difference up - down (hysteresis), and the wrinkle mode at Fig. 1's strains. CG's
//! planar branch is relaxed with the same tolerance and cap as its wrinkled branch, as the
//! paper's would have been; `planar_excess` says how far above the converged planar energy it
//! stopped.
//!
//! The Newton tasks are the same task descriptions as fig2c_energy_ratio's (wrinkled and planar
//! up) and fig2b_hysteresis's (down), so they share cache entries with those figures.

use crate::headlines::{paired_difference, CgReplay, Onset, ReplayDensity, ReplayMethod};
use crate::model::Dims;
use crate::protocol::perturb::Perturbation;
use crate::protocol::sweep::SweepRow;
use crate::protocol::threshold::WrinkleCriterion;
use crate::scene::config::SolverConfig;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::stats::{energy_ratio, mean_curve, mean_std};
use crate::scene::task::{NetworkSpec, Start, SweepConfig, Task};
use crate::Error;
use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Realisations: per density, its seeds (a subset of Figs. 2(b)/(c)'s).
    networks: Vec<Realisations>,
    lx: f64,
    ly: f64,
    /// The converged reference: exactly fig2c_energy_ratio's sweep (same cache keys).
    sweep: SweepConfig,
    /// Density whose networks are also swept back down (Fig. 2(b)'s).
    hysteresis_eta: f64,
    /// The conjugate-gradient scan: every force tolerance times every iteration cap (per
    /// increment), each with every kick.
    cg: CgScan,
    /// The scan point the replay claims are graded on, fixed before any run.
    nominal: Nominal,
    /// Fig. 1's network and strains, whose wrinkle mode is reported.
    fig1: Fig1,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Realisations {
    eta: f64,
    seeds: Vec<u64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CgScan {
    ftol: Vec<f64>,
    max_iter: Vec<usize>,
    /// Wall-clock cap of one minimisation (a guard, set far above the iteration cap's cost).
    max_seconds: f64,
    /// `random:EPS` kicks before every increment.
    kicks: Vec<String>,
    /// The whole scan runs on the first `scan_networks` networks; the others get the nominal
    /// setting only (with every kick), which the claims are graded on.
    scan_networks: usize,
}

#[derive(Serialize, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
struct Nominal {
    ftol: f64,
    max_iter: usize,
    kick: String,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Fig1 {
    eta: f64,
    seed: u64,
    gammas: Vec<f64>,
}

/// A minimiser setting: 0 is the converged reference, `1 + s` the CG setting `s`.
#[derive(Clone, Debug)]
struct Setting {
    solver: SolverConfig,
    /// `(ftol, max_iter)` of a CG setting.
    cg: Option<(f64, usize)>,
}

/// A method: a setting and the kick of its wrinkled sweeps.
#[derive(Clone, Debug)]
struct Point {
    setting: usize,
    kick: String,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// Wrinkled up-sweep of point `p`.
    Up(usize),
    /// Planar up-sweep of setting `s`.
    Planar(usize),
    /// Wrinkled down-sweep of point `p`, continuing its up-sweep.
    Down(usize),
    /// Planar down-sweep of setting `s`, continuing its planar up-sweep.
    PlanarDown(usize),
}

pub struct Fig;

impl Config {
    fn settings(&self) -> Vec<Setting> {
        let mut v = vec![Setting {
            solver: self.sweep.solver.clone(),
            cg: None,
        }];
        for &ftol in &self.cg.ftol {
            for &max_iter in &self.cg.max_iter {
                v.push(Setting {
                    solver: SolverConfig {
                        kind: crate::solve::SolverKind::Cg,
                        ftol,
                        max_iter,
                        max_seconds: self.cg.max_seconds,
                        tangent_predictor: false,
                        confirm_minimum: false,
                        ordering: None,
                        preconditioner: Default::default(),
                    },
                    cg: Some((ftol, max_iter)),
                });
            }
        }
        v
    }

    /// Point 0 is the converged reference with the figures' kick; then every CG setting with
    /// every kick.
    fn points(&self) -> Vec<Point> {
        let mut v = vec![Point {
            setting: 0,
            kick: self.sweep.perturb.clone(),
        }];
        for s in 1..self.settings().len() {
            for k in &self.cg.kicks {
                v.push(Point {
                    setting: s,
                    kick: k.clone(),
                });
            }
        }
        v
    }

    fn nominal_point(&self) -> Result<usize, Error> {
        let settings = self.settings();
        self.points()
            .iter()
            .position(|p| {
                settings[p.setting].cg == Some((self.nominal.ftol, self.nominal.max_iter))
                    && p.kick == self.nominal.kick
            })
            .ok_or_else(|| {
                Error::Config("figR_cg_replay: the nominal point is not one of the scan's".into())
            })
    }

    fn nets(&self) -> Vec<NetworkSpec> {
        self.networks
            .iter()
            .flat_map(|r| {
                r.seeds
                    .iter()
                    .map(|&s| NetworkSpec::random(r.eta, self.lx, self.ly, s))
            })
            .collect()
    }

    /// The task list as (network, kind), in order: per network the reference's up, planar
    /// (and down, planar down), then per CG setting its planar sweep and its wrinkled sweeps.
    fn layout(&self) -> Result<Vec<(usize, Kind)>, Error> {
        let nominal = self.nominal_point()?;
        let points = self.points();
        let mut v = Vec::new();
        for (n, net) in self.nets().iter().enumerate() {
            let down = net.eta == self.hysteresis_eta;
            for s in 0..self.settings().len() {
                if s != 0 && s != points[nominal].setting && n >= self.cg.scan_networks {
                    continue;
                }
                let mine: Vec<usize> = (0..points.len())
                    .filter(|&p| points[p].setting == s)
                    .collect();
                if s == 0 {
                    v.extend([(n, Kind::Up(0)), (n, Kind::Planar(0))]);
                } else {
                    v.push((n, Kind::Planar(s)));
                    v.extend(mine.iter().map(|&p| (n, Kind::Up(p))));
                }
                if down {
                    for &p in &mine {
                        if p == 0 || p == nominal {
                            v.push((n, Kind::Down(p)));
                        }
                    }
                    if mine.contains(&0) || mine.contains(&nominal) {
                        v.push((n, Kind::PlanarDown(s)));
                    }
                }
            }
        }
        Ok(v)
    }

    fn sweep_of(&self, setting: &Setting, kick: &str) -> SweepConfig {
        let mut c = self.sweep.clone();
        c.solver = setting.solver.clone();
        c.perturb = kick.into();
        c
    }

    fn task(&self, net: &NetworkSpec, kind: Kind) -> Result<Task, Error> {
        let (settings, points) = (self.settings(), self.points());
        let path = self.sweep.gammas.values()?;
        let mut down_path: Vec<f64> = path.iter().rev().skip(1).copied().collect();
        if down_path.is_empty() {
            down_path.push(path[0]);
        }
        let up = |p: &Point| {
            self.sweep_of(&settings[p.setting], &p.kick).task(
                net,
                Dims::Spatial,
                path.clone(),
                Start::Reference,
            )
        };
        let planar = |s: usize| {
            self.sweep_of(&settings[s], &self.sweep.perturb).task(
                net,
                Dims::Planar,
                path.clone(),
                Start::Reference,
            )
        };
        Ok(Task::Sweep(match kind {
            Kind::Up(p) => up(&points[p])?,
            Kind::Planar(s) => planar(s)?,
            Kind::Down(p) => {
                let pt = &points[p];
                self.sweep_of(&settings[pt.setting], &pt.kick).task(
                    net,
                    Dims::Spatial,
                    down_path,
                    Start::Continue(Box::new(up(pt)?)),
                )?
            }
            Kind::PlanarDown(s) => self.sweep_of(&settings[s], &self.sweep.perturb).task(
                net,
                Dims::Planar,
                down_path,
                Start::Continue(Box::new(planar(s)?)),
            )?,
        }))
    }
}

impl Figure for Fig {
    const NAME: &'static str = "figR_cg_replay";
    type Config = Config;
    type Headline = CgReplay;

    fn tasks(cfg: &Config) -> Result<Vec<Task>, Error> {
        let nets = cfg.nets();
        cfg.layout()?
            .into_iter()
            .map(|(n, k)| cfg.task(&nets[n], k))
            .collect()
    }

    fn render(cfg: &Config, data: &Data) -> Result<CgReplay, Error> {
        let (outputs, canvas) = (data.outputs, data.canvas);
        let layout = cfg.layout()?;
        let nets = cfg.nets();
        let settings = cfg.settings();
        let points = cfg.points();
        let nominal = cfg.nominal_point()?;
        let find = |n: usize, k: Kind| -> Option<&[SweepRow]> {
            layout
                .iter()
                .position(|&(m, j)| m == n && j == k)
                .and_then(|i| outputs[i].rows().ok())
        };
        let mut failed = Vec::new();
        for (i, &(n, k)) in layout.iter().enumerate() {
            if let Err(e) = outputs[i].rows() {
                failed.push(format!("{} {k:?}: {e}", nets[n].label()));
            }
        }
        let plates = nets
            .iter()
            .map(|n| Ok(Continuum::of(n, cfg.sweep.lb)?.gamma_c_plate))
            .collect::<Result<Vec<f64>, Error>>()?;
        let criterion = WrinkleCriterion::default();
        let mut methods = Vec::new();
        for (p, pt) in points.iter().enumerate() {
            let st = &settings[pt.setting];
            let eps = Perturbation::parse(&pt.kick)?.eps();
            let mut densities = Vec::new();
            let (mut inc, mut conv) = (0usize, 0usize);
            let mut brackets = Vec::new();
            let (mut ups, mut downs) = (Vec::new(), Vec::new());
            for r in &cfg.networks {
                let mut curves = Vec::new();
                let mut excess = Vec::new();
                for (n, net) in nets.iter().enumerate() {
                    if net.eta != r.eta {
                        continue;
                    }
                    let (Some(w), Some(pl), Some(pl0)) = (
                        find(n, Kind::Up(p)),
                        find(n, Kind::Planar(pt.setting)),
                        find(n, Kind::Planar(0)),
                    ) else {
                        continue;
                    };
                    for row in w.iter().chain(pl) {
                        inc += 1;
                        conv += usize::from(row.converged);
                    }
                    curves.push(energy_ratio(w, pl)?);
                    excess.extend(energy_ratio(pl, pl0)?.iter().map(|&(_, x)| x - 1.0));
                    let plate = plates[n];
                    brackets.push(match w.iter().position(|r| criterion.is_wrinkled(r, eps)) {
                        Some(i) => {
                            let flat = if i > 0 { w[i - 1].gamma } else { 0.0 };
                            (Some(flat / plate), Some(w[i].gamma / plate))
                        }
                        None => (w.last().map(|r| r.gamma / plate), None),
                    });
                    if let (Some(d), Some(pd)) = (
                        find(n, Kind::Down(p)),
                        find(n, Kind::PlanarDown(pt.setting)),
                    ) {
                        ups.push(energy_ratio(w, pl)?);
                        let mut d = energy_ratio(d, pd)?;
                        d.reverse();
                        downs.push(d);
                    }
                }
                let mean = mean_curve(&curves);
                let best = mean
                    .iter()
                    .copied()
                    .filter(|p| p.1.is_finite())
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                densities.push(ReplayDensity {
                    eta: r.eta,
                    realisations: curves.len(),
                    max_gain: best.map(|b| 1.0 - b.1),
                    max_gain_se: best
                        .filter(|_| curves.len() >= 2)
                        .map(|b| b.2 / (curves.len() as f64).sqrt()),
                    gamma_of_max_gain: best.map(|b| b.0),
                    planar_excess: (!excess.is_empty()).then(|| mean_std(&excess).0),
                    curve: mean,
                });
            }
            // Fig. 1's network: the selected mode where the state is wrinkled.
            let fig1_net = nets
                .iter()
                .position(|n| n.eta == cfg.fig1.eta && n.seed == cfg.fig1.seed);
            let fig1_modes = cfg
                .fig1
                .gammas
                .iter()
                .map(|&g| {
                    let row = fig1_net
                        .and_then(|n| find(n, Kind::Up(p)))
                        .and_then(|w| w.iter().find(|r| r.gamma == g));
                    (
                        g,
                        row.filter(|r| criterion.is_wrinkled(r, eps))
                            .map(|r| r.mode_n),
                    )
                })
                .collect();
            methods.push(ReplayMethod {
                solver: st.solver.kind.name().into(),
                ftol: st.solver.ftol,
                max_iter: st.solver.max_iter,
                perturb: pt.kick.clone(),
                eps,
                converged_fraction: if inc > 0 {
                    Some(conv as f64 / inc as f64)
                } else {
                    None
                },
                densities,
                onset: Onset {
                    perturb: pt.kick.clone(),
                    eps,
                    brackets_over_plate: brackets,
                },
                paired: paired_difference(&ups, &downs),
                fig1_modes,
            });
        }
        draw(cfg, &methods, nominal, canvas)?;
        let mut extra = serde_json::Map::new();
        extra.insert("failed".into(), serde_json::json!(failed));
        extra.insert("plate_thresholds".into(), serde_json::json!(plates));
        Ok(CgReplay {
            nominal,
            methods,
            extra,
        })
    }
}

/// A short name of a method for legends: `Newton` or `CG f 1e-4 cap 1000 kick 1e-10`.
pub fn method_label(m: &ReplayMethod) -> String {
    m.label()
}

/// Three panels: `E_wr/E_pl` of the first density per method; the scan's maximal gain per
/// density and method against the published band; the planar excess energy of each method.
fn draw(
    cfg: &Config,
    methods: &[ReplayMethod],
    nominal: usize,
    canvas: &plot::Canvas,
) -> Result<(), Error> {
    let eta0 = cfg.networks.first().map_or(f64::NAN, |r| r.eta);
    let mut ratio = Chart {
        title: format!("E_wr/E_pl, random η = {eta0}, CG replay vs converged"),
        x_label: "γ".into(),
        y_label: "E_wr / E_pl".into(),
        ..Chart::default()
    };
    for (i, m) in methods.iter().enumerate() {
        let Some(d) = m.densities.first() else {
            continue;
        };
        let style = if i == 0 || i == nominal {
            Style::LinePoints
        } else {
            Style::Dashed
        };
        let label = if i == nominal {
            format!("{} (nominal)", method_label(m))
        } else {
            method_label(m)
        };
        ratio.series.push(
            Series::new(
                label,
                d.curve.iter().map(|c| (c.0, c.1)).collect(),
                style,
                i,
            )
            .with_err(d.curve.iter().map(|c| (c.1 - c.2, c.1 + c.2)).collect()),
        );
    }
    let mut scan = Chart {
        title: "maximal gain 1 − min E_wr/E_pl per method (index as in the legend)".into(),
        x_label: "method (0 = converged)".into(),
        y_label: "max gain".into(),
        ..Chart::default()
    };
    scan.series = per_density(cfg, methods, |d| d.max_gain);
    let n = methods.len().max(1) as f64 - 1.0;
    for (g, label) in [(0.1, "published 10%"), (0.2, "published 20%")] {
        scan.series
            .push(Series::new(label, vec![(0.0, g), (n, g)], Style::Dashed, 7));
    }
    let mut excess = Chart {
        title: "planar energy above the converged one".into(),
        x_label: "method (0 = converged)".into(),
        y_label: "mean E_pl / E_pl,converged − 1".into(),
        ..Chart::default()
    };
    excess.series = per_density(cfg, methods, |d| d.planar_excess);
    plot::save(&plot::Row(&[ratio, scan, excess]), canvas, (2100, 700))?;
    Ok(())
}

/// One series of points per density: `field` of that density under each method, against the
/// method's index.
fn per_density(
    cfg: &Config,
    methods: &[ReplayMethod],
    field: impl Fn(&ReplayDensity) -> Option<f64>,
) -> Vec<Series> {
    cfg.networks
        .iter()
        .enumerate()
        .map(|(di, r)| {
            let pts = methods
                .iter()
                .enumerate()
                .filter_map(|(i, m)| Some((i as f64, field(m.densities.get(di)?)?)))
                .collect();
            Series::new(format!("η = {}", r.eta), pts, Style::Points, di)
        })
        .collect()
}

/// The configuration's scan, for tests: `(ftol, max_iter)` of every CG setting.
pub fn cg_settings(cfg: &Config) -> Vec<(f64, usize)> {
    cfg.settings().iter().filter_map(|s| s.cg).collect()
}
