//! The reproduction report (issue 6): every claim of `paper/claims.toml` measured on the
//! figures' JSON, with a verdict, written as Markdown.
//!
//! A claim's measurement is the arm of [`measure`] named by its id; the TOML holds what was
//! published, the tolerance and why. A claim whose figure was not run, or whose presets do not
//! include the one verified, is `not computed` (never a pass).

use crate::error::Error;
use serde::Deserialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct Claims {
    pub claim: Vec<Claim>,
}

#[derive(Deserialize, Debug)]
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
    pub presets: Vec<String>,
    pub must_hold: bool,
    /// The physics of a known difference, printed when the claim differs.
    #[serde(default)]
    pub explanation: Option<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    Differs,
    NotComputed,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Differs => "differs",
            Verdict::NotComputed => "not computed",
        }
    }
}

#[derive(Debug, serde::Serialize)]
pub struct Checked {
    pub id: String,
    pub verdict: Verdict,
    /// The measured value(s), as text.
    pub reproduced: String,
    pub must_hold: bool,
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

fn num(v: &Value) -> Option<f64> {
    v.as_f64()
}

fn within(x: f64, t: [f64; 2]) -> bool {
    x >= t[0] && x <= t[1]
}

/// The onset brackets `[lower, upper]` of kick `k` (`upper` absent: flat over the grid).
fn onset_brackets(h: &Value, k: usize) -> Option<Vec<(f64, Option<f64>)>> {
    h["onset"][k]["brackets_over_plate"]
        .as_array()?
        .iter()
        .map(|b| {
            let lo = num(&b[0]).filter(|x| x.is_finite())?;
            Some((lo, num(&b[1]).filter(|x| x.is_finite())))
        })
        .collect::<Option<Vec<_>>>()
        .filter(|v| !v.is_empty())
}

/// `a` or `a .. b`, the range of `v` to two decimals.
fn span(v: &[f64]) -> String {
    let (a, b) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if v.is_empty() {
        "-".into()
    } else if format!("{a:.2}") == format!("{b:.2}") {
        format!("{a:.2}")
    } else {
        format!("{a:.2} .. {b:.2}")
    }
}

fn families<'a>(h: &'a Value, kind: &str) -> Vec<&'a Value> {
    h["families"]
        .as_array()
        .map(|a| a.iter().filter(|f| f["kind"] == kind).collect())
        .unwrap_or_default()
}

/// The measurement of claim `c` on its figure's headline `h`: the value as text and whether it
/// lies within tolerance. `Err` names what is missing.
pub fn measure(c: &Claim, h: &Value) -> Result<(String, bool), String> {
    let tol = c.tolerance.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let missing = |what: &str| format!("{what} missing in {}", c.figure);
    // Every value of a list must lie within tolerance.
    let all = |vals: Vec<(String, Option<f64>)>| -> Result<(String, bool), String> {
        if vals.is_empty() {
            return Err(missing("values"));
        }
        let mut ok = true;
        let mut text = Vec::new();
        for (label, v) in vals {
            match v {
                Some(x) if x.is_finite() => {
                    ok &= within(x, tol);
                    text.push(format!("{x:.4} ({label})"));
                }
                _ => {
                    ok = false;
                    text.push(format!("none ({label})"));
                }
            }
        }
        Ok((text.join(", "), ok))
    };
    match c.id.as_str() {
        "alpha_regular" | "alpha_random" => {
            let kind = if c.id == "alpha_regular" {
                "triangular"
            } else {
                "random"
            };
            all(families(h, kind)
                .into_iter()
                .map(|f| {
                    let se = num(&f["alpha_se"]).unwrap_or(f64::NAN);
                    (format!("eta {} +- {se:.3}", f["eta"]), num(&f["alpha"]))
                })
                .collect())
        }
        "regular_eq1" => all(families(h, "triangular")
            .into_iter()
            .map(|f| (format!("eta' {}", f["eta"]), num(&f["ratio_to_eq1"][0])))
            .collect()),
        "exact_vs_plate" => all(families(h, "triangular")
            .into_iter()
            .map(|f| {
                (
                    format!("eta' {}", f["eta"]),
                    num(&f["ratio_hessian_to_plate"][0]),
                )
            })
            .collect()),
        "wrinkles_45" => {
            let s = h["snapshots"]
                .as_array()
                .ok_or_else(|| missing("snapshots"))?;
            let mut ok = !s.is_empty();
            let mut text = Vec::new();
            for x in s {
                let (m, p) = (num(&x["r2_minus"]), num(&x["r2_plus"]));
                let (m, p) = (m.unwrap_or(f64::NAN), p.unwrap_or(f64::NAN));
                ok &= within(m, tol) && p <= 0.1 * m;
                text.push(format!("R2- {m:.3}, R2+ {p:.4} at gamma {}", x["gamma"]));
            }
            Ok((text.join("; "), ok))
        }
        "fig1_mode" => all(h["snapshots"]
            .as_array()
            .ok_or_else(|| missing("snapshots"))?
            .iter()
            .map(|x| {
                let expected = num(&x["mode_eq2"]).map_or("?".into(), |n| n.to_string());
                let label = format!("gamma {}; eq. (2) gives n = {expected}", x["gamma"]);
                (label, num(&x["mode_n"]))
            })
            .collect()),
        "amplitude_grows" => {
            let s = h["snapshots"]
                .as_array()
                .ok_or_else(|| missing("snapshots"))?;
            let a: Vec<String> = s
                .iter()
                .map(|x| {
                    format!(
                        "A {:.4} at gamma {:.3}",
                        num(&x["amplitude"]).unwrap_or(f64::NAN),
                        num(&x["gamma"]).unwrap_or(f64::NAN)
                    )
                })
                .collect();
            let grows = h["amplitude_grows"]
                .as_bool()
                .ok_or_else(|| missing("amplitude_grows"))?;
            Ok((a.join(", "), grows))
        }
        "random_later" => {
            // Each realisation's bracket (last flat, first wrinkled strain] / plate threshold,
            // for the smallest kick: later is certain when every lower end reaches the
            // tolerance's lower bound; an upper end must exist and lie below its upper bound.
            let b = onset_brackets(h, 0).ok_or_else(|| missing("onset brackets"))?;
            let lo: Vec<f64> = b.iter().map(|x| x.0).collect();
            let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
            let flat = b.len() - hi.len();
            let mut text = format!(
                "gamma_c,r / gamma_c,plate in ({}, {}] for {} realisations (last flat, first wrinkled strain; eps {})",
                span(&lo),
                span(&hi),
                hi.len(),
                h["onset"][0]["eps"]
            );
            if flat > 0 {
                text += &format!(", {flat} flat over the whole grid");
            }
            let ok =
                flat == 0 && lo.iter().all(|&x| x >= tol[0]) && hi.iter().all(|&x| x <= tol[1]);
            Ok((text, ok))
        }
        "larger_kick_earlier" => {
            // The mean upper end of the brackets must fall as the kick grows.
            let kicks = h["onset"].as_array().ok_or_else(|| missing("onset"))?;
            let mut means = Vec::new();
            for (k, kick) in kicks.iter().enumerate() {
                let b = onset_brackets(h, k).ok_or_else(|| missing("onset brackets"))?;
                let hi: Vec<f64> = b.iter().filter_map(|x| x.1).collect();
                if hi.len() < b.len() || hi.is_empty() {
                    return Ok((
                        format!("eps {}: not every realisation wrinkled", kick["eps"]),
                        false,
                    ));
                }
                means.push((
                    kicks[k]["eps"].to_string(),
                    crate::scene::stats::mean_std(&hi).0,
                ));
            }
            let ok = means.len() >= 2 && means.windows(2).all(|w| w[1].1 < w[0].1);
            let text: Vec<String> = means
                .iter()
                .map(|(e, m)| format!("eps {e}: mean first wrinkled strain {m:.2} gamma_c,plate"))
                .collect();
            Ok((text.join("; "), ok))
        }
        "hysteresis" => {
            let s = h["hysteresis_strains"]
                .as_array()
                .ok_or_else(|| missing("hysteresis_strains"))?;
            Ok((
                format!(
                    "loop at {} strains, width {:.3}, largest gap {:.4}",
                    s.len(),
                    num(&h["hysteresis_width"]).unwrap_or(0.0),
                    num(&h["hysteresis_max_gap"]).unwrap_or(0.0)
                ),
                !s.is_empty(),
            ))
        }
        "max_gain" => all(h["densities"]
            .as_array()
            .ok_or_else(|| missing("densities"))?
            .iter()
            .map(|d| {
                (
                    format!("eta {} at gamma {}", d["eta"], d["gamma_of_max_gain"]),
                    num(&d["max_gain"]),
                )
            })
            .collect()),
        "denser_gain_more" => {
            let b = h["denser_gain_more"]
                .as_bool()
                .ok_or_else(|| missing("denser_gain_more"))?;
            let g: Vec<String> = h["densities"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|d| {
                    format!(
                        "{:.3} (eta {})",
                        num(&d["max_gain"]).unwrap_or(f64::NAN),
                        d["eta"]
                    )
                })
                .collect();
            Ok((format!("gains {}", g.join(", ")), b))
        }
        "ratio_to_one" => all(h["densities"]
            .as_array()
            .ok_or_else(|| missing("densities"))?
            .iter()
            .map(|d| {
                (
                    format!("eta {} at gamma {}", d["eta"], d["gamma_last"]),
                    num(&d["ratio_at_last_strain"]),
                )
            })
            .collect()),
        "preconditioned_lower" => {
            let p = h["preconditioned"]
                .as_array()
                .ok_or_else(|| missing("preconditioned"))?;
            let (text, mut ok) = all(p
                .iter()
                .map(|x| {
                    (
                        format!("gamma_0 {}", x["gamma0"]),
                        num(&x["fraction_lower_than_up"]),
                    )
                })
                .collect())?;
            ok &= p
                .iter()
                .all(|x| x["lower_at_highest_strain"] == Value::Bool(true));
            Ok((text, ok))
        }
        "wavelength_eq2" => {
            let (k, n) = (num(&h["modes_within_one_of_eq2"]), num(&h["modes_total"]));
            let (k, n) = (
                k.ok_or_else(|| missing("modes"))?,
                n.ok_or_else(|| missing("modes"))?,
            );
            let f = if n > 0.0 { k / n } else { f64::NAN };
            Ok((format!("{f:.3} ({k} of {n} states)"), within(f, tol)))
        }
        "collapse_max" => all(vec![(
            format!(
                "{} curves with an interior maximum",
                h["curves_with_interior_maximum"]
            ),
            num(&h["sqrt_gamma_t_max_mean"]),
        )]),
        "xi_range" => {
            let r = &h["xi_range"];
            let (a, b) = (
                num(&r[0]).unwrap_or(f64::NAN),
                num(&r[1]).unwrap_or(f64::NAN),
            );
            Ok((
                format!("{a:.2e} .. {b:.2e}"),
                within(a, tol) && within(b, tol),
            ))
        }
        "precondition_no_collapse" => all(vec![(
            "largest spread".into(),
            num(&h["max_relative_spread_between_gamma0"]),
        )]),
        "stretching_dominated" => all(h["densities"]
            .as_array()
            .ok_or_else(|| missing("densities"))?
            .iter()
            .map(|d| {
                (
                    format!("eta {}", d["eta"]),
                    num(&d["fraction_wrinkled_less_bending"]),
                )
            })
            .collect()),
        "moduli" => all(h["densities"]
            .as_array()
            .ok_or_else(|| missing("densities"))?
            .iter()
            .map(|d| {
                (
                    format!("eta {}: G/G_affine", d["eta"]),
                    num(&d["shear_modulus_ratio"]),
                )
            })
            .collect()),
        other => Err(format!(
            "no measurement is implemented for claim id `{other}`"
        )),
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
    let mut checked = Vec::new();
    let mut figs: Vec<(String, Option<Value>)> = Vec::new();
    for c in &claims.claim {
        if !figs.iter().any(|(n, _)| *n == c.figure) {
            let p = fig_dir.join(format!("{}.json", c.figure));
            let v = match std::fs::read_to_string(&p) {
                Ok(t) => Some(serde_json::from_str::<Value>(&t).map_err(|e| Error::read(&p, e))?),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => return Err(Error::read(&p, e)),
            };
            figs.push((c.figure.clone(), v));
        }
    }
    // A figure computed under another model version than this code's still says what it
    // measured, but not what the current model gives: every number from it carries its version.
    let current = crate::io::cache::MODEL_VERSION;
    let version = |v: &Value| {
        v["model_version"]
            .as_str()
            .unwrap_or("unrecorded")
            .to_string()
    };
    let stale: Vec<(String, String)> = figs
        .iter()
        .filter_map(|(n, v)| v.as_ref().map(|v| (n.clone(), version(v))))
        .filter(|(_, m)| m != current)
        .collect();
    let mut notes = String::new();
    for c in &claims.claim {
        let fig = figs
            .iter()
            .find(|(n, _)| *n == c.figure)
            .and_then(|(_, v)| v.as_ref());
        let (verdict, reproduced) = match fig {
            None => (
                Verdict::NotComputed,
                format!("{} not run for preset {preset}", c.figure),
            ),
            Some(f) => match measure(c, &f["headline"]) {
                Ok((text, _)) if !c.presets.iter().any(|p| p == preset) => (
                    Verdict::NotComputed,
                    format!(
                        "needs preset {} (this preset measures {text})",
                        c.presets.join("/")
                    ),
                ),
                Ok((text, true)) => (Verdict::Reproduced, text),
                Ok((text, false)) => (Verdict::Differs, text),
                Err(e) => (Verdict::NotComputed, e),
            },
        };
        let reproduced = match stale.iter().find(|(n, _)| *n == c.figure) {
            Some((_, m)) if verdict != Verdict::NotComputed => {
                format!("{reproduced} [model `{m}`, not the current `{current}`]")
            }
            _ => reproduced,
        };
        if verdict == Verdict::Differs {
            let _ = writeln!(
                notes,
                "- **{}**: {}",
                c.id,
                c.explanation
                    .as_deref()
                    .unwrap_or("open question: no explanation yet.")
            );
        }
        checked.push(Checked {
            id: c.id.clone(),
            verdict,
            reproduced,
            must_hold: c.must_hold,
        });
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Reproduction report ({preset} preset)\n");
    let _ = writeln!(
        md,
        "Written by `wrinkling verify --preset {preset}` from the figures' JSON in `{}` and \
         `paper/claims.toml`. Verdicts: `reproduced` (within the stated tolerance), `differs`, \
         `not computed` (figure not run, or the claim needs another preset).\n",
        fig_dir.display()
    );
    let count = |v: Verdict| checked.iter().filter(|c| c.verdict == v).count();
    let _ = writeln!(
        md,
        "{} claims: {} reproduced, {} differ, {} not computed.\n",
        checked.len(),
        count(Verdict::Reproduced),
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
        let tol = match (c.tolerance, &c.tolerance_reason) {
            (Some(t), Some(r)) => format!("[{}, {}]: {r}", t[0], t[1]),
            (Some(t), None) => format!("[{}, {}]", t[0], t[1]),
            (None, Some(r)) => r.clone(),
            (None, None) => "qualitative".into(),
        };
        let _ = writeln!(
            md,
            "| **{}**{}: {} | {} | {} | {} | {} | {} |",
            c.id,
            if c.must_hold { " (must hold)" } else { "" },
            c.statement,
            c.source,
            c.published,
            k.reproduced,
            tol,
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
                let c = &v["cost"];
                let _ = writeln!(
                    md,
                    "| {name} | {} | {:.1} | {} | {} | {} | {:.1} | {} | {:.1} |",
                    version(v),
                    num(&c["wall_seconds"]).unwrap_or(f64::NAN),
                    c["tasks"],
                    c["cache_hits"],
                    c["computed"],
                    num(&c["solver_seconds"]).unwrap_or(f64::NAN),
                    c["evaluations"],
                    num(&c["data_solver_seconds"]).unwrap_or(f64::NAN)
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
    Ok((checked, md))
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

    /// A figure from another model version is named in the report and marks its numbers.
    #[test]
    fn figures_of_an_older_model_are_marked() {
        let claims: Claims = toml::from_str(
            r#"
            [[claim]]
            id = "amplitude_grows"
            statement = "s"
            source = "Fig. 1"
            published = "A(0.12) > A(0.06)"
            figure = "fig1_snapshots"
            measure = "m"
            presets = ["quick"]
            must_hold = false
            "#,
        )
        .unwrap();
        let dir = std::env::temp_dir().join(format!("verify-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = |version: &str| {
            let fig = serde_json::json!({
                "model_version": version,
                "headline": {
                    "amplitude_grows": true,
                    "snapshots": [{"amplitude": 0.01, "gamma": 0.06}, {"amplitude": 0.02, "gamma": 0.12}],
                },
                "cost": {},
            });
            std::fs::write(dir.join("fig1_snapshots.json"), fig.to_string()).unwrap();
            verify(&claims, &dir, "quick", "").unwrap()
        };
        let (checked, md) = report("wrinkling-1");
        assert_eq!(checked[0].verdict, Verdict::Reproduced);
        let mark = format!(
            "[model `wrinkling-1`, not the current `{}`]",
            crate::io::cache::MODEL_VERSION
        );
        assert!(
            checked[0].reproduced.ends_with(&mark),
            "{}",
            checked[0].reproduced
        );
        assert!(
            md.contains("until rerun: fig1_snapshots (`wrinkling-1`)"),
            "{md}"
        );
        assert!(md.contains("| fig1_snapshots | wrinkling-1 |"), "{md}");
        let (checked, md) = report(crate::io::cache::MODEL_VERSION);
        assert!(!checked[0].reproduced.contains("[model"));
        assert!(!md.contains("older model"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A wrinkling onset is "later" only when the whole grid bracket lies above the plate
    /// threshold; a bracket that straddles it, or a realisation that never wrinkled, is not
    /// evidence. A larger kick must lower the mean onset.
    #[test]
    fn a_later_onset_needs_the_whole_bracket_above_the_plate() {
        let claim = |id: &str| Claim {
            id: id.into(),
            statement: String::new(),
            source: String::new(),
            published: String::new(),
            figure: "fig2b_hysteresis".into(),
            measure: String::new(),
            tolerance: Some([1.0, 100.0]),
            tolerance_reason: None,
            presets: vec!["quick".into()],
            must_hold: false,
            explanation: None,
        };
        let later = claim("random_later");
        let h = |b: serde_json::Value| serde_json::json!({ "onset": [{ "eps": 1e-10, "brackets_over_plate": b }] });
        let (text, ok) =
            measure(&later, &h(serde_json::json!([[8.4, 12.6], [8.4, 12.6]]))).unwrap();
        assert!(ok);
        assert_eq!(
            text,
            "gamma_c,r / gamma_c,plate in (8.40, 12.60] for 2 realisations (last flat, first wrinkled strain; eps 1e-10)"
        );
        let (text, ok) = measure(&later, &h(serde_json::json!([[8.4, 12.6], [0.5, 4.0]]))).unwrap();
        assert!(!ok, "{text}");
        assert!(text.contains("(0.50 .. 8.40, 4.00 .. 12.60]"), "{text}");
        let (_, ok) = measure(&later, &h(serde_json::json!([[50.0, 120.0]]))).unwrap();
        assert!(!ok);
        let (text, ok) =
            measure(&later, &h(serde_json::json!([[2.0, 3.0], [12.6, null]]))).unwrap();
        assert!(!ok);
        assert!(text.ends_with("1 flat over the whole grid"), "{text}");
        assert!(measure(&later, &h(serde_json::json!([]))).is_err());
        assert!(measure(&later, &h(serde_json::json!([[null, 1.0]]))).is_err());

        let earlier = claim("larger_kick_earlier");
        let two = |a: serde_json::Value, b: serde_json::Value| {
            serde_json::json!({ "onset": [
                { "eps": 1e-10, "brackets_over_plate": a },
                { "eps": 1e-6, "brackets_over_plate": b },
            ] })
        };
        let (text, ok) = measure(
            &earlier,
            &two(
                serde_json::json!([[2.0, 3.0], [3.0, 4.0]]),
                serde_json::json!([[1.0, 2.0], [2.0, 3.0]]),
            ),
        )
        .unwrap();
        assert!(ok, "{text}");
        assert!(
            text.contains("eps 1e-6: mean first wrinkled strain 2.50"),
            "{text}"
        );
        let (_, ok) = measure(
            &earlier,
            &two(
                serde_json::json!([[2.0, 3.0]]),
                serde_json::json!([[2.0, 3.0]]),
            ),
        )
        .unwrap();
        assert!(!ok, "equal onsets are not earlier");
        let (_, ok) = measure(
            &earlier,
            &two(
                serde_json::json!([[2.0, 3.0]]),
                serde_json::json!([[12.0, null]]),
            ),
        )
        .unwrap();
        assert!(!ok);
    }
}
