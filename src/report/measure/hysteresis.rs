//! Fig. 2(b): the onset under random kicks, preconditioning, and whether the converged sweeps
//! up and back down differ above the threshold (path dependence).

use super::elsewhere;
use crate::headlines::{Hysteresis, Onset};
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{count, mean_se, sig, span, Measurement, Verdict};

pub fn measure(c: &Claim, h: &Hysteresis) -> Result<Measurement, String> {
    let tol = c.tol();
    match c.id {
        ClaimId::RandomLater => {
            // Each realisation's bracket (last flat, first wrinkled strain] over the plate
            // threshold, for the smallest kick: later is certain when every lower end reaches
            // the tolerance's lower bound; an upper end must exist and lie below its upper one.
            let o = h.onset.first().ok_or("no onset sweeps")?;
            let b = brackets(o)?;
            let lo: Vec<f64> = b.iter().map(|x| x.0).collect();
            let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
            let flat = b.len() - hi.len();
            let mut text = format!(
                "first wrinkled strain {} plate thresholds, last flat strain {}, over {} (kick {:e} L)",
                span(&hi),
                span(&lo),
                count(b.len(), "realisation"),
                o.eps
            );
            if flat > 0 {
                text += &format!("; {flat} flat over the whole grid");
            }
            let ok =
                flat == 0 && lo.iter().all(|&x| x >= tol[0]) && hi.iter().all(|&x| x <= tol[1]);
            let short = format!("onset at {} plate thresholds", span(&hi));
            Ok(Measurement::holds(text, short, ok))
        }
        ClaimId::LargerKickEarlier => {
            // The mean upper end of the brackets must fall as the kick grows.
            let mut means = Vec::new();
            for o in &h.onset {
                let b = brackets(o)?;
                let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
                if hi.len() < b.len() {
                    let text = format!("kick {:e} L: not every realisation wrinkled", o.eps);
                    return Ok(Measurement::holds(text.clone(), text, false));
                }
                means.push((o.eps, mean_se(&hi).0));
            }
            if means.len() < 2 {
                return Err("fewer than two kick sizes".into());
            }
            let ok = means.windows(2).all(|w| w[1].1 < w[0].1);
            let each: Vec<String> = means
                .iter()
                .map(|(e, m)| format!("kick {e:e} L: {} plate thresholds", sig(*m)))
                .collect();
            let text = format!(
                "mean first wrinkled strain over the realisations, {}",
                each.join("; ")
            );
            let short = means
                .iter()
                .map(|(e, m)| format!("{} at {e:e}", sig(*m)))
                .collect::<Vec<_>>()
                .join(", ");
            Ok(Measurement::holds(text, format!("onset {short}"), ok))
        }
        ClaimId::PreconditionedLower => {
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
                    // How far the two sweeps differ beyond their paired noise (not graded).
                    let paired = match sign_flip(&p.differences) {
                        Some(t) => format!(
                            "; paired preconditioned - up per realisation: largest {} standard errors at gamma {} ({} +- {}), sign-flip p = {}",
                            sig(t.t),
                            t.gamma,
                            sig(t.mean),
                            sig(t.se),
                            sig(t.p)
                        ),
                        None => String::new(),
                    };
                    format!(
                        "lower at {} of the strains, {} at the highest (gamma_0 {}){paired}",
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
            let short = h
                .preconditioned
                .iter()
                .map(|p| format!("lower at {} of strains", sig(p.fraction_lower_than_up)))
                .collect::<Vec<_>>()
                .join(", ");
            let p = h
                .preconditioned
                .iter()
                .filter_map(|p| sign_flip(&p.differences))
                .map(|t| sig(t.p))
                .collect::<Vec<_>>()
                .join(", ");
            Ok(Measurement::holds(text, short, ok).with("paired_p", p))
        }
        ClaimId::PathDependence => {
            let p_max = c.criterion("familywise_p")?;
            let Some(t) = sign_flip(&h.differences) else {
                return Err("no strain swept up and down by two or more realisations".into());
            };
            let text = format!(
                "largest |up - down| / standard error {} at gamma {} (up - down of E_wr/E_pl {} +- {}), over {} strains of {} realisations; {} of the {} sign patterns of the realisations reach it (p = {})",
                sig(t.t),
                t.gamma,
                sig(t.mean),
                sig(t.se),
                t.strains,
                t.realisations,
                t.reaching,
                t.patterns,
                sig(t.p),
            );
            let short = format!("p = {} (largest {} standard errors)", sig(t.p), sig(t.t));
            // The smallest p the test can reach is 2 / 2^n (a pattern and its negation).
            let v = if 2.0 / t.patterns as f64 > p_max {
                Verdict::NotComputed
            } else if t.p <= p_max {
                Verdict::Reproduced
            } else {
                Verdict::Differs
            };
            Ok(Measurement::graded(text, short, v)
                .with("p", sig(t.p))
                .with("t", sig(t.t))
                .with("gamma", t.gamma.to_string())
                .with("realisations", t.realisations.to_string()))
        }
        _ => Err(elsewhere(c)),
    }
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

/// An exact sign-flip test of paired differences over several strains at once.
#[derive(Debug, Clone, PartialEq)]
pub struct SignFlip {
    /// The largest `|mean| / standard error` over the strains, where, and that mean and error.
    pub t: f64,
    pub gamma: f64,
    pub mean: f64,
    pub se: f64,
    pub strains: usize,
    pub realisations: usize,
    /// Sign patterns (`2^realisations`) and how many reach `t`: `p` is their ratio.
    pub patterns: usize,
    pub reaching: usize,
    pub p: f64,
}

/// Realisations beyond which the exact test's `2^n` patterns are not enumerated.
const MAX_REALISATIONS: usize = 20;

/// Without a path dependence, each realisation's difference up - down is as likely to have
/// either sign at every strain at once (its curve and the negated curve are equally likely).
/// Flipping whole curves keeps the correlation between strains, and the largest
/// `|mean| / standard error` over all strains, compared with its value under every pattern of
/// flips, gives the chance that some strain of the path stands out as far without any
/// difference: a familywise p-value, exact for the realisations measured. Strains are those
/// every realisation recorded; `None` for fewer than two realisations or no common strain.
pub fn sign_flip(differences: &[Vec<(f64, f64)>]) -> Option<SignFlip> {
    let n = differences.len();
    if !(2..=MAX_REALISATIONS).contains(&n) {
        return None;
    }
    let strains: Vec<f64> = differences[0]
        .iter()
        .map(|p| p.0)
        .filter(|&g| differences.iter().all(|d| d.iter().any(|p| p.0 == g)))
        .collect();
    if strains.is_empty() {
        return None;
    }
    // d[j][r]: realisation r at strain j.
    let d: Vec<Vec<f64>> = strains
        .iter()
        .map(|&g| {
            differences
                .iter()
                .map(|c| c.iter().find(|p| p.0 == g).map_or(0.0, |p| p.1))
                .collect()
        })
        .collect();
    // The largest |mean| / se over strains with signs `s` (bit r set: realisation r negated).
    let largest = |s: u32| -> (f64, usize, f64, f64) {
        let mut best = (f64::NEG_INFINITY, 0, 0.0, 0.0);
        for (j, row) in d.iter().enumerate() {
            let v: Vec<f64> = row
                .iter()
                .enumerate()
                .map(|(r, &x)| if s >> r & 1 == 1 { -x } else { x })
                .collect();
            let (mean, se) = mean_se(&v);
            let se = se.unwrap_or(0.0);
            let t = if se > 0.0 {
                mean.abs() / se
            } else if mean == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            if t > best.0 {
                best = (t, j, mean, se);
            }
        }
        best
    };
    let (t, j, mean, se) = largest(0);
    let patterns = 1usize << n;
    let reaching = (0..patterns as u32).filter(|&s| largest(s).0 >= t).count();
    Some(SignFlip {
        t,
        gamma: strains[j],
        mean,
        se,
        strains: strains.len(),
        realisations: n,
        patterns,
        reaching,
        p: reaching as f64 / patterns as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sign_flip_test_separates_a_shift_from_noise() {
        // Ten realisations, five strains: differences of alternating sign average out.
        let noise: Vec<Vec<(f64, f64)>> = (0..10)
            .map(|r| {
                (0..5)
                    .map(|j| {
                        let s = if (r + j) % 2 == 0 { 1.0 } else { -1.0 };
                        (0.01 * j as f64, s * (1.0 + 0.1 * r as f64))
                    })
                    .collect()
            })
            .collect();
        let t = sign_flip(&noise).unwrap();
        assert_eq!((t.patterns, t.strains, t.realisations), (1024, 5, 10));
        assert!(t.p > 0.2, "{t:?}");
        // Every realisation lower on the way down at one strain, by about the same amount.
        let mut shifted = noise.clone();
        for (r, c) in shifted.iter_mut().enumerate() {
            c[2].1 = 1.0 + 0.01 * r as f64;
        }
        let t = sign_flip(&shifted).unwrap();
        assert_eq!(t.gamma, 0.02);
        // Only the pattern itself and its negation reach it.
        assert_eq!(t.reaching, 2, "{t:?}");
        assert!((t.p - 2.0 / 1024.0).abs() < 1e-15);
        // One realisation cannot be tested; a strain not every realisation has is left out.
        assert!(sign_flip(&noise[..1]).is_none());
        let mut gap = noise.clone();
        gap[3].remove(4);
        assert_eq!(sign_flip(&gap).unwrap().strains, 4);
    }
}

#[cfg(test)]
mod claim_tests {
    use crate::headlines::Headline;
    use crate::report::claims::{test_claim, ClaimId};
    use crate::report::measure;
    use crate::report::verdict::Verdict;

    fn hysteresis(onset: serde_json::Value, differences: serde_json::Value) -> Headline {
        Headline::parse(
            "fig2b_hysteresis",
            &serde_json::json!({
                "realisations": 1, "seeds": 1, "preconditioned": [], "paired": [],
                "differences": differences, "failed": [], "onset": onset,
            }),
        )
        .unwrap()
    }

    /// A wrinkling onset is "later" only when the whole grid bracket lies above the plate
    /// threshold; a bracket that straddles it, or a realisation that never wrinkled, is not
    /// evidence. A larger kick must lower the mean onset.
    #[test]
    fn a_later_onset_needs_the_whole_bracket_above_the_plate() {
        let later = test_claim(ClaimId::RandomLater, Some([1.0, 100.0]));
        let h = |b: serde_json::Value| {
            hysteresis(
                serde_json::json!([{ "perturb": "random:1e-10", "eps": 1e-10, "brackets_over_plate": b }]),
                serde_json::json!([]),
            )
        };
        let v = |b| {
            let m = measure(&later, &h(b)).unwrap();
            (m.text.clone(), m.verdict(&later))
        };
        let (text, verdict) = v(serde_json::json!([[8.4, 12.6], [8.4, 12.6]]));
        assert_eq!(verdict, Verdict::Reproduced);
        assert_eq!(
            text,
            "first wrinkled strain 12.6 plate thresholds, last flat strain 8.40, over 2 realisations (kick 1e-10 L)"
        );
        let (text, verdict) = v(serde_json::json!([[8.4, 12.6], [0.5, 4.0]]));
        assert_eq!(verdict, Verdict::Differs, "{text}");
        assert!(
            text.contains("strain 4.00 .. 12.6 plate thresholds, last flat strain 0.500 .. 8.40"),
            "{text}"
        );
        assert_eq!(v(serde_json::json!([[50.0, 120.0]])).1, Verdict::Differs);
        let (text, verdict) = v(serde_json::json!([[2.0, 3.0], [12.6, null]]));
        assert_eq!(verdict, Verdict::Differs);
        assert!(text.ends_with("1 flat over the whole grid"), "{text}");
        assert!(measure(&later, &h(serde_json::json!([]))).is_err());
        assert!(measure(&later, &h(serde_json::json!([[null, 1.0]]))).is_err());

        let earlier = test_claim(ClaimId::LargerKickEarlier, None);
        let two = |a: serde_json::Value, b: serde_json::Value| {
            hysteresis(
                serde_json::json!([
                    { "perturb": "random:1e-10", "eps": 1e-10, "brackets_over_plate": a },
                    { "perturb": "random:1e-6", "eps": 1e-6, "brackets_over_plate": b },
                ]),
                serde_json::json!([]),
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
            m.text.contains("kick 1e-6 L: 2.50 plate thresholds"),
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

    /// Path dependence counts only where the sign-flip test's familywise p reaches the
    /// criterion; too few realisations to reach it cannot decide.
    #[test]
    fn path_dependence_needs_a_familywise_p_below_the_criterion() {
        let mut c = test_claim(ClaimId::PathDependence, None);
        c.criteria.insert("familywise_p".into(), 0.05);
        let curves = |n: usize, shift: f64| {
            serde_json::json!((0..n)
                .map(|r| (0..4)
                    .map(|j| {
                        let s = if (r + j) % 2 == 0 { 1.0 } else { -1.0 };
                        (0.01 * j as f64, s * 1e-3 + if j == 1 { shift } else { 0.0 })
                    })
                    .collect::<Vec<_>>())
                .collect::<Vec<_>>())
        };
        let m = measure(&c, &hysteresis(serde_json::json!([]), curves(8, 0.0))).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        let m = measure(&c, &hysteresis(serde_json::json!([]), curves(8, 0.1))).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Reproduced, "{}", m.text);
        // Four realisations: 16 patterns, p can be no smaller than 1/8.
        let m = measure(&c, &hysteresis(serde_json::json!([]), curves(4, 0.1))).unwrap();
        assert_eq!(m.verdict(&c), Verdict::NotComputed, "{}", m.text);
    }
}
