//! Fig. 2(c): the energy gain, its order in density, its decay, and the shear modulus.

use super::{each, elsewhere, eta_label};
use crate::headlines::{Density, EnergyRatio};
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{count, sig, Measured, Measurement, Verdict};

pub fn measure(c: &Claim, h: &EnergyRatio) -> Result<Measurement, String> {
    // Standard error of the maximal gain: none from one realisation.
    let se = |d: &Density| {
        d.max_gain_spread
            .filter(|_| d.realisations >= 2)
            .map(|s| s / (d.realisations as f64).sqrt())
    };
    let at = |g: Option<f64>| g.map_or("?".into(), |g| g.to_string());
    match c.id {
        ClaimId::MaxGain => each(&h.densities, "densities", |d| {
            let (label, key) = eta_label("eta", d.eta);
            Measured {
                label: format!("{label} at gamma {}", at(d.gamma_of_max_gain)),
                key,
                value: d.max_gain,
                uncertainty: se(d),
            }
        }),
        ClaimId::RatioToOne => each(&h.densities, "densities", |d| {
            let (label, key) = eta_label("eta", d.eta);
            Measured {
                label: format!("{label} at gamma {}", at(d.gamma_last)),
                key,
                value: d.ratio_at_last_strain,
                uncertainty: None,
            }
        }),
        ClaimId::Moduli => {
            // G in the linear regime over the affine formula, +- its standard error; the
            // modulus at the curve's first strain beside it.
            let m = each(&h.densities, "densities", |d| {
                let (label, key) = eta_label("eta", d.eta);
                let lin = d.linear_modulus.as_ref();
                let label = match lin {
                    Some(l) => format!(
                        "{label}: G/G_affine at gamma {}, {}; G changes by {}% up to gamma {}; the same network sheared affinely and not relaxed {}; {} at gamma {}",
                        l.gamma.0,
                        count(l.realisations, "realisation"),
                        sig(100.0 * l.drift),
                        l.gamma.1,
                        sig(l.unrelaxed_ratio),
                        d.shear_modulus_ratio.map_or("none".into(), sig),
                        at(d.curve.first().map(|p| p.0)),
                    ),
                    None => format!("{label}: no small-strain sweep"),
                };
                Measured {
                    label,
                    key,
                    value: lin.map(|l| l.ratio),
                    uncertainty: lin.and_then(|l| l.se),
                }
            })?;
            let nonlinear: Vec<String> = h
                .densities
                .iter()
                .map(|d| d.shear_modulus_ratio.map_or("none".into(), sig))
                .collect();
            let unrelaxed: Vec<String> = h
                .densities
                .iter()
                .filter_map(|d| d.linear_modulus.as_ref().map(|l| sig(l.unrelaxed_ratio)))
                .collect();
            let ratios: Vec<String> = h
                .densities
                .iter()
                .map(|d| {
                    d.linear_modulus
                        .as_ref()
                        .map_or("none".into(), |l| sig(l.ratio))
                })
                .collect();
            Ok(m.with("at_first_strain", nonlinear.join(", "))
                .with("ratios", ratios.join(", "))
                .with("unrelaxed", unrelaxed.join(", ")))
        }
        ClaimId::DenserGainMore => {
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
            let gains = g
                .iter()
                .map(|(eta, m, se)| format!("{} +- {} (eta {eta})", sig(*m), sig(*se)))
                .collect::<Vec<_>>()
                .join(", ");
            let text = format!(
                "gains {gains}; mean E_wr/E_pl ordered by density at {ordered} of {} strains",
                strains.len()
            );
            let short = format!(
                "gains {}; ordered at {ordered} of {} strains",
                g.iter().map(|x| sig(x.1)).collect::<Vec<_>>().join(", "),
                strains.len()
            );
            Ok(Measurement::graded(text, short, v)
                .with("ordered", ordered.to_string())
                .with("strains", strains.len().to_string()))
        }
        _ => Err(elsewhere(c)),
    }
}
