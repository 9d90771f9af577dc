//! `wrinkling verify`: the reproduction report of a preset's figures.

use super::Failure;
use std::path::{Path, PathBuf};
use wrinkling::{io, report};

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
/// preset's default figures) and prints its summary table; a must-hold claim that differs is a
/// failure with exit code 1.
pub fn run(a: VerifyArgs) -> Result<(), Failure> {
    let VerifyArgs {
        preset,
        claims,
        figures,
        out,
    } = a;
    let claims = report::Claims::load(&claims)?;
    let fig_dir = figures.unwrap_or_else(|| PathBuf::from(format!("figures/{preset}")));
    let (default_out, prefix) = report::default_report(&preset);
    let out = out.unwrap_or(default_out);
    let written = report::report(&claims, &fig_dir, &preset, &prefix)?;
    io::write_atomic(&out, written.markdown.as_bytes())?;
    // The README's results table is the paper preset's, where the README is.
    if preset == "paper" && fig_dir == Path::new("figures/paper") && Path::new("README.md").exists()
    {
        report::update_readme(Path::new("README.md"), &written.readme_block)?;
    }
    print!("{}", written.console);
    println!("report (in full): {}", out.display());
    let failed: Vec<&str> = written
        .checked
        .iter()
        .filter(|c| c.must_hold && c.verdict == report::Verdict::Differs)
        .map(|c| c.id.name())
        .collect();
    if !failed.is_empty() {
        return Err(Failure {
            code: 1,
            error: anyhow::anyhow!("must-hold claims differ: {}", failed.join(", ")),
        });
    }
    Ok(())
}
