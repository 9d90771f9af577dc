//! Exports a user can open elsewhere and safe file writing.
//!
//! - [`lammps`]: a LAMMPS data file (units lj, atom_style angle, `bond_style harmonic`,
//!   `angle_style harmonic`) and an input script whose `run 0` energy equals ours
//!   (docs/model.md, "Energy"), plus a reader for our own data files.
//! - [`vtk`]: a legacy VTK POLYDATA file for ParaView (nodes, bonds, `z`, per-bond energy).
//! - [`atomic`]: write-to-temporary, fsync, rename, so no half-written file is ever visible.
//!
//! Both exports take the network, the model (for `gamma`, the material and the state layout)
//! and the state `x`, and share [`Geometry`]: absolute node positions and the exact deformed
//! bond vectors, from which periodic images are resolved.

pub mod atomic;
pub mod cache;
pub mod lammps;
pub mod parquet;
pub mod vtk;

pub use atomic::{write_atomic, write_json_atomic};
pub use lammps::{read_data, LammpsData, LammpsFiles};

use crate::error::Error;
use crate::model::Model;
use crate::network::Network;

/// Absolute positions and bond vectors of a state, checked for export.
#[derive(Clone, Debug)]
pub struct Geometry {
    /// `A(gamma) p_ref + w` for every network node, `x` wrapped into `[0, L_x)`.
    pub positions: Vec<[f64; 3]>,
    /// Deformed bond vector `A(gamma) b0 + w_j - w_i` of every bond (exact, not a difference of
    /// wrapped positions).
    pub bond_vectors: Vec<[f64; 3]>,
}

impl Geometry {
    /// Positions and bond vectors of `net` at state `x` of `model`.
    ///
    /// Fails if a coordinate is not finite, or if a bond's `x` extent is not below `L_x / 2`:
    /// files store wrapped positions, and readers (LAMMPS included) recover a bond from them by
    /// the minimum image, which is only the right image below half the cell width.
    pub fn new(net: &Network, model: &Model, x: &[f64]) -> Result<Self, Error> {
        if x.len() != model.dim() {
            return Err(Error::invalid(
                "state",
                x.len(),
                &format!("must have the model's {} degrees of freedom", model.dim()),
            ));
        }
        let bond_vectors = model.bond_vectors(x);
        for (k, v) in bond_vectors.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(Error::invalid("state", "non-finite", "must be finite"));
            }
            if v[0].abs() >= 0.5 * net.lx {
                return Err(Error::Other(format!(
                    "bond {k} spans {} in x, not below half the cell width {}: its periodic \
                     image would be ambiguous in an exported file",
                    v[0].abs(),
                    net.lx
                )));
            }
        }
        let positions = model.positions(net, x);
        if !positions.iter().flatten().all(|c| c.is_finite()) {
            return Err(Error::invalid("state", "non-finite", "must be finite"));
        }
        Ok(Geometry {
            positions,
            bond_vectors,
        })
    }
}

/// Writes `DIR/<stem>.lmp` (with its LAMMPS script `DIR/in.<stem>`) and `DIR/<stem>.vtk`.
pub fn export_state(
    dir: &std::path::Path,
    stem: &str,
    net: &Network,
    model: &mut Model,
    x: &[f64],
) -> Result<(), Error> {
    lammps::write(&dir.join(format!("{stem}.lmp")), net, model, x)?;
    vtk::write(&dir.join(format!("{stem}.vtk")), net, model, x)?;
    Ok(())
}

/// Filament index of every bond and of every node (a node shared by several filaments, such
/// as a cross-link, gets the first; a node on no filament gets `None`).
pub(crate) fn filament_indices(net: &Network) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let mut by_pair = std::collections::HashMap::with_capacity(net.bonds.len());
    let mut node_fil = vec![None; net.nodes.len()];
    for (f, chain) in net.filaments.iter().enumerate() {
        for w in chain.windows(2) {
            by_pair.insert((w[0], w[1]), f);
        }
        for &k in chain {
            node_fil[k].get_or_insert(f);
        }
    }
    let bond_fil = net
        .bonds
        .iter()
        .map(|b| by_pair.get(&(b.i, b.j)).copied())
        .collect();
    (bond_fil, node_fil)
}
