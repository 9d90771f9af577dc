//! The `wrinkling` command line: outputs, bad input (one line, exit code 2, nothing written),
//! and bit-identical results with one and two threads.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wrinkling"))
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

fn run(args: &[&str], threads: Option<usize>) -> Output {
    let mut cmd = bin();
    cmd.args(args);
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    cmd.output().expect("run wrinkling")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn network_writes_its_files_and_summary() {
    let out = scratch("net");
    let o = run(
        &[
            "network",
            "--kind",
            "triangular",
            "--eta",
            "10",
            "--out",
            out.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "network.json",
        "network.lmp",
        "in.network",
        "network.vtk",
        "summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["eta"], 10.0);
    assert_eq!(s["eta_target"], 10.0);
    assert_eq!(s["boundary_nodes"], 20);
    let g = s["shear_modulus"].as_f64().unwrap();
    assert!((g - 3f64.sqrt() / (4.0 * 0.15)).abs() < 1e-12);
    std::fs::remove_dir_all(&out).unwrap();
}

/// Runs `args` (whitespace-separated; `{net}`, `{out}`, `{state}` substituted) and asserts the
/// bad-input contract: exit code 2, one line on stderr naming `names`, nothing on stdout.
fn assert_rejected(template: &str, names: &str, subst: &[(&str, &str)]) {
    let args: Vec<String> = template
        .split_whitespace()
        .map(|a| {
            subst
                .iter()
                .fold(a.to_string(), |a, (k, v)| a.replace(k, v))
        })
        .collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run(&args, None);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    assert!(
        err.contains(names),
        "{args:?}: error does not name {names}: {err}"
    );
    assert!(o.stdout.is_empty(), "{args:?} printed a result");
}

/// Every file under `dir` with its bytes (empty if `dir` does not exist).
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .map(|e| {
            let p = e.unwrap().path();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn bad_input_is_one_line_exit_2_and_writes_nothing() {
    let net = scratch("bad-net");
    let o = run(
        &[
            "network",
            "--kind",
            "triangular",
            "--eta",
            "8",
            "--out",
            net.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success());
    let out = scratch("bad-out");
    let o_str = out.to_str().unwrap().to_string();
    let n_str = net.to_str().unwrap().to_string();
    // A valid state of another (larger) network, a truncated state file and one with a NaN.
    let other = scratch("bad-other");
    let good = scratch("bad-state");
    for (dir, eta) in [(&other, "10"), (&good, "8")] {
        let o = run(
            &[
                "network",
                "--kind",
                "triangular",
                "--eta",
                eta,
                "--out",
                dir.to_str().unwrap(),
            ],
            None,
        );
        assert!(o.status.success());
        let o = run(
            &[
                "relax",
                "--network",
                dir.to_str().unwrap(),
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--lb",
                "1e-3",
                "--out",
                dir.to_str().unwrap(),
            ],
            None,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let truncated = scratch("bad-truncated");
    std::fs::create_dir_all(&truncated).unwrap();
    let state = std::fs::read(good.join("state.json")).unwrap();
    std::fs::write(truncated.join("state.json"), &state[..state.len() / 2]).unwrap();
    let nonfinite = scratch("bad-nonfinite");
    std::fs::create_dir_all(&nonfinite).unwrap();
    let mut st: serde_json::Value = serde_json::from_slice(&state).unwrap();
    // serde_json writes a NaN or an infinity as null.
    st["x"][0] = serde_json::Value::Null;
    std::fs::write(nonfinite.join("state.json"), st.to_string()).unwrap();
    let subst = [
        ("{net}", n_str.as_str()),
        ("{out}", o_str.as_str()),
        ("{other}", other.to_str().unwrap()),
        ("{good}", good.to_str().unwrap()),
        ("{truncated}", truncated.to_str().unwrap()),
        ("{nonfinite}", nonfinite.to_str().unwrap()),
    ];
    let relax = "relax --network {net} --gamma 0.01 --mode planar --lb 1e-3 --out {out}";
    let sweep =
        "sweep --network {net} --lb 1e-3 --mode wrinkled --gammas 0:0.002:0.001 --out {out}";
    let threshold = "threshold --kind triangular --eta 8 --lb 1e-3 --lx 1 --ly 1";
    let cases: Vec<(String, &str)> = vec![
        // network: density, cell, kind.
        ("network --kind random --eta -3 --out {out}".into(), "--eta"),
        (
            "network --kind random --eta nan --out {out}".into(),
            "--eta",
        ),
        (
            "network --kind random --eta inf --out {out}".into(),
            "--eta",
        ),
        ("network --kind random --eta 0 --out {out}".into(), "--eta"),
        ("network --kind random --eta 3 --out {out}".into(), "eta"),
        ("network --kind random --eta 5.9 --out {out}".into(), "eta"),
        (
            "network --kind hexagonal --eta 30 --out {out}".into(),
            "--kind",
        ),
        (
            "network --kind random --eta 30 --lx 0 --out {out}".into(),
            "--lx",
        ),
        (
            "network --kind random --eta 30 --lx nan --out {out}".into(),
            "--lx",
        ),
        (
            "network --kind random --eta 30 --ly -1.5 --out {out}".into(),
            "--ly",
        ),
        (
            "network --kind random --eta 30 --ly inf --out {out}".into(),
            "--ly",
        ),
        (
            "network --kind triangular --eta 2 --out {out}".into(),
            "eta",
        ),
        (
            "network --kind triangular --eta 20.5 --out {out}".into(),
            "eta",
        ),
        // relax: material, strain, mode, perturbation, solver, tolerances, files.
        (relax.replace("--lb 1e-3", "--lb 0"), "--lb"),
        (relax.replace("--lb 1e-3", "--lb -1e-3"), "--lb"),
        (relax.replace("--lb 1e-3", "--lb inf"), "--lb"),
        (relax.replace("--gamma 0.01", "--gamma inf"), "--gamma"),
        (relax.replace("--gamma 0.01", "--gamma nan"), "--gamma"),
        (relax.replace("planar", "curly"), "--mode"),
        (
            relax.replace("planar", "wrinkled --perturb gauss:1"),
            "perturb",
        ),
        (
            relax.replace("planar", "wrinkled --perturb random:-1"),
            "perturb",
        ),
        (
            relax.replace("planar", "planar --perturb sine:1e-3"),
            "perturb",
        ),
        (relax.replace("planar", "planar --solver magic"), "solver"),
        (relax.replace("planar", "planar --ftol 0"), "--ftol"),
        (relax.replace("planar", "planar --ftol nan"), "--ftol"),
        (relax.replace("planar", "planar --ftol -1e-8"), "--ftol"),
        (relax.replace("planar", "planar --max-iter 0"), "--max-iter"),
        (
            relax.replace("planar", "planar --max-seconds 0"),
            "--max-seconds",
        ),
        (
            relax.replace("planar", "planar --ordering colamd"),
            "--ordering",
        ),
        (
            relax.replace("planar", "planar --solver cg --confirm-minimum"),
            "solver",
        ),
        (
            relax.replace("planar", "planar --solver lbfgs --ordering amd"),
            "solver",
        ),
        (relax.replace("{net}", "/nonexistent/net"), "network.json"),
        // sweep: strains, material, tolerances, stepping, solver, files.
        (sweep.replace("0:0.002:0.001", "0:0.002:0"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0:0.002:-0.001"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0:0.002:nan"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0:inf:0.001"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0,0.001,nan"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0:1e9:1e-3"), "--gammas"),
        (sweep.replace("0:0.002:0.001", "0:0.002"), "--gammas"),
        (sweep.replace("--lb 1e-3", "--lb 0"), "--lb"),
        (sweep.replace("--lb 1e-3", "--lb -1e-3"), "--lb"),
        (sweep.replace("--lb 1e-3", "--lb nan"), "--lb"),
        (sweep.replace("wrinkled", "wrinkled --ftol 0"), "--ftol"),
        (sweep.replace("wrinkled", "wrinkled --ftol inf"), "--ftol"),
        (
            sweep.replace("wrinkled", "wrinkled --max-seconds -1"),
            "--max-seconds",
        ),
        (
            sweep.replace("wrinkled", "wrinkled --max-iter 0"),
            "--max-iter",
        ),
        (
            sweep.replace("wrinkled", "wrinkled --min-step 0"),
            "--min-step",
        ),
        (
            sweep.replace("wrinkled", "wrinkled --max-dz nan"),
            "--max-dz",
        ),
        (sweep.replace("wrinkled", "wrinkled --max-dz 0"), "--max-dz"),
        (sweep.replace("wrinkled", "wrinkled --n-max 0"), "--n-max"),
        (
            sweep.replace("wrinkled", "wrinkled --solver magic"),
            "solver",
        ),
        (
            sweep.replace("wrinkled", "wrinkled --perturb-when sometimes"),
            "--perturb-when",
        ),
        (
            sweep.replace("wrinkled", "wrinkled --solver fire --ordering amd"),
            "solver",
        ),
        (sweep.replace("wrinkled", "curly"), "--mode"),
        (
            sweep.replace("wrinkled", "planar --perturb random:1e-6"),
            "perturb",
        ),
        (sweep.replace("{net}", "/nonexistent/net"), "network.json"),
        (format!("{sweep} --from /nonexistent/state"), "state.json"),
        (format!("{sweep} --from {{truncated}}"), "state.json"),
        (format!("{sweep} --from {{nonfinite}}"), "state.json"),
        (format!("{sweep} --from {{other}}"), "start state"),
        (
            format!("{sweep} --from {{good}}").replace("--lb 1e-3", "--lb 2e-3"),
            "lb",
        ),
        // threshold: the same parameters.
        (threshold.replace("triangular", "hexagonal"), "--kind"),
        (threshold.replace("--eta 8", "--eta 0"), "--eta"),
        ("threshold --kind random --eta 4 --lb 1e-3".into(), "eta"),
        (threshold.replace("--lb 1e-3", "--lb nan"), "--lb"),
        (threshold.replace("--lx 1", "--lx 0"), "--lx"),
        (threshold.replace("--ly 1", "--ly -1"), "--ly"),
        (format!("{threshold} --eps 0"), "--eps"),
        (format!("{threshold} --range inf"), "--range"),
        (format!("{threshold} --ftol 0"), "--ftol"),
    ];
    for (args, names) in &cases {
        assert_rejected(args, names, &subst);
        assert!(!out.exists(), "{args:?} wrote {out:?}");
    }
    // A corrupt or truncated network file: an error naming it, nothing written.
    let text = std::fs::read_to_string(net.join("network.json")).unwrap();
    for bad in [
        "{\"kind\": \"random\", \"lx\": 1.5".to_string(),
        text[..text.len() / 2].to_string(),
        "{\"kind\": \"random\"}".to_string(),
    ] {
        std::fs::write(net.join("network.json"), bad).unwrap();
        for args in [relax, sweep] {
            assert_rejected(args, "network.json", &subst);
            assert!(!out.exists());
        }
    }
    // An existing output directory is left as it was when the input is bad.
    std::fs::write(net.join("network.json"), &text).unwrap();
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("rows.parquet"), b"an earlier run").unwrap();
    let before = snapshot(&out);
    for args in [
        format!("{sweep} --from {{truncated}}"),
        format!("{sweep} --from {{other}}"),
        sweep.replace("--lb 1e-3", "--lb 0"),
        relax.replace("planar", "planar --ftol nan"),
    ] {
        assert_rejected(&args, "", &subst);
        assert_eq!(snapshot(&out), before, "{args} changed {out:?}");
    }
    for d in [&net, &out, &other, &good, &truncated, &nonfinite] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn relax_is_bit_identical_with_one_and_two_threads() {
    let net = scratch("det-net");
    let o = run(
        &[
            "network",
            "--kind",
            "random",
            "--eta",
            "30",
            "--lx",
            "1",
            "--ly",
            "1",
            "--seed",
            "3",
            "--out",
            net.to_str().unwrap(),
        ],
        None,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut results = Vec::new();
    for threads in [1, 2] {
        let out = scratch(&format!("det-{threads}"));
        let o = run(
            &[
                "relax",
                "--network",
                net.to_str().unwrap(),
                "--gamma",
                "0.02",
                "--mode",
                "wrinkled",
                "--perturb",
                "random:1e-6",
                "--seed",
                "5",
                "--lb",
                "5e-3",
                "--out",
                out.to_str().unwrap(),
            ],
            Some(threads),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = json(&out.join("summary.json"));
        assert!(s["converged"].as_bool().unwrap(), "{s}");
        let state = std::fs::read(out.join("state.json")).unwrap();
        results.push((s["energy"].clone(), s["iterations"].clone(), state));
        std::fs::remove_dir_all(&out).unwrap();
    }
    assert_eq!(results[0], results[1]);
    std::fs::remove_dir_all(&net).unwrap();
}

#[test]
fn relax_takes_newtons_ordering_and_confirm_minimum() {
    let net = network(
        "opts-net",
        &["--kind", "random", "--eta", "20", "--lx", "1", "--ly", "1"],
    );
    let mut energies = Vec::new();
    for (name, extra) in [
        ("opts-default", &[][..]),
        ("opts-amd", &["--ordering", "amd", "--confirm-minimum"][..]),
        ("opts-nd", &["--ordering", "nested_dissection"][..]),
    ] {
        let out = scratch(name);
        let mut a = vec![
            "relax",
            "--network",
            net.to_str().unwrap(),
            "--gamma",
            "0.02",
            "--mode",
            "planar",
            "--lb",
            "5e-3",
            "--ftol",
            "1e-10",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = run(&a, None);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s = json(&out.join("summary.json"));
        assert!(s["converged"].as_bool().unwrap(), "{name}: {s}");
        let settings = &s["settings"];
        match name {
            "opts-amd" => {
                assert_eq!(settings["ordering"], "amd");
                assert_eq!(settings["confirm_minimum"], true);
            }
            "opts-nd" => assert_eq!(settings["ordering"], "nested_dissection"),
            _ => assert!(settings.get("ordering").is_none(), "{settings}"),
        }
        energies.push(s["energy"]["total"].as_f64().unwrap());
        std::fs::remove_dir_all(&out).unwrap();
    }
    // The orderings take different paths; this small planar state has one minimum.
    for e in &energies[1..] {
        assert!(
            ((e - energies[0]) / energies[0]).abs() < 1e-9,
            "{energies:?}"
        );
    }
    std::fs::remove_dir_all(&net).unwrap();
}

/// `wrinkling network` into a fresh scratch directory.
fn network(name: &str, args: &[&str]) -> PathBuf {
    let dir = scratch(name);
    let mut a = vec!["network"];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", dir.to_str().unwrap()]);
    let o = run(&a, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir
}

/// The small triangular network (`eta' = 8`, 1 x 1 cell) that the sweep tests shear.
fn lattice(name: &str) -> PathBuf {
    network(
        name,
        &[
            "--kind",
            "triangular",
            "--eta",
            "8",
            "--lx",
            "1",
            "--ly",
            "1",
        ],
    )
}

/// `wrinkling sweep --network NET ARGS --out OUT` with `threads` threads.
fn sweep(net: &Path, args: &[&str], out: &Path, threads: Option<usize>) {
    let mut a = vec!["sweep", "--network", net.to_str().unwrap()];
    a.extend_from_slice(args);
    a.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let o = run(&a, threads);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn f64_column(t: &wrinkling::io::parquet::Table, name: &str) -> Vec<f64> {
    let c = t.frame.column(name).unwrap().f64().unwrap().clone();
    c.into_no_null_iter().collect()
}

#[test]
fn sweep_writes_parquet_with_its_parameters_and_continues_from_its_state() {
    use wrinkling::io::parquet;
    let net = lattice("sweep-net");
    let up = scratch("sweep-up");
    let args = [
        "--lb",
        "2e-3",
        "--mode",
        "wrinkled",
        "--gammas",
        "0.002:0.006:0.002",
        "--perturb",
        "sine:1e-5",
        "--perturb-when",
        "once",
        "--seed",
        "9",
        "--ftol",
        "1e-10",
    ];
    sweep(&net, &args, &up, None);
    let mut files: Vec<String> = std::fs::read_dir(&up)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(files, ["rows.parquet", "state.json"]);
    let t = parquet::read(&up.join("rows.parquet")).unwrap();
    assert_eq!(f64_column(&t, "gamma"), [0.002, 0.004, 0.006]);
    assert_eq!(t.model_version(), Some(wrinkling::io::cache::MODEL_VERSION));
    let p = t.params().unwrap();
    println!("{p:#}");
    let n = &p["network"];
    assert_eq!(n["kind"], "triangular");
    assert_eq!(n["eta"], 8.0);
    assert_eq!(n["eta_target"], 8.0);
    assert_eq!(n["seed"], 1);
    assert_eq!(n["lx"], 1.0);
    assert!(n["ly"].as_f64().unwrap() > 0.0);
    let net_bytes = std::fs::read(net.join("network.json")).unwrap();
    assert_eq!(n["blake3"], blake3::hash(&net_bytes).to_hex().to_string());
    assert_eq!(p["lb"], 2e-3);
    assert_eq!(p["code_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["model_version"], wrinkling::io::cache::MODEL_VERSION);
    assert!(p["from"].is_null());
    let s = &p["spec"];
    assert_eq!(s["dims"], "spatial");
    assert_eq!(s["path"], serde_json::json!([0.002, 0.004, 0.006]));
    assert_eq!(
        s["perturb"],
        serde_json::json!({"kind": "sine", "eps": 1e-5, "n": 1})
    );
    assert_eq!(s["perturb_when"], "once");
    assert_eq!(s["seed"], 9);
    assert_eq!(s["solver"], "newton");
    assert_eq!(s["settings"]["ftol"], 1e-10);
    assert_eq!(s["settings"]["max_iter"], 100_000);
    assert_eq!(s["n_max"], 8);
    // Newton's options are written only when given.
    let keys = s["settings"].as_object().unwrap();
    assert!(!keys.contains_key("ordering") && !keys.contains_key("confirm_minimum"));
    let end = json(&up.join("state.json"));
    assert_eq!(end["gamma"], 0.006);

    // Back down from the saved end state.
    let down = scratch("sweep-down");
    sweep(
        &net,
        &[
            "--lb",
            "2e-3",
            "--mode",
            "wrinkled",
            "--gammas",
            "0.004,0",
            "--down",
            "--confirm-minimum",
            "--ordering",
            "fine-dissection",
            "--from",
            up.to_str().unwrap(),
        ],
        &down,
        None,
    );
    let t = parquet::read(&down.join("rows.parquet")).unwrap();
    assert_eq!(f64_column(&t, "gamma"), [0.004, 0.0]);
    let e = f64_column(&t, "e_total");
    assert!(e[1].abs() < 1e-16, "unsheared energy {}", e[1]);
    let p = t.params().unwrap();
    assert_eq!(p["from"]["gamma"], 0.006);
    assert_eq!(p["spec"]["settings"]["confirm_minimum"], true);
    assert_eq!(p["spec"]["settings"]["ordering"], "fine_dissection");
    let state_bytes = std::fs::read(up.join("state.json")).unwrap();
    assert_eq!(
        p["from"]["blake3"],
        blake3::hash(&state_bytes).to_hex().to_string()
    );
    assert_eq!(json(&down.join("state.json"))["gamma"], 0.0);
    for d in [&net, &up, &down] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// The command line and the figures build a sweep through different code (flags and
/// `scene::config::sweep_spec`); given a figure task's settings, `wrinkling sweep` must repeat
/// that task's rows and end state bit for bit.
#[test]
fn a_cli_sweep_repeats_a_figure_task_bit_for_bit() {
    use wrinkling::io::parquet;
    use wrinkling::model::{Dims, Material};
    use wrinkling::network::NetworkSpec;
    use wrinkling::scene::config::{sweep_spec, SolverConfig};
    use wrinkling::solve::SolverKind;
    let solver = SolverConfig {
        kind: SolverKind::Newton,
        ftol: 1e-9,
        max_iter: 5000,
        max_seconds: 36000.0,
        tangent_predictor: false,
        confirm_minimum: true,
        ordering: None,
        preconditioner: Default::default(),
    };
    let path = vec![0.002, 0.004, 0.006];
    let spec = sweep_spec(Dims::Spatial, path, "sine:1e-5:1", 4, &solver, 8).unwrap();
    let net = NetworkSpec::triangular(8, 1.0, 1.0).build().unwrap();
    let lib =
        wrinkling::protocol::sweep::run(&net, Material::from_lb(2e-3), &spec, None, &mut |_| {})
            .unwrap();
    assert!(
        lib.rows.iter().any(|r| r.amplitude > 1e-4),
        "nothing wrinkled"
    );

    let dir = lattice("figtask-net");
    let out = scratch("figtask-sweep");
    let args = [
        "--lb",
        "2e-3",
        "--mode",
        "wrinkled",
        "--gammas",
        "0.002,0.004,0.006",
        "--perturb",
        "sine:1e-5:1",
        "--seed",
        "4",
        "--ftol",
        "1e-9",
        "--max-iter",
        "5000",
        "--max-seconds",
        "36000",
        "--confirm-minimum",
    ];
    sweep(&dir, &args, &out, None);
    let t = parquet::read(&out.join("rows.parquet")).unwrap();
    for (name, lib_col) in [
        (
            "e_total",
            lib.rows.iter().map(|r| r.e_total).collect::<Vec<_>>(),
        ),
        ("amplitude", lib.rows.iter().map(|r| r.amplitude).collect()),
        ("max_z", lib.rows.iter().map(|r| r.max_z).collect()),
    ] {
        let cli: Vec<u64> = f64_column(&t, name).iter().map(|v| v.to_bits()).collect();
        let lib: Vec<u64> = lib_col.iter().map(|v| v.to_bits()).collect();
        assert_eq!(cli, lib, "{name}");
    }
    let end = json(&out.join("state.json"));
    let x: Vec<f64> = serde_json::from_value(end["x"].clone()).unwrap();
    assert_eq!(x, lib.end.x);
    for d in [&dir, &out] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn sweep_is_bit_identical_with_one_and_two_threads_and_on_repeat() {
    use wrinkling::io::parquet;
    // Random network, wrinkled branch, a fresh random perturbation before every increment.
    let net = network(
        "det-sweep-net",
        &[
            "--kind", "random", "--eta", "30", "--lx", "1", "--ly", "1", "--seed", "3",
        ],
    );
    let args = [
        "--lb",
        "5e-3",
        "--mode",
        "wrinkled",
        "--gammas",
        "0.01:0.04:0.01",
        "--perturb",
        "random:1e-6",
        "--seed",
        "5",
    ];
    let mut runs = Vec::new();
    for (k, threads) in [1, 2, 2].into_iter().enumerate() {
        let out = scratch(&format!("det-sweep-{k}"));
        sweep(&net, &args, &out, Some(threads));
        let mut t = parquet::read(&out.join("rows.parquet")).unwrap();
        let max_z = f64_column(&t, "max_z");
        let c = t.frame.column("converged").unwrap().bool().unwrap().clone();
        let conv: Vec<bool> = (0..c.len()).map(|i| c.get(i).unwrap()).collect();
        println!("threads {threads}: max|z| {max_z:?}, converged {conv:?}");
        assert!(conv.iter().all(|&c| c), "every strain converged");
        assert!(
            max_z.iter().any(|&z| z > 1e-3),
            "the sweep reaches the wrinkled branch"
        );
        // Timing aside, the table's bytes: every float's bits and the metadata.
        let _ = t.frame.drop_in_place("seconds").unwrap();
        let params = t.params().unwrap();
        let bytes = parquet::frame_to_bytes(&mut t.frame, &params).unwrap();
        let state = std::fs::read(out.join("state.json")).unwrap();
        runs.push((bytes, state));
        std::fs::remove_dir_all(&out).unwrap();
    }
    assert!(runs[0] == runs[1], "1 vs 2 threads differ");
    assert!(runs[1] == runs[2], "repeated run differs");
    std::fs::remove_dir_all(&net).unwrap();
}

/// A kick of 1e-7 tilts the shortest half-bond of random `eta = 47` (1.35e-6 long) so far that
/// the harmonic model collapsed it in the first increment (`|b|/l0 = 5e-9`, max force 3e10).
/// With the compression barrier the increment reaches the minimum that a kick of 1e-10 (too
/// small to fold anything) reaches.
#[test]
fn a_kick_that_folded_the_shortest_bond_reaches_the_gentle_minimum() {
    let net = network(
        "fold-net",
        &["--kind", "random", "--eta", "47", "--seed", "1"],
    );
    let relax = |eps: &str| {
        let out = scratch(&format!("fold-{eps}"));
        let o = run(
            &[
                "relax",
                "--network",
                net.to_str().unwrap(),
                "--gamma",
                "0.01",
                "--mode",
                "wrinkled",
                "--perturb",
                &format!("random:{eps}"),
                "--lb",
                "2.5e-3",
                "--out",
                out.to_str().unwrap(),
            ],
            None,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let summary = json(&out.join("summary.json"));
        std::fs::remove_dir_all(&out).unwrap();
        assert_eq!(summary["converged"], true, "{summary}");
        summary["energy"]["total"].as_f64().unwrap()
    };
    let (folded, gentle) = (relax("1e-7"), relax("1e-10"));
    assert!(
        (folded - gentle).abs() <= 1e-9 * gentle,
        "kick 1e-7: E = {folded:e}, kick 1e-10: E = {gentle:e}"
    );
    std::fs::remove_dir_all(&net).unwrap();
}

/// A sweep's `FROM:TO:STEP` records the strains a figure configuration's range of the same
/// numbers gives, to the bit (`0.01 + 5 x 0.01` is 0.06 in both), up or down.
#[test]
fn a_cli_range_records_the_strains_of_a_configurations_range() {
    use wrinkling::io::parquet;
    use wrinkling::scene::config::Range;
    let net = lattice("range-net");
    let want: Vec<u64> = Range {
        from: 0.01,
        to: 0.07,
        step: 0.01,
    }
    .values()
    .unwrap()
    .iter()
    .map(|v| v.to_bits())
    .collect();
    for down in [false, true] {
        let out = scratch(&format!("range-sweep-{down}"));
        let mut args = vec![
            "--lb",
            "2e-3",
            "--mode",
            "planar",
            "--gammas",
            "0.01:0.07:0.01",
        ];
        if down {
            args.push("--down");
        }
        sweep(&net, &args, &out, None);
        let t = parquet::read(&out.join("rows.parquet")).unwrap();
        let mut got: Vec<u64> = f64_column(&t, "gamma")
            .iter()
            .map(|v| v.to_bits())
            .collect();
        if down {
            got.reverse();
        }
        assert_eq!(got, want, "down {down}");
        std::fs::remove_dir_all(&out).unwrap();
    }
    std::fs::remove_dir_all(&net).unwrap();
}

/// A `--from` state is checked like every other input: a coordinate of 1e308 (finite, but no
/// state of the cell) or a wrong length is one line naming the node and the value, exit code 2,
/// nothing written.
#[test]
fn a_bad_from_state_names_its_node_and_value() {
    let net = lattice("from-net");
    let up = scratch("from-up");
    let args = ["--lb", "2e-3", "--mode", "wrinkled", "--gammas", "0.002"];
    sweep(&net, &args, &up, None);
    let mut state = json(&up.join("state.json"));
    let bad = scratch("from-bad");
    std::fs::create_dir_all(&bad).unwrap();
    state["x"][7] = serde_json::json!(1e308);
    std::fs::write(bad.join("state.json"), state.to_string()).unwrap();
    let out = scratch("from-out");
    let template = "sweep --network {net} --lb 2e-3 --mode wrinkled --gammas 0.002,0.001 \
                    --from {state} --out {out}";
    let subst = [
        ("{net}", net.to_str().unwrap()),
        ("{state}", bad.to_str().unwrap()),
        ("{out}", out.to_str().unwrap()),
    ];
    assert_rejected(template, "1e308", &subst);
    assert_rejected(template, "displacement y of node", &subst);
    state["x"].as_array_mut().unwrap().pop();
    std::fs::write(bad.join("state.json"), state.to_string()).unwrap();
    assert_rejected(template, "per free node", &subst);
    assert!(!out.exists(), "nothing written");
    for d in [&net, &up, &bad] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
