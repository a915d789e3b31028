"""The paper's printed equations, transcribed term by term (eq. 7, Remark 4).

Everything here is as printed, in the paper's own variables
``l = l_ik``, ``psi = psi_ik``, ``dl``, ``dpsi`` and
``phi = psi + theta_i - theta_k`` (eq. 7's ``phi_ik = psi_ik + theta_ik``,
``theta_ik = theta_i - theta_k``), except P2, whose text is garbled and is
reconstructed (see :data:`TRANSCRIPTION_FINDINGS`).

Glossary: ``PRINTED_TERMS`` maps a term's name to its printed expression and
equation; ``TRANSCRIPTION_FINDINGS`` lists what in the printed model cannot
be used as printed and what we use instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

# The paper's variables (leader i, follower k).
l, psi, dl, dpsi = sp.symbols("l psi dl dpsi", real=True)
r = sp.Symbol("r", positive=True)
theta_i, theta_k = sp.symbols("theta_i theta_k", real=True)
dx_i, dy_i, dtheta_i = sp.symbols("dx_i dy_i dtheta_i", real=True)
dx_k, dy_k, dtheta_k = sp.symbols("dx_k dy_k dtheta_k", real=True)
pi_ix, pi_iy, pi_itheta = sp.symbols("pi_ix pi_iy pi_itheta", real=True)
pi_kx, pi_ky, pi_ktheta = sp.symbols("pi_kx pi_ky pi_ktheta", real=True)

phi = psi + theta_i - theta_k  # eq. (7): phi_ik = psi_ik + theta_i - theta_k
dphi = dpsi + dtheta_i - dtheta_k
_c = sp.cos(psi + theta_i)
_s = sp.sin(psi + theta_i)

#: The symbols the printed expressions are written in.
PAPER_VARIABLES = (l, psi, dl, dpsi)


@dataclass(frozen=True)
class PrintedTerm:
    """One printed term of eq. (7): its expression, where it is, and how it was read."""

    name: str
    equation: str
    expr: sp.Matrix
    note: str = ""


G_printed = sp.Matrix([[sp.cos(phi), r * sp.sin(phi)], [-sp.sin(phi) / l, r * sp.cos(phi) / l]])
L_printed = sp.Matrix([[-sp.cos(psi), 0], [sp.sin(psi) / l, -1]])
F1_printed = (
    dpsi**2 * l
    + 2 * dpsi * dtheta_i * l
    + dtheta_i**2 * l
    - r * sp.cos(phi) * dtheta_k**2
    - (dy_k * dtheta_k - dy_i * dtheta_i) * _c
    - (dx_i * dtheta_i - dx_k * dtheta_k) * _s
)
F2_printed = (
    -(dy_k * dphi - dpsi * dy_i) * _s
    - (dx_k * dphi - dpsi * dx_i) * _c
    - r * dtheta_k * dphi * sp.sin(phi)
) / l + dl * ((dy_i - dy_k) * _c - (dx_i - dx_k) * _s - r * dtheta_k * sp.cos(phi)) / l**2
P1_printed = -(pi_ix - pi_kx) * _c - (pi_iy - pi_ky) * _s + r * pi_ktheta * sp.sin(phi)
# Printed as \frac{\frac{A}{B}}{l}: the text extraction stacked the two lines of
# one long numerator as a fraction. Read as (A + B) / l, with
# A = (pi_ix - pi_kx) sin(psi + theta_i) and
# B = -(pi_iy - pi_ky) cos(psi + theta_i) + r pi_ktheta cos(phi) - l pi_itheta.
P2_printed = (
    (pi_ix - pi_kx) * _s - (pi_iy - pi_ky) * _c + r * pi_ktheta * sp.cos(phi) - l * pi_itheta
) / l

PRINTED_TERMS: dict[str, PrintedTerm] = {
    "G": PrintedTerm("G", "eq. (7)", G_printed),
    "L": PrintedTerm("L", "eq. (7)", L_printed),
    "F1": PrintedTerm("F1", "eq. (7)", sp.Matrix([F1_printed])),
    "F2": PrintedTerm("F2", "eq. (7)", sp.Matrix([F2_printed])),
    "P1": PrintedTerm("P1", "eq. (7)", sp.Matrix([P1_printed])),
    "P2": PrintedTerm(
        "P2",
        "eq. (7)",
        sp.Matrix([P2_printed]),
        note="garbled in the text; reconstructed as one numerator over l_ik",
    ),
}

#: Remark 4 as printed: det(G_ik) = r / l_ik < 1.
DET_G_PRINTED = r / l


@dataclass(frozen=True)
class Finding:
    """Something in the printed model that cannot be used as printed."""

    equation: str
    finding: str
    resolution: str


TRANSCRIPTION_FINDINGS: tuple[Finding, ...] = (
    Finding(
        "eq. (3)",
        "the matrix multiplying Delta_n u_n has four rows ([cos, 0; sin, 0; sin, 0; 0, 1]) "
        "and cannot be added to the 3-vectors of eq. (3)",
        "the 3x2 input matrix B(theta) = [cos, 0; sin, 0; 0, 1] implied by eq. (1) is used "
        "for both the nominal and the Delta channel (the duplicated 'sin' row is a typo)",
    ),
    Finding(
        "eq. (7), P2",
        "P2 is garbled by the text extraction: printed as a fraction of fractions "
        "\\frac{\\frac{A}{B}}{l}",
        "read as (A + B)/l_ik with A = (pi_ix - pi_kx) sin(psi+theta_i), "
        "B = -(pi_iy - pi_ky) cos(psi+theta_i) + r pi_ktheta cos(phi) - l pi_itheta; "
        "the derivation confirms this reading (see the P2 verdict)",
    ),
    Finding(
        "eq. (6)",
        "zeta_ik = arctan((y_i - y_k - r sin theta_k)/(x_i - x_k - r cos theta_k)) only "
        "covers the half plane x_i > x_bar_k: it is off by pi when the leader is behind "
        "the castor in x and undefined when x_i = x_bar_k",
        "atan2(y_i - y_bar_k, x_i - x_bar_k), the angle of the separation vector in all "
        "four quadrants; derivatives are the same where both are defined",
    ),
    Finding(
        "Remark 4",
        "'l_ik is always larger than r' is not a property of the model: it follows from the "
        "first ideal condition of §2.2 (no collisions), and then only as l_ik >= r",
        "det(G) = r/l_ik is derived exactly; invertibility needs only r != 0; the runtime "
        "stops a run when l_ik <= r",
    ),
    Finding(
        "§2.2 / eq. (7)",
        "the text says to 'substitute (2)' (no slipping) into the derivatives, while eq. (3) "
        "with pi_n models slipping and skidding, which violates (2)",
        "every printed term is checked both with velocities satisfying (2) and with "
        "slipping velocities",
    ),
    Finding(
        "§4.1",
        "'the jumping points in Fig. 7 are different in each of the simulations because the "
        "uncertainties in (31) are random': (31) is deterministic; only Delta of eq. (30) "
        "is random",
        "Delta is drawn per eq. (30) from a seeded generator; pi follows eq. (31) exactly",
    ),
)


@dataclass(frozen=True)
class PrintedInitialState:
    """A follower's initial pose and the initial state x^0 = [l, psi] the paper prints for it."""

    scenario: str  # the runtime's scenario file name
    section: str
    follower: int  # the paper's robot number
    leader_pose: tuple[float, float, float]
    follower_pose: tuple[float, float, float]
    printed: tuple[float, float]  # [l^0 (m), psi^0 (rad)]


_PI = float(sp.pi)
_TAU_41 = (0.5, 0.0, 0.5 * _PI)
_S2 = float(sp.sqrt(2))

#: §4.1-4.3: poses tau_n and the printed x^0_1k.
PRINTED_INITIAL_STATES: tuple[PrintedInitialState, ...] = (
    PrintedInitialState("line-circle", "§4.1", 2, _TAU_41, (0.8, -0.4, 0.0), (0.5, 3.2 / 4 * _PI)),
    PrintedInitialState("line-circle", "§4.1", 3, _TAU_41, (1.0, 0.5, _PI), (0.707, 0.75 * _PI)),
    # §4.2, Fig. 10: "the initial posture vectors ... are kept unchanged from 4.1".
    PrintedInitialState(
        "triangle-circle", "§4.2", 2, _TAU_41, (0.8, -0.4, 0.0), (0.5, 3.2 / 4 * _PI)
    ),
    PrintedInitialState(
        "triangle-circle", "§4.2", 3, _TAU_41, (1.0, 0.5, _PI), (0.707, 0.75 * _PI)
    ),
    PrintedInitialState(
        "line-sine", "§4.2", 2, (0.0, 0.0, 0.0), (1.0, -1.0, 0.75 * _PI), (_S2, 0.75 * _PI)
    ),
    PrintedInitialState(
        "line-sine", "§4.2", 3, (0.0, 0.0, 0.0), (-1.0, 1.0, 0.25 * _PI), (_S2, -0.25 * _PI)
    ),
    PrintedInitialState(
        "pentagon-line", "§4.3", 2, (0.0, 0.0, 0.0), (0.0, 0.3, 0.0), (0.3, 0.5 * _PI)
    ),
    PrintedInitialState(
        "pentagon-line", "§4.3", 3, (0.0, 0.0, 0.0), (0.0, 0.6, 0.0), (0.6, 0.5 * _PI)
    ),
    PrintedInitialState(
        "pentagon-line", "§4.3", 4, (0.0, 0.0, 0.0), (0.0, -0.3, 0.0), (0.3, -0.5 * _PI)
    ),
    PrintedInitialState(
        "pentagon-line", "§4.3", 5, (0.0, 0.0, 0.0), (0.0, -0.6, 0.0), (0.6, -0.5 * _PI)
    ),
)

#: §4: "Each robot is 0.05 m in radius."
ROBOT_RADIUS = 0.05
