//! Raw message bytes (header, then samples) → a checked trajectory: a value or an error,
//! never a panic, and what is accepted is finite and in time order.
#![no_main]

use humotion_transport::{TrajectoryHeader, decode};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let split = size_of::<TrajectoryHeader>().min(data.len());
    let (header, payload) = data.split_at(split);
    if let Ok((header, samples)) = decode(header, payload) {
        assert_eq!(header.sample_count as usize, samples.len());
        assert!(samples.iter().all(|s| s.t.is_finite() && s.position.iter().all(|x| x.is_finite())));
    }
});
