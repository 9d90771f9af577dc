//! The elastic energy of a sheared network (docs/model.md, "Energy" and "Shear protocol").
//!
//! The state is the **nonaffine displacement** `w` of the free nodes from their affinely sheared
//! reference positions: node `k` sits at `A(gamma) p_k + w_k` with `A(gamma) x = x + gamma y e_x`,
//! boundary nodes at `w = 0`. Bond vectors are `A b0 + w_j - w_i` with the exact reference
//! vector `b0`, so no absolute coordinate is ever differenced: this keeps the round-off floor of
//! the gradient far below what absolute positions allow, and makes the quasi-static affine step
//! simply a change of `gamma` at fixed `w`.
//!
//! One implementation serves planar (2 DOF per free node, `z = 0`) and spatial (3 DOF) runs:
//! the kernels are 3D, and a planar model keeps only the `x, y` components.

pub mod kernels;

use crate::network::{Network, NodeKind};
use crate::sparse::SymCsc;
use kernels::{Bond, M3, V3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Degrees of freedom per free node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dims {
    /// `x, y` only: the network cannot leave its plane.
    Planar,
    /// `x, y, z`.
    Spatial,
}

impl Dims {
    pub fn per_node(self) -> usize {
        match self {
            Dims::Planar => 2,
            Dims::Spatial => 3,
        }
    }
}

/// Material parameters in units `L = mu = 1` (docs/model.md, "Units").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub mu: f64,
    pub kappa: f64,
}

impl Material {
    /// `mu = 1`, `kappa = l_b^2`.
    pub fn from_lb(lb: f64) -> Self {
        Material {
            mu: 1.0,
            kappa: lb * lb,
        }
    }
}

/// Stretching and bending energy, absolute, in units of `mu L`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energies {
    pub stretch: f64,
    pub bend: f64,
}

impl Energies {
    pub fn total(&self) -> f64 {
        self.stretch + self.bend
    }
}

#[derive(Clone, Copy, Debug)]
struct BondTerm {
    /// Free-node indices of the ends (`None`: boundary node).
    i: Option<u32>,
    j: Option<u32>,
    b0: [f64; 2],
    l0: f64,
}

#[derive(Clone, Copy, Debug)]
struct BendTerm {
    /// The two bonds, `a` ending where `b` starts.
    a: u32,
    b: u32,
    /// Free-node indices of the three nodes (first, middle, last; [`BOUNDARY`]: a boundary
    /// node), for the gradient's gather.
    nodes: [u32; 3],
}

/// The free-node index of a boundary node in [`BendTerm::nodes`].
const BOUNDARY: u32 = u32::MAX;

/// Per-term results of one evaluation, kept to avoid allocation in the hot loop.
#[derive(Default)]
struct Scratch {
    /// Deformed bonds, stretching energy and its gradient per bond.
    bond: Vec<Bond>,
    bond_e: Vec<f64>,
    bond_g: Vec<V3>,
    bend_e: Vec<f64>,
    bend_g: Vec<[V3; 2]>,
    bond_h: Vec<M3>,
    bend_h: Vec<[M3; 3]>,
}

/// Which Hessian [`Model::hessian_of`] assembles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curvature {
    /// The exact second derivative.
    Exact,
    /// Every term's block (a bond's 3x3 block in its bond vector, a triplet's 6x6 block in its
    /// two bond vectors) replaced by its positive semidefinite part
    /// ([`kernels::stretch_hessian_projected`], [`kernels::bend_hessian_projected`]): a sum of
    /// positive semidefinite terms, so positive semidefinite itself.
    Projected,
}

/// The energy of one network with one material, as a function of `(w, gamma)`.
pub struct Model {
    pub dims: Dims,
    pub material: Material,
    /// Current shear strain.
    pub gamma: f64,
    lx: f64,
    /// Free-node index of every network node.
    free: Vec<Option<u32>>,
    /// Network node of every free node.
    nodes: Vec<usize>,
    bonds: Vec<BondTerm>,
    bends: Vec<BendTerm>,
    hess: HessianPattern,
    scratch: Scratch,
    /// Per free node: the shortest bond length at it, and the size of its reference
    /// coordinates (the scales at which positions are rounded, see [`Model::rounding_scale`]).
    bond_scale: Vec<f64>,
    coord_scale: Vec<f64>,
}

const CHUNK: usize = 2048;

impl Model {
    pub fn new(net: &Network, material: Material, dims: Dims) -> Self {
        let mut free = vec![None; net.nodes.len()];
        let mut nodes = Vec::new();
        for (k, n) in net.nodes.iter().enumerate() {
            if n.kind != NodeKind::Boundary {
                free[k] = Some(nodes.len() as u32);
                nodes.push(k);
            }
        }
        let bonds: Vec<BondTerm> = net
            .bonds
            .iter()
            .map(|b| BondTerm {
                i: free[b.i],
                j: free[b.j],
                b0: b.b0,
                l0: b.l0,
            })
            .collect();
        let bends: Vec<BendTerm> = net
            .bends
            .iter()
            .map(|t| {
                let (ba, bb) = (&bonds[t.a], &bonds[t.b]);
                let node = |f: Option<u32>| f.unwrap_or(BOUNDARY);
                BendTerm {
                    a: t.a as u32,
                    b: t.b as u32,
                    nodes: [node(ba.i), node(ba.j), node(bb.j)],
                }
            })
            .collect();
        let hess = HessianPattern::new(nodes.len(), dims.per_node(), &bonds, &bends);
        let mut bond_scale = vec![f64::INFINITY; nodes.len()];
        for b in &bonds {
            for f in [b.i, b.j].into_iter().flatten() {
                bond_scale[f as usize] = bond_scale[f as usize].min(b.l0);
            }
        }
        let coord_scale = nodes
            .iter()
            .map(|&k| net.nodes[k].pos[0].abs().max(net.nodes[k].pos[1].abs()))
            .collect();
        Model {
            dims,
            material,
            gamma: 0.0,
            lx: net.lx,
            free,
            nodes,
            bonds,
            bends,
            hess,
            scratch: Scratch::default(),
            bond_scale,
            coord_scale,
        }
    }

    /// Number of degrees of freedom.
    pub fn dim(&self) -> usize {
        self.nodes.len() * self.dims.per_node()
    }

    pub fn free_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Network node index of free node `f`.
    pub fn node_of(&self, f: usize) -> usize {
        self.nodes[f]
    }

    /// Free-node index of network node `k`, if it is free.
    pub fn free_index(&self, k: usize) -> Option<usize> {
        self.free[k].map(|f| f as usize)
    }

    /// The scale at which the bond vectors at degree of freedom `i` are rounded: here (bond
    /// vectors from exact reference vectors plus displacement differences) the shortest bond at
    /// the node; with `absolute` positions, the size of the node's coordinates instead. A
    /// perturbation of `epsilon` times this scale is what rounding does to the state.
    pub fn rounding_scale(&self, i: usize, absolute: bool) -> f64 {
        let f = i / self.dims.per_node();
        if absolute {
            self.coord_scale[f].max(self.bond_scale[f])
        } else {
            self.bond_scale[f]
        }
    }

    pub fn cell_width(&self) -> f64 {
        self.lx
    }

    #[inline]
    fn w(&self, x: &[f64], f: Option<u32>) -> V3 {
        node_w(self.dims, x, f)
    }

    /// Stretching and bending energy at `x`, summed with compensation in term order.
    pub fn energies(&mut self, x: &[f64]) -> Energies {
        self.evaluate(x, false);
        Energies {
            stretch: crate::numerics::sum(&self.scratch.bond_e),
            bend: crate::numerics::sum(&self.scratch.bend_e),
        }
    }

    /// Per-bond energy (stretching of the bond plus half the bending of each end node it
    /// shares with a neighbour bond), for visualisation.
    pub fn bond_energies(&mut self, x: &[f64]) -> Vec<f64> {
        self.evaluate(x, false);
        let mut e = self.scratch.bond_e.clone();
        for (t, be) in self.bends.iter().zip(&self.scratch.bend_e) {
            e[t.a as usize] += 0.5 * be;
            e[t.b as usize] += 0.5 * be;
        }
        e
    }

    /// Total energy and its gradient at `x`.
    pub fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        assert_eq!(g.len(), self.dim());
        self.evaluate(x, true);
        g.iter_mut().for_each(|v| *v = 0.0);
        match self.dims {
            Dims::Planar => self.gather::<2>(g),
            Dims::Spatial => self.gather::<3>(g),
        }
        crate::numerics::sum(&self.scratch.bond_e) + crate::numerics::sum(&self.scratch.bend_e)
    }

    /// Adds every term's gradient into `g` (`D` unknowns per node), bonds then triplets, each in
    /// term order: a fixed order of additions, so the same bits from any thread count.
    fn gather<const D: usize>(&self, g: &mut [f64]) {
        let add = |g: &mut [f64], f: u32, v: V3| {
            if f != BOUNDARY {
                let node = &mut g[D * f as usize..][..D];
                for c in 0..D {
                    node[c] += v[c];
                }
            }
        };
        let free = |f: Option<u32>| f.unwrap_or(BOUNDARY);
        for (b, gb) in self.bonds.iter().zip(&self.scratch.bond_g) {
            add(g, free(b.i), -gb);
            add(g, free(b.j), *gb);
        }
        for (t, [g1, g2]) in self.bends.iter().zip(&self.scratch.bend_g) {
            add(g, t.nodes[0], -g1);
            add(g, t.nodes[1], g1 - g2);
            add(g, t.nodes[2], *g2);
        }
    }

    /// Total energy at `x`.
    pub fn energy(&mut self, x: &[f64]) -> f64 {
        self.energies(x).total()
    }

    /// Per-term values (and gradients), in parallel over fixed chunks: each term writes its
    /// own slot, so the result does not depend on the thread count.
    fn evaluate(&mut self, x: &[f64], grad: bool) {
        assert_eq!(x.len(), self.dim());
        let nb = self.bonds.len();
        let s = &mut self.scratch;
        s.bond.resize(nb, Bond::from(V3::x()));
        s.bond_e.resize(nb, 0.0);
        s.bond_g.resize(nb, V3::zeros());
        s.bend_e.resize(self.bends.len(), 0.0);
        s.bend_g.resize(self.bends.len(), [V3::zeros(); 2]);
        let (mu, kappa, gamma) = (self.material.mu, self.material.kappa, self.gamma);
        let dims = self.dims;
        let bonds = &self.bonds;
        let s = &mut self.scratch;
        s.bond
            .par_chunks_mut(CHUNK)
            .zip(s.bond_e.par_chunks_mut(CHUNK))
            .zip(s.bond_g.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((bond, e), g))| {
                for k in 0..bond.len() {
                    let b = &bonds[c * CHUNK + k];
                    let d = node_w(dims, x, b.j) - node_w(dims, x, b.i);
                    bond[k] = kernels::deformed_bond(b.b0, b.l0, gamma, d);
                    if grad {
                        (e[k], g[k]) = kernels::stretch(mu, kappa, b.l0, &bond[k]);
                    } else {
                        e[k] = kernels::stretch_energy(mu, kappa, b.l0, &bond[k]);
                    }
                }
            });
        let bond = &s.bond;
        let bends = &self.bends;
        s.bend_e
            .par_chunks_mut(CHUNK)
            .zip(s.bend_g.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, (e, g))| {
                for k in 0..e.len() {
                    let t = &bends[c * CHUNK + k];
                    let (a, b) = (t.a as usize, t.b as usize);
                    let (l1, l2) = (bonds[a].l0, bonds[b].l0);
                    if grad {
                        let (ek, g1, g2) = kernels::bend(kappa, l1, l2, &bond[a], &bond[b]);
                        e[k] = ek;
                        g[k] = [g1, g2];
                    } else {
                        e[k] = kernels::bend_energy(kappa, l1, l2, &bond[a], &bond[b]);
                    }
                }
            });
    }

    /// Sparse Hessian (upper triangle) at `x`. The sparsity pattern is fixed by the topology,
    /// so a factorisation's symbolic analysis can be reused across calls.
    pub fn hessian(&mut self, x: &[f64]) -> &SymCsc {
        self.hessian_of(x, Curvature::Exact)
    }

    /// The exact or the projected Hessian at `x` (see [`Curvature`]), with the pattern of
    /// [`Model::hessian`].
    pub fn hessian_of(&mut self, x: &[f64], curvature: Curvature) -> &SymCsc {
        self.evaluate(x, false);
        let (mu, kappa) = (self.material.mu, self.material.kappa);
        let bonds = &self.bonds;
        let s = &mut self.scratch;
        s.bond_h.resize(bonds.len(), M3::zeros());
        s.bend_h.resize(self.bends.len(), [M3::zeros(); 3]);
        let (stretch, bend) = match curvature {
            Curvature::Exact => (
                kernels::stretch_hessian as fn(f64, f64, f64, &Bond) -> M3,
                kernels::bend_hessian as fn(f64, f64, f64, &Bond, &Bond) -> (M3, M3, M3),
            ),
            Curvature::Projected => (
                kernels::stretch_hessian_projected as fn(f64, f64, f64, &Bond) -> M3,
                kernels::bend_hessian_projected as fn(f64, f64, f64, &Bond, &Bond) -> (M3, M3, M3),
            ),
        };
        let bond = &s.bond;
        s.bond_h
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, h)| {
                for (k, hk) in h.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    *hk = stretch(mu, kappa, bonds[i].l0, &bond[i]);
                }
            });
        let bends = &self.bends;
        s.bend_h
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, h)| {
                for k in 0..h.len() {
                    let t = &bends[c * CHUNK + k];
                    let (a, b) = (t.a as usize, t.b as usize);
                    let (h11, h12, h22) = bend(kappa, bonds[a].l0, bonds[b].l0, &bond[a], &bond[b]);
                    h[k] = [h11, h12, h22];
                }
            });
        self.hess
            .assemble(&self.scratch.bond_h, &self.scratch.bend_h);
        &self.hess.matrix
    }

    /// The largest `alpha` for which the step `alpha s` from `x` changes no bond vector by more
    /// than `fraction` of its length at `x` (infinite for a step that moves no bond): a step
    /// within it cannot fold a segment, however short, through zero length.
    pub fn step_limit(&self, x: &[f64], s: &[f64], fraction: f64) -> f64 {
        let dims = self.dims;
        let limit = |b: &BondTerm| {
            let d = node_w(dims, x, b.j) - node_w(dims, x, b.i);
            let len = kernels::deformed_bond(b.b0, b.l0, self.gamma, d).len;
            let ds = (node_w(dims, s, b.j) - node_w(dims, s, b.i)).norm();
            if ds > 0.0 {
                fraction * len / ds
            } else {
                f64::INFINITY
            }
        };
        self.bonds
            .par_chunks(CHUNK)
            .map(|c| c.iter().map(limit).fold(f64::INFINITY, f64::min))
            .collect::<Vec<f64>>()
            .into_iter()
            .fold(f64::INFINITY, f64::min)
    }

    /// Absolute 3D positions of all network nodes at state `x` (x wrapped into the cell), for
    /// exports: `A(gamma) p_ref + w`.
    pub fn positions(&self, net: &Network, x: &[f64]) -> Vec<[f64; 3]> {
        net.nodes
            .iter()
            .enumerate()
            .map(|(k, n)| {
                let w = self.w(x, self.free[k]);
                let px = n.pos[0] + self.gamma * n.pos[1] + w[0];
                [
                    crate::network::topology::wrap(px, self.lx),
                    n.pos[1] + w[1],
                    w[2],
                ]
            })
            .collect()
    }

    /// The smallest `|b| / l0` over all bonds of state `x`.
    pub fn min_length_ratio(&self, x: &[f64]) -> f64 {
        self.bond_vectors(x)
            .iter()
            .zip(&self.bonds)
            .map(|(v, b)| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / b.l0)
            .fold(f64::INFINITY, f64::min)
    }

    /// The largest bending angle `theta` (radians) over all triplets of state `x`.
    pub fn max_bend_angle(&self, x: &[f64]) -> f64 {
        let b = self.bond_vectors(x);
        let v = |k: u32| V3::from(b[k as usize]);
        self.bends
            .iter()
            .map(|t| {
                let (b1, b2) = (v(t.a), v(t.b));
                libm::atan2(b1.cross(&b2).norm(), b1.dot(&b2))
            })
            .fold(0.0, f64::max)
    }

    /// Deformed bond vectors `A(gamma) b0 + w_j - w_i` of every bond, in network bond order.
    pub fn bond_vectors(&self, x: &[f64]) -> Vec<[f64; 3]> {
        self.bonds
            .iter()
            .map(|b| {
                let d = node_w(self.dims, x, b.j) - node_w(self.dims, x, b.i);
                let v = kernels::deformed_bond(b.b0, b.l0, self.gamma, d).v;
                [v[0], v[1], v[2]]
            })
            .collect()
    }

    /// The `z` displacement of every free node (zero for planar models).
    pub fn z(&self, x: &[f64]) -> Vec<f64> {
        (0..self.nodes.len())
            .map(|f| self.w(x, Some(f as u32))[2])
            .collect()
    }

    /// Lifts a planar state to a spatial one (`z = 0`), or projects a spatial one to the plane.
    pub fn convert(x: &[f64], from: Dims, to: Dims) -> Vec<f64> {
        let (a, b) = (from.per_node(), to.per_node());
        let n = x.len() / a;
        let mut y = vec![0.0; n * b];
        for f in 0..n {
            for c in 0..a.min(b) {
                y[f * b + c] = x[f * a + c];
            }
        }
        y
    }
}

/// Nonaffine displacement of free node `f` (zero for a boundary node).
#[inline]
fn node_w(dims: Dims, x: &[f64], f: Option<u32>) -> V3 {
    match (f, dims) {
        (None, _) => V3::zeros(),
        (Some(f), Dims::Planar) => V3::new(x[2 * f as usize], x[2 * f as usize + 1], 0.0),
        (Some(f), Dims::Spatial) => {
            let k = 3 * f as usize;
            V3::new(x[k], x[k + 1], x[k + 2])
        }
    }
}

/// The fixed sparsity pattern of the Hessian and, for every term, where its 3x3 node blocks go.
struct HessianPattern {
    d: usize,
    /// For each term-node pair, the value offsets of its block (see `block_slot`).
    bond_slots: Vec<[Slot; 3]>,
    bend_slots: Vec<[Slot; 6]>,
    matrix: SymCsc,
}

/// Where block `(a, b)` of free nodes lands: `base[cb] + ca` is the value index of entry
/// `(d a + ca, d b + cb)` for `a < b` (all `ca`) or `a == b` (`ca <= cb`, `diag`). `transpose`
/// when the term's local pair is `(b, a)`; not `valid` when either node is a boundary node.
#[derive(Clone, Copy, Debug)]
struct Slot {
    base: [u32; 3],
    transpose: bool,
    diag: bool,
    valid: bool,
}

const NO_SLOT: Slot = Slot {
    base: [0; 3],
    transpose: false,
    diag: false,
    valid: false,
};

impl HessianPattern {
    fn new(nfree: usize, d: usize, bonds: &[BondTerm], bends: &[BendTerm]) -> Self {
        // Node pairs that interact (upper triangle, including the diagonal).
        let mut pairs: Vec<Vec<u32>> = vec![Vec::new(); nfree];
        let mut link = |p: Option<u32>, q: Option<u32>| {
            if let (Some(p), Some(q)) = (p, q) {
                let (a, b) = if p <= q { (p, q) } else { (q, p) };
                pairs[b as usize].push(a);
            }
        };
        for f in 0..nfree as u32 {
            link(Some(f), Some(f));
        }
        for b in bonds {
            link(b.i, b.j);
        }
        for t in bends {
            let (ba, bb) = (&bonds[t.a as usize], &bonds[t.b as usize]);
            let nodes = [ba.i, ba.j, bb.j];
            for p in 0..3 {
                for q in p + 1..3 {
                    link(nodes[p], nodes[q]);
                }
            }
        }
        for p in pairs.iter_mut() {
            p.sort_unstable();
            p.dedup();
        }
        // Columns in node order; within node column b, rows of node a < b blocks then the
        // diagonal block's upper triangle.
        let n = nfree * d;
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        let mut block_base: Vec<Vec<[u32; 3]>> = Vec::with_capacity(nfree);
        col_ptr.push(0);
        for (b, rows) in pairs.iter().enumerate() {
            let mut bases = vec![[0u32; 3]; rows.len()];
            for cb in 0..d {
                for (base, &a) in bases.iter_mut().zip(rows) {
                    base[cb] = row_idx.len() as u32;
                    let top = if a as usize == b { cb + 1 } else { d };
                    for ca in 0..top {
                        row_idx.push(d * a as usize + ca);
                    }
                }
                col_ptr.push(row_idx.len());
            }
            block_base.push(bases);
        }
        let slot = |p: Option<u32>, q: Option<u32>| -> Slot {
            match (p, q) {
                (Some(p), Some(q)) => {
                    let (a, b, transpose) = if p <= q { (p, q, false) } else { (q, p, true) };
                    let k = pairs[b as usize]
                        .binary_search(&a)
                        .expect("pair in pattern");
                    Slot {
                        base: block_base[b as usize][k],
                        transpose,
                        diag: a == b,
                        valid: true,
                    }
                }
                _ => NO_SLOT,
            }
        };
        let bond_slots = bonds
            .iter()
            .map(|b| [slot(b.i, b.i), slot(b.i, b.j), slot(b.j, b.j)])
            .collect();
        let bend_slots = bends
            .iter()
            .map(|t| {
                let (ba, bb) = (&bonds[t.a as usize], &bonds[t.b as usize]);
                let (i, j, k) = (ba.i, ba.j, bb.j);
                assert!(ba.j == bb.i, "bending triplet of non-consecutive bonds");
                assert!(
                    i.is_none() || i != k,
                    "bending triplet with equal end nodes"
                );
                [
                    slot(i, i),
                    slot(i, j),
                    slot(i, k),
                    slot(j, j),
                    slot(j, k),
                    slot(k, k),
                ]
            })
            .collect();
        let nnz = row_idx.len();
        HessianPattern {
            d,
            bond_slots,
            bend_slots,
            matrix: SymCsc {
                n,
                col_ptr,
                row_idx,
                values: vec![0.0; nnz],
            },
        }
    }

    #[inline]
    fn add(values: &mut [f64], d: usize, s: &Slot, m: &M3) {
        if !s.valid {
            return;
        }
        for cb in 0..d {
            let top = if s.diag { cb + 1 } else { d };
            for ca in 0..top {
                let v = if s.transpose {
                    m[(cb, ca)]
                } else {
                    m[(ca, cb)]
                };
                values[s.base[cb] as usize + ca] += v;
            }
        }
    }

    /// Sums the per-term blocks into the matrix, sequentially in term order (deterministic).
    fn assemble(&mut self, bond_h: &[M3], bend_h: &[[M3; 3]]) {
        let d = self.d;
        let v = &mut self.matrix.values;
        v.iter_mut().for_each(|x| *x = 0.0);
        for (s, k) in self.bond_slots.iter().zip(bond_h) {
            // Bond Hessian in node space: [[K, -K], [-K, K]].
            Self::add(v, d, &s[0], k);
            Self::add(v, d, &s[1], &(-k));
            Self::add(v, d, &s[2], k);
        }
        for (s, [h11, h12, h22]) in self.bend_slots.iter().zip(bend_h) {
            // b1 = x_j - x_i, b2 = x_k - x_j.
            let h21 = h12.transpose();
            Self::add(v, d, &s[0], h11); // ii
            Self::add(v, d, &s[1], &(h12 - h11)); // ij
            Self::add(v, d, &s[2], &(-h12)); // ik
            Self::add(v, d, &s[3], &(h11 - h12 - h21 + h22)); // jj
            Self::add(v, d, &s[4], &(h12 - h22)); // jk
            Self::add(v, d, &s[5], h22); // kk
        }
    }
}
