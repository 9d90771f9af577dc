//! `REPORT.md`: the counts, how to read it, one line per claim, each figure's image above its
//! claims, why we differ, what was left out, how tolerances and verdicts changed, and what the
//! figures cost.

use super::claims::{Change, Claim, Status};
use super::verdict::{count, interval, Verdict, VERDICTS};
use super::{Checked, Context, FigureData};
use crate::headlines::Headline;
use std::fmt::Write as _;

/// The terms the report uses.
pub const GLOSSARY: &[(&str, &str)] = &[
    (
        "kick",
        "the random out-of-plane perturbation z += eps N(0,1) of every free node before every \
         minimisation (the paper's protocol); eps in L",
    ),
    (
        "ftol",
        "a minimiser's force tolerance: a state counts as converged when its largest force is \
         below max(ftol, 10 x floor); in mu (energy mu L per length L)",
    ),
    (
        "round-off floor",
        "the smallest largest force a state can be resolved to in double precision: the spread \
         of the gradient under one rounding of the bond vectors; a minimum relaxed to the floor \
         is as converged as the arithmetic allows",
    ),
    (
        "R2-, R2+",
        "the fraction of sum z^2 explained by the best mode sin(pi y/L_y) sin(2 pi n u/L_x) \
         with u = x - y (R2-, the paper's 45-degree wrinkles) and u = x + y (R2+, its mirror)",
    ),
    (
        "plate threshold",
        "gamma_c,plate, the wrinkling threshold of the converged continuum plate with the \
         network's moduli and cell (0.793 x eq. (1) in a square cell, theory.rs); onsets are \
         given in units of it",
    ),
    (
        "model version",
        "the name of the model and its numerics (MODEL_VERSION; docs/runs.md lists them): it \
         changes with anything that can change a computed number, and every figure records the \
         one it was computed under",
    ),
    (
        "must hold",
        "a claim the code is expected to meet: `wrinkling verify` exits with an error when one \
         differs",
    ),
    (
        "paper / own / replay",
        "the paper's claims; our own checks of the model (not in the paper); a claim of the \
         paper measured again on a replay of its conjugate-gradient minimiser",
    ),
];

/// Units of every number in the report.
pub const UNITS: &str = "Lengths (positions, amplitudes, kicks) are in units of the rod length \
L, energies in mu L (mu the stretching modulus), forces and force tolerances in mu; strains, \
ratios and xi are dimensionless.";

pub fn write(ctx: &Context) -> String {
    let mut md = String::new();
    let preset = ctx.preset;
    let _ = writeln!(md, "# Reproduction report ({preset} preset)\n");
    let _ = writeln!(
        md,
        "Written by `wrinkling verify --preset {preset}` from the figures' JSON in `{}` and \
         `paper/claims.toml`.\n",
        ctx.fig_dir.display()
    );
    let _ = writeln!(md, "{}\n", ctx.count_text());
    let current = crate::io::cache::MODEL_VERSION;
    let stale: Vec<String> = ctx
        .figures
        .iter()
        .filter_map(|f| f.record.as_ref().map(|r| (&f.name, &r.model_version)))
        .filter(|(_, m)| m.as_str() != current)
        .map(|(n, m)| format!("{n} (`{m}`)"))
        .collect();
    if !stale.is_empty() {
        let _ = writeln!(
            md,
            "Computed under an older model than the code's (`{current}`), so their verdicts are \
             marked and are not evidence for the current model until rerun: {}.\n",
            stale.join(", ")
        );
    }
    how_to_read(&mut md);
    summary(&mut md, ctx);
    by_figure(&mut md, ctx);
    differences(&mut md, ctx);
    left_out(&mut md, ctx);
    history(&mut md, ctx);
    cost(&mut md, ctx);
    md
}

fn how_to_read(md: &mut String) {
    let _ = writeln!(md, "## How to read it\n");
    let _ = writeln!(md, "Verdicts: {VERDICTS}\n");
    let _ = writeln!(
        md,
        "Tolerances are read from the paper's text: its stated precision, or the precision its \
         figure can be read to; each one's reason is beside it. Where a tolerance, a criterion \
         or a measurement's rule changed, the History section says when, why, and whether our \
         number was known then.\n"
    );
    let _ = writeln!(
        md,
        "Every difference carries the status of its explanation: **tested** (a computation in \
         this project shows the cause; it is named), **hypothesis** (a cause is proposed but not \
         computed; the computation that would test it is named), or **none** (no cause is \
         known).\n"
    );
    let _ = writeln!(md, "{UNITS}\n");
    for (term, meaning) in GLOSSARY {
        let _ = writeln!(md, "- **{term}**: {meaning}.");
    }
    let _ = writeln!(md);
}

fn summary(md: &mut String, ctx: &Context) {
    let _ = writeln!(md, "## Summary\n");
    let _ = writeln!(md, "| claim | kind | published | ours | verdict |");
    let _ = writeln!(md, "|---|---|---|---|---|");
    for (c, k) in ctx.pairs() {
        let _ = writeln!(
            md,
            "| {}{} | {} | {} | {} | {} |",
            c.id,
            if c.must_hold { " (must hold)" } else { "" },
            kind_label(c),
            cell(&c.published),
            cell(&k.short),
            k.verdict.label()
        );
    }
    let _ = writeln!(md);
}

fn kind_label(c: &Claim) -> &'static str {
    match c.kind {
        super::Kind::Paper => "paper",
        super::Kind::Own => "own",
        super::Kind::Replay => "replay",
    }
}

/// `text` for a Markdown table cell: a `|` in it would end the cell.
pub fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The tolerance in words with its reason.
pub fn tolerance_text(c: &Claim) -> String {
    let t = c.tolerance.map(interval);
    match (t, &c.tolerance_reason) {
        (Some(t), Some(r)) => format!("{t}: {r}"),
        (Some(t), None) => t,
        (None, Some(r)) => r.clone(),
        (None, None) => "qualitative".into(),
    }
}

fn by_figure(md: &mut String, ctx: &Context) {
    let _ = writeln!(md, "## The claims, figure by figure\n");
    for f in ctx.figures {
        let mine: Vec<(&Claim, &Checked)> =
            ctx.pairs().filter(|(c, _)| c.figure == f.name).collect();
        let _ = writeln!(md, "### {}\n\n{}.\n", f.name, f.shows);
        if f.preset != ctx.preset && f.record.is_some() {
            let _ = writeln!(
                md,
                "Read from the `{}` preset's run (`figures/{}/{}.json`), which holds more than the {} preset's.\n",
                f.preset, f.preset, f.name, ctx.preset
            );
        }
        if let Some(p) = &f.fuller_missing {
            let _ = writeln!(
                md,
                "The `{p}` preset's run, which holds more than the {} preset's, is missing (`figures/{p}/{}.json`; `{} --preset {p}` computes it): read from the {} preset's run.\n",
                ctx.preset, f.name, f.name, ctx.preset
            );
        }
        if f.record.is_some() {
            let _ = writeln!(md, "![{}]({})\n", f.name, f.image);
        } else {
            let _ = writeln!(md, "Not run for this preset.\n");
        }
        if mine.is_empty() {
            continue;
        }
        let _ = writeln!(
            md,
            "| claim | source | published | ours | tolerance | verdict |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for (c, k) in mine {
            let _ = writeln!(
                md,
                "| **{}**{}: {} | {} | {} | {} | {} | {} |",
                c.id,
                if c.must_hold { " (must hold)" } else { "" },
                cell(&c.statement),
                cell(&c.source),
                cell(&c.published),
                cell(&k.text),
                cell(&tolerance_text(c)),
                k.verdict.label()
            );
        }
        if let Some(Ok(Headline::KickScan(k))) = &f.headline {
            let gain = ctx
                .claims
                .claim
                .iter()
                .find(|c| c.id == super::ClaimId::MaxGainReplay)
                .and_then(|c| c.tolerance)
                .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
            let _ = writeln!(md, "\nEvery scan point:\n\n{}", super::kick::table(k, gain));
        }
        if let Some(Ok(h)) = &f.headline {
            let dropped = dropped(h);
            if !dropped.is_empty() {
                let _ = writeln!(md, "\nLeft out: {}", dropped.join("; "));
            }
        }
        let _ = writeln!(md);
    }
}

fn differences(md: &mut String, ctx: &Context) {
    for (title, verdicts) in [
        (
            "Where we differ, and why",
            &[Verdict::Differs, Verdict::Consistent][..],
        ),
        ("Reproduced, with a caveat", &[Verdict::Reproduced][..]),
    ] {
        let of: Vec<(&Claim, &Checked)> = ctx
            .pairs()
            .filter(|(c, k)| {
                verdicts.contains(&k.verdict) && (k.verdict != Verdict::Reproduced || c.caveat)
            })
            .collect();
        if !of.is_empty() {
            let _ = writeln!(md, "## {title}\n");
            explained(md, &of);
        }
    }
}

/// One item per claim: its verdict, its explanation's status, the explanation and its test.
fn explained(md: &mut String, of: &[(&Claim, &Checked)]) {
    for &(c, k) in of {
        let status = c.explanation_status.unwrap_or(Status::None);
        let why = k.why.clone().unwrap_or_else(|| "No cause is known.".into());
        let test = match (status, &c.explanation_test) {
            (Status::Tested, Some(t)) => format!(" *Tested by*: {t}."),
            (Status::Hypothesis, Some(t)) => format!(" *Would be tested by*: {t}."),
            _ => String::new(),
        };
        let _ = writeln!(
            md,
            "- **{}** ({}; explanation: {}): {why}{test}",
            c.id,
            k.verdict.label(),
            status.label()
        );
    }
    let _ = writeln!(md);
}

/// What a figure left out of its means, from its headline.
fn dropped(h: &Headline) -> Vec<String> {
    let reasons = |f: &[String]| {
        if f.is_empty() {
            String::new()
        } else {
            format!(" ({})", f.join("; "))
        }
    };
    match h {
        Headline::EnergyRatio(h) => {
            let each: Vec<String> = h
                .densities
                .iter()
                .map(|d| format!("{} of {} (eta {})", d.realisations, d.seeds, d.eta))
                .collect();
            let mut v = vec![format!("keeps {} realisations", each.join(", "))];
            v.extend(
                h.densities
                    .iter()
                    .filter(|d| !d.failed.is_empty())
                    .map(|d| format!("eta {}: {}", d.eta, d.failed.join("; "))),
            );
            v
        }
        Headline::Hysteresis(h) => vec![kept(
            "swept up and down",
            h.realisations,
            h.seeds,
            &reasons(&h.failed),
        )],
        Headline::Barrier(h) => vec![kept(
            "measured",
            h.realisations.len(),
            h.seeds,
            &reasons(&h.failed),
        )],
        Headline::CollapseRegular(h) if !h.failed.is_empty() => {
            vec![format!("curves: {}", h.failed.join("; "))]
        }
        _ => Vec::new(),
    }
}

/// `all 10 realisations swept up and down`, or `9 of 10 ... (why)`.
fn kept(what: &str, kept: usize, of: usize, why: &str) -> String {
    if kept == of && why.is_empty() {
        format!("all {} {what}", count(of, "realisation"))
    } else {
        format!("{kept} of {} {what}{why}", count(of, "realisation"))
    }
}

fn left_out(md: &mut String, ctx: &Context) {
    let _ = writeln!(md, "## What was left out\n");
    let _ = writeln!(
        md,
        "A realisation whose minimiser did not converge at some strain is left out of a \
         figure's means rather than averaged unrelaxed.\n"
    );
    for f in ctx.figures {
        if let Some(Ok(h)) = &f.headline {
            let d = dropped(h);
            if !d.is_empty() {
                let _ = writeln!(md, "- {}: {}.", f.name, d.join("; "));
            }
        }
    }
    let _ = writeln!(
        md,
        "\nThe other figures record what they left out in their JSON only (fig2a's failed \
         extrapolations, fig3b's failed curves, the replay's failed sweeps); figS uses \
         fig2c's sweeps and leaves out the same realisations.\n"
    );
}

fn history(md: &mut String, ctx: &Context) {
    let _ = writeln!(md, "## History\n");
    for (change, title, none) in [
        (
            Change::Rule,
            "Tolerances, criteria and rules that changed",
            "No tolerance or rule has changed.",
        ),
        (
            Change::Verdict,
            "Verdicts that moved with the model version, the rule unchanged",
            "No verdict has moved with the model version.",
        ),
    ] {
        let _ = writeln!(md, "### {title}\n");
        let mut any = false;
        for c in &ctx.claims.claim {
            for h in c.history.iter().filter(|h| h.change == change) {
                any = true;
                let commit = if h.commit.is_empty() {
                    String::new()
                } else {
                    format!(", {}", h.commit)
                };
                let _ = writeln!(
                    md,
                    "- **{}** ({}{commit}): {}. Why: {}.",
                    c.id, h.date, h.what, h.why
                );
            }
        }
        if !any {
            let _ = writeln!(md, "{none}");
        }
        let _ = writeln!(md);
    }
}

fn cost(md: &mut String, ctx: &Context) {
    let _ = writeln!(md, "## What the figures cost\n");
    let run: Vec<&FigureData> = ctx.figures.iter().filter(|f| f.record.is_some()).collect();
    let mut walls: Vec<(f64, Vec<&str>)> = Vec::new();
    for f in &run {
        let w = f.record.as_ref().map_or(0.0, |r| r.cost.wall_seconds);
        match walls.iter_mut().find(|(x, _)| *x == w) {
            Some((_, names)) => names.push(&f.name),
            None => walls.push((w, vec![&f.name])),
        }
    }
    match walls.as_slice() {
        [] => {}
        [(w, _)] => {
            let _ = writeln!(
                md,
                "Every figure below was drawn by one run of {w:.1} s wall (the run's time, not \
                 a figure's); the columns are each figure's share.\n"
            );
        }
        many => {
            let each: Vec<String> = many
                .iter()
                .map(|(w, n)| format!("{w:.1} s for {}", n.join(", ")))
                .collect();
            let _ = writeln!(
                md,
                "Wall time of the runs that drew them: {}.\n",
                each.join("; ")
            );
        }
    }
    let _ = writeln!(
        md,
        "| figure | model | tasks | from the cache | computed | minimiser time of this run (s) | evaluations of this run | minimiser time of all its data (s) | factorisations of all its data |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for f in ctx.figures {
        match &f.record {
            Some(r) => {
                let c = &r.cost;
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {:.1} | {} | {:.1} | {} |",
                    f.name,
                    r.model_version,
                    c.tasks,
                    c.cache_hits,
                    c.computed,
                    c.solver_seconds,
                    c.evaluations,
                    c.data_solver_seconds,
                    c.data_factorizations
                );
            }
            None => {
                let _ = writeln!(md, "| {} | not run | | | | | | | |", f.name);
            }
        }
    }
}
