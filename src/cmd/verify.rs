//! `wrinkling verify`: the reproduction report of a preset's figures.

use super::Failure;
use std::path::{Path, PathBuf};
use wrinkling::io;

#[derive(clap::Args)]
pub struct VerifyArgs {
    #[arg(long, default_value = "paper")]
    pub preset: String,
    #[arg(long, default_value = "paper/claims.toml")]
    pub claims: PathBuf,
    /// Directory of the figures' JSON (default: figures/<preset>).
    #[arg(long)]
    pub figures: Option<PathBuf>,
    /// Report file (default: paper/REPORT.md for the paper preset, else
    /// figures/<preset>/REPORT.md).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Checks every claim, writes the report (and the README's results table for the paper
/// preset's default figures); a must-hold claim that differs is a failure with exit code 1.
pub fn run(a: VerifyArgs) -> Result<(), Failure> {
    let VerifyArgs {
        preset,
        claims,
        figures,
        out,
    } = a;
    let claims = wrinkling::verify::load_claims(&claims)?;
    let fig_dir = figures.unwrap_or_else(|| PathBuf::from(format!("figures/{preset}")));
    let (default_out, prefix) = wrinkling::verify::default_report(&preset);
    let out = out.unwrap_or(default_out);
    let report = wrinkling::verify::report(&claims, &fig_dir, &preset, &prefix)?;
    io::write_atomic(&out, report.markdown.as_bytes())?;
    // The README's results table is the paper preset's, where the README is.
    if preset == "paper" && fig_dir == Path::new("figures/paper") && Path::new("README.md").exists()
    {
        wrinkling::verify::update_readme(Path::new("README.md"), &report.readme_block)?;
    }
    let checked = report.checked;
    for c in &checked {
        println!("{:<26} {:<13} {}", c.id, c.verdict.label(), c.reproduced);
    }
    println!("report: {}", out.display());
    let failed: Vec<&str> = checked
        .iter()
        .filter(|c| c.must_hold && c.verdict == wrinkling::verify::Verdict::Differs)
        .map(|c| c.id.as_str())
        .collect();
    if !failed.is_empty() {
        return Err(Failure {
            code: 1,
            error: anyhow::anyhow!("must-hold claims differ: {}", failed.join(", ")),
        });
    }
    Ok(())
}
