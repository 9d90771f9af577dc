//! The conjugate-gradient replay (figR_cg_replay): CG stops at its iteration cap, a replay
//! task repeats bit for bit, the converged tasks are the other figures' (shared cache), and the
//! replay claims grade the nominal point and name every method that reproduces.

use std::path::Path;
use wrinkling::headlines::Headline;
use wrinkling::io::cache::Key;
use wrinkling::model::{Dims, Material, Model};
use wrinkling::scene::task::Task;
use wrinkling::solve::{Settings, SolverKind, StopReason};
use wrinkling::verify::{self, Verdict};

fn quick_tasks(name: &str) -> Vec<Task> {
    let e = wrinkling::figures::find(name).unwrap();
    (e.tasks)(&Path::new("figures").join(format!("{name}.toml")), "quick").unwrap()
}

fn is_cg(t: &Task) -> bool {
    matches!(t, Task::Sweep(s) if s.sweep.solver == SolverKind::Cg)
}

/// On an unrelaxed sheared network CG does not meet a tight tolerance within a small cap: it
/// stops exactly at the cap, says so, and the energy has fallen.
#[test]
fn cg_stops_at_its_iteration_cap() {
    let net = wrinkling::network::random::generate(32.0, 1.0, 1.0, 1).unwrap();
    let mut model = Model::new(&net, Material::from_lb(2.5e-3), Dims::Planar);
    model.gamma = 0.01;
    let mut x = vec![0.0; wrinkling::solve::Problem::dim(&model)];
    let mut g = vec![0.0; x.len()];
    let e0 = wrinkling::solve::Problem::gradient(&mut model, &x, &mut g);
    let settings = Settings {
        ftol: 1e-12,
        max_iter: 40,
        ..Settings::default()
    };
    let r = SolverKind::Cg.minimize(&mut model, &mut x, &settings);
    assert_eq!(r.stop_reason, StopReason::MaxIterations, "{r:?}");
    assert_eq!(r.iterations, 40);
    assert!(!r.converged);
    assert!(r.energy < e0, "{} !< {e0}", r.energy);
}

/// The replay's converged sweeps are fig2c_energy_ratio's tasks (so the cache is shared and
/// the comparison is with the very states that figure draws), and its CG sweeps differ from
/// them only in solver and kick.
#[test]
fn the_converged_tasks_are_fig2c_tasks() {
    let replay = quick_tasks("figR_cg_replay");
    let fig2c: Vec<String> = quick_tasks("fig2c_energy_ratio")
        .iter()
        .map(|t| Key::of(t).unwrap().hex())
        .collect();
    let keys: Vec<String> = replay.iter().map(|t| Key::of(t).unwrap().hex()).collect();
    // eta 32 seed 1 is the first network of both: wrinkled and planar up.
    assert_eq!(keys[..2], fig2c[..2]);
    // Up-sweeps start at the grid's first strain; down-sweeps continue them.
    let cg: Vec<&Task> = replay
        .iter()
        .filter(|t| is_cg(t) && t.parent().is_none())
        .collect();
    assert!(cg.len() >= 8, "{} CG tasks", cg.len());
    for t in cg {
        let Task::Sweep(s) = t else { unreachable!() };
        let Task::Sweep(r) = &replay[0] else {
            unreachable!()
        };
        assert_eq!(s.network, r.network);
        assert_eq!(s.sweep.path.first(), Some(&0.01));
        assert!(s.sweep.settings.max_iter <= 300, "{:?}", s.sweep.settings);
    }
}

/// A CG replay task is a pure function of its description: computed twice, the same bits.
#[test]
fn a_cg_replay_task_repeats_bit_for_bit() {
    let replay = quick_tasks("figR_cg_replay");
    let t = replay
        .iter()
        .find(|t| {
            matches!(t, Task::Sweep(s) if s.sweep.solver == SolverKind::Cg
                && s.sweep.settings.ftol == 1e-4 && s.sweep.dims == Dims::Spatial
                && t.parent().is_none())
        })
        .unwrap();
    let Task::Sweep(s) = t else { unreachable!() };
    // A shortened path keeps the test short; the stepping is the task's own.
    let mut short = s.clone();
    short.sweep.path.truncate(2);
    let t = Task::Sweep(short);
    let run = || match t.compute(None, &mut |_| {}).unwrap() {
        wrinkling::scene::output::Output::Sweep { rows, end } => (rows, end),
        other => panic!("{other:?}"),
    };
    let (a, ea) = run();
    let (b, eb) = run();
    assert_eq!(a.len(), 2);
    let bits = |r: &[wrinkling::protocol::sweep::SweepRow]| {
        r.iter()
            .map(|r| (r.e_total.to_bits(), r.max_z.to_bits(), r.iterations))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(
        ea.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        eb.x.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    // The cap binds here: at a tolerance of 1e-4 CG does not converge on this network in
    // 100-300 iterations per increment, which is what the replay measures.
    assert!(a.iter().all(|r| !r.converged), "{a:?}");
    assert!(
        a.iter().all(|r| r.iterations == s.sweep.settings.max_iter),
        "{a:?}"
    );
}

fn method(
    solver: &str,
    ftol: f64,
    eps: f64,
    gain: f64,
    onset_hi: Option<f64>,
) -> serde_json::Value {
    serde_json::json!({
        "solver": solver, "ftol": ftol, "max_iter": 1000,
        "perturb": format!("random:{eps:e}"), "eps": eps, "converged_fraction": 0.5,
        "densities": [{ "eta": 47.0, "realisations": 2, "max_gain": gain, "max_gain_se": 0.01,
            "gamma_of_max_gain": 0.05, "planar_excess": 0.1, "curve": [] }],
        "onset": { "perturb": format!("random:{eps:e}"), "eps": eps,
            "brackets_over_plate": [[onset_hi.map_or(250.0, |h| h - 12.6), onset_hi]] },
        "paired": [], "fig1_modes": [[0.06, 3], [0.12, null]],
    })
}

/// The replay claims grade the nominal method only, and list which methods reproduce.
#[test]
fn replay_claims_grade_the_nominal_point_and_name_the_reproducing_methods() {
    let claims = verify::load_claims(Path::new("paper/claims.toml")).unwrap();
    let claim = |id: &str| claims.claim.iter().find(|c| c.id == id).unwrap().clone();
    let h = |nominal: usize| {
        Headline::parse(
            "figR_cg_replay",
            &serde_json::json!({
                "nominal": nominal,
                "methods": [
                    method("newton", 1e-8, 1e-10, 0.235, Some(12.6)),
                    method("cg", 1e-4, 1e-10, 0.15, None),
                    method("cg", 1e-4, 1e-8, 0.30, Some(63.0)),
                ],
            }),
        )
        .unwrap()
    };
    let gain = claim("max_gain_replay");
    let m = verify::measure(&gain, &h(1)).unwrap();
    assert_eq!(m.verdict(&gain), Verdict::Reproduced, "{}", m.text);
    assert!(
        m.text
            .ends_with("reproduced by: CG f 1e-4 cap 1000 kick 1e-10"),
        "{}",
        m.text
    );
    assert!(m.text.contains("[differs]"), "{}", m.text);
    assert_eq!(
        verify::measure(&gain, &h(2)).unwrap().verdict(&gain),
        Verdict::Differs
    );
    // Onset: flat over the whole grid is not "later within 100x"; 63x is.
    let later = claim("random_later_replay");
    assert_eq!(
        verify::measure(&later, &h(1)).unwrap().verdict(&later),
        Verdict::Differs
    );
    assert_eq!(
        verify::measure(&later, &h(2)).unwrap().verdict(&later),
        Verdict::Reproduced
    );
    // A larger kick that wrinkles where the smaller stays flat is earlier; the converged
    // reference has one kick and no verdict of its own here.
    let kick = claim("larger_kick_earlier_replay");
    let m = verify::measure(&kick, &h(1)).unwrap();
    assert_eq!(m.verdict(&kick), Verdict::Reproduced, "{}", m.text);
    assert!(!m.text.contains("newton"), "{}", m.text);
    // Fig. 1: a flat state has no mode.
    let mode = claim("fig1_mode_replay");
    let m = verify::measure(&mode, &h(1)).unwrap();
    assert_eq!(m.verdict(&mode), Verdict::Differs, "{}", m.text);
    assert!(m.text.contains("flat at gamma 0.12"), "{}", m.text);
    // No down-sweeps: hysteresis cannot be measured.
    let hyst = claim("hysteresis_replay");
    assert!(verify::measure(&hyst, &h(1)).is_err());
}

/// A loop in the paired difference counts for the replay's hysteresis only on a path that
/// wrinkles: flat up-sweeps have no threshold, whatever their unconverged states differ by.
#[test]
fn a_replay_loop_needs_a_wrinkling_threshold() {
    let claims = verify::load_claims(Path::new("paper/claims.toml")).unwrap();
    let hyst = claims
        .claim
        .iter()
        .find(|c| c.id == "hysteresis_replay")
        .unwrap()
        .clone();
    let h = |onset_hi: Option<f64>| {
        let mut m = method("cg", 1e-4, 1e-10, 0.15, onset_hi);
        // Up - down beyond three standard errors at one strain, within one at the other.
        m["paired"] = serde_json::json!([
            { "gamma": 0.02, "mean": 3e-3, "se": 1e-3, "n": 2 },
            { "gamma": 0.03, "mean": 1e-4, "se": 1e-3, "n": 2 },
        ]);
        Headline::parse(
            "figR_cg_replay",
            &serde_json::json!({ "nominal": 0, "methods": [m] }),
        )
        .unwrap()
    };
    let wrinkled = verify::measure(&hyst, &h(Some(12.6))).unwrap();
    assert_eq!(
        wrinkled.verdict(&hyst),
        Verdict::Reproduced,
        "{}",
        wrinkled.text
    );
    let flat = verify::measure(&hyst, &h(None)).unwrap();
    assert_eq!(flat.verdict(&hyst), Verdict::Differs, "{}", flat.text);
    assert!(
        flat.text.contains("no wrinkling threshold"),
        "{}",
        flat.text
    );
}
