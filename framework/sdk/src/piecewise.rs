//! A trajectory as a function of time: cubic polynomials per DoF between break times, so
//! that a consumer samples it at its own rate, or at any instant, without allocating.
//!
//! The fPC planner's plan is exactly of this form (a combination of cubic basis splines
//! per leg), so its compact form is exact; a dense rollout (the DMP's) is not.

use crate::types::{MAX_DOFS, Sample};

/// Cubic pieces between `breaks`: on `[breaks[k], breaks[k + 1]]` DoF `d` is
/// `c[0] + c[1] s + c[2] s² + c[3] s³` with `s = t − breaks[k]` (seconds), `c` the
/// coefficients of piece `k`, DoF `d` (SI units: metres or radians, per second powers).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PiecewiseCubic {
    dof_count: usize,
    breaks: Vec<f64>,
    /// Per piece, coefficient-major (`[c0 of every DoF, c1 …, c2 …, c3 …]`, unused DoFs
    /// zero), so that evaluating all DoFs at once is one vector operation per coefficient.
    coefficients: Vec<[[f64; MAX_DOFS]; 4]>,
}

/// Why pieces were refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("piecewise trajectory: {0}")]
pub struct PiecewiseError(pub String);

impl PiecewiseCubic {
    /// An empty trajectory (no pieces) of `dof_count` DoFs, to fill with [`Self::push`].
    pub fn new(dof_count: usize) -> Result<Self, PiecewiseError> {
        if !(1..=MAX_DOFS).contains(&dof_count) {
            return Err(PiecewiseError(format!("{dof_count} DoFs; expected 1 to {MAX_DOFS}")));
        }
        Ok(Self { dof_count, breaks: Vec::new(), coefficients: Vec::new() })
    }

    /// Empties the trajectory, keeping its memory, for `dof_count` DoFs.
    pub fn reset(&mut self, dof_count: usize) -> Result<(), PiecewiseError> {
        if !(1..=MAX_DOFS).contains(&dof_count) {
            return Err(PiecewiseError(format!("{dof_count} DoFs; expected 1 to {MAX_DOFS}")));
        }
        self.dof_count = dof_count;
        self.breaks.clear();
        self.coefficients.clear();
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
        match self.breaks.last() {
            Some(last) if *last != start => {
                return Err(PiecewiseError(format!(
                    "a piece starting at {start} s after one ending at {last} s"
                )));
            }
            Some(_) => {}
            None => self.breaks.push(start),
        }
        self.breaks.push(end);
        let mut piece = [[0.0; MAX_DOFS]; 4];
        for (d, c) in coefficients.iter().enumerate() {
            for j in 0..4 {
                piece[j][d] = c[j];
            }
        }
        self.coefficients.push(piece);
        Ok(())
    }

    /// DoFs.
    pub fn dof_count(&self) -> usize {
        self.dof_count
    }

    /// Pieces.
    pub fn pieces(&self) -> usize {
        self.breaks.len().saturating_sub(1)
    }

    /// The break times: `pieces() + 1` of them, increasing (empty without pieces).
    pub fn breaks(&self) -> &[f64] {
        &self.breaks
    }

    /// Piece `k`'s coefficients of DoF `d`: `[c0, c1, c2, c3]`.
    pub fn coefficients(&self, k: usize, d: usize) -> [f64; 4] {
        let piece = &self.coefficients[k];
        [piece[0][d], piece[1][d], piece[2][d], piece[3][d]]
    }

    /// Start and end time (s); `None` without pieces.
    pub fn span(&self) -> Option<(f64, f64)> {
        Some((*self.breaks.first()?, *self.breaks.last()?))
    }

    /// The piece holding `t` (the first for earlier times, the last for later ones). Breaks
    /// are usually evenly spaced (one basis grid per leg): the piece is guessed from the
    /// span and corrected by a step or two, with a binary search when the guess is far off.
    #[inline]
    pub fn piece_at(&self, t: f64) -> usize {
        let pieces = self.pieces();
        if pieces <= 1 {
            return 0;
        }
        let (t0, t1) = (self.breaks[0], self.breaks[pieces]);
        let guess = ((t - t0) / (t1 - t0) * pieces as f64).clamp(0.0, (pieces - 1) as f64) as usize;
        let fits = |k: usize| (k == 0 || self.breaks[k] <= t) && (k + 1 == pieces || t < self.breaks[k + 1]);
        for k in [guess, guess.saturating_sub(1), (guess + 1).min(pieces - 1)] {
            if fits(k) {
                return k;
            }
        }
        // The last break that is ≤ t, among the pieces' starts.
        self.breaks[..pieces].partition_point(|b| *b <= t).saturating_sub(1)
    }

    /// Position, velocity and acceleration at `t` into `out` (its time set to `t`; DoFs past
    /// `dof_count` zero). Times outside the span are evaluated on the first or last piece
    /// (the polynomial continued). Does nothing without pieces.
    #[inline]
    pub fn at(&self, t: f64, out: &mut Sample) {
        if self.breaks.len() < 2 {
            return;
        }
        let k = self.piece_at(t);
        out.t = t;
        evaluate(&self.coefficients[k], t - self.breaks[k], out);
    }

    /// Dense samples at the times of a request of `rate_hz` over the span (`i / rate_hz`
    /// from the start, the last exactly at the end; see
    /// [`crate::PlanRequest::sample_time`]) into `out`, whose length is the sample count.
    /// Walks the pieces forward instead of searching for each sample.
    pub fn sample_into(&self, rate_hz: f64, out: &mut [Sample]) {
        let Some((start, end)) = self.span() else { return };
        let count = out.len();
        let mut k = 0;
        let last_piece = self.pieces() - 1;
        for (i, sample) in out.iter_mut().enumerate() {
            let t = if i + 1 >= count { end } else { start + i as f64 / rate_hz };
            while k < last_piece && self.breaks[k + 1] <= t {
                k += 1;
            }
            sample.t = t;
            evaluate(&self.coefficients[k], t - self.breaks[k], sample);
        }
    }
}

/// Position, velocity and acceleration of every DoF of `piece` at `s` into `out`, lane by
/// lane (the loops over the DoFs vectorise).
#[inline(always)]
fn evaluate(piece: &[[f64; MAX_DOFS]; 4], s: f64, out: &mut Sample) {
    let [c0, c1, c2, c3] = piece;
    for d in 0..MAX_DOFS {
        out.position[d] = c0[d] + s * (c1[d] + s * (c2[d] + s * c3[d]));
        out.velocity[d] = c1[d] + s * (2.0 * c2[d] + s * 3.0 * c3[d]);
        out.acceleration[d] = 2.0 * c2[d] + s * 6.0 * c3[d];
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
        let p = cubic();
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
    }

    #[test]
    fn dense_samples_are_the_function_at_the_request_times() {
        let p = cubic();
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
    fn the_piece_is_found_for_even_and_uneven_breaks() {
        // Breaks 0, 0.1, …, 1 then 1.5, 4, 4.01, 4.02: the guess from the span is far off
        // in the uneven part.
        let mut breaks: Vec<f64> = (0..=10).map(|i| i as f64 / 10.0).collect();
        breaks.extend([1.5, 4.0, 4.01, 4.02]);
        let mut p = PiecewiseCubic::new(1).unwrap();
        for w in breaks.windows(2) {
            p.push(w[0], w[1], &[[w[0], 0.0, 0.0, 0.0]]).unwrap();
        }
        for i in 0..=4100 {
            let t = i as f64 / 1000.0 - 0.05;
            let expected = breaks[..breaks.len() - 1].iter().rposition(|b| *b <= t).unwrap_or(0);
            assert_eq!(p.piece_at(t), expected, "t = {t}");
        }
    }

    #[test]
    fn malformed_pieces_are_refused() {
        let mut p = PiecewiseCubic::new(1).unwrap();
        assert!(p.push(0.0, 0.0, &[[0.0; 4]]).is_err(), "empty piece");
        assert!(p.push(0.0, 1.0, &[[f64::NAN, 0.0, 0.0, 0.0]]).is_err());
        assert!(p.push(0.0, 1.0, &[[0.0; 4], [0.0; 4]]).is_err(), "two DoFs");
        p.push(0.0, 1.0, &[[0.0; 4]]).unwrap();
        assert!(p.push(1.5, 2.0, &[[0.0; 4]]).is_err(), "a gap");
        assert!(PiecewiseCubic::new(7).is_err());
    }
}
