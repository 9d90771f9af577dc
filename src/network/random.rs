//! Random (Mikado) networks (docs/model.md, "Random (Mikado) networks").
//!
//! Rods of length `L = 1` are drawn one at a time from `ChaCha8Rng::seed_from_u64(seed)` (centre
//! `x`, centre `y`, angle, in that order), clipped to `0 <= y <= L_y` (the cuts become clamped
//! boundary nodes), and cross-linked at every intersection with any periodic image (in `x`) of
//! an earlier rod. After each rod the load-bearing part is recomputed: the largest set of rods
//! that each carry at least two attachment points (boundary cuts and cross-links with other rods
//! of the set), with every rod trimmed to the span between its outermost attachment points.
//! Drawing stops at the first rod after which that pruned network's
//! `eta = 2 N_crosslinks L / contour` reaches the target.
//!
//! Choices the model leaves open (all deterministic, documented where they act):
//! - The pruned set is the 2-core of the rod/cross-link graph (boundary cuts count as
//!   attachments). Adding a rod only ever enlarges it, and only by rods connected to the new rod
//!   through currently pruned rods, so it is maintained incrementally (see `Mikado::settle`).
//! - Stopping is only tested once the raw (unpruned) density has reached half the target: before
//!   that a handful of rods can form a tiny cluster whose pruned `eta` is arbitrarily large.
//! - An intersection that falls at exactly the arc position (bit-equal) of an earlier
//!   attachment point on either rod (a triple point, or a cross-link on a boundary cut; both
//!   have probability zero) is not made a cross-link, so no segment has zero length. So every
//!   cross-link lies on exactly two rods and `eta` counts it once.
//! - Short segments are kept however short (docs/model.md).
//! - A realisation whose `eta` overshoots the target by more than [`ETA_TOLERANCE`] (2%) is
//!   refused with an error: one rod moves `eta` by a step that grows as the cell holds fewer
//!   rods. In the 1.5 x 1.5 cell this never happens for `eta >= 32` (200 seeds each) but does
//!   for some seeds at `eta = 20` and most at `eta = 6`.
//! - Rod directions use a fixed polynomial (`sincos`) instead of the platform `sin`/`cos`, whose
//!   last bit differs between C libraries: the network is the same bits on every machine.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::topology::{build, wrap, RawFilament};
use super::{Network, NetworkKind, Node, NodeKind};
use crate::error::{check_positive, Error};

/// Below this `eta` a random network does not percolate rigidly (the Mikado rigidity threshold
/// lies near `L / l_c ~ 6`), so there is nothing to shear.
pub const ETA_MIN: f64 = 6.0;

/// Largest accepted relative excess of the realised `eta` over the target.
pub const ETA_TOLERANCE: f64 = 0.02;

/// Refuse networks whose expected raw cross-link count exceeds this (memory, not physics).
const MAX_CROSSLINKS: f64 = 5e7;

/// Rod length `L` (the unit of length).
const ROD: f64 = 1.0;

/// What generation did, for `summary.json` and diagnostics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub eta_target: f64,
    /// Realised `eta` of the pruned network (`Network::stats().eta`).
    pub eta: f64,
    /// `2 N_crosslinks / length` before pruning (all intersections, rods clipped to the cell).
    pub raw_eta: f64,
    /// Rods drawn from the generator, including those that miss the cell.
    pub rods_drawn: usize,
    /// Rods that meet `0 <= y <= L_y`.
    pub rods_in_cell: usize,
    /// Intersections before pruning.
    pub raw_crosslinks: usize,
}

/// Generates the random network of density `eta_target` in an `lx x ly` cell from `seed`.
pub fn generate(eta_target: f64, lx: f64, ly: f64, seed: u64) -> Result<Network, Error> {
    generate_with_report(eta_target, lx, ly, seed).map(|(net, _)| net)
}

/// As [`generate`], also returning what generation did.
pub fn generate_with_report(
    eta_target: f64,
    lx: f64,
    ly: f64,
    seed: u64,
) -> Result<(Network, Report), Error> {
    check_positive("eta", eta_target)?;
    check_positive("lx", lx)?;
    check_positive("ly", ly)?;
    if eta_target < ETA_MIN {
        return Err(Error::invalid(
            "eta",
            eta_target,
            "must be >= 6 for a random network (below it the network does not percolate rigidly)",
        ));
    }
    // eta ~ 2 rho L^2 / pi for rod density rho, so ~ (pi/4) eta^2 lx ly cross-links.
    let expected = 0.25 * std::f64::consts::PI * eta_target * eta_target * lx * ly;
    if expected > MAX_CROSSLINKS {
        return Err(Error::invalid(
            "eta",
            eta_target,
            &format!(
                "gives ~{expected:.1e} cross-links in a {lx} x {ly} cell (limit {MAX_CROSSLINKS:.0e})"
            ),
        ));
    }
    generate_in(eta_target, lx, ly, seed, 0.5)
}

/// The generator proper; `cell` is the target bin size of the intersection grid (the result
/// does not depend on it, which a test checks).
fn generate_in(
    eta_target: f64,
    lx: f64,
    ly: f64,
    seed: u64,
    cell: f64,
) -> Result<(Network, Report), Error> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut mk = Mikado::new(lx, ly, cell);
    // Expected draws ~ rho lx (ly + L) with rho ~ pi eta / 2; allow a wide margin.
    let max_draws =
        1000 + (20.0 * std::f64::consts::FRAC_PI_2 * eta_target * lx * (ly + ROD)) as usize;
    let mut drawn = 0usize;
    loop {
        if drawn >= max_draws {
            return Err(Error::invalid(
                "eta",
                eta_target,
                &format!("was not reached after {drawn} rods"),
            ));
        }
        let cx = lx * rng.random::<f64>();
        let cy = -0.5 * ROD + (ly + ROD) * rng.random::<f64>();
        let theta = std::f64::consts::PI * rng.random::<f64>();
        drawn += 1;
        if !mk.add_rod([wrap(cx, lx), cy], theta) {
            continue;
        }
        if mk.raw_eta() >= 0.5 * eta_target && mk.eta() >= eta_target {
            break;
        }
    }
    let net = mk.network();
    let report = Report {
        eta_target,
        eta: net.stats().eta,
        raw_eta: mk.raw_eta(),
        rods_drawn: drawn,
        rods_in_cell: mk.rods.len(),
        raw_crosslinks: mk.crossings.len(),
    };
    // One rod (and the pruned rods it revives) moves eta by a step that grows as the cell
    // holds fewer rods: at low eta in a small cell the first network to reach the target can
    // overshoot it. Refuse rather than hand out a network of the wrong density.
    if report.eta > eta_target * (1.0 + ETA_TOLERANCE) {
        return Err(Error::invalid(
            "eta",
            eta_target,
            &format!(
                "is not realisable within {}% with seed {seed} in a {lx} x {ly} cell (the first \
                 pruned network to reach it has eta {:.3}; use a larger cell or another seed)",
                100.0 * ETA_TOLERANCE,
                report.eta
            ),
        ));
    }
    Ok((net, report))
}

/// `(cos theta, sin theta)` for `theta` in `[0, pi)`, by Taylor polynomials of `phi = theta -
/// pi/2` in `|phi| <= pi/2` (truncation below `1e-19`): only `+ - * /`, so bit-identical on
/// every IEEE machine, unlike the C library's `sin`/`cos`.
fn sincos(theta: f64) -> (f64, f64) {
    let phi = theta - std::f64::consts::FRAC_PI_2;
    let p2 = phi * phi;
    // sin(phi) = phi * sum_k (-p2)^k / (2k+1)!, cos(phi) = sum_k (-p2)^k / (2k)!, k <= 11.
    let mut s = 0.0f64;
    let mut c = 0.0f64;
    for k in (0..=11u32).rev() {
        let (mut fs, mut fc) = (1.0f64, 1.0f64);
        for i in 1..=(2 * k + 1) {
            fs *= i as f64;
            if i <= 2 * k {
                fc *= i as f64;
            }
        }
        s = 1.0 / fs - p2 * s;
        c = 1.0 / fc - p2 * c;
    }
    // theta = phi + pi/2: cos theta = -sin phi, sin theta = cos phi.
    (-(phi * s), c)
}

/// A rod clipped to the cell. Arc length `s` runs from the centre, `s in [lo, hi]`.
struct Rod {
    c: [f64; 2],
    d: [f64; 2],
    lo: f64,
    hi: f64,
    /// `lo` is a cut at `y = 0` / `hi` a cut at `y = L_y` (a boundary node), not a free end.
    bottom: bool,
    top: bool,
    /// Unwrapped `x` extent of the clipped rod.
    x0: f64,
    x1: f64,
    links: Vec<Link>,
    /// In the pruned (load-bearing) set.
    alive: bool,
    /// Span of the alive attachment points while alive.
    amin: f64,
    amax: f64,
}

impl Rod {
    fn boundaries(&self) -> usize {
        self.bottom as usize + self.top as usize
    }
}

/// A crossing as seen from one of its rods: the other rod and the arc length on this one.
#[derive(Clone, Copy)]
struct Link {
    c: usize,
    other: usize,
    s: f64,
}

/// An intersection of rods `rods[0]` (older) and `rods[1]` at arc lengths `s[0]`, `s[1]`.
struct Crossing {
    rods: [usize; 2],
    s: [f64; 2],
    /// Both rods alive: a cross-link of the pruned network.
    alive: bool,
}

impl Crossing {
    fn s_on(&self, rod: usize) -> f64 {
        if self.rods[0] == rod {
            self.s[0]
        } else {
            self.s[1]
        }
    }
}

/// Uniform bins over the cell (periodic in `x`), each listing the rods whose bounding box meets
/// it, so a new rod is tested only against nearby rods.
struct Grid {
    nx: usize,
    ny: usize,
    hx: f64,
    hy: f64,
    bins: Vec<Vec<usize>>,
}

impl Grid {
    fn new(lx: f64, ly: f64, cell: f64) -> Self {
        let nx = ((lx / cell).floor() as usize).clamp(1, 4096);
        let ny = ((ly / cell).floor() as usize).clamp(1, 4096);
        Grid {
            nx,
            ny,
            hx: lx / nx as f64,
            hy: ly / ny as f64,
            bins: vec![Vec::new(); nx * ny],
        }
    }

    /// Bins met by the box `[x0, x1] x [y0, y1]` (`x` unwrapped), each once.
    fn bins_of(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> impl Iterator<Item = usize> + '_ {
        let i0 = (x0 / self.hx).floor() as i64;
        let i1 = ((x1 / self.hx).floor() as i64).min(i0 + self.nx as i64 - 1);
        let row = |y: f64| ((y / self.hy).floor().max(0.0) as usize).min(self.ny - 1);
        let (j0, j1) = (row(y0), row(y1));
        (i0..=i1).flat_map(move |i| {
            let ix = i.rem_euclid(self.nx as i64) as usize;
            (j0..=j1).map(move |j| j * self.nx + ix)
        })
    }
}

/// The growing network: all rods in the cell, their intersections, and the pruned set.
struct Mikado {
    lx: f64,
    ly: f64,
    rods: Vec<Rod>,
    crossings: Vec<Crossing>,
    grid: Grid,
    /// Sum of clipped rod lengths (raw contour).
    raw_length: f64,
    /// Cross-links and contour of the pruned network.
    crosslinks: usize,
    contour: f64,
    /// Scratch, indexed by rod: visit stamps and attachment counts.
    stamp: Vec<u64>,
    epoch: u64,
    count: Vec<usize>,
}

impl Mikado {
    fn new(lx: f64, ly: f64, cell: f64) -> Self {
        Mikado {
            lx,
            ly,
            rods: Vec::new(),
            crossings: Vec::new(),
            grid: Grid::new(lx, ly, cell),
            raw_length: 0.0,
            crosslinks: 0,
            contour: 0.0,
            stamp: Vec::new(),
            epoch: 0,
            count: Vec::new(),
        }
    }

    fn raw_eta(&self) -> f64 {
        if self.raw_length > 0.0 {
            2.0 * self.crossings.len() as f64 * ROD / self.raw_length
        } else {
            0.0
        }
    }

    fn eta(&self) -> f64 {
        if self.contour > 0.0 {
            2.0 * self.crosslinks as f64 * ROD / self.contour
        } else {
            0.0
        }
    }

    fn next_epoch(&mut self) -> u64 {
        self.epoch += 1;
        self.epoch
    }

    /// Clips the rod with centre `c` (x in `[0, L_x)`) and angle `theta` to the cell, adds it
    /// with its intersections and updates the pruned set. False if it misses the cell.
    fn add_rod(&mut self, c: [f64; 2], theta: f64) -> bool {
        let (dx, dy) = sincos(theta);
        let (mut lo, mut hi) = (-0.5 * ROD, 0.5 * ROD);
        let (mut bottom, mut top) = (false, false);
        if dy > 0.0 {
            let s0 = -c[1] / dy;
            if s0 > lo {
                lo = s0;
                bottom = true;
            }
            let s1 = (self.ly - c[1]) / dy;
            if s1 < hi {
                hi = s1;
                top = true;
            }
        } else if !(c[1] > 0.0 && c[1] < self.ly) {
            // Horizontal (theta = 0 exactly): kept only strictly inside, never along a boundary.
            return false;
        }
        if hi <= lo {
            return false;
        }
        let (xa, xb) = (c[0] + lo * dx, c[0] + hi * dx);
        let (ya, yb) = (c[1] + lo * dy, c[1] + hi * dy);
        let id = self.rods.len();
        self.rods.push(Rod {
            c,
            d: [dx, dy],
            lo,
            hi,
            bottom,
            top,
            x0: xa.min(xb),
            x1: xa.max(xb),
            links: Vec::new(),
            alive: false,
            amin: 0.0,
            amax: 0.0,
        });
        self.stamp.push(0);
        self.count.push(0);
        self.raw_length += hi - lo;

        // Candidates from the grid, in rod order so the result does not depend on the bins.
        let epoch = self.next_epoch();
        let mut near = Vec::new();
        let bins: Vec<usize> = self
            .grid
            .bins_of(xa.min(xb), xa.max(xb), ya.min(yb), ya.max(yb))
            .collect();
        for &b in &bins {
            for &j in &self.grid.bins[b] {
                if self.stamp[j] != epoch {
                    self.stamp[j] = epoch;
                    near.push(j);
                }
            }
        }
        near.sort_unstable();
        for b in bins {
            self.grid.bins[b].push(id);
        }
        for j in near {
            self.intersect(j, id);
        }
        self.settle(id);
        true
    }

    /// Adds every intersection of rod `a` (older) with the periodic images of rod `b`.
    fn intersect(&mut self, a: usize, b: usize) {
        let (ra, rb) = (&self.rods[a], &self.rods[b]);
        let den = ra.d[0] * rb.d[1] - ra.d[1] * rb.d[0];
        if den == 0.0 {
            return; // parallel: no isolated intersection
        }
        // Images b + k L_x whose x extent can meet a's; rounded outwards, the exact test decides.
        let k0 = ((ra.x0 - rb.x1) / self.lx).floor() as i64;
        let k1 = ((ra.x1 - rb.x0) / self.lx).ceil() as i64;
        let mut found = Vec::new();
        for k in k0..=k1 {
            // a.c + s a.d = b.c + k L_x e_x + t b.d
            let rx = rb.c[0] + k as f64 * self.lx - ra.c[0];
            let ry = rb.c[1] - ra.c[1];
            let s = (rx * rb.d[1] - ry * rb.d[0]) / den;
            let t = (rx * ra.d[1] - ry * ra.d[0]) / den;
            // Closed intervals: a crossing at a free end counts.
            if s >= ra.lo && s <= ra.hi && t >= rb.lo && t <= rb.hi {
                found.push((s, t));
            }
        }
        for (s, t) in found {
            if self.occupied(a, s) || self.occupied(b, t) {
                continue;
            }
            let c = self.crossings.len();
            self.crossings.push(Crossing {
                rods: [a, b],
                s: [s, t],
                alive: false,
            });
            self.rods[a].links.push(Link { c, other: b, s });
            self.rods[b].links.push(Link { c, other: a, s: t });
        }
    }

    /// Whether rod `i` already has an attachment point at exactly arc length `s`.
    fn occupied(&self, i: usize, s: f64) -> bool {
        let r = &self.rods[i];
        (r.bottom && s == r.lo) || (r.top && s == r.hi) || r.links.iter().any(|l| l.s == s)
    }

    /// Updates the pruned set after rod `new` was added. The pruned set can only grow, and a
    /// rod that joins is connected to `new` through rods outside the set (otherwise it would
    /// have qualified before), so it suffices to peel that component: drop its rods with fewer
    /// than two attachments (boundaries, cross-links to alive or remaining component rods)
    /// until none is left; the survivors join.
    fn settle(&mut self, new: usize) {
        let epoch = self.next_epoch();
        let mut comp = vec![new];
        self.stamp[new] = epoch;
        let mut head = 0;
        while head < comp.len() {
            let x = comp[head];
            head += 1;
            for l in &self.rods[x].links {
                let y = l.other;
                if !self.rods[y].alive && self.stamp[y] != epoch {
                    self.stamp[y] = epoch;
                    comp.push(y);
                }
            }
        }
        // stamp == epoch marks "in the component and not yet peeled".
        let mut queue = Vec::new();
        for &x in &comp {
            let r = &self.rods[x];
            let n = r.boundaries()
                + r.links
                    .iter()
                    .filter(|l| self.rods[l.other].alive || self.stamp[l.other] == epoch)
                    .count();
            self.count[x] = n;
            if n < 2 {
                queue.push(x);
            }
        }
        while let Some(x) = queue.pop() {
            if self.stamp[x] != epoch {
                continue;
            }
            self.stamp[x] = 0;
            for l in &self.rods[x].links {
                let y = l.other;
                if self.stamp[y] == epoch {
                    self.count[y] -= 1;
                    if self.count[y] < 2 {
                        queue.push(y);
                    }
                }
            }
        }
        let joined: Vec<usize> = comp
            .into_iter()
            .filter(|&x| self.stamp[x] == epoch)
            .collect();
        if joined.is_empty() {
            return;
        }
        for &x in &joined {
            self.rods[x].alive = true;
        }
        // New cross-links; they extend the spans of rods that were already alive.
        for &x in &joined {
            for k in 0..self.rods[x].links.len() {
                let Link { c, other: y, .. } = self.rods[x].links[k];
                if self.crossings[c].alive || !self.rods[y].alive {
                    continue;
                }
                self.crossings[c].alive = true;
                self.crosslinks += 1;
                if self.stamp[y] != epoch {
                    let s = self.crossings[c].s_on(y);
                    let r = &mut self.rods[y];
                    let (amin, amax) = (r.amin.min(s), r.amax.max(s));
                    self.contour += (amax - amin) - (r.amax - r.amin);
                    r.amin = amin;
                    r.amax = amax;
                }
            }
        }
        for &x in &joined {
            let (amin, amax) = self
                .attachments(x)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (s, _)| {
                    (lo.min(s), hi.max(s))
                });
            let r = &mut self.rods[x];
            r.amin = amin;
            r.amax = amax;
            self.contour += amax - amin;
        }
    }

    /// The alive attachment points of an alive rod as `(s, what)`.
    fn attachments(&self, x: usize) -> impl Iterator<Item = (f64, Attachment)> + '_ {
        let r = &self.rods[x];
        let bottom = r.bottom.then_some((r.lo, Attachment::Bottom));
        let top = r.top.then_some((r.hi, Attachment::Top));
        bottom.into_iter().chain(top).chain(
            r.links
                .iter()
                .filter(|l| self.crossings[l.c].alive)
                .map(|l| (l.s, Attachment::Cross(l.c))),
        )
    }

    /// The pruned network: alive rods in drawing order, nodes numbered in order of first
    /// appearance along them.
    fn network(&self) -> Network {
        let mut nodes = Vec::new();
        let mut node_of = vec![usize::MAX; self.crossings.len()];
        let mut raw = Vec::new();
        for (x, r) in self.rods.iter().enumerate() {
            if !r.alive {
                continue;
            }
            let mut att: Vec<(f64, Attachment)> = self.attachments(x).collect();
            att.sort_by(|p, q| p.0.total_cmp(&q.0));
            let mut stops = Vec::with_capacity(att.len());
            for (s, what) in att {
                let node = match what {
                    Attachment::Bottom | Attachment::Top => {
                        let y = if what == Attachment::Bottom {
                            0.0
                        } else {
                            self.ly
                        };
                        nodes.push(Node {
                            pos: [wrap(r.c[0] + s * r.d[0], self.lx), y],
                            kind: NodeKind::Boundary,
                        });
                        nodes.len() - 1
                    }
                    Attachment::Cross(c) => {
                        if node_of[c] == usize::MAX {
                            // Position from the older rod of the pair.
                            let cr = &self.crossings[c];
                            let a = &self.rods[cr.rods[0]];
                            let sa = cr.s[0];
                            nodes.push(Node {
                                pos: [wrap(a.c[0] + sa * a.d[0], self.lx), a.c[1] + sa * a.d[1]],
                                kind: NodeKind::Crosslink,
                            });
                            node_of[c] = nodes.len() - 1;
                        }
                        node_of[c]
                    }
                };
                stops.push((s, node));
            }
            raw.push(RawFilament {
                dir: r.d,
                stops,
                period: None,
            });
        }
        build(NetworkKind::Random, self.lx, self.ly, nodes, raw)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Attachment {
    Bottom,
    Top,
    Cross(usize),
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attachment_counts(net: &Network) -> Vec<usize> {
        // Filaments on which each node is an attachment point (chain ends or even positions).
        let mut on = vec![0usize; net.nodes.len()];
        for f in &net.filaments {
            for &n in f.iter().step_by(2) {
                on[n] += 1;
            }
        }
        on
    }

    #[test]
    fn realised_eta_within_two_percent() {
        let cases = [32.0, 47.0, 54.0]
            .into_iter()
            .flat_map(|eta| (1..=8u64).map(move |seed| (eta, seed)));
        for (eta, seed) in cases {
            let (net, rep) = generate_with_report(eta, 1.5, 1.5, seed).unwrap();
            let st = net.stats();
            assert_eq!(st.eta, rep.eta);
            assert!(
                st.eta >= eta * (1.0 - 1e-12),
                "eta {eta} seed {seed}: {}",
                st.eta
            );
            assert!(
                (st.eta - eta).abs() / eta < 0.02,
                "eta {eta} seed {seed}: realised {}",
                st.eta
            );
            // Pruning removes rod length faster than cross-links.
            assert!(
                rep.raw_eta < st.eta,
                "raw {} pruned {}",
                rep.raw_eta,
                st.eta
            );
        }
    }

    #[test]
    fn incremental_density_matches_final_network() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut mk = Mikado::new(1.5, 1.5, 0.5);
        let mut checked = 0;
        for n in 0..400 {
            let c = [1.5 * rng.random::<f64>(), -0.5 + 2.5 * rng.random::<f64>()];
            let th = std::f64::consts::PI * rng.random::<f64>();
            if mk.add_rod([wrap(c[0], 1.5), c[1]], th) && n % 37 == 0 && mk.crosslinks > 0 {
                let st = mk.network().stats();
                assert_eq!(st.crosslinks, mk.crosslinks);
                assert!((st.contour_length - mk.contour).abs() < 1e-12 * mk.contour);
                checked += 1;
            }
        }
        assert!(checked > 5);
        // The incremental pruned set equals the 2-core computed from scratch.
        let alive: Vec<bool> = mk.rods.iter().map(|r| r.alive).collect();
        assert_eq!(alive, two_core_from_scratch(&mk));
    }

    /// Reference pruning: repeatedly delete any rod with fewer than two attachments.
    fn two_core_from_scratch(mk: &Mikado) -> Vec<bool> {
        let mut alive = vec![true; mk.rods.len()];
        loop {
            let mut changed = false;
            for (x, r) in mk.rods.iter().enumerate() {
                if !alive[x] {
                    continue;
                }
                let n = r.boundaries() + r.links.iter().filter(|l| alive[l.other]).count();
                if n < 2 {
                    alive[x] = false;
                    changed = true;
                }
            }
            if !changed {
                return alive;
            }
        }
    }

    #[test]
    fn deterministic_and_independent_of_grid() {
        let a = generate(47.0, 1.5, 1.5, 9).unwrap();
        let b = generate(47.0, 1.5, 1.5, 9).unwrap();
        assert_eq!(a, b);
        // A single bin (all pairs tested) gives the same network bit for bit.
        let (c, _) = generate_in(47.0, 1.5, 1.5, 9, 10.0).unwrap();
        assert_eq!(a, c);
        let (d, _) = generate_in(47.0, 1.5, 1.5, 9, 0.1).unwrap();
        assert_eq!(a, d);
        assert_ne!(a, generate(47.0, 1.5, 1.5, 10).unwrap());
    }

    #[test]
    fn topology_and_geometry() {
        for &(eta, seed, lx, ly) in &[
            (47.0, 1u64, 1.5, 1.5),
            (32.0, 4, 0.7, 2.0),
            (20.0, 2, 3.0, 0.8),
        ] {
            let net = generate(eta, lx, ly, seed).unwrap();
            let on = attachment_counts(&net);
            for (k, node) in net.nodes.iter().enumerate() {
                match node.kind {
                    NodeKind::Crosslink => assert_eq!(on[k], 2, "cross-link {k}"),
                    NodeKind::Boundary => {
                        assert_eq!(on[k], 1);
                        assert!(node.pos[1] == 0.0 || node.pos[1] == ly);
                    }
                    NodeKind::Midpoint => assert_eq!(on[k], 0),
                }
                assert!(node.pos[0] >= 0.0 && node.pos[0] < lx);
            }
            for f in &net.filaments {
                assert!(
                    f.len() >= 3 && f.len() % 2 == 1,
                    "filament with < 2 attachments"
                );
                // Chain ends are attachment points, so no free ends survive.
                for &end in &[f[0], f[f.len() - 1]] {
                    assert_ne!(net.nodes[end].kind, NodeKind::Midpoint);
                }
            }
            for b in &net.bonds {
                let (p, q) = (net.nodes[b.i].pos, net.nodes[b.j].pos);
                let mut dx = q[0] - p[0] - b.b0[0];
                dx -= lx * (dx / lx).round();
                assert!(dx.abs() < 1e-12 && (q[1] - p[1] - b.b0[1]).abs() < 1e-12);
                assert!(b.l0 > 0.0);
                assert!((b.b0[0].hypot(b.b0[1]) - b.l0).abs() < 1e-15);
            }
            // Cross-links appear twice (in the narrow cell some pairs cross twice).
            let st = net.stats();
            assert!(st.crosslinks > 0 && st.boundary_nodes > 0);
            assert!(st.eta >= eta * (1.0 - 1e-12));
        }
    }

    #[test]
    fn rods_cross_twice_through_the_periodic_image() {
        // Two steep rods in a narrow cell: one direct crossing and one through the image.
        let mut mk = Mikado::new(0.6, 1.5, 0.5);
        assert!(mk.add_rod([0.3, 0.75], 0.3));
        assert!(mk.add_rod([0.3, 0.75], std::f64::consts::PI - 0.3));
        let pair: Vec<_> = mk.crossings.iter().map(|c| c.rods).collect();
        assert!(pair.len() >= 2 && pair.iter().all(|&p| p == [0, 1]));
        // Every crossing lies on both rods, up to the image.
        for c in &mk.crossings {
            let (a, b) = (&mk.rods[0], &mk.rods[1]);
            let pa = [a.c[0] + c.s[0] * a.d[0], a.c[1] + c.s[0] * a.d[1]];
            let pb = [b.c[0] + c.s[1] * b.d[0], b.c[1] + c.s[1] * b.d[1]];
            let mut dx = pa[0] - pb[0];
            dx -= 0.6 * (dx / 0.6).round();
            assert!(dx.abs() < 1e-14 && (pa[1] - pb[1]).abs() < 1e-14);
        }
    }

    #[test]
    fn clipping_and_discarding() {
        let mut mk = Mikado::new(1.5, 1.5, 0.5);
        // Entirely below the cell.
        assert!(!mk.add_rod([0.5, -0.45], 0.5));
        // Crosses y = 0: cut there, free upper end.
        assert!(mk.add_rod([0.5, 0.1], std::f64::consts::FRAC_PI_2));
        let r = &mk.rods[0];
        assert!(r.bottom && !r.top);
        assert!((r.lo + 0.1).abs() < 1e-15 && r.hi == 0.5);
        // Horizontal rod on the boundary is discarded.
        assert!(!mk.add_rod([0.5, 0.0], 0.0));
    }

    #[test]
    fn coincident_points_are_not_linked() {
        // Three rods through one point: the first pair links, the third rod does not.
        let mut mk = Mikado::new(1.5, 1.5, 0.5);
        let p = [0.75, 0.75];
        assert!(mk.add_rod(p, std::f64::consts::FRAC_PI_2));
        assert!(mk.add_rod(p, std::f64::consts::FRAC_PI_4));
        assert!(mk.add_rod(p, 2.0));
        // All three meet at s = 0 (centres coincide): only (0, 1) is a cross-link.
        assert_eq!(mk.crossings.len(), 1);
        assert_eq!(mk.crossings[0].rods, [0, 1]);
    }

    #[test]
    fn low_eta_is_accepted_only_within_tolerance() {
        // eta = 10 in the standard cell: ~50 rods, one rod moves eta by several percent.
        let mut refused = 0;
        for seed in 0..40u64 {
            match generate(10.0, 1.5, 1.5, seed) {
                Ok(net) => {
                    let eta = net.stats().eta;
                    assert!(
                        (10.0..=10.0 * (1.0 + ETA_TOLERANCE)).contains(&eta),
                        "{eta}"
                    );
                }
                Err(e) => {
                    assert!(e.to_string().starts_with("eta is not realisable"), "{e}");
                    refused += 1;
                }
            }
        }
        assert!(refused > 0 && refused < 40, "refused {refused} of 40");
    }

    /// Bit pattern of a network: positions, kinds, chains and bond vectors.
    fn fingerprint(net: &Network) -> String {
        let mut h = blake3::Hasher::new();
        for n in &net.nodes {
            h.update(&n.pos[0].to_bits().to_le_bytes());
            h.update(&n.pos[1].to_bits().to_le_bytes());
            h.update(&[n.kind as u8]);
        }
        for f in &net.filaments {
            h.update(&(f.len() as u64).to_le_bytes());
            for &k in f {
                h.update(&(k as u64).to_le_bytes());
            }
        }
        for b in &net.bonds {
            h.update(&b.b0[0].to_bits().to_le_bytes());
            h.update(&b.b0[1].to_bits().to_le_bytes());
        }
        h.finalize().to_hex()[..16].to_string()
    }

    #[test]
    fn same_bits_as_recorded() {
        // Recorded on x86_64 Linux when the generator was written: a change here means the
        // realisation of a pinned seed changed (or differs on this platform).
        let net = generate(47.0, 1.5, 1.5, 1).unwrap();
        assert_eq!(fingerprint(&net), "092bf21de196871e");
    }

    #[test]
    fn sincos_matches_libm() {
        for k in 0..=1000 {
            let th = std::f64::consts::PI * k as f64 / 1000.0;
            let (c, s) = sincos(th);
            assert!(
                (c - th.cos()).abs() < 4e-16 && (s - th.sin()).abs() < 4e-16,
                "{th}"
            );
        }
    }

    #[test]
    fn rejects_bad_input() {
        for (eta, lx, ly, name) in [
            (0.0, 1.5, 1.5, "eta"),
            (-3.0, 1.5, 1.5, "eta"),
            (f64::NAN, 1.5, 1.5, "eta"),
            (f64::INFINITY, 1.5, 1.5, "eta"),
            (5.0, 1.5, 1.5, "eta"),
            (1e6, 1.5, 1.5, "eta"),
            (47.0, 0.0, 1.5, "lx"),
            (47.0, f64::NAN, 1.5, "lx"),
            (47.0, 1.5, -1.0, "ly"),
            (47.0, 1.5, f64::INFINITY, "ly"),
        ] {
            let err = generate(eta, lx, ly, 1).unwrap_err().to_string();
            assert!(err.starts_with(name), "{err}");
        }
    }

    /// Measurements for the report: `cargo test --release --lib network::random::tests::measure
    /// -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn measure() {
        let t = std::time::Instant::now();
        let (net, rep) = generate_with_report(47.0, 1.5, 1.5, 1).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let st = net.stats();
        let mut short: Vec<f64> = net.bonds.iter().map(|b| b.l0).collect();
        short.sort_by(f64::total_cmp);
        println!("{rep:?}");
        println!("{st:?}");
        println!(
            "free DOF 3D {}, bonds < 1e-4: {}, < 1e-5: {}, seconds {secs:.4}",
            3 * net.free_nodes(),
            short.iter().filter(|&&l| l < 1e-4).count(),
            short.iter().filter(|&&l| l < 1e-5).count()
        );
        for eta in [6.0, 10.0, 20.0, 32.0, 47.0, 54.0] {
            let t = std::time::Instant::now();
            let mut refused = 0;
            let mut dev = 0.0f64;
            for seed in 0..200u64 {
                match generate(eta, 1.5, 1.5, seed) {
                    Ok(net) => dev = dev.max(net.stats().eta / eta - 1.0),
                    Err(_) => refused += 1,
                }
            }
            println!(
                "eta {eta}: {refused}/200 seeds refused; accepted: max (realised/target - 1) \
                 {dev:.2e}; {:.4} s each",
                t.elapsed().as_secs_f64() / 200.0
            );
        }
        let t = std::time::Instant::now();
        let big = generate(54.0, 6.0, 6.0, 2).unwrap();
        println!(
            "eta 54 in 6 x 6: {} filaments, {:.4} s",
            big.filaments.len(),
            t.elapsed().as_secs_f64()
        );
    }
}
