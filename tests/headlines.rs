//! The paper preset's committed headline numbers, read through the typed headlines and the
//! claims' measurements, snapshotted at the digits the report quotes: a recomputation that
//! moves a number a claim rests on fails here until the new snapshot is reviewed
//! (`cargo insta review`).

use std::path::Path;
use wrinkling::headlines::Headline;
use wrinkling::report::{self, Claims};

const FIGURES: [&str; 8] = [
    "fig1_snapshots",
    "fig2a_critical_shear",
    "fig2b_hysteresis",
    "fig2c_energy_ratio",
    "fig3a_collapse_regular",
    "fig3b_collapse_random",
    "figS_crossover",
    "figB_barrier",
];

/// Every committed paper figure parses into its typed headline.
#[test]
fn committed_paper_headlines_parse() {
    for f in FIGURES {
        let p = Path::new("figures/paper").join(format!("{f}.json"));
        let text = std::fs::read_to_string(&p).unwrap();
        let rec: wrinkling::scene::figure::Record = serde_json::from_str(&text).unwrap();
        assert_eq!(rec.figure, f);
        Headline::parse(f, &rec.headline).unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn paper_headline_numbers() {
    let claims = Claims::load(Path::new("paper/claims.toml")).unwrap();
    let r = report::report(&claims, Path::new("figures/paper"), "paper", "").unwrap();
    let lines: Vec<String> = r
        .checked
        .iter()
        .map(|c| format!("{} [{}]: {}", c.id, c.verdict.label(), c.text))
        .collect();
    insta::assert_snapshot!("paper_headlines", lines.join("\n"));
}
