"""Performance metrics of a formation run, pure functions over the logged arrays.

The paper compares R-A SMC with the sole SMC only by plots (Fig. 6-9). These
numbers make the comparison checkable: formation error (eq. 16's ``x_e``),
control effort and chattering of ``u`` (eq. 20), and how well the fuzzy
compensator's ``d_hat`` (eq. 13) tracks the true uncertainty ``d`` (eq. 8).

Input is one :class:`runtime.team.log.SimulationLog` per controller (its docstring lists
the fields, shapes and units).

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
- Imperfections (``[sensing]``, ``[communication]``, ``[actuators]``): the metrics use
  the true states (``l``, ``psi`` of the log), never what a controller saw.
  ``lost_messages``: messages of the follower's link lost up to the last sample;
  ``time_at_limit``: the samples at which a bound clipped the follower's input, times
  the sample period [s] (exact for a log of every period, an estimate from the samples
  of a decimated one).
- Windowed RMS (the trend of a long run): the formation error's ``rms`` over
  consecutive windows ``[t_0 + k L, t_0 + (k + 1) L)`` (the last one closed), of
  length ``L`` = :func:`default_window` (10 % of the run, at most
  :data:`LONGEST_WINDOW` = 60 s) unless given; the run's span ``t_end - t_0`` holds
  ``floor(span / L)`` of them (a shorter rest is left out).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from runtime.base.angles import wrap_angle
from runtime.team.log import SimulationLog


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


#: The longest default window of :func:`windowed_rms` [s].
LONGEST_WINDOW = 60.0


def default_window(t: np.ndarray) -> float:
    """The default window length: 10 % of the span of ``t``, at most :data:`LONGEST_WINDOW`."""
    return min(0.1 * _span(np.asarray(t, dtype=float)), LONGEST_WINDOW)


def rms_between(
    t: np.ndarray, y: np.ndarray, start: float, stop: float, closed: bool = False
) -> np.ndarray:
    """:func:`rms` of the samples with ``start <= t < stop`` (``<= stop`` if ``closed``);
    ``nan`` when there are none."""
    t = np.asarray(t, dtype=float)
    m = (t >= start) & ((t <= stop) if closed else (t < stop))
    y = np.asarray(y, dtype=float)
    if not m.any():
        return np.full(y.shape[1:], np.nan)
    return rms(t[m], y[m])


def windowed_rms(
    t: np.ndarray, y: np.ndarray, length: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``(starts (k,), rms (k, ...))``: :func:`rms` of ``y`` over the consecutive windows
    of the module docstring (``length`` [s], default :func:`default_window`)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 2 or _span(t) == 0.0:
        return np.zeros(0), np.zeros((0, *y.shape[1:]))
    L = default_window(t) if length is None else float(length)
    if not L > 0:
        raise ValueError(f"window length must be > 0, got {L}")
    k = int(np.floor(_span(t) / L * (1 + 1e-12)))
    starts = t[0] + L * np.arange(k)
    values = [rms_between(t, y, a, a + L, closed=(j == k - 1)) for j, a in enumerate(starts)]
    return starts, (np.array(values) if values else np.zeros((0, *y.shape[1:])))


def windowed_metrics(log: SimulationLog, length: float | None = None) -> dict:
    """The windowed RMS of ``e_l`` and ``e_psi`` of one run, as JSON-ready lists:
    ``{"window": L, "t_start": [k], "rms_l": [k][F], "rms_psi": [k][F], "followers": [F]}``."""
    L = (default_window(log.t) if log.n_samples > 1 else 0.0) if length is None else length
    e = formation_error(log.l, log.psi, log.desired)
    starts, r_l = windowed_rms(log.t, e[..., 0], L) if L > 0 else (np.zeros(0), np.zeros(0))
    _, r_psi = windowed_rms(log.t, e[..., 1], L) if L > 0 else (None, np.zeros(0))
    return {
        "window": float(L),
        "followers": log.follower_ids.tolist(),
        "t_start": starts.tolist(),
        "rms_l": np.asarray(r_l).tolist(),
        "rms_psi": np.asarray(r_psi).tolist(),
    }


def _as_slice(mask: np.ndarray) -> np.ndarray | slice:
    """``mask`` as the slice of the same samples when they are one run of consecutive
    samples (a window of increasing times), so the windowed arrays are views, not copies."""
    idx = np.flatnonzero(mask)
    if idx.size and idx[-1] - idx[0] + 1 == idx.size:
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return mask


#: Every metric of :func:`follower_metrics`: its one meaning (``metrics.json``'s
#: ``metric_definitions``). ``e = [l - l^d, psi - psi^d]``; "second half" is the window
#: ``t >= duration / 2`` of :func:`window_mask`.
METRIC_DEFINITIONS: dict[str, str] = {
    "rms_l": "RMS of e_l = l - l^d over the second half [m]",
    "rms_psi": "RMS of e_psi = psi - psi^d over the second half [rad]",
    "iae_l": "integral of |e_l| over the second half [m s]",
    "iae_psi": "integral of |e_psi| over the second half [rad s]",
    "peak_l": "peak |e_l| over the second half [m]",
    "peak_psi": "peak |e_psi| over the second half [rad]",
    "peak_l_all": "peak |e_l| over the whole run [m]",
    "peak_psi_all": "peak |e_psi| over the whole run [rad]",
    "effort": "integral of |u|^2 dt over the whole run",
    "rms_u": "sqrt(effort / duration): the RMS of |u| over the whole run",
    "chatter_alpha": "total variation of alpha per second over the second half",
    "chatter_beta": "total variation of beta per second over the second half",
    "d_ratio_1": "rms(d_hat_1 - d_1) / rms(d_1) over the second half (null where d_1 = 0)",
    "d_ratio_2": "rms(d_hat_2 - d_2) / rms(d_2) over the second half (null where d_2 = 0)",
    "lost_messages": "messages from the leader lost over the whole run",
    "time_at_limit": "time any input was at its actuator limit over the whole run [s]",
}
#: The short name every output (the CLI's summary, the report's tables) prints for a metric.
METRIC_LABELS: dict[str, str] = {
    "rms_l": "RMS e_l (second half)",
    "rms_psi": "RMS e_psi (second half)",
    "peak_l": "peak e_l (second half)",
    "peak_psi": "peak e_psi (second half)",
    "peak_l_all": "peak e_l (whole run)",
    "peak_psi_all": "peak e_psi (whole run)",
}


def follower_metrics(log: SimulationLog, window: str = "second-half") -> dict:
    """All metrics of one run, each an array ``(F,)`` in follower order.

    Keys: ``rms_l``, ``rms_psi``, ``iae_l``, ``iae_psi``, ``peak_l``, ``peak_psi``
    (formation error over ``window``), ``peak_l_all``, ``peak_psi_all`` (whole
    run), ``effort`` and ``rms_u`` (whole run), ``chatter_alpha``,
    ``chatter_beta`` (over ``window``), ``d_ratio_1``, ``d_ratio_2`` (over
    ``window``), ``lost_messages`` and ``time_at_limit`` (whole run).
    """
    t = log.t
    e = formation_error(log.l, log.psi, log.desired)
    m = _as_slice(window_mask(t, window))
    tw, ew = t[m], e[m]
    u = log.u
    peak_w, peak_all = peak(ew), peak(e)  # (F, 2) each: a maximum is exact in any order
    out = {
        "rms_l": rms(tw, ew[..., 0]),
        "rms_psi": rms(tw, ew[..., 1]),
        "iae_l": iae(tw, ew[..., 0]),
        "iae_psi": iae(tw, ew[..., 1]),
        "peak_l": peak_w[..., 0],
        "peak_psi": peak_w[..., 1],
        "peak_l_all": peak_all[..., 0],
        "peak_psi_all": peak_all[..., 1],
        "effort": control_effort(t, u),
    }
    span = _span(t)
    out["rms_u"] = np.sqrt(out["effort"] / span) if span > 0 else np.sqrt(np.sum(u[0] ** 2, -1))
    chat = chattering_index(tw, u[m])
    out["chatter_alpha"], out["chatter_beta"] = chat[..., 0], chat[..., 1]
    ratio = compensation_ratio(tw, log.d_hat[m], log.d[m])
    out["d_ratio_1"], out["d_ratio_2"] = ratio[..., 0], ratio[..., 1]
    lost, at_limit = np.asarray(log.lost), np.asarray(log.at_limit)
    out["lost_messages"] = lost[-1] if log.n_samples else np.zeros(log.n_followers)
    step = span / (log.n_samples - 1) if log.n_samples > 1 else 0.0
    out["time_at_limit"] = np.sum(at_limit[:, 1:], axis=0) * step
    return out


def metrics_table(logs: Mapping[str, SimulationLog], window: str = "second-half") -> list[dict]:
    """One row per (controller, follower): ``{"controller", "follower", <metric>: float}``."""
    rows = []
    for name, log in logs.items():
        m = follower_metrics(log, window)
        for f, fid in enumerate(log.follower_ids.tolist()):
            rows.append(
                {"controller": name, "follower": int(fid)} | {k: float(v[f]) for k, v in m.items()}
            )
    return rows
