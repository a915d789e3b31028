"""The controller's C, rendered from ``templates/fsmc/controller.{h,c}.jinja``.

:func:`controller_context` decides everything the fsmc templates print about the
controller: the fuzzy basis ``xi`` of eq. 11-12, ``d_hat`` of eq. 13, the surface of
eq. 16, the law of eq. 20, the adaptive law of eq. 21, the defaults and the struct
sizes. :func:`controller_files` renders ``fsmc_controller.{h,c}`` with the model's
CasADi C (eq. 4-7); the export (:mod:`runtime.export.render`) adds the rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import casadi as ca
import numpy as np

from runtime.base.banner import banner, template_label
from runtime.base.errors import FormationError
from runtime.base.templating import render
from runtime.ccode.c_polish import c_real_literal
from runtime.ccode.reals import (
    SIGN_MARGIN,
    TOLERANCE,
    check_real,
    strict_flags,
)
from runtime.control import fuzzy
from runtime.control.ll_scheme import SIN_GAMMA_MIN
from runtime.control.sliding_mode import ADAPTATION_LAWS, VARIANTS
from runtime.fsmc.codes import CODES, INIT_CHECKS, STEP_CHECKS
from runtime.fsmc.defaults import ControllerDefaults
from runtime.fsmc.model import (
    REL_OUTPUTS,
    ControllerModel,
    ControllerScheme,
    ExportNames,
    model_c_sources,
    scheme_of,
)
from runtime.fsmc.struct_sizes import struct_sizes
from runtime.scenario.spec import Scenario

#: Variant names (runtime.control.sliding_mode.VARIANTS) -> C macro.
VARIANT_MACROS: dict[str, str] = {
    "ra-smc": "FSMC_VARIANT_RA_SMC",
    "smc": "FSMC_VARIANT_SMC",
    "ra-smc-sat": "FSMC_VARIANT_RA_SMC_SAT",
    "ra-smc-ff": "FSMC_VARIANT_RA_SMC_FF",
}
#: How psi enters the FIS (runtime.control.fuzzy.PSI_INPUTS) -> C macro, and what each is.
PSI_MACROS: dict[str, str] = {"continuous": "FSMC_PSI_CONTINUOUS", "wrapped": "FSMC_PSI_WRAPPED"}
PSI_DOCS: dict[str, str] = {
    "continuous": "psi moved by whole turns onto (psi^d - pi, psi^d + pi]",
    "wrapped": "psi as eq. 6 gives it, in (-pi, pi]",
}
#: Adaptive laws (runtime.control.sliding_mode.ADAPTATION_LAWS) -> C macro, and what each is.
ADAPT_MACROS: dict[str, str] = {
    "paper": "FSMC_ADAPT_PAPER",
    "sigma": "FSMC_ADAPT_SIGMA",
    "projection": "FSMC_ADAPT_PROJECTION",
}
ADAPT_DOCS: dict[str, str] = {
    "paper": "eq. 21 as printed, dTheta_q = xi s_q / Gamma_q",
    "sigma": "sigma-modification, dTheta_q = xi s_q / Gamma_q - sigma Theta_q",
    "projection": "eq. 21, then each column projected onto |Theta_q| <= bound",
}


#: The C expression ``fsmc_step`` passes for each model input.
_ARG_EXPR = {
    "q_i": "leader",
    "dq_i": "leader + 3",
    "q_k": "follower",
    "dq_k": "follower + 3",
    "r": "&r",
    "u_i": "leader_input",
    # the l-l scheme's second reference robot, after the first in leader[] (its input too)
    "q_j": "leader + FSMC_STATE_SIZE",
    "dq_j": "leader + FSMC_STATE_SIZE + 3",
    "u_j": "leader_input + 2",
}
#: File of the export -> (its template, banner style).
FILES_TEMPLATES = {
    "fsmc_controller.h": ("fsmc/controller.h.jinja", "c"),
    "fsmc_controller.c": ("fsmc/controller.c.jinja", "c"),
    "fsmc_selftest.c": ("export_c/selftest.c.jinja", "c"),
    "fsmc_selftest_data.h": ("export_c/selftest_data.h.jinja", "c"),
    "fsmc_replay.c": ("export_c/replay.c.jinja", "c"),
    "fsmc_bench.c": ("export_c/bench.c.jinja", "c"),
    "fsmc_example.c": ("export_c/example.c.jinja", "c"),
    "Makefile": ("export_c/Makefile.jinja", "hash"),
    "CMakeLists.txt": ("export_c/CMakeLists.txt.jinja", "hash"),
    "arm-none-eabi.cmake": ("export_c/arm-none-eabi.cmake.jinja", "hash"),
    "README.md": ("export_c/README.md.jinja", "markdown"),
}


def _lit(value: float, real: str) -> str:
    return c_real_literal(float(value), real)


def _model_call(
    f: ca.Function, names: ExportNames, name: str, out_slots: Mapping[str, str]
) -> dict[str, object]:
    c_name = names.casadi_function(name)
    return {
        "c_function": c_name,
        "sz": {k: f"{c_name}_SZ_{k.upper()}" for k in ("arg", "res", "iw", "w")},
        "args": [(i, _ARG_EXPR[f.name_in(i)]) for i in range(f.n_in())],
        "res": [(i, out_slots.get(f.name_out(i), "0")) for i in range(f.n_out())],
        "doc": f"{f.name()}: ({', '.join(f.name_in())}) -> ({', '.join(f.name_out())})",
    }


def _math(real: str) -> dict[str, str]:
    suffix = "f" if real == "float" else ""
    return {k: k + suffix for k in ("exp", "fabs", "fmod", "sin", "cos", "sqrt", "ceil")}


def check_config_normal(defaults: ControllerDefaults, real: str) -> None:
    """Raise :class:`FormationError` unless ``fsmc_init`` accepts the defaults in ``real``:
    every gain, the boundary, period, radius and every width, and ``2 o^2`` of each width
    (eq. 12), a positive normal number of that type (C99 ``isnormal``)."""
    dtype: type[np.floating] = np.float32 if real == "float" else np.float64
    cc = defaults.controller
    with np.errstate(all="ignore"):
        o = defaults.fuzzy.width_array().astype(dtype)
        den = np.multiply(np.multiply(o, o), 2.0, dtype=dtype)
    values = {
        "lambda": cc.lam,
        "kappa": cc.kappa,
        "eta": cc.eta,
        "gamma": cc.gamma,
        "boundary": cc.boundary,
        "controller_period": defaults.period,
        "radius": defaults.radius,
        "fuzzy.widths": o,
        "2 o^2 of fuzzy.widths": den,
    }
    tiny = np.finfo(dtype).tiny
    for name, v in values.items():
        with np.errstate(all="ignore"):
            x = np.asarray(v, dtype=float).astype(dtype)
        if not np.all(np.isfinite(x) & (x >= tiny)):
            raise FormationError(
                f"{defaults.source}: {name} = {np.asarray(v).tolist()!r} is not a normal {real} "
                f"(fsmc_init would refuse it)"
            )


def scheme_context(fns: ControllerModel, real: str) -> dict[str, object]:
    """What the fsmc templates print about the model's scheme and order (the l-l scheme,
    first-order models; ``extended`` is false for the paper's l-psi models of order 2)."""
    sch = scheme_of(fns.relative_state)
    label = f"{'l-l' if sch.ll else 'l-psi'} scheme, order {sch.order}"
    state_doc = "[x, y, theta, xdot, ydot, thetadot]" if sch.order == 2 else "[x, y, theta], a pose"
    refs = "robots i then j" if sch.ll else "the leader"
    inputs = "[v, w] (m/s, rad/s)" if sch.order == 1 else "[alpha, beta] (m/s^2, rad/s^2)"
    desired = "[l_ik^d, l_jk^d] (m, both > radius)" if sch.ll else "[l^d, psi^d] (m, rad)"
    law = (
        "s = x - x^d, u = -G^-1 (d_hat + kappa s + eta sw(s)) (docs/kinematic.md)"
        if sch.order == 1
        else "the law of eq. 16-21 on these outputs"
    )
    api = [
        f"leader[]: the states {state_doc} of {refs}, one after the other;",
        f"leader_input[]: their inputs {inputs}, 2 each; u: the follower's {inputs};",
        f"desired = {desired}; {law}.",
    ]
    if sch.ll:
        api.append(
            f"FSMC_ERR_SINGULAR also where |sin gamma_k| = 1 / (r |det G^-1|) < {SIN_GAMMA_MIN:g}"
            " (the castor collinear with robots i and j: det G = r sin gamma_k)."
        )
    return {
        "extended": sch.extended,
        "ll": sch.ll,
        "order": sch.order,
        "n_refs": sch.n_refs,
        "state_size": sch.state_size,
        "label": label,
        "state_doc": state_doc,
        "api_doc": api,
        "desired_doc": desired,
        "step_doc": law,
        "ref_len": "FSMC_N_REFS * FSMC_STATE_SIZE" if sch.ll else "FSMC_STATE_SIZE",
        "input_len": "2 * FSMC_N_REFS" if sch.ll else "2",
        "sin_gamma_min": f"{SIN_GAMMA_MIN:g}",
        "sin_gamma_min_lit": _lit(SIN_GAMMA_MIN, real),
    }


#: relative_state outputs of the l-l scheme -> their slots in ``rel[]``.
_LL_SLOTS = {"l_ik": "&rel[0]", "l_jk": "&rel[1]", "dl_ik": "&rel[2]", "dl_jk": "&rel[3]"}


def controller_context(
    fns: ControllerModel, defaults: ControllerDefaults, real: str, command: str
) -> dict[str, object]:
    """What ``fsmc_controller.h`` and ``fsmc_controller.c`` print (no golden vectors needed).

    ``fail.step.<check>`` / ``fail.init.<check>`` is the code each check of
    :data:`~runtime.fsmc.codes.STEP_CHECKS` / :data:`~runtime.fsmc.codes.INIT_CHECKS`
    returns; the template runs them in that order (tested on the rendered C).
    """
    check_real(real)
    check_config_normal(defaults, real)
    names = ExportNames(fns.model)
    fz = defaults.fuzzy
    cc = defaults.controller
    k = fz.n_levels
    m = fz.n_inputs
    lit = lambda v: _lit(v, real)  # noqa: E731
    rel_slots = {n: f"&rel[{i}]" for i, n in enumerate(REL_OUTPUTS)} | _LL_SLOTS
    sizes = struct_sizes(real, k)
    huge = 1e200 if real == "double" else 1e30
    sc = defaults.scenario
    return {
        "real": real,
        "scheme": scheme_context(fns, real),
        "is_float": real == "float",
        "model": fns.model,
        "model_facts": None,  # the export's statement of the model (runtime/export/model_text.py)
        "scenario": sc.name,
        "scenario_title": sc.title,
        "scenario_followers": [
            {"id": f.id, "leader": f.leader, "l_d": f.desired[0], "psi_d": f.desired[1]}
            for f in sc.followers
        ],
        "command": command,
        "math": _math(real),
        "real_max": "FLT_MAX" if real == "float" else "DBL_MAX",
        "real_min": "FLT_MIN" if real == "float" else "DBL_MIN",
        "scanf_format": "%lf",
        "print_format": "%.9g" if real == "float" else "%.17g",
        "casadi_header": f"{names.casadi_base}.h",
        "casadi_source": f"{names.casadi_base}.c",
        "relative_state": _model_call(fns.relative_state, names, "relative_state", rel_slots),
        "g_inv": _model_call(fns.G_inv, names, "G_inv", {"G_inv": "g_inv"}),
        "nominal_d": _model_call(fns.nominal_d, names, "nominal_d", {"d_0": "d_0"}),
        "n_inputs": m,
        "n_levels": k,
        "n_rules": fz.n_rules,
        "n_head": k ** (m - 1),
        "n_kept": fz.n_kept,
        "truncated": fz.truncated,
        "n_head_kept": fz.n_kept ** (m - 1),
        "input_names": list(fuzzy.INPUT_NAMES),
        "level_names": list(fuzzy.LEVEL_NAMES) if k == 5 else [f"L{j}" for j in range(k)],
        "codes": [{"name": c.name, "value": c.value, "doc": c.doc} for c in CODES],
        "step_checks": [
            {"what": c.what + (" (not for smc)" if c.adaptive else ""), "code": c.code}
            for c in STEP_CHECKS
        ],
        "fail": {
            "step": {c.name: c.code for c in STEP_CHECKS},
            "init": {c.name: c.code for c in INIT_CHECKS},
        },
        "variants": [
            {"name": VARIANT_MACROS[v], "value": i, "label": v} for i, v in enumerate(VARIANTS)
        ],
        "adaptations": [
            {"name": ADAPT_MACROS[a], "value": i, "label": a, "doc": ADAPT_DOCS[a]}
            for i, a in enumerate(ADAPTATION_LAWS)
        ],
        "psi_inputs": [
            {"name": PSI_MACROS[p], "value": i, "label": p, "doc": PSI_DOCS[p]}
            for i, p in enumerate(fuzzy.PSI_INPUTS)
        ],
        "lit": {
            "zero": lit(0.0),
            "one": lit(1.0),
            "minus_one": lit(-1.0),
            "two": lit(2.0),
            "sixteen": lit(16.0),
            "pi": lit(math.pi),
            "two_pi": lit(2.0 * math.pi),
            "sentinel": lit(12345.0),
            "huge": lit(huge),
            # a normal width whose 2 o^2 is subnormal, one whose 2 o^2 overflows
            "tiny_width": lit(1e-160 if real == "double" else 1e-20),
            "huge_width": lit(1e160 if real == "double" else 1e20),
            "tol": lit(TOLERANCE[real]),
        },
        "defaults": {
            "variant": VARIANT_MACROS[cc.variant],
            "variant_label": cc.variant,
            "lambda": [lit(v) for v in cc.lam],
            "kappa": [lit(v) for v in cc.kappa],
            "eta": [lit(v) for v in cc.eta],
            "gamma": [lit(v) for v in cc.gamma],
            "boundary": lit(cc.boundary),
            "adaptation": ADAPT_MACROS[cc.adaptation],
            "adaptation_label": cc.adaptation,
            "psi_input": PSI_MACROS[fz.psi_input],
            "psi_input_label": fz.psi_input,
            "sigma": lit(cc.sigma),
            "bound": lit(cc.bound),
            "period": lit(defaults.period),
            "radius": lit(defaults.radius),
            "centres": [", ".join(lit(v) for v in row) for row in fz.centre_array()],
            "widths": [", ".join(lit(v) for v in row) for row in fz.width_array()],
            "text": {
                "lambda": list(cc.lam),
                "kappa": list(cc.kappa),
                "eta": list(cc.eta),
                "gamma": list(cc.gamma),
                "boundary": cc.boundary,
                "sigma": cc.sigma,
                "bound": cc.bound,
                "period": defaults.period,
                "radius": defaults.radius,
                "centres": [list(r) for r in fz.centres],
                "widths": [list(r) for r in fz.widths],
            },
        },
        "sizes": sizes,
        "sizes_other": struct_sizes("float" if real == "double" else "double", k),
        "real_size": 8 if real == "double" else 4,
        "theta_bytes": 2 * fz.n_rules * (8 if real == "double" else 4),
        "strict_flags": " ".join(strict_flags(real)),
        "tolerance": TOLERANCE[real],
        "float_tolerance": TOLERANCE["float"],
        "float_sign_margin": SIGN_MARGIN["float"],
        "sign_margin": SIGN_MARGIN[real],
        "example": _example(sc, scheme_of(fns.relative_state), lit),
    }


def _example(sc: Scenario, sch: ControllerScheme, lit: Callable[[float], str]) -> dict:
    """What ``fsmc_example.c`` prints: the scenario's followers of the model's scheme, at
    rest in their initial poses. ``leader``, ``followers``, ``desired`` for the paper's
    model; ``robots`` (every robot's state, the leader first: a pose at order 1) and
    ``members`` (per follower its robot row, its reference robots' rows and desired
    state) for every model."""
    scheme = "l-l" if sch.ll else "l-psi"
    rest = (0.0, 0.0, 0.0) if sch.order == 2 else ()
    fs = [f for f in sc.followers if f.scheme == scheme]
    rows = {sc.leader.id: 0} | {f.id: k + 1 for k, f in enumerate(sc.followers)}
    members = []
    for f in fs:
        refs = [f.leader] + ([f.leader_j] if f.leader_j is not None else [])
        members.append(
            {
                "id": f.id,
                "row": rows[f.id],
                "refs": ", ".join(str(rows[r]) for r in refs),
                "desired": ", ".join(lit(v) for v in f.desired),
            }
        )
    return {
        "leader": ", ".join(lit(v) for v in (*sc.leader.pose, *rest)),
        "followers": [", ".join(lit(v) for v in (*f.pose, *rest)) for f in fs],
        "desired": [", ".join(lit(v) for v in f.desired) for f in fs],
        "robots": [
            ", ".join(lit(v) for v in (*p, *rest))
            for p in (sc.leader.pose, *(f.pose for f in sc.followers))
        ],
        "members": members,
    }


#: The controller's own files (those the C simulation backend compiles).
CONTROLLER_FILES = ("fsmc_controller.h", "fsmc_controller.c")


def controller_files(
    fns: ControllerModel, defaults: ControllerDefaults, real: str, *, command: str
) -> dict[str, str]:
    """``{file name: text}`` of the controller alone: ``fsmc_controller.{h,c}`` and the
    model's CasADi C, rendered exactly as in :func:`export_files`."""
    source = f"model {fns.model!r} and {defaults.source}"
    files = model_c_sources(fns, real, source)
    context = controller_context(fns, defaults, real, command)
    for name in CONTROLLER_FILES:
        template, style = FILES_TEMPLATES[name]
        files[name] = render(
            template, banner=banner(style, source, template_label(template)), **context
        )
    return files
