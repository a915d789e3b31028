"""ROS 2 bags of runs: ``formation simulate --bag`` and ``formation bag`` (MCAP storage).

The bag is read back with the ``mcap`` package (schemas, counts, stamps) and with
``rosbags`` (the messages' values against the run's log), independently of the writer.
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from runtime.bag.writer import write_bag
from runtime.base.errors import FormationError
from runtime.cli import main
from runtime.team.log import SimulationLog

TOPIC_TYPES = {
    "/robot_1/pose": "geometry_msgs/msg/PoseStamped",
    "/robot_3/cmd": "geometry_msgs/msg/Twist",
    "/robot_2/error": "std_msgs/msg/Float64MultiArray",
    "/robot_3/d_hat": "std_msgs/msg/Float64MultiArray",
    "/tf": "tf2_msgs/msg/TFMessage",
}


@pytest.fixture(scope="module")
def bagged(tmp_path_factory):
    """A 2 s line-circle run (ra-smc, every 10th period logged) written with --bag."""
    out = tmp_path_factory.mktemp("bag") / "results"
    code = main(["simulate", "line-circle", "--controller", "ra-smc", "--duration", "2",
                 "--log-every", "10", "--no-figures", "--bag", "--out", str(out)])  # fmt: skip
    assert code == 0
    return out, SimulationLog.from_npz(out / "log-ra-smc.npz")


@pytest.mark.timeout(300)
def test_the_mcap_reader_finds_the_standard_types_and_a_message_per_robot_per_period(bagged):
    out, log = bagged
    assert log.n_samples == 200
    with open(out / "run.mcap", "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name for s in summary.schemas.values()}
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        per_topic = {summary.channels[k].topic: n
                     for k, n in summary.statistics.channel_message_counts.items()}  # fmt: skip
        handle.seek(0)
        stamps = [m.log_time for _, c, m in make_reader(handle).iter_messages(
            topics=["/robot_2/pose"])]  # fmt: skip
    assert "geometry_msgs/msg/PoseStamped" in schemas
    for topic, msgtype in TOPIC_TYPES.items():
        assert topics[topic] == msgtype
    for n in (1, 2, 3):
        assert per_topic[f"/robot_{n}/pose"] >= log.n_samples
    # stamped with simulation time: 0, 10 ms, 20 ms, ...
    assert stamps == [int(round(t * 1e9)) for t in log.t]
    assert stamps[1] == 10_000_000


@pytest.mark.timeout(300)
def test_rosbags_reads_the_run_back(bagged):
    out, log = bagged
    store = get_typestore(Stores.ROS2_HUMBLE)
    k = 37
    with AnyReader([out / "run.mcap"], default_typestore=store) as reader:
        want = {"/robot_3/pose", "/robot_2/error", "/tf", "/robot_1/cmd"}
        got = {}
        for conn, stamp, raw in reader.messages([c for c in reader.connections
                                                 if c.topic in want]):  # fmt: skip
            if stamp == int(round(log.t[k] * 1e9)):
                got[conn.topic] = reader.deserialize(raw, conn.msgtype)
    pose = got["/robot_3/pose"].pose
    q = log.q[k, 2]
    assert (pose.position.x, pose.position.y) == (q[0], q[1])
    yaw = 2.0 * math.atan2(pose.orientation.z, pose.orientation.w)
    assert math.remainder(yaw - q[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    e = got["/robot_2/error"].data
    assert e[0] == pytest.approx(log.l[k, 0] - log.desired[0, 0], abs=1e-15)
    assert got["/robot_1/cmd"].linear.x == log.u_leader[k, 0]
    frames = [t.child_frame_id for t in got["/tf"].transforms]
    assert frames == ["robot_1", "robot_2", "robot_3"]


@pytest.mark.timeout(300)
def test_formation_bag_writes_the_bag_and_the_layout_of_a_results_folder(bagged, capsys):
    out, log = bagged
    assert main(["bag", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["bags"]["run.mcap"]["/robot_2/pose"] == log.n_samples
    layout = json.loads((out / "bag" / "foxglove-layout.json").read_text())
    panels = layout["configById"]
    assert "3D!robots" in panels
    paths = {p["value"] for c in panels.values() for p in c.get("paths", [])}
    for n in (2, 3):
        assert {f"/robot_{n}/error.data[0]", f"/robot_{n}/error.data[1]",
                f"/robot_{n}/cmd.linear.x", f"/robot_{n}/cmd.angular.z"} <= paths  # fmt: skip
    assert (out / "foxglove-layout.json").is_file()  # simulate --bag wrote one beside its bag


def test_a_missing_rosbags_is_refused_in_one_line(bagged, monkeypatch, tmp_path):
    _, log = bagged
    monkeypatch.setitem(sys.modules, "rosbags.rosbag2", None)
    with pytest.raises(FormationError, match=r"pip install rosbags==\d"):
        write_bag(log, tmp_path / "run.mcap")
    assert not (tmp_path / "run.mcap").exists()
    assert np.all(np.isfinite(log.l))
