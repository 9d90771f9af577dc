//! Networks of semiflexible rods in a shear cell (docs/model.md, "Networks").
//!
//! A [`Network`] is the reference (unsheared, planar) state: nodes, the filaments threading
//! them, and the bonds and bending triplets derived from the filaments. It is a pure function of
//! its parameters and seed. Bond reference vectors are stored exactly (from the rod geometry,
//! minimum image in `x`), so the energy never has to difference wrapped positions.

pub mod random;
mod spec;
pub mod topology;
pub mod triangular;

use serde::{Deserialize, Serialize};

pub use spec::NetworkSpec;
pub use topology::{build, RawFilament};

/// The role of a node in the mechanics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NodeKind {
    /// Intersection of two (or more) rods: free, freely rotating.
    Crosslink,
    /// Centre of a segment between attachment points: free, carries the first bending mode.
    Midpoint,
    /// Where a rod meets `y = 0` or `y = L_y`: position clamped, rotation free.
    Boundary,
}

impl NodeKind {
    pub fn is_free(self) -> bool {
        !matches!(self, NodeKind::Boundary)
    }
}

/// Which generator made a network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NetworkKind {
    Random,
    Triangular,
}

impl std::fmt::Display for NetworkKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NetworkKind::Random => "random",
            NetworkKind::Triangular => "triangular",
        })
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Reference position, `x` wrapped into `[0, L_x)`.
    pub pos: [f64; 2],
    pub kind: NodeKind,
}

/// A bond between consecutive nodes of a filament (half a segment).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    pub i: usize,
    pub j: usize,
    /// Exact reference bond vector `p_j - p_i` (minimum image in `x`).
    pub b0: [f64; 2],
    /// Rest length `|b0|`.
    pub l0: f64,
}

/// A bending triplet: consecutive bonds `a = (i, j)` and `b = (j, k)` of one filament.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bend {
    /// Bond indices; the shared node is `bonds[a].j == bonds[b].i`.
    pub a: usize,
    pub b: usize,
}

/// The cell and its contents. Filaments are chains of node indices that alternate attachment
/// points (cross-links, boundary nodes) and midpoints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    pub kind: NetworkKind,
    pub lx: f64,
    pub ly: f64,
    pub nodes: Vec<Node>,
    pub filaments: Vec<Vec<usize>>,
    pub bonds: Vec<Bond>,
    pub bends: Vec<Bend>,
}

/// Counts and densities that describe a network (written to `summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkStats {
    pub filaments: usize,
    pub crosslinks: usize,
    pub midpoints: usize,
    pub boundary_nodes: usize,
    pub bonds: usize,
    pub bends: usize,
    /// Total contour length of the (pruned) filaments.
    pub contour_length: f64,
    /// Mean distance between neighbouring attachment points along filaments.
    pub l_c: f64,
    /// The density parameter of the kind: random `eta = L / l_c = 2 N_crosslinks L / contour`
    /// (with `L = 1`); triangular `eta' = L_x / l_c`.
    pub eta: f64,
    /// Shortest and longest bond rest length.
    pub min_bond: f64,
    pub max_bond: f64,
}

impl Network {
    pub fn count(&self, kind: NodeKind) -> usize {
        self.nodes.iter().filter(|n| n.kind == kind).count()
    }

    pub fn stats(&self) -> NetworkStats {
        let contour: f64 =
            crate::numerics::sum(&self.bonds.iter().map(|b| b.l0).collect::<Vec<_>>());
        let crosslinks = self.count(NodeKind::Crosslink);
        let segments = self.bonds.len() / 2;
        let l_c = contour / segments.max(1) as f64;
        let eta = match self.kind {
            NetworkKind::Random => 2.0 * crosslinks as f64 / contour,
            NetworkKind::Triangular => self.lx / l_c,
        };
        let (min_bond, max_bond) = self
            .bonds
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), b| {
                (lo.min(b.l0), hi.max(b.l0))
            });
        NetworkStats {
            filaments: self.filaments.len(),
            crosslinks,
            midpoints: self.count(NodeKind::Midpoint),
            boundary_nodes: self.count(NodeKind::Boundary),
            bonds: self.bonds.len(),
            bends: self.bends.len(),
            contour_length: contour,
            l_c,
            eta,
            min_bond,
            max_bond,
        }
    }

    /// Number of free (cross-link and midpoint) nodes.
    pub fn free_nodes(&self) -> usize {
        self.nodes.iter().filter(|n| n.kind.is_free()).count()
    }

    /// Checks the invariants a loaded network must satisfy (indices in range, exact reference
    /// bonds of positive length, every number finite, bending triplets of consecutive bonds
    /// with distinct end nodes), so that a corrupt file is an error and not a panic or a NaN
    /// later.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.lx.is_finite() && self.lx > 0.0 && self.ly.is_finite() && self.ly > 0.0) {
            return Err(format!(
                "cell {} x {} is not positive and finite",
                self.lx, self.ly
            ));
        }
        let n = self.nodes.len();
        if let Some(k) = self
            .nodes
            .iter()
            .position(|p| !(p.pos[0].is_finite() && p.pos[1].is_finite()))
        {
            return Err(format!("node {k} has a non-finite position"));
        }
        for (k, b) in self.bonds.iter().enumerate() {
            let len = b.b0[0].hypot(b.b0[1]);
            if b.i >= n || b.j >= n || b.i == b.j {
                return Err(format!("bond {k} joins nodes {} and {} of {n}", b.i, b.j));
            }
            if !(b.l0 > 0.0 && b.l0.is_finite() && (len - b.l0).abs() <= 1e-9 * b.l0) {
                return Err(format!(
                    "bond {k} has rest length {} but reference vector of length {len}",
                    b.l0
                ));
            }
        }
        for (k, t) in self.bends.iter().enumerate() {
            if t.a >= self.bonds.len()
                || t.b >= self.bonds.len()
                || self.bonds[t.a].j != self.bonds[t.b].i
            {
                return Err(format!(
                    "bending triplet {k} does not join two consecutive bonds"
                ));
            }
            let (a, b) = (&self.bonds[t.a], &self.bonds[t.b]);
            if a.i == b.j {
                return Err(format!(
                    "bending triplet {k} starts and ends at node {} (bonds {} and {} fold back)",
                    a.i, t.a, t.b
                ));
            }
        }
        Ok(())
    }

    /// Aspect ratio `a = L_y / L_x`.
    pub fn aspect(&self) -> f64 {
        self.ly / self.lx
    }
}
