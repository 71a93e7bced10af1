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
mod wire;

pub use wire::{
    FORMAT_VERSION, MAGIC, TrajectoryHeader, TrajectoryStatus, WireSample, checksum, decode, encode, now_ns,
    planner_name,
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
    /// A trajectory of another format version arrived.
    #[error("service `{service}`: trajectory format version {found}, this build reads version {expected}")]
    Version {
        /// The service.
        service: String,
        /// The version in the message.
        found: u32,
        /// [`FORMAT_VERSION`].
        expected: u32,
    },
    /// A trajectory whose header or samples do not check out.
    #[error("service `{service}`: corrupt trajectory: {message}")]
    Corrupt {
        /// The service.
        service: String,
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

type Payload = [WireSample];

/// The iceoryx2 ports of one service, for either side: a publish-subscribe service of
/// `[S]` slices with user header `H` (history 1, a bounded queue with safe overflow), and an
/// event service of the same name. Trajectories and arm states use it alike.
pub(crate) struct Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    pub(crate) name: String,
    /// Held for the ports' lifetime: the node is this process's registration (its removal
    /// is what lets others clean up after a crash).
    _node: Node<ipc::Service>,
    pub(crate) pubsub: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [S], H>,
    pub(crate) event: iceoryx2::service::port_factory::event::PortFactory<ipc::Service>,
}

impl<S, H> std::fmt::Debug for Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Endpoint").field("name", &self.name).finish_non_exhaustive()
    }
}

impl<S, H> Endpoint<S, H>
where
    S: std::fmt::Debug + ZeroCopySend,
    H: std::fmt::Debug + ZeroCopySend,
{
    /// Opens or creates `service`; `kind` ("trajectory", "arm-state") names it in errors.
    pub(crate) fn open(service: &str, kind: &str) -> Result<Self, TransportError> {
        // iceoryx2 warns on stderr when it runs on its built-in configuration (as we do);
        // keep its log to errors unless IOX2_LOG_LEVEL says otherwise.
        set_log_level_from_env_or(LogLevel::Error);
        let name: ServiceName =
            service.try_into().map_err(|_| TransportError::InvalidName(service.to_owned()))?;
        let failed = |what: &str, e: &dyn std::fmt::Display| TransportError::Service {
            service: service.to_owned(),
            message: format!("{what}: {e}"),
        };
        let node = NodeBuilder::new().create::<ipc::Service>().map_err(|e| failed("node", &e))?;
        // Processes that died without closing (killed, crashed) leave nodes and ports behind;
        // remove them before they count against the service's limits.
        let _ = node.try_cleanup_dead_nodes();
        let pubsub = node
            .service_builder(&name)
            .publish_subscribe::<[S]>()
            .user_header::<H>()
            .history_size(1)
            .subscriber_max_buffer_size(SUBSCRIBER_QUEUE)
            .subscriber_max_borrowed_samples(2)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| {
                let found =
                    existing_service::<S, H>(&name).unwrap_or_else(|| "its settings could not be read".into());
                failed(
                    &format!(
                        "cannot open it as a humotion {kind} service ({} header, [{}] samples, at most {MAX_PUBLISHERS} publishers and {MAX_SUBSCRIBERS} subscribers, history 1, queue {SUBSCRIBER_QUEUE}, 2 borrowed samples, safe overflow); {found}",
                        short_type_name::<H>(),
                        short_type_name::<S>()
                    ),
                    &e,
                )
            })?;
        let event = node
            .service_builder(&name)
            .event()
            .max_notifiers(MAX_PUBLISHERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| failed("event service", &e))?;
        Ok(Self { name: service.to_owned(), _node: node, pubsub, event })
    }

    pub(crate) fn port_error(&self, what: &str, e: &dyn std::fmt::Display) -> TransportError {
        TransportError::Port { service: self.name.clone(), message: format!("{what}: {e}") }
    }
}

/// Where iceoryx2 keeps shared-memory segments on Linux.
pub const SHARED_MEMORY_DIR: &str = "/dev/shm";

/// Bytes free for unprivileged use in [`SHARED_MEMORY_DIR`], if it can be told.
pub fn shared_memory_free() -> Option<u64> {
    let path = std::ffi::CString::new(SHARED_MEMORY_DIR).ok()?;
    // SAFETY: statvfs writes into the zeroed struct it is given; the path is NUL-terminated.
    let mut stats: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut stats) } != 0 {
        return None;
    }
    Some(stats.f_bavail as u64 * stats.f_frsize as u64)
}

/// What an existing publish-subscribe service `service` carries: its user header's and
/// payload's iceoryx2 type names (`humotion::TrajectoryHeader/v1`, `humotion::WireSample/v1`);
/// `None` when there is no such service (or its name is invalid).
pub fn service_types(service: &str) -> Option<(String, String)> {
    set_log_level_from_env_or(LogLevel::Error);
    let name: ServiceName = service.try_into().ok()?;
    let details =
        ipc::Service::details(&name, Config::global_config(), MessagingPattern::PublishSubscribe).ok()??;
    let types = details.static_details.publish_subscribe().message_type_details();
    Some((types.user_header.type_name().to_string(), types.payload.type_name().to_string()))
}

/// The last segment of a Rust type name: `TrajectoryHeader`, not its module path.
fn short_type_name<T>() -> &'static str {
    let name = std::any::type_name::<T>();
    name.rsplit("::").next().unwrap_or(name)
}

/// What the existing publish-subscribe service `name` carries and admits, and which of its
/// types and settings differ from humotion's (`H` header, `[S]` payload), for the message
/// when it cannot be opened.
fn existing_service<S: ZeroCopySend, H: ZeroCopySend>(name: &ServiceName) -> Option<String> {
    let details =
        ipc::Service::details(name, Config::global_config(), MessagingPattern::PublishSubscribe).ok()??;
    let config = details.static_details.publish_subscribe();
    let types = config.message_type_details();
    let (header, payload) =
        (types.user_header.type_name().to_string(), types.payload.type_name().to_string());
    // SAFETY: `type_name` only returns the name the type was derived with; it is unsafe for
    // implementers (the name must be unique), not for callers.
    let (our_header, our_payload) =
        unsafe { (<H as ZeroCopySend>::type_name(), <S as ZeroCopySend>::type_name()) };
    let mut differ = Vec::new();
    let mut compare = |what: &str, there: String, here: String| {
        if there != here {
            differ.push(format!("{what} {there} (humotion: {here})"));
        }
    };
    compare("user header", format!("`{header}`"), format!("`{our_header}`"));
    compare("payload", format!("`{payload}`"), format!("`{our_payload}`"));
    compare("max publishers", config.max_publishers().to_string(), MAX_PUBLISHERS.to_string());
    compare("max subscribers", config.max_subscribers().to_string(), MAX_SUBSCRIBERS.to_string());
    compare("history", config.history_size().to_string(), "1".into());
    compare(
        "subscriber queue",
        config.subscriber_max_buffer_size().to_string(),
        SUBSCRIBER_QUEUE.to_string(),
    );
    compare("borrowed samples", config.subscriber_max_borrowed_samples().to_string(), "2".into());
    compare("safe overflow", config.has_safe_overflow().to_string(), "true".into());
    Some(if differ.is_empty() {
        format!("it exists with user header `{header}`, payload `{payload}` and humotion's settings")
    } else {
        format!("it exists, and differs in {}", differ.join(", "))
    })
}

/// The trajectory service's ports.
type TrajectoryEndpoint = Endpoint<WireSample, TrajectoryHeader>;

/// What the host publishes with each trajectory besides its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryInfo<'a> {
    /// The planner's name (truncated to 31 bytes on the wire).
    pub planner: &'a str,
    /// 3 or 6.
    pub dof_count: usize,
    /// Time between samples (s).
    pub sample_period: f64,
    /// Outcome.
    pub status: TrajectoryStatus,
}

/// Publishes trajectories on one service.
#[derive(Debug)]
pub struct TrajectoryPublisher {
    endpoint: TrajectoryEndpoint,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Payload, TrajectoryHeader>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    /// Woken by joining subscribers.
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    publisher_id: u64,
    sequence: u64,
}

impl TrajectoryPublisher {
    /// Creates or opens `service` and a publisher on it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let endpoint = TrajectoryEndpoint::open(service, "trajectory")?;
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

    /// Publishes one trajectory: the samples are written once, straight into shared memory,
    /// and every subscriber is woken. Returns its sequence number.
    pub fn publish(&mut self, info: &TrajectoryInfo<'_>, samples: &[Sample]) -> Result<u64, TransportError> {
        self.prepare(info, samples)?.send()
    }

    /// Writes a trajectory into shared memory and seals it (header, checksum) without sending
    /// it yet: [`PreparedTrajectory::send`] then only hands it over. Latency-critical callers
    /// prepare ahead; [`Self::publish`] does both.
    pub fn prepare(
        &mut self,
        info: &TrajectoryInfo<'_>,
        samples: &[Sample],
    ) -> Result<PreparedTrajectory<'_>, TransportError> {
        let invalid =
            |message: String| TransportError::Invalid { service: self.endpoint.name.clone(), message };
        if info.dof_count != 3 && info.dof_count != 6 {
            return Err(invalid(format!("dof_count must be 3 or 6, got {}", info.dof_count)));
        }
        if !(info.sample_period.is_finite() && info.sample_period > 0.0) {
            return Err(invalid(format!("sample period must be > 0 s, got {}", info.sample_period)));
        }
        self.check_room(samples.len())?;
        let sequence = self.sequence + 1;
        let loan = self
            .publisher
            .loan_slice_uninit(samples.len())
            .map_err(|e| self.endpoint.port_error("loan", &e))?;
        let mut sample = loan.write_from_fn(|i| WireSample::from(&samples[i]));
        self.seal(&mut sample, info, sequence);
        Ok(PreparedTrajectory { publisher: self, sample, sequence })
    }

    /// A loan for a planner to write its samples into, in place in shared memory: hand it
    /// to `Planner::plan` as the output buffer (it is a `SampleBuffer`), then
    /// [`TrajectoryLoan::seal`] and send it, or drop it to discard it. No copy is made.
    pub fn loan(&mut self) -> TrajectoryLoan<'_> {
        TrajectoryLoan { publisher: self, sample: None, error: None }
    }

    /// Refuses `count` samples that /dev/shm has no room for: a segment on a full tmpfs
    /// maps fine and faults (SIGBUS) when written. Growing the segment briefly holds the old
    /// and the new one.
    fn check_room(&self, count: usize) -> Result<(), TransportError> {
        let needed = 2 * (count * size_of::<WireSample>()) as u64;
        match shared_memory_free() {
            Some(free) if needed > free => Err(TransportError::Invalid {
                service: self.endpoint.name.clone(),
                message: format!(
                    "{count} samples need {} MiB of shared memory and {SHARED_MEMORY_DIR} has {} MiB free",
                    needed >> 20,
                    free >> 20
                ),
            }),
            _ => Ok(()),
        }
    }

    /// Writes the header, with its checksum over the samples now in `sample`.
    fn seal(
        &self,
        sample: &mut iceoryx2::sample_mut::SampleMut<ipc::Service, Payload, TrajectoryHeader>,
        info: &TrajectoryInfo<'_>,
        sequence: u64,
    ) {
        let payload = sample.payload();
        let mut header = TrajectoryHeader {
            magic: MAGIC,
            format_version: FORMAT_VERSION,
            publisher_id: self.publisher_id,
            sequence,
            planner: planner_name(info.planner),
            dof_count: info.dof_count as u32,
            dof_mask: (1u32 << info.dof_count) - 1,
            sample_count: payload.len() as u64,
            sample_period_s: info.sample_period,
            start_time_s: payload.first().map_or(0.0, |s| s.t),
            status: info.status as u32,
            reserved: 0,
            checksum: 0,
            send_time_ns: 0,
        };
        header.checksum = checksum(&header, payload);
        *sample.user_header_mut() = header;
    }
}

/// Shared memory loaned for one trajectory, written in place by a planner (see
/// [`TrajectoryPublisher::loan`]).
pub struct TrajectoryLoan<'a> {
    publisher: &'a mut TrajectoryPublisher,
    sample: Option<iceoryx2::sample_mut::SampleMut<ipc::Service, Payload, TrajectoryHeader>>,
    /// Why the last allocation failed, for the caller (the planner only sees a PlanError).
    error: Option<TransportError>,
}

impl std::fmt::Debug for TrajectoryLoan<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrajectoryLoan").field("samples", &self.samples().len()).finish_non_exhaustive()
    }
}

impl<'a> TrajectoryLoan<'a> {
    /// The samples written so far (empty before the planner allocated).
    pub fn samples(&self) -> &[Sample] {
        self.sample.as_ref().map_or(&[], |s| wire::as_sdk_samples(s.payload()))
    }

    /// Why the shared memory could not be loaned, when that is why planning failed.
    pub fn take_error(&mut self) -> Option<TransportError> {
        self.error.take()
    }

    /// Seals the written samples (header, checksum) for sending.
    pub fn seal(self, info: &TrajectoryInfo<'_>) -> Result<PreparedTrajectory<'a>, TransportError> {
        let invalid = |message: String| TransportError::Invalid {
            service: self.publisher.endpoint.name.clone(),
            message,
        };
        if info.dof_count != 3 && info.dof_count != 6 {
            return Err(invalid(format!("dof_count must be 3 or 6, got {}", info.dof_count)));
        }
        if !(info.sample_period.is_finite() && info.sample_period > 0.0) {
            return Err(invalid(format!("sample period must be > 0 s, got {}", info.sample_period)));
        }
        let Some(mut sample) = self.sample else {
            return Err(invalid("no samples were written into the loan".into()));
        };
        let sequence = self.publisher.sequence + 1;
        self.publisher.seal(&mut sample, info, sequence);
        Ok(PreparedTrajectory { publisher: self.publisher, sample, sequence })
    }
}

impl humotion_sdk::SampleBuffer for TrajectoryLoan<'_> {
    fn allocate(&mut self, count: usize) -> Result<&mut [Sample], humotion_sdk::PlanError> {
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
        Ok(wire::as_sdk_samples_mut(sample.payload_mut()))
    }
}

/// A trajectory written and sealed in shared memory, not yet sent (see
/// [`TrajectoryPublisher::prepare`]). Dropping it discards it.
pub struct PreparedTrajectory<'a> {
    publisher: &'a mut TrajectoryPublisher,
    sample: iceoryx2::sample_mut::SampleMut<ipc::Service, Payload, TrajectoryHeader>,
    sequence: u64,
}

impl std::fmt::Debug for PreparedTrajectory<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PreparedTrajectory").field("sequence", &self.sequence).finish_non_exhaustive()
    }
}

impl PreparedTrajectory<'_> {
    /// Stamps the send time, hands the trajectory to every subscriber and wakes them.
    /// Returns its sequence number.
    pub fn send(mut self) -> Result<u64, TransportError> {
        self.sample.user_header_mut().send_time_ns = wire::now_ns();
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

/// A received trajectory, borrowed from shared memory until dropped.
#[derive(Debug)]
pub struct Trajectory {
    sample: iceoryx2::sample::Sample<ipc::Service, Payload, TrajectoryHeader>,
    missed: u64,
    restarted: bool,
}

impl Trajectory {
    /// The header.
    pub fn header(&self) -> &TrajectoryHeader {
        self.sample.user_header()
    }

    /// The samples, in place in shared memory.
    pub fn wire_samples(&self) -> &[WireSample] {
        self.sample.payload()
    }

    /// The samples as the SDK's [`Sample`]s (the same layout: no copy).
    pub fn samples(&self) -> &[Sample] {
        wire::as_sdk_samples(self.sample.payload())
    }

    /// Trajectories this subscriber missed between the previous one it received and this
    /// one (overwritten in its queue because it was slow, or published before it joined).
    pub fn missed(&self) -> u64 {
        self.missed
    }

    /// Whether this trajectory comes from a publisher this subscriber had not heard from
    /// (a publisher that restarted, or another one on the same service): `missed` then
    /// counts that publisher's trajectories before this one. Sequence numbers are tracked
    /// per publisher, so publishers taking turns on one service cause no false misses.
    pub fn publisher_restarted(&self) -> bool {
        self.restarted
    }
}

/// Receives trajectories from one service.
#[derive(Debug)]
pub struct TrajectorySubscriber {
    endpoint: TrajectoryEndpoint,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, Payload, TrajectoryHeader>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
    /// The last sequence received from each publisher heard from, most recent last.
    last: Vec<(u64, u64)>,
    verify: bool,
}

impl TrajectorySubscriber {
    /// Creates or opens `service` and subscribes to it. The last trajectory published
    /// before this call (if its publisher is still alive) is the first one received.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let endpoint = TrajectoryEndpoint::open(service, "trajectory")?;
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

    /// Whether received trajectories' checksums and values (finite, in time order) are
    /// verified (default: yes). The header checks (magic, version, counts) always run; the
    /// others read every byte, so a
    /// latency-critical subscriber next to a trusted publisher may skip it (iceoryx2 keeps a
    /// sent sample immutable; the checksum guards against foreign or broken writers).
    pub fn verify_checksums(&mut self, verify: bool) {
        self.verify = verify;
    }

    /// The next trajectory, waiting for it on the event service (no polling) up to `timeout`
    /// (`None`: forever). `Ok(None)` when the time ran out.
    pub fn next(&mut self, timeout: Option<Duration>) -> Result<Option<Trajectory>, TransportError> {
        let deadline = timeout.map(|t| std::time::Instant::now() + t);
        loop {
            if let Some(trajectory) = self.try_next()? {
                return Ok(Some(trajectory));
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

    /// The next trajectory if one is queued, without waiting.
    pub fn try_next(&mut self) -> Result<Option<Trajectory>, TransportError> {
        let Some(sample) = self.subscriber.receive().map_err(|e| self.endpoint.port_error("receive", &e))?
        else {
            return Ok(None);
        };
        let header = *sample.user_header();
        wire::validate(&header, sample.payload(), self.verify).map_err(|problem| match problem {
            wire::Problem::Version(found) => TransportError::Version {
                service: self.endpoint.name.clone(),
                found,
                expected: FORMAT_VERSION,
            },
            wire::Problem::Corrupt(message) => {
                TransportError::Corrupt { service: self.endpoint.name.clone(), message }
            }
        })?;
        let known = self.last.iter().position(|(publisher, _)| *publisher == header.publisher_id);
        let (missed, restarted) = match known {
            Some(i) => (header.sequence.saturating_sub(self.last[i].1 + 1), false),
            None if self.last.is_empty() => (0, false),
            None => (header.sequence.saturating_sub(1), true),
        };
        if let Some(i) = known {
            self.last.remove(i);
        }
        // A bounded memory of publishers: those long silent are forgotten first.
        if self.last.len() >= 4 * MAX_PUBLISHERS {
            self.last.remove(0);
        }
        self.last.push((header.publisher_id, header.sequence));
        Ok(Some(Trajectory { sample, missed, restarted }))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn service(test: &str) -> String {
        format!("humotion/test/{}/{test}", std::process::id())
    }

    fn trajectory(count: usize, seed: f64) -> Vec<Sample> {
        (0..count)
            .map(|i| {
                let t = i as f64 * 0.01;
                Sample {
                    t,
                    position: [seed + t, (t * 3.0).sin(), -t, 0.1, 0.2, 0.3],
                    velocity: [1.0, 3.0 * (t * 3.0).cos(), -1.0, 0.0, 0.0, 0.0],
                    acceleration: [0.0, -9.0 * (t * 3.0).sin(), 0.0, 0.0, 0.0, 0.0],
                }
            })
            .collect()
    }

    const INFO: TrajectoryInfo<'static> = TrajectoryInfo {
        planner: "fpc",
        dof_count: 6,
        sample_period: 0.01,
        status: TrajectoryStatus::Planned,
    };

    #[test]
    fn trajectories_arrive_bit_identical_in_order_and_a_late_subscriber_gets_the_last() {
        let name = service("roundtrip");
        let mut publisher = TrajectoryPublisher::open(&name).unwrap();
        let mut early = TrajectorySubscriber::open(&name).unwrap();
        let sent: Vec<Vec<Sample>> = [3, 1500, 5000].iter().map(|&n| trajectory(n, n as f64)).collect();
        for samples in &sent {
            publisher.publish(&INFO, samples).unwrap();
        }

        for (k, samples) in sent.iter().enumerate() {
            let got = early.next(Some(Duration::from_secs(5))).unwrap().unwrap();
            assert_eq!(got.header().sequence, k as u64 + 1);
            assert_eq!(got.header().planner(), "fpc");
            assert_eq!(got.missed(), 0);
            let bits = |s: &[Sample]| s.iter().flat_map(|s| s.position.map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(got.samples(), samples.as_slice());
            assert_eq!(bits(got.samples()), bits(samples));
        }
        assert!(early.try_next().unwrap().is_none());
        let mut late = TrajectorySubscriber::open(&name).unwrap();
        publisher.serve(Duration::from_millis(20)).unwrap();
        let last = late.next(Some(Duration::from_secs(5))).unwrap().unwrap();
        assert_eq!(last.header().sequence, 3);
        assert_eq!(last.samples().len(), 5000);
    }

    #[test]
    fn a_slow_subscriber_counts_what_it_missed() {
        let name = service("slow");
        let mut publisher = TrajectoryPublisher::open(&name).unwrap();
        let mut slow = TrajectorySubscriber::open(&name).unwrap();
        publisher.publish(&INFO, &trajectory(10, 0.0)).unwrap();
        assert_eq!(slow.try_next().unwrap().unwrap().header().sequence, 1);
        // Counting starts at the first trajectory received; now fall behind by five.
        let burst = SUBSCRIBER_QUEUE as u64 + 5;
        for k in 0..burst {
            publisher.publish(&INFO, &trajectory(10, k as f64)).unwrap();
        }
        let (mut received, mut missed) = (Vec::new(), 0);
        while let Some(t) = slow.try_next().unwrap() {
            received.push(t.header().sequence);
            missed += t.missed();
        }
        assert_eq!(*received.last().unwrap(), burst + 1, "the newest is kept");
        assert_eq!(received.len() as u64 + missed, burst, "{received:?} + {missed} missed");
        assert_eq!(missed, 5, "the queue holds {SUBSCRIBER_QUEUE}");
    }

    #[test]
    fn two_publishers_taking_turns_cause_no_false_misses() {
        let name = service("two-publishers");
        let mut a = TrajectoryPublisher::open(&name).unwrap();
        let mut b = TrajectoryPublisher::open(&name).unwrap();
        let mut subscriber = TrajectorySubscriber::open(&name).unwrap();
        assert_eq!(subscriber.publishers(), 2);
        // Received in turn, as a listener between two planners sees them.
        let mut received = Vec::new();
        for k in 0..3 {
            for (publisher, count) in [(&mut a, 10), (&mut b, 20)] {
                publisher.publish(&INFO, &trajectory(count, k as f64)).unwrap();
                let t = subscriber.try_next().unwrap().unwrap();
                received.push((t.samples().len(), t.header().sequence, t.missed(), t.publisher_restarted()));
            }
        }
        assert_eq!(
            received,
            [
                (10, 1, 0, false),
                (20, 1, 0, true),
                (10, 2, 0, false),
                (20, 2, 0, false),
                (10, 3, 0, false),
                (20, 3, 0, false)
            ]
        );
    }

    #[test]
    fn a_service_of_another_type_is_named_in_the_error() {
        let name = service("other-type");
        let _state = crate::arm_state::ArmStatePublisher::open(&name).unwrap();
        let e = TrajectorySubscriber::open(&name).unwrap_err().to_string();
        assert!(
            e.contains("cannot open it as a humotion trajectory service (TrajectoryHeader header"),
            "{e}"
        );
        assert!(
            e.contains("differs in user header `humotion::ArmStateHeader/v1` (humotion: `humotion::TrajectoryHeader/v1`)"),
            "{e}"
        );
        assert!(!e.contains("another version of humotion"), "{e}");
    }

    /// Sends a raw message on `name`'s service with `edit` applied to a valid header, and keeps
    /// the publisher (its segment holds the sample) until `read` says the subscriber is done.
    fn send_raw(
        name: &str,
        edit: impl Fn(&mut TrajectoryHeader),
        samples: &[Sample],
        read: std::sync::mpsc::Receiver<()>,
    ) {
        let endpoint = TrajectoryEndpoint::open(name, "trajectory").unwrap();
        let publisher = endpoint.pubsub.publisher_builder().initial_max_slice_len(64).create().unwrap();
        let notifier = endpoint.event.notifier_builder().create().unwrap();
        let loan = publisher.loan_slice_uninit(samples.len()).unwrap();
        let mut sample = loan.write_from_fn(|i| WireSample::from(&samples[i]));
        let mut header = TrajectoryHeader {
            magic: MAGIC,
            format_version: FORMAT_VERSION,
            publisher_id: 99,
            sequence: 1,
            planner: planner_name("raw"),
            dof_count: 3,
            dof_mask: 7,
            sample_count: samples.len() as u64,
            sample_period_s: 0.01,
            ..Default::default()
        };
        header.checksum = checksum(&header, sample.payload());
        edit(&mut header);
        *sample.user_header_mut() = header;
        sample.send().unwrap();
        notifier.notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT)).unwrap();
        read.recv_timeout(Duration::from_secs(30)).expect("the subscriber reads within 30 s");
    }

    #[test]
    fn other_format_versions_and_corrupt_messages_are_refused_by_name() {
        for (test, edit, expect) in [
            (
                "version",
                (|h: &mut TrajectoryHeader| h.format_version = 2) as fn(&mut TrajectoryHeader),
                "format version 2",
            ),
            ("checksum", |h: &mut TrajectoryHeader| h.checksum ^= 1, "checksum"),
            ("magic", |h: &mut TrajectoryHeader| h.magic = 0, "magic"),
        ] {
            let name = service(test);
            let mut subscriber = TrajectorySubscriber::open(&name).unwrap();
            let (done, read) = std::sync::mpsc::channel();
            let sender = {
                let name = name.clone();
                std::thread::spawn(move || send_raw(&name, edit, &trajectory(4, 0.0), read))
            };
            let error = subscriber.next(Some(Duration::from_secs(5))).unwrap_err();
            done.send(()).unwrap();
            let text = error.to_string();
            assert!(text.contains(&name) && text.contains(expect), "{test}: {text}");
            if test == "version" {
                assert!(matches!(error, TransportError::Version { found: 2, expected: FORMAT_VERSION, .. }));
            }
            sender.join().unwrap();
        }
    }

    #[test]
    fn a_service_of_another_message_type_is_refused_at_open() {
        let name = service("foreign");
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let _foreign = node
            .service_builder(&name.as_str().try_into().unwrap())
            .publish_subscribe::<[u64]>()
            .open_or_create()
            .unwrap();
        let error = TrajectorySubscriber::open(&name).unwrap_err();
        assert!(matches!(error, TransportError::Service { .. }), "{error}");
        assert!(error.to_string().contains(&name), "{error}");
    }

    #[test]
    fn nothing_arrives_within_a_timeout_when_nothing_is_published() {
        let mut subscriber = TrajectorySubscriber::open(&service("quiet")).unwrap();
        let start = std::time::Instant::now();
        assert!(subscriber.next(Some(Duration::from_millis(50))).unwrap().is_none());
        assert!(start.elapsed() >= Duration::from_millis(50));
    }

    #[test]
    fn bad_requests_are_refused_with_the_service_named() {
        let name = service("invalid");
        let mut publisher = TrajectoryPublisher::open(&name).unwrap();
        let error =
            publisher.publish(&TrajectoryInfo { dof_count: 4, ..INFO }, &trajectory(3, 0.0)).unwrap_err();
        assert!(error.to_string().contains(&name) && error.to_string().contains("dof_count"), "{error}");
        assert!(
            matches!(TrajectoryPublisher::open(""), Err(TransportError::InvalidName(name)) if name.is_empty())
        );
    }
}
