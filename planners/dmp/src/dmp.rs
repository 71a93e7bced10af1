//! Discrete dynamic movement primitives (paper eqs. 10-13), one per DoF, sharing a phase.
//!
//! τ ż = K (g − y) − D z + (g − y₀) f(x) + φ,  τ ẏ = z,  τ ẋ = −α x,  D = 2√K,
//! with τ the movement duration and φ the obstacle coupling (positions only).

use humotion_basis::{CubicSpline, Recording};
use humotion_geometry::ObstacleSet;
use nalgebra::{DMatrix, DVector};

use crate::basis::PhaseBasis;
use crate::coupling::Field;

/// Start–goal distances below this count as "no displacement": the forcing term is then
/// learned and applied without the (g − y₀) scaling, which would divide by zero.
const MIN_SPAN: f64 = 1e-6;

/// Gains of the transformation and canonical systems.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Spring K.
    pub k: f64,
    /// Phase rate α.
    pub alpha: f64,
}

impl Gains {
    /// Damping D = 2√K (critical damping).
    pub fn d(&self) -> f64 {
        2.0 * self.k.sqrt()
    }
}

/// A demonstration: per DoF, positions, velocities and accelerations on a time grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Times (s), from 0.
    pub t: Vec<f64>,
    /// `[dof][k]` positions.
    pub y: Vec<Vec<f64>>,
    /// `[dof][k]` velocities.
    pub yd: Vec<Vec<f64>>,
    /// `[dof][k]` accelerations.
    pub ydd: Vec<Vec<f64>>,
}

impl Demonstration {
    /// Derives velocities and accelerations from positions: each DoF is resampled onto a
    /// uniform grid of `points` and interpolated by a not-a-knot cubic spline, whose exact
    /// derivatives are used (robust to uneven time stamps; no finite-difference noise
    /// amplification beyond the data's own).
    pub fn from_positions(recording: &Recording, points: usize) -> Result<Self, String> {
        let duration = recording.t[recording.t.len() - 1] - recording.t[0];
        if duration.is_nan() || duration <= 0.0 {
            return Err("the demonstration has zero duration".into());
        }
        let resampled = recording.resample_normalised(points);
        let t: Vec<f64> = (0..points).map(|k| duration * k as f64 / (points - 1) as f64).collect();
        let (mut y, mut yd, mut ydd) = (Vec::new(), Vec::new(), Vec::new());
        for values in resampled {
            let spline = CubicSpline::not_a_knot(&values)?;
            let (mut p, mut v, mut a) =
                (Vec::with_capacity(points), Vec::with_capacity(points), Vec::with_capacity(points));
            for k in 0..points {
                let [value, d1, d2] = spline.evaluate(k as f64 / (points - 1) as f64);
                p.push(value);
                v.push(d1 / duration);
                a.push(d2 / (duration * duration));
            }
            y.push(p);
            yd.push(v);
            ydd.push(a);
        }
        Ok(Self { t, y, yd, ydd })
    }

    /// Duration (s).
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Number of DoFs.
    pub fn dof_count(&self) -> usize {
        self.y.len()
    }
}

/// A learned DMP for every DoF of a demonstration.
#[derive(Debug, Clone)]
pub struct Dmp {
    gains: Gains,
    basis: PhaseBasis,
    /// `[dof][i]` forcing weights.
    weights: Vec<Vec<f64>>,
    /// Whether each DoF's forcing term is scaled by (g − y₀).
    scaled: Vec<bool>,
}

impl Dmp {
    /// Fits the forcing weights of every DoF to `demo` by least squares.
    pub fn learn(demo: &Demonstration, gains: Gains, basis: PhaseBasis) -> Result<Self, String> {
        let tau = demo.duration();
        let (k, d) = (gains.k, gains.d());
        let rows = demo.t.len();
        let mut psi = DMatrix::zeros(rows, basis.len());
        let mut row = vec![0.0; basis.len()];
        for (r, t) in demo.t.iter().enumerate() {
            basis.normalised((-gains.alpha * t / tau).exp(), &mut row);
            for (c, v) in row.iter().enumerate() {
                psi[(r, c)] = *v;
            }
        }
        let svd = psi.clone().svd(true, true);
        let mut weights = Vec::with_capacity(demo.dof_count());
        let mut scaled = Vec::with_capacity(demo.dof_count());
        for dof in 0..demo.dof_count() {
            let (y, yd, ydd) = (&demo.y[dof], &demo.yd[dof], &demo.ydd[dof]);
            let (y0, g) = (y[0], y[rows - 1]);
            let span = g - y0;
            let is_scaled = span.abs() > MIN_SPAN;
            let target = DVector::from_fn(rows, |r, _| {
                let f = tau * tau * ydd[r] - k * (g - y[r]) + d * tau * yd[r];
                if is_scaled { f / span } else { f }
            });
            let w = svd.solve(&target, 1e-12).map_err(|e| format!("least squares failed: {e}"))?;
            weights.push(w.iter().copied().collect());
            scaled.push(is_scaled);
        }
        Ok(Self { gains, basis, weights, scaled })
    }

    /// Number of DoFs.
    pub fn dof_count(&self) -> usize {
        self.weights.len()
    }

    /// Integrates from `start` (positions and velocities of `dofs` DoFs) towards `goal` over
    /// `duration` with RK4 at about `step` seconds, with the obstacle coupling on the first
    /// three DoFs when `field` is given. Returns the states at the integration instants.
    pub fn rollout(&self, rollout: &Rollout<'_>, out: &mut Integration) {
        let dofs = rollout.dofs;
        let steps = ((rollout.duration / rollout.step).ceil() as usize).max(1);
        let h = rollout.duration / steps as f64;
        let tau = rollout.duration;
        out.h = h;
        out.steps = steps;
        out.y.clear();
        out.yd.clear();
        out.ydd.clear();
        // State: [x, y_0..y_n, z_0..z_n] with z = τ ẏ.
        let mut state = vec![0.0; 1 + 2 * dofs];
        state[0] = 1.0;
        for d in 0..dofs {
            state[1 + d] = rollout.start[d];
            state[1 + dofs + d] = tau * rollout.start_velocity[d];
        }
        let mut scratch = vec![0.0; self.basis.len()];
        let mut k1 = vec![0.0; state.len()];
        let (mut k2, mut k3, mut k4, mut tmp) = (k1.clone(), k1.clone(), k1.clone(), k1.clone());
        let record = |state: &[f64], derivative: &[f64], out: &mut Integration| {
            for d in 0..dofs {
                out.y.push(state[1 + d]);
                out.yd.push(state[1 + dofs + d] / tau);
                out.ydd.push(derivative[1 + dofs + d] / tau);
            }
        };
        self.derivative(rollout, &state, &mut k1, &mut scratch);
        record(&state, &k1, out);
        for _ in 0..steps {
            for (t, (s, k)) in tmp.iter_mut().zip(state.iter().zip(&k1)) {
                *t = s + 0.5 * h * k;
            }
            self.derivative(rollout, &tmp, &mut k2, &mut scratch);
            for (t, (s, k)) in tmp.iter_mut().zip(state.iter().zip(&k2)) {
                *t = s + 0.5 * h * k;
            }
            self.derivative(rollout, &tmp, &mut k3, &mut scratch);
            for (t, (s, k)) in tmp.iter_mut().zip(state.iter().zip(&k3)) {
                *t = s + h * k;
            }
            self.derivative(rollout, &tmp, &mut k4, &mut scratch);
            for i in 0..state.len() {
                state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            self.derivative(rollout, &state, &mut k1, &mut scratch);
            record(&state, &k1, out);
        }
    }

    fn derivative(&self, r: &Rollout<'_>, state: &[f64], out: &mut [f64], scratch: &mut [f64]) {
        let dofs = r.dofs;
        let tau = r.duration;
        let x = state[0];
        let (k, d) = (self.gains.k, self.gains.d());
        out[0] = -self.gains.alpha * x / tau;
        self.basis.normalised(x, scratch);
        let mut coupling = [0.0; 3];
        if let Some((field, obstacles)) = r.field
            && dofs >= 3
        {
            let y = [state[1], state[2], state[3]];
            let v = [state[1 + dofs] / tau, state[2 + dofs] / tau, state[3 + dofs] / tau];
            field.add_coupling(obstacles, y, v, &mut coupling);
        }
        for dof in 0..dofs {
            let (y, z) = (state[1 + dof], state[1 + dofs + dof]);
            let f: f64 = scratch.iter().zip(&self.weights[dof]).map(|(p, w)| p * w).sum();
            let span = r.goal[dof] - r.start[dof];
            let forcing = if self.scaled[dof] { span * f } else { f };
            let phi = if dof < 3 { coupling[dof] } else { 0.0 };
            out[1 + dof] = z / tau;
            out[1 + dofs + dof] = (k * (r.goal[dof] - y) - d * z + forcing + phi) / tau;
        }
    }
}

/// What to roll out.
#[derive(Debug, Clone, Copy)]
pub struct Rollout<'a> {
    /// Number of DoFs (≤ the DMP's).
    pub dofs: usize,
    /// Start positions.
    pub start: &'a [f64],
    /// Start velocities.
    pub start_velocity: &'a [f64],
    /// Goal positions.
    pub goal: &'a [f64],
    /// Duration τ (s).
    pub duration: f64,
    /// Requested integration step (s).
    pub step: f64,
    /// Obstacle coupling.
    pub field: Option<(&'a Field, &'a ObstacleSet)>,
}

/// States at the integration instants, `[step][dof]` flattened.
#[derive(Debug, Clone, Default)]
pub struct Integration {
    /// Actual step (s).
    pub h: f64,
    /// Number of steps.
    pub steps: usize,
    /// Positions.
    pub y: Vec<f64>,
    /// Velocities.
    pub yd: Vec<f64>,
    /// Accelerations.
    pub ydd: Vec<f64>,
}
