//! Functional principal component analysis of recorded trajectories (Ramsay & Silverman).
//!
//! Per DoF: every recording is time-normalised onto a common grid of `samples` points over
//! [0, 1]; its mean pose (the time average, with trapezoid weights) is its offset x̄; the
//! cross-recording mean of the centred curves is S0; S1..Sk are the leading eigenfunctions
//! of the covariance operator of the residuals. With quadrature weights W, the discretised
//! operator is `W^½ C W^½` (symmetric); its eigenvectors u give eigenfunctions ξ = W^-½ u,
//! normalised so that ∫ ξ² dτ = 1. Each eigenfunction's sign is chosen so that its largest
//! magnitude sample is positive.
//!
//! With `smoothing` μ > 0 the components are Silverman's (1996) smoothed principal
//! components (Ramsay & Silverman 2005, ch. 9): they maximise the explained variance over
//! ‖ξ‖² + μ ‖ξ''‖², the generalised eigenproblem W C W ξ = λ (W + μ D₂ᵀ W D₂) ξ with D₂ the
//! second-difference operator. Without it, components that explain little variance are
//! poorly determined by the data (near-degenerate eigenvalues) and can be rough; the
//! roughness penalty picks the smooth ones, as functional data analysis practice does.

use nalgebra::DMatrix;

use humotion_basis::Recording;
use humotion_basis::{Basis, BasisError, DofBasis};

/// The result of [`extract`]: the basis and, per DoF, the fraction of variance each
/// extracted component explains (of the total residual variance).
#[derive(Debug, Clone)]
pub struct Extraction {
    /// The extracted basis (explained variance is also stored in it).
    pub basis: Basis,
    /// `explained[d][i]`: fraction of DoF `d`'s variance explained by component `i + 1`.
    pub explained: Vec<Vec<f64>>,
}

/// Trapezoid weights of a uniform grid on [0, 1].
pub fn trapezoid_weights(samples: usize) -> Vec<f64> {
    let h = 1.0 / (samples - 1) as f64;
    (0..samples).map(|i| if i == 0 || i + 1 == samples { h / 2.0 } else { h }).collect()
}

/// Extracts S0 and `components` fPCs per DoF from `recordings` on a grid of `samples` points.
///
/// All recordings must have the same number of DoFs (3 or 6); there must be more recordings
/// than components.
pub fn extract(
    recordings: &[Recording],
    components: usize,
    samples: usize,
    smoothing: f64,
) -> Result<Extraction, BasisError> {
    let invalid = |m: String| BasisError::Invalid(m);
    let Some(first) = recordings.first() else {
        return Err(invalid("no recordings".into()));
    };
    let dof_count = first.dofs.len();
    if let Some(i) = recordings.iter().position(|r| r.dofs.len() != dof_count) {
        return Err(invalid(format!(
            "recording {i} has {} DoFs, recording 0 has {dof_count}",
            recordings[i].dofs.len()
        )));
    }
    if components == 0 || components >= samples {
        return Err(invalid(format!("components must be in 1..{samples}, got {components}")));
    }
    if recordings.len() <= components {
        return Err(invalid(format!("{} recordings cannot give {components} components", recordings.len())));
    }
    if !(smoothing.is_finite() && smoothing >= 0.0) {
        return Err(invalid(format!("smoothing must be a finite number ≥ 0, got {smoothing}")));
    }
    let weights = trapezoid_weights(samples);
    // Cholesky factor of B = W + μ D₂ᵀ W D₂ (B = W without smoothing).
    let h = 1.0 / (samples - 1) as f64;
    let mut penalty = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(weights.clone()));
    if smoothing > 0.0 {
        for k in 1..samples - 1 {
            // Row k of D₂: (1, −2, 1) / h² at k − 1, k, k + 1, weighted by h.
            let taps = [(k - 1, 1.0), (k, -2.0), (k + 1, 1.0)];
            for &(a, wa) in &taps {
                for &(b, wb) in &taps {
                    penalty[(a, b)] += smoothing * h * wa * wb / (h * h * h * h);
                }
            }
        }
    }
    let cholesky = nalgebra::Cholesky::new(penalty)
        .ok_or_else(|| invalid("the roughness penalty is not positive definite".into()))?;
    let lower = cholesky.l();
    let lower_inverse =
        lower.clone().try_inverse().ok_or_else(|| invalid("singular penalty factor".into()))?;
    let resampled: Vec<Vec<Vec<f64>>> = recordings.iter().map(|r| r.resample_normalised(samples)).collect();
    let count = recordings.len() as f64;

    let mut dofs = Vec::with_capacity(dof_count);
    let mut explained = Vec::with_capacity(dof_count);
    for d in 0..dof_count {
        let centred: Vec<Vec<f64>> = resampled
            .iter()
            .map(|r| {
                let curve = &r[d];
                let offset: f64 = curve.iter().zip(&weights).map(|(x, w)| x * w).sum();
                curve.iter().map(|x| x - offset).collect()
            })
            .collect();
        let mean: Vec<f64> =
            (0..samples).map(|k| centred.iter().map(|c| c[k]).sum::<f64>() / count).collect();
        // Rows: residual curves scaled by w, so that Yᵀ Y / R = W C W; the symmetric
        // operator L⁻¹ (W C W) L⁻ᵀ has eigenvectors u and ξ = L⁻ᵀ u.
        let y = DMatrix::from_fn(recordings.len(), samples, |j, k| (centred[j][k] - mean[k]) * weights[k]);
        let projected = &y * lower_inverse.transpose();
        let operator = (projected.transpose() * &projected) / count;
        let eigen = nalgebra::SymmetricEigen::new(operator);
        // Total variance ∫ C(τ, τ) dτ, for the explained fractions.
        let total: f64 = (0..samples)
            .map(|k| weights[k] * centred.iter().map(|c| (c[k] - mean[k]).powi(2)).sum::<f64>() / count)
            .sum();
        let mut order: Vec<usize> = (0..samples).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let mut functions = vec![mean];
        let mut fractions = Vec::with_capacity(components);
        for &index in order.iter().take(components) {
            let u = eigen.eigenvectors.column(index).into_owned();
            let xi_vector = lower_inverse.transpose() * u;
            let mut xi: Vec<f64> = xi_vector.iter().copied().collect();
            let norm = xi.iter().zip(&weights).map(|(x, w)| x * x * w).sum::<f64>().sqrt();
            // Variance explained by ξ (normalised): ∫∫ ξ C ξ = mean over recordings of ⟨r, ξ⟩².
            let explained_variance: f64 = (0..recordings.len())
                .map(|j| (0..samples).map(|k| y[(j, k)] * xi[k]).sum::<f64>().powi(2))
                .sum::<f64>()
                / count
                / (norm * norm);
            let peak = xi.iter().copied().fold(0.0_f64, |m, x| if x.abs() > m.abs() { x } else { m });
            let sign = if peak < 0.0 { -1.0 } else { 1.0 };
            xi.iter_mut().for_each(|x| *x *= sign / norm);
            functions.push(xi);
            fractions.push(if total > 0.0 { explained_variance / total } else { 0.0 });
        }
        dofs.push(DofBasis { functions, explained_variance: Some(fractions.clone()) });
        explained.push(fractions);
    }
    Ok(Extraction { basis: Basis::new(dofs, "fPCA extraction")?, explained })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Zero-mean, orthonormal (under trapezoid weights) test functions: Legendre-like shapes
    /// orthogonalised numerically.
    fn orthonormal_functions(samples: usize, count: usize) -> Vec<Vec<f64>> {
        let w = trapezoid_weights(samples);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).zip(&w).map(|((x, y), w)| x * y * w).sum::<f64>();
        let mut out: Vec<Vec<f64>> = vec![vec![1.0; samples]];
        for p in 1..=count {
            let mut f: Vec<f64> = (0..samples)
                .map(|k| {
                    let t = k as f64 / (samples - 1) as f64;
                    (std::f64::consts::PI * p as f64 * t).sin() + t.powi(p as i32)
                })
                .collect();
            for g in &out {
                let c = dot(&f, g) / dot(g, g);
                f.iter_mut().zip(g).for_each(|(x, y)| *x -= c * y);
            }
            let n = dot(&f, &f).sqrt();
            f.iter_mut().for_each(|x| *x /= n);
            out.push(f);
        }
        out.remove(0); // the constant only served to make the others zero-mean
        out
    }

    #[test]
    fn recovers_a_known_basis_from_curves_synthesised_from_it() {
        let samples = 64;
        let truth = orthonormal_functions(samples, 3);
        let s0: Vec<f64> = (0..samples).map(|k| (k as f64 / 63.0).powi(2)).collect();
        let s0_offset: f64 = s0.iter().zip(trapezoid_weights(samples)).map(|(x, w)| x * w).sum();
        let sigmas = [0.3, 0.1, 0.03];
        let recordings_count = 40;
        // Scores: centred and mutually orthogonal across recordings, so that the sample
        // covariance is exactly diagonal and the eigenfunctions are exactly the true ones.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut scores: Vec<Vec<f64>> = Vec::new();
        for (i, sigma) in sigmas.iter().enumerate() {
            let mut s: Vec<f64> = (0..recordings_count).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mean = s.iter().sum::<f64>() / recordings_count as f64;
            s.iter_mut().for_each(|x| *x -= mean);
            for prev in &scores[..i] {
                let c = s.iter().zip(prev).map(|(a, b)| a * b).sum::<f64>()
                    / prev.iter().map(|b| b * b).sum::<f64>();
                s.iter_mut().zip(prev).for_each(|(a, b)| *a -= c * b);
            }
            let rms = (s.iter().map(|x| x * x).sum::<f64>() / recordings_count as f64).sqrt();
            s.iter_mut().for_each(|x| *x *= sigma / rms);
            scores.push(s);
        }
        let recordings: Vec<Recording> = (0..recordings_count)
            .map(|j| {
                let offset = rng.random_range(-1.0..1.0);
                let curve: Vec<f64> = (0..samples)
                    .map(|k| offset + s0[k] + (0..3).map(|i| scores[i][j] * truth[i][k]).sum::<f64>())
                    .collect();
                let t = (0..samples).map(|k| 2.0 * k as f64 / (samples - 1) as f64).collect();
                Recording { t, dofs: vec![curve.clone(), curve.clone(), curve] }
            })
            .collect();
        let result = extract(&recordings, 3, samples, 0.0).unwrap();
        let dof = result.basis.dof(0);
        for k in 0..samples {
            assert!((dof.functions[0][k] - (s0[k] - s0_offset)).abs() < 1e-9, "S0 at {k}");
        }
        for i in 0..3 {
            let sign = if dof.functions[i + 1][0] * truth[i][0] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..samples {
                assert!((sign * dof.functions[i + 1][k] - truth[i][k]).abs() < 1e-7, "S{} at {k}", i + 1);
            }
        }
        let total: f64 = sigmas.iter().map(|s| s * s).sum();
        for (i, sigma) in sigmas.iter().enumerate() {
            assert!((result.explained[0][i] - sigma * sigma / total).abs() < 1e-9);
        }
    }

    #[test]
    fn rejects_too_few_recordings() {
        let r = Recording { t: vec![0.0, 1.0, 2.0, 3.0], dofs: vec![vec![0.0; 4]; 3] };
        assert!(extract(&[r], 2, 16, 0.0).unwrap_err().to_string().contains("cannot give 2 components"));
    }
}
