//! The claims measured again on the replay of the paper's minimiser, the kick scan
//! (figK_kick_scan): each published statement about the onset under random kicks is read on
//! every scan point by the rules of [`super::kick`], and the claim says which points
//! (minimiser, kick, force tolerance, network family) reproduce it, or that none does.
//!
//! Which networks a statement needs is the paper's: the later onset "in both regular and
//! random networks" (a reproducing point in each), the loop and the 10-20% gain "in random
//! networks" (a random point), larger kicks earlier in any family.

use super::claims::{Claim, ClaimId};
use super::kick::{read, short, Reading, Statement};
use super::verdict::{holds, Measurement, Outcome};
use crate::headlines::KickScan;
use crate::network::NetworkKind;
use std::collections::BTreeMap;

/// The measurement of replay claim `c` on the kick scan `h`.
pub fn measure(c: &Claim, h: &KickScan) -> Result<Measurement, String> {
    let tol = c.tolerance.unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let (statement, needs): (Statement, &[NetworkKind]) = match c.id {
        ClaimId::RandomLaterReplay => (
            Statement::Later,
            &[NetworkKind::Triangular, NetworkKind::Random],
        ),
        ClaimId::LargerKickEarlierReplay => (Statement::LargerKickEarlier, &[]),
        ClaimId::HysteresisReplay => (Statement::Loop, &[NetworkKind::Random]),
        ClaimId::MaxGainReplay => (Statement::Gain, &[NetworkKind::Random]),
        other => return Err(format!("claim {other} is not measured on the kick scan")),
    };
    let readings = read(statement, h, tol);
    if readings.iter().all(|r| r.holds.is_none()) {
        return Err(format!(
            "no scan point of the kick scan is a measurement for {} (every one has a state off \
             its tolerance, or no data)",
            c.id
        ));
    }
    let by = |kind: Option<NetworkKind>| -> Vec<&Reading> {
        readings
            .iter()
            .filter(|r| r.holds == Some(true) && kind.is_none_or(|k| r.kind == k))
            .collect()
    };
    let ok = if needs.is_empty() {
        !by(None).is_empty()
    } else {
        needs.iter().all(|&k| !by(Some(k)).is_empty())
    };
    let mut families: Vec<&str> = Vec::new();
    for r in &readings {
        if !families.contains(&r.family.as_str()) {
            families.push(&r.family);
        }
    }
    let shown: Vec<String> = families
        .iter()
        .map(|f| {
            let of: Vec<&Reading> = readings.iter().filter(|r| r.family == *f).collect();
            let yes: Vec<String> = of
                .iter()
                .filter(|r| r.holds == Some(true))
                .map(|r| short(r))
                .collect();
            let measured = of.iter().filter(|r| r.holds.is_some()).count();
            format!(
                "{f}: {} of {measured}{}",
                yes.len(),
                if yes.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", yes.join(", "))
                }
            )
        })
        .collect();
    let counted: Vec<&Reading> = readings.iter().filter(|r| r.holds.is_some()).collect();
    let text = format!(
        "scan points that show it, of those that are measurements: {} (every point's reading: the table under figK_kick_scan)",
        shown.join("; ")
    );
    let per_kind: Vec<String> = [NetworkKind::Triangular, NetworkKind::Random]
        .iter()
        .filter_map(|&k| {
            let of: Vec<&&Reading> = counted.iter().filter(|r| r.kind == k).collect();
            (!of.is_empty()).then(|| {
                format!(
                    "{}: {} of {} points",
                    match k {
                        NetworkKind::Triangular => "regular",
                        NetworkKind::Random => "random",
                    },
                    of.iter().filter(|r| r.holds == Some(true)).count(),
                    of.len()
                )
            })
        })
        .collect();
    Ok(Measurement {
        text,
        short: format!("shown by {}", per_kind.join(", ")),
        outcome: Outcome::Graded(holds(ok)),
        vars: BTreeMap::new(),
    })
}
