//! Accurate, order-fixed summation: energy ratios such as `E_wr / E_pl` near 1 need sums of
//! ~10^5 terms accurate to ~1e-13, and results must not depend on the thread count. At the
//! crate root, below every layer: networks, the model, the solvers and the analysis sum with it.

/// Interleaved lanes of [`sum`] and [`dot`]: independent chains of additions, which the
/// compiler vectorises without reordering any of them.
const LANES: usize = 4;

/// A running Neumaier sum: the rounded sum and the accumulated rounding errors.
#[derive(Clone, Copy, Default)]
struct Compensated {
    s: f64,
    c: f64,
}

impl Compensated {
    #[inline(always)]
    fn add(&mut self, v: f64) {
        let t = self.s + v;
        self.c += if self.s.abs() >= v.abs() {
            (self.s - t) + v
        } else {
            (v - t) + self.s
        };
        self.s = t;
    }
}

/// Neumaier's compensated sum in [`LANES`] lanes (term `i` to lane `i % LANES`); the lanes'
/// sums and the terms left over are then summed with compensation, and all corrections added,
/// in a fixed order. As accurate as one compensated sum, and the same bits on every machine.
#[inline(always)]
fn compensated(chunks: impl Iterator<Item = [f64; LANES]>, rest: impl Iterator<Item = f64>) -> f64 {
    let mut lanes = [Compensated::default(); LANES];
    for v in chunks {
        for k in 0..LANES {
            lanes[k].add(v[k]);
        }
    }
    let mut total = Compensated::default();
    for lane in &lanes {
        total.add(lane.s);
    }
    for v in rest {
        total.add(v);
    }
    let c = (lanes[0].c + lanes[1].c) + (lanes[2].c + lanes[3].c);
    total.s + (total.c + c)
}

/// `sum_i v_i`, compensated, in a fixed order.
pub fn sum(values: &[f64]) -> f64 {
    let (chunks, rest) = values.as_chunks::<LANES>();
    compensated(chunks.iter().copied(), rest.iter().copied())
}

/// `a.b`, compensated, in a fixed order.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "dot of vectors of different lengths");
    let ((ca, ra), (cb, rb)) = (a.as_chunks::<LANES>(), b.as_chunks::<LANES>());
    compensated(
        ca.iter()
            .zip(cb)
            .map(|(x, y)| std::array::from_fn(|k| x[k] * y[k])),
        ra.iter().zip(rb).map(|(x, y)| x * y),
    )
}

/// `out = x + a s`.
pub fn axpy(out: &mut [f64], x: &[f64], a: f64, s: &[f64]) {
    for ((o, xi), si) in out.iter_mut().zip(x).zip(s) {
        *o = xi + a * si;
    }
}

/// `y += a x`.
pub fn add_scaled(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `max |v_i|`, NaN-propagating (a NaN force must never look converged).
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, &x| {
        if x.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(x.abs())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_sum_beats_naive() {
        // 1 + 1e5 copies of 1e-16: the naive sum loses every small term.
        let v: Vec<f64> = std::iter::once(1.0)
            .chain(std::iter::repeat_n(1e-16, 100_000))
            .collect();
        let naive: f64 = v.iter().sum();
        assert_eq!(naive, 1.0);
        let exact = 1.0 + 1e-11;
        assert!((sum(&v) - exact).abs() / exact < 1e-15);
    }

    #[test]
    fn every_length_sums_every_term_once() {
        // Integers below 2^53 sum exactly: every lane and every left-over term counted once.
        for n in 0..20usize {
            let v: Vec<f64> = (1..=n).map(|i| (i * i) as f64).collect();
            let w: Vec<f64> = (1..=n).map(|i| i as f64).collect();
            assert_eq!(sum(&v), (n * (n + 1) * (2 * n + 1) / 6) as f64, "n = {n}");
            assert_eq!(dot(&w, &w), sum(&v), "n = {n}");
        }
    }

    #[test]
    fn max_abs_sees_nan() {
        assert!(max_abs(&[1.0, f64::NAN, 2.0]).is_nan());
        assert_eq!(max_abs(&[1.0, -3.0, 2.0]), 3.0);
    }
}
