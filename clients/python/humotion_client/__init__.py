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
    "ARM_STATE_VERSION",
    "ArmState",
    "ArmStateHeader",
    "ArmStateSubscriber",
    "ArmStateValue",
    "ChecksumError",
    "FORMAT_VERSION",
    "OBSTACLES_VERSION",
    "ObstaclePublisher",
    "ObstacleState",
    "ObstacleStatesHeader",
    "PIECES_VERSION",
    "PiecesHeader",
    "PiecesSubscriber",
    "PiecewiseTrajectory",
    "Trajectory",
    "TrajectoryHeader",
    "TrajectorySubscriber",
    "WirePiece",
    "WireSample",
    "checksum",
]

FORMAT_VERSION = 1
MAGIC = int.from_bytes(b"HMTH", "little")
ARM_STATE_MAGIC = int.from_bytes(b"HMAS", "little")
ARM_STATE_VERSION = 2
PIECES_MAGIC = int.from_bytes(b"HMTP", "little")
PIECES_VERSION = 1
OBSTACLES_MAGIC = int.from_bytes(b"HMOS", "little")
OBSTACLES_VERSION = 1
MAX_JOINTS = 12
MAX_DISTANCES = 4096
NAMES_LEN = 1024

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


class PiecesHeader(ctypes.Structure):
    """The user header of a pieces message (112 bytes)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("format_version", ctypes.c_uint32),
        ("publisher_id", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("planner", ctypes.c_uint8 * 32),
        ("dof_count", ctypes.c_uint32),
        ("dof_mask", ctypes.c_uint32),
        ("piece_count", ctypes.c_uint64),
        ("end_time_s", F64),
        ("sample_period_s", F64),
        ("status", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("checksum", ctypes.c_uint64),
        ("send_time_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "humotion::PiecesHeader/v1"


class WirePiece(ctypes.Structure):
    """One cubic piece (200 bytes): its start time, then coefficients[j][d] of s^j, DoF d."""

    _fields_ = [("start", F64), ("coefficients", (F64 * 6) * 4)]

    @staticmethod
    def type_name() -> str:
        return "humotion::WirePiece/v1"


class ArmStateHeader(ctypes.Structure):
    """The user header of an arm-state message (1112 bytes): the summary and the column names."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("format_version", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("trajectory_sequence", ctypes.c_uint64),
        ("step_count", ctypes.c_uint64),
        ("joint_count", ctypes.c_uint32),
        ("capsule_count", ctypes.c_uint32),
        ("obstacle_count", ctypes.c_uint32),
        ("row_len", ctypes.c_uint32),
        ("period", F64),
        ("status", ctypes.c_uint32),
        ("collided", ctypes.c_uint32),
        ("final_position_error", F64),
        ("tracking_rms", F64),
        ("min_clearance", F64),
        ("names", ctypes.c_uint8 * NAMES_LEN),
    ]

    @staticmethod
    def type_name() -> str:
        return "humotion::ArmStateHeader/v2"


class ArmStateValue(ctypes.Structure):
    """One value of an arm-state row (8 bytes)."""

    _fields_ = [("value", F64)]

    @staticmethod
    def type_name() -> str:
        return "humotion::ArmStateValue/v2"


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


def _open_services(name: str, header_type: type, sample_type: type):
    """A node, and the publish-subscribe and event services `name` with humotion's settings."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    service_name = iox2.ServiceName.new(name)
    pubsub = (
        node.service_builder(service_name)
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
    event = (
        node.service_builder(service_name)
        .event()
        .max_notifiers(MAX_PUBLISHERS)
        .max_listeners(MAX_SUBSCRIBERS)
        .open_or_create()
    )
    return node, pubsub, event


class _Endpoint:
    """The iceoryx2 ports of one humotion service: publish-subscribe and event."""

    def __init__(self, name: str, header_type: type, sample_type: type) -> None:
        self.name = name
        self.node, self.pubsub, self.event = _open_services(name, header_type, sample_type)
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


def _slice_bytes(sample) -> int:
    """Bytes in a received sample's slice. The 0.10 binding's `Slice.len()` counts bytes, not
    elements (iceoryx2 issue #1533, open); the pin in requirements.txt keeps it so."""
    return sample.payload().len()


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
        # The header's count must be the slice's: a view past the slice would read other memory.
        size = ctypes.sizeof(WireSample)
        if _slice_bytes(sample) != count * size:
            raise ChecksumError(f"sample_count {count}, but the slice holds {_slice_bytes(sample) / size:g} samples")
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


class PiecewiseTrajectory:
    """A received trajectory as cubic pieces, in place in shared memory while this object
    lives. Evaluate it at any times with `at`, or sample it with `sample`."""

    def __init__(self, sample, verify: bool) -> None:
        self._sample = sample
        header = sample.user_header().contents
        self.header = header
        count = header.piece_count
        if header.magic != PIECES_MAGIC:
            raise ChecksumError(f"magic {header.magic:#010x}, expected {PIECES_MAGIC:#010x}")
        if header.format_version != PIECES_VERSION:
            raise ChecksumError(f"format version {header.format_version}, this client reads {PIECES_VERSION}")
        size = ctypes.sizeof(WirePiece)
        if count < 1 or _slice_bytes(sample) != count * size:
            raise ChecksumError(f"piece_count {count}, but the slice holds {_slice_bytes(sample) / size:g} pieces")
        if header.dof_count not in (3, 6):
            raise ChecksumError(f"dof_count {header.dof_count}")
        address = sample.payload_ptr
        self.pieces = _view(address, count, WirePiece)
        if verify:
            header_bytes = ctypes.string_at(ctypes.addressof(header), ctypes.sizeof(PiecesHeader))
            computed = checksum(header_bytes, ctypes.string_at(address, count * size))
            if computed != header.checksum:
                raise ChecksumError(f"checksum {header.checksum:#018x}, computed {computed:#018x}")
        # What can be evaluated: increasing starts, the end after the last, finite coefficients,
        # zeros past dof_count (the protocol's reader checks).
        starts = self.starts
        if not (np.all(np.diff(starts) > 0) and header.end_time_s > starts[-1] and np.all(np.isfinite(starts))):
            raise ChecksumError("piece start times do not increase up to end_time_s")
        c = self.coefficients
        if not np.all(np.isfinite(c)) or np.any(c[:, :, header.dof_count:] != 0):
            raise ChecksumError("a coefficient is not finite, or not zero past dof_count")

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
    def starts(self) -> np.ndarray:
        return self.pieces["start"]

    @property
    def coefficients(self) -> np.ndarray:
        """(pieces, 4, 6): coefficient j of DoF d of each piece, a view of shared memory."""
        return self.pieces["coefficients"].reshape(-1, 4, 6)

    @property
    def span(self) -> tuple[float, float]:
        return float(self.starts[0]), float(self.header.end_time_s)

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration (each (len(t), dof_count)) at the times `t`,
        from the piece holding each (the first or last piece outside the span)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.starts) - 1)
        s = (t - self.starts[k])[:, None]
        c = self.coefficients[k][:, :, : self.dof_count]
        c0, c1, c2, c3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        position = c0 + s * (c1 + s * (c2 + s * c3))
        velocity = c1 + s * (2.0 * c2 + s * 3.0 * c3)
        acceleration = 2.0 * c2 + s * 6.0 * c3
        return position, velocity, acceleration

    def sample(self, period: Optional[float] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Times i * period from the start (the last exactly at the end; default period: the
        header's, the request's) and position, velocity, acceleration there."""
        period = self.header.sample_period_s if period is None else period
        start, end = self.span
        steps = (end - start) / period
        count = int(round(steps)) if abs(steps - round(steps)) < 1e-9 * max(steps, 1.0) else int(np.ceil(steps))
        t = start + np.arange(count + 1, dtype=np.float64) / (1.0 / period)
        t[-1] = end
        return (t, *self.at(t))

    def release(self) -> None:
        """Hands the message back to its publisher; the arrays must not be used after."""
        self.pieces = None
        self._sample = None


class PiecesSubscriber:
    """Subscribes to the humotion pieces service `name` (`plan --publish NAME --wire pieces`)."""

    def __init__(self, name: str, verify_checksums: bool = True) -> None:
        self._ports = _Endpoint(name, PiecesHeader, WirePiece)
        self.verify = verify_checksums

    def next(self, timeout: Optional[float] = None) -> Optional[PiecewiseTrajectory]:
        """The next trajectory, waiting at most `timeout` seconds (None: for ever)."""
        sample = self._ports.receive(timeout)
        return None if sample is None else PiecewiseTrajectory(sample, self.verify)

    def close(self) -> None:
        self._ports = None

    def __enter__(self) -> "PiecesSubscriber":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class ArmState:
    """A received arm state: the summary header and one row per control step.

    `rows` is a (step_count, row_len) numpy view of the shared memory whose columns are
    `columns`, exactly `humotion sim --out`'s arm.csv: t, q_JOINT…, qd_JOINT…, tau_JOINT…,
    hand_x … hand_yaw, ref_x … ref_yaw, d_CAPSULE_OBSTACLE (m)."""

    def __init__(self, sample) -> None:
        self._sample = sample
        header = sample.user_header().contents
        self.header = header
        if header.magic != ARM_STATE_MAGIC:
            raise ChecksumError(f"arm state: magic {header.magic:#010x}, expected {ARM_STATE_MAGIC:#010x}")
        if header.format_version != ARM_STATE_VERSION:
            raise ChecksumError(
                f"arm state: format version {header.format_version}, this client reads {ARM_STATE_VERSION}"
            )
        joints, capsules, obstacles = header.joint_count, header.capsule_count, header.obstacle_count
        row_len = 13 + 3 * joints + capsules * obstacles
        if joints > MAX_JOINTS or capsules * obstacles > MAX_DISTANCES or header.row_len != row_len:
            raise ChecksumError(
                f"arm state: row_len {header.row_len} for {joints} joints, {capsules} capsules, {obstacles} obstacles"
            )
        values = _slice_bytes(sample) // 8
        if _slice_bytes(sample) != header.step_count * row_len * 8:
            raise ChecksumError(f"arm state: {values} values for {header.step_count} rows of {row_len}")
        names = bytes(header.names).split(b"\0")
        if len(names) <= joints + capsules or any(not n for n in names[: joints + capsules]) or any(
            names[joints + capsules :]
        ):
            raise ChecksumError(f"arm state: the names table does not hold {joints} joint and {capsules} capsule names")
        decoded = [n.decode("utf-8") for n in names[: joints + capsules]]
        self.joint_names = decoded[:joints]
        self.capsule_names = decoded[joints:]
        count = header.step_count * row_len
        buffer = (ctypes.c_double * count).from_address(sample.payload_ptr) if count else bytearray()
        self.rows = np.frombuffer(buffer, dtype=np.float64, count=count).reshape(header.step_count, row_len)

    @property
    def columns(self) -> list[str]:
        """The column names of `rows`, as in arm.csv."""
        pose = ["x", "y", "z", "roll", "pitch", "yaw"]
        columns = ["t"]
        for prefix in ("q", "qd", "tau"):
            columns += [f"{prefix}_{j}" for j in self.joint_names]
        columns += [f"hand_{c}" for c in pose] + [f"ref_{c}" for c in pose]
        for capsule in self.capsule_names:
            columns += [f"d_{capsule}_{o}" for o in range(self.header.obstacle_count)]
        return columns

    @property
    def joints(self) -> int:
        return self.header.joint_count

    @property
    def t(self) -> np.ndarray:
        return self.rows[:, 0]

    @property
    def position(self) -> np.ndarray:
        return self.rows[:, 1 : 1 + self.joints]

    @property
    def velocity(self) -> np.ndarray:
        return self.rows[:, 1 + self.joints : 1 + 2 * self.joints]

    @property
    def torque(self) -> np.ndarray:
        return self.rows[:, 1 + 2 * self.joints : 1 + 3 * self.joints]

    @property
    def hand(self) -> np.ndarray:
        start = 1 + 3 * self.joints
        return self.rows[:, start : start + 6]

    @property
    def reference(self) -> np.ndarray:
        start = 7 + 3 * self.joints
        return self.rows[:, start : start + 6]

    @property
    def distances(self) -> np.ndarray:
        """(step_count, capsule_count, obstacle_count) signed distances (m)."""
        start = 13 + 3 * self.joints
        return self.rows[:, start:].reshape(-1, self.header.capsule_count, self.header.obstacle_count)

    def release(self) -> None:
        self.rows = None
        self._sample = None


class ArmStateSubscriber:
    """Subscribes to a humotion arm-state service (`sim --subscribe`'s SERVICE/arm_state)."""

    def __init__(self, name: str) -> None:
        self._ports = _Endpoint(name, ArmStateHeader, ArmStateValue)

    def next(self, timeout: Optional[float] = None) -> Optional[ArmState]:
        sample = self._ports.receive(timeout)
        return None if sample is None else ArmState(sample)

    def close(self) -> None:
        self._ports = None

    def __enter__(self) -> "ArmStateSubscriber":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


class ObstacleStatesHeader(ctypes.Structure):
    """Header of an obstacle-state message (docs/wire-protocol.md, 32 bytes)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("format_version", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("obstacle_count", ctypes.c_uint64),
        ("stamp_s", F64),
    ]

    @staticmethod
    def type_name() -> str:
        return f"humotion::ObstacleStatesHeader/v{OBSTACLES_VERSION}"


class ObstacleState(ctypes.Structure):
    """One obstacle's displacement from where the reader's configuration writes it (m) and
    its velocity (m/s), 48 bytes."""

    _fields_ = [("offset", F64 * 3), ("velocity", F64 * 3)]

    @staticmethod
    def type_name() -> str:
        return f"humotion::ObstacleState/v{OBSTACLES_VERSION}"


class ObstaclePublisher:
    """Publishes obstacle states (a tracker's output) for `humotion replan --obstacles NAME`.

        publisher = ObstaclePublisher("humotion/obstacles")
        publisher.publish(stamp_s, [((dx, dy, dz), (vx, vy, vz)), ...])   # one per [[obstacles]]
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.node, self.pubsub, self.event = _open_services(name, ObstacleStatesHeader, ObstacleState)
        self.publisher = (
            self.pubsub.publisher_builder()
            .initial_max_slice_len(64)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .create()
        )
        self.notifier = self.event.notifier_builder().create()
        self.sequence = 0

    def publish(self, stamp_s: float, states) -> int:
        """Sends one state per obstacle (pairs of offset and velocity); returns the sequence."""
        states = list(states)
        for i, (offset, velocity) in enumerate(states):
            for what, values in (("offset", offset), ("velocity", velocity)):
                if len(values) != 3 or not all(np.isfinite(v) and abs(v) <= 1e3 for v in values):
                    raise ValueError(f"obstacles[{i}].{what} must be three finite numbers within ±1000, got {values}")
        self.publisher.update_connections()
        self.sequence += 1
        sample = self.publisher.loan_slice_uninit(len(states))
        header = sample.user_header().contents
        header.magic = OBSTACLES_MAGIC
        header.format_version = OBSTACLES_VERSION
        header.sequence = self.sequence
        header.obstacle_count = len(states)
        header.stamp_s = stamp_s
        payload = sample.payload()
        for i, (offset, velocity) in enumerate(states):
            payload[i] = ObstacleState((F64 * 3)(*offset), (F64 * 3)(*velocity))
        sample = sample.assume_init()
        sample.send()
        self.notifier.notify_with_custom_event_id(iox2.EventId.new(TRAJECTORY_EVENT))
        return self.sequence

    def close(self) -> None:
        self.publisher = None
        self.notifier = None

    def __enter__(self) -> "ObstaclePublisher":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
