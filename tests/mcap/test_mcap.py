"""MCAP files written by `humotion plan|batch|sim|listen --mcap`, read back with readers we
did not write (Foxglove's `mcap` and `mcap-ros2-support`, which decode the CDR messages
from the ros2msg schemas in the file), compared message by message with the CSV output of
the same runs."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = Path(__file__).resolve().parents[2]
HUMOTION = Path(os.environ.get("HUMOTION_BIN", ROOT / "target" / "debug" / "humotion"))

# A 6-DoF reach past one obstacle of every shape.
PLAN = """
[planner]
plugin = "fpc"
[planner.params]
samples = 300
clearance = 0.05
seed = 7
[task]
start = [-0.30, 0.50, 0.30]
start_orientation = [0.2, -0.1, 0.4]
goal = [0.30, -0.50, -0.30]
goal_orientation = [-0.3, 0.5, -0.2]
duration = 2.0
rate_hz = 100
[[obstacles]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.1
[[obstacles]]
shape = "box"
center = [0.6, 0.6, 0.6]
half_extents = [0.05, 0.1, 0.2]
rotation = [0.1, 0.2, 0.3]
[[obstacles]]
shape = "capsule"
a = [-0.6, 0.6, -0.6]
b = [-0.6, 0.6, -0.3]
radius = 0.05
[[obstacles]]
shape = "convex_hull"
points = [[0.6, -0.6, 0.6], [0.7, -0.6, 0.6], [0.6, -0.5, 0.6], [0.6, -0.6, 0.7], [0.62, -0.58, 0.62]]
"""

# A 3 s reach of the simulated arm with a sphere where the upper arm passes.
ARM = """
[planner]
plugin = "fpc"
[planner.params]
samples = 200
clearance = 0.1
seed = 3
[task]
start = [0.4054, -0.1624, -0.1735]
goal = [0.55, -0.1, 0.05]
duration = 3.0
rate_hz = 100
[controller]
plugin = "computed_torque"
[[obstacles]]
shape = "sphere"
center = [0.12, -0.27, -0.10]
radius = 0.03
"""


def humotion(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HUMOTION_PLUGIN_PATH"}
    result = subprocess.run([str(HUMOTION), *args], capture_output=True, text=True, env=env, timeout=300)
    if check:
        assert result.returncode == 0, result.stdout + result.stderr
    return result


def read(path: Path) -> tuple[dict[str, str], dict[str, list]]:
    """Schema name per topic, and (log time, decoded message) per topic, in file order."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert reader.get_header().profile == "ros2"
        types = {}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "ros2msg"
            types[channel.topic] = schema.name
        messages: dict[str, list] = {topic: [] for topic in types}
        for _, channel, message, decoded in reader.iter_decoded_messages():
            messages[channel.topic].append((message.log_time, decoded))
        counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
        assert counts == {topic: len(m) for topic, m in messages.items()}
    return types, messages


def rows(path: Path) -> list[dict[str, float]]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def same_rotation(q, expected, tolerance=1e-12) -> bool:
    dot = abs(q.x * expected[0] + q.y * expected[1] + q.z * expected[2] + q.w * expected[3])
    return abs(dot - 1.0) < tolerance


def angular_velocity(rpy, rates):
    """World-frame ω for fixed-axis roll, pitch, yaw: ω = ẏ z + ṗ Rz y + ṙ Rz Ry x."""
    _, p, y = rpy
    dr, dp, dy = rates
    return (
        math.cos(y) * math.cos(p) * dr - math.sin(y) * dp,
        math.sin(y) * math.cos(p) * dr + math.cos(y) * dp,
        -math.sin(p) * dr + dy,
    )


def nanoseconds(t: float) -> int:
    return round(t * 1e9)


def test_a_plan_is_recorded_as_ros2_messages_equal_to_its_csv(tmp_path: Path) -> None:
    config = tmp_path / "plan.toml"
    config.write_text(PLAN)
    recording, table = tmp_path / "plan.mcap", tmp_path / "plan.csv"
    humotion("plan", str(config), "--out", str(table), "--mcap", str(recording))
    types, messages = read(recording)
    assert types == {
        "/humotion/trajectory": "trajectory_msgs/msg/MultiDOFJointTrajectory",
        "/humotion/path": "nav_msgs/msg/Path",
        "/humotion/reference": "geometry_msgs/msg/PoseStamped",
        "/humotion/obstacles": "visualization_msgs/msg/MarkerArray",
    }
    samples = rows(table)
    assert {t: len(m) for t, m in messages.items()} == {
        "/humotion/trajectory": 1,
        "/humotion/path": 1,
        "/humotion/reference": len(samples),
        "/humotion/obstacles": 1,
    }
    (_, trajectory), = messages["/humotion/trajectory"]
    assert trajectory.joint_names == ["hand"] and trajectory.header.frame_id == "chest"
    assert len(trajectory.points) == len(samples)
    for point, s in zip(trajectory.points, samples):
        pose, twist, acceleration = point.transforms[0], point.velocities[0], point.accelerations[0]
        assert (pose.translation.x, pose.translation.y, pose.translation.z) == (s["x"], s["y"], s["z"])
        assert (twist.linear.x, twist.linear.y, twist.linear.z) == (s["vx"], s["vy"], s["vz"])
        assert (acceleration.linear.x, acceleration.linear.y, acceleration.linear.z) == (s["ax"], s["ay"], s["az"])
        rpy = (s["roll"], s["pitch"], s["yaw"])
        assert same_rotation(pose.rotation, quaternion_from_rpy(*rpy))
        omega = angular_velocity(rpy, (s["vroll"], s["vpitch"], s["vyaw"]))
        assert max(abs(a - b) for a, b in zip((twist.angular.x, twist.angular.y, twist.angular.z), omega)) < 1e-12
        elapsed = point.time_from_start.sec * 10**9 + point.time_from_start.nanosec
        assert elapsed == nanoseconds(s["t"] - samples[0]["t"])
    # The angular acceleration is the derivative of the angular velocity (central differences).
    dt = samples[1]["t"] - samples[0]["t"]
    for k in range(1, len(samples) - 1):
        before, after = trajectory.points[k - 1].velocities[0].angular, trajectory.points[k + 1].velocities[0].angular
        alpha = trajectory.points[k].accelerations[0].angular
        assert abs((after.x - before.x) / (2 * dt) - alpha.x) < 0.05 * (1 + abs(alpha.x))
    (_, path), = messages["/humotion/path"]
    for (log_time, reference), pose, s in zip(messages["/humotion/reference"], path.poses, samples):
        assert log_time == nanoseconds(s["t"])
        assert reference.header.stamp.sec * 10**9 + reference.header.stamp.nanosec == log_time
        fields = lambda p: (p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
        assert fields(reference.pose) == fields(pose.pose)
        assert (reference.pose.position.x, reference.pose.position.y, reference.pose.position.z) == (s["x"], s["y"], s["z"])
    (_, obstacles), = messages["/humotion/obstacles"]
    markers = obstacles.markers
    assert [m.type for m in markers] == [2, 1, 3, 2, 2, 11], "sphere, box, capsule (cylinder, two ends), hull"
    assert (markers[0].scale.x, markers[0].pose.position.x) == (0.2, 0.0)
    assert (markers[1].scale.x, markers[1].scale.y, markers[1].scale.z) == (0.1, 0.2, 0.4)
    assert same_rotation(markers[1].pose.orientation, quaternion_from_rpy(0.1, 0.2, 0.3))
    assert math.isclose(markers[2].scale.z, 0.3) and math.isclose(markers[2].pose.position.z, -0.45)
    hull = markers[5].points
    corners = [(0.6, -0.6, 0.6), (0.7, -0.6, 0.6), (0.6, -0.5, 0.6), (0.6, -0.6, 0.7)]
    assert len(hull) == 12, "a tetrahedron's four triangles (the fifth point is inside)"
    assert all(min(math.dist((p.x, p.y, p.z), c) for c in corners) < 1e-12 for p in hull)


def test_an_arm_run_records_joint_states_links_and_hand_equal_to_arm_csv(tmp_path: Path) -> None:
    config = tmp_path / "arm.toml"
    config.write_text(ARM)
    recording, out = tmp_path / "arm.mcap", tmp_path / "out"
    humotion("sim", str(config), "--out", str(out), "--mcap", str(recording))
    types, messages = read(recording)
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert types["/humotion/hand"] == "geometry_msgs/msg/PoseStamped"
    steps = rows(out / "arm.csv")
    assert len(steps) == 3501
    assert len(messages["/joint_states"]) == len(messages["/tf"]) == len(messages["/humotion/hand"]) == len(steps)
    joints = messages["/joint_states"][0][1].name
    assert joints[0] == "shoulder_flexion" and len(joints) == 7
    for (log_time, state), (_, tf), (_, hand), s in zip(
        messages["/joint_states"], messages["/tf"], messages["/humotion/hand"], steps
    ):
        assert log_time == nanoseconds(s["t"])
        assert state.position == [s[f"q_{j}"] for j in joints]
        assert state.velocity == [s[f"qd_{j}"] for j in joints]
        assert state.effort == [s[f"tau_{j}"] for j in joints]
        assert (hand.pose.position.x, hand.pose.position.y, hand.pose.position.z) == (s["hand_x"], s["hand_y"], s["hand_z"])
        # The tf tree: every link in the base frame, and the hand link is where the hand is.
        assert all(t.header.frame_id == "chest" for t in tf.transforms)
        tip = next(t.transform for t in tf.transforms if t.child_frame_id == "hand")
        position = (tip.translation.x, tip.translation.y, tip.translation.z)
        assert math.dist(position, (s["hand_x"], s["hand_y"], s["hand_z"])) < 1e-12
    assert len(messages["/humotion/reference"]) == 301
    (_, obstacles), = messages["/humotion/obstacles"]
    assert obstacles.markers[0].scale.x == 0.06


def test_moving_obstacles_are_recorded_where_they_are_at_every_sample(tmp_path: Path) -> None:
    # A ball and a capsule, moving; a box standing still (its markers stay put).
    moving = PLAN.split("[[obstacles]]")[0] + """
[[obstacles]]
shape = "sphere"
center = [0.0, 0.8, 0.0]
radius = 0.1
velocity = [0.1, -0.2, 0.05]
[[obstacles]]
shape = "box"
center = [0.6, 0.6, 0.6]
half_extents = [0.05, 0.1, 0.2]
[[obstacles]]
shape = "capsule"
a = [-0.6, 0.6, -0.6]
b = [-0.6, 0.6, -0.3]
radius = 0.05
path = [{ time = 0.0, offset = [0.0, 0.0, 0.0] }, { time = 1.0, offset = [0.2, 0.0, 0.0] }, { time = 2.0, offset = [0.2, -0.1, 0.0] }]
"""
    config = tmp_path / "moving.toml"
    config.write_text(moving)
    recording, table = tmp_path / "moving.mcap", tmp_path / "moving.csv"
    humotion("plan", str(config), "--out", str(table), "--mcap", str(recording))
    _, messages = read(recording)
    samples = rows(table)
    arrays = messages["/humotion/obstacles"]
    assert len(arrays) == len(samples), "one marker array at every sample's time"

    def capsule_offset(t: float) -> tuple[float, float, float]:
        if t <= 1.0:
            return (0.2 * t, 0.0, 0.0)
        return (0.2, -0.1 * (t - 1.0), 0.0)

    for (log_time, array), s in zip(arrays, samples):
        t = s["t"]
        assert log_time == nanoseconds(t)
        ball, box, cylinder, end_a, end_b = array.markers
        assert [m.id for m in array.markers] == [0, 1, 2, 3, 4], "the same ids: a viewer moves them"
        assert all(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == log_time for m in array.markers)
        where = (ball.pose.position.x, ball.pose.position.y, ball.pose.position.z)
        assert math.dist(where, (0.1 * t, 0.8 - 0.2 * t, 0.05 * t)) < 1e-12
        assert (box.pose.position.x, box.pose.position.y, box.pose.position.z) == (0.6, 0.6, 0.6)
        dx, dy, dz = capsule_offset(t)
        assert math.dist((end_a.pose.position.x, end_a.pose.position.y, end_a.pose.position.z), (-0.6 + dx, 0.6 + dy, -0.6 + dz)) < 1e-12
        assert math.dist((cylinder.pose.position.x, cylinder.pose.position.y, cylinder.pose.position.z), (-0.6 + dx, 0.6 + dy, -0.45 + dz)) < 1e-12


def test_a_batch_records_each_acceptable_plan_under_its_scenario(tmp_path: Path) -> None:
    out, recording = tmp_path / "out", tmp_path / "batch.mcap"
    humotion("batch", str(ROOT / "scenarios" / "class1.toml"), "--out", str(out), "--mcap", str(recording))
    summary = list(csv.DictReader(open(out / "summary.csv", newline="")))
    ok = [r["id"] for r in summary if r["status"] == "ok"]
    assert len(ok) > 90
    types, messages = read(recording)
    trajectories = [t for t in types if t.endswith("/trajectory")]
    assert sorted(trajectories) == sorted(f"/humotion/{i.replace('-', '_')}/trajectory" for i in ok)
    with open(out / "trajectories.csv", newline="") as f:
        table = list(csv.DictReader(f))
    first = ok[0]
    expected = [r for r in table if r["id"] == first]
    (_, trajectory), = messages[f"/humotion/{first.replace('-', '_')}/trajectory"]
    assert len(trajectory.points) == len(expected)
    for point, row in zip(trajectory.points, expected):
        assert point.transforms[0].translation.x == float(row["x"])
        assert point.velocities[0].linear.z == float(row["vz"])


def test_listen_records_each_trajectory_at_its_arrival(tmp_path: Path) -> None:
    service = f"humotion/mcap-tests/{os.getpid()}/listen"
    recording, table = tmp_path / "listened.mcap", tmp_path / "plan.csv"
    env = {k: v for k, v in os.environ.items() if k != "HUMOTION_PLUGIN_PATH"}
    listener = subprocess.Popen(
        [str(HUMOTION), "listen", service, "--count", "1", "--timeout", "60", "--mcap", str(recording)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = listener.stderr.readline()
    assert "listening on" in line, line
    before = time.time()
    humotion("plan", str(ROOT / "scenarios" / "demo.toml"), "--out", str(table), "--publish", service, "--serve", "0.5")
    out, err = listener.communicate(timeout=120)
    assert listener.returncode == 0, out + err
    types, messages = read(recording)
    samples = rows(table)
    references = messages["/humotion/reference"]
    assert len(references) == len(samples)
    arrival = references[0][0]
    assert before - 1 < arrival / 1e9 < time.time() + 1, "stamped when it arrived"
    for (log_time, reference), s in zip(references, samples):
        assert log_time - arrival == nanoseconds(s["t"])
        assert reference.pose.position.y == s["y"]


@pytest.mark.parametrize("command", ["plan", "sim"])
def test_a_recording_is_never_half_written(tmp_path: Path, command: str) -> None:
    # A plan that fails (the goal inside an obstacle) records nothing.
    config = tmp_path / "bad.toml"
    config.write_text((PLAN if command == "plan" else ARM).replace("radius = 0.1\n", "radius = 2.0\n").replace("radius = 0.03\n", "radius = 2.0\n"))
    recording = tmp_path / "bad.mcap"
    result = humotion(command, str(config), "--mcap", str(recording), check=False)
    assert result.returncode != 0
    assert not recording.exists()
