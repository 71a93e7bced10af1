//! Raw message bytes (header, then samples) → a checked trajectory: a value or an error,
//! never a panic, and what is accepted is finite and in time order. Each input is decoded
//! as it is and once more with its checksum made to match, so that mutations of the samples
//! reach the checks behind the checksum.
#![no_main]

use humotion_transport::{TrajectoryHeader, WireSample, checksum, decode};
use libfuzzer_sys::fuzz_target;

fn check(header: &[u8], payload: &[u8]) {
    if let Ok((header, samples)) = decode(header, payload) {
        assert_eq!(header.sample_count as usize, samples.len());
        let mut previous = f64::NEG_INFINITY;
        for s in &samples {
            assert!(s.t.is_finite() && s.t >= previous);
            assert!(s.position.iter().chain(&s.velocity).chain(&s.acceleration).all(|x| x.is_finite()));
            previous = s.t;
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let split = size_of::<TrajectoryHeader>().min(data.len());
    let (header, payload) = data.split_at(split);
    check(header, payload);
    if header.len() == size_of::<TrajectoryHeader>() && payload.len().is_multiple_of(size_of::<WireSample>())
    {
        // SAFETY: plain old data of exactly these sizes, read unaligned.
        let parsed: TrajectoryHeader = unsafe { header.as_ptr().cast::<TrajectoryHeader>().read_unaligned() };
        let samples: Vec<WireSample> = payload
            .chunks_exact(size_of::<WireSample>())
            // SAFETY: as above.
            .map(|c| unsafe { c.as_ptr().cast::<WireSample>().read_unaligned() })
            .collect();
        let mut fixed = header.to_vec();
        let at = std::mem::offset_of!(TrajectoryHeader, checksum);
        fixed[at..at + 8].copy_from_slice(&checksum(&parsed, &samples).to_ne_bytes());
        check(&fixed, payload);
    }
});
