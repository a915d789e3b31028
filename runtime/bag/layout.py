"""``foxglove-layout.json``: a Foxglove layout for the bags of :mod:`runtime.bag.writer`.

A 3D panel following the ``world`` frame with every robot's ``/tf`` frame and
``/robot_<N>/pose``, and per follower a plot of ``e_l`` and ``e_psi``
(``/robot_<N>/error``) and one of its input ``u`` (``/robot_<N>/cmd``: alpha as
``linear.x``, beta as ``angular.z``). Import it in Foxglove with *Layouts* >
*Import from file*.
"""

from __future__ import annotations

from collections.abc import Sequence

from runtime.bag.writer import WORLD, robot_frame


def _plot(title: str, paths: Sequence[tuple[str, str]]) -> dict:
    return {
        "title": title,
        "paths": [
            {"value": p, "label": label, "enabled": True, "timestampMethod": "receiveTime"}
            for p, label in paths
        ],  # fmt: skip
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def foxglove_layout(robots: Sequence[int], followers: Sequence[int]) -> dict:
    """The layout document: configs of its panels and their arrangement."""
    configs: dict[str, dict] = {
        "3D!robots": {
            "followTf": WORLD,
            "scene": {},
            "transforms": {f"frame:{robot_frame(n)}": {"visible": True} for n in robots},
            "topics": {f"/{robot_frame(n)}/pose": {"visible": True} for n in robots}
            | {"/tf": {"visible": True}},
            "cameraState": {"distance": 4.0, "perspective": False, "phi": 0, "thetaOffset": 0},
        }
    }
    plots = []
    for n in followers:
        base = f"/{robot_frame(n)}"
        configs[f"Plot!error{n}"] = _plot(
            f"robot {n}: e_l, e_psi",
            [(f"{base}/error.data[0]", "e_l [m]"), (f"{base}/error.data[1]", "e_psi [rad]")],
        )
        configs[f"Plot!u{n}"] = _plot(
            f"robot {n}: u",
            [(f"{base}/cmd.linear.x", "alpha"), (f"{base}/cmd.angular.z", "beta")],
        )
        plots.append({"first": f"Plot!error{n}", "second": f"Plot!u{n}", "direction": "row"})
    column: object = plots[0] if plots else "3D!robots"
    for p in plots[1:]:
        column = {"first": column, "second": p, "direction": "column"}
    return {
        "configById": configs,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "first": "3D!robots",
            "second": column,
            "direction": "row",
            "splitPercentage": 50,
        }
        if plots
        else "3D!robots",  # fmt: skip
    }
