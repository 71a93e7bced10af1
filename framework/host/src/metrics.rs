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
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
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
        let path_length_m: f64 = samples
            .windows(2)
            .map(|w| {
                norm3(&[
                    w[1].position[0] - w[0].position[0],
                    w[1].position[1] - w[0].position[1],
                    w[1].position[2] - w[0].position[2],
                ])
            })
            .sum();
        let (min_clearance_m, closest_obstacle) =
            closest.map_or((f64::INFINITY, None), |c| (c.distance, Some(c.obstacle)));
        let jerks: Vec<f64> = samples
            .windows(2)
            .filter(|w| w[1].t > w[0].t)
            .map(|w| {
                let dt = w[1].t - w[0].t;
                norm3(&[
                    (w[1].acceleration[0] - w[0].acceleration[0]) / dt,
                    (w[1].acceleration[1] - w[0].acceleration[1]) / dt,
                    (w[1].acceleration[2] - w[0].acceleration[2]) / dt,
                ])
            })
            .collect();
        let mean_jerk = if jerks.is_empty() { 0.0 } else { jerks.iter().sum::<f64>() / jerks.len() as f64 };
        let (peak_index, peak_speed) = samples
            .iter()
            .map(|s| norm3(&s.velocity))
            .enumerate()
            .fold((0, 0.0), |best, (i, v)| if v > best.1 { (i, v) } else { best });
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
