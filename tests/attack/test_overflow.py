"""Numbers at the edge of the float range are one-line errors, and a leader chain is
validated in linear time (issue items 10 and 12)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from runtime.base.errors import FormationError, InputFileError
from runtime.base.paths import REPO_ROOT
from runtime.scenario.spec import load_scenario
from tests.attack._helpers import cli, one_line, scenario_text, write


@pytest.mark.parametrize(
    "argv",
    [("--duration", "1e308"), ("--dt", "5e-324"), ("--duration", "1e300", "--dt", "1e-300")],
)
def test_command_line_numbers_that_overflow_are_one_line(tmp_path, capsys, argv) -> None:
    rc, _, err = cli(capsys, "simulate", "line-circle", "--no-figures", "--out", tmp_path, *argv)
    assert rc == 2 and one_line(err).startswith("formation simulate: error:")


@pytest.mark.parametrize(
    ("key", "value"), [("duration", "1e308"), ("dt", "5e-324"), ("controller_period", "1e308")]
)
def test_file_numbers_that_overflow_are_one_line(tmp_path, capsys, key, value) -> None:
    path = write(tmp_path / "s.toml", scenario_text(**{key: value}))
    rc, _, err = cli(capsys, "simulate", path, "--no-figures", "--out", tmp_path / "o")
    line = one_line(err)
    assert rc == 2 and (str(path) in line or "scenario 's'" in line or "line-circle" in line), err


def test_a_delay_of_1e308_is_one_line(tmp_path, capsys) -> None:
    text = scenario_text().replace(
        "[[followers]]\nid = 2\n", "[[followers]]\nid = 2\ncommunication = { delay = 1e308 }\n"
    )
    path = write(tmp_path / "s.toml", text)
    with pytest.raises(InputFileError) as info:
        load_scenario(path)
    assert "delay" in info.value.key
    rc, _, err = cli(capsys, "simulate", path, "--no-figures", "--out", tmp_path / "o")
    assert rc == 2 and "delay" in one_line(err)


def _ladder(n: int) -> str:
    """A leader and ``n`` followers: robot 2 follows robot 1 (l-psi), every later robot k
    keeps its distances to robots k-2 and k-1 (l-l): 2^n reference chains from the last."""
    text = (REPO_ROOT / "runtime" / "scenarios" / "ll-triangle.toml").read_text("utf-8")
    head = text[: text.index("[[followers]]")]
    tail = text[text.index("[disturbance.leader]") :]
    rows = ["[[followers]]\nid = 2\npose = [0.8, -0.4, 0.0]\ndesired = [0.3, { pi = 0.5 }]\n"]
    for k in range(3, n + 2):
        rows.append(
            f"[[followers]]\nid = {k}\npose = [{0.3 * k}, 0.5, 0.0]\n"
            f"desired = [0.4, 0.4]\nleader = [{k - 2}, {k - 1}]\n"
        )
    return head + "\n".join(rows) + "\n" + tail


LOAD = (
    "import sys; from runtime.scenario.spec import load_scenario; "
    "print(len(load_scenario(sys.argv[1]).followers))"
)


@pytest.mark.timeout(90)
def test_a_40_follower_ladder_validates_at_once(tmp_path) -> None:
    """The chain check visits each reference once; it was exponential (2^40 chains).
    In a subprocess with a deadline, so that an exponential check fails, not hangs."""
    path = write(tmp_path / "ladder.toml", _ladder(40))
    res = subprocess.run(
        [sys.executable, "-c", LOAD, str(path)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0 and res.stdout.split() == ["40"], res.stderr


def test_a_cycle_in_a_long_chain_is_still_named(tmp_path) -> None:
    text = _ladder(30).replace(
        "id = 2\npose = [0.8, -0.4, 0.0]\n", "id = 2\npose = [0.8, -0.4, 0.0]\nleader = 31\n"
    )
    with pytest.raises(InputFileError, match="cycle") as info:
        load_scenario(write(tmp_path / "cycle.toml", text))
    assert info.value.key == "followers[0].leader"


def test_formation_error_is_the_base_of_these(tmp_path) -> None:
    assert issubclass(InputFileError, FormationError)
