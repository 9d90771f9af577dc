//! The claims measured on the conjugate-gradient replay (figR_cg_replay): each claim the
//! converged runs do not reproduce is measured again under every method of the replay, by the
//! same rule as the original claim, and graded on the nominal CG point fixed in the figure's
//! configuration. The text lists every method's value and verdict and which methods reproduce
//! the published value, so the report says from computed numbers which method does.
//!
//! All of the replay's measurement is here (with the loop count it alone uses), so that another
//! replay of the minimiser can take its place.

use super::claims::{Claim, ClaimId};
use super::verdict::{grade, holds, sig, span, Measured, Measurement, Outcome, Verdict};
use crate::headlines::{CgReplay, Paired, ReplayMethod};
use std::collections::BTreeMap;

fn label(m: &ReplayMethod) -> String {
    m.label()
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

/// One method's measurement: its text and verdict, or `None` when the method has no data for
/// the claim (e.g. no down-sweeps).
type PerMethod = Option<(String, Verdict)>;

/// The measurement of replay claim `c` (`<original id>_replay`) on `h`.
pub fn measure(c: &Claim, h: &CgReplay) -> Result<Measurement, String> {
    let tol = c.tolerance.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let nominal = h
        .methods
        .get(h.nominal)
        .ok_or("the nominal point is not among the methods")?;
    let per: Vec<PerMethod> = match c.id {
        ClaimId::MaxGainReplay => h
            .methods
            .iter()
            .map(|m| {
                let v: Vec<Measured> = m
                    .densities
                    .iter()
                    .map(|d| Measured {
                        label: format!("eta {}", d.eta),
                        key: format!("eta{}", d.eta),
                        value: d.max_gain,
                        uncertainty: d.max_gain_se,
                    })
                    .collect();
                let verdict = v.iter().map(|x| grade(x, tol)).max()?;
                let text = m
                    .densities
                    .iter()
                    .map(|d| {
                        format!(
                            "{}{} (eta {} at gamma {}; planar E {} above converged)",
                            d.max_gain.map_or("none".into(), sig),
                            d.max_gain_se
                                .map_or(String::new(), |s| format!(" +- {}", sig(s))),
                            d.eta,
                            d.gamma_of_max_gain.map_or("?".into(), |g| g.to_string()),
                            d.planar_excess
                                .map_or("?".into(), |x| format!("{}%", sig(100.0 * x)))
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ");
                Some((text, verdict))
            })
            .collect(),
        ClaimId::RandomLaterReplay => h
            .methods
            .iter()
            .map(|m| {
                let b = &m.onset.brackets_over_plate;
                if b.is_empty() {
                    return None;
                }
                let lo: Vec<f64> = b.iter().map(|x| x.0.unwrap_or(f64::NAN)).collect();
                let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
                let flat = b.len() - hi.len();
                let ok =
                    flat == 0 && lo.iter().all(|&x| x >= tol[0]) && hi.iter().all(|&x| x <= tol[1]);
                let per: Vec<String> = b
                    .iter()
                    .map(|x| match x {
                        (Some(a), Some(c)) => format!("({}, {}]", sig(*a), sig(*c)),
                        (a, _) => format!("flat to {}", a.map_or("?".into(), sig)),
                    })
                    .collect();
                let text = format!(
                    "onset / gamma_c,plate per realisation {}{}",
                    per.join(", "),
                    if flat > 0 {
                        format!(", {flat} of {} flat over the whole grid", b.len())
                    } else {
                        String::new()
                    }
                );
                Some((text, holds(ok)))
            })
            .collect(),
        ClaimId::LargerKickEarlierReplay => h
            .methods
            .iter()
            .map(|m| {
                // The methods of the same minimiser setting, by kick: the mean first wrinkled
                // strain (over the plate threshold; a realisation flat over the whole grid
                // counts as beyond it, +inf) must fall from each kick to the next larger one.
                let mut same: Vec<&ReplayMethod> = h
                    .methods
                    .iter()
                    .filter(|o| {
                        o.solver == m.solver && o.ftol == m.ftol && o.max_iter == m.max_iter
                    })
                    .collect();
                same.sort_by(|a, b| a.eps.total_cmp(&b.eps));
                // Reported once per setting, on its smallest kick.
                if same.len() < 2 || !std::ptr::eq(same[0], m) {
                    return None;
                }
                let means: Vec<(f64, f64)> = same
                    .iter()
                    .map(|o| {
                        let b = &o.onset.brackets_over_plate;
                        let s: f64 = b.iter().map(|x| x.1.unwrap_or(f64::INFINITY)).sum();
                        (o.eps, s / b.len().max(1) as f64)
                    })
                    .collect();
                let ok = means.windows(2).all(|w| w[1].1 < w[0].1);
                let text = means
                    .iter()
                    .map(|(e, x)| {
                        format!(
                            "eps {e:e}: {}",
                            if x.is_finite() {
                                format!("mean first wrinkled strain {} gamma_c,plate", sig(*x))
                            } else {
                                "not every realisation wrinkled on the grid".into()
                            }
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; ");
                Some((text, holds(ok)))
            })
            .collect(),
        ClaimId::HysteresisReplay => {
            let k = c.criterion("standard_errors")?;
            h.methods
                .iter()
                .map(|m| {
                    if m.paired.is_empty() {
                        return None;
                    }
                    // A loop at the wrinkling threshold needs a threshold: where every up-sweep
                    // stays flat over the whole grid, up and down differ only in how far each
                    // unconverged flat state was relaxed.
                    let b = &m.onset.brackets_over_plate;
                    if !b.is_empty() && b.iter().all(|x| x.1.is_none()) {
                        return Some((
                            format!("every up-sweep flat over the whole grid ({} of {}): no wrinkling threshold to loop around", b.len(), b.len()),
                            Verdict::Differs,
                        ));
                    }
                    let Some(l) = Loops::find(&m.paired, k) else {
                        return Some((
                            "one realisation: no standard error of the paired difference".into(),
                            Verdict::NotComputed,
                        ));
                    };
                    Some((l.text(k), holds(l.within(tol))))
                })
                .collect()
        }
        ClaimId::Fig1ModeReplay => h
            .methods
            .iter()
            .map(|m| {
                if m.fig1_modes.is_empty() {
                    return None;
                }
                let v: Vec<Measured> = m
                    .fig1_modes
                    .iter()
                    .map(|&(g, n)| Measured {
                        label: format!("gamma {g}"),
                        key: format!("n_{g}"),
                        value: n.map(f64::from),
                        uncertainty: None,
                    })
                    .collect();
                let verdict = v.iter().map(|x| grade(x, tol)).max()?;
                let text = m
                    .fig1_modes
                    .iter()
                    .map(|&(g, n)| match n {
                        Some(n) => format!("n = {n} at gamma {g}"),
                        None => format!("flat at gamma {g}"),
                    })
                    .collect::<Vec<_>>()
                    .join(", ");
                Some((text, verdict))
            })
            .collect(),
        other => return Err(format!("claim {other} is not measured on the replay")),
    };
    let Some((_, verdict)) = per.get(h.nominal).cloned().flatten() else {
        return Err(format!(
            "the nominal point ({}) has no data for {}",
            label(nominal),
            c.id
        ));
    };
    let mut text = Vec::new();
    let mut by = Vec::new();
    for (m, p) in h.methods.iter().zip(&per) {
        if let Some((t, v)) = p {
            let name = label(m);
            text.push(format!("{name}: {t} [{}]", v.label()));
            if *v == Verdict::Reproduced {
                by.push(name);
            }
        }
    }
    let reproduced_by = if by.is_empty() {
        "none".to_string()
    } else {
        by.join("; ")
    };
    let mut vars = BTreeMap::new();
    vars.insert("reproduced_by".to_string(), reproduced_by.clone());
    vars.insert("nominal".to_string(), label(nominal));
    Ok(Measurement {
        text: format!("{}; reproduced by: {reproduced_by}", text.join("; ")),
        short: format!(
            "graded on {}; reproduced by: {reproduced_by}",
            label(nominal)
        ),
        outcome: Outcome::Graded(verdict),
        vars,
    })
}
