//! The figure pipeline end to end: configuration errors, the cache across a
//! SIGKILL, damaged entries, thread-count independence, the task list, and the quick preset's
//! headline numbers (snapshots and physics invariants).

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const FIG2A: &str = env!("CARGO_BIN_EXE_fig2a_critical_shear");
const TINY: &str = "tests/fixtures/fig2a_tiny.toml";

fn tmp(name: &str) -> PathBuf {
    common::scratch("figtest", name)
}

fn tiny(data: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(FIG2A);
    c.args(["--config", TINY, "--preset", "tiny", "--quiet", "--data"])
        .arg(data)
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

fn headline(out: &Path, name: &str) -> Value {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(format!("{name}.json"))).unwrap())
            .unwrap();
    v["headline"].clone()
}

fn cost(out: &Path, name: &str) -> Value {
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(format!("{name}.json"))).unwrap())
            .unwrap();
    v["cost"].clone()
}

fn entries(data: &Path) -> usize {
    std::fs::read_dir(data).map_or(0, |r| {
        r.flatten()
            .filter(|e| e.path().join("MANIFEST.json").exists())
            .count()
    })
}

#[test]
fn bad_configurations_exit_2_and_write_nothing() {
    for (preset, needle) in [
        ("bad_key", "unknown field `sine_epss`"),
        ("bad_lb", "lb must be finite and > 0"),
        ("no_such_preset", "no preset `no_such_preset`"),
    ] {
        let (data, out) = (
            tmp(&format!("bad-{preset}-d")),
            tmp(&format!("bad-{preset}-o")),
        );
        let o = Command::new(FIG2A)
            .args(["--config", TINY, "--preset", preset, "--data"])
            .arg(&data)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{preset}: {err}");
        assert!(err.contains(needle), "{preset}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{preset}: one line: {err}");
        assert!(!data.exists() && !out.exists(), "{preset}: nothing written");
    }
    let o = Command::new(FIG2A)
        .args(["--config", "tests/fixtures/missing.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
}

/// Kill a run part-way with SIGKILL, rerun: the result equals an uninterrupted run's, the
/// finished tasks come from the cache; a damaged entry is detected and recomputed; the same
/// run with 1 and 2 threads gives identical numbers.
#[test]
fn killed_run_resumes_to_identical_results_and_damage_is_recomputed() {
    let (ref_data, ref_out) = (tmp("ref-d"), tmp("ref-o"));
    let o = tiny(&ref_data, &ref_out, &[])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = headline(&ref_out, "fig2a_critical_shear");
    let ref_factorizations = cost(&ref_out, "fig2a_critical_shear")["data_factorizations"].clone();
    assert!(
        ref_factorizations.as_u64().unwrap() > 0,
        "{ref_factorizations}"
    );
    let total = entries(&ref_data);
    assert!(total >= 10, "tiny run has its tasks: {total}");

    // Interrupted run: kill once some, not all, tasks are cached.
    let (data, out) = (tmp("kill-d"), tmp("kill-o"));
    let mut child = tiny(&data, &out, &[])
        .env("RAYON_NUM_THREADS", "1")
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while entries(&data) < 2 && t0.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = entries(&data);
    assert!(partial >= 2, "some tasks finished before the kill");
    assert!(!out.join("fig2a_critical_shear.json").exists() || partial == total);
    let o = tiny(&data, &out, &[])
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        headline(&out, "fig2a_critical_shear"),
        reference,
        "1 thread, resumed = 2 threads"
    );
    let c = cost(&out, "fig2a_critical_shear");
    assert!(
        c["cache_hits"].as_u64().unwrap() >= partial as u64 - 1,
        "{c}"
    );
    // No temporary directory survives the rerun.
    let leftovers = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .count();
    assert_eq!(leftovers, 0);
    // What the data cost is a property of the data: the same on every cached rerun, whatever
    // order the threads finish in, and the same factorisations as the uninterrupted run's.
    let cached_cost = || {
        let o = tiny(&data, &out, &[])
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let c = cost(&out, "fig2a_critical_shear");
        (
            c["data_solver_seconds"].clone(),
            c["data_factorizations"].clone(),
        )
    };
    let first = cached_cost();
    assert_eq!(first.1, ref_factorizations);
    assert_eq!(cached_cost(), first);

    // Damage one payload: detected, reported, recomputed, same result.
    let victim = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.join("rows.parquet").exists())
        .unwrap();
    let f = victim.join("rows.parquet");
    let mut bytes = std::fs::read(&f).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&f, &bytes).unwrap();
    let o = tiny(&data, &out, &[]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = cost(&out, "fig2a_critical_shear");
    assert_eq!(c["corrupt"].as_array().unwrap().len(), 1, "{c}");
    assert_eq!(c["computed"].as_u64(), Some(0), "{c}");
    assert_eq!(headline(&out, "fig2a_critical_shear"), reference);
    for d in [ref_data, ref_out, data, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn tasks_can_be_listed_and_run_one_by_one() {
    let (data, out) = (tmp("list-d"), tmp("list-o"));
    let o = tiny(&data, &out, &["--list-tasks"]).output().unwrap();
    assert!(o.status.success());
    let list = String::from_utf8_lossy(&o.stdout).into_owned();
    let keys: Vec<&str> = list.lines().map(|l| l.split(' ').next().unwrap()).collect();
    assert_eq!(
        keys.len(),
        12,
        "2 families x 3 l_b x (sweep + Hessian):\n{list}"
    );
    assert!(keys.iter().all(|k| k.len() == 64));
    assert!(!data.exists(), "listing computes nothing");
    let o = tiny(&data, &out, &["--task", &keys[0][..16]])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(entries(&data), 1);
    assert!(data.join(keys[0]).join("MANIFEST.json").exists());
    let o = tiny(&data, &out, &["--task", "ffffffffffffffff"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(data);
}

/// Rounds every float of a JSON value to `digits` significant digits (the physics, not the
/// round-off), so snapshots compare what matters. Magnitudes below 1e-12 are round-off in every
/// headline (the smallest physical one is `xi ~ 2e-5`; a hysteresis gap of two equal ratios
/// came out 0 or 1.1e-16 depending on the path) and become 0.
/// Asserts that `a` and `b` hold the same figure `name`: every image byte for byte, the JSON
/// equal but for its cost.
fn same_figure(a: &Path, b: &Path, name: &str) {
    for ext in ["svg", "png"] {
        let f = format!("{name}.{ext}");
        assert!(
            std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    let json = |d: &Path| {
        let mut v: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(format!("{name}.json"))).unwrap())
                .unwrap();
        v.as_object_mut()
            .unwrap()
            .remove("cost")
            .expect("a cost field");
        serde_json::to_string(&v).unwrap()
    };
    assert_eq!(json(a), json(b), "{name}.json beyond its cost");
}

/// Every figure's tasks as one graph in one process, from an empty cache, give the figure the
/// per-figure binary draws from another empty cache; the cost table written from that cache
/// then schedules a rerun, and the plan is consistent with it.
#[test]
fn one_graph_run_equals_the_per_figure_run() {
    let (d1, o1, d2, o2, configs) = (
        tmp("graph-d1"),
        tmp("graph-o1"),
        tmp("graph-d2"),
        tmp("graph-o2"),
        tmp("graph-configs"),
    );
    let name = "fig2a_critical_shear";
    assert!(tiny(&d1, &o1, &[]).status().unwrap().success());
    std::fs::create_dir_all(&configs).unwrap();
    std::fs::copy(TINY, configs.join(format!("{name}.toml"))).unwrap();
    let wrinkling = |args: &[&str], extra: &[&Path]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_wrinkling"));
        c.args(args);
        c.args(extra);
        c.output().unwrap()
    };
    let figures = |data: &Path, out: &Path, costs: &[&Path]| {
        let mut args = vec!["figures", "--preset", "tiny", "--only", name, "--quiet"];
        if !costs.is_empty() {
            args.push("--costs");
        }
        let mut c = Command::new(env!("CARGO_BIN_EXE_wrinkling"));
        c.args(&args).args(costs).arg("--configs").arg(&configs);
        c.arg("--data").arg(data).arg("--out").arg(out);
        c.output().unwrap()
    };
    let o = figures(&d2, &o2, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_figure(&o1, &o2, name);
    assert_eq!(entries(&d1), entries(&d2));
    assert!(
        !o2.join("REPORT.md").exists(),
        "--only draws no report (it would lack figures)"
    );

    // The cost table from the cache: one line per distinct task, costs as the cache records.
    let table = d2.join("costs.json");
    let none = tmp("graph-none");
    let o = wrinkling(
        &["costs", "--preset", "tiny", "--only", name, "--configs"],
        &[&configs, Path::new("--data"), &none],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no such cache directory") && err.lines().count() == 1,
        "{err}"
    );
    let mut c = Command::new(env!("CARGO_BIN_EXE_wrinkling"));
    c.args(["costs", "--preset", "tiny", "--only", name, "--configs"])
        .arg(&configs)
        .arg("--data")
        .arg(&d2)
        .arg("--out")
        .arg(&table);
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&table).unwrap()).unwrap();
    let rows = t["tasks"].as_array().unwrap();
    assert_eq!(rows.len(), entries(&d2));
    let total: f64 = rows.iter().map(|r| r["seconds"].as_f64().unwrap()).sum();
    let fig_cost = cost(&o2, name);
    assert!(
        (total - fig_cost["data_solver_seconds"].as_f64().unwrap()).abs() < 1e-9 * total.max(1.0)
    );
    let facts: u64 = rows
        .iter()
        .map(|r| r["factorizations"].as_u64().unwrap())
        .sum();
    assert_eq!(facts, fig_cost["data_factorizations"].as_u64().unwrap());

    // Scheduled by that table, from the cache: the same figure again.
    let o3 = tmp("graph-o3");
    let o = figures(&d2, &o3, &[&table]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_figure(&o1, &o3, name);
    assert_eq!(cost(&o3, name)["computed"], 0);

    // The plan: the critical path bounds every wall time from below, one core takes the sum.
    let mut c = Command::new(env!("CARGO_BIN_EXE_wrinkling"));
    c.args([
        "plan",
        "--preset",
        "tiny",
        "--only",
        name,
        "--cores",
        "1,2,1000",
        "--configs",
    ])
    .arg(&configs)
    .arg("--costs")
    .arg(&table);
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(o.stdout).unwrap();
    let walls: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| cores"))
        .map(|l| l.split('|').nth(2).unwrap().trim().parse().unwrap())
        .collect();
    assert_eq!(walls.len(), 3, "{text}");
    assert!((walls[0] - total.round()).abs() <= 1.0, "{text}");
    assert!(walls[0] >= walls[1] && walls[1] >= walls[2], "{text}");
    let critical: f64 = text
        .split("critical path ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (walls[2] - critical).abs() <= 1.0,
        "enough cores: the critical path. {text}"
    );
    for d in [d1, o1, d2, o2, o3, configs] {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn round(v: &Value, digits: i32) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap();
            if x.abs() < 1e-12 {
                return serde_json::json!(0.0);
            }
            if !x.is_finite() {
                return v.clone();
            }
            let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
            serde_json::json!((x * scale).round() / scale)
        }
        Value::Array(a) => Value::Array(a.iter().map(|x| round(x, digits)).collect()),
        Value::Object(m) => Value::Object(
            m.iter()
                .map(|(k, x)| (k.clone(), round(x, digits)))
                .collect(),
        ),
        _ => v.clone(),
    }
}

const FIGURES: [&str; 8] = [
    "fig2a_critical_shear",
    "fig2c_energy_ratio",
    "figS_crossover",
    "fig2b_hysteresis",
    "fig3a_collapse_regular",
    "fig3b_collapse_random",
    "fig1_snapshots",
    "figB_barrier",
];

fn bin(name: &str) -> &'static str {
    match name {
        "fig1_snapshots" => env!("CARGO_BIN_EXE_fig1_snapshots"),
        "fig2a_critical_shear" => env!("CARGO_BIN_EXE_fig2a_critical_shear"),
        "fig2b_hysteresis" => env!("CARGO_BIN_EXE_fig2b_hysteresis"),
        "fig2c_energy_ratio" => env!("CARGO_BIN_EXE_fig2c_energy_ratio"),
        "fig3a_collapse_regular" => env!("CARGO_BIN_EXE_fig3a_collapse_regular"),
        "fig3b_collapse_random" => env!("CARGO_BIN_EXE_fig3b_collapse_random"),
        "figS_crossover" => env!("CARGO_BIN_EXE_figS_crossover"),
        "figB_barrier" => env!("CARGO_BIN_EXE_figB_barrier"),
        _ => unreachable!(),
    }
}

/// The quick preset of every figure: headline numbers snapshotted (3 significant digits) and
/// the qualitative physics asserted; then `wrinkling verify` on them.
#[test]
fn quick_preset_headlines_and_invariants() {
    let (data, out) = (tmp("quick-d"), tmp("quick-o"));
    for name in FIGURES {
        let o = Command::new(bin(name))
            .args(["--preset", "quick", "--quiet", "--data"])
            .arg(&data)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(out.join(format!("{name}.png")).exists());
        // The image says what its data cost: the JSON's factorisation count, in the footer.
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        let factorizations = cost(&out, name)["data_factorizations"].as_u64().unwrap();
        assert!(factorizations > 0, "{name}");
        assert!(
            svg.contains(&format!(
                "{name}, quick preset, {}: data from {} tasks, {factorizations} sparse factorisations",
                wrinkling::io::cache::MODEL_VERSION,
                cost(&out, name)["tasks"]
            )),
            "{name}: no cost footer"
        );
        insta::assert_json_snapshot!(name, round(&headline(&out, name), 3));
    }
    // Fig. 2(c): wrinkling never costs energy; the gain is largest at small strain and decays.
    let h = headline(&out, "fig2c_energy_ratio");
    for d in h["densities"].as_array().unwrap() {
        let curve = d["curve"].as_array().unwrap();
        assert!(!curve.is_empty(), "{d}");
        for p in curve {
            assert!(p[1].as_f64().unwrap() <= 1.0 + 1e-9, "E_wr <= E_pl: {p}");
        }
        let last = curve.last().unwrap()[1].as_f64().unwrap();
        let min = d["max_gain"].as_f64().unwrap();
        assert!(
            last > 1.0 - min,
            "ratio recovers towards 1 at large strain: {d}"
        );
    }
    assert_eq!(h["denser_gain_more"], Value::Bool(true), "{h}");
    // Fig. 2(a): regular exponents near the continuum value 2.
    let h = headline(&out, "fig2a_critical_shear");
    for f in h["families"].as_array().unwrap() {
        if f["kind"] == "triangular" {
            let a = f["alpha"].as_f64().unwrap();
            assert!((1.8..=2.1).contains(&a), "regular alpha {a}");
        }
    }
    // Fig. B: the reverse sweep flattens where the planar state becomes a minimum, and its
    // A^2 extrapolates to the planar state's threshold (a continuous onset).
    let h = headline(&out, "figB_barrier");
    for b in h["realisations"].as_array().unwrap() {
        let steps = b["window_steps"].as_f64().unwrap();
        assert!(steps <= 1.0, "no wrinkled minimum below gamma_c: {b}");
        let zero = b["a2_zero_over_gamma_c"].as_f64().unwrap();
        assert!((zero - 1.0).abs() < 0.05, "A^2 -> 0 at gamma_c: {b}");
    }
    // Every figure as one graph in one process, from the same cache: the same figures, and
    // the report beside them.
    let out2 = tmp("quick-o2");
    let o = Command::new(env!("CARGO_BIN_EXE_wrinkling"))
        .args(["figures", "--preset", "quick", "--quiet", "--data"])
        .arg(&data)
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in FIGURES {
        same_figure(&out, &out2, name);
        assert_eq!(cost(&out2, name)["computed"], 0, "{name}");
    }
    assert!(out2.join("REPORT.md").exists());
    let _ = std::fs::remove_dir_all(out2);
    let o = Command::new(env!("CARGO_BIN_EXE_wrinkling"))
        .args(["verify", "--preset", "quick", "--figures"])
        .arg(&out)
        .arg("--out")
        .arg(out.join("REPORT.md"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report.contains("| **alpha_plate** (must hold)"));
    assert!(
        report.contains("not computed"),
        "claims needing the paper preset say so"
    );
    let _ = std::fs::remove_dir_all(data);
    let _ = std::fs::remove_dir_all(out);
}

/// `wrinkling cache` finds a computed task by the words of its label, with its directory and
/// files; a cache without the words lists nothing.
#[test]
fn the_cache_lists_its_tasks_by_label() {
    let (data, out) = (tmp("listing-d"), tmp("listing-o"));
    let o = tiny(&data, &out, &["--list-tasks"]).output().unwrap();
    let list = String::from_utf8_lossy(&o.stdout).into_owned();
    let (key, label) = list.lines().next().unwrap().split_once(' ').unwrap();
    let o = tiny(&data, &out, &["--task", key]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cache = |words: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_wrinkling"))
            .arg("cache")
            .arg("--data")
            .arg(&data)
            .args(words)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let words: Vec<&str> = label.split([' ', '=']).take(4).collect();
    let found = cache(&words);
    let lines: Vec<Vec<&str>> = found.lines().map(|l| l.split('\t').collect()).collect();
    assert_eq!(lines.len(), 1, "{found}");
    assert_eq!(lines[0][0], data.join(key).to_str().unwrap());
    assert_eq!(lines[0][1], label);
    assert!(data.join(key).join("MANIFEST.json").exists());
    assert!(cache(&["no-such-word"]).is_empty());
    let _ = std::fs::remove_dir_all(data);
}
