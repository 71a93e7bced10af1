//! Writes `scenarios/daily_living/*.toml`: the paper's five daily-living tasks, each with
//! four obstacle variants, for `humotion sim`.
//!
//! How the poses are chosen: every task starts at the hand pose of the rest posture (the
//! start of every recorded movement) and ends at the hand pose of a goal posture chosen by
//! hand from the task's description, within the joint limits, so every goal is reachable
//! with the hand oriented as the gesture needs. The obstacle "in the hand's path" sits on
//! the straight line from start to goal at mid-way (a sphere of radius 4 cm). The obstacle
//! "near the elbow" (radius 3 cm) is placed against the elbow as the arm actually moves:
//! the generator plans the task with the fPC planner (without obstacles for the `elbow`
//! variant, with the path obstacle for `both`), simulates the arm under the computed-torque
//! controller without repulsion, and puts the sphere 6.5 cm from the elbow centre at
//! mid-movement — overlapping the upper-arm capsule by 1.5 cm unless the elbow moves — in
//! the direction the elbow can move without moving the hand (tangent to the swivel circle
//! about the shoulder–wrist axis, on its upper side). The goal's angles are taken on the branch nearest the start's
//! (a 2π shift or the equivalent roll-pitch-yaw triple), so the planner turns the hand the
//! short way. The planner keeps 0.1 m from obstacle surfaces (the
//! hand capsule's radius and a margin); the paper's 0.2 m would push several of these
//! reaches out of the arm's workspace.
//!
//! Run: `cargo run -p humotion-sim --example daily_living`
#![allow(clippy::unwrap_used)]

use humotion_computed_torque::{ComputedTorque, Params};
use humotion_fpc::FpcPlanner;
use humotion_model::nalgebra::Vector3;
use humotion_model::{Workspace, human_arm, rpy_of};
use humotion_sdk::{BoundaryState, Obstacle, PlanRequest, Planner, PlannerPlugin};
use humotion_sim::scenes::nearest_branch;
use humotion_sim::{ArmSpec, HUMAN_REST_POSTURE, SimSettings, Simulator};

/// Shoulder, elbow and wrist positions.
type ArmPoints = (Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// Where the elbow obstacle goes for a task planned around `obstacles` (see the module docs).
fn elbow_obstacle(
    points: &mut impl FnMut(&[f64]) -> ArmPoints,
    start: Vector3<f64>,
    start_rpy: [f64; 3],
    goal: Vector3<f64>,
    goal_rpy: [f64; 3],
    obstacles: &[Obstacle],
) -> Vector3<f64> {
    let state = |p: Vector3<f64>, r: [f64; 3]| BoundaryState::at_rest([p.x, p.y, p.z, r[0], r[1], r[2]]);
    let request = PlanRequest {
        dof_count: 6,
        start: state(start, start_rpy),
        goal: state(goal, goal_rpy),
        duration: 3.0,
        rate_hz: 100.0,
        via_points: Vec::new(),
        obstacles: obstacles.to_vec(),
        obstacle_motions: Vec::new(),
        arm: None,
    };
    let mut planner =
        FpcPlanner::from_config("samples = 1000\nclearance = 0.1\nseed = 1", std::path::Path::new("."))
            .unwrap();
    let mut samples = Vec::new();
    planner.plan(&request, &mut samples).unwrap();
    let spec = ArmSpec::human();
    let mut sim = Simulator::new(spec.clone(), SimSettings::default()).unwrap();
    let params = Params { repulsion_gain: 0.0, ..Params::default() };
    let mut controller = ComputedTorque::new(human_arm(), params, &spec.rest_posture, &[]).unwrap();
    let (mut mid, mut first, mut last) = (Vec::new(), Vec::new(), Vec::new());
    sim.run(&mut controller, &samples, 6, &[], 0.0, |row| {
        if (row.t - 1.5).abs() < 1e-9 {
            mid = row.q.to_vec();
        }
        if row.t == 0.0 {
            first = row.q.to_vec();
        }
        last = row.q.to_vec();
    })
    .unwrap();
    let (shoulder, elbow, wrist) = points(&mid);
    let axis = (wrist - shoulder).normalize();
    let out = (elbow - shoulder) - axis * (elbow - shoulder).dot(&axis);
    let mut tangent = axis.cross(&out.normalize());
    if tangent.z < 0.0 {
        tangent = -tangent;
    }
    // Not touching the arm where the movement starts or ends: slide it along the tangent
    // until upper arm and forearm clear it by 1 cm in both postures.
    let clear_of = |q: &[f64], p: Vector3<f64>, points: &mut dyn FnMut(&[f64]) -> ArmPoints| {
        let (s, e, w) = points(q);
        let d = |a: Vector3<f64>, b: Vector3<f64>| {
            humotion_geometry::point_segment_distance(p.into(), a.into(), b.into())
        };
        d(s, e) - 0.05 - 0.03 > 0.01 && d(e, w) - 0.04 - 0.03 > 0.01
    };
    let mut offset = 0.065;
    let mut center = elbow + tangent * offset;
    while !(clear_of(&first, center, points) && clear_of(&last, center, points)) && offset < 0.3 {
        offset += 0.005;
        center = elbow + tangent * offset;
    }
    center
}

const TASKS: [(&str, &str, [f64; 7]); 5] = [
    (
        "hitchhiking",
        "arm out to the side, elbow half extended, thumb up",
        [0.3, 0.9, -0.6, 0.5, -0.5, -0.2, 0.2],
    ),
    ("block_sun", "hand in front of the forehead, palm out", [1.6, 0.3, 0.6, 1.9, 1.2, -0.5, 0.0]),
    ("stop_gesture", "arm forward, palm facing forward", [1.4, 0.1, 0.0, 0.3, 1.3, -1.0, 0.0]),
    ("exultation", "arm raised overhead", [2.8, 0.3, 0.0, 0.4, 0.0, 0.0, 0.0]),
    ("self_feeding", "hand to the mouth", [0.5, 0.2, 0.5, 2.4, 0.3, 0.0, 0.0]),
];

fn main() {
    let arm = human_arm();
    let mut ws = Workspace::new(&arm);
    let mut pose = |q: &[f64]| {
        arm.update(&mut ws, q, &[0.0; 7]).unwrap();
        let p = arm.frame_pose(&ws, &arm.tip());
        let elbow = arm.point_position(&ws, &arm.frame("elbow_link").unwrap(), &Vector3::zeros());
        (p.translation.vector, rpy_of(&p.rotation), elbow)
    };
    let (start, start_rpy, _) = pose(&HUMAN_REST_POSTURE);
    let mut ws2 = Workspace::new(&arm);
    let mut points = |q: &[f64]| {
        let ws = &mut ws2;
        arm.update(ws, q, &[0.0; 7]).unwrap();
        let at = |link: &str| arm.point_position(ws, &arm.frame(link).unwrap(), &Vector3::zeros());
        (at("upper_arm"), at("elbow_link"), at("wrist_link"))
    };
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/daily_living");
    std::fs::create_dir_all(&dir).unwrap();
    let v = |x: Vector3<f64>| format!("[{:.4}, {:.4}, {:.4}]", x.x, x.y, x.z);
    let a = |x: [f64; 3]| format!("[{:.4}, {:.4}, {:.4}]", x[0], x[1], x[2]);
    for (name, description, goal_q) in TASKS {
        let (goal, goal_rpy, _) = pose(&goal_q);
        let goal_rpy = nearest_branch(goal_rpy, start_rpy);
        let path = (start + goal) / 2.0;
        let path_obstacle = Obstacle::Sphere { center: path.into(), radius: 0.04 };
        let free_elbow = elbow_obstacle(&mut points, start, start_rpy, goal, goal_rpy, &[]);
        let both_elbow = elbow_obstacle(&mut points, start, start_rpy, goal, goal_rpy, &[path_obstacle]);
        let sphere = |c: Vector3<f64>, r: f64| {
            format!("[[obstacles]]\nshape = \"sphere\"\ncenter = {}\nradius = {r}\n", v(c))
        };
        for (variant, obstacles) in [
            ("free", String::new()),
            ("path", sphere(path, 0.04)),
            ("elbow", sphere(free_elbow, 0.03)),
            ("both", format!("{}\n{}", sphere(path, 0.04), sphere(both_elbow, 0.03))),
        ] {
            let text = format!(
                "# Daily-living task `{name}` ({description}), obstacles: {variant}.\n# Generated by `cargo run -p humotion-sim --example daily_living`; goal posture {goal_q:?} rad.\n# Run: humotion sim scenarios/daily_living/{name}_{variant}.toml --out out/{name}_{variant}\n\n[planner]\nplugin = \"fpc\"\n\n[planner.params]\nclearance = 0.1\n\n[planner.fpc]\nsamples = 1000\nseed = 1\n\n[task]\nstart = {}\nstart_orientation = {}\ngoal = {}\ngoal_orientation = {}\nduration = 3.0\nrate_hz = 100\n\n{obstacles}\n[controller]\nplugin = \"computed_torque\"\n",
                v(start),
                a(start_rpy),
                v(goal),
                a(goal_rpy)
            );
            std::fs::write(dir.join(format!("{name}_{variant}.toml")), text).unwrap();
        }
        println!("{name}: goal {} rpy {}", v(goal), a(goal_rpy));
    }
}
