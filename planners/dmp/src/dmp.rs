//! Discrete dynamic movement primitives (paper eqs. 10-13), one per DoF, sharing a phase.
//!
//! τ ż = K (g − y) − D z + (g − y₀) f(x) + φ,  τ ẏ = z,  τ ẋ = −α x,  D = 2√K,
//! with τ the movement duration and φ the obstacle coupling (positions only).

use humotion_basis::{CubicSpline, Recording};
use humotion_geometry::ObstacleSet;
use nalgebra::{DMatrix, DVector};

use crate::basis::PhaseBasis;
use crate::coupling::{Field, PreparedField};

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
    /// `duration` at about `step` seconds with the chosen [`Integrator`], with the obstacle
    /// coupling on the first three DoFs when `field` is given, writing the states at the
    /// integration instants into `out`.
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
        for values in [&mut out.y, &mut out.yd, &mut out.ydd] {
            values.reserve((steps + 1) * dofs);
        }
        // The canonical system is linear and decoupled, x(t) = exp(−α t / τ), so the forcing
        // term is a function of time alone: tabulate it at the RK4 stage times (every half
        // step) once, instead of evaluating the basis four times per step.
        let scale: [f64; 6] = std::array::from_fn(|dof| {
            if dof < dofs && self.scaled[dof] { rollout.goal[dof] - rollout.start[dof] } else { 1.0 }
        });
        // The phase at half step m is x = exp(−α m / (2 steps)) whatever the duration, so the
        // unscaled forcing table depends on the step count alone: keep it between rollouts.
        if out.forcing_key != (steps, dofs) {
            out.forcing.clear();
            out.forcing.resize((2 * steps + 1) * dofs, 0.0);
            for half in 0..=2 * steps {
                let x = (-self.gains.alpha * half as f64 / (2 * steps) as f64).exp();
                self.basis.forcing_many(
                    x,
                    &self.weights[..dofs],
                    &mut out.forcing[half * dofs..(half + 1) * dofs],
                );
            }
            out.forcing_key = (steps, dofs);
        }
        // State: [y_0..y_5, z_0..z_5] with z = τ ẏ (fixed size: no allocation, unrolled).
        let mut state = [0.0; 12];
        for d in 0..dofs {
            state[d] = rollout.start[d];
            state[6 + d] = tau * rollout.start_velocity[d];
        }
        let spheres = rollout.field.map(|(field, obstacles)| field.prepare(obstacles));
        let forcing = std::mem::take(&mut out.forcing);
        let at = |half: usize| &forcing[half * dofs..(half + 1) * dofs];
        let inverse_tau = 1.0 / tau;
        let derivative = |state: &[f64; 12], forcing: &[f64]| -> [f64; 12] {
            self.derivative(rollout, spheres.as_ref(), state, forcing, &scale, inverse_tau)
        };
        let record = |state: &[f64; 12], derivative: &[f64; 12], out: &mut Integration| {
            for d in 0..dofs {
                out.y.push(state[d]);
                out.yd.push(state[6 + d] / tau);
                out.ydd.push(derivative[6 + d] / tau);
            }
        };
        if rollout.integrator == Integrator::Exact {
            let (phi, gamma0, gamma1) = propagator(self.gains.k, self.gains.d(), tau, h);
            let (k, d) = (self.gains.k, self.gains.d());
            for step in 0..=steps {
                let mut coupling = [0.0; 3];
                if let Some(field) = spheres.as_ref()
                    && dofs >= 3
                {
                    let y = [state[0], state[1], state[2]];
                    let v = [state[6] * inverse_tau, state[7] * inverse_tau, state[8] * inverse_tau];
                    field.add_coupling(y, v, &mut coupling);
                }
                let (now, next) = (at(2 * step), if step < steps { at(2 * step + 2) } else { at(2 * step) });
                for dof in 0..dofs {
                    let (y, z) = (state[dof], state[6 + dof]);
                    let push = if dof < 3 { coupling[dof] } else { 0.0 };
                    let u0 = k * rollout.goal[dof] + scale[dof] * now[dof] + push;
                    out.y.push(y);
                    out.yd.push(z * inverse_tau);
                    out.ydd.push((u0 - k * y - d * z) * inverse_tau * inverse_tau);
                    if step < steps {
                        let u1 = k * rollout.goal[dof] + scale[dof] * next[dof] + push;
                        state[dof] = phi[0][0] * y + phi[0][1] * z + gamma0[0] * u0 + gamma1[0] * (u1 - u0);
                        state[6 + dof] =
                            phi[1][0] * y + phi[1][1] * z + gamma0[1] * u0 + gamma1[1] * (u1 - u0);
                    }
                }
            }
            out.forcing = forcing;
            return;
        }
        let add =
            |a: &[f64; 12], k: &[f64; 12], f: f64| -> [f64; 12] { std::array::from_fn(|i| a[i] + f * k[i]) };
        let mut k1 = derivative(&state, at(0));
        record(&state, &k1, out);
        for step in 0..steps {
            let k2 = derivative(&add(&state, &k1, 0.5 * h), at(2 * step + 1));
            let k3 = derivative(&add(&state, &k2, 0.5 * h), at(2 * step + 1));
            let k4 = derivative(&add(&state, &k3, h), at(2 * step + 2));
            for i in 0..12 {
                state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            k1 = derivative(&state, at(2 * step + 2));
            record(&state, &k1, out);
        }
        out.forcing = forcing;
    }

    /// d/dt of the state `[y, z]` with the tabulated forcing `forcing` (already scaled).
    #[inline(always)]
    fn derivative(
        &self,
        r: &Rollout<'_>,
        field: Option<&PreparedField<'_>>,
        state: &[f64; 12],
        forcing: &[f64],
        scale: &[f64; 6],
        inverse_tau: f64,
    ) -> [f64; 12] {
        let dofs = r.dofs;
        let (k, d) = (self.gains.k, self.gains.d());
        let mut coupling = [0.0; 3];
        if let Some(field) = field
            && dofs >= 3
        {
            let y = [state[0], state[1], state[2]];
            let v = [state[6] * inverse_tau, state[7] * inverse_tau, state[8] * inverse_tau];
            field.add_coupling(y, v, &mut coupling);
        }
        let mut out = [0.0; 12];
        for dof in 0..dofs {
            let (y, z) = (state[dof], state[6 + dof]);
            let phi = if dof < 3 { coupling[dof] } else { 0.0 };
            out[dof] = z * inverse_tau;
            out[6 + dof] = (k * (r.goal[dof] - y) - d * z + scale[dof] * forcing[dof] + phi) * inverse_tau;
        }
        out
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
    /// How to integrate.
    pub integrator: Integrator,
    /// Obstacle coupling.
    pub field: Option<(&'a Field, &'a ObstacleSet)>,
}

/// Integration scheme of the transformation system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta on the whole system (four coupling evaluations per step).
    Rk4,
    /// Exact propagation of the linear spring-damper over each step (its matrix exponential),
    /// with the forcing term held linear over the step and the obstacle coupling held at its
    /// value at the step's start: one coupling evaluation per step.
    Exact,
}

/// The exact one-step propagator of the critically damped spring in τ-scaled form:
/// s(h) = Φ s(0) + Γ0 u0 + Γ1 (u1 − u0) for an input u varying linearly from u0 to u1.
fn propagator(k: f64, d: f64, tau: f64, h: f64) -> ([[f64; 2]; 2], [f64; 2], [f64; 2]) {
    // Augmented system [y, z, u, w]: ẏ = z/τ, ż = (−K y − D z + u)/τ, u̇ = w/h, ẇ = 0.
    let m = nalgebra::Matrix4::new(
        0.0,
        h / tau,
        0.0,
        0.0,
        -k * h / tau,
        -d * h / tau,
        h / tau,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
    );
    let e = m.exp();
    ([[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]], [e[(0, 2)], e[(1, 2)]], [e[(0, 3)], e[(1, 3)]])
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
    /// The unscaled forcing term at every half step, `[half step][dof]`.
    pub forcing: Vec<f64>,
    /// `(steps, dofs)` the forcing table was built for.
    pub forcing_key: (usize, usize),
}
