"""Performance metrics of a formation run, pure functions over the logged arrays.

The paper compares R-A SMC with the sole SMC only by plots (Fig. 6-9). These
numbers make the comparison checkable: formation error (eq. 16's ``x_e``),
control effort and chattering of ``u`` (eq. 20), and how well the fuzzy
compensator's ``d_hat`` (eq. 13) tracks the true uncertainty ``d`` (eq. 8).

Log layout (one run of one controller; ``T`` samples, ``N`` robots, ``F = N - 1``
followers). A plain ``dict`` of NumPy arrays:

==================  ===========  =====================================================
key                 shape        meaning
==================  ===========  =====================================================
``t``               ``(T,)``     sample times [s], increasing
``robot_ids``       ``(N,)``     paper's robot numbers, leader first, then followers
``q``               ``(T,N,3)``  poses ``[x, y, theta]`` (eq. 1)
``dq``              ``(T,N,3)``  velocities ``[xdot, ydot, thetadot]``
``follower_ids``    ``(F,)``     robot numbers of the followers; follower ``f`` is robot
                                 index ``f + 1``
``leader_index``    ``(F,)``     robot index of each follower's leader (0 = the leader)
``desired``         ``(F,2)``    ``x^d = [l^d, psi^d]`` per follower
``l``, ``psi``      ``(T,F)``    relative state (eq. 4, 5), ``psi`` in ``(-pi, pi]``
``s``               ``(T,F,2)``  sliding surface (eq. 16)
``u``               ``(T,F,2)``  follower input ``[alpha, beta]`` (eq. 20)
``d``               ``(T,F,2)``  true uncertainty ``d`` (eq. 8)
``d_hat``           ``(T,F,2)``  FIS output (eq. 13); zeros for the sole SMC
``u_leader``        ``(T,2)``    optional: the leader's input
``controller``      ``str``      optional: variant name (``ra-smc``, ``smc``, ...)
``scenario``        ``str``      optional: scenario name
``radius``          scalar       optional: robot radius r [m] (figures; default 0.05)
==================  ===========  =====================================================

Conventions:

- Integrals use the trapezoidal rule over the sample times. ``rms(y) =
  sqrt(int y^2 dt / duration)``, ``iae(y) = int |y| dt``, both over a window.
- Window ``"second-half"`` (default for the steady-state numbers) keeps the
  samples with ``t >= t_0 + (t_end - t_0) / 2``; ``"all"`` keeps every sample.
- Formation error ``e = [l - l^d, wrap(psi - psi^d)]`` with the angle wrapped to
  ``(-pi, pi]``.
- Control effort ``E = int |u|^2 dt`` (Euclidean norm of ``[alpha, beta]``, mixed
  units m^2/s^4 and rad^2/s^4 summed as numbers) over the **whole** run, and
  ``rms_u = sqrt(E / duration)``.
- Chattering index: total variation of each input component per second,
  ``sum_n |u_{n+1} - u_n| / (t_end - t_start)`` over the window; it grows with
  switching (``sign``) and depends on the sampling, so compare runs at the same
  controller period only.
- Compensation ratio ``rms(d_hat - d) / rms(d)`` per component over the window:
  0 is perfect, 1 is "no compensation" (the sole SMC has ``d_hat = 0``).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from runtime.base.angles import wrap_angle

#: Keys every log must have, with the number of dimensions of each array.
LOG_KEYS: dict[str, int] = {
    "t": 1,
    "robot_ids": 1,
    "q": 3,
    "dq": 3,
    "follower_ids": 1,
    "leader_index": 1,
    "desired": 2,
    "l": 2,
    "psi": 2,
    "s": 3,
    "u": 3,
    "d": 3,
    "d_hat": 3,
}


def check_log(log: Mapping[str, ArrayLike]) -> None:
    """Raise ``ValueError`` naming the first missing or misshapen entry of a log."""
    for key, ndim in LOG_KEYS.items():
        if key not in log:
            raise ValueError(f"log has no {key!r}")
        if np.ndim(log[key]) != ndim:
            raise ValueError(f"log[{key!r}] must have {ndim} dimensions, got {np.shape(log[key])}")
    n_t = np.shape(log["t"])[0]
    n_r = np.shape(log["robot_ids"])[0]
    n_f = np.shape(log["follower_ids"])[0]
    expect = {
        "q": (n_t, n_r, 3),
        "dq": (n_t, n_r, 3),
        "leader_index": (n_f,),
        "desired": (n_f, 2),
        "l": (n_t, n_f),
        "psi": (n_t, n_f),
        "s": (n_t, n_f, 2),
        "u": (n_t, n_f, 2),
        "d": (n_t, n_f, 2),
        "d_hat": (n_t, n_f, 2),
    }
    if n_r != n_f + 1:
        raise ValueError(f"{n_r} robots but {n_f} followers (expected one leader)")
    for key, shape in expect.items():
        if np.shape(log[key]) != shape:
            raise ValueError(f"log[{key!r}] has shape {np.shape(log[key])}, expected {shape}")
    if "u_leader" in log and np.shape(log["u_leader"]) != (n_t, 2):
        raise ValueError(f"log['u_leader'] must have shape {(n_t, 2)}")


def window_mask(t: np.ndarray, window: str = "second-half") -> np.ndarray:
    """Boolean mask of the samples in ``window`` (``"second-half"`` or ``"all"``)."""
    t = np.asarray(t, dtype=float)
    if window == "all":
        return np.ones(t.shape, dtype=bool)
    if window == "second-half":
        return t >= t[0] + 0.5 * (t[-1] - t[0])
    raise ValueError(f"window must be 'second-half' or 'all', got {window!r}")


def formation_error(l: np.ndarray, psi: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """``e = [l - l^d, wrap(psi - psi^d)]``: ``(T, F), (T, F), (F, 2) -> (T, F, 2)``."""
    desired = np.asarray(desired, dtype=float)
    e_l = np.asarray(l, dtype=float) - desired[..., 0]
    e_psi = wrap_angle(np.asarray(psi, dtype=float) - desired[..., 1])
    return np.stack([e_l, e_psi], axis=-1)


def _span(t: np.ndarray) -> float:
    return float(t[-1] - t[0])


def integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal ``int y dt`` along the first axis."""
    return np.trapezoid(np.asarray(y, dtype=float), np.asarray(t, dtype=float), axis=0)


def rms(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``sqrt(int y^2 dt / (t_end - t_0))`` along the first axis (``|y|`` for one sample)."""
    y = np.asarray(y, dtype=float)
    if y.shape[0] == 1 or _span(t) == 0.0:
        return np.sqrt(np.mean(y**2, axis=0))
    return np.sqrt(integral(t, y**2) / _span(t))


def iae(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Integral of the absolute error ``int |y| dt`` along the first axis."""
    return integral(t, np.abs(y))


def peak(y: np.ndarray) -> np.ndarray:
    """``max |y|`` along the first axis."""
    return np.max(np.abs(np.asarray(y, dtype=float)), axis=0)


def control_effort(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``E = int |u|^2 dt``, ``u`` ``(T, ..., 2) -> (...)`` (norm over the last axis)."""
    return integral(t, np.sum(np.asarray(u, dtype=float) ** 2, axis=-1))


def chattering_index(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Total variation per second ``sum |u_{n+1} - u_n| / (t_end - t_0)``, per component."""
    span = _span(t)
    if span == 0.0:
        return np.zeros(np.shape(u)[1:])
    return np.sum(np.abs(np.diff(np.asarray(u, dtype=float), axis=0)), axis=0) / span


def compensation_ratio(t: np.ndarray, d_hat: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``rms(d_hat - d) / rms(d)`` per component (``nan`` where ``rms(d) = 0``)."""
    num = rms(t, np.asarray(d_hat, float) - np.asarray(d, float))
    den = rms(t, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def follower_metrics(log: Mapping[str, np.ndarray], window: str = "second-half") -> dict:
    """All metrics of one run, each an array ``(F,)`` in follower order.

    Keys: ``rms_l``, ``rms_psi``, ``iae_l``, ``iae_psi``, ``peak_l``, ``peak_psi``
    (formation error over ``window``), ``peak_l_all``, ``peak_psi_all`` (whole
    run), ``effort`` and ``rms_u`` (whole run), ``chatter_alpha``,
    ``chatter_beta`` (over ``window``), ``d_ratio_1``, ``d_ratio_2`` (over
    ``window``).
    """
    check_log(log)
    t = np.asarray(log["t"], dtype=float)
    e = formation_error(log["l"], log["psi"], log["desired"])
    m = window_mask(t, window)
    tw, ew = t[m], e[m]
    u = np.asarray(log["u"], dtype=float)
    out = {
        "rms_l": rms(tw, ew[..., 0]),
        "rms_psi": rms(tw, ew[..., 1]),
        "iae_l": iae(tw, ew[..., 0]),
        "iae_psi": iae(tw, ew[..., 1]),
        "peak_l": peak(ew[..., 0]),
        "peak_psi": peak(ew[..., 1]),
        "peak_l_all": peak(e[..., 0]),
        "peak_psi_all": peak(e[..., 1]),
        "effort": control_effort(t, u),
    }
    span = _span(t)
    out["rms_u"] = np.sqrt(out["effort"] / span) if span > 0 else np.sqrt(np.sum(u[0] ** 2, -1))
    chat = chattering_index(tw, u[m])
    out["chatter_alpha"], out["chatter_beta"] = chat[..., 0], chat[..., 1]
    ratio = compensation_ratio(tw, np.asarray(log["d_hat"])[m], np.asarray(log["d"])[m])
    out["d_ratio_1"], out["d_ratio_2"] = ratio[..., 0], ratio[..., 1]
    return out


def metrics_table(
    logs: Mapping[str, Mapping[str, np.ndarray]], window: str = "second-half"
) -> list[dict]:
    """One row per (controller, follower): ``{"controller", "follower", <metric>: float}``."""
    rows = []
    for name, log in logs.items():
        m = follower_metrics(log, window)
        for f, fid in enumerate(np.asarray(log["follower_ids"]).tolist()):
            rows.append(
                {"controller": name, "follower": int(fid)} | {k: float(v[f]) for k, v in m.items()}
            )
    return rows
