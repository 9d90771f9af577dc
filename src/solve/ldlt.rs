//! A sparse **modified** `LDL^T` / `LBL^T` factorisation for Newton steps on indefinite
//! Hessians (docs/model.md leaves the minimiser open).
//!
//! faer factorises `H = P^T L B L^T P` (fill-reducing `P` from [`super::ordering`], see
//! [`Ordering`]; `Par::Seq` so the bits do not depend on the thread count). Then every pivot of `B` is replaced by `max(|d|, floor)`, giving the
//! positive definite `M`; `M^{-1} g` is a descent direction that along negative curvature moves
//! *away* from a saddle by as far as the Newton step of the mirrored quadratic would
//! (this escaped saddles where a Levenberg shift `H + lambda I` crawled). Two ways of getting `B`
//! ([`PivotRule`]):
//! - `BunchKaufman` (default): faer's supernodal `LBL^T` with Bunch-Kaufman pivoting inside each
//!   supernode; 1x1 pivots flipped, 2x2 blocks replaced by `V max(|Lambda|, floor) V^T`.
//!   Pivoting is only within supernodes, so growth of `L` is bounded there only; measured: half
//!   the Newton iterations of `Flip` on triangular networks in 3D.
//! - `Flip`: unpivoted `LDL^T` (as an independent implementation did with CHOLMOD), pivots flipped afterwards;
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
    IntranodeLbltRef, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw,
};
use faer::sparse::SparseColMatRef;
use faer::{Accum, Conj, MatMut, MatRef, Par, Side, Spec};

pub use super::ordering::Ordering;
use super::ordering::{pivot_positions, symbolic_ref, Analysis};

/// How the indefinite factorisation is made and modified.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PivotRule {
    /// Unpivoted `LDL^T`, pivots replaced by `max(|d|, floor)` afterwards (as an
    /// independent implementation measured with CHOLMOD). Unstable when a pivot is small and
    /// negative: `L` grows.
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
    /// The ordering asked for, and the one used (they differ only for [`Ordering::Auto`]).
    requested: Ordering,
    ordering: Ordering,
    mem: MemBuffer,
    /// Relative pivot floor: `floor = rel_floor * max |diag H|`.
    pub rel_floor: f64,
    factored: bool,
    /// `L B L^T` only: the pivots and subdiagonal of `B` before modification (for
    /// [`ModifiedLdlt::most_negative_direction`]).
    orig_diag: Vec<f64>,
    orig_sub: Vec<f64>,
    work: Vec<f64>,
}

impl ModifiedLdlt {
    /// Symbolic analysis of the pattern of `h` (values are not read).
    pub fn analyse(h: &SymCsc, rule: PivotRule) -> Result<Self, Error> {
        Self::analyse_with(h, rule, Ordering::default())
    }

    pub fn analyse_with(h: &SymCsc, rule: PivotRule, ordering: Ordering) -> Result<Self, Error> {
        // faer's simplicial path has no pivoting.
        let analysis = Analysis::new(h, ordering, rule == PivotRule::BunchKaufman)?;
        let n = h.n;
        let symbolic = analysis.symbolic;
        let pivot_at = pivot_positions(&symbolic);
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
            requested: analysis.requested,
            ordering: analysis.used,
            mem,
            rel_floor: 1e-18,
            factored: false,
            orig_diag: vec![0.0; n],
            orig_sub: vec![0.0; n],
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
                let perm = faer::perm::PermRef::new_checked(&self.piv_fwd, &self.piv_inv, self.n);
                IntranodeLbltRef::new(&self.symbolic, &self.values, &self.subdiag, perm)
                    .solve_in_place_with_conj(Conj::No, mat, Par::Seq, stack)
            }
        }
    }
}

/// The split solve (`L B L^T` only): with `H = P^T L B L^T P`, a step `s = P^T L^{-T} z` has
/// `g.s = w.z` and `s^T H s = z^T B z` where `w = L^{-1} P g`, so in the coordinates `z` the
/// quadratic model is block diagonal: each eigen-direction of a pivot block of `B` is one
/// direction of `H`'s curvature.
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
        let perm = faer::perm::PermRef::new_checked(&self.piv_fwd, &self.piv_inv, n);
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
        let perm = faer::perm::PermRef::new_checked(&self.piv_fwd, &self.piv_inv, n);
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

/// The modified pivot `max(|d|, floor)`, counted into `inertia`.
/// Eigen-decomposition of the symmetric block `[[a, b], [b, c]] = V diag(l1, l2) V^T`:
/// `(l1, l2, cos t, sin t)` with `(cos t, sin t)` the unit eigenvector of `l1`,
/// `tan 2t = 2b / (a - c)`.
fn block_eig(a: f64, b: f64, c: f64) -> (f64, f64, f64, f64) {
    let mid = 0.5 * (a + c);
    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let t = 0.5 * libm::atan2(2.0 * b, a - c);
    let (sn, cs) = libm::sincos(t);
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
