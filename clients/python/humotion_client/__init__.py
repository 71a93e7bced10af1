"""Receive humotion trajectories and arm states over iceoryx2 shared memory, from Python.

Built on the official iceoryx2 Python binding (the release humotion uses, 0.10), from the
wire format alone (docs in `framework/transport/src/lib.rs`): no humotion code runs here.

    from humotion_client import TrajectorySubscriber
    with TrajectorySubscriber("humotion/demo") as subscriber:
        trajectory = subscriber.next(timeout=5.0)     # None when nothing arrived in time
        print(trajectory.sequence, trajectory.position[:, :3])   # numpy views, no copy

A message stays valid while its `Trajectory` (or `ArmState`) is referenced: the numpy
arrays are views into the publisher's shared memory, and the sample goes back to the
publisher when the object is released (`release()` or garbage collection).
"""

from __future__ import annotations

import ctypes
import time
from typing import Optional

import iceoryx2 as iox2
import numpy as np

__all__ = [
    "ArmState",
    "ArmStateHeader",
    "ArmStateSample",
    "ArmStateSubscriber",
    "ChecksumError",
    "FORMAT_VERSION",
    "Trajectory",
    "TrajectoryHeader",
    "TrajectorySubscriber",
    "WireSample",
    "checksum",
]

FORMAT_VERSION = 1
MAGIC = int.from_bytes(b"HMTH", "little")
ARM_STATE_MAGIC = int.from_bytes(b"HMAS", "little")
MAX_JOINTS = 12

# Event ids on the event service of the same name.
TRAJECTORY_EVENT = 1  # a publisher sent a message
HELLO_EVENT = 2  # a subscriber joined: a waiting publisher hands it the last message

# Service settings every process on a humotion service must use (the first creates it).
MAX_PUBLISHERS = 4
MAX_SUBSCRIBERS = 8
SUBSCRIBER_QUEUE = 4
BORROWED_SAMPLES = 2
HISTORY = 1

F64 = ctypes.c_double


class TrajectoryHeader(ctypes.Structure):
    """The user header of a trajectory message (112 bytes)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("format_version", ctypes.c_uint32),
        ("publisher_id", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("planner", ctypes.c_uint8 * 32),
        ("dof_count", ctypes.c_uint32),
        ("dof_mask", ctypes.c_uint32),
        ("sample_count", ctypes.c_uint64),
        ("sample_period_s", F64),
        ("start_time_s", F64),
        ("status", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("checksum", ctypes.c_uint64),
        ("send_time_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "humotion::TrajectoryHeader/v1"


class WireSample(ctypes.Structure):
    """One trajectory sample (152 bytes): t, then position, velocity, acceleration of 6 DoFs."""

    _fields_ = [("t", F64), ("position", F64 * 6), ("velocity", F64 * 6), ("acceleration", F64 * 6)]

    @staticmethod
    def type_name() -> str:
        return "humotion::WireSample/v1"


class ArmStateHeader(ctypes.Structure):
    """The user header of an arm-state message (72 bytes)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("joint_count", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("trajectory_sequence", ctypes.c_uint64),
        ("sample_count", ctypes.c_uint64),
        ("period", F64),
        ("status", ctypes.c_uint32),
        ("collided", ctypes.c_uint32),
        ("final_position_error", F64),
        ("tracking_rms", F64),
        ("min_clearance", F64),
    ]

    @staticmethod
    def type_name() -> str:
        return "humotion::ArmStateHeader/v1"


class ArmStateSample(ctypes.Structure):
    """The arm at one control step (392 bytes)."""

    _fields_ = [
        ("t", F64),
        ("position", F64 * MAX_JOINTS),
        ("velocity", F64 * MAX_JOINTS),
        ("torque", F64 * MAX_JOINTS),
        ("hand", F64 * 6),
        ("reference", F64 * 6),
    ]

    @staticmethod
    def type_name() -> str:
        return "humotion::ArmStateSample/v1"


class ChecksumError(ValueError):
    """A trajectory whose checksum, magic, version or counts do not check out."""


_MASK = (1 << 64) - 1


def _rotl(x: int, r: int) -> int:
    r %= 64
    return ((x << r) | (x >> (64 - r))) & _MASK if r else x


def checksum(header: bytes, payload: bytes) -> int:
    """The message checksum: four interleaved Fletcher-style lanes over the little-endian
    u64 words of the header (with `checksum` and `send_time_ns` zeroed) followed by the
    payload; word i goes to lane i mod 4; a_k += w, b_k += a_k (mod 2^64); the result is
    XOR over k of rotl(a_k, 8k) ^ rotl(b_k, 8k + 32)."""
    words = np.frombuffer(bytes(header[:96]) + bytes(16) + bytes(payload), dtype="<u8")
    result = 0
    for k in range(4):
        lane = words[k::4]
        # a after each word is the running sum; b is the sum of those (all mod 2^64).
        with np.errstate(over="ignore"):
            running = np.cumsum(lane, dtype=np.uint64)
            a = int(running[-1]) if lane.size else 0
            b = int(np.sum(running, dtype=np.uint64)) if lane.size else 0
        result ^= _rotl(a, 8 * k) ^ _rotl(b, 8 * k + 32)
    return result


class _Endpoint:
    """The iceoryx2 ports of one humotion service: publish-subscribe and event."""

    def __init__(self, name: str, header_type: type, sample_type: type) -> None:
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        self.name = name
        self.node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
        service_name = iox2.ServiceName.new(name)
        self.pubsub = (
            self.node.service_builder(service_name)
            .publish_subscribe(iox2.Slice[sample_type])
            .user_header(header_type)
            .history_size(HISTORY)
            .subscriber_max_buffer_size(SUBSCRIBER_QUEUE)
            .subscriber_max_borrowed_samples(BORROWED_SAMPLES)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .enable_safe_overflow(True)
            .open_or_create()
        )
        self.event = (
            self.node.service_builder(service_name)
            .event()
            .max_notifiers(MAX_PUBLISHERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .open_or_create()
        )
        self.subscriber = self.pubsub.subscriber_builder().create()
        self.listener = self.event.listener_builder().create()
        # Announce ourselves: a publisher that is serving hands us its last message.
        self.hello = self.event.notifier_builder().create()
        self.hello.notify_with_custom_event_id(iox2.EventId.new(HELLO_EVENT))

    def receive(self, timeout: Optional[float]):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            sample = self.subscriber.receive()
            if sample is not None:
                return sample
            if deadline is None:
                self.listener.blocking_wait()
                continue
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.listener.timed_wait(iox2.Duration.from_micros(max(1, int(left * 1e6))))


def _view(address: int, count: int, sample_type: type) -> np.ndarray:
    """A structured numpy view of `count` samples at `address` (no copy)."""
    size = ctypes.sizeof(sample_type)
    buffer = (ctypes.c_uint8 * (count * size)).from_address(address) if count else bytearray()
    dtype = np.dtype([(name, np.float64, (ctypes.sizeof(t) // 8,)) if ctypes.sizeof(t) > 8 else (name, np.float64)
                      for name, t in sample_type._fields_])
    assert dtype.itemsize == size
    return np.frombuffer(buffer, dtype=dtype, count=count)


class Trajectory:
    """A received trajectory, in place in shared memory while this object lives."""

    def __init__(self, sample, verify: bool) -> None:
        self._sample = sample
        header = sample.user_header().contents
        self.header = header
        count = header.sample_count
        address = sample.payload_ptr
        if header.magic != MAGIC:
            raise ChecksumError(f"magic {header.magic:#010x}, expected {MAGIC:#010x}")
        if header.format_version != FORMAT_VERSION:
            raise ChecksumError(f"format version {header.format_version}, this client reads {FORMAT_VERSION}")
        self.samples = _view(address, count, WireSample)
        if verify:
            header_bytes = ctypes.string_at(ctypes.addressof(header), ctypes.sizeof(TrajectoryHeader))
            payload = ctypes.string_at(address, count * ctypes.sizeof(WireSample)) if count else b""
            computed = checksum(header_bytes, payload)
            if computed != header.checksum:
                raise ChecksumError(f"checksum {header.checksum:#018x}, computed {computed:#018x}")

    @property
    def sequence(self) -> int:
        return self.header.sequence

    @property
    def planner(self) -> str:
        return bytes(self.header.planner).split(b"\0", 1)[0].decode("utf-8", "replace")

    @property
    def dof_count(self) -> int:
        return self.header.dof_count

    @property
    def t(self) -> np.ndarray:
        return self.samples["t"]

    @property
    def position(self) -> np.ndarray:
        return self.samples["position"]

    @property
    def velocity(self) -> np.ndarray:
        return self.samples["velocity"]

    @property
    def acceleration(self) -> np.ndarray:
        return self.samples["acceleration"]

    def release(self) -> None:
        """Hands the message back to its publisher; the arrays must not be used after."""
        self.samples = None
        self._sample = None


class TrajectorySubscriber:
    """Subscribes to the humotion trajectory service `name`."""

    def __init__(self, name: str, verify_checksums: bool = True) -> None:
        self._ports = _Endpoint(name, TrajectoryHeader, WireSample)
        self.verify = verify_checksums

    def next(self, timeout: Optional[float] = None) -> Optional[Trajectory]:
        """The next trajectory, waiting at most `timeout` seconds (None: for ever)."""
        sample = self._ports.receive(timeout)
        return None if sample is None else Trajectory(sample, self.verify)

    def close(self) -> None:
        self._ports = None

    def __enter__(self) -> "TrajectorySubscriber":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class ArmState:
    """A received arm state: the summary header and the state at every control step."""

    def __init__(self, sample) -> None:
        self._sample = sample
        self.header = sample.user_header().contents
        if self.header.magic != ARM_STATE_MAGIC or self.header.joint_count > MAX_JOINTS:
            raise ChecksumError("arm-state header does not check out")
        self.samples = _view(sample.payload_ptr, self.header.sample_count, ArmStateSample)

    @property
    def joints(self) -> int:
        return self.header.joint_count

    @property
    def position(self) -> np.ndarray:
        return self.samples["position"][:, : self.joints]

    def release(self) -> None:
        self.samples = None
        self._sample = None


class ArmStateSubscriber:
    """Subscribes to a humotion arm-state service (`sim --subscribe`'s SERVICE/arm_state)."""

    def __init__(self, name: str) -> None:
        self._ports = _Endpoint(name, ArmStateHeader, ArmStateSample)

    def next(self, timeout: Optional[float] = None) -> Optional[ArmState]:
        sample = self._ports.receive(timeout)
        return None if sample is None else ArmState(sample)

    def close(self) -> None:
        self._ports = None

    def __enter__(self) -> "ArmStateSubscriber":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
