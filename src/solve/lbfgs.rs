//! Placeholder until issue #3 lands this solver.

use super::{Problem, Report, Settings};

pub fn minimize(_p: &mut dyn Problem, _x: &mut [f64], _settings: &Settings) -> Report {
    todo!("solver lbfgs is being written")
}
