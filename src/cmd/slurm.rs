//! `wrinkling slurm`: every figure of a preset as Slurm jobs. The plan and the scripts are
//! [`wrinkling::scene::slurm`]'s; this command reads the selection and the cache, writes the
//! job directory and submits with `sbatch` (cancelling with `scancel` what it submitted when a
//! later submission fails).

use super::schedule::{table, Selection};
use std::path::{Path, PathBuf};
use std::process::Command;
use wrinkling::scene::slurm::{
    self, absolute, job_id, missing, sbatch_args, text, Plan, Resources, Site, Submission,
};
use wrinkling::Error;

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
    #[arg(long, value_parser = slurm::check_name)]
    pub partition: Option<String>,
    /// Slurm account of every job.
    #[arg(long, value_parser = slurm::check_name)]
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
    #[arg(long, default_value = "2G", value_parser = slurm::check_memory)]
    pub mem: String,
    /// Job directory for the scripts, key lists, logs and state (default:
    /// <data>/slurm/<preset>-<UTC time>).
    #[arg(long)]
    pub job_dir: Option<PathBuf>,
    /// Print the scripts and the sbatch command lines; write and submit nothing.
    #[arg(long)]
    pub dry_run: bool,
}

fn margin(s: &str) -> Result<f64, String> {
    slurm::check_margin(super::args::positive(s)?)
}

/// The graph of the selection, which of its tasks the cache lacks, their levels and packing.
pub fn plan(args: &SlurmArgs) -> Result<Plan, Error> {
    let (_, graph) = args.select.graph()?;
    let table = table(&args.costs, &args.select.preset)?;
    let expected = graph.expected(table.as_ref().map(|t| &t.0));
    let missing = missing(&graph, &args.data)?;
    Ok(Plan::new(
        graph,
        expected,
        table.map(|t| t.1),
        &missing,
        args.pack_seconds,
    ))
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
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let base = data.join("slurm").join(format!(
                "{}-{}",
                args.select.preset,
                slurm::utc_stamp(now)
            ));
            let mut d = base.clone();
            let mut n = 2;
            while d.exists() {
                d = PathBuf::from(format!("{}-{n}", base.display()));
                n += 1;
            }
            d
        }
    };
    let site = Site {
        exe: text(&exe)?.into(),
        cwd: text(&cwd)?.into(),
        data: text(&data)?.into(),
        configs: text(&absolute(&cwd, &args.select.configs))?.into(),
        job_dir: job_dir.clone(),
        preset: args.select.preset.clone(),
        only: args.select.only.as_ref().map(|o| o.join(",")),
        out: match &args.out {
            Some(o) => Some(text(&absolute(&cwd, o))?.into()),
            None => None,
        },
    };
    let resources = Resources {
        mem: args.mem.clone(),
        partition: args.partition.clone(),
        account: args.account.clone(),
        margin: args.margin,
    };
    let scripts = slurm::scripts(&plan, &resources, &site)?;
    let summary = plan.summary(&args.select.preset, &data);
    if args.dry_run {
        print!("{}", slurm::dry_run(&summary, &scripts, &job_dir));
        return Ok(());
    }

    let sbatch = sbatch.expect("found before planning unless this is a dry run");
    std::fs::create_dir_all(job_dir.join("logs")).map_err(|e| Error::write(&job_dir, e))?;
    wrinkling::io::write_atomic(&job_dir.join("tasks.tsv"), plan.tasks_tsv().as_bytes())?;
    for s in &scripts {
        if let Some((name, keys)) = &s.keys {
            wrinkling::io::write_atomic(&job_dir.join(name), keys.as_bytes())?;
        }
        wrinkling::io::write_atomic(&job_dir.join(&s.name), s.body.as_bytes())?;
    }
    let mut state = Submission {
        preset: args.select.preset.clone(),
        data: site.data.clone(),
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
fn undo(state: &mut Submission, job_dir: &Path, script: &str, why: &str) -> Error {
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
