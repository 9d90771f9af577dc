//! Reproducibility of the committed paper figures: recomputes a figure with the paper preset
//! from an empty cache and requires its JSON to equal the committed `figures/paper/` one,
//! everything but the `cost` block (wall-clock seconds). Minutes per figure, so ignored by
//! `cargo test`; CI runs it (`cargo test --release --test reproduce -- --ignored`).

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

fn reproduces(bin: &str, name: &str) {
    let (data, out) = (tmp(&format!("{name}-data")), tmp(&format!("{name}-out")));
    let status = Command::new(bin)
        .args(["--preset", "paper", "--quiet", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "{name}: {status}");
    let committed = without_cost(&PathBuf::from(format!("figures/paper/{name}.json")));
    let ours = without_cost(&out.join(format!("{name}.json")));
    // Bit for bit: serde_json writes the shortest round-trip form of every float.
    assert!(
        committed == ours,
        "{name}: recomputed JSON differs from figures/paper/{name}.json"
    );
    let _ = std::fs::remove_dir_all(&data);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
#[ignore = "minutes: CI runs it with --ignored"]
fn fig3b_reproduces_from_an_empty_cache() {
    reproduces(
        env!("CARGO_BIN_EXE_fig3b_collapse_random"),
        "fig3b_collapse_random",
    );
}
