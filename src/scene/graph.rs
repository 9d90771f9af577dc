//! Every figure's tasks as one graph, run in one process on all cores.
//!
//! The graph holds each distinct task once (tasks shared by figures, such as the sweeps of
//! Fig. 2(c) and the supplement figure, and the parents sweeps start from), parents before
//! children; a task's only dependency is its parent, so the graph is a forest. Tasks are list
//! scheduled critical path first: of the tasks whose parent is done, a free worker takes the
//! one with the longest expected chain of work below it (its bottom level), using the cost each
//! task recorded when it last ran ([`super::costs`]). Which worker runs a task and when does not
//! change its result (each task is a deterministic function of its description and its
//! parent's result), so the figures drawn afterwards are the same bits as the per-figure runs'.

use super::costs::CostTable;
use super::output::Output;
use super::runner::{add_data_cost, by_depth, for_each_isolated, Cost, Runner};
use super::task::Task;
use crate::error::Error;
use crate::io::cache::Key;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::sync::{Arc, Condvar, Mutex};
use std::time::Instant;

/// One distinct task.
pub struct Node {
    pub key: Key,
    pub task: Task,
    /// Index of the parent node (always smaller than this node's).
    pub parent: Option<usize>,
    pub children: Vec<usize>,
}

/// The union of several task lists.
pub struct Graph {
    /// Parents before children.
    pub nodes: Vec<Node>,
}

/// What a run of the graph produced: every node's output and cost, by key.
pub struct Outcome {
    outputs: HashMap<String, Arc<Output>>,
    /// What computing each node cost now (`None`: from the cache).
    work: HashMap<String, Option<Cost>>,
    corrupt: Vec<(String, String)>,
    wall_seconds: f64,
}

impl Graph {
    /// The graph of every task of `lists` and their ancestors.
    pub fn of<'a>(lists: impl IntoIterator<Item = &'a [Task]>) -> Result<Self, Error> {
        let all: Vec<Task> = lists.into_iter().flatten().cloned().collect();
        let (levels, _) = by_depth(&all)?;
        let mut nodes: Vec<Node> = Vec::new();
        let mut index: HashMap<String, usize> = HashMap::new();
        for (key, task) in levels.into_iter().flatten() {
            let parent = match task.parent() {
                Some(p) => Some(index[&Key::of(&p)?.hex()]),
                None => None,
            };
            let i = nodes.len();
            if let Some(p) = parent {
                nodes[p].children.push(i);
            }
            index.insert(key.hex(), i);
            nodes.push(Node {
                key,
                task,
                parent,
                children: Vec::new(),
            });
        }
        Ok(Graph { nodes })
    }

    /// Expected seconds of every node: its recorded cost in `table`, else the median of the
    /// recorded ones (1 s when none is recorded). Also how many nodes had a recorded cost.
    pub fn expected(&self, table: Option<&CostTable>) -> (Vec<f64>, usize) {
        let known: Vec<Option<f64>> = match table {
            Some(t) => {
                let look = t.lookup();
                self.nodes
                    .iter()
                    .map(|n| look(&n.key.hex(), &n.task.label()))
                    .collect()
            }
            None => vec![None; self.nodes.len()],
        };
        let mut recorded: Vec<f64> = known.iter().flatten().copied().collect();
        recorded.sort_by(f64::total_cmp);
        let fallback = recorded.get(recorded.len() / 2).copied().unwrap_or(1.0);
        let found = recorded.len();
        (known.iter().map(|k| k.unwrap_or(fallback)).collect(), found)
    }

    /// The level of every node of `include` (`None` for the others): 0 for a node whose parent
    /// is not included (there is none, or its result exists already), else 1 + its parent's.
    /// The nodes of one level depend only on nodes of lower levels.
    pub fn levels(&self, include: &[bool]) -> Vec<Option<usize>> {
        let mut level: Vec<Option<usize>> = vec![None; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            if include[i] {
                level[i] = Some(match node.parent {
                    Some(p) if include[p] => level[p].expect("parents come first") + 1,
                    _ => 0,
                });
            }
        }
        level
    }

    /// Bottom level of every node: its cost plus the longest chain of costs below it.
    pub fn bottom_levels(&self, cost: &[f64]) -> Vec<f64> {
        let mut b = cost.to_vec();
        for i in (0..self.nodes.len()).rev() {
            let below = self.nodes[i]
                .children
                .iter()
                .map(|&c| b[c])
                .fold(0.0, f64::max);
            b[i] = cost[i] + below;
        }
        b
    }

    /// The longest chain of dependent tasks, in the units of `cost`.
    pub fn critical_path(&self, cost: &[f64]) -> f64 {
        self.bottom_levels(cost).into_iter().fold(0.0, f64::max)
    }

    /// The nodes of the longest chain of dependent tasks, root first (the first of equal
    /// chains in graph order).
    pub fn critical_chain(&self, cost: &[f64]) -> Vec<usize> {
        let b = self.bottom_levels(cost);
        let best = |items: &mut dyn Iterator<Item = usize>| -> Option<usize> {
            let mut best: Option<usize> = None;
            for i in items {
                if best.is_none_or(|j| b[i] > b[j]) {
                    best = Some(i);
                }
            }
            best
        };
        let mut chain = Vec::new();
        let n = self.nodes.len();
        let mut next = best(&mut (0..n).filter(|&i| self.nodes[i].parent.is_none()));
        while let Some(i) = next {
            chain.push(i);
            next = best(&mut self.nodes[i].children.iter().copied());
        }
        chain
    }

    /// Wall time of the critical-path-first list schedule on `cores` (one task per core, each
    /// taking its `cost`).
    pub fn makespan(&self, cost: &[f64], cores: usize) -> f64 {
        let prio = self.bottom_levels(cost);
        let mut ready: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| self.nodes[i].parent.is_none())
            .collect();
        let mut running: Vec<(f64, usize)> = Vec::new();
        let mut now = 0.0;
        loop {
            while running.len() < cores.max(1) {
                let Some(j) = take_first(&mut ready, &prio) else {
                    break;
                };
                running.push((now + cost[j], j));
            }
            let Some(k) = (0..running.len()).min_by(|&a, &b| running[a].0.total_cmp(&running[b].0))
            else {
                return now;
            };
            let (t, j) = running.swap_remove(k);
            now = t;
            ready.extend(&self.nodes[j].children);
        }
    }

    /// Runs every node through `runner`'s cache on the current rayon pool's threads, each ready
    /// node critical path first by `expected` seconds.
    pub fn run(&self, runner: &Runner, expected: &[f64]) -> Result<Outcome, Error> {
        let t0 = Instant::now();
        let n = self.nodes.len();
        let prio = self.bottom_levels(expected);
        let state = Mutex::new(Sched {
            ready: (0..n).filter(|&i| self.nodes[i].parent.is_none()).collect(),
            running: 0,
            done: 0,
            outputs: vec![None; n],
            work: vec![None; n],
            error: None,
        });
        let wake = Condvar::new();
        let bar = bar(runner.progress(), expected);
        let workers = rayon::current_num_threads().min(n).max(1);
        for_each_isolated(workers, |_| loop {
            let mut s = state.lock().unwrap();
            let i = loop {
                if s.done == n || s.error.is_some() {
                    return;
                }
                if let Some(i) = take_first(&mut s.ready, &prio) {
                    break i;
                }
                s = wake.wait(s).unwrap();
            };
            s.running += 1;
            let parent = self.nodes[i]
                .parent
                .map(|p| s.outputs[p].clone().expect("parent done"));
            bar.set_prefix(format!("{}/{n} tasks done, {} running", s.done, s.running));
            drop(s);
            let node = &self.nodes[i];
            let work = Mutex::new(Cost::default());
            let result = runner.obtain(&node.key, &node.task, parent.as_deref(), &bar, &work);
            let mut s = state.lock().unwrap();
            s.running -= 1;
            match result {
                Ok((out, computed)) => {
                    s.outputs[i] = Some(Arc::new(out));
                    s.work[i] = computed.then(|| work.into_inner().unwrap());
                    s.ready.extend(&node.children);
                    s.done += 1;
                    bar.inc((expected[i] * 1e3) as u64);
                    bar.set_prefix(format!("{}/{n} tasks done, {} running", s.done, s.running));
                }
                Err(e) => s.error = Some(e),
            }
            wake.notify_all();
        })?;
        bar.finish_and_clear();
        let s = state.into_inner().unwrap();
        if let Some(e) = s.error {
            return Err(e);
        }
        let mut outputs = HashMap::new();
        let mut work = HashMap::new();
        for ((node, out), w) in self.nodes.iter().zip(s.outputs).zip(s.work) {
            outputs.insert(node.key.hex(), out.expect("every node done"));
            work.insert(node.key.hex(), w);
        }
        Ok(Outcome {
            outputs,
            work,
            corrupt: runner.corrupt(),
            wall_seconds: t0.elapsed().as_secs_f64(),
        })
    }
}

impl Outcome {
    /// The outputs of `tasks` (all in the graph), in order, and what they cost as a figure's
    /// [`Cost`]: the same data cost (summed in the same order) as [`Runner::run`] of `tasks`
    /// records, this run's counts and work of the figure's tasks, the whole run's wall time.
    pub fn of(&self, tasks: &[Task]) -> Result<(Vec<Arc<Output>>, Cost), Error> {
        let (levels, keys) = by_depth(tasks)?;
        let mut cost = Cost::default();
        let mut mine = HashMap::new();
        for (key, _) in levels.iter().flatten() {
            let hex = key.hex();
            mine.insert(hex.clone(), self.outputs[&hex].clone());
            match &self.work[&hex] {
                Some(w) => {
                    cost.computed += 1;
                    cost.solver_seconds += w.solver_seconds;
                    cost.iterations += w.iterations;
                    cost.evaluations += w.evaluations;
                    cost.factorizations += w.factorizations;
                }
                None => cost.cache_hits += 1,
            }
        }
        add_data_cost(&mut cost, &levels, &mine);
        cost.tasks = mine.len();
        cost.corrupt = self
            .corrupt
            .iter()
            .filter(|(k, _)| mine.contains_key(k))
            .cloned()
            .collect();
        cost.wall_seconds = self.wall_seconds;
        let outputs = keys.iter().map(|k| mine[&k.hex()].clone()).collect();
        Ok((outputs, cost))
    }
}

/// The scheduler's shared state.
struct Sched {
    ready: Vec<usize>,
    running: usize,
    done: usize,
    outputs: Vec<Option<Arc<Output>>>,
    work: Vec<Option<Cost>>,
    error: Option<Error>,
}

/// Removes and returns the ready node of highest priority (the lowest index among equals, so
/// the order is the same every run).
fn take_first(ready: &mut Vec<usize>, prio: &[f64]) -> Option<usize> {
    let k = (0..ready.len()).max_by(|&a, &b| {
        prio[ready[a]]
            .total_cmp(&prio[ready[b]])
            .then(ready[b].cmp(&ready[a]))
    })?;
    Some(ready.swap_remove(k))
}

/// A bar over the expected milliseconds of work (so its ETA comes from the recorded costs).
fn bar(progress: bool, expected: &[f64]) -> ProgressBar {
    if !progress {
        return ProgressBar::hidden();
    }
    let total: u64 = expected.iter().map(|s| (s * 1e3) as u64).sum();
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {prefix}, ETA {eta} {wide_msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    bar
}
