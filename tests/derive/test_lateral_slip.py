"""The lateral-slip identity of eq. (3) (derive/lateral_slip.py), checked two ways.

Symbolically: for the paper's model, ``d/dt v_perp = pi_y cos(theta) - pi_x sin(theta)``
with no input, no Delta and no ``v_perp`` term; without pi it is zero; for order 1,
``v_perp`` is ``pi_perp`` itself.

Numerically and independently of derive/: eq. (3) written out here with NumPy,
integrated by DOP853 under arbitrary inputs, Delta and pi; the lateral velocity
``v_perp(t)`` of the integrated motion must equal ``v_perp(0) + int_0^t pi_perp``
(a quadrature of the same run), whatever the inputs do.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from derive.lateral_slip import lateral_slip
from derive.model_file import load_model


def _model_file(tmp_path, **changes: str):
    text = Path(load_model("paper").source).read_text(encoding="utf-8")
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "variant.toml"
    path.write_text(text.replace('name = "paper"', 'name = "variant"'), encoding="utf-8")
    return load_model(str(path))


def test_paper_model_lateral_velocity_is_an_undamped_integrator_of_pi():
    slip = lateral_slip(load_model("paper"))
    th = sp.Symbol("theta_k", real=True)
    px, py = sp.symbols("pi_kx pi_ky", real=True)
    assert sp.simplify(slip.expression - (py * sp.cos(th) - px * sp.sin(th))) == 0
    assert slip.quantity == "d/dt v_perp"
    assert (slip.depends_on_input, slip.damped, slip.driven) == (False, False, True)
    assert "pure integrator" in slip.finding


def test_without_disturbance_the_constraint_is_preserved(tmp_path):
    spec = _model_file(tmp_path, **{'disturbance = "additive"': 'disturbance = "none"'})
    slip = lateral_slip(spec)
    assert slip.expression == 0
    assert (slip.depends_on_input, slip.damped, slip.driven) == (False, False, False)


def test_order_one_slip_is_the_disturbance_itself():
    slip = lateral_slip(load_model("kinematic"))
    th = sp.Symbol("theta_k", real=True)
    px, py = sp.symbols("pi_kx pi_ky", real=True)
    assert slip.quantity == "v_perp"
    assert sp.simplify(slip.expression - (py * sp.cos(th) - px * sp.sin(th))) == 0
    assert "bounded" in slip.finding


def test_check_json_and_report_state_the_identity():
    from derive.check import run_check
    from derive.report import report_text

    result = run_check(load_model("paper"))
    doc = result.to_json()["lateral_slip"]
    assert doc["quantity"] == "d/dt v_perp"
    assert doc["controllable"] is False and doc["damped"] is False
    text = report_text(result)
    assert "## Lateral slip (eq. 3)" in text
    assert r"\frac{d}{dt} v_\perp" in text


def _pi(t: float) -> np.ndarray:
    """A disturbance with a mean across the wheels: eq. (31)'s follower sinusoid plus bias."""
    return np.array([0.2 * math.sin(math.pi * t) + 0.05, 0.2 * math.sin(math.pi * t) - 0.1, 0.3])


def _u(t: float) -> np.ndarray:
    return np.array([1.5 * math.sin(3.0 * t) + 0.4, 2.0 * math.cos(1.7 * t)])


def test_integrated_eq3_slides_by_the_integral_of_pi_perp():
    delta = np.array([0.12, -0.08])

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        x, y, th, dx, dy, dth = z[:6]
        a, b = (1.0 + delta) * _u(t)
        p = _pi(t)
        ddx = -dy * dth + math.cos(th) * a + p[0]
        ddy = dx * dth + math.sin(th) * a + p[1]
        ddth = b + p[2]
        pi_perp = p[1] * math.cos(th) - p[0] * math.sin(th)
        return np.array([dx, dy, dth, ddx, ddy, ddth, pi_perp])

    z0 = np.array([0.0, 0.0, 0.3, 0.4, -0.1, 0.2, 0.0])
    sol = solve_ivp(
        rhs, (0.0, 12.0), z0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True
    )
    assert sol.success
    ts = np.linspace(0.0, 12.0, 61)
    z = sol.sol(ts)
    v_perp = -z[3] * np.sin(z[2]) + z[4] * np.cos(z[2])
    v0 = -z0[3] * math.sin(z0[2]) + z0[4] * math.cos(z0[2])
    integral = z[6]
    assert np.max(np.abs(v_perp - (v0 + integral))) < 1e-8
    # and the inputs do not reach it: the slip grows by far more than the tolerance
    assert np.max(np.abs(v_perp - v0)) > 0.1


@pytest.mark.parametrize("scale", [0.0, 3.0])
def test_inputs_do_not_change_the_lateral_velocity(scale: float):
    """With the heading held (no rotation input or pi_theta), any acceleration input
    leaves the lateral velocity at t * pi_perp, the integral of a constant pi_perp."""

    def run(gain: float) -> float:
        def rhs(t: float, z: np.ndarray) -> np.ndarray:
            x, y, th, dx, dy, dth = z
            a = gain * math.sin(2.0 * t)
            p = np.array([0.1, -0.2, 0.0])
            return np.array(
                [
                    dx,
                    dy,
                    dth,
                    -dy * dth + math.cos(th) * a + p[0],
                    dx * dth + math.sin(th) * a + p[1],
                    0.0,
                ]
            )

        sol = solve_ivp(
            rhs, (0.0, 5.0), [0, 0, 0.7, 0, 0, 0], method="DOP853", rtol=1e-11, atol=1e-12
        )
        x, y, th, dx, dy, dth = sol.y[:, -1]
        return -dx * math.sin(th) + dy * math.cos(th)

    expected = 5.0 * (-0.2 * math.cos(0.7) - 0.1 * math.sin(0.7))
    assert run(scale) == pytest.approx(expected, abs=1e-9)


def test_lateral_damping_makes_the_slip_a_first_order_lag(tmp_path):
    spec = _model_file(
        tmp_path, **{'castor_offset = "r"': 'castor_offset = "r"\nlateral_damping = 2.5'}
    )
    slip = lateral_slip(spec)
    th = sp.Symbol("theta_k", real=True)
    dx, dy = sp.symbols("dx_k dy_k", real=True)
    px, py = sp.symbols("pi_kx pi_ky", real=True)
    v_perp = -dx * sp.sin(th) + dy * sp.cos(th)
    expected = sp.Rational(5, 2) * -v_perp + py * sp.cos(th) - px * sp.sin(th)
    assert sp.simplify(slip.expression - expected) == 0
    assert (slip.depends_on_input, slip.damped, slip.driven) == (False, True, True)
    assert "time constant 0.4 s" in slip.finding


def test_matched_disturbance_leaves_the_constraint_intact(tmp_path):
    spec = _model_file(tmp_path, **{'disturbance = "additive"': 'disturbance = "matched"'})
    slip = lateral_slip(spec)
    assert slip.expression == 0
    assert "matched" in slip.finding and not slip.driven


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("lateral_damping = -1.0", "'robot.lateral_damping': expected a damping coefficient"),
        ("lateral_damping = 1e9", "<= 1000"),
        ('lateral_damping = "high"', "lateral_damping"),
    ],
)
def test_bad_lateral_damping_is_one_line(tmp_path, change: str, message: str):
    from runtime.base.errors import FormationError

    with pytest.raises(FormationError) as err:
        _model_file(tmp_path, **{'castor_offset = "r"': f'castor_offset = "r"\n{change}'})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_lateral_damping_needs_order_two(tmp_path):
    from runtime.base.errors import FormationError

    text = Path(load_model("kinematic").source).read_text(encoding="utf-8")
    path = tmp_path / "k.toml"
    path.write_text(
        text.replace("[robot]", "[robot]\nlateral_damping = 1.0", 1).replace(
            'name = "kinematic"', 'name = "k2"'
        ),
        encoding="utf-8",
    )
    with pytest.raises(FormationError, match="needs order = 2"):
        load_model(str(path))
