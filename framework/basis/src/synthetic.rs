//! A seeded generative model of human point-to-point reaches, the dataset behind the
//! embedded default basis. It is synthetic: it stands in for the published human basis
//! (`fPC_dataset.mat`), which humotion cannot redistribute.
//!
//! Each reach follows findings of the motor-control literature:
//! - **Minimum-jerk timing** of the hand along its path (Flash & Hogan 1985).
//! - **Asymmetric speed profiles**: the peak falls somewhat before or after mid-movement
//!   depending on accuracy demands (Nagasaki 1989; MacKenzie et al. 1987), modelled by a
//!   monotone time warp with the peak at roughly 40-55 % of the movement.
//! - **Slightly curved paths**: hand paths deviate from the straight line by a few percent
//!   of the reach length (Morasso 1981; Atkeson & Hollerbach 1985), modelled by a smooth
//!   lateral bump in a random direction perpendicular to the reach.
//! - **Corrective submovements**: in about half the reaches a second, overlapping
//!   minimum-jerk submovement corrects a primary-movement error late in the reach (Meyer et
//!   al. 1988; superposition as in Flash & Henis 1991).
//! - **Hand orientation** changes with a minimum-jerk profile that leads or lags the
//!   translation slightly (Soechting & Flanders 1993 observe coupled but not synchronous
//!   wrist and arm motion).
//! - **Segmentation by a speed threshold** at 2-8 % of the peak speed, as human recordings
//!   are segmented, so recordings start and end with small non-zero velocity and
//!   acceleration, as the published basis does.
//!
//! Positions are in metres relative to the chest centre (x forward, y left, z up), angles in
//! radians. No measurement noise is added.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::recording::Recording;

/// Knobs of the reach model; [`ReachModel::default`] is what built the embedded basis.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachModel {
    /// Sampling rate of the generated recordings (Hz).
    pub rate_hz: f64,
    /// Movement durations are drawn uniformly from this range (s).
    pub duration_range: (f64, f64),
    /// Centre and half-size of the box start positions are drawn from (m).
    pub start_box: ([f64; 3], [f64; 3]),
    /// Centre and half-size of the box goal positions are drawn from (m).
    pub goal_box: ([f64; 3], [f64; 3]),
    /// Standard deviation of the lateral path bump as a fraction of the reach length.
    pub curvature_sd: f64,
    /// Probability of a corrective submovement.
    pub submovement_probability: f64,
    /// Standard deviation of the corrected error as a fraction of the reach length.
    pub submovement_sd: f64,
    /// Standard deviation of the orientation change (rad).
    pub rotation_sd: f64,
}

impl Default for ReachModel {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            duration_range: (0.8, 1.6),
            start_box: ([0.05, -0.15, -0.30], [0.08, 0.10, 0.06]),
            goal_box: ([0.35, 0.0, 0.05], [0.15, 0.30, 0.20]),
            curvature_sd: 0.06,
            submovement_probability: 0.5,
            submovement_sd: 0.05,
            rotation_sd: 0.5,
        }
    }
}

/// Minimum-jerk position profile 10s³ − 15s⁴ + 6s⁵, clamped outside [0, 1].
fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
}

/// Smooth bump 64 s³ (1 − s)³: 1 at s = ½, zero with two derivatives at both ends.
fn bump(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    64.0 * (s * (1.0 - s)).powi(3)
}

fn uniform_in_box(rng: &mut ChaCha8Rng, (centre, half): ([f64; 3], [f64; 3])) -> [f64; 3] {
    std::array::from_fn(|i| centre[i] + half[i] * rng.random_range(-1.0..1.0))
}

/// Approximately normal deviate (sum of 4 uniforms, variance-matched): enough for a model
/// whose parameters are themselves approximate, and dependency-free.
fn normal(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    let s: f64 = (0..4).map(|_| rng.random_range(-1.0..1.0)).sum();
    s * sd * (3.0_f64 / 4.0).sqrt()
}

impl ReachModel {
    /// Generates `count` recordings (6 DoFs each) from `seed`. Deterministic.
    pub fn generate(&self, count: usize, seed: u64) -> Vec<Recording> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count).map(|_| self.one_reach(&mut rng)).collect()
    }

    fn one_reach(&self, rng: &mut ChaCha8Rng) -> Recording {
        let start = uniform_in_box(rng, self.start_box);
        let goal = uniform_in_box(rng, self.goal_box);
        let reach: [f64; 3] = std::array::from_fn(|i| goal[i] - start[i]);
        let length = reach.iter().map(|x| x * x).sum::<f64>().sqrt();
        let duration = rng.random_range(self.duration_range.0..self.duration_range.1);
        // Warp w(s) = s + κ s (1 − s), monotone for |κ| < 1; κ > 0 moves the peak earlier.
        let kappa = rng.random_range(-0.1..0.35);
        // Lateral direction: random vector with its component along the reach removed.
        let mut lateral: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let along = lateral.iter().zip(&reach).map(|(a, b)| a * b).sum::<f64>() / (length * length);
        lateral.iter_mut().zip(&reach).for_each(|(a, b)| *a -= along * b);
        let lateral_norm = lateral.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
        let curvature = normal(rng, self.curvature_sd) * length / lateral_norm;
        // Corrective submovement: the primary movement aims at goal − error, the
        // submovement (onset 55-75 %, 25-40 % of the duration long) removes the error.
        let submovement = rng.random_bool(self.submovement_probability).then(|| {
            let error: [f64; 3] = std::array::from_fn(|_| normal(rng, self.submovement_sd) * length);
            let onset = rng.random_range(0.55..0.75) * duration;
            let span = rng.random_range(0.25..0.40) * duration;
            (error, onset, span)
        });
        let rot_start: [f64; 3] = std::array::from_fn(|_| normal(rng, 0.3));
        let rot_change: [f64; 3] = std::array::from_fn(|_| normal(rng, self.rotation_sd));
        let rot_shift = rng.random_range(-0.08..0.08) * duration;
        let end_time = submovement.map_or(duration, |(_, onset, span)| (onset + span).max(duration));

        let position_at = |t: f64| -> [f64; 3] {
            let s = t / duration;
            let w = s + kappa * s.clamp(0.0, 1.0) * (1.0 - s.clamp(0.0, 1.0));
            let (progress, side) = (minimum_jerk(w), bump(w));
            std::array::from_fn(|i| {
                let (error, correction) = match submovement {
                    Some((error, onset, span)) => (error[i], error[i] * minimum_jerk((t - onset) / span)),
                    None => (0.0, 0.0),
                };
                start[i] + (reach[i] - error) * progress + correction + curvature * lateral[i] * side
            })
        };
        let rotation_at = |t: f64| -> [f64; 3] {
            let p = minimum_jerk((t - rot_shift) / duration);
            std::array::from_fn(|i| rot_start[i] + rot_change[i] * p)
        };

        // Simulate with rest before and after, then segment by a speed threshold.
        let dt = 1.0 / self.rate_hz;
        let pad = 0.3;
        let steps = ((end_time + 2.0 * pad) / dt).ceil() as usize;
        let times: Vec<f64> = (0..=steps).map(|k| k as f64 * dt - pad).collect();
        let positions: Vec<[f64; 3]> = times.iter().map(|&t| position_at(t)).collect();
        let speed: Vec<f64> = (0..positions.len())
            .map(|k| {
                let (a, b) = (positions[k.saturating_sub(1)], positions[(k + 1).min(positions.len() - 1)]);
                let d = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
                d / (2.0 * dt)
            })
            .collect();
        let peak = speed.iter().copied().fold(0.0, f64::max);
        let (onset_threshold, offset_threshold) = (rng.random_range(0.02..0.08), rng.random_range(0.02..0.08));
        let first = speed.iter().position(|&v| v > onset_threshold * peak).unwrap_or(0);
        let last = speed.iter().rposition(|&v| v > offset_threshold * peak).unwrap_or(speed.len() - 1);
        let (first, last) = (first, last.max(first + 4));
        let t: Vec<f64> = times[first..=last].iter().map(|t| t - times[first]).collect();
        let mut dofs = vec![Vec::with_capacity(t.len()); 6];
        for k in first..=last {
            let r = rotation_at(times[k]);
            for i in 0..3 {
                dofs[i].push(positions[k][i]);
                dofs[i + 3].push(r[i]);
            }
        }
        Recording { t, dofs }
    }
}

/// Seed and count used to build the embedded default basis.
pub const DEFAULT_SEED: u64 = 2024;
/// Number of synthetic reaches behind the embedded default basis.
pub const DEFAULT_COUNT: usize = 300;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_deterministic_for_a_seed() {
        let model = ReachModel::default();
        assert_eq!(model.generate(3, 9), model.generate(3, 9));
        assert_ne!(model.generate(3, 9), model.generate(3, 10));
    }

    #[test]
    fn reaches_are_bell_shaped_and_start_moving_slowly() {
        for r in ReachModel::default().generate(20, 1) {
            let n = r.t.len();
            let speed: Vec<f64> = (1..n)
                .map(|k| {
                    let d: f64 = (0..3).map(|i| (r.dofs[i][k] - r.dofs[i][k - 1]).powi(2)).sum::<f64>().sqrt();
                    d / (r.t[k] - r.t[k - 1])
                })
                .collect();
            let peak = speed.iter().copied().fold(0.0, f64::max);
            assert!(speed[0] < 0.25 * peak && speed[n - 2] < 0.25 * peak, "ends are slow");
            assert!(speed[0] > 0.0, "segmented recordings start in motion");
            assert!((0.5..2.5).contains(&r.t[n - 1]), "duration {}", r.t[n - 1]);
        }
    }
}
