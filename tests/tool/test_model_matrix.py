"""The acceptance matrix: every command on every model a user writes, from model files in a
temporary folder outside the repository.

Rows (:data:`CASES`): model files made from ``derive/models/paper.toml`` by one edit each
(the castor offset, no disturbance, no parameter variation, order 1, the l-l scheme), next
to a copy of a shipped scenario whose ``model`` key (``model_ll`` for the l-l model, in
ll-triangle) names the file by a relative path. Columns (one test each): ``formation check``,
``formation generate --out`` (the folder then used as ``--model DIR``), ``formation simulate
--backend python`` and ``--backend c`` (identical logs, array by array), ``formation
export-c`` followed by ``make check`` in the export (its self-test, golden vectors included)
and the replay of the Python backend's closed loop through the exported C (u to 1e-9 in
double).

Every command runs through :func:`runtime.cli.main` in this process, with the model cache in
a session folder. Scenarios last :data:`DURATION` seconds. The rows with ``default`` run in
every test run (``make test``, ``make test-fast`` too); the others are marked ``slow`` and
run with ``FORMATION_MATRIX=full``, which ``make bench`` sets
(tests/benchmarks/bench_model_matrix.py): each row costs three derivations and two C builds,
half a minute on the 2-core machine. A new kind of model adds a :class:`ModelCase`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from derive.paper import PRINTED_INITIAL_STATES
from runtime.base.paths import GENERATED_DIR, MODELS_DIR, REPO_ROOT, SCENARIOS_DIR
from runtime.cli import main
from runtime.export import make, parse_replay, replay_text
from runtime.model.functions import load_scheme_functions
from runtime.model.reference import resolve_model
from runtime.scenario.spec import load_scenario
from runtime.team.log import SimulationLog

PAPER = (MODELS_DIR / "paper.toml").read_text(encoding="utf-8")
DURATION = 2.0
VARIANT = "ra-smc"


def edit(*pairs: tuple[str, str]) -> Callable[[str], str]:
    """The text edit that replaces each ``old`` line fragment by ``new`` (each must occur)."""

    def apply(text: str) -> str:
        for old, new in pairs:
            assert old in text, old
            text = text.replace(old, new)
        return text

    return apply


@dataclass(frozen=True)
class ModelCase:
    """One row: a model file (paper.toml through ``edit``), the shipped scenario it runs
    (its copy names the file by its ``model_key``: ``model`` for an l-psi model,
    ``model_ll`` for an l-l one), the castor offset ``formation check`` must use, and
    whether the row runs by default."""

    id: str
    edit: Callable[[str], str]
    castor_offset: float = 0.05
    scenario: str = "line-circle"
    default: bool = False
    marks: tuple = field(default=())
    model_key: str = "model"


CASES = (
    # the user's first edit, without renaming the model (its name stays "paper")
    ModelCase(
        "castor-0.1",
        edit(('castor_offset = "r"', "castor_offset = 0.1")),
        castor_offset=0.1,
        default=True,
    ),
    ModelCase("paper-copy", edit()),
    ModelCase(
        "no-disturbance",
        edit(('name = "paper"', 'name = "quiet"'), ('"additive"', '"none"')),
    ),
    ModelCase(
        "no-variation",
        edit(
            ('name = "paper"', 'name = "fixed"'),
            ("parameter_variation = true", "parameter_variation = false"),
        ),
    ),
    # velocity inputs (eq. 1): line-circle on the first-order model
    ModelCase("order-1", edit(('name = "paper"', 'name = "kin1"'), ("order = 2", "order = 1"))),
    # Desai's l-l scheme: ll-triangle's follower with two reference robots (model_ll)
    ModelCase(
        "l-l",
        edit(('name = "paper"', 'name = "ll2"'), ('scheme = "l-psi"', 'scheme = "l-l"')),
        scenario="ll-triangle",
        model_key="model_ll",
    ),
)


FULL = os.environ.get("FORMATION_MATRIX") == "full"
_BENCH_ONLY = (
    pytest.mark.slow,
    pytest.mark.skipif(not FULL, reason="the full model matrix runs in make bench"),
)
#: A row's first test derives and generates its model (54-82 s quiet): its time limit.
ROW_SECONDS = 900


def rows() -> list:
    return [
        pytest.param(c, id=c.id, marks=(*c.marks, *(() if c.default else _BENCH_ONLY)))
        for c in CASES
    ]


class Matrix:
    """The row's files and the runs several cells share, each made once per session."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._done: dict[tuple, object] = {}

    def _once(self, key: tuple, make_it: Callable[[], object]) -> object:
        if key not in self._done:
            self._done[key] = make_it()
        return self._done[key]

    def folder(self, case: ModelCase) -> Path:
        """``<root>/<id>/`` with ``model.toml`` and ``scenarios/run.toml`` (its
        ``model_key`` = ``"../model.toml"``)."""

        def write() -> Path:
            folder = self.root / case.id
            (folder / "scenarios").mkdir(parents=True)
            (folder / "model.toml").write_text(case.edit(PAPER), encoding="utf-8")
            self.scenario(case, folder / "scenarios" / "run.toml", "../model.toml")
            return folder

        return self._once(("folder", case.id), write)  # type: ignore[return-value]

    @staticmethod
    def scenario(case: ModelCase, path: Path, model: str) -> Path:
        """A copy of the row's scenario at ``path`` whose ``model_key`` names ``model``,
        :data:`DURATION` seconds long."""
        text = (SCENARIOS_DIR / f"{case.scenario}.toml").read_text(encoding="utf-8")
        text, n = re.subn(
            rf'^{case.model_key} = "[^"]*"', f"{case.model_key} = {json.dumps(model)}", text,
            flags=re.MULTILINE,
        )  # fmt: skip
        assert n == 1, case.model_key
        path.write_text(edit(("duration = 20.0", f"duration = {DURATION}"))(text), "utf-8")
        return path

    def simulate(self, case: ModelCase, backend: str, model: Path | None = None) -> SimulationLog:
        """The scenario's run on ``backend`` (``model``: the generated folder in place of
        the model file, given as ``--model DIR``, or for an l-l model as the ``model_ll`` of
        a copy of the scenario)."""

        def run() -> SimulationLog:
            folder = self.folder(case)
            scenario = folder / "scenarios" / "run.toml"
            extra = []
            if model is not None and case.model_key == "model":
                extra = ["--model", str(model)]
            elif model is not None:
                scenario = self.scenario(case, folder / "scenarios" / "by-folder.toml", str(model))
            out = folder / f"run-{backend}-{model is not None}"
            argv = ["simulate", str(scenario), "--backend", backend, *extra]
            argv += ["--controller", VARIANT, "--no-figures", "--out", str(out)]
            assert main(argv) == 0
            return SimulationLog.from_npz(out / f"log-{VARIANT}.npz")

        return self._once(("simulate", case.id, backend, model), run)  # type: ignore[return-value]

    def export(self, case: ModelCase) -> Path:
        """``formation export-c --model model.toml --scenario run.toml`` (self-test run)."""

        def run() -> Path:
            folder = self.folder(case)
            out = folder / "export"
            argv = ["export-c", "--model", str(folder / "model.toml")]
            argv += ["--scenario", str(folder / "scenarios" / "run.toml")]
            assert main([*argv, "--out", str(out)]) == 0
            return out

        return self._once(("export", case.id), run)  # type: ignore[return-value]


@pytest.fixture(scope="session")
def matrix(tmp_path_factory) -> Matrix:
    root = tmp_path_factory.mktemp("model-matrix")
    assert not root.resolve().is_relative_to(REPO_ROOT)
    mp = pytest.MonkeyPatch()
    mp.setenv("FORMATION_CACHE", str(root / "cache"))
    yield Matrix(root)
    mp.undo()


def castor_reading(leader, follower, offset: float) -> tuple[float, float]:
    """[l, psi] of eq. (4)-(6) with the castor ``offset`` m ahead of the follower's centre."""
    xk, yk, thk = follower
    ex = leader[0] - xk - offset * math.cos(thk)
    ey = leader[1] - yk - offset * math.sin(thk)
    psi = math.pi + math.atan2(ey, ex) - leader[2]
    return math.hypot(ex, ey), math.atan2(math.sin(psi), math.cos(psi))


@pytest.mark.parametrize("case", rows())
@pytest.mark.timeout(ROW_SECONDS)
def test_check(matrix: Matrix, case: ModelCase, capsys) -> None:
    """The initial-state table of ``formation check`` and of the REPORT reads the castor at
    the model's own offset."""
    folder = matrix.folder(case)
    report = folder / "REPORT.md"
    assert main(["check", "--model", str(folder / "model.toml"), "--report", str(report)]) == 0
    out = capsys.readouterr().out
    assert f"= {case.castor_offset:g} m, centre to centre" in out
    table = [ln for ln in out.splitlines() if " follower " in ln and " castor [" in ln]
    assert len(table) == len(PRINTED_INITIAL_STATES)
    lines = report.read_text().splitlines()
    report_rows = [ln for ln in lines if ln.startswith("| ") and "§" in ln]
    for line, row, printed in zip(table, report_rows, PRINTED_INITIAL_STATES, strict=True):
        l_ik, psi = castor_reading(printed.leader_pose, printed.follower_pose, case.castor_offset)
        assert f"castor [{l_ik:.4f}, {psi:+.4f}]" in line, line
        assert row.split("|")[4].strip() == f"[{l_ik:.4f}, {psi:+.4f}]", row


@pytest.mark.parametrize("case", rows())
@pytest.mark.timeout(ROW_SECONDS)
def test_generate_out_gives_a_folder_usable_as_model(matrix: Matrix, case: ModelCase) -> None:
    folder = matrix.folder(case)
    out = folder / "generated"
    assert main(["generate", "--model", str(folder / "model.toml"), "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    digest = hashlib.sha256((folder / "model.toml").read_bytes()).hexdigest()
    assert manifest["model"]["source_sha256"] == digest
    heading = "castor offset r" if case.castor_offset == 0.05 else "castor offset 0.1 m"
    assert f"| {heading} |" in (out / "REPORT.md").read_text()
    by_folder = matrix.simulate(case, "python", out)
    by_file = matrix.simulate(case, "python")
    for name in ("q", "dq", "u", "d_hat", "theta_norm"):
        np.testing.assert_array_equal(getattr(by_folder, name), getattr(by_file, name))


@pytest.mark.parametrize("case", rows())
@pytest.mark.timeout(ROW_SECONDS)
def test_simulate_python_and_c_give_identical_logs(matrix: Matrix, case: ModelCase) -> None:
    py = matrix.simulate(case, "python")
    c = matrix.simulate(case, "c")
    assert py.n_samples == round(DURATION / 1e-3)
    for name in ("t", "q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader"):
        np.testing.assert_array_equal(getattr(py, name), getattr(c, name), err_msg=name)
    ref = resolve_model(matrix.folder(case) / "model.toml")
    shipped = case.edit(PAPER) == PAPER
    assert ref.kind == ("shipped" if shipped else "file")


@pytest.mark.parametrize("case", rows())
@pytest.mark.timeout(ROW_SECONDS)
def test_export_checks_itself_and_replays_the_closed_loop(matrix: Matrix, case: ModelCase):
    out = matrix.export(case)
    castor = "cfg.radius" if case.castor_offset == 0.05 else f"{case.castor_offset!r}"
    assert f"castor (at {castor} from its centre, eq. 4)" in (out / "fsmc_selftest.c").read_text()
    output = make(out, "check", build="build-check")
    assert "selftest:" in output and " 0 failed" in output
    golden = next(ln for ln in output.splitlines() if ln.startswith("golden:"))
    errors = [float(v) for v in golden.split("error u ")[1].split(" (")[0].split(", Theta ")]
    assert max(errors) <= 1e-9, golden
    make(out, "replay", build="build-check")
    log = matrix.simulate(case, "python")
    sc = load_scenario(matrix.folder(case) / "scenarios" / "run.toml")
    scheme = "l-l" if case.model_key == "model_ll" else "l-psi"
    f = next(k for k, spec in enumerate(sc.followers) if spec.scheme == scheme)
    order = load_scheme_functions(matrix.folder(case) / "model.toml").order
    states = log.states if order == 2 else log.q
    refs = [int(sc.leader_indices()[f])]
    if scheme == "l-l":
        refs.append(int(sc.second_leader_indices()[f]))
    leader = np.hstack([states[:, r] for r in refs])
    desired = np.tile(log.desired[f], (log.n_samples, 1))
    inputs = np.zeros((log.n_samples, 2 * len(refs)))
    text = replay_text(leader, states[:, f + 1], desired, inputs)
    proc = subprocess.run(
        [str(out / "build-check" / "fsmc_replay")],
        input=text,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    replayed = parse_replay(proc.stdout, 625)
    assert np.all(replayed.codes == 0)
    rel = np.abs(replayed.u - log.u[:, f]) / (1.0 + np.abs(log.u[:, f]))
    assert float(np.max(rel)) <= 1e-9


def test_a_user_model_named_like_a_shipped_one_is_refused_with_advice_that_works(
    matrix: Matrix, capsys
) -> None:
    """``formation generate --model`` of an edited copy of paper.toml, not renamed, would
    overwrite generated/paper/: refused, generated/ untouched, and each piece of advice
    works (--out DIR then --model DIR is the generate cell of the matrix)."""
    case = CASES[0]
    model = matrix.folder(case) / "model.toml"
    before = (GENERATED_DIR / "paper" / "manifest.json").read_bytes()
    assert main(["generate", "--model", str(model)]) == 2
    err = capsys.readouterr().err
    assert "named 'paper' like the shipped model" in err and "--out DIR" in err
    assert "--model DIR" in err and f"--model {model}" in err
    assert (GENERATED_DIR / "paper" / "manifest.json").read_bytes() == before
    # a byte-for-byte copy is the shipped model itself: nothing to refuse, nothing cached
    copy = matrix.folder(CASES[1]) / "model.toml"
    assert resolve_model(copy).folder == GENERATED_DIR / "paper"
