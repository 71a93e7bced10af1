//! Measures of a sampled trajectory, computed by the host from the samples alone (so they
//! hold for any planner): final error, path length, clearance, jerk, speed-profile shape.

use humotion_geometry::PathClearance;
use humotion_sdk::{PlanRequest, Sample};

/// Summary measures of one trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Distance between the last sample's position and the goal position (m).
    pub final_error_m: f64,
    /// Length of the sampled path (m).
    pub path_length_m: f64,
    /// Smallest distance from the sampled path (as straight segments between samples) to any
    /// obstacle surface (m); infinite without obstacles.
    pub min_clearance_m: f64,
    /// Index of the obstacle closest to the path.
    pub closest_obstacle: Option<usize>,
    /// Mean norm of the translational jerk (m/s³), from finite differences of accelerations.
    pub mean_jerk_m_s3: f64,
    /// Time of peak speed as a fraction of the duration.
    pub peak_speed_time_fraction: f64,
    /// Peak speed over mean speed (1.875 for a minimum-jerk reach).
    pub peak_to_mean_speed_ratio: f64,
}

fn norm3(v: &[f64]) -> f64 {
    squared(v).sqrt()
}

fn squared(v: &[f64]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

/// Metrics' blocks of windows.
const BLOCK: usize = 8;

/// Each value's square root, as `f64::sqrt` gives it (correctly rounded either way).
fn roots(values: [f64; BLOCK]) -> [f64; BLOCK] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_loadu_pd, _mm_sqrt_pd, _mm_storeu_pd};
        let mut out = [0.0; BLOCK];
        for (pair, into) in values.chunks_exact(2).zip(out.chunks_exact_mut(2)) {
            // SAFETY: SSE2 is part of x86-64; each pair is two readable and two writable f64.
            unsafe { _mm_storeu_pd(into.as_mut_ptr(), _mm_sqrt_pd(_mm_loadu_pd(pair.as_ptr()))) };
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    values.map(f64::sqrt)
}

/// Each `values[i] / by[i]`, as `/` gives it.
fn quotients(values: [f64; BLOCK], by: [f64; BLOCK]) -> [f64; BLOCK] {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_div_pd, _mm_loadu_pd, _mm_storeu_pd};
        let mut out = [0.0; BLOCK];
        for ((pair, by), into) in values.chunks_exact(2).zip(by.chunks_exact(2)).zip(out.chunks_exact_mut(2))
        {
            // SAFETY: SSE2 is part of x86-64; each pair is two readable and two writable f64.
            unsafe {
                _mm_storeu_pd(
                    into.as_mut_ptr(),
                    _mm_div_pd(_mm_loadu_pd(pair.as_ptr()), _mm_loadu_pd(by.as_ptr())),
                )
            };
        }
        out
    }
    #[cfg(not(target_arch = "x86_64"))]
    std::array::from_fn(|i| values[i] / by[i])
}

impl Metrics {
    /// Measures `samples` planned for `request`; `closest` is the path's clearance
    /// ([`crate::verify::path_clearance`]), computed once per plan.
    pub fn measure(request: &PlanRequest, samples: &[Sample], closest: Option<PathClearance>) -> Self {
        let Some(last) = samples.last() else {
            return Self {
                final_error_m: f64::NAN,
                path_length_m: 0.0,
                min_clearance_m: f64::NAN,
                closest_obstacle: None,
                mean_jerk_m_s3: f64::NAN,
                peak_speed_time_fraction: f64::NAN,
                peak_to_mean_speed_ratio: f64::NAN,
            };
        };
        let goal = &request.goal.position;
        let final_error_m =
            norm3(&[last.position[0] - goal[0], last.position[1] - goal[1], last.position[2] - goal[2]]);
        let (min_clearance_m, closest_obstacle) =
            closest.map_or((f64::INFINITY, None), |c| (c.distance, Some(c.obstacle)));
        // One pass over the samples (a 5 s trajectory at 1 kHz is 760 KB, more than a core's
        // L2), in blocks whose square roots and divisions are independent of each other and
        // of the sums, so that they overlap; the sums are then taken in the samples' order.
        // The jerk's norm is divided by the step once (not each component), and the peak
        // speed is found by its square: one square root and one division a sample fewer.
        let (mut path_length_m, mut jerk_sum, mut jerks) = (0.0, 0.0, 0usize);
        let speed2 = |s: &Sample| {
            s.velocity[0] * s.velocity[0] + s.velocity[1] * s.velocity[1] + s.velocity[2] * s.velocity[2]
        };
        let (mut peak_index, mut peak_speed2) = (0, 0.0);
        if speed2(&samples[0]) > 0.0 {
            peak_speed2 = speed2(&samples[0]);
        }
        let mut start = 0;
        while start + 1 < samples.len() {
            let block = &samples[start..(start + BLOCK + 1).min(samples.len())];
            let (mut lengths2, mut jerk2, mut steps, mut timed, mut speeds2) =
                ([0.0; BLOCK], [0.0; BLOCK], [1.0; BLOCK], [false; BLOCK], [0.0; BLOCK]);
            for (i, w) in block.windows(2).enumerate() {
                let (a, b) = (&w[0], &w[1]);
                let step = |k: usize| b.position[k] - a.position[k];
                lengths2[i] = squared(&[step(0), step(1), step(2)]);
                let change = |k: usize| b.acceleration[k] - a.acceleration[k];
                jerk2[i] = squared(&[change(0), change(1), change(2)]);
                steps[i] = b.t - a.t;
                timed[i] = b.t > a.t;
                speeds2[i] = speed2(b);
            }
            // Square roots and divisions two at a time (they share one unit of the core).
            let (lengths, jerk) = (roots(lengths2), quotients(roots(jerk2), steps));
            for i in 0..block.len() - 1 {
                path_length_m += lengths[i];
                if timed[i] {
                    jerk_sum += jerk[i];
                    jerks += 1;
                }
                if speeds2[i] > peak_speed2 {
                    (peak_index, peak_speed2) = (start + 1 + i, speeds2[i]);
                }
            }
            start += BLOCK;
        }
        let peak_speed = peak_speed2.sqrt();
        let mean_jerk = if jerks == 0 { 0.0 } else { jerk_sum / jerks as f64 };
        let duration = last.t - samples[0].t;
        let mean_speed = if duration > 0.0 { path_length_m / duration } else { 0.0 };
        Self {
            final_error_m,
            path_length_m,
            min_clearance_m,
            closest_obstacle,
            mean_jerk_m_s3: mean_jerk,
            peak_speed_time_fraction: if duration > 0.0 {
                (samples[peak_index].t - samples[0].t) / duration
            } else {
                0.0
            },
            peak_to_mean_speed_ratio: if mean_speed > 0.0 { peak_speed / mean_speed } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The measures as their definitions state them, one pass each.
    fn by_definition(samples: &[Sample]) -> (f64, f64, usize, f64) {
        let length = samples.windows(2).map(|w| norm3(&sub(&w[1].position, &w[0].position))).sum();
        let jerks: Vec<f64> = samples
            .windows(2)
            .filter(|w| w[1].t > w[0].t)
            .map(|w| {
                let change = sub(&w[1].acceleration, &w[0].acceleration);
                norm3(&change.map(|c| c / (w[1].t - w[0].t)))
            })
            .collect();
        let mean_jerk = if jerks.is_empty() { 0.0 } else { jerks.iter().sum::<f64>() / jerks.len() as f64 };
        let (peak, speed) = samples
            .iter()
            .map(|s| norm3(&s.velocity))
            .enumerate()
            .fold((0, 0.0), |best, (i, v)| if v > best.1 { (i, v) } else { best });
        (length, mean_jerk, peak, speed)
    }

    fn sub(a: &[f64; 6], b: &[f64; 6]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }

    /// A minimum-jerk reach of 0.5 m over `duration`, with a wobble so that no two speeds
    /// tie, at `count` samples.
    fn reach(count: usize, duration: f64) -> Vec<Sample> {
        (0..count)
            .map(|i| {
                let u = i as f64 / (count - 1) as f64;
                let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
                let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / duration;
                let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (duration * duration);
                let wobble = 1e-3 * (37.0 * u).sin();
                Sample {
                    t: duration * u,
                    position: [0.5 * s, 0.1 * s + wobble, 0.0, 0.0, 0.0, 0.0],
                    velocity: [0.5 * ds, 0.1 * ds + wobble, 0.0, 0.0, 0.0, 0.0],
                    acceleration: [0.5 * dds, 0.1 * dds, wobble, 0.0, 0.0, 0.0],
                }
            })
            .collect()
    }

    #[test]
    fn the_one_pass_measures_are_the_definitions_to_rounding() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-300);
        // Block-sized, one past and one short of blocks, a single segment, a single sample.
        for count in [2, 7, 8, 9, 17, 501, 5001] {
            let samples = reach(count, 2.0);
            let request = PlanRequest::point_to_point([0.0; 3], [0.5, 0.1, 0.0], 2.0, 100.0);
            let m = Metrics::measure(&request, &samples, None);
            let (length, jerk, peak, speed) = by_definition(&samples);
            assert!(close(m.path_length_m, length), "{count}: {} against {length}", m.path_length_m);
            assert!(close(m.mean_jerk_m_s3, jerk), "{count}: {} against {jerk}", m.mean_jerk_m_s3);
            let mean_speed = length / 2.0;
            assert!(close(m.peak_to_mean_speed_ratio, speed / mean_speed), "{count}");
            assert_eq!(m.peak_speed_time_fraction, samples[peak].t / 2.0, "{count}: the peak sample");
        }
        let one = reach(2, 1.0)[..1].to_vec();
        let request = PlanRequest::point_to_point([0.0; 3], [0.5, 0.1, 0.0], 1.0, 100.0);
        let m = Metrics::measure(&request, &one, None);
        assert_eq!((m.path_length_m, m.mean_jerk_m_s3, m.peak_speed_time_fraction), (0.0, 0.0, 0.0));
    }

    #[test]
    fn a_minimum_jerk_reach_has_its_known_shape() {
        let samples = reach(5001, 5.0);
        let request = PlanRequest::point_to_point([0.0; 3], [0.5, 0.1, 0.0], 5.0, 1000.0);
        let m = Metrics::measure(&request, &samples, None);
        // Peak speed at mid-reach, 1.875 times the mean (the wobble shifts both a little).
        assert!((m.peak_speed_time_fraction - 0.5).abs() < 0.02, "{}", m.peak_speed_time_fraction);
        assert!((m.peak_to_mean_speed_ratio - 1.875).abs() < 0.05, "{}", m.peak_to_mean_speed_ratio);
        assert!((m.path_length_m - 0.26f64.sqrt()).abs() < 0.01, "{}", m.path_length_m);
        assert!(m.final_error_m < 2e-3, "{}", m.final_error_m);
    }

    #[test]
    fn samples_at_one_instant_add_no_jerk() {
        // Two samples at the same time: the window between them is skipped, not divided by 0.
        let mut samples = reach(9, 1.0);
        samples[4].t = samples[3].t;
        let request = PlanRequest::point_to_point([0.0; 3], [0.5, 0.1, 0.0], 1.0, 8.0);
        let m = Metrics::measure(&request, &samples, None);
        let (_, jerk, _, _) = by_definition(&samples);
        assert!(m.mean_jerk_m_s3.is_finite() && (m.mean_jerk_m_s3 - jerk).abs() <= 1e-12 * jerk);
    }
}
