"""The team on MuJoCo in C: the C backend's loop with MuJoCo as its plant.

``formation simulate --plant mujoco --backend c`` runs the C backend's closed loop
(:mod:`runtime.sim.csim`: ``templates/csim/driver.c.jinja``, the generated ``fsmc_step``
of every follower) with ``team_plant`` replaced by ``templates/csim/mujoco_plant.c.jinja``:
the leader's tracker, the ``[actuators]`` bounds and the true d of eq. (8) (CasADi's C of
:func:`runtime.team.step.team_plant_function` without eq. 3's integration), then the wheel
torques, pi and the substeps of ``mj_step`` over MuJoCo's C API on the Python plant's
own ``mjModel`` and ``mjData`` (:class:`runtime.sim.plants.mujoco.MujocoPlant`, which
builds, settles and resets the team), then the measured state (CasADi's C of the
plant's measurement) and the physics' stops.

The operations are those of the Python loop (:mod:`runtime.sim.backends.python` over
:meth:`MujocoPlant.step`) in its order, so the two give the same log: the same
``mj_step`` sequence on the same data, the C backend's controller (the Python backend's
numbers bit for bit, :mod:`runtime.sim.csim`) and the same arithmetic around MuJoCo
(``tests/physics/test_mujoco_c.py`` compares them). MuJoCo's library and headers come
with its wheel (``mujoco/libmujoco.so.*``, ``mujoco/include``); the library built here
links the one the ``mujoco`` module has loaded.
"""

from __future__ import annotations

import ctypes
import math
import threading
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from runtime.sim import csim
from runtime.sim.plan import RunPlan, plant_of
from runtime.sim.plants.mujoco import CHECK_EVERY, MujocoPlant, import_mujoco
from runtime.sim.recording import Ending, Recording
from runtime.team.step import team_plant_function
from runtime.team.stops import Stop

TEMPLATE = "csim/mujoco_plant.c.jinja"
#: The C name of the team step without eq. 3's integration in the library.
INPUTS = "team_inputs"
MEASURE = "measured_state"
#: The C loop's plant is one static per library: one run at a time in a process.
_lock = threading.Lock()
_inputs: dict[int, tuple[ca.Function, ca.Function]] = {}

_DBL = ctypes.POINTER(ctypes.c_double)
_INT = ctypes.POINTER(ctypes.c_int)


class PlantStruct(ctypes.Structure):
    """``fmj_plant`` of ``templates/csim/mujoco_plant.c.jinja``."""

    _fields_ = [
        ("m", ctypes.c_void_p),
        ("d", ctypes.c_void_p),
        ("n", ctypes.c_int),
        ("substeps", ctypes.c_int),
        ("motor", ctypes.c_int),
        ("disturbed", ctypes.c_int),
        ("stop_on_contact", ctypes.c_int),
        ("reserved", ctypes.c_int),
        ("torques", ctypes.c_double * 4),
        *(
            (name, ctypes.c_double)
            for name in (
                "torque_limit",
                "torque_constant",
                "back_emf",
                "resistance",
                "voltage_limit",
                "period",
                "half_track",
                "wheel_radius",
                "max_slip",
                "slip_time",
                "slip_speed",
                "cos_max_tilt",
            )  # fmt: skip
        ),
        ("wheel_dof", _INT),
        ("bodies", _INT),
        ("geom_robot", _INT),
        ("push_idx", _INT),
        ("push_scale", _DBL),
        ("push_omega", _DBL),
        ("push_phase", _DBL),
        ("theta", _DBL),
        ("slipping", _DBL),
        ("scratch", _DBL),
        ("periods", ctypes.c_longlong),
        ("stop", ctypes.c_int),
        ("stop_a", ctypes.c_int),
        ("stop_b", ctypes.c_int),
        ("stop_value", ctypes.c_double),
        ("stop_period", ctypes.c_longlong),
        ("physics_s", ctypes.c_double),
        ("plant_s", ctypes.c_double),
    ]


def _mujoco_dir() -> Path:
    return Path(import_mujoco().__file__).resolve().parent


def _mujoco_library() -> Path:
    found = sorted(_mujoco_dir().glob("libmujoco.so*"))
    if not found:
        from runtime.base.errors import FormationError

        raise FormationError(
            f"the MuJoCo wheel in {_mujoco_dir()} has no libmujoco.so: the C loop needs it"
        )
    return found[-1]


def inputs_function(plan: RunPlan) -> ca.Function:
    """:func:`runtime.team.step.team_plant_function` of the plan without eq. 3's integration,
    named :data:`INPUTS` (shared by the runs of one team, as :func:`plant_of`)."""
    if plan.paper is not None:
        inner = plant_of(plan.scenario, plan.paper, integrate=False)
    else:
        inner = team_plant_function(plan.scenario, plan.models, integrate=False)
    hit = _inputs.get(id(inner))
    if hit is None or hit[0] is not inner:
        args: Any = inner.sx_in() if inner.is_a("SXFunction") else inner.mx_in()
        named = ca.Function(INPUTS, args, inner.call(args), inner.name_in(), inner.name_out())
        if len(_inputs) >= 16:
            _inputs.pop(next(iter(_inputs)))
        hit = _inputs[id(inner)] = (inner, named)
    return hit[1]


_extensions: dict[tuple[int, int], tuple[ca.Function, ca.Function, csim.Extension]] = {}


def extension(measure: ca.Function, inputs: ca.Function) -> csim.Extension:
    """The MuJoCo plant's part of a C backend library (module docstring), built once per
    process for the same Functions (a campaign's draws share them)."""
    hit = _extensions.get((id(measure), id(inputs)))
    if hit is not None and hit[0] is measure and hit[1] is inputs:
        return hit[2]
    if len(_extensions) >= 16:
        _extensions.pop(next(iter(_extensions)))
    ext = _extension(measure, inputs)
    _extensions[(id(measure), id(inputs))] = (measure, inputs, ext)
    return ext


def _extension(measure: ca.Function, inputs: ca.Function) -> csim.Extension:
    from runtime.base.banner import banner, template_label
    from runtime.base.templating import render

    mj = import_mujoco()
    here = _mujoco_dir()
    lib = _mujoco_library()
    loop = render(
        TEMPLATE,
        banner=banner("c", "the MuJoCo plant", template_label(TEMPLATE)),
        check_every=CHECK_EVERY,
        measure_w=int(measure.sz_w()),
        measure_iw=int(measure.sz_iw()),
    )
    if measure.sz_arg() > 3 or measure.sz_res() > 1:
        raise RuntimeError("internal: the measurement needs more arguments than the C loop's")
    files = {**csim.casadi_sources(inputs), **csim.casadi_sources(measure)}
    files[f"{csim.PLANT}.c"] = loop  # in place of CasADi's team plant
    files[f"{csim.PLANT}.h"] = (
        f'#include "{INPUTS}.h"\n'
        "int team_plant_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, "
        "casadi_int *sz_w);\n"
        "int team_plant(const casadi_real **arg, casadi_real **res, casadi_int *iw, "
        "casadi_real *w, int mem);\n"
    )
    return csim.Extension(
        files=tuple(sorted(files.items())),
        flags=(
            "-isystem",  # MuJoCo's headers are not ISO C99 themselves
            str(here / "include"),
            "-L",
            str(here),
            f"-l:{lib.name}",
            f"-Wl,-rpath,{here}",
        ),  # fmt: skip
        key=f"mujoco {mj.__version__} {lib.name} " + measure.serialize(),
    )


def _struct(plant: MujocoPlant, keep: list) -> PlantStruct:
    """``fmj_plant`` of ``plant`` (its arrays kept alive in ``keep``)."""
    opts = plant.opts
    assert opts.track_width is not None

    def ints(a: Any) -> Any:
        arr = np.ascontiguousarray(np.asarray(a).ravel(), dtype=np.intc)
        keep.append(arr)
        return arr.ctypes.data_as(_INT)

    def doubles(a: Any) -> Any:
        arr = np.ascontiguousarray(np.asarray(a, dtype=float).ravel())
        keep.append(arr)
        return arr.ctypes.data_as(_DBL)

    theta = np.ascontiguousarray(plant._theta, dtype=float)
    slipping = np.zeros(2 * plant.n)
    scratch = np.zeros(6 * plant.n)
    keep += [theta, slipping, scratch]
    return PlantStruct(
        m=plant.model._address,
        d=plant.data._address,
        n=plant.n,
        substeps=plant.substeps,
        motor=int(opts.motor),
        disturbed=int(plant.disturbed),
        stop_on_contact=int(opts.stop_on_contact),
        torques=(ctypes.c_double * 4)(*plant._torques.ravel()),
        torque_limit=opts.torque_limit,
        torque_constant=opts.torque_constant,
        back_emf=opts.back_emf,
        resistance=opts.resistance,
        voltage_limit=opts.voltage_limit,
        period=plant.period,
        half_track=0.5 * opts.track_width,
        wheel_radius=opts.wheel_radius,
        max_slip=opts.max_slip,
        slip_time=opts.slip_time,
        slip_speed=opts.slip_speed,
        cos_max_tilt=math.cos(opts.max_tilt),
        wheel_dof=ints(plant.wheel_dofs),
        bodies=ints(plant.bodies),
        geom_robot=ints(plant.geom_robot),
        push_idx=ints(plant._push_idx),
        push_scale=doubles(plant._push_scale),
        push_omega=doubles(plant._push_omega),
        push_phase=doubles(plant._push_phase),
        theta=theta.ctypes.data_as(_DBL),
        slipping=slipping.ctypes.data_as(_DBL),
        scratch=scratch.ctypes.data_as(_DBL),
    )


def _reason(plant: MujocoPlant, s: PlantStruct) -> str:
    """The stop's reason, worded as :meth:`MujocoPlant.stop_reason`'s."""
    kinds = (None, "state", "qacc", "contact", "tipped", "slip")
    words = plant.reason(kinds[s.stop], s.stop_a, s.stop_b, s.stop_value)
    assert words is not None
    return words


def run(plan: RunPlan, rec: Recording) -> Ending:
    """The plan's run on MuJoCo in C (module docstring); ``rec.cost`` gets its split:
    ``physics_s`` in ``mj_step``, ``plant_s`` that and the plant's C around it (torques,
    pi, measurement, stops), ``controller_s`` the rest of ``total_s`` (the controllers'
    C, the logs, the Python between chunks)."""
    plant = plan.plant
    assert isinstance(plant, MujocoPlant)
    funcs = plan.paper if plan.paper is not None else plan.models.lpsi
    inputs = inputs_function(plan)
    ext = extension(plant._measure.function, inputs)
    lib = csim.library(plan.scenario, funcs, inputs, plan.models.ll, ext)
    attach = lib.formation_mujoco_attach
    attach.restype = ctypes.c_longlong
    attach.argtypes = [ctypes.c_void_p]
    keep: list = []
    with _lock:
        plant.reset(plan.X0)
        s = _struct(plant, keep)
        if attach(ctypes.byref(s)) != ctypes.sizeof(PlantStruct):
            attach(None)
            raise RuntimeError("internal: the MuJoCo plant's C struct is not PlantStruct")
        import time

        start = time.perf_counter()

        def physics_stop(done: int) -> Ending | None:
            if s.stop == 0 or done <= s.stop_period:
                return None
            n = int(s.stop_period) + 1
            return Ending(n, stop=Stop(_reason(plant, s), n * plan.period, None))

        try:
            ended = csim.run(plan, rec, lib=lib, plant_stop=physics_stop)
        finally:
            attach(None)
            total = time.perf_counter() - start
            rec.cost = {
                "plant_s": s.plant_s,
                "physics_s": s.physics_s,
                "controller_s": max(total - s.plant_s, 0.0),
                "total_s": total,
            }
    return ended
