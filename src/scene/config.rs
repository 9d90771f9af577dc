//! Figure configurations: one committed TOML file per figure with a
//! table per preset (`[paper]`, `[quick]`), every parameter spelled out, unknown keys refused.
//!
//! Shared pieces of a configuration ([`Range`], [`SolverConfig`]) live here so every figure
//! spells strains and solver settings the same way; the command line reads its strains
//! through the same [`Range`] ([`strains`]), so a range gives the same bits there.

use crate::error::{check_positive, Error};
use crate::solve::ldlt::Ordering;
use crate::solve::newton::NewtonSettings;
use crate::solve::report::Preconditioner;
use crate::solve::{Settings, SolverKind};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Reads preset `preset` of the configuration file `path` into `T` (which should refuse
/// unknown fields). Errors name the file, the preset and the offending key.
pub fn load<T: DeserializeOwned>(path: &Path, preset: &str) -> Result<T, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        Error::Config(format!("{}: {}", path.display(), one_line(&e.to_string())))
    })?;
    let presets: Vec<String> = table.keys().cloned().collect();
    let value = table.remove(preset).ok_or_else(|| {
        Error::Config(format!(
            "{}: no preset `{preset}` (presets: {})",
            path.display(),
            presets.join(", ")
        ))
    })?;
    T::deserialize(value).map_err(|e| {
        Error::Config(format!(
            "{} [{preset}]: {}",
            path.display(),
            one_line(&e.to_string())
        ))
    })
}

/// TOML's errors come with a source excerpt over several lines; the first line names the
/// problem, the rest is kept on one line.
fn one_line(s: &str) -> String {
    s.split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('|') && !l.starts_with("-->"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Strains `from, from + step, ..., to` (inclusive within a relative `1e-9` of `step`), built
/// by multiplication, `from + k * step`, then snapped to 12 decimals below the step's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

/// Most strains a range may hold.
pub const MAX_STRAINS: usize = 100_000;

impl Range {
    /// `FROM:TO:STEP`, as the command line writes a range (checked by [`Range::values`]).
    pub fn parse(s: &str) -> Result<Range, Error> {
        let num = |name: &str, t: &str| -> Result<f64, Error> {
            t.trim()
                .parse()
                .map_err(|_| Error::invalid(name, format!("'{t}'"), "must be a number"))
        };
        match s.split(':').collect::<Vec<_>>().as_slice() {
            [from, to, step] => Ok(Range {
                from: num("range from", from)?,
                to: num("range to", to)?,
                step: num("range step", step)?,
            }),
            _ => Err(Error::invalid("range", s, "must be FROM:TO:STEP")),
        }
    }

    pub fn values(&self) -> Result<Vec<f64>, Error> {
        crate::error::check_finite("range from", self.from)?;
        crate::error::check_finite("range to", self.to)?;
        check_positive("range step", self.step)?;
        if self.to < self.from {
            return Err(Error::invalid(
                "range to",
                self.to,
                "must not be below `from` (a sweep visits a range downwards with --down)",
            ));
        }
        let n = ((self.to - self.from) / self.step + 1e-9).floor();
        if n >= MAX_STRAINS as f64 {
            return Err(Error::invalid(
                "range step",
                self.step,
                "gives more than 1e5 strains",
            ));
        }
        let n = n as usize;
        // Snapped to 12 decimals below the step's, so that 0.01 + 5 x 0.01 is 0.06 (not
        // 0.060000000000000005) and configured strains such as a `gamma0` can name it.
        let scale = 10f64.powi(12 - self.step.log10().floor() as i32);
        Ok((0..=n)
            .map(|k| ((self.from + k as f64 * self.step) * scale).round() / scale)
            .collect())
    }
}

/// Strains as the command line gives them: a range `FROM:TO:STEP` ([`Range::values`], the
/// strains a configuration's range gives) or a comma-separated list, in the order given; every
/// value finite.
pub fn strains(s: &str) -> Result<Vec<f64>, Error> {
    if s.contains(':') {
        return Range::parse(s)?.values();
    }
    s.split(',')
        .map(|t| {
            let v: f64 = t
                .trim()
                .parse()
                .map_err(|_| Error::invalid("strain", format!("'{t}'"), "must be a number"))?;
            crate::error::check_finite("strain", v)
        })
        .collect()
}

/// The minimiser and its stopping criteria.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    pub kind: SolverKind,
    pub ftol: f64,
    pub max_iter: usize,
    pub max_seconds: f64,
    /// Start each increment with the tangent predictor (docs/solvers.md, "The tangent predictor"); off
    /// unless set, and then absent from the written configuration.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tangent_predictor: bool,
    /// [`NewtonSettings::confirm_minimum`] for every relaxation (the predictor implies it).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub confirm_minimum: bool,
    /// [`NewtonSettings::ordering`]: `"metis"`, `"nested_dissection"`, `"fine_dissection"`, `"amd"`
    /// or `"auto"`; unset, Newton's default (`auto`), and then absent from the written
    /// configuration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ordering: Option<Ordering>,
    /// [`Settings::preconditioner`] of CG: `"none"` (default, then absent from the written
    /// configuration), `"jacobi"` or `"hessian"`.
    #[serde(default, skip_serializing_if = "Preconditioner::is_none")]
    pub preconditioner: Preconditioner,
}

impl SolverConfig {
    pub fn settings(&self) -> Result<Settings, Error> {
        check_positive("solver ftol", self.ftol)?;
        check_positive("solver max_seconds", self.max_seconds)?;
        if self.max_iter == 0 {
            return Err(Error::invalid("solver max_iter", 0, "must be >= 1"));
        }
        let settings = Settings {
            ftol: self.ftol,
            max_iter: self.max_iter,
            max_seconds: self.max_seconds,
            newton: NewtonSettings {
                confirm_minimum: self.confirm_minimum,
                ordering: self.ordering,
                ..NewtonSettings::default()
            },
            preconditioner: self.preconditioner,
            ..Settings::default()
        };
        settings.check_solver(self.kind)?;
        Ok(settings)
    }
}

/// A sweep over `path` with a fixed step equal to the largest gap of the path (so it visits
/// exactly the recorded strains), the paper's protocol otherwise: perturb before every
/// minimisation (spatial runs), warm start from the previous strain.
pub fn sweep_spec(
    dims: crate::model::Dims,
    path: Vec<f64>,
    perturb: &str,
    seed: u64,
    solver: &SolverConfig,
    n_max: u32,
) -> Result<crate::protocol::sweep::SweepSpec, Error> {
    use crate::protocol::perturb::Perturbation;
    use crate::protocol::sweep::{PerturbWhen, Stepping, SweepSpec};
    let perturb = match dims {
        crate::model::Dims::Planar => Perturbation::None,
        crate::model::Dims::Spatial => Perturbation::parse(perturb)?,
    };
    let gap = check_positive(
        "largest strain step",
        crate::protocol::sweep::largest_gap(&path),
    )?;
    Ok(SweepSpec {
        dims,
        path,
        stepping: Stepping::fixed(gap),
        perturb,
        perturb_when: PerturbWhen::EveryStep,
        seed,
        solver: solver.kind,
        settings: solver.settings()?,
        n_max,
        tangent_predictor: solver.tangent_predictor,
    })
}

#[cfg(test)]
mod tests {
    use super::{sweep_spec, Range, SolverConfig};

    /// The predictor is off unless a configuration asks for it, and a configuration that does
    /// not name it writes nothing about it.
    #[test]
    fn the_tangent_predictor_is_opt_in_and_invisible_when_off() {
        let off: SolverConfig =
            toml::from_str("kind = \"newton\"\nftol = 1e-8\nmax_iter = 10\nmax_seconds = 5.0")
                .unwrap();
        assert!(!off.tangent_predictor);
        assert!(!serde_json::to_string(&off).unwrap().contains("predictor"));
        let on = SolverConfig {
            tangent_predictor: true,
            ..off.clone()
        };
        let spec = |c: &SolverConfig| {
            sweep_spec(
                crate::model::Dims::Spatial,
                vec![0.01, 0.02],
                "none",
                1,
                c,
                4,
            )
            .unwrap()
        };
        assert!(!spec(&off).tangent_predictor);
        assert!(spec(&on).tangent_predictor);
    }

    #[test]
    fn the_ordering_is_opt_in_and_invisible_when_unset() {
        let off: SolverConfig =
            toml::from_str("kind = \"newton\"\nftol = 1e-8\nmax_iter = 10\nmax_seconds = 5.0")
                .unwrap();
        assert_eq!(off.settings().unwrap().newton.ordering, None);
        assert!(!serde_json::to_string(&off.settings().unwrap())
            .unwrap()
            .contains("ordering"));
        let on: SolverConfig = toml::from_str(
            "kind = \"newton\"\nftol = 1e-8\nmax_iter = 10\nmax_seconds = 5.0\nordering = \"auto\"",
        )
        .unwrap();
        let s = on.settings().unwrap();
        assert_eq!(s.newton.ordering, Some(crate::solve::ldlt::Ordering::Auto));
        assert!(serde_json::to_string(&s)
            .unwrap()
            .contains("\"ordering\":\"auto\""));
        let bad = toml::from_str::<SolverConfig>(
            "kind = \"newton\"\nftol = 1e-8\nmax_iter = 10\nmax_seconds = 5.0\nordering = \"colamd\"",
        );
        assert!(bad.unwrap_err().to_string().contains("colamd"));
    }

    #[test]
    fn range_values_are_the_decimals_they_name() {
        let v = Range {
            from: 0.01,
            to: 0.2,
            step: 0.01,
        }
        .values()
        .unwrap();
        assert_eq!(v.len(), 20);
        assert_eq!(v[5], 0.06);
        assert_eq!(v[6], 0.07);
        assert_eq!(*v.last().unwrap(), 0.2);
        let w = Range {
            from: 1.0,
            to: 14.0,
            step: 0.5,
        }
        .values()
        .unwrap();
        assert_eq!(w.len(), 27);
        assert!(w
            .iter()
            .enumerate()
            .all(|(k, &x)| x == 1.0 + 0.5 * k as f64));
    }

    /// The command line's `FROM:TO:STEP` is a configuration's range: the same strains, to
    /// the bit; lists are kept in their order; bad ranges are refused with the rule they break.
    #[test]
    fn command_line_strains_are_a_configurations_range() {
        use super::strains;
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (text, range) in [
            ("0.01:0.2:0.01", (0.01, 0.2, 0.01)),
            ("0.0025:0.2:0.0025", (0.0025, 0.2, 0.0025)),
            ("0:0.002:0.001", (0.0, 0.002, 0.001)),
            ("0.01:0.065:0.01", (0.01, 0.065, 0.01)),
        ] {
            let (from, to, step) = range;
            let cfg = Range { from, to, step }.values().unwrap();
            assert_eq!(bits(&strains(text).unwrap()), bits(&cfg), "{text}");
        }
        assert_eq!(strains("0.01:0.07:0.01").unwrap()[5], 0.06);
        assert_eq!(strains("0.004, 0,0.002").unwrap(), vec![0.004, 0.0, 0.002]);
        for (bad, why) in [
            ("0.05:0.02:0.01", "--down"),
            ("0:0.002:0", "> 0"),
            ("0:1e9:1e-3", "1e5"),
            ("0:0.002", "FROM:TO:STEP"),
            ("0,nan", "finite"),
            ("0:x:1", "number"),
        ] {
            let e = strains(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }
}
