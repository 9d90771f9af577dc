//! Every figure's task graph as Slurm jobs: which tasks go into which job, and the scripts.
//!
//! The tasks missing from the cache are grouped by level of the task graph ([`Graph::levels`]:
//! a task whose parent is cached or absent is on level 0, any other one level below its parent).
//! Each level is one job array; its elements each run a packed list of tasks (`wrinkling
//! run-tasks`), filled up to a capacity of recorded cost, longest first ([`pack`]). Level `l + 1`
//! waits for the whole array of level `l` (`afterok`); a final job draws the figures and writes
//! the report (`wrinkling figures`, which finds every task in the cache). Everything here is a
//! pure function of the graph, the recorded costs and the paths; submitting (`sbatch`,
//! `scancel`) is the command's.

use super::graph::Graph;
use crate::error::Error;
use crate::io::cache::{Cache, Lookup};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Expected seconds of a task when no task of the graph has a recorded cost.
pub const UNRECORDED_SECONDS: f64 = 600.0;
/// The shortest time limit requested, in minutes (startup, reading the cache, a slow node).
pub const MIN_MINUTES: u64 = 5;
/// Time limit of the final job, which draws the figures from a full cache.
pub const FIGURES_MINUTES: u64 = 60;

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
    /// The table the recorded costs came from.
    pub costs: Option<PathBuf>,
}

impl Plan {
    /// The levels of the tasks of `graph` marked `missing`, packed up to `pack_seconds` (default:
    /// each level's longest task, so that packing does not lengthen a level that has a node for
    /// every element). `expected` holds every node's recorded seconds, of which `recorded` were
    /// found in the table `costs`; with none, every task counts [`UNRECORDED_SECONDS`].
    pub fn new(
        graph: Graph,
        (mut expected, recorded): (Vec<f64>, usize),
        costs: Option<PathBuf>,
        missing: &[bool],
        pack_seconds: Option<f64>,
    ) -> Self {
        if recorded == 0 {
            expected.iter_mut().for_each(|s| *s = UNRECORDED_SECONDS);
        }
        let level = graph.levels(missing);
        let depth = level.iter().flatten().max().map_or(0, |d| d + 1);
        let levels = (0..depth)
            .map(|l| {
                let nodes: Vec<usize> = (0..graph.nodes.len())
                    .filter(|&i| level[i] == Some(l))
                    .collect();
                let longest = nodes.iter().map(|&i| expected[i]).fold(0.0, f64::max);
                let capacity = pack_seconds.unwrap_or(longest);
                Level {
                    elements: pack(&nodes, &expected, capacity),
                    capacity,
                }
            })
            .collect();
        Plan {
            missing: missing.iter().filter(|&&m| m).count(),
            graph,
            expected,
            levels,
            recorded,
            costs,
        }
    }

    /// Array elements over all levels.
    pub fn elements(&self) -> usize {
        self.levels.iter().map(|l| l.elements.len()).sum()
    }

    /// Expected wall time with a core for every element (queue waits not counted).
    pub fn wall_seconds(&self) -> f64 {
        self.levels.iter().fold(0.0, |w, l| w + l.longest())
    }

    /// One line: what is missing from `data` and how it is packed.
    pub fn summary(&self, preset: &str, data: &Path) -> String {
        format!(
            "{preset} preset: {} of {} tasks missing from {}, {} levels, {} array elements \
             ({:.0} s with a core for every element, queue waits not counted); {} of the \
             graph's tasks with a recorded cost{}",
            self.missing,
            self.graph.nodes.len(),
            data.display(),
            self.levels.len(),
            self.elements(),
            self.wall_seconds(),
            self.recorded,
            match (&self.costs, self.recorded) {
                (_, 0) => format!(" (each expected to take {UNRECORDED_SECONDS:.0} s)"),
                (Some(p), _) => format!(" in {} (the others at the median)", p.display()),
                (None, _) => String::new(),
            }
        )
    }

    /// `tasks.tsv` of the job directory: level, element, key, expected seconds and label of
    /// every task submitted.
    pub fn tasks_tsv(&self) -> String {
        let mut tsv = String::from("level\telement\tkey\texpected_seconds\tlabel\n");
        for (l, level) in self.levels.iter().enumerate() {
            for (e, el) in level.elements.iter().enumerate() {
                for &i in &el.nodes {
                    let n = &self.graph.nodes[i];
                    writeln!(
                        tsv,
                        "{l}\t{e}\t{}\t{:.1}\t{}",
                        n.key.hex(),
                        self.expected[i],
                        n.task.label()
                    )
                    .expect("string");
                }
            }
        }
        tsv
    }
}

/// Which nodes of `graph` the cache at `data` lacks (all of them without a cache there; a
/// damaged entry counts as missing: the job recomputes it).
pub fn missing(graph: &Graph, data: &Path) -> Result<Vec<bool>, Error> {
    if !data.is_dir() {
        return Ok(vec![true; graph.nodes.len()]);
    }
    let cache = Cache::open(data)?;
    graph
        .nodes
        .iter()
        .map(|n| Ok(!matches!(cache.get(&n.key)?, Lookup::Hit(_))))
        .collect()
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

/// A Slurm partition or account name: letters, digits and `_ - . ,` only.
pub fn check_name(s: &str) -> Result<String, String> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.,".contains(c))
    {
        Ok(s.into())
    } else {
        Err("must be letters, digits and _ - . , only".into())
    }
}

/// A time-limit margin: at least 1.
pub fn check_margin(v: f64) -> Result<f64, String> {
    if v < 1.0 {
        return Err("must be >= 1 (a limit below the recorded cost kills the task)".into());
    }
    Ok(v)
}

/// Memory as sbatch --mem takes it: a positive number with an optional K, M, G or T.
pub fn check_memory(s: &str) -> Result<String, String> {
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

/// `p` as UTF-8 text for a job script.
pub fn text(p: &Path) -> Result<&str, Error> {
    p.to_str()
        .ok_or_else(|| Error::invalid("path", p.display(), "must be valid UTF-8 for a job script"))
}

/// `p` made absolute against `cwd`.
pub fn absolute(cwd: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        cwd.join(p)
    }
}

/// What every job asks Slurm for.
pub struct Resources {
    /// sbatch --mem ([`check_memory`]).
    pub mem: String,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Time limit of an element = its recorded seconds x this ([`check_margin`]).
    pub margin: f64,
}

/// The paths and selection every script shares (absolute paths, as UTF-8).
pub struct Site {
    /// The `wrinkling` executable the jobs run.
    pub exe: String,
    /// The jobs' working directory.
    pub cwd: String,
    pub data: String,
    pub configs: String,
    pub job_dir: PathBuf,
    pub preset: String,
    /// `--only` of the selection, comma-separated.
    pub only: Option<String>,
    /// `--out` of the figures job (absolute).
    pub out: Option<String>,
}

impl Site {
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

    fn header(
        &self,
        res: &Resources,
        name: &str,
        minutes: u64,
        log: &str,
    ) -> Result<String, Error> {
        let mut s = String::from("#!/bin/bash\n");
        let mut opt = |o: String| writeln!(s, "#SBATCH {o}").expect("string");
        opt(format!("--job-name={name}"));
        opt(format!("--time={}", slurm_time(minutes)));
        opt("--cpus-per-task=1".into());
        opt(format!("--mem={}", res.mem));
        opt(format!("--chdir={}", self.cwd));
        opt(format!(
            "--output={}",
            text(&self.job_dir.join("logs").join(log))?
        ));
        if let Some(p) = &res.partition {
            opt(format!("--partition={p}"));
        }
        if let Some(a) = &res.account {
            opt(format!("--account={a}"));
        }
        Ok(s)
    }
}

/// One script to submit: its file name in the job directory, contents, and (for an array) the
/// key list it reads.
pub struct Script {
    pub name: String,
    pub body: String,
    pub keys: Option<(String, String)>,
}

/// The scripts of `plan`: one per level, then the figures job.
pub fn scripts(plan: &Plan, res: &Resources, site: &Site) -> Result<Vec<Script>, Error> {
    let mut out = Vec::new();
    let preset = &site.preset;
    for (l, level) in plan.levels.iter().enumerate() {
        let minutes = level.minutes(res.margin);
        let keys_name = format!("level-{l}.keys");
        let keys_path = site.job_dir.join(&keys_name);
        let mut body = site.header(
            res,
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
            res.margin,
            minutes
        )
        .expect("string");
        body += "set -euo pipefail\nexport RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n";
        writeln!(
            body,
            "exec {} run-tasks {} --keys-file {} --element \"$SLURM_ARRAY_TASK_ID\"",
            quote(&site.exe),
            site.selection(),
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
    let mut body = site.header(
        res,
        &format!("wrinkling-{preset}-figures"),
        FIGURES_MINUTES,
        "figures.out",
    )?;
    body += "# Every figure and the report from the cache the levels filled.\nset -euo pipefail\n";
    write!(
        body,
        "exec {} figures {} --quiet",
        quote(&site.exe),
        site.selection()
    )
    .expect("string");
    if let Some(o) = &site.out {
        write!(body, " --out {}", quote(o)).expect("string");
    }
    body.push('\n');
    out.push(Script {
        name: "figures.sh".into(),
        body,
        keys: None,
    });
    Ok(out)
}

/// The sbatch arguments of a script, `dep` standing for the previous job's id (none for the
/// first).
pub fn sbatch_args(script: &Path, dep: Option<&str>) -> Vec<String> {
    let mut a = vec!["--parsable".to_string()];
    if let Some(d) = dep {
        a.push(format!("--dependency=afterok:{d}"));
        a.push("--kill-on-invalid-dep=yes".into());
    }
    a.push(script.display().to_string());
    a
}

/// What a dry run prints: the summary, every script and key list under the path it would be
/// written to, and the sbatch command lines in submission order.
pub fn dry_run(summary: &str, scripts: &[Script], job_dir: &Path) -> String {
    let mut out = format!("# {summary}\n");
    for s in scripts {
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
    out
}

/// The job id of `sbatch --parsable` output (`id` or `id;cluster`).
pub fn job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.chars().all(|c| c.is_ascii_digit())).then(|| id.to_string())
}

/// `secs` since the Unix epoch as `YYYYmmdd-HHMMSS` (UTC).
pub fn utc_stamp(secs: u64) -> String {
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
pub struct Submission {
    pub preset: String,
    pub data: String,
    /// submitting | submitted | failed | cancelled | cancel failed
    pub status: String,
    /// Every job submitted, in order: (script, job id).
    pub jobs: Vec<(String, String)>,
    pub error: Option<String>,
}

impl Submission {
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        crate::io::write_json_atomic(&dir.join("state.json"), self)
    }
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
        assert!(check_memory("2G").is_ok() && check_memory("4000").is_ok());
        assert!(check_memory("G").is_err() && check_memory("2GB").is_err());
        assert!(check_memory("0").is_err());
        assert!(check_name("gpu,cpu").is_ok() && check_name("a b").is_err());
        assert!(check_margin(0.5).is_err() && check_margin(1.0).is_ok());
        assert_eq!(quote("/a/b-c.d"), "/a/b-c.d");
        assert_eq!(quote("it's here"), r"'it'\''s here'");
        assert_eq!(job_id("123\n"), Some("123".into()));
        assert_eq!(job_id("123;cluster\n"), Some("123".into()));
        assert_eq!(job_id("Submitted batch job 123"), None);
        assert_eq!(utc_stamp(0), "19700101-000000");
        assert_eq!(utc_stamp(951_782_400 + 3_723), "20000229-010203");
    }

    /// Two root sweeps and a sweep continued from the first: nodes `[first, second, child]`.
    fn graph() -> Graph {
        use crate::model::Dims;
        use crate::network::NetworkSpec;
        use crate::scene::task::{Start, SweepConfig, Task};
        let cfg: SweepConfig = toml::from_str(
            "lb = 2.5e-3\nperturb = \"none\"\nn_max = 4\n\
             gammas = { from = 0.01, to = 0.02, step = 0.01 }\n\
             solver = { kind = \"newton\", ftol = 1e-8, max_iter = 10, max_seconds = 5.0 }",
        )
        .unwrap();
        let (a, b) = (
            NetworkSpec::random(20.0, 1.0, 1.0, 1),
            NetworkSpec::random(20.0, 1.0, 1.0, 2),
        );
        let up = cfg
            .task(&a, Dims::Planar, vec![0.01, 0.02], Start::Reference)
            .unwrap();
        let down = cfg.continued(&a, vec![0.02, 0.01], &up).unwrap();
        let other = cfg
            .task(&b, Dims::Planar, vec![0.01, 0.02], Start::Reference)
            .unwrap();
        let tasks = [Task::Sweep(up), Task::Sweep(down), Task::Sweep(other)];
        let g = Graph::of([&tasks[..]]).unwrap();
        assert_eq!(g.nodes[2].parent, Some(0));
        g
    }

    #[test]
    fn a_plan_puts_a_child_one_level_below_a_missing_parent_and_packs_each_level() {
        let costs = vec![10.0, 30.0, 5.0];
        let plan = Plan::new(graph(), (costs.clone(), 3), None, &[true; 3], None);
        let nodes = |l: &Level| {
            l.elements
                .iter()
                .map(|e| e.nodes.clone())
                .collect::<Vec<_>>()
        };
        assert_eq!(plan.levels.len(), 2);
        assert_eq!(nodes(&plan.levels[0]), vec![vec![1], vec![0]]);
        assert_eq!(nodes(&plan.levels[1]), vec![vec![2]]);
        assert_eq!(
            (plan.missing, plan.elements(), plan.wall_seconds()),
            (3, 3, 35.0)
        );
        // Packed up to 100 s, the first level is one element.
        let packed = Plan::new(graph(), (costs.clone(), 3), None, &[true; 3], Some(100.0));
        assert_eq!(nodes(&packed.levels[0]), vec![vec![1, 0]]);
        // With the parent cached the child is on the first level.
        let rest = Plan::new(graph(), (costs, 3), None, &[false, true, true], None);
        assert_eq!(rest.levels.len(), 1);
        assert_eq!(nodes(&rest.levels[0]), vec![vec![1], vec![2]]);
        // Without any recorded cost every task counts the same.
        let blind = Plan::new(graph(), (vec![1.0; 3], 0), None, &[true; 3], None);
        assert!(blind.expected.iter().all(|&s| s == UNRECORDED_SECONDS));
        assert!(blind
            .summary("quick", Path::new("d"))
            .contains("each expected to take 600 s"));
        assert_eq!(blind.tasks_tsv().lines().count(), 4);
    }
}
