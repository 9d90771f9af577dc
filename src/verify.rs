//! The reproduction report: every claim of `paper/claims.toml` measured on the figures'
//! typed headlines ([`crate::headlines`]), with a verdict computed from the claim's tolerance,
//! written as Markdown, and the README's results table.
//!
//! A claim's measurement is the arm of [`measure`] named by its id; the TOML holds what was
//! published, the tolerance (from the paper, with its reason), any other criterion, and the
//! explanation of a known difference as a template filled from the measurement. A claim whose
//! figure was not run, whose presets do not include the one verified, or whose data cannot
//! decide it, is `not computed` (never a pass).

use crate::error::Error;
use crate::headlines::{
    Barrier, CollapseRandom, CollapseRegular, CriticalShear, Crossover, Density, EnergyRatio,
    Family, Headline, Hysteresis, Onset, Paired, Snapshots,
};
use crate::network::NetworkKind;
use crate::scene::figure::Record;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct Claims {
    /// What each figure shows, for the README's table.
    #[serde(default)]
    pub figure: Vec<FigureNote>,
    pub claim: Vec<Claim>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct FigureNote {
    pub name: String,
    pub shows: String,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    pub id: String,
    pub statement: String,
    pub source: String,
    pub published: String,
    pub figure: String,
    pub measure: String,
    #[serde(default)]
    pub tolerance: Option<[f64; 2]>,
    #[serde(default)]
    pub tolerance_reason: Option<String>,
    /// Named thresholds the measurement applies besides the tolerance.
    #[serde(default)]
    pub criteria: BTreeMap<String, f64>,
    pub presets: Vec<String>,
    pub must_hold: bool,
    /// The physics of a known difference, printed when the claim is not reproduced; `{name}`
    /// is replaced by the measurement's number `name`.
    #[serde(default)]
    pub explanation: Option<String>,
}

impl Claim {
    /// The tolerance, unbounded when the claim has none.
    fn tol(&self) -> [f64; 2] {
        self.tolerance.unwrap_or([f64::NEG_INFINITY, f64::INFINITY])
    }

    fn criterion(&self, name: &str) -> Result<f64, String> {
        self.criteria
            .get(name)
            .copied()
            .ok_or_else(|| format!("claim {} needs criteria.{name} in claims.toml", self.id))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    Consistent,
    Differs,
    NotComputed,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Consistent => "consistent",
            Verdict::Differs => "differs",
            Verdict::NotComputed => "not computed",
        }
    }
}

/// What each verdict means, for the report.
pub const VERDICTS: &str = "`reproduced`: every measured value lies within the paper's \
tolerance, and our own uncertainty (where we measure one) is no wider than the tolerance's \
half-width; `consistent`: the value +- its uncertainty overlaps the tolerance, but the value \
lies outside it or our uncertainty is too wide to test it; `differs`: value and uncertainty \
lie outside the tolerance (or a qualitative claim fails); `not computed`: the figure was not \
run, the claim needs another preset, or the data cannot decide it (e.g. one realisation where \
a standard error is needed).";

#[derive(Debug, serde::Serialize)]
pub struct Checked {
    pub id: String,
    pub verdict: Verdict,
    /// The measured value(s), as text.
    pub reproduced: String,
    pub must_hold: bool,
}

/// One measured number with its label, its name for explanations and, where we measure one,
/// its uncertainty (a standard error).
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    pub label: String,
    pub key: String,
    pub value: Option<f64>,
    pub uncertainty: Option<f64>,
}

/// How a measurement decides its claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every value is graded against the tolerance.
    Values(Vec<Measured>),
    /// A qualitative claim: holds or not.
    Holds(bool),
    /// The arm graded the claim itself (with its criteria).
    Graded(Verdict),
}

/// A claim's measurement: the text of the report, how it decides, and the numbers an
/// explanation may quote.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub text: String,
    pub outcome: Outcome,
    pub vars: BTreeMap<String, String>,
}

/// Reads the claims file.
pub fn load_claims(path: &Path) -> Result<Claims, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    toml::from_str(&text).map_err(|e| {
        Error::Config(format!(
            "{}: {}",
            path.display(),
            e.to_string().lines().next().unwrap_or("")
        ))
    })
}

/// `x` to three significant digits (scientific notation outside 1e-3 .. 1e4).
pub fn sig(x: f64) -> String {
    sig_n(x, 3)
}

/// `x` to `n` significant digits (scientific notation outside 1e-3 .. 1e4).
pub fn sig_n(x: f64, n: usize) -> String {
    if !x.is_finite() {
        return "none".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor();
    if !(-3.0..4.0).contains(&e) {
        return format!("{x:.*e}", n - 1);
    }
    format!("{x:.*}", (n as f64 - 1.0 - e).max(0.0) as usize)
}

/// `a` or `a .. b`, the range of `v`.
fn span(v: &[f64]) -> String {
    let (a, b) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if v.is_empty() {
        "-".into()
    } else if sig(a) == sig(b) {
        sig(a)
    } else {
        format!("{} .. {}", sig(a), sig(b))
    }
}

/// The strains where the paired difference up - down of a hysteresis loop exceeds `k`
/// standard errors, among those with a standard error.
pub struct Loops {
    /// Strains with a standard error (two or more realisations).
    pub strains: usize,
    /// The strains beyond `k` standard errors.
    pub at: Vec<f64>,
    /// The largest paired difference with a standard error, and that error.
    pub largest: Paired,
    pub largest_se: f64,
}

impl Loops {
    /// `None` where no paired difference has a finite standard error.
    pub fn find(paired: &[Paired], k: f64) -> Option<Loops> {
        let with_se: Vec<(&Paired, f64)> = paired
            .iter()
            .filter_map(|p| Some((p, p.se.filter(|s| s.is_finite())?)))
            .collect();
        let (largest, largest_se) = with_se
            .iter()
            .max_by(|a, b| a.0.mean.total_cmp(&b.0.mean))
            .map(|&(p, se)| (*p, se))?;
        let at = with_se
            .iter()
            .filter(|(p, se)| p.mean > k * se)
            .map(|(p, _)| p.gamma)
            .collect();
        Some(Loops {
            strains: with_se.len(),
            at,
            largest,
            largest_se,
        })
    }

    /// Whether the number of strains with a loop lies within the tolerance `tol`.
    pub fn within(&self, tol: [f64; 2]) -> bool {
        let n = self.at.len() as f64;
        n >= tol[0] && n <= tol[1]
    }

    /// One line: how many strains show a loop, where, and the largest difference.
    pub fn text(&self, k: f64) -> String {
        format!(
            "up - down exceeds {k} standard errors at {} of {} strains{}; largest {} +- {} at gamma {}",
            self.at.len(),
            self.strains,
            if self.at.is_empty() {
                String::new()
            } else {
                format!(" (gamma {})", span(&self.at))
            },
            sig(self.largest.mean),
            sig(self.largest_se),
            self.largest.gamma
        )
    }
}

/// Grades one value against tolerance `t` (see [`VERDICTS`]).
pub fn grade(m: &Measured, t: [f64; 2]) -> Verdict {
    let Some(x) = m.value.filter(|x| x.is_finite()) else {
        return Verdict::Differs;
    };
    let u = m.uncertainty.filter(|u| u.is_finite()).unwrap_or(0.0).abs();
    let inside = x >= t[0] && x <= t[1];
    let overlaps = x + u >= t[0] && x - u <= t[1];
    if inside && 2.0 * u <= t[1] - t[0] {
        Verdict::Reproduced
    } else if overlaps {
        Verdict::Consistent
    } else {
        Verdict::Differs
    }
}

impl Measurement {
    /// A measurement graded value by value against the tolerance.
    fn values(values: Vec<Measured>) -> Self {
        let text = values
            .iter()
            .map(|m| {
                let v = m.value.map_or("none".into(), sig);
                match m.uncertainty {
                    Some(u) => format!("{v} +- {} ({})", sig(u), m.label),
                    None => format!("{v} ({})", m.label),
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        let vars = values
            .iter()
            .flat_map(|m| {
                let mut v = vec![(m.key.clone(), m.value.map_or("none".into(), sig))];
                if let Some(u) = m.uncertainty {
                    v.push((format!("{}_u", m.key), sig(u)));
                }
                v
            })
            .collect();
        Measurement {
            text,
            outcome: Outcome::Values(values),
            vars,
        }
    }

    fn holds(text: String, ok: bool) -> Self {
        Measurement {
            text,
            outcome: Outcome::Holds(ok),
            vars: BTreeMap::new(),
        }
    }

    fn with(mut self, key: &str, value: impl Into<String>) -> Self {
        self.vars.insert(key.into(), value.into());
        self
    }

    /// The verdict of this measurement under claim `c`'s tolerance.
    pub fn verdict(&self, c: &Claim) -> Verdict {
        match &self.outcome {
            Outcome::Holds(true) => Verdict::Reproduced,
            Outcome::Holds(false) => Verdict::Differs,
            Outcome::Graded(v) => *v,
            Outcome::Values(v) => v
                .iter()
                .map(|m| grade(m, c.tol()))
                .max()
                .unwrap_or(Verdict::NotComputed),
        }
    }
}

/// Fills `{name}` in `template` from `vars` (and `{measured}` with the measurement's text);
/// `Err` names a placeholder the measurement does not provide.
pub fn fill(template: &str, m: &Measurement) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = template;
    while let Some(i) = rest.find('{') {
        out.push_str(&rest[..i]);
        let j = rest[i..]
            .find('}')
            .ok_or_else(|| format!("unclosed {{ in `{template}`"))?;
        let name = &rest[i + 1..i + j];
        match (name, m.vars.get(name)) {
            ("measured", _) => out.push_str(&m.text),
            (_, Some(v)) => out.push_str(v),
            (_, None) => return Err(format!("{{{name}}} is not a number of its measurement")),
        }
        rest = &rest[i + j + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// Label and key of a density: `eta 47`, `eta47`.
fn eta_label(prefix: &str, eta: f64) -> (String, String) {
    (format!("{prefix} {eta}"), format!("eta{eta}"))
}

/// The onset brackets of one kick, every lower end present.
fn brackets(o: &Onset) -> Result<Vec<(f64, Option<f64>)>, String> {
    let b: Vec<(f64, Option<f64>)> = o
        .brackets_over_plate
        .iter()
        .map(|&(lo, hi)| Some((lo.filter(|x| x.is_finite())?, hi.filter(|x| x.is_finite()))))
        .collect::<Option<_>>()
        .ok_or("an onset bracket without its lower end")?;
    if b.is_empty() {
        return Err("no onset brackets".into());
    }
    Ok(b)
}

/// A measurement graded value by value, one value per item; `Err` (`no {what}`) when there
/// are no items.
fn each<T>(
    items: impl IntoIterator<Item = T>,
    what: &str,
    value: impl FnMut(T) -> Measured,
) -> Result<Measurement, String> {
    let v: Vec<Measured> = items.into_iter().map(value).collect();
    if v.is_empty() {
        Err(format!("no {what}"))
    } else {
        Ok(Measurement::values(v))
    }
}

/// A measurement the arm grades itself.
fn graded(text: String, v: Verdict) -> Measurement {
    Measurement {
        text,
        outcome: Outcome::Graded(v),
        vars: BTreeMap::new(),
    }
}

fn unknown(c: &Claim) -> String {
    format!(
        "no measurement is implemented for claim id `{}` on figure {}",
        c.id, c.figure
    )
}

/// The measurement of claim `c` on its figure's headline `h`. `Err` says what is missing.
pub fn measure(c: &Claim, h: &Headline) -> Result<Measurement, String> {
    match h {
        Headline::Snapshots(h) => snapshots(c, h),
        Headline::CriticalShear(h) => critical_shear(c, h),
        Headline::Hysteresis(h) => hysteresis(c, h),
        Headline::EnergyRatio(h) => energy_ratio(c, h),
        Headline::CollapseRegular(h) => collapse_regular(c, h),
        Headline::CollapseRandom(h) => collapse_random(c, h),
        Headline::Crossover(h) => crossover(c, h),
        Headline::CgReplay(h) => crate::verify_replay::measure(c, h),
        Headline::Barrier(h) => barrier(c, h),
        // No claim reads the kick scan yet.
        Headline::KickScan(_) => Err(unknown(c)),
    }
}

/// Fig. 1: the fitted mode, its amplitude and how well the 45-degree mode describes `z`.
fn snapshots(c: &Claim, h: &Snapshots) -> Result<Measurement, String> {
    let s = &h.snapshots;
    let tol = c.tol();
    let m = match c.id.as_str() {
        "wrinkles_45" => {
            if s.is_empty() {
                return Err("no snapshots".into());
            }
            let ratio = c.criterion("r2_plus_over_minus_max")?;
            let ok = s.iter().all(|s| {
                s.r2_minus >= tol[0] && s.r2_minus <= tol[1] && s.r2_plus <= ratio * s.r2_minus
            });
            let text = s
                .iter()
                .map(|s| {
                    format!(
                        "R2- {}, R2+ {} at gamma {}",
                        sig(s.r2_minus),
                        sig(s.r2_plus),
                        s.gamma
                    )
                })
                .collect::<Vec<_>>()
                .join("; ");
            return Ok(Measurement::holds(text, ok));
        }
        _ if s.len() < 2 && ["fig1_mode", "amplitude_grows"].contains(&c.id.as_str()) => {
            return Err("fewer than two snapshots".into())
        }
        "fig1_mode" => Measurement::values(
            s.iter()
                .enumerate()
                .map(|(i, s)| Measured {
                    label: format!("gamma {}; eq. (2) gives n = {}", s.gamma, s.mode_eq2),
                    key: format!("n_{i}"),
                    value: Some(f64::from(s.mode_n)),
                    uncertainty: None,
                })
                .collect(),
        ),
        "amplitude_grows" => {
            let text = s
                .iter()
                .map(|s| format!("A {} at gamma {}", sig(s.amplitude), s.gamma))
                .collect::<Vec<_>>()
                .join(", ");
            Measurement::holds(text, s.windows(2).all(|w| w[1].amplitude > w[0].amplitude))
        }
        _ => return Err(unknown(c)),
    };
    // Every snapshot's numbers, for the explanations.
    Ok(s.iter().enumerate().fold(m, |m, (i, s)| {
        m.with(&format!("gamma_{i}"), s.gamma.to_string())
            .with(&format!("n_{i}"), s.mode_n.to_string())
            .with(&format!("n_eq2_{i}"), s.mode_eq2.to_string())
            .with(&format!("lambda_{i}"), sig(s.wavelength))
            .with(&format!("lambda_eq2_{i}"), sig(s.wavelength_eq2))
            .with(&format!("a_{i}"), sig(s.amplitude))
            .with(&format!("r2_{i}"), sig(s.r2_minus))
            .with(&format!("zl_{i}"), sig(s.max_z_over_lambda))
    }))
}

/// Fig. 2(a): exponents and threshold ratios, one value per family of the claim's kind.
fn critical_shear(c: &Claim, h: &CriticalShear) -> Result<Measurement, String> {
    let triangular = |f: &&Family| f.kind == NetworkKind::Triangular;
    let random = |f: &&Family| f.kind == NetworkKind::Random;
    let value = |prefix: &str, f: &Family, (value, uncertainty)| {
        let (label, key) = eta_label(prefix, f.eta);
        Measured {
            label,
            key,
            value,
            uncertainty,
        }
    };
    let fams = h.families.iter();
    match c.id.as_str() {
        "alpha_random" => each(fams.filter(random), "families", |f| {
            value("eta", f, (f.alpha, f.alpha_se))
        }),
        "alpha_regular" | "alpha_plate" => each(fams.filter(triangular), "families", |f| {
            value("eta", f, (f.alpha, f.alpha_se))
        }),
        "regular_eq1" => each(fams.filter(triangular), "triangular families", |f| {
            value("eta'", f, (f.ratio_to_eq1.0, None))
        }),
        "exact_vs_plate" => each(fams.filter(triangular), "triangular families", |f| {
            value("eta'", f, (f.ratio_hessian_to_plate.0, None))
        }),
        _ => Err(unknown(c)),
    }
}

/// Fig. 2(b): the onset under random kicks, the hysteresis loop and preconditioning.
fn hysteresis(c: &Claim, h: &Hysteresis) -> Result<Measurement, String> {
    let tol = c.tol();
    match c.id.as_str() {
        "random_later" => {
            // Each realisation's bracket (last flat, first wrinkled strain] / plate threshold,
            // for the smallest kick: later is certain when every lower end reaches the
            // tolerance's lower bound; an upper end must exist and lie below its upper bound.
            let o = h.onset.first().ok_or("no onset sweeps")?;
            let b = brackets(o)?;
            let lo: Vec<f64> = b.iter().map(|x| x.0).collect();
            let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
            let flat = b.len() - hi.len();
            let mut text = format!(
                "gamma_c,r / gamma_c,plate in ({}, {}] for {} realisations (last flat, first wrinkled strain; eps {:e})",
                span(&lo),
                span(&hi),
                hi.len(),
                o.eps
            );
            if flat > 0 {
                text += &format!(", {flat} flat over the whole grid");
            }
            let ok =
                flat == 0 && lo.iter().all(|&x| x >= tol[0]) && hi.iter().all(|&x| x <= tol[1]);
            Ok(Measurement::holds(text, ok))
        }
        "larger_kick_earlier" => {
            // The mean upper end of the brackets must fall as the kick grows.
            let mut means = Vec::new();
            for o in &h.onset {
                let b = brackets(o)?;
                let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
                if hi.len() < b.len() {
                    return Ok(Measurement::holds(
                        format!("eps {:e}: not every realisation wrinkled", o.eps),
                        false,
                    ));
                }
                means.push((o.eps, crate::scene::stats::mean_std(&hi).0));
            }
            if means.len() < 2 {
                return Err("fewer than two kick sizes".into());
            }
            let ok = means.windows(2).all(|w| w[1].1 < w[0].1);
            let text: Vec<String> = means
                .iter()
                .map(|(e, m)| {
                    format!(
                        "eps {e:e}: mean first wrinkled strain {} gamma_c,plate",
                        sig(*m)
                    )
                })
                .collect();
            Ok(Measurement::holds(text.join("; "), ok))
        }
        "hysteresis" => {
            let k = c.criterion("standard_errors")?;
            let Some(l) = Loops::find(&h.paired, k) else {
                return Err(if h.paired.is_empty() {
                    "no paired differences up - down in fig2b_hysteresis (rerun the figure)".into()
                } else {
                    "one realisation: no standard error of the paired difference".into()
                });
            };
            let v = if l.within(tol) {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            };
            Ok(graded(l.text(k), v)
                .with("largest", sig(l.largest.mean))
                .with("largest_se", sig(l.largest_se))
                .with("largest_gamma", l.largest.gamma.to_string())
                .with("loops", l.at.len().to_string())
                .with("realisations", h.realisations.to_string()))
        }
        "preconditioned_lower" => {
            if h.preconditioned.is_empty() {
                return Err("no preconditioned sweeps".into());
            }
            let ok = h.preconditioned.iter().all(|p| {
                p.fraction_lower_than_up >= tol[0]
                    && p.fraction_lower_than_up <= tol[1]
                    && p.lower_at_highest_strain == Some(true)
            });
            let text = h
                .preconditioned
                .iter()
                .map(|p| {
                    format!(
                        "lower at {} of the strains, {} at the highest (gamma_0 {})",
                        sig(p.fraction_lower_than_up),
                        match p.lower_at_highest_strain {
                            Some(true) => "lower",
                            Some(false) => "not lower",
                            None => "unknown",
                        },
                        p.gamma0
                    )
                })
                .collect::<Vec<_>>()
                .join("; ");
            Ok(Measurement::holds(text, ok))
        }
        _ => Err(unknown(c)),
    }
}

/// Fig. 2(c): the energy gain, its order in density, its decay, and the moduli.
fn energy_ratio(c: &Claim, h: &EnergyRatio) -> Result<Measurement, String> {
    // Standard error of the maximal gain: none from one realisation.
    let se = |d: &Density| {
        d.max_gain_spread
            .filter(|_| d.realisations >= 2)
            .map(|s| s / (d.realisations as f64).sqrt())
    };
    let at = |g: Option<f64>| g.map_or("?".into(), |g| g.to_string());
    match c.id.as_str() {
        "max_gain" | "ratio_to_one" | "moduli" => each(&h.densities, "densities", |d| {
            let (label, key) = eta_label("eta", d.eta);
            let (label, value, uncertainty) = match c.id.as_str() {
                "max_gain" => (
                    format!("{label} at gamma {}", at(d.gamma_of_max_gain)),
                    d.max_gain,
                    se(d),
                ),
                "ratio_to_one" => (
                    format!("{label} at gamma {}", at(d.gamma_last)),
                    d.ratio_at_last_strain,
                    None,
                ),
                _ => (format!("{label}: G/G_affine"), d.shear_modulus_ratio, None),
            };
            Measured {
                label,
                key,
                value,
                uncertainty,
            }
        }),
        "denser_gain_more" => {
            // One realisation has no standard error: NaN, which no comparison meets.
            let g: Vec<(f64, f64, f64)> = h
                .densities
                .iter()
                .map(|d| {
                    (
                        d.eta,
                        d.max_gain.unwrap_or(f64::NAN),
                        se(d).unwrap_or(f64::NAN),
                    )
                })
                .collect();
            if g.len() < 2 {
                return Err("fewer than two densities".into());
            }
            let grows = g.windows(2).all(|w| w[1].1 > w[0].1);
            let within = g
                .windows(2)
                .all(|w| w[0].1 - w[1].1 <= w[0].2.hypot(w[1].2));
            let v = if grows {
                Verdict::Reproduced
            } else if within {
                Verdict::Consistent
            } else {
                Verdict::Differs
            };
            // Strains at which every density's mean curve lies below the next sparser one's.
            let strains: Vec<f64> = h.densities[0].curve.iter().map(|p| p.0).collect();
            let ordered = strains
                .iter()
                .filter(|&&s| {
                    let at: Vec<Option<f64>> = h
                        .densities
                        .iter()
                        .map(|d| d.curve.iter().find(|p| p.0 == s).map(|p| p.1))
                        .collect();
                    at.windows(2)
                        .all(|w| matches!(w, [Some(a), Some(b)] if b < a))
                })
                .count();
            let text = g
                .iter()
                .map(|(eta, m, se)| format!("{} +- {} (eta {eta})", sig(*m), sig(*se)))
                .collect::<Vec<_>>()
                .join(", ");
            let text = format!(
                "gains {text}; mean E_wr/E_pl ordered by density at {ordered} of {} strains",
                strains.len()
            );
            Ok(graded(text, v)
                .with("ordered", ordered.to_string())
                .with("strains", strains.len().to_string()))
        }
        _ => Err(unknown(c)),
    }
}

/// Fig. 3(a): wavelengths against eq. (2), the collapse maximum and the range of `xi`.
fn collapse_regular(c: &Claim, h: &CollapseRegular) -> Result<Measurement, String> {
    let one = |label: String, key: &str, value, uncertainty| Measured {
        label,
        key: key.into(),
        value,
        uncertainty,
    };
    match c.id.as_str() {
        "wavelength_eq2" => {
            if h.modes_total == 0 {
                return Err("no wrinkled states".into());
            }
            let f = h.modes_within_one_of_eq2 as f64 / h.modes_total as f64;
            let label = format!("{} of {} states", h.modes_within_one_of_eq2, h.modes_total);
            Ok(Measurement::values(vec![one(
                label,
                "fraction",
                Some(f),
                None,
            )]))
        }
        "collapse_max" => {
            let n = h.curves_with_interior_maximum;
            if n == 0 {
                return Err("no curve with an interior maximum".into());
            }
            let spread = h.sqrt_gamma_t_max_spread.unwrap_or(f64::NAN);
            Ok(Measurement::values(vec![one(
                format!("{n} curves with an interior maximum"),
                "mean",
                h.sqrt_gamma_t_max_mean,
                Some(spread / (n as f64).sqrt()),
            )])
            .with("spread", sig(spread))
            .with("curves", n.to_string()))
        }
        "xi_range" => {
            let (a, b) = (
                h.xi_range.0.ok_or("no xi range")?,
                h.xi_range.1.ok_or("no xi range")?,
            );
            Ok(Measurement::values(vec![
                one("smallest".into(), "lo", Some(a), None),
                one("largest".into(), "hi", Some(b), None),
            ])
            .with("lo_x4", sig(4.0 * a))
            .with("hi_x4", sig(4.0 * b)))
        }
        _ => Err(unknown(c)),
    }
}

/// Fig. 3(b): how far apart the preconditioned amplitudes stay.
fn collapse_random(c: &Claim, h: &CollapseRandom) -> Result<Measurement, String> {
    match c.id.as_str() {
        "precondition_no_collapse" => Ok(Measurement::values(vec![Measured {
            label: "largest relative spread".into(),
            key: "spread".into(),
            value: Some(h.max_relative_spread_between_gamma0),
            uncertainty: None,
        }])),
        _ => Err(unknown(c)),
    }
}

/// Supplement: where the wrinkled network bends less than the planar one, per density.
fn crossover(c: &Claim, h: &Crossover) -> Result<Measurement, String> {
    match c.id.as_str() {
        "stretching_dominated" => each(&h.densities, "densities", |d| {
            let (label, key) = eta_label("eta", d.eta);
            Measured {
                label,
                key,
                value: d.fraction_wrinkled_less_bending,
                uncertainty: None,
            }
        }),
        _ => Err(unknown(c)),
    }
}

/// Fig. B: a window below the planar state's instability where the wrinkled state is still a
/// minimum, the precondition of any barrier between the two.
fn barrier(c: &Claim, h: &Barrier) -> Result<Measurement, String> {
    match c.id.as_str() {
        "barrier" => {
            let steps = c.criterion("grid_steps")?;
            if h.realisations.is_empty() {
                return Err("no realisation has its threshold and both sweeps".into());
            }
            let mut parts = Vec::new();
            let (mut widest, mut zeros, mut ups) = (f64::NEG_INFINITY, Vec::new(), Vec::new());
            for b in &h.realisations {
                let low = b.lowest_wrinkled.map_or("never".into(), |g| {
                    format!("{} gamma_c", sig(g / b.gamma_c))
                });
                let flat = b.highest_flat.map_or("never".into(), |g| {
                    format!("{} gamma_c", sig(g / b.gamma_c))
                });
                let zero = match (b.a2_zero_over_gamma_c, b.a2_zero_se) {
                    (Some(z), Some(se)) => {
                        zeros.push(z);
                        format!("{} +- {}", sig(z), sig(se))
                    }
                    _ => "none".into(),
                };
                let up = b.first_wrinkled_up.map(|g| g / b.gamma_c);
                ups.extend(up);
                parts.push(format!(
                    "seed {} (gamma_c {}): up-sweep out of plane from {} gamma_c; down out of plane to {low}, flat from {flat}, A^2 -> 0 at {zero} gamma_c",
                    b.seed,
                    sig(b.gamma_c),
                    up.map_or("never".into(), sig),
                ));
                // Out of plane down to the grid's end counts as the widest window it can show.
                widest = widest.max(b.window_steps.unwrap_or(f64::NEG_INFINITY));
            }
            let window = widest > steps;
            let text = format!(
                "{}; widest window {} grid steps of {} below gamma_c",
                parts.join("; "),
                sig(widest),
                sig(h.down_step)
            );
            let m = if window {
                // A window exists, but its barrier needs a path method this figure lacks.
                graded(
                    format!("{text}; the barrier across the window is not measured"),
                    Verdict::NotComputed,
                )
            } else {
                Measurement::holds(text, false)
            };
            Ok(m.with("widest_steps", sig(widest))
                .with("zeros", span(&zeros))
                .with("ups", span(&ups))
                .with("realisations", h.realisations.len().to_string()))
        }
        _ => Err(unknown(c)),
    }
}

/// The report of one preset: the verdicts, the Markdown report and the README's results
/// table.
#[derive(Debug)]
pub struct Report {
    pub checked: Vec<Checked>,
    pub markdown: String,
    pub readme_block: String,
}

/// A figure's JSON, if it was run.
fn load_record(dir: &Path, figure: &str) -> Result<Option<Record>, Error> {
    let p = dir.join(format!("{figure}.json"));
    match std::fs::read_to_string(&p) {
        Ok(t) => Ok(Some(
            serde_json::from_str::<Record>(&t).map_err(|e| Error::read(&p, e))?,
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::read(&p, e)),
    }
}

/// Checks every claim against `figures/<preset>/*.json` in `fig_dir`; returns the verdicts
/// and the Markdown report.
pub fn verify(
    claims: &Claims,
    fig_dir: &Path,
    preset: &str,
    image_prefix: &str,
) -> Result<(Vec<Checked>, String), Error> {
    let r = report(claims, fig_dir, preset, image_prefix)?;
    Ok((r.checked, r.markdown))
}

/// As [`verify`], with the README's results table.
pub fn report(
    claims: &Claims,
    fig_dir: &Path,
    preset: &str,
    image_prefix: &str,
) -> Result<Report, Error> {
    let mut figs: Vec<(String, Option<Record>)> = Vec::new();
    for c in &claims.claim {
        if !figs.iter().any(|(n, _)| *n == c.figure) {
            figs.push((c.figure.clone(), load_record(fig_dir, &c.figure)?));
        }
    }
    // A figure computed under another model version than this code's still says what it
    // measured, but not what the current model gives: every number from it carries its version.
    let current = crate::io::cache::MODEL_VERSION;
    let stale: Vec<(String, String)> = figs
        .iter()
        .filter_map(|(n, v)| v.as_ref().map(|v| (n.clone(), v.model_version.clone())))
        .filter(|(_, m)| m != current)
        .collect();
    let mut notes = String::new();
    let mut checked = Vec::new();
    for c in &claims.claim {
        let fig = figs
            .iter()
            .find(|(n, _)| *n == c.figure)
            .and_then(|(_, v)| v.as_ref());
        let measured =
            fig.map(|f| Headline::parse(&c.figure, &f.headline).and_then(|h| measure(c, &h)));
        let (verdict, text) = match &measured {
            None => (
                Verdict::NotComputed,
                format!("{} not run for preset {preset}", c.figure),
            ),
            Some(Ok(m)) if !c.presets.iter().any(|p| p == preset) => (
                Verdict::NotComputed,
                format!(
                    "needs preset {} (this preset measures {})",
                    c.presets.join("/"),
                    m.text
                ),
            ),
            Some(Ok(m)) => (m.verdict(c), m.text.clone()),
            Some(Err(e)) => (Verdict::NotComputed, e.clone()),
        };
        let text = match stale.iter().find(|(n, _)| *n == c.figure) {
            Some((_, m)) if verdict != Verdict::NotComputed => {
                format!("{text} [model `{m}`, not the current `{current}`]")
            }
            _ => text,
        };
        if matches!(verdict, Verdict::Differs | Verdict::Consistent) {
            let why = match (&c.explanation, &measured) {
                (Some(t), Some(Ok(m))) => fill(t, m)
                    .map_err(|e| Error::Config(format!("claims.toml, claim {}: {e}", c.id)))?,
                _ => "open question: no explanation yet.".into(),
            };
            let _ = writeln!(notes, "- **{}** ({}): {why}", c.id, verdict.label());
        }
        checked.push(Checked {
            id: c.id.clone(),
            verdict,
            reproduced: text,
            must_hold: c.must_hold,
        });
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Reproduction report ({preset} preset)\n");
    let _ = writeln!(
        md,
        "Written by `wrinkling verify --preset {preset}` from the figures' JSON in `{}` and \
         `paper/claims.toml`. Every tolerance is the paper's stated precision, or the precision \
         its figure can be read to, fixed before our number was known; its reason is in the \
         table. Verdicts: {VERDICTS}\n",
        fig_dir.display()
    );
    let count = |v: Verdict| checked.iter().filter(|c| c.verdict == v).count();
    let _ = writeln!(
        md,
        "{} claims: {} reproduced, {} consistent, {} differ, {} not computed.\n",
        checked.len(),
        count(Verdict::Reproduced),
        count(Verdict::Consistent),
        count(Verdict::Differs),
        count(Verdict::NotComputed)
    );
    if !stale.is_empty() {
        let list: Vec<String> = stale.iter().map(|(n, m)| format!("{n} (`{m}`)")).collect();
        let _ = writeln!(
            md,
            "Computed under an older model than the code's (`{current}`), so their verdicts are \
             marked and are not evidence for the current model until rerun: {}.\n",
            list.join(", ")
        );
    }
    let _ = writeln!(
        md,
        "| claim | source | published | reproduced | tolerance | verdict |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (c, k) in claims.claim.iter().zip(&checked) {
        let _ = writeln!(
            md,
            "| **{}**{}: {} | {} | {} | {} | {} | {} |",
            c.id,
            if c.must_hold { " (must hold)" } else { "" },
            c.statement,
            c.source,
            c.published,
            k.reproduced,
            tolerance_text(c),
            k.verdict.label()
        );
    }
    if !notes.is_empty() {
        let _ = writeln!(md, "\n## Where we differ, and why\n\n{notes}");
    }
    let _ = writeln!(md, "\n## Figures and what they cost\n");
    let _ = writeln!(
        md,
        "| figure | model | wall time (s) | tasks | cached | computed | minimiser time (s) | evaluations | minimiser time of all its data (s) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for (name, v) in &figs {
        match v {
            Some(v) => {
                let c = &v.cost;
                let _ = writeln!(
                    md,
                    "| {name} | {} | {:.1} | {} | {} | {} | {:.1} | {} | {:.1} |",
                    v.model_version,
                    c.wall_seconds,
                    c.tasks,
                    c.cache_hits,
                    c.computed,
                    c.solver_seconds,
                    c.evaluations,
                    c.data_solver_seconds
                );
            }
            None => {
                let _ = writeln!(md, "| {name} | | not run | | | | | | |");
            }
        }
    }
    for (name, v) in &figs {
        if v.is_some() {
            let _ = writeln!(md, "\n### {name}\n\n![{name}]({image_prefix}{name}.svg)");
        }
    }
    let readme_block = results_block(claims, &checked, &figs, preset);
    Ok(Report {
        checked,
        markdown: md,
        readme_block,
    })
}

fn tolerance_text(c: &Claim) -> String {
    let t = c.tolerance.map(|t| format!("[{}, {}]", t[0], t[1]));
    match (t, &c.tolerance_reason) {
        (Some(t), Some(r)) => format!("{t}: {r}"),
        (Some(t), None) => t,
        (None, Some(r)) => r.clone(),
        (None, None) => "qualitative".into(),
    }
}

/// The README's results table: per figure what it shows, each claim's headline against the
/// paper, the verdicts and what the figure cost.
fn results_block(
    claims: &Claims,
    checked: &[Checked],
    figs: &[(String, Option<Record>)],
    preset: &str,
) -> String {
    let mut s = String::new();
    let count = |v: Verdict| checked.iter().filter(|c| c.verdict == v).count();
    let _ = writeln!(
        s,
        "Generated by `wrinkling verify --preset {preset}` (do not edit by hand; what each \
         verdict means: paper/REPORT.md). {} claims: {} reproduced, {} consistent, {} differ, \
         {} not computed.\n",
        checked.len(),
        count(Verdict::Reproduced),
        count(Verdict::Consistent),
        count(Verdict::Differs),
        count(Verdict::NotComputed)
    );
    let _ = writeln!(
        s,
        "| figure | what it shows | headline (ours vs paper) | verdict | cost |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (name, rec) in figs {
        let shows = claims
            .figure
            .iter()
            .find(|f| f.name == *name)
            .map_or("", |f| f.shows.as_str());
        let mine: Vec<(&Claim, &Checked)> = claims
            .claim
            .iter()
            .zip(checked)
            .filter(|(c, _)| c.figure == *name)
            .collect();
        let heads = mine
            .iter()
            .map(|(c, k)| format!("**{}**: {} vs {}", c.id, brief(&k.reproduced), c.published))
            .collect::<Vec<_>>()
            .join("<br>");
        let verdicts = mine
            .iter()
            .map(|(c, k)| format!("{}: {}", c.id, k.verdict.label()))
            .collect::<Vec<_>>()
            .join("<br>");
        let cost = rec.as_ref().map_or("not run".into(), |r| {
            format!(
                "{:.0} minimiser seconds, {} factorisations for its data ({})",
                r.cost.data_solver_seconds, r.cost.data_factorizations, r.model_version
            )
        });
        let _ = writeln!(s, "| {name} | {shows} | {heads} | {verdicts} | {cost} |");
    }
    s
}

/// A measurement cut to about [`BRIEF`] characters at a `; ` for the README table (the report
/// has it in full), keeping a closing `reproduced by: ...`.
fn brief(text: &str) -> String {
    let (body, tail) = match text.rfind("; reproduced by: ") {
        Some(i) => text.split_at(i),
        None => (text, ""),
    };
    if body.len() <= BRIEF {
        return text.into();
    }
    let end = (0..=BRIEF)
        .rev()
        .find(|&i| body.is_char_boundary(i))
        .unwrap_or(0);
    let cut = body[..end].rfind("; ").unwrap_or(end);
    format!("{}; ... (in full in the report){tail}", &body[..cut])
}

/// Length of a measurement in the README table.
const BRIEF: usize = 240;

/// The README markers between which [`Report::readme_block`] goes.
pub const RESULTS_BEGIN: &str = "<!-- results:begin -->";
pub const RESULTS_END: &str = "<!-- results:end -->";

/// `readme` with the text between the results markers replaced by `block`; `Err` when the
/// markers are missing or out of order.
pub fn replace_results(readme: &str, block: &str) -> Result<String, Error> {
    let (Some(a), Some(b)) = (readme.find(RESULTS_BEGIN), readme.find(RESULTS_END)) else {
        return Err(Error::Config(format!(
            "README: no {RESULTS_BEGIN} ... {RESULTS_END} block"
        )));
    };
    if b < a {
        return Err(Error::Config(format!(
            "README: {RESULTS_END} before {RESULTS_BEGIN}"
        )));
    }
    let head = &readme[..a + RESULTS_BEGIN.len()];
    Ok(format!("{head}\n{block}{}", &readme[b..]))
}

/// Rewrites the results block of the README at `path` (atomically).
pub fn update_readme(path: &Path, block: &str) -> Result<(), Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    let new = replace_results(&text, block)?;
    if new != text {
        crate::io::write_atomic(path, new.as_bytes())?;
    }
    Ok(())
}

/// Where the report of `preset` goes by default, and the image path prefix from there.
pub fn default_report(preset: &str) -> (PathBuf, String) {
    if preset == "paper" {
        (PathBuf::from("paper/REPORT.md"), "../figures/paper/".into())
    } else {
        (
            PathBuf::from(format!("figures/{preset}/REPORT.md")),
            String::new(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn claim(id: &str, figure: &str, tolerance: Option<[f64; 2]>) -> Claim {
        Claim {
            id: id.into(),
            statement: String::new(),
            source: String::new(),
            published: String::new(),
            figure: figure.into(),
            measure: String::new(),
            tolerance,
            tolerance_reason: None,
            criteria: BTreeMap::new(),
            presets: vec!["quick".into()],
            must_hold: false,
            explanation: None,
        }
    }

    fn hysteresis(v: serde_json::Value) -> Headline {
        Headline::parse("fig2b_hysteresis", &v).unwrap()
    }

    #[test]
    fn a_long_measurement_is_cut_at_a_separator_keeping_its_verdict_summary() {
        let long = format!("{}; reproduced by: none", vec!["m 0.123"; 80].join("; "));
        let b = brief(&long);
        assert!(b.len() < 300, "{b}");
        assert!(
            b.ends_with("; ... (in full in the report); reproduced by: none"),
            "{b}"
        );
        assert!(b.starts_with("m 0.123; m 0.123"));
        assert_eq!(brief("short; reproduced by: x"), "short; reproduced by: x");
    }

    #[test]
    fn grades_follow_the_tolerance_and_the_uncertainty() {
        let m = |x: f64, u: Option<f64>| Measured {
            label: String::new(),
            key: String::new(),
            value: Some(x),
            uncertainty: u,
        };
        let t = [1.925, 1.975];
        assert_eq!(grade(&m(1.95, Some(0.01)), t), Verdict::Reproduced);
        assert_eq!(grade(&m(1.95, None), t), Verdict::Reproduced);
        // inside, but our error bar is wider than the tolerance: a weak test
        assert_eq!(grade(&m(1.95, Some(0.05)), t), Verdict::Consistent);
        // outside, within one uncertainty
        assert_eq!(grade(&m(1.98, Some(0.01)), t), Verdict::Consistent);
        assert_eq!(grade(&m(2.0003, Some(0.0001)), t), Verdict::Differs);
        assert_eq!(grade(&m(f64::NAN, None), t), Verdict::Differs);
        assert_eq!(grade(&m(3.0, None), [3.0, 3.0]), Verdict::Reproduced);
    }

    #[test]
    fn explanations_take_their_numbers_from_the_measurement() {
        let m = Measurement::values(vec![Measured {
            label: "eta 47".into(),
            key: "eta47".into(),
            value: Some(0.23456),
            uncertainty: Some(0.0234),
        }]);
        assert_eq!(
            fill("gain {eta47} +- {eta47_u}; all: {measured}", &m).unwrap(),
            "gain 0.235 +- 0.0234; all: 0.235 +- 0.0234 (eta 47)"
        );
        let e = fill("gain {eta54}", &m).unwrap_err();
        assert!(e.contains("{eta54}"), "{e}");
    }

    /// A loop counts where the paired difference exceeds `standard_errors` standard errors;
    /// one realisation cannot decide it.
    #[test]
    fn hysteresis_needs_a_paired_difference_beyond_its_standard_error() {
        let mut c = claim("hysteresis", "fig2b_hysteresis", Some([1.0, f64::INFINITY]));
        c.criteria.insert("standard_errors".into(), 1.0);
        let h = |paired: serde_json::Value| {
            hysteresis(serde_json::json!({
                "realisations": 3, "onset": [], "preconditioned": [], "paired": paired,
            }))
        };
        let no = h(serde_json::json!([
            { "gamma": 0.01, "mean": 0.001, "se": 0.002, "n": 3 },
            { "gamma": 0.02, "mean": -0.01, "se": 0.001, "n": 3 },
        ]));
        let m = measure(&c, &no).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        assert!(m.text.contains("at 0 of 2 strains"), "{}", m.text);
        let yes = h(serde_json::json!([
            { "gamma": 0.01, "mean": 0.003, "se": 0.002, "n": 3 },
        ]));
        let m = measure(&c, &yes).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Reproduced, "{}", m.text);
        c.criteria.insert("standard_errors".into(), 2.0);
        assert_eq!(measure(&c, &yes).unwrap().verdict(&c), Verdict::Differs);
        let one = h(serde_json::json!([{ "gamma": 0.01, "mean": 0.1, "se": null, "n": 1 }]));
        assert!(measure(&c, &one).unwrap_err().contains("one realisation"));
        assert!(measure(&c, &h(serde_json::json!([]))).is_err());
        c.criteria.clear();
        assert!(measure(&c, &yes)
            .unwrap_err()
            .contains("criteria.standard_errors"));
    }

    /// A window needs a wrinkled minimum more than `grid_steps` down-grid steps below the
    /// planar state's threshold; one within a step is the grid's resolution, not a window.
    #[test]
    fn a_barrier_window_must_exceed_the_grid_resolution() {
        let mut c = claim("barrier", "figB_barrier", None);
        c.criteria.insert("grid_steps".into(), 1.0);
        let h = |steps: f64| {
            let gamma_c = 1e-3;
            Headline::parse(
                "figB_barrier",
                &serde_json::json!({
                    "down_step": 5e-5, "flat_z": 1e-6,
                    "realisations": [{
                        "seed": 1, "gamma_c": gamma_c, "first_wrinkled_up": 1.1e-3,
                        "lowest_wrinkled": gamma_c - steps * 5e-5, "highest_flat": 9e-4,
                        "window_steps": steps, "a2_zero_over_gamma_c": 0.99, "a2_zero_se": 0.01,
                    }],
                }),
            )
            .unwrap()
        };
        let m = measure(&c, &h(-0.6)).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        assert!(
            m.text.contains("down out of plane to 1.03 gamma_c"),
            "{}",
            m.text
        );
        assert_eq!(measure(&c, &h(0.9)).unwrap().verdict(&c), Verdict::Differs);
        // A window: the barrier across it is not measured, so the claim is not decided.
        let m = measure(&c, &h(3.0)).unwrap();
        assert_eq!(m.verdict(&c), Verdict::NotComputed, "{}", m.text);
        c.criteria.clear();
        assert!(measure(&c, &h(3.0))
            .unwrap_err()
            .contains("criteria.grid_steps"));
        // A renamed key is a parse error, not a missing window.
        assert!(Headline::parse(
            "figB_barrier",
            &serde_json::json!({ "down_step": 5e-5, "flat_z": 1e-6, "realisations": [{
                "seed": 1, "gamma_c": 1e-3, "first_wrinkled_up": null, "lowest": null,
                "highest_flat": null, "window_steps": null, "a2_zero_over_gamma_c": null,
                "a2_zero_se": null }] }),
        )
        .is_err());
    }

    /// A wrinkling onset is "later" only when the whole grid bracket lies above the plate
    /// threshold; a bracket that straddles it, or a realisation that never wrinkled, is not
    /// evidence. A larger kick must lower the mean onset.
    #[test]
    fn a_later_onset_needs_the_whole_bracket_above_the_plate() {
        let later = claim("random_later", "fig2b_hysteresis", Some([1.0, 100.0]));
        let h = |b: serde_json::Value| {
            hysteresis(serde_json::json!({
                "realisations": 1, "preconditioned": [],
                "onset": [{ "perturb": "random:1e-10", "eps": 1e-10, "brackets_over_plate": b }],
            }))
        };
        let v = |b| {
            let m = measure(&later, &h(b)).unwrap();
            (m.text.clone(), m.verdict(&later))
        };
        let (text, verdict) = v(serde_json::json!([[8.4, 12.6], [8.4, 12.6]]));
        assert_eq!(verdict, Verdict::Reproduced);
        assert_eq!(
            text,
            "gamma_c,r / gamma_c,plate in (8.40, 12.6] for 2 realisations (last flat, first wrinkled strain; eps 1e-10)"
        );
        let (text, verdict) = v(serde_json::json!([[8.4, 12.6], [0.5, 4.0]]));
        assert_eq!(verdict, Verdict::Differs, "{text}");
        assert!(text.contains("(0.500 .. 8.40, 4.00 .. 12.6]"), "{text}");
        assert_eq!(v(serde_json::json!([[50.0, 120.0]])).1, Verdict::Differs);
        let (text, verdict) = v(serde_json::json!([[2.0, 3.0], [12.6, null]]));
        assert_eq!(verdict, Verdict::Differs);
        assert!(text.ends_with("1 flat over the whole grid"), "{text}");
        assert!(measure(&later, &h(serde_json::json!([]))).is_err());
        assert!(measure(&later, &h(serde_json::json!([[null, 1.0]]))).is_err());

        let earlier = claim("larger_kick_earlier", "fig2b_hysteresis", None);
        let two = |a: serde_json::Value, b: serde_json::Value| {
            hysteresis(
                serde_json::json!({ "realisations": 1, "preconditioned": [], "onset": [
                { "perturb": "random:1e-10", "eps": 1e-10, "brackets_over_plate": a },
                { "perturb": "random:1e-6", "eps": 1e-6, "brackets_over_plate": b },
            ] }),
            )
        };
        let m = measure(
            &earlier,
            &two(
                serde_json::json!([[2.0, 3.0], [3.0, 4.0]]),
                serde_json::json!([[1.0, 2.0], [2.0, 3.0]]),
            ),
        )
        .unwrap();
        assert_eq!(m.verdict(&earlier), Verdict::Reproduced, "{}", m.text);
        assert!(
            m.text.contains("eps 1e-6: mean first wrinkled strain 2.50"),
            "{}",
            m.text
        );
        let same = two(
            serde_json::json!([[2.0, 3.0]]),
            serde_json::json!([[2.0, 3.0]]),
        );
        assert_eq!(
            measure(&earlier, &same).unwrap().verdict(&earlier),
            Verdict::Differs,
            "equal onsets are not earlier"
        );
        let flat = two(
            serde_json::json!([[2.0, 3.0]]),
            serde_json::json!([[12.0, null]]),
        );
        assert_eq!(
            measure(&earlier, &flat).unwrap().verdict(&earlier),
            Verdict::Differs
        );
    }

    #[test]
    fn the_results_block_replaces_only_its_markers() {
        let r = format!("a\n{RESULTS_BEGIN}\nold\n{RESULTS_END}\nb\n");
        assert_eq!(
            replace_results(&r, "new\n").unwrap(),
            format!("a\n{RESULTS_BEGIN}\nnew\n{RESULTS_END}\nb\n")
        );
        assert!(replace_results("a\nb\n", "new\n").is_err());
        assert!(replace_results(&format!("{RESULTS_END}{RESULTS_BEGIN}"), "x").is_err());
    }
}
