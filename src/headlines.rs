//! The headline numbers of every figure, as typed structs: a figure writes its struct into its
//! JSON (`headline`), `wrinkling verify` reads the same struct back, so a renamed key is a
//! compile error in the figure and a parse error (naming the key) in verify, never a claim
//! silently "not computed".
//!
//! Only what the claims read is typed; a figure's remaining plotting data sits in `extra`
//! (built with [`extra`]). Numbers that can be undefined (a fit of too few points, a mean over
//! nothing) are `Option` ([`finite`]): JSON has no NaN.

use crate::analysis::wrinkle_fit::FreeWave;
use crate::network::NetworkKind;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// `x` when it is a number, `None` for NaN and infinities (written as `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The `extra` fields of a headline from a `json!({ ... })` object literal (anything else
/// is no field at all).
pub fn extra(v: Value) -> Map<String, Value> {
    match v {
        Value::Object(m) => m,
        _ => Map::new(),
    }
}

/// Fig. 1: a random network at its snapshot strains.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Snapshots {
    pub snapshots: Vec<Snapshot>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One snapshot: the best x - y mode fitted to z, and what eq. (2) expects; the dominant wave
/// with its direction free, and the size of z without any mode.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Snapshot {
    pub gamma: f64,
    pub mode_n: u32,
    pub mode_eq2: u32,
    pub wavelength: f64,
    pub wavelength_eq2: f64,
    pub amplitude: f64,
    pub r2_minus: f64,
    pub r2_plus: f64,
    pub max_z_over_lambda: f64,
    /// The wave that explains most of `sum z^2` with its crest angle free.
    pub dominant: FreeWave,
    /// Root mean square of z over the free nodes (in L).
    pub rms_z: f64,
}

/// Fig. 2(a): critical shear against l_b, one family per network kind and density.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CriticalShear {
    pub families: Vec<Family>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// A family of networks of one kind at one density and cell.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Family {
    pub kind: NetworkKind,
    pub eta: f64,
    pub realisations: usize,
    /// Exponent of gamma_c ~ l_b^alpha (extrapolated thresholds) and its standard error.
    #[serde(deserialize_with = "required")]
    pub alpha: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub alpha_se: Option<f64>,
    /// (mean, spread) over realisations and l_b.
    #[serde(deserialize_with = "required")]
    pub ratio_to_eq1: (Option<f64>, Option<f64>),
    #[serde(deserialize_with = "required")]
    pub ratio_hessian_to_plate: (Option<f64>, Option<f64>),
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Fig. 2(b): hysteresis, preconditioning and the onset under random kicks.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Hysteresis {
    pub realisations: usize,
    /// Realisations configured (`realisations` of them swept up and down to the end).
    pub seeds: usize,
    pub onset: Vec<Onset>,
    pub preconditioned: Vec<Preconditioned>,
    /// Per strain, the paired difference up - down of E_wr/E_pl over the realisations.
    pub paired: Vec<Paired>,
    /// Per realisation, up - down of E_wr/E_pl at each strain: what `paired` summarises.
    pub differences: Vec<Vec<(f64, f64)>>,
    /// What was left out, and why.
    pub failed: Vec<String>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// The paired difference of two sweeps of the same realisations at one strain.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Paired {
    pub gamma: f64,
    /// Mean over realisations of up - down.
    pub mean: f64,
    /// Standard error of that mean (sample spread / sqrt(n); `None` for one realisation).
    #[serde(deserialize_with = "required")]
    pub se: Option<f64>,
    pub n: usize,
}

/// Onset sweeps under one kick size.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Onset {
    pub perturb: String,
    pub eps: f64,
    /// Per realisation (last flat, first wrinkled strain] over the plate threshold; the upper
    /// end is `None` when the sweep stayed flat over the whole grid.
    pub brackets_over_plate: Vec<(Option<f64>, Option<f64>)>,
}

/// Sweeps preconditioned at `gamma0`, against the randomly perturbed up-sweep.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Preconditioned {
    pub gamma0: f64,
    pub fraction_lower_than_up: f64,
    #[serde(deserialize_with = "required")]
    pub lower_at_highest_strain: Option<bool>,
    /// Per realisation, preconditioned - up of E_wr/E_pl at each common strain.
    pub differences: Vec<Vec<(f64, f64)>>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Fig. 2(c): E_wr/E_pl against strain per density.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct EnergyRatio {
    pub densities: Vec<Density>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One density's realisation-mean curve and its extremes.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Density {
    pub eta: f64,
    pub realisations: usize,
    /// Realisations configured (`realisations` of them in the curve).
    pub seeds: usize,
    /// Why each realisation left out was left out.
    pub failed: Vec<String>,
    /// Planar G over the affine formula at the smallest strain of the curve (0.01 in the paper
    /// preset, outside the linear regime).
    #[serde(deserialize_with = "required")]
    pub shear_modulus_ratio: Option<f64>,
    /// Planar G over the affine formula in the linear regime.
    #[serde(deserialize_with = "required")]
    pub linear_modulus: Option<LinearModulus>,
    #[serde(deserialize_with = "required")]
    pub max_gain: Option<f64>,
    /// Realisation spread of E_wr/E_pl at the strain of the maximal gain.
    #[serde(deserialize_with = "required")]
    pub max_gain_spread: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub gamma_of_max_gain: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub ratio_at_last_strain: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub gamma_last: Option<f64>,
    /// (gamma, mean, spread) of E_wr/E_pl.
    pub curve: Vec<(f64, f64, f64)>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// G of planar sweeps of small strains from the reference state, `2 E / (L_x L_y gamma^2)`, over
/// the affine formula with the realised density.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct LinearModulus {
    /// Smallest and largest strain of the sweeps.
    pub gamma: (f64, f64),
    pub realisations: usize,
    /// Mean over realisations of G / G_affine at the smallest strain, and its standard error.
    pub ratio: f64,
    #[serde(deserialize_with = "required")]
    pub se: Option<f64>,
    /// Mean over realisations of G(largest strain) / G(smallest) - 1: how far from linear.
    pub drift: f64,
    /// Mean over realisations of G of the affinely deformed, unrelaxed network at the smallest
    /// strain over the affine formula: what the formula misses without any relaxation.
    pub unrelaxed_ratio: f64,
}

/// Fig. 3(a): amplitudes of regular networks rescaled by xi.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CollapseRegular {
    pub curves_with_interior_maximum: usize,
    #[serde(deserialize_with = "required")]
    pub sqrt_gamma_t_max_mean: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub sqrt_gamma_t_max_spread: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub xi_range: (Option<f64>, Option<f64>),
    pub modes_within_one_of_eq2: usize,
    pub modes_total: usize,
    /// Every curve's maximum, read three ways.
    pub peaks: Vec<CurvePeaks>,
    /// Curves left out, and why.
    pub failed: Vec<String>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// The maximum of one curve of `A~/lambda` against `sqrt(gamma~)`, as the vertex of the parabola
/// through the largest sample and its neighbours, over three sets of points: the whole curve;
/// the run of consecutive states of one mode `n` that holds the largest sample (its mode
/// branch); the states of `n = 1`. Each is `None` where its largest sample is the first or
/// last of its points (for a branch: where the maximum is the mode jump itself).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CurvePeaks {
    pub eta_prime: f64,
    pub lb: f64,
    /// The mode and `xi` of the curve's largest sample.
    pub n_at_largest: u32,
    pub xi_at_largest: f64,
    #[serde(deserialize_with = "required")]
    pub overall: Option<f64>,
    /// Whether the whole curve's parabola runs through states of more than one mode.
    pub overall_spans_modes: bool,
    #[serde(deserialize_with = "required")]
    pub branch: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub n1: Option<f64>,
}

/// Fig. 3(b): amplitudes of preconditioned random networks.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CollapseRandom {
    pub max_relative_spread_between_gamma0: f64,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Supplement: bending over stretching energy, wrinkled against planar.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Crossover {
    pub densities: Vec<CrossoverDensity>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct CrossoverDensity {
    pub eta: f64,
    #[serde(deserialize_with = "required")]
    pub fraction_wrinkled_less_bending: Option<f64>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Fig. B: whether the wrinkled state outlives the planar state's instability on the way
/// down, i.e. whether both are minima in a window of strains (where a barrier would separate
/// them).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Barrier {
    pub realisations: Vec<Bistability>,
    /// Realisations configured (`realisations` of them measured).
    pub seeds: usize,
    /// What was left out, and why.
    pub failed: Vec<String>,
    /// Strain step of the reverse sweep: the resolution of every strain below.
    pub down_step: f64,
    /// Strain step of the up-sweep: the resolution of its onset.
    pub up_step: f64,
    /// A state is flat when its max|z| is at most this.
    pub flat_z: f64,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One realisation's reverse sweep against its planar state's exact threshold.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Bistability {
    pub seed: u64,
    /// The planar state's exact (Hessian) threshold: a minimum below, a saddle above.
    pub gamma_c: f64,
    /// First strain of the up-sweep out of plane (`None`: flat at every strain).
    #[serde(deserialize_with = "required")]
    pub first_wrinkled_up: Option<f64>,
    /// Lowest strain of the reverse sweep with an out-of-plane minimum (`None`: flat at
    /// every strain).
    #[serde(deserialize_with = "required")]
    pub lowest_wrinkled: Option<f64>,
    /// Highest strain of the reverse sweep where it is flat (`None`: out of plane down to its
    /// last strain).
    #[serde(deserialize_with = "required")]
    pub highest_flat: Option<f64>,
    /// `(gamma_c - lowest_wrinkled) / down_step`: how many grid steps below the planar
    /// state's instability the wrinkled state survives (negative: it flattens above it).
    #[serde(deserialize_with = "required")]
    pub window_steps: Option<f64>,
    /// Where the reverse sweep's `A^2`, linear just above its onset, extrapolates to zero,
    /// over `gamma_c`, and its standard error: 1 for a continuous (supercritical) onset.
    #[serde(deserialize_with = "required")]
    pub a2_zero_over_gamma_c: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub a2_zero_se: Option<f64>,
    /// The up-sweep's onset of wrinkling `gamma_c,r` by the wrinkle criterion of Fig. 2(b)
    /// (`A > 10 eps`, `R^2 >= 0.5`): its last flat and first wrinkled strain.
    #[serde(deserialize_with = "required")]
    pub up_last_flat: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub up_first_wrinkled: Option<f64>,
    /// The up-sweep's amplitude at its first wrinkled strain (L).
    #[serde(deserialize_with = "required")]
    pub onset_amplitude: Option<f64>,
    /// Lowest strain of the reverse sweep that the same criterion calls wrinkled.
    #[serde(deserialize_with = "required")]
    pub down_lowest_wrinkled: Option<f64>,
    /// The strains both sweeps visited at which the up-sweep is flat and the reverse sweep
    /// wrinkled (both by the criterion): wrinkles that persist below the onset.
    pub persists: Vec<Persisting>,
}

/// The reverse sweep's state at a strain where the up-sweep was flat.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub struct Persisting {
    pub gamma: f64,
    /// Its fitted amplitude and max|z| (L).
    pub amplitude: f64,
    pub max_z: f64,
    /// `E_up - E_down` (mu L): how much lower the reverse sweep's state lies.
    pub e_up_minus_down: f64,
}

/// figK_kick_scan: the onset and loop under kicks of minimisers judged by their force test,
/// per network family, per method, kick and tolerance.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct KickScan {
    pub families: Vec<KickFamily>,
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// Networks of one kind and density at one `l_b`, and every scan point run on them.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct KickFamily {
    pub label: String,
    pub kind: NetworkKind,
    pub eta: f64,
    pub lb: f64,
    /// Per realisation: its seed and its planar state's exact (Hessian) threshold, the unit
    /// of every strain below (`None` where the search failed).
    pub seeds: Vec<u64>,
    #[serde(deserialize_with = "required")]
    pub gamma_c: Vec<Option<f64>>,
    pub points: Vec<KickPoint>,
}

/// One minimiser, kick and force tolerance on every realisation of a family.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct KickPoint {
    /// `cg`, with its preconditioner (`none`, `jacobi`, `hessian`).
    pub solver: String,
    pub preconditioner: String,
    /// `affine` (the paper's protocol) or `planar` (flat states start from the planar minimum).
    pub flat_start: String,
    /// The minimiser of the wrinkled states and the reverse sweep, where another.
    #[serde(deserialize_with = "required")]
    pub wrinkled: Option<String>,
    pub kick: String,
    /// Kick amplitude in units of L.
    pub eps: f64,
    /// Force tolerance in units of mu, and the range of the tolerance actually applied,
    /// `max(ftol, 10 x round-off floor)`, over the minimisations of the up sweeps.
    pub ftol: f64,
    pub effective_tol: (f64, f64),
    /// Fraction of all minimisations of the point that met their tolerance.
    pub converged_fraction: f64,
    pub realisations: Vec<KickResult>,
}

/// One realisation's loop; strains over its `gamma_c`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct KickResult {
    pub seed: u64,
    /// First wrinkled strain of the up sweep (`gamma_{c,r} / gamma_c`), and the last flat one
    /// before it (0 where the first strain wrinkled); `None`: flat over the whole grid.
    #[serde(deserialize_with = "required")]
    pub onset: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub last_flat: Option<f64>,
    /// The highest strain of the up sweep (the grid's end where it stayed flat).
    pub top: f64,
    /// Every flat state of the up sweep met its tolerance, and so did the state the onset was
    /// read on: the onset (or its absence) is a measurement.
    pub measured: bool,
    /// Lowest strain of the reverse sweep that still carries a wrinkle of the size found at
    /// the onset (an amplitude of at least a tenth of the onset's; `None`: none, or no reverse
    /// sweep); the lowest one the wrinkle criterion still calls wrinkled, which counts
    /// remnants the force test leaves behind below the threshold; and whether every state of
    /// the reverse sweep met its tolerance.
    #[serde(deserialize_with = "required")]
    pub loop_low: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub remnant_low: Option<f64>,
    pub down_measured: bool,
    /// `1 - E_wr / E_pl` at the onset, the wrinkled state relaxed to the tolerance, against
    /// the converged planar state of the same strain; and at the up strains recorded after it
    /// (`None` where either state did not meet its tolerance).
    #[serde(deserialize_with = "required")]
    pub gain: Option<f64>,
    pub gains_after: Vec<Option<f64>>,
}

/// An `Option` field that must be present (as `null` when undefined): serde would otherwise
/// read a missing, e.g. renamed, key as `None`.
fn required<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    T::deserialize(d)
}

/// The headline of any figure, by the figure's file stem.
#[derive(Debug, Clone, PartialEq)]
pub enum Headline {
    Snapshots(Snapshots),
    CriticalShear(CriticalShear),
    Hysteresis(Hysteresis),
    EnergyRatio(EnergyRatio),
    CollapseRegular(CollapseRegular),
    CollapseRandom(CollapseRandom),
    Crossover(Crossover),
    Barrier(Barrier),
    KickScan(KickScan),
}

impl Headline {
    /// Parses the `headline` of figure `figure`'s JSON; `Err` names the figure and the problem
    /// (a missing or renamed key, a wrong type, an unknown figure).
    pub fn parse(figure: &str, v: &Value) -> Result<Self, String> {
        fn p<T: serde::de::DeserializeOwned>(figure: &str, v: &Value) -> Result<T, String> {
            T::deserialize(v).map_err(|e| format!("{figure} headline: {e}"))
        }
        Ok(match figure {
            "fig1_snapshots" => Headline::Snapshots(p(figure, v)?),
            "fig2a_critical_shear" => Headline::CriticalShear(p(figure, v)?),
            "fig2b_hysteresis" => Headline::Hysteresis(p(figure, v)?),
            "fig2c_energy_ratio" => Headline::EnergyRatio(p(figure, v)?),
            "fig3a_collapse_regular" => Headline::CollapseRegular(p(figure, v)?),
            "fig3b_collapse_random" => Headline::CollapseRandom(p(figure, v)?),
            "figS_crossover" => Headline::Crossover(p(figure, v)?),
            "figB_barrier" => Headline::Barrier(p(figure, v)?),
            "figK_kick_scan" => Headline::KickScan(p(figure, v)?),
            other => return Err(format!("no headline type for figure `{other}`")),
        })
    }
}

/// The paired difference `a - b` of curves of the same realisations (`a[i]`, `b[i]` of one
/// realisation, points matched by exact strain): per strain of the first realisation, the mean,
/// its standard error and the number of realisations that recorded it.
pub fn paired_difference(a: &[Vec<(f64, f64)>], b: &[Vec<(f64, f64)>]) -> Vec<Paired> {
    let Some(first) = a.first() else {
        return Vec::new();
    };
    first
        .iter()
        .filter_map(|&(gamma, _)| {
            let d: Vec<f64> = a
                .iter()
                .zip(b)
                .filter_map(|(x, y)| {
                    let u = x.iter().find(|p| p.0 == gamma)?.1;
                    let v = y.iter().find(|p| p.0 == gamma)?.1;
                    Some(u - v)
                })
                .collect();
            if d.is_empty() {
                return None;
            }
            let (mean, spread) = crate::scene::stats::mean_std(&d);
            let se = (d.len() >= 2).then(|| spread / (d.len() as f64).sqrt());
            Some(Paired {
                gamma,
                mean,
                se,
                n: d.len(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_difference_of_two_realisations() {
        let up = vec![vec![(0.1, 1.0), (0.2, 0.9)], vec![(0.1, 1.0), (0.2, 0.7)]];
        let down = vec![vec![(0.1, 1.0), (0.2, 0.8)], vec![(0.2, 0.8)]];
        let p = paired_difference(&up, &down);
        assert_eq!(p.len(), 2);
        // a strain no pair recorded is left out, not NaN
        assert_eq!(paired_difference(&up, &[vec![], vec![]]), vec![]);
        assert_eq!(
            (p[0].gamma, p[0].mean, p[0].se, p[0].n),
            (0.1, 0.0, None, 1)
        );
        // differences 0.1 and -0.1: mean 0, spread sqrt(0.02), se 0.1
        assert!(p[1].mean.abs() < 1e-12 && p[1].n == 2);
        assert!((p[1].se.unwrap() - 0.1).abs() < 1e-12, "{:?}", p[1]);
    }

    #[test]
    fn a_renamed_key_is_named_in_the_error() {
        let v = serde_json::json!({ "max_relative_spread": 0.5 });
        let e = Headline::parse("fig3b_collapse_random", &v).unwrap_err();
        assert!(e.contains("max_relative_spread_between_gamma0"), "{e}");
        assert!(Headline::parse("fig9", &v).is_err());
        // A missing optional number is an error too, not an undefined value.
        let v = serde_json::json!({ "densities": [{ "eta": 32.0 }] });
        let e = Headline::parse("figS_crossover", &v).unwrap_err();
        assert!(e.contains("fraction_wrinkled_less_bending"), "{e}");
    }
}
