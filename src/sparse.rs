//! A symmetric sparse matrix stored as its upper triangle in compressed columns (CSC), the form
//! sparse Cholesky/LDL^T factorisations take. Row indices are sorted within each column. At the
//! crate root: the model builds these matrices and the solvers factorise them, and neither layer
//! depends on the other.

#[derive(Clone, Debug, Default, PartialEq)]
pub struct SymCsc {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    pub values: Vec<f64>,
}

impl SymCsc {
    /// `y = A x` using both triangles.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for c in 0..self.n {
            for k in self.col_ptr[c]..self.col_ptr[c + 1] {
                let (r, v) = (self.row_idx[k], self.values[k]);
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
    }

    /// The entry `(r, c)` (either triangle), zero where not stored.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        let (r, c) = if r <= c { (r, c) } else { (c, r) };
        let rows = &self.row_idx[self.col_ptr[c]..self.col_ptr[c + 1]];
        match rows.binary_search(&r) {
            Ok(k) => self.values[self.col_ptr[c] + k],
            Err(_) => 0.0,
        }
    }

    /// Dense copy (tests and small problems only).
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; self.n]; self.n];
        for (c, w) in self.col_ptr.windows(2).enumerate() {
            for k in w[0]..w[1] {
                let r = self.row_idx[k];
                d[r][c] = self.values[k];
                d[c][r] = self.values[k];
            }
        }
        d
    }
}

/// Upper triangle of `tridiag(-1, d, -1)` of order `n` (eigenvalues `d - 2 cos(k pi/(n+1))`).
#[cfg(test)]
pub(crate) fn tridiag(n: usize, d: f64) -> SymCsc {
    let mut col_ptr = vec![0];
    let mut row_idx = Vec::new();
    let mut values = Vec::new();
    for c in 0..n {
        if c > 0 {
            row_idx.push(c - 1);
            values.push(-1.0);
        }
        row_idx.push(c);
        values.push(d);
        col_ptr.push(row_idx.len());
    }
    SymCsc {
        n,
        col_ptr,
        row_idx,
        values,
    }
}
