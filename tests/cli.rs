//! The `wrinkling` command line: outputs, bad input (one line, exit code 2, nothing written),
//! and bit-identical results with one and two threads.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_wrinkling"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wrinkling-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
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
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "network", "--kind", "random", "--eta", "-3", "--out", &o_str,
            ],
            "--eta",
        ),
        (
            vec![
                "network", "--kind", "random", "--eta", "nan", "--out", &o_str,
            ],
            "--eta",
        ),
        (
            vec!["network", "--kind", "random", "--eta", "3", "--out", &o_str],
            "eta",
        ),
        (
            vec![
                "network",
                "--kind",
                "hexagonal",
                "--eta",
                "30",
                "--out",
                &o_str,
            ],
            "--kind",
        ),
        (
            vec![
                "network", "--kind", "random", "--eta", "30", "--lx", "0", "--out", &o_str,
            ],
            "--lx",
        ),
        (
            vec![
                "network",
                "--kind",
                "triangular",
                "--eta",
                "2",
                "--out",
                &o_str,
            ],
            "eta",
        ),
        (
            vec![
                "network",
                "--kind",
                "triangular",
                "--eta",
                "20.5",
                "--out",
                &o_str,
            ],
            "eta",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--lb",
                "0",
                "--out",
                &o_str,
            ],
            "--lb",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--lb",
                "-1e-3",
                "--out",
                &o_str,
            ],
            "--lb",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "inf",
                "--mode",
                "planar",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "--gamma",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "curly",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "--mode",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "wrinkled",
                "--perturb",
                "gauss:1",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "perturb",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--perturb",
                "sine:1e-3",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "perturb",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--solver",
                "magic",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "solver",
        ),
        (
            vec![
                "relax",
                "--network",
                &n_str,
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--ftol",
                "0",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "--ftol",
        ),
        (
            vec![
                "relax",
                "--network",
                "/nonexistent/net",
                "--gamma",
                "0.01",
                "--mode",
                "planar",
                "--lb",
                "1e-3",
                "--out",
                &o_str,
            ],
            "network.json",
        ),
    ];
    for (args, names) in cases {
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
        assert!(!out.exists(), "{args:?} wrote {out:?}");
    }
    // A corrupt network file: an error naming it, nothing written.
    std::fs::write(
        net.join("network.json"),
        "{\"kind\": \"random\", \"lx\": 1.5",
    )
    .unwrap();
    let o = run(
        &[
            "relax",
            "--network",
            &n_str,
            "--gamma",
            "0.01",
            "--mode",
            "planar",
            "--lb",
            "1e-3",
            "--out",
            &o_str,
        ],
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("network.json"), "{err}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&net).unwrap();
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
