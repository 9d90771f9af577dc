//! From configurations to figures: [`config`] reads a figure's preset,
//! [`task`] describes and computes one unit of work and [`output`] holds what it produced,
//! [`runner`] obtains tasks through the content-addressed cache in parallel, [`plot`] holds the
//! shared plotting style, and [`figure`] is the harness every figure binary (`figures/*.rs`)
//! runs in; [`graph`] runs every figure's tasks as one graph, scheduled by the recorded task
//! [`costs`], on this machine or as Slurm jobs ([`slurm`]). Below the tasks: [`continuum`]
//! (the continuum predictions for a task's network) and [`stats`] (means and ratios of task
//! outputs).

pub mod config;
pub mod continuum;
pub mod costs;
pub mod figure;
pub mod graph;
pub mod output;
pub mod plan;
pub mod plot;
pub mod reproduce;
pub mod runner;
pub mod slurm;
pub mod stats;
pub mod task;
