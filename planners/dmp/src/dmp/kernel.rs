//! The exact loop for three DoFs among still spheres (every scene of the paper's classes),
//! in AVX2 intrinsics: [`ExactStepper::steps`] operation for operation, with the state,
//! the couplings and the constants held in registers as `[x, y, z, 0]` vectors.
//!
//! The generic loop, inlined into its AVX2 build, becomes a 4.8 KB body that spills its
//! state to the stack and splits vectors into halves (`perf annotate`); the field's square
//! roots and divisions are not what it waits on. Written out, each step is a few dozen
//! vector operations. The operations and their order are the generic loop's (no FMA: Rust
//! never contracts), so the trajectories are bit-identical (tested against the portable
//! build).

use std::arch::x86_64::*;

use humotion_sdk::Sample;

use super::{ExactStepper, Integration, Tables};
use crate::coupling::{SphereField, avx2};

/// Where the kernel writes each instant's position, velocity and acceleration
/// (`[x, y, z, 0]` registers).
pub(super) trait Sink {
    /// Instants the rows hold (the step count + 1).
    fn instants(&self) -> usize;
    /// Instant `n`'s state.
    fn row(&mut self, n: usize, y: __m256d, yd: __m256d, ydd: __m256d);
}

/// The integration's rows: three DoFs each in `y`, `yd` and `ydd`.
struct Rows<'a>(&'a mut Integration);

impl Sink for Rows<'_> {
    fn instants(&self) -> usize {
        let Integration { y, yd, ydd, .. } = &*self.0;
        // Rows of three, the same count in each (else none, which the kernel refuses).
        if y.len() % 3 == 0 && yd.len() == y.len() && ydd.len() == y.len() { y.len() / 3 } else { 0 }
    }

    #[inline(always)]
    fn row(&mut self, n: usize, y: __m256d, yd: __m256d, ydd: __m256d) {
        // Three lanes as a two-lane and a one-lane store: masked stores (vmaskmovpd) are
        // microcoded on AMD Zen (about 7 cycles each on Zen 3).
        let store3 = |row: &mut [f64], value: __m256d| {
            // SAFETY: `row` is three writable f64: two are written at 0, one at 2 (AVX2 is
            // enabled in the kernel these calls are inlined into).
            unsafe {
                _mm_storeu_pd(row.as_mut_ptr(), _mm256_castpd256_pd128(value));
                _mm_store_sd(row.as_mut_ptr().add(2), _mm256_extractf128_pd::<1>(value));
            }
        };
        let rows = 3 * n..3 * n + 3;
        store3(&mut self.0.y[rows.clone()], y);
        store3(&mut self.0.yd[rows.clone()], yd);
        store3(&mut self.0.ydd[rows], ydd);
    }
}

/// Output samples at the integration instants: instant n is sample n, at n / `rate_hz`,
/// the last at `duration` ([`humotion_sdk::PlanRequest::sample_time`]), DoFs 3..6 zero.
/// Tracks whether every position is finite.
pub(super) struct Samples<'a> {
    pub(super) samples: &'a mut [Sample],
    pub(super) rate_hz: f64,
    pub(super) duration: f64,
    /// All ones in a lane where some position was not finite.
    not_finite: __m256d,
}

impl<'a> Samples<'a> {
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn new(samples: &'a mut [Sample], rate_hz: f64, duration: f64) -> Self {
        Self { samples, rate_hz, duration, not_finite: _mm256_setzero_pd() }
    }

    /// Whether every position written was finite.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn finite(&self) -> bool {
        _mm256_movemask_pd(self.not_finite) == 0
    }
}

impl Sink for Samples<'_> {
    fn instants(&self) -> usize {
        self.samples.len()
    }

    #[inline(always)]
    fn row(&mut self, n: usize, y: __m256d, yd: __m256d, ydd: __m256d) {
        let last = self.samples.len() - 1;
        let t = if n >= last { self.duration } else { n as f64 / self.rate_hz };
        let sample = &mut self.samples[n];
        // SAFETY: AVX2 is enabled in the kernel these calls are inlined into. A sample is
        // 19 contiguous f64 (t, then six positions, velocities and accelerations): each
        // vector store writes lanes [x, y, z, 0] (the fourth made +0 here) at the start of
        // its row, and the two-lane stores zero the row's last two DoFs.
        unsafe {
            let zero = _mm256_setzero_pd();
            let (y, yd) = (_mm256_blend_pd::<0b1000>(y, zero), _mm256_blend_pd::<0b1000>(yd, zero));
            let ydd = _mm256_blend_pd::<0b1000>(ydd, zero);
            let difference = _mm256_sub_pd(y, y);
            self.not_finite =
                _mm256_or_pd(self.not_finite, _mm256_cmp_pd::<_CMP_UNORD_Q>(difference, difference));
            let base = std::ptr::from_mut(sample).cast::<f64>();
            base.write(t);
            for (offset, value) in [(1, y), (7, yd), (13, ydd)] {
                _mm256_storeu_pd(base.add(offset), value);
                _mm_storeu_pd(base.add(offset + 4), _mm256_castpd256_pd128(zero));
            }
        }
    }
}

impl ExactStepper {
    /// [`ExactStepper::run`] for three DoFs among the still spheres of `field`.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn run_spheres_avx2(
        &self,
        state: [f64; 12],
        field: &SphereField<'_>,
        tables: &Tables,
        out: &mut Integration,
    ) {
        let steps = out.steps;
        // SAFETY: this function's caller guarantees AVX2, as the callee requires.
        unsafe { self.run_spheres_into(state, field, tables, steps, &mut Rows(out)) };
    }

    /// [`Self::run_spheres_avx2`] for `steps` steps into any sink: the integration's rows,
    /// or [`Samples`] (the output at the integration rate, each instant written straight
    /// into its sample, with the same values).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn run_spheres_into<S: Sink>(
        &self,
        state: [f64; 12],
        field: &SphereField<'_>,
        tables: &Tables,
        steps: usize,
        out: &mut S,
    ) {
        match field.power {
            0 => self.spheres::<0, S>(state, field, tables, steps, out),
            1 => self.spheres::<1, S>(state, field, tables, steps, out),
            _ => self.spheres::<2, S>(state, field, tables, steps, out),
        }
    }

    #[target_feature(enable = "avx2")]
    fn spheres<const POWER: u32, S: Sink>(
        &self,
        state: [f64; 12],
        field: &SphereField<'_>,
        tables: &Tables,
        steps: usize,
        out: &mut S,
    ) {
        assert!(
            tables.lanes == 4
                && tables.forcing.len() >= (2 * steps + 1) * 4
                && tables.drive_y.len() >= steps * 4
                && tables.drive_z.len() >= steps * 4
                && out.instants() == steps + 1,
            "tables and output sized for three DoFs"
        );
        let set = _mm256_set1_pd;
        let (add, sub, mul) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd);
        let xyz = |v: &[f64]| _mm256_set_pd(0.0, v[2], v[1], v[0]);
        // SAFETY: a table row is four readable lanes (the callers slice exactly four).
        let row = |values: &[f64]| unsafe { _mm256_loadu_pd(values.as_ptr()) };
        let (phi, gamma0, gamma1) = (self.phi, self.gamma0, self.gamma1);
        let inverse_tau = self.inverse_tau;
        let inverse_tau2 = set(inverse_tau * inverse_tau);
        let (k, d) = (set(self.k), set(self.d));
        let mut y = xyz(&state[..3]);
        let mut z = xyz(&state[6..9]);
        let scale = xyz(&self.scale);
        let k_goal = mul(k, xyz(&self.goal));
        let (held_y, held_z) = (mul(set(gamma0[0]), k_goal), mul(set(gamma0[1]), k_goal));
        let ramp_now = (set(gamma0[0] + gamma1[0]), set(gamma0[1] + gamma1[1]));
        let (gamma0, gamma1) = ((set(gamma0[0]), set(gamma0[1])), (set(gamma1[0]), set(gamma1[1])));
        let (phi_y, phi_z) = ((set(phi[0][0]), set(phi[0][1])), (set(phi[1][0]), set(phi[1][1])));
        let velocity_scale = set(inverse_tau);
        let forcing = |n: usize| row(&tables.forcing[8 * n..8 * n + 4]);
        let drive =
            |n: usize| (row(&tables.drive_y[4 * n..4 * n + 4]), row(&tables.drive_z[4 * n..4 * n + 4]));
        // Row n of the output: the state and its acceleration under `push` (the coupling
        // predicted for step n).
        let mut output = |n: usize, y: __m256d, z: __m256d, push: __m256d| {
            let acceleration = mul(
                sub(sub(add(add(k_goal, mul(scale, forcing(n))), push), mul(k, y)), mul(d, z)),
                inverse_tau2,
            );
            out.row(n, y, mul(z, velocity_scale), acceleration);
        };
        // Step n's linear part, known drive and the state at which its coupling is predicted
        // (`previous_push` the coupling of step n − 2).
        let prepare = |n: usize, y: __m256d, z: __m256d, previous_push: __m256d| {
            let (drive_y, drive_z) = drive(n);
            let linear_y = add(mul(phi_y.0, y), mul(phi_y.1, z));
            let linear_z = add(mul(phi_z.0, y), mul(phi_z.1, z));
            let known_y = add(held_y, mul(scale, drive_y));
            let known_z = add(held_z, mul(scale, drive_z));
            let predicted_y = add(linear_y, add(known_y, mul(gamma0.0, previous_push)));
            let predicted_z = add(linear_z, add(known_z, mul(gamma0.1, previous_push)));
            ((linear_y, linear_z), (known_y, known_z), (predicted_y, predicted_z))
        };
        // The state after a step, with the couplings of the two steps before it.
        let advance = |(linear_y, linear_z): (__m256d, __m256d),
                       (known_y, known_z): (__m256d, __m256d),
                       push: __m256d,
                       previous_push: __m256d| {
            let input_y = sub(mul(ramp_now.0, push), mul(gamma1.0, previous_push));
            let input_z = sub(mul(ramp_now.1, push), mul(gamma1.1, previous_push));
            (add(linear_y, add(known_y, input_y)), add(linear_z, add(known_z, input_z)))
        };
        let mut push = coupling::<POWER>(field, y, z, velocity_scale);
        let mut previous_push = push;
        // Step n's coupling needs the state of step n, which needs the coupling of step
        // n − 1 but not of step n − 1's own prediction: the couplings form two interleaved
        // chains (even and odd steps). Two steps at a time evaluate both chains' couplings
        // together, so that their square roots and divisions overlap. Each value is
        // computed by the same operations as one step at a time: the same bits.
        let mut n = 0;
        while n + 1 < steps {
            output(n, y, z, push);
            let (linear, known, predicted) = prepare(n, y, z, previous_push);
            let (y1, z1) = advance(linear, known, push, previous_push);
            let (linear1, known1, predicted1) = prepare(n + 1, y1, z1, push);
            let (push_n, push_n1) = coupling_pair::<POWER>(field, predicted, predicted1, velocity_scale);
            output(n + 1, y1, z1, push_n);
            (y, z) = advance(linear1, known1, push_n, push);
            (previous_push, push) = (push_n, push_n1);
            n += 2;
        }
        while n < steps {
            output(n, y, z, push);
            let (linear, known, (predicted_y, predicted_z)) = prepare(n, y, z, previous_push);
            let next_push = coupling::<POWER>(field, predicted_y, predicted_z, velocity_scale);
            (y, z) = advance(linear, known, push, previous_push);
            (previous_push, push) = (push, next_push);
            n += 1;
        }
        output(steps, y, z, push);
    }
}

/// The spheres' coupling at position `y` and τ-scaled velocity `z` (`[x, y, z, 0]`), as
/// `PreparedField::add_coupling_with` computes it: 0 + λ ‖v‖^(1−β) (0 + Σ terms), zero when
/// at rest or when no sphere pushes.
#[target_feature(enable = "avx2")]
#[inline]
fn coupling<const POWER: u32>(
    field: &SphereField<'_>,
    y: __m256d,
    z: __m256d,
    velocity_scale: __m256d,
) -> __m256d {
    let zero = _mm256_setzero_pd();
    let v = _mm256_mul_pd(z, velocity_scale);
    let speed2 = speed_squared(v);
    if speed2 == 0.0 {
        return zero;
    }
    let Some(total) = avx2::groups_in_lanes::<POWER>(field.lanes, broadcast(y), broadcast(v), field.beta)
    else {
        return zero;
    };
    scaled::<POWER>(field, speed2, total)
}

/// [`coupling`] at two states (`(y, z)` each) at once.
#[target_feature(enable = "avx2")]
#[inline]
fn coupling_pair<const POWER: u32>(
    field: &SphereField<'_>,
    (y_a, z_a): (__m256d, __m256d),
    (y_b, z_b): (__m256d, __m256d),
    velocity_scale: __m256d,
) -> (__m256d, __m256d) {
    let (v_a, v_b) = (_mm256_mul_pd(z_a, velocity_scale), _mm256_mul_pd(z_b, velocity_scale));
    let (speed2_a, speed2_b) = (speed_squared(v_a), speed_squared(v_b));
    let (total_a, total_b) = avx2::groups_in_lanes_pair::<POWER>(
        field.lanes,
        field.pair_tail,
        (broadcast(y_a), broadcast(v_a)),
        (broadcast(y_b), broadcast(v_b)),
        field.beta,
    );
    // At rest a state has no coupling, whatever its sums (computed here for its partner).
    let finish = |speed2: f64, total: Option<__m256d>| match total {
        Some(total) if speed2 != 0.0 => scaled::<POWER>(field, speed2, total),
        _ => _mm256_setzero_pd(),
    };
    (finish(speed2_a, total_a), finish(speed2_b, total_b))
}

/// ‖v‖² = (v0² + v1²) + v2², the scalar dot's order.
#[target_feature(enable = "avx2")]
#[inline]
fn speed_squared(v: __m256d) -> f64 {
    let squares = _mm256_mul_pd(v, v);
    let low = _mm256_castpd256_pd128(squares);
    _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(low, _mm_unpackhi_pd(low, low)), _mm256_extractf128_pd::<1>(squares)))
}

/// Each axis of `v` in every lane.
#[target_feature(enable = "avx2")]
#[inline]
fn broadcast(v: __m256d) -> [__m256d; 3] {
    [_mm256_permute4x64_pd::<0x00>(v), _mm256_permute4x64_pd::<0x55>(v), _mm256_permute4x64_pd::<0xAA>(v)]
}

/// 0 + λ ‖v‖^(1−β) (0 + total), for ‖v‖² = `speed2` > 0.
#[target_feature(enable = "avx2")]
#[inline]
fn scaled<const POWER: u32>(field: &SphereField<'_>, speed2: f64, total: __m256d) -> __m256d {
    let zero = _mm256_setzero_pd();
    let factor = field.lambda
        * match POWER {
            0 => 1.0,
            1 => 1.0 / speed2.sqrt(),
            _ => 1.0 / speed2,
        };
    _mm256_add_pd(zero, _mm256_mul_pd(_mm256_set1_pd(factor), _mm256_add_pd(zero, total)))
}

#[cfg(test)]
mod tests {
    use std::arch::x86_64::*;

    use humotion_sdk::Sample;

    use super::{Samples, Sink};

    #[test]
    fn the_sample_sink_writes_whole_samples_and_notices_a_position_that_is_not_finite() {
        if !super::super::has_avx2() {
            eprintln!("SKIPPED: this CPU has no AVX2, which the sink's kernel needs");
            return;
        }
        let old = Sample { t: 9.0, position: [9.0; 6], velocity: [9.0; 6], acceleration: [9.0; 6] };
        let mut samples = vec![old; 3];
        // The fourth lane is not zero here: the sink must write +0 there, as the copy of
        // three-DoF states does.
        // SAFETY (every block below): the CPU has AVX2 (checked above).
        let row = |a: f64, b: f64, c: f64| unsafe { _mm256_set_pd(-5.0, c, b, a) };
        let zero = row(0.0, 0.0, 0.0);
        unsafe {
            let mut sink = Samples::new(&mut samples, 1000.0, 0.0025);
            sink.row(0, row(1.0, 2.0, 3.0), row(4.0, 5.0, 6.0), row(7.0, 8.0, 9.5));
            assert!(sink.finite());
            sink.row(2, row(1.0, f64::INFINITY, 3.0), zero, zero);
            assert!(!sink.finite(), "an infinite position");
        }
        let first = Sample {
            t: 0.0,
            position: [1.0, 2.0, 3.0, 0.0, 0.0, 0.0],
            velocity: [4.0, 5.0, 6.0, 0.0, 0.0, 0.0],
            acceleration: [7.0, 8.0, 9.5, 0.0, 0.0, 0.0],
        };
        assert_eq!(samples[0], first);
        assert!(
            [samples[0].position, samples[0].velocity, samples[0].acceleration]
                .iter()
                .all(|row| row[3..].iter().all(|v| v.to_bits() == 0))
        );
        assert_eq!(samples[1], old, "the sample between is untouched");
        // The last sample is at the duration.
        assert_eq!((samples[2].t, samples[2].position), (0.0025, [1.0, f64::INFINITY, 3.0, 0.0, 0.0, 0.0]));
        let mut one = vec![old];
        unsafe {
            let mut sink = Samples::new(&mut one, 1000.0, 0.0);
            sink.row(0, row(f64::NAN, 0.0, 0.0), zero, zero);
            assert!(!sink.finite(), "a NaN position");
        }
    }
}
