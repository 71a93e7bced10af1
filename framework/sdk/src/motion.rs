//! Moving obstacles: how an obstacle is displaced over time.
//!
//! An obstacle is written where it is at t = 0 (the start of the motion the request plans);
//! its [`ObstacleMotion`] gives its displacement from there at every instant: none, a
//! constant velocity, or a piecewise-linear path through [`MotionKnot`]s. Every shape moves
//! the same way: the whole shape is translated (no rotation). Between knots the displacement
//! is linear, so against a hand path that is straight between samples, the obstacle's frame
//! sees a straight segment as well once each sample interval is split at the knots: clearance
//! is exact and continuous in time without any tolerance ([`ObstacleMotion::breaks_between`]).

use crate::types::{RequestError, limits};

/// A knot of a piecewise-linear obstacle path: the obstacle's displacement (m) from where it
/// is written, at `time` (s since the start of the motion). `#[repr(C)]`: the ABI layout.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionKnot {
    /// Seconds since the start of the motion.
    pub time: f64,
    /// Displacement of the whole shape (m).
    pub offset: [f64; 3],
}

/// Where an obstacle is now and how fast it moves: its displacement (m) from where it was
/// described and its velocity (m/s), both in the base frame. What a controller is told every
/// period about the obstacles it was configured with ([`crate::ControlInput::obstacles`]);
/// `#[repr(C)]`: the ABI layout (and the layout of the obstacle service's
/// `humotion::ObstacleState/v1`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObstacleState {
    /// Displacement of the whole shape from where it was described (m).
    pub offset: [f64; 3],
    /// Its velocity (m/s).
    pub velocity: [f64; 3],
}

impl ObstacleState {
    /// Whether both vectors are finite.
    pub fn is_finite(&self) -> bool {
        self.offset.iter().chain(&self.velocity).all(|x| x.is_finite())
    }
}

/// How an obstacle moves. `Fixed` unless said otherwise.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub enum ObstacleMotion {
    /// It stays where it is written.
    #[default]
    Fixed,
    /// It moves at this constant velocity (m/s) from where it is written, for all time.
    Velocity([f64; 3]),
    /// It moves through these knots (times strictly increasing), linearly between them; it
    /// holds the first knot's displacement before it and the last one's after it.
    Path(Vec<MotionKnot>),
}

fn lerp(a: &MotionKnot, b: &MotionKnot, t: f64) -> [f64; 3] {
    let s = (t - a.time) / (b.time - a.time);
    std::array::from_fn(|d| a.offset[d] + s * (b.offset[d] - a.offset[d]))
}

impl ObstacleMotion {
    /// Its displacement and velocity at time `t` (s).
    pub fn state_at(&self, t: f64) -> ObstacleState {
        ObstacleState { offset: self.offset_at(t), velocity: self.velocity_at(t) }
    }

    /// Whether the obstacle stays put (also a path whose knots never move it).
    pub fn is_fixed(&self) -> bool {
        match self {
            Self::Fixed => true,
            Self::Velocity(v) => v.iter().all(|x| *x == 0.0),
            Self::Path(knots) => knots.iter().all(|k| k.offset == [0.0; 3]),
        }
    }

    /// The displacement (m) at time `t` (s).
    pub fn offset_at(&self, t: f64) -> [f64; 3] {
        match self {
            Self::Fixed => [0.0; 3],
            Self::Velocity(v) => v.map(|x| x * t),
            Self::Path(knots) => {
                let Some(first) = knots.first() else { return [0.0; 3] };
                // The first knot at or after t.
                let next = knots.partition_point(|k| k.time < t);
                match next {
                    0 => first.offset,
                    n if n == knots.len() => knots[n - 1].offset,
                    n => lerp(&knots[n - 1], &knots[n], t),
                }
            }
        }
    }

    /// The velocity (m/s) at time `t` (s); at a knot, that of the span after it.
    pub fn velocity_at(&self, t: f64) -> [f64; 3] {
        match self {
            Self::Fixed => [0.0; 3],
            Self::Velocity(v) => *v,
            Self::Path(knots) => {
                // The first knot after t: t lies in the span that ends there.
                let next = knots.partition_point(|k| k.time <= t);
                if next == 0 || next == knots.len() {
                    return [0.0; 3];
                }
                let (a, b) = (&knots[next - 1], &knots[next]);
                std::array::from_fn(|d| (b.offset[d] - a.offset[d]) / (b.time - a.time))
            }
        }
    }

    /// The times strictly inside (t0, t1) at which the velocity changes (a path's knots), in
    /// order: within each span between them the displacement is linear in time.
    pub fn breaks_between(&self, t0: f64, t1: f64) -> impl Iterator<Item = f64> + '_ {
        let knots: &[MotionKnot] = match self {
            Self::Path(knots) => knots,
            _ => &[],
        };
        let from = knots.partition_point(|k| k.time <= t0);
        knots[from..].iter().map(|k| k.time).take_while(move |&t| t < t1)
    }

    /// The largest distance (m) of the displacement over [t0, t1] from the straight line
    /// between its values at t0 and t1: zero without a knot inside, else reached at one.
    pub fn deviation_from_chord(&self, t0: f64, t1: f64) -> f64 {
        let mut largest = 0.0_f64;
        if t1 <= t0 {
            return largest;
        }
        let (a, b) = (self.offset_at(t0), self.offset_at(t1));
        for t in self.breaks_between(t0, t1) {
            let (s, at) = ((t - t0) / (t1 - t0), self.offset_at(t));
            let gap: f64 = (0..3).map(|d| (at[d] - (a[d] + s * (b[d] - a[d]))).powi(2)).sum();
            largest = largest.max(gap.sqrt());
        }
        largest
    }

    /// The same motion seen from time `origin`: the displacement there, and the motion from
    /// there with time counted from `origin` and displacement from that point (what a
    /// replanner puts in a request planned from `origin`).
    pub fn from_time(&self, origin: f64) -> ([f64; 3], ObstacleMotion) {
        let here = self.offset_at(origin);
        let motion = match self {
            Self::Fixed => Self::Fixed,
            Self::Velocity(v) => Self::Velocity(*v),
            Self::Path(knots) => {
                let relative = |time: f64, offset: [f64; 3]| MotionKnot {
                    time: time - origin,
                    offset: std::array::from_fn(|d| offset[d] - here[d]),
                };
                let later = knots.partition_point(|k| k.time <= origin);
                let mut shifted = Vec::with_capacity(knots.len() - later + 1);
                shifted.push(MotionKnot { time: 0.0, offset: [0.0; 3] });
                shifted.extend(knots[later..].iter().map(|k| relative(k.time, k.offset)));
                Self::Path(shifted)
            }
        };
        (here, motion)
    }

    /// Checks that every number is finite and in range and that a path's times increase.
    /// The error's field is relative to the obstacle (`velocity[1]`, `path[3].time`).
    pub fn validate(&self) -> Result<(), RequestError> {
        let finite_within = |x: f64, limit: f64| x.is_finite() && x.abs() <= limit;
        match self {
            Self::Fixed => Ok(()),
            Self::Velocity(v) => match v.iter().position(|x| !finite_within(*x, limits::VELOCITY)) {
                Some(i) => Err(RequestError::new(
                    format!("velocity[{i}]"),
                    format!(
                        "{} is not accepted: expected a finite speed within ±{:e} m/s",
                        limits::shown(v[i]),
                        limits::VELOCITY
                    ),
                )),
                None => Ok(()),
            },
            Self::Path(knots) => {
                if knots.is_empty() || knots.len() > limits::MOTION_KNOTS {
                    return Err(RequestError::new(
                        "path",
                        format!(
                            "a path needs at least 1 and at most {} knots, got {}",
                            limits::MOTION_KNOTS,
                            knots.len()
                        ),
                    ));
                }
                let mut previous = f64::NEG_INFINITY;
                for (i, knot) in knots.iter().enumerate() {
                    if !(finite_within(knot.time, limits::DURATION)
                        && knot.time >= 0.0
                        && knot.time > previous)
                    {
                        return Err(RequestError::new(
                            format!("path[{i}].time"),
                            format!(
                                "{} s is not accepted: expected a time >= 0 s, <= {} s and after the previous knot's",
                                limits::shown(knot.time),
                                limits::DURATION
                            ),
                        ));
                    }
                    previous = knot.time;
                    if let Some(d) = knot.offset.iter().position(|x| !finite_within(*x, limits::POSITION)) {
                        return Err(RequestError::new(
                            format!("path[{i}].offset[{d}]"),
                            format!(
                                "{} is not accepted: expected a finite displacement within ±{:e} m",
                                limits::shown(knot.offset[d]),
                                limits::POSITION
                            ),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> ObstacleMotion {
        ObstacleMotion::Path(vec![
            MotionKnot { time: 1.0, offset: [0.0; 3] },
            MotionKnot { time: 2.0, offset: [1.0, 0.0, 0.0] },
            MotionKnot { time: 4.0, offset: [1.0, 2.0, 0.0] },
        ])
    }

    #[test]
    fn a_path_holds_before_its_first_knot_and_after_its_last() {
        let p = path();
        assert_eq!(p.offset_at(0.0), [0.0; 3]);
        assert_eq!(p.offset_at(1.5), [0.5, 0.0, 0.0]);
        assert_eq!(p.offset_at(3.0), [1.0, 1.0, 0.0]);
        assert_eq!(p.offset_at(9.0), [1.0, 2.0, 0.0]);
        assert_eq!(p.velocity_at(0.5), [0.0; 3]);
        assert_eq!(p.velocity_at(1.0), [1.0, 0.0, 0.0]);
        assert_eq!(p.velocity_at(2.0), [0.0, 1.0, 0.0]);
        assert_eq!(p.velocity_at(4.0), [0.0; 3]);
        assert_eq!(p.breaks_between(1.0, 4.0).collect::<Vec<_>>(), vec![2.0]);
        assert_eq!(p.breaks_between(0.0, 5.0).collect::<Vec<_>>(), vec![1.0, 2.0, 4.0]);
        let v = ObstacleMotion::Velocity([0.5, 0.0, -1.0]);
        assert_eq!(v.offset_at(2.0), [1.0, 0.0, -2.0]);
        assert_eq!(v.breaks_between(0.0, 10.0).count(), 0);
        assert!(
            ObstacleMotion::Fixed.is_fixed()
                && !v.is_fixed()
                && ObstacleMotion::Velocity([0.0; 3]).is_fixed()
        );
    }

    #[test]
    fn the_deviation_from_a_chord_is_the_largest_at_the_knots() {
        let p = path();
        // Over [1, 3]: the chord from (0,0,0) to (1,1,0); the knot at 2 is (1,0,0), half-way.
        let expected = ((0.5f64).powi(2) + (0.5f64).powi(2)).sqrt();
        assert!((p.deviation_from_chord(1.0, 3.0) - expected).abs() < 1e-15);
        assert_eq!(p.deviation_from_chord(2.5, 3.5), 0.0);
        assert_eq!(ObstacleMotion::Velocity([1.0, 0.0, 0.0]).deviation_from_chord(0.0, 9.0), 0.0);
        // Dense check: no point of the motion is further from the chord than that.
        for k in 0..=1000 {
            let t = 1.0 + 2.0 * k as f64 / 1000.0;
            let (o, s) = (p.offset_at(t), (t - 1.0) / 2.0);
            let gap = ((o[0] - s).powi(2) + (o[1] - s).powi(2)).sqrt();
            assert!(gap <= expected + 1e-12, "{t}: {gap}");
        }
    }

    #[test]
    fn seen_from_a_later_time_the_motion_is_the_same() {
        for motion in [path(), ObstacleMotion::Velocity([0.3, -0.2, 0.1]), ObstacleMotion::Fixed] {
            for origin in [0.0, 0.5, 1.0, 1.7, 2.0, 3.2, 5.0] {
                let (here, later) = motion.from_time(origin);
                later.validate().unwrap();
                for t in [0.0, 0.1, 0.3, 1.0, 2.4, 6.0] {
                    let (a, b) = (motion.offset_at(origin + t), later.offset_at(t));
                    for d in 0..3 {
                        assert!((a[d] - (here[d] + b[d])).abs() < 1e-12, "{motion:?} from {origin} at {t}");
                    }
                }
            }
        }
    }

    #[test]
    fn bad_motions_name_their_field() {
        let field = |m: ObstacleMotion| m.validate().unwrap_err().field;
        assert_eq!(field(ObstacleMotion::Velocity([0.0, f64::NAN, 0.0])), "velocity[1]");
        assert_eq!(field(ObstacleMotion::Velocity([2e3, 0.0, 0.0])), "velocity[0]");
        assert_eq!(field(ObstacleMotion::Path(vec![])), "path");
        let knot = |time: f64, x: f64| MotionKnot { time, offset: [x, 0.0, 0.0] };
        assert_eq!(field(ObstacleMotion::Path(vec![knot(1.0, 0.0), knot(1.0, 1.0)])), "path[1].time");
        assert_eq!(field(ObstacleMotion::Path(vec![knot(-1.0, 0.0)])), "path[0].time");
        assert_eq!(
            field(ObstacleMotion::Path(vec![knot(0.0, 0.0), knot(2.0, f64::INFINITY)])),
            "path[1].offset[0]"
        );
    }
}
