//! A sparse **modified** `LDL^T` factorisation for Newton steps on indefinite Hessians
//! (MODEL.md leaves the minimiser open; issue 3 fixes the method).
//!
//! `H = P^T L D L^T P` is computed by faer (AMD ordering, supernodal or simplicial as faer's flop
//! ratio decides, `Par::Seq` so the bits do not depend on the thread count), *without* pivoting.
//! Afterwards every pivot is replaced by `max(|d_j|, floor)`, giving the positive definite
//! `M = P^T L |D| L^T P`. `M^{-1} g` is a descent direction that, along directions of negative
//! curvature, moves *away* from the saddle by as far as the Newton step of the mirrored quadratic
//! would: this is what escaped the saddles of the planar landscape where a Levenberg shift
//! `H + lambda I` crawled (issue 3). Pivots smaller than the floor in magnitude (including exact
//! zeros, which would stop a plain `LDL^T`) are set to the floor already inside the
//! factorisation by faer's dynamic regularisation, keeping their sign, and flipped afterwards.
//!
//! The symbolic analysis (ordering, elimination tree, supernodes) depends only on the pattern,
//! which the problems keep fixed: it is done once and reused for every numeric factorisation.

use crate::sparse::SymCsc;
use crate::Error;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LdltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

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
    mem: MemBuffer,
    /// Relative pivot floor: `floor = rel_floor * max |diag H|`.
    pub rel_floor: f64,
    factored: bool,
}

impl ModifiedLdlt {
    /// Symbolic analysis of the pattern of `h` (values are not read).
    pub fn analyse(h: &SymCsc) -> Result<Self, Error> {
        let n = h.n;
        validate(h)?;
        let sym = symbolic_ref(h);
        let symbolic = factorize_symbolic_cholesky(
            sym,
            Side::Upper,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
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
            mem,
            rel_floor: 1e-12,
            factored: false,
        })
    }

    /// Whether `h` has the pattern this analysis was made for.
    pub fn matches(&self, h: &SymCsc) -> bool {
        h.n == self.n && h.col_ptr == self.col_ptr && h.row_idx == self.row_idx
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
        if !self.matches(h) {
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
        let mut inertia = Inertia {
            min_pivot: f64::INFINITY,
            floor,
            ..Inertia::default()
        };
        for &k in &self.pivot_at {
            let d = self.values[k];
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
            self.values[k] = d.abs().max(floor);
        }
        self.factored = true;
        Ok(inertia)
    }

    /// Overwrites `rhs` with `M^{-1} rhs`, `M = P^T L |D| L^T P` (the last factorisation).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "solve before a successful factorisation");
        assert_eq!(rhs.len(), self.n);
        let ldlt = LdltRef::new(&self.symbolic, &self.values);
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, 1);
        ldlt.solve_in_place_with_conj(Conj::No, mat, Par::Seq, MemStack::new(&mut self.mem));
    }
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
