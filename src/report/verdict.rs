//! What a measurement is (numbers, a qualitative outcome, or a verdict its rule reached) and how
//! a verdict follows from it and the claim's tolerance; number formatting shared by the texts.

use super::claims::Claim;
use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Reproduced,
    Consistent,
    Differs,
    NotComputed,
}

impl Verdict {
    pub const ALL: [Verdict; 4] = [
        Verdict::Reproduced,
        Verdict::Consistent,
        Verdict::Differs,
        Verdict::NotComputed,
    ];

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
pub const VERDICTS: &str = "`reproduced`: every measured value lies within the tolerance, and \
our own uncertainty (where we measure one) is no wider than the tolerance's half-width, or a \
qualitative claim holds; `consistent`: the value +- its uncertainty overlaps the tolerance, but \
the value lies outside it or our uncertainty is too wide to test it; `differs`: value and \
uncertainty lie outside the tolerance, or a qualitative claim fails; `not computed`: the figure \
was not run, the claim needs another preset, or the data cannot decide it (e.g. one \
realisation where a standard error is needed).";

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
    /// The measurement's rule graded the claim itself (with its criteria).
    Graded(Verdict),
}

/// A claim's measurement: the report's text, a one-line summary for tables, how it decides, and
/// the numbers an explanation may quote.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    pub text: String,
    pub short: String,
    pub outcome: Outcome,
    pub vars: BTreeMap<String, String>,
}

impl Measurement {
    /// A measurement graded value by value against the tolerance; its summary is the range of
    /// the values.
    pub fn values(values: Vec<Measured>) -> Self {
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
        let shown: Vec<f64> = values.iter().filter_map(|m| m.value).collect();
        let short = if shown.len() < values.len() {
            format!(
                "{} ({} of {} measured)",
                span(&shown),
                shown.len(),
                values.len()
            )
        } else {
            span(&shown)
        };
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
            short,
            outcome: Outcome::Values(values),
            vars,
        }
    }

    /// A qualitative measurement.
    pub fn holds(text: String, short: String, ok: bool) -> Self {
        Measurement {
            text,
            short,
            outcome: Outcome::Holds(ok),
            vars: BTreeMap::new(),
        }
    }

    /// A measurement whose rule reached the verdict itself.
    pub fn graded(text: String, short: String, v: Verdict) -> Self {
        Measurement {
            text,
            short,
            outcome: Outcome::Graded(v),
            vars: BTreeMap::new(),
        }
    }

    /// With the number `key` for explanations.
    pub fn with(mut self, key: &str, value: impl Into<String>) -> Self {
        self.vars.insert(key.into(), value.into());
        self
    }

    /// With `short` as the one-line summary.
    pub fn short(mut self, short: impl Into<String>) -> Self {
        self.short = short.into();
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

/// A qualitative rule's verdict.
pub fn holds(ok: bool) -> Verdict {
    if ok {
        Verdict::Reproduced
    } else {
        Verdict::Differs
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

/// `a` or `a .. b`, the range of `v` (`-` when empty).
pub fn span(v: &[f64]) -> String {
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

/// The mean of `v` and the standard error of that mean (`None` below two values).
pub fn mean_se(v: &[f64]) -> (f64, Option<f64>) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, None);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

/// `n thing` or `n things`.
pub fn count(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// An interval in words: `exactly 3`, `at least 1`, `0.5 to 1`.
pub fn interval(t: [f64; 2]) -> String {
    match (t[0].is_finite(), t[1].is_finite()) {
        _ if t[0] == t[1] => format!("exactly {}", t[0]),
        (true, false) => format!("at least {}", t[0]),
        (false, true) => format!("at most {}", t[1]),
        (false, false) => "any value".into(),
        (true, true) => format!("{} to {}", t[0], t[1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(m.short, "0.235");
        let e = fill("gain {eta54}", &m).unwrap_err();
        assert!(e.contains("{eta54}"), "{e}");
    }

    #[test]
    fn intervals_read_as_words() {
        assert_eq!(interval([3.0, 3.0]), "exactly 3");
        assert_eq!(interval([1.0, f64::INFINITY]), "at least 1");
        assert_eq!(interval([0.5, 1.0]), "0.5 to 1");
        assert_eq!(interval([f64::NEG_INFINITY, 2.0]), "at most 2");
        let (m, se) = mean_se(&[1.0, 3.0]);
        assert_eq!((m, se), (2.0, Some(1.0)));
        assert_eq!(mean_se(&[1.0]).1, None);
    }
}
