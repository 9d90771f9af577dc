//! Errors that name the offending parameter and the rule it broke. At the crate root: every
//! layer returns them.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter outside its domain: `--lb must be finite and > 0 (got -1)`.
    #[error("{name} {rule} (got {value})")]
    Invalid {
        name: String,
        value: String,
        rule: String,
    },
    #[error("cannot read {path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },
    /// A configuration file that does not parse or names an unknown key or preset.
    #[error("{0}")]
    Config(String),
    /// A network (read from a file or built) that breaks a structural rule.
    #[error("network {what}")]
    Network { what: String },
    /// A sparse matrix without a stored diagonal entry where an eigenvalue solve needs one.
    #[error("matrix has no stored diagonal entry in column {column}")]
    NoDiagonal { column: usize },
    #[error("matrix diagonal is zero or non-finite")]
    BadDiagonal,
    #[error("no positive definite shift found for the eigenvalue solve")]
    NoDefiniteShift,
    /// A sweep whose minimum has a bond collapsed below the guard ratio: the states past it
    /// are not physical.
    #[error(
        "a bond collapsed to {ratio:.1e} of its rest length at gamma = {gamma} (max force \
         {max_force:.1e}); the states past it are not physical"
    )]
    Collapsed {
        ratio: f64,
        gamma: f64,
        max_force: f64,
    },
    /// A stored result that does not decode (a cache payload file, a Parquet table): which
    /// file, and why. A cache entry with one is damaged, however its checksums look.
    #[error("{file}: {reason}")]
    Payload { file: String, reason: String },
    /// Rows that do not make a table (not a flat struct, a column of mixed types).
    #[error("table {0}")]
    Table(String),
    /// The output of a task that failed (a failure is a result too, cached like any other):
    /// its message. Figures leave such a task out and say so.
    #[error("the task failed: {0}")]
    TaskFailed(String),
    /// A task's output asked for what its kind does not hold (a threshold search's rows).
    #[error("a {task} task has no {what}")]
    WrongOutput {
        task: &'static str,
        what: &'static str,
    },
    /// A batch scheduler that is missing or refused the work (`sbatch` not on PATH, a
    /// submission it rejected); bad input like a wrong parameter.
    #[error("{0}")]
    Scheduler(String),
    #[error("{0}")]
    Other(String),
}

impl Error {
    pub fn invalid(name: &str, value: impl std::fmt::Display, rule: &str) -> Self {
        Error::Invalid {
            name: name.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }
    pub fn read(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::Read {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
    pub fn payload(file: impl std::fmt::Display, reason: impl std::fmt::Display) -> Self {
        Error::Payload {
            file: file.to_string(),
            reason: reason.to_string(),
        }
    }
    pub fn write(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Error::Write {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

/// `value` must be finite and strictly positive.
pub fn check_positive(name: &str, value: f64) -> Result<f64, Error> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be finite and > 0"))
    }
}

/// `value` must be finite.
pub fn check_finite(name: &str, value: f64) -> Result<f64, Error> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::invalid(name, value, "must be finite"))
    }
}
