//! Fill-reducing orderings and the symbolic analysis of a Hessian pattern, shared by the
//! factorisations ([`super::cholesky`], [`super::ldlt`]).
//!
//! The pattern of a network's Hessian is fixed by its topology, so the analysis (ordering,
//! elimination tree, supernodes) is made once per pattern and reused by every numeric
//! factorisation. It is deterministic: METIS (fixed seed), our [`nested_dissection`] or faer's
//! AMD.

use crate::sparse::SymCsc;
use crate::Error;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::SymbolicSparseColMatRef;
use faer::Side;

/// The fill-reducing ordering of the symbolic analysis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ordering {
    /// faer's approximate minimum degree on the scalar pattern.
    Amd,
    /// Our nested dissection on the node graph (see [`nested_dissection`]), with leaves of 64
    /// nodes and median separators ([`Dissection::COARSE`]).
    NestedDissection,
    /// The same dissected down to leaves of 2 nodes, separators the thinnest level within a
    /// 20/80 balance ([`Dissection::FINE`]): 18-31% fewer entries of `L` than
    /// `NestedDissection` (docs/solvers.md, "Orderings").
    FineDissection,
    /// METIS's multilevel nested dissection of the node graph ([`metis_dissection`]).
    Metis,
    /// Whichever of `Metis`, `FineDissection` and `Amd` gives `L` the fewest entries (the
    /// analyses are cheap and made once per pattern; METIS on every network measured,
    /// docs/solvers.md, "Orderings"). The default.
    #[default]
    Auto,
}

/// The symbolic analysis of one pattern under one ordering.
pub struct Analysis {
    pub symbolic: SymbolicCholesky<usize>,
    /// The ordering asked for, and the one used (they differ only for [`Ordering::Auto`]).
    pub requested: Ordering,
    pub used: Ordering,
}

impl Analysis {
    /// Analyses the pattern of `h` (values are not read). `supernodal` forces faer's
    /// supernodal variant (the only one with Bunch-Kaufman pivoting).
    pub fn new(h: &SymCsc, ordering: Ordering, supernodal: bool) -> Result<Self, Error> {
        if ordering == Ordering::Auto {
            // Ties go to the earlier candidate.
            let mut best: Option<Analysis> = None;
            for candidate in [Ordering::Metis, Ordering::FineDissection, Ordering::Amd] {
                let a = Self::new(h, candidate, supernodal)?;
                if best.as_ref().is_none_or(|b| a.nnz_l() < b.nnz_l()) {
                    best = Some(a);
                }
            }
            let mut best = best.expect("three candidates");
            best.requested = Ordering::Auto;
            return Ok(best);
        }
        let n = h.n;
        validate(h)?;
        let custom = match ordering {
            Ordering::NestedDissection => Some(nested_dissection(h, Dissection::COARSE)),
            Ordering::FineDissection => Some(nested_dissection(h, Dissection::FINE)),
            Ordering::Metis => Some(metis_dissection(h)?),
            Ordering::Amd | Ordering::Auto => None,
        };
        let (fwd, inv) = match custom {
            None => (Vec::new(), Vec::new()),
            Some(fwd) => {
                let mut inv = vec![0; n];
                for (new, &old) in fwd.iter().enumerate() {
                    inv[old] = new;
                }
                (fwd, inv)
            }
        };
        let order = if fwd.is_empty() {
            SymmetricOrdering::Amd
        } else {
            SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&fwd, &inv, n))
        };
        let mut params = CholeskySymbolicParams::default();
        if supernodal {
            params.supernodal_flop_ratio_threshold = SupernodalThreshold::FORCE_SUPERNODAL;
        }
        let symbolic = factorize_symbolic_cholesky(symbolic_ref(h), Side::Upper, order, params)
            .map_err(|e| Error::Other(format!("symbolic factorisation failed: {e:?}")))?;
        Ok(Analysis {
            symbolic,
            requested: ordering,
            used: ordering,
        })
    }

    /// Stored entries of the factor `L` (including the diagonal).
    pub fn nnz_l(&self) -> usize {
        self.symbolic.len_val()
    }
}

/// The offsets of the diagonal entries of `L` (in factor order) within the factor's values.
pub fn pivot_positions(symbolic: &SymbolicCholesky<usize>) -> Vec<usize> {
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // The diagonal is the first entry of each (sorted) column of L.
            (0..symbolic.nrows()).map(|j| s.col_ptr()[j]).collect()
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let mut at = vec![0; symbolic.nrows()];
            for k in 0..s.n_supernodes() {
                let begin = s.supernode_begin()[k];
                let ncols = s.supernode_end()[k] - begin;
                let nrows = ncols + s.supernode(k).pattern().len();
                let base = s.col_ptr_for_val()[k];
                for c in 0..ncols {
                    at[begin + c] = base + c * nrows + c;
                }
            }
            at
        }
    }
}

/// How [`nested_dissection`] cuts a subgraph.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dissection {
    /// Subgraphs of at most this many nodes are not dissected further.
    pub leaf: usize,
    /// The separator level: the thinnest one leaving at least this share of the nodes on
    /// either side (the median level when none does); `None`: always the median level.
    pub balance: Option<f64>,
}

impl Dissection {
    /// [`Ordering::NestedDissection`]: leaves of 64 nodes, median separators.
    pub const COARSE: Dissection = Dissection {
        leaf: 64,
        balance: None,
    };
    /// [`Ordering::FineDissection`]. Measured with `examples/fill.rs` over leaves 1-256 and
    /// balances 0.1-0.4: small leaves matter most (leaves of 64 -> 2: random `eta = 54` 8.0 M
    /// -> 6.2 M entries of L); the balance moves the fill by +-5% without a trend.
    pub const FINE: Dissection = Dissection {
        leaf: 2,
        balance: Some(0.2),
    };
}

/// A nested-dissection ordering (new -> old index) of the symmetric pattern `h`.
///
/// The degrees of freedom are first grouped into nodes: the largest block size `b` in
/// `{3, 2}` for which every aligned group of `b` unknowns has one and the same neighbourhood
/// (true for the model's node blocks). The node graph is bisected recursively by breadth-first
/// level sets from a pseudo-peripheral node: the separator is the part of the middle level that
/// touches the next level, ordered after both halves. Networks are sheets, so level sets are
/// `O(sqrt n)` rings and the fill stays near `n log n`: on triangular sheets AMD fills 1.5-4x
/// more; on random networks AMD fills less than the coarse cut and more than the fine one
/// except on the smallest (docs/solvers.md, "Orderings"). Leaves keep their breadth-first order.
/// Deterministic: no randomness, ties broken by index.
pub fn nested_dissection(h: &SymCsc, cut: Dissection) -> Vec<usize> {
    let (b, nadj) = node_graph(h);
    let nodes = nadj.len();
    let mut order: Vec<usize> = Vec::with_capacity(nodes);
    let mut part = vec![0u32; nodes];
    let mut level = vec![u32::MAX; nodes];
    let mut next_label = 1u32;
    // Explicit stack of (label, members) to dissect.
    let mut stack: Vec<(u32, Vec<usize>, Vec<usize>)> = vec![(0, (0..nodes).collect(), vec![])];
    // Each entry: members to dissect, and a separator to emit after them. Emission order is
    // children first, so we build the order in reverse and flip it at the end.
    let mut rev: Vec<usize> = Vec::with_capacity(nodes);
    while let Some((label, members, sep)) = stack.pop() {
        // Reverse order: the separator goes last, so push it first into `rev`.
        rev.extend(sep.iter().rev());
        if members.is_empty() {
            continue;
        }
        let bfs = |start: usize, level: &mut [u32], part: &[u32]| -> Vec<usize> {
            let mut queue = vec![start];
            level[start] = 0;
            let mut head = 0;
            while head < queue.len() {
                let u = queue[head];
                head += 1;
                for &v in &nadj[u] {
                    if part[v] == label && level[v] == u32::MAX {
                        level[v] = level[u] + 1;
                        queue.push(v);
                    }
                }
            }
            queue
        };
        let reset = |queue: &[usize], level: &mut [u32]| {
            for &u in queue {
                level[u] = u32::MAX;
            }
        };
        // Pseudo-peripheral start: repeat BFS from the last node reached while depth grows.
        let mut start = members[0];
        let mut queue = bfs(start, &mut level, &part);
        for _ in 0..4 {
            let far = *queue.last().expect("non-empty");
            let depth = level[far];
            reset(&queue, &mut level);
            let q2 = bfs(far, &mut level, &part);
            if level[*q2.last().expect("non-empty")] <= depth {
                reset(&q2, &mut level);
                queue = bfs(start, &mut level, &part);
                break;
            }
            start = far;
            queue = q2;
        }
        if queue.len() < members.len() {
            // Disconnected: the reached component and the rest are independent.
            let (a, rest): (Vec<usize>, Vec<usize>) =
                members.iter().partition(|&&u| level[u] != u32::MAX);
            reset(&queue, &mut level);
            for (m, l) in [(a, next_label), (rest, next_label + 1)] {
                for &u in &m {
                    part[u] = l;
                }
                stack.push((l, m, vec![]));
            }
            next_label += 2;
            continue;
        }
        if members.len() <= cut.leaf {
            // Leaf: breadth-first order (emitted reversed into `rev`).
            rev.extend(queue.iter().rev());
            reset(&queue, &mut level);
            continue;
        }
        let depth = level[*queue.last().expect("non-empty")] as usize;
        let mut count = vec![0usize; depth + 1];
        for &u in &queue {
            count[level[u] as usize] += 1;
        }
        let total = members.len();
        let half = total / 2;
        let mut acc = 0;
        let mut mid = 0;
        for (l, &c) in count.iter().enumerate() {
            acc += c;
            if acc >= half {
                mid = l;
                break;
            }
        }
        if let Some(balance) = cut.balance {
            let low = (balance * total as f64) as usize;
            let (mut before, mut thinnest) = (0usize, usize::MAX);
            for (l, &c) in count.iter().enumerate() {
                let after = total - before - c;
                if l > 0 && l < depth && before >= low && after >= low && c < thinnest {
                    thinnest = c;
                    mid = l;
                }
                before += c;
            }
        }
        if mid == 0 || mid >= depth {
            rev.extend(queue.iter().rev());
            reset(&queue, &mut level);
            continue;
        }
        let mid = mid as u32;
        let (mut a, mut bpart, mut sepv) = (Vec::new(), Vec::new(), Vec::new());
        for &u in &queue {
            let l = level[u];
            if l < mid {
                a.push(u);
            } else if l > mid {
                bpart.push(u);
            } else if nadj[u]
                .iter()
                .any(|&v| part[v] == label && level[v] == mid + 1)
            {
                sepv.push(u);
            } else {
                a.push(u);
            }
        }
        reset(&queue, &mut level);
        a.sort_unstable();
        bpart.sort_unstable();
        let (la, lb) = (next_label, next_label + 1);
        next_label += 2;
        for &u in &a {
            part[u] = la;
        }
        for &u in &bpart {
            part[u] = lb;
        }
        for &u in &sepv {
            part[u] = u32::MAX;
        }
        // Popped (and emitted into `rev`) first: the separator, then `b`'s subtree, then
        // `a`'s; reversed, that is a, b, separator.
        stack.push((la, a, vec![]));
        stack.push((lb, bpart, sepv));
    }
    order.extend(rev.iter().rev());
    debug_assert_eq!(order.len(), nodes);
    order
        .iter()
        .flat_map(|&k| (0..b).map(move |j| k * b + j))
        .collect()
}

/// The node graph of the pattern `h`: the block size `b` (the largest in `{3, 2}` for which
/// every aligned group of `b` unknowns has one and the same neighbourhood, else 1) and each
/// node's neighbours (sorted, without itself).
fn node_graph(h: &SymCsc) -> (usize, Vec<Vec<usize>>) {
    let n = h.n;
    // Symmetric scalar adjacency without the diagonal.
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for c in 0..n {
        for &r in &h.row_idx[h.col_ptr[c]..h.col_ptr[c + 1]] {
            if r != c {
                adj[r].push(c);
                adj[c].push(r);
            }
        }
    }
    for a in adj.iter_mut() {
        a.sort_unstable();
        a.dedup();
    }
    let closed = |i: usize| {
        let mut v = adj[i].clone();
        v.push(i);
        v.sort_unstable();
        v
    };
    let b = [3usize, 2]
        .into_iter()
        .find(|&b| {
            n.is_multiple_of(b)
                && (0..n / b).all(|k| {
                    let first = closed(k * b);
                    (1..b).all(|j| closed(k * b + j) == first)
                })
        })
        .unwrap_or(1);
    let nodes = n / b;
    let mut nadj: Vec<Vec<usize>> = vec![Vec::new(); nodes];
    for (k, na) in nadj.iter_mut().enumerate() {
        for &r in &adj[k * b] {
            if r / b != k {
                na.push(r / b);
            }
        }
        na.dedup();
    }
    (b, nadj)
}

/// METIS keeps its random generator in global state: one call at a time, so that each starts
/// from the same seed whatever runs beside it.
static METIS: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// METIS's multilevel nested dissection (`METIS_NodeND`, default options: the generator is
/// reseeded with a fixed seed at every call, so the ordering is deterministic) of the node
/// graph, expanded to the unknowns of each node (new -> old index).
pub fn metis_dissection(h: &SymCsc) -> Result<Vec<usize>, Error> {
    let (b, nadj) = node_graph(h);
    let nodes = nadj.len();
    let too_large = || Error::Other("Hessian too large for METIS's 32-bit indices".into());
    let mut xadj: Vec<metis_sys::idx_t> = Vec::with_capacity(nodes + 1);
    let mut adjncy: Vec<metis_sys::idx_t> = Vec::new();
    xadj.push(0);
    for na in &nadj {
        for &k in na {
            adjncy.push(k.try_into().map_err(|_| too_large())?);
        }
        xadj.push(adjncy.len().try_into().map_err(|_| too_large())?);
    }
    let mut nvtxs: metis_sys::idx_t = nodes.try_into().map_err(|_| too_large())?;
    let mut perm = vec![0 as metis_sys::idx_t; nodes];
    let mut iperm = vec![0 as metis_sys::idx_t; nodes];
    if nodes > 0 {
        let _one_at_a_time = METIS.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: the arrays are a valid CSR graph of `nvtxs` vertices (symmetric, no self
        // loops) and `perm`, `iperm` hold `nvtxs` entries; null weights and options select
        // METIS's defaults.
        let status = unsafe {
            metis_sys::METIS_NodeND(
                &mut nvtxs,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(Error::Other(format!("METIS_NodeND failed ({status})")));
        }
    }
    // METIS's `perm[new] = old` is faer's forward permutation.
    Ok(perm
        .iter()
        .flat_map(|&k| (0..b).map(move |j| k as usize * b + j))
        .collect())
}

/// Checks the invariants faer would panic on: monotone column pointers, sorted in-range row
/// indices in the upper triangle.
pub(crate) fn validate(h: &SymCsc) -> Result<(), Error> {
    let bad = |why: &str| Err(Error::Other(format!("malformed Hessian pattern: {why}")));
    if h.col_ptr.len() != h.n + 1 || h.col_ptr[0] != 0 {
        return bad("column pointers");
    }
    if h.row_idx.len() != h.values.len() || h.col_ptr[h.n] != h.row_idx.len() {
        return bad("lengths");
    }
    for c in 0..h.n {
        let (a, b) = (h.col_ptr[c], h.col_ptr[c + 1]);
        if b < a {
            return bad("column pointers decrease");
        }
        let rows = &h.row_idx[a..b];
        if rows.windows(2).any(|w| w[0] >= w[1]) || rows.last().is_some_and(|&r| r > c) {
            return bad("rows unsorted or below the diagonal");
        }
    }
    Ok(())
}

/// faer's view of the pattern (validated at analysis; later calls only for the same pattern).
pub(crate) fn symbolic_ref(h: &SymCsc) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(h.n, h.n, &h.col_ptr, None, &h.row_idx)
}
