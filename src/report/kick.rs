//! The published statements about the onset under random kicks graded on the kick scan
//! (figK_kick_scan): for every scan point (network family, minimiser, kick, force tolerance)
//! whether it shows the statement, by a rule written from the paper's sentence, so the report
//! says which points reproduce it, or that none does.
//!
//! Rules (strains over each network's own exact threshold `gamma_c`; a point's statement holds
//! only where every realisation's loop is a measurement, i.e. every state it is read on met its
//! force tolerance):
//! - later onset ("wrinkling sets in at larger shear angles gamma_c,r ... as large as two orders
//!   of magnitude"): every realisation wrinkles on the grid after a flat state above `gamma_c`,
//!   and its bracket (last flat, first wrinkled] reaches below 100: later, by at most two orders
//!   of magnitude (within the grid's resolution);
//! - larger kicks earlier ("gamma_c,r decreases for increased amplitudes"): per family, minimiser
//!   and tolerance, over the random kicks in ascending order, every realisation's first wrinkled
//!   strain never rises (a flat sweep counts as beyond the grid) and is lower at the largest
//!   kick than at the smallest;
//! - loop ("relaxing the wrinkled state to gamma < gamma_c,r, wrinkles persist"): every
//!   realisation that wrinkled still carries its wrinkle on the way down at a strain where its
//!   up sweep was flat (the lowest strain of the reverse sweep with at least a tenth of the
//!   onset's amplitude at or below its last flat one);
//! - gain ("the maximum relative energy gain is reached just above gamma_c,r and ranges from
//!   10% to 20%"): every realisation's gain at its onset lies in the claim's tolerance and is
//!   at least its gain at the strains recorded after the onset.

use super::verdict::sig;
use crate::headlines::{KickFamily, KickPoint, KickResult, KickScan};
use crate::network::NetworkKind;

/// Which statement.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statement {
    Later,
    LargerKickEarlier,
    Loop,
    Gain,
}

/// One scan point's (or, for [`Statement::LargerKickEarlier`], one kick series') reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Reading {
    pub family: String,
    pub kind: NetworkKind,
    /// The minimiser, kick and tolerance (the kicks of a series for larger-kick-earlier).
    pub method: String,
    /// What was measured, in words and numbers.
    pub value: String,
    /// Whether the statement holds there; `None`: not a measurement (a state did not meet its
    /// tolerance) or no data for the statement (no onset, no reverse sweep).
    pub holds: Option<bool>,
}

/// The minimiser of a point in words: `CG`, `CG + Hessian preconditioner, planar start`.
pub fn minimiser(p: &KickPoint) -> String {
    let mut s = match p.preconditioner.as_str() {
        "none" => "CG".to_string(),
        other => format!("CG + {other} preconditioner"),
    };
    if p.flat_start == "planar" {
        s.push_str(", flat states from the planar minimum");
    }
    s
}

fn method(p: &KickPoint) -> String {
    format!("{}, kick {}, ftol {:e}", minimiser(p), p.kick, p.ftol)
}

/// A scan point in a few words: `CG eps 1e-10 ftol 1e-8`, `CG+hessian ...`, `CG (planar
/// start) ...`.
pub fn short(r: &Reading) -> String {
    r.method
        .replace(", flat states from the planar minimum", " (planar start)")
        .replace(" + hessian preconditioner", "+Hessian")
        .replace(" + jacobi preconditioner", "+Jacobi")
        .replace(", kick random:", " eps ")
        .replace(", kick sine:", " sine ")
        .replace(", ftol", " ftol")
}

/// A realisation's onset bracket `(last flat, first wrinkled]`, or how far it stayed flat.
fn bracket(x: &KickResult) -> String {
    match (x.last_flat, x.onset) {
        (Some(a), Some(b)) => format!("({}, {}]", sig(a), sig(b)),
        _ => format!("flat to {}", sig(x.top)),
    }
}

fn is_random(p: &KickPoint) -> bool {
    p.kick.starts_with("random")
}

/// Every reading of `statement` on `h`; `gain_tol` is the published gain's band.
pub fn read(statement: Statement, h: &KickScan, gain_tol: [f64; 2]) -> Vec<Reading> {
    let mut out = Vec::new();
    for f in &h.families {
        match statement {
            Statement::LargerKickEarlier => out.extend(series(f)),
            _ => {
                for p in f.points.iter().filter(|p| is_random(p)) {
                    out.push(point(statement, f, p, gain_tol));
                }
            }
        }
    }
    out
}

fn point(statement: Statement, f: &KickFamily, p: &KickPoint, gain_tol: [f64; 2]) -> Reading {
    let r = &p.realisations;
    let measured = !r.is_empty() && r.iter().all(|x| x.measured);
    let (value, holds) = match statement {
        Statement::Later => {
            let v: Vec<String> = r.iter().map(bracket).collect();
            let ok = r.iter().all(|x| match (x.last_flat, x.onset) {
                (Some(a), Some(_)) => (1.0..100.0).contains(&a),
                _ => false,
            });
            (
                format!("gamma_c,r / gamma_c in {}", v.join(", ")),
                measured.then_some(ok),
            )
        }
        Statement::Loop => {
            let wrinkled: Vec<_> = r.iter().filter(|x| x.onset.is_some()).collect();
            let v: Vec<String> = wrinkled
                .iter()
                .map(|x| match x.loop_low {
                    Some(l) => format!(
                        "up flat to {}, down wrinkled to {}",
                        sig(x.last_flat.unwrap_or(0.0)),
                        sig(l)
                    ),
                    None => format!(
                        "up flat to {}, down flat at once",
                        sig(x.last_flat.unwrap_or(0.0))
                    ),
                })
                .collect();
            let ok = wrinkled.iter().all(|x| match (x.loop_low, x.last_flat) {
                (Some(l), Some(a)) => l <= a,
                _ => false,
            });
            let all_measured = wrinkled.iter().all(|x| x.measured && x.down_measured);
            let holds = (!wrinkled.is_empty() && all_measured).then_some(ok);
            let value = if wrinkled.is_empty() {
                "no realisation wrinkled on the grid: no loop to read".into()
            } else {
                format!("(strains / gamma_c) {}", v.join("; "))
            };
            (value, holds)
        }
        Statement::Gain => {
            let v: Vec<String> = r
                .iter()
                .map(|x| match x.gain {
                    Some(g) => format!(
                        "{} at {} gamma_c (after: {})",
                        sig(g),
                        sig(x.onset.unwrap_or(f64::NAN)),
                        x.gains_after
                            .iter()
                            .map(|a| a.map_or("?".into(), sig))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    None => "no gain (no onset, or a state off its tolerance)".into(),
                })
                .collect();
            let ok = r.iter().all(|x| match x.gain {
                Some(g) => {
                    g >= gain_tol[0]
                        && g <= gain_tol[1]
                        && x.gains_after.iter().all(|a| a.is_some_and(|a| a <= g))
                }
                None => false,
            });
            let any = r.iter().any(|x| x.gain.is_some());
            (
                format!("gain at the onset {}", v.join("; ")),
                (measured && any).then_some(ok),
            )
        }
        Statement::LargerKickEarlier => unreachable!("read per series"),
    };
    Reading {
        family: f.label.clone(),
        kind: f.kind,
        method: method(p),
        value,
        holds,
    }
}

/// The larger-kick-earlier readings of family `f`: one per minimiser and tolerance with at
/// least two random kicks.
fn series(f: &KickFamily) -> Vec<Reading> {
    let mut keys: Vec<(String, u64)> = Vec::new();
    for p in f.points.iter().filter(|p| is_random(p)) {
        let k = (minimiser(p), p.ftol.to_bits());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .filter_map(|(m, ftol)| {
            let mut pts: Vec<&KickPoint> = f
                .points
                .iter()
                .filter(|p| is_random(p) && minimiser(p) == m && p.ftol.to_bits() == ftol)
                .collect();
            if pts.len() < 2 {
                return None;
            }
            pts.sort_by(|a, b| a.eps.total_cmp(&b.eps));
            let n = pts[0].realisations.len();
            let measured = pts
                .iter()
                .all(|p| p.realisations.len() == n && p.realisations.iter().all(|x| x.measured));
            // First wrinkled strain, a flat sweep counting as beyond the grid.
            let first = |p: &KickPoint, i: usize| p.realisations[i].onset.unwrap_or(f64::INFINITY);
            let ok = (0..n).all(|i| {
                pts.windows(2).all(|w| first(w[1], i) <= first(w[0], i))
                    && first(pts[pts.len() - 1], i) < first(pts[0], i)
            });
            let value = pts
                .iter()
                .map(|p| {
                    let v: Vec<String> = p
                        .realisations
                        .iter()
                        .map(|x| x.onset.map_or(format!("flat to {}", sig(x.top)), sig))
                        .collect();
                    format!("eps {:e}: {}", p.eps, v.join(", "))
                })
                .collect::<Vec<_>>()
                .join("; ");
            Some(Reading {
                family: f.label.clone(),
                kind: f.kind,
                method: format!("{m}, ftol {:e}", f64::from_bits(ftol)),
                value: format!("gamma_c,r / gamma_c by kick: {value}"),
                holds: (measured && n > 0).then_some(ok),
            })
        })
        .collect()
}

/// The scan as a Markdown table: one row per scan point, what it measured and which of the
/// statements it shows (yes, no, or `-` where it is not a measurement or has no data; the
/// statements are read on random kicks only).
pub fn table(h: &KickScan, gain_tol: [f64; 2]) -> String {
    let mark = |r: Option<bool>| match r {
        Some(true) => "yes",
        Some(false) => "no",
        None => "-",
    };
    let mut s = String::from(
        "| network | minimiser | kick | ftol (applied), mu | converged | gamma_c,r / gamma_c (bracket) | later | reverse sweep: wrinkle kept down to / gamma_c | loop | gain at the onset | gain |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for f in &h.families {
        for p in &f.points {
            let onsets: Vec<String> = p.realisations.iter().map(bracket).collect();
            let lows: Vec<String> = p
                .realisations
                .iter()
                .filter(|x| x.onset.is_some())
                .map(|x| x.loop_low.map_or("flat at once".into(), sig))
                .collect();
            let gains: Vec<String> = p
                .realisations
                .iter()
                .filter_map(|x| x.gain.map(sig))
                .collect();
            let (later, lp, gain) = if is_random(p) {
                (
                    point(Statement::Later, f, p, gain_tol).holds,
                    point(Statement::Loop, f, p, gain_tol).holds,
                    point(Statement::Gain, f, p, gain_tol).holds,
                )
            } else {
                (None, None, None)
            };
            s += &format!(
                "| {} | {} | {} | {:e} ({} .. {}) | {:.0}% | {} | {} | {} | {} | {} | {} |\n",
                f.label,
                minimiser(p),
                p.kick,
                p.ftol,
                sig(p.effective_tol.0),
                sig(p.effective_tol.1),
                100.0 * p.converged_fraction,
                onsets.join(", "),
                mark(later),
                if lows.is_empty() {
                    "-".into()
                } else {
                    lows.join(", ")
                },
                mark(lp),
                if gains.is_empty() {
                    "-".into()
                } else {
                    gains.join(", ")
                },
                mark(gain),
            );
        }
    }
    let series: Vec<String> = h
        .families
        .iter()
        .flat_map(series)
        .map(|r| {
            format!(
                "- {}, {}: {} ({})",
                r.family,
                r.method,
                r.value,
                match r.holds {
                    Some(true) => "larger kicks earlier",
                    Some(false) => "not larger kicks earlier",
                    None => "not a measurement",
                }
            )
        })
        .collect();
    if !series.is_empty() {
        s += "\nLarger kicks earlier, per minimiser and tolerance:\n\n";
        s += &series.join("\n");
        s += "\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(
        last_flat: Option<f64>,
        onset: Option<f64>,
        low: Option<f64>,
        gain: Option<f64>,
    ) -> KickResult {
        KickResult {
            seed: 1,
            onset,
            last_flat,
            top: 256.0,
            measured: true,
            loop_low: low,
            remnant_low: low,
            down_measured: true,
            gain,
            gains_after: vec![gain.map(|g| g - 0.01)],
        }
    }

    fn point(kick: &str, eps: f64, r: Vec<KickResult>) -> KickPoint {
        KickPoint {
            solver: "cg".into(),
            preconditioner: "none".into(),
            flat_start: "affine".into(),
            wrinkled: None,
            kick: kick.into(),
            eps,
            ftol: 1e-8,
            effective_tol: (1e-8, 1e-8),
            converged_fraction: 1.0,
            realisations: r,
        }
    }

    fn scan(points: Vec<KickPoint>) -> KickScan {
        KickScan {
            families: vec![KickFamily {
                label: "f".into(),
                kind: NetworkKind::Random,
                eta: 47.0,
                lb: 2.5e-3,
                seeds: vec![1],
                gamma_c: vec![Some(1e-3)],
                points,
            }],
            extra: Default::default(),
        }
    }

    #[test]
    fn later_needs_a_flat_state_above_the_threshold_and_at_most_two_decades() {
        let h = scan(vec![
            point(
                "random:1e-10",
                1e-10,
                vec![result(Some(8.0), Some(11.3), Some(1.1), Some(0.15))],
            ),
            point(
                "random:1e-8",
                1e-8,
                vec![result(Some(0.8), Some(1.2), Some(1.0), Some(0.02))],
            ),
            point("random:1e-6", 1e-6, vec![result(None, None, None, None)]),
            point(
                "sine:1e-6",
                1e-6,
                vec![result(Some(0.8), Some(1.2), None, None)],
            ),
        ]);
        let r = read(Statement::Later, &h, [0.09, 0.21]);
        assert_eq!(r.len(), 3, "sine kicks are not read");
        assert_eq!(
            r.iter().map(|x| x.holds).collect::<Vec<_>>(),
            [Some(true), Some(false), Some(false)]
        );
        let l = read(Statement::Loop, &h, [0.09, 0.21]);
        // Wrinkled on the way down below its last flat strain (1.1 <= 8); at 1.0 vs 0.8 not.
        assert_eq!(
            l.iter().map(|x| x.holds).collect::<Vec<_>>(),
            [Some(true), Some(false), None]
        );
        let g = read(Statement::Gain, &h, [0.09, 0.21]);
        assert_eq!(
            g.iter().map(|x| x.holds).collect::<Vec<_>>(),
            [Some(true), Some(false), None]
        );
        // Onsets 11.3, 1.2, flat: not monotone (flat at the largest kick is later).
        let k = read(Statement::LargerKickEarlier, &h, [0.09, 0.21]);
        assert_eq!(k.len(), 1);
        assert_eq!(k[0].holds, Some(false));
    }

    #[test]
    fn larger_kicks_earlier_means_never_later_and_earlier_at_the_ends() {
        let h = scan(vec![
            point("random:1e-10", 1e-10, vec![result(None, None, None, None)]),
            point(
                "random:1e-8",
                1e-8,
                vec![result(Some(8.0), Some(11.3), None, None)],
            ),
            point(
                "random:1e-6",
                1e-6,
                vec![result(Some(8.0), Some(11.3), None, None)],
            ),
        ]);
        let k = read(Statement::LargerKickEarlier, &h, [0.0, 1.0]);
        assert_eq!(k[0].holds, Some(true), "{:?}", k[0]);
        let mut unmeasured = h.clone();
        unmeasured.families[0].points[1].realisations[0].measured = false;
        assert_eq!(
            read(Statement::LargerKickEarlier, &unmeasured, [0.0, 1.0])[0].holds,
            None
        );
    }
}
