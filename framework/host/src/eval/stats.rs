//! The rank tests the paper's comparisons use, with p-values and effect sizes:
//! Kruskal–Wallis across several groups and the Wilcoxon signed-rank test for paired
//! samples. Distributions come from `statrs`.

use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

/// Ranks of `values` (1-based, ties given their mean rank) and the tie correction term
/// Σ (t³ − t) over groups of t tied values.
fn ranks(values: &[f64]) -> (Vec<f64>, f64) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = mean;
        }
        let t = (j - i + 1) as f64;
        ties += t * t * t - t;
        i = j + 1;
    }
    (ranks, ties)
}

/// A Kruskal–Wallis test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KruskalWallis {
    /// H, corrected for ties.
    pub h: f64,
    /// Degrees of freedom (groups − 1).
    pub df: usize,
    /// P(χ²_df ≥ H).
    pub p: f64,
    /// Effect size ε² = H / (n − 1) (0: no difference between groups; 1: the groups' ranks
    /// do not overlap).
    pub epsilon_squared: f64,
    /// Observations in all groups.
    pub n: usize,
}

/// The Kruskal–Wallis test of whether `groups` come from one distribution; `None` with
/// fewer than two non-empty groups, fewer than three values, or all values equal.
/// Non-finite values are left out.
pub fn kruskal_wallis(groups: &[Vec<f64>]) -> Option<KruskalWallis> {
    let groups: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| g.iter().copied().filter(|v| v.is_finite()).collect::<Vec<_>>())
        .filter(|g| !g.is_empty())
        .collect();
    let all: Vec<f64> = groups.iter().flatten().copied().collect();
    let n = all.len();
    if groups.len() < 2 || n < 3 {
        return None;
    }
    let (r, ties) = ranks(&all);
    let nf = n as f64;
    let mut offset = 0;
    let mut sum = 0.0;
    for g in &groups {
        let rank_sum: f64 = r[offset..offset + g.len()].iter().sum();
        sum += rank_sum * rank_sum / g.len() as f64;
        offset += g.len();
    }
    let correction = 1.0 - ties / (nf * nf * nf - nf);
    if correction <= 0.0 {
        return None;
    }
    let h = (12.0 / (nf * (nf + 1.0)) * sum - 3.0 * (nf + 1.0)) / correction;
    let df = groups.len() - 1;
    let p = ChiSquared::new(df as f64).ok().map_or(f64::NAN, |d| d.sf(h.max(0.0)));
    Some(KruskalWallis { h, df, p, epsilon_squared: h / (nf - 1.0), n })
}

/// A Wilcoxon signed-rank test of paired samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedRank {
    /// Pairs with a non-zero difference (the others are dropped, Wilcoxon's convention).
    pub n: usize,
    /// Sum of the ranks of positive differences (x > y), R's `V`.
    pub w_plus: f64,
    /// Two-sided p-value: exact (the permutation distribution of the signed ranks, ties
    /// included) for n ≤ [`EXACT_LIMIT`], otherwise the normal approximation with tie and
    /// continuity corrections.
    pub p: f64,
    /// Whether `p` is exact.
    pub exact: bool,
    /// Matched-pairs rank-biserial correlation (W+ − W−) / (W+ + W−), from −1 (y larger in
    /// every pair) to 1 (x larger in every pair).
    pub rank_biserial: f64,
}

/// Largest number of pairs for which the p-value is computed exactly.
pub const EXACT_LIMIT: usize = 25;

/// The Wilcoxon signed-rank test of `x` against `y`, paired by index; pairs with a
/// non-finite value are left out. `None` with no pair that differs.
pub fn signed_rank(x: &[f64], y: &[f64]) -> Option<SignedRank> {
    let differences: Vec<f64> =
        x.iter().zip(y).map(|(a, b)| a - b).filter(|d| d.is_finite() && *d != 0.0).collect();
    let n = differences.len();
    if n == 0 {
        return None;
    }
    let magnitudes: Vec<f64> = differences.iter().map(|d| d.abs()).collect();
    let (r, ties) = ranks(&magnitudes);
    // + 0.0: the empty sum is -0.0.
    let w_plus: f64 =
        r.iter().zip(&differences).filter(|(_, d)| **d > 0.0).map(|(r, _)| r).sum::<f64>() + 0.0;
    let nf = n as f64;
    let total = nf * (nf + 1.0) / 2.0;
    let rank_biserial = (2.0 * w_plus - total) / total;
    if n <= EXACT_LIMIT {
        // Doubled ranks are integers even with ties: count the sign assignments by their
        // doubled positive rank sum.
        let doubled: Vec<usize> = r.iter().map(|r| (2.0 * r).round() as usize).collect();
        let max: usize = doubled.iter().sum();
        let mut counts = vec![0.0_f64; max + 1];
        counts[0] = 1.0;
        for &d in &doubled {
            for s in (d..=max).rev() {
                counts[s] += counts[s - d];
            }
        }
        let observed = (2.0 * w_plus).round() as usize;
        let all: f64 = counts.iter().sum();
        let lower: f64 = counts[..=observed].iter().sum::<f64>() / all;
        let upper: f64 = counts[observed..].iter().sum::<f64>() / all;
        let p = (2.0 * lower.min(upper)).min(1.0);
        return Some(SignedRank { n, w_plus, p, exact: true, rank_biserial });
    }
    let mean = total / 2.0;
    let variance = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
    let z = (w_plus - mean).abs() - 0.5;
    let z = z.max(0.0) / variance.sqrt();
    let p = (2.0 * Normal::standard().sf(z)).min(1.0);
    Some(SignedRank { n, w_plus, p, exact: false, rank_biserial })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kruskal_wallis_matches_r() {
        // R's ?kruskal.test example (Hollander & Wolfe, mucociliary efficiency):
        // Kruskal-Wallis chi-squared = 0.77143, df = 2, p-value = 0.68.
        let groups =
            vec![vec![2.9, 3.0, 2.5, 2.6, 3.2], vec![3.8, 2.7, 4.0, 2.4], vec![2.8, 3.4, 3.7, 2.2, 2.0]];
        let test = kruskal_wallis(&groups).unwrap();
        assert!((test.h - 0.771_428_6).abs() < 1e-6, "{test:?}");
        assert_eq!(test.df, 2);
        assert!((test.p - 0.679_965).abs() < 1e-5, "{test:?}");
        // Separated groups: H large, p small, ε² near 1.
        let apart =
            kruskal_wallis(&[vec![1.0, 2.0, 3.0], vec![10.0, 11.0, 12.0], vec![20.0, 21.0, 22.0]]).unwrap();
        assert!(apart.p < 0.03 && apart.epsilon_squared > 0.8, "{apart:?}");
        assert!(kruskal_wallis(&[vec![1.0, 1.0], vec![1.0]]).is_none(), "all equal");
    }

    #[test]
    fn ties_get_their_mean_rank() {
        let (r, ties) = ranks(&[3.0, 1.0, 3.0, 2.0]);
        assert_eq!(r, vec![3.5, 1.0, 3.5, 2.0]);
        assert_eq!(ties, 6.0);
    }

    #[test]
    // 3.14 is a measurement in R's example, not π.
    #[allow(clippy::approx_constant)]
    fn signed_rank_matches_r() {
        // R's ?wilcox.test paired example (Hollander & Wolfe, depression scale):
        // V = 40, p-value = 0.03906 (exact).
        let x = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30];
        let y = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29];
        let test = signed_rank(&x, &y).unwrap();
        assert_eq!((test.n, test.w_plus, test.exact), (9, 40.0, true));
        assert!((test.p - 0.039_06).abs() < 1e-5, "{test:?}");
        assert!((test.rank_biserial - (40.0 - 5.0) / 45.0).abs() < 1e-12);
        // Swapped, the same p and the opposite effect.
        let swapped = signed_rank(&y, &x).unwrap();
        assert!(
            (swapped.p - test.p).abs() < 1e-12 && (swapped.rank_biserial + test.rank_biserial).abs() < 1e-12
        );
    }

    #[test]
    fn the_normal_approximation_is_close_to_the_exact_distribution() {
        // 30 pairs, no ties: the exact p (computed here by the same recursion) and the
        // approximation agree to a few thousandths.
        let x: Vec<f64> = (0..30).map(|i| (i as f64 * 0.37).sin() + 0.15).collect();
        let y: Vec<f64> = (0..30).map(|i| (i as f64 * 0.91).cos() * 0.2).collect();
        let approximate = signed_rank(&x, &y).unwrap();
        assert!(!approximate.exact);
        let differences: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a - b).collect();
        let (r, _) = ranks(&differences.iter().map(|d| d.abs()).collect::<Vec<_>>());
        let mut counts = vec![0.0_f64; 466];
        counts[0] = 1.0;
        for rank in &r {
            let d = *rank as usize;
            for s in (d..466).rev() {
                counts[s] += counts[s - d];
            }
        }
        let w = approximate.w_plus as usize;
        let all: f64 = counts.iter().sum();
        let exact = 2.0 * (counts[..=w].iter().sum::<f64>() / all).min(counts[w..].iter().sum::<f64>() / all);
        assert!((approximate.p - exact).abs() < 5e-3, "{} vs {exact}", approximate.p);
        assert!(signed_rank(&[1.0, 2.0], &[1.0, 2.0]).is_none());
    }
}
