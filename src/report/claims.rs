//! The claims file (`paper/claims.toml`), read into typed claims: an id a misspelling cannot
//! pass, the figure and the criteria its measurement needs checked when the file is loaded,
//! the kind of claim, its explanation's status and the history of its tolerance.

use crate::error::Error;
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// Every claim the report can measure. Its name in `claims.toml` is [`ClaimId::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ClaimId {
    AlphaRegular,
    AlphaPlate,
    AlphaRandom,
    RegularEq1,
    ExactVsPlate,
    Wrinkles45,
    Fig1Mode,
    AmplitudeGrows,
    RandomLater,
    LargerKickEarlier,
    Hysteresis,
    PathDependence,
    MaxGain,
    DenserGainMore,
    RatioToOne,
    PreconditionedLower,
    WavelengthEq2,
    CollapseMax,
    XiRange,
    PreconditionNoCollapse,
    StretchingDominated,
    Moduli,
    Barrier,
    MaxGainReplay,
    RandomLaterReplay,
    LargerKickEarlierReplay,
    HysteresisReplay,
}

impl ClaimId {
    pub const ALL: [ClaimId; 27] = [
        ClaimId::AlphaRegular,
        ClaimId::AlphaPlate,
        ClaimId::AlphaRandom,
        ClaimId::RegularEq1,
        ClaimId::ExactVsPlate,
        ClaimId::Wrinkles45,
        ClaimId::Fig1Mode,
        ClaimId::AmplitudeGrows,
        ClaimId::RandomLater,
        ClaimId::LargerKickEarlier,
        ClaimId::Hysteresis,
        ClaimId::PathDependence,
        ClaimId::MaxGain,
        ClaimId::DenserGainMore,
        ClaimId::RatioToOne,
        ClaimId::PreconditionedLower,
        ClaimId::WavelengthEq2,
        ClaimId::CollapseMax,
        ClaimId::XiRange,
        ClaimId::PreconditionNoCollapse,
        ClaimId::StretchingDominated,
        ClaimId::Moduli,
        ClaimId::Barrier,
        ClaimId::MaxGainReplay,
        ClaimId::RandomLaterReplay,
        ClaimId::LargerKickEarlierReplay,
        ClaimId::HysteresisReplay,
    ];

    /// Its id in `claims.toml`.
    pub fn name(self) -> &'static str {
        match self {
            ClaimId::AlphaRegular => "alpha_regular",
            ClaimId::AlphaPlate => "alpha_plate",
            ClaimId::AlphaRandom => "alpha_random",
            ClaimId::RegularEq1 => "regular_eq1",
            ClaimId::ExactVsPlate => "exact_vs_plate",
            ClaimId::Wrinkles45 => "wrinkles_45",
            ClaimId::Fig1Mode => "fig1_mode",
            ClaimId::AmplitudeGrows => "amplitude_grows",
            ClaimId::RandomLater => "random_later",
            ClaimId::LargerKickEarlier => "larger_kick_earlier",
            ClaimId::Hysteresis => "hysteresis",
            ClaimId::PathDependence => "path_dependence",
            ClaimId::MaxGain => "max_gain",
            ClaimId::DenserGainMore => "denser_gain_more",
            ClaimId::RatioToOne => "ratio_to_one",
            ClaimId::PreconditionedLower => "preconditioned_lower",
            ClaimId::WavelengthEq2 => "wavelength_eq2",
            ClaimId::CollapseMax => "collapse_max",
            ClaimId::XiRange => "xi_range",
            ClaimId::PreconditionNoCollapse => "precondition_no_collapse",
            ClaimId::StretchingDominated => "stretching_dominated",
            ClaimId::Moduli => "moduli",
            ClaimId::Barrier => "barrier",
            ClaimId::MaxGainReplay => "max_gain_replay",
            ClaimId::RandomLaterReplay => "random_later_replay",
            ClaimId::LargerKickEarlierReplay => "larger_kick_earlier_replay",
            ClaimId::HysteresisReplay => "hysteresis_replay",
        }
    }

    /// The figure whose headline its measurement reads.
    pub fn figure(self) -> &'static str {
        use ClaimId::*;
        match self {
            Wrinkles45 | Fig1Mode | AmplitudeGrows => "fig1_snapshots",
            AlphaRegular | AlphaPlate | AlphaRandom | RegularEq1 | ExactVsPlate => {
                "fig2a_critical_shear"
            }
            RandomLater | LargerKickEarlier | PathDependence | PreconditionedLower => {
                "fig2b_hysteresis"
            }
            MaxGain | DenserGainMore | RatioToOne | Moduli => "fig2c_energy_ratio",
            WavelengthEq2 | CollapseMax | XiRange => "fig3a_collapse_regular",
            PreconditionNoCollapse => "fig3b_collapse_random",
            StretchingDominated => "figS_crossover",
            Hysteresis | Barrier => "figB_barrier",
            MaxGainReplay | RandomLaterReplay | LargerKickEarlierReplay | HysteresisReplay => {
                "figK_kick_scan"
            }
        }
    }

    /// The named criteria its measurement applies (`criteria` in `claims.toml`, exactly these).
    pub fn criteria(self) -> &'static [&'static str] {
        match self {
            ClaimId::Wrinkles45 => &["angle_deviation_deg"],
            ClaimId::PathDependence => &["familywise_p"],
            ClaimId::Barrier => &["grid_steps"],
            _ => &[],
        }
    }
}

impl fmt::Display for ClaimId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ClaimId {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ClaimId::ALL
            .iter()
            .copied()
            .find(|id| id.name() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = ClaimId::ALL.iter().map(|id| id.name()).collect();
                format!("unknown claim id `{s}` (known: {})", known.join(", "))
            })
    }
}

impl<'de> Deserialize<'de> for ClaimId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        String::deserialize(d)?
            .parse()
            .map_err(serde::de::Error::custom)
    }
}

/// Whose claim it is: the paper's, our own check of the model, or a claim of the paper
/// measured again under a replay of its minimiser. The report counts them apart.
#[derive(Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    #[default]
    Paper,
    Own,
    Replay,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Paper, Kind::Own, Kind::Replay];

    /// How the report names a group of them.
    pub fn plural(self) -> &'static str {
        match self {
            Kind::Paper => "The paper's claims",
            Kind::Own => "Our own checks",
            Kind::Replay => "Replays of the paper's minimiser",
        }
    }
}

/// How far the explanation of a difference is known.
#[derive(Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// A computation in this project shows the cause (named in `explanation_test`).
    Tested,
    /// A cause is proposed but not computed (`explanation_test` names what would test it).
    Hypothesis,
    /// No cause is known.
    None,
}

impl Status {
    pub fn label(self) -> &'static str {
        match self {
            Status::Tested => "tested",
            Status::Hypothesis => "hypothesis",
            Status::None => "none",
        }
    }
}

/// What a history entry records.
#[derive(Deserialize, Clone, Copy, Debug, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Change {
    /// The tolerance, a criterion or the measurement's rule changed.
    Rule,
    /// The verdict moved with the model version, the rule unchanged.
    Verdict,
}

/// One change in a claim's history, from git and docs/runs.md.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct History {
    pub date: String,
    /// The commit that made it (empty for a change not yet committed when written).
    pub commit: String,
    pub change: Change,
    /// What changed, with the old and new values.
    pub what: String,
    /// Why, and whether our number was known when it changed.
    pub why: String,
}

/// What each figure shows, for the report's sections.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct FigureNote {
    pub name: String,
    pub shows: String,
    /// A preset whose run of this figure holds more than the paper preset's (a scan too long
    /// for it): the paper report reads its JSON, `figures/<fuller>/<name>.json`, where it
    /// exists, and says which run it read or that the fuller one is missing.
    #[serde(default)]
    pub fuller: Option<String>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct Claim {
    pub id: ClaimId,
    #[serde(default)]
    pub kind: Kind,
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
    #[serde(default)]
    pub explanation_status: Option<Status>,
    /// The computation that shows the cause (tested) or would test it (hypothesis).
    #[serde(default)]
    pub explanation_test: Option<String>,
    /// The explanation is a caveat printed also when the claim is reproduced.
    #[serde(default)]
    pub caveat: bool,
    #[serde(default)]
    pub history: Vec<History>,
}

impl Claim {
    /// The tolerance, unbounded when the claim has none.
    pub fn tol(&self) -> [f64; 2] {
        self.tolerance.unwrap_or([f64::NEG_INFINITY, f64::INFINITY])
    }

    /// Criterion `name` (checked to exist when the file was loaded).
    pub fn criterion(&self, name: &str) -> Result<f64, String> {
        self.criteria
            .get(name)
            .copied()
            .ok_or_else(|| format!("claim {} needs criteria.{name} in claims.toml", self.id))
    }

    /// `Err` naming what in the claim does not fit its id.
    fn check(&self) -> Result<(), String> {
        let id = self.id;
        if self.figure != id.figure() {
            return Err(format!(
                "claim {id} is measured on {}, not {}",
                id.figure(),
                self.figure
            ));
        }
        let mut want: Vec<&str> = id.criteria().to_vec();
        want.sort_unstable();
        let have: Vec<&str> = self.criteria.keys().map(String::as_str).collect();
        if have != want {
            return Err(format!(
                "claim {id} needs criteria [{}], has [{}]",
                want.join(", "),
                have.join(", ")
            ));
        }
        if self.tolerance.is_some() && self.tolerance_reason.is_none() {
            return Err(format!(
                "claim {id}: a tolerance needs its tolerance_reason"
            ));
        }
        if let Some(t) = self.tolerance {
            if t.iter().any(|x| x.is_nan()) || t[0] > t[1] {
                return Err(format!("claim {id}: tolerance [{}, {}]", t[0], t[1]));
            }
        }
        match (self.explanation_status, &self.explanation, &self.explanation_test) {
            (None, Some(_), _) => Err(format!(
                "claim {id}: an explanation needs its explanation_status"
            )),
            (Some(Status::Tested | Status::Hypothesis), _, None) => Err(format!(
                "claim {id}: a tested or hypothetical explanation names its computation in explanation_test"
            )),
            (Some(Status::Tested | Status::Hypothesis), None, _) => {
                Err(format!("claim {id}: explanation_status without explanation"))
            }
            _ => Ok(()),
        }
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct Claims {
    /// What each figure shows, in the report's order.
    #[serde(default)]
    pub figure: Vec<FigureNote>,
    pub claim: Vec<Claim>,
}

impl Claims {
    /// Parses a claims file: every id known and used once, its figure the one its measurement
    /// reads and described by a `[[figure]]` note, its criteria exactly those it needs.
    pub fn parse(text: &str) -> Result<Claims, String> {
        // toml's message: where, the line quoted, then what is wrong; kept on one line.
        let c: Claims = toml::from_str(text).map_err(|e: toml::de::Error| {
            let msg = e.to_string();
            let lines: Vec<&str> = msg.lines().filter(|l| !l.trim().is_empty()).collect();
            match (lines.first(), lines.last()) {
                (Some(a), Some(b)) if a != b => format!("{a}: {b}"),
                _ => msg.trim().to_string(),
            }
        })?;
        for (i, claim) in c.claim.iter().enumerate() {
            claim.check()?;
            if c.claim[..i].iter().any(|o| o.id == claim.id) {
                return Err(format!("claim {} appears twice", claim.id));
            }
            if !c.figure.iter().any(|f| f.name == claim.figure) {
                return Err(format!(
                    "claim {}: no [[figure]] note for {}",
                    claim.id, claim.figure
                ));
            }
        }
        Ok(c)
    }

    /// Reads the claims file at `path`.
    pub fn load(path: &Path) -> Result<Claims, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        Claims::parse(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))
    }
}

/// A claim with `id` on its own figure, for tests of measurements.
#[cfg(test)]
pub fn test_claim(id: ClaimId, tolerance: Option<[f64; 2]>) -> Claim {
    Claim {
        id,
        kind: Kind::Paper,
        statement: String::new(),
        source: String::new(),
        published: String::new(),
        figure: id.figure().into(),
        measure: String::new(),
        tolerance,
        tolerance_reason: None,
        criteria: BTreeMap::new(),
        presets: vec!["quick".into()],
        must_hold: false,
        explanation: None,
        explanation_status: None,
        explanation_test: None,
        caveat: false,
        history: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIGURE: &str = "[[figure]]\nname = \"figB_barrier\"\nshows = \"x\"\n";

    fn claim(id: &str, extra: &str) -> String {
        format!(
            "{FIGURE}[[claim]]\nid = \"{id}\"\nstatement = \"\"\nsource = \"\"\npublished = \"\"\n\
             figure = \"figB_barrier\"\nmeasure = \"\"\npresets = [\"paper\"]\nmust_hold = false\n{extra}"
        )
    }

    #[test]
    fn ids_round_trip_through_their_names() {
        for id in ClaimId::ALL {
            assert_eq!(id.name().parse::<ClaimId>().unwrap(), id);
        }
    }

    #[test]
    fn a_misspelt_id_or_criterion_fails_when_the_file_is_loaded() {
        assert!(Claims::parse(&claim("hysteresis", "")).is_ok());
        let e = Claims::parse(&claim("hysterisis", "")).unwrap_err();
        assert!(e.contains("unknown claim id `hysterisis`"), "{e}");
        // barrier needs grid_steps, nothing else
        let e = Claims::parse(&claim("barrier", "criteria = { grid_step = 1.0 }")).unwrap_err();
        assert!(e.contains("needs criteria [grid_steps]"), "{e}");
        assert!(Claims::parse(&claim("barrier", "criteria = { grid_steps = 1.0 }")).is_ok());
        // an id on another figure than its measurement reads
        let e = Claims::parse(&claim("max_gain", "")).unwrap_err();
        assert!(e.contains("measured on fig2c_energy_ratio"), "{e}");
        let two = format!(
            "{}{}",
            claim("hysteresis", ""),
            claim("hysteresis", "").replace(FIGURE, "")
        );
        assert!(Claims::parse(&two).unwrap_err().contains("twice"));
    }

    #[test]
    fn an_explanation_says_how_far_it_is_known() {
        let e = Claims::parse(&claim("hysteresis", "explanation = \"x\"")).unwrap_err();
        assert!(e.contains("explanation_status"), "{e}");
        let e = Claims::parse(&claim(
            "hysteresis",
            "explanation = \"x\"\nexplanation_status = \"tested\"",
        ))
        .unwrap_err();
        assert!(e.contains("explanation_test"), "{e}");
        assert!(Claims::parse(&claim(
            "hysteresis",
            "explanation = \"x\"\nexplanation_status = \"tested\"\nexplanation_test = \"figB\""
        ))
        .is_ok());
        assert!(Claims::parse(&claim(
            "hysteresis",
            "tolerance = [1.0, 2.0]\ntolerance_reason = \"r\"\n[[claim.history]]\ndate = \"2026-12-18\"\ncommit = \"964d8b9\"\nchange = \"rule\"\nwhat = \"w\"\nwhy = \"y\"",
        ))
        .is_ok());
    }
}
