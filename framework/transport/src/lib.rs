//! # humotion-transport
//!
//! Trajectories over iceoryx2 shared memory: the host publishes each trajectory it plans,
//! and separate processes (a simulator, a robot driver, a logger) receive it without a copy.
//!
//! A service `NAME` is two iceoryx2 services of that name:
//!
//! - publish-subscribe, payload a slice of [`WireSample`] with the user header
//!   [`TrajectoryHeader`]; history 1 (a subscriber that joins late still gets the last
//!   trajectory), the data segment grows to fit long trajectories;
//! - event: the publisher notifies after each send, so subscribers block on a listener
//!   instead of polling.
//!
//! ## Wire layout (for C and C++ readers)
//!
//! Every field is native-endian (little-endian on x86-64 and AArch64), `repr(C)`:
//!
//! ```text
//! TrajectoryHeader (112 bytes, alignment 8)
//!   offset  0  u32      magic            0x4854_4D48 ("HMTH" read as bytes H,M,T,H)
//!   offset  4  u32      format_version   FORMAT_VERSION (1)
//!   offset  8  u64      publisher_id     random per publisher: a change means a restart
//!   offset 16  u64      sequence         1, 2, … per publisher
//!   offset 24  u8[32]   planner          planner name, UTF-8, NUL-padded
//!   offset 56  u32      dof_count        3 (x, y, z) or 6 (x, y, z, roll, pitch, yaw)
//!   offset 60  u32      dof_mask         bit i set: DoF i is planned
//!   offset 64  u64      sample_count     = the slice length
//!   offset 72  f64      sample_period_s  1 / rate (s)
//!   offset 80  f64      start_time_s     t of the first sample (s)
//!   offset 88  u32      status           0 = planned (see TrajectoryStatus)
//!   offset 92  u32      reserved         0
//!   offset 96  u64      checksum         see below
//!   offset 104 u64      send_time_ns     CLOCK_REALTIME at send (ns); not in the checksum
//! WireSample (152 bytes, alignment 8), sample_count of them:
//!   f64 t; f64 position[6]; f64 velocity[6]; f64 acceleration[6]
//!   (SI: m, rad, s; entries past dof_count are 0)
//! ```
//!
//! `checksum` is [`checksum`] of the header with `checksum = send_time_ns = 0` followed by
//! the samples, as little-endian u64 words (word i in lane i mod 4): four interleaved
//! Fletcher-style sums (`a_k += w; b_k += a_k`, wrapping), combined by XOR over the lanes of
//! `rotl(a_k, 8k) ^ rotl(b_k, 8k + 32)`. The complete protocol (service settings, event
//! ids, late joiners, the arm-state message, versioning, a test vector) is
//! `docs/wire-protocol.md`, checked against these types by `tests/wire_protocol.rs`.
//!
//! iceoryx2 itself keeps a sample immutable from `send` until every subscriber has released
//! it, so a subscriber never sees a torn trajectory; the checksum guards against writers
//! that do not follow the format (a foreign process, a different build).

#![deny(missing_docs)]

pub mod arm_state;
mod endpoint;
pub mod obstacles;
mod pieces;
mod wire;

pub(crate) use endpoint::Endpoint;
pub use endpoint::{SHARED_MEMORY_DIR, service_types, shared_memory_free};

pub use pieces::{
    PIECES_FORMAT_VERSION, PIECES_MAGIC, PiecesHeader, PiecesLoan, PiecesPublisher, PiecesSubscriber,
    PreparedPieces, ReceivedPieces, WirePiece, decode_pieces, encode_pieces, pieces_checksum,
};
pub use wire::{
    FORMAT_VERSION, MAGIC, Problem, TrajectoryHeader, TrajectoryStatus, WireHeader, WireSample, checksum,
    decode, encode, now_ns, planner_name,
};

use std::time::Duration;

use humotion_sdk::Sample;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

/// Event id a publisher notifies after each trajectory.
const TRAJECTORY_EVENT: usize = 1;
/// Event id a subscriber notifies when it joins, so that a waiting publisher hands it the
/// last trajectory (iceoryx2 delivers history when the publisher updates its connections).
const HELLO_EVENT: usize = 2;

/// Subscribers one service admits. Each subscriber's queue and borrowed samples are slots
/// of every publisher's shared memory, so this and [`SUBSCRIBER_QUEUE`] set how much memory
/// a trajectory reserves: (8 × (4 + 2) + 1 + 2) = 51 slots of its size.
pub const MAX_SUBSCRIBERS: usize = 8;
/// Publishers one service admits (a publisher restarting while its old process is being
/// cleaned up needs a second slot).
pub const MAX_PUBLISHERS: usize = 4;
/// Trajectories a subscriber's queue holds before the oldest is overwritten (a slow
/// subscriber then sees a gap in the sequence numbers).
pub const SUBSCRIBER_QUEUE: usize = 4;
/// Sample slots reserved before the segment grows.
const INITIAL_SLICE_LEN: usize = 1024;

/// Transport errors. Each names the service it concerns.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The service name is not a valid iceoryx2 name.
    #[error("`{0}` is not a valid service name")]
    InvalidName(String),
    /// The service could not be created or opened.
    #[error("service `{service}`: {message}")]
    Service {
        /// The service.
        service: String,
        /// What iceoryx2 reported.
        message: String,
    },
    /// Sending or receiving failed.
    #[error("service `{service}`: {message}")]
    Port {
        /// The service.
        service: String,
        /// What iceoryx2 reported.
        message: String,
    },
    /// A message of another format version arrived.
    #[error("service `{service}`: message format version {found}, this build reads version {expected}")]
    Version {
        /// The service.
        service: String,
        /// The version in the message.
        found: u32,
        /// [`FORMAT_VERSION`].
        expected: u32,
    },
    /// A message whose header or samples do not check out.
    #[error("service `{service}`: corrupt {kind}: {message}")]
    Corrupt {
        /// The service.
        service: String,
        /// `trajectory`, `pieces`, `arm state` or `obstacle state`.
        kind: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The trajectory to publish is not publishable.
    #[error("service `{service}`: cannot publish: {message}")]
    Invalid {
        /// The service.
        service: String,
        /// What is wrong.
        message: String,
    },
}

/// What the host publishes with each trajectory besides its samples (or pieces).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryInfo<'a> {
    /// The planner's name (truncated to 31 bytes on the wire).
    pub planner: &'a str,
    /// 3 or 6.
    pub dof_count: usize,
    /// Time between samples (s); for pieces, the period the request asked for.
    pub sample_period: f64,
    /// Outcome.
    pub status: TrajectoryStatus,
}

impl TrajectoryInfo<'_> {
    fn check(&self, service: &str) -> Result<(), TransportError> {
        let invalid = |message: String| TransportError::Invalid { service: service.to_owned(), message };
        if self.dof_count != 3 && self.dof_count != 6 {
            return Err(invalid(format!("dof_count must be 3 or 6, got {}", self.dof_count)));
        }
        if !(self.sample_period.is_finite() && self.sample_period > 0.0) {
            return Err(invalid(format!("sample period must be > 0 s, got {}", self.sample_period)));
        }
        Ok(())
    }
}

/// Publishes messages of one kind on one service: [`TrajectoryPublisher`] (dense samples)
/// or [`PiecesPublisher`] (cubic pieces).
#[derive(Debug)]
pub struct Publisher<H: WireHeader> {
    endpoint: Endpoint<H::Item, H>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [H::Item], H>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    /// Woken by joining subscribers.
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    publisher_id: u64,
    sequence: u64,
}

/// Publishes trajectories as dense samples.
pub type TrajectoryPublisher = Publisher<TrajectoryHeader>;

impl<H: WireHeader> Publisher<H> {
    /// Creates or opens `service` and a publisher on it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let endpoint = Endpoint::<H::Item, H>::open(service, H::KIND)?;
        let publisher = endpoint
            .pubsub
            .publisher_builder()
            .initial_max_slice_len(INITIAL_SLICE_LEN)
            // Grown to what a trajectory needs, not the next power of two.
            .allocation_strategy(AllocationStrategy::BestFit)
            .max_loaned_samples(2)
            .create()
            .map_err(|e| endpoint.port_error("publisher", &e))?;
        let notifier =
            endpoint.event.notifier_builder().create().map_err(|e| endpoint.port_error("notifier", &e))?;
        let listener =
            endpoint.event.listener_builder().create().map_err(|e| endpoint.port_error("listener", &e))?;
        Ok(Self {
            endpoint,
            publisher,
            notifier,
            listener,
            publisher_id: wire::fresh_publisher_id(),
            sequence: 0,
        })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.endpoint.name
    }

    /// Keeps the service for `duration`: subscribers that join meanwhile get the last
    /// trajectory (woken by their hello, not by polling). A process that publishes and exits
    /// takes its trajectories with it (they live in its shared-memory segment), so `humotion
    /// plan --publish` serves for a while before it exits.
    pub fn serve(&mut self, duration: Duration) -> Result<(), TransportError> {
        let deadline = std::time::Instant::now() + duration;
        self.update_connections()?;
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(());
            }
            let mut hello = false;
            self.listener
                .timed_wait(|event| hello |= event.id.as_value() == HELLO_EVENT, left)
                .map_err(|e| self.endpoint.port_error("wait", &e))?;
            if hello && self.sequence > 0 {
                // Hand the newcomer the last trajectory, then wake it: history arrives
                // without an event of its own.
                self.update_connections()?;
                self.notifier
                    .notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT))
                    .map_err(|e| self.endpoint.port_error("notify", &e))?;
            }
        }
    }

    /// Connects subscribers that joined since the last send and hands them the last
    /// trajectory.
    pub fn update_connections(&self) -> Result<(), TransportError> {
        self.publisher.update_connections().map_err(|e| self.endpoint.port_error("connections", &e))
    }

    /// Sequence number of the last published trajectory (0 before the first).
    pub fn sequence(&self) -> u64 {
        self.sequence
    }

    /// A loan for a planner to write its output into, in place in shared memory: hand it
    /// to `Planner::plan` (a [`TrajectoryLoan`] is a `SampleBuffer`) or `Planner::plan_pieces`
    /// (a [`PiecesLoan`] is a `PieceBuffer`), then seal and send it, or drop it to discard
    /// it. No copy is made.
    pub fn loan(&mut self) -> Loan<'_, H> {
        Loan { publisher: self, sample: None, error: None }
    }

    /// Refuses `count` items that /dev/shm has no room for: a segment on a full tmpfs
    /// maps fine and faults (SIGBUS) when written. Growing the segment briefly holds the old
    /// and the new one.
    fn check_room(&self, count: usize) -> Result<(), TransportError> {
        let needed = 2 * (count * size_of::<H::Item>()) as u64;
        match shared_memory_free() {
            Some(free) if needed > free => Err(TransportError::Invalid {
                service: self.endpoint.name.clone(),
                message: format!(
                    "{count} {} need {} MiB of shared memory and {SHARED_MEMORY_DIR} has {} MiB free",
                    H::ITEMS,
                    needed >> 20,
                    free >> 20
                ),
            }),
            _ => Ok(()),
        }
    }
}

impl TrajectoryPublisher {
    /// Publishes one trajectory: the samples are written once, straight into shared memory,
    /// and every subscriber is woken. Returns its sequence number.
    pub fn publish(&mut self, info: &TrajectoryInfo<'_>, samples: &[Sample]) -> Result<u64, TransportError> {
        self.prepare(info, samples)?.send()
    }

    /// Writes a trajectory into shared memory and seals it (header, checksum) without sending
    /// it yet: [`Prepared::send`] then only hands it over. Latency-critical callers
    /// prepare ahead; [`Self::publish`] does both.
    pub fn prepare(
        &mut self,
        info: &TrajectoryInfo<'_>,
        samples: &[Sample],
    ) -> Result<PreparedTrajectory<'_>, TransportError> {
        info.check(&self.endpoint.name)?;
        self.check_room(samples.len())?;
        let sequence = self.sequence + 1;
        let loan = self
            .publisher
            .loan_slice_uninit(samples.len())
            .map_err(|e| self.endpoint.port_error("loan", &e))?;
        let mut sample = loan.write_from_fn(|i| WireSample::from(&samples[i]));
        let header = wire::trajectory_header(self.publisher_id, sequence, info, sample.payload());
        *sample.user_header_mut() = header;
        Ok(Prepared { publisher: self, sample, sequence })
    }
}

/// Shared memory loaned for one message, written in place by a planner (see
/// [`Publisher::loan`]).
pub struct Loan<'a, H: WireHeader> {
    publisher: &'a mut Publisher<H>,
    sample: Option<iceoryx2::sample_mut::SampleMut<ipc::Service, [H::Item], H>>,
    /// Why the last allocation failed, for the caller (the planner only sees a PlanError).
    error: Option<TransportError>,
}

/// A loan of shared memory for a trajectory's samples.
pub type TrajectoryLoan<'a> = Loan<'a, TrajectoryHeader>;

impl<H: WireHeader> std::fmt::Debug for Loan<'_, H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Loan").field(H::ITEMS, &self.items().len()).finish_non_exhaustive()
    }
}

impl<'a, H: WireHeader> Loan<'a, H> {
    /// The items written so far (empty before the planner allocated).
    fn items(&self) -> &[H::Item] {
        self.sample.as_ref().map_or(&[], |s| s.payload())
    }

    /// Why the shared memory could not be loaned, when that is why planning failed.
    pub fn take_error(&mut self) -> Option<TransportError> {
        self.error.take()
    }

    /// A loaned slice of exactly `count` items (the previous loan is returned first when
    /// its length differs).
    fn allocate_items(&mut self, count: usize) -> Result<&mut [H::Item], humotion_sdk::PlanError> {
        if self.sample.as_ref().is_none_or(|s| s.payload().len() != count) {
            // A previous loan of another length goes back first.
            self.sample = None;
            let loaned = self.publisher.check_room(count).and_then(|()| {
                self.publisher
                    .publisher
                    .loan_slice(count)
                    .map_err(|e| self.publisher.endpoint.port_error("loan", &e))
            });
            match loaned {
                Ok(sample) => self.sample = Some(sample),
                Err(e) => {
                    self.error = Some(e);
                    return Err(humotion_sdk::PlanError::OutputAllocation { requested: count });
                }
            }
        }
        let Some(sample) = self.sample.as_mut() else {
            return Err(humotion_sdk::PlanError::OutputAllocation { requested: count });
        };
        Ok(sample.payload_mut())
    }

    /// Seals what the planner wrote with `header` (from the publisher's id, the next
    /// sequence number and the items), for sending.
    fn seal_with(
        self,
        info: &TrajectoryInfo<'_>,
        header: impl FnOnce(u64, u64, &[H::Item]) -> Result<H, String>,
    ) -> Result<Prepared<'a, H>, TransportError> {
        let service = &self.publisher.endpoint.name;
        info.check(service)?;
        let invalid = |message: String| TransportError::Invalid { service: service.clone(), message };
        let Some(mut sample) = self.sample else {
            return Err(invalid(format!("no {} were written into the loan", H::ITEMS)));
        };
        let sequence = self.publisher.sequence + 1;
        let sealed = header(self.publisher.publisher_id, sequence, sample.payload()).map_err(invalid)?;
        *sample.user_header_mut() = sealed;
        Ok(Prepared { publisher: self.publisher, sample, sequence })
    }
}

impl<'a> TrajectoryLoan<'a> {
    /// The samples written so far (empty before the planner allocated).
    pub fn samples(&self) -> &[Sample] {
        wire::as_sdk_samples(self.items())
    }

    /// Seals the written samples (header, checksum) for sending.
    pub fn seal(self, info: &TrajectoryInfo<'_>) -> Result<PreparedTrajectory<'a>, TransportError> {
        self.seal_with(info, |id, sequence, samples| Ok(wire::trajectory_header(id, sequence, info, samples)))
    }
}

impl humotion_sdk::SampleBuffer for TrajectoryLoan<'_> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], humotion_sdk::PlanError> {
        self.allocate_items(count).map(wire::as_sdk_samples_mut)
    }
}

/// A message written and sealed in shared memory, not yet sent (see
/// [`TrajectoryPublisher::prepare`], [`TrajectoryLoan::seal`]). Dropping it discards it.
pub struct Prepared<'a, H: WireHeader> {
    publisher: &'a mut Publisher<H>,
    sample: iceoryx2::sample_mut::SampleMut<ipc::Service, [H::Item], H>,
    sequence: u64,
}

/// A trajectory's samples, sealed and ready to send.
pub type PreparedTrajectory<'a> = Prepared<'a, TrajectoryHeader>;

impl<H: WireHeader> std::fmt::Debug for Prepared<'_, H> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared").field("sequence", &self.sequence).finish_non_exhaustive()
    }
}

impl<H: WireHeader> Prepared<'_, H> {
    /// Stamps the send time, hands the message to every subscriber and wakes them.
    /// Returns its sequence number.
    pub fn send(mut self) -> Result<u64, TransportError> {
        self.sample.user_header_mut().set_send_time(wire::now_ns());
        let publisher = self.publisher;
        self.sample.send().map_err(|e| publisher.endpoint.port_error("send", &e))?;
        publisher.sequence = self.sequence;
        publisher
            .notifier
            .notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT))
            .map_err(|e| publisher.endpoint.port_error("notify", &e))?;
        Ok(self.sequence)
    }
}

/// A received message, borrowed from shared memory until dropped.
#[derive(Debug)]
pub struct Received<H: WireHeader> {
    sample: iceoryx2::sample::Sample<ipc::Service, [H::Item], H>,
    missed: u64,
    restarted: bool,
}

/// A received trajectory of dense samples.
pub type Trajectory = Received<TrajectoryHeader>;

impl<H: WireHeader> Received<H> {
    /// The header.
    pub fn header(&self) -> &H {
        self.sample.user_header()
    }

    /// Messages this subscriber missed between the previous one it received and this
    /// one (overwritten in its queue because it was slow, or published before it joined).
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// Whether this message comes from a publisher this subscriber had not heard from
    /// (a publisher that restarted, or another one on the same service): `missed` then
    /// counts that publisher's messages before this one. Sequence numbers are tracked
    /// per publisher, so publishers taking turns on one service cause no false misses.
    pub fn publisher_restarted(&self) -> bool {
        self.restarted
    }
}

impl Trajectory {
    /// The samples, in place in shared memory.
    pub fn wire_samples(&self) -> &[WireSample] {
        self.sample.payload()
    }

    /// The samples as the SDK's [`Sample`]s (the same layout: no copy).
    pub fn samples(&self) -> &[Sample] {
        wire::as_sdk_samples(self.sample.payload())
    }
}

/// Receives messages of one kind from one service: [`TrajectorySubscriber`] or
/// [`PiecesSubscriber`].
#[derive(Debug)]
pub struct Subscriber<H: WireHeader> {
    endpoint: Endpoint<H::Item, H>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [H::Item], H>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    /// The last sequence received from each publisher heard from, most recent last.
    last: Vec<(u64, u64)>,
    verify: bool,
}

/// Receives trajectories of dense samples.
pub type TrajectorySubscriber = Subscriber<TrajectoryHeader>;

impl<H: WireHeader> Subscriber<H> {
    /// Creates or opens `service` and subscribes to it. The last message published
    /// before this call (if its publisher is still alive) is the first one received.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let endpoint = Endpoint::<H::Item, H>::open(service, H::KIND)?;
        let subscriber = endpoint
            .pubsub
            .subscriber_builder()
            .create()
            .map_err(|e| endpoint.port_error("subscriber", &e))?;
        let listener =
            endpoint.event.listener_builder().create().map_err(|e| endpoint.port_error("listener", &e))?;
        let hello =
            endpoint.event.notifier_builder().create().map_err(|e| endpoint.port_error("notifier", &e))?;
        hello
            .notify_with_custom_event_id(EventId::new(HELLO_EVENT))
            .map_err(|e| endpoint.port_error("hello", &e))?;
        Ok(Self { endpoint, subscriber, listener, last: Vec::new(), verify: true })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.endpoint.name
    }

    /// How many publishers the service has now.
    pub fn publishers(&self) -> usize {
        self.endpoint.pubsub.dynamic_config().number_of_publishers()
    }

    /// Whether received messages' checksums and values (finite, in time order) are
    /// verified (default: yes). The header checks (magic, version, counts) always run; the
    /// others read every byte, so a latency-critical subscriber next to a trusted publisher
    /// may skip them (iceoryx2 keeps a sent sample immutable; the checksum guards against
    /// foreign or broken writers).
    pub fn verify_checksums(&mut self, verify: bool) {
        self.verify = verify;
    }

    /// The next message, waiting for it on the event service (no polling) up to `timeout`
    /// (`None`: forever). `Ok(None)` when the time ran out.
    pub fn next(&mut self, timeout: Option<Duration>) -> Result<Option<Received<H>>, TransportError> {
        let deadline = timeout.map(|t| std::time::Instant::now() + t);
        loop {
            if let Some(received) = self.try_next()? {
                return Ok(Some(received));
            }
            let woken = match deadline {
                None => self.listener.blocking_wait(|_| {}),
                Some(deadline) => {
                    let left = deadline.saturating_duration_since(std::time::Instant::now());
                    if left.is_zero() {
                        return Ok(None);
                    }
                    self.listener.timed_wait(|_| {}, left)
                }
            };
            woken.map_err(|e| self.endpoint.port_error("wait", &e))?;
        }
    }

    /// The next message if one is queued, without waiting.
    pub fn try_next(&mut self) -> Result<Option<Received<H>>, TransportError> {
        let Some(sample) = self.subscriber.receive().map_err(|e| self.endpoint.port_error("receive", &e))?
        else {
            return Ok(None);
        };
        let header = *sample.user_header();
        header.validate(sample.payload(), self.verify).map_err(|problem| match problem {
            Problem::Version(found) => TransportError::Version {
                service: self.endpoint.name.clone(),
                found,
                expected: H::FORMAT_VERSION,
            },
            Problem::Corrupt(message) => {
                TransportError::Corrupt { service: self.endpoint.name.clone(), kind: H::KIND, message }
            }
        })?;
        let (publisher_id, sequence) = (header.publisher_id(), header.sequence());
        let known = self.last.iter().position(|(publisher, _)| *publisher == publisher_id);
        let (missed, restarted) = match known {
            Some(i) => (sequence.saturating_sub(self.last[i].1 + 1), false),
            None if self.last.is_empty() => (0, false),
            None => (sequence.saturating_sub(1), true),
        };
        if let Some(i) = known {
            self.last.remove(i);
        }
        // A bounded memory of publishers: those long silent are forgotten first.
        if self.last.len() >= 4 * MAX_PUBLISHERS {
            self.last.remove(0);
        }
        self.last.push((publisher_id, sequence));
        Ok(Some(Received { sample, missed, restarted }))
    }
}

#[cfg(test)]
mod tests;
