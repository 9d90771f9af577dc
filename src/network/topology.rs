//! From rods with attachment points to nodes, bonds and bending triplets.
//!
//! Each segment between consecutive attachment points gets one midpoint (docs/model.md: only the
//! first bending mode is resolved), so a filament with `k` attachment points has `k - 1`
//! segments, `2(k - 1)` bonds and `2k - 3` interior (bending) nodes.

use super::{Bend, Bond, Network, NetworkKind, Node, NodeKind};

/// A straight rod and the attachment points on it, before midpoints are inserted.
#[derive(Clone, Debug, PartialEq)]
pub struct RawFilament {
    /// Unit direction of the rod.
    pub dir: [f64; 2],
    /// Attachment points as `(s, node)`: arc length from any fixed origin on the rod, and the
    /// index of the attachment node. Sorted by `s` by [`build`].
    pub stops: Vec<(f64, usize)>,
    /// A closed ring (a horizontal filament of a periodic lattice): the last segment runs from
    /// the last stop to the first one, `period` further along the rod, and the first node bends.
    pub period: Option<f64>,
}

/// Wraps `x` into `[0, lx)`.
pub fn wrap(x: f64, lx: f64) -> f64 {
    let w = x.rem_euclid(lx);
    if w >= lx {
        0.0
    } else {
        w
    }
}

/// Builds a network from attachment nodes and rods. Open rods with fewer than two stops are ignored;
/// segments of zero length (coincident attachment points) are an error of the generator and
/// panic, since they would make the energy singular.
pub fn build(
    kind: NetworkKind,
    lx: f64,
    ly: f64,
    mut nodes: Vec<Node>,
    rods: Vec<RawFilament>,
) -> Network {
    let mut filaments = Vec::new();
    let mut bonds = Vec::new();
    let mut bends = Vec::new();
    for mut rod in rods {
        if rod.stops.len() < 2 && rod.period.is_none() {
            continue;
        }
        rod.stops.sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(period) = rod.period {
            let (s0, n0) = rod.stops[0];
            rod.stops.push((s0 + period, n0));
        }
        let mut chain = Vec::with_capacity(2 * rod.stops.len() - 1);
        let first_bond = bonds.len();
        chain.push(rod.stops[0].1);
        for w in rod.stops.windows(2) {
            let (s0, n0) = w[0];
            let (s1, n1) = w[1];
            let half = 0.5 * (s1 - s0);
            assert!(half > 0.0, "coincident attachment points on a rod");
            let b0 = [half * rod.dir[0], half * rod.dir[1]];
            let p = nodes[n0].pos;
            let mid = nodes.len();
            nodes.push(Node {
                pos: [wrap(p[0] + b0[0], lx), p[1] + b0[1]],
                kind: NodeKind::Midpoint,
            });
            bonds.push(Bond {
                i: n0,
                j: mid,
                b0,
                l0: half,
            });
            bonds.push(Bond {
                i: mid,
                j: n1,
                b0,
                l0: half,
            });
            chain.push(mid);
            chain.push(n1);
        }
        // Interior nodes of the chain: every node but the two ends.
        for a in first_bond..bonds.len() - 1 {
            bends.push(Bend { a, b: a + 1 });
        }
        if rod.period.is_some() {
            bends.push(Bend {
                a: bonds.len() - 1,
                b: first_bond,
            });
        }
        filaments.push(chain);
    }
    Network {
        kind,
        lx,
        ly,
        nodes,
        filaments,
        bonds,
        bends,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_rod_with_three_stops() {
        let nodes = vec![
            Node {
                pos: [0.1, 0.0],
                kind: NodeKind::Boundary,
            },
            Node {
                pos: [0.1, 0.5],
                kind: NodeKind::Crosslink,
            },
            Node {
                pos: [0.1, 1.0],
                kind: NodeKind::Boundary,
            },
        ];
        let rod = RawFilament {
            dir: [0.0, 1.0],
            stops: vec![(1.0, 2), (0.0, 0), (0.5, 1)],
            period: None,
        };
        let net = build(NetworkKind::Random, 1.5, 1.0, nodes, vec![rod]);
        assert_eq!(net.nodes.len(), 5);
        assert_eq!(net.bonds.len(), 4);
        assert_eq!(net.bends.len(), 3);
        assert_eq!(net.filaments[0], vec![0, 3, 1, 4, 2]);
        assert_eq!(net.nodes[3].pos, [0.1, 0.25]);
        for b in &net.bonds {
            assert_eq!(b.l0, 0.25);
        }
    }

    #[test]
    fn wrap_stays_in_cell() {
        assert_eq!(wrap(-1e-20, 1.5), 0.0);
        assert_eq!(wrap(1.5, 1.5), 0.0);
        assert!((wrap(-0.25, 1.5) - 1.25).abs() < 1e-15);
    }
}
