"""Angle wrapping to ``(-pi, pi]``, in NumPy and as a CasADi expression.

The one place the project wraps angles: the psi error of eq. (16), the
leader's heading error, the metrics' formation error and the figures.
``pi`` stays ``pi`` and ``-pi`` becomes ``pi``.
"""

from __future__ import annotations

import math
from typing import TypeVar

import casadi as ca
import numpy as np

TWO_PI = 2.0 * math.pi

#: A CasADi symbolic expression, MX or SX; wrapping returns the kind it is given.
Symbolic = TypeVar("Symbolic", ca.MX, ca.SX)


def wrap_angle(a: float | np.ndarray) -> np.ndarray:
    """Wrap angles (a number or an array) to ``(-pi, pi]``."""
    return math.pi - np.mod(math.pi - np.asarray(a, dtype=float), TWO_PI)


def wrap_angle_mx(a: Symbolic) -> Symbolic:
    """CasADi twin of :func:`wrap_angle` (floor-based, the same ``(-pi, pi]``)."""
    b = math.pi - a
    return math.pi - (b - TWO_PI * ca.floor(b / TWO_PI))
