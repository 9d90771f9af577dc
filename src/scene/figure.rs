//! What every figure binary shares: the command line, loading the preset, running
//! the tasks through the cache and writing `<out>/<name>.{svg,png,json}` (the headline numbers
//! in the JSON). A figure itself only says which tasks it needs and how to draw their results;
//! [`crate::figures::main`] is a figure binary's `main`.
//!
//! `--list-tasks` prints one line per task (key and label) and `--task KEY` runs just that
//! task into the cache, so the same tasks can be handed to a cluster scheduler unchanged (one
//! array job per key) before the figure is drawn from the cache.

use super::output::Output;
use super::plot::Canvas;
use super::runner::{Cost, Runner};
use super::task::Task;
use crate::error::Error;
use crate::io::cache::Key;
use clap::Parser;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Parser, Debug)]
pub struct FigureArgs {
    /// Preset of the figure's configuration: paper (the paper's parameters) or quick.
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Configuration file (default: figures/<name>.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Task cache directory.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Output directory (default: figures/<preset>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the tasks (key and description) and exit.
    #[arg(long)]
    pub list_tasks: bool,
    /// Run only the task with this key (or unique key prefix) into the cache, and exit.
    #[arg(long)]
    pub task: Option<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A figure of the paper.
pub trait Figure {
    /// File stem: `fig2a_critical_shear`.
    const NAME: &'static str;
    type Config: DeserializeOwned + Serialize;
    /// Its headline numbers, one of the typed structs of [`crate::headlines`] that
    /// `wrinkling verify` reads back.
    type Headline: Serialize;
    /// Every task the figure draws from.
    fn tasks(cfg: &Self::Config) -> Result<Vec<Task>, Error>;
    /// Draws the figure from `data` (with [`super::plot::save`] on `data.canvas`) and returns
    /// its headline numbers.
    fn render(cfg: &Self::Config, data: &Data) -> Result<Self::Headline, Error>;
}

/// What a figure is drawn from, and where.
pub struct Data<'a> {
    /// The figure's tasks, in the order [`Figure::tasks`] gave them.
    pub tasks: &'a [Task],
    /// Their outputs: `outputs[i]` of `tasks[i]`.
    pub outputs: &'a [Arc<Output>],
    pub canvas: &'a Canvas,
}

/// The figure's JSON file.
#[derive(Serialize, serde::Deserialize, Debug)]
pub struct Record {
    pub figure: String,
    pub preset: String,
    pub config: serde_json::Value,
    pub headline: serde_json::Value,
    pub cost: Cost,
    pub files: Vec<String>,
    pub model_version: String,
}

/// The configuration file of figure `name` when none is given: `figures/<name>.toml`.
pub fn default_config(name: &str) -> PathBuf {
    PathBuf::from(format!("figures/{name}.toml"))
}

/// The tasks figure `F` draws from, with its configuration read from `config` (`preset`).
pub fn tasks<F: Figure>(config: &Path, preset: &str) -> Result<Vec<Task>, Error> {
    let cfg: F::Config = super::config::load(config, preset)?;
    F::tasks(&cfg)
}

/// Draws figure `F` into `out` from the outputs of its tasks (`outputs[i]` of
/// `tasks::<F>(config, preset)[i]`) and writes its JSON record; returns the record.
pub fn draw<F: Figure>(
    config: &Path,
    preset: &str,
    outputs: &[Arc<Output>],
    cost: &Cost,
    out: &Path,
) -> Result<Record, Error> {
    let cfg: F::Config = super::config::load(config, preset)?;
    let tasks = F::tasks(&cfg)?;
    std::fs::create_dir_all(out).map_err(|e| Error::write(out, e))?;
    let canvas = Canvas {
        stem: out.join(F::NAME),
        footer: footer(F::NAME, preset, cost),
    };
    let data = Data {
        tasks: &tasks,
        outputs,
        canvas: &canvas,
    };
    let headline = F::render(&cfg, &data)?;
    let record = Record {
        figure: F::NAME.into(),
        preset: preset.into(),
        config: to_json(&cfg)?,
        headline: to_json(&headline)?,
        cost: cost.clone(),
        files: ["svg", "png"]
            .iter()
            .map(|e| format!("{}.{e}", F::NAME))
            .collect(),
        model_version: crate::io::cache::MODEL_VERSION.into(),
    };
    crate::io::write_json_atomic(&canvas.stem.with_extension("json"), &record)?;
    Ok(record)
}

fn to_json<T: Serialize>(v: &T) -> Result<serde_json::Value, Error> {
    serde_json::to_value(v).map_err(|e| Error::Other(e.to_string()))
}

/// Runs figure `F` with `args`; returns the record written and the output directory (`None`
/// for `--list-tasks` and `--task`).
pub fn run<F: Figure>(args: &FigureArgs) -> Result<Option<(Record, PathBuf)>, Error> {
    let config_path = args
        .config
        .clone()
        .unwrap_or_else(|| default_config(F::NAME));
    let tasks = tasks::<F>(&config_path, &args.preset)?;
    if args.list_tasks {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        for t in &tasks {
            match writeln!(out, "{} {}", Key::of(t)?.hex(), t.label()) {
                Ok(()) => {}
                // A reader that has seen enough (`| head`) is not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => break,
                Err(e) => return Err(Error::Other(format!("writing the task list: {e}"))),
            }
        }
        return Ok(None);
    }
    let runner = Runner::new(&args.data, !args.quiet)?;
    if let Some(prefix) = &args.task {
        let found: Vec<&Task> = tasks
            .iter()
            .filter(|t| Key::of(*t).is_ok_and(|k| k.hex().starts_with(prefix.as_str())))
            .collect();
        return match found.as_slice() {
            [t] => {
                let (_, cost) = runner.run(std::slice::from_ref(*t))?;
                eprintln!(
                    "task {}: {} computed, {} cached",
                    prefix, cost.computed, cost.cache_hits
                );
                Ok(None)
            }
            [] => Err(Error::invalid(
                "--task",
                prefix,
                "names no task of this figure",
            )),
            _ => Err(Error::invalid(
                "--task",
                prefix,
                "is the prefix of several keys",
            )),
        };
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("figures/{}", args.preset)));
    let (outputs, cost) = runner.run(&tasks)?;
    let record = draw::<F>(&config_path, &args.preset, &outputs, &cost, &out)?;
    Ok(Some((record, out)))
}

/// One line about a drawn figure: what it shows, how many of its tasks were computed now (the
/// others came from the cache), and where its files are.
pub fn summary(title: &str, record: &Record, out: &Path) -> String {
    let c = &record.cost;
    let computed = match (c.computed, c.tasks) {
        (0, _) => "all cached".to_string(),
        (k, n) if k as usize == n => "all computed".to_string(),
        (k, _) => format!("{k} computed"),
    };
    let dir = out.display().to_string();
    format!(
        "{}: {title} ({} tasks, {computed}) -> {}/{}.{{svg,png,json}}",
        record.figure,
        c.tasks,
        dir.trim_end_matches('/'),
        record.figure
    )
}

/// The figure's footer: what its data cost in machine-independent units, cached or not (so a
/// rerun from the cache, or the same data computed elsewhere, draws the same image).
fn footer(name: &str, preset: &str, cost: &Cost) -> String {
    format!(
        "{name}, {preset} preset, {}: data from {} tasks, {} sparse factorisations",
        crate::io::cache::MODEL_VERSION,
        cost.tasks,
        cost.data_factorizations,
    )
}
