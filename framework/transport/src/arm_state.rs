//! The arm-state service: what a simulator (or a robot driver) executing trajectories
//! publishes back. One message per executed trajectory: an [`ArmStateHeader`] with the
//! execution's summary, followed by the arm's state at every control step
//! ([`ArmStateSample`]). Same conventions as trajectories: `repr(C)`, SI units, little
//! endian, the format version in the iceoryx2 type names, an event service of the same name
//! that announces each message.

use std::time::Duration;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::{Endpoint, HELLO_EVENT, TRAJECTORY_EVENT, TransportError};

/// Most joints an arm state carries.
pub const MAX_JOINTS: usize = 12;
/// `"HMAS"`.
pub const ARM_STATE_MAGIC: u32 = u32::from_le_bytes(*b"HMAS");

/// Summary of one executed trajectory.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::ArmStateHeader/v1")]
pub struct ArmStateHeader {
    /// [`ARM_STATE_MAGIC`].
    pub magic: u32,
    /// Joints per sample (≤ [`MAX_JOINTS`]).
    pub joint_count: u32,
    /// Sequence of this message on its service (from 1).
    pub sequence: u64,
    /// Sequence number of the trajectory that was executed (its publisher's numbering).
    pub trajectory_sequence: u64,
    /// Samples in the slice.
    pub sample_count: u64,
    /// Control period (s).
    pub period: f64,
    /// 0: executed and ok; 1: the executor refused or aborted it (see the samples it did
    /// run); 2: executed, but not ok (missed goal, joint limit, saturation or collision; the
    /// executor says which).
    pub status: u32,
    /// Whether any arm link touched an obstacle (1) or not (0).
    pub collided: u32,
    /// Hand position error at the trajectory's final time (m).
    pub final_position_error: f64,
    /// RMS hand position tracking error over the trajectory (m).
    pub tracking_rms: f64,
    /// Smallest arm-link clearance from any obstacle over the run (m; +inf without obstacles).
    pub min_clearance: f64,
}

/// The arm at one control step.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::ArmStateSample/v1")]
pub struct ArmStateSample {
    /// Time since the start of the execution (s).
    pub t: f64,
    /// Joint positions (rad or m); entries past `joint_count` are zero.
    pub position: [f64; MAX_JOINTS],
    /// Joint velocities.
    pub velocity: [f64; MAX_JOINTS],
    /// Applied joint torques (N·m or N).
    pub torque: [f64; MAX_JOINTS],
    /// Hand position (m) and roll, pitch, yaw (rad).
    pub hand: [f64; 6],
    /// Reference hand pose at `t`.
    pub reference: [f64; 6],
}

type Payload = [ArmStateSample];

type Ports = Endpoint<ArmStateSample, ArmStateHeader>;

/// Publishes executed trajectories' arm states.
pub struct ArmStatePublisher {
    ports: Ports,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, Payload, ArmStateHeader>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    sequence: u64,
}

impl std::fmt::Debug for ArmStatePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ArmStatePublisher").field("service", &self.ports.name).finish_non_exhaustive()
    }
}

impl ArmStatePublisher {
    /// Creates or opens `service` and a publisher on it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let ports = Ports::open(service, "arm-state")?;
        let publisher = ports
            .pubsub
            .publisher_builder()
            .initial_max_slice_len(4096)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ports.port_error("publisher", &e))?;
        let notifier =
            ports.event.notifier_builder().create().map_err(|e| ports.port_error("notifier", &e))?;
        Ok(Self { ports, publisher, notifier, sequence: 0 })
    }

    /// Publishes one execution; `header`'s magic, sequence and sample count are filled in.
    pub fn publish(
        &mut self,
        mut header: ArmStateHeader,
        samples: &[ArmStateSample],
    ) -> Result<u64, TransportError> {
        if header.joint_count as usize > MAX_JOINTS {
            return Err(TransportError::Invalid {
                service: self.ports.name.clone(),
                message: format!(
                    "{} joints; the arm-state format carries at most {MAX_JOINTS}",
                    header.joint_count
                ),
            });
        }
        self.publisher.update_connections().map_err(|e| self.ports.port_error("connections", &e))?;
        self.sequence += 1;
        header.magic = ARM_STATE_MAGIC;
        header.sequence = self.sequence;
        header.sample_count = samples.len() as u64;
        let mut sample =
            self.publisher.loan_slice_uninit(samples.len()).map_err(|e| self.ports.port_error("loan", &e))?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_slice(samples);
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
    /// The summary.
    pub fn header(&self) -> &ArmStateHeader {
        self.sample.user_header()
    }

    /// The arm at every control step.
    pub fn samples(&self) -> &[ArmStateSample] {
        self.sample.payload()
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
        let subscriber =
            ports.pubsub.subscriber_builder().create().map_err(|e| ports.port_error("subscriber", &e))?;
        let listener =
            ports.event.listener_builder().create().map_err(|e| ports.port_error("listener", &e))?;
        let hello = ports.event.notifier_builder().create().map_err(|e| ports.port_error("notifier", &e))?;
        hello
            .notify_with_custom_event_id(EventId::new(HELLO_EVENT))
            .map_err(|e| ports.port_error("hello", &e))?;
        Ok(Self { ports, subscriber, listener })
    }

    /// The next execution, waiting up to `timeout`; `Ok(None)` when the time ran out.
    pub fn next(&mut self, timeout: Duration) -> Result<Option<ArmState>, TransportError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(sample) =
                self.subscriber.receive().map_err(|e| self.ports.port_error("receive", &e))?
            {
                let header = sample.user_header();
                if header.magic != ARM_STATE_MAGIC
                    || header.sample_count != sample.payload().len() as u64
                    || header.joint_count as usize > MAX_JOINTS
                {
                    return Err(TransportError::Corrupt {
                        service: self.ports.name.clone(),
                        message: "arm-state header does not match its samples".into(),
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
