//! Small statistics of figure data: means and spreads over realisations, energy ratios of
//! matched sweeps.

use super::output::Output;
use crate::error::Error;
use crate::protocol::sweep::SweepRow;

/// Mean and sample standard deviation (0 for one value).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = crate::numerics::sum(v) / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var =
        crate::numerics::sum(&v.iter().map(|x| (x - m) * (x - m)).collect::<Vec<_>>()) / (n - 1.0);
    (m, var.sqrt())
}

/// `E_wr / E_pl` at every strain both sweeps recorded (matched by exact strain value).
pub fn energy_ratio(wrinkled: &[SweepRow], planar: &[SweepRow]) -> Result<Vec<(f64, f64)>, Error> {
    let mut out = Vec::new();
    for w in wrinkled {
        let p = planar
            .iter()
            .find(|p| p.gamma == w.gamma)
            .ok_or_else(|| Error::Other(format!("no planar row at gamma = {}", w.gamma)))?;
        out.push((w.gamma, w.e_total / p.e_total));
    }
    Ok(out)
}

/// Per strain of `curves[0]`, the mean and standard deviation of the curves' values there.
pub fn mean_curve(curves: &[Vec<(f64, f64)>]) -> Vec<(f64, f64, f64)> {
    let Some(first) = curves.first() else {
        return Vec::new();
    };
    first
        .iter()
        .enumerate()
        .map(|(i, &(g, _))| {
            let v: Vec<f64> = curves
                .iter()
                .filter_map(|c| c.get(i).map(|p| p.1))
                .collect();
            let (m, s) = mean_std(&v);
            (g, m, s)
        })
        .collect()
}

/// `Err` naming the strains at which the minimiser did not converge: a figure leaves such a
/// realisation out of its means and reports it, rather than averaging unrelaxed energies.
pub fn check_converged(rows: &[SweepRow]) -> Result<(), String> {
    let bad: Vec<String> = rows
        .iter()
        .filter(|r| !r.converged)
        .map(|r| format!("{} ({})", r.gamma, r.stop_reason))
        .collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!("not converged at gamma = {}", bad.join(", ")))
    }
}

/// The rows of sweep output `out` when its minimiser converged at every strain; else why not,
/// the sweep named `what` (`"wrinkled"`, `"up"`, ...).
pub fn converged<'a>(out: &'a Output, what: &str) -> Result<&'a [SweepRow], String> {
    let rows = out.rows().map_err(|e| format!("{what}: {e}"))?;
    check_converged(rows).map_err(|e| format!("{what} {e}"))?;
    Ok(rows)
}
