"""The Python client against real humotion processes: plan --publish, batch --publish and
sim --subscribe, with the client joining before and after the publisher."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from humotion_client import (  # noqa: E402
    PIECES_VERSION,
    ArmStateSubscriber,
    ChecksumError,
    PiecesHeader,
    PiecesSubscriber,
    WirePiece,
    Trajectory,
    TrajectorySubscriber,
    checksum,
)

ROOT = Path(__file__).resolve().parents[3]
HUMOTION = Path(os.environ.get("HUMOTION_BIN", ROOT / "target" / "debug" / "humotion"))
DEMO = ROOT / "scenarios" / "demo.toml"


def service(name: str) -> str:
    return f"humotion/python-tests/{os.getpid()}/{name}"


def humotion(*args: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "HUMOTION_PLUGIN_PATH"}
    return subprocess.Popen([str(HUMOTION), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def wait_for(process: subprocess.Popen, marker: str, limit: float = 60.0) -> str:
    """Reads the process's stderr until a line contains `marker`."""
    deadline = time.monotonic() + limit
    seen = []
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        if not line:
            break
        seen.append(line)
        if marker in line:
            return line
    raise AssertionError(f"`{marker}` not written; got {''.join(seen)}")


def finish(process: subprocess.Popen, limit: float = 60.0) -> tuple[int, str, str]:
    out, err = process.communicate(timeout=limit)
    return process.returncode, out, err


def check_demo(trajectory: Trajectory) -> None:
    assert trajectory.planner == "fpc"
    assert trajectory.dof_count == 3
    assert trajectory.position.shape == (501, 6)
    assert np.allclose(trajectory.position[0, :3], [-0.30, 0.50, 0.30])
    assert np.allclose(trajectory.position[-1, :3], [0.30, -0.50, -0.30], atol=1e-9)
    assert trajectory.t[-1] == pytest.approx(5.0)
    assert np.all(np.diff(trajectory.t) > 0)


def test_a_subscriber_that_joins_first_receives_the_plan() -> None:
    name = service("first")
    with TrajectorySubscriber(name) as subscriber:
        publisher = humotion("plan", str(DEMO), "--publish", name, "--serve", "0.5")
        trajectory = subscriber.next(timeout=60)
        assert trajectory is not None
        check_demo(trajectory)
        assert trajectory.sequence == 1
        trajectory.release()
        assert finish(publisher)[0] == 0


def test_a_subscriber_that_joins_late_gets_the_last_trajectory() -> None:
    name = service("late")
    publisher = humotion("plan", str(DEMO), "--publish", name, "--serve", "30")
    wait_for(publisher, "published 501 samples")
    with TrajectorySubscriber(name) as subscriber:
        trajectory = subscriber.next(timeout=30)
        assert trajectory is not None, "the serving publisher hands a late joiner its trajectory"
        check_demo(trajectory)
    publisher.kill()
    publisher.communicate()


def test_a_batch_arrives_in_order_without_misses() -> None:
    name = service("batch")
    scenes = ROOT / "tests" / "fuzz" / "corpus" / "config" / "batch_class4.toml"
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"humotion-python-batch-{os.getpid()}"
    with TrajectorySubscriber(name) as subscriber:
        # Read while the publisher serves: its messages live in its shared memory.
        publisher = humotion("batch", str(scenes), "--out", str(out), "--publish", name, "--serve", "10")
        received = []
        while len(received) < 2 and (trajectory := subscriber.next(timeout=60)) is not None:
            received.append((trajectory.sequence, trajectory.dof_count, trajectory.position.shape[0]))
            trajectory.release()
        code, stdout, stderr = finish(publisher)
        assert code == 0, stderr
        assert stdout.startswith("2 scenarios: 2 ok"), stdout
        assert [r[0] for r in received] == [1, 2], received
        assert all(r[1] == 3 and r[2] > 1 for r in received), received


def test_sim_subscribe_answers_with_the_arm_state() -> None:
    name = service("sim")
    config = ROOT / "scenarios" / "daily_living" / "exultation_path.toml"
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"humotion-python-sim-{os.getpid()}"
    sim = humotion("sim", str(config), "--subscribe", name, "--count", "1", "--timeout", "60", "--out", str(out))
    wait_for(sim, "simulating trajectories from")
    with ArmStateSubscriber(f"{name}/arm_state") as states:
        plan = humotion("plan", str(config), "--publish", name, "--serve", "5")
        state = states.next(timeout=60)
        assert state is not None
        assert state.header.status == 0
        assert state.joints == 7
        assert state.header.final_position_error < 1e-4
        assert state.joint_names[0] == "shoulder_flexion"
        assert state.capsule_names == ["upper_arm", "forearm", "hand"]
        assert state.position.shape == (state.header.step_count, 7)
        assert state.distances.shape == (state.header.step_count, 3, 1)
        assert np.all(np.isfinite(state.rows))
        rows, columns = state.rows.copy(), state.columns
        min_distance = float(state.distances.min())
        state.release()
        plan.kill()
        plan.communicate()
    assert finish(sim)[0] == 0
    # The rows are sim --out's arm.csv: the same columns, the same values.
    csv = (out / "arm.csv").read_text().splitlines()
    assert csv[0].split(",") == columns
    expected = np.array([[float(v) for v in line.split(",")] for line in csv[1:]])
    assert expected.shape == rows.shape
    assert np.array_equal(expected, rows)
    assert min_distance > 0, "the executed reach kept every link clear of the obstacle"


def test_the_checksum_matches_the_documented_test_vector() -> None:
    # tests/fuzz/corpus/wire/five_samples.bin is humotion_transport::encode of a fixed
    # trajectory; its header holds the checksum humotion computed.
    message = (ROOT / "tests" / "fuzz" / "corpus" / "wire" / "five_samples.bin").read_bytes()
    header, payload = message[:112], message[112:]
    assert checksum(header, payload) == int.from_bytes(header[96:104], "little")
    corrupt = bytearray(payload)
    corrupt[9] ^= 0x10
    assert checksum(header, bytes(corrupt)) != int.from_bytes(header[96:104], "little")
    assert issubclass(ChecksumError, ValueError)


def test_a_header_that_claims_more_samples_than_its_slice_is_refused() -> None:
    from humotion_client import MAGIC, FORMAT_VERSION, TrajectoryHeader, WireSample, _Endpoint

    name = service("short-slice")
    # A foreign writer with humotion's settings whose header overstates its slice: reading
    # the header's count would run past the slice into other memory.
    writer = _Endpoint(name, TrajectoryHeader, WireSample)
    publisher = writer.pubsub.publisher_builder().initial_max_slice_len(16).create()
    with TrajectorySubscriber(name, verify_checksums=False) as subscriber:
        sample = publisher.loan_slice_uninit(2)
        header = sample.user_header().contents
        header.magic, header.format_version, header.dof_count, header.sample_count = MAGIC, FORMAT_VERSION, 3, 10
        ctypes.memset(sample.payload_ptr, 0, 2 * ctypes.sizeof(WireSample))
        sample.assume_init().send()
        with pytest.raises(ChecksumError, match="sample_count 10, but the slice holds 2 samples"):
            subscriber.next(timeout=5)


def test_a_service_created_with_other_settings_is_named_in_humotions_error() -> None:
    import iceoryx2 as iox2

    from humotion_client import TrajectoryHeader, WireSample

    name = service("foreign-settings")
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    # iceoryx2's defaults, not humotion's: what a client that forgets the settings creates.
    foreign = (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(iox2.Slice[WireSample])
        .user_header(TrajectoryHeader)
        .create()
    )
    code, _, stderr = finish(humotion("listen", name, "--timeout", "0.5"))
    assert code == 3, stderr
    assert "differs in max publishers 2 (humotion: 4), history 0 (humotion: 1)" in stderr, stderr
    assert "[W]" not in stderr, "no iceoryx2 warnings on humotion's stderr"
    del foreign


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(v) for v in line.split(",")] for line in lines[1:]])


def test_cubic_pieces_evaluate_to_the_plans_samples() -> None:
    """`plan --publish --wire pieces`: the client's own evaluation of the pieces (from the
    protocol document) at the request's times is the dense plan `plan --out` writes."""
    name = service("pieces")
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"humotion-python-pieces-{os.getpid()}.csv"
    code, _, stderr = finish(humotion("plan", str(DEMO), "--out", str(out)))
    assert code == 0, stderr
    columns, dense = read_csv(out)
    assert columns[:10] == ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]
    with PiecesSubscriber(name) as subscriber:
        publisher = humotion("plan", str(DEMO), "--publish", name, "--wire", "pieces", "--serve", "0.5")
        trajectory = subscriber.next(timeout=60)
        assert trajectory is not None
        assert (trajectory.planner, trajectory.dof_count, trajectory.sequence) == ("fpc", 3, 1)
        assert trajectory.span == (0.0, 5.0)
        assert trajectory.header.sample_period_s == pytest.approx(0.01)
        assert trajectory.coefficients.shape == (trajectory.header.piece_count, 4, 6)
        t, position, velocity, acceleration = trajectory.sample()
        assert len(t) == len(dense) == 501
        assert np.array_equal(t, dense[:, 0]) or np.allclose(t, dense[:, 0], rtol=0, atol=1e-15)
        # The CSV holds shortest round-trip decimals: equal to rounding.
        for got, cols in [(position, slice(1, 4)), (velocity, slice(4, 7)), (acceleration, slice(7, 10))]:
            assert np.allclose(got, dense[:, cols], rtol=0, atol=1e-12), np.abs(got - dense[:, cols]).max()
        # Between samples too: the pieces are the trajectory, not just its samples; it is
        # continuous at every break (position and velocity, evaluated from both sides).
        inner = trajectory.starts[1:]
        left = trajectory.at(np.nextafter(inner, -np.inf))
        right = trajectory.at(inner)
        assert np.abs(left[0] - right[0]).max() < 1e-12 and np.abs(left[1] - right[1]).max() < 1e-9
        trajectory.release()
        assert finish(publisher)[0] == 0


def test_the_pieces_test_vector_checks_out_in_the_client() -> None:
    """tests/fuzz/corpus/wire_pieces/two_pieces.bin, the protocol document's test vector, read
    with this client's structs and checksum."""
    message = (ROOT / "tests" / "fuzz" / "corpus" / "wire_pieces" / "two_pieces.bin").read_bytes()
    header = PiecesHeader.from_buffer_copy(message[: ctypes.sizeof(PiecesHeader)])
    assert header.format_version == PIECES_VERSION and header.piece_count == 2 and header.dof_count == 3
    payload = message[ctypes.sizeof(PiecesHeader) :]
    assert len(payload) == 2 * ctypes.sizeof(WirePiece)
    assert checksum(message[: ctypes.sizeof(PiecesHeader)], payload) == header.checksum == 0xA6BD573461EB5A36
    second = WirePiece.from_buffer_copy(payload[ctypes.sizeof(WirePiece) :])
    assert second.start == 0.5 and list(second.coefficients[0])[:3] == [0.375, 0.325, 0.3]


def test_obstacles_published_from_python_are_avoided_by_humotion_replan(tmp_path: Path) -> None:
    """A Python tracker streams a ball that turns onto the reach; `humotion replan` reads the
    states over iceoryx2, replans around the ball and says where it was."""
    from humotion_client import ObstaclePublisher

    name = service("obstacles-from-python")
    scene = ROOT / "scenarios" / "online" / "turning_ball.toml"
    out = tmp_path / "executed.csv"
    replan = humotion("replan", str(scene), "--obstacles", name, "--timeout", "30", "--rate-hz", "500", "--out", str(out))
    wait_for(replan, "waiting for obstacle states")
    # The scene's path: away along −y until 0.6 s, then back across the reach.
    knots = [(0.0, 0.0), (0.6, -0.18), (2.0, 0.975)]

    def state(t: float):
        for (t0, y0), (t1, y1) in zip(knots, knots[1:]):
            if t <= t1:
                v = (y1 - y0) / (t1 - t0)
                return (0.0, y0 + v * (t - t0), 0.0), (0.0, v, 0.0)
        return (0.0, knots[-1][1], 0.0), (0.0, 0.0, 0.0)

    with ObstaclePublisher(name) as publisher:
        began = time.monotonic()
        while replan.poll() is None and time.monotonic() - began < 30:
            t = time.monotonic() - began
            publisher.publish(t, [state(min(t, 2.0))])
            time.sleep(0.002)
    code, stdout, stderr = finish(replan)
    assert code == 0, stdout + stderr
    assert "status:        ok" in stdout, stdout
    assert f"from `{name}`" in stdout, stdout
    replanned = int(stdout.split("cycles:")[1].split(": ")[1].split(" ")[0])
    assert replanned >= 2, stdout
    assert len(out.read_text().splitlines()) == 1 + 1001
    # A state for the wrong number of obstacles is refused by name.
    with pytest.raises(ValueError, match=r"obstacles\[0\].velocity"):
        with ObstaclePublisher(service("bad-states")) as publisher:
            publisher.publish(0.0, [((0.0, 0.0, 0.0), (0.0, float("nan"), 0.0))])
