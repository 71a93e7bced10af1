//! Raw pieces-message bytes (header, then pieces) → a checked trajectory: a value or an
//! error, never a panic; what is accepted has finite coefficients and increasing starts, and
//! evaluates anywhere without a panic.
//! Each input is decoded as it is and once more with its checksum made to match, so that
//! mutations of the pieces reach the checks behind the checksum.
#![no_main]

use humotion_sdk::{Pieces, Sample};
use humotion_transport::{PiecesHeader, WirePiece, decode_pieces, pieces_checksum};
use libfuzzer_sys::fuzz_target;

fn check(header: &[u8], payload: &[u8]) {
    if let Ok((header, pieces)) = decode_pieces(header, payload) {
        assert_eq!(header.piece_count as usize, pieces.len());
        let view =
            Pieces::new(header.dof_count as usize, &pieces, header.end_time_s).expect("checked on decode");
        let (start, end) = view.span();
        assert!(pieces.windows(2).all(|w| w[0].start < w[1].start) && end > pieces[pieces.len() - 1].start);
        assert!(pieces.iter().all(|p| p.coefficients.iter().flatten().all(|c| c.is_finite())));
        let mut sample = Sample::default();
        for k in 0..=8 {
            view.at(start + (end - start) * f64::from(k) / 8.0, &mut sample);
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let split = size_of::<PiecesHeader>().min(data.len());
    let (header, payload) = data.split_at(split);
    check(header, payload);
    if header.len() == size_of::<PiecesHeader>() && payload.len().is_multiple_of(size_of::<WirePiece>()) {
        // SAFETY: plain old data of exactly these sizes, read unaligned.
        let parsed: PiecesHeader = unsafe { header.as_ptr().cast::<PiecesHeader>().read_unaligned() };
        let pieces: Vec<WirePiece> = payload
            .chunks_exact(size_of::<WirePiece>())
            // SAFETY: as above.
            .map(|c| unsafe { c.as_ptr().cast::<WirePiece>().read_unaligned() })
            .collect();
        let mut fixed = header.to_vec();
        let at = std::mem::offset_of!(PiecesHeader, checksum);
        fixed[at..at + 8].copy_from_slice(&pieces_checksum(&parsed, &pieces).to_ne_bytes());
        check(&fixed, payload);
    }
});
