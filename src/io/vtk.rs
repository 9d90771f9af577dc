//! Legacy ASCII VTK (POLYDATA) export of a network state, for ParaView.
//!
//! Layout (legacy VTK has no comments beyond its title line, so it is documented here):
//! - `POINTS`: first every network node at its absolute position (node `k` is point `k`, `x`
//!   wrapped into `[0, L_x)`), then one extra point per bond that crosses the periodic `x`
//!   boundary: the bond's far end drawn unwrapped, at `p_i + b` with `b` the exact deformed
//!   bond vector. Every bond is therefore drawn with its true length, none spans the cell.
//! - `LINES`: one 2-point line per bond, in bond order (cell `k` is bond `k`).
//! - `POINT_DATA`: `z` (out-of-plane displacement), `kind` (0 cross-link, 1 midpoint,
//!   2 boundary node) and `node` (network node index; an extra point carries its node's).
//! - `CELL_DATA`: `energy` per bond ([`Model::bond_energies`]: stretching plus half of each
//!   adjacent bending term, so the cells sum to the total energy) and `filament` (index, -1 if
//!   none).

use super::atomic::write_atomic;
use super::{filament_indices, Geometry};
use crate::error::Error;
use crate::model::Model;
use crate::network::{Network, NodeKind};
use std::fmt::Write as _;
use std::path::Path;

/// Point and line counts of a written file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VtkCounts {
    /// Network nodes plus one duplicate per bond across the periodic boundary.
    pub points: usize,
    pub lines: usize,
}

/// Writes the VTK file for state `x` of `model` atomically.
pub fn write(path: &Path, net: &Network, model: &mut Model, x: &[f64]) -> Result<VtkCounts, Error> {
    let geo = Geometry::new(net, model, x).map_err(|e| Error::write(path, e))?;
    let energy = model.bond_energies(x);
    let e = model.energies(x);
    let (bond_fil, _) = filament_indices(net);

    // Far end of every bond: its own node, or an unwrapped duplicate across the boundary.
    let mut extra: Vec<([f64; 3], usize)> = Vec::new();
    let ends: Vec<usize> = net
        .bonds
        .iter()
        .zip(&geo.bond_vectors)
        .map(|(bond, b)| {
            let p = geo.positions[bond.i];
            let end_x = p[0] + b[0];
            // Equal to node j's `x` up to rounding, or off by a whole cell width.
            if (end_x - geo.positions[bond.j][0]).abs() < 0.5 * net.lx {
                bond.j
            } else {
                extra.push(([end_x, p[1] + b[1], p[2] + b[2]], bond.j));
                net.nodes.len() + extra.len() - 1
            }
        })
        .collect();
    let points = net.nodes.len() + extra.len();
    let kind = |k: usize| match net.nodes[k].kind {
        NodeKind::Crosslink => 0,
        NodeKind::Midpoint => 1,
        NodeKind::Boundary => 2,
    };

    let mut s = String::new();
    let _ = writeln!(s, "# vtk DataFile Version 3.0");
    // The title line is limited to 256 characters.
    let title = format!(
        "wrinkling {} network L_x={} L_y={} gamma={} {:?} E_stretch={} E_bend={}",
        net.kind, net.lx, net.ly, model.gamma, model.dims, e.stretch, e.bend
    );
    let _ = writeln!(s, "{}", title.chars().take(255).collect::<String>());
    let _ = writeln!(s, "ASCII\nDATASET POLYDATA");
    let _ = writeln!(s, "POINTS {points} double");
    for p in geo.positions.iter().chain(extra.iter().map(|(p, _)| p)) {
        let _ = writeln!(s, "{} {} {}", p[0], p[1], p[2]);
    }
    let nb = net.bonds.len();
    let _ = writeln!(s, "LINES {nb} {}", 3 * nb);
    for (bond, end) in net.bonds.iter().zip(&ends) {
        let _ = writeln!(s, "2 {} {end}", bond.i);
    }
    let node_of = |q: usize| {
        if q < net.nodes.len() {
            q
        } else {
            extra[q - net.nodes.len()].1
        }
    };
    let all_points: Vec<[f64; 3]> = geo
        .positions
        .iter()
        .copied()
        .chain(extra.iter().map(|(p, _)| *p))
        .collect();
    let _ = writeln!(s, "POINT_DATA {points}");
    let _ = writeln!(s, "SCALARS z double 1\nLOOKUP_TABLE default");
    for p in &all_points {
        let _ = writeln!(s, "{}", p[2]);
    }
    let _ = writeln!(s, "SCALARS kind int 1\nLOOKUP_TABLE default");
    for q in 0..points {
        let _ = writeln!(s, "{}", kind(node_of(q)));
    }
    let _ = writeln!(s, "SCALARS node int 1\nLOOKUP_TABLE default");
    for q in 0..points {
        let _ = writeln!(s, "{}", node_of(q));
    }
    let _ = writeln!(s, "CELL_DATA {nb}");
    let _ = writeln!(s, "SCALARS energy double 1\nLOOKUP_TABLE default");
    for v in &energy {
        let _ = writeln!(s, "{v}");
    }
    let _ = writeln!(s, "SCALARS filament int 1\nLOOKUP_TABLE default");
    for f in &bond_fil {
        let _ = writeln!(s, "{}", f.map_or(-1, |f| f as i64));
    }
    write_atomic(path, s.as_bytes())?;
    Ok(VtkCounts { points, lines: nb })
}
