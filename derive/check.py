"""``formation check``: derive a model, audit the paper, and collect the verdicts."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from derive.audit import TERM_NAMES, TermVerdict, compare_term
from derive.formation import FormationModel, derive
from derive.initial_states import InitialStateCheck, castor_offset_of, check_all
from derive.lateral_slip import LateralSlip, lateral_slip
from derive.model_file import ModelSpec
from derive.paper import TRANSCRIPTION_FINDINGS
from derive.remark4 import Remark4, analyse, det_display
from runtime.base.paths import display_path


@dataclass(frozen=True)
class CheckResult:
    """Everything ``formation check`` reports for one model."""

    spec: ModelSpec
    model: FormationModel
    terms: list[TermVerdict]
    remark4: Remark4
    initial_states: list[InitialStateCheck]
    lateral_slip: LateralSlip

    @property
    def self_consistent(self) -> bool:
        """The identity of eq. (7) holds and, where G is invertible, G^{-1} G = I is proved."""
        return self.model.residual_zero and (
            self.remark4.singular_everywhere or self.remark4.inverse_verified
        )

    @property
    def differing_terms(self) -> list[str]:
        return [t.name for t in self.terms if t.verdict == "differs"]

    def to_json(self) -> dict:
        r4 = self.remark4
        return {
            "model": self.spec.name,
            "model_file": display_path(self.spec.source),
            "scheme": self.spec.scheme,
            "order": self.spec.order,
            "residual_zero": self.model.residual_zero,
            "self_consistent": self.self_consistent,
            "terms": {t.name: t.to_json() for t in self.terms},
            "remark4": {
                "det_G": det_display(self.model, r4),
                "det_G_paper": "r/l_ik",
                "holds": r4.paper_claim_holds,
                "singular": r4.singular_everywhere,
                "inverse_verified": r4.inverse_verified,
                "conditions": list(r4.conditions),
            },
            "transcription": [
                {"equation": f.equation, "finding": f.finding, "resolution": f.resolution}
                for f in TRANSCRIPTION_FINDINGS
            ],
            "initial_states": [c.to_json() for c in self.initial_states],
            "lateral_slip": self.lateral_slip.to_json(),
        }


#: Told at the start of each step of the audit (a progress display); None: nothing.
Step = Callable[[str], None] | None


def run_check(spec: ModelSpec, step: Step = None) -> CheckResult:
    """Derive the model of ``spec`` and audit the paper against it; ``step(name)`` is
    called as each step starts."""
    if step:
        step("deriving eq. (7)")
    return check_model(derive(spec), step=step)


def check_model(
    model: FormationModel, remark4: Remark4 | None = None, step: Step = None
) -> CheckResult:
    """Everything ``formation check`` reports for a derived model (``remark4``: its
    :func:`~derive.remark4.analyse`, when already computed)."""
    say = step or (lambda name: None)
    terms = []
    for name in TERM_NAMES:
        say(f"comparing the printed {name} of eq. (7)")
        terms.append(compare_term(model, name))
    if remark4 is None:
        say("Remark 4: det G and G^-1")
        remark4 = analyse(model)
    say("the initial states of §4 and the lateral slip")
    return CheckResult(
        spec=model.spec,
        model=model,
        terms=terms,
        remark4=remark4,
        initial_states=check_all(castor_offset_of(model.spec.castor_offset)),
        lateral_slip=lateral_slip(model.spec),
    )


def summary_lines(result: CheckResult) -> list[str]:
    """The human-readable verdict table."""
    r4 = result.remark4
    out = [
        f"model {result.spec.name} ({display_path(result.spec.source)}): "
        f"scheme {result.spec.scheme}, "
        f"order {result.spec.order}",
        f"identity of eq. (7), residual zero: {'yes' if result.model.residual_zero else 'NO'}",
        "",
        f"{'term':<5} {'verdict':<15} {'with (2)':>12} {'slipping':>12}  note",
    ]
    for t in result.terms:
        nc = "-" if t.numeric_constrained is None else f"{t.numeric_constrained:.1e}"
        ns = "-" if t.numeric_slipping is None else f"{t.numeric_slipping:.1e}"
        out.append(f"{t.name:<5} {t.verdict:<15} {nc:>12} {ns:>12}  {t.note}")
    out += [
        "",
        f"Remark 4: det(G) = {det_display(result.model, r4)}; paper's r/l_ik "
        f"{'holds' if r4.paper_claim_holds else 'does not hold'}"
        + ("; G IS SINGULAR" if r4.singular_everywhere else ""),
    ]
    out += [f"  - {c}" for c in r4.conditions]
    offset = castor_offset_of(result.spec.castor_offset)
    where = "r" if result.spec.castor_offset is None else "this model's castor offset"
    out += [
        "",
        f"initial states (§4), printed vs recomputed [l, psi] (castor at {where} = "
        f"{offset:g} m, centre to centre):",
    ]
    for c in result.initial_states:
        fmt = lambda v: f"[{v[0]:.4f}, {v[1]:+.4f}]"  # noqa: E731
        out.append(
            f"  {c.scenario:<16} follower {c.follower}: paper {fmt(c.paper)} castor "
            f"{fmt(c.computed_castor)} centre {fmt(c.computed_centre)} -> "
            f"{', '.join(c.matches) if c.matches else 'no convention reproduces it'}"
        )
    slip = result.lateral_slip
    out += ["", f"lateral slip (eq. {'3' if slip.order == 2 else '1'}): {slip.finding}"]
    out += ["", "transcription findings:"]
    out += [f"  - {f.equation}: {f.finding}" for f in TRANSCRIPTION_FINDINGS]
    return out


__all__ = ["CheckResult", "check_model", "run_check", "summary_lines"]
