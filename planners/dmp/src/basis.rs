//! Basis functions of the forcing term, on the phase variable x ∈ (0, 1].
//!
//! Conventions of Ginesi's reference implementation (NOTES.md §2): N + 1 centres
//! c_i = exp(−α i / N), i = 0..N, equally spaced in time. Mollifier-like functions
//! Φ_i = exp(−1 / (1 − r²)) for r = |a_i (x − c_i)| < 1, else 0, with a_i = 1 / |c_i − c_{i−1}|
//! and a_0 = a_1; Gaussians Φ_i = exp(−h_i (x − c_i)²) with h_i = 1 / (c_{i+1} − c_i)² and
//! h_N = h_{N−1}. The forcing term uses the normalised ψ_i = Φ_i / Σ Φ_j, defined as 0 where
//! every Φ vanishes (outside the mollifiers' supports).

use serde::Deserialize;

/// Which family of basis functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BasisKind {
    /// Compactly supported mollifier-like bumps (the paper's choice).
    Mollifier,
    /// Gaussians (the classical DMP).
    Gaussian,
}

/// A set of basis functions on the phase.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseBasis {
    kind: BasisKind,
    centres: Vec<f64>,
    /// a_i (mollifier) or h_i (Gaussian).
    widths: Vec<f64>,
    /// Mollifier supports (c_i − 1/a_i, c_i + 1/a_i); both ends decrease with i.
    support_low: Vec<f64>,
    support_high: Vec<f64>,
}

impl PhaseBasis {
    /// `count` functions (≥ 2) for phase rate `alpha`.
    pub fn new(kind: BasisKind, count: usize, alpha: f64) -> Self {
        let n = (count - 1) as f64;
        let centres: Vec<f64> = (0..count).map(|i| (-alpha * i as f64 / n).exp()).collect();
        let widths = match kind {
            BasisKind::Mollifier => {
                let mut a: Vec<f64> = (0..count)
                    .map(|i| if i == 0 { 0.0 } else { 1.0 / (centres[i] - centres[i - 1]).abs() })
                    .collect();
                a[0] = a[1];
                a
            }
            BasisKind::Gaussian => {
                let mut h: Vec<f64> = (0..count)
                    .map(|i| if i + 1 < count { 1.0 / (centres[i + 1] - centres[i]).powi(2) } else { 0.0 })
                    .collect();
                h[count - 1] = h[count - 2];
                h
            }
        };
        let support_low = centres.iter().zip(&widths).map(|(c, a)| c - 1.0 / a).collect();
        let support_high = centres.iter().zip(&widths).map(|(c, a)| c + 1.0 / a).collect();
        Self { kind, centres, widths, support_low, support_high }
    }

    /// Indices of the functions that can be non-zero at `x`: for mollifiers the contiguous
    /// run whose supports contain x (found by bisection; both support ends are monotone);
    /// every function for Gaussians.
    #[inline]
    fn active(&self, x: f64) -> std::ops::Range<usize> {
        match self.kind {
            BasisKind::Gaussian => 0..self.centres.len(),
            BasisKind::Mollifier => {
                let end = self.support_high.partition_point(|&high| high > x);
                let start = self.support_low.partition_point(|&low| low >= x);
                start..end.max(start)
            }
        }
    }

    /// Number of functions.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Whether there are no functions (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// Writes the normalised ψ_i(x) into `out`; all zero where every Φ_i vanishes.
    #[inline]
    pub fn normalised(&self, x: f64, out: &mut [f64]) {
        let mut sum = 0.0;
        for ((o, c), w) in out.iter_mut().zip(&self.centres).zip(&self.widths) {
            let phi = match self.kind {
                BasisKind::Mollifier => {
                    // Compact support: most functions are exactly zero and cost no exp.
                    let r = (w * (x - c)).abs();
                    if r < 1.0 { (-1.0 / (1.0 - r * r)).exp() } else { 0.0 }
                }
                BasisKind::Gaussian => (-w * (x - c) * (x - c)).exp(),
            };
            *o = phi;
            sum += phi;
        }
        if sum > 0.0 {
            out.iter_mut().for_each(|o| *o /= sum);
        }
    }

    /// The forcing terms Σ_i w_i ψ_i(x) of several weight vectors at once (one per DoF) into
    /// `out`: each Φ_i is evaluated once, zeros are skipped, one division per DoF.
    #[inline]
    pub fn forcing_many(&self, x: f64, weights: &[Vec<f64>], out: &mut [f64]) {
        let mut sum = 0.0;
        out.iter_mut().for_each(|o| *o = 0.0);
        // Skipped functions are exactly zero, so the sums equal the full loop's bit for bit.
        for i in self.active(x) {
            let (c, w) = (&self.centres[i], &self.widths[i]);
            let phi = match self.kind {
                BasisKind::Mollifier => {
                    let r = (w * (x - c)).abs();
                    if r < 1.0 { (-1.0 / (1.0 - r * r)).exp() } else { continue }
                }
                BasisKind::Gaussian => (-w * (x - c) * (x - c)).exp(),
            };
            sum += phi;
            for (o, dof_weights) in out.iter_mut().zip(weights) {
                *o += dof_weights[i] * phi;
            }
        }
        if sum > 0.0 {
            let inverse = 1.0 / sum;
            out.iter_mut().for_each(|o| *o *= inverse);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_functions_sum_to_one_inside_the_support_and_vanish_outside() {
        let basis = PhaseBasis::new(BasisKind::Mollifier, 21, 4.0);
        let mut psi = vec![0.0; 21];
        for x in [1.0, 0.7, 0.3, 0.05, (-4.0_f64).exp()] {
            basis.normalised(x, &mut psi);
            assert!((psi.iter().sum::<f64>() - 1.0).abs() < 1e-12, "at {x}");
        }
        basis.normalised(1e-6, &mut psi);
        assert!(psi.iter().all(|p| *p == 0.0), "0/0 is defined as 0 outside every support");
        let gaussian = PhaseBasis::new(BasisKind::Gaussian, 21, 4.0);
        gaussian.normalised(1e-6, &mut psi);
        assert!((psi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn skipping_inactive_mollifiers_changes_nothing() {
        for (count, alpha) in [(21, 4.0), (5, 4.0), (50, 8.0), (3, 1.0)] {
            let basis = PhaseBasis::new(BasisKind::Mollifier, count, alpha);
            let weights: Vec<Vec<f64>> =
                (0..3).map(|d| (0..count).map(|i| (i * 7 + d) as f64 * 0.1 - 1.0).collect()).collect();
            let mut psi = vec![0.0; count];
            let mut fast = [0.0; 3];
            for k in 0..=2000 {
                let x = (-alpha * k as f64 / 1500.0).exp();
                basis.normalised(x, &mut psi);
                basis.forcing_many(x, &weights, &mut fast);
                for d in 0..3 {
                    let full: f64 = psi.iter().zip(&weights[d]).map(|(p, w)| p * w).sum();
                    assert!(
                        (fast[d] - full).abs() <= 1e-12 * (1.0 + full.abs()),
                        "x {x}: {} vs {full}",
                        fast[d]
                    );
                }
            }
        }
    }

    #[test]
    fn centres_are_equally_spaced_in_time() {
        let basis = PhaseBasis::new(BasisKind::Gaussian, 5, 4.0);
        let times: Vec<f64> = basis.centres.iter().map(|c| -c.ln() / 4.0).collect();
        for (i, t) in times.iter().enumerate() {
            assert!((t - i as f64 / 4.0).abs() < 1e-12);
        }
    }
}
