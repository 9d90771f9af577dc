//! Supplement: where the wrinkled network bends less than the planar one, per density.

use super::{each, elsewhere, eta_label};
use crate::headlines::Crossover;
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{Measured, Measurement};

pub fn measure(c: &Claim, h: &Crossover) -> Result<Measurement, String> {
    match c.id {
        ClaimId::StretchingDominated => each(&h.densities, "densities", |d| {
            let (label, key) = eta_label("eta", d.eta);
            Measured {
                label,
                key,
                value: d.fraction_wrinkled_less_bending,
                uncertainty: None,
            }
        }),
        _ => Err(elsewhere(c)),
    }
}
