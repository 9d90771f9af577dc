//! The subcommands of `wrinkling`, one module per group.

pub mod schedule;
