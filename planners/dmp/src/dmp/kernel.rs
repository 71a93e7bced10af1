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

use super::{ExactStepper, Integration, Tables};
use crate::coupling::{SphereField, avx2};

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
        match field.power {
            0 => self.spheres::<0>(state, field, tables, out),
            1 => self.spheres::<1>(state, field, tables, out),
            _ => self.spheres::<2>(state, field, tables, out),
        }
    }

    #[target_feature(enable = "avx2")]
    fn spheres<const POWER: u32>(
        &self,
        state: [f64; 12],
        field: &SphereField<'_>,
        tables: &Tables,
        out: &mut Integration,
    ) {
        const DOFS: usize = 3;
        let steps = out.steps;
        assert!(
            tables.lanes == 4
                && tables.forcing.len() >= (2 * steps + 1) * 4
                && tables.drive_y.len() >= steps * 4
                && tables.drive_z.len() >= steps * 4
                && [&out.y, &out.yd, &out.ydd].iter().all(|v| v.len() == (steps + 1) * DOFS),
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
        // predicted for step n). Three lanes as a two-lane and a one-lane store: masked
        // stores (vmaskmovpd) are microcoded on AMD Zen (about 7 cycles each on Zen 3).
        let mut output = |n: usize, y: __m256d, z: __m256d, push: __m256d| {
            let acceleration = mul(
                sub(sub(add(add(k_goal, mul(scale, forcing(n))), push), mul(k, y)), mul(d, z)),
                inverse_tau2,
            );
            let rows = 3 * n..3 * n + 3;
            let store3 = |row: &mut [f64], value: __m256d| {
                // SAFETY: `row` is three writable f64: two are written at 0, one at 2.
                unsafe {
                    _mm_storeu_pd(row.as_mut_ptr(), _mm256_castpd256_pd128(value));
                    _mm_store_sd(row.as_mut_ptr().add(2), _mm256_extractf128_pd::<1>(value));
                }
            };
            store3(&mut out.y[rows.clone()], y);
            store3(&mut out.yd[rows.clone()], mul(z, velocity_scale));
            store3(&mut out.ydd[rows], acceleration);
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
