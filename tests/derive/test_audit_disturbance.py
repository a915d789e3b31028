"""The audit is model-aware (derive/audit.py): a model without the paper's additive
disturbance compares the printed P of eq. (7) with what its own pi makes of it, and the
verdict says so; a printed P still differs from a derivation that does not match it."""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy as sp

from derive.audit import as_modelled, audit_terms, compare_term
from derive.formation import derive
from derive.model_file import parse_model
from derive.paper import PRINTED_TERMS

PAPER = (Path(__file__).resolve().parents[2] / "derive" / "models" / "paper.toml").read_text()


def _model(disturbance: str):
    text = PAPER.replace('name = "paper"', f'name = "pi-{disturbance}"').replace(
        'disturbance = "additive"', f'disturbance = "{disturbance}"'
    )
    return derive(parse_model(text, f"pi-{disturbance}.toml"))


@pytest.mark.timeout(120)
def test_without_a_disturbance_every_printed_term_holds_and_p_says_why():
    model = _model("none")
    verdicts = {v.name: v for v in audit_terms(model)}
    assert {n: v.verdict for n, v in verdicts.items()} == dict.fromkeys(verdicts, "holds")
    for name in ("P1", "P2"):
        assert "zero in this model" in verdicts[name].note
        assert verdicts[name].numeric_slipping == 0.0
    assert "zero in this model" not in verdicts["G"].note
    # the printed P really is a function of pi: as modelled it is zero
    assert PRINTED_TERMS["P1"].expr[0].free_symbols & set(model.follower.pi_symbols)
    assert as_modelled(PRINTED_TERMS["P1"].expr[0], model) == 0


@pytest.mark.timeout(120)
def test_a_matched_disturbance_is_compared_as_the_model_has_it():
    model = _model("matched")
    v = compare_term(model, "P1")
    assert v.verdict == "holds" and "matched pi" in v.note
    # the paper's additive P is not this model's: the unmodified printed term differs
    k = model.follower
    lateral = {k.pi_symbols[0]: 0, k.pi_symbols[1]: 1, k.pi_symbols[2]: 0}
    assert sp.simplify(as_modelled(PRINTED_TERMS["P1"].expr[0], model).xreplace(lateral)) != (
        sp.simplify(PRINTED_TERMS["P1"].expr[0].xreplace(lateral))
    )
