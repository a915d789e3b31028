"""An independent numerical check of the derived formation dynamics, eq. (7).

Nothing here comes from ``derive/`` except the final expressions G, L, F, P,
which are only *evaluated* (lambdify). The robots are simulated with a NumPy
implementation of eq. (3) (order 2) or eq. (1) with the same uncertainty
(order 1), written out below from the paper:

    [x'', y'', theta''] = [-y' theta', x' theta', 0] + B(theta) (I + Delta) u + pi(t),
    B(theta) = [[cos theta, 0], [sin theta, 0], [0, 1]],

integrated with DOP853 (rtol 1e-11, atol 1e-12). The outputs l(t), psi(t)
(eq. 4-6, castor offset r = 0.05, atan2, psi unwrapped) or l_ik(t), l_jk(t)
(l-l scheme) are computed from the integrated poses with our own formulas and
differentiated numerically with 8th-order central differences of the dense
output. That numerical T'' (or T') is compared with
``G (I + Delta_k) u_k + sum_m L_m (I + Delta_m) u_m + F + P`` evaluated at the
same instants.

The initial velocities are slipping ones (they violate eq. 2) and pi has
lateral components, so the check covers slipping, not only rolling.

Tolerance. The dense output is accurate to ~1e-11 (rtol 1e-11 on states of
size ~1); the 9-point stencil with step h = 0.02 amplifies that by
sum|w|/h^2 ~ 1.5e4 for the second derivative (~1e-7) and its truncation
error is ~h^8 f^(10) / 3150 ~ 1e-12 for inputs of frequency <= 3 rad/s.
Observed: max |T''_numeric - T''_derived| ~ 5e-8 to 1.5e-7 on signals of size
1-4. We accept 1e-5 relative to the size of the signal (the largest |T''|
over the checked instants, per row): two orders of margin over the observed
error, and four orders below what a wrong term produces (a single missing
product of rates gives ~1e-1; see the mutation test at the end).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

R_CASTOR = 0.05  # §4: "Each robot is 0.05 m in radius"; eq. (4): castor at offset r
H = 0.02  # finite-difference step (s)
REL_TOL = 1e-5

# 8th-order central differences on 9 points (offsets -4..4).
W1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
W2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
OFFSETS = np.arange(-4, 5)


# --- our own plant (eq. 1 / eq. 3) -----------------------------------------------------


class SumOfSines:
    """A smooth signal sum_m a_m sin(w_m t + phi_m) + c, seeded coefficients, shape (dim,)."""

    def __init__(self, rng: np.random.Generator, dim: int, amplitude: float) -> None:
        self.a = rng.uniform(-amplitude, amplitude, size=(dim, 3))
        self.w = rng.uniform(0.5, 3.0, size=(dim, 3))
        self.phi = rng.uniform(-np.pi, np.pi, size=(dim, 3))
        self.c = rng.uniform(-amplitude, amplitude, size=dim) / 2

    def __call__(self, t: float) -> np.ndarray:
        return (self.a * np.sin(self.w * t + self.phi)).sum(axis=1) + self.c


class SimRobot:
    """One robot: constant Delta = diag(eps, eps') (range of eq. 30), inputs u(t), pi(t)."""

    def __init__(self, rng: np.random.Generator, u_amp: float, pi_amp: float) -> None:
        self.delta = rng.uniform(-0.15, 0.15, size=2)
        self.u = SumOfSines(rng, 2, u_amp)
        self.pi = SumOfSines(rng, 3, pi_amp)

    def effective_input(self, t: float) -> np.ndarray:
        return (1.0 + self.delta) * self.u(t)


def B(theta: float) -> np.ndarray:
    return np.array([[np.cos(theta), 0.0], [np.sin(theta), 0.0], [0.0, 1.0]])


def rhs_order2(robots: list[SimRobot]):
    def f(t: float, s: np.ndarray) -> np.ndarray:
        out = np.empty_like(s)
        for n, rb in enumerate(robots):
            q, dq = s[6 * n : 6 * n + 3], s[6 * n + 3 : 6 * n + 6]
            drift = np.array([-dq[1] * dq[2], dq[0] * dq[2], 0.0])
            out[6 * n : 6 * n + 3] = dq
            out[6 * n + 3 : 6 * n + 6] = drift + B(q[2]) @ rb.effective_input(t) + rb.pi(t)
        return out

    return f


def rhs_order1(robots: list[SimRobot]):
    def f(t: float, s: np.ndarray) -> np.ndarray:
        out = np.empty_like(s)
        for n, rb in enumerate(robots):
            q = s[3 * n : 3 * n + 3]
            out[3 * n : 3 * n + 3] = B(q[2]) @ rb.effective_input(t) + rb.pi(t)
        return out

    return f


def integrate(f, s0: np.ndarray, t_end: float):
    sol = solve_ivp(f, (0.0, t_end), s0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success, sol.message
    return sol.sol


# --- our own outputs (eq. 4-6 and the l-l distances) ------------------------------------


def separation(leader_q: np.ndarray, follower_q: np.ndarray) -> np.ndarray:
    """p_leader - castor of the follower, eq. (4): castor = p_k + r [cos, sin](theta_k)."""
    xk, yk, thk = follower_q[..., 0], follower_q[..., 1], follower_q[..., 2]
    ex = leader_q[..., 0] - (xk + R_CASTOR * np.cos(thk))
    ey = leader_q[..., 1] - (yk + R_CASTOR * np.sin(thk))
    return np.stack([ex, ey], axis=-1)


def outputs_l_psi(poses: np.ndarray) -> np.ndarray:
    """poses (..., 2, 3) = [leader, follower]; returns (..., 2) = [l, psi] (psi not unwrapped)."""
    e = separation(poses[..., 0, :], poses[..., 1, :])
    l_ik = np.hypot(e[..., 0], e[..., 1])
    psi = np.pi + np.arctan2(e[..., 1], e[..., 0]) - poses[..., 0, 2]
    return np.stack([l_ik, psi], axis=-1)


def outputs_l_l(poses: np.ndarray) -> np.ndarray:
    """poses (..., 3, 3) = [i, j, follower]; returns [l_ik, l_jk]."""
    ei = separation(poses[..., 0, :], poses[..., 2, :])
    ej = separation(poses[..., 1, :], poses[..., 2, :])
    return np.stack([np.hypot(ei[..., 0], ei[..., 1]), np.hypot(ej[..., 0], ej[..., 1])], -1)


def numeric_derivative(dense, t: float, n_robots: int, stride: int, outputs, order: int):
    """d^order/dt^order of outputs(poses(t)) by the 9-point stencil; angles unwrapped."""
    ts = t + H * OFFSETS
    states = dense(ts).T  # (9, n_state)
    poses = np.stack([states[:, stride * n : stride * n + 3] for n in range(n_robots)], axis=1)
    T = outputs(poses)  # (9, 2)
    T = np.unwrap(T, axis=0)  # harmless on distances (they never jump by pi)
    w = W2 if order == 2 else W1
    return w @ T / H**order


# --- the derived model, evaluated --------------------------------------------------------


def derived_rhs(model):
    """A function (state, u's, pi's) -> G(I+D_k)u_k + sum L(I+D_m)u_m + F + P, via lambdify."""
    robots = model.robots  # (*leaders, follower)
    args = [model.r]
    for n in robots:
        args += [*n.q, *n.dq, *n.u, *n.pi_symbols]
    exprs = [model.G, *model.L, model.F, model.P]
    used = set().union(*(e.free_symbols for e in exprs))
    assert used <= set(args), f"undeclared symbols {used - set(args)}"
    f = sp.lambdify(args, exprs, "numpy")
    order = model.spec.order
    stride = 6 if order == 2 else 3

    def evaluate(state: np.ndarray, t: float, sims: list[SimRobot]) -> np.ndarray:
        vals = [R_CASTOR]
        for n, sim in enumerate(sims):
            q = state[stride * n : stride * n + 3]
            dq = state[stride * n + 3 : stride * n + 6] if order == 2 else np.zeros(3)
            vals += [*q, *dq, *sim.u(t), *sim.pi(t)]
        G, *Ls, F, P = (np.asarray(m, dtype=float) for m in f(*vals))
        total = G @ sims[-1].effective_input(t) + F.ravel() + P.ravel()
        for Lm, sim in zip(Ls, sims[:-1], strict=True):
            total = total + Lm @ sim.effective_input(t)
        return total

    return evaluate


@pytest.fixture(scope="module")
def models(derivations):
    return {name: derivations.model(name) for name in ("paper", "l-l", "kinematic")}


# --- scenario set-up ---------------------------------------------------------------------


def slipping_state(rng: np.random.Generator, pose: tuple[float, float, float]) -> np.ndarray:
    """[x, y, theta, x', y', theta'] with a lateral velocity: violates eq. (2)."""
    th = pose[2]
    v, v_lat, w = rng.uniform(0.2, 0.6), rng.uniform(0.15, 0.4), rng.uniform(-0.8, 0.8)
    dx = v * np.cos(th) - v_lat * np.sin(th)
    dy = v * np.sin(th) + v_lat * np.cos(th)
    s = np.array([*pose, dx, dy, w])
    assert abs(-np.sin(th) * dx + np.cos(th) * dy) > 0.1  # eq. (2) violated
    return s


def lateral_slip(dense, ts: np.ndarray, n: int) -> np.ndarray:
    """|-sin(theta) x' + cos(theta) y'| of robot n (order 2 state layout) at times ts."""
    s = dense(ts)
    th, dx, dy = s[6 * n + 2], s[6 * n + 3], s[6 * n + 4]
    return np.abs(-np.sin(th) * dx + np.cos(th) * dy)


T_END = 2.5
T_CHECK = np.linspace(0.1, T_END - 0.1, 25)


def run_order2(model, poses, seed: int):
    rng = np.random.default_rng(seed)
    sims = [SimRobot(rng, u_amp=0.8, pi_amp=0.3) for _ in poses]
    s0 = np.concatenate([slipping_state(rng, p) for p in poses])
    dense = integrate(rhs_order2(sims), s0, T_END)
    return sims, dense


def compare(model, sims, dense, outputs, order: int):
    evaluate = derived_rhs(model)
    stride = 6 if order == 2 else 3
    num, der = [], []
    for t in T_CHECK:
        num.append(numeric_derivative(dense, t, len(sims), stride, outputs, order))
        der.append(evaluate(dense(t), t, sims))
    return np.array(num), np.array(der)


# --- tests -------------------------------------------------------------------------------


def test_stencils_reach_the_accuracy_the_tolerance_assumes():
    """The 9-point stencils on sin(3t) + a 1e-11 perturbation: errors well below 1e-5."""
    rng = np.random.default_rng(0)
    t0 = 0.7
    f = np.sin(3 * (t0 + H * OFFSETS)) + 1e-11 * rng.standard_normal(9)
    assert abs(W1 @ f / H - 3 * np.cos(3 * t0)) < 1e-8
    assert abs(W2 @ f / H**2 + 9 * np.sin(3 * t0)) < 1e-6
    assert abs(W1.sum()) < 1e-15 and abs(W2.sum()) < 1e-12


@pytest.mark.parametrize("seed", [1, 2])
def test_paper_model_matches_simulated_second_derivative(models, seed):
    model = models["paper"]
    poses = [(0.3, 0.2, 0.4), (-0.6, -0.4, 1.2)]  # leader i, follower k: 1 m apart
    sims, dense = run_order2(model, poses, seed)
    ts = np.linspace(0, T_END, 200)
    traj = dense(ts)
    lk = outputs_l_psi(np.stack([traj[0:3].T, traj[6:9].T], axis=1))[:, 0]
    assert lk.min() > 0.3, "robots came too close; choose another seed"
    # the trajectory really slips (eq. 2 violated) for both robots, not only at t = 0
    for n in range(2):
        assert lateral_slip(dense, T_CHECK, n).mean() > 0.05
    num, der = compare(model, sims, dense, outputs_l_psi, order=2)
    scale = np.abs(num).max(axis=0)
    assert scale.min() > 0.1  # a real signal in both rows
    err = np.abs(num - der).max(axis=0) / scale
    assert err.max() < REL_TOL, f"relative error per row {err}"


def test_l_l_model_matches_simulated_second_derivative(models):
    model = models["l-l"]
    poses = [(0.8, 0.5, 0.3), (0.6, -0.7, -0.5), (-0.4, 0.1, 2.0)]  # i, j, follower k
    sims, dense = run_order2(model, poses, seed=7)
    ts = np.linspace(0, T_END, 200)
    traj = dense(ts)
    P = np.stack([traj[0:3].T, traj[6:9].T, traj[12:15].T], axis=1)
    assert outputs_l_l(P).min() > 0.3
    for n in range(3):
        assert lateral_slip(dense, T_CHECK, n).mean() > 0.05
    num, der = compare(model, sims, dense, outputs_l_l, order=2)
    scale = np.abs(num).max(axis=0)
    assert scale.min() > 0.1
    err = np.abs(num - der).max(axis=0) / scale
    assert err.max() < REL_TOL, f"relative error per row {err}"


def test_kinematic_model_matches_simulated_first_derivative(models):
    """Order 1: dq = B(theta)(I+Delta)[v, w] + pi (eq. 1 with uncertainty); T' compared.

    pi has lateral components, so the motion slips (eq. 2 violated) here too.
    """
    model = models["kinematic"]
    rng = np.random.default_rng(11)
    sims = [SimRobot(rng, u_amp=0.6, pi_amp=0.3) for _ in range(2)]
    s0 = np.array([0.3, 0.2, 0.4, -0.6, -0.4, 1.2])
    dense = integrate(rhs_order1(sims), s0, T_END)
    # slipping: the velocity of each robot has a component normal to its heading
    slip = []
    for t in T_CHECK:
        s = dense(t)
        for n in range(2):
            vel = B(s[3 * n + 2]) @ sims[n].effective_input(t) + sims[n].pi(t)
            slip.append(abs(-np.sin(s[3 * n + 2]) * vel[0] + np.cos(s[3 * n + 2]) * vel[1]))
    assert np.mean(slip) > 0.05
    ts = np.linspace(0, T_END, 200)
    traj = dense(ts)
    assert outputs_l_psi(np.stack([traj[0:3].T, traj[3:6].T], axis=1))[:, 0].min() > 0.3
    num, der = compare(model, sims, dense, outputs_l_psi, order=1)
    scale = np.abs(num).max(axis=0)
    assert scale.min() > 0.1
    err = np.abs(num - der).max(axis=0) / scale
    assert err.max() < REL_TOL, f"relative error per row {err}"


def test_the_check_detects_a_wrong_drift_term(models):
    """The same comparison with F1 altered by one rate product fails by orders of magnitude.

    Proves the numerical check above is sensitive: a term the size of a
    single product of rates, r * theta_k'^2, is far above REL_TOL.
    """
    model = models["paper"]
    k = model.follower
    wrong = dataclasses.replace(model, F=model.F + sp.Matrix([model.r * k.dq[2] ** 2, 0]))
    poses = [(0.3, 0.2, 0.4), (-0.6, -0.4, 1.2)]
    sims, dense = run_order2(model, poses, seed=1)
    num, der = compare(wrong, sims, dense, outputs_l_psi, order=2)
    scale = np.abs(num).max(axis=0)
    err = np.abs(num - der).max(axis=0) / scale
    assert err[0] > 1e3 * REL_TOL
    assert err[1] < REL_TOL  # the psi row was not touched


def test_the_check_detects_a_term_that_only_rolling_hides(models):
    """A term that vanishes under eq. (2), theta_k' (-sin theta_k x_k' + cos theta_k y_k'),
    added to F2, is invisible to a rolling robot but caught on these slipping trajectories.

    This is what a derivation that had "substituted (2)" (§2.2) would get wrong.
    """
    model = models["paper"]
    k = model.follower
    slip = -sp.sin(k.theta) * k.dq[0] + sp.cos(k.theta) * k.dq[1]
    wrong = dataclasses.replace(model, F=model.F + sp.Matrix([0, k.dq[2] * slip]))
    poses = [(0.3, 0.2, 0.4), (-0.6, -0.4, 1.2)]
    sims, dense = run_order2(model, poses, seed=2)
    num, der = compare(wrong, sims, dense, outputs_l_psi, order=2)
    err = np.abs(num - der).max(axis=0) / np.abs(num).max(axis=0)
    assert err[0] < REL_TOL
    assert err[1] > 1e3 * REL_TOL
