//! The table `wrinkling verify` prints: the counts, then one line per claim (its verdict and
//! its measurement in brief), cut to a terminal's width; the full text is in the report.

use super::Context;
use std::fmt::Write as _;

/// Width of a line of the table.
const WIDTH: usize = 110;

pub fn table(ctx: &Context) -> String {
    let mut s = String::new();
    let id_width = ctx
        .claims
        .claim
        .iter()
        .map(|c| c.id.name().len())
        .max()
        .unwrap_or(0);
    for (c, k) in ctx.pairs() {
        let line = format!(
            "{:<id_width$}  {:<12}  {}",
            c.id.name(),
            k.verdict.label(),
            k.short
        );
        let _ = writeln!(s, "{}", cut(&line, WIDTH));
    }
    let _ = writeln!(s, "{}", ctx.count_text());
    s
}

/// `line` cut to `width` characters, ending in `...` when cut.
fn cut(line: &str, width: usize) -> String {
    if line.chars().count() <= width {
        return line.into();
    }
    let head: String = line.chars().take(width - 3).collect();
    format!("{head}...")
}

#[cfg(test)]
mod tests {
    #[test]
    fn long_lines_are_cut_to_the_width() {
        let long = "x".repeat(200);
        let c = super::cut(&long, 20);
        assert_eq!(c.chars().count(), 20);
        assert!(c.ends_with("..."));
        assert_eq!(super::cut("short", 20), "short");
    }
}
