//! `wrinkling run-tasks`: one element of a job array written by `wrinkling slurm`. Runs the
//! tasks on one line of a key list into the cache, one after the other; a task already in the
//! cache is skipped, so a rerun of a killed element computes only what is missing.

use super::schedule::Selection;
use std::collections::HashMap;
use std::path::PathBuf;
use wrinkling::scene::runner::Runner;
use wrinkling::Error;

#[derive(clap::Args)]
pub struct RunTasksArgs {
    #[command(flatten)]
    pub select: Selection,
    /// Task cache directory.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Key list: line N + 1 holds the space-separated task keys of element N.
    #[arg(long)]
    pub keys_file: PathBuf,
    /// Element of the array (Slurm's SLURM_ARRAY_TASK_ID), counted from 0.
    #[arg(long)]
    pub element: usize,
}

pub fn run(args: &RunTasksArgs) -> Result<(), Error> {
    let file = &args.keys_file;
    let text = std::fs::read_to_string(file).map_err(|e| Error::read(file, e))?;
    let lines: Vec<&str> = text.lines().collect();
    let line = lines.get(args.element).ok_or_else(|| {
        Error::invalid(
            "--element",
            args.element,
            &format!(
                "must be below the {} lines of {}",
                lines.len(),
                file.display()
            ),
        )
    })?;
    let (_, graph) = args.select.graph()?;
    let index: HashMap<String, usize> = graph
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.key.hex(), i))
        .collect();
    let nodes = line
        .split_whitespace()
        .map(|k| {
            index.get(k).copied().ok_or_else(|| {
                Error::read(
                    file,
                    format!(
                        "line {}: {k} is no task of the {} preset's selected figures",
                        args.element + 1,
                        args.select.preset
                    ),
                )
            })
        })
        .collect::<Result<Vec<usize>, Error>>()?;
    if nodes.is_empty() {
        return Err(Error::read(
            file,
            format!("line {} is empty", args.element + 1),
        ));
    }
    let runner = Runner::new(&args.data, false)?;
    for (n, &i) in nodes.iter().enumerate() {
        let node = &graph.nodes[i];
        let (_, cost) = runner.run(std::slice::from_ref(&node.task))?;
        println!(
            "[{}/{}] {} {}: {}",
            n + 1,
            nodes.len(),
            &node.key.hex()[..12],
            node.task.label(),
            if cost.computed == 0 {
                "cached".to_string()
            } else {
                format!(
                    "computed ({} task{} with its parents, {:.1} s in minimisers)",
                    cost.computed,
                    if cost.computed == 1 { "" } else { "s" },
                    cost.solver_seconds
                )
            }
        );
    }
    Ok(())
}
