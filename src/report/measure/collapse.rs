//! Figs. 3(a) and 3(b): wavelengths against eq. (2), the collapse maximum read three ways, `xi`
//! at the states that define the collapse, and how far preconditioned amplitudes stay apart.

use super::elsewhere;
use crate::headlines::{CollapseRandom, CollapseRegular, CurvePeaks};
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{mean_se, sig, span, Measured, Measurement, Verdict};

fn one(label: String, key: &str, value: Option<f64>, uncertainty: Option<f64>) -> Measured {
    Measured {
        label,
        key: key.into(),
        value,
        uncertainty,
    }
}

/// One reading of the curves' maxima: its mean, standard error and how many curves have one.
struct Reading {
    mean: Option<f64>,
    se: Option<f64>,
    curves: usize,
}

impl Reading {
    fn of(peaks: &[CurvePeaks], x: impl Fn(&CurvePeaks) -> Option<f64>) -> Reading {
        let v: Vec<f64> = peaks.iter().filter_map(x).collect();
        let (mean, se) = mean_se(&v);
        Reading {
            mean: (!v.is_empty()).then_some(mean),
            se,
            curves: v.len(),
        }
    }

    fn text(&self) -> String {
        match (self.mean, self.se) {
            (Some(m), Some(se)) => format!("{} +- {} ({} curves)", sig(m), sig(se), self.curves),
            (Some(m), None) => format!("{} (1 curve)", sig(m)),
            _ => "none (no curve)".into(),
        }
    }
}

pub fn regular(c: &Claim, h: &CollapseRegular) -> Result<Measurement, String> {
    match c.id {
        ClaimId::WavelengthEq2 => {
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
        ClaimId::CollapseMax => {
            if h.peaks.is_empty() {
                return Err("no collapsed curve".into());
            }
            // Graded on the maximum within one mode branch; the n = 1 branch and the whole
            // curve (the figure as drawn) side by side.
            let branch = Reading::of(&h.peaks, |p| p.branch);
            let n1 = Reading::of(&h.peaks, |p| p.n1);
            let whole = Reading::of(&h.peaks, |p| p.overall);
            let spans = h
                .peaks
                .iter()
                .filter(|p| p.overall.is_some() && p.overall_spans_modes)
                .count();
            let at_jump = h.peaks.iter().filter(|p| p.branch.is_none()).count();
            let text = format!(
                "within the mode branch of each curve's largest sample: {}, {at_jump} of {} curves peak at a mode jump instead; within the n = 1 branch: {}; over the whole curve (as drawn): {}, the parabola through the largest sample spanning two modes in {spans}",
                branch.text(),
                h.peaks.len(),
                n1.text(),
                whole.text(),
            );
            let short = format!(
                "{} (branch), {} (n = 1), {} (whole curve)",
                branch.mean.map_or("none".into(), sig),
                n1.mean.map_or("none".into(), sig),
                whole.mean.map_or("none".into(), sig)
            );
            let m = match branch.mean {
                Some(_) if branch.curves >= 2 => {
                    let mut m = Measurement::values(vec![one(
                        format!("{} curves", branch.curves),
                        "branch",
                        branch.mean,
                        branch.se,
                    )]);
                    m.text = text;
                    m.short = short;
                    m
                }
                _ => Measurement::graded(text, short, Verdict::NotComputed),
            };
            let num = |r: &Reading| r.mean.map_or("none".into(), sig);
            // xi at the maxima, as xi_range measures it, and the branch reading with l_c in xi
            // halved (xi x 4, sqrt(gamma~) / 2), for the explanation.
            let xi: Vec<f64> = h
                .peaks
                .iter()
                .filter(|p| p.overall.is_some())
                .map(|p| p.xi_at_largest)
                .collect();
            let x4: Vec<f64> = xi.iter().map(|x| 4.0 * x).collect();
            Ok(m.with("branch", num(&branch))
                .with(
                    "branch_half",
                    branch.mean.map_or("none".into(), |b| sig(b / 2.0)),
                )
                .with("xi", span(&xi))
                .with("xi_x4", span(&x4))
                .with("branch_curves", branch.curves.to_string())
                .with("n1", num(&n1))
                .with("n1_curves", n1.curves.to_string())
                .with("whole", num(&whole))
                .with("whole_curves", whole.curves.to_string())
                .with("at_jump", at_jump.to_string())
                .with("spans", spans.to_string())
                .with("curves", h.peaks.len().to_string()))
        }
        ClaimId::XiRange => {
            // xi at each curve's maximum (its largest sample), for curves whose maximum lies
            // inside the sampled strains.
            let xi: Vec<f64> = h
                .peaks
                .iter()
                .filter(|p| p.overall.is_some())
                .map(|p| p.xi_at_largest)
                .collect();
            if xi.is_empty() {
                return Err("no curve with an interior maximum".into());
            }
            let (lo, hi) = xi
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            // The largest xi a curve can reach is that of n = 1 (xi ~ sqrt(lambda_n), lambda_n
            // = lambda_1 / n): curves below the tolerance's lower end at every mode.
            let below = h
                .peaks
                .iter()
                .filter(|p| p.xi_at_largest * f64::from(p.n_at_largest).sqrt() < c.tol()[0])
                .map(|p| format!("eta' {} l_b {}", p.eta_prime, p.lb))
                .collect::<Vec<_>>();
            let all = match h.xi_range {
                (Some(a), Some(b)) => format!("{} .. {}", sig(a), sig(b)),
                _ => "none".into(),
            };
            let mut m = Measurement::values(vec![
                one("smallest".into(), "lo", Some(lo), None),
                one("largest".into(), "hi", Some(hi), None),
            ]);
            m.text = format!(
                "xi at the maxima of {} curves: {} (smallest) .. {} (largest); over every wrinkled state: {all}; {} of {} curves lie below the published lower end at every mode (their xi at n = 1){}",
                xi.len(),
                sig(lo),
                sig(hi),
                below.len(),
                h.peaks.len(),
                if below.is_empty() {
                    String::new()
                } else {
                    format!(": {}", below.join(", "))
                }
            );
            m.short = format!("{} .. {}", sig(lo), sig(hi));
            Ok(m.with("lo_x4", sig(4.0 * lo))
                .with("below", below.len().to_string())
                .with("hi_x4", sig(4.0 * hi))
                .with("all", all)
                .with(
                    "peak_modes",
                    span(
                        &h.peaks
                            .iter()
                            .filter(|p| p.overall.is_some())
                            .map(|p| f64::from(p.n_at_largest))
                            .collect::<Vec<_>>(),
                    ),
                ))
        }
        _ => Err(elsewhere(c)),
    }
}

pub fn random(c: &Claim, h: &CollapseRandom) -> Result<Measurement, String> {
    match c.id {
        ClaimId::PreconditionNoCollapse => Ok(Measurement::values(vec![one(
            "largest relative spread".into(),
            "spread",
            Some(h.max_relative_spread_between_gamma0),
            None,
        )])),
        _ => Err(elsewhere(c)),
    }
}
