"""Sliding mode formation controller with adaptive fuzzy compensator (paper eq. 16-21).

Glossary (paper symbols, per leader-follower pair ``ik``):

- ``x = [l, psi]``, ``dx``    relative state of the follower and its rate (eq. 8).
- ``x_d``                    desired state ``[l^d, psi^d]``, **constant** per follower
  in every scenario of §4, so ``dx^d = 0`` and ``ddx^d = 0`` here.
- ``x_e = x - x_d``          tracking error; its ``psi`` entry is wrapped to
  ``(-pi, pi]`` (eq. 16 text). ``dx_e = dx`` since ``x_d`` is constant.
- ``s``                      sliding surface ``s = dx_e + lambda x_e`` (eq. 16).
- ``delta``                  reference vector ``delta = dx_d - lambda x_e`` (eq. 19), so
  ``ddelta = -lambda dx_e`` for constant ``x_d``.
- ``G_inv``                  inverse of the input matrix ``G_ik`` of eq. 7 (generated).
- ``d_hat``                  FIS estimate of ``d`` (eq. 13), see :mod:`runtime.control.fuzzy`.
- ``u``                      follower input ``u_k = [alpha_k, beta_k]`` (eq. 20):
  ``u = -G^{-1} [d_hat - ddelta + kappa s + eta sign(s)]``.
- ``Theta``, ``xi``          FIS parameters ``(M, 2)`` and basis ``(M,)``; adaptive law
  (eq. 21) ``dTheta_q/dt = Gamma_q^{-1} s_q xi``.

Variants (``ControllerConfig.variant``):

- ``"ra-smc"``      the paper's robust adaptive SMC: eq. 20 with ``d_hat`` and eq. 21.
- ``"smc"``         the paper's comparison "sole SMC": eq. 20 with ``d_hat = 0`` and
  no adaptation, other gains unchanged (§4.1).
- ``"ra-smc-sat"``  ``ra-smc`` with ``sign(s)`` replaced by ``sat(s / phi_b)``, the
  boundary layer the paper suggests against chattering (§4.1, Fig. 7 text).
- ``"ra-smc-ff"``   ``ra-smc`` with the nominal part of ``d`` fed forward (beyond the
  paper; docs/feedforward.md): ``d_0 = L u_i + F``, the ``d`` of eq. 8 at
  ``Delta_i = Delta_k = 0`` and ``pi = 0`` (:func:`nominal_d_function`), from the
  leader's input ``u_i`` as the follower received it;
  ``u = -G^{-1} [d_hat + d_0 - ddelta + kappa s + eta sign(s)]``, and the fuzzy system
  learns only ``d - d_0 = G Delta_k u_k + L Delta_i u_i + P`` (eq. 21 unchanged).

FIS input of psi (``FuzzyConfig.psi_input``, :func:`runtime.control.fuzzy.fis_psi`): the
fuzzy system sees ``a = [l, psi_a, dl, dpsi]``. ``"continuous"`` (default) moves the
wrapped ``psi`` by whole turns onto the branch ``(psi^d - pi, psi^d + pi]`` around the
desired angle (``psi^d + wrap(psi - psi^d)`` up to rounding, and ``psi`` itself, bit for
bit, while ``|psi - psi^d| <= pi``), so the input does not jump by ``2 pi`` when a
follower with ``psi^d`` near ``pi`` crosses ``+-pi``; ``"wrapped"`` feeds the wrapped
``psi`` of eq. 6 (atan2, ``(-pi, pi]``).

Adaptive law scale. The paper prints (21) as ``dTheta_q/dt = Gamma_q^{-1} s_q xi``
and chooses ``Gamma_1 = Gamma_2 = 0.00005`` (§4), i.e. an adaptation gain
``1/Gamma = 2e4``. This is implemented **exactly as printed**:
``ControllerConfig.gamma`` holds ``Gamma`` (default 5e-5) and the update divides by it.

Discretisation of (21) at the controller period ``T`` (forward Euler, causal):
the control ``u_n`` is computed with ``Theta_n``; then
``Theta_{n+1} = Theta_n + T * xi_n s_n^T diag(1/Gamma)`` (column ``q`` scaled by
``1/Gamma_q``).

Robust laws (``ControllerConfig.adaptation``, docs/adaptation.md). ``"sigma"``:
``Theta_{n+1} = Theta_n (1 - T sigma) + T xi_n s_n^T diag(1/Gamma)`` (forward Euler of
``dTheta_q/dt = Gamma_q^{-1} s_q xi - sigma Theta_q``); ``"projection"``: the update of
eq. 21, then each column ``q`` whose norm exceeds ``bound`` is scaled onto the ball
``|Theta_q| = bound`` (the Euclidean projection).

Order of operations. The step (:func:`controller_step_function`, which the Python
simulation backend evaluates and the export's Python reference of ``fsmc_step``
calls) computes ``d_hat`` and ``Theta_{n+1}`` from the two factors of
``xi = kron(head, last)`` (:func:`runtime.control.fuzzy.basis_parts_sx`) with every sum in
ascending index, exactly as the exported C controller
(``templates/fsmc/controller.c.jinja``) does, so the C simulation backend gives
the same numbers bit for bit. ``tests/oracles/controller.py`` writes the same laws
again in NumPy (forming ``xi``, NumPy's sums) and the tests hold the two to rounding.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass
from typing import Any

import casadi as ca

from runtime.base.config import Table
from runtime.control import fuzzy
from runtime.control.law import LawModel, law_function

#: Controller variants by name (module docstring).
VARIANTS: tuple[str, ...] = ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff")
#: Adaptive laws by name (``ControllerConfig.adaptation``, docs/adaptation.md): eq. 21
#: as printed, its sigma-modification, its projection onto ``|Theta_q| <= bound``.
ADAPTATION_LAWS: tuple[str, ...] = ("paper", "sigma", "projection")


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of eq. 16, 20, 21; defaults are the paper's §4 values.

    ``lam`` = diag of ``lambda`` (eq. 16), ``kappa`` and ``eta`` = diags of eq. 20,
    ``gamma`` = ``(Gamma_1, Gamma_2)`` of eq. 21 (the update divides by them, see
    module docstring), ``boundary`` = boundary-layer width ``phi_b`` of
    ``ra-smc-sat`` (ignored by the other variants). ``adaptation`` is the law of
    ``Theta`` (:data:`ADAPTATION_LAWS`, docs/adaptation.md): ``"paper"`` is eq. 21,
    ``"sigma"`` adds the leakage ``-sigma Theta`` (``sigma > 0``), ``"projection"`` keeps
    every column in ``|Theta_q| <= bound`` (``bound > 0``); ``sigma`` and ``bound`` are
    ignored by the laws that do not use them. The controller period ``T`` must also
    satisfy ``sigma T < 1`` (checked where ``T`` is known, :mod:`runtime.scenario.spec`).
    """

    variant: str = "ra-smc"
    lam: tuple[float, float] = (2.3, 2.0)
    kappa: tuple[float, float] = (5.0, 15.0)
    eta: tuple[float, float] = (0.5, 0.5)
    gamma: tuple[float, float] = (5e-5, 5e-5)
    boundary: float = 0.05
    adaptation: str = "paper"
    sigma: float = 0.0
    bound: float = 0.0

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant {self.variant!r} is not one of {', '.join(VARIANTS)}")
        for name in ("lam", "kappa", "eta", "gamma"):
            v = getattr(self, name)
            if len(v) != 2 or not all(math.isfinite(x) and x > 0 for x in v):
                raise ValueError(f"{name} must be two finite numbers > 0, got {v!r}")
        if not (math.isfinite(self.boundary) and self.boundary > 0):
            raise ValueError(f"boundary must be a finite number > 0, got {self.boundary!r}")
        if self.adaptation not in ADAPTATION_LAWS:
            raise ValueError(
                f"adaptation {self.adaptation!r} is not one of {', '.join(ADAPTATION_LAWS)}"
            )
        for name in ("sigma", "bound"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.adaptation == "sigma" and self.sigma == 0:
            raise ValueError("adaptation 'sigma' needs sigma > 0")
        if self.adaptation == "projection" and self.bound == 0:
            raise ValueError("adaptation 'projection' needs bound > 0")
        for name in ("lam", "kappa", "eta", "gamma", "boundary"):  # fsmc_init's isnormal
            v = getattr(self, name)
            if any(x < sys.float_info.min for x in ((v,) if name == "boundary" else v)):
                label = "lambda" if name == "lam" else name
                raise ValueError(
                    f"{label} must be normal numbers (>= {sys.float_info.min!r}), "
                    f"got the subnormal {v!r}"
                )

    @property
    def compensated(self) -> bool:
        """Whether ``d_hat`` enters the law and ``Theta`` adapts (not for ``smc``)."""
        return self.variant != "smc"

    @property
    def feedforward(self) -> bool:
        """Whether the nominal ``d_0 = L u_i + F`` (eq. 7-8) is fed forward (``ra-smc-ff``)."""
        return self.variant == "ra-smc-ff"

    @property
    def saturated(self) -> bool:
        """Whether ``sign`` is replaced by ``sat(s / boundary)``."""
        return self.variant == "ra-smc-sat"

    def with_variant(self, variant: str) -> ControllerConfig:
        """The same gains under another variant (the paper's comparisons keep gains)."""
        return dataclasses.replace(self, variant=variant)

    @classmethod
    def from_mapping(
        cls,
        data: object,
        *,
        source: object = "<mapping>",
        prefix: str = "controller",
    ) -> ControllerConfig:
        """Build from a TOML table; keys ``variant``, ``lambda``, ``kappa``, ``eta``,
        ``gamma``, ``boundary`` and the sub-table ``adaptation`` (keys ``law``,
        ``sigma``, ``bound``), all optional. Diagonal gains are a number (both
        entries) or a list of two numbers. Errors are :class:`InputFileError`
        naming ``source`` and the dotted key."""
        fields = {"variant": "variant", "lambda": "lam", "kappa": "kappa", "eta": "eta"}
        fields |= {"gamma": "gamma", "boundary": "boundary"}
        t = Table(data, source, prefix, allowed=(*fields, "adaptation"), pi_multiples=True)
        kwargs: dict[str, Any] = {}
        a = t.table("adaptation", allowed=("law", "sigma", "bound"))
        law = a.choice("law", ADAPTATION_LAWS, "paper")
        kwargs["adaptation"] = law
        kwargs["sigma"] = a.number("sigma", 0.0, at_least=0.0)
        kwargs["bound"] = a.number("bound", 0.0, at_least=0.0)
        if law == "sigma" and kwargs["sigma"] == 0:
            raise a.error("sigma", "law 'sigma' needs sigma > 0")
        if law == "projection" and kwargs["bound"] == 0:
            raise a.error("bound", "law 'projection' needs bound > 0")
        for key, attr in fields.items():
            if key not in t:
                continue
            if key == "variant":
                kwargs[attr] = t.choice(key, VARIANTS)
            elif key == "boundary":
                kwargs[attr] = t.number(key, above=0.0)
            else:
                kwargs[attr] = t.vector(key, 2, broadcast=True, above=0.0)
        try:
            return cls(**kwargs)
        except ValueError as exc:
            raise t.error(None, str(exc)) from None


# --------------------------------------------------------------------------- CasADi


def nominal_d_function(uncertainty_d: ca.Function) -> ca.Function:
    """``nominal_d(q_i, dq_i, q_k, dq_k, u_i, r) -> d_0``: the known part of eq. (8).

    ``d = G Delta_k u_k + L (I + Delta_i) u_i + F + P`` (eq. 8) evaluated by the generated
    ``uncertainty_d`` at ``Delta_i = Delta_k = 0`` and ``pi_i = pi_k = 0`` (so ``P = 0``,
    eq. 7, and ``u_k`` drops out): ``d_0 = L u_i + F``, the nominal leader coupling and
    drift of eq. (7). One SX Function, the same graph in the Python step and in the
    controller's C (``fsmc_nominal_d``), so both give the same bits.
    """
    q_i, dq_i, q_k, dq_k = (ca.SX.sym(n, 3) for n in ("q_i", "dq_i", "q_k", "dq_k"))
    u_i, r = ca.SX.sym("u_i", 2), ca.SX.sym("r")
    z2, z3 = ca.SX.zeros(2, 1), ca.SX.zeros(3, 1)
    d0 = uncertainty_d(q_i, dq_i, q_k, dq_k, u_i, z2, z2, z2, z3, z3, r)
    d0 = d0[0] if isinstance(d0, list | tuple) else d0
    return ca.Function(
        "nominal_d",
        [q_i, dq_i, q_k, dq_k, u_i, r],
        [d0],
        ["q_i", "dq_i", "q_k", "dq_k", "u_i", "r"],
        ["d_0"],
    )


def controller_step_function(
    relative_state: ca.Function,
    G_inv: ca.Function,
    T: float,
    cfg: ControllerConfig,
    fuzzy_cfg: fuzzy.FuzzyConfig | None = None,
    *,
    nominal_d: ca.Function | None = None,
) -> ca.Function:
    """One follower's controller step as a single CasADi Function.

    ``relative_state`` and ``G_inv`` are the generated functions (signatures
    ``(q_i, dq_i, q_k, dq_k, r) -> l, psi, dl, dpsi, phi`` and
    ``(q_i, dq_i, q_k, dq_k, r) -> G_inv``); ``nominal_d`` is
    :func:`nominal_d_function` of the model, needed by ``ra-smc-ff`` only. The result,
    named ``controller_step``, maps
    ``(q_i, dq_i, q_k, dq_k, x_d[2], Theta[M x 2], r, u_i[2])
    -> u[2], s[2], d_hat[2], Theta_next[M x 2], x[2]`` (``x = [l, psi]``, for the log;
    ``u_i`` the leader's input as the follower received it, used by ``ra-smc-ff`` only;
    ``d_hat`` the estimate of ``d`` in ``u``: the FIS output, plus ``d_0`` for
    ``ra-smc-ff``): eq. 13, 16, 19, 20, 21 in order with ``T`` and the gains baked in
    (:func:`runtime.control.law.law_function`, the law of every scheme and order, for the
    l-psi scheme of order 2).
    """
    fuzzy_cfg = fuzzy_cfg or fuzzy.FuzzyConfig()
    if cfg.feedforward and nominal_d is None:
        raise ValueError("variant 'ra-smc-ff' needs the model's nominal_d (nominal_d_function)")
    model = LawModel("l-psi", 2, relative_state, G_inv, nominal_d if cfg.feedforward else None)
    names = ["q_i", "dq_i", "q_k", "dq_k", "x_d", "Theta", "r", "u_i"]
    return law_function(model, T, cfg, fuzzy_cfg, ("controller_step", names))
