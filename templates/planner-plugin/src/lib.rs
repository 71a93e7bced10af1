//! A humotion planner plugin: the minimum-jerk motion from the start to the goal state of
//! every DoF (a quintic per DoF), with one parameter. The smallest plugin that passes
//! `humotion check-plugin` for everything it claims; replace `plan` with your planner.

use humotion_sdk::params::{self, ParamError};
use humotion_sdk::{
    Capabilities, PlanError, PlanReport, PlanRequest, PlanStage, Planner, PlannerInfo, PlannerPlugin,
    SampleBuffer,
};

/// The plugin's parameters: `[planner.params]` (or `[planner.template_planner]`) in a
/// configuration. `deny_unknown_fields` makes a misspelt key an error that names it.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Fastest hand speed (m/s) a plan may reach; a request that needs more is refused.
    pub max_speed: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self { max_speed: 10.0 }
    }
}

/// The planner.
#[derive(Debug)]
pub struct TemplatePlanner {
    params: Params,
}

impl Planner for TemplatePlanner {
    fn describe(&self) -> PlannerInfo {
        PlannerInfo {
            name: Self::NAME.into(),
            description: format!("minimum-jerk quintics, at most {} m/s", self.params.max_speed),
            // What it promises; check-plugin checks each claim, and skips what is not claimed.
            capabilities: Capabilities {
                orientation: true,
                exact_goal: true,
                moving_start: true,
                ..Capabilities::default()
            },
        }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        // The host validates requests, but other callers may not: refuse malformed ones
        // (NaN, negative durations, via points or obstacles this planner cannot honour).
        self.can_service(request)?;
        if !request.obstacles.is_empty() {
            return Err(PlanError::InvalidRequest("this planner does not avoid obstacles".into()));
        }
        let (t_end, dofs) = (request.duration, request.dof_count);
        let distance = (0..3.min(dofs))
            .map(|d| (request.goal.position[d] - request.start.position[d]).powi(2))
            .sum::<f64>()
            .sqrt();
        // The peak speed of a rest-to-rest minimum-jerk reach is 1.875 distance / duration.
        if 1.875 * distance / t_end > self.params.max_speed {
            return Err(PlanError::InvalidRequest(format!(
                "{distance:.3} m in {t_end} s needs {:.2} m/s, more than max_speed = {}",
                1.875 * distance / t_end,
                self.params.max_speed
            )));
        }
        // Exactly the request's samples, every value of every one written.
        let count = request.sample_count();
        let samples = output.allocate(count)?;
        for (i, sample) in samples.iter_mut().enumerate() {
            *sample = humotion_sdk::Sample { t: request.sample_time(i, count), ..Default::default() };
            let s = sample.t / t_end;
            for d in 0..dofs {
                let (start, goal) = (&request.start, &request.goal);
                let [p, v, a] = quintic(
                    [start.position[d], start.velocity[d], start.acceleration[d]],
                    [goal.position[d], goal.velocity[d], goal.acceleration[d]],
                    t_end,
                    s,
                );
                sample.position[d] = p;
                sample.velocity[d] = v;
                sample.acceleration[d] = a;
            }
        }
        Ok(PlanReport { stage: PlanStage::Direct, via_points: Vec::new(), candidates_evaluated: 1 })
    }
}

/// Position, velocity and acceleration at s = t / h of the quintic from state `a` to state
/// `b` over `h` seconds (the quintic Hermite basis, exact at s = 0 and s = 1).
fn quintic(a: [f64; 3], b: [f64; 3], h: f64, s: f64) -> [f64; 3] {
    let (s2, s3, s4, s5) = (s * s, s * s * s, s.powi(4), s.powi(5));
    let basis = [1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5, 10.0 * s3 - 15.0 * s4 + 6.0 * s5];
    let velocity_basis = [s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5, -4.0 * s3 + 7.0 * s4 - 3.0 * s5];
    let acceleration_basis = [(s2 - 3.0 * s3 + 3.0 * s4 - s5) / 2.0, (s3 - 2.0 * s4 + s5) / 2.0];
    let d_basis = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
    let d_velocity = [1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4, -12.0 * s2 + 28.0 * s3 - 15.0 * s4];
    let d_acceleration =
        [(2.0 * s - 9.0 * s2 + 12.0 * s3 - 5.0 * s4) / 2.0, (3.0 * s2 - 8.0 * s3 + 5.0 * s4) / 2.0];
    let dd_basis = -60.0 * s + 180.0 * s2 - 120.0 * s3;
    let dd_velocity = [-36.0 * s + 96.0 * s2 - 60.0 * s3, -24.0 * s + 84.0 * s2 - 60.0 * s3];
    let dd_acceleration =
        [(2.0 - 18.0 * s + 36.0 * s2 - 20.0 * s3) / 2.0, (6.0 * s - 24.0 * s2 + 20.0 * s3) / 2.0];
    let position = a[0] * basis[0]
        + b[0] * basis[1]
        + h * (a[1] * velocity_basis[0] + b[1] * velocity_basis[1])
        + h * h * (a[2] * acceleration_basis[0] + b[2] * acceleration_basis[1]);
    let velocity = (a[0] - b[0]) * d_basis / h
        + a[1] * d_velocity[0]
        + b[1] * d_velocity[1]
        + h * (a[2] * d_acceleration[0] + b[2] * d_acceleration[1]);
    let acceleration = (a[0] - b[0]) * dd_basis / (h * h)
        + (a[1] * dd_velocity[0] + b[1] * dd_velocity[1]) / h
        + a[2] * dd_acceleration[0]
        + b[2] * dd_acceleration[1];
    [position, velocity, acceleration]
}

impl PlannerPlugin for TemplatePlanner {
    /// The plugin's name: lowercase ASCII, digits and `_`; the library is libhumotion_NAME.so.
    const NAME: &'static str = "template_planner";
    /// Shown by the host (`humotion plan`, `humotion check-plugin`).
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn from_config(params_toml: &str, _base_dir: &std::path::Path) -> Result<Self, ParamError> {
        // Unknown keys and wrong types come back with the key; range checks name theirs.
        let params: Params = params::parse(params_toml)?;
        if !(params.max_speed.is_finite() && params.max_speed > 0.0) {
            return Err(ParamError::at("max_speed", "must be a speed in m/s > 0"));
        }
        Ok(Self { params })
    }
}

// The C entry points the host looks up: `humotion_planner_v1` and the ABI version.
humotion_sdk::export_planner!(TemplatePlanner);
