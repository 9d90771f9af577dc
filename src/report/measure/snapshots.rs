//! Fig. 1: the wrinkles' direction, their mode, and how their amplitude changes with strain.

use super::elsewhere;
use crate::headlines::Snapshots;
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{sig, Measured, Measurement};

pub fn measure(c: &Claim, h: &Snapshots) -> Result<Measurement, String> {
    let s = &h.snapshots;
    if s.is_empty() {
        return Err("no snapshots".into());
    }
    let tol = c.tol();
    let m = match c.id {
        ClaimId::Wrinkles45 => {
            // "Well described by" the paper's 45-degree mode (R2- in the tolerance), with crests
            // at 45 degrees to within the criterion for the dominant wave with its angle free.
            let dev = c.criterion("angle_deviation_deg")?;
            let ok = s.iter().all(|s| {
                s.r2_minus >= tol[0]
                    && s.r2_minus <= tol[1]
                    && (s.dominant.angle_deg - 45.0).abs() <= dev
            });
            let text = s
                .iter()
                .map(|s| {
                    format!(
                        "gamma {}: the 45-degree mode explains R2- {} of sum z^2 (its mirror R2+ {}); the dominant wave with its angle free has crests at {} degrees, n = {}, R2 {}",
                        s.gamma,
                        sig(s.r2_minus),
                        sig(s.r2_plus),
                        sig(s.dominant.angle_deg),
                        s.dominant.n,
                        sig(s.dominant.r2),
                    )
                })
                .collect::<Vec<_>>()
                .join("; ");
            let short = format!(
                "R2- {}; crests at {} degrees",
                join(s.iter().map(|s| sig(s.r2_minus))),
                join(s.iter().map(|s| sig(s.dominant.angle_deg)))
            );
            Measurement::holds(text, short, ok)
        }
        _ if s.len() < 2 => return Err("fewer than two snapshots".into()),
        ClaimId::Fig1Mode => Measurement::values(
            s.iter()
                .enumerate()
                .map(|(i, s)| Measured {
                    label: format!("gamma {}; eq. (2) gives n = {}", s.gamma, s.mode_eq2),
                    key: format!("n_{i}"),
                    value: Some(f64::from(s.mode_n)),
                    uncertainty: None,
                })
                .collect(),
        )
        .short(format!(
            "n = {}",
            join(s.iter().map(|s| s.mode_n.to_string()))
        )),
        ClaimId::AmplitudeGrows => {
            // Graded on the dominant wave's amplitude: the paper's A is the amplitude of the
            // wrinkle mode in its displacement field; with the angle free it is that mode's A
            // where the wrinkles run at 45 degrees, and the wrinkle's own where they do not.
            let arrow = |f: &dyn Fn(&crate::headlines::Snapshot) -> String| {
                s.iter().map(f).collect::<Vec<_>>().join(" -> ")
            };
            let text = format!(
                "gamma {}: the dominant wave's amplitude A {} L; the fixed 45-degree mode's A {} L (R2- {}); rms z {} L; max|z|/lambda {}",
                arrow(&|s| s.gamma.to_string()),
                arrow(&|s| sig(s.dominant.amplitude)),
                arrow(&|s| sig(s.amplitude)),
                arrow(&|s| sig(s.r2_minus)),
                arrow(&|s| sig(s.rms_z)),
                arrow(&|s| sig(s.max_z_over_lambda)),
            );
            let short = format!("A {} L", arrow(&|s| sig(s.dominant.amplitude)));
            let ok = s
                .windows(2)
                .all(|w| w[1].dominant.amplitude > w[0].dominant.amplitude);
            Measurement::holds(text, short, ok)
        }
        _ => return Err(elsewhere(c)),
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
            .with(&format!("ad_{i}"), sig(s.dominant.amplitude))
            .with(&format!("angle_{i}"), sig(s.dominant.angle_deg))
            .with(&format!("r2d_{i}"), sig(s.dominant.r2))
            .with(&format!("nd_{i}"), s.dominant.n.to_string())
            .with(&format!("rms_{i}"), sig(s.rms_z))
    }))
}

fn join(v: impl Iterator<Item = String>) -> String {
    v.collect::<Vec<_>>().join(", ")
}
