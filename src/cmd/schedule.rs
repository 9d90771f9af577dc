//! Every figure's tasks as one graph: `figures` runs it on this machine's cores, `costs` writes
//! the table of recorded task costs from a cache, `plan` says what more cores would buy.

use std::path::{Path, PathBuf};
use wrinkling::figures::{self, Entry};
use wrinkling::io::cache::{Cache, Lookup};
use wrinkling::scene::costs::{CostTable, TaskCost};
use wrinkling::scene::figure;
use wrinkling::scene::graph::Graph;
use wrinkling::scene::output::decode;
use wrinkling::scene::runner::Runner;
use wrinkling::scene::task::Task;
use wrinkling::Error;

/// A figure with its configuration file and tasks.
pub type Loaded = (&'static Entry, PathBuf, Vec<Task>);

/// Which figures, from which configurations.
#[derive(clap::Args)]
pub struct Selection {
    /// Preset of the figures' configurations: paper or quick.
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Directory of the figures' configurations `<figure>.toml`.
    #[arg(long, default_value = "figures")]
    pub configs: PathBuf,
    /// Only these figures (comma-separated names, for example fig2a_critical_shear).
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<String>>,
}

impl Selection {
    /// The selected figures, each with its configuration file and tasks.
    pub fn load(&self) -> Result<Vec<Loaded>, Error> {
        let entries: Vec<&'static Entry> = match &self.only {
            None => figures::ALL.iter().collect(),
            Some(names) => names
                .iter()
                .map(|n| {
                    figures::find(n).ok_or_else(|| Error::invalid("--only", n, "names no figure"))
                })
                .collect::<Result<_, _>>()?,
        };
        entries
            .into_iter()
            .map(|e| {
                let config = self.configs.join(format!("{}.toml", e.name));
                let tasks = (e.tasks)(&config, &self.preset)?;
                Ok((e, config, tasks))
            })
            .collect()
    }

    /// The selected figures and the graph of their tasks.
    pub fn graph(&self) -> Result<(Vec<Loaded>, Graph), Error> {
        let figs = self.load()?;
        let graph = Graph::of(figs.iter().map(|(_, _, t)| t.as_slice()))?;
        Ok((figs, graph))
    }
}

#[derive(clap::Args)]
pub struct FiguresArgs {
    #[command(flatten)]
    pub select: Selection,
    /// Task cache directory.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Output directory (default: figures/<preset>); the report goes there too unless it is
    /// the default one.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Table of recorded task costs to schedule by (default: paper/task_costs/<preset>.json
    /// where it exists).
    #[arg(long)]
    pub costs: Option<PathBuf>,
    /// Do not write the reproduction report (never written with --only).
    #[arg(long)]
    pub no_report: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Where `figures` wants the report: (figures directory, report file or default).
pub struct Report {
    pub figures: PathBuf,
    pub out: Option<PathBuf>,
}

/// The recorded costs given, or the committed table of the preset where there is one.
pub fn table(given: &Option<PathBuf>, preset: &str) -> Result<Option<(CostTable, PathBuf)>, Error> {
    let path = match given {
        Some(p) => p.clone(),
        None => {
            let p = CostTable::default_path(preset);
            if !p.exists() {
                return Ok(None);
            }
            p
        }
    };
    Ok(Some((CostTable::read(&path)?, path)))
}

/// Runs every selected figure's tasks as one graph, draws each figure; returns where the
/// report should go (`None`: no report).
pub fn figures(args: &FiguresArgs) -> Result<Option<Report>, Error> {
    let sel = &args.select;
    let (figs, graph) = sel.graph()?;
    let table = table(&args.costs, &sel.preset)?;
    let (expected, found) = graph.expected(table.as_ref().map(|t| &t.0));
    let cores = rayon::current_num_threads();
    eprintln!(
        "{} distinct tasks of {} figures, {found} with a recorded cost{}: critical path {:.0} s, expected {:.0} s on {cores} cores",
        graph.nodes.len(),
        figs.len(),
        table.as_ref().map_or(String::new(), |t| format!(" ({})", t.1.display())),
        graph.critical_path(&expected),
        graph.makespan(&expected, cores),
    );
    let runner = Runner::new(&args.data, !args.quiet)?;
    let outcome = graph.run(&runner, &expected)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("figures/{}", sel.preset)));
    let mut computed = 0;
    for (entry, config, tasks) in &figs {
        let (outputs, cost) = outcome.of(tasks)?;
        let r = (entry.draw)(config, &sel.preset, &outputs, &cost, &out)?;
        computed += cost.computed;
        println!("{}", figure::summary(entry.title, &r, &out));
    }
    let wall = outcome.of(&[])?.1.wall_seconds;
    println!(
        "{} figures of the {} preset in {wall:.1} s: {} distinct tasks ({computed} computed now); \
         the headline numbers are in each figure's JSON",
        figs.len(),
        sel.preset,
        graph.nodes.len()
    );
    if args.no_report || sel.only.is_some() {
        return Ok(None);
    }
    Ok(Some(Report {
        out: args.out.as_ref().map(|o| o.join("REPORT.md")),
        figures: out,
    }))
}

#[derive(clap::Args)]
pub struct CostsArgs {
    #[command(flatten)]
    pub select: Selection,
    /// Task cache directory to read the recorded costs from.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Cost table to write (default: paper/task_costs/<preset>.json).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Writes the recorded cost of every task of the graph found in the cache.
pub fn costs(args: &CostsArgs) -> Result<(), Error> {
    if !args.data.is_dir() {
        return Err(Error::read(&args.data, "no such cache directory"));
    }
    let (_, graph) = args.select.graph()?;
    let cache = Cache::open(&args.data)?;
    let mut tasks = Vec::new();
    for node in &graph.nodes {
        if let Lookup::Hit(entry) = cache.get(&node.key)? {
            let out = decode(&entry)?;
            tasks.push(TaskCost::of(&node.key.hex(), node.task.label(), &out));
        }
    }
    if tasks.is_empty() {
        return Err(Error::read(
            &args.data,
            "holds no task of the selected figures",
        ));
    }
    let path = args
        .out
        .clone()
        .unwrap_or_else(|| CostTable::default_path(&args.select.preset));
    let table = CostTable {
        preset: args.select.preset.clone(),
        model_version: wrinkling::io::cache::MODEL_VERSION.into(),
        tasks,
    };
    table.write(&path)?;
    println!(
        "{}: {} of {} tasks recorded ({} missing from the cache)",
        path.display(),
        table.tasks.len(),
        graph.nodes.len(),
        graph.nodes.len() - table.tasks.len()
    );
    Ok(())
}

#[derive(clap::Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub select: Selection,
    /// Cost table (default: paper/task_costs/<preset>.json).
    #[arg(long)]
    pub costs: Option<PathBuf>,
    /// Core counts to plan for (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "2,16,64,256", value_parser = clap::value_parser!(u32).range(1..))]
    pub cores: Vec<u32>,
    /// Print only the figures that fit in this many seconds on the first of --cores, by the
    /// recorded costs (cheapest first, shared tasks once), comma-separated: what CI recomputes.
    #[arg(long, value_parser = crate::cmd::args::positive)]
    pub fit: Option<f64>,
}

/// Prints the critical path and the expected wall time per core count, as markdown.
pub fn plan(args: &PlanArgs) -> Result<(), Error> {
    let sel = &args.select;
    let path = args
        .costs
        .clone()
        .unwrap_or_else(|| CostTable::default_path(&sel.preset));
    let table = CostTable::read(&path)?;
    if let Some(budget) = args.fit {
        let figs: Vec<(&str, Vec<Task>)> = sel
            .load()?
            .into_iter()
            .map(|(e, _, t)| (e.name, t))
            .collect();
        let cores = args.cores.first().copied().unwrap_or(2) as usize;
        let chosen = wrinkling::scene::reproduce::within_budget(&figs, &table, cores, budget)?;
        println!("{}", chosen.join(","));
        return Ok(());
    }
    let (_, graph) = sel.graph()?;
    let (expected, found) = graph.expected(Some(&table));
    print!(
        "{}",
        plan_table(&graph, &expected, found, &path, &args.cores)
    );
    Ok(())
}

fn plan_table(graph: &Graph, expected: &[f64], found: usize, path: &Path, cores: &[u32]) -> String {
    let total: f64 = expected.iter().sum();
    let mut s = format!(
        "{} distinct tasks, {found} with a recorded cost in {} (the others at the median); {total:.0} minimiser seconds in all, critical path {:.0} s.\n\n| cores | expected wall time (s) | speed-up over 1 core |\n|---:|---:|---:|\n",
        graph.nodes.len(),
        path.display(),
        graph.critical_path(expected),
    );
    for &c in cores {
        let t = graph.makespan(expected, c as usize);
        s += &format!(
            "| {c} | {t:.0} | {:.1} |\n",
            total / t.max(f64::MIN_POSITIVE)
        );
    }
    let chain: Vec<String> = graph
        .critical_chain(expected)
        .into_iter()
        .map(|i| format!("{} ({:.0} s)", graph.nodes[i].task.label(), expected[i]))
        .collect();
    s + &format!("\nThe critical path: {}.\n", chain.join(", then "))
}
