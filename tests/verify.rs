//! `paper/claims.toml` against the committed paper figures: every claim has a measurement and a
//! figure note, every explanation's numbers come from its measurement, and the README's results
//! block is the one `wrinkling verify --preset paper` generates (`UPDATE_README=1 cargo test
//! --test verify` rewrites it).

use std::path::Path;
use wrinkling::verify::{self, Verdict};

fn paper() -> (verify::Claims, verify::Report) {
    let claims = verify::load_claims(Path::new("paper/claims.toml")).unwrap();
    let r = verify::report(
        &claims,
        Path::new("figures/paper"),
        "paper",
        "../figures/paper/",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    (claims, r)
}

#[test]
fn every_claim_is_measured_and_its_figure_described() {
    let (claims, r) = paper();
    for (c, k) in claims.claim.iter().zip(&r.checked) {
        assert!(
            !k.reproduced.contains("no measurement is implemented"),
            "{}: {}",
            c.id,
            k.reproduced
        );
        assert!(
            claims.figure.iter().any(|f| f.name == c.figure),
            "{}: no [[figure]] note for {}",
            c.id,
            c.figure
        );
        if c.tolerance.is_some() {
            assert!(
                c.tolerance_reason.is_some(),
                "{}: tolerance without reason",
                c.id
            );
        }
        // A must-hold claim is one the code is expected to meet: it is measured and holds.
        if c.must_hold {
            assert_eq!(k.verdict, Verdict::Reproduced, "{}: {}", c.id, k.reproduced);
        }
    }
}

/// Every explanation fills from the quick preset's measurements too, where they exist.
#[test]
fn explanations_fill_on_any_measurement() {
    let claims = verify::load_claims(Path::new("paper/claims.toml")).unwrap();
    for dir in ["figures/paper", "figures/quick"] {
        if !Path::new(dir).exists() {
            continue;
        }
        for c in &claims.claim {
            let (Some(t), Ok(text)) = (
                &c.explanation,
                std::fs::read_to_string(Path::new(dir).join(format!("{}.json", c.figure))),
            ) else {
                continue;
            };
            let rec: wrinkling::scene::figure::Record = serde_json::from_str(&text).unwrap();
            let h = wrinkling::headlines::Headline::parse(&c.figure, &rec.headline).unwrap();
            if let Ok(m) = verify::measure(c, &h) {
                verify::fill(t, &m).unwrap_or_else(|e| panic!("{dir} {}: {e}", c.id));
            }
        }
    }
}

#[test]
fn readme_results_block_is_generated() {
    let (_, r) = paper();
    let path = Path::new("README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let want = verify::replace_results(&text, &r.readme_block).unwrap();
    if std::env::var_os("UPDATE_README").is_some() {
        verify::update_readme(path, &r.readme_block).unwrap();
    } else {
        assert!(
            want == text,
            "README's results block is not the generated one: run `wrinkling verify --preset paper` (or UPDATE_README=1 cargo test --test verify)"
        );
    }
}
