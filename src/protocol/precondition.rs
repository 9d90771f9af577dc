//! Preconditioning (docs/model.md, "Shear protocol"): the wrinkled state of a regular (triangular)
//! network is carried over to a random network at the same strain, which then minimises from
//! there instead of from the planar state.
//!
//! The field carried over is the nonaffine displacement `w = (u_x, u_y, u_z) - gamma y e_x` of
//! the triangular network's lattice sites (boundary sites: `w = 0`), as a function of reference
//! position; at equal strain the affine part is the same on both networks, and barycentric
//! interpolation reproduces linear fields exactly, so interpolating `w` or `u` is the same.
//! Interpolation is barycentric on the triangles of the lattice, periodic in `x`; segment
//! midpoints of the source are not used (they are not lattice vertices). If the two cells
//! differ in size (a triangular `L_y = m h` is only close to the target), reference positions
//! are mapped by scaling `x` and `y` to the source cell, so boundary rows map onto boundary
//! rows.

use crate::error::Error;
use crate::model::{Dims, Material, Model};
use crate::network::{Network, NetworkKind, NodeKind};
use crate::protocol::relax::State;

/// How far (in lattice constants, along a row) a node may lie from its lattice site and still
/// count as on it: the generator places sites exactly up to rounding, so anything this far off
/// belongs to another network.
const SITE_TOLERANCE: f64 = 1e-6;

/// The same across rows, in units of `L`.
const ROW_TOLERANCE: f64 = 1e-9;

/// The lattice sites of a triangular network and the field at them.
pub struct LatticeField {
    lx: f64,
    ly: f64,
    /// Sites per row and row count (`j = 0..=m`).
    n: usize,
    m: usize,
    l_c: f64,
    h: f64,
    /// `w` at site `j n + i`.
    w: Vec<[f64; 3]>,
}

impl LatticeField {
    /// The nonaffine displacement field of a spatial state `x` of the triangular network `net`.
    pub fn new(net: &Network, x: &[f64]) -> Result<Self, Error> {
        if net.kind != NetworkKind::Triangular {
            return Err(Error::invalid(
                "source network",
                "random",
                "must be triangular",
            ));
        }
        let model = Model::new(net, Material::from_lb(1.0), Dims::Spatial);
        if x.len() != model.dim() {
            return Err(Error::invalid(
                "source state",
                x.len(),
                "must be a spatial state of the source network",
            ));
        }
        let n = net
            .nodes
            .iter()
            .filter(|p| p.kind == NodeKind::Boundary && p.pos[1] == 0.0)
            .count();
        if n < 3 {
            return Err(Error::invalid(
                "source network",
                n,
                "needs >= 3 sites on row 0",
            ));
        }
        let l_c = net.lx / n as f64;
        let h = 0.5 * 3f64.sqrt() * l_c;
        let m = (net.ly / h).round() as usize;
        let mut w = vec![[f64::NAN; 3]; n * (m + 1)];
        for (k, p) in net.nodes.iter().enumerate() {
            if p.kind == NodeKind::Midpoint {
                continue;
            }
            let j = (p.pos[1] / h).round();
            let a = p.pos[0] / l_c - 0.5 * j;
            let i = a.round();
            if (a - i).abs() > SITE_TOLERANCE
                || (p.pos[1] - j * h).abs() > ROW_TOLERANCE
                || j as usize > m
            {
                return Err(Error::invalid(
                    "source network",
                    format!("node {k} at {:?}", p.pos),
                    "is not on the triangular lattice",
                ));
            }
            let site = j as usize * n + (i as i64).rem_euclid(n as i64) as usize;
            w[site] = match model.free_index(k) {
                Some(f) => [x[3 * f], x[3 * f + 1], x[3 * f + 2]],
                None => [0.0; 3],
            };
        }
        if w.iter().any(|v| v[0].is_nan()) {
            return Err(Error::invalid(
                "source network",
                "missing sites",
                "must have a node at every lattice site",
            ));
        }
        Ok(LatticeField {
            lx: net.lx,
            ly: net.ly,
            n,
            m,
            l_c,
            h,
            w,
        })
    }

    /// Barycentric interpolation at reference position `(px, py)` of the source cell (`x`
    /// periodic, `y` clamped to `[0, L_y]`).
    pub fn at(&self, px: f64, py: f64) -> [f64; 3] {
        let b = (py / self.h).clamp(0.0, self.m as f64);
        let j = (b.floor() as usize).min(self.m - 1);
        let t = b - j as f64;
        let a = px / self.l_c - 0.5 * b;
        let i = a.floor();
        let s = a - i;
        let i = i as i64;
        let site = |di: i64, dj: usize| {
            let col = (i + di).rem_euclid(self.n as i64) as usize;
            &self.w[(j + dj) * self.n + col]
        };
        let (verts, weights) = if s + t <= 1.0 {
            ([site(0, 0), site(1, 0), site(0, 1)], [1.0 - s - t, s, t])
        } else {
            (
                [site(1, 0), site(0, 1), site(1, 1)],
                [1.0 - t, 1.0 - s, s + t - 1.0],
            )
        };
        let mut out = [0.0; 3];
        for (v, wt) in verts.iter().zip(weights) {
            for (o, vc) in out.iter_mut().zip(v.iter()) {
                *o += wt * vc;
            }
        }
        out
    }

    /// The source cell `(L_x, L_y)`.
    pub fn cell(&self) -> (f64, f64) {
        (self.lx, self.ly)
    }
}

/// Transfers the spatial state `source_x` of the triangular network `source` at strain `gamma`
/// onto the free nodes of `target` (module doc). The result is a spatial state of `target` at
/// the same `gamma` with `material`, ready to be minimised or swept from.
pub fn transfer(
    source: &Network,
    source_x: &[f64],
    gamma: f64,
    target: &Network,
    material: Material,
) -> Result<State, Error> {
    crate::error::check_finite("gamma", gamma)?;
    let field = LatticeField::new(source, source_x)?;
    let model = Model::new(target, material, Dims::Spatial);
    let (sx, sy) = (field.lx / target.lx, field.ly / target.ly);
    let mut x = vec![0.0; model.dim()];
    for f in 0..model.free_nodes() {
        let p = target.nodes[model.node_of(f)].pos;
        let w = field.at(p[0] * sx, p[1] * sy);
        x[3 * f..3 * f + 3].copy_from_slice(&w);
    }
    Ok(State {
        dims: Dims::Spatial,
        gamma,
        material,
        x,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::triangular;

    #[test]
    fn linear_fields_are_exact_and_sites_are_reproduced() {
        let net = triangular::generate(8, 1.0, 1.0).unwrap();
        let model = Model::new(&net, Material::from_lb(1.0), Dims::Spatial);
        // w = (0, 0, c y (L_y - y)) is not linear; use a field periodic in x and linear in y
        // (zero on row 0 only): w = (0.1 y, -0.2 y, 0.3 y).
        let mut x = vec![0.0; model.dim()];
        for f in 0..model.free_nodes() {
            let y = net.nodes[model.node_of(f)].pos[1];
            x[3 * f..3 * f + 3].copy_from_slice(&[0.1 * y, -0.2 * y, 0.3 * y]);
        }
        // Boundary row j = m has w = 0, so the field is linear only below row m - 1.
        let field = LatticeField::new(&net, &x).unwrap();
        let ymax = (field.m - 1) as f64 * field.h;
        for k in 0..200 {
            let px = 0.37 * k as f64;
            let py = ymax * ((k as f64 * 0.618_033_988_75).fract());
            let w = field.at(px, py);
            for (c, want) in [0.1 * py, -0.2 * py, 0.3 * py].iter().enumerate() {
                assert!((w[c] - want).abs() < 1e-14, "{px} {py}: {w:?}");
            }
        }
        for f in 0..model.free_nodes() {
            let k = model.node_of(f);
            if net.nodes[k].kind == NodeKind::Crosslink {
                let p = net.nodes[k].pos;
                let w = field.at(p[0], p[1]);
                assert!((w[2] - x[3 * f + 2]).abs() < 1e-14);
            }
        }
    }
}
