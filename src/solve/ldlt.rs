//! A sparse **modified** `LDL^T` / `LBL^T` factorisation for Newton steps on indefinite
//! Hessians (MODEL.md leaves the minimiser open; issue 3 fixes the method).
//!
//! faer factorises `H = P^T L B L^T P` (AMD ordering, `Par::Seq` so the bits do not depend on
//! the thread count). Then every pivot of `B` is replaced by `max(|d|, floor)`, giving the
//! positive definite `M`; `M^{-1} g` is a descent direction that along negative curvature moves
//! *away* from a saddle by as far as the Newton step of the mirrored quadratic would (issue 3:
//! this escaped saddles where a Levenberg shift `H + lambda I` crawled). Two ways of getting `B`
//! ([`PivotRule`]):
//! - `BunchKaufman` (default): faer's supernodal `LBL^T` with Bunch-Kaufman pivoting inside each
//!   supernode; 1x1 pivots flipped, 2x2 blocks replaced by `V max(|Lambda|, floor) V^T`.
//!   Bounded growth of `L`, fewer Newton iterations on networks (measured, see the report).
//! - `Flip`: unpivoted `LDL^T` (what issue 3 did with CHOLMOD), pivots flipped afterwards;
//!   pivots below the floor in magnitude, including exact zeros, are set to the floor inside the
//!   factorisation by faer's dynamic regularisation (keeping their sign). About half the cost
//!   per factorisation, but small negative pivots let `L` grow and spoil the direction.
//!
//! The symbolic analysis (ordering, elimination tree, supernodes) depends only on the pattern,
//! which the problems keep fixed: it is done once and reused for every numeric factorisation.

use crate::sparse::SymCsc;
use crate::Error;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::lblt::factor::LbltParams;
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, IntranodeLbltRef, LdltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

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
    mem: MemBuffer,
    /// Relative pivot floor: `floor = rel_floor * max |diag H|`.
    pub rel_floor: f64,
    factored: bool,
}

impl ModifiedLdlt {
    /// Symbolic analysis of the pattern of `h` (values are not read).
    pub fn analyse(h: &SymCsc, rule: PivotRule) -> Result<Self, Error> {
        let n = h.n;
        validate(h)?;
        let sym = symbolic_ref(h);
        let mut params = CholeskySymbolicParams::default();
        if rule == PivotRule::BunchKaufman {
            // faer's simplicial path has no pivoting.
            params.supernodal_flop_ratio_threshold = SupernodalThreshold::FORCE_SUPERNODAL;
        }
        let symbolic =
            factorize_symbolic_cholesky(sym, Side::Upper, SymmetricOrdering::Amd, params)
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
            mem,
            rel_floor: 1e-12,
            factored: false,
        })
    }

    /// Whether `h` has the pattern this analysis was made for (and the same rule).
    pub fn matches(&self, h: &SymCsc, rule: PivotRule) -> bool {
        rule == self.rule && h.n == self.n && h.col_ptr == self.col_ptr && h.row_idx == self.row_idx
    }

    pub fn rule(&self) -> PivotRule {
        self.rule
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Stored entries of `L` (including the diagonal, which holds `D`).
    pub fn nnz_l(&self) -> usize {
        self.values.len()
    }

    /// Whether faer chose its supernodal variant for this pattern.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Numeric factorisation of `h` (same pattern), then pivots replaced by
    /// `max(|d|, floor)`.
    pub fn factorize(&mut self, h: &SymCsc) -> Result<Inertia, Error> {
        if !self.matches(h, self.rule) {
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
                    let mid = 0.5 * (a + c);
                    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
                    let (l1, l2) = (mid + rad, mid - rad);
                    // Unit eigenvector of l1: (cos t, sin t) with tan 2t = 2b / (a - c).
                    let t = 0.5 * (2.0 * b).atan2(a - c);
                    let (sn, cs) = t.sin_cos();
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

/// The modified pivot `max(|d|, floor)`, counted into `inertia`.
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
