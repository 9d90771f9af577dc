//! A sparse **modified** `LDL^T` / `LBL^T` factorisation for Newton steps on indefinite
//! Hessians (MODEL.md leaves the minimiser open; issue 3 fixes the method).
//!
//! faer factorises `H = P^T L B L^T P` (fill-reducing `P` from our [`nested_dissection`] or
//! faer's AMD, see [`Ordering`]; `Par::Seq` so the bits do not depend on the thread count). Then every pivot of `B` is replaced by `max(|d|, floor)`, giving the
//! positive definite `M`; `M^{-1} g` is a descent direction that along negative curvature moves
//! *away* from a saddle by as far as the Newton step of the mirrored quadratic would (issue 3:
//! this escaped saddles where a Levenberg shift `H + lambda I` crawled). Two ways of getting `B`
//! ([`PivotRule`]):
//! - `BunchKaufman` (default): faer's supernodal `LBL^T` with Bunch-Kaufman pivoting inside each
//!   supernode; 1x1 pivots flipped, 2x2 blocks replaced by `V max(|Lambda|, floor) V^T`.
//!   Pivoting is only within supernodes, so growth of `L` is bounded there only; measured: half
//!   the Newton iterations of `Flip` on triangular networks in 3D.
//! - `Flip`: unpivoted `LDL^T` (what issue 3 did with CHOLMOD), pivots flipped afterwards;
//!   pivots below the floor in magnitude, including exact zeros, are set to the floor inside the
//!   factorisation by faer's dynamic regularisation (keeping their sign). About 25% cheaper
//!   per factorisation, but small negative pivots let `L` grow and spoil the direction.
//!
//! The symbolic analysis (ordering, elimination tree, supernodes) depends only on the pattern,
//! which the problems keep fixed: it is done once and reused for every numeric factorisation.

use crate::sparse::SymCsc;
use crate::Error;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::lblt::factor::LbltParams;
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_unit_lower_triangular_in_place, solve_unit_upper_triangular_in_place,
};
use faer::sparse::linalg::cholesky::supernodal::SupernodalIntranodeLbltRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, IntranodeLbltRef, LdltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Accum, Conj, MatMut, MatRef, Par, Side, Spec};

/// How the indefinite factorisation is made and modified.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PivotRule {
    /// Unpivoted `LDL^T`, pivots replaced by `max(|d|, floor)` afterwards (what issue 3
    /// measured with CHOLMOD). Unstable when a pivot is small and negative: `L` grows.
    Flip,
    /// faer's supernodal `L B L^T` with Bunch-Kaufman pivoting inside each supernode; every
    /// 1x1 and 2x2 block of `B` replaced by its eigen-decomposition with eigenvalues
    /// `max(|lambda|, floor)` (a modified Bunch-Kaufman factorisation).
    #[default]
    BunchKaufman,
}

/// The fill-reducing ordering of the symbolic analysis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ordering {
    /// faer's approximate minimum degree on the scalar pattern.
    Amd,
    /// Our nested dissection on the node graph (see [`nested_dissection`]), with leaves of 64
    /// nodes and median separators ([`Dissection::COARSE`]); the default up to `wrinkling-8`.
    NestedDissection,
    /// The same dissected down to leaves of 2 nodes, separators the thinnest level within a
    /// 20/80 balance ([`Dissection::FINE`]): 18-31% fewer entries of `L` than
    /// `NestedDissection` (README, "Orderings").
    FineDissection,
    /// Whichever of `FineDissection` and `Amd` gives `L` fewer entries (both analyses are
    /// cheap and made once per pattern): AMD fills less on small random networks, the fine
    /// dissection on large random and all triangular ones (README, "Orderings"). The default
    /// since `wrinkling-9`: 1.2-1.7x faster paper sweeps than `NestedDissection`.
    #[default]
    Auto,
}

/// What one numeric factorisation found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Pivots that came out negative (before flipping).
    pub negative: usize,
    /// Pivots that were raised to the floor (`|d| < floor`).
    pub floored: usize,
    /// The smallest (most negative) pivot before flipping.
    pub min_pivot: f64,
    /// The largest pivot magnitude.
    pub max_pivot: f64,
    /// The pivot floor applied.
    pub floor: f64,
}

/// Symbolic analysis of one sparsity pattern plus storage for its numeric factor.
pub struct ModifiedLdlt {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    /// Offsets of the pivots `d_j` (in factor order) within `values`.
    pivot_at: Vec<usize>,
    /// `L B L^T` only: the subdiagonal of `B` and the pivoting permutation.
    subdiag: Vec<f64>,
    piv_fwd: Vec<usize>,
    piv_inv: Vec<usize>,
    rule: PivotRule,
    /// The ordering asked for, and the one used (they differ only for [`Ordering::Auto`]).
    requested: Ordering,
    ordering: Ordering,
    mem: MemBuffer,
    /// Relative pivot floor: `floor = rel_floor * max |diag H|`.
    pub rel_floor: f64,
    /// Floor of the magnitude of a negative pivot, relative like `rel_floor` (the larger of
    /// the two applies): a nearly singular negative direction gets a step of at most
    /// `|g| / (neg_rel_floor * max |diag H|)` instead of a huge one the line search must cut.
    pub neg_rel_floor: f64,
    /// [`ModifiedLdlt::box_step`] takes negative-curvature directions to the boundary of a
    /// finite box (the exact minimiser of the model there) instead of clipping the flip.
    pub neg_to_boundary: bool,
    factored: bool,
    /// `L B L^T` only: the pivots and subdiagonal of `B` before modification (for
    /// [`ModifiedLdlt::box_step`]), and the floors applied.
    orig_diag: Vec<f64>,
    orig_sub: Vec<f64>,
    floors: (f64, f64),
    work: Vec<f64>,
}

impl ModifiedLdlt {
    /// Symbolic analysis of the pattern of `h` (values are not read).
    pub fn analyse(h: &SymCsc, rule: PivotRule) -> Result<Self, Error> {
        Self::analyse_with(h, rule, Ordering::default())
    }

    pub fn analyse_with(h: &SymCsc, rule: PivotRule, ordering: Ordering) -> Result<Self, Error> {
        if ordering == Ordering::Auto {
            let nd = Self::analyse_with(h, rule, Ordering::FineDissection)?;
            let amd = Self::analyse_with(h, rule, Ordering::Amd)?;
            // Ties go to the dissection.
            let mut best = if amd.nnz_l() < nd.nnz_l() { amd } else { nd };
            best.requested = Ordering::Auto;
            return Ok(best);
        }
        let n = h.n;
        validate(h)?;
        let sym = symbolic_ref(h);
        let cut = match ordering {
            Ordering::NestedDissection => Some(Dissection::COARSE),
            Ordering::FineDissection => Some(Dissection::FINE),
            Ordering::Amd | Ordering::Auto => None,
        };
        let (fwd, inv) = match cut {
            None => (Vec::new(), Vec::new()),
            Some(cut) => {
                let fwd = nested_dissection(h, cut);
                let mut inv = vec![0; n];
                for (new, &old) in fwd.iter().enumerate() {
                    inv[old] = new;
                }
                (fwd, inv)
            }
        };
        let order = match cut {
            None => SymmetricOrdering::Amd,
            Some(_) => SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&fwd, &inv, n)),
        };
        let mut params = CholeskySymbolicParams::default();
        if rule == PivotRule::BunchKaufman {
            // faer's simplicial path has no pivoting.
            params.supernodal_flop_ratio_threshold = SupernodalThreshold::FORCE_SUPERNODAL;
        }
        let symbolic = factorize_symbolic_cholesky(sym, Side::Upper, order, params)
            .map_err(|e| Error::Other(format!("symbolic LDL^T analysis failed: {e:?}")))?;
        let pivot_at = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                // The diagonal is the first entry of each (sorted) column of L.
                (0..n).map(|j| s.col_ptr()[j]).collect()
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                let mut at = vec![0; n];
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
        };
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Spec::<LdltParams, f64>::default()),
            symbolic.factorize_numeric_intranode_lblt_scratch::<f64>(
                par,
                Spec::<LbltParams, f64>::default(),
            ),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        let mem = MemBuffer::try_new(req)
            .map_err(|_| Error::Other("out of memory for the LDL^T workspace".into()))?;
        let len = symbolic.len_val();
        Ok(ModifiedLdlt {
            n,
            col_ptr: h.col_ptr.clone(),
            row_idx: h.row_idx.clone(),
            symbolic,
            values: vec![0.0; len],
            pivot_at,
            subdiag: vec![0.0; n],
            piv_fwd: (0..n).collect(),
            piv_inv: (0..n).collect(),
            rule,
            requested: ordering,
            ordering,
            mem,
            rel_floor: 1e-18,
            neg_rel_floor: 0.0,
            neg_to_boundary: false,
            factored: false,
            orig_diag: vec![0.0; n],
            orig_sub: vec![0.0; n],
            floors: (0.0, 0.0),
            work: vec![0.0; n],
        })
    }

    /// Whether `h` has the pattern this analysis was made for (and the same rule).
    pub fn matches(&self, h: &SymCsc, rule: PivotRule, ordering: Ordering) -> bool {
        rule == self.rule
            && ordering == self.requested
            && h.n == self.n
            && h.col_ptr == self.col_ptr
            && h.row_idx == self.row_idx
    }

    pub fn rule(&self) -> PivotRule {
        self.rule
    }

    /// The ordering the analysis used (never [`Ordering::Auto`]).
    pub fn ordering(&self) -> Ordering {
        self.ordering
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Stored entries of `L` (including the diagonal, which holds `D`).
    pub fn nnz_l(&self) -> usize {
        self.values.len()
    }

    /// Whether faer chose its supernodal variant for this pattern.
    /// A numeric factorisation is stored (the last [`ModifiedLdlt::factorize`] succeeded).
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Numeric factorisation of `h` (same pattern), then pivots replaced by
    /// `max(|d|, floor)`.
    pub fn factorize(&mut self, h: &SymCsc) -> Result<Inertia, Error> {
        if !self.matches(h, self.rule, self.requested) {
            return Err(Error::Other(
                "Hessian pattern differs from the analysed one".into(),
            ));
        }
        self.factored = false;
        let mut dmax = 0.0f64;
        for c in 0..h.n {
            let end = h.col_ptr[c + 1];
            if end > h.col_ptr[c] && h.row_idx[end - 1] == c {
                dmax = dmax.max(h.values[end - 1].abs());
            }
        }
        if !dmax.is_finite() || h.values.iter().any(|v| !v.is_finite()) {
            return Err(Error::Other("non-finite Hessian entry".into()));
        }
        let floor = if dmax > 0.0 {
            self.rel_floor * dmax
        } else {
            f64::MIN_POSITIVE
        };
        let neg_floor = floor.max(self.neg_rel_floor * dmax);
        let modify = |d: f64, floor: f64, inertia: &mut Inertia| {
            modify(d, if d < 0.0 { neg_floor } else { floor }, inertia)
        };
        let a = SparseColMatRef::new(symbolic_ref(h), &h.values);
        let mut inertia = Inertia {
            min_pivot: f64::INFINITY,
            floor,
            ..Inertia::default()
        };
        match self.rule {
            PivotRule::Flip => {
                let reg = LdltRegularization {
                    dynamic_regularization_signs: None,
                    dynamic_regularization_delta: floor,
                    dynamic_regularization_epsilon: floor,
                };
                self.symbolic
                    .factorize_numeric_ldlt(
                        &mut self.values,
                        a,
                        Side::Upper,
                        reg,
                        Par::Seq,
                        MemStack::new(&mut self.mem),
                        Spec::<LdltParams, f64>::default(),
                    )
                    .map_err(|e| Error::Other(format!("numeric LDL^T failed: {e:?}")))?;
                for &k in &self.pivot_at {
                    let d = self.values[k];
                    self.values[k] = modify(d, floor, &mut inertia)?;
                }
            }
            PivotRule::BunchKaufman => {
                self.symbolic.factorize_numeric_intranode_lblt(
                    &mut self.values,
                    &mut self.subdiag,
                    &mut self.piv_fwd,
                    &mut self.piv_inv,
                    a,
                    Side::Upper,
                    Par::Seq,
                    MemStack::new(&mut self.mem),
                    Spec::<LbltParams, f64>::default(),
                );
                self.floors = (floor, neg_floor);
                for j in 0..self.n {
                    self.orig_diag[j] = self.values[self.pivot_at[j]];
                }
                self.orig_sub.copy_from_slice(&self.subdiag);
                let mut j = 0;
                while j < self.n {
                    let (ka, b) = (self.pivot_at[j], self.subdiag[j]);
                    if b == 0.0 || j + 1 == self.n {
                        let d = self.values[ka];
                        self.values[ka] = modify(d, floor, &mut inertia)?;
                        j += 1;
                        continue;
                    }
                    // 2x2 block [[a, b], [b, c]] = V diag(l1, l2) V^T.
                    let kc = self.pivot_at[j + 1];
                    let (a, c) = (self.values[ka], self.values[kc]);
                    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                        return Err(Error::Other("non-finite pivot block in LBL^T".into()));
                    }
                    let (l1, l2, cs, sn) = block_eig(a, b, c);
                    let m1 = modify(l1, floor, &mut inertia)?;
                    let m2 = modify(l2, floor, &mut inertia)?;
                    self.values[ka] = m1 * cs * cs + m2 * sn * sn;
                    self.values[kc] = m1 * sn * sn + m2 * cs * cs;
                    let b2 = (m1 - m2) * sn * cs;
                    // An exactly diagonal block is read as two 1x1 pivots, which is what it is.
                    self.subdiag[j] = b2;
                    self.subdiag[j + 1] = 0.0;
                    j += 2;
                }
            }
        }
        self.factored = true;
        Ok(inertia)
    }

    /// Overwrites `rhs` with `M^{-1} rhs`, `M = P^T L |D| L^T P` (the last factorisation).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before a successful factorisation");
        assert_eq!(rhs.len(), self.n);
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        let stack = MemStack::new(&mut self.mem);
        match self.rule {
            PivotRule::Flip => LdltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
                Conj::No,
                mat,
                Par::Seq,
                stack,
            ),
            PivotRule::BunchKaufman => {
                // SAFETY: the arrays are the permutation and its inverse faer just wrote.
                let perm = unsafe {
                    faer::perm::PermRef::new_unchecked(&self.piv_fwd, &self.piv_inv, self.n)
                };
                IntranodeLbltRef::new(&self.symbolic, &self.values, &self.subdiag, perm)
                    .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack)
            }
        }
    }
}

/// The split solve behind [`ModifiedLdlt::box_step`] (`L B L^T` only): with
/// `H = P^T L B L^T P`, a step `s = P^T L^{-T} z` has `g.s = w.z` and `s^T H s = z^T B z`
/// where `w = L^{-1} P g`, so in the coordinates `z` the quadratic model is block diagonal and
/// its minimiser over a box `|z_j| <= delta` is found block by block.
impl ModifiedLdlt {
    /// Whether [`ModifiedLdlt::forward`] and [`ModifiedLdlt::backward`] are available.
    pub fn can_split(&self) -> bool {
        self.factored
            && self.rule == PivotRule::BunchKaufman
            && matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// `w = L^{-1} P g` in factor order.
    pub fn forward(&mut self, g: &[f64], w: &mut [f64]) {
        assert!(self.can_split());
        let n = self.n;
        let fwd = self.symbolic.perm().map(|p| p.arrays().0);
        for (i, wi) in w.iter_mut().enumerate() {
            let k = self.piv_fwd[i];
            *wi = g[fwd.map_or(k, |f| f[k])];
        }
        let SymbolicCholeskyRaw::Supernodal(sym) = self.symbolic.raw() else {
            unreachable!("checked by can_split")
        };
        // SAFETY: the arrays are the permutation and its inverse faer wrote.
        let perm = unsafe { faer::perm::PermRef::new_unchecked(&self.piv_fwd, &self.piv_inv, n) };
        let lref = SupernodalIntranodeLbltRef::new(sym, &self.values, &self.subdiag, perm);
        for k in 0..sym.n_supernodes() {
            let sn = lref.supernode(k);
            let ls = sn.val();
            let size = ls.ncols();
            let (top, bot) = ls.split_at_row(size);
            let start = sn.start();
            let xs = &mut w[start..start + size];
            solve_unit_lower_triangular_in_place(
                top,
                MatMut::from_column_major_slice_mut(xs, size, 1),
                Par::Seq,
            );
            let pat = sn.pattern();
            let tmp = &mut self.work[..pat.len()];
            matmul(
                MatMut::from_column_major_slice_mut(tmp, pat.len(), 1),
                Accum::Replace,
                bot,
                MatRef::from_column_major_slice(&w[start..start + size], size, 1),
                1.0,
                Par::Seq,
            );
            for (t, &i) in tmp.iter().zip(pat) {
                w[self.piv_inv[i]] -= t;
            }
        }
    }

    /// `s = P^T L^{-T} z` (`z` is overwritten).
    pub fn backward(&mut self, z: &mut [f64], s: &mut [f64]) {
        assert!(self.can_split());
        let n = self.n;
        let SymbolicCholeskyRaw::Supernodal(sym) = self.symbolic.raw() else {
            unreachable!("checked by can_split")
        };
        // SAFETY: as in `forward`.
        let perm = unsafe { faer::perm::PermRef::new_unchecked(&self.piv_fwd, &self.piv_inv, n) };
        let lref = SupernodalIntranodeLbltRef::new(sym, &self.values, &self.subdiag, perm);
        for k in (0..sym.n_supernodes()).rev() {
            let sn = lref.supernode(k);
            let ls = sn.val();
            let size = ls.ncols();
            let (top, bot) = ls.split_at_row(size);
            let start = sn.start();
            let pat = sn.pattern();
            let tmp = &mut self.work[..pat.len()];
            for (t, &i) in tmp.iter_mut().zip(pat) {
                *t = z[self.piv_inv[i]];
            }
            let xs = &mut z[start..start + size];
            matmul(
                MatMut::from_column_major_slice_mut(xs, size, 1),
                Accum::Add,
                bot.transpose(),
                MatRef::from_column_major_slice(tmp, pat.len(), 1),
                -1.0,
                Par::Seq,
            );
            solve_unit_upper_triangular_in_place(
                top.transpose(),
                MatMut::from_column_major_slice_mut(xs, size, 1),
                Par::Seq,
            );
        }
        let inv = self.symbolic.perm().map(|p| p.arrays().1);
        for (i, si) in s.iter_mut().enumerate() {
            *si = z[self.piv_inv[inv.map_or(i, |v| v[i])]];
        }
    }

    /// The modified step in factor coordinates split by curvature: `z_pos` holds the components
    /// along the eigen-directions of `B` with positive (or floored) pivots, `z_neg` those along
    /// negative ones (flipped), so `z_pos + z_neg` is [`ModifiedLdlt::box_step`]'s unclipped `z`.
    pub fn split_step(&self, w: &[f64], z_pos: &mut [f64], z_neg: &mut [f64]) {
        let (floor, neg_floor) = self.floors;
        self.map_directions(w, [z_pos, z_neg], |wi, l| {
            let u = -wi / l.abs().max(if l < 0.0 { neg_floor } else { floor });
            if l < 0.0 {
                [0.0, u]
            } else {
                [u, 0.0]
            }
        });
    }

    /// The most negative eigen-direction of the pivot blocks of `B`, in factor coordinates: `z`
    /// is zero but along it, where it is `-sign(w)` (so `w.z <= 0`). Returns its eigenvalue
    /// `lambda`, or `None` when no pivot is negative. With `s = backward(z)`, `g.s = w.z` and
    /// `s^T H s = lambda`.
    pub fn most_negative_direction(&self, w: &[f64], z: &mut [f64]) -> Option<f64> {
        let mut lmin = 0.0f64;
        self.map_directions(w, [&mut *z], |_, l| {
            lmin = lmin.min(l);
            [0.0]
        });
        if lmin >= 0.0 {
            return None;
        }
        let mut taken = false;
        self.map_directions(w, [z], |wi, l| {
            if l == lmin && !taken {
                taken = true;
                [if wi > 0.0 { -1.0 } else { 1.0 }]
            } else {
                [0.0]
            }
        });
        Some(lmin)
    }

    /// The step in factor coordinates: per eigen-direction of each pivot block of `B`, the
    /// modified Newton component `-w / max(|b|, floor)` clipped to `[-delta, delta]`
    /// (`delta = inf`: `z = L^T P M^{-1}(-g)`, the plain modified step). Returns `w.z`,
    /// `z^T B z` with the unmodified pivots (so `w.z + z^T B z / 2` is the quadratic model of
    /// `H` itself), and the largest unclipped `|z_j|`.
    pub fn box_step(&self, w: &[f64], delta: f64, z: &mut [f64]) -> (f64, f64, f64) {
        let (floor, neg_floor) = self.floors;
        let mag = |l: f64| l.abs().max(if l < 0.0 { neg_floor } else { floor });
        let (mut wz, mut zbz, mut umax) = (0.0, 0.0, 0.0f64);
        let mut clip = |wi: f64, l: f64| {
            let u = -wi / mag(l);
            umax = umax.max(u.abs());
            // Negative curvature: the model falls all the way to the boundary.
            let u = if l < 0.0 && delta.is_finite() && self.neg_to_boundary {
                if wi > 0.0 {
                    -delta
                } else {
                    delta
                }
            } else {
                u.clamp(-delta, delta)
            };
            wz += wi * u;
            zbz += l * u * u;
            u
        };
        self.map_directions(w, [z], |wi, l| [clip(wi, l)]);
        (wz, zbz, umax)
    }

    /// Walks the eigen-directions of the unmodified pivot blocks of `B`: `f(w_i, l)` gets the
    /// component of `w` along each direction and its eigenvalue and returns that direction's
    /// components of `K` vectors, which are rotated back into `out` (factor coordinates).
    fn map_directions<const K: usize>(
        &self,
        w: &[f64],
        mut out: [&mut [f64]; K],
        mut f: impl FnMut(f64, f64) -> [f64; K],
    ) {
        let n = self.n;
        let mut j = 0;
        while j < n {
            let b = self.orig_sub[j];
            if b == 0.0 || j + 1 == n {
                let u = f(w[j], self.orig_diag[j]);
                for (o, uk) in out.iter_mut().zip(u) {
                    o[j] = uk;
                }
                j += 1;
                continue;
            }
            let (l1, l2, cs, sn) = block_eig(self.orig_diag[j], b, self.orig_diag[j + 1]);
            let u1 = f(cs * w[j] + sn * w[j + 1], l1);
            let u2 = f(-sn * w[j] + cs * w[j + 1], l2);
            for (o, (a, b)) in out.iter_mut().zip(u1.into_iter().zip(u2)) {
                o[j] = cs * a - sn * b;
                o[j + 1] = sn * a + cs * b;
            }
            j += 2;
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
    /// [`Ordering::NestedDissection`], the default since issue 3 (every cached result used it).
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
/// except on the smallest (README, "Orderings"). Leaves keep their breadth-first order.
/// Deterministic: no randomness, ties broken by index.
pub fn nested_dissection(h: &SymCsc, cut: Dissection) -> Vec<usize> {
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
    drop(adj);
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

/// The modified pivot `max(|d|, floor)`, counted into `inertia`.
/// Eigen-decomposition of the symmetric block `[[a, b], [b, c]] = V diag(l1, l2) V^T`:
/// `(l1, l2, cos t, sin t)` with `(cos t, sin t)` the unit eigenvector of `l1`,
/// `tan 2t = 2b / (a - c)`.
fn block_eig(a: f64, b: f64, c: f64) -> (f64, f64, f64, f64) {
    let mid = 0.5 * (a + c);
    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let t = 0.5 * (2.0 * b).atan2(a - c);
    let (sn, cs) = t.sin_cos();
    (mid + rad, mid - rad, cs, sn)
}

fn modify(d: f64, floor: f64, inertia: &mut Inertia) -> Result<f64, Error> {
    if !d.is_finite() {
        return Err(Error::Other("non-finite pivot in LDL^T".into()));
    }
    inertia.min_pivot = inertia.min_pivot.min(d);
    inertia.max_pivot = inertia.max_pivot.max(d.abs());
    if d < 0.0 {
        inertia.negative += 1;
    }
    if d.abs() < floor {
        inertia.floored += 1;
    }
    Ok(d.abs().max(floor))
}

/// Checks the invariants faer would panic on: monotone column pointers, sorted in-range row
/// indices in the upper triangle.
fn validate(h: &SymCsc) -> Result<(), Error> {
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
fn symbolic_ref(h: &SymCsc) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(h.n, h.n, &h.col_ptr, None, &h.row_idx)
}
