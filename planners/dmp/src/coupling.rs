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

use humotion_geometry::ObstacleSet;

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

/// A field bound to an obstacle set, with spheres unpacked for the integrator's inner loop.
#[derive(Debug)]
pub struct PreparedField<'a> {
    field: Field,
    obstacles: &'a ObstacleSet,
    /// `(centre, radius + clearance)` of every sphere.
    spheres: Vec<([f64; 3], f64)>,
    /// Indices of the other obstacles.
    others: Vec<usize>,
}

impl PreparedField<'_> {
    /// φ = −∇_y Σ U over all obstacles, added to `out` (see [`Field::add_coupling`]).
    #[inline]
    pub fn add_coupling(&self, y: [f64; 3], v: [f64; 3], out: &mut [f64; 3]) {
        let speed = dot(v, v).sqrt();
        if speed == 0.0 {
            return;
        }
        for &(centre, grown) in &self.spheres {
            let term = self.field.sphere_term(centre, grown, y, v, speed);
            for d in 0..3 {
                out[d] += term[d];
            }
        }
        for &index in &self.others {
            let term = self.field.numeric_coupling(self.obstacles, index, y, v);
            for d in 0..3 {
                out[d] += term[d];
            }
        }
    }
}

impl Field {
    /// Binds the field to `obstacles` for repeated evaluation.
    pub fn prepare<'a>(&self, obstacles: &'a ObstacleSet) -> PreparedField<'a> {
        let mut spheres = Vec::new();
        let mut others = Vec::new();
        for index in 0..obstacles.len() {
            match obstacles.sphere(index) {
                Some((centre, radius)) => spheres.push((centre, radius + self.clearance)),
                None => others.push(index),
            }
        }
        PreparedField { field: *self, obstacles, spheres, others }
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
