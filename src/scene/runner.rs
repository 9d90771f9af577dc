//! Runs a figure's tasks: each task's result comes from the cache
//! (`data/`) when its key is there and is computed and stored otherwise; independent tasks run
//! in parallel, each on its own rayon pool ([`for_each_isolated`]), a progress bar shows tasks
//! done, the ETA and the strains reached.
//!
//! Parents (the tasks a sweep starts from) are run first, level by level, each distinct task
//! once: no worker ever waits for another, and a rerun after a kill finds every finished task
//! in the cache and computes only the rest. Results do not depend on the thread count (each
//! task is a deterministic function of its description).

use super::output::{decode, encode, Output};
use super::task::Task;
use crate::error::Error;
use crate::io::cache::{Cache, Key, Outcome};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What running a figure's tasks cost.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Cost {
    /// Distinct tasks (parents included).
    pub tasks: usize,
    pub cache_hits: u64,
    pub computed: u64,
    /// Damaged entries found, recomputed and replaced: `(key, reason)`.
    pub corrupt: Vec<(String, String)>,
    /// Wall time of [`Runner::run`].
    pub wall_seconds: f64,
    /// Summed minimiser time, iterations, energy evaluations and factorisations of the tasks
    /// computed in this run (cached ones cost nothing now).
    pub solver_seconds: f64,
    /// Minimiser time recorded in every task result used, cached or computed: what the
    /// figure's data cost to make, also when a rerun finds all of it in the cache.
    pub data_solver_seconds: f64,
    /// Sparse factorisations recorded in every sweep used, cached or computed: the same cost
    /// independent of the machine and its load (recorded seconds include time the process
    /// waited for a core: 0.15-1.35 s per factorisation of one network size were recorded).
    #[serde(default)]
    pub data_factorizations: u64,
    pub iterations: u64,
    pub evaluations: u64,
    pub factorizations: u64,
}

pub struct Runner {
    cache: Cache,
    progress: bool,
}

impl Runner {
    /// A runner over the cache at `dir`; `progress` draws a bar on stderr (only on a terminal).
    pub fn new(dir: impl Into<std::path::PathBuf>, progress: bool) -> Result<Self, Error> {
        Ok(Runner {
            cache: Cache::open(dir)?,
            progress,
        })
    }

    /// The outputs of `tasks`, in order, and what they cost.
    pub fn run(&self, tasks: &[Task]) -> Result<(Vec<Arc<Output>>, Cost), Error> {
        let t0 = Instant::now();
        let before = self.cache.stats();
        let (levels, keys) = by_depth(tasks)?;
        let total: usize = levels.iter().map(Vec::len).sum();
        let bar = self.bar(total as u64);
        let done: Mutex<HashMap<String, Arc<Output>>> = Mutex::new(HashMap::new());
        let work = Mutex::new(Cost::default());
        for level in &levels {
            let results = for_each_isolated(level.len(), |i| {
                let (key, task) = &level[i];
                let parent = match task.parent() {
                    Some(p) => {
                        let k = Key::of(&p)?;
                        Some(done.lock().unwrap()[&k.hex()].clone())
                    }
                    None => None,
                };
                let (out, _) = self.obtain(key, task, parent.as_deref(), &bar, &work)?;
                done.lock().unwrap().insert(key.hex(), Arc::new(out));
                bar.inc(1);
                Ok(())
            })?;
            results.into_iter().collect::<Result<Vec<()>, Error>>()?;
        }
        bar.finish_and_clear();
        let done = done.into_inner().unwrap();
        let outputs = keys.iter().map(|k| done[&k.hex()].clone()).collect();
        let after = self.cache.stats();
        let mut cost = work.into_inner().unwrap();
        add_data_cost(&mut cost, &levels, &done);
        cost.tasks = total;
        cost.cache_hits = after.hits - before.hits;
        cost.computed = after.misses - before.misses;
        cost.corrupt = after.corrupt[before.corrupt.len()..].to_vec();
        cost.wall_seconds = t0.elapsed().as_secs_f64();
        Ok((outputs, cost))
    }

    /// The cached output of `task`, or computes and stores it (adding what that cost to
    /// `work`); whether it was computed.
    pub(super) fn obtain(
        &self,
        key: &Key,
        task: &Task,
        parent: Option<&Output>,
        bar: &ProgressBar,
        work: &Mutex<Cost>,
    ) -> Result<(Output, bool), Error> {
        let mut computed: Option<Output> = None;
        let (entry, outcome) = self.cache.get_or_compute(key, || {
            let label = task.label();
            let mut progress = |g: f64| bar.set_message(format!("{label}: gamma = {g:.4}"));
            let out = task
                .compute(parent, &mut progress)
                .map_err(|e| Error::Other(format!("task {} ({label}): {e}", &key.hex()[..12])))?;
            // The description goes into the Parquet metadata: a table says how it was made.
            let params = serde_json::to_value(task)
                .map_err(|e| Error::Other(format!("task description: {e}")))?;
            let files = encode(&out, &params)?;
            computed = Some(out);
            Ok(files)
        })?;
        if let Outcome::Hit = outcome {
            let out = decode(&entry).map_err(|e| {
                Error::Other(format!(
                    "cache entry {} passed its checksums but does not decode: {e}",
                    key.hex()
                ))
            })?;
            return Ok((out, false));
        }
        let out = computed.expect("computed on a miss");
        let seconds = recorded_seconds(&out);
        let mut w = work.lock().unwrap();
        w.solver_seconds += seconds;
        w.factorizations += recorded_factorizations(&out);
        let rows: Box<dyn Iterator<Item = &crate::protocol::sweep::SweepRow>> = match &out {
            Output::Sweep { rows, .. } => Box::new(rows.iter()),
            Output::Kick { result, .. } => Box::new(kick_rows(result)),
            Output::Hessian(_) | Output::Failed(_) => Box::new(std::iter::empty()),
        };
        for r in rows {
            w.iterations += r.iterations as u64;
            w.evaluations += r.evaluations as u64;
        }
        drop(w);
        Ok((out, true))
    }

    /// Damaged cache entries found (and replaced) so far: `(key, reason)`.
    pub(super) fn corrupt(&self) -> Vec<(String, String)> {
        self.cache.stats().corrupt
    }

    pub(super) fn progress(&self) -> bool {
        self.progress
    }

    fn bar(&self, total: u64) -> ProgressBar {
        if !self.progress {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} tasks, ETA {eta} {wide_msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(500));
        bar
    }
}

/// `f(0), .., f(n - 1)` on `min(n, threads)` workers taking items in order, each worker with a
/// rayon pool of its own (`threads / workers` threads; `threads` is the current pool's size).
///
/// Tasks do not share one pool: a rayon worker that waits inside a task steals other work
/// meanwhile, a whole other task among it, runs it nested and cannot return to the first
/// before that one ends. Every task waits so when it stores its result (polars writes the
/// Parquet table on its own pool; our worker blocks on it), and the model's parallel loops
/// wait on networks of more than 2 048 bonds. Seen in the paper runs with one shared pool: a
/// worker's stack held up to 20 finished Fig. 2(c) sweeps, each stalled in its Parquet write
/// below the next (gdb), and the Fig. 3(a) task `24c22475` (64 s alone) was not stored after
/// 23 minutes. Nothing is lost in throughput, but results reach the cache late and a killed run
/// loses them.
pub(super) fn for_each_isolated<T: Send>(
    n: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Result<Vec<T>, Error> {
    let threads = rayon::current_num_threads();
    let workers = threads.min(n).max(1);
    let inner = (threads / workers).max(1);
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(inner)
                        .build()
                        .map_err(|e| Error::Other(format!("task thread pool: {e}")))?;
                    pool.install(|| loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break;
                        }
                        let out = f(i);
                        *slots[i].lock().unwrap() = Some(out);
                    });
                    Ok::<(), Error>(())
                })
            })
            .collect();
        handles
            .into_iter()
            .try_for_each(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    })?;
    Ok(slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap()
                .expect("every item taken by a worker")
        })
        .collect())
}

/// Tasks by depth in the graph, parents first.
pub type Levels = Vec<Vec<(Key, Task)>>;

/// Distinct tasks of `tasks` and their ancestors by depth (parents first, each once, in order of
/// first appearance), and the key of every task of `tasks`.
pub fn by_depth(tasks: &[Task]) -> Result<(Levels, Vec<Key>), Error> {
    let mut levels: Vec<Vec<(Key, Task)>> = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    let keys = tasks
        .iter()
        .map(|t| add(t, &mut levels, &mut seen))
        .collect::<Result<_, _>>()?;
    Ok((levels, keys))
}

/// Registers `task` and its ancestors; returns its key.
fn add(
    task: &Task,
    levels: &mut Vec<Vec<(Key, Task)>>,
    seen: &mut HashMap<String, usize>,
) -> Result<Key, Error> {
    let key = Key::of(task)?;
    if seen.contains_key(&key.hex()) {
        return Ok(key);
    }
    let depth = match task.parent() {
        Some(p) => {
            let pk = add(&p, levels, seen)?;
            seen[&pk.hex()] + 1
        }
        None => 0,
    };
    if levels.len() <= depth {
        levels.resize_with(depth + 1, Vec::new);
    }
    levels[depth].push((key.clone(), task.clone()));
    seen.insert(key.hex(), depth);
    Ok(key)
}

/// Adds what the outputs of `levels` record having cost to make to `cost`, in task order, not
/// completion order, so that the sums are the same bits every run.
pub(super) fn add_data_cost(
    cost: &mut Cost,
    levels: &[Vec<(Key, Task)>],
    done: &HashMap<String, Arc<Output>>,
) {
    for (key, _) in levels.iter().flatten() {
        let out = &done[&key.hex()];
        cost.data_solver_seconds += recorded_seconds(out);
        cost.data_factorizations += recorded_factorizations(out);
    }
}

/// The factorisations an output records.
pub(super) fn recorded_factorizations(out: &Output) -> u64 {
    match out {
        Output::Sweep { rows, .. } => rows.iter().map(|r| r.factorizations as u64).sum(),
        Output::Hessian(t) => t.factorizations,
        Output::Kick { result, .. } => kick_rows(result).map(|r| r.factorizations as u64).sum(),
        Output::Failed(_) => 0,
    }
}

/// The minimiser time an output records having cost.
pub(super) fn recorded_seconds(out: &Output) -> f64 {
    match out {
        Output::Sweep { rows, .. } => rows.iter().map(|r| r.seconds).sum(),
        Output::Hessian(t) => t.seconds,
        Output::Kick { result, .. } => kick_rows(result).map(|r| r.seconds).sum(),
        Output::Failed(_) => 0.0,
    }
}

/// Every row a kick loop recorded a minimisation in.
fn kick_rows(
    k: &crate::protocol::kick::KickLoop,
) -> impl Iterator<Item = &crate::protocol::sweep::SweepRow> {
    k.up.iter().chain(&k.planar).chain(&k.escape).chain(&k.down)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isolated_tasks_each_get_a_pool_of_their_own() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        pool.install(|| {
            // Several tasks: one thread each, so none can steal another's work.
            let many = for_each_isolated(5, |i| (i, rayon::current_num_threads())).unwrap();
            assert_eq!(many, (0..5).map(|i| (i, 1)).collect::<Vec<_>>());
            // A single task keeps both threads for its own parallel loops.
            let one = for_each_isolated(1, |i| (i, rayon::current_num_threads())).unwrap();
            assert_eq!(one, vec![(0, 2)]);
            assert!(for_each_isolated(0, |i| i).unwrap().is_empty());
        });
    }

    #[test]
    fn a_task_storing_its_table_never_runs_another_inside_it() {
        // Writing Parquet waits on polars' pool, where a shared pool's worker steals and nests
        // other tasks: count the tasks on each thread's stack. (With the 16 items in one
        // shared 2-thread pool, `par_iter`, five trials nested them 9 to 13 deep.)
        thread_local!(static DEPTH: std::cell::Cell<usize> = const { std::cell::Cell::new(0) });
        #[derive(serde::Serialize)]
        struct Row {
            i: f64,
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let depths = pool.install(|| {
            for_each_isolated(16, |i| {
                let depth = DEPTH.with(|d| {
                    d.set(d.get() + 1);
                    d.get()
                });
                let rows: Vec<Row> = (0..100).map(|k| Row { i: (i * k) as f64 }).collect();
                crate::io::parquet::to_bytes(&rows, &serde_json::json!({})).unwrap();
                DEPTH.with(|d| d.set(d.get() - 1));
                depth
            })
            .unwrap()
        });
        assert_eq!(depths, vec![1; 16]);
    }
}
