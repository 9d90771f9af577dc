//! Fig. 2(a): exponents and threshold ratios, one value per family of the claim's kind.

use super::{each, elsewhere, eta_label};
use crate::headlines::{CriticalShear, Family};
use crate::network::NetworkKind;
use crate::report::claims::{Claim, ClaimId};
use crate::report::verdict::{Measured, Measurement};

pub fn measure(c: &Claim, h: &CriticalShear) -> Result<Measurement, String> {
    let triangular = |f: &&Family| f.kind == NetworkKind::Triangular;
    let random = |f: &&Family| f.kind == NetworkKind::Random;
    let value = |prefix: &str, f: &Family, (value, uncertainty)| {
        let (label, key) = eta_label(prefix, f.eta);
        Measured {
            label,
            key,
            value,
            uncertainty,
        }
    };
    let fams = h.families.iter();
    match c.id {
        ClaimId::AlphaRandom => each(fams.filter(random), "families", |f| {
            value("eta", f, (f.alpha, f.alpha_se))
        }),
        ClaimId::AlphaRegular | ClaimId::AlphaPlate => {
            each(fams.filter(triangular), "families", |f| {
                value("eta", f, (f.alpha, f.alpha_se))
            })
        }
        ClaimId::RegularEq1 => each(fams.filter(triangular), "triangular families", |f| {
            value("eta'", f, (f.ratio_to_eq1.0, None))
        }),
        ClaimId::ExactVsPlate => each(fams.filter(triangular), "triangular families", |f| {
            value("eta'", f, (f.ratio_hessian_to_plate.0, None))
        }),
        _ => Err(elsewhere(c)),
    }
}
