//! A trajectory as a function of time: cubic polynomials per DoF between break times, so
//! that a consumer samples it at its own rate, or at any instant, without allocating.
//!
//! The fPC planner's plan is exactly of this form (a combination of cubic basis splines
//! per leg), so its compact form is exact; a dense rollout (the DMP's) is not.
//!
//! [`Piece`] is `#[repr(C)]`: it is also the layout of pieces across the plugin ABI
//! ([`crate::abi::HmAllocatePieces`]) and on the wire. [`Pieces`] is a checked view of any
//! slice of them (a plugin's output, a shared-memory message); [`PiecewiseCubic`] owns them.

use crate::types::{MAX_DOFS, Sample};

/// One cubic piece: from `start` to the next piece's start (the last piece to the
/// trajectory's end), DoF `d` is `c[0][d] + c[1][d] s + c[2][d] s² + c[3][d] s³` with
/// `s = t − start` (seconds) and `c` = `coefficients`: coefficient-major, so that
/// evaluating every DoF at once is one vector operation per coefficient. SI units (metres
/// or radians, per second powers); DoFs past the trajectory's count are zero. 200 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Piece {
    /// Start time (s).
    pub start: f64,
    /// `coefficients[j][d]`: the coefficient of `s^j` of DoF `d`.
    pub coefficients: [[f64; MAX_DOFS]; 4],
}

const _: () = assert!(size_of::<Piece>() == 200 && align_of::<Piece>() == 8);

/// Why pieces were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("piecewise trajectory: {0}")]
pub struct PiecewiseError(pub String);

fn check_dof_count(dof_count: usize) -> Result<(), PiecewiseError> {
    if !(1..=MAX_DOFS).contains(&dof_count) {
        return Err(PiecewiseError(format!("{dof_count} DoFs; expected 1 to {MAX_DOFS}")));
    }
    Ok(())
}

/// A checked, borrowed piecewise-cubic trajectory: at least one piece, finite
/// coefficients, start times increasing, the end after the last start, DoFs past
/// `dof_count` zero. Evaluation never fails and never allocates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pieces<'a> {
    dof_count: usize,
    end: f64,
    pieces: &'a [Piece],
}

impl<'a> Pieces<'a> {
    /// Checks `pieces` of a `dof_count`-DoF trajectory ending at `end`; the error names the
    /// first piece that breaks a rule.
    pub fn new(dof_count: usize, pieces: &'a [Piece], end: f64) -> Result<Self, PiecewiseError> {
        check_dof_count(dof_count)?;
        if pieces.is_empty() {
            return Err(PiecewiseError("no pieces".into()));
        }
        for (k, piece) in pieces.iter().enumerate() {
            let next = pieces.get(k + 1).map_or(end, |p| p.start);
            if !(piece.start.is_finite() && next.is_finite() && next > piece.start) {
                let what = if k + 1 == pieces.len() { "the end" } else { "the next piece's start" };
                return Err(PiecewiseError(format!(
                    "piece {k} starts at {} s and {what} is {next} s: start times must increase",
                    piece.start
                )));
            }
            for (j, c) in piece.coefficients.iter().enumerate() {
                if let Some(d) = c[..dof_count].iter().position(|v| !v.is_finite()) {
                    return Err(PiecewiseError(format!(
                        "piece {k}: coefficient {j} of DoF {d} is not finite"
                    )));
                }
                if let Some(d) = c[dof_count..].iter().position(|v| *v != 0.0) {
                    return Err(PiecewiseError(format!(
                        "piece {k}: coefficient {j} of DoF {} is not zero in a {dof_count}-DoF trajectory",
                        dof_count + d
                    )));
                }
            }
        }
        Ok(Self { dof_count, end, pieces })
    }

    /// A view of pieces that were checked before (by [`Pieces::new`] on the same data, as a
    /// subscriber that verified the message did), without reading them again. Evaluating
    /// pieces that break the rules gives meaningless values, never undefined behaviour;
    /// `None` when `pieces` is empty or `dof_count` is out of range.
    pub fn trusted(dof_count: usize, pieces: &'a [Piece], end: f64) -> Option<Self> {
        (!pieces.is_empty() && (1..=MAX_DOFS).contains(&dof_count)).then_some(Self { dof_count, end, pieces })
    }

    /// DoFs.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// The pieces.
    pub fn pieces(&self) -> &'a [Piece] {
        self.pieces
    }

    /// Start and end time (s).
    pub fn span(&self) -> (f64, f64) {
        (self.pieces[0].start, self.end)
    }

    /// The piece holding `t` (the first for earlier times, the last for later ones). Breaks
    /// are usually evenly spaced (one basis grid per leg): the piece is guessed from the
    /// span and corrected by a step, with a binary search when the guess is far off.
    #[inline]
    pub fn piece_at(&self, t: f64) -> usize {
        let pieces = self.pieces;
        let n = pieces.len();
        if n <= 1 {
            return 0;
        }
        let t0 = pieces[0].start;
        let guess = ((t - t0) / (self.end - t0) * n as f64).clamp(0.0, (n - 1) as f64) as usize;
        let fits = |k: usize| (k == 0 || pieces[k].start <= t) && (k + 1 == n || t < pieces[k + 1].start);
        for k in [guess, guess.saturating_sub(1), (guess + 1).min(n - 1)] {
            if fits(k) {
                return k;
            }
        }
        // The last piece starting at or before t.
        pieces.partition_point(|p| p.start <= t).saturating_sub(1)
    }

    /// Position, velocity and acceleration at `t` into `out` (its time set to `t`; DoFs past
    /// `dof_count` zero). Times outside the span are evaluated on the first or last piece
    /// (the polynomial continued).
    #[inline]
    pub fn at(&self, t: f64, out: &mut Sample) {
        let piece = &self.pieces[self.piece_at(t)];
        out.t = t;
        evaluate_piece(&piece.coefficients, t - piece.start, out);
    }

    /// Dense samples at the times of a request of `rate_hz` over the span (`i / rate_hz`
    /// from the start, the last exactly at the end; see
    /// [`crate::PlanRequest::sample_time`]) into `out`, whose length is the sample count.
    /// Walks the pieces forward, each piece's derived coefficients computed once for all
    /// its samples. On x86-64 with AVX2 and FMA the same operations run on 256-bit vectors:
    /// fused multiply-adds are rounded once on every CPU (`f64::mul_add` in the portable
    /// path), so the results are bit-identical to the portable path's and to [`Self::at`].
    pub fn sample_into(&self, rate_hz: f64, out: &mut [Sample]) {
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: AVX2 and FMA support was detected at run time.
            return unsafe { self.sample_into_avx2(rate_hz, out) };
        }
        self.sample_into_portable(rate_hz, out);
    }

    /// [`Self::sample_into`] for any CPU (and the reference the AVX2 path is tested against).
    /// Where the CPU has no fused multiply-add, `f64::mul_add` is a library call: correct,
    /// and several times slower.
    pub fn sample_into_portable(&self, rate_hz: f64, out: &mut [Sample]) {
        sample_body(self, rate_hz, out, prepare, evaluate);
    }

    /// [`Self::sample_into`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn sample_into_avx2(&self, rate_hz: f64, out: &mut [Sample]) {
        // SAFETY: AVX2 and FMA are enabled for this function, into which the body and the
        // closures are inlined.
        sample_body(
            self,
            rate_hz,
            out,
            |c| unsafe { avx2::prepare(c) },
            |p, s, sample| unsafe { avx2::evaluate(p, s, sample) },
        );
    }

    /// The largest jumps of position, velocity and acceleration over every DoF at the
    /// breaks between pieces (each piece's end value against the next one's start): zero,
    /// up to rounding, for a C² trajectory.
    pub fn largest_jumps(&self) -> [f64; 3] {
        let mut jumps = [0.0_f64; 3];
        let (mut end_of, mut start_of) = (Sample::default(), Sample::default());
        for w in self.pieces.windows(2) {
            evaluate_piece(&w[0].coefficients, w[1].start - w[0].start, &mut end_of);
            evaluate_piece(&w[1].coefficients, 0.0, &mut start_of);
            for d in 0..self.dof_count {
                jumps[0] = jumps[0].max((end_of.position[d] - start_of.position[d]).abs());
                jumps[1] = jumps[1].max((end_of.velocity[d] - start_of.velocity[d]).abs());
                jumps[2] = jumps[2].max((end_of.acceleration[d] - start_of.acceleration[d]).abs());
            }
        }
        jumps
    }
}

/// An owned piecewise-cubic trajectory, built piece by piece with [`Self::push`] (checked
/// as it grows) and evaluated through [`Self::view`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PiecewiseCubic {
    dof_count: usize,
    end: f64,
    pieces: Vec<Piece>,
}

impl PiecewiseCubic {
    /// An empty trajectory (no pieces) of `dof_count` DoFs, to fill with [`Self::push`].
    pub fn new(dof_count: usize) -> Result<Self, PiecewiseError> {
        check_dof_count(dof_count)?;
        Ok(Self { dof_count, end: 0.0, pieces: Vec::new() })
    }

    /// Empties the trajectory, keeping its memory, for `dof_count` DoFs.
    pub fn reset(&mut self, dof_count: usize) -> Result<(), PiecewiseError> {
        check_dof_count(dof_count)?;
        self.dof_count = dof_count;
        self.end = 0.0;
        self.pieces.clear();
        Ok(())
    }

    /// Appends the piece from `start` to `end` with `coefficients[d]` for DoF `d` (in
    /// `s = t − start`). Pieces must follow each other: `start` is the previous piece's end.
    pub fn push(&mut self, start: f64, end: f64, coefficients: &[[f64; 4]]) -> Result<(), PiecewiseError> {
        if coefficients.len() != self.dof_count {
            return Err(PiecewiseError(format!(
                "{} DoFs in a piece of a {}-DoF trajectory",
                coefficients.len(),
                self.dof_count
            )));
        }
        if !(start.is_finite() && end.is_finite() && end > start) {
            return Err(PiecewiseError(format!("a piece from {start} s to {end} s")));
        }
        if coefficients.iter().flatten().any(|c| !c.is_finite()) {
            return Err(PiecewiseError(format!("a coefficient of the piece at {start} s is not finite")));
        }
        if !self.pieces.is_empty() && self.end != start {
            return Err(PiecewiseError(format!(
                "a piece starting at {start} s after one ending at {} s",
                self.end
            )));
        }
        let mut piece = Piece { start, ..Piece::default() };
        for (d, c) in coefficients.iter().enumerate() {
            for j in 0..4 {
                piece.coefficients[j][d] = c[j];
            }
        }
        self.pieces.push(piece);
        self.end = end;
        Ok(())
    }

    /// DoFs.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// The pieces.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The checked view that evaluates the trajectory; `None` without pieces.
    pub fn view(&self) -> Option<Pieces<'_>> {
        // Every piece was checked by `push`.
        (!self.pieces.is_empty()).then_some(Pieces {
            dof_count: self.dof_count,
            end: self.end,
            pieces: &self.pieces,
        })
    }
}

/// The body of [`Pieces::sample_into`], with the piece preparation and evaluation of the
/// CPU it is inlined for: piece by piece, the samples whose times fall in it.
#[inline(always)]
fn sample_body<P>(
    pieces: &Pieces<'_>,
    rate_hz: f64,
    out: &mut [Sample],
    prepare: impl Fn(&[[f64; MAX_DOFS]; 4]) -> P,
    evaluate: impl Fn(&P, f64, &mut Sample),
) {
    let Some(last_index) = out.len().checked_sub(1) else { return };
    let (start, end) = pieces.span();
    let pieces = pieces.pieces;
    let last_piece = pieces.len() - 1;
    // The time of every sample but the last, which is the end itself. `i as f64` through
    // i64 is one instruction (and the same value: counts are far below 2⁶³); from usize it
    // is five.
    let time = |i: usize| start + i as i64 as f64 / rate_hz;
    let mut i = 0;
    for (k, piece) in pieces.iter().enumerate() {
        // A sample belongs to the last piece starting at or before its time (the first
        // piece for earlier times); times increase, so the pieces are walked forward.
        let next = if k == last_piece { f64::INFINITY } else { pieces[k + 1].start };
        if i == last_index || time(i) >= next {
            continue;
        }
        let prepared = prepare(&piece.coefficients);
        for sample in &mut out[i..last_index] {
            let t = time(i);
            if t >= next {
                break;
            }
            sample.t = t;
            evaluate(&prepared, t - piece.start, sample);
            i += 1;
        }
    }
    let piece = &pieces[last_piece];
    let sample = &mut out[last_index];
    sample.t = end;
    evaluate(&prepare(&piece.coefficients), end - piece.start, sample);
}

/// One piece at `s` into `out`: the vector path where the CPU has it, as
/// [`Pieces::sample_into`] does, so that single evaluations and dense samples agree bit for
/// bit.
#[inline]
fn evaluate_piece(c: &[[f64; MAX_DOFS]; 4], s: f64, out: &mut Sample) {
    #[cfg(target_arch = "x86_64")]
    if avx2::available() {
        // SAFETY: AVX2 and FMA support was detected at run time.
        return unsafe { avx2::at(c, s, out) };
    }
    evaluate(&prepare(c), s, out);
}

/// A piece's coefficients with the derived ones of the velocity and acceleration
/// (2 c₂, 3 c₃, 6 c₃), computed once per piece.
struct Prepared {
    c: [[f64; MAX_DOFS]; 4],
    twice_c2: [f64; MAX_DOFS],
    thrice_c3: [f64; MAX_DOFS],
    six_c3: [f64; MAX_DOFS],
}

#[inline(always)]
fn prepare(c: &[[f64; MAX_DOFS]; 4]) -> Prepared {
    Prepared {
        c: *c,
        twice_c2: c[2].map(|c| 2.0 * c),
        thrice_c3: c[3].map(|c| 3.0 * c),
        six_c3: c[3].map(|c| 6.0 * c),
    }
}

/// Position, velocity and acceleration of every DoF of a piece at `s` into `out`, by
/// Horner's rule in fused multiply-adds (one rounding each, the same on every CPU).
#[inline(always)]
fn evaluate(p: &Prepared, s: f64, out: &mut Sample) {
    let [c0, c1, c2, c3] = &p.c;
    for d in 0..MAX_DOFS {
        out.position[d] = c3[d].mul_add(s, c2[d]).mul_add(s, c1[d]).mul_add(s, c0[d]);
        out.velocity[d] = p.thrice_c3[d].mul_add(s, p.twice_c2[d]).mul_add(s, c1[d]);
        out.acceleration[d] = p.six_c3[d].mul_add(s, p.twice_c2[d]);
    }
}

/// [`prepare`] and [`evaluate`] on 256-bit vectors: DoFs 0..4 in one register, 4..6 in a
/// half one, with the same operations in the same order: bit-identical results.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use crate::types::{MAX_DOFS, Sample};

    /// Whether this CPU runs the vector path (detected once, then a cached load).
    #[inline]
    pub(super) fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }

    /// One coefficient row (the value of each DoF) in a full and a half register.
    #[derive(Clone, Copy)]
    pub(super) struct Row(__m256d, __m128d);

    pub(super) struct Prepared {
        c: [Row; 4],
        twice_c2: Row,
        thrice_c3: Row,
        six_c3: Row,
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn scaled(k: f64, r: Row) -> Row {
        Row(_mm256_mul_pd(_mm256_set1_pd(k), r.0), _mm_mul_pd(_mm_set1_pd(k), r.1))
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn fma(a: Row, s: (__m256d, __m128d), b: Row) -> Row {
        Row(_mm256_fmadd_pd(a.0, s.0, b.0), _mm_fmadd_pd(a.1, s.1, b.1))
    }

    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn prepare(c: &[[f64; MAX_DOFS]; 4]) -> Prepared {
        // SAFETY: each row has 6 elements; 4 are read at 0 and 2 at 4, unaligned.
        let c = c.map(|row| unsafe { Row(_mm256_loadu_pd(row.as_ptr()), _mm_loadu_pd(row.as_ptr().add(4))) });
        Prepared { c, twice_c2: scaled(2.0, c[2]), thrice_c3: scaled(3.0, c[3]), six_c3: scaled(6.0, c[3]) }
    }

    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn evaluate(p: &Prepared, s: f64, out: &mut Sample) {
        let s = (_mm256_set1_pd(s), _mm_set1_pd(s));
        let [c0, c1, c2, c3] = p.c;
        let position = fma(fma(fma(c3, s, c2), s, c1), s, c0);
        let velocity = fma(fma(p.thrice_c3, s, p.twice_c2), s, c1);
        let acceleration = fma(p.six_c3, s, p.twice_c2);
        // SAFETY: each array has 6 elements; 4 are written at 0 and 2 at 4, unaligned.
        unsafe {
            for (row, value) in [
                (&mut out.position, position),
                (&mut out.velocity, velocity),
                (&mut out.acceleration, acceleration),
            ] {
                _mm256_storeu_pd(row.as_mut_ptr(), value.0);
                _mm_storeu_pd(row.as_mut_ptr().add(4), value.1);
            }
        }
    }

    /// [`super::Pieces::at`]'s evaluation.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn at(c: &[[f64; MAX_DOFS]; 4], s: f64, out: &mut Sample) {
        // SAFETY: the caller's CPU has the features, which this function enables.
        unsafe { evaluate(&prepare(c), s, out) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x(t) = t³ − 2t on [0, 1], continued on [1, 3] by its Taylor expansion at 1.
    fn cubic() -> PiecewiseCubic {
        let mut p = PiecewiseCubic::new(2).unwrap();
        p.push(0.0, 1.0, &[[0.0, -2.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0]]).unwrap();
        // At t = 1: x = −1, x' = 1, x'' = 6, x''' = 6.
        p.push(1.0, 3.0, &[[-1.0, 1.0, 3.0, 1.0], [1.0, 0.5, 0.0, 0.0]]).unwrap();
        p
    }

    #[test]
    fn evaluates_position_velocity_and_acceleration_on_the_right_piece() {
        let owned = cubic();
        let p = owned.view().unwrap();
        let mut s = Sample::default();
        for t in [0.0, 0.3, 0.999, 1.0, 1.7, 3.0] {
            p.at(t, &mut s);
            assert!((s.position[0] - (t * t * t - 2.0 * t)).abs() < 1e-12, "{t}");
            assert!((s.velocity[0] - (3.0 * t * t - 2.0)).abs() < 1e-12, "{t}");
            assert!((s.acceleration[0] - 6.0 * t).abs() < 1e-12, "{t}");
            assert_eq!(s.position[2..], [0.0; 4]);
        }
        p.at(2.0, &mut s);
        assert_eq!((s.position[1], s.velocity[1]), (1.5, 0.5));
        assert_eq!((p.piece_at(-1.0), p.piece_at(0.5), p.piece_at(1.0), p.piece_at(9.0)), (0, 0, 1, 1));
        assert_eq!(p.span(), (0.0, 3.0));
        // DoF 0 is C² at t = 1; DoF 1 jumps in velocity by 0.5.
        assert_eq!(p.largest_jumps(), [0.0, 0.5, 0.0]);
    }

    #[test]
    fn dense_samples_are_the_function_at_the_request_times() {
        let owned = cubic();
        let p = owned.view().unwrap();
        let mut dense = vec![Sample::default(); 32];
        p.sample_into(10.0, &mut dense);
        let mut s = Sample::default();
        for (i, d) in dense.iter().enumerate() {
            let t = if i == 31 { 3.0 } else { i as f64 / 10.0 };
            p.at(t, &mut s);
            assert_eq!(
                (d.t, d.position, d.velocity, d.acceleration),
                (t, s.position, s.velocity, s.acceleration)
            );
        }
    }

    #[test]
    fn the_vectorised_sampling_is_bit_identical_to_the_portable_one() {
        let mut owned = PiecewiseCubic::new(6).unwrap();
        for k in 0..40 {
            let t = f64::from(k) * 0.125;
            let c: Vec<[f64; 4]> = (0..6)
                .map(|d| [t.sin() + d as f64, (t * 1.3).cos(), 0.1 * t - 0.3, (d as f64 - 2.5) * 0.7])
                .collect();
            owned.push(t, f64::from(k + 1) * 0.125, &c).unwrap();
        }
        let p = owned.view().unwrap();
        let (mut a, mut b) = (vec![Sample::default(); 5001], vec![Sample::default(); 5001]);
        p.sample_into(1000.0, &mut a);
        p.sample_into_portable(1000.0, &mut b);
        let bits = |s: &[Sample]| -> Vec<u64> {
            s.iter()
                .flat_map(|s| [s.t].into_iter().chain(s.position).chain(s.velocity).chain(s.acceleration))
                .map(f64::to_bits)
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
    }

    #[test]
    fn dense_samples_are_the_function_on_uneven_breaks_at_any_rate_and_count() {
        // Breaks every 0.1 s, then far apart, then 10 ms apart: pieces with many samples,
        // with none, and samples falling exactly on breaks.
        let mut breaks: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
        breaks.extend([1.5, 4.0, 4.01, 4.02, 4.5]);
        let mut owned = PiecewiseCubic::new(6).unwrap();
        for (k, w) in breaks.windows(2).enumerate() {
            let c: Vec<[f64; 4]> = (0..6)
                .map(|d| [k as f64 - d as f64, 0.3 * d as f64, -1.7 + k as f64, 0.01 * (k * d) as f64])
                .collect();
            owned.push(w[0], w[1], &c).unwrap();
        }
        let p = owned.view().unwrap();
        let mut at = Sample::default();
        for (rate_hz, count) in
            [(1000.0, 4501), (100.0, 451), (333.0, 1500), (7.0, 3), (1000.0, 1), (1000.0, 2)]
        {
            let (mut dense, mut portable) = (vec![Sample::default(); count], vec![Sample::default(); count]);
            p.sample_into(rate_hz, &mut dense);
            p.sample_into_portable(rate_hz, &mut portable);
            for (i, (d, q)) in dense.iter().zip(&portable).enumerate() {
                let t = if i + 1 >= count { 4.5 } else { i as f64 / rate_hz };
                p.at(t, &mut at);
                let bits = |s: &Sample| {
                    [s.t]
                        .into_iter()
                        .chain(s.position)
                        .chain(s.velocity)
                        .chain(s.acceleration)
                        .map(f64::to_bits)
                };
                assert!(bits(d).eq(bits(&at)), "{rate_hz} Hz, {count} samples: sample {i} at {t} s");
                assert!(bits(q).eq(bits(&at)), "portable, {rate_hz} Hz, {count} samples: sample {i}");
            }
        }
    }

    #[test]
    fn the_piece_is_found_for_even_and_uneven_breaks() {
        // Breaks 0, 0.1, …, 1 then 1.5, 4, 4.01, 4.02: the guess from the span is far off
        // in the uneven part.
        let mut breaks: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
        breaks.extend([1.5, 4.0, 4.01, 4.02]);
        let mut owned = PiecewiseCubic::new(1).unwrap();
        for w in breaks.windows(2) {
            owned.push(w[0], w[1], &[[w[0], 0.0, 0.0, 0.0]]).unwrap();
        }
        let p = owned.view().unwrap();
        for i in 0..=4100 {
            let t = i as f64 / 1000.0 - 0.05;
            let expected = breaks[..breaks.len() - 1].iter().rposition(|b| *b <= t).unwrap_or(0);
            assert_eq!(p.piece_at(t), expected, "t = {t}");
        }
    }

    #[test]
    fn malformed_pieces_are_refused() {
        let mut p = PiecewiseCubic::new(1).unwrap();
        assert!(p.view().is_none());
        assert!(p.push(0.0, 0.0, &[[0.0; 4]]).is_err(), "empty piece");
        assert!(p.push(0.0, 1.0, &[[f64::NAN, 0.0, 0.0, 0.0]]).is_err());
        assert!(p.push(0.0, 1.0, &[[0.0; 4], [0.0; 4]]).is_err(), "two DoFs");
        p.push(0.0, 1.0, &[[0.0; 4]]).unwrap();
        assert!(p.push(1.5, 2.0, &[[0.0; 4]]).is_err(), "a gap");
        assert!(PiecewiseCubic::new(7).is_err());
    }

    #[test]
    fn a_view_of_foreign_pieces_is_checked_and_names_the_piece() {
        let good = cubic();
        let pieces = good.pieces();
        assert!(Pieces::new(2, pieces, 3.0).is_ok());
        let error = |pieces: &[Piece], end: f64| Pieces::new(2, pieces, end).unwrap_err().0;
        assert!(error(&[], 1.0).contains("no pieces"));
        assert!(
            error(pieces, 1.0).contains("piece 1 starts at 1 s and the end is 1 s"),
            "{}",
            error(pieces, 1.0)
        );
        let mut bad = pieces.to_vec();
        bad[1].start = 0.0;
        assert!(error(&bad, 3.0).contains("piece 0"), "{}", error(&bad, 3.0));
        let mut bad = pieces.to_vec();
        bad[1].coefficients[2][1] = f64::INFINITY;
        assert!(error(&bad, 3.0).contains("piece 1: coefficient 2 of DoF 1 is not finite"));
        let mut bad = pieces.to_vec();
        bad[0].coefficients[0][4] = 1.0;
        assert!(error(&bad, 3.0).contains("DoF 4 is not zero in a 2-DoF trajectory"));
        assert!(Pieces::new(0, pieces, 3.0).is_err());
    }
}
