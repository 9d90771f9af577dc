//! Minimisers judged by their force test under kicks (protocol::kick, figK_kick_scan): a flat
//! saddle is accepted wherever the kick leaves forces below the tolerance, the loop back down
//! follows the wrinkled branch, CG's preconditioners converge where plain CG crawls, and the
//! scan's tasks, cache payloads and plans are what they claim.

use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::Network;
use wrinkling::protocol::kick::{self, FlatStart, KickLoop, KickSpec, Minimiser};
use wrinkling::protocol::perturb::Perturbation;
use wrinkling::protocol::threshold::WrinkleCriterion;
use wrinkling::scene::config::SolverConfig;
use wrinkling::scene::continuum::Continuum;
use wrinkling::scene::task::{HessianTask, KickTask, NetworkSpec, Output, Task};
use wrinkling::solve::newton::NewtonSettings;
use wrinkling::solve::report::Preconditioner;
use wrinkling::solve::{Problem, Settings, SolverKind, StopReason};

const LB: f64 = 2e-3;

fn triangular() -> (NetworkSpec, Network) {
    let spec = NetworkSpec::triangular(8, 1.0, 1.0);
    let net = spec.build().unwrap();
    (spec, net)
}

fn cg(preconditioner: Preconditioner, ftol: f64) -> Minimiser {
    Minimiser {
        solver: SolverKind::Cg,
        settings: Settings {
            ftol,
            max_iter: 1_000_000,
            max_seconds: 1e6,
            preconditioner,
            ..Settings::default()
        },
    }
}

fn newton() -> Minimiser {
    Minimiser {
        solver: SolverKind::Newton,
        settings: Settings {
            ftol: 1e-8,
            newton: NewtonSettings {
                confirm_minimum: true,
                ..NewtonSettings::default()
            },
            ..Settings::default()
        },
    }
}

/// The grid `plate x 2^(k/2)`, `k = -2 ..= half_octaves`.
fn grid(plate: f64, half_octaves: i32) -> Vec<f64> {
    (-2..=half_octaves)
        .map(|k| plate * 2f64.powf(k as f64 / 2.0))
        .collect()
}

fn spec(grid: Vec<f64>, kick: Perturbation, minimiser: Minimiser) -> KickSpec {
    KickSpec {
        grid,
        kick,
        seed: 3,
        minimiser,
        flat_start: FlatStart::Affine,
        wrinkled: Some(cg(Preconditioner::Hessian, 1e-10)),
        planar: newton(),
        after: 2,
        criterion: WrinkleCriterion::default(),
        n_max: 4,
    }
}

/// The exact threshold of the small triangular network (a minimum below, a saddle above),
/// searched as the figures search it.
fn gamma_c() -> f64 {
    let solver = SolverConfig {
        kind: SolverKind::Newton,
        ftol: 1e-10,
        max_iter: 1000,
        max_seconds: 3600.0,
        tangent_predictor: false,
        confirm_minimum: true,
        ordering: None,
        preconditioner: Preconditioner::None,
    };
    let task = Task::Hessian(HessianTask::around_plate(triangular().0, LB, &solver).unwrap());
    task.compute(None, &mut |_| {})
        .unwrap()
        .threshold()
        .unwrap()
        .gamma_c
}

/// Plain CG with a tolerance far above what a kick of 1e-10 leaves: every flat state past the
/// threshold is accepted after a few iterations at most, to eight times the threshold; with a
/// tolerance below those forces and a larger kick it leaves the plane within one grid step of
/// the threshold, and the reverse sweep stays wrinkled below that onset down to the threshold.
#[test]
fn a_force_test_takes_the_flat_saddle_for_a_minimum() {
    let (_, net) = triangular();
    let gc = gamma_c();
    let plate = Continuum::of(&triangular().0, LB).unwrap().gamma_c_plate;
    let m = Material::from_lb(LB);
    let loose = spec(
        grid(plate, 6),
        Perturbation::Random { eps: 1e-10 },
        cg(Preconditioner::None, 1e-6),
    );
    let (flat, _) = kick::run(&net, m, &loose).unwrap();
    assert_eq!(flat.onset, None, "{:?}", flat.up);
    assert!(flat.down.is_empty());
    let top = flat.up.last().unwrap();
    assert!(
        top.gamma > 7.0 * gc && top.converged,
        "{top:?} vs gamma_c {gc}"
    );
    // Accepted, not relaxed: the saddle's flat state is far above the wrinkled minimum's
    // amplitude at every strain, and it met the tolerance.
    assert!(
        flat.up.iter().all(|r| r.converged && r.max_z < 1e-7),
        "{:?}",
        flat.up
    );

    let tight = spec(
        grid(plate, 6),
        Perturbation::Random { eps: 1e-6 },
        cg(Preconditioner::None, 1e-10),
    );
    let (lp, _) = kick::run(&net, m, &tight).unwrap();
    let i = lp.onset.expect("leaves the plane");
    let onset = lp.up[i].gamma;
    assert!(
        onset > gc && onset <= 2.0 * gc,
        "onset {onset}, gamma_c {gc}"
    );
    assert!(lp.up[..i].iter().all(|r| r.converged));
    // The escape was read on plain CG's own state, then relaxed by the preconditioned CG.
    assert!(lp.escape.is_some());
    assert!(lp.up[i].converged && lp.up[i].amplitude > lp.escape.as_ref().unwrap().amplitude);
    // The planar reference is above the wrinkled state at the onset.
    assert!(lp.up[i].e_total < lp.planar[i].e_total);
    let down_wrinkled: Vec<f64> = lp
        .down
        .iter()
        .zip(&lp.kick_amplitude[lp.up.len()..])
        .filter(|(r, &a)| KickLoop::wrinkled(&WrinkleCriterion::default(), r, a))
        .map(|(r, _)| r.gamma)
        .collect();
    let low = down_wrinkled.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(low < onset, "no loop: lowest wrinkled {low}, onset {onset}");
    assert!(
        low > 0.5 * gc,
        "wrinkled far below the threshold: {low} vs {gc}"
    );
    // The reverse sweep ends flat (after `after` flat strains) above the grid's start or at it.
    assert!(lp.down.len() >= 2);
}

/// On a random network the kick's forces on the short segments are large, so every method
/// iterates; plain CG from the planar minimum still accepts the flat saddle well past the
/// threshold, while CG preconditioned with the projected Hessian (which scales the soft
/// unstable mode up as Newton does) leaves the plane within a grid step of it.
#[test]
fn preconditioning_changes_the_onset_on_a_random_network() {
    let spec_net = NetworkSpec::random(32.0, 1.0, 1.0, 1);
    let net = spec_net.build().unwrap();
    let plate = Continuum::of(&spec_net, 2.5e-3).unwrap().gamma_c_plate;
    let m = Material::from_lb(2.5e-3);
    let g = grid(plate, 3);
    let mut pcg = spec(
        g.clone(),
        Perturbation::Random { eps: 1e-10 },
        cg(Preconditioner::Hessian, 1e-6),
    );
    pcg.wrinkled = None;
    let (early, _) = kick::run(&net, m, &pcg).unwrap();
    let i = early.onset.expect("the preconditioned CG leaves the plane");
    assert!(
        early.up[i].gamma <= 2.0 * plate,
        "{}",
        early.up[i].gamma / plate
    );
    let mut plain = spec(
        g,
        Perturbation::Random { eps: 1e-10 },
        cg(Preconditioner::None, 1e-6),
    );
    plain.flat_start = FlatStart::Planar;
    let (late, _) = kick::run(&net, m, &plain).unwrap();
    let first = late.onset.map_or(f64::INFINITY, |i| late.up[i].gamma);
    assert!(
        first > 2.0 * early.up[i].gamma,
        "plain CG left at {first}, PCG at {}",
        early.up[i].gamma
    );
    assert!(late
        .up
        .iter()
        .take_while(|r| r.gamma < first)
        .all(|r| r.converged));
}

/// From the affine state of a sheared random network, CG with the projected-Hessian
/// preconditioner meets a tolerance that plain CG does not reach in ten times as many
/// iterations; the Jacobi preconditioner is a descent method too (the energy falls).
#[test]
fn preconditioned_cg_converges_where_plain_cg_crawls() {
    let net = NetworkSpec::random(32.0, 1.0, 1.0, 1).build().unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
    model.gamma = 0.01;
    let run = |pc: Preconditioner, max_iter: usize, model: &mut Model| {
        let mut x = vec![0.0; Problem::dim(model)];
        let s = Settings {
            ftol: 1e-6,
            max_iter,
            preconditioner: pc,
            ..Settings::default()
        };
        SolverKind::Cg.minimize(model, &mut x, &s)
    };
    let pcg = run(Preconditioner::Hessian, 1000, &mut model);
    assert!(pcg.converged, "{pcg:?}");
    assert!(pcg.factorizations >= 1);
    let plain = run(Preconditioner::None, 10 * pcg.iterations, &mut model);
    assert!(
        !plain.converged && plain.energy > pcg.energy,
        "{plain:?} vs {pcg:?}"
    );
    let e0 = {
        let x = vec![0.0; Problem::dim(&model)];
        Problem::energy(&mut model, &x)
    };
    let jacobi = run(Preconditioner::Jacobi, 200, &mut model);
    assert!(
        jacobi.energy < e0 && jacobi.factorizations == 0,
        "{jacobi:?}"
    );
}

/// A preconditioner is CG's: any other solver refuses it, naming the solver.
#[test]
fn a_preconditioner_needs_cg() {
    let s = Settings {
        preconditioner: Preconditioner::Jacobi,
        ..Settings::default()
    };
    assert!(s.check_solver(SolverKind::Cg).is_ok());
    let e = s.check_solver(SolverKind::Lbfgs).unwrap_err().to_string();
    assert!(e.contains("lbfgs") && e.contains("preconditioner"), "{e}");
    assert!(Preconditioner::parse("ilu")
        .unwrap_err()
        .to_string()
        .contains("ilu"));
    // Unset, it is not part of a task's description.
    assert!(!serde_json::to_string(&Settings::default())
        .unwrap()
        .contains("precondition"));
}

/// A problem whose own test says stop ends a CG run as interrupted, not converged.
#[test]
fn cg_stops_when_the_problem_interrupts() {
    struct Stop(Model);
    impl Problem for Stop {
        fn dim(&self) -> usize {
            Problem::dim(&self.0)
        }
        fn energy(&mut self, x: &[f64]) -> f64 {
            Problem::energy(&mut self.0, x)
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
            Problem::gradient(&mut self.0, x, g)
        }
        fn interrupt(&mut self, _x: &[f64]) -> bool {
            true
        }
    }
    let net = NetworkSpec::random(32.0, 1.0, 1.0, 1).build().unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
    model.gamma = 0.01;
    let mut p = Stop(model);
    let mut x = vec![0.0; p.dim()];
    let r = SolverKind::Cg.minimize(
        &mut p,
        &mut x,
        &Settings {
            ftol: 1e-12,
            ..Settings::default()
        },
    );
    assert_eq!(r.stop_reason, StopReason::Interrupted, "{r:?}");
    assert_eq!(r.iterations, wrinkling::solve::cg::INTERRUPT_EVERY);
    assert!(!r.converged);
}

/// Bad grids and a missing kick are refused, naming the problem.
#[test]
fn a_kick_loop_checks_its_input() {
    let (_, net) = triangular();
    let m = Material::from_lb(LB);
    let ok = spec(
        vec![1e-3, 2e-3],
        Perturbation::Random { eps: 1e-10 },
        cg(Preconditioner::None, 1e-6),
    );
    for (bad, word) in [
        (
            KickSpec {
                grid: vec![],
                ..ok.clone()
            },
            "grid",
        ),
        (
            KickSpec {
                grid: vec![2e-3, 1e-3],
                ..ok.clone()
            },
            "ascending",
        ),
        (
            KickSpec {
                grid: vec![0.0, 1e-3],
                ..ok.clone()
            },
            "above zero",
        ),
        (
            KickSpec {
                kick: Perturbation::None,
                ..ok.clone()
            },
            "kick",
        ),
        (
            KickSpec {
                planar: Minimiser {
                    solver: SolverKind::Lbfgs,
                    settings: Settings {
                        newton: NewtonSettings {
                            confirm_minimum: true,
                            ..NewtonSettings::default()
                        },
                        ..Settings::default()
                    },
                },
                ..ok.clone()
            },
            "newton",
        ),
    ] {
        let e = kick::run(&net, m, &bad).unwrap_err().to_string();
        assert!(e.contains(word), "{e}");
    }
}

/// A kick loop's cache payload decodes to the bits that were computed.
#[test]
fn a_kick_loop_round_trips_through_the_cache() {
    let (spec_net, net) = triangular();
    let plate = Continuum::of(&spec_net, LB).unwrap().gamma_c_plate;
    let task = Task::Kick(KickTask {
        network: spec_net,
        lb: LB,
        spec: spec(
            grid(plate, 1),
            Perturbation::Random { eps: 1e-6 },
            cg(Preconditioner::None, 1e-10),
        ),
    });
    let out = task.compute(None, &mut |_| {}).unwrap();
    let files = wrinkling::scene::output::encode(&out, &serde_json::json!({"t": 1})).unwrap();
    let back = wrinkling::scene::output::decode(&wrinkling::io::cache::Entry { files }).unwrap();
    let (Output::Kick { result: a, end: ea }, Output::Kick { result: b, end: eb }) = (&out, &back)
    else {
        panic!("not kick loops")
    };
    assert_eq!(a, b);
    assert_eq!(
        ea.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        eb.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let _ = net;
}

/// The scan's threshold searches are fig2a_critical_shear's (shared through the cache), and
/// every loop of the quick preset is one task.
#[test]
fn the_scan_shares_its_thresholds_with_fig2a() {
    use std::path::Path;
    use wrinkling::io::cache::Key;
    let tasks = |name: &str| {
        let e = wrinkling::figures::find(name).unwrap();
        (e.tasks)(&Path::new("figures").join(format!("{name}.toml")), "paper").unwrap()
    };
    let fig2a: Vec<String> = tasks("fig2a_critical_shear")
        .iter()
        .map(|t| Key::of(t).unwrap().hex())
        .collect();
    let scan = tasks("figK_kick_scan");
    let hessian: Vec<&Task> = scan
        .iter()
        .filter(|t| matches!(t, Task::Hessian(_)))
        .collect();
    assert!(!hessian.is_empty());
    for t in hessian {
        assert!(fig2a.contains(&Key::of(t).unwrap().hex()), "{}", t.label());
    }
    // No task twice.
    let keys: std::collections::BTreeSet<String> =
        scan.iter().map(|t| Key::of(t).unwrap().hex()).collect();
    assert_eq!(keys.len(), scan.len());
}
