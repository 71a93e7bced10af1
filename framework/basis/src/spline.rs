//! Not-a-knot cubic spline interpolation on a uniform grid over [0, 1].
//!
//! Why not-a-knot: a natural spline forces S''(0) = S''(1) = 0, which would zero the
//! acceleration rows of the fPC boundary system and make it singular. Not-a-knot only asks
//! the third derivative to be continuous at the second and second-to-last knots, so the end
//! derivatives follow the data. Derivatives are the exact derivatives of the interpolant.

/// A cubic spline through `n` equally spaced samples on [0, 1].
///
/// Interval `k` covers `[k h, (k + 1) h]` with `h = 1 / (n - 1)`; on it the spline is
/// `c0 + c1 u + c2 u² + c3 u³` with `u = τ / h - k ∈ [0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    coefficients: Vec<[f64; 4]>,
}

impl CubicSpline {
    /// Interpolates `values` (at least 4 samples) with not-a-knot end conditions.
    pub fn not_a_knot(values: &[f64]) -> Result<Self, String> {
        let n = values.len();
        if n < 4 {
            return Err(format!("a cubic spline needs at least 4 samples, got {n}"));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!("sample {i} is {}, not a finite number", values[i]));
        }
        let h = 1.0 / (n - 1) as f64;
        // Second derivatives M_i. With not-a-knot ends on a uniform grid, M_1 and M_{n-2} are
        // the second differences there (exact for the end cubics); the rest solve the usual
        // tridiagonal system M_{i-1} + 4 M_i + M_{i+1} = 6 Δ²y_i / h².
        let second_difference = |i: usize| (values[i + 1] - 2.0 * values[i] + values[i - 1]) / (h * h);
        let mut m = vec![0.0; n];
        m[1] = second_difference(1);
        m[n - 2] = second_difference(n - 2);
        if n > 4 {
            // Thomas algorithm on unknowns 2..=n-3.
            let first = 2;
            let last = n - 3;
            let mut c_prime = vec![0.0; n];
            let mut d_prime = vec![0.0; n];
            for i in first..=last {
                let mut rhs = 6.0 * second_difference(i);
                if i == first {
                    rhs -= m[1];
                }
                if i == last {
                    rhs -= m[n - 2];
                }
                let (sub, diag, sup) =
                    (if i == first { 0.0 } else { 1.0 }, 4.0, if i == last { 0.0 } else { 1.0 });
                let denom = diag - sub * c_prime[i - 1];
                c_prime[i] = sup / denom;
                d_prime[i] = (rhs - sub * d_prime[i - 1]) / denom;
            }
            m[last] = d_prime[last];
            for i in (first..last).rev() {
                m[i] = d_prime[i] - c_prime[i] * m[i + 1];
            }
        }
        m[0] = 2.0 * m[1] - m[2];
        m[n - 1] = 2.0 * m[n - 2] - m[n - 3];
        let coefficients = (0..n - 1)
            .map(|k| {
                let (mk, mk1) = (m[k] * h * h / 6.0, m[k + 1] * h * h / 6.0);
                let (yk, yk1) = (values[k], values[k + 1]);
                [yk, yk1 - yk - 2.0 * mk - mk1, 3.0 * mk, mk1 - mk]
            })
            .collect();
        Ok(Self { coefficients })
    }

    /// Builds a spline directly from per-interval coefficients (e.g. a linear combination).
    pub fn from_coefficients(coefficients: Vec<[f64; 4]>) -> Self {
        Self { coefficients }
    }

    /// Per-interval polynomial coefficients in the local variable `u`.
    pub fn coefficients(&self) -> &[[f64; 4]] {
        &self.coefficients
    }

    /// Number of intervals (samples − 1).
    pub fn intervals(&self) -> usize {
        self.coefficients.len()
    }

    /// Interval index and local coordinate for `tau`, clamped to [0, 1].
    #[inline]
    pub fn locate(&self, tau: f64) -> (usize, f64) {
        let n = self.coefficients.len();
        let x = tau.clamp(0.0, 1.0) * n as f64;
        let k = (x as usize).min(n - 1);
        (k, x - k as f64)
    }

    /// Value and first and second derivatives with respect to τ at `tau`.
    #[inline]
    pub fn evaluate(&self, tau: f64) -> [f64; 3] {
        let (k, u) = self.locate(tau);
        let inv_h = self.coefficients.len() as f64;
        evaluate_local(&self.coefficients[k], u, inv_h)
    }

    /// Third derivative with respect to τ (piecewise constant).
    pub fn third_derivative(&self, tau: f64) -> f64 {
        let (k, _) = self.locate(tau);
        let inv_h = self.coefficients.len() as f64;
        6.0 * self.coefficients[k][3] * inv_h * inv_h * inv_h
    }
}

/// Value, d/dτ and d²/dτ² of one interval's cubic at local `u`, with `inv_h = 1 / h`.
#[inline]
pub fn evaluate_local(c: &[f64; 4], u: f64, inv_h: f64) -> [f64; 3] {
    let value = c[0] + u * (c[1] + u * (c[2] + u * c[3]));
    let d1 = (c[1] + u * (2.0 * c[2] + 3.0 * u * c[3])) * inv_h;
    let d2 = (2.0 * c[2] + 6.0 * u * c[3]) * inv_h * inv_h;
    [value, d1, d2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
        (0..n).map(|i| f(i as f64 / (n - 1) as f64)).collect()
    }

    #[test]
    fn reproduces_a_cubic_exactly_including_end_derivatives() {
        let f = |t: f64| 2.0 - t + 3.0 * t * t - 4.0 * t * t * t;
        let s = CubicSpline::not_a_knot(&grid(9, f)).unwrap();
        for tau in [0.0, 0.13, 0.5, 0.77, 1.0] {
            let [v, d1, d2] = s.evaluate(tau);
            assert!((v - f(tau)).abs() < 1e-12, "value at {tau}");
            assert!((d1 - (-1.0 + 6.0 * tau - 12.0 * tau * tau)).abs() < 1e-10, "d1 at {tau}");
            assert!((d2 - (6.0 - 24.0 * tau)).abs() < 1e-8, "d2 at {tau}");
            assert!((s.third_derivative(tau) + 24.0).abs() < 1e-6);
        }
    }

    #[test]
    fn interpolates_samples_and_converges_on_smooth_functions() {
        let f = |t: f64| (3.0 * t).sin() + t.exp();
        let s = CubicSpline::not_a_knot(&grid(256, f)).unwrap();
        for i in 0..256 {
            let tau = i as f64 / 255.0;
            assert!((s.evaluate(tau)[0] - f(tau)).abs() < 1e-14);
        }
        let [_, d1, d2] = s.evaluate(0.0);
        assert!((d1 - 4.0).abs() < 1e-6, "d1(0) = {d1}");
        assert!((d2 - 1.0).abs() < 1e-3, "d2(0) = {d2}");
    }

    #[test]
    fn rejects_short_or_non_finite_input() {
        assert!(CubicSpline::not_a_knot(&[0.0, 1.0, 2.0]).is_err());
        assert!(CubicSpline::not_a_knot(&[0.0, 1.0, f64::NAN, 2.0]).unwrap_err().contains("sample 2"));
    }
}
