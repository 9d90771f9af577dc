//! `paper/claims.toml` against committed headlines of both presets: every claim is measured, every
//! explanation's numbers come from its measurement, every difference says how far its
//! explanation is known, the report shows each figure above its claims, and the README's results
//! block is the one `wrinkling verify --preset paper` generates (`UPDATE_README=1 cargo test
//! --test verify` rewrites it).
//!
//! The paper preset's headlines are the committed `figures/paper/*.json`; the quick preset's are
//! the committed snapshots `tests/snapshots/figures__<figure>.snap` (the quick headlines rounded
//! to three digits, which `tests/figures.rs` recomputes and compares on every run), so nothing
//! here depends on a gitignored directory.

use std::path::Path;
use wrinkling::headlines::Headline;
use wrinkling::report::{self, ClaimId, Claims, Kind, Status, Verdict};

fn claims() -> Claims {
    Claims::load(Path::new("paper/claims.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn paper() -> (Claims, report::Report) {
    let claims = claims();
    let r = report::report(
        &claims,
        Path::new("figures/paper"),
        "paper",
        "../figures/paper/",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    (claims, r)
}

/// The quick preset's headline of `figure` from its committed snapshot, `None` if it has none.
fn quick_headline(figure: &str) -> Option<Headline> {
    let p = format!("tests/snapshots/figures__{figure}.snap");
    let text = std::fs::read_to_string(&p).ok()?;
    // An insta snapshot: a `---` header, then the JSON.
    let json = text
        .splitn(3, "---")
        .nth(2)
        .unwrap_or_else(|| panic!("{p}"));
    let v: serde_json::Value = serde_json::from_str(json).unwrap_or_else(|e| panic!("{p}: {e}"));
    Some(Headline::parse(figure, &v).unwrap_or_else(|e| panic!("{p}: {e}")))
}

#[test]
fn every_claim_is_measured_and_every_difference_says_how_far_it_is_known() {
    let (claims, r) = paper();
    // Every id the code measures is one the file claims.
    for id in ClaimId::ALL {
        assert!(
            claims.claim.iter().any(|c| c.id == id),
            "{id} is measured but not in claims.toml"
        );
    }
    for (c, k) in claims.claim.iter().zip(&r.checked) {
        assert!(
            !k.text.contains("is not measured on"),
            "{}: {}",
            c.id,
            k.text
        );
        // A must-hold claim is one the code is expected to meet: it is measured and holds.
        if c.must_hold {
            assert_eq!(k.verdict, Verdict::Reproduced, "{}: {}", c.id, k.text);
        }
        if matches!(k.verdict, Verdict::Differs | Verdict::Consistent) {
            let status = c
                .explanation_status
                .unwrap_or_else(|| panic!("{} {}: no explanation_status", c.id, k.verdict.label()));
            if status != Status::None {
                assert!(k.why.is_some(), "{}: no explanation", c.id);
            }
        }
        for t in [&c.explanation, &c.explanation_test].into_iter().flatten() {
            assert!(
                !t.contains("EXPLANATION") && !t.contains("TEST"),
                "{}: a placeholder",
                c.id
            );
        }
    }
    let md = &r.markdown;
    assert!(!md.contains("fixed before our number was known"));
    // The counts are per kind of claim.
    for k in [Kind::Paper, Kind::Own, Kind::Replay] {
        assert!(md.contains(k.plural()), "{}", k.plural());
    }
}

/// Every explanation fills from the measurements of both presets.
#[test]
fn explanations_fill_on_any_measurement() {
    let claims = claims();
    for c in &claims.claim {
        let Some(t) = &c.explanation else { continue };
        let text =
            std::fs::read_to_string(Path::new("figures/paper").join(format!("{}.json", c.figure)))
                .unwrap_or_else(|e| panic!("{}: {e}", c.figure));
        let rec: wrinkling::scene::figure::Record = serde_json::from_str(&text).unwrap();
        let paper = Headline::parse(&c.figure, &rec.headline).unwrap();
        let quick = quick_headline(&c.figure);
        // The replay has no quick snapshot; every other figure has one.
        assert!(
            quick.is_some() || c.kind == Kind::Replay,
            "{}: no quick snapshot of {}",
            c.id,
            c.figure
        );
        for (preset, h) in [("paper", Some(paper)), ("quick", quick)] {
            let Some(h) = h else { continue };
            match report::measure(c, &h) {
                Ok(m) => {
                    report::fill(t, &m).unwrap_or_else(|e| panic!("{preset} {}: {e}", c.id));
                }
                // Too little data on the quick preset (one realisation) is not computed there.
                Err(e) => assert_eq!(preset, "quick", "{}: {e}", c.id),
            }
        }
    }
}

/// Each figure's section shows its image above its claims.
#[test]
fn each_figure_is_shown_above_its_claims() {
    let (claims, r) = paper();
    for f in &claims.figure {
        let md = &r.markdown;
        let head = md
            .find(&format!("### {}\n", f.name))
            .unwrap_or_else(|| panic!("no section for {}", f.name));
        let rest = &md[head..];
        // A figure whose fuller preset's run is committed shows that run's image.
        let dir = f
            .fuller
            .as_ref()
            .filter(|p| Path::new(&format!("figures/{p}/{}.json", f.name)).exists())
            .map_or("paper", |p| p.as_str());
        let image = rest
            .find(&format!("![{}](../figures/{dir}/{}.svg)", f.name, f.name))
            .unwrap_or_else(|| panic!("no image of {} in figures/{dir}", f.name));
        if claims.claim.iter().any(|c| c.figure == f.name) {
            let table = rest.find("| claim | source |").unwrap();
            assert!(image < table, "{}: image below its claims", f.name);
        }
    }
}

#[test]
fn readme_results_block_is_generated() {
    let (_, r) = paper();
    let path = Path::new("README.md");
    let text = std::fs::read_to_string(path).unwrap();
    let want = report::replace_results(&text, &r.readme_block).unwrap();
    if std::env::var_os("UPDATE_README").is_some() {
        report::update_readme(path, &r.readme_block).unwrap();
    } else {
        assert!(
            want == text,
            "README's results block is not the generated one: run `wrinkling verify --preset paper` (or UPDATE_README=1 cargo test --test verify)"
        );
    }
    // One line per claim, and short ones.
    let rows: Vec<&str> = r
        .readme_block
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| claim"))
        .collect();
    assert_eq!(rows.len(), r.checked.len());
    for row in rows {
        assert!(row.len() < 400, "{row}");
        // Four cells: a `|` inside one is escaped.
        let bars = row
            .match_indices('|')
            .filter(|(i, _)| !row[..*i].ends_with('\\'))
            .count();
        assert_eq!(bars, 5, "{row}");
    }
}
