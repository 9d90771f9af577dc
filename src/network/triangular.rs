//! Regular triangular networks (docs/model.md, "Triangular networks").
//!
//! Lattice constant `l_c = L_x / eta'`; rows `y_j = j h`, `h = (sqrt 3 / 2) l_c`, `j = 0..m` with
//! `m = round(L_y_target / h)`; sites at `x = (i + j/2) l_c mod L_x`. Horizontal filaments are
//! closed rings on the interior rows; the 60 and 120 degree filaments run from row 0 to row `m`,
//! whose sites are boundary nodes.

use super::topology::{build, RawFilament};
use super::{Network, NetworkKind, Node, NodeKind};
use crate::error::{check_positive, Error};

/// Generates the triangular network with `eta'` sites per row in a cell of width `lx` and height
/// as close to `ly_target` as the row spacing allows.
pub fn generate(eta_prime: u32, lx: f64, ly_target: f64) -> Result<Network, Error> {
    check_positive("lx", lx)?;
    check_positive("ly", ly_target)?;
    if eta_prime < 3 {
        return Err(Error::invalid(
            "eta",
            eta_prime as f64,
            "eta' of a triangular network must be an integer >= 3",
        ));
    }
    let n = eta_prime as usize;
    let l_c = lx / n as f64;
    let h = 0.5 * 3f64.sqrt() * l_c;
    let m = (ly_target / h).round() as usize;
    if m < 2 {
        return Err(Error::invalid(
            "ly",
            ly_target,
            "a triangular network needs at least 2 row spacings",
        ));
    }
    let ly = m as f64 * h;
    let site = |i: usize, j: usize| j * n + i % n;
    let mut nodes = Vec::with_capacity(n * (m + 1));
    for j in 0..=m {
        for i in 0..n {
            let x = ((i as f64 + 0.5 * j as f64) * l_c).rem_euclid(lx);
            let kind = if j == 0 || j == m {
                NodeKind::Boundary
            } else {
                NodeKind::Crosslink
            };
            nodes.push(Node {
                pos: [x, j as f64 * h],
                kind,
            });
        }
    }
    let mut rods = Vec::new();
    for j in 1..m {
        let stops = (0..n).map(|i| (i as f64 * l_c, site(i, j))).collect();
        rods.push(RawFilament {
            dir: [1.0, 0.0],
            stops,
            period: Some(lx),
        });
    }
    let c60 = [0.5, 0.5 * 3f64.sqrt()];
    let c120 = [-0.5, 0.5 * 3f64.sqrt()];
    for i in 0..n {
        let up = (0..=m).map(|j| (j as f64 * l_c, site(i, j))).collect();
        rods.push(RawFilament {
            dir: c60,
            stops: up,
            period: None,
        });
        // Along 120 degrees the site index falls by one per row.
        let down = (0..=m)
            .map(|j| (j as f64 * l_c, site(i + n * (m + 1) - j, j)))
            .collect();
        rods.push(RawFilament {
            dir: c120,
            stops: down,
            period: None,
        });
    }
    Ok(build(NetworkKind::Triangular, lx, ly, nodes, rods))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_geometry() {
        let net = generate(20, 1.5, 1.5).unwrap();
        let st = net.stats();
        let m = (1.5 / (0.5 * 3f64.sqrt() * 0.075)).round() as usize;
        assert_eq!(st.boundary_nodes, 2 * 20);
        assert_eq!(st.crosslinks, 20 * (m - 1));
        assert!((st.eta - 20.0).abs() < 1e-12);
        assert!((st.l_c - 0.075).abs() < 1e-14);
        // Every reference bond vector joins its nodes up to the periodic image.
        for b in &net.bonds {
            let (p, q) = (net.nodes[b.i].pos, net.nodes[b.j].pos);
            let mut dx = q[0] - p[0] - b.b0[0];
            dx -= 1.5 * (dx / 1.5).round();
            assert!(dx.abs() < 1e-12 && (q[1] - p[1] - b.b0[1]).abs() < 1e-12);
        }
        // Three filaments through every interior site: six bonds meet there.
        let mut degree = vec![0; net.nodes.len()];
        for b in &net.bonds {
            degree[b.i] += 1;
            degree[b.j] += 1;
        }
        for (k, node) in net.nodes.iter().enumerate() {
            let want = match node.kind {
                NodeKind::Crosslink => 6,
                NodeKind::Midpoint => 2,
                NodeKind::Boundary => 2,
            };
            assert_eq!(degree[k], want);
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(generate(2, 1.5, 1.5).is_err());
        assert!(generate(20, -1.0, 1.5).is_err());
        assert!(generate(20, 1.5, f64::NAN).is_err());
    }
}
