//! The wire types and their integrity check (layout in the crate documentation).

use humotion_sdk::Sample;
use iceoryx2::prelude::ZeroCopySend;

/// `magic`: the bytes `H`, `M`, `T`, `H` in memory.
pub const MAGIC: u32 = u32::from_le_bytes(*b"HMTH");

/// The format this build writes and reads. Bumped on any layout or meaning change; it is
/// also part of the iceoryx2 type names, so services of different versions do not mix.
pub const FORMAT_VERSION: u32 = 1;

/// What the planner reported.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrajectoryStatus {
    /// Planned as requested.
    Planned = 0,
}

/// The header of every trajectory message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::TrajectoryHeader/v1")]
pub struct TrajectoryHeader {
    /// [`MAGIC`].
    pub magic: u32,
    /// [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Random per publisher; a different value means the publisher restarted.
    pub publisher_id: u64,
    /// 1, 2, … per publisher.
    pub sequence: u64,
    /// Planner name, UTF-8, NUL-padded.
    pub planner: [u8; 32],
    /// 3 or 6.
    pub dof_count: u32,
    /// Bit i set: DoF i (x, y, z, roll, pitch, yaw) is planned.
    pub dof_mask: u32,
    /// Number of samples (= the slice length).
    pub sample_count: u64,
    /// Time between samples (s).
    pub sample_period_s: f64,
    /// Time of the first sample (s).
    pub start_time_s: f64,
    /// [`TrajectoryStatus`] as u32.
    pub status: u32,
    /// 0.
    pub reserved: u32,
    /// [`checksum`] with this field and `send_time_ns` 0.
    pub checksum: u64,
    /// Wall-clock time at send (ns since the Unix epoch, CLOCK_REALTIME): with the
    /// subscriber's clock, the transport latency. Set after the checksum.
    pub send_time_ns: u64,
}

impl TrajectoryHeader {
    /// The planner name.
    pub fn planner(&self) -> &str {
        let end = self.planner.iter().position(|&b| b == 0).unwrap_or(self.planner.len());
        std::str::from_utf8(&self.planner[..end]).unwrap_or("<not UTF-8>")
    }
}

/// One sample on the wire: the SDK's [`Sample`] layout, as shared-memory payload.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::WireSample/v1")]
pub struct WireSample {
    /// Time (s).
    pub t: f64,
    /// Positions (m) then angles (rad).
    pub position: [f64; 6],
    /// Velocities.
    pub velocity: [f64; 6],
    /// Accelerations.
    pub acceleration: [f64; 6],
}

// The two layouts must agree for `as_sdk_samples`.
const _: () = {
    assert!(size_of::<WireSample>() == size_of::<Sample>());
    assert!(align_of::<WireSample>() == align_of::<Sample>());
    assert!(std::mem::offset_of!(WireSample, t) == std::mem::offset_of!(Sample, t));
    assert!(std::mem::offset_of!(WireSample, position) == std::mem::offset_of!(Sample, position));
    assert!(std::mem::offset_of!(WireSample, velocity) == std::mem::offset_of!(Sample, velocity));
    assert!(std::mem::offset_of!(WireSample, acceleration) == std::mem::offset_of!(Sample, acceleration));
    assert!(size_of::<WireSample>() == 152);
    assert!(size_of::<TrajectoryHeader>() == 112);
    assert!(std::mem::offset_of!(TrajectoryHeader, checksum) == 96);
};

impl From<&Sample> for WireSample {
    fn from(s: &Sample) -> Self {
        Self { t: s.t, position: s.position, velocity: s.velocity, acceleration: s.acceleration }
    }
}

/// Views wire samples as SDK samples without a copy.
pub(crate) fn as_sdk_samples(samples: &[WireSample]) -> &[Sample] {
    // SAFETY: both are repr(C) with the same fields, sizes, alignments and offsets (checked at
    // compile time above), and every bit pattern is a valid f64.
    unsafe { std::slice::from_raw_parts(samples.as_ptr().cast::<Sample>(), samples.len()) }
}

/// Views wire samples as SDK samples, mutably, without a copy.
pub(crate) fn as_sdk_samples_mut(samples: &mut [WireSample]) -> &mut [Sample] {
    // SAFETY: as in `as_sdk_samples`; the borrow is exclusive.
    unsafe { std::slice::from_raw_parts_mut(samples.as_mut_ptr().cast::<Sample>(), samples.len()) }
}

/// A planner name as the header's NUL-padded field (cut at 31 bytes on a char boundary).
pub fn planner_name(name: &str) -> [u8; 32] {
    let mut field = [0u8; 32];
    let mut end = name.len().min(31);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    field[..end].copy_from_slice(&name.as_bytes()[..end]);
    field
}

/// The integrity check of a message: see the crate documentation.
pub fn checksum(header: &TrajectoryHeader, samples: &[WireSample]) -> u64 {
    let mut header = *header;
    header.checksum = 0;
    header.send_time_ns = 0;
    // SAFETY: repr(C) plain data without padding (112 = 14 words, 152 = 19 words, checked
    // above).
    unsafe { checksum_of(&header, samples) }
}

/// The checksum of `header` (its checksum and send time already zeroed) followed by
/// `items`, as u64 words.
///
/// # Safety
/// `H` and `T` must be plain data without padding whose sizes are multiples of 8.
pub(crate) unsafe fn checksum_of<H, T>(header: &H, items: &[T]) -> u64 {
    let mut sums = Sums::default();
    // SAFETY (both views): guaranteed by the caller; read as u64 words.
    let header_words =
        unsafe { std::slice::from_raw_parts(std::ptr::from_ref(header).cast::<u64>(), size_of::<H>() / 8) };
    sums.add(header_words);
    let item_words =
        unsafe { std::slice::from_raw_parts(items.as_ptr().cast::<u64>(), size_of_val(items) / 8) };
    sums.add(item_words);
    sums.finish()
}

/// A message header of a humotion service: what [`crate::Publisher`] and
/// [`crate::Subscriber`] need to know of it. Implemented by [`TrajectoryHeader`] (dense
/// samples) and [`crate::PiecesHeader`] (cubic pieces); sealed.
pub trait WireHeader: std::fmt::Debug + ZeroCopySend + Copy + Default + sealed::Sealed + 'static {
    /// The slice's element.
    type Item: std::fmt::Debug + ZeroCopySend + Copy + Default + 'static;
    /// The message kind, for errors (`trajectory`, `pieces`).
    const KIND: &'static str;
    /// What the items are called, for errors (`samples`, `pieces`).
    const ITEMS: &'static str;
    /// The format version this build writes and reads.
    const FORMAT_VERSION: u32;
    /// The publisher's id.
    fn publisher_id(&self) -> u64;
    /// The message's sequence number.
    fn sequence(&self) -> u64;
    /// Stamps the send time (after the checksum, which does not cover it).
    fn set_send_time(&mut self, ns: u64);
    /// Checks a received message: the header always, its checksum and values when `verify`.
    fn validate(&self, items: &[Self::Item], verify: bool) -> Result<(), Problem>;
}

pub(crate) mod sealed {
    /// Only this crate's headers are [`super::WireHeader`]s.
    pub trait Sealed {}
    impl Sealed for super::TrajectoryHeader {}
    impl Sealed for crate::PiecesHeader {}
}

impl WireHeader for TrajectoryHeader {
    type Item = WireSample;
    const KIND: &'static str = "trajectory";
    const ITEMS: &'static str = "samples";
    const FORMAT_VERSION: u32 = FORMAT_VERSION;

    fn publisher_id(&self) -> u64 {
        self.publisher_id
    }

    fn sequence(&self) -> u64 {
        self.sequence
    }

    fn set_send_time(&mut self, ns: u64) {
        self.send_time_ns = ns;
    }

    fn validate(&self, items: &[WireSample], verify: bool) -> Result<(), Problem> {
        validate(self, items, verify)
    }
}

/// The sealed header of a trajectory of `samples` (checksum included).
pub(crate) fn trajectory_header(
    publisher_id: u64,
    sequence: u64,
    info: &crate::TrajectoryInfo<'_>,
    samples: &[WireSample],
) -> TrajectoryHeader {
    let mut header = TrajectoryHeader {
        magic: MAGIC,
        format_version: FORMAT_VERSION,
        publisher_id,
        sequence,
        planner: planner_name(info.planner),
        dof_count: info.dof_count as u32,
        dof_mask: (1u32 << info.dof_count) - 1,
        sample_count: samples.len() as u64,
        sample_period_s: info.sample_period,
        start_time_s: samples.first().map_or(0.0, |s| s.t),
        status: info.status as u32,
        reserved: 0,
        checksum: 0,
        send_time_ns: 0,
    };
    header.checksum = checksum(&header, samples);
    header
}

/// Four interleaved Fletcher-style sums over u64 words (independent lanes: it runs at
/// memory speed, not at one add per cycle).
#[derive(Default)]
struct Sums {
    a: [u64; 4],
    b: [u64; 4],
    /// Words added so far, mod 4: which lane is next.
    phase: usize,
}

impl Sums {
    fn add(&mut self, words: &[u64]) {
        let mut rest = words;
        // Finish the current group of four first, so lanes stay aligned across calls.
        while self.phase != 0 && !rest.is_empty() {
            self.push(rest[0]);
            rest = &rest[1..];
        }
        let chunks = rest.chunks_exact(4);
        let tail = chunks.remainder();
        for chunk in chunks {
            for k in 0..4 {
                let w = u64::from_le(chunk[k]);
                self.a[k] = self.a[k].wrapping_add(w);
                self.b[k] = self.b[k].wrapping_add(self.a[k]);
            }
        }
        for &w in tail {
            self.push(w);
        }
    }

    fn push(&mut self, word: u64) {
        let k = self.phase;
        self.a[k] = self.a[k].wrapping_add(u64::from_le(word));
        self.b[k] = self.b[k].wrapping_add(self.a[k]);
        self.phase = (k + 1) % 4;
    }

    fn finish(&self) -> u64 {
        (0..4).fold(0, |acc, k| {
            acc ^ self.a[k].rotate_left(8 * k as u32) ^ self.b[k].rotate_left(8 * k as u32 + 32)
        })
    }
}

/// Why a received message was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    /// Another format version.
    Version(u32),
    /// The header, the checksum or a value does not check out.
    Corrupt(String),
}

/// Checks a received message's header against its payload.
pub(crate) fn validate(
    header: &TrajectoryHeader,
    samples: &[WireSample],
    verify: bool,
) -> Result<(), Problem> {
    if header.magic != MAGIC {
        return Err(Problem::Corrupt(format!("magic {:#010x}, expected {MAGIC:#010x}", header.magic)));
    }
    if header.format_version != FORMAT_VERSION {
        return Err(Problem::Version(header.format_version));
    }
    if header.sample_count != samples.len() as u64 {
        return Err(Problem::Corrupt(format!(
            "header says {} samples, the message holds {}",
            header.sample_count,
            samples.len()
        )));
    }
    if header.dof_count != 3 && header.dof_count != 6 {
        return Err(Problem::Corrupt(format!("dof_count {}", header.dof_count)));
    }
    if !verify {
        // A latency-critical subscriber next to a trusted publisher skips the per-sample
        // checks (both read every byte).
        return Ok(());
    }
    let computed = checksum(header, samples);
    if computed != header.checksum {
        return Err(Problem::Corrupt(format!(
            "checksum {:#018x}, computed {computed:#018x}",
            header.checksum
        )));
    }
    // Whatever the checksum says, what goes on to a controller is finite and in time order.
    let mut previous = f64::NEG_INFINITY;
    for (i, s) in samples.iter().enumerate() {
        if !(s.t.is_finite()
            && s.position.iter().chain(&s.velocity).chain(&s.acceleration).all(|x| x.is_finite()))
        {
            return Err(Problem::Corrupt(format!("sample {i} holds a non-finite value")));
        }
        if s.t < previous {
            return Err(Problem::Corrupt(format!(
                "sample {i} at t = {} s comes before the one before it",
                s.t
            )));
        }
        previous = s.t;
    }
    Ok(())
}

/// Encodes a trajectory message as raw bytes (the header, then the samples), as a capture
/// or a test vector holds it; [`decode`] reads it back. `publisher_id` and `sequence` are
/// the publisher's; the send time is left 0.
pub fn encode(
    publisher_id: u64,
    sequence: u64,
    planner: &str,
    dof_count: u32,
    sample_period_s: f64,
    samples: &[Sample],
) -> Vec<u8> {
    let wire: Vec<WireSample> = samples.iter().map(WireSample::from).collect();
    let mut header = TrajectoryHeader {
        magic: MAGIC,
        format_version: FORMAT_VERSION,
        publisher_id,
        sequence,
        planner: planner_name(planner),
        dof_count,
        dof_mask: (1u32 << dof_count.min(31)) - 1,
        sample_count: samples.len() as u64,
        sample_period_s,
        start_time_s: samples.first().map_or(0.0, |s| s.t),
        status: 0,
        reserved: 0,
        checksum: 0,
        send_time_ns: 0,
    };
    header.checksum = checksum(&header, &wire);
    message_bytes(&header, &wire)
}

/// A message as raw bytes: the header, then the items.
pub(crate) fn message_bytes<H: WireHeader>(header: &H, items: &[H::Item]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(size_of::<H>() + size_of_val(items));
    // SAFETY: every `WireHeader` (sealed: this crate's two) and its item are #[repr(C)]
    // plain old data of 8-byte fields and pairs of 4-byte fields, without padding.
    unsafe {
        bytes.extend_from_slice(std::slice::from_raw_parts(
            std::ptr::from_ref(header).cast::<u8>(),
            size_of::<H>(),
        ));
        bytes.extend_from_slice(std::slice::from_raw_parts(items.as_ptr().cast::<u8>(), size_of_val(items)));
    }
    bytes
}

/// A message read back from raw bytes (`what`: the items' name, for errors) and checked as
/// a subscriber checks it. Any bytes give a result or an error, never a panic.
pub(crate) fn read_message<H: WireHeader>(
    header: &[u8],
    payload: &[u8],
    what: &str,
) -> Result<(H, Vec<H::Item>), String> {
    if header.len() != size_of::<H>() {
        return Err(format!("a header is {} bytes, got {}", size_of::<H>(), header.len()));
    }
    if !payload.len().is_multiple_of(size_of::<H::Item>()) {
        return Err(format!(
            "a payload of {} bytes is not a whole number of {}-byte {what}",
            payload.len(),
            size_of::<H::Item>()
        ));
    }
    // SAFETY: plain old data (integers and floats, every bit pattern valid; see
    // `message_bytes`), read unaligned from slices of exactly their size.
    let header: H = unsafe { header.as_ptr().cast::<H>().read_unaligned() };
    let items: Vec<H::Item> = payload
        .chunks_exact(size_of::<H::Item>())
        // SAFETY: as above.
        .map(|chunk| unsafe { chunk.as_ptr().cast::<H::Item>().read_unaligned() })
        .collect();
    header.validate(&items, true).map_err(|problem| match problem {
        Problem::Version(found) => format!("format version {found}, this build reads {}", H::FORMAT_VERSION),
        Problem::Corrupt(message) => message,
    })?;
    Ok((header, items))
}

/// Decodes a trajectory message from raw bytes, as they would come from a capture, a file
/// or a foreign process: a [`TrajectoryHeader`] and a payload of [`WireSample`]s, checked
/// as a subscriber checks them (magic, version, counts, checksum, finite values in time
/// order). Any bytes give a result or an error, never a panic.
pub fn decode(header: &[u8], payload: &[u8]) -> Result<(TrajectoryHeader, Vec<Sample>), String> {
    let (header, samples) = read_message::<TrajectoryHeader>(header, payload, "samples")?;
    Ok((header, as_sdk_samples(&samples).to_vec()))
}

/// Nanoseconds since the Unix epoch.
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

/// A publisher id that differs between processes and between publishers of one process.
pub(crate) fn fresh_publisher_id() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNT: AtomicU64 = AtomicU64::new(0);
    let nanos =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let mixed = nanos ^ (u64::from(std::process::id()) << 32) ^ COUNT.fetch_add(1, Ordering::Relaxed);
    // splitmix64 finaliser: spread the bits.
    let mut z = mixed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(count: usize) -> (TrajectoryHeader, Vec<WireSample>) {
        let samples: Vec<WireSample> = (0..count)
            .map(|i| WireSample { t: i as f64 * 0.01, position: [i as f64; 6], ..Default::default() })
            .collect();
        let mut header = TrajectoryHeader {
            magic: MAGIC,
            format_version: FORMAT_VERSION,
            publisher_id: 7,
            sequence: 1,
            planner: planner_name("fpc"),
            dof_count: 3,
            dof_mask: 7,
            sample_count: count as u64,
            sample_period_s: 0.01,
            ..Default::default()
        };
        header.checksum = checksum(&header, &samples);
        (header, samples)
    }

    #[test]
    fn a_flipped_bit_anywhere_fails_the_check() {
        let (header, samples) = message(37);
        assert!(validate(&header, &samples, true).is_ok());
        for index in [0, 18, 36] {
            for field in 0..19 {
                let mut bad = samples.clone();
                // SAFETY: plain f64 data without padding, viewed as its 19 words per sample.
                let words =
                    unsafe { std::slice::from_raw_parts_mut(bad.as_mut_ptr().cast::<u64>(), bad.len() * 19) };
                words[index * 19 + field] ^= 1 << (field % 64);
                assert!(matches!(validate(&header, &bad, true), Err(Problem::Corrupt(_))), "{index} {field}");
            }
        }
        let mut renamed = header;
        renamed.planner = planner_name("dmp");
        assert!(matches!(validate(&renamed, &samples, true), Err(Problem::Corrupt(_))));
        let mut swapped = samples.clone();
        swapped.swap(3, 4);
        assert!(matches!(validate(&header, &swapped, true), Err(Problem::Corrupt(_))), "order matters");
    }

    #[test]
    fn versions_and_counts_are_checked_before_the_checksum() {
        let (mut header, samples) = message(5);
        header.format_version = 2;
        assert!(matches!(validate(&header, &samples, true), Err(Problem::Version(2))));
        let (mut header, samples) = message(5);
        header.sample_count = 6;
        assert!(
            matches!(validate(&header, &samples, true), Err(Problem::Corrupt(m)) if m.contains("6 samples"))
        );
    }

    #[test]
    fn planner_names_are_cut_on_a_character_boundary() {
        let header = TrajectoryHeader { planner: planner_name(&"ü".repeat(20)), ..Default::default() };
        assert_eq!(header.planner(), "ü".repeat(15));
        assert_eq!(TrajectoryHeader { planner: planner_name("dmp"), ..Default::default() }.planner(), "dmp");
    }
}
