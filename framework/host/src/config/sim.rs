//! Simulation files: a plan file with a `[controller]` and an `[arm]`.

use std::path::Path;
use std::sync::Arc;

use humotion_sdk::{Obstacle, ObstacleMotion, PlanRequest};
use serde::Deserialize;

use super::plugin_section::PluginSection;
use super::source::{ConfigError, Source};
use super::task::{self, TaskFields, typed};
use super::{TransportConfig, no_other_sections, take_array, transport};

/// Highest simulation rate (`[arm] rate_hz`): 100 kHz, a hundred times a robot's servo rate.
pub const MAX_SIM_RATE_HZ: f64 = 1e5;
/// Longest settling time after the motion (`[arm] settle`), s.
pub const MAX_SETTLE_S: f64 = 60.0;

/// The `[arm]` section: the simulated robot and how it is integrated.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmConfig {
    /// The robot (default: humotion's human arm).
    pub spec: humotion_sim::ArmSpec,
    /// Rate, integrator, torque limits.
    pub settings: humotion_sim::SimSettings,
    /// Seconds simulated after the trajectory's end (default 0.5).
    pub settle: f64,
    /// What a run must achieve to be ok.
    pub checks: crate::verify::ArmChecks,
    /// Hand the arm to a planner that can keep its links clear (`plan_for_arm`, default
    /// true; planners without the `arm` capability plan for the hand alone).
    pub plan_for_arm: bool,
    /// The margin such a planner keeps between every link capsule and every obstacle
    /// (`link_clearance`, m, default [`DEFAULT_LINK_CLEARANCE`]).
    pub link_clearance: f64,
    /// With a plan made for the arm, have the controller's redundancy follow the postures of
    /// the host's rollout of the arm along the plan (`follow_planned_postures`, default
    /// true): the motion whose link clearance the planner verified.
    pub follow_planned_postures: bool,
}

/// Default `[arm] link_clearance` (m): covers the difference between the planner's
/// kinematic rollout of the arm and the controlled arm's own redundancy resolution.
pub const DEFAULT_LINK_CLEARANCE: f64 = 0.005;

/// A simulation file: a planner and task (for `humotion sim FILE --out DIR`), the scene,
/// the controller and the arm. `[planner]` and `[task]` may be left out by a file that is
/// only used with `--subscribe`.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// `[planner]`, when given.
    pub planner: Option<PluginSection>,
    /// The request from `[task]` and `[[obstacles]]`, when `[task]` is given.
    pub request: Option<PlanRequest>,
    /// The obstacles, where they are at t = 0 (also inside `request`).
    pub obstacles: Vec<Obstacle>,
    /// How they move (also inside `request`): empty when none moves, else one per obstacle.
    /// Only with a `[task]`: the trajectories `--subscribe` executes have no common clock
    /// with a scene's motions.
    pub motions: Vec<ObstacleMotion>,
    /// `[controller]`.
    pub controller: PluginSection,
    /// `[arm]`.
    pub arm: ArmConfig,
    /// `[transport]`, when given (the service `plan --publish` uses).
    pub transport: Option<TransportConfig>,
    /// Where it came from.
    pub source: Arc<Source>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmSection {
    urdf: Option<String>,
    base_link: Option<String>,
    tip_link: Option<String>,
    rest_posture: Option<Vec<f64>>,
    rate_hz: Option<f64>,
    integrator: Option<String>,
    settle: Option<f64>,
    torque_limits: Option<bool>,
    capsules: Option<Vec<CapsuleSpec>>,
    goal_tolerance: Option<f64>,
    orientation_tolerance: Option<f64>,
    limit_tolerance: Option<f64>,
    max_saturated_fraction: Option<f64>,
    plan_for_arm: Option<bool>,
    link_clearance: Option<f64>,
    follow_planned_postures: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CapsuleSpec {
    name: String,
    from: String,
    to: String,
    radius: f64,
}

fn arm(source: &Source, table: &mut toml::Table) -> Result<ArmConfig, ConfigError> {
    let mut config = ArmConfig {
        spec: humotion_sim::ArmSpec::human(),
        settings: humotion_sim::SimSettings::default(),
        settle: 0.5,
        checks: crate::verify::ArmChecks::default(),
        plan_for_arm: true,
        link_clearance: DEFAULT_LINK_CLEARANCE,
        follow_planned_postures: true,
    };
    let Some(section) = table.remove("arm") else { return Ok(config) };
    let spec: ArmSection = typed(source, "arm", section)?;
    if let Some(urdf) = &spec.urdf {
        let path = source.base_dir().join(urdf);
        crate::output::protect(&path);
        config.spec.urdf = humotion_sdk::files::read_to_string(&path, humotion_sdk::files::MODEL_LIMIT)
            .map_err(|e| source.error("arm.urdf", format!("cannot read {}: {e}", path.display())))?;
        // Another robot: its links and posture are not the human arm's.
        config.spec.capsules.clear();
        for (key, given) in [
            ("rest_posture", spec.rest_posture.is_some()),
            ("base_link", spec.base_link.is_some()),
            ("tip_link", spec.tip_link.is_some()),
        ] {
            if !given {
                return Err(source.error("arm", format!("an [arm] with its own `urdf` needs `{key}`")));
            }
        }
    }
    if let Some(base) = spec.base_link {
        config.spec.base_link = base;
    }
    if let Some(tip) = spec.tip_link {
        config.spec.tip_link = tip;
    }
    if let Some(rest) = spec.rest_posture {
        if let Some(i) = rest.iter().position(|v| !v.is_finite()) {
            return Err(
                source.error(&format!("arm.rest_posture[{i}]"), format!("{} is not a finite angle", rest[i]))
            );
        }
        config.spec.rest_posture = rest;
    }
    if let Some(rate) = spec.rate_hz {
        if !(rate.is_finite() && (1.0..=MAX_SIM_RATE_HZ).contains(&rate)) {
            return Err(source.error(
                "arm.rate_hz",
                format!(
                    "{} is not accepted: expected a number of hertz from 1 to {MAX_SIM_RATE_HZ:e}",
                    humotion_sdk::limits::shown(rate)
                ),
            ));
        }
        config.settings.rate_hz = rate;
    }
    if let Some(integrator) = spec.integrator {
        config.settings.integrator = match integrator.as_str() {
            "rk4" => humotion_sim::Integrator::Rk4,
            "semi_implicit_euler" => humotion_sim::Integrator::SemiImplicitEuler,
            other => {
                return Err(source.error(
                    "arm.integrator",
                    format!("unknown integrator `{other}`; expected \"rk4\" or \"semi_implicit_euler\""),
                ));
            }
        };
    }
    if let Some(settle) = spec.settle {
        if !(settle.is_finite() && (0.0..=MAX_SETTLE_S).contains(&settle)) {
            return Err(source.error(
                "arm.settle",
                format!(
                    "{} is not accepted: expected seconds from 0 to {MAX_SETTLE_S}",
                    humotion_sdk::limits::shown(settle)
                ),
            ));
        }
        config.settle = settle;
    }
    if let Some(limits) = spec.torque_limits {
        config.settings.torque_limits = limits;
    }
    if let Some(plan_for_arm) = spec.plan_for_arm {
        config.plan_for_arm = plan_for_arm;
    }
    if let Some(follow) = spec.follow_planned_postures {
        config.follow_planned_postures = follow;
    }
    if let Some(clearance) = spec.link_clearance {
        if !(clearance.is_finite() && (0.0..=1.0).contains(&clearance)) {
            return Err(source.error(
                "arm.link_clearance",
                format!(
                    "{} is not accepted: expected metres from 0 to 1",
                    humotion_sdk::limits::shown(clearance)
                ),
            ));
        }
        config.link_clearance = clearance;
    }
    let checks = &mut config.checks;
    for (key, given, slot, range) in [
        ("goal_tolerance", spec.goal_tolerance, &mut checks.goal_tolerance_m, 0.0..=1.0),
        (
            "orientation_tolerance",
            spec.orientation_tolerance,
            &mut checks.orientation_tolerance_rad,
            0.0..=std::f64::consts::PI,
        ),
        ("limit_tolerance", spec.limit_tolerance, &mut checks.limit_tolerance, 0.0..=std::f64::consts::PI),
        (
            "max_saturated_fraction",
            spec.max_saturated_fraction,
            &mut checks.max_saturated_fraction,
            0.0..=1.0,
        ),
    ] {
        if let Some(value) = given {
            if !(value.is_finite() && range.contains(&value)) {
                return Err(source.error(
                    &format!("arm.{key}"),
                    format!(
                        "{} is not accepted: expected a number from {} to {}",
                        humotion_sdk::limits::shown(value),
                        range.start(),
                        range.end()
                    ),
                ));
            }
            *slot = value;
        }
    }
    if let Some(capsules) = spec.capsules {
        config.spec.capsules = capsules
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                if !(c.radius.is_finite() && c.radius >= 0.0) {
                    return Err(
                        source.error(&format!("arm.capsules[{i}].radius"), "expected a length ≥ 0 in metres")
                    );
                }
                Ok(humotion_sim::Capsule { name: c.name, from: c.from, to: c.to, radius: c.radius })
            })
            .collect::<Result<_, _>>()?;
    }
    Ok(config)
}

impl SimConfig {
    /// Reads and validates a simulation file.
    pub fn load(file: &Path) -> Result<Self, ConfigError> {
        Self::parse(Source::read(file)?)
    }

    /// Parses and validates `source`.
    pub fn parse(source: Source) -> Result<Self, ConfigError> {
        let source = Arc::new(source);
        let mut table = source.parse()?;
        let planner = if table.contains_key("planner") {
            Some(PluginSection::take(&source, &mut table, "planner", "fpc")?)
        } else {
            None
        };
        let transport = transport(&source, &mut table)?;
        let controller = PluginSection::take(&source, &mut table, "controller", "computed_torque")?;
        let arm = arm(&source, &mut table)?;
        let task = table.remove("task");
        let raw_obstacles = take_array(&source, &mut table, "obstacles")?;
        no_other_sections(
            &source,
            &table,
            "[planner], [task], [[obstacles]], [controller], [arm], [transport]",
        )?;
        let fields = TaskFields { task: "task", obstacles: "obstacles" };
        let (request, obstacles) = match task {
            Some(task) => {
                let request = task::request(&source, fields, task, raw_obstacles)?;
                let obstacles = request.obstacles.clone();
                (Some(request), obstacles)
            }
            None => {
                let obstacles = raw_obstacles
                    .into_iter()
                    .enumerate()
                    .map(|(i, value)| {
                        let field = format!("obstacles[{i}]");
                        let (obstacle, motion) = task::obstacle(&source, &field, value)?;
                        if !motion.is_fixed() {
                            return Err(not_simulated(&source, i, &motion));
                        }
                        obstacle.validate().map_err(|e| {
                            let e = e.within(&field);
                            source.error(&task::config_field(fields, &e.field), e.message)
                        })?;
                        Ok(obstacle)
                    })
                    .collect::<Result<Vec<_>, ConfigError>>()?;
                (None, obstacles)
            }
        };
        if request.is_some() && planner.is_none() {
            return Err(source.error("task", "a [task] needs a [planner] to plan it"));
        }
        let motions = request.as_ref().map(|r| r.obstacle_motions.clone()).unwrap_or_default();
        Ok(Self { planner, request, obstacles, motions, controller, arm, transport, source })
    }
}

/// Without a `[task]` (`sim --subscribe`) obstacles stand still: the trajectories that arrive
/// share no clock with a scene's motions. A moving one is refused where it is written.
fn not_simulated(source: &Source, index: usize, motion: &ObstacleMotion) -> ConfigError {
    let key = if matches!(motion, ObstacleMotion::Velocity(_)) { "velocity" } else { "path" };
    source.error(
        &format!("obstacles[{index}].{key}"),
        "without a [task] (`humotion sim --subscribe`) the obstacles stand still: the trajectories \
         that arrive share no clock with their motions; moving obstacles are simulated with a [task]",
    )
}
