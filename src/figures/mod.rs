//! The paper's figures: each module says which tasks its figure needs and how to draw their
//! results ([`crate::scene::figure::Figure`]); the binaries `figures/<name>.rs` run one each, and
//! [`ALL`] lists them for running every figure's tasks together.

pub mod fig1_snapshots;
pub mod fig2a_critical_shear;
pub mod fig2b_hysteresis;
pub mod fig2c_energy_ratio;
pub mod fig3a_collapse_regular;
pub mod fig3b_collapse_random;
// Named after its file stem and binary, as the paper's supplement figure.
#[allow(non_snake_case)]
pub mod figS_crossover;
// Named after its file stem and binary, as figS_crossover.
#[allow(non_snake_case)]
pub mod figB_barrier;
// Named after its file stem and binary, as figS_crossover.
#[allow(non_snake_case)]
pub mod figK_kick_scan;

use crate::error::Error;
use crate::scene::figure::{self, Figure, Record};
use crate::scene::output::Output;
use crate::scene::runner::Cost;
use crate::scene::task::Task;
use std::path::Path;
use std::sync::Arc;

/// One figure, its type erased: its name, what it shows, its task list and its drawing.
pub struct Entry {
    /// File stem, also the name of its binary and of its configuration `figures/<name>.toml`.
    pub name: &'static str,
    /// What it shows, in a few words (the line `wrinkling figures` prints for it).
    pub title: &'static str,
    /// The tasks of the figure from its configuration file and preset ([`figure::tasks`]).
    pub tasks: fn(config: &Path, preset: &str) -> Result<Vec<Task>, Error>,
    /// Draws the figure from its tasks' outputs into a directory ([`figure::draw`]).
    pub draw: Draw,
}

/// Draws a figure: configuration, preset, its tasks' outputs, their cost, output directory.
pub type Draw = fn(&Path, &str, &[Arc<Output>], &Cost, &Path) -> Result<Record, Error>;

const fn entry<F: Figure>(title: &'static str) -> Entry {
    Entry {
        name: F::NAME,
        title,
        tasks: figure::tasks::<F>,
        draw: figure::draw::<F>,
    }
}

/// Every figure of the paper, in the paper's order, then the search for the barrier behind
/// hysteresis and the onset under kicks of minimisers judged by their force test.
pub const ALL: &[Entry] = &[
    entry::<fig1_snapshots::Fig>("a random network wrinkled at two strains"),
    entry::<fig2a_critical_shear::Fig>("critical shear against l_b, random and triangular"),
    entry::<fig2b_hysteresis::Fig>("E_wr/E_pl swept up and down, preconditioned, kicked"),
    entry::<fig2c_energy_ratio::Fig>("E_wr/E_pl against strain for four densities"),
    entry::<fig3a_collapse_regular::Fig>("amplitude collapse of triangular networks"),
    entry::<fig3b_collapse_random::Fig>("amplitudes of preconditioned random networks"),
    entry::<figS_crossover::Fig>("bending over stretching energy, wrinkled and planar"),
    // Not a figure of the paper: the barrier its explanation of hysteresis needs.
    entry::<figB_barrier::Fig>("reverse sweeps near the exact threshold"),
    // Not a figure of the paper: the onset under kicks of minimisers judged by their force test.
    entry::<figK_kick_scan::Fig>("onset and loop under kicks, CG run to its force tolerance"),
];

/// The figure named `name`.
pub fn find(name: &str) -> Option<&'static Entry> {
    ALL.iter().find(|e| e.name == name)
}

/// `main` of the binary of figure `F`: runs it ([`figure::run`]) and prints one line
/// ([`figure::summary`]); an error is one line, exit code 2 for bad input.
pub fn main<F: Figure>() -> std::process::ExitCode {
    use clap::Parser;
    let args = figure::FigureArgs::parse();
    match figure::run::<F>(&args) {
        Ok(Some((record, out))) => {
            let title = find(F::NAME).map_or("", |e| e.title);
            println!("{}", figure::summary(title, &record, &out));
            std::process::ExitCode::SUCCESS
        }
        Ok(None) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(match e {
                Error::Invalid { .. } | Error::Read { .. } | Error::Config(_) => 2,
                _ => 1,
            })
        }
    }
}
