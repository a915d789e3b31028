"""One run as a ROS 2 bag in MCAP storage (rosbags; no ROS installation needed).

Per logged period ``t`` (every message stamped ``t`` in simulation time, nanoseconds):

- ``/robot_<N>/pose``: ``geometry_msgs/msg/PoseStamped`` of every robot (frame
  ``world``; position ``[x, y, 0]``, orientation the yaw ``theta``);
- ``/robot_<N>/cmd``: ``geometry_msgs/msg/Twist``, the input the robot's actuators
  applied (``linear.x`` = alpha, ``angular.z`` = beta of eq. 3: m/s^2, rad/s^2; a
  first-order model's ``[v, w]``);
- per follower ``std_msgs/msg/Float64MultiArray``: ``/robot_<N>/relative`` ``[l,
  psi]`` (eq. 4-5; ``[l_ik, l_jk]`` for l-l), ``/robot_<N>/error`` ``[e_l, e_psi]``
  (``x - x^d``, the angle wrapped), ``/robot_<N>/s`` (eq. 16), ``/robot_<N>/d`` (the
  true d of eq. 8) and ``/robot_<N>/d_hat`` (eq. 13);
- ``/tf``: ``tf2_msgs/msg/TFMessage``, ``world -> robot_<N>`` for every robot.
"""

from __future__ import annotations

import math
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.base.errors import FormationError
from runtime.team.log import SimulationLog

#: The pinned rosbags (runtime dependency of the bags).
ROSBAGS_REQUIREMENT = "rosbags==0.11.9"
POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/Twist"
ARRAY = "std_msgs/msg/Float64MultiArray"
TF = "tf2_msgs/msg/TFMessage"
WORLD = "world"
#: The per-follower arrays: topic suffix -> the labels of their entries.
ARRAYS = {
    "relative": ("l", "psi"),
    "error": ("e_l", "e_psi"),
    "s": ("s_1", "s_2"),
    "d": ("d_1", "d_2"),
    "d_hat": ("d_hat_1", "d_hat_2"),
}


def _rosbags() -> tuple[Any, Any, Any]:
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise FormationError(
            f"writing ROS 2 bags needs rosbags: pip install {ROSBAGS_REQUIREMENT}"
        ) from None
    return Writer, StoragePlugin.MCAP, get_typestore(Stores.ROS2_HUMBLE)


def robot_frame(robot: int) -> str:
    return f"robot_{robot}"


def _stamp(ts: Any, t: float) -> Any:
    ns = int(round(t * 1e9))
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


class _Messages:
    """The message constructors of a typestore."""

    def __init__(self, ts: Any) -> None:
        self.ts = ts
        t = ts.types
        self.header, self.pose, self.point = (
            t["std_msgs/msg/Header"],
            t["geometry_msgs/msg/Pose"],
            t["geometry_msgs/msg/Point"],
        )
        self.quat, self.vec = t["geometry_msgs/msg/Quaternion"], t["geometry_msgs/msg/Vector3"]
        self.posestamped, self.twist = t[POSE], t[TWIST]
        self.array, self.layout = t[ARRAY], t["std_msgs/msg/MultiArrayLayout"]
        self.dim = t["std_msgs/msg/MultiArrayDimension"]
        self.tf, self.tfs = t[TF], t["geometry_msgs/msg/TransformStamped"]
        self.transform = t["geometry_msgs/msg/Transform"]

    def yaw(self, theta: float) -> Any:
        return self.quat(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))

    def pose_stamped(self, stamp: Any, x: float, y: float, theta: float) -> Any:
        pose = self.pose(position=self.point(x=x, y=y, z=0.0), orientation=self.yaw(theta))
        return self.posestamped(header=self.header(stamp=stamp, frame_id=WORLD), pose=pose)

    def cmd(self, a: float, b: float) -> Any:
        return self.twist(linear=self.vec(x=a, y=0.0, z=0.0), angular=self.vec(x=0.0, y=0.0, z=b))

    def values(self, labels: Sequence[str], data: np.ndarray) -> Any:
        dims = [self.dim(label=",".join(labels), size=len(labels), stride=len(labels))]
        return self.array(layout=self.layout(dim=dims, data_offset=0),
                          data=np.asarray(data, dtype=np.float64))  # fmt: skip

    def transforms(self, stamp: Any, robots: Sequence[int], q: np.ndarray) -> Any:
        items = [
            self.tfs(
                header=self.header(stamp=stamp, frame_id=WORLD),
                child_frame_id=robot_frame(n),
                transform=self.transform(
                    translation=self.vec(x=float(q[j, 0]), y=float(q[j, 1]), z=0.0),
                    rotation=self.yaw(float(q[j, 2])),
                ),
            )
            for j, n in enumerate(robots)
        ]
        return self.tf(transforms=items)


def applied_inputs(log: SimulationLog) -> np.ndarray:
    """``(n, N, 2)`` the input every robot's actuators applied (the leader's first)."""
    if log.u_plant is not None:
        return log.u_plant
    return np.concatenate([log.u_leader[:, None, :], log.u], axis=1)


def _messages(log: SimulationLog, m: _Messages) -> Iterator[tuple[str, str, float, Any]]:
    robots = [int(n) for n in log.robot_ids]
    followers = [int(n) for n in log.follower_ids]
    U = applied_inputs(log)
    e_l = log.l - log.desired[None, :, 0]
    e_psi = wrap_angle(log.psi - log.desired[None, :, 1])
    series = {"relative": np.stack([log.l, log.psi], axis=-1),
              "error": np.stack([e_l, e_psi], axis=-1),
              "s": log.s, "d": log.d, "d_hat": log.d_hat}  # fmt: skip
    for k, t in enumerate(log.t):
        t = float(t)
        stamp = _stamp(m.ts, t)
        for j, n in enumerate(robots):
            q = log.q[k, j]
            yield (
                f"/{robot_frame(n)}/pose",
                POSE,
                t,
                m.pose_stamped(stamp, float(q[0]), float(q[1]), float(q[2])),
            )
            yield f"/{robot_frame(n)}/cmd", TWIST, t, m.cmd(float(U[k, j, 0]), float(U[k, j, 1]))
        for f, n in enumerate(followers):
            for name, labels in ARRAYS.items():
                yield f"/{robot_frame(n)}/{name}", ARRAY, t, m.values(labels, series[name][k, f])
        yield "/tf", TF, t, m.transforms(stamp, robots, log.q[k])


def write_bag(log: SimulationLog, path: Path) -> dict[str, int]:
    """Write ``log`` as a ROS 2 bag in one MCAP file ``path``; returns messages per topic."""
    Writer, mcap, ts = _rosbags()
    m = _Messages(ts)
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="formation-bag-", dir=path.parent) as scratch:
        bag_dir = Path(scratch) / path.stem
        connections: dict[str, Any] = {}
        with Writer(bag_dir, version=9, storage_plugin=mcap) as writer:
            for topic, msgtype, t, msg in _messages(log, m):
                conn = connections.get(topic)
                if conn is None:
                    conn = connections[topic] = writer.add_connection(topic, msgtype, typestore=ts)
                writer.write(conn, int(round(t * 1e9)), ts.serialize_cdr(msg, msgtype))
                counts[topic] = counts.get(topic, 0) + 1
        shutil.move(str(bag_dir / f"{path.stem}.mcap"), str(path))
    return counts
