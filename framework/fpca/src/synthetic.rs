//! A seeded generative model of human point-to-point reaches, the dataset behind the
//! embedded default basis. It is synthetic: it stands in for the published human basis
//! (`fPC_dataset.mat`), which humotion cannot redistribute.
//!
//! Each reach follows findings of the motor-control literature:
//! - **Minimum-jerk timing** of the hand along its path (Flash & Hogan 1985).
//! - **Asymmetric speed profiles**: the peak falls somewhat before or after mid-movement
//!   depending on accuracy demands (Nagasaki 1989; MacKenzie et al. 1987), modelled by a
//!   monotone time warp that moves the peak up to about 10 % earlier.
//! - **Slightly curved paths**: hand paths deviate from the straight line by a few percent
//!   of the reach length (Morasso 1981; Atkeson & Hollerbach 1985), modelled by a smooth
//!   lateral bump in a random direction perpendicular to the reach.
//! - **Corrective submovements**: in 30 % of the reaches a second, overlapping
//!   minimum-jerk submovement corrects a primary-movement error late in the reach (Meyer et
//!   al. 1988; superposition as in Flash & Henis 1991).
//! - **Hand orientation** changes with a minimum-jerk profile that leads or lags the
//!   translation slightly (Soechting & Flanders 1993 observe coupled but not synchronous
//!   wrist and arm motion).
//! - **Segments of continuous activity**: recordings of daily-living activities are cut
//!   from continuous motion, so the hand is rarely at rest at a segment's ends (the
//!   published basis has non-zero end velocities). Each primary movement is Flash & Hogan's
//!   minimum-jerk solution with random boundary velocity and acceleration (a quintic).
//!   Without this variability every component would have zero end derivatives and the
//!   planner's boundary system would be singular. The boundary rates are drawn wide
//!   (velocity sd = the reach per unit normalised time, acceleration sd = 10 reaches) so
//!   that the five leading components span the boundary conditions the planner imposes:
//!   a modelling choice for a usable basis, not a measured human statistic.
//!
//! What the model gives (embedded default, 4000 reaches, seed 2024), over 60 random
//! rest-to-rest reaches in a 1 m cube: the hand's speed peaks at about 45 % of the duration
//! with a peak/mean speed ratio of about 1.9 and paths 0.7 % longer than the straight line on
//! average (7 % at worst); orientation peaks at about 50 % and is within 0.3 % of the
//! straight line. The published human basis gives 52 % and 2.0 with straight paths. With
//! a few hundred reaches the weak components (0.1 % of variance) are poorly determined and
//! plans become erratic: the count matters more than the seed.
//!
//! Positions are in metres relative to the chest centre (x forward, y left, z up), angles in
//! radians. No measurement noise is added.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use humotion_basis::Recording;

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
    /// Range of the time-warp parameter κ (w = s + κ s (1 − s)); κ > 0 peaks early.
    pub warp_range: (f64, f64),
    /// Standard deviation of the boundary velocities (normalised time, fraction of the reach).
    pub boundary_velocity_sd: f64,
    /// Standard deviation of the boundary accelerations (normalised time, fraction of the reach).
    pub boundary_acceleration_sd: f64,
}

impl Default for ReachModel {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            duration_range: (0.8, 1.6),
            start_box: ([0.05, -0.15, -0.30], [0.08, 0.10, 0.06]),
            goal_box: ([0.35, 0.0, 0.05], [0.15, 0.30, 0.20]),
            curvature_sd: 0.03,
            submovement_probability: 0.3,
            submovement_sd: 0.03,
            rotation_sd: 0.5,
            warp_range: (0.0, 0.2),
            boundary_velocity_sd: 1.0,
            boundary_acceleration_sd: 10.0,
        }
    }
}

/// Minimum-jerk position profile 10s³ − 15s⁴ + 6s⁵, clamped outside [0, 1].
fn minimum_jerk(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
}

/// Flash & Hogan's minimum-jerk solution with boundary rates: the quintic q on [0, 1] with
/// q(0) = 0, q(1) = `displacement`, q'(0) = `v0`, q'(1) = `v1`, q''(0) = `a0`, q''(1) = `a1`
/// (derivatives in normalised time). Outside [0, 1] the polynomial continues, so a recording
/// window that overruns the primary movement stays smooth (no kink from clamping).
fn quintic(displacement: f64, v0: f64, v1: f64, a0: f64, a1: f64, s: f64) -> f64 {
    let (c1, c2) = (v0, a0 / 2.0);
    // Remaining cubic-quintic terms from the end conditions.
    let e0 = displacement - c1 - c2;
    let e1 = v1 - c1 - 2.0 * c2;
    let e2 = a1 - 2.0 * c2;
    let c3 = 10.0 * e0 - 4.0 * e1 + 0.5 * e2;
    let c4 = -15.0 * e0 + 7.0 * e1 - e2;
    let c5 = 6.0 * e0 - 3.0 * e1 + 0.5 * e2;
    s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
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
        let kappa = rng.random_range(self.warp_range.0..self.warp_range.1);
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

        // Boundary rates of the primary movement in normalised time (units of the reach).
        let rates: [[f64; 4]; 3] = std::array::from_fn(|_| {
            [
                normal(rng, self.boundary_velocity_sd),
                normal(rng, self.boundary_velocity_sd),
                normal(rng, self.boundary_acceleration_sd),
                normal(rng, self.boundary_acceleration_sd),
            ]
        });
        let position_at = |t: f64| -> [f64; 3] {
            let s = t / duration;
            let w = s + kappa * s * (1.0 - s); // stays monotone on the overrun (κ ≤ 0.2, s ≤ 1.15)
            let side = bump(w);
            std::array::from_fn(|i| {
                let (error, correction) = match submovement {
                    Some((error, onset, span)) => (error[i], error[i] * minimum_jerk((t - onset) / span)),
                    None => (0.0, 0.0),
                };
                let [v0, v1, a0, a1] = rates[i].map(|r| r * length);
                start[i]
                    + quintic(reach[i] - error, v0, v1, a0, a1, w)
                    + correction
                    + curvature * lateral[i] * side
            })
        };
        // Orientation: the same boundary-rate model, scaled by the size of the rotation.
        let rotation_size = rot_change.iter().map(|x| x * x).sum::<f64>().sqrt();
        let rot_rates: [[f64; 4]; 3] = std::array::from_fn(|_| {
            [
                normal(rng, self.boundary_velocity_sd),
                normal(rng, self.boundary_velocity_sd),
                normal(rng, self.boundary_acceleration_sd),
                normal(rng, self.boundary_acceleration_sd),
            ]
        });
        let rotation_at = |t: f64| -> [f64; 3] {
            let s = (t - rot_shift) / duration;
            std::array::from_fn(|i| {
                let [v0, v1, a0, a1] = rot_rates[i].map(|r| r * rotation_size);
                rot_start[i] + quintic(rot_change[i], v0, v1, a0, a1, s)
            })
        };

        // The recording covers the movement window (longer when a submovement runs late).
        let dt = 1.0 / self.rate_hz;
        // Samples every dt, the last exactly at the end (merged with a sample closer than dt/2).
        let mut t: Vec<f64> = (0..).map(|k| k as f64 * dt).take_while(|&x| x < end_time - 0.5 * dt).collect();
        t.push(end_time);
        let mut dofs: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(t.len())).collect();
        for &time in &t {
            let (p, r) = (position_at(time), rotation_at(time));
            for i in 0..3 {
                dofs[i].push(p[i]);
                dofs[i + 3].push(r[i]);
            }
        }
        Recording { t, dofs }
    }
}

/// Seed used to build the embedded default basis.
pub const DEFAULT_SEED: u64 = 2024;
/// Number of synthetic reaches behind the embedded default basis.
pub const DEFAULT_COUNT: usize = 4000;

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
    fn reaches_peak_inside_and_start_in_motion() {
        let reaches = ReachModel::default().generate(50, 1);
        let mut interior_peaks = 0;
        let mut start_ratio = 0.0;
        for r in &reaches {
            let n = r.t.len();
            let speed: Vec<f64> = (1..n)
                .map(|k| {
                    let d: f64 =
                        (0..3).map(|i| (r.dofs[i][k] - r.dofs[i][k - 1]).powi(2)).sum::<f64>().sqrt();
                    d / (r.t[k] - r.t[k - 1])
                })
                .collect();
            let (peak_index, peak) = speed
                .iter()
                .copied()
                .enumerate()
                .fold((0, 0.0), |best, (i, v)| if v > best.1 { (i, v) } else { best });
            if (0.15..0.85).contains(&(peak_index as f64 / speed.len() as f64)) {
                interior_peaks += 1;
            }
            start_ratio += speed[0] / peak / reaches.len() as f64;
            assert!((0.5..2.5).contains(&r.t[n - 1]), "duration {}", r.t[n - 1]);
        }
        // Wide boundary rates (segments of continuous motion) move some peaks to the ends.
        assert!(interior_peaks >= 30, "only {interior_peaks}/50 reaches peak mid-movement");
        assert!((0.2..0.9).contains(&start_ratio), "mean start speed / peak = {start_ratio}");
    }
}
