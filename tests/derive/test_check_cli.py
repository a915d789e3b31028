"""``formation check``: its JSON, exit codes, errors, --help and the --report file."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from derive import paper
from derive.check import summary_lines
from derive.model_file import MODELS_DIR
from derive.report import report_text
from runtime import cli

TERMS = {"G", "L", "F1", "F2", "P1", "P2"}
VERDICTS = {"holds", "differs", "not-applicable"}
STATE_KEYS = {"scenario", "follower", "paper", "computed_castor", "computed_centre", "matches"}


def run(argv: list[str]) -> tuple[int, str, str]:
    """cli.main with stdout/stderr captured (usable from module-scoped fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """`check --json --strict --report` for the paper model, and the report's path."""
    report = tmp_path_factory.mktemp("reports") / "a" / "nested" / "r.md"
    return run(["check", "--json", "--strict", "--report", str(report)]), report


@pytest.fixture(scope="module")
def paper_json(paper_run):
    (rc, out, err), _ = paper_run
    assert rc == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def ll_json(derivations):
    """The document `check --model l-l --json` prints (the JSON the paper's run tests)."""
    return json.loads(json.dumps(derivations.check("l-l").to_json()))


def _check_shape(data: dict, name: str) -> None:
    assert data["model"] == name
    assert isinstance(data["residual_zero"], bool)
    assert set(data["terms"]) == TERMS
    for t in data["terms"].values():
        assert t["verdict"] in VERDICTS
        assert isinstance(t["residual"], str)
    r4 = data["remark4"]
    assert isinstance(r4["det_G"], str) and isinstance(r4["holds"], bool)
    assert isinstance(r4["conditions"], list) and all(isinstance(c, str) for c in r4["conditions"])
    assert isinstance(data["transcription"], list)
    eq3 = [f for f in data["transcription"] if f["equation"] == "eq. (3)"]
    assert len(eq3) == 1 and "four rows" in eq3[0]["finding"]
    states = data["initial_states"]
    assert isinstance(states, list) and len(states) == 10
    for s in states:
        assert STATE_KEYS <= set(s)
        assert isinstance(s["matches"], list)


def _eval_det(text: str, values: dict[str, float]) -> float:
    """Evaluate the det_G string with the given variable values (our own tool output)."""
    syms = {name: sp.Symbol(name) for name in values}
    expr = sp.parse_expr(text, local_dict=syms, evaluate=True)
    assert {str(s) for s in expr.free_symbols} <= set(values), expr.free_symbols
    return float(expr.subs({syms[k]: v for k, v in values.items()}))


def test_paper_json(paper_json):
    data = paper_json
    _check_shape(data, "paper")
    assert data["residual_zero"] is True
    assert (data["scheme"], data["order"]) == ("l-psi", 2)
    assert {n: t["verdict"] for n, t in data["terms"].items()} == dict.fromkeys(TERMS, "holds")
    assert all(t["residual"] == "0" for t in data["terms"].values())
    for t in data["terms"].values():
        assert t["numeric_constrained"] < 1e-9 and t["numeric_slipping"] < 1e-9
    r4 = data["remark4"]
    assert r4["holds"] is True and r4["singular"] is False and r4["inverse_verified"] is True
    for l_ik in (0.1, 0.7, 3.0):
        assert _eval_det(r4["det_G"], {"r": 0.05, "l_ik": l_ik}) == pytest.approx(0.05 / l_ik)
    # initial states: a few values by hand (leader (0.5, 0, pi/2), follower 3 (1, 0.5, pi))
    by_key = {(s["scenario"], s["follower"]): s for s in data["initial_states"]}
    s = by_key[("line-circle", 3)]
    assert s["computed_centre"] == pytest.approx([math.sqrt(0.5), -math.pi / 4], abs=1e-12)
    assert s["computed_castor"] == pytest.approx(
        [math.hypot(0.45, 0.5), math.atan(0.5 / 0.45) - math.pi / 2], abs=1e-12
    )
    assert s["paper"] == pytest.approx([0.707, 0.75 * math.pi])
    assert s["matches"] == ["centre-arctan"]
    s = by_key[("pentagon-line", 2)]
    assert s["computed_centre"] == pytest.approx([0.3, math.pi / 2], abs=1e-12)
    assert s["matches"] == ["centre", "centre-arctan"]
    assert by_key[("line-circle", 2)]["matches"] == []


def test_l_l_json(ll_json):
    data = ll_json
    _check_shape(data, "l-l")
    assert data["residual_zero"] is True and data["scheme"] == "l-l"
    verdicts = {n: t["verdict"] for n, t in data["terms"].items()}
    assert verdicts["F2"] == verdicts["P2"] == "not-applicable"
    assert data["terms"]["F2"]["residual"] == "-"
    assert {verdicts[n] for n in ("G", "L", "F1", "P1")} == {"holds"}
    r4 = data["remark4"]
    assert r4["holds"] is False and r4["singular"] is False
    assert any("collinear" in c for c in r4["conditions"])
    # det_G against r (e_i x e_j) / (l_i l_j), computed here
    rng = np.random.default_rng(4)
    for _ in range(5):
        ei, ej = rng.normal(size=2), rng.normal(size=2)
        values = {
            "r": 0.05,
            "e_xi": ei[0],
            "e_yi": ei[1],
            "e_xj": ej[0],
            "e_yj": ej[1],
            "l_ik": float(np.linalg.norm(ei)),
            "l_jk": float(np.linalg.norm(ej)),
        }
        expect = 0.05 * (ei[0] * ej[1] - ei[1] * ej[0]) / (np.linalg.norm(ei) * np.linalg.norm(ej))
        assert _eval_det(r4["det_G"], values) == pytest.approx(expect, rel=1e-12)


def test_report_written_and_reproducible(paper_run, derivations):
    """The command's report and JSON are byte-identical to those of a second, independent
    derivation and audit of the same model file (the session's)."""
    (rc, out, _), report = paper_run
    assert rc == 0
    assert report.is_file()  # parent folders created
    again = derivations.check("paper")
    b1 = report.read_bytes()
    assert b1 == report_text(again).encode("utf-8")
    assert out == json.dumps(again.to_json(), indent=2, sort_keys=True) + "\n"  # the JSON too
    text = b1.decode("utf-8")
    assert "do not edit" in text.lower()
    sha = hashlib.sha256((MODELS_DIR / "paper.toml").read_bytes()).hexdigest()
    assert sha in text
    assert "model `paper`" in text


def _mutate_f1(monkeypatch) -> None:
    old = paper.PRINTED_TERMS["F1"]
    wrong = paper.F1_printed + paper.r * paper.dtheta_k**2  # one extra product of rates
    monkeypatch.setitem(
        paper.PRINTED_TERMS, "F1", paper.PrintedTerm("F1", old.equation, sp.Matrix([wrong]))
    )


def test_strict_fails_on_a_differing_term(monkeypatch, capsys):
    _mutate_f1(monkeypatch)
    rc = cli.main(["check", "--json", "--strict"])
    cap = capsys.readouterr()
    assert rc == 1
    data = json.loads(cap.out)
    assert data["terms"]["F1"]["verdict"] == "differs"
    assert data["terms"]["F1"]["residual"] != "0"
    assert data["terms"]["F1"]["numeric_constrained"] > 1e-3
    assert {data["terms"][n]["verdict"] for n in TERMS - {"F1"}} == {"holds"}
    assert "F1" in cap.err and "Traceback" not in cap.err


def test_without_strict_a_differing_term_is_reported_not_fatal(monkeypatch, capsys):
    _mutate_f1(monkeypatch)
    rc = cli.main(["check"])
    out = capsys.readouterr().out
    assert rc == 0
    f1 = [ln for ln in out.splitlines() if ln.startswith("F1 ")]
    assert len(f1) == 1 and "differs" in f1[0]


@pytest.mark.parametrize(
    "model, fragment",
    [("/nonexistent/dir/model.toml", "not found"), ("no-such-model", "unknown model")],
)
def test_bad_model_path_is_a_one_line_error(capsys, model, fragment):
    rc = cli.main(["check", "--model", model])
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith("formation check: error:") and fragment in lines[0]
    assert "Traceback" not in cap.err


def test_malformed_model_file_is_a_one_line_error(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\nscheme = "l-psi"\norder = 2\nspeed = 3\n', encoding="utf-8")
    rc = cli.main(["check", "--model", str(p), "--json"])
    cap = capsys.readouterr()
    assert rc == 2 and cap.out == ""
    assert len(cap.err.strip().splitlines()) == 1
    assert str(p) in cap.err and "'speed'" in cap.err


def test_unwritable_report_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    rc = cli.main(["check", "--model", "kinematic", "--report", str(blocker / "r.md")])
    cap = capsys.readouterr()
    assert rc == 2
    assert len(cap.err.strip().splitlines()) == 1 and "cannot write report" in cap.err


def test_console_script_bad_path_exit_code():
    """The installed `formation` entry point, as a process: exit 2, one line, no traceback."""
    exe = Path(sys.executable).with_name("formation")
    assert exe.is_file()
    proc = subprocess.run(
        [str(exe), "check", "--model", "/nonexistent/m.toml"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_help(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["check", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for opt in ("--model", "--json", "--strict", "--report"):
        assert opt in out
    with pytest.raises(SystemExit) as info:
        cli.main(["--help"])
    assert info.value.code == 0
    assert "check" in capsys.readouterr().out


def test_text_output_kinematic(derivations):
    """The table `check --model kinematic` prints (the CLI prints summary_lines)."""
    out = "\n".join(summary_lines(derivations.check("kinematic")))
    assert "scheme l-psi, order 1" in out
    assert "residual zero: yes" in out
    rows = {ln.split()[0]: ln.split()[1] for ln in out.splitlines() if ln[:3].strip() in TERMS}
    assert rows == {
        "G": "holds",
        "L": "holds",
        "F1": "not-applicable",
        "F2": "not-applicable",
        "P1": "holds",
        "P2": "holds",
    }
