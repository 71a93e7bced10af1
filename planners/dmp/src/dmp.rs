//! Discrete dynamic movement primitives (paper eqs. 10-13), one per DoF, sharing a phase.
//!
//! τ ż = K (g − y) − D z + (g − y₀) f(x) + φ,  τ ẏ = z,  τ ẋ = −α x,  D = 2√K,
//! with τ the movement duration and φ the obstacle coupling (positions only).

use humotion_basis::{CubicSpline, Recording};
use humotion_geometry::ObstacleSet;
use humotion_sdk::ObstacleMotion;
use nalgebra::{DMatrix, DVector};

use crate::basis::PhaseBasis;
use crate::coupling::{Field, PreparedField};

#[cfg(target_arch = "x86_64")]
mod kernel;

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
    /// Identifies the learned weights in [`Integration`]'s cache.
    id: u64,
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
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(Self { id, gains, basis, weights, scaled })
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
        self.rollout_with(rollout, out, Build::Best);
    }

    /// [`Self::rollout`] with the output samples at the integration instants written by
    /// the AVX2 sphere kernel as it goes (three DoFs among still spheres, the exact
    /// integrator, `samples` one per instant at `rate_hz` = 1 / step): the same values as
    /// the states copied afterwards, without a second pass over 5000 states. Returns whether
    /// every position was finite when it wrote them (`out` then holds no rows: the samples
    /// are the states), `None` when it did not (then the states are in `out` as
    /// [`Self::rollout`] leaves them, and `samples` is untouched).
    pub fn rollout_into_samples(
        &self,
        rollout: &Rollout<'_>,
        out: &mut Integration,
        samples: &mut [humotion_sdk::Sample],
        rate_hz: f64,
    ) -> Option<bool> {
        self.rollout_inner(rollout, out, Build::Best, &mut Some((samples, rate_hz)))
    }

    /// [`Self::rollout`] with a chosen build of the loops (tests compare them).
    fn rollout_with(&self, rollout: &Rollout<'_>, out: &mut Integration, build: Build) {
        self.rollout_inner(rollout, out, build, &mut None);
    }

    /// The rollout, straight into `direct`'s samples where the sphere kernel runs at their
    /// rate ([`Self::rollout_into_samples`]).
    fn rollout_inner(
        &self,
        rollout: &Rollout<'_>,
        out: &mut Integration,
        build: Build,
        direct: &mut Option<(&mut [humotion_sdk::Sample], f64)>,
    ) -> Option<bool> {
        #[cfg(not(target_arch = "x86_64"))]
        let _ = direct;
        let simd = build != Build::Portable;
        let dofs = rollout.dofs;
        let steps = ((rollout.duration / rollout.step).ceil() as usize).max(1);
        let h = rollout.duration / steps as f64;
        let tau = rollout.duration;
        out.h = h;
        out.steps = steps;
        // The canonical system is linear and decoupled, x(t) = exp(−α t / τ), so the forcing
        // term is a function of time alone: tabulate it at the RK4 stage times (every half
        // step) once, instead of evaluating the basis four times per step.
        let scale: [f64; 6] = std::array::from_fn(|dof| {
            if dof < dofs && self.scaled[dof] { rollout.goal[dof] - rollout.start[dof] } else { 1.0 }
        });
        // The phase at half step m is x = exp(−α m / (2 steps)) whatever the duration, and the
        // exact propagator depends on h/τ = 1/steps alone, so the unscaled tables depend on
        // the step count (and the DMP) only: keep them between rollouts.
        let key = (self.id, steps, dofs);
        if out.tables.key != key {
            out.tables = self.tables(steps, dofs);
        }
        // State: [y_0..y_5, z_0..z_5] with z = τ ẏ (fixed size: no allocation, unrolled).
        let mut state = [0.0; 12];
        for d in 0..dofs {
            state[d] = rollout.start[d];
            state[6 + d] = tau * rollout.start_velocity[d];
        }
        let spheres = rollout.field.map(|(field, obstacles)| {
            let prepared = field.prepare(obstacles);
            match rollout.moving {
                Some((moving, motions)) => prepared.with_moving(moving, motions),
                None => prepared,
            }
        });
        let tables = std::mem::take(&mut out.tables);
        let forcing = &tables.forcing;
        let inverse_tau = 1.0 / tau;
        if rollout.integrator == Integrator::Exact {
            let stepper = ExactStepper {
                h,
                phi: tables.phi,
                gamma0: tables.gamma0,
                gamma1: tables.gamma1,
                k: self.gains.k,
                d: self.gains.d(),
                inverse_tau,
                goal: std::array::from_fn(|dof| if dof < dofs { rollout.goal[dof] } else { 0.0 }),
                scale,
            };
            let coupled = spheres.as_ref().filter(|_| dofs >= 3);
            #[cfg(target_arch = "x86_64")]
            if let Some((samples, rate_hz)) = direct.as_mut()
                && build == Build::Best
                && has_avx2()
                && dofs == 3
                && samples.len() == steps + 1
                && (h * *rate_hz - 1.0).abs() < 1e-9
                && let Some(field) = coupled.and_then(PreparedField::spheres_only)
            {
                // SAFETY: the CPU supports AVX2 (checked just above).
                let finite = unsafe {
                    let mut sink = kernel::Samples::new(samples, *rate_hz, rollout.duration);
                    stepper.run_spheres_into(state, &field, &tables, steps, &mut sink);
                    sink.finite()
                };
                out.tables = tables;
                // No rows of an earlier rollout left beside this one's step count.
                for values in [&mut out.y, &mut out.yd, &mut out.ydd] {
                    values.clear();
                }
                return Some(finite);
            }
            // Every entry is overwritten: resizing fills only what grows.
            for values in [&mut out.y, &mut out.yd, &mut out.ydd] {
                values.resize((steps + 1) * dofs, 0.0);
            }
            match build {
                Build::Best => stepper.run(state, coupled, &tables, dofs, out),
                #[cfg(target_arch = "x86_64")]
                // SAFETY: only requested (by the tests) where the CPU has AVX2.
                Build::Avx2 if has_avx2() => unsafe { stepper.run_avx2(state, coupled, &tables, dofs, out) },
                _ => stepper.run_any::<false>(state, coupled, &tables, dofs, out),
            }
            out.tables = tables;
            return None;
        }
        let field = spheres.as_ref();
        #[cfg(target_arch = "x86_64")]
        if simd && has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { self.rk4_avx2(rollout, field, forcing, tables.lanes, &scale, state, out) };
            out.tables = tables;
            return None;
        }
        self.rk4::<false>(rollout, field, forcing, tables.lanes, &scale, state, out);
        out.tables = tables;
        None
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn rk4_avx2(
        &self,
        rollout: &Rollout<'_>,
        field: Option<&PreparedField<'_>>,
        forcing: &[f64],
        lanes: usize,
        scale: &[f64; 6],
        state: [f64; 12],
        out: &mut Integration,
    ) {
        self.rk4::<true>(rollout, field, forcing, lanes, scale, state, out);
    }

    /// Classical Runge-Kutta 4 through the forcing table (`lanes` per half step).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn rk4<const AVX2: bool>(
        &self,
        rollout: &Rollout<'_>,
        field: Option<&PreparedField<'_>>,
        forcing: &[f64],
        lanes: usize,
        scale: &[f64; 6],
        mut state: [f64; 12],
        out: &mut Integration,
    ) {
        let (dofs, steps, h, tau) = (rollout.dofs, out.steps, out.h, rollout.duration);
        let inverse_tau = 1.0 / tau;
        for values in [&mut out.y, &mut out.yd, &mut out.ydd] {
            values.clear();
            values.reserve((steps + 1) * dofs);
        }
        // No closures here: they would not inherit the AVX2 build and stay out-of-line calls.
        let (y, v) = (rollout, field);
        let mut k1 = self.derivative::<AVX2>(y, v, 0.0, &state, &forcing[..dofs], scale, inverse_tau);
        record(&state, &k1, dofs, tau, out);
        for step in 0..steps {
            let middle = &forcing[(2 * step + 1) * lanes..(2 * step + 1) * lanes + dofs];
            let end = &forcing[(2 * step + 2) * lanes..(2 * step + 2) * lanes + dofs];
            let (t_middle, t_end) = ((step as f64 + 0.5) * h, (step + 1) as f64 * h);
            let k2 = self.derivative::<AVX2>(
                y,
                v,
                t_middle,
                &advance(&state, &k1, 0.5 * h),
                middle,
                scale,
                inverse_tau,
            );
            let k3 = self.derivative::<AVX2>(
                y,
                v,
                t_middle,
                &advance(&state, &k2, 0.5 * h),
                middle,
                scale,
                inverse_tau,
            );
            let k4 = self.derivative::<AVX2>(y, v, t_end, &advance(&state, &k3, h), end, scale, inverse_tau);
            for i in 0..12 {
                state[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            k1 = self.derivative::<AVX2>(y, v, t_end, &state, end, scale, inverse_tau);
            record(&state, &k1, dofs, tau, out);
        }
    }

    /// The forcing term at every half step and the exact integrator's per-step drive for
    /// `steps` steps of `dofs` DoFs.
    fn tables(&self, steps: usize, dofs: usize) -> Tables {
        let lanes = padded_lanes(dofs);
        let mut forcing = vec![0.0; (2 * steps + 1) * lanes];
        for half in 0..=2 * steps {
            let x = (-self.gains.alpha * half as f64 / (2 * steps) as f64).exp();
            self.basis.forcing_many(
                x,
                &self.weights[..dofs],
                &mut forcing[half * lanes..half * lanes + dofs],
            );
        }
        // τ = 1 and h = 1/steps: the propagator depends on h/τ only.
        let (phi, gamma0, gamma1) = propagator(self.gains.k, self.gains.d(), 1.0, 1.0 / steps as f64);
        let (mut drive_y, mut drive_z) = (vec![0.0; steps * lanes], vec![0.0; steps * lanes]);
        for step in 0..steps {
            for dof in 0..dofs {
                let (f0, f1) = (forcing[2 * step * lanes + dof], forcing[(2 * step + 2) * lanes + dof]);
                drive_y[step * lanes + dof] = gamma0[0] * f0 + gamma1[0] * (f1 - f0);
                drive_z[step * lanes + dof] = gamma0[1] * f0 + gamma1[1] * (f1 - f0);
            }
        }
        Tables { key: (self.id, steps, dofs), lanes, forcing, drive_y, drive_z, phi, gamma0, gamma1 }
    }

    /// d/dt of the state `[y, z]` at time `t` with the tabulated forcing `forcing` (already
    /// scaled).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn derivative<const AVX2: bool>(
        &self,
        r: &Rollout<'_>,
        field: Option<&PreparedField<'_>>,
        t: f64,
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
            field.add_coupling_with::<AVX2>(t, y, v, &mut coupling);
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

/// `a + f k`, for the RK4 stages.
#[inline(always)]
fn advance(a: &[f64; 12], k: &[f64; 12], f: f64) -> [f64; 12] {
    std::array::from_fn(|i| a[i] + f * k[i])
}

/// Appends one RK4 instant's state to `out`.
#[inline(always)]
fn record(state: &[f64; 12], derivative: &[f64; 12], dofs: usize, tau: f64, out: &mut Integration) {
    for d in 0..dofs {
        out.y.push(state[d]);
        out.yd.push(state[6 + d] / tau);
        out.ydd.push(derivative[6 + d] / tau);
    }
}

/// Which build of the integration loops to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Build {
    /// The fastest the CPU supports.
    Best,
    /// The AVX2 build (portable where the CPU lacks AVX2).
    #[cfg_attr(not(test), allow(dead_code))]
    Avx2,
    /// No SIMD builds.
    Portable,
}

/// Whether the AVX-512 (F and VL) build of the exact loop can run here (checked once).
fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX512: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX512.get_or_init(|| {
            std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512vl")
        })
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Whether the AVX2 builds of the integration loops can run here (checked once).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *AVX2.get_or_init(|| std::arch::is_x86_feature_detected!("avx2"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The exact-propagator integration loop, with everything it needs hoisted out of it.
struct ExactStepper {
    /// The step (s).
    h: f64,
    phi: [[f64; 2]; 2],
    gamma0: [f64; 2],
    gamma1: [f64; 2],
    k: f64,
    d: f64,
    inverse_tau: f64,
    goal: [f64; 6],
    scale: [f64; 6],
}

impl ExactStepper {
    /// Steps from `state` through the tables, writing every instant's state into `out`
    /// (already sized). Dispatches to an AVX2 build of the same loop where the CPU has it
    /// (four DoFs or four spheres per register). Rust does not contract a·b + c into FMAs,
    /// so both builds give bit-identical trajectories.
    fn run(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        dofs: usize,
        out: &mut Integration,
    ) {
        #[cfg(target_arch = "x86_64")]
        if has_avx2()
            && dofs == 3
            && let Some(spheres) = field.and_then(PreparedField::spheres_only)
        {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { self.run_spheres_avx2(state, &spheres, tables, out) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            // SAFETY: the CPU supports AVX-512F and VL (checked just above).
            unsafe { self.run_avx512(state, field, tables, dofs, out) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { self.run_avx2(state, field, tables, dofs, out) };
            return;
        }
        self.run_any::<false>(state, field, tables, dofs, out);
    }

    /// The AVX2 loop compiled with AVX-512's 32 vector registers: the same operations (so
    /// the same results), without the spills of the 16-register build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl")]
    fn run_avx512(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        dofs: usize,
        out: &mut Integration,
    ) {
        self.run_any::<true>(state, field, tables, dofs, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        dofs: usize,
        out: &mut Integration,
    ) {
        self.run_any::<true>(state, field, tables, dofs, out);
    }

    /// The DoF count as a constant `N`, padded to `P` lanes so that the state lives in
    /// registers and each operation covers every DoF.
    #[inline(always)]
    fn run_any<const AVX2: bool>(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        dofs: usize,
        out: &mut Integration,
    ) {
        match dofs {
            1 => self.run_with::<1, 2, AVX2>(state, field, tables, out),
            2 => self.run_with::<2, 2, AVX2>(state, field, tables, out),
            3 => self.run_with::<3, 4, AVX2>(state, field, tables, out),
            4 => self.run_with::<4, 4, AVX2>(state, field, tables, out),
            5 => self.run_with::<5, 8, AVX2>(state, field, tables, out),
            _ => self.run_with::<6, 8, AVX2>(state, field, tables, out),
        }
    }

    /// Splits on whether there is a field, so that the free loop carries no coupling at all.
    #[inline(always)]
    fn run_with<const N: usize, const P: usize, const AVX2: bool>(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        out: &mut Integration,
    ) {
        match field {
            Some(_) => self.steps::<N, P, AVX2, true>(state, field, tables, out),
            None => self.steps::<N, P, AVX2, false>(state, None, tables, out),
        }
    }

    #[inline(always)]
    fn steps<const N: usize, const P: usize, const AVX2: bool, const FIELD: bool>(
        &self,
        state: [f64; 12],
        field: Option<&PreparedField<'_>>,
        tables: &Tables,
        out: &mut Integration,
    ) {
        let (phi, gamma0, gamma1) = (self.phi, self.gamma0, self.gamma1);
        let (k, d, inverse_tau) = (self.k, self.d, self.inverse_tau);
        let inverse_tau2 = inverse_tau * inverse_tau;
        let pad = |values: &[f64]| -> [f64; P] {
            std::array::from_fn(|dof| if dof < N { values[dof] } else { 0.0 })
        };
        let mut y = pad(&state[..6]);
        let mut z = pad(&state[6..]);
        let scale = pad(&self.scale);
        let k_goal: [f64; P] = pad(&self.goal).map(|g| k * g);
        // Over step n the input is u = K g + s f(t) + φ, f linear in t and φ held, so
        // s(n+1) = Φ s(n) + Γ0 (K g + φ) + s · drive[n] with drive = Γ0 f_n + Γ1 (f_{n+1} − f_n)
        // tabulated: per step, the state's own chain is one multiply and two adds.
        let held_goal = (k_goal.map(|kg| gamma0[0] * kg), k_goal.map(|kg| gamma0[1] * kg));
        let ramp_now = [gamma0[0] + gamma1[0], gamma0[1] + gamma1[1]];
        // The coupling of step n + 1 is evaluated at the start state of step n + 1 as step n
        // would have produced it with step n − 1's coupling: Γ0 (φ_n − φ_{n−1}) from the true
        // state, about (h/τ)²/2 · |Δφ| ≈ 1e-8 m at h = 1 ms. That makes step n + 1's coupling
        // independent of step n's, so two evaluations overlap in the pipeline instead of the
        // whole step waiting on one.
        let mut push: [f64; P] =
            if FIELD { coupling_at::<P, AVX2>(field, 0.0, &y, &z, inverse_tau) } else { [0.0; P] };
        // The time of the step's end, where the next coupling is evaluated.
        let mut next_time = self.h;
        let mut previous_push = push;
        debug_assert_eq!(tables.lanes, P);
        let row = |values: &[f64]| -> [f64; P] { std::array::from_fn(|lane| values[lane]) };
        let forcing = tables.forcing.chunks_exact(P).step_by(2);
        let drive = tables.drive_y.chunks_exact(P).zip(tables.drive_z.chunks_exact(P)).map(Some);
        let rows = out.y.chunks_exact_mut(N).zip(out.yd.chunks_exact_mut(N)).zip(out.ydd.chunks_exact_mut(N));
        for ((((y_out, yd_out), ydd_out), f), drive) in
            rows.zip(forcing).zip(drive.chain(std::iter::once(None)))
        {
            let f = row(f);
            let mut acceleration = [0.0; P];
            for dof in 0..P {
                acceleration[dof] =
                    (k_goal[dof] + scale[dof] * f[dof] + push[dof] - k * y[dof] - d * z[dof]) * inverse_tau2;
            }
            y_out.copy_from_slice(&y[..N]);
            yd_out.copy_from_slice(&z.map(|z| z * inverse_tau)[..N]);
            ydd_out.copy_from_slice(&acceleration[..N]);
            let Some((drive_y, drive_z)) = drive else { break };
            let (drive_y, drive_z) = (row(drive_y), row(drive_z));
            let mut linear = ([0.0; P], [0.0; P]);
            let mut known = ([0.0; P], [0.0; P]);
            for dof in 0..P {
                linear.0[dof] = phi[0][0] * y[dof] + phi[0][1] * z[dof];
                linear.1[dof] = phi[1][0] * y[dof] + phi[1][1] * z[dof];
                known.0[dof] = held_goal.0[dof] + scale[dof] * drive_y[dof];
                known.1[dof] = held_goal.1[dof] + scale[dof] * drive_z[dof];
            }
            let advance = |linear: &[f64; P], known: &[f64; P], gamma: f64, push: &[f64; P]| -> [f64; P] {
                std::array::from_fn(|dof| linear[dof] + (known[dof] + gamma * push[dof]))
            };
            let next_push = if FIELD {
                let predicted_y = advance(&linear.0, &known.0, gamma0[0], &previous_push);
                let predicted_z = advance(&linear.1, &known.1, gamma0[1], &previous_push);
                coupling_at::<P, AVX2>(field, next_time, &predicted_y, &predicted_z, inverse_tau)
            } else {
                [0.0; P]
            };
            if FIELD {
                // The coupling enters as a ramp from φ_n, extrapolated by φ_n − φ_{n−1} over
                // the step (second order, like Adams-Bashforth 2; holding φ_n is first order
                // and drifts 14 times further from RK4 around an obstacle).
                // Γ0 φ_n + Γ1 (φ_n − φ_{n−1}) = (Γ0 + Γ1) φ_n − Γ1 φ_{n−1}.
                let ramp = |i: usize| -> [f64; P] {
                    std::array::from_fn(|dof| ramp_now[i] * push[dof] - gamma1[i] * previous_push[dof])
                };
                let (input_y, input_z) = (ramp(0), ramp(1));
                y = std::array::from_fn(|dof| linear.0[dof] + (known.0[dof] + input_y[dof]));
                z = std::array::from_fn(|dof| linear.1[dof] + (known.1[dof] + input_z[dof]));
            } else {
                y = std::array::from_fn(|dof| linear.0[dof] + known.0[dof]);
                z = std::array::from_fn(|dof| linear.1[dof] + known.1[dof]);
            }
            (previous_push, push) = (push, next_push);
            next_time += self.h;
        }
    }
}

/// The obstacle coupling at positions `y` and τ-scaled velocities `z`, in the first three
/// of `P` lanes (a function, not a closure, so that it inlines into the AVX2 build).
#[inline(always)]
fn coupling_at<const P: usize, const AVX2: bool>(
    field: Option<&PreparedField<'_>>,
    t: f64,
    y: &[f64; P],
    z: &[f64; P],
    inverse_tau: f64,
) -> [f64; P] {
    let mut coupling = [0.0; P];
    if P >= 3
        && let Some(field) = field
    {
        let v = [z[0] * inverse_tau, z[1] * inverse_tau, z[2] * inverse_tau];
        let mut sum = [0.0; 3];
        field.add_coupling_with::<AVX2>(t, [y[0], y[1], y[2]], v, &mut sum);
        coupling[..3].copy_from_slice(&sum);
    }
    coupling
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
    /// Obstacle coupling: the field and the obstacles that stand still.
    pub field: Option<(&'a Field, &'a ObstacleSet)>,
    /// Obstacles that move (coupled only with `field`): where they are at t = 0 and their
    /// motions.
    pub moving: Option<(&'a ObstacleSet, &'a [ObstacleMotion])>,
}

/// Integration scheme of the transformation system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical fourth-order Runge-Kutta on the whole system (four coupling evaluations per step).
    Rk4,
    /// Exact propagation of the linear spring-damper over each step (its matrix exponential),
    /// with the forcing term linear over the step and the obstacle coupling a ramp from its
    /// value at the step's start, extrapolated from the previous step (second order). The
    /// coupling is evaluated at the step's start as predicted one step ahead (within ~1e-8 m
    /// at h = 1 ms, so that consecutive evaluations overlap): one evaluation per step.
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
    /// Tables kept between rollouts of the same DMP and step count.
    tables: Tables,
}

/// Lanes a row of `dofs` DoFs is padded to (matches [`ExactStepper`]'s `P`).
fn padded_lanes(dofs: usize) -> usize {
    match dofs {
        0..=2 => 2,
        3 | 4 => 4,
        _ => 8,
    }
}

/// What a rollout needs that depends on the DMP and the step count only.
#[derive(Debug, Clone, Default)]
struct Tables {
    /// `(DMP id, steps, dofs)`; id 0 is never a DMP's, so a default table is never used.
    key: (u64, usize, usize),
    /// Row stride: the DoF count padded to a register width ([`padded_lanes`]), zeros beyond.
    lanes: usize,
    /// The unscaled forcing term at every half step, `[half step][lane]`.
    forcing: Vec<f64>,
    /// `[step][lane]`: Γ0 f_n + Γ1 (f_{n+1} − f_n) for y, the exact integrator's input.
    drive_y: Vec<f64>,
    /// The same for z.
    drive_z: Vec<f64>,
    /// The exact propagator Φ.
    phi: [[f64; 2]; 2],
    /// Its response to a held input, Γ0.
    gamma0: [f64; 2],
    /// Its response to an input rising linearly over the step by one, Γ1.
    gamma1: [f64; 2],
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::BasisKind;
    use humotion_sdk::Obstacle;

    /// A DMP learnt from a smooth 2 s demonstration of `dofs` DoFs (raised cosines).
    fn smooth_dmp(dofs: usize) -> Dmp {
        let t: Vec<f64> = (0..=400).map(|k| k as f64 * 0.005).collect();
        let shape = |k: f64, scale: f64| scale * (1.0 - (std::f64::consts::PI * k / 2.0).cos()) / 2.0;
        let y: Vec<Vec<f64>> =
            (0..dofs).map(|d| t.iter().map(|&s| shape(s, 0.1 * (d as f64 + 1.0))).collect()).collect();
        let demo = Demonstration::from_positions(&Recording { t, dofs: y }, 400).unwrap();
        Dmp::learn(&demo, Gains { k: 1050.0, alpha: 4.0 }, PhaseBasis::new(BasisKind::Mollifier, 21, 4.0))
            .unwrap()
    }

    #[test]
    fn the_sphere_kernel_agrees_with_the_generic_loops_bit_for_bit() {
        // Three DoFs among spheres alone (the kernel's case) for β = 1, 2, 3 and one to six
        // spheres (full and part-filled groups of four), the hand passing close to them; the
        // best build (the kernel where the CPU has AVX2) against the generic AVX2 and
        // portable loops.
        let dmp = smooth_dmp(3);
        for count in [1, 2, 3, 5, 6] {
            let list: Vec<Obstacle> = (0..count)
                .map(|i| Obstacle::Sphere {
                    center: [
                        0.05 * i as f64 - 0.1 + 0.1 * (count == 1) as u8 as f64,
                        0.04,
                        0.02 * i as f64 + 0.1,
                    ],
                    radius: 0.03,
                })
                .collect();
            let obstacles = ObstacleSet::new(&list).unwrap();
            // An even and an odd number of steps: the kernel takes two at a time.
            for (beta, duration) in [(1.0, 1.5), (2.0, 1.5), (3.0, 1.5), (2.0, 1.501)] {
                let field = Field { lambda: 1.0, beta, clearance: 0.02 };
                assert!(field.prepare(&obstacles).spheres_only().is_some(), "the kernel's case");
                let rollout = Rollout {
                    dofs: 3,
                    start: &[-0.2, -0.1, 0.0],
                    start_velocity: &[0.0; 3],
                    goal: &[0.3, 0.2, 0.25],
                    duration,
                    step: 1e-3,
                    integrator: Integrator::Exact,
                    field: Some((&field, &obstacles)),
                    moving: None,
                };
                let (mut best, mut avx2, mut portable, mut free) = (
                    Integration::default(),
                    Integration::default(),
                    Integration::default(),
                    Integration::default(),
                );
                dmp.rollout_with(&rollout, &mut best, Build::Best);
                dmp.rollout_with(&rollout, &mut avx2, Build::Avx2);
                dmp.rollout_with(&rollout, &mut portable, Build::Portable);
                dmp.rollout_with(&Rollout { field: None, ..rollout }, &mut free, Build::Portable);
                let what = format!("{count} spheres, β = {beta}, {} steps", best.steps);
                for other in [&best, &avx2] {
                    for (a, b) in
                        [(&other.y, &portable.y), (&other.yd, &portable.yd), (&other.ydd, &portable.ydd)]
                    {
                        assert_eq!(a.len(), b.len(), "{what}");
                        assert!(a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits()), "{what}: differ");
                    }
                }
                // The field acted: the coupled rollout leaves the free one.
                let apart = best.y.iter().zip(&free.y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(apart > 1e-3, "{what}: the spheres pushed ({apart} m)");
            }
        }
    }

    #[test]
    fn the_avx512_avx2_and_portable_exact_loops_agree_bit_for_bit() {
        // A smooth 6-DoF demonstration; rollouts of 3 and 6 DoFs past six spheres and a box.
        let dmp = smooth_dmp(6);
        let mut list: Vec<Obstacle> = (0..6)
            .map(|i| Obstacle::Sphere {
                center: [0.05 * i as f64 - 0.1, 0.04, 0.02 * i as f64],
                radius: 0.03,
            })
            .collect();
        list.push(Obstacle::Box { center: [0.2, 0.1, 0.1], half_extents: [0.02; 3], rotation_rpy: [0.0; 3] });
        let obstacles = ObstacleSet::new(&list).unwrap();
        let field = Field { lambda: 1.0, beta: 2.0, clearance: 0.02 };
        for dofs in [3, 6] {
            let start = [-0.2, -0.1, 0.0, 0.1, 0.0, -0.1];
            let goal = [0.3, 0.2, 0.25, 0.4, 0.1, 0.2];
            let rollout = Rollout {
                dofs,
                start: &start[..dofs],
                start_velocity: &[0.0; 6][..dofs],
                goal: &goal[..dofs],
                duration: 1.5,
                step: 1e-3,
                integrator: Integrator::Exact,
                field: Some((&field, &obstacles)),
                moving: None,
            };
            let (mut simd, mut avx2, mut portable) =
                (Integration::default(), Integration::default(), Integration::default());
            dmp.rollout_with(&rollout, &mut simd, Build::Best);
            dmp.rollout_with(&rollout, &mut avx2, Build::Avx2);
            dmp.rollout_with(&rollout, &mut portable, Build::Portable);
            assert_eq!(simd.y.len(), (simd.steps + 1) * dofs);
            for other in [&avx2, &simd] {
                for (a, b) in
                    [(&other.y, &portable.y), (&other.yd, &portable.yd), (&other.ydd, &portable.ydd)]
                {
                    assert!(a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits()), "{dofs} DoFs differ");
                }
            }
            let moved = simd.y[simd.steps * dofs] - start[0];
            assert!(moved > 0.3, "the rollout went somewhere: {moved}");
        }
    }

    #[test]
    fn a_reused_integration_never_mixes_two_dmps_tables() {
        let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.01).collect();
        let learn = |bend: f64| {
            let y = vec![t.iter().map(|&s| s * s * (1.0 + bend * (3.0 * s).sin())).collect()];
            let demo = Demonstration::from_positions(&Recording { t: t.clone(), dofs: y }, 200).unwrap();
            Dmp::learn(&demo, Gains { k: 400.0, alpha: 4.0 }, PhaseBasis::new(BasisKind::Gaussian, 15, 4.0))
                .unwrap()
        };
        let (straight, bent) = (learn(0.0), learn(0.5));
        let rollout = Rollout {
            dofs: 1,
            start: &[0.0],
            start_velocity: &[0.0],
            goal: &[1.0],
            duration: 2.0,
            step: 1e-3,
            integrator: Integrator::Exact,
            field: None,
            moving: None,
        };
        let (mut shared, mut fresh) = (Integration::default(), Integration::default());
        straight.rollout(&rollout, &mut shared);
        bent.rollout(&rollout, &mut shared);
        bent.rollout(&rollout, &mut fresh);
        assert_eq!(shared.y, fresh.y);
        straight.rollout(&rollout, &mut fresh);
        assert_ne!(shared.y, fresh.y, "the two DMPs move differently");
    }
}
