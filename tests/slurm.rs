//! `wrinkling slurm` against a fake `sbatch`/`scancel` (shell scripts first on PATH that record
//! their arguments and print job ids, fail on demand, or run the job scripts there and then):
//! the dry run's levels, packing, dependencies and time limits; the submission sequence; the
//! failure paths; and that the jobs' `run-tasks` fill the cache so that the figures equal a
//! local run. `tests/slurm/run.sh` (`just test-slurm`) does the same against a real Slurm.

mod common;

use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const WRINKLING: &str = env!("CARGO_BIN_EXE_wrinkling");
const FIG2A: &str = env!("CARGO_BIN_EXE_fig2a_critical_shear");
const TINY: &str = "tests/fixtures/fig2a_tiny.toml";
const NAME: &str = "fig2a_critical_shear";

fn tmp(name: &str) -> PathBuf {
    common::scratch("slurm", name)
}

/// sbatch: appends its arguments to `$FAKE_SLURM/sbatch.log`, prints `<1000 + call>;fake`.
/// `FAKE_SBATCH_FAIL_ON=N` fails the Nth call; a `--partition` other than `debug` fails as
/// Slurm's does; `FAKE_SBATCH_RUN=1` runs every array element of the script (or the script)
/// before returning, as `afterok` would order them.
const SBATCH: &str = r#"#!/bin/bash
set -u
n=$(( $(cat "$FAKE_SLURM/count" 2>/dev/null || echo 0) + 1 ))
echo "$n" > "$FAKE_SLURM/count"
echo "$*" >> "$FAKE_SLURM/sbatch.log"
script="${@: -1}"
if [ "${FAKE_SBATCH_FAIL_ON:-0}" = "$n" ]; then
    echo "sbatch: error: Batch job submission failed: Socket timed out on send/recv operation" >&2
    exit 1
fi
part=$(sed -n 's/^#SBATCH --partition=//p' "$script")
if [ -n "$part" ] && [ "$part" != debug ]; then
    echo "sbatch: error: invalid partition specified: $part" >&2
    echo "sbatch: error: Batch job submission failed: Invalid partition name specified" >&2
    exit 1
fi
if [ -n "${FAKE_SBATCH_RUN:-}" ]; then
    range=$(sed -n 's/^#SBATCH --array=//p' "$script")
    if [ -n "$range" ]; then
        for i in $(seq "${range%-*}" "${range#*-}"); do
            SLURM_ARRAY_TASK_ID=$i SLURM_CPUS_PER_TASK=1 bash "$script" >> "$FAKE_SLURM/run.log" 2>&1 || exit 3
        done
    else
        bash "$script" >> "$FAKE_SLURM/run.log" 2>&1 || exit 3
    fi
fi
echo "$((1000 + n));fake"
"#;

const SCANCEL: &str = "#!/bin/bash\necho \"$*\" >> \"$FAKE_SLURM/scancel.log\"\n";

/// A directory holding the fake sbatch and scancel, and their logs.
struct Fake {
    dir: PathBuf,
}

impl Fake {
    fn new(name: &str) -> Fake {
        use std::os::unix::fs::PermissionsExt;
        let dir = tmp(name);
        std::fs::create_dir_all(&dir).unwrap();
        for (f, body) in [("sbatch", SBATCH), ("scancel", SCANCEL)] {
            let p = dir.join(f);
            std::fs::write(&p, body).unwrap();
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        Fake { dir }
    }

    /// `wrinkling ARGS` with the fake first on PATH.
    fn wrinkling(&self, args: &[&str], env: &[(&str, &str)]) -> Output {
        let path = format!(
            "{}:{}",
            self.dir.display(),
            std::env::var("PATH").unwrap_or_default()
        );
        let mut c = Command::new(WRINKLING);
        c.args(args).env("PATH", path).env("FAKE_SLURM", &self.dir);
        for (k, v) in env {
            c.env(k, v);
        }
        c.output().unwrap()
    }

    fn log(&self, name: &str) -> Vec<String> {
        std::fs::read_to_string(self.dir.join(name))
            .map(|s| s.lines().map(String::from).collect())
            .unwrap_or_default()
    }
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// One line on stderr, exit code 2; the line.
fn fails(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    err.trim_end().to_string()
}

/// A configurations directory holding only the tiny fig2a configuration.
fn tiny_configs(name: &str) -> PathBuf {
    let d = tmp(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(TINY, d.join(format!("{NAME}.toml"))).unwrap();
    d
}

fn tiny_keys() -> Vec<(String, String)> {
    let o = Command::new(FIG2A)
        .args(["--config", TINY, "--preset", "tiny", "--list-tasks"])
        .output()
        .unwrap();
    ok(&o)
        .lines()
        .map(|l| {
            let (k, label) = l.split_once(' ').unwrap();
            (k.to_string(), label.to_string())
        })
        .collect()
}

/// `--preset tiny --only fig2a --configs DIR --data DATA` and `extra`.
fn tiny_args<'a>(configs: &'a Path, data: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "slurm",
        "--preset",
        "tiny",
        "--only",
        NAME,
        "--configs",
        configs.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    a
}

/// The files of a dry run's output: `# ==> PATH <==` headers, each followed by its contents.
fn dry_files(stdout: &str) -> (HashMap<String, String>, Vec<String>) {
    let mut files: HashMap<String, String> = HashMap::new();
    let mut current: Option<String> = None;
    let mut commands = Vec::new();
    for line in stdout.lines() {
        if let Some(p) = line
            .strip_prefix("# ==> ")
            .and_then(|r| r.strip_suffix(" <=="))
        {
            let name = Path::new(p).file_name().unwrap().to_string_lossy().into();
            files.insert(name, String::new());
            current = Some(Path::new(p).file_name().unwrap().to_string_lossy().into());
        } else if line.starts_with("JOB") {
            commands.push(line.to_string());
        } else if let Some(c) = &current {
            let f = files.get_mut(c).unwrap();
            f.push_str(line);
            f.push('\n');
        }
    }
    (files, commands)
}

fn key_lines(keys: &str) -> Vec<Vec<String>> {
    keys.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(' ').map(String::from).collect())
        .collect()
}

#[test]
fn dry_run_packs_by_recorded_cost_and_asks_for_margin_times_the_longest_element() {
    let (configs, data, fake) = (tiny_configs("dry-c"), tmp("dry-d"), Fake::new("dry-f"));
    let keys = tiny_keys();
    assert_eq!(keys.len(), 12);
    // Every task recorded at 100 s but two, which are expected at the median (100 s too).
    let table = tmp("dry-costs.json");
    let tasks: Vec<Value> = keys[2..]
        .iter()
        .map(|(k, l)| serde_json::json!({"key": k, "label": l, "seconds": 100.0, "factorizations": 1}))
        .collect();
    let t = serde_json::json!({"preset": "tiny", "model_version": "any", "tasks": tasks});
    std::fs::write(&table, t.to_string()).unwrap();
    let costs = table.to_str().unwrap();

    let o = fake.wrinkling(
        &tiny_args(
            &configs,
            &data,
            &["--costs", costs, "--pack-seconds", "250", "--dry-run"],
        ),
        &[],
    );
    let out = ok(&o);
    let (files, commands) = dry_files(&out);
    let mut names: Vec<&String> = files.keys().collect();
    names.sort();
    assert_eq!(names, ["figures.sh", "level-0.keys", "level-0.sh"], "{out}");
    // 12 tasks of 100 s, packed up to 250 s: 6 elements of two; 200 s x 3 = 10 minutes.
    let lines = key_lines(&files["level-0.keys"]);
    assert_eq!(lines.len(), 6, "{out}");
    assert!(lines.iter().all(|l| l.len() == 2), "{out}");
    let listed: HashSet<&String> = lines.iter().flatten().collect();
    let all: HashSet<&String> = keys.iter().map(|(k, _)| k).collect();
    assert_eq!(listed, all);
    let level0 = &files["level-0.sh"];
    for want in [
        "#SBATCH --array=0-5",
        "#SBATCH --time=00:10:00",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --mem=2G",
        "run-tasks --preset tiny",
        "--element \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(level0.contains(want), "{want}: {level0}");
    }
    let figures = &files["figures.sh"];
    assert!(figures.contains(" figures --preset tiny"), "{figures}");
    assert_eq!(commands.len(), 2, "{out}");
    assert!(!commands[0].contains("--dependency"), "{out}");
    assert!(
        commands[1].contains("--dependency=afterok:$JOB0 --kill-on-invalid-dep=yes"),
        "{out}"
    );
    assert!(!data.exists(), "a dry run writes nothing");
    assert!(
        fake.log("sbatch.log").is_empty(),
        "a dry run submits nothing"
    );

    // A margin of 1 asks for 200 s, below the floor of 5 minutes; without --pack-seconds an
    // element holds no more than the longest task (one each).
    let o = fake.wrinkling(
        &tiny_args(
            &configs,
            &data,
            &["--costs", costs, "--margin", "1", "--dry-run"],
        ),
        &[],
    );
    let (files, _) = dry_files(&ok(&o));
    assert!(files["level-0.sh"].contains("#SBATCH --time=00:05:00"));
    assert!(files["level-0.sh"].contains("#SBATCH --array=0-11"));
    assert_eq!(key_lines(&files["level-0.keys"]).len(), 12);

    // Bad values: one line, exit 2.
    for (flag, value) in [
        ("--margin", "0.5"),
        ("--pack-seconds", "0"),
        ("--mem", "2GB"),
        ("--partition", "a b"),
    ] {
        let o = fake.wrinkling(
            &tiny_args(&configs, &data, &[flag, value, "--dry-run"]),
            &[],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(flag), "{err}");
    }
    for d in [configs, data, fake.dir, table] {
        let _ = std::fs::remove_dir_all(&d);
        let _ = std::fs::remove_file(&d);
    }
}

/// The quick preset's graph: the keys of every task and of its parent.
fn quick_graph() -> HashMap<String, Option<String>> {
    let mut lists = Vec::new();
    for e in wrinkling::figures::ALL {
        let config = PathBuf::from(format!("figures/{}.toml", e.name));
        lists.push((e.tasks)(&config, "quick").unwrap());
    }
    let g = wrinkling::scene::graph::Graph::of(lists.iter().map(Vec::as_slice)).unwrap();
    g.nodes
        .iter()
        .map(|n| (n.key.hex(), n.parent.map(|p| g.nodes[p].key.hex())))
        .collect()
}

#[test]
fn levels_follow_the_graph_and_each_waits_for_the_one_before() {
    let (data, fake) = (tmp("levels-d"), Fake::new("levels-f"));
    let graph = quick_graph();
    let d = data.to_str().unwrap();
    let o = fake.wrinkling(
        &["slurm", "--preset", "quick", "--data", d, "--dry-run"],
        &[],
    );
    let out = ok(&o);
    let (files, commands) = dry_files(&out);
    let level = |l: usize| -> Vec<String> {
        key_lines(&files[&format!("level-{l}.keys")])
            .into_iter()
            .flatten()
            .collect()
    };
    let (l0, l1) = (level(0), level(1));
    assert!(!files.contains_key("level-2.keys"), "two levels: {out}");
    // Every task once; level 0 has no parent to wait for, level 1's parents are on level 0.
    assert_eq!(l0.len() + l1.len(), graph.len());
    assert!(l0.iter().all(|k| graph[k].is_none()));
    assert!(l1
        .iter()
        .all(|k| graph[k].as_ref().is_some_and(|p| l0.contains(p))));
    // No recorded costs for quick: every task alone, expected at 600 s, 30 minutes each.
    assert!(files["level-0.sh"].contains("#SBATCH --time=00:30:00"));
    assert_eq!(commands.len(), 3, "{out}");
    assert!(commands[1].contains("afterok:$JOB0") && commands[1].contains("level-1.sh"));
    assert!(commands[2].contains("afterok:$JOB1") && commands[2].contains("figures.sh"));

    // Submitted: the same order, each dependency the id the previous sbatch printed.
    let jobs = tmp("levels-jobs");
    let o = fake.wrinkling(
        &[
            "slurm",
            "--preset",
            "quick",
            "--data",
            d,
            "--job-dir",
            jobs.to_str().unwrap(),
        ],
        &[],
    );
    let out = ok(&o);
    let log = fake.log("sbatch.log");
    assert_eq!(log.len(), 3, "{log:?}");
    let script = |s: &str| jobs.join(s).display().to_string();
    assert_eq!(log[0], format!("--parsable {}", script("level-0.sh")));
    assert_eq!(
        log[1],
        format!(
            "--parsable --dependency=afterok:1001 --kill-on-invalid-dep=yes {}",
            script("level-1.sh")
        )
    );
    assert_eq!(
        log[2],
        format!(
            "--parsable --dependency=afterok:1002 --kill-on-invalid-dep=yes {}",
            script("figures.sh")
        )
    );
    assert!(out.contains("figures.sh: job 1003"), "{out}");
    let state: Value =
        serde_json::from_str(&std::fs::read_to_string(jobs.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["status"], "submitted");
    assert_eq!(
        state["jobs"],
        serde_json::json!([
            ["level-0.sh", "1001"],
            ["level-1.sh", "1002"],
            ["figures.sh", "1003"]
        ])
    );
    assert!(
        jobs.join("logs").is_dir(),
        "Slurm does not create the log directory"
    );
    assert!(fake.log("scancel.log").is_empty());
    for d in [data, fake.dir, jobs] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn a_failed_submission_cancels_what_it_submitted_and_says_so_in_one_line() {
    let data = tmp("fail-d");
    let d = data.to_str().unwrap();
    let quick = ["slurm", "--preset", "quick", "--data", d];

    // No sbatch at all: nothing written.
    let empty = tmp("fail-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = Command::new(WRINKLING)
        .args(quick)
        .env("PATH", &empty)
        .output()
        .unwrap();
    let err = fails(&o);
    assert!(err.contains("no `sbatch` on PATH"), "{err}");
    assert!(!data.exists(), "nothing written");

    // sbatch fails on the second level: the first level's job is cancelled.
    let fake = Fake::new("fail-f2");
    let o = fake.wrinkling(&quick, &[("FAKE_SBATCH_FAIL_ON", "2")]);
    let err = fails(&o);
    assert!(
        err.contains("sbatch failed on level-1.sh (exit 1: sbatch: error: Batch job submission failed: Socket timed out"),
        "{err}"
    );
    assert!(
        err.contains("cancelled the jobs submitted before it (1001) with scancel"),
        "{err}"
    );
    assert_eq!(fake.log("scancel.log"), ["1001"]);
    assert_eq!(
        fake.log("sbatch.log").len(),
        2,
        "nothing submitted after the failure"
    );
    let state_path = err.rsplit("; ").next().unwrap();
    let state: Value = serde_json::from_str(&std::fs::read_to_string(state_path).unwrap()).unwrap();
    assert_eq!(state["status"], "cancelled");
    assert_eq!(state["jobs"], serde_json::json!([["level-0.sh", "1001"]]));

    // sbatch fails on the first: nothing to cancel.
    let fake = Fake::new("fail-f1");
    let err = fails(&fake.wrinkling(&quick, &[("FAKE_SBATCH_FAIL_ON", "1")]));
    assert!(err.contains("nothing was submitted"), "{err}");
    assert!(fake.log("scancel.log").is_empty());

    // An unknown partition: sbatch's own words.
    let fake = Fake::new("fail-part");
    let mut args = quick.to_vec();
    args.extend(["--partition", "nope"]);
    let err = fails(&fake.wrinkling(&args, &[]));
    assert!(err.contains("invalid partition specified: nope"), "{err}");
    assert!(err.contains("nothing was submitted"), "{err}");
    for d in [data, empty, fake.dir] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Asserts that `a` and `b` hold the same figure: every image byte for byte, the JSON equal but
/// for its cost.
fn same_figure(a: &Path, b: &Path, name: &str) {
    for ext in ["svg", "png"] {
        let f = format!("{name}.{ext}");
        assert!(
            std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
            "{f} differs"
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
        v
    };
    assert_eq!(json(a), json(b), "{name}.json beyond its cost");
}

fn entries(data: &Path) -> HashSet<String> {
    std::fs::read_dir(data)
        .unwrap()
        .flatten()
        .filter(|e| e.path().join("MANIFEST.json").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect()
}

/// The jobs run (by the fake sbatch, in submission order): the cache they fill draws the
/// figure a local run draws; a resubmission leaves out what is cached.
#[test]
fn the_jobs_fill_the_cache_to_the_figures_of_a_local_run_and_resume() {
    let (configs, data, out, fake) = (
        tiny_configs("run-c"),
        tmp("run-d"),
        tmp("run-o"),
        Fake::new("run-f"),
    );
    let (ref_data, ref_out) = (tmp("run-ref-d"), tmp("run-ref-o"));
    let o = Command::new(FIG2A)
        .args(["--config", TINY, "--preset", "tiny", "--quiet", "--data"])
        .arg(&ref_data)
        .arg("--out")
        .arg(&ref_out)
        .output()
        .unwrap();
    ok(&o);
    let keys = tiny_keys();

    // Two tasks cached already: left out of the submission.
    for (k, _) in &keys[..2] {
        let o = Command::new(FIG2A)
            .args([
                "--config",
                TINY,
                "--preset",
                "tiny",
                "--quiet",
                "--task",
                k.as_str(),
            ])
            .arg("--data")
            .arg(&data)
            .output()
            .unwrap();
        ok(&o);
    }
    let jobs = data.join("jobs");
    let o = fake.wrinkling(
        &tiny_args(
            &configs,
            &data,
            &[
                "--out",
                out.to_str().unwrap(),
                "--pack-seconds",
                "1000",
                "--job-dir",
                jobs.to_str().unwrap(),
            ],
        ),
        &[("FAKE_SBATCH_RUN", "1")],
    );
    let stdout = ok(&o);
    assert!(stdout.contains("10 of 12 tasks missing"), "{stdout}");
    let submitted: Vec<String> =
        key_lines(&std::fs::read_to_string(jobs.join("level-0.keys")).unwrap())
            .into_iter()
            .flatten()
            .collect();
    assert_eq!(submitted.len(), 10, "{stdout}");
    assert!(keys[..2].iter().all(|(k, _)| !submitted.contains(k)));
    let run_log = fake.log("run.log").join("\n");
    assert!(run_log.contains("computed"), "{run_log}");
    same_figure(&ref_out, &out, NAME);
    assert_eq!(entries(&data), entries(&ref_data));

    // A task lost from the cache: the resubmission runs only it, then the figures again.
    let lost = &submitted[3];
    std::fs::remove_dir_all(data.join(lost)).unwrap();
    let jobs2 = data.join("jobs2");
    let o = fake.wrinkling(
        &tiny_args(
            &configs,
            &data,
            &[
                "--out",
                out.to_str().unwrap(),
                "--job-dir",
                jobs2.to_str().unwrap(),
            ],
        ),
        &[("FAKE_SBATCH_RUN", "1")],
    );
    ok(&o);
    assert_eq!(
        std::fs::read_to_string(jobs2.join("level-0.keys")).unwrap(),
        format!("{lost}\n")
    );
    same_figure(&ref_out, &out, NAME);
    assert_eq!(entries(&data), entries(&ref_data));
    // Everything cached: the figures job alone, waiting for nothing.
    let before = fake.log("sbatch.log").len();
    let o = fake.wrinkling(
        &tiny_args(&configs, &data, &["--out", out.to_str().unwrap()]),
        &[],
    );
    ok(&o);
    let log = fake.log("sbatch.log");
    assert_eq!(log.len(), before + 1);
    assert!(log[before].ends_with("figures.sh") && !log[before].contains("--dependency"));

    // run-tasks on its own: an element past the list or a foreign key is bad input.
    let keys_file = jobs2.join("level-0.keys");
    let run = |element: &str, file: &Path| {
        Command::new(WRINKLING)
            .args(["run-tasks", "--preset", "tiny", "--only", NAME, "--configs"])
            .arg(&configs)
            .arg("--data")
            .arg(&data)
            .arg("--keys-file")
            .arg(file)
            .args(["--element", element])
            .output()
            .unwrap()
    };
    assert!(ok(&run("0", &keys_file)).contains(": cached"));
    let o = run("1", &keys_file);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--element"));
    let foreign = data.join("foreign.keys");
    std::fs::write(&foreign, format!("{}\n", "ab".repeat(32))).unwrap();
    let o = run("0", &foreign);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is no task of the tiny preset"));
    for d in [configs, data, out, fake.dir, ref_data, ref_out] {
        let _ = std::fs::remove_dir_all(d);
    }
}
