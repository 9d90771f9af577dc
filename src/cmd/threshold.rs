//! `wrinkling threshold`: the wrinkling thresholds of one network, three ways: the paper's
//! extrapolation of `A^2` from a sine-perturbed sweep, the exact threshold of the Hessian's
//! out-of-plane block (marching around eq. (1)'s `gamma_c`, [`HessianSearch::around`]), and the
//! continuum predictions.

use super::args::{generate, positive, Kind};
use super::Failure;
use anyhow::Context;
use wrinkling::model::Material;
use wrinkling::protocol::threshold::{self, HessianSearch};
use wrinkling::solve::{Settings, SolverKind};

#[derive(clap::Args)]
pub struct ThresholdArgs {
    #[arg(long, value_enum)]
    pub kind: Kind,
    /// Density: random eta, triangular eta' (integer >= 3).
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub eta: f64,
    #[arg(long, value_parser = positive, allow_hyphen_values = true)]
    pub lb: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
    pub lx: f64,
    #[arg(long, default_value_t = 1.5, value_parser = positive, allow_hyphen_values = true)]
    pub ly: f64,
    /// Amplitude of the sine perturbation (n = 1) of the extrapolation sweep.
    #[arg(long, default_value_t = 1e-6, value_parser = positive, allow_hyphen_values = true)]
    pub eps: f64,
    /// Largest strain of the extrapolation sweep, in units of gamma_c_cet (eq. (1)): it
    /// records 40 equal steps from zero up to it. The Hessian search does not use it: it
    /// marches from zero in steps of gamma_c_cet / 8 up to 8 gamma_c_cet.
    #[arg(long, default_value_t = 2.0, value_parser = positive, allow_hyphen_values = true)]
    pub range: f64,
    #[arg(long, default_value_t = 1e-10, value_parser = positive, allow_hyphen_values = true)]
    pub ftol: f64,
}

pub fn run(a: ThresholdArgs) -> Result<(), Failure> {
    let ThresholdArgs {
        kind,
        eta,
        lb,
        seed,
        lx,
        ly,
        eps,
        range,
        ftol,
    } = a;
    let (net, _) = generate(kind, eta, lx, ly, seed)?;
    let material = Material::from_lb(lb);
    let cet = wrinkling::theory::Predictions::of(&net, lb)?;
    let (g, b, gc_cet, gc_plate) = (cet.g, cet.b, cet.gamma_c_eq1, cet.gamma_c_plate);
    let settings = Settings {
        ftol,
        ..Settings::default()
    };
    let mut search = HessianSearch::around(gc_cet);
    search.settings = settings.clone();
    let hess = threshold::hessian_threshold(&net, material, &search);
    let path: Vec<f64> = (0..=40).map(|k| range * gc_cet * k as f64 / 40.0).collect();
    let window = wrinkling::analysis::fits::OnsetWindow::relative_to_perturbation(eps, 10.0, 4)?;
    let ex = threshold::extrapolated(
        &net,
        material,
        &path,
        eps,
        window,
        SolverKind::Newton,
        &settings,
    );
    let report = serde_json::json!({
        "kind": net.kind,
        "eta": net.stats().eta,
        "lx": net.lx,
        "ly": net.ly,
        "seed": seed,
        "lb": lb,
        "shear_modulus": g,
        "bending_stiffness": b,
        "gamma_c_extrapolated": ex.as_ref().ok().map(|e| e.fit.gamma_c),
        "gamma_c_extrapolated_se": ex.as_ref().ok().map(|e| e.fit.se_gamma_c),
        "extrapolation_window": ex.as_ref().ok().map(|e| e.fit.window),
        "extrapolation_error": ex.as_ref().err().map(|e| e.to_string()),
        "gamma_c_hessian": hess.as_ref().ok().map(|h| h.gamma_c),
        "hessian_bracket": hess.as_ref().ok().map(|h| h.bracket),
        "hessian_lambda_min": hess.as_ref().ok().map(|h| (h.lambda_below, h.lambda_above)),
        "hessian_error": hess.as_ref().err().map(|e| e.to_string()),
        "gamma_c_cet": gc_cet,
        "gamma_c_plate": gc_plate,
        "eps": eps,
        "ftol": ftol,
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&report).context("report")?
    );
    Ok(())
}
