//! Exports: LAMMPS data round trip (energy recomputed from the file), LAMMPS itself where
//! installed, VTK counts, bad files, atomic writes.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use wrinkling::io::{lammps, vtk};
use wrinkling::model::{Dims, Material, Model};
use wrinkling::network::{build, triangular, Network, NetworkKind, Node, NodeKind, RawFilament};

fn temp_dir(name: &str) -> PathBuf {
    common::scratch_dir("io", name)
}

/// A small sheared triangular network with a deterministic, non-trivial state: every free
/// node displaced in-plane by up to 0.01 and (spatial) out of plane by up to 0.02, against
/// half-bonds of 0.125, so every bond is stretched and every triplet bent.
fn setup(dims: Dims) -> (Network, Model, Vec<f64>) {
    state(triangular::generate(6, 1.5, 1.5).unwrap(), dims)
}

fn state(net: Network, dims: Dims) -> (Network, Model, Vec<f64>) {
    let mut model = Model::new(&net, Material::from_lb(0.05), dims);
    model.gamma = 0.03;
    let d = dims.per_node();
    let x: Vec<f64> = (0..model.dim())
        .map(|k| {
            let amp = if k % d == 2 { 0.02 } else { 0.01 };
            amp * (1.7 * k as f64 + 0.3).sin()
        })
        .collect();
    (net, model, x)
}

/// Tilted rods from `y = 0` to `y = L_y` with irregularly spaced attachment points: every
/// rest length differs (one bond type per segment), and the rods wrap around `x`.
fn irregular_network() -> Network {
    let (lx, ly) = (1.5, 1.5);
    let mut nodes = Vec::new();
    let mut rods = Vec::new();
    for r in 0..5 {
        let a = (35.0 + 27.0 * r as f64).to_radians();
        let dir = [a.cos(), a.sin()];
        let x0 = 0.29 * r as f64;
        let top = ly / dir[1];
        let mut stops = Vec::new();
        let mut s = 0.0;
        let mut k = 0;
        while s < top - 0.05 {
            let kind = if s == 0.0 {
                NodeKind::Boundary
            } else {
                NodeKind::Crosslink
            };
            stops.push((s, nodes.len()));
            nodes.push(Node {
                pos: [(x0 + s * dir[0]).rem_euclid(lx), s * dir[1]],
                kind,
            });
            k += 1;
            s += 0.05 + 0.3 * ((k * (r + 3)) as f64 * 0.77).sin().abs();
        }
        stops.push((top, nodes.len()));
        nodes.push(Node {
            pos: [(x0 + top * dir[0]).rem_euclid(lx), ly],
            kind: NodeKind::Boundary,
        });
        rods.push(RawFilament {
            dir,
            stops,
            period: None,
        });
    }
    build(NetworkKind::Random, lx, ly, nodes, rods)
}

/// The exported cases: the triangular network in both dimensions, the irregular one in 3D.
fn cases() -> Vec<(&'static str, Network, Model, Vec<f64>)> {
    let (n, m, x) = setup(Dims::Spatial);
    let (n2, m2, x2) = setup(Dims::Planar);
    let (n3, m3, x3) = state(irregular_network(), Dims::Spatial);
    vec![
        ("triangular-spatial", n, m, x),
        ("triangular-planar", n2, m2, x2),
        ("irregular-spatial", n3, m3, x3),
    ]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn lammps_data_round_trip_reproduces_the_energy() {
    for (name, net, mut model, x) in cases() {
        let dims = model.dims;
        let dir = temp_dir(&format!("roundtrip-{name}"));
        let files = lammps::write(&dir.join("state.lmp"), &net, &mut model, &x).unwrap();
        assert_eq!(files.script, dir.join("in.state"));
        let data = lammps::read_data(&files.data).unwrap();

        assert_eq!(data.atoms.len(), net.nodes.len());
        assert_eq!(data.bonds.len(), net.bonds.len());
        assert_eq!(data.angles.len(), net.bends.len());
        assert_eq!((data.box_lo[0], data.box_hi[0]), (0.0, net.lx));
        let pos = model.positions(&net, &x);
        for (k, (a, n)) in data.atoms.iter().zip(&net.nodes).enumerate() {
            assert_eq!(a.pos, pos[k], "positions are written exactly");
            let want = match n.kind {
                NodeKind::Crosslink => lammps::TYPE_CROSSLINK,
                NodeKind::Midpoint => lammps::TYPE_MIDPOINT,
                NodeKind::Boundary => lammps::TYPE_BOUNDARY,
            };
            assert_eq!(a.kind, want as usize);
            assert!(a.mol >= 1 && a.mol <= net.filaments.len());
            for c in 1..3 {
                assert!(a.pos[c] > data.box_lo[c] && a.pos[c] < data.box_hi[c]);
            }
        }
        // One bond type per distinct rest length, one angle type per distinct l1 + l2.
        let distinct = |v: Vec<f64>| {
            let mut b: Vec<u64> = v.iter().map(|v| v.to_bits()).collect();
            b.sort_unstable();
            b.dedup();
            b.len()
        };
        let l0 = |k: usize| net.bonds[k].l0;
        assert_eq!(
            data.bond_coeffs.len(),
            distinct((0..net.bonds.len()).map(l0).collect())
        );
        let kappa = model.material.kappa;
        let angle_k = net.bends.iter().map(|t| kappa / (l0(t.a) + l0(t.b)));
        assert_eq!(data.angle_coeffs.len(), distinct(angle_k.collect()));
        println!(
            "{name}: {} bonds, {} bond types, {} angles, {} angle types",
            net.bonds.len(),
            data.bond_coeffs.len(),
            net.bends.len(),
            data.angle_coeffs.len()
        );

        let ours = model.energies(&x);
        let theirs = data.energies();
        assert!(ours.stretch > 0.0 && ours.bend > 0.0);
        println!(
            "{name}: stretch {} vs {} (rel {:.1e}), bend {} vs {} (rel {:.1e})",
            ours.stretch,
            theirs.stretch,
            rel(theirs.stretch, ours.stretch),
            ours.bend,
            theirs.bend,
            rel(theirs.bend, ours.bend)
        );
        assert!(rel(theirs.stretch, ours.stretch) < 1e-10);
        assert!(rel(theirs.bend, ours.bend) < 1e-10);

        let script = fs::read_to_string(&files.script).unwrap();
        assert!(script.contains("read_data       state.lmp"));
        assert!(script.contains("thermo_modify   norm no"));
        assert_eq!(
            script.contains("setforce NULL NULL 0.0"),
            dims == Dims::Planar
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn truncated_or_corrupt_data_files_are_errors() {
    let (net, mut model, x) = setup(Dims::Spatial);
    let dir = temp_dir("cut");
    let path = dir.join("state.lmp");
    lammps::write(&path, &net, &mut model, &x).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    assert!(lammps::parse_data(&text).is_ok());
    // Every cut point in the last 200 bytes (where a cut can still look like a whole file),
    // and every 97th one before; dropping only the final newline loses nothing.
    let n = text.len();
    let cuts = (0..n - 200).step_by(97).chain(n - 200..n - 1);
    for cut in cuts {
        let err = lammps::parse_data(&text[..cut]);
        assert!(err.is_err(), "cut at {cut} of {n} was accepted");
    }
    let bad = dir.join("bad.lmp");
    fs::write(&bad, &text[..n / 2]).unwrap();
    let msg = lammps::read_data(&bad).unwrap_err().to_string();
    println!("truncated file: {msg}");
    assert!(
        msg.contains("bad.lmp") && msg.contains("truncated"),
        "{msg}"
    );
    // Corrupt numbers, ids and sections.
    let atoms_at = text.find("Atoms # angle\n\n").unwrap() + "Atoms # angle\n\n".len();
    let first_atom_end = atoms_at + text[atoms_at..].find('\n').unwrap();
    let corrupt = [
        text.replacen("Atoms # angle\n\n1 ", "Atoms # angle\n\n0 ", 1),
        format!(
            "{}1 1 1 abc 0 0{}",
            &text[..atoms_at],
            &text[first_atom_end..]
        ),
        text.replacen("Bonds\n\n1 1 ", "Bonds\n\n1 99 ", 1),
        text.replacen("Angles\n", "Dihedrals\n", 1),
        text.replacen(" atoms\n", " atomz\n", 1),
    ];
    for c in &corrupt {
        assert_ne!(c, &text, "corruption did not apply");
        let e = lammps::parse_data(c).unwrap_err();
        assert!(e.starts_with("line") || e.contains("section"), "{e}");
    }
    assert!(lammps::read_data(&dir.join("missing.lmp")).is_err());
    fs::remove_dir_all(&dir).unwrap();
}

/// `(points, lines, point_data, cell_data)` counts from a legacy VTK file.
fn vtk_counts(text: &str) -> [usize; 4] {
    let count = |key: &str| {
        let line = text.lines().find(|l| l.starts_with(key)).unwrap();
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    [
        count("POINTS "),
        count("LINES "),
        count("POINT_DATA "),
        count("CELL_DATA "),
    ]
}

#[test]
fn vtk_has_one_line_per_bond_and_the_energy() {
    let (net, mut model, x) = setup(Dims::Spatial);
    let dir = temp_dir("vtk");
    let path = dir.join("state.vtk");
    let counts = vtk::write(&path, &net, &mut model, &x).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    // Bonds across the periodic boundary, found independently from the wrapped positions.
    let pos = model.positions(&net, &x);
    let crossing = net
        .bonds
        .iter()
        .filter(|b| (pos[b.j][0] - pos[b.i][0]).abs() > 0.5 * net.lx)
        .count();
    assert!(crossing > 0, "the test network should wrap");
    let points = net.nodes.len() + crossing;
    assert_eq!(
        vtk_counts(&text),
        [points, net.bonds.len(), points, net.bonds.len()]
    );
    assert_eq!(counts.points, points);
    // Every line is a bond with its true length, including those across the boundary.
    let lines: Vec<&str> = text.lines().collect();
    let p0 = lines.iter().position(|l| l.starts_with("POINTS")).unwrap() + 1;
    let pts: Vec<[f64; 3]> = lines[p0..p0 + points]
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let l0 = lines.iter().position(|l| l.starts_with("LINES")).unwrap() + 1;
    let geo = wrinkling::io::Geometry::new(&net, &model, &x).unwrap();
    for (k, l) in lines[l0..l0 + net.bonds.len()].iter().enumerate() {
        let v: Vec<usize> = l.split_whitespace().map(|t| t.parse().unwrap()).collect();
        assert_eq!(v[0], 2);
        let (a, b) = (pts[v[1]], pts[v[2]]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let g = geo.bond_vectors[k];
        let want = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
        assert!((len - want).abs() < 1e-12, "bond {k}: {len} vs {want}");
    }
    // Per-bond energies sum to the total.
    let c0 = lines
        .iter()
        .position(|l| l.starts_with("SCALARS energy"))
        .unwrap()
        + 2;
    let sum: f64 = lines[c0..c0 + net.bonds.len()]
        .iter()
        .map(|l| l.parse::<f64>().unwrap())
        .sum();
    assert!(rel(sum, model.energy(&x)) < 1e-12);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bond_longer_than_half_the_cell_is_refused() {
    let (net, mut model, mut x) = setup(Dims::Spatial);
    // Move one free node by 0.8 L_x... in x: its bonds now span more than L_x / 2.
    x[0] += 0.8 * net.lx;
    let dir = temp_dir("refuse");
    let err = lammps::write(&dir.join("s.lmp"), &net, &mut model, &x).unwrap_err();
    assert!(err.to_string().contains("half the cell"), "{err}");
    assert!(vtk::write(&dir.join("s.vtk"), &net, &mut model, &x).is_err());
    assert_eq!(fs::read_dir(&dir).unwrap().count(), 0, "nothing written");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn atomic_writes_leave_only_the_targets() {
    let (net, mut model, x) = setup(Dims::Spatial);
    let dir = temp_dir("atomic");
    // Twice, so that existing files are replaced.
    for _ in 0..2 {
        lammps::write(&dir.join("network.lmp"), &net, &mut model, &x).unwrap();
        vtk::write(&dir.join("network.vtk"), &net, &mut model, &x).unwrap();
        wrinkling::io::write_json_atomic(&dir.join("summary.json"), &net.stats()).unwrap();
    }
    let mut names: Vec<String> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["in.network", "network.lmp", "network.vtk", "summary.json"]
    );
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["bonds"], net.bonds.len());
    fs::remove_dir_all(&dir).unwrap();
}

/// The LAMMPS binary, if one is on `PATH`.
fn lammps_binary() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["lmp", "lmp_serial", "lammps"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// Runs `lmp -in <script>` in the script's directory and returns `[pe, ebond, eangle]`.
fn run_lammps(lmp: &Path, script: &Path) -> [f64; 3] {
    let out = std::process::Command::new(lmp)
        .args(["-in", script.file_name().unwrap().to_str().unwrap()])
        .args(["-log", "none"])
        .env("OMP_NUM_THREADS", "1")
        .current_dir(script.parent().unwrap())
        .output()
        .expect("cannot start LAMMPS");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "LAMMPS failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for w in stdout.lines().filter(|l| l.contains("WARNING")) {
        println!("LAMMPS {w}");
    }
    let lines: Vec<&str> = stdout.lines().collect();
    let h = lines
        .iter()
        .position(|l| l.split_whitespace().next() == Some("Step"))
        .unwrap_or_else(|| panic!("no thermo header in LAMMPS output:\n{stdout}"));
    let header: Vec<&str> = lines[h].split_whitespace().collect();
    assert_eq!(header, ["Step", "PotEng", "E_bond", "E_angle"]);
    let v: Vec<f64> = lines[h + 1]
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

#[test]
fn lammps_run_0_agrees_with_our_energy() {
    let Some(lmp) = lammps_binary() else {
        // CI installs LAMMPS and sets this, so the comparison cannot silently vanish there.
        assert!(
            std::env::var_os("WRINKLING_REQUIRE_LAMMPS").is_none(),
            "WRINKLING_REQUIRE_LAMMPS is set but no LAMMPS binary is on PATH"
        );
        println!("NOTE: LAMMPS (lmp) not on PATH; skipping the LAMMPS comparison");
        return;
    };
    for (name, net, mut model, x) in cases() {
        let dir = temp_dir(&format!("lammps-{name}"));
        let files = lammps::write(&dir.join("state.lmp"), &net, &mut model, &x).unwrap();
        let [pe, ebond, eangle] = run_lammps(&lmp, &files.script);
        let ours = model.energies(&x);
        println!(
            "{name}: LAMMPS pe {pe} ebond {ebond} eangle {eangle}; ours {} {} {}; rel {:.1e} {:.1e} {:.1e}",
            ours.total(),
            ours.stretch,
            ours.bend,
            rel(pe, ours.total()),
            rel(ebond, ours.stretch),
            rel(eangle, ours.bend)
        );
        assert!(rel(ebond, ours.stretch) < 1e-8);
        assert!(rel(eangle, ours.bend) < 1e-8);
        assert!(rel(pe, ours.total()) < 1e-8);
        fs::remove_dir_all(&dir).unwrap();
    }
}
