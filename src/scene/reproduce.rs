//! Which figures a check recomputes from an empty cache within a budget: chosen by the
//! recorded task costs (never by a clock during the run), so that the selection is the same on
//! every machine and grows as the recorded costs fall.

use super::costs::CostTable;
use super::graph::Graph;
use super::task::Task;
use crate::error::Error;

/// The figures of `figures` (name, tasks) whose tasks, computed together from an empty cache on
/// `cores` cores, take at most `budget` seconds by the recorded costs of `table`: the figures
/// cheapest first (by their own expected wall time), each added while the union still fits. A
/// figure with a task the table does not record is left out (its cost is unknown).
pub fn within_budget<'a>(
    figures: &[(&'a str, Vec<Task>)],
    table: &CostTable,
    cores: usize,
    budget: f64,
) -> Result<Vec<&'a str>, Error> {
    let wall = |lists: &[&[Task]]| -> Result<Option<f64>, Error> {
        let graph = Graph::of(lists.iter().copied())?;
        let (expected, found) = graph.expected(Some(table));
        Ok((found == graph.nodes.len()).then(|| graph.makespan(&expected, cores)))
    };
    let mut own: Vec<(f64, usize)> = Vec::new();
    for (i, (_, tasks)) in figures.iter().enumerate() {
        if let Some(t) = wall(&[tasks.as_slice()])? {
            own.push((t, i));
        }
    }
    own.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut chosen: Vec<usize> = Vec::new();
    for (_, i) in own {
        let mut trial = chosen.clone();
        trial.push(i);
        let lists: Vec<&[Task]> = trial.iter().map(|&j| figures[j].1.as_slice()).collect();
        if wall(&lists)?.is_some_and(|t| t <= budget) {
            chosen = trial;
        }
    }
    chosen.sort_unstable();
    Ok(chosen.into_iter().map(|i| figures[i].0).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::cache::Key;
    use crate::scene::costs::TaskCost;
    use crate::scene::task::{HessianTask, NetworkSpec};

    fn task(lb: f64) -> Task {
        Task::Hessian(HessianTask {
            network: NetworkSpec::triangular(8, 1.0, 1.0),
            lb,
            search: crate::protocol::threshold::HessianSearch::around(1e-3),
        })
    }

    fn table(costs: &[(f64, f64)]) -> CostTable {
        CostTable {
            preset: "test".into(),
            model_version: crate::io::cache::MODEL_VERSION.into(),
            tasks: costs
                .iter()
                .map(|&(lb, seconds)| {
                    let t = task(lb);
                    TaskCost {
                        key: Key::of(&t).unwrap().hex(),
                        label: t.label(),
                        seconds,
                        factorizations: 0,
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn the_cheapest_figures_that_fit_together_are_chosen() {
        let figs = vec![
            ("dear", vec![task(3e-3)]),
            ("cheap", vec![task(1e-3)]),
            ("middle", vec![task(2e-3), task(1e-3)]),
            ("unknown", vec![task(4e-3)]),
        ];
        let t = table(&[(1e-3, 100.0), (2e-3, 200.0), (3e-3, 400.0)]);
        // One core: cheap (100), middle adds its own task only (shared one counted once: 300).
        assert_eq!(
            within_budget(&figs, &t, 1, 350.0).unwrap(),
            ["cheap", "middle"]
        );
        // Two cores: all three known ones run side by side in 400 s.
        assert_eq!(
            within_budget(&figs, &t, 2, 400.0).unwrap(),
            ["dear", "cheap", "middle"]
        );
        // A figure with an unrecorded task is never chosen; nothing fits 50 s.
        assert!(within_budget(&figs, &t, 2, 1e9)
            .unwrap()
            .iter()
            .all(|f| *f != "unknown"));
        assert!(within_budget(&figs, &t, 2, 50.0).unwrap().is_empty());
    }
}
