//! Fig. B: the reverse sweep near the planar state's threshold. Whether wrinkles persist below
//! the up-sweep's onset (the paper's hysteresis at the threshold), and whether a window of
//! strains has both states as minima (where a barrier between them could exist).

use super::elsewhere;
use crate::headlines::{Barrier, Bistability, Persisting};
use crate::protocol::threshold::WrinkleCriterion;
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{count, sig, span, Measurement, Verdict};

pub fn measure(c: &Claim, h: &Barrier) -> Result<Measurement, String> {
    if h.realisations.is_empty() {
        return Err("no realisation has its threshold and both sweeps".into());
    }
    match c.id {
        ClaimId::Hysteresis => {
            // A loop at the threshold: a strain both sweeps visited where the up-sweep is
            // still flat and the reverse sweep, from beyond the onset, still carries the
            // wrinkle the up-sweep found (a tenth of its onset amplitude or more); the
            // criterion's other wrinkled states there are remnants, listed beside it.
            fn kept(b: &Bistability) -> Vec<&Persisting> {
                let criterion = WrinkleCriterion::default();
                b.persists
                    .iter()
                    .filter(|p| {
                        b.onset_amplitude
                            .is_some_and(|a| criterion.persists(p.amplitude, a))
                    })
                    .collect()
            }
            let strain = |g: Option<f64>| g.map_or("never".into(), sig);
            let parts: Vec<String> = h
                .realisations
                .iter()
                .map(|b| {
                    let of = |ps: &[Persisting], f: fn(&Persisting) -> f64| {
                        span(&ps.iter().map(f).collect::<Vec<_>>())
                    };
                    let persists = if b.persists.is_empty() {
                        "at no strain where the up-sweep was flat".to_string()
                    } else {
                        format!(
                            "at {} where the up-sweep was flat (gamma {}: A {} L, max|z| {} L, E_up - E_down {} mu L), {} of them with a tenth of the onset amplitude ({} L) or more",
                            count(b.persists.len(), "strain"),
                            of(&b.persists, |p| p.gamma),
                            of(&b.persists, |p| p.amplitude),
                            of(&b.persists, |p| p.max_z),
                            of(&b.persists, |p| p.e_up_minus_down),
                            kept(b).len(),
                            b.onset_amplitude.map_or("?".into(), sig),
                        )
                    };
                    format!(
                        "seed {}: up-sweep flat to {}, wrinkled from {}; the reverse sweep wrinkled down to {}, {persists}",
                        b.seed,
                        strain(b.up_last_flat),
                        strain(b.up_first_wrinkled),
                        strain(b.down_lowest_wrinkled),
                    )
                })
                .collect();
            let with = h
                .realisations
                .iter()
                .filter(|b| !kept(b).is_empty())
                .count();
            let remnants = h
                .realisations
                .iter()
                .filter(|b| !b.persists.is_empty() && kept(b).is_empty())
                .count();
            let text = format!(
                "{} (up grid step {}, reverse grid step {})",
                parts.join("; "),
                sig(h.up_step),
                sig(h.down_step)
            );
            let short = format!(
                "the wrinkle persists below the onset in {with} of {} realisations ({remnants} more keep only a remnant)",
                h.realisations.len(),
            );
            let all: Vec<&Persisting> = h.realisations.iter().flat_map(|b| &b.persists).collect();
            let of =
                |f: fn(&Persisting) -> f64| span(&all.iter().map(|p| f(p)).collect::<Vec<_>>());
            let onsets: Vec<f64> = h
                .realisations
                .iter()
                .filter_map(|b| b.onset_amplitude)
                .collect();
            Ok(Measurement::holds(text, short, with > 0)
                .with("persist_gamma", of(|p| p.gamma))
                .with("persist_a", of(|p| p.amplitude))
                .with("persist_z", of(|p| p.max_z))
                .with("persist_de", of(|p| p.e_up_minus_down))
                .with("onset_a", span(&onsets))
                .with("with", with.to_string())
                .with("remnants", remnants.to_string())
                .with("realisations", h.realisations.len().to_string()))
        }
        ClaimId::Barrier => {
            let steps = c.criterion("grid_steps")?;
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
            let short = format!("widest window {} grid steps", sig(widest));
            let m = if window {
                // A window exists, but its barrier needs a path method this figure lacks.
                Measurement::graded(
                    format!("{text}; the barrier across the window is not measured"),
                    short,
                    Verdict::NotComputed,
                )
            } else {
                Measurement::holds(text, short, false)
            };
            Ok(m.with("widest_steps", sig(widest))
                .with("zeros", span(&zeros))
                .with("ups", span(&ups))
                .with("realisations", h.realisations.len().to_string()))
        }
        _ => Err(elsewhere(c)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::headlines::Headline;
    use crate::report::claims::test_claim;
    use crate::report::verdict::Verdict;

    /// One realisation: gamma_c 1e-3, the up grid in steps of 2e-4, the reverse one of 5e-5.
    fn barrier(steps: f64, persists: serde_json::Value) -> Headline {
        let gamma_c = 1e-3;
        Headline::parse(
            "figB_barrier",
            &serde_json::json!({
                "down_step": 5e-5, "up_step": 2e-4, "flat_z": 1e-6, "seeds": 1, "failed": [],
                "realisations": [{
                    "seed": 1, "gamma_c": gamma_c, "first_wrinkled_up": 1.2e-3,
                    "lowest_wrinkled": gamma_c - steps * 5e-5, "highest_flat": 9e-4,
                    "window_steps": steps, "a2_zero_over_gamma_c": 0.99, "a2_zero_se": 0.01,
                    "up_last_flat": 1e-3, "up_first_wrinkled": 1.2e-3,
                    "down_lowest_wrinkled": gamma_c - steps * 5e-5, "persists": persists,
                    "onset_amplitude": 5e-4,
                }],
            }),
        )
        .unwrap()
    }

    /// A window needs a wrinkled minimum more than `grid_steps` down-grid steps below the
    /// planar state's threshold; one within a step is the grid's resolution, not a window.
    #[test]
    fn a_barrier_window_must_exceed_the_grid_resolution() {
        let mut c = test_claim(ClaimId::Barrier, None);
        c.criteria.insert("grid_steps".into(), 1.0);
        let none = serde_json::json!([]);
        let m = crate::report::measure(&c, &barrier(-0.6, none.clone())).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        assert!(
            m.text.contains("down out of plane to 1.03 gamma_c"),
            "{}",
            m.text
        );
        let m = crate::report::measure(&c, &barrier(0.9, none.clone())).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs);
        // A window: the barrier across it is not measured, so the claim is not decided.
        let m = crate::report::measure(&c, &barrier(3.0, none)).unwrap();
        assert_eq!(m.verdict(&c), Verdict::NotComputed, "{}", m.text);
    }

    /// Hysteresis at the threshold is a strain where the up-sweep was flat and the reverse
    /// sweep still carries the wrinkle (a tenth of its onset amplitude or more); a reverse
    /// sweep that flattens within the onset's bracket is none, and a remnant below a tenth is
    /// counted beside the verdict, not in it.
    #[test]
    fn hysteresis_needs_wrinkles_where_the_up_sweep_was_flat() {
        let c = test_claim(ClaimId::Hysteresis, None);
        let m = crate::report::measure(&c, &barrier(-1.0, serde_json::json!([]))).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        assert!(m.text.contains("at no strain where the up-sweep was flat"));
        assert_eq!(
            m.short,
            "the wrinkle persists below the onset in 0 of 1 realisations (0 more keep only a remnant)"
        );
        // Only a remnant (A 2e-9 L against 5e-4 L at the onset): not a loop.
        let remnant = barrier(
            5.0,
            serde_json::json!([
                { "gamma": 1e-3, "amplitude": 2e-9, "max_z": 3e-9, "e_up_minus_down": 0.0 },
            ]),
        );
        let m = crate::report::measure(&c, &remnant).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Differs, "{}", m.text);
        assert_eq!(
            m.short,
            "the wrinkle persists below the onset in 0 of 1 realisations (1 more keep only a remnant)"
        );
        let h = barrier(
            5.0,
            serde_json::json!([
                { "gamma": 8e-4, "amplitude": 1e-4, "max_z": 2e-4, "e_up_minus_down": 2e-9 },
                { "gamma": 1e-3, "amplitude": 2e-9, "max_z": 3e-9, "e_up_minus_down": 0.0 },
            ]),
        );
        let m = crate::report::measure(&c, &h).unwrap();
        assert_eq!(m.verdict(&c), Verdict::Reproduced, "{}", m.text);
        assert!(
            m.text.contains(
                "at 2 strains where the up-sweep was flat (gamma 8.00e-4 .. 0.00100: A 2.00e-9 .. 1.00e-4 L"
            ),
            "{}",
            m.text
        );
        assert!(
            m.text
                .contains("1 of them with a tenth of the onset amplitude (5.00e-4 L) or more"),
            "{}",
            m.text
        );
        assert_eq!(
            m.short,
            "the wrinkle persists below the onset in 1 of 1 realisations (0 more keep only a remnant)"
        );
        // A renamed key is a parse error, not a missing measurement.
        let mut v = serde_json::to_value(match h {
            Headline::Barrier(b) => b,
            _ => unreachable!(),
        })
        .unwrap();
        v["realisations"][0]
            .as_object_mut()
            .unwrap()
            .remove("persists");
        assert!(Headline::parse("figB_barrier", &v).is_err());
    }
}
