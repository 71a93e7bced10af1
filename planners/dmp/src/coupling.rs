//! The dynamic potential field of Park, Hoffmann, Pastor and Schaal (2008).
//!
//! Per obstacle U = λ (−cos θ)^β ‖v‖ / p when cos θ < 0, else 0, where v is the hand
//! velocity, p the distance to the obstacle's surface grown by the clearance, and θ the angle
//! between v and the direction n from the obstacle to the hand. The coupling term added to
//! the transformation system is φ = −∇_y U. With c = cos θ = ⟨v, n⟩ / ‖v‖:
//!
//! φ = λ ‖v‖ (−c)^(β−1) [ β ∇c / p + (−c) ∇p / p² ]
//!
//! For a sphere (centre o, ρ = ‖y − o‖, n = (y − o)/ρ, p = ρ − (r + clearance), ∇p = n)
//! ∇c = (v/‖v‖ − c n) / ρ, which reduces to NOTES.md §2's point-obstacle formula for
//! r = clearance = 0. Other shapes use central differences of U (their surface normal
//! changes with the local curvature, which parry does not expose).
//!
//! An obstacle that moves (displacement d(t), velocity ḋ(t)) is seen from its own frame, as
//! Park et al. treat moving obstacles: the same field of the relative position y − d(t) and
//! the relative velocity v − ḋ(t), so that it pushes while the hand and the obstacle close
//! in on each other, whichever of them moves.
//!
//! [`PreparedField`] evaluates the sphere terms four at a time in a rearranged, branch-free
//! form (one square root and one division per sphere), in AVX2 where the CPU has it; a
//! test holds it to the per-obstacle formula above and the two builds to each other.

use humotion_geometry::ObstacleSet;
use humotion_sdk::ObstacleMotion;

/// Smallest distance to the grown surface used in the field, so that a trajectory that does
/// enter the clearance zone meets a large but finite push instead of a division by zero.
const MIN_DISTANCE: f64 = 1e-3;

/// Field parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// Gain λ.
    pub lambda: f64,
    /// Exponent β.
    pub beta: f64,
    /// Clearance added to every obstacle surface (m).
    pub clearance: f64,
}

/// x^e for x ≥ 0, without `powf` for the common integral exponents (β = 1, 2, 3).
#[inline]
fn power(x: f64, e: f64) -> f64 {
    if e == 0.0 {
        1.0
    } else if e == 1.0 {
        x
    } else if e == 2.0 {
        x * x
    } else if e == 3.0 {
        x * x * x
    } else {
        x.powf(e)
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Spheres per lane group: one AVX2 register of f64 (LLVM vectorises the lane loops).
const LANES: usize = 4;

/// Four spheres in structure-of-arrays form. Padding lanes sit far away with weight 0.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
pub(crate) struct SphereLanes {
    centre: [[f64; LANES]; 3],
    /// Radius + clearance.
    grown: [f64; LANES],
    /// 1 for a sphere, 0 for padding (every padding term is finite, so the product is 0).
    weight: [f64; LANES],
}

/// A last group of one or two spheres laid out for two states at once: lanes
/// `[a's spheres, b's spheres, padding]`, so that the integrator's pair of steps evaluates
/// it in one register instead of two (five spheres: three registers a pair, not four).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PairTail {
    lanes: SphereLanes,
    /// Spheres in the last group (1 or 2).
    count: usize,
}

impl PairTail {
    /// The tail of `groups`, when their last group holds one or two spheres.
    fn of(groups: &[SphereLanes]) -> Option<Self> {
        let last = groups.last()?;
        let count = last.weight.iter().filter(|&&w| w != 0.0).count();
        if !(1..=2).contains(&count) {
            return None;
        }
        let mut lanes = SphereLanes { centre: [[1e6; LANES]; 3], grown: [0.0; LANES], weight: [0.0; LANES] };
        for lane in 0..2 * count {
            let sphere = lane % count;
            for d in 0..3 {
                lanes.centre[d][lane] = last.centre[d][sphere];
            }
            lanes.grown[lane] = last.grown[sphere];
            lanes.weight[lane] = last.weight[sphere];
        }
        Some(Self { lanes, count })
    }
}

/// How (−cos θ)^(β−1) is evaluated: by multiplication for the integral β that configs use,
/// so the lane loop stays branch-free and vectorisable.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Exponent {
    /// β − 1 = n, a small integer.
    Integral(u32),
    /// Any other β ≥ 1 (scalar `powf`).
    General,
}

/// A field bound to an obstacle set, with spheres unpacked for the integrator's inner loop.
#[derive(Debug)]
pub struct PreparedField<'a> {
    field: Field,
    obstacles: &'a ObstacleSet,
    lanes: Vec<SphereLanes>,
    /// The last group for two states at once (the AVX2 kernel's pair of steps).
    pair_tail: Option<PairTail>,
    exponent: Exponent,
    /// Indices of the other obstacles.
    others: Vec<usize>,
    /// The obstacles that move, where they are at t = 0, and their motions.
    moving: Option<(&'a ObstacleSet, &'a [ObstacleMotion])>,
}

/// A field of spheres alone, standing still, with an integral β: what the integrator's
/// AVX2 kernel evaluates (the common case: every obstacle of the paper's classes).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SphereField<'a> {
    /// The spheres in lane groups.
    pub(crate) lanes: &'a [SphereLanes],
    /// The last group laid out for two states, when it holds one or two spheres.
    pub(crate) pair_tail: Option<&'a PairTail>,
    /// β − 1.
    pub(crate) power: u32,
    /// β.
    pub(crate) beta: f64,
    /// λ.
    pub(crate) lambda: f64,
}

impl<'a> PreparedField<'a> {
    /// The field as spheres alone, when it is that: no other shape, nothing moving, β
    /// 1, 2 or 3.
    pub(crate) fn spheres_only(&self) -> Option<SphereField<'_>> {
        let Exponent::Integral(power @ 0..=2) = self.exponent else { return None };
        (self.moving.is_none() && self.others.is_empty()).then_some(SphereField {
            lanes: &self.lanes,
            pair_tail: self.pair_tail.as_ref(),
            power,
            beta: self.field.beta,
            lambda: self.field.lambda,
        })
    }

    /// The same field with obstacles that move as well (`motions[i]` for obstacle `i` of
    /// `obstacles`, written where it is at t = 0).
    pub fn with_moving(mut self, obstacles: &'a ObstacleSet, motions: &'a [ObstacleMotion]) -> Self {
        self.moving = Some((obstacles, motions));
        self
    }

    /// φ = −∇_y Σ U over all obstacles, added to `out` (see [`Field::add_coupling`]), at
    /// time `t` (s, where the moving obstacles are then).
    pub fn add_coupling(&self, t: f64, y: [f64; 3], v: [f64; 3], out: &mut [f64; 3]) {
        self.add_coupling_with::<false>(t, y, v, out);
    }

    /// The moving obstacles' coupling at time `t`, each in its own frame (module docs).
    #[inline(never)]
    fn add_moving(&self, t: f64, y: [f64; 3], v: [f64; 3], out: &mut [f64; 3]) {
        let Some((obstacles, motions)) = self.moving else { return };
        for (index, motion) in motions.iter().enumerate() {
            let (offset, velocity) = (motion.offset_at(t), motion.velocity_at(t));
            let y: [f64; 3] = std::array::from_fn(|d| y[d] - offset[d]);
            let v: [f64; 3] = std::array::from_fn(|d| v[d] - velocity[d]);
            let speed = dot(v, v).sqrt();
            if speed == 0.0 {
                continue;
            }
            let term = match obstacles.sphere(index) {
                Some((centre, radius)) => {
                    self.field.sphere_term(centre, radius + self.field.clearance, y, v, speed)
                }
                None => self.field.numeric_coupling(obstacles, index, y, v),
            };
            for d in 0..3 {
                out[d] += term[d];
            }
        }
    }

    /// [`Self::add_coupling`], with the sphere groups in AVX2 when `AVX2` (bit-identical).
    /// `AVX2 = true` only from code that has checked the CPU for AVX2.
    #[inline(always)]
    pub(crate) fn add_coupling_with<const AVX2: bool>(
        &self,
        t: f64,
        y: [f64; 3],
        v: [f64; 3],
        out: &mut [f64; 3],
    ) {
        if self.moving.is_some() {
            self.add_moving(t, y, v, out);
        }
        let speed2 = dot(v, v);
        if speed2 == 0.0 {
            return;
        }
        let mut sum = [0.0; 3];
        let pushed = match self.exponent {
            Exponent::Integral(0) => self.lanes::<0, AVX2>(y, v, &mut sum),
            Exponent::Integral(1) => self.lanes::<1, AVX2>(y, v, &mut sum),
            Exponent::Integral(2) => self.lanes::<2, AVX2>(y, v, &mut sum),
            _ => false,
        };
        // The sphere terms share the factor λ ‖v‖^(1−β), computed beside them, not before, and
        // not at all while the hand moves away from every sphere (half of a typical reach).
        if pushed {
            let factor = self.field.lambda
                * match self.exponent {
                    Exponent::Integral(0) => 1.0,
                    Exponent::Integral(1) => 1.0 / speed2.sqrt(),
                    Exponent::Integral(2) => 1.0 / speed2,
                    _ => 0.0,
                };
            for d in 0..3 {
                out[d] += factor * sum[d];
            }
        }
        let speed = speed2.sqrt();
        if self.exponent == Exponent::General {
            for group in &self.lanes {
                for lane in (0..LANES).filter(|&lane| group.weight[lane] != 0.0) {
                    let centre = [group.centre[0][lane], group.centre[1][lane], group.centre[2][lane]];
                    let term = self.field.sphere_term(centre, group.grown[lane], y, v, speed);
                    for d in 0..3 {
                        out[d] += term[d];
                    }
                }
            }
        }
        for &index in &self.others {
            let term = self.field.numeric_coupling(self.obstacles, index, y, v);
            for d in 0..3 {
                out[d] += term[d];
            }
        }
    }

    /// Σ over the spheres of the analytic coupling divided by λ ‖v‖^(1−β), with β − 1 = `N`.
    ///
    /// [`Field::sphere_term`] rearranged: with u = 1/ρ, w = 1/p, n = r u and a = −⟨v, r⟩ u,
    /// φ = λ ‖v‖^(1−β) a^(β−1) [β (v + a n) u w + a n w²]. The speed leaves the per-sphere
    /// chain (the integrator waits on this function every step), each sphere costs one square
    /// root and one division (q = 1/(ρ p), u = p q, w = ρ q), and four spheres share a
    /// register.
    #[inline(always)]
    /// Returns whether any sphere pushed (else `sum` is untouched).
    fn lanes<const N: u32, const AVX2: bool>(&self, y: [f64; 3], v: [f64; 3], sum: &mut [f64; 3]) -> bool {
        let beta = self.field.beta;
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: `AVX2` is only set by callers that checked the CPU for AVX2.
            let Some(total) = (unsafe { avx2::groups::<N>(&self.lanes, y, v, beta) }) else { return false };
            for d in 0..3 {
                sum[d] += total[d];
            }
            return true;
        }
        let mut pushed = false;
        // Lane-wise accumulation over the groups, one horizontal sum at the end.
        let mut accumulated = [[0.0; LANES]; 3];
        for group in &self.lanes {
            let towards = |lane: usize| {
                let r: [f64; 3] = std::array::from_fn(|d| y[d] - group.centre[d][lane]);
                group.weight[lane] != 0.0 && dot(v, r) < 0.0
            };
            if !(0..LANES).any(towards) {
                continue; // moving away from all four: no push (the AVX2 path skips them too)
            }
            pushed = true;
            for lane in 0..LANES {
                let r: [f64; 3] = std::array::from_fn(|d| y[d] - group.centre[d][lane]);
                let along = dot(v, r);
                let rho = dot(r, r).sqrt();
                let p = (rho - group.grown[lane]).max(MIN_DISTANCE);
                let q = 1.0 / (rho * p);
                let (u, w) = (p * q, rho * q);
                let a = -along * u;
                let mut power = group.weight[lane];
                for _ in 0..N {
                    power *= a;
                }
                let radial = beta * u * w;
                // ∇p = n away from the clamp; where p is clamped it is constant.
                let push = if p > MIN_DISTANCE { w * w } else { 0.0 };
                // Moving away (cos θ ≥ 0) or at the centre: no push.
                let active = along < 0.0 && rho > 0.0;
                for d in 0..3 {
                    let an = a * r[d] * u;
                    let term = power * ((v[d] + an) * radial + an * push);
                    accumulated[d][lane] += if active { term } else { 0.0 };
                }
            }
        }
        if pushed {
            for d in 0..3 {
                let lanes = &accumulated[d];
                sum[d] += (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
            }
        }
        pushed
    }
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;

impl Field {
    /// Binds the field to `obstacles` for repeated evaluation.
    pub fn prepare<'a>(&self, obstacles: &'a ObstacleSet) -> PreparedField<'a> {
        let mut lanes: Vec<SphereLanes> = Vec::new();
        let mut others = Vec::new();
        let mut filled = 0;
        for index in 0..obstacles.len() {
            let Some((centre, radius)) = obstacles.sphere(index) else {
                others.push(index);
                continue;
            };
            if filled % LANES == 0 {
                // Padding: far away, weight 0.
                lanes.push(SphereLanes {
                    centre: [[1e6; LANES]; 3],
                    grown: [0.0; LANES],
                    weight: [0.0; LANES],
                });
            }
            let (group, lane) = (lanes.len() - 1, filled % LANES);
            for d in 0..3 {
                lanes[group].centre[d][lane] = centre[d];
            }
            lanes[group].grown[lane] = radius + self.clearance;
            lanes[group].weight[lane] = 1.0;
            filled += 1;
        }
        let exponent = match self.beta {
            1.0 => Exponent::Integral(0),
            2.0 => Exponent::Integral(1),
            3.0 => Exponent::Integral(2),
            _ => Exponent::General,
        };
        let pair_tail = PairTail::of(&lanes);
        PreparedField { field: *self, obstacles, lanes, pair_tail, exponent, others, moving: None }
    }

    /// Direction n (unit, obstacle → hand), distance ρ to the reference point and p to the
    /// grown surface, for obstacle `index`.
    fn geometry(&self, obstacles: &ObstacleSet, index: usize, y: [f64; 3]) -> Option<([f64; 3], f64, f64)> {
        let (reference, grown) = match obstacles.sphere(index) {
            Some((centre, radius)) => (centre, radius + self.clearance),
            None => {
                let (closest, inside) = obstacles.closest_point(index, y);
                if inside {
                    return None; // inside the solid: no meaningful direction; the host reports it
                }
                (closest, self.clearance)
            }
        };
        let d = [y[0] - reference[0], y[1] - reference[1], y[2] - reference[2]];
        let rho = dot(d, d).sqrt();
        if rho == 0.0 {
            return None;
        }
        let n = [d[0] / rho, d[1] / rho, d[2] / rho];
        Some((n, rho, (rho - grown).max(MIN_DISTANCE)))
    }

    /// The potential U of obstacle `index` at position `y` and velocity `v`.
    pub fn potential(&self, obstacles: &ObstacleSet, index: usize, y: [f64; 3], v: [f64; 3]) -> f64 {
        let speed = dot(v, v).sqrt();
        let Some((n, _, p)) = self.geometry(obstacles, index, y) else { return 0.0 };
        if speed == 0.0 {
            return 0.0;
        }
        let c = dot(v, n) / speed;
        if c >= 0.0 { 0.0 } else { self.lambda * power(-c, self.beta) * speed / p }
    }

    /// φ = −∇_y Σ U over all obstacles, added to `out`.
    pub fn add_coupling(&self, obstacles: &ObstacleSet, y: [f64; 3], v: [f64; 3], out: &mut [f64; 3]) {
        let speed = dot(v, v).sqrt();
        if speed == 0.0 {
            return;
        }
        for index in 0..obstacles.len() {
            let term = if obstacles.sphere(index).is_some() {
                self.sphere_coupling(obstacles, index, y, v, speed)
            } else {
                self.numeric_coupling(obstacles, index, y, v)
            };
            for d in 0..3 {
                out[d] += term[d];
            }
        }
    }

    fn sphere_coupling(
        &self,
        obstacles: &ObstacleSet,
        index: usize,
        y: [f64; 3],
        v: [f64; 3],
        speed: f64,
    ) -> [f64; 3] {
        match obstacles.sphere(index) {
            Some((centre, radius)) => self.sphere_term(centre, radius + self.clearance, y, v, speed),
            None => [0.0; 3],
        }
    }

    /// The analytic coupling of one sphere of grown radius `grown` (see the module docs).
    #[inline(always)]
    fn sphere_term(&self, centre: [f64; 3], grown: f64, y: [f64; 3], v: [f64; 3], speed: f64) -> [f64; 3] {
        let r = [y[0] - centre[0], y[1] - centre[1], y[2] - centre[2]];
        let along = dot(v, r);
        if along >= 0.0 {
            return [0.0; 3]; // moving away (cos θ ≥ 0): no push, and no square root spent
        }
        let rho = dot(r, r).sqrt();
        if rho == 0.0 {
            return [0.0; 3];
        }
        // Reciprocals once: the integrator calls this four times per step per sphere.
        let (inverse_rho, inverse_speed) = (1.0 / rho, 1.0 / speed);
        let n = [r[0] * inverse_rho, r[1] * inverse_rho, r[2] * inverse_rho];
        let p = (rho - grown).max(MIN_DISTANCE);
        let inverse_p = 1.0 / p;
        let c = along * inverse_rho * inverse_speed;
        let scale = self.lambda * speed * power(-c, self.beta - 1.0);
        // ∇p = n away from the clamp; where p is clamped it is constant.
        let push = if p > MIN_DISTANCE { -c * inverse_p * inverse_p } else { 0.0 };
        std::array::from_fn(|d| {
            let grad_c = (v[d] * inverse_speed - c * n[d]) * inverse_rho;
            scale * (self.beta * grad_c * inverse_p + push * n[d])
        })
    }

    fn numeric_coupling(&self, obstacles: &ObstacleSet, index: usize, y: [f64; 3], v: [f64; 3]) -> [f64; 3] {
        let h = 1e-6;
        std::array::from_fn(|d| {
            let (mut plus, mut minus) = (y, y);
            plus[d] += h;
            minus[d] -= h;
            -(self.potential(obstacles, index, plus, v) - self.potential(obstacles, index, minus, v))
                / (2.0 * h)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use humotion_sdk::Obstacle;

    #[test]
    fn a_moving_obstacle_pushes_as_the_still_one_would_on_the_relative_motion() {
        let ball = Obstacle::Sphere { center: [0.1, -0.2, 0.05], radius: 0.1 };
        let motion = [humotion_sdk::ObstacleMotion::Velocity([0.0, 0.4, -0.1])];
        let field = Field { lambda: 1.0, beta: 2.0, clearance: 0.05 };
        let (none, moving) = (ObstacleSet::default(), ObstacleSet::new(std::slice::from_ref(&ball)).unwrap());
        let prepared = field.prepare(&none).with_moving(&moving, &motion);
        let (t, y, v) = (0.7, [0.3, 0.2, 0.0], [-0.2, 0.1, 0.05]);
        let mut pushed = [0.0; 3];
        prepared.add_coupling(t, y, v, &mut pushed);
        // The ball where it is at t, the hand's velocity relative to it.
        let there = ObstacleSet::new(&[ball.translated(motion[0].offset_at(t))]).unwrap();
        let relative = [v[0], v[1] - 0.4, v[2] + 0.1];
        let mut expected = [0.0; 3];
        field.add_coupling(&there, y, relative, &mut expected);
        assert!(expected.iter().any(|x| x.abs() > 1e-3), "the case must push: {expected:?}");
        for d in 0..3 {
            assert!((pushed[d] - expected[d]).abs() < 1e-12, "{pushed:?} against {expected:?}");
        }
        // A hand at rest is pushed by a ball that comes at it.
        let mut at_rest = [0.0; 3];
        prepared.add_coupling(t, [0.1, 0.4, -0.02], [0.0; 3], &mut at_rest);
        assert!(at_rest.iter().any(|x| x.abs() > 1e-3), "{at_rest:?}");
    }

    #[test]
    fn the_analytic_sphere_gradient_matches_finite_differences() {
        let obstacles =
            ObstacleSet::new(&[Obstacle::Sphere { center: [0.1, -0.2, 0.05], radius: 0.1 }]).unwrap();
        let mut checked = 0;
        for (lambda, beta) in [(1.0, 1.0), (1.0, 2.0), (0.5, 3.0), (2.0, 1.5)] {
            let field = Field { lambda, beta, clearance: 0.05 };
            for (y, v) in [
                ([0.5, 0.1, 0.0], [-0.4, -0.2, 0.1]),
                ([-0.3, -0.4, 0.2], [0.5, 0.3, -0.1]),
                ([0.1, 0.3, -0.2], [0.0, -0.6, 0.3]),
            ] {
                let mut analytic = [0.0; 3];
                field.add_coupling(&obstacles, y, v, &mut analytic);
                let numeric = field.numeric_coupling(&obstacles, 0, y, v);
                assert!(analytic.iter().any(|a| a.abs() > 1e-3), "the hand moves towards the sphere");
                for d in 0..3 {
                    let tolerance = 1e-6 * (1.0 + numeric[d].abs());
                    assert!(
                        (analytic[d] - numeric[d]).abs() < tolerance,
                        "λ {lambda} β {beta} d {d}: {analytic:?} vs {numeric:?}"
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 12);
    }

    #[test]
    fn the_prepared_lanes_agree_with_the_per_obstacle_formula() {
        // 1, 5 and 6 spheres (a padded group, a full group and one nearly empty, a full group
        // and a half-full one) and a box (numeric path).
        for spheres in [1, 5, 6] {
            agree_with_the_formula(spheres);
        }
    }

    fn agree_with_the_formula(spheres: usize) {
        let mut list: Vec<Obstacle> = (0..spheres)
            .map(|i| {
                let a = i as f64;
                Obstacle::Sphere {
                    center: [0.3 * a.cos(), 0.3 * a.sin(), 0.05 * a - 0.1],
                    radius: 0.05 + 0.01 * a,
                }
            })
            .collect();
        list.push(Obstacle::Box {
            center: [0.0, 0.0, 0.4],
            half_extents: [0.1, 0.05, 0.05],
            rotation_rpy: [0.0; 3],
        });
        let obstacles = ObstacleSet::new(&list).unwrap();
        let mut pushed = 0;
        for beta in [1.0, 2.0, 3.0, 1.5] {
            let field = Field { lambda: 0.7, beta, clearance: 0.03 };
            let prepared = field.prepare(&obstacles);
            for k in 0..200 {
                let s = k as f64 * 0.37;
                let y = [0.8 * s.sin(), 0.7 * (1.3 * s).cos(), 0.5 * (0.7 * s).sin()];
                let v = [(2.1 * s).cos(), (0.4 * s).sin(), 0.3 * (1.7 * s).cos()];
                let (mut reference, mut lanes) = ([0.0; 3], [0.0; 3]);
                field.add_coupling(&obstacles, y, v, &mut reference);
                prepared.add_coupling(0.0, y, v, &mut lanes);
                for d in 0..3 {
                    let tolerance = 1e-12 * (1.0 + reference[d].abs());
                    assert!(
                        (reference[d] - lanes[d]).abs() < tolerance,
                        "β {beta} at {y:?}: {reference:?} vs {lanes:?}"
                    );
                }
                pushed += usize::from(reference.iter().any(|r| r.abs() > 1e-6));
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") {
                    let mut simd = [0.0; 3];
                    prepared.add_coupling_with::<true>(0.0, y, v, &mut simd);
                    assert_eq!(
                        simd.map(f64::to_bits),
                        lanes.map(f64::to_bits),
                        "AVX2 and portable agree bit for bit"
                    );
                }
            }
        }
        assert!(pushed > 200, "{spheres} spheres: most probes are pushed: {pushed}");
    }

    #[test]
    fn the_field_only_pushes_while_moving_towards_an_obstacle() {
        let obstacles = ObstacleSet::new(&[Obstacle::Sphere { center: [0.0; 3], radius: 0.1 }]).unwrap();
        let field = Field { lambda: 1.0, beta: 2.0, clearance: 0.0 };
        let mut away = [0.0; 3];
        field.add_coupling(&obstacles, [0.5, 0.0, 0.0], [0.3, 0.0, 0.0], &mut away);
        assert_eq!(away, [0.0; 3]);
        let mut towards = [0.0; 3];
        field.add_coupling(&obstacles, [0.5, 0.0, 0.0], [-0.3, 0.05, 0.0], &mut towards);
        assert!(towards[0] > 0.0, "pushed back: {towards:?}");
    }
}
