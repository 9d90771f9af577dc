//! The measurement of every claim, one module per figure: each reads its figure's typed
//! headline ([`crate::headlines`]) and measures the claims whose ids name that figure.

mod barrier;
mod collapse;
mod critical_shear;
mod crossover;
mod energy_ratio;
mod hysteresis;
mod snapshots;

pub use hysteresis::{sign_flip, SignFlip};

use super::claims::Claim;
use super::verdict::{Measured, Measurement};
use crate::headlines::Headline;

/// The measurement of claim `c` on its figure's headline `h`. `Err` says what is missing.
pub fn measure(c: &Claim, h: &Headline) -> Result<Measurement, String> {
    match h {
        Headline::Snapshots(h) => snapshots::measure(c, h),
        Headline::CriticalShear(h) => critical_shear::measure(c, h),
        Headline::Hysteresis(h) => hysteresis::measure(c, h),
        Headline::EnergyRatio(h) => energy_ratio::measure(c, h),
        Headline::CollapseRegular(h) => collapse::regular(c, h),
        Headline::CollapseRandom(h) => collapse::random(c, h),
        Headline::Crossover(h) => crossover::measure(c, h),
        Headline::Barrier(h) => barrier::measure(c, h),
        Headline::KickScan(h) => super::replay::measure(c, h),
    }
}

/// The error of a claim measured on a headline that does not hold it (the claims file is
/// checked against this when it is loaded, so only a hand-built claim meets it).
fn elsewhere(c: &Claim) -> String {
    format!("claim {} is not measured on {}", c.id, c.figure)
}

/// A measurement graded value by value, one value per item; `Err` (`no {what}`) when there
/// are no items.
fn each<T>(
    items: impl IntoIterator<Item = T>,
    what: &str,
    value: impl FnMut(T) -> Measured,
) -> Result<Measurement, String> {
    let v: Vec<Measured> = items.into_iter().map(value).collect();
    if v.is_empty() {
        Err(format!("no {what}"))
    } else {
        Ok(Measurement::values(v))
    }
}

/// Label and key of a density: `eta 47`, `eta47`.
fn eta_label(prefix: &str, eta: f64) -> (String, String) {
    (format!("{prefix} {eta}"), format!("eta{eta}"))
}
