//! The arm-state service: what a simulator (or a robot driver) executing trajectories
//! publishes back. One message per executed trajectory: an [`ArmStateHeader`] with the
//! execution's summary and the names of the arm's joints and link capsules, and a slice of
//! [`ArmStateValue`]s holding one row per control step. A row is exactly a line of
//! `humotion sim --out`'s `arm.csv`: `t`, the joint positions, velocities and torques, the
//! hand and reference poses, and every capsule's signed distance from every obstacle, so a
//! reader gets the same columns, named by the header, without knowing the arm.
//!
//! Same conventions as trajectories: `repr(C)`, SI units, little endian, the format version
//! in the iceoryx2 type names and in the header, an event service of the same name that
//! announces each message.

use std::time::Duration;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::{Endpoint, TRAJECTORY_EVENT, TransportError};

/// Format version of arm-state messages (also the `/vN` of their type names).
pub const ARM_STATE_VERSION: u32 = 2;
/// Most joints an arm state carries.
pub const MAX_JOINTS: usize = 12;
/// Most capsule–obstacle distances per row (capsules × obstacles).
pub const MAX_DISTANCES: usize = 4096;
/// Bytes of the names table in the header.
pub const NAMES_LEN: usize = 1024;
/// Values of a row besides the joints and distances: `t`, the hand pose and the reference
/// pose (x, y, z, roll, pitch, yaw each).
const FIXED_VALUES: usize = 1 + 12;
/// `"HMAS"`.
pub const ARM_STATE_MAGIC: u32 = u32::from_le_bytes(*b"HMAS");

/// Outcome of one execution, as [`ArmStateHeader::status`] carries it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmStateStatus {
    /// Executed, and every check held.
    Ok,
    /// The executor refused the trajectory or aborted it (the rows are the steps it ran).
    Refused,
    /// Executed, but not ok: missed goal, joint limit, saturation or collision (the
    /// executor says which).
    NotOk,
}

impl ArmStateStatus {
    /// The value on the wire.
    pub fn code(self) -> u32 {
        match self {
            Self::Ok => 0,
            Self::Refused => 1,
            Self::NotOk => 2,
        }
    }

    /// The status of a wire value; `None` for values this version does not define.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Ok, Self::Refused, Self::NotOk].into_iter().find(|s| s.code() == code)
    }

    /// How `humotion listen` shows it.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Refused => "refused",
            Self::NotOk => "not ok",
        }
    }
}

/// Summary of one executed trajectory, and the names of the row's columns.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("humotion::ArmStateHeader/v2")]
pub struct ArmStateHeader {
    /// [`ARM_STATE_MAGIC`].
    pub magic: u32,
    /// [`ARM_STATE_VERSION`].
    pub format_version: u32,
    /// Sequence of this message on its service (from 1).
    pub sequence: u64,
    /// Sequence number of the trajectory that was executed (its publisher's numbering).
    pub trajectory_sequence: u64,
    /// Rows (control steps) in the slice.
    pub step_count: u64,
    /// Joints J (≤ [`MAX_JOINTS`]).
    pub joint_count: u32,
    /// Link capsules C.
    pub capsule_count: u32,
    /// Obstacles O (C × O ≤ [`MAX_DISTANCES`]).
    pub obstacle_count: u32,
    /// Values per row: 1 + 3 J + 12 + C × O.
    pub row_len: u32,
    /// Control period (s).
    pub period: f64,
    /// [`ArmStateStatus::code`].
    pub status: u32,
    /// Whether any arm link touched an obstacle (1) or not (0).
    pub collided: u32,
    /// Hand position error at the trajectory's final time (m); NaN when refused.
    pub final_position_error: f64,
    /// RMS hand position tracking error over the trajectory (m).
    pub tracking_rms: f64,
    /// Smallest arm-link clearance from any obstacle over the run (m; +inf without obstacles).
    pub min_clearance: f64,
    /// The J joint names and then the C capsule names, UTF-8, none empty, each followed by
    /// a NUL byte; the rest is zero.
    pub names: [u8; NAMES_LEN],
}

impl Default for ArmStateHeader {
    fn default() -> Self {
        Self {
            magic: ARM_STATE_MAGIC,
            format_version: ARM_STATE_VERSION,
            sequence: 0,
            trajectory_sequence: 0,
            step_count: 0,
            joint_count: 0,
            capsule_count: 0,
            obstacle_count: 0,
            row_len: 0,
            period: 0.0,
            status: 0,
            collided: 0,
            final_position_error: 0.0,
            tracking_rms: 0.0,
            min_clearance: 0.0,
            names: [0; NAMES_LEN],
        }
    }
}

impl ArmStateHeader {
    /// The joint names (empty when the names table does not check out, which
    /// [`ArmStateSubscriber::next`] refuses).
    pub fn joint_names(&self) -> impl Iterator<Item = &str> + Clone {
        self.split_names().take(self.joint_count as usize)
    }

    /// The capsule names, in the order of the distance columns.
    pub fn capsule_names(&self) -> impl Iterator<Item = &str> + Clone {
        self.split_names().skip(self.joint_count as usize).take(self.capsule_count as usize)
    }

    fn split_names(&self) -> impl Iterator<Item = &str> + Clone {
        let count = self.joint_count as usize + self.capsule_count as usize;
        let names = names_table(&self.names, count).unwrap_or_default();
        names.into_iter()
    }

    /// The status, if this version defines it.
    pub fn outcome(&self) -> Option<ArmStateStatus> {
        ArmStateStatus::from_code(self.status)
    }

    /// Why this header does not describe `values` values, if it does not.
    fn problem(&self, values: usize) -> Option<String> {
        if self.magic != ARM_STATE_MAGIC {
            return Some(format!("magic {:#010x}, expected {ARM_STATE_MAGIC:#010x}", self.magic));
        }
        if self.format_version != ARM_STATE_VERSION {
            return Some(format!(
                "format version {}, this build reads version {ARM_STATE_VERSION}",
                self.format_version
            ));
        }
        let (joints, capsules, obstacles) =
            (self.joint_count as usize, self.capsule_count as usize, self.obstacle_count as usize);
        if joints > MAX_JOINTS {
            return Some(format!("{joints} joints, at most {MAX_JOINTS}"));
        }
        if capsules.saturating_mul(obstacles) > MAX_DISTANCES {
            return Some(format!(
                "{capsules} capsules × {obstacles} obstacles, at most {MAX_DISTANCES} distances"
            ));
        }
        let row_len = row_len(joints, capsules, obstacles);
        if self.row_len as usize != row_len {
            return Some(format!(
                "row_len {} for {joints} joints, {capsules} capsules and {obstacles} obstacles (expected {row_len})",
                self.row_len
            ));
        }
        if u64::try_from(values).ok() != self.step_count.checked_mul(row_len as u64) {
            return Some(format!(
                "{} steps of {row_len} values, but the slice has {values} values",
                self.step_count
            ));
        }
        if names_table(&self.names, joints + capsules).is_none() {
            return Some(format!(
                "the names table does not hold {joints} joint and {capsules} capsule names"
            ));
        }
        None
    }
}

/// Values per row for `joints` joints and `capsules` × `obstacles` distances.
pub fn row_len(joints: usize, capsules: usize, obstacles: usize) -> usize {
    FIXED_VALUES + 3 * joints + capsules * obstacles
}

/// The first `count` NUL-terminated UTF-8 names of `table`, if it holds that many (none of
/// them empty) and the rest is zero.
fn names_table(table: &[u8], count: usize) -> Option<Vec<&str>> {
    let mut names = Vec::with_capacity(count);
    let mut rest = table;
    for _ in 0..count {
        let end = rest.iter().position(|&b| b == 0).filter(|&end| end > 0)?;
        names.push(std::str::from_utf8(&rest[..end]).ok()?);
        rest = &rest[end + 1..];
    }
    rest.iter().all(|&b| b == 0).then_some(names)
}

/// One value of a row. A named type (rather than a bare `f64`) so that the service's payload
/// type says what it carries; the layout is one `f64`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::ArmStateValue/v2")]
pub struct ArmStateValue {
    /// The value (SI units: s, rad or m, rad/s or m/s, N·m or N, m).
    pub value: f64,
}

/// One row of an arm state, split into its columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmStateRow<'a> {
    /// Time since the start of the execution (s).
    pub t: f64,
    /// Joint positions (rad or m).
    pub position: &'a [f64],
    /// Joint velocities.
    pub velocity: &'a [f64],
    /// Applied joint torques (N·m or N).
    pub torque: &'a [f64],
    /// Hand position (m) and roll, pitch, yaw (rad).
    pub hand: [f64; 6],
    /// Reference hand pose at `t`.
    pub reference: [f64; 6],
    /// Signed distance of each capsule from each obstacle surface (m), capsule-major.
    pub distances: &'a [f64],
}

impl<'a> ArmStateRow<'a> {
    fn split(row: &'a [f64], joints: usize) -> Self {
        let (t, rest) = row.split_at(1);
        let (position, rest) = rest.split_at(joints);
        let (velocity, rest) = rest.split_at(joints);
        let (torque, rest) = rest.split_at(joints);
        let (hand, rest) = rest.split_at(6);
        let (reference, distances) = rest.split_at(6);
        let pose = |values: &[f64]| std::array::from_fn(|i| values[i]);
        Self { t: t[0], position, velocity, torque, hand: pose(hand), reference: pose(reference), distances }
    }

    /// Appends the row's values, in wire order, to `out`.
    pub fn extend_into(&self, out: &mut Vec<f64>) {
        out.push(self.t);
        for part in [self.position, self.velocity, self.torque, &self.hand, &self.reference, self.distances] {
            out.extend_from_slice(part);
        }
    }
}

/// The shape and names of the rows a publisher sends: the arm it executes on and the
/// obstacles of its scene.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmStateLayout {
    header: ArmStateHeader,
}

impl ArmStateLayout {
    /// The layout for these joints and capsules and `obstacles` obstacles; an error names
    /// what does not fit the format.
    pub fn new<'a>(
        joints: impl IntoIterator<Item = &'a str>,
        capsules: impl IntoIterator<Item = &'a str>,
        obstacles: usize,
    ) -> Result<Self, String> {
        let mut header = ArmStateHeader::default();
        let mut at = 0;
        let mut put = |name: &str, kind: &str| {
            if name.is_empty() || name.contains('\0') {
                return Err(format!("{kind} name {name:?} is empty or contains a NUL byte"));
            }
            let end = at + name.len() + 1;
            if end > NAMES_LEN {
                return Err(format!(
                    "the joint and capsule names take more than the {NAMES_LEN} bytes the arm-state format has for them (at {kind} `{name}`)"
                ));
            }
            header.names[at..end - 1].copy_from_slice(name.as_bytes());
            at = end;
            Ok(())
        };
        let mut joint_count = 0;
        for joint in joints {
            put(joint, "joint")?;
            joint_count += 1;
        }
        let mut capsule_count = 0;
        for capsule in capsules {
            put(capsule, "capsule")?;
            capsule_count += 1;
        }
        if joint_count > MAX_JOINTS {
            return Err(format!("{joint_count} joints; the arm-state format carries at most {MAX_JOINTS}"));
        }
        if capsule_count * obstacles > MAX_DISTANCES {
            return Err(format!(
                "{capsule_count} capsules × {obstacles} obstacles are {} distances per step; the arm-state format carries at most {MAX_DISTANCES}",
                capsule_count * obstacles
            ));
        }
        let as_u32 =
            |n: usize| u32::try_from(n).map_err(|_| format!("{n} does not fit the arm-state format"));
        header.joint_count = as_u32(joint_count)?;
        header.capsule_count = as_u32(capsule_count)?;
        header.obstacle_count = as_u32(obstacles)?;
        header.row_len = as_u32(row_len(joint_count, capsule_count, obstacles))?;
        Ok(Self { header })
    }

    /// Values per row.
    pub fn row_len(&self) -> usize {
        self.header.row_len as usize
    }

    /// The header of a message of `step_count` rows of this layout (sequence 0: the
    /// publisher numbers its messages).
    pub fn header(&self, summary: &ArmStateSummary, step_count: u64) -> ArmStateHeader {
        ArmStateHeader {
            trajectory_sequence: summary.trajectory_sequence,
            step_count,
            period: summary.period,
            status: summary.status.code(),
            collided: u32::from(summary.collided),
            final_position_error: summary.final_position_error,
            tracking_rms: summary.tracking_rms,
            min_clearance: summary.min_clearance,
            ..self.header
        }
    }
}

/// What a publisher says about one execution besides its rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmStateSummary {
    /// The executed trajectory's sequence number.
    pub trajectory_sequence: u64,
    /// Control period (s).
    pub period: f64,
    /// Outcome.
    pub status: ArmStateStatus,
    /// Whether a link touched an obstacle.
    pub collided: bool,
    /// Hand position error at the trajectory's end (m); NaN when refused.
    pub final_position_error: f64,
    /// RMS hand position tracking error (m).
    pub tracking_rms: f64,
    /// Smallest link clearance (m).
    pub min_clearance: f64,
}

type Payload = [ArmStateValue];

type Ports = Endpoint<ArmStateValue, ArmStateHeader>;

/// Publishes executed trajectories' arm states.
pub struct ArmStatePublisher {
    ports: Ports,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Payload, ArmStateHeader>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    layout: ArmStateLayout,
    sequence: u64,
}

impl std::fmt::Debug for ArmStatePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmStatePublisher").field("service", &self.ports.name).finish_non_exhaustive()
    }
}

impl ArmStatePublisher {
    /// Creates or opens `service` and a publisher on it, for rows of `layout`.
    pub fn open(service: &str, layout: ArmStateLayout) -> Result<Self, TransportError> {
        let ports = Ports::open(service, "arm-state")?;
        let (publisher, notifier) = ports.publish(1 << 16)?;
        Ok(Self { ports, publisher, notifier, layout, sequence: 0 })
    }

    /// Publishes one execution: `rows` holds whole rows of the layout, in wire order (see
    /// [`ArmStateRow::extend_into`]).
    pub fn publish(&mut self, summary: &ArmStateSummary, rows: &[f64]) -> Result<u64, TransportError> {
        let row_len = self.layout.row_len();
        if !rows.len().is_multiple_of(row_len) {
            return Err(TransportError::Invalid {
                service: self.ports.name.clone(),
                message: format!("{} values are not whole rows of {row_len}", rows.len()),
            });
        }
        self.publisher.update_connections().map_err(|e| self.ports.port_error("connections", &e))?;
        self.sequence += 1;
        let header = ArmStateHeader {
            sequence: self.sequence,
            ..self.layout.header(summary, (rows.len() / row_len) as u64)
        };
        let mut sample =
            self.publisher.loan_slice_uninit(rows.len()).map_err(|e| self.ports.port_error("loan", &e))?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_fn(|i| ArmStateValue { value: rows[i] });
        sample.send().map_err(|e| self.ports.port_error("send", &e))?;
        self.notifier
            .notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT))
            .map_err(|e| self.ports.port_error("notify", &e))?;
        Ok(self.sequence)
    }
}

/// A received execution, borrowed from shared memory.
pub struct ArmState {
    sample: iceoryx2::sample::Sample<ipc::Service, Payload, ArmStateHeader>,
}

impl std::fmt::Debug for ArmState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmState").field("header", self.header()).finish_non_exhaustive()
    }
}

impl ArmState {
    /// The summary and the column names.
    pub fn header(&self) -> &ArmStateHeader {
        self.sample.user_header()
    }

    /// Every row's values, row after row.
    pub fn values(&self) -> &[f64] {
        let values = self.sample.payload();
        // SAFETY: ArmStateValue is repr(C) with one f64 field: the same size, alignment and
        // layout as f64, so the slice reinterpreted has the same length and lifetime.
        unsafe { std::slice::from_raw_parts(values.as_ptr().cast::<f64>(), values.len()) }
    }

    /// The arm at every control step.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = ArmStateRow<'_>> {
        let header = self.header();
        let joints = header.joint_count as usize;
        self.values().chunks_exact(header.row_len as usize).map(move |row| ArmStateRow::split(row, joints))
    }

    /// The arm at step `step`.
    pub fn row(&self, step: usize) -> Option<ArmStateRow<'_>> {
        let row_len = self.header().row_len as usize;
        let values = self.values().get(step * row_len..(step + 1) * row_len)?;
        Some(ArmStateRow::split(values, self.header().joint_count as usize))
    }
}

/// Receives arm states.
pub struct ArmStateSubscriber {
    ports: Ports,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Payload, ArmStateHeader>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl std::fmt::Debug for ArmStateSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmStateSubscriber").field("service", &self.ports.name).finish_non_exhaustive()
    }
}

impl ArmStateSubscriber {
    /// Creates or opens `service` and subscribes to it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let ports = Ports::open(service, "arm-state")?;
        let (subscriber, listener) = ports.subscribe()?;
        Ok(Self { ports, subscriber, listener })
    }

    /// The next execution, waiting up to `timeout`; `Ok(None)` when the time ran out. A
    /// message whose header does not describe its rows is an error that says why.
    pub fn next(&mut self, timeout: Duration) -> Result<Option<ArmState>, TransportError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(sample) =
                self.subscriber.receive().map_err(|e| self.ports.port_error("receive", &e))?
            {
                if let Some(message) = sample.user_header().problem(sample.payload().len()) {
                    return Err(TransportError::Corrupt {
                        service: self.ports.name.clone(),
                        kind: "arm state",
                        message,
                    });
                }
                return Ok(Some(ArmState { sample }));
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.listener.timed_wait(|_| {}, left).map_err(|e| self.ports.port_error("wait", &e))?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_bad_tables_are_refused() {
        let layout = ArmStateLayout::new(["a", "bb"], ["upper_arm"], 2).unwrap();
        let header = layout.header;
        assert_eq!(header.joint_names().collect::<Vec<_>>(), ["a", "bb"]);
        assert_eq!(header.capsule_names().collect::<Vec<_>>(), ["upper_arm"]);
        assert_eq!(layout.row_len(), 1 + 6 + 12 + 2);
        assert_eq!(header.problem(0), None);
        let mut steps = header;
        steps.step_count = 3;
        assert_eq!(steps.problem(3 * 21), None);
        assert!(steps.problem(3 * 21 - 1).unwrap().contains("but the slice has 62 values"));
        let mut garbage = steps;
        garbage.names[20] = b'x';
        assert!(garbage.problem(63).unwrap().contains("names table"));
        let mut fewer = steps;
        fewer.capsule_count = 2;
        fewer.row_len = row_len(2, 2, 2) as u32;
        assert!(fewer.problem(3 * fewer.row_len as usize).unwrap().contains("names table"));
        let mut version = steps;
        version.format_version = 1;
        assert!(version.problem(63).unwrap().contains("format version 1"));
    }

    #[test]
    fn rows_arrive_as_sent_with_their_names() {
        let service = format!("humotion/unit/{}/arm-state-round-trip", std::process::id());
        let layout = ArmStateLayout::new(["shoulder", "elbow"], ["forearm"], 3).unwrap();
        let mut subscriber = ArmStateSubscriber::open(&service).unwrap();
        let mut publisher = ArmStatePublisher::open(&service, layout.clone()).unwrap();
        let rows: Vec<f64> = (0..5 * layout.row_len()).map(|i| i as f64 * 0.5 - 3.0).collect();
        let summary = ArmStateSummary {
            trajectory_sequence: 9,
            period: 1e-3,
            status: ArmStateStatus::NotOk,
            collided: true,
            final_position_error: 0.25,
            tracking_rms: 0.125,
            min_clearance: -0.01,
        };
        assert_eq!(publisher.publish(&summary, &rows).unwrap(), 1);
        let state = subscriber.next(Duration::from_secs(5)).unwrap().expect("the message arrives");
        let header = state.header();
        assert_eq!((header.sequence, header.trajectory_sequence, header.step_count), (1, 9, 5));
        assert_eq!(header.outcome(), Some(ArmStateStatus::NotOk));
        assert_eq!((header.collided, header.min_clearance), (1, -0.01));
        assert_eq!(header.joint_names().collect::<Vec<_>>(), ["shoulder", "elbow"]);
        assert_eq!(header.capsule_names().collect::<Vec<_>>(), ["forearm"]);
        assert_eq!(state.values(), &rows[..]);
        let mut again = Vec::new();
        state.rows().for_each(|row| row.extend_into(&mut again));
        assert_eq!(again, rows);
        let second = state.row(1).unwrap();
        assert_eq!(second.t, rows[layout.row_len()]);
        assert_eq!(second.distances.len(), 3);
        assert!(state.row(5).is_none());
        let error = publisher.publish(&summary, &rows[1..]).unwrap_err().to_string();
        assert!(error.contains("are not whole rows of 22"), "{error}");
    }

    #[test]
    fn layouts_that_do_not_fit_are_refused_by_what_does_not_fit() {
        let long = "j".repeat(600);
        let error = ArmStateLayout::new([long.as_str(), long.as_str()], [], 0).unwrap_err();
        assert!(error.contains("1024 bytes"), "{error}");
        let joints: Vec<String> = (0..13).map(|j| format!("j{j}")).collect();
        let error = ArmStateLayout::new(joints.iter().map(String::as_str), [], 0).unwrap_err();
        assert!(error.contains("13 joints"), "{error}");
        let error = ArmStateLayout::new(["a"], ["c1", "c2"], 2049).unwrap_err();
        assert!(error.contains("4098 distances"), "{error}");
        assert!(ArmStateLayout::new(["a\0b"], [], 0).unwrap_err().contains("NUL"));
    }
}
