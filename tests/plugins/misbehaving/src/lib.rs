//! A planner plugin that misbehaves on purpose. Parameter `mode`:
//! `panic_on_create`, `panic_on_plan`, `nan_samples`, `backwards_time`, `short_output`,
//! `ignore_obstacles` (claims to avoid obstacles and plans straight through them),
//! `miss_goal` (claims an exact goal and ends 1 mm off), `ignore_arm` (claims to keep a
//! described arm's links clear and plans straight, whatever the arm), `ignore_motion`
//! (claims to plan around moving obstacles and plans straight), or `linear` (behaves).
//! It offers cubic pieces (the same straight line in two pieces), which misbehave in the
//! modes `pieces_gap` (the second piece starts 1 mm off), `pieces_kink` (the velocity jumps
//! at the break), `pieces_unordered`, `pieces_late_start` (the first piece starts at
//! 0.1 s), `pieces_nan` and `pieces_huge` (asks for 2⁴⁰ pieces).
#![allow(clippy::panic)]

use humotion_sdk::{
    Capabilities, Piece, PieceBuffer, PlanError, PlanReport, PlanRequest, Planner, PlannerInfo,
    PlannerPlugin, SampleBuffer,
};

/// The misbehaving planner.
#[derive(Debug)]
pub struct Misbehaving {
    mode: String,
}

impl Planner for Misbehaving {
    fn describe(&self) -> PlannerInfo {
        PlannerInfo {
            name: "misbehaving".into(),
            description: format!("mode {}", self.mode),
            capabilities: Capabilities {
                obstacles: matches!(self.mode.as_str(), "ignore_obstacles" | "ignore_arm" | "ignore_motion"),
                arm: self.mode == "ignore_arm",
                collision_free: matches!(self.mode.as_str(), "ignore_obstacles" | "ignore_motion"),
                exact_goal: matches!(self.mode.as_str(), "ignore_obstacles" | "miss_goal" | "ignore_motion"),
                moving_obstacles: self.mode == "ignore_motion",
                ..Capabilities::default()
            },
        }
    }

    fn plan(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn SampleBuffer,
    ) -> Result<PlanReport, PlanError> {
        if self.mode == "panic_on_plan" {
            panic!("deliberate panic inside plan()");
        }
        let n = request.sample_count() - usize::from(self.mode == "short_output");
        let samples = output.allocate(n)?;
        for (i, s) in samples.iter_mut().enumerate() {
            s.t = request.sample_time(i, n);
            let u = s.t / request.duration;
            for d in 0..request.dof_count {
                s.position[d] =
                    request.start.position[d] + u * (request.goal.position[d] - request.start.position[d]);
            }
        }
        match self.mode.as_str() {
            "nan_samples" => samples[n / 2].position[1] = f64::NAN,
            "backwards_time" => samples[n / 2].t = -1.0,
            "miss_goal" => samples[n - 1].position[0] += 1e-3,
            _ => {}
        }
        Ok(PlanReport::default())
    }

    fn offers_pieces(&self) -> bool {
        true
    }

    fn plan_pieces(
        &mut self,
        request: &PlanRequest,
        output: &mut dyn PieceBuffer,
    ) -> Result<PlanReport, PlanError> {
        if self.mode == "panic_on_plan" {
            panic!("deliberate panic inside plan_pieces()");
        }
        if self.mode == "pieces_huge" {
            output.allocate(1 << 40)?;
            return Ok(PlanReport::default());
        }
        let pieces = output.allocate(2)?;
        let half = request.duration / 2.0;
        for (k, piece) in pieces.iter_mut().enumerate() {
            let start = k as f64 * half;
            *piece = Piece { start, ..Piece::default() };
            for d in 0..request.dof_count {
                let span = request.goal.position[d] - request.start.position[d];
                piece.coefficients[0][d] = request.start.position[d] + span * start / request.duration;
                piece.coefficients[1][d] = span / request.duration;
            }
        }
        match self.mode.as_str() {
            "pieces_gap" => pieces[1].coefficients[0][0] += 1e-3,
            "pieces_kink" => pieces[1].coefficients[1][0] += 1e-2,
            "pieces_unordered" => pieces[1].start = -1.0,
            "pieces_late_start" => pieces[0].start = 0.1,
            "pieces_nan" => pieces[1].coefficients[2][1] = f64::NAN,
            _ => {}
        }
        Ok(PlanReport::default())
    }
}

impl PlannerPlugin for Misbehaving {
    const NAME: &'static str = "misbehaving";
    const VERSION: &'static str = "0.0.1";

    fn from_config(params_toml: &str, _base_dir: &std::path::Path) -> Result<Self, humotion_sdk::ParamError> {
        let mode = params_toml
            .lines()
            .find_map(|l| l.strip_prefix("mode = "))
            .map(|m| m.trim().trim_matches('"').to_owned())
            .unwrap_or_else(|| "linear".into());
        if mode == "panic_on_create" {
            panic!("deliberate panic inside from_config()");
        }
        Ok(Self { mode })
    }
}

humotion_sdk::export_planner!(Misbehaving);
