"""Text I/O of the export's host tool ``fsmc_replay``.

``fsmc_replay`` runs ``fsmc_step`` (eq. 11-21) over states read from stdin and
prints, per step, the code, ``u`` (eq. 20), whether the controller was left
unchanged, ``s`` (eq. 16) and ``d_hat`` (eq. 13), then the final Theta (eq. 21):
:func:`replay_text` writes its input, :func:`parse_replay` reads its output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from runtime.base.errors import FormationError


def replay_text(
    leader: np.ndarray,
    follower: np.ndarray,
    desired: np.ndarray,
    leader_input: np.ndarray | None = None,
) -> str:
    """stdin of ``fsmc_replay``: one line of 16 numbers per step (``nan``, ``inf`` allowed):
    leader[6], follower[6], desired[2], the leader's input[2] (zeros when not given)."""
    desired = np.atleast_2d(desired)
    ui = np.zeros((desired.shape[0], 2)) if leader_input is None else np.atleast_2d(leader_input)
    rows = np.column_stack([np.atleast_2d(leader), np.atleast_2d(follower), desired, ui])
    return "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in rows)


@dataclass(frozen=True)
class ReplayOutput:
    """What ``fsmc_replay`` printed: per step code, u, whether the controller struct was
    left byte-identical, s and d_hat; the final Theta; sizeof(fsmc_controller)."""

    codes: np.ndarray
    u: np.ndarray
    unchanged: np.ndarray
    s: np.ndarray
    d_hat: np.ndarray
    theta: np.ndarray
    sizeof: int


def parse_replay(text: str, n_rules: int) -> ReplayOutput:
    """Parse the stdout of ``fsmc_replay`` (see the export's README)."""
    codes, u, unchanged, s, dh = [], [], [], [], []
    theta = None
    sizeof = -1
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "step":
            codes.append(int(parts[1]))
            u.append([float(parts[2]), float(parts[3])])
            unchanged.append(parts[4] == "1")
            s.append([float(parts[5]), float(parts[6])])
            dh.append([float(parts[7]), float(parts[8])])
        elif parts[0] == "theta":
            theta = np.array([float(v) for v in parts[1:]]).reshape(n_rules, 2)
        elif parts[0] == "sizeof":
            sizeof = int(parts[1])
    if theta is None:
        raise FormationError("fsmc_replay printed no theta line")
    return ReplayOutput(
        np.array(codes, dtype=int),
        np.array(u).reshape(-1, 2),
        np.array(unchanged, dtype=bool),
        np.array(s).reshape(-1, 2),
        np.array(dh).reshape(-1, 2),
        theta,
        sizeof,
    )
