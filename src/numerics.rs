//! Accurate, order-fixed summation: energy ratios such as `E_wr / E_pl` near 1 need sums of
//! ~10^5 terms accurate to ~1e-13, and results must not depend on the thread count.

/// Neumaier's compensated sum, in iteration order.
pub fn sum(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut s = 0.0f64;
    let mut c = 0.0f64;
    for v in values {
        let t = s + v;
        c += if s.abs() >= v.abs() {
            (s - t) + v
        } else {
            (v - t) + s
        };
        s = t;
    }
    s + c
}

/// `a.b`, summed with compensation in index order.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    sum(a.iter().zip(b).map(|(x, y)| x * y))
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
        assert!((sum(v.iter().copied()) - exact).abs() / exact < 1e-15);
    }

    #[test]
    fn max_abs_sees_nan() {
        assert!(max_abs(&[1.0, f64::NAN, 2.0]).is_nan());
        assert_eq!(max_abs(&[1.0, -3.0, 2.0]), 3.0);
    }
}
