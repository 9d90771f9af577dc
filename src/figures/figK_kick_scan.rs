//! What makes the onset under random kicks late (docs/replay.md): minimisers that stop once
//! the max force is at most a tolerance, scanned over the kick amplitude, the tolerance and the
//! minimiser, on regular and random networks, swept up a strain grid until the state wrinkles
//! and back down ([`crate::protocol::kick`]).
//!
//! Every strain is given in units of the network's own exact (Hessian) threshold `gamma_c`; the
//! grid itself is geometric in units of the continuum plate threshold (known before anything is
//! computed). The threshold searches are fig2a_critical_shear's task descriptions, so the two
//! figures share them through the cache.
//!
//! Panels: (a) `gamma_{c,r} / gamma_c` against the kick amplitude, per family, method and
//! tolerance; (b) one realisation's loop (amplitude up and down); (c) the gain `1 - E_wr/E_pl`
//! at the onset against the kick amplitude.

use crate::headlines::{KickFamily, KickPoint, KickResult, KickScan};
use crate::network::NetworkKind;
use crate::protocol::kick::{FlatStart, KickLoop, KickSpec, Minimiser};
use crate::protocol::perturb::Perturbation;
use crate::protocol::sweep::SweepRow;
use crate::protocol::threshold::WrinkleCriterion;
use crate::scene::config::SolverConfig;
use crate::scene::continuum::Continuum;
use crate::scene::figure::{Data, Figure};
use crate::scene::plan::{self, Handle, Plan};
use crate::scene::plot::{self, Chart, Series, Style};
use crate::scene::task::{HessianTask, KickTask, NetworkSpec};
use crate::solve::report::Preconditioner;
use crate::solve::{SolverKind, StopReason};
use crate::Error;
use serde::{Deserialize, Serialize};
use serde_json::json;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Up strains recorded past the onset; flat strains of the reverse sweep before it stops.
    after: usize,
    criterion: WrinkleCriterion,
    n_max: u32,
    /// The converged planar reference of every loop.
    planar: SolverConfig,
    /// The threshold searches (fig2a_critical_shear's solver, so that the tasks are shared).
    threshold: SolverConfig,
    /// Iteration cap and time guard of every minimisation of a loop: far above what a run
    /// that converges takes, so that a run reaching one is a run that does not converge.
    max_iter: usize,
    max_seconds: f64,
    families: Vec<FamilyConfig>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Grid {
    /// Octaves below and above the plate threshold.
    from: i32,
    to: i32,
    per_octave: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FamilyConfig {
    /// Strains of every loop: the network's plate threshold times `2^(k / per_octave)`.
    grid: Grid,
    kind: NetworkKind,
    /// Random: `eta`; triangular: `eta'`.
    eta: f64,
    seeds: Vec<u64>,
    lx: f64,
    ly: f64,
    lb: f64,
    methods: Vec<Method>,
    kicks: Vec<String>,
    ftol: Vec<f64>,
}

/// A minimiser under test (always CG) and how its flat states start.
#[derive(Serialize, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct Method {
    preconditioner: Preconditioner,
    flat_start: FlatStart,
    /// The preconditioner of the CG that relaxes the wrinkled states and the reverse sweep;
    /// unset: the minimiser under test itself.
    #[serde(default)]
    wrinkled: Option<Preconditioner>,
}

pub struct Fig;

/// The handles of one family.
struct FamilyPlan {
    nets: Vec<NetworkSpec>,
    thresholds: Vec<Handle<plan::Threshold>>,
    /// `[method][kick][ftol][network]`.
    loops: Vec<Vec<Vec<Vec<Handle<plan::Kick>>>>>,
}

impl Config {
    fn cg(&self, preconditioner: Preconditioner, ftol: f64) -> Result<Minimiser, Error> {
        let c = SolverConfig {
            kind: SolverKind::Cg,
            ftol,
            max_iter: self.max_iter,
            max_seconds: self.max_seconds,
            tangent_predictor: false,
            confirm_minimum: false,
            ordering: None,
            preconditioner,
        };
        Ok(Minimiser {
            solver: SolverKind::Cg,
            settings: c.settings()?,
        })
    }

    fn grid(g: &Grid, plate: f64) -> Result<Vec<f64>, Error> {
        if g.per_octave == 0 || g.to < g.from {
            return Err(Error::Config(
                "figK_kick_scan: grid needs per_octave >= 1 and to >= from".into(),
            ));
        }
        let (a, b) = (g.from * g.per_octave as i32, g.to * g.per_octave as i32);
        Ok((a..=b)
            .map(|k| plate * libm::exp2(k as f64 / g.per_octave as f64))
            .collect())
    }

    fn plan(&self) -> Result<(Plan, Vec<FamilyPlan>), Error> {
        let mut plan = Plan::default();
        let mut families = Vec::new();
        let planar = Minimiser {
            solver: self.planar.kind,
            settings: self.planar.settings()?,
        };
        for f in &self.families {
            let nets: Vec<NetworkSpec> = f
                .seeds
                .iter()
                .map(|&s| match f.kind {
                    NetworkKind::Random => Ok(NetworkSpec::random(f.eta, f.lx, f.ly, s)),
                    NetworkKind::Triangular => {
                        if f.eta.fract() != 0.0 || f.eta < 3.0 {
                            return Err(Error::invalid("eta'", f.eta, "must be an integer >= 3"));
                        }
                        Ok(NetworkSpec::triangular(f.eta as u32, f.lx, f.ly))
                    }
                })
                .collect::<Result<_, _>>()?;
            let thresholds =
                nets.iter()
                    .map(|n| {
                        Ok(plan.threshold(HessianTask::around_plate(
                            n.clone(),
                            f.lb,
                            &self.threshold,
                        )?))
                    })
                    .collect::<Result<Vec<_>, Error>>()?;
            let mut loops = Vec::new();
            for m in &f.methods {
                let mut per_kick = Vec::new();
                for k in &f.kicks {
                    let kick = Perturbation::parse(k)?;
                    let mut per_ftol = Vec::new();
                    for &ftol in &f.ftol {
                        let mut per_net = Vec::new();
                        for n in &nets {
                            let plate = Continuum::of(n, f.lb)?.gamma_c_plate;
                            let spec = KickSpec {
                                grid: Self::grid(&f.grid, plate)?,
                                kick,
                                seed: n.seed,
                                minimiser: self.cg(m.preconditioner, ftol)?,
                                flat_start: m.flat_start,
                                wrinkled: m.wrinkled.map(|p| self.cg(p, ftol)).transpose()?,
                                planar: planar.clone(),
                                after: self.after,
                                criterion: self.criterion,
                                n_max: self.n_max,
                            };
                            per_net.push(plan.kick(KickTask {
                                network: n.clone(),
                                lb: f.lb,
                                spec,
                            }));
                        }
                        per_ftol.push(per_net);
                    }
                    per_kick.push(per_ftol);
                }
                loops.push(per_kick);
            }
            families.push(FamilyPlan {
                nets,
                thresholds,
                loops,
            });
        }
        Ok((plan, families))
    }
}

impl Figure for Fig {
    const NAME: &'static str = "figK_kick_scan";
    type Config = Config;
    type Headline = KickScan;

    fn tasks(cfg: &Config) -> Result<Vec<crate::scene::task::Task>, Error> {
        Ok(cfg.plan()?.0.into_tasks())
    }

    fn render(cfg: &Config, data: &Data) -> Result<KickScan, Error> {
        let (_, plans) = cfg.plan()?;
        let mut families = Vec::new();
        let mut failed = Vec::new();
        // The loop of panel (b): the first realisation, in scan order, that wrinkled on the way
        // up and was swept back down.
        let mut shown: Option<(String, &KickLoop, f64)> = None;
        for (f, fp) in cfg.families.iter().zip(&plans) {
            let gamma_c: Vec<Option<f64>> = fp
                .thresholds
                .iter()
                .zip(&fp.nets)
                .map(|(&h, n)| match data.threshold(h) {
                    Ok(t) => Some(t.gamma_c),
                    Err(e) => {
                        failed.push(format!("{} threshold: {e}", n.label()));
                        None
                    }
                })
                .collect();
            let label = match f.kind {
                NetworkKind::Random => format!("random eta {}, l_b {}", f.eta, f.lb),
                NetworkKind::Triangular => format!("triangular eta' {}, l_b {}", f.eta, f.lb),
            };
            let mut points = Vec::new();
            for (m, per_kick) in f.methods.iter().zip(&fp.loops) {
                for (k, per_ftol) in f.kicks.iter().zip(per_kick) {
                    let eps = Perturbation::parse(k)?.eps();
                    for (&ftol, per_net) in f.ftol.iter().zip(per_ftol) {
                        let mut results = Vec::new();
                        let (mut conv, mut all) = (0usize, 0usize);
                        let mut tol = (f64::INFINITY, 0.0f64);
                        for ((&h, n), gc) in per_net.iter().zip(&fp.nets).zip(&gamma_c) {
                            let l = match data.kick(h) {
                                Ok(l) => l,
                                Err(e) => {
                                    failed.push(format!("{} {k} ftol {ftol:e}: {e}", n.label()));
                                    continue;
                                }
                            };
                            let Some(gc) = *gc else { continue };
                            for r in l.up.iter().chain(&l.escape).chain(&l.down) {
                                all += 1;
                                conv += usize::from(r.converged);
                            }
                            for r in &l.up {
                                let t = ftol.max(10.0 * r.gradient_floor);
                                tol = (tol.0.min(t), tol.1.max(t));
                            }
                            let res = result(&cfg.criterion, n.seed, l, gc);
                            if shown.is_none() && res.onset.is_some() && !l.down.is_empty() {
                                shown = Some((format!("{}, {k}, ftol {ftol:e}", n.label()), l, gc));
                            }
                            results.push(res);
                        }
                        points.push(KickPoint {
                            solver: "cg".into(),
                            preconditioner: m.preconditioner.name().into(),
                            flat_start: match m.flat_start {
                                FlatStart::Affine => "affine".into(),
                                FlatStart::Planar => "planar".into(),
                            },
                            wrinkled: m
                                .wrinkled
                                .map(|p| format!("cg ({} preconditioner)", p.name())),
                            kick: k.clone(),
                            eps,
                            ftol,
                            effective_tol: if all > 0 { tol } else { (ftol, ftol) },
                            converged_fraction: if all > 0 {
                                conv as f64 / all as f64
                            } else {
                                0.0
                            },
                            realisations: results,
                        });
                    }
                }
            }
            families.push(KickFamily {
                label,
                kind: f.kind,
                eta: f.eta,
                lb: f.lb,
                seeds: f.seeds.clone(),
                gamma_c,
                points,
            });
        }
        draw(&families, shown.as_ref(), &cfg.criterion, data.canvas)?;
        Ok(KickScan {
            families,
            extra: crate::headlines::extra(json!({ "failed": failed })),
        })
    }
}

/// One loop's onset, loop and gain, strains over `gc`.
fn result(criterion: &WrinkleCriterion, seed: u64, l: &KickLoop, gc: f64) -> KickResult {
    let down_ref = &l.kick_amplitude[l.up.len()..];
    let top = l.up.last().map_or(0.0, |r| r.gamma / gc);
    let (onset, last_flat, measured) = match l.onset {
        Some(i) => {
            // The onset was read on the minimiser under test's own state.
            let read = l.escape.as_ref().unwrap_or(&l.up[i]);
            let flat_ok = l.up[..i].iter().all(|r| r.converged);
            (
                Some(l.up[i].gamma / gc),
                Some(if i > 0 { l.up[i - 1].gamma / gc } else { 0.0 }),
                flat_ok && (read.converged || read.stop_reason == StopReason::Interrupted.name()),
            )
        }
        None => (None, None, l.up.iter().all(|r| r.converged)),
    };
    let lowest = |keep: &dyn Fn(&SweepRow, f64) -> bool| {
        l.down
            .iter()
            .zip(down_ref)
            .filter(|(r, &a)| keep(r, a))
            .map(|(r, _)| r.gamma / gc)
            .fold(None, |m: Option<f64>, g| Some(m.map_or(g, |m| m.min(g))))
    };
    let remnant_low = lowest(&|r, a| KickLoop::wrinkled(criterion, r, a));
    let onset_amplitude = l.onset.map_or(f64::INFINITY, |i| l.up[i].amplitude);
    let loop_low = lowest(&|r, a| {
        KickLoop::wrinkled(criterion, r, a) && criterion.persists(r.amplitude, onset_amplitude)
    });
    let gain_at = |i: usize| {
        let (w, p) = (l.up.get(i)?, l.planar.get(i)?);
        (w.converged && p.converged).then(|| 1.0 - w.e_total / p.e_total)
    };
    let gain = l.onset.and_then(gain_at);
    let gains_after = l
        .onset
        .map_or(Vec::new(), |i| (i + 1..l.up.len()).map(gain_at).collect());
    KickResult {
        seed,
        onset,
        last_flat,
        top,
        measured,
        loop_low,
        remnant_low,
        down_measured: l.down.iter().all(|r| r.converged),
        gain,
        gains_after,
    }
}

/// A short name of a scan point for legends.
fn point_label(p: &KickPoint) -> String {
    let start = if p.flat_start == "planar" {
        ", planar start"
    } else {
        ""
    };
    let pc = if p.preconditioner == "none" {
        "CG".to_string()
    } else {
        format!("CG+{}", p.preconditioner)
    };
    format!("{pc}{start}, ftol {:e}", p.ftol)
}

fn draw(
    families: &[KickFamily],
    shown: Option<&(String, &KickLoop, f64)>,
    criterion: &WrinkleCriterion,
    canvas: &plot::Canvas,
) -> Result<(), Error> {
    let onset_chart = |title: &str| Chart {
        title: title.into(),
        x_label: "kick ε / L".into(),
        y_label: "γ_c,r / γ_c (open: flat to the grid's end)".into(),
        x_log: true,
        y_log: true,
        y_range: Some((0.5, 600.0)),
        legend: plot::Corner::LowerLeft,
        ..Chart::default()
    };
    let mut regular = onset_chart("(a) onset under kicks, regular networks");
    let mut random = onset_chart("(a') onset under kicks, random networks");
    let mut gain = Chart {
        title: "(c) gain 1 − E_wr/E_pl at the onset".into(),
        x_label: "kick ε / L".into(),
        y_label: "gain".into(),
        x_log: true,
        legend: plot::Corner::UpperRight,
        ..Chart::default()
    };
    let mut c = 0;
    for f in families {
        // A series per (minimiser, tolerance, kick kind): the kicks of one kind against eps.
        let mut keys: Vec<(String, bool)> = Vec::new();
        for p in &f.points {
            let key = (point_label(p), p.kick.starts_with("sine"));
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
        let chart = match f.kind {
            NetworkKind::Triangular => &mut regular,
            NetworkKind::Random => &mut random,
        };
        for (name, sine) in keys {
            let pts: Vec<&KickPoint> = f
                .points
                .iter()
                .filter(|p| point_label(p) == name && p.kick.starts_with("sine") == sine)
                .collect();
            let label = format!(
                "{}: {name}{}",
                match f.kind {
                    NetworkKind::Triangular => format!("η' {}", f.eta),
                    NetworkKind::Random => format!("η {}", f.eta),
                },
                if sine { ", sine kick" } else { "" }
            );
            let mut on = Vec::new();
            let mut flat = Vec::new();
            let mut gains = Vec::new();
            for p in &pts {
                for r in p.realisations.iter().filter(|r| r.measured) {
                    match r.onset {
                        Some(o) => on.push((p.eps, o)),
                        None => flat.push((p.eps, r.top)),
                    }
                    if let Some(g) = r.gain {
                        gains.push((p.eps, g));
                    }
                }
            }
            let style = if sine { Style::Dotted } else { Style::Points };
            if !on.is_empty() {
                chart.series.push(Series::new(label.clone(), on, style, c));
            }
            if !flat.is_empty() {
                chart.series.push(Series::new(
                    format!("{label}: flat"),
                    flat,
                    Style::Hollow,
                    c,
                ));
            }
            if !gains.is_empty() {
                gain.series
                    .push(Series::new(label, gains, Style::Points, c));
            }
            c += 1;
        }
    }
    let mut loop_chart = Chart {
        title: match shown {
            Some((l, _, _)) => format!("(b) loop: {l}"),
            None => "(b) loop: no loop was recorded".into(),
        },
        x_label: "γ / γ_c".into(),
        y_label: "wrinkle amplitude A / L".into(),
        x_log: true,
        y_log: true,
        legend: plot::Corner::LowerRight,
        ..Chart::default()
    };
    if let Some((_, l, gc)) = shown {
        let pts = |rows: &[SweepRow]| -> Vec<(f64, f64)> {
            rows.iter()
                .filter(|r| r.amplitude > 0.0)
                .map(|r| (r.gamma / gc, r.amplitude))
                .collect()
        };
        loop_chart
            .series
            .push(Series::new("up", pts(&l.up), Style::LinePoints, 0));
        loop_chart
            .series
            .push(Series::new("down", pts(&l.down), Style::LinePoints, 1));
        let refs: Vec<(f64, f64)> =
            l.up.iter()
                .chain(&l.down)
                .zip(&l.kick_amplitude)
                .map(|(r, a)| (r.gamma / gc, criterion.amp_factor * a))
                .collect();
        loop_chart.series.push(Series::new(
            "criterion: wrinkled above",
            refs,
            Style::Dashed,
            2,
        ));
        if let Some(i) = l.onset {
            let a = crate::protocol::threshold::PERSIST_FRACTION * l.up[i].amplitude;
            let (lo, hi) = (l.up[0].gamma / gc, l.up[l.up.len() - 1].gamma / gc);
            loop_chart.series.push(Series::new(
                "a tenth of the onset's amplitude",
                vec![(lo, a), (hi, a)],
                Style::Dotted,
                3,
            ));
        }
    }
    plot::save(
        &plot::Row(&[regular, random, loop_chart, gain]),
        canvas,
        (2800, 700),
    )?;
    Ok(())
}
