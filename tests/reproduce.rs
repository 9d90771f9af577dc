//! Reproducibility of the committed paper figures: recomputes, from an empty cache, every paper
//! figure whose tasks fit [`BUDGET_SECONDS`] on [`CORES`] cores by the recorded task costs
//! (`paper/task_costs/paper.json`; the same selection on every machine, printed by `wrinkling
//! plan --preset paper --fit 600 --cores 2`), and requires each figure's JSON to equal the
//! committed `figures/paper/` one, everything but the `cost` block (wall-clock seconds).
//! Minutes, so ignored by `cargo test`; CI runs it (`cargo test --release --test reproduce --
//! --ignored`).

mod common;

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    common::scratch("repro", name)
}

fn without_cost(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut()
        .expect("a figure's JSON is an object")
        .remove("cost");
    v
}

/// The budget of recorded cost CI recomputes within: 10 minutes of wall time on 2 cores of the
/// machine the costs were recorded on.
const BUDGET_SECONDS: f64 = 600.0;
const CORES: usize = 2;

/// The paper figures CI recomputes.
fn selection() -> Vec<&'static str> {
    let table = wrinkling::scene::costs::CostTable::read(std::path::Path::new(
        "paper/task_costs/paper.json",
    ))
    .unwrap();
    let figs: Vec<(&str, Vec<wrinkling::scene::task::Task>)> = wrinkling::figures::ALL
        .iter()
        .map(|e| {
            let config = PathBuf::from(format!("figures/{}.toml", e.name));
            (e.name, (e.tasks)(&config, "paper").unwrap())
        })
        .collect();
    wrinkling::scene::reproduce::within_budget(&figs, &table, CORES, BUDGET_SECONDS).unwrap()
}

/// The committed costs select at least the cheapest paper figure (Fig. 3(b), a minute).
#[test]
fn ci_recomputes_at_least_the_cheapest_figure() {
    let sel = selection();
    assert!(sel.contains(&"fig3b_collapse_random"), "{sel:?}");
}

#[test]
#[ignore = "minutes: CI runs it with --ignored"]
fn the_figures_within_the_budget_reproduce_from_an_empty_cache() {
    let sel = selection();
    eprintln!("recomputing {}", sel.join(", "));
    let (data, out) = (tmp("ci-data"), tmp("ci-out"));
    let status = Command::new(env!("CARGO_BIN_EXE_wrinkling"))
        .args([
            "figures",
            "--preset",
            "paper",
            "--no-report",
            "--quiet",
            "--only",
        ])
        .arg(sel.join(","))
        .arg("--data")
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "{status}");
    let differ: Vec<&str> = sel
        .iter()
        .copied()
        .filter(|name| {
            without_cost(&PathBuf::from(format!("figures/paper/{name}.json")))
                != without_cost(&out.join(format!("{name}.json")))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "recomputed JSON differs from figures/paper/ for {differ:?}"
    );
    let _ = std::fs::remove_dir_all(&data);
    let _ = std::fs::remove_dir_all(&out);
}
