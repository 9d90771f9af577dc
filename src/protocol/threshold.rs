//! Wrinkling thresholds (docs/model.md, "Observables" and "Checks of the model that need no fitting").
//!
//! Three estimates of the onset strain of one network:
//! - [`extrapolated`]: the paper's `gamma_c` — an upward sweep with the sine perturbation
//!   (`n = 1`) applied before every minimisation, `A^2` fitted linearly just above onset and
//!   extrapolated to zero ([`crate::analysis::fits::extrapolate_gamma_c`]), with its standard
//!   error;
//! - [`random_onset`]: `gamma_{c,r}`, the first strain of an upward sweep with a random
//!   perturbation of amplitude `eps` (every step) at which the state is wrinkled by
//!   [`WrinkleCriterion`]; it depends on `eps` and on the minimiser's tolerance, both recorded;
//! - [`hessian_threshold`]: the exact threshold of the discrete network. The planar state is
//!   an equilibrium of the 3D energy and, by `z -> -z` symmetry, its Hessian has no coupling
//!   between in-plane and out-of-plane components; the out-of-plane block `H_zz` (the
//!   components `3f + 2`) is positive semidefinite below threshold (random networks have exact
//!   zero modes). Along the quasi-static planar path the strain is raised until the lowest
//!   eigenvalue `lambda_min(gamma)` of `H_zz` (shift-invert Lanczos on the factorisation of
//!   `H_zz - sigma I`, iterated until resolved) is below `-MARGINAL` (smaller ones are zero
//!   modes whose sign is rounding, see [`MARGINAL`]) or the inertia of `H_zz + INERTIA_MARGIN I`
//!   (Bunch-Kaufman `LBL^T`) is indefinite, then `lambda_min` is brought to `-MARGINAL`, both on
//!   the Jacobi-scaled block ([`jacobi_scaled`], same inertia, unit diagonal), by Illinois
//!   regula falsi inside the bracket. Everything runs sequentially with fixed start vectors, so
//!   the bits are reproducible.

use crate::analysis::fits::{extrapolate_gamma_c, GammaCFit, OnsetWindow};
use crate::error::{check_finite, check_positive, Error};
use crate::model::{Dims, Material, Model};
use crate::network::Network;
use crate::protocol::perturb::Perturbation;
use crate::protocol::sweep::{self, PerturbWhen, Stepping, SweepRow, SweepSpec};
use crate::solve::eigen::LowestEigen;
use crate::solve::{Settings, SolverKind};
use crate::sparse::SymCsc;
use serde::{Deserialize, Serialize};

/// The paper's `gamma_c` from a sine-perturbed upward sweep.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Extrapolated {
    pub fit: GammaCFit,
    pub rows: Vec<SweepRow>,
}

/// Sweeps `path` (increasing) with the sine perturbation `eps`, `n = 1`, applied before every
/// minimisation, and extrapolates `A^2` over `window` to zero.
pub fn extrapolated(
    net: &Network,
    material: Material,
    path: &[f64],
    eps: f64,
    window: OnsetWindow,
    solver: SolverKind,
    settings: &Settings,
) -> Result<Extrapolated, Error> {
    check_positive("eps", eps)?;
    let spec = SweepSpec {
        dims: Dims::Spatial,
        path: path.to_vec(),
        stepping: Stepping::fixed(max_gap(path)),
        perturb: Perturbation::Sine { eps, n: 1 },
        perturb_when: PerturbWhen::EveryStep,
        seed: 0,
        solver,
        settings: settings.clone(),
        n_max: 4,
        tangent_predictor: false,
    };
    let res = sweep::run(net, material, &spec, None, &mut |_| {})?;
    let g: Vec<f64> = res.rows.iter().map(|r| r.gamma).collect();
    let a: Vec<f64> = res.rows.iter().map(|r| r.amplitude).collect();
    let fit = extrapolate_gamma_c(&g, &a, window)?;
    Ok(Extrapolated {
        fit,
        rows: res.rows,
    })
}

/// [`sweep::largest_gap`], or 1 for a path without any (a single zero strain).
fn max_gap(path: &[f64]) -> f64 {
    let m = sweep::largest_gap(path);
    if m > 0.0 {
        m
    } else {
        1.0
    }
}

/// When a state of a random-perturbation sweep counts as wrinkled.
///
/// Both must hold: the best `x - y` mode has amplitude `A > amp_factor * eps` (a relaxed
/// perturbation decays to far below `eps`; a wrinkle grows beyond it) **and** explains at
/// least `min_r2` of `sum z^2` (a coherent wrinkle, not relaxed noise). The energy test
/// `E_wr < E_pl` is not used: it needs a planar run alongside and, close to onset, the energy
/// gain `~ (gamma - gamma_c)^2` is below the minimiser's resolution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WrinkleCriterion {
    pub amp_factor: f64,
    pub min_r2: f64,
}

impl Default for WrinkleCriterion {
    fn default() -> Self {
        WrinkleCriterion {
            amp_factor: 10.0,
            min_r2: 0.5,
        }
    }
}

impl WrinkleCriterion {
    pub fn is_wrinkled(&self, row: &SweepRow, eps: f64) -> bool {
        row.amplitude > self.amp_factor * eps && row.r2 >= self.min_r2
    }

    /// Whether a state on the way back down still carries the wrinkle an up sweep found at its
    /// onset (amplitude `onset`): an amplitude of at least [`PERSIST_FRACTION`] of it. Below
    /// the threshold the flat state is a minimum again and a wrinkle decays; a force test
    /// accepts its remnant (measured: A of 1e-9 .. 1e-8 L against 1e-3 L at the onset) as soon
    /// as its forces are below the tolerance, and the criterion above, made for kicked states,
    /// still calls such a remnant wrinkled.
    pub fn persists(&self, amplitude: f64, onset: f64) -> bool {
        amplitude >= PERSIST_FRACTION * onset
    }
}

/// See [`WrinkleCriterion::persists`]: the same wrinkle within a decade of its onset's size.
pub const PERSIST_FRACTION: f64 = 0.1;

/// The random-perturbation onset `gamma_{c,r}`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RandomOnset {
    /// First strain of the path at which the state is wrinkled (`None`: never on this path).
    pub gamma_cr: Option<f64>,
    pub eps: f64,
    pub ftol: f64,
    pub criterion: WrinkleCriterion,
    pub rows: Vec<SweepRow>,
    /// The state at the last recorded strain (at `gamma_cr` if it wrinkled).
    pub end: crate::protocol::relax::State,
}

/// What [`random_onset`] sweeps: the strains `path` (increasing), the kick `eps` and its seed,
/// and when a state counts as wrinkled.
#[derive(Clone, Copy, Debug)]
pub struct OnsetSearch<'a> {
    pub path: &'a [f64],
    pub eps: f64,
    pub seed: u64,
    pub criterion: WrinkleCriterion,
}

/// Upward sweep over `search.path` with `z += eps N(0,1)` (seed `seed + step`) before every
/// minimisation; `gamma_{c,r}` is the first recorded strain that [`WrinkleCriterion`] calls
/// wrinkled. The sweep stops there.
pub fn random_onset(
    net: &Network,
    material: Material,
    search: &OnsetSearch,
    solver: SolverKind,
    settings: &Settings,
) -> Result<RandomOnset, Error> {
    let OnsetSearch {
        path,
        eps,
        seed,
        criterion,
    } = *search;
    check_positive("eps", eps)?;
    let mut rows = Vec::new();
    let mut state = None;
    let step = max_gap(path);
    for (k, &g) in path.iter().enumerate() {
        let spec = SweepSpec {
            dims: Dims::Spatial,
            path: vec![g],
            stepping: Stepping::fixed(step),
            perturb: Perturbation::Random { eps },
            perturb_when: PerturbWhen::EveryStep,
            seed: seed.wrapping_add(1_000_003 * k as u64),
            solver,
            settings: settings.clone(),
            n_max: 4,
            tangent_predictor: false,
        };
        let res = sweep::run(net, material, &spec, state.as_ref(), &mut |_| {})?;
        let row = res.rows[0].clone();
        let done = criterion.is_wrinkled(&row, eps);
        rows.push(row);
        if done {
            return Ok(RandomOnset {
                gamma_cr: Some(g),
                eps,
                ftol: settings.ftol,
                criterion,
                rows,
                end: res.end,
            });
        }
        state = Some(res.end);
    }
    let end = state.ok_or_else(|| Error::invalid("path", "empty", "needs a strain"))?;
    Ok(RandomOnset {
        gamma_cr: None,
        eps,
        ftol: settings.ftol,
        criterion,
        rows,
        end,
    })
}

/// Parameters of the Hessian threshold search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HessianSearch {
    /// First strain of the planar path.
    pub gamma_start: f64,
    /// Halvings of `gamma_start` allowed while `H_zz` is indefinite there: a random network can
    /// lose out-of-plane stability far below the continuum threshold (measured: random
    /// `eta = 47` seed 2 in 1.5 x 1.5, `H_zz` already indefinite at `gamma = 15.8 l_b^2`, an
    /// eighth of the plate threshold, at `l_b` 2.5e-4 and 2.5e-3). The search then brackets
    /// the first instability between the last two starts.
    pub start_halvings: u32,
    /// Step of the bracketing march along the planar path (sign: direction of shear).
    pub gamma_step: f64,
    /// Give up beyond this `|gamma|`.
    pub gamma_max: f64,
    /// Stop when the bracket is narrower than `rtol |gamma|`.
    pub rtol: f64,
    /// Lanczos steps per eigenvalue.
    pub lanczos_steps: usize,
    pub solver: SolverKind,
    pub settings: Settings,
}

impl HessianSearch {
    /// A search marching in steps of `guess / 8` from zero up to `8 guess`.
    pub fn around(guess: f64) -> Self {
        HessianSearch {
            gamma_start: 0.0,
            start_halvings: 10,
            gamma_step: guess / 8.0,
            gamma_max: 8.0 * guess.abs(),
            rtol: 1e-6,
            lanczos_steps: 40,
            solver: SolverKind::Newton,
            settings: Settings {
                ftol: 1e-10,
                ..Settings::default()
            },
        }
    }
}

/// A Lanczos eigenvalue of the Jacobi-scaled `H_zz` (unit diagonal) above `-MARGINAL` counts as
/// marginal, not unstable: random networks have exact zero modes out of plane, resolved at
/// `|lambda| < 5e-16` (eta 47 seed 2, 1.5 x 1.5, `l_b = 2.5e-3`, every strain up to its
/// threshold), whose sign is rounding. The modes that go unstable leave zero slowly on this
/// scale, so the margin moves a threshold by up to 3% (eta 47 seed 4: zero at 4.49e-4,
/// `-MARGINAL` at 4.62e-4).
pub const MARGINAL: f64 = 1e-15;

/// The inertia of `H_zz` is trusted only for eigenvalues below `-INERTIA_MARGIN`: the same zero
/// mode came out as a negative pivot or not depending on the fill-reducing ordering (so that a
/// search driven by the inertia of `H_zz` bisected onto rounding: plate / 22 with one ordering,
/// plate / 4.9 with another). It catches a clearly negative eigenvalue that Lanczos missed.
pub const INERTIA_MARGIN: f64 = 1e-10;

/// One evaluation of the out-of-plane block along the planar path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HzzPoint {
    pub gamma: f64,
    /// Lowest eigenvalue of the Jacobi-scaled `H_zz` ([`jacobi_scaled`]; shift-invert
    /// Lanczos): of the sign of `lambda_min(H_zz)`, zero at the same strain.
    pub lambda_min: f64,
    /// Its residual bound `|beta_m s_m| / theta^2`-type estimate (see [`LowestEigen::lowest`]).
    pub lambda_error: f64,
    /// Eigenvalues of the scaled `H_zz` below `-INERTIA_MARGIN` (the negative inertia of
    /// `H_zz + INERTIA_MARGIN I`; `usize::MAX`: numerically singular).
    pub negative: usize,
    /// Planar energy and the planar solve's convergence.
    pub energy: f64,
    pub converged: bool,
}

impl HzzPoint {
    /// No eigenvalue of the scaled `H_zz` below `-MARGINAL` by Lanczos, none below
    /// `-INERTIA_MARGIN` by inertia.
    pub fn stable(&self) -> bool {
        self.negative == 0 && self.lambda_min > -MARGINAL
    }

    /// `lambda_min + MARGINAL`: the function whose zero the search finds.
    pub fn excess(&self) -> f64 {
        self.lambda_min + MARGINAL
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HessianThreshold {
    /// Strain where `lambda_min(H_zz)` crosses `-MARGINAL`.
    pub gamma_c: f64,
    /// The final bracket `[below, above]` (positive definite at `below`).
    pub bracket: (f64, f64),
    /// `lambda_min` at the two ends of the final bracket.
    pub lambda_below: f64,
    pub lambda_above: f64,
    /// Every evaluation, in order.
    pub points: Vec<HzzPoint>,
    pub seconds: f64,
    /// Sparse factorisations of the search: the planar relaxations' and those of `H_zz`
    /// (inertia and shift-invert Lanczos). Absent (0) in entries recorded before it was counted.
    #[serde(default)]
    pub factorizations: u64,
}

/// `D^{-1/2} A D^{-1/2}` with `D = |diag A|` (1 where a diagonal entry is zero): congruent to
/// `A`, so of the same inertia (Sylvester) and singular at the same strain, but with a unit
/// diagonal. Without it, the relative pivot floor and the Lanczos shift are set by the largest
/// diagonal entry: on random networks, cross-links 1e-6 L apart give bending stiffnesses
/// `~ kappa / l^3` that make the diagonal span 12 decades (measured: eta 24 in a 1 x 1 cell,
/// 8.6e-3 to 1.3e10), and a positive definite `H_zz` at `gamma = 0` was reported singular.
pub fn jacobi_scaled(a: &SymCsc) -> SymCsc {
    let d: Vec<f64> = (0..a.n)
        .map(|c| {
            let v = a.get(c, c).abs();
            if v > 0.0 && v.is_finite() {
                1.0 / v.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let mut s = a.clone();
    for c in 0..a.n {
        for k in a.col_ptr[c]..a.col_ptr[c + 1] {
            s.values[k] *= d[a.row_idx[k]] * d[c];
        }
    }
    s
}

/// The out-of-plane block of a spatial Hessian: rows and columns `3f + 2`.
pub fn zz_block(h: &SymCsc) -> SymCsc {
    assert_eq!(h.n % 3, 0, "a spatial Hessian has 3 components per node");
    let n = h.n / 3;
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    let mut values = Vec::new();
    col_ptr.push(0);
    for f in 0..n {
        let c = 3 * f + 2;
        for k in h.col_ptr[c]..h.col_ptr[c + 1] {
            let r = h.row_idx[k];
            if r % 3 == 2 {
                row_idx.push(r / 3);
                values.push(h.values[k]);
            }
        }
        col_ptr.push(row_idx.len());
    }
    SymCsc {
        n,
        col_ptr,
        row_idx,
        values,
    }
}

/// The planar path and the out-of-plane block at its states.
struct PlanarPath<'a> {
    planar: Model,
    spatial: Model,
    eigen: Option<LowestEigen>,
    search: &'a HessianSearch,
    points: Vec<HzzPoint>,
    /// Factorisations of the planar relaxations so far.
    relax_factorizations: u64,
}

impl PlanarPath<'_> {
    /// Relaxes the planar state at `gamma` from `x` (in place) and evaluates `H_zz` there.
    fn eval(&mut self, gamma: f64, x: &mut [f64]) -> Result<HzzPoint, Error> {
        self.planar.gamma = gamma;
        let report = self
            .search
            .solver
            .minimize(&mut self.planar, x, &self.search.settings);
        self.relax_factorizations += report.factorizations as u64;
        self.spatial.gamma = gamma;
        let xs = Model::convert(x, Dims::Planar, Dims::Spatial);
        let hzz = jacobi_scaled(&zz_block(self.spatial.hessian(&xs)));
        if self.eigen.is_none() {
            self.eigen = Some(LowestEigen::new(
                &hzz,
                self.search.lanczos_steps,
                0.1 * MARGINAL,
                self.search.settings.newton.ordering(),
            )?);
        }
        let eig = self.eigen.as_mut().expect("set above");
        let negative = eig.count_below(&hzz, INERTIA_MARGIN)?;
        let (lambda_min, lambda_error) = eig.lowest(&hzz)?;
        let p = HzzPoint {
            gamma,
            lambda_min,
            lambda_error,
            negative,
            energy: report.energy,
            converged: report.converged,
        };
        self.points.push(p);
        Ok(p)
    }
}

/// The exact threshold of the discrete network (module doc).
pub fn hessian_threshold(
    net: &Network,
    material: Material,
    search: &HessianSearch,
) -> Result<HessianThreshold, Error> {
    check_finite("gamma_start", search.gamma_start)?;
    check_finite("gamma_step", search.gamma_step)?;
    if search.gamma_step == 0.0 {
        return Err(Error::invalid("gamma_step", 0.0, "must be nonzero"));
    }
    check_positive("gamma_max", search.gamma_max)?;
    check_positive("rtol", search.rtol)?;
    let t0 = std::time::Instant::now();
    let mut path = PlanarPath {
        planar: Model::new(net, material, Dims::Planar),
        spatial: Model::new(net, material, Dims::Spatial),
        eigen: None,
        search,
        points: Vec::new(),
        relax_factorizations: 0,
    };
    let mut x_lo = vec![0.0; path.planar.dim()];
    let mut lo = path.eval(search.gamma_start, &mut x_lo)?;
    // Already unstable at the start: halve it (each from the affine start) until H_zz is
    // positive definite; the last indefinite start closes the bracket.
    let mut above = None;
    for _ in 0..search.start_halvings {
        if lo.negative == 0 || lo.gamma == 0.0 {
            break;
        }
        above = Some(lo);
        x_lo.fill(0.0);
        lo = path.eval(0.5 * lo.gamma, &mut x_lo)?;
    }
    if lo.negative != 0 {
        return Err(Error::invalid(
            "gamma_start",
            lo.gamma,
            "must lie below threshold (H_zz not positive definite there, after halving the start)",
        ));
    }
    // March along the planar path until H_zz loses definiteness (unless halving the start
    // already bracketed it).
    let hi = match above {
        Some(p) => p,
        None => loop {
            let g = lo.gamma + search.gamma_step;
            if g.abs() > search.gamma_max {
                return Err(Error::invalid(
                    "gamma_max",
                    search.gamma_max,
                    "must lie above the threshold (H_zz stays positive definite up to it)",
                ));
            }
            let mut x = x_lo.clone();
            let p = path.eval(g, &mut x)?;
            if !p.stable() {
                break p;
            }
            lo = p;
            x_lo = x;
        },
    };
    // Illinois regula falsi on lambda_min(gamma) + MARGINAL, always restarting from the state
    // below.
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (a.excess(), b.excess());
    let mut side = 0i32;
    for _ in 0..100 {
        if (b.gamma - a.gamma).abs() <= search.rtol * b.gamma.abs().max(a.gamma.abs()) {
            break;
        }
        let mut g = (a.gamma * fb - b.gamma * fa) / (fb - fa);
        let span = b.gamma - a.gamma;
        // Stay strictly inside the bracket; fall back to bisection if the secant leaves it.
        if !g.is_finite() || (g - a.gamma) / span <= 0.01 || (g - a.gamma) / span >= 0.99 {
            g = 0.5 * (a.gamma + b.gamma);
        }
        let mut x = x_lo.clone();
        let p = path.eval(g, &mut x)?;
        if p.stable() {
            a = p;
            fa = p.excess();
            x_lo = x;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = p;
            fb = p.excess();
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
        if p.excess() == 0.0 {
            break;
        }
    }
    // Linear interpolation of the true lambda_min in the final bracket. Where the planar path
    // jumps inside the bracket (a planar rearrangement: lambda_min is discontinuous there, seen
    // on random networks) the line through the ends can leave the bracket; the jump is the
    // threshold then, at the bracket's midpoint.
    let (ea, eb) = (a.excess(), b.excess());
    let interpolated = a.gamma - ea * (b.gamma - a.gamma) / (eb - ea);
    let inside = (interpolated - a.gamma) * (interpolated - b.gamma) <= 0.0;
    let gamma_c = if eb != ea && inside {
        interpolated
    } else {
        0.5 * (a.gamma + b.gamma)
    };
    Ok(HessianThreshold {
        gamma_c,
        bracket: (a.gamma, b.gamma),
        lambda_below: a.lambda_min,
        lambda_above: b.lambda_min,
        factorizations: path.relax_factorizations
            + path.eigen.as_ref().map_or(0, |e| e.factorizations as u64),
        points: path.points,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::tridiag;

    #[test]
    fn zz_block_picks_every_third_component() {
        let a = tridiag(9, 4.0);
        let z = zz_block(&a);
        assert_eq!(z.n, 3);
        // Components 2, 5, 8 are not adjacent in a tridiagonal matrix: diagonal only.
        assert_eq!(z.values, vec![4.0, 4.0, 4.0]);
        assert_eq!(z.row_idx, vec![0, 1, 2]);
    }

    #[test]
    fn jacobi_scaling_keeps_the_inertia_of_a_badly_scaled_matrix() {
        // D A D with A = tridiag(-1, d, -1) and D spanning 6 decades (diagonal 12 decades):
        // congruent to A, so the same inertia, which the scaled matrix gets right.
        let n = 50;
        for d in [2.5, 1.9] {
            let a = tridiag(n, d);
            let scale: Vec<f64> = (0..n)
                .map(|i| 10f64.powf(6.0 * i as f64 / (n - 1) as f64))
                .collect();
            let mut bad = a.clone();
            for c in 0..n {
                for k in a.col_ptr[c]..a.col_ptr[c + 1] {
                    bad.values[k] *= scale[a.row_idx[k]] * scale[c];
                }
            }
            let s = jacobi_scaled(&bad);
            assert!((0..n).all(|c| (s.get(c, c).abs() - 1.0).abs() < 1e-15));
            let inertia = |m: &SymCsc| {
                LowestEigen::new(m, 60, 0.0, Default::default())
                    .unwrap()
                    .count_below(m, 0.0)
                    .unwrap()
            };
            let (want, got, raw) = (inertia(&a), inertia(&s), inertia(&bad));
            println!("d = {d}: inertia {want}, scaled {got}, unscaled {raw}");
            assert_eq!(got, want, "d = {d}");
        }
    }
}
