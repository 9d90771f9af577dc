//! LAMMPS export of a network state, and a reader for the data files written here.
//!
//! The energy of docs/model.md ("Energy") maps onto two stock LAMMPS styles:
//! - stretching `(mu/2)(r - l0)^2 / l0` is `bond_style harmonic`, `E = K (r - r0)^2`, with
//!   `K = mu / (2 l0)` and `r0 = l0`;
//! - bending `kappa theta^2 / (l1 + l2)`, `theta` the turning angle, is `angle_style harmonic`,
//!   `E = K (phi - phi0)^2` with `phi = pi - theta` the bond angle, `K = kappa / (l1 + l2)` and
//!   `phi0 = 180` degrees.
//!
//! Not exported: the compression barrier of bonds shorter than `l0/4`
//! ([`crate::model::kernels::barrier`]), which no stock bond style has. It is zero in every
//! state whose bonds are all longer, so there the two energies agree exactly.
//!
//! Rest lengths differ from bond to bond, so coefficients are per type: **one bond type per
//! distinct `(K, r0)` and one angle type per distinct `K`** (exact `f64` values, numbered in
//! order of first appearance). A triangular network then has a handful of types, a random one
//! about one per segment; both are fine for LAMMPS and keep the file exact.
//!
//! Atoms are `id mol type x y z`: `mol` is the filament index + 1 (a cross-link shared by
//! several filaments gets the first one), types are [`TYPE_CROSSLINK`], [`TYPE_MIDPOINT`] and
//! [`TYPE_BOUNDARY`]. `x` is periodic with box `0..L_x`; positions are wrapped and LAMMPS
//! recovers each bond by the minimum image, which [`Geometry::new`] guarantees is the right one
//! (every bond's `x` extent is below `L_x / 2`). Image flags are all zero: no consistent
//! choice exists (a ring filament of a triangular network winds once around `x`), so LAMMPS
//! warns "Inconsistent image flags", which is harmless here. `y` and `z` are not periodic; the
//! data file's box contains all nodes with a margin of [`BOX_MARGIN`] (more than the default
//! lj neighbour skin, 0.3), and the script shrink-wraps with that box as minimum
//! (`boundary p m m`), so a minimisation run in LAMMPS cannot lose atoms.
//!
//! Every number is written in Rust's shortest round-trip form, so reading a file back gives the
//! same `f64` bits. Our data files end with the comment line [`END_MARKER`]; the reader demands
//! it, so a truncated file is always an error rather than a smaller network.

use super::atomic::write_atomic;
use super::{filament_indices, Geometry};
use crate::error::Error;
use crate::model::{Dims, Energies, Model};
use crate::network::{Network, NodeKind};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Atom type of a cross-link (free).
pub const TYPE_CROSSLINK: u32 = 1;
/// Atom type of a segment midpoint (free).
pub const TYPE_MIDPOINT: u32 = 2;
/// Atom type of a boundary node (clamped by the input script).
pub const TYPE_BOUNDARY: u32 = 3;
/// Margin of the data file's `y` and `z` box around the nodes, in units of `L`.
pub const BOX_MARGIN: f64 = 0.5;
/// The last line of every data file written here.
pub const END_MARKER: &str = "# end of wrinkling data file";

/// Where [`write`] put the two files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LammpsFiles {
    pub data: PathBuf,
    pub script: PathBuf,
}

/// The input script that belongs to a data file: `DIR/in.<stem>` for `DIR/<stem>.<ext>`
/// (`network.lmp` -> `in.network`).
pub fn script_path(data: &Path) -> PathBuf {
    let stem = data
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "data".into());
    data.with_file_name(format!("in.{stem}"))
}

/// Writes the data file at `data` and its input script next to it (see [`script_path`]),
/// each atomically.
pub fn write(
    data: &Path,
    net: &Network,
    model: &mut Model,
    x: &[f64],
) -> Result<LammpsFiles, Error> {
    let geo = Geometry::new(net, model, x).map_err(|e| Error::write(data, e))?;
    let energies = model.energies(x);
    let text = data_file(net, model, &geo, energies);
    write_atomic(data, text.as_bytes())?;
    let script = script_path(data);
    let name = data
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .ok_or_else(|| Error::write(data, "not a file name"))?;
    // Longest bond, deformed or at rest (LAMMPS estimates its own need from the rest lengths).
    let max_bond = geo
        .bond_vectors
        .iter()
        .map(|b| norm(*b))
        .chain(net.bonds.iter().map(|b| b.l0))
        .fold(0.0f64, f64::max);
    let text = input_script(&name, model.dims, max_bond, energies);
    write_atomic(&script, text.as_bytes())?;
    Ok(LammpsFiles {
        data: data.to_path_buf(),
        script,
    })
}

/// Assigns type numbers (from 1) to distinct keys in order of first appearance.
struct Types<K> {
    index: HashMap<K, usize>,
    values: Vec<[f64; 2]>,
}

impl<K: std::hash::Hash + Eq> Types<K> {
    fn new() -> Self {
        Types {
            index: HashMap::new(),
            values: Vec::new(),
        }
    }
    fn get(&mut self, key: K, value: [f64; 2]) -> usize {
        let n = self.values.len();
        let t = *self.index.entry(key).or_insert(n);
        if t == n {
            self.values.push(value);
        }
        t + 1
    }
}

fn atom_type(kind: NodeKind) -> u32 {
    match kind {
        NodeKind::Crosslink => TYPE_CROSSLINK,
        NodeKind::Midpoint => TYPE_MIDPOINT,
        NodeKind::Boundary => TYPE_BOUNDARY,
    }
}

/// The text of the data file.
fn data_file(net: &Network, model: &Model, geo: &Geometry, e: Energies) -> String {
    let (mu, kappa) = (model.material.mu, model.material.kappa);
    let mut bond_types = Types::new();
    let bond_type: Vec<usize> = net
        .bonds
        .iter()
        .map(|b| {
            let (k, r0) = (mu / (2.0 * b.l0), b.l0);
            bond_types.get((k.to_bits(), r0.to_bits()), [k, r0])
        })
        .collect();
    let mut angle_types = Types::new();
    let angle_type: Vec<usize> = net
        .bends
        .iter()
        .map(|t| {
            let k = kappa / (net.bonds[t.a].l0 + net.bonds[t.b].l0);
            angle_types.get(k.to_bits(), [k, 180.0])
        })
        .collect();
    let (_, node_fil) = filament_indices(net);

    let (mut ylo, mut yhi, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for p in &geo.positions {
        ylo = ylo.min(p[1]);
        yhi = yhi.max(p[1]);
        zmax = zmax.max(p[2].abs());
    }
    if geo.positions.is_empty() {
        (ylo, yhi) = (0.0, net.ly);
    }
    let margin = BOX_MARGIN;

    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        "LAMMPS data file written by wrinkling (units lj, atom_style angle)"
    );
    let _ = writeln!(
        s,
        "# {} network, L_x = {}, L_y = {}, gamma = {}, {:?} state, mu = {}, kappa = {}",
        net.kind, net.lx, net.ly, model.gamma, model.dims, mu, kappa
    );
    let _ = writeln!(
        s,
        "# energy (wrinkling, units mu*L): stretch = {}, bend = {}, total = {}",
        e.stretch,
        e.bend,
        e.total()
    );
    let _ = writeln!(
        s,
        "# atom types: {TYPE_CROSSLINK} cross-link, {TYPE_MIDPOINT} midpoint, {TYPE_BOUNDARY} \
         boundary node (clamped); mol = filament index + 1"
    );
    let _ = writeln!(
        s,
        "# bonds: harmonic K (r - r0)^2, K = mu/(2 l0), r0 = l0; one type per distinct (K, r0)"
    );
    let _ = writeln!(
        s,
        "# angles: harmonic K (phi - 180 deg)^2, K = kappa/(l1 + l2); one type per distinct K"
    );
    let _ = writeln!(
        s,
        "# x periodic (wrapped positions, bonds by minimum image); y, z not periodic"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "{} atoms", net.nodes.len());
    let _ = writeln!(s, "{} bonds", net.bonds.len());
    let _ = writeln!(s, "{} angles", net.bends.len());
    let _ = writeln!(s);
    let _ = writeln!(s, "3 atom types");
    let _ = writeln!(s, "{} bond types", bond_types.values.len());
    let _ = writeln!(s, "{} angle types", angle_types.values.len());
    let _ = writeln!(s);
    let _ = writeln!(s, "0 {} xlo xhi", net.lx);
    let _ = writeln!(s, "{} {} ylo yhi", ylo - margin, yhi + margin);
    let _ = writeln!(s, "{} {} zlo zhi", -(zmax + margin), zmax + margin);
    let _ = writeln!(s, "\nMasses\n");
    for t in 1..=3 {
        let _ = writeln!(s, "{t} 1");
    }
    if !bond_types.values.is_empty() {
        let _ = writeln!(s, "\nBond Coeffs # harmonic\n");
        for (t, [k, r0]) in bond_types.values.iter().enumerate() {
            let _ = writeln!(s, "{} {k} {r0}", t + 1);
        }
    }
    if !angle_types.values.is_empty() {
        let _ = writeln!(s, "\nAngle Coeffs # harmonic\n");
        for (t, [k, phi0]) in angle_types.values.iter().enumerate() {
            let _ = writeln!(s, "{} {k} {phi0}", t + 1);
        }
    }
    let _ = writeln!(s, "\nAtoms # angle\n");
    for (k, (n, p)) in net.nodes.iter().zip(&geo.positions).enumerate() {
        let mol = node_fil[k].map_or(0, |f| f + 1);
        let _ = writeln!(
            s,
            "{} {mol} {} {} {} {}",
            k + 1,
            atom_type(n.kind),
            p[0],
            p[1],
            p[2]
        );
    }
    if !net.bonds.is_empty() {
        let _ = writeln!(s, "\nBonds\n");
        for (k, (b, t)) in net.bonds.iter().zip(&bond_type).enumerate() {
            let _ = writeln!(s, "{} {t} {} {}", k + 1, b.i + 1, b.j + 1);
        }
    }
    if !net.bends.is_empty() {
        let _ = writeln!(s, "\nAngles\n");
        for (k, (a, t)) in net.bends.iter().zip(&angle_type).enumerate() {
            let (b1, b2) = (&net.bonds[a.a], &net.bonds[a.b]);
            let _ = writeln!(s, "{} {t} {} {} {}", k + 1, b1.i + 1, b1.j + 1, b2.j + 1);
        }
    }
    let _ = writeln!(s, "\n{END_MARKER}");
    s
}

/// The input script for data file `data_name` (in the same directory).
fn input_script(data_name: &str, dims: Dims, max_bond: f64, e: Energies) -> String {
    // Ghost atoms must reach every atom of a bending triplet (two bonds) across the periodic
    // boundary; without a pair style LAMMPS would otherwise keep only the neighbour skin.
    let cutoff = 3.0 * max_bond + 0.3;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# LAMMPS input for {data_name}, written by wrinkling.\n\
         # Run it in this directory: lmp -in <this file>\n\
         # At run 0, pe = ebond + eangle equals the wrinkling energy (units mu*L):\n\
         #   stretch = {}, bend = {}, total = {}\n\
         # Bond and angle coefficients are in the data file (one type per distinct value).\n",
        e.stretch,
        e.bend,
        e.total()
    );
    let _ = writeln!(s, "units           lj");
    let _ = writeln!(s, "atom_style      angle");
    let _ = writeln!(s, "dimension       3");
    let _ = writeln!(
        s,
        "boundary        p m m   # x periodic; y, z shrink-wrapped, at least the data file's box"
    );
    let _ = writeln!(s, "bond_style      harmonic");
    let _ = writeln!(s, "angle_style     harmonic");
    let _ = writeln!(
        s,
        "comm_modify     cutoff {cutoff}   # ghosts must span two bonds (longest bond {max_bond})"
    );
    let _ = writeln!(
        s,
        "atom_modify     sort 0 0.0   # no pair style, hence no bin size to sort atoms by"
    );
    let _ = writeln!(
        s,
        "read_data       {data_name}   # warns 'Inconsistent image flags': harmless, bonds use the minimum image"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "group           boundary type {TYPE_BOUNDARY}");
    let _ = writeln!(
        s,
        "fix             clamp boundary setforce 0.0 0.0 0.0   # boundary nodes stay put"
    );
    if dims == Dims::Planar {
        let _ = writeln!(
            s,
            "fix             plane all setforce NULL NULL 0.0   # planar state: z stays 0"
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "thermo_style    custom step pe ebond eangle");
    let _ = writeln!(
        s,
        "thermo_modify   norm no format float %.17g   # absolute energies, all digits"
    );
    let _ = writeln!(s, "run             0");
    let _ = writeln!(
        s,
        "\n# To relax in LAMMPS instead (note: angle_style harmonic caps 1/sin(theta) at 1000, so\n\
         # its forces are inaccurate for nearly straight triplets; energies are exact):\n\
         # min_style cg\n\
         # minimize 0.0 1.0e-8 100000 1000000"
    );
    s
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// One atom of a data file.
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    pub mol: usize,
    /// Atom type (1-based, as in the file).
    pub kind: usize,
    pub pos: [f64; 3],
}

/// One bond: its type (1-based) and its atoms (0-based indices into [`LammpsData::atoms`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DataBond {
    pub kind: usize,
    pub atoms: [usize; 2],
}

/// One angle: its type (1-based) and its atoms (0-based; the middle one is the vertex).
#[derive(Clone, Debug, PartialEq)]
pub struct DataAngle {
    pub kind: usize,
    pub atoms: [usize; 3],
}

/// The content of a data file written by [`write`]. Atoms, bonds and angles are stored in
/// order of their ids (id `k` at index `k - 1`).
#[derive(Clone, Debug, PartialEq)]
pub struct LammpsData {
    pub box_lo: [f64; 3],
    pub box_hi: [f64; 3],
    pub atom_types: usize,
    pub atoms: Vec<Atom>,
    /// `[K, r0]` of bond type `t` at index `t - 1`.
    pub bond_coeffs: Vec<[f64; 2]>,
    /// `[K, phi0 in degrees]` of angle type `t` at index `t - 1`.
    pub angle_coeffs: Vec<[f64; 2]>,
    pub bonds: Vec<DataBond>,
    pub angles: Vec<DataAngle>,
}

impl LammpsData {
    /// Minimum-image vector from atom `i` to atom `j`, periodic in `x` only.
    pub fn vector(&self, i: usize, j: usize) -> [f64; 3] {
        let (p, q) = (self.atoms[i].pos, self.atoms[j].pos);
        let lx = self.box_hi[0] - self.box_lo[0];
        let dx = q[0] - p[0];
        [dx - lx * (dx / lx).round(), q[1] - p[1], q[2] - p[2]]
    }

    /// The energy LAMMPS assigns to this file with harmonic bonds and angles, recomputed
    /// independently of [`Model`]: bonds `K (r - r0)^2`, angles `K (phi - phi0)^2` with the bond
    /// angle `phi` from `atan2` (accurate near straight, unlike `acos`).
    pub fn energies(&self) -> Energies {
        let stretch: Vec<f64> = self
            .bonds
            .iter()
            .map(|b| {
                let [k, r0] = self.bond_coeffs[b.kind - 1];
                let dr = norm(self.vector(b.atoms[0], b.atoms[1])) - r0;
                k * dr * dr
            })
            .collect();
        let bend: Vec<f64> = self
            .angles
            .iter()
            .map(|a| {
                let [k, phi0] = self.angle_coeffs[a.kind - 1];
                let [i, j, l] = a.atoms;
                let (u, v) = (self.vector(j, i), self.vector(j, l));
                let cross = [
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ];
                let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
                // phi - phi0 = (pi - phi0) - (pi - phi); pi - phi = atan2(|u x v|, -u.v) is the
                // turning angle, and pi - phi0 is exactly 0 for phi0 = 180.
                let turning = libm::atan2(norm(cross), -dot);
                let dphi = (180.0 - phi0).to_radians() - turning;
                k * dphi * dphi
            })
            .collect();
        Energies {
            stretch: crate::numerics::sum(&stretch),
            bend: crate::numerics::sum(&bend),
        }
    }
}

/// Reads a data file written by [`write`]. Any deviation from that format (missing or short
/// sections, bad numbers, ids out of range, no end marker) is an [`Error::Read`] naming the
/// line.
pub fn read_data(path: &Path) -> Result<LammpsData, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::read(path, e))?;
    parse_data(&text).map_err(|e| Error::read(path, e))
}

/// Section keywords of a data file, longest first so that `Bond Coeffs` is not `Bonds`.
const SECTIONS: [&str; 6] = [
    "Bond Coeffs",
    "Angle Coeffs",
    "Masses",
    "Atoms",
    "Bonds",
    "Angles",
];

/// Parses the text of a data file written by [`write`]; the error is a one-line reason.
pub fn parse_data(text: &str) -> Result<LammpsData, String> {
    // Checked first: a cut file most often fails here, and this names the cause plainly.
    let last = text.lines().rev().find(|l| !l.trim().is_empty());
    if last.map(str::trim) != Some(END_MARKER) {
        return Err(format!(
            "no final `{END_MARKER}` line: the file is truncated or not written by wrinkling"
        ));
    }
    // (1-based line number, content without comment), blank lines dropped; line 1 is the title.
    let mut lines = text
        .lines()
        .enumerate()
        .skip(1)
        .map(|(n, l)| (n + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty())
        .peekable();

    let mut counts: HashMap<&str, usize> = HashMap::new();
    let mut bounds: [Option<[f64; 2]>; 3] = [None; 3];
    while let Some(&(n, line)) = lines.peek() {
        if SECTIONS.iter().any(|s| line.starts_with(s)) {
            break;
        }
        lines.next();
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.as_slice() {
            [v, key @ ("atoms" | "bonds" | "angles")] => {
                counts.insert(key, parse_int(v, n)?);
            }
            [v, "atom" | "bond" | "angle", "types"] => {
                let key = match f[1] {
                    "atom" => "atom types",
                    "bond" => "bond types",
                    _ => "angle types",
                };
                counts.insert(key, parse_int(v, n)?);
            }
            [lo, hi, a, b] if a.len() == 3 && b.len() == 3 && &a[1..] == "lo" => {
                let axis = match (*a, *b) {
                    ("xlo", "xhi") => 0,
                    ("ylo", "yhi") => 1,
                    ("zlo", "zhi") => 2,
                    _ => return Err(format!("line {n}: unknown box line `{line}`")),
                };
                let (lo, hi) = (parse_f64(lo, n)?, parse_f64(hi, n)?);
                if hi <= lo {
                    return Err(format!("line {n}: empty box `{line}`"));
                }
                bounds[axis] = Some([lo, hi]);
            }
            _ => return Err(format!("line {n}: unknown header line `{line}`")),
        }
    }
    let count = |key: &str| {
        counts
            .get(key)
            .copied()
            .ok_or_else(|| format!("header has no `{key}` line"))
    };
    let (n_atoms, n_bonds, n_angles) = (count("atoms")?, count("bonds")?, count("angles")?);
    let (n_atom_t, n_bond_t) = (count("atom types")?, count("bond types")?);
    let n_angle_t = counts.get("angle types").copied().unwrap_or(0);
    let mut bx = [[0.0; 2]; 3];
    for (axis, b) in bounds.iter().enumerate() {
        let c = ['x', 'y', 'z'][axis];
        bx[axis] = b.ok_or_else(|| format!("header has no `{c}lo {c}hi` line"))?;
    }

    let mut data = LammpsData {
        box_lo: [bx[0][0], bx[1][0], bx[2][0]],
        box_hi: [bx[0][1], bx[1][1], bx[2][1]],
        atom_types: n_atom_t,
        atoms: Vec::new(),
        bond_coeffs: vec![[f64::NAN; 2]; n_bond_t],
        angle_coeffs: vec![[f64::NAN; 2]; n_angle_t],
        bonds: Vec::new(),
        angles: Vec::new(),
    };
    let mut atoms: Vec<Option<Atom>> = vec![None; n_atoms];
    let mut bonds: Vec<Option<DataBond>> = vec![None; n_bonds];
    let mut angles: Vec<Option<DataAngle>> = vec![None; n_angles];
    let mut seen: Vec<&str> = Vec::new();

    while let Some((n, line)) = lines.next() {
        let name = SECTIONS
            .iter()
            .copied()
            .find(|s| line == *s)
            .ok_or_else(|| format!("line {n}: expected a section name, found `{line}`"))?;
        if seen.contains(&name) {
            return Err(format!("line {n}: second `{name}` section"));
        }
        seen.push(name);
        let rows = match name {
            "Masses" => n_atom_t,
            "Bond Coeffs" => n_bond_t,
            "Angle Coeffs" => n_angle_t,
            "Atoms" => n_atoms,
            "Bonds" => n_bonds,
            _ => n_angles,
        };
        for r in 0..rows {
            let (n, line) = lines.next().ok_or_else(|| {
                format!("file ends in section `{name}` after {r} of {rows} lines (truncated?)")
            })?;
            let f: Vec<&str> = line.split_whitespace().collect();
            let want = match name {
                "Masses" => 2,
                "Bond Coeffs" | "Angle Coeffs" => 3,
                "Atoms" => 6,
                "Bonds" => 4,
                _ => 5,
            };
            if f.len() != want {
                return Err(format!(
                    "line {n}: `{name}` lines have {want} fields, found {} in `{line}`",
                    f.len()
                ));
            }
            let id = parse_id(f[0], rows, n)?;
            match name {
                "Masses" => {
                    parse_f64(f[1], n)?;
                }
                "Bond Coeffs" | "Angle Coeffs" => {
                    let table = if name == "Bond Coeffs" {
                        &mut data.bond_coeffs
                    } else {
                        &mut data.angle_coeffs
                    };
                    if !table[id][0].is_nan() {
                        return Err(format!("line {n}: {name} of type {} given twice", id + 1));
                    }
                    table[id] = [parse_f64(f[1], n)?, parse_f64(f[2], n)?];
                }
                "Atoms" => {
                    let atom = Atom {
                        mol: parse_int(f[1], n)?,
                        kind: parse_id(f[2], n_atom_t, n)? + 1,
                        pos: [
                            parse_f64(f[3], n)?,
                            parse_f64(f[4], n)?,
                            parse_f64(f[5], n)?,
                        ],
                    };
                    if atoms[id].replace(atom).is_some() {
                        return Err(format!("line {n}: atom {} defined twice", id + 1));
                    }
                }
                "Bonds" => {
                    let b = DataBond {
                        kind: parse_id(f[1], n_bond_t, n)? + 1,
                        atoms: [parse_id(f[2], n_atoms, n)?, parse_id(f[3], n_atoms, n)?],
                    };
                    if bonds[id].replace(b).is_some() {
                        return Err(format!("line {n}: bond {} defined twice", id + 1));
                    }
                }
                _ => {
                    let a = DataAngle {
                        kind: parse_id(f[1], n_angle_t, n)? + 1,
                        atoms: [
                            parse_id(f[2], n_atoms, n)?,
                            parse_id(f[3], n_atoms, n)?,
                            parse_id(f[4], n_atoms, n)?,
                        ],
                    };
                    if angles[id].replace(a).is_some() {
                        return Err(format!("line {n}: angle {} defined twice", id + 1));
                    }
                }
            }
        }
    }
    for (name, needed) in [
        ("Masses", n_atom_t),
        ("Bond Coeffs", n_bond_t),
        ("Angle Coeffs", n_angle_t),
        ("Atoms", n_atoms),
        ("Bonds", n_bonds),
        ("Angles", n_angles),
    ] {
        if needed > 0 && !seen.contains(&name) {
            return Err(format!("no `{name}` section (truncated?)"));
        }
    }
    // Each section had exactly `rows` lines with distinct ids in 1..=rows, so all are present;
    // coefficient ids are distinct too, so every coefficient was set.
    data.atoms = atoms.into_iter().flatten().collect();
    data.bonds = bonds.into_iter().flatten().collect();
    data.angles = angles.into_iter().flatten().collect();
    Ok(data)
}

fn parse_int(s: &str, line: usize) -> Result<usize, String> {
    s.parse()
        .map_err(|_| format!("line {line}: `{s}` is not a non-negative integer"))
}

/// A 1-based id in `1..=max`, returned 0-based.
fn parse_id(s: &str, max: usize, line: usize) -> Result<usize, String> {
    let v = parse_int(s, line)?;
    if v == 0 || v > max {
        return Err(format!("line {line}: id {v} outside 1..={max}"));
    }
    Ok(v - 1)
}

fn parse_f64(s: &str, line: usize) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("line {line}: `{s}` is not a finite number")),
    }
}
