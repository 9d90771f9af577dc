//! The reproduction report: every claim of `paper/claims.toml` ([`claims`]) measured on the
//! figures' typed headlines ([`crate::headlines`]) by the module of its figure ([`measure`], the
//! conjugate-gradient replay in [`replay`]), graded by its tolerance ([`verdict`]), and written
//! as `REPORT.md` ([`markdown`]), the README's results block ([`readme`]) and a table for the
//! terminal ([`console`]).
//!
//! Data flows one way: figures write headlines, the report reads them; nothing here reads a
//! figure module. A claim whose figure was not run, whose presets do not include the one
//! verified, or whose data cannot decide it, is `not computed` (never a pass).

pub mod claims;
pub mod console;
pub mod kick;
pub mod markdown;
pub mod measure;
pub mod readme;
pub mod replay;
pub mod verdict;

pub use claims::{Claim, ClaimId, Claims, Kind, Status};
pub use measure::measure;
pub use readme::{replace_results, update_readme, RESULTS_BEGIN, RESULTS_END};
pub use verdict::{fill, Measurement, Verdict};

use crate::error::Error;
use crate::headlines::Headline;
use crate::scene::figure::Record;
use std::path::{Path, PathBuf};

/// One claim as checked.
#[derive(Debug, Clone)]
pub struct Checked {
    pub id: ClaimId,
    pub kind: Kind,
    pub verdict: Verdict,
    /// The measurement in full, as text.
    pub text: String,
    /// The measurement in one line, for tables.
    pub short: String,
    pub must_hold: bool,
    /// Why the claim differs (or, for one reproduced, its caveat), filled from its measurement.
    pub why: Option<String>,
}

/// A figure the claims read: its JSON record if it was run, and its parsed headline.
pub struct FigureData {
    pub name: String,
    pub shows: String,
    /// The preset whose run was read (the reported one, or the figure's fuller one), and the
    /// path of its image from the report.
    pub preset: String,
    pub image: String,
    /// The figure's fuller preset, where it has one and its run is missing (then this preset's
    /// subset is read, and the report says what is missing).
    pub fuller_missing: Option<String>,
    pub record: Option<Record>,
    pub headline: Option<Result<Headline, String>>,
}

/// Everything the writers need.
pub struct Context<'a> {
    pub claims: &'a Claims,
    pub checked: &'a [Checked],
    pub figures: &'a [FigureData],
    pub preset: &'a str,
    pub fig_dir: &'a Path,
    pub image_prefix: &'a str,
}

impl Context<'_> {
    /// The claims with their results, in the file's order.
    pub fn pairs(&self) -> impl Iterator<Item = (&Claim, &Checked)> {
        self.claims.claim.iter().zip(self.checked)
    }

    /// `(kind, total, count per verdict of [`Verdict::ALL`])` for every kind present.
    pub fn counts(&self) -> Vec<(Kind, usize, [usize; 4])> {
        Kind::ALL
            .iter()
            .filter_map(|&k| {
                let of: Vec<&Checked> = self.checked.iter().filter(|c| c.kind == k).collect();
                if of.is_empty() {
                    return None;
                }
                let n = Verdict::ALL.map(|v| of.iter().filter(|c| c.verdict == v).count());
                Some((k, of.len(), n))
            })
            .collect()
    }

    /// One sentence per kind: `The paper's claims: 20 (6 reproduced, ...)`.
    pub fn count_text(&self) -> String {
        self.counts()
            .iter()
            .map(|(k, total, n)| {
                let parts: Vec<String> = Verdict::ALL
                    .iter()
                    .zip(n)
                    .map(|(v, c)| match v {
                        Verdict::Differs => format!("{c} differ"),
                        v => format!("{c} {}", v.label()),
                    })
                    .collect();
                format!("{}: {total} ({}).", k.plural(), parts.join(", "))
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// The report of one preset: the verdicts and the three texts written from them.
#[derive(Debug)]
pub struct Report {
    pub checked: Vec<Checked>,
    pub markdown: String,
    pub readme_block: String,
    pub console: String,
}

/// A figure's JSON, if it was run.
fn load_record(dir: &Path, figure: &str) -> Result<Option<Record>, Error> {
    let p = dir.join(format!("{figure}.json"));
    match std::fs::read_to_string(&p) {
        Ok(t) => Ok(Some(
            serde_json::from_str::<Record>(&t).map_err(|e| Error::read(&p, e))?,
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::read(&p, e)),
    }
}

/// Checks every claim against the figures' JSON in `fig_dir` (preset `preset`; images linked
/// with `image_prefix`) and writes the report.
pub fn report(
    claims: &Claims,
    fig_dir: &Path,
    preset: &str,
    image_prefix: &str,
) -> Result<Report, Error> {
    let figures: Vec<FigureData> = claims
        .figure
        .iter()
        .map(|f| {
            // The fuller preset's run lies beside the paper preset's directory; it stands for
            // the paper preset only (a quick report reads the quick run).
            let wanted = f.fuller.as_ref().filter(|_| preset == "paper");
            let fuller = wanted.and_then(|p| {
                let dir = fig_dir.parent()?.join(p);
                dir.join(format!("{}.json", f.name))
                    .exists()
                    .then(|| (p.clone(), dir))
            });
            let (read_preset, dir, image) = match &fuller {
                Some((p, dir)) => (
                    p.clone(),
                    dir.clone(),
                    // `../figures/paper/` -> `../figures/kick/`.
                    match image_prefix.strip_suffix(&format!("{preset}/")) {
                        Some(base) => format!("{base}{p}/{}.svg", f.name),
                        None => format!("{image_prefix}../{p}/{}.svg", f.name),
                    },
                ),
                None => (
                    preset.to_string(),
                    fig_dir.to_path_buf(),
                    format!("{image_prefix}{}.svg", f.name),
                ),
            };
            let record = load_record(&dir, &f.name)?;
            let headline = record
                .as_ref()
                .map(|r| Headline::parse(&f.name, &r.headline));
            Ok(FigureData {
                name: f.name.clone(),
                shows: f.shows.clone(),
                preset: read_preset,
                image,
                fuller_missing: wanted.filter(|_| fuller.is_none()).cloned(),
                record,
                headline,
            })
        })
        .collect::<Result<_, Error>>()?;
    let current = crate::io::cache::MODEL_VERSION;
    let mut checked = Vec::new();
    for c in &claims.claim {
        let fig = figures.iter().find(|f| f.name == c.figure);
        let measured = fig.and_then(|f| f.headline.as_ref()).map(|h| match h {
            Ok(h) => measure(c, h),
            Err(e) => Err(e.clone()),
        });
        let (verdict, text, short) = match &measured {
            None => {
                let t = format!("{} not run for preset {preset}", c.figure);
                (Verdict::NotComputed, t, "not run".to_string())
            }
            Some(Ok(m)) if !c.presets.iter().any(|p| p == preset) => (
                Verdict::NotComputed,
                format!(
                    "needs preset {} (this preset measures {})",
                    c.presets.join("/"),
                    m.text
                ),
                format!("needs preset {}", c.presets.join("/")),
            ),
            Some(Ok(m)) => (m.verdict(c), m.text.clone(), m.short.clone()),
            Some(Err(e)) => (Verdict::NotComputed, e.clone(), e.clone()),
        };
        // A figure computed under another model version still says what it measured, but
        // not what the current model gives: its numbers carry their version.
        let model = fig
            .and_then(|f| f.record.as_ref())
            .map(|r| r.model_version.as_str());
        let text = match model {
            Some(m) if m != current && verdict != Verdict::NotComputed => {
                format!("{text} [model `{m}`, not the current `{current}`]")
            }
            _ => text,
        };
        // Why it differs, or the caveat of a claim reproduced only by the letter of its rule.
        let explains = match verdict {
            Verdict::Differs | Verdict::Consistent => true,
            Verdict::Reproduced => c.caveat,
            Verdict::NotComputed => false,
        };
        let why = match (&c.explanation, &measured) {
            (Some(t), Some(Ok(m))) if explains => Some(
                fill(t, m)
                    .map_err(|e| Error::Config(format!("claims.toml, claim {}: {e}", c.id)))?,
            ),
            _ => None,
        };
        checked.push(Checked {
            id: c.id,
            kind: c.kind,
            verdict,
            text,
            short,
            must_hold: c.must_hold,
            why,
        });
    }
    let ctx = Context {
        claims,
        checked: &checked,
        figures: &figures,
        preset,
        fig_dir,
        image_prefix,
    };
    let markdown = markdown::write(&ctx);
    let readme_block = readme::block(&ctx);
    let console = console::table(&ctx);
    Ok(Report {
        checked,
        markdown,
        readme_block,
        console,
    })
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
