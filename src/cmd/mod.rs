//! The subcommands of `wrinkling`, one module per command (or group of commands), and the
//! mapping of their errors to exit codes.

pub mod args;
pub mod cache;
pub mod network;
pub mod relax;
pub mod run_tasks;
pub mod schedule;
pub mod slurm;
pub mod sweep;
pub mod threshold;
pub mod verify;

use wrinkling::Error;

/// A failure and the exit code it maps to.
pub struct Failure {
    pub code: u8,
    pub error: anyhow::Error,
}

/// Bad input (a parameter, a file, a configuration) and a scheduler that refused the work
/// exit with code 2; every other failure with code 1.
fn code_of(e: &Error) -> u8 {
    match e {
        Error::Invalid { .. } | Error::Read { .. } | Error::Config(_) | Error::Scheduler(_) => 2,
        _ => 1,
    }
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure {
            code: code_of(&e),
            error: e.into(),
        }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Self {
        let code = error.downcast_ref::<Error>().map_or(1, code_of);
        Failure { code, error }
    }
}
