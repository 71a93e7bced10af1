//! The obstacle-state service: where the obstacles of a scene are now and how fast they
//! move, published by a tracker (or `humotion obstacles`, which plays a scene's motions
//! back) and read by an online replanner (`humotion replan --obstacles`) every cycle.
//!
//! One message is the whole scene at one instant: an [`ObstacleStatesHeader`] and one
//! [`ObstacleState`] per obstacle, in the order of the reader's `[[obstacles]]`: each
//! obstacle's displacement from where the configuration writes it, and its velocity. The
//! shapes stay in the configuration; only their motion travels. A tracker publishes
//! continually; a reader that joins gets the latest state with the next publish (history 1,
//! which iceoryx2 hands over when the publisher updates its connections, as every publish
//! does first). Same conventions as trajectories: `repr(C)`,
//! SI units, little endian, the format version in the iceoryx2 type names and the header,
//! an event service of the same name notified after each message.

use std::time::Duration;

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::{Endpoint, TRAJECTORY_EVENT, TransportError};

/// Format version of obstacle-state messages (also the `/vN` of their type names).
pub const OBSTACLES_VERSION: u32 = 1;
/// `"HMOS"`.
pub const OBSTACLES_MAGIC: u32 = u32::from_le_bytes(*b"HMOS");
/// Most obstacles one message carries (the request limit).
pub const MAX_OBSTACLE_STATES: usize = humotion_sdk::limits::OBSTACLES;

/// The header of one scene state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("humotion::ObstacleStatesHeader/v1")]
pub struct ObstacleStatesHeader {
    /// [`OBSTACLES_MAGIC`].
    pub magic: u32,
    /// [`OBSTACLES_VERSION`].
    pub format_version: u32,
    /// 1, 2, … per publisher.
    pub sequence: u64,
    /// Obstacles in the slice.
    pub obstacle_count: u64,
    /// The publisher's time of the state (s since it started publishing): for the record,
    /// a reader takes the latest state as the state now.
    pub stamp_s: f64,
}

impl Default for ObstacleStatesHeader {
    fn default() -> Self {
        Self {
            magic: OBSTACLES_MAGIC,
            format_version: OBSTACLES_VERSION,
            sequence: 0,
            obstacle_count: 0,
            stamp_s: 0.0,
        }
    }
}

/// One obstacle's state (48 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("humotion::ObstacleState/v1")]
pub struct ObstacleState {
    /// Displacement of the whole shape from where the configuration writes it (m).
    pub offset: [f64; 3],
    /// Its velocity (m/s).
    pub velocity: [f64; 3],
}

/// A received scene state.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleStates {
    /// The message's sequence number.
    pub sequence: u64,
    /// The publisher's time of the state (s).
    pub stamp_s: f64,
    /// One state per obstacle.
    pub states: Vec<ObstacleState>,
}

/// Why a header does not describe `count` states, or the states are not usable.
fn problem(header: &ObstacleStatesHeader, states: &[ObstacleState]) -> Option<String> {
    if header.magic != OBSTACLES_MAGIC {
        return Some(format!("magic {:#010x}, expected {OBSTACLES_MAGIC:#010x}", header.magic));
    }
    if header.format_version != OBSTACLES_VERSION {
        return Some(format!(
            "format version {}, this build reads version {OBSTACLES_VERSION}",
            header.format_version
        ));
    }
    if header.obstacle_count != states.len() as u64 {
        return Some(format!("obstacle_count {} for {} states", header.obstacle_count, states.len()));
    }
    states_problem(states)
}

fn states_problem(states: &[ObstacleState]) -> Option<String> {
    if states.len() > MAX_OBSTACLE_STATES {
        return Some(format!("{} obstacles, at most {MAX_OBSTACLE_STATES}", states.len()));
    }
    use humotion_sdk::limits::{POSITION, VELOCITY};
    for (i, s) in states.iter().enumerate() {
        for (what, values, limit) in [("offset", &s.offset, POSITION), ("velocity", &s.velocity, VELOCITY)] {
            if let Some(d) = values.iter().position(|x| !(x.is_finite() && x.abs() <= limit)) {
                return Some(format!(
                    "obstacles[{i}].{what}[{d}] is {}: expected a finite value within ±{limit:e}",
                    values[d]
                ));
            }
        }
    }
    None
}

type Ports = Endpoint<ObstacleState, ObstacleStatesHeader>;

/// Publishes scene states.
pub struct ObstaclePublisher {
    ports: Ports,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, [ObstacleState], ObstacleStatesHeader>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    sequence: u64,
}

impl std::fmt::Debug for ObstaclePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstaclePublisher").field("service", &self.ports.name).finish_non_exhaustive()
    }
}

impl ObstaclePublisher {
    /// Creates or opens `service` and a publisher on it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let ports = Ports::open(service, "obstacle-state")?;
        let (publisher, notifier) = ports.publish(64)?;
        Ok(Self { ports, publisher, notifier, sequence: 0 })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.ports.name
    }

    /// Publishes the scene's `states` at the publisher's time `stamp_s`; returns the
    /// message's sequence number. States that a reader would refuse are refused here.
    pub fn publish(&mut self, stamp_s: f64, states: &[ObstacleState]) -> Result<u64, TransportError> {
        if let Some(message) = states_problem(states) {
            return Err(TransportError::Invalid { service: self.ports.name.clone(), message });
        }
        self.publisher.update_connections().map_err(|e| self.ports.port_error("connections", &e))?;
        self.sequence += 1;
        let header = ObstacleStatesHeader {
            magic: OBSTACLES_MAGIC,
            format_version: OBSTACLES_VERSION,
            sequence: self.sequence,
            obstacle_count: states.len() as u64,
            stamp_s,
        };
        let mut sample =
            self.publisher.loan_slice_uninit(states.len()).map_err(|e| self.ports.port_error("loan", &e))?;
        *sample.user_header_mut() = header;
        let sample = sample.write_from_fn(|i| states[i]);
        sample.send().map_err(|e| self.ports.port_error("send", &e))?;
        self.notifier
            .notify_with_custom_event_id(EventId::new(TRAJECTORY_EVENT))
            .map_err(|e| self.ports.port_error("notify", &e))?;
        Ok(self.sequence)
    }
}

/// Reads scene states.
pub struct ObstacleSubscriber {
    ports: Ports,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, [ObstacleState], ObstacleStatesHeader>,
    listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl std::fmt::Debug for ObstacleSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleSubscriber").field("service", &self.ports.name).finish_non_exhaustive()
    }
}

impl ObstacleSubscriber {
    /// Creates or opens `service` and subscribes to it.
    pub fn open(service: &str) -> Result<Self, TransportError> {
        let ports = Ports::open(service, "obstacle-state")?;
        let (subscriber, listener) = ports.subscribe()?;
        Ok(Self { ports, subscriber, listener })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.ports.name
    }

    /// The newest state that arrived since the last call, without waiting (`Ok(None)`
    /// when none did); older queued states are skipped. A message that does not check out
    /// is an error that says why.
    pub fn latest(&mut self) -> Result<Option<ObstacleStates>, TransportError> {
        let mut newest = None;
        while let Some(sample) =
            self.subscriber.receive().map_err(|e| self.ports.port_error("receive", &e))?
        {
            let header = sample.user_header();
            if let Some(message) = problem(header, sample.payload()) {
                return Err(TransportError::Corrupt {
                    service: self.ports.name.clone(),
                    kind: "obstacle state",
                    message,
                });
            }
            newest = Some(ObstacleStates {
                sequence: header.sequence,
                stamp_s: header.stamp_s,
                states: sample.payload().to_vec(),
            });
        }
        Ok(newest)
    }

    /// The newest state, waiting up to `timeout` for one to arrive; `Ok(None)` when the
    /// time ran out.
    pub fn wait(&mut self, timeout: Duration) -> Result<Option<ObstacleStates>, TransportError> {
        let deadline = std::time::Instant::now() + timeout;
        loop {
            if let Some(states) = self.latest()? {
                return Ok(Some(states));
            }
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.listener
                .timed_wait(|_| {}, left.min(Duration::from_millis(50)))
                .map_err(|e| self.ports.port_error("wait", &e))?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_arrive_as_sent_and_bad_ones_are_refused_by_field() {
        let service = format!("humotion/unit/{}/obstacle-states", std::process::id());
        let mut subscriber = ObstacleSubscriber::open(&service).unwrap();
        let mut publisher = ObstaclePublisher::open(&service).unwrap();
        let states = [
            ObstacleState { offset: [0.1, -0.2, 0.0], velocity: [0.0, 0.5, 0.0] },
            ObstacleState { offset: [0.0; 3], velocity: [-0.3, 0.0, 0.1] },
        ];
        assert_eq!(publisher.publish(0.25, &states).unwrap(), 1);
        let mut moved = states;
        moved[0].offset[1] += 0.05;
        assert_eq!(publisher.publish(0.35, &moved).unwrap(), 2);
        // Both queued: the newest is taken, the older skipped.
        let got = subscriber.wait(Duration::from_secs(5)).unwrap().expect("a state arrives");
        assert_eq!((got.sequence, got.stamp_s, got.states.as_slice()), (2, 0.35, &moved[..]));
        assert_eq!(subscriber.latest().unwrap(), None);
        let mut bad = states;
        bad[1].velocity[2] = f64::NAN;
        let error = publisher.publish(0.4, &bad).unwrap_err().to_string();
        assert!(error.contains("obstacles[1].velocity[2]"), "{error}");
        // A late reader gets the latest state with the next publish.
        let mut late = ObstacleSubscriber::open(&service).unwrap();
        assert_eq!(publisher.publish(0.45, &moved).unwrap(), 3);
        let got = late.wait(Duration::from_secs(5)).unwrap().expect("the state arrives");
        assert_eq!(got.sequence, 3);
    }

    #[test]
    fn headers_that_do_not_describe_their_states_are_named() {
        let states = [ObstacleState::default(); 2];
        let good = ObstacleStatesHeader {
            magic: OBSTACLES_MAGIC,
            format_version: OBSTACLES_VERSION,
            sequence: 1,
            obstacle_count: 2,
            stamp_s: 0.0,
        };
        assert_eq!(problem(&good, &states), None);
        assert!(
            problem(&ObstacleStatesHeader { obstacle_count: 3, ..good }, &states)
                .unwrap()
                .contains("for 2 states")
        );
        assert!(problem(&ObstacleStatesHeader { magic: 7, ..good }, &states).unwrap().contains("magic"));
        assert!(
            problem(&ObstacleStatesHeader { format_version: 2, ..good }, &states)
                .unwrap()
                .contains("version 2")
        );
        let far = [ObstacleState { offset: [2e3, 0.0, 0.0], velocity: [0.0; 3] }];
        let header = ObstacleStatesHeader { obstacle_count: 1, ..good };
        assert!(problem(&header, &far).unwrap().contains("obstacles[0].offset[0]"));
    }
}
