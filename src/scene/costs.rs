//! Recorded task costs: what each task of a preset took to compute when it last ran (minimiser
//! seconds and sparse factorisations, as its cached result records them), kept as a table
//! (`paper/task_costs/<preset>.json`) so that a run can be scheduled and planned before any of
//! it is in the cache.

use super::output::Output;
use super::runner::{recorded_factorizations, recorded_seconds};
use crate::error::Error;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The recorded cost of one task.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TaskCost {
    /// Cache key (hex).
    pub key: String,
    /// [`super::task::Task::label`], to find the task again after a model version changed
    /// every key.
    pub label: String,
    /// Minimiser seconds the result records.
    pub seconds: f64,
    /// Sparse factorisations the result records (0 for a Hessian threshold search).
    pub factorizations: u64,
}

impl TaskCost {
    pub fn of(key: &str, label: String, out: &Output) -> Self {
        TaskCost {
            key: key.into(),
            label,
            seconds: recorded_seconds(out),
            factorizations: recorded_factorizations(out),
        }
    }
}

/// The recorded costs of a preset's tasks, in graph order (parents first).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CostTable {
    pub preset: String,
    pub model_version: String,
    pub tasks: Vec<TaskCost>,
}

impl CostTable {
    /// The committed table of `preset`: `paper/task_costs/<preset>.json`.
    pub fn default_path(preset: &str) -> PathBuf {
        PathBuf::from(format!("paper/task_costs/{preset}.json"))
    }

    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
        serde_json::from_str(&text)
            .map_err(|e| Error::Config(format!("{}: not a cost table: {e}", path.display())))
    }

    pub fn write(&self, path: &Path) -> Result<(), Error> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))?;
        }
        crate::io::write_json_atomic(path, self)
    }

    /// Looks tasks up by key, then by label where the label is unique in the table.
    pub fn lookup(&self) -> impl Fn(&str, &str) -> Option<f64> + '_ {
        let by_key: HashMap<&str, f64> = self
            .tasks
            .iter()
            .map(|t| (t.key.as_str(), t.seconds))
            .collect();
        let mut by_label: HashMap<&str, Option<f64>> = HashMap::new();
        for t in &self.tasks {
            by_label
                .entry(t.label.as_str())
                .and_modify(|s| *s = None)
                .or_insert(Some(t.seconds));
        }
        move |key, label| {
            by_key
                .get(key)
                .copied()
                .or_else(|| by_label.get(label).copied().flatten())
        }
    }
}
