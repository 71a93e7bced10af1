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
        // SAFETY (both): a table row is four readable lanes; `chunks_exact` gives exactly four.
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
        let first_three = _mm256_set_epi64x(0, -1, -1, -1);
        let mut push = coupling::<POWER>(field, y, z, velocity_scale);
        let mut previous_push = push;
        let forcing = tables.forcing.chunks_exact(4).step_by(2);
        let drive = tables.drive_y.chunks_exact(4).zip(tables.drive_z.chunks_exact(4)).map(Some);
        let outputs = out
            .y
            .chunks_exact_mut(DOFS)
            .zip(out.yd.chunks_exact_mut(DOFS))
            .zip(out.ydd.chunks_exact_mut(DOFS));
        for (((y_out, yd_out), ydd_out), (f, drive)) in
            outputs.zip(forcing.zip(drive.chain(std::iter::once(None))))
        {
            let acceleration =
                mul(sub(sub(add(add(k_goal, mul(scale, row(f))), push), mul(k, y)), mul(d, z)), inverse_tau2);
            // SAFETY: each output row is three writable f64 and the mask stores three lanes.
            unsafe {
                _mm256_maskstore_pd(y_out.as_mut_ptr(), first_three, y);
                _mm256_maskstore_pd(yd_out.as_mut_ptr(), first_three, mul(z, velocity_scale));
                _mm256_maskstore_pd(ydd_out.as_mut_ptr(), first_three, acceleration);
            }
            let Some((drive_y, drive_z)) = drive else { break };
            let linear_y = add(mul(phi_y.0, y), mul(phi_y.1, z));
            let linear_z = add(mul(phi_z.0, y), mul(phi_z.1, z));
            let known_y = add(held_y, mul(scale, row(drive_y)));
            let known_z = add(held_z, mul(scale, row(drive_z)));
            let predicted_y = add(linear_y, add(known_y, mul(gamma0.0, previous_push)));
            let predicted_z = add(linear_z, add(known_z, mul(gamma0.1, previous_push)));
            let next_push = coupling::<POWER>(field, predicted_y, predicted_z, velocity_scale);
            let input_y = sub(mul(ramp_now.0, push), mul(gamma1.0, previous_push));
            let input_z = sub(mul(ramp_now.1, push), mul(gamma1.1, previous_push));
            y = add(linear_y, add(known_y, input_y));
            z = add(linear_z, add(known_z, input_z));
            (previous_push, push) = (push, next_push);
        }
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
    // ‖v‖² = (v0² + v1²) + v2², the scalar dot's order.
    let squares = _mm256_mul_pd(v, v);
    let low = _mm256_castpd256_pd128(squares);
    let speed2 = _mm_cvtsd_f64(_mm_add_sd(
        _mm_add_sd(low, _mm_unpackhi_pd(low, low)),
        _mm256_extractf128_pd::<1>(squares),
    ));
    if speed2 == 0.0 {
        return zero;
    }
    let broadcast = |v: __m256d| {
        [_mm256_permute4x64_pd::<0x00>(v), _mm256_permute4x64_pd::<0x55>(v), _mm256_permute4x64_pd::<0xAA>(v)]
    };
    let Some(total) = avx2::groups_in_lanes::<POWER>(field.lanes, broadcast(y), broadcast(v), field.beta)
    else {
        return zero;
    };
    let factor = field.lambda
        * match POWER {
            0 => 1.0,
            1 => 1.0 / speed2.sqrt(),
            _ => 1.0 / speed2,
        };
    _mm256_add_pd(zero, _mm256_mul_pd(_mm256_set1_pd(factor), _mm256_add_pd(zero, total)))
}
