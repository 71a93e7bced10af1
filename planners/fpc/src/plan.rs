//! Trajectory construction: waypoints, legs, segments, the via-point search and sampling.
//!
//! The hand passes through waypoints: the start, any forced via points, the goal. Between
//! two consecutive waypoints is a *leg*. A leg is first planned directly (one fPC segment);
//! if that collides, the paper's search inserts one sampled via point into the leg and, when
//! no single via point works and the second stage is enabled, two. Each waypoint carries
//! position, velocity and acceleration for every position DoF, so consecutive segments join
//! with continuous position, velocity and acceleration.
//!
//! Via-point rules (paper section 2.2 and the authors' code): a via point's time divides its
//! leg in proportion to path length; its velocity is the central difference of its
//! neighbouring waypoints ((B − A)/(t_B − t_A) for a single via point in leg A–B, the
//! paper's "mean velocity"); its acceleration is zero. Forced via points use the same rule
//! with their neighbouring forced waypoints.
//!
//! Collision checking is continuous: each segment is a cubic spline in τ whose knots are the
//! basis grid. Between two knots the curve stays within δ = h²/8 · max‖x''_τ‖ of the chord
//! (h the knot spacing; x'' is linear between knots, so its maximum is at a knot). A segment
//! is clear when every chord keeps `clearance + δ` from every obstacle surface.
//!
//! Moving obstacles ([`Moving`]) are checked in each obstacle's own frame: at knot k (time
//! t_k) the hand is at p_k − d(t_k) relative to the obstacle as written, d its displacement.
//! Between two knots that relative curve stays within δ + ε of its chord, with ε the
//! displacement's own largest distance from its chord there (zero unless a path knot falls
//! inside, [`humotion_sdk::ObstacleMotion::deviation_from_chord`]), so a chord that keeps
//! `clearance + δ + ε` from the obstacle keeps the curve clear of it at every instant.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use humotion_geometry::ObstacleSet;
use humotion_sdk::{Obstacle, ObstacleMotion, PlanError, PlanRequest, PlanStage, ViaPoint};
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::arm::ArmGate;
use crate::model::{COARSE_STRIDE, GroupModel, SegmentBoundary};

type Point3 = [f64; 3];

/// Search settings (from the plugin parameters).
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// Via-point candidates drawn per colliding leg (and pairs in the second stage).
    pub samples: usize,
    /// Margin kept from every obstacle surface (m).
    pub clearance: f64,
    /// Seed of the candidate sampler.
    pub seed: u64,
    /// Sampling box; `None` for the default around the reach.
    pub workspace: Option<(Point3, Point3)>,
    /// Whether to try two via points when one is not enough.
    pub second_stage: bool,
}

/// A waypoint: time and (position, velocity, acceleration) of the three position DoFs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Waypoint {
    time: f64,
    state: [[f64; 3]; 3],
}

impl Waypoint {
    fn position(&self) -> Point3 {
        [self.state[0][0], self.state[1][0], self.state[2][0]]
    }

    /// A via waypoint at `position`, velocity `velocity`, zero acceleration.
    fn via(time: f64, position: Point3, velocity: Point3) -> Self {
        Self { time, state: std::array::from_fn(|d| [position[d], velocity[d], 0.0]) }
    }
}

/// One fPC segment of the position DoFs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub(crate) start_time: f64,
    pub(crate) duration: f64,
    boundary: [SegmentBoundary; 3],
}

impl Segment {
    /// τ-domain right-hand sides of the three DoFs.
    pub(crate) fn tau_rhs(&self) -> [[f64; 6]; 3] {
        std::array::from_fn(|d| self.boundary[d].tau_rhs(self.duration))
    }

    fn between(a: &Waypoint, b: &Waypoint) -> Self {
        Self {
            start_time: a.time,
            duration: b.time - a.time,
            boundary: std::array::from_fn(|d| SegmentBoundary { start: a.state[d], end: b.state[d] }),
        }
    }
}

/// A planned trajectory before sampling.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedPath {
    /// Position segments in time order, covering [0, duration].
    pub segments: Vec<Segment>,
    /// How it was obtained.
    pub stage: PlanStage,
    /// Every via point (forced and sampled), in time order.
    pub via_points: Vec<ViaPoint>,
    /// Candidate trajectories checked for collisions.
    pub candidates_evaluated: u64,
}

fn distance(a: Point3, b: Point3) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn central_velocity(previous: Point3, previous_time: f64, next: Point3, next_time: f64) -> Point3 {
    std::array::from_fn(|d| (next[d] - previous[d]) / (next_time - previous_time))
}

/// A candidate's place in the search heap: its path length and its index among the drawn
/// points, ordered shortest first (ties by index, so the order is the draw's). 16 bytes,
/// so that building the heap of a thousand candidates moves little memory.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    length: f64,
    index: u32,
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        // Reversed: BinaryHeap is a max-heap.
        other.length.total_cmp(&self.length).then(other.index.cmp(&self.index))
    }
}

/// Reusable buffers for candidate evaluation (no allocation per candidate).
#[derive(Debug, Default)]
pub struct Scratch {
    /// The plan's waypoints and, between plans, the segment list handed back by
    /// [`Scratch::recycle`]: reused so that a plan allocates nothing once warm.
    waypoints: Vec<Waypoint>,
    segments: Vec<Segment>,
    knots: Vec<[f64; 4]>,
    curvature: Vec<[f64; 4]>,
    active: Vec<usize>,
    active_spheres: Vec<([f64; 4], usize)>,
    heap: Vec<Candidate>,
    points: Vec<[Point3; 2]>,
}

impl Scratch {
    /// Takes back a sampled path's segment list for the next plan.
    pub fn recycle(&mut self, path: PlannedPath) -> (PlanStage, Vec<ViaPoint>, u64) {
        self.segments = path.segments;
        (path.stage, path.via_points, path.candidates_evaluated)
    }
}

/// The obstacles of a request that move: where they are at t = 0, and how each moves
/// (`motions[i]` for obstacle `i` of `set`).
#[derive(Debug, Clone, Copy)]
pub struct Moving<'a> {
    /// The moving obstacles as written (at t = 0).
    pub obstacles: &'a [Obstacle],
    /// The same, for distance queries.
    pub set: &'a ObstacleSet,
    /// One motion per obstacle of `set`.
    pub motions: &'a [ObstacleMotion],
}

/// Checks segments against obstacles, continuously (see the module documentation).
struct Checker<'a> {
    position: &'a GroupModel,
    /// The obstacles that stand still.
    obstacles: &'a ObstacleSet,
    moving: Option<Moving<'a>>,
    clearance: f64,
}

impl Checker<'_> {
    /// Whether `segment` keeps the clearance from every obstacle, still and moving.
    fn segment_is_clear(&self, segment: &Segment, scratch: &mut Scratch) -> bool {
        self.still_segment_is_clear(segment, scratch) && self.moving_segment_is_clear(segment, scratch)
    }

    /// Whether `segment` keeps the clearance from every moving obstacle at every instant
    /// (see the module documentation): every fourth knot first, then every chord.
    fn moving_segment_is_clear(&self, segment: &Segment, scratch: &mut Scratch) -> bool {
        let Some(moving) = self.moving else { return true };
        let knots = self.position.intervals() + 1;
        let h = 1.0 / (knots - 1) as f64;
        let time = |k: usize| segment.start_time + segment.duration * (k as f64 * h);
        let rhs = segment.tau_rhs();
        // Where knot k is relative to a moving obstacle, from knot positions `p`.
        let relative = |p: [f64; 4], k: usize, motion: &ObstacleMotion| -> Point3 {
            let o = motion.offset_at(time(k));
            [p[0] - o[0], p[1] - o[1], p[2] - o[2]]
        };
        // Every COARSE_STRIDE-th knot first (its own small table): most colliding candidates
        // stop here.
        self.position.coarse_knot_positions(&rhs, &mut scratch.knots);
        for (i, motion) in moving.motions.iter().enumerate() {
            let mut coarse = scratch.knots.iter().enumerate();
            if !coarse.all(|(j, p)| {
                moving.set.point_is_clear_of(i, relative(*p, j * COARSE_STRIDE, motion), self.clearance)
            }) {
                return false;
            }
        }
        self.position.knot_positions(&rhs, &mut scratch.knots);
        self.position.knot_curvatures(&rhs, &mut scratch.curvature);
        let curvature_norm = |s: &Scratch, k: usize| {
            let c = s.curvature[k];
            (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
        };
        for (i, motion) in moving.motions.iter().enumerate() {
            let mut previous = relative(scratch.knots[0], 0, motion);
            for k in 1..knots {
                let here = relative(scratch.knots[k], k, motion);
                let deviation = curvature_norm(scratch, k - 1).max(curvature_norm(scratch, k)) * h * h / 8.0
                    + motion.deviation_from_chord(time(k - 1), time(k));
                if !moving.set.segment_is_clear_of(i, previous, here, self.clearance + deviation) {
                    return false;
                }
                previous = here;
            }
        }
        true
    }

    /// Whether `segment` keeps the clearance from every obstacle that stands still,
    /// continuously.
    ///
    /// Three steps, cheapest first: (1) reject if every fourth knot is not clear of the inflated
    /// obstacle; (2) accept if every knot keeps `clearance + e` with `e` = the largest
    /// half-chord plus chord deviation (every curve point is within `e` of a knot); (3) for
    /// the knots that do not, test their two chords exactly (segment distance ≥
    /// `clearance + δ` of that chord).
    fn still_segment_is_clear(&self, segment: &Segment, scratch: &mut Scratch) -> bool {
        if self.obstacles.is_empty() {
            return true;
        }
        let knots = self.position.intervals() + 1;
        let rhs = segment.tau_rhs();
        // Every fourth knot first (its own small table): most colliding candidates stop here.
        self.position.coarse_knot_positions(&rhs, &mut scratch.knots);
        if !scratch.knots.iter().all(|p| self.obstacles.point_is_clear([p[0], p[1], p[2]], self.clearance)) {
            return false;
        }
        self.position.knot_positions(&rhs, &mut scratch.knots);
        let point = |s: &Scratch, k: usize| {
            let p = s.knots[k];
            [p[0], p[1], p[2]]
        };
        self.position.knot_curvatures(&rhs, &mut scratch.curvature);
        let h = 1.0 / (knots - 1) as f64;
        let curvature_norm = |s: &Scratch, k: usize| {
            let c = s.curvature[k];
            (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
        };
        // e bounds half a chord plus its deviation; the sum of the maxima bounds the maximum
        // of the sums and needs no square root per knot.
        let (mut max_chord2, mut max_curvature2) = (0.0_f64, 0.0_f64);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for k in 0..knots {
            let p = scratch.knots[k];
            for d in 0..3 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
            if k + 1 < knots {
                let q = scratch.knots[k + 1];
                max_chord2 =
                    max_chord2.max((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2));
            }
            let c = scratch.curvature[k];
            max_curvature2 = max_curvature2.max(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        }
        let extra = 0.5 * max_chord2.sqrt() + max_curvature2.sqrt() * h * h / 8.0;
        let margin = self.clearance + extra;
        // Broad phase: obstacles whose grown bounds meet the knots' bounds; spheres compact.
        scratch.active.clear();
        scratch.active_spheres.clear();
        for i in 0..self.obstacles.len() {
            let (bmin, bmax) = self.obstacles.bounds(i, margin);
            if !(0..3).all(|d| bmin[d] <= hi[d] && bmax[d] >= lo[d]) {
                continue;
            }
            match self.obstacles.sphere(i) {
                Some((c, r)) => {
                    scratch.active_spheres.push(([c[0], c[1], c[2], (r + margin) * (r + margin)], i))
                }
                None => scratch.active.push(i),
            }
        }
        // Refines a knot that is not clear by `margin`: its two chords, exactly.
        let chords_clear = |s: &Scratch, k: usize, i: usize| -> bool {
            [k.checked_sub(1), (k + 1 < knots).then_some(k)].into_iter().flatten().all(|chord| {
                let deviation = curvature_norm(s, chord).max(curvature_norm(s, chord + 1)) * h * h / 8.0;
                let (a, b) = (point(s, chord), point(s, chord + 1));
                self.obstacles.segment_is_clear_of(i, a, b, self.clearance + deviation)
            })
        };
        for k in 0..knots {
            let p = scratch.knots[k];
            for &(sphere, i) in &scratch.active_spheres {
                let (dx, dy, dz) = (p[0] - sphere[0], p[1] - sphere[1], p[2] - sphere[2]);
                if dx * dx + dy * dy + dz * dz < sphere[3] && !chords_clear(scratch, k, i) {
                    return false;
                }
            }
            for &i in &scratch.active {
                if !self.obstacles.point_is_clear_of(i, point(scratch, k), margin)
                    && !chords_clear(scratch, k, i)
                {
                    return false;
                }
            }
        }
        true
    }
}

/// The default sampling box: the bounds of the waypoints and of the obstacles near the
/// reach, each grown by the clearance plus 0.15 m (room to pass around it), all grown by
/// 0.1 m. "Near" is within half the reach's diagonal (at least 0.2 m) of the waypoints'
/// bounds: obstacles far from the reach cannot be in its way, and counting them would
/// stretch the box and scatter the candidates (1e5 tiny far-away spheres made paths 8×
/// longer).
fn default_workspace(waypoints: &[Waypoint], obstacles: &ObstacleSet, clearance: f64) -> (Point3, Point3) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for w in waypoints {
        let p = w.position();
        for d in 0..3 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let diagonal = (0..3).map(|d| (hi[d] - lo[d]).powi(2)).sum::<f64>().sqrt();
    let reach = (0.5 * diagonal).max(0.2);
    let (near_lo, near_hi) = (lo.map(|x| x - reach), hi.map(|x| x + reach));
    for i in 0..obstacles.len() {
        let (a, b) = obstacles.bounds(i, clearance + 0.15);
        if (0..3).all(|d| a[d] <= near_hi[d] && b[d] >= near_lo[d]) {
            for d in 0..3 {
                lo[d] = lo[d].min(a[d]);
                hi[d] = hi[d].max(b[d]);
            }
        }
    }
    (lo.map(|x| x - 0.1), hi.map(|x| x + 0.1))
}

/// Instants of the motion at which the moving obstacles are placed for the sampling box,
/// besides their paths' knots: enough that an obstacle crossing the reach between the start
/// and the end is seen in it (its places are at most a sixteenth of its travel apart).
const SWEEP_INSTANTS: usize = 16;

/// The moving obstacles at [`SWEEP_INSTANTS`] + 1 instants from the start to `end` (s) and
/// at every path knot between: the places they pass through, for the sampling box.
fn swept(moving: Moving<'_>, end: f64) -> ObstacleSet {
    let mut places = Vec::new();
    for (obstacle, motion) in moving.obstacles.iter().zip(moving.motions) {
        let even = (0..=SWEEP_INSTANTS).map(|k| end * k as f64 / SWEEP_INSTANTS as f64);
        let times = even.chain(motion.breaks_between(0.0, end));
        places.extend(times.map(|t| obstacle.translated(motion.offset_at(t))));
    }
    // Translated copies of valid obstacles are valid.
    ObstacleSet::new(&places).unwrap_or_default()
}

/// Plans the position DoFs of `request` (already validated).
pub fn plan_path(
    position: &GroupModel,
    request: &PlanRequest,
    (obstacles, moving): (&ObstacleSet, Option<Moving<'_>>),
    settings: &SearchSettings,
    scratch: &mut Scratch,
    arm: &mut Option<ArmGate<'_>>,
) -> Result<PlannedPath, PlanError> {
    let start = request.start;
    let goal = request.goal;
    let mut waypoints = std::mem::take(&mut scratch.waypoints);
    waypoints.clear();
    waypoints.push(Waypoint {
        time: 0.0,
        state: std::array::from_fn(|d| [start.position[d], start.velocity[d], start.acceleration[d]]),
    });
    let goal_point = [goal.position[0], goal.position[1], goal.position[2]];
    let start_point = [start.position[0], start.position[1], start.position[2]];
    let forced = &request.via_points;
    for (i, via) in forced.iter().enumerate() {
        let (prev_time, prev) =
            if i == 0 { (0.0, start_point) } else { (forced[i - 1].time, forced[i - 1].position) };
        let (next_time, next) =
            forced.get(i + 1).map_or((request.duration, goal_point), |v| (v.time, v.position));
        waypoints.push(Waypoint::via(
            via.time,
            via.position,
            central_velocity(prev, prev_time, next, next_time),
        ));
    }
    waypoints.push(Waypoint {
        time: request.duration,
        state: std::array::from_fn(|d| [goal.position[d], goal.velocity[d], goal.acceleration[d]]),
    });
    let result = plan_legs(position, (obstacles, moving), settings, &waypoints, scratch, arm);
    scratch.waypoints = waypoints;
    result
}

/// Plans every leg between consecutive `waypoints`: direct where it is clear, else through
/// sampled via points.
fn plan_legs(
    position: &GroupModel,
    (obstacles, moving): (&ObstacleSet, Option<Moving<'_>>),
    settings: &SearchSettings,
    waypoints: &[Waypoint],
    scratch: &mut Scratch,
    arm: &mut Option<ArmGate<'_>>,
) -> Result<PlannedPath, PlanError> {
    let checker = Checker { position, obstacles, moving, clearance: settings.clearance };
    let workspace = settings.workspace.unwrap_or_else(|| {
        let (lo, hi) = default_workspace(waypoints, obstacles, settings.clearance);
        match moving {
            // Room around everywhere the moving obstacles go during the motion as well.
            Some(moving) => {
                let end = waypoints.last().map_or(0.0, |w| w.time);
                let (a, b) = default_workspace(waypoints, &swept(moving, end), settings.clearance);
                (std::array::from_fn(|d| lo[d].min(a[d])), std::array::from_fn(|d| hi[d].max(b[d])))
            }
            None => (lo, hi),
        }
    });
    let mut segments = std::mem::take(&mut scratch.segments);
    segments.clear();
    let mut path =
        PlannedPath { segments, stage: PlanStage::Direct, via_points: Vec::new(), candidates_evaluated: 0 };
    for (leg, pair) in waypoints.windows(2).enumerate() {
        let (a, b) = (pair[0], pair[1]);
        if leg > 0 {
            path.via_points.push(ViaPoint { position: a.position(), time: a.time });
        }
        if let Some(gate) = arm.as_mut() {
            gate.begin_leg();
        }
        let direct = Segment::between(&a, &b);
        path.candidates_evaluated += 1;
        if checker.segment_is_clear(&direct, scratch) && arm_accepts(arm, &checker, &path.segments, &[direct])
        {
            path.segments.push(direct);
            continue;
        }
        // Seeded per leg so that legs do not share candidate sequences.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(
            settings.seed ^ (leg as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        // The paper's single via point first; pairs only when no single one works.
        let stages: &[(usize, PlanStage)] = if settings.second_stage {
            &[(1, PlanStage::OneViaPoint), (2, PlanStage::TwoViaPoints)]
        } else {
            &[(1, PlanStage::OneViaPoint)]
        };
        let mut found = None;
        let mut stage = PlanStage::OneViaPoint;
        for &(via_count, this_stage) in stages {
            stage = this_stage;
            if let Some(gate) = arm.as_mut() {
                gate.begin_stage();
            }
            found = search(
                &checker,
                (&a, &b),
                via_count,
                settings,
                workspace,
                &mut rng,
                scratch,
                &mut path.candidates_evaluated,
                (arm, &path.segments),
            );
            if found.is_some() {
                break;
            }
        }
        let Some((vias, via_count)) = found else {
            if let Some(gate) = arm.as_ref().filter(|g| g.rejected_any()) {
                return Err(PlanError::NoSolution(format!(
                    "no trajectory for leg {} ({:.3} s to {:.3} s) that both the hand and the arm clear: the arm was rolled out on {} hand-clear candidates and {} ({} candidate trajectories checked)",
                    leg + 1,
                    a.time,
                    b.time,
                    gate.leg_rollouts(),
                    gate.explain(),
                    path.candidates_evaluated
                )));
            }
            return Err(PlanError::NoSolution(format!(
                "no collision-free trajectory for leg {} ({:.3} s to {:.3} s): the direct plan collides and none of the {} one-via-point candidates{} clears every obstacle by {} m ({} candidate trajectories checked)",
                leg + 1,
                a.time,
                b.time,
                settings.samples,
                if settings.second_stage {
                    format!(" nor {} two-via-point candidates", settings.samples)
                } else {
                    String::new()
                },
                settings.clearance,
                path.candidates_evaluated
            )));
        };
        if stage as u32 > path.stage as u32 {
            path.stage = stage;
        }
        let mut previous = a;
        for via in &vias[..via_count] {
            path.segments.push(Segment::between(&previous, via));
            path.via_points.push(ViaPoint { position: via.position(), time: via.time });
            previous = *via;
        }
        path.segments.push(Segment::between(&previous, &b));
    }
    Ok(path)
}

/// Builds the via waypoints for candidate points inside leg `a`–`b`.
fn via_waypoints(a: &Waypoint, b: &Waypoint, points: &[Point3], length: f64) -> [Waypoint; 2] {
    let span = b.time - a.time;
    let mut times = [0.0; 2];
    let mut travelled = 0.0;
    let mut previous = a.position();
    for (i, p) in points.iter().enumerate() {
        travelled += distance(previous, *p);
        times[i] = a.time + span * travelled / length;
        previous = *p;
    }
    let mut out = [Waypoint::via(0.0, [0.0; 3], [0.0; 3]); 2];
    for i in 0..points.len() {
        let (prev, prev_time) = if i == 0 { (a.position(), a.time) } else { (points[i - 1], times[i - 1]) };
        let (next, next_time) =
            if i + 1 < points.len() { (points[i + 1], times[i + 1]) } else { (b.position(), b.time) };
        out[i] = Waypoint::via(times[i], points[i], central_velocity(prev, prev_time, next, next_time));
    }
    out
}

/// Whether the arm (when the request describes one) follows the path made of `fixed` and
/// then `new` with every link clear.
fn arm_accepts(
    arm: &mut Option<ArmGate<'_>>,
    checker: &Checker<'_>,
    fixed: &[Segment],
    new: &[Segment],
) -> bool {
    match arm {
        None => true,
        Some(gate) => {
            let segments: Vec<&Segment> = fixed.iter().chain(new).collect();
            gate.accepts(checker.position, checker.obstacles, &segments)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn search(
    checker: &Checker<'_>,
    (a, b): (&Waypoint, &Waypoint),
    via_count: usize,
    settings: &SearchSettings,
    (lo, hi): (Point3, Point3),
    rng: &mut Xoshiro256PlusPlus,
    scratch: &mut Scratch,
    evaluated: &mut u64,
    (arm, fixed): (&mut Option<ArmGate<'_>>, &[Segment]),
) -> Option<([Waypoint; 2], usize)> {
    let (pa, pb) = (a.position(), b.position());
    // Uniform in [lo, hi) from the top 53 bits: portable, so plans match on every machine.
    let draw = |rng: &mut Xoshiro256PlusPlus| -> Point3 {
        std::array::from_fn(|d| {
            lo[d] + (hi[d] - lo[d]) * ((rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64))
        })
    };
    let mut heap = std::mem::take(&mut scratch.heap);
    let mut points = std::mem::take(&mut scratch.points);
    heap.clear();
    points.clear();
    for _ in 0..settings.samples {
        let first = draw(rng);
        let second = if via_count == 2 { draw(rng) } else { first };
        if !checker.obstacles.point_is_clear(first, settings.clearance)
            || (via_count == 2 && !checker.obstacles.point_is_clear(second, settings.clearance))
        {
            continue;
        }
        let length = if via_count == 2 {
            distance(pa, first) + distance(first, second) + distance(second, pb)
        } else {
            distance(pa, first) + distance(first, pb)
        };
        if length > 0.0 {
            heap.push(Candidate { length, index: points.len() as u32 });
            points.push([first, second]);
        }
    }
    let mut heap = BinaryHeap::from(heap);
    let mut result = None;
    while let Some(candidate) = heap.pop() {
        *evaluated += 1;
        let all = via_waypoints(a, b, &points[candidate.index as usize][..via_count], candidate.length);
        let vias = &all[..via_count];
        // Times must increase strictly (a candidate on top of a waypoint has none).
        if vias.iter().any(|v| v.time <= a.time || v.time >= b.time)
            || (via_count == 2 && vias[1].time <= vias[0].time)
        {
            continue;
        }
        let mut previous = *a;
        let mut clear = true;
        for next in vias.iter().chain(std::iter::once(b)) {
            if !checker.segment_is_clear(&Segment::between(&previous, next), scratch) {
                clear = false;
                break;
            }
            previous = *next;
        }
        if clear && arm.as_ref().is_some_and(|g| g.exhausted()) {
            break;
        }
        if clear {
            let mut previous = *a;
            let mut segments = [Segment::between(a, a); 3];
            for (slot, next) in segments.iter_mut().zip(vias.iter().chain(std::iter::once(b))) {
                *slot = Segment::between(&previous, next);
                previous = *next;
            }
            if arm_accepts(arm, checker, fixed, &segments[..via_count + 1]) {
                result = Some((all, via_count));
                break;
            }
        }
    }
    scratch.heap = heap.into_vec();
    scratch.points = points;
    result
}

/// τ-domain right-hand sides of the orientation DoFs: one segment from start to goal.
pub(crate) fn orientation_rhs(request: &PlanRequest) -> [[f64; 6]; 3] {
    std::array::from_fn(|i| {
        let d = 3 + i;
        SegmentBoundary {
            start: [request.start.position[d], request.start.velocity[d], request.start.acceleration[d]],
            end: [request.goal.position[d], request.goal.velocity[d], request.goal.acceleration[d]],
        }
        .tau_rhs(request.duration)
    })
}
