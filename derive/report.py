"""The derivation report ``generated/<model>/REPORT.md`` (deterministic).

Python decides every value; ``templates/derive/REPORT.md.jinja`` only lays it out.
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp

from derive import paper
from derive.audit import N_SAMPLES
from derive.check import CheckResult
from derive.display import latex_matrix, latex_printed, readable
from derive.initial_states import TOLERANCE
from runtime.base.templating import render

_GLOSSARY = (
    "Variables: `l`, `psi`, `phi = psi + theta_i - theta_k` as in eq. (7); where an entry "
    "is long it is written over `e_x, e_y` (leader centre minus follower castor), its norm "
    "`l`, and `c_n = cos(theta_n)`, `s_n = sin(theta_n)`; `dx_n, dy_n, dtheta_n` are the "
    "rates and `pi_n*` the disturbances of eq. (3)."
)


def _fmt_pair(v: tuple[float, float]) -> str:
    return f"[{v[0]:.4f}, {v[1]:+.4f}]"


#: Residuals below this print as "< 1e-12": rounding error, whose digits depend on the
#: machine's floating-point library, and would make the checked-in REPORT machine-specific.
ROUNDING_FLOOR = 1e-12


def _fmt_num(x: float | None) -> str:
    """A numeric residual of the audit: ``-`` (not computed), ``< 1e-12`` (rounding
    error) or two significant digits."""
    if x is None:
        return "-"
    return f"< {ROUNDING_FLOOR:.0e}" if abs(x) < ROUNDING_FLOOR else f"{x:.1e}"


def _fmt_bool(x: bool | None) -> str:
    return "-" if x is None else ("yes" if x else "no")


def report_text(result: CheckResult) -> str:
    """The Markdown text of the report (byte-identical for the same model file)."""
    m = result.model
    spec = result.spec
    P = paper.PRINTED_TERMS
    matrices = [{"name": "G", "derived": latex_matrix(m, m.G), "printed": "", "equation": ""}]
    if spec.scheme == "l-psi":
        matrices[0].update(printed=latex_printed(P["G"].expr), equation=P["G"].equation)
    for idx, (Lm, lead) in enumerate(zip(m.L, m.leaders, strict=True)):
        row = {"name": f"L (reference robot {lead.label})", "derived": latex_matrix(m, Lm)}
        row.update(printed="", equation="")
        if spec.scheme == "l-psi" and idx == 0:
            row.update(printed=latex_printed(P["L"].expr), equation=P["L"].equation)
        matrices.append(row)
    for name, vec in (("F", m.F), ("P", m.P)):
        for row_i in range(vec.rows):
            label = f"{name}{row_i + 1}"
            printed = P.get(label)
            if spec.scheme != "l-psi" or (name == "F" and spec.order != 2):
                printed = None  # the paper prints no such term for this model
            matrices.append(
                {
                    "name": label,
                    "derived": sp.latex(readable(m, vec[row_i])),
                    "printed": latex_printed(printed.expr) if printed is not None else "",
                    "equation": printed.equation if printed is not None else "",
                }
            )
    r4 = result.remark4
    det_latex = sp.latex(readable(m, r4.det_G_state)) if not r4.singular_everywhere else "0"
    g_inv = latex_matrix(m, r4.G_inv) if not r4.singular_everywhere else ""
    terms = [
        {
            "name": t.name,
            "verdict": t.verdict,
            "exact_constrained": _fmt_bool(t.exact_constrained),
            "exact_slipping": _fmt_bool(t.exact_slipping),
            "numeric_constrained": _fmt_num(t.numeric_constrained),
            "numeric_slipping": _fmt_num(t.numeric_slipping),
            "note": t.note,
        }
        for t in result.terms
    ]
    states = [
        {
            "scenario": c.scenario,
            "section": c.section,
            "follower": c.follower,
            "paper": _fmt_pair(c.paper),
            "castor": _fmt_pair(c.computed_castor),
            "centre": _fmt_pair(c.computed_centre),
            "arctan": _fmt_pair(c.computed_centre_arctan),
            "matches": ", ".join(c.matches) if c.matches else "none",
        }
        for c in result.initial_states
    ]
    return render(
        "derive/REPORT.md.jinja",
        generator="formation check",
        model_file=Path(spec.source).name,
        name=spec.name,
        description=spec.description,
        scheme=spec.scheme,
        order=spec.order,
        castor_offset="r" if spec.castor_offset is None else f"{spec.castor_offset} m",
        parameter_variation="yes" if spec.parameter_variation else "no",
        disturbance=spec.disturbance,
        sha256=spec.sha256,
        outputs=", ".join(f"`{n}`" for n in m.outputs.names),
        residual_zero=m.residual_zero,
        glossary=_GLOSSARY,
        matrices=matrices,
        terms=terms,
        n_samples=N_SAMPLES,
        det_latex=det_latex,
        det_holds=r4.paper_claim_holds,
        conditions=list(r4.conditions),
        g_inv=g_inv,
        initial_states=states,
        castor_heading=(
            "castor offset r"
            if spec.castor_offset is None
            else f"castor offset {spec.castor_offset:g} m"
        ),
        tolerance=TOLERANCE,
        findings=list(paper.TRANSCRIPTION_FINDINGS),
        slip={
            "equation": "3" if result.lateral_slip.order == 2 else "1",
            "lhs": r"\frac{d}{dt} v_\perp" if result.lateral_slip.order == 2 else r"v_\perp",
            "latex": sp.latex(result.lateral_slip.expression),
            "finding": result.lateral_slip.finding,
        },
    )
