//! `wrinkling slurm`: every figure of a preset as Slurm jobs.
//!
//! The tasks missing from the cache are grouped by level of the task graph (a task whose
//! parent is cached or absent is on level 0, any other one level below its parent). Each level
//! is one job array; its elements each run a packed list of tasks (`wrinkling run-tasks`),
//! filled up to `--pack-seconds` of recorded cost, longest first. Level `l + 1` waits for the
//! whole array of level `l` (`afterok`), a final job for the last level and then draws the
//! figures and writes the report (`wrinkling figures`, which finds every task in the cache).
//! Scripts, key lists and the state of the submission go into a job directory.

use super::schedule::{table, Selection};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use wrinkling::io::cache::{Cache, Lookup};
use wrinkling::scene::graph::Graph;
use wrinkling::Error;

/// Expected seconds of a task when no task of the graph has a recorded cost.
pub const UNRECORDED_SECONDS: f64 = 600.0;
/// The shortest time limit requested, in minutes (startup, reading the cache, a slow node).
pub const MIN_MINUTES: u64 = 5;
/// Time limit of the final job, which draws the figures from a full cache.
pub const FIGURES_MINUTES: u64 = 60;

#[derive(clap::Args)]
pub struct SlurmArgs {
    #[command(flatten)]
    pub select: Selection,
    /// Task cache directory, on a file system every node sees.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Output directory of the figures (default: figures/<preset>, as `wrinkling figures`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Table of recorded task costs (default: paper/task_costs/<preset>.json where it exists).
    #[arg(long)]
    pub costs: Option<PathBuf>,
    /// Slurm partition of every job.
    #[arg(long, value_parser = slurm_name)]
    pub partition: Option<String>,
    /// Slurm account of every job.
    #[arg(long, value_parser = slurm_name)]
    pub account: Option<String>,
    /// Pack tasks into one array element up to this many recorded seconds (a longer task
    /// gets an element of its own; default: the level's longest task, so that packing does not
    /// lengthen a level that has a node for every element).
    #[arg(long, value_parser = super::args::positive)]
    pub pack_seconds: Option<f64>,
    /// Time limit of an element = its recorded seconds x this (at least 5 minutes).
    #[arg(long, default_value_t = 3.0, value_parser = margin)]
    pub margin: f64,
    /// Memory of every job (sbatch --mem: a number with an optional K, M, G or T).
    #[arg(long, default_value = "2G", value_parser = memory)]
    pub mem: String,
    /// Job directory for the scripts, key lists, logs and state (default:
    /// <data>/slurm/<preset>-<UTC time>).
    #[arg(long)]
    pub job_dir: Option<PathBuf>,
    /// Print the scripts and the sbatch command lines; write and submit nothing.
    #[arg(long)]
    pub dry_run: bool,
}

fn slurm_name(s: &str) -> Result<String, String> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.,".contains(c))
    {
        Ok(s.into())
    } else {
        Err("must be letters, digits and _ - . , only".into())
    }
}

fn margin(s: &str) -> Result<f64, String> {
    let v = super::args::positive(s)?;
    if v < 1.0 {
        return Err("must be >= 1 (a limit below the recorded cost kills the task)".into());
    }
    Ok(v)
}

fn memory(s: &str) -> Result<String, String> {
    let digits = s.trim_end_matches(['K', 'M', 'G', 'T']);
    if !digits.is_empty()
        && digits.len() + 1 >= s.len()
        && digits.chars().all(|c| c.is_ascii_digit())
        && digits.parse::<u64>().is_ok_and(|v| v > 0)
    {
        Ok(s.into())
    } else {
        Err("must be a positive number with an optional K, M, G or T (as sbatch --mem)".into())
    }
}

/// One array element: graph nodes and their summed expected seconds.
pub struct Element {
    pub nodes: Vec<usize>,
    pub seconds: f64,
}

/// The tasks of one level, packed.
pub struct Level {
    pub elements: Vec<Element>,
    /// The seconds the elements were packed up to.
    pub capacity: f64,
}

impl Level {
    /// Time limit of every element of the array: the longest element's seconds x `margin`,
    /// in whole minutes, at least [`MIN_MINUTES`].
    pub fn minutes(&self, margin: f64) -> u64 {
        ((self.longest() * margin / 60.0).ceil() as u64).max(MIN_MINUTES)
    }

    /// Expected seconds of the longest element.
    pub fn longest(&self) -> f64 {
        self.elements.iter().map(|e| e.seconds).fold(0.0, f64::max)
    }

    pub fn tasks(&self) -> usize {
        self.elements.iter().map(|e| e.nodes.len()).sum()
    }
}

/// Packs `nodes` (with their expected `seconds`) into elements of at most `capacity` seconds:
/// first fit, longest first (ties in graph order), a task longer than `capacity` alone.
/// Elements are ordered longest first, tasks within one longest first.
pub fn pack(nodes: &[usize], seconds: &[f64], capacity: f64) -> Vec<Element> {
    let mut order = nodes.to_vec();
    order.sort_by(|&a, &b| seconds[b].total_cmp(&seconds[a]).then(a.cmp(&b)));
    let mut elements: Vec<Element> = Vec::new();
    for i in order {
        let s = seconds[i];
        match elements
            .iter_mut()
            .find(|e| !e.nodes.is_empty() && e.seconds + s <= capacity)
        {
            Some(e) => {
                e.nodes.push(i);
                e.seconds += s;
            }
            None => elements.push(Element {
                nodes: vec![i],
                seconds: s,
            }),
        }
    }
    elements.sort_by(|a, b| b.seconds.total_cmp(&a.seconds));
    elements
}

/// What a submission holds: the levels of the missing tasks, and the counts behind them.
pub struct Plan {
    pub graph: Graph,
    pub expected: Vec<f64>,
    pub levels: Vec<Level>,
    pub missing: usize,
    /// Tasks of the graph with a recorded cost.
    pub recorded: usize,
    pub costs: Option<PathBuf>,
}

/// The graph of the selection, which of its tasks the cache lacks (a damaged entry counts as
/// missing: the job recomputes it), their levels and packing.
pub fn plan(args: &SlurmArgs) -> Result<Plan, Error> {
    let (_, graph) = args.select.graph()?;
    let table = table(&args.costs, &args.select.preset)?;
    let (mut expected, recorded) = graph.expected(table.as_ref().map(|t| &t.0));
    if recorded == 0 {
        expected.iter_mut().for_each(|s| *s = UNRECORDED_SECONDS);
    }
    let missing: Vec<bool> = if args.data.is_dir() {
        let cache = Cache::open(&args.data)?;
        graph
            .nodes
            .iter()
            .map(|n| Ok(!matches!(cache.get(&n.key)?, Lookup::Hit(_))))
            .collect::<Result<_, Error>>()?
    } else {
        vec![true; graph.nodes.len()]
    };
    let level = graph.levels(&missing);
    let depth = level.iter().flatten().max().map_or(0, |d| d + 1);
    let levels = (0..depth)
        .map(|l| {
            let nodes: Vec<usize> = (0..graph.nodes.len())
                .filter(|&i| level[i] == Some(l))
                .collect();
            let longest = nodes.iter().map(|&i| expected[i]).fold(0.0, f64::max);
            let capacity = args.pack_seconds.unwrap_or(longest);
            Level {
                elements: pack(&nodes, &expected, capacity),
                capacity,
            }
        })
        .collect();
    Ok(Plan {
        missing: missing.iter().filter(|&&m| m).count(),
        graph,
        expected,
        levels,
        recorded,
        costs: table.map(|t| t.1),
    })
}

/// `D-HH:MM:SS` (or `HH:MM:SS` below a day), as sbatch --time takes it.
pub fn slurm_time(minutes: u64) -> String {
    let (d, h, m) = (minutes / 1440, minutes / 60 % 24, minutes % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:00")
    } else {
        format!("{h:02}:{m:02}:00")
    }
}

/// `s` in single quotes for a POSIX shell.
pub fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-,:=+@%".contains(c))
    {
        return s.into();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn text(p: &Path) -> Result<&str, Error> {
    p.to_str()
        .ok_or_else(|| Error::invalid("path", p.display(), "must be valid UTF-8 for a job script"))
}

/// `p` made absolute against `cwd`.
fn absolute(cwd: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        cwd.join(p)
    }
}

/// One script to submit: its file name in the job directory, contents, and (for an array) the
/// key list it reads.
pub struct Script {
    pub name: String,
    pub body: String,
    pub keys: Option<(String, String)>,
}

/// The paths and settings every script shares.
struct Context {
    exe: String,
    cwd: String,
    data: String,
    configs: String,
    job_dir: PathBuf,
    preset: String,
    only: Option<String>,
}

impl Context {
    /// The `--preset --configs [--only] --data` arguments of the commands the jobs run.
    fn selection(&self) -> String {
        let mut s = format!(
            "--preset {} --configs {}",
            quote(&self.preset),
            quote(&self.configs)
        );
        if let Some(only) = &self.only {
            s += &format!(" --only {}", quote(only));
        }
        s + &format!(" --data {}", quote(&self.data))
    }
}

fn header(
    args: &SlurmArgs,
    ctx: &Context,
    name: &str,
    minutes: u64,
    log: &str,
) -> Result<String, Error> {
    let mut s = String::from("#!/bin/bash\n");
    let mut opt = |o: String| writeln!(s, "#SBATCH {o}").expect("string");
    opt(format!("--job-name={name}"));
    opt(format!("--time={}", slurm_time(minutes)));
    opt("--cpus-per-task=1".into());
    opt(format!("--mem={}", args.mem));
    opt(format!("--chdir={}", ctx.cwd));
    opt(format!(
        "--output={}",
        text(&ctx.job_dir.join("logs").join(log))?
    ));
    if let Some(p) = &args.partition {
        opt(format!("--partition={p}"));
    }
    if let Some(a) = &args.account {
        opt(format!("--account={a}"));
    }
    Ok(s)
}

/// The scripts of `plan`: one per level, then the figures job.
fn scripts(args: &SlurmArgs, plan: &Plan, ctx: &Context) -> Result<Vec<Script>, Error> {
    let mut out = Vec::new();
    let preset = &ctx.preset;
    for (l, level) in plan.levels.iter().enumerate() {
        let minutes = level.minutes(args.margin);
        let keys_name = format!("level-{l}.keys");
        let keys_path = ctx.job_dir.join(&keys_name);
        let mut body = header(
            args,
            ctx,
            &format!("wrinkling-{preset}-L{l}"),
            minutes,
            &format!("level-{l}-%a.out"),
        )?;
        let n = level.elements.len();
        writeln!(body, "#SBATCH --array=0-{}", n - 1).expect("string");
        let longest = level.longest();
        writeln!(
            body,
            "# Level {l} of the {preset} preset's missing tasks: {} tasks in {n} elements of up \
             to {:.0} recorded seconds (longest {longest:.0} s; limit {longest:.0} s x {} = {} \
             min, at least {MIN_MINUTES}).\n# Element N runs the tasks on line N + 1 of {keys_name}.",
            level.tasks(),
            level.capacity,
            args.margin,
            minutes
        )
        .expect("string");
        body += "set -euo pipefail\nexport RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n";
        writeln!(
            body,
            "exec {} run-tasks {} --keys-file {} --element \"$SLURM_ARRAY_TASK_ID\"",
            quote(&ctx.exe),
            ctx.selection(),
            quote(text(&keys_path)?)
        )
        .expect("string");
        let mut keys = String::new();
        for e in &level.elements {
            let line: Vec<String> = e
                .nodes
                .iter()
                .map(|&i| plan.graph.nodes[i].key.hex())
                .collect();
            keys += &line.join(" ");
            keys.push('\n');
        }
        out.push(Script {
            name: format!("level-{l}.sh"),
            body,
            keys: Some((keys_name, keys)),
        });
    }
    let mut body = header(
        args,
        ctx,
        &format!("wrinkling-{preset}-figures"),
        FIGURES_MINUTES,
        "figures.out",
    )?;
    body += "# Every figure and the report from the cache the levels filled.\nset -euo pipefail\n";
    write!(
        body,
        "exec {} figures {} --quiet",
        quote(&ctx.exe),
        ctx.selection()
    )
    .expect("string");
    if let Some(o) = &args.out {
        write!(
            body,
            " --out {}",
            quote(text(&absolute(Path::new(&ctx.cwd), o))?)
        )
        .expect("string");
    }
    body.push('\n');
    out.push(Script {
        name: "figures.sh".into(),
        body,
        keys: None,
    });
    Ok(out)
}

/// The sbatch arguments of script `i` (the first without a dependency), `dep` standing for
/// the previous job's id.
fn sbatch_args(script: &Path, dep: Option<&str>) -> Vec<String> {
    let mut a = vec!["--parsable".to_string()];
    if let Some(d) = dep {
        a.push(format!("--dependency=afterok:{d}"));
        a.push("--kill-on-invalid-dep=yes".into());
    }
    a.push(script.display().to_string());
    a
}

/// The first executable file `name` on PATH.
fn on_path(name: &str) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|d| d.join(name))
        .find(|p| {
            std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
}

/// Now as `YYYYmmdd-HHMMSS` (UTC).
fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

/// The record of a submission, `<job dir>/state.json`, rewritten after every sbatch.
#[derive(Serialize)]
struct State {
    preset: String,
    data: String,
    /// submitting | submitted | failed | cancelled | cancel failed
    status: String,
    /// Every job submitted, in order: (script, job id).
    jobs: Vec<(String, String)>,
    error: Option<String>,
}

impl State {
    fn write(&self, dir: &Path) -> Result<(), Error> {
        wrinkling::io::write_json_atomic(&dir.join("state.json"), self)
    }
}

/// Runs `exe args`, returns its stdout or one line saying how it failed.
fn call(exe: &Path, args: &[String]) -> Result<String, String> {
    let o = Command::new(exe)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    let stderr: Vec<String> = String::from_utf8_lossy(&o.stderr)
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(String::from)
        .collect();
    if !o.status.success() {
        let code = o
            .status
            .code()
            .map_or("killed by a signal".into(), |c| format!("exit {c}"));
        return Err(if stderr.is_empty() {
            code
        } else {
            format!("{code}: {}", stderr.join("; "))
        });
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The job id of `sbatch --parsable` output (`id` or `id;cluster`).
fn job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.chars().all(|c| c.is_ascii_digit())).then(|| id.to_string())
}

/// Plans, writes the job directory and submits (or, with `--dry-run`, prints it all).
pub fn submit(args: &SlurmArgs) -> Result<(), Error> {
    let sbatch = if args.dry_run {
        None
    } else {
        Some(on_path("sbatch").ok_or_else(|| {
            Error::Scheduler(
                "no `sbatch` on PATH: submit from a Slurm login node (--dry-run prints the jobs)"
                    .into(),
            )
        })?)
    };
    let plan = plan(args)?;
    let cwd =
        std::env::current_dir().map_err(|e| Error::Other(format!("current directory: {e}")))?;
    let exe =
        std::env::current_exe().map_err(|e| Error::Other(format!("path of this program: {e}")))?;
    let data = absolute(&cwd, &args.data);
    let job_dir = match &args.job_dir {
        Some(d) => absolute(&cwd, d),
        None => {
            let base = data
                .join("slurm")
                .join(format!("{}-{}", args.select.preset, utc_stamp()));
            let mut d = base.clone();
            let mut n = 2;
            while d.exists() {
                d = PathBuf::from(format!("{}-{n}", base.display()));
                n += 1;
            }
            d
        }
    };
    let ctx = Context {
        exe: text(&exe)?.into(),
        cwd: text(&cwd)?.into(),
        data: text(&data)?.into(),
        configs: text(&absolute(&cwd, &args.select.configs))?.into(),
        job_dir: job_dir.clone(),
        preset: args.select.preset.clone(),
        only: args.select.only.as_ref().map(|o| o.join(",")),
    };
    let scripts = scripts(args, &plan, &ctx)?;
    let elements: usize = plan.levels.iter().map(|l| l.elements.len()).sum();
    let wall = plan.levels.iter().fold(0.0, |w, l| w + l.longest());
    let summary = format!(
        "{} preset: {} of {} tasks missing from {}, {} levels, {elements} array elements \
         ({wall:.0} s with a core for every element, queue waits not counted); {} of the \
         graph's tasks with a recorded cost{}",
        args.select.preset,
        plan.missing,
        plan.graph.nodes.len(),
        data.display(),
        plan.levels.len(),
        plan.recorded,
        match (&plan.costs, plan.recorded) {
            (_, 0) => format!(" (each expected to take {UNRECORDED_SECONDS:.0} s)"),
            (Some(p), _) => format!(" in {} (the others at the median)", p.display()),
            (None, _) => String::new(),
        }
    );
    if args.dry_run {
        let mut out = format!("# {summary}\n");
        for s in &scripts {
            writeln!(out, "# ==> {} <==", job_dir.join(&s.name).display()).expect("string");
            out += &s.body;
            if let Some((name, keys)) = &s.keys {
                writeln!(out, "# ==> {} <==", job_dir.join(name).display()).expect("string");
                out += keys;
            }
            out.push('\n');
        }
        out += "# Submitted in this order, each job's id into the next --dependency:\n";
        for (i, s) in scripts.iter().enumerate() {
            let prev = (i > 0).then(|| format!("$JOB{}", i - 1));
            let a = sbatch_args(&job_dir.join(&s.name), prev.as_deref());
            let (path, opts) = a.split_last().expect("a script");
            writeln!(out, "JOB{i}=$(sbatch {} {})", opts.join(" "), quote(path)).expect("string");
        }
        print!("{out}");
        return Ok(());
    }

    let sbatch = sbatch.expect("found before planning unless this is a dry run");
    std::fs::create_dir_all(job_dir.join("logs")).map_err(|e| Error::write(&job_dir, e))?;
    let mut tsv = String::from("level\telement\tkey\texpected_seconds\tlabel\n");
    for (l, level) in plan.levels.iter().enumerate() {
        for (e, el) in level.elements.iter().enumerate() {
            for &i in &el.nodes {
                let n = &plan.graph.nodes[i];
                writeln!(
                    tsv,
                    "{l}\t{e}\t{}\t{:.1}\t{}",
                    n.key.hex(),
                    plan.expected[i],
                    n.task.label()
                )
                .expect("string");
            }
        }
    }
    wrinkling::io::write_atomic(&job_dir.join("tasks.tsv"), tsv.as_bytes())?;
    for s in &scripts {
        if let Some((name, keys)) = &s.keys {
            wrinkling::io::write_atomic(&job_dir.join(name), keys.as_bytes())?;
        }
        wrinkling::io::write_atomic(&job_dir.join(&s.name), s.body.as_bytes())?;
    }
    let mut state = State {
        preset: args.select.preset.clone(),
        data: ctx.data.clone(),
        status: "submitting".into(),
        jobs: Vec::new(),
        error: None,
    };
    state.write(&job_dir)?;
    println!("{summary}");
    let mut prev: Option<String> = None;
    for s in &scripts {
        let path = job_dir.join(&s.name);
        let result = call(&sbatch, &sbatch_args(&path, prev.as_deref())).and_then(|out| {
            job_id(&out).ok_or_else(|| format!("printed no job id ({:?})", out.trim()))
        });
        match result {
            Ok(id) => {
                println!("{}: job {id}", s.name);
                state.jobs.push((s.name.clone(), id.clone()));
                state.write(&job_dir)?;
                prev = Some(id);
            }
            Err(e) => return Err(undo(&mut state, &job_dir, &s.name, &e)),
        }
    }
    state.status = "submitted".into();
    state.write(&job_dir)?;
    println!(
        "{} jobs submitted; job directory {} (logs/, state.json)",
        state.jobs.len(),
        job_dir.display()
    );
    Ok(())
}

/// After sbatch failed on `script`: cancels the jobs submitted before it, records what
/// happened in the state file and returns the one-line error.
fn undo(state: &mut State, job_dir: &Path, script: &str, why: &str) -> Error {
    let ids: Vec<String> = state.jobs.iter().map(|(_, id)| id.clone()).collect();
    let mut msg = format!("sbatch failed on {script} ({why})");
    if ids.is_empty() {
        state.status = "failed".into();
        msg += "; nothing was submitted";
    } else {
        let cancelled = match on_path("scancel") {
            None => Err("no `scancel` on PATH".to_string()),
            Some(scancel) => call(&scancel, &ids).map(|_| ()),
        };
        match cancelled {
            Ok(()) => {
                state.status = "cancelled".into();
                msg += &format!(
                    "; cancelled the jobs submitted before it ({}) with scancel",
                    ids.join(", ")
                );
            }
            Err(e) => {
                state.status = "cancel failed".into();
                msg += &format!(
                    "; scancel of the jobs submitted before it failed ({e}): cancel {} by hand",
                    ids.join(" ")
                );
            }
        }
    }
    let state_file = job_dir.join("state.json");
    msg += &format!("; {}", state_file.display());
    state.error = Some(msg.clone());
    if let Err(e) = state.write(job_dir) {
        msg += &format!(" (not written: {e})");
    }
    Error::Scheduler(msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_fills_elements_longest_first_and_keeps_long_tasks_alone() {
        let secs = [100.0, 700.0, 300.0, 2000.0, 250.0, 100.0];
        let e = pack(&[0, 1, 2, 3, 4, 5], &secs, 900.0);
        let nodes: Vec<Vec<usize>> = e.iter().map(|e| e.nodes.clone()).collect();
        assert_eq!(nodes, vec![vec![3], vec![1, 0, 5], vec![2, 4]]);
        assert_eq!(e[1].seconds, 900.0);
        assert!(pack(&[], &secs, 900.0).is_empty());
    }

    #[test]
    fn time_limits_are_whole_minutes_with_a_floor() {
        let level = |s: f64| Level {
            elements: vec![Element {
                nodes: vec![0],
                seconds: s,
            }],
            capacity: s,
        };
        assert_eq!(level(10.0).minutes(3.0), MIN_MINUTES);
        assert_eq!(level(200.0).minutes(3.0), 10);
        assert_eq!(level(201.0).minutes(3.0), 11);
        assert_eq!(slurm_time(5), "00:05:00");
        assert_eq!(slurm_time(61), "01:01:00");
        assert_eq!(slurm_time(1441 + 120), "1-02:01:00");
    }

    #[test]
    fn arguments_are_checked_and_quoted() {
        assert!(memory("2G").is_ok() && memory("4000").is_ok());
        assert!(memory("G").is_err() && memory("2GB").is_err() && memory("0").is_err());
        assert!(slurm_name("gpu,cpu").is_ok() && slurm_name("a b").is_err());
        assert!(margin("0.5").is_err() && margin("1").is_ok());
        assert_eq!(quote("/a/b-c.d"), "/a/b-c.d");
        assert_eq!(quote("it's here"), r"'it'\''s here'");
        assert_eq!(job_id("123\n"), Some("123".into()));
        assert_eq!(job_id("123;cluster\n"), Some("123".into()));
        assert_eq!(job_id("Submitted batch job 123"), None);
        assert_eq!(utc_stamp().len(), 15);
    }
}
