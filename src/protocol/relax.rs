//! One relaxation: a [`Model`] at fixed strain as a [`Problem`] for the minimisers.

use crate::error::Error;
use crate::model::{Curvature, Dims, Energies, Material, Model};
use crate::network::{Network, NetworkKind, NetworkStats};
use crate::protocol::perturb::Perturbation;
use crate::solve::problem::next_float;
use crate::solve::{Problem, Report, Settings, SolverKind, StopReason};
use crate::sparse::SymCsc;
use serde::{Deserialize, Serialize};

impl Problem for Model {
    fn dim(&self) -> usize {
        Model::dim(self)
    }
    fn energy(&mut self, x: &[f64]) -> f64 {
        Model::energy(self, x)
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        Model::gradient(self, x, g)
    }
    fn hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        Some(Model::hessian(self, x))
    }
    fn projected_hessian(&mut self, x: &[f64]) -> Option<&SymCsc> {
        Some(Model::hessian_of(self, x, Curvature::Projected))
    }
    fn step_limit(&mut self, x: &[f64], s: &[f64], fraction: f64) -> f64 {
        Model::step_limit(self, x, s, fraction)
    }
    fn gradient_floor(&mut self, x: &[f64]) -> f64 {
        gradient_floor(self, x, false)
    }
}

/// The round-off floor of the gradient: its spread when every coordinate moves by one rounding
/// error of the bond vectors it enters (`epsilon` times [`Model::rounding_scale`], at least one
/// ulp). With `absolute`, the floor that absolute coordinates would have instead.
pub fn gradient_floor(model: &mut Model, x: &[f64], absolute: bool) -> f64 {
    let scales: Vec<f64> = (0..x.len())
        .map(|i| f64::EPSILON * model.rounding_scale(i, absolute))
        .collect();
    crate::solve::problem::spread_under(model, x, &|i, xi, up| {
        let d = scales[i].max((next_float(xi, true) - xi).abs());
        if up {
            xi + d
        } else {
            xi - d
        }
    })
}

/// A minimised state with a bond shorter than this fraction of its rest length is reported as
/// [`StopReason::Collapsed`] (not converged). A guard: the compression barrier
/// ([`crate::model::kernels::barrier`]) charges `10^7` times its scale there, so a minimum never
/// has such a bond (docs/model.md).
pub const COLLAPSED_LENGTH_RATIO: f64 = 1e-3;

/// A bending angle above this (135 degrees) is a segment folded back on itself: sheared
/// networks bend by a fraction of a radian, and only a kick or step larger than a short
/// segment turns one around.
pub const FOLDED_ANGLE: f64 = 0.75 * std::f64::consts::PI;

/// Marks a minimised state with a collapsed bond as [`StopReason::Collapsed`], not converged:
/// it is not a minimum of the model, whatever the force says; and a run that did not converge
/// with a folded segment as [`StopReason::Folded`], so that the stop says why.
pub fn flag_collapse(model: &Model, x: &[f64], report: &mut Report) {
    if model.min_length_ratio(x) < COLLAPSED_LENGTH_RATIO {
        report.converged = false;
        report.stop_reason = StopReason::Collapsed;
    } else if !report.converged && model.max_bend_angle(x) > FOLDED_ANGLE {
        report.stop_reason = StopReason::Folded;
    }
}

/// What `wrinkling network` reports about a network.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NetworkSummary {
    pub kind: NetworkKind,
    pub lx: f64,
    pub ly: f64,
    pub seed: u64,
    pub eta_target: f64,
    /// Counts and the realised density `eta` (random: `L/l_c`; triangular: `eta' = L_x/l_c`).
    #[serde(flatten)]
    pub stats: NetworkStats,
    /// How a random network was drawn (raw density before pruning, rods drawn).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generation: Option<crate::network::random::Report>,
    /// Free degrees of freedom in 3D (planar: two thirds of it).
    pub free_dof: usize,
    /// Affine shear modulus of continuum theory, in `mu / L`.
    pub shear_modulus: f64,
}

pub fn network_summary(
    net: &Network,
    eta_target: f64,
    seed: u64,
    generation: Option<crate::network::random::Report>,
) -> Result<NetworkSummary, Error> {
    let stats = net.stats();
    let shear_modulus = crate::theory::affine_shear_modulus(net)?;
    Ok(NetworkSummary {
        kind: net.kind,
        lx: net.lx,
        ly: net.ly,
        seed,
        eta_target,
        generation,
        free_dof: 3 * net.free_nodes(),
        stats,
        shear_modulus,
    })
}

/// A relaxed state and how it was reached.
pub struct Relaxed {
    pub model: Model,
    pub x: Vec<f64>,
    pub report: Report,
    pub energies: Energies,
}

/// A state on disk: enough to continue from it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct State {
    pub dims: Dims,
    pub gamma: f64,
    pub material: Material,
    /// Nonaffine displacements of the free nodes (`dims` components each).
    pub x: Vec<f64>,
}

impl State {
    /// Checks a state read from a file against the network it is to continue on: the
    /// network's free nodes' degrees of freedom, a finite strain, a material of finite positive
    /// moduli, and every displacement finite and within the cell's larger side of its affine
    /// position (a node farther away has left the cell: no state a sweep reaches, and the
    /// energy of one at `1e308` overflows). The error names the node and the value.
    pub fn check(&self, net: &Network) -> Result<(), Error> {
        let per_node = self.dims.per_node();
        let free: Vec<usize> = (0..net.nodes.len())
            .filter(|&k| net.nodes[k].kind.is_free())
            .collect();
        if self.x.len() != per_node * free.len() {
            return Err(Error::invalid(
                "start state x",
                format!("{} values", self.x.len()),
                &format!(
                    "must hold {per_node} per free node of the network ({} values)",
                    per_node * free.len()
                ),
            ));
        }
        crate::error::check_finite("start state gamma", self.gamma)?;
        crate::error::check_positive("start state material mu", self.material.mu)?;
        crate::error::check_positive("start state material kappa", self.material.kappa)?;
        let reach = net.lx.max(net.ly);
        let axes = ["x", "y", "z"];
        for (f, w) in self.x.chunks(per_node).enumerate() {
            for (c, &v) in w.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= reach) {
                    return Err(Error::invalid(
                        &format!("start state: displacement {} of node {}", axes[c], free[f]),
                        format!("{v:?}"),
                        &format!(
                            "must be finite and at most the cell's larger side ({reach}) in \
                             magnitude"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Everything `summary.json` of a relaxation holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RelaxSummary {
    pub gamma: f64,
    pub dims: Dims,
    pub lb: f64,
    pub perturb: Perturbation,
    pub seed: u64,
    pub energy: EnergySummary,
    pub max_z: f64,
    pub max_force: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub seconds: f64,
    pub converged: bool,
    pub stop_reason: String,
    pub solver: String,
    pub ftol: f64,
    pub gradient_floor: f64,
    pub effective_tol: f64,
    pub report: Report,
    pub settings: Settings,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EnergySummary {
    pub stretch: f64,
    pub bend: f64,
    pub total: f64,
}

impl Relaxed {
    pub fn state(&self) -> State {
        State {
            dims: self.model.dims,
            gamma: self.model.gamma,
            material: self.model.material,
            x: self.x.clone(),
        }
    }

    pub fn max_z(&self) -> f64 {
        crate::numerics::max_abs(&self.model.z(&self.x))
    }

    pub fn summary(
        &self,
        lb: f64,
        perturb: Perturbation,
        seed: u64,
        settings: &Settings,
    ) -> RelaxSummary {
        let r = &self.report;
        RelaxSummary {
            gamma: self.model.gamma,
            dims: self.model.dims,
            lb,
            perturb,
            seed,
            energy: EnergySummary {
                stretch: self.energies.stretch,
                bend: self.energies.bend,
                total: self.energies.total(),
            },
            max_z: self.max_z(),
            max_force: r.max_force,
            iterations: r.iterations,
            evaluations: r.evaluations,
            seconds: r.seconds,
            converged: r.converged,
            stop_reason: r.stop_reason.name().into(),
            solver: r.solver.clone(),
            ftol: r.ftol,
            gradient_floor: r.gradient_floor,
            effective_tol: r.effective_tol,
            report: r.clone(),
            settings: settings.clone(),
        }
    }
}

/// The start of [`affine_relax`]: the reference state sheared affinely to `gamma` in `dims`,
/// perturbed by `perturb` (seed `seed`).
#[derive(Clone, Copy, Debug)]
pub struct AffineShear {
    pub dims: Dims,
    pub gamma: f64,
    pub perturb: Perturbation,
    pub seed: u64,
}

/// Shears the reference state affinely in one step, perturbs it, and minimises.
pub fn affine_relax(
    net: &Network,
    material: Material,
    shear: &AffineShear,
    solver: SolverKind,
    settings: &Settings,
) -> Result<Relaxed, Error> {
    let AffineShear {
        dims,
        gamma,
        perturb,
        seed,
    } = *shear;
    crate::error::check_finite("gamma", gamma)?;
    settings.check_solver(solver)?;
    let mut model = Model::new(net, material, dims);
    model.gamma = gamma;
    let mut x = vec![0.0; model.dim()];
    perturb.apply(net, &model, &mut x, seed)?;
    let mut report = solver.minimize(&mut model, &mut x, settings);
    flag_collapse(&model, &x, &mut report);
    let energies = model.energies(&x);
    Ok(Relaxed {
        model,
        x,
        report,
        energies,
    })
}
