"""The conditions a run had, defaults included (runtime/scenario/conditions.py), in metrics.json and
in simulate's summary line; a warning, once, for a scenario value the model ignores; the
default output folder per scenario file and model, and a line for what was replaced
(runtime/cli/run_notes.py); the progress of steps without a bar (runtime/base/progress.py)."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import time
from pathlib import Path

import pytest

from derive.model_file import load_model
from runtime.base.progress import Steps
from runtime.cli import main
from runtime.model.facts import model_facts
from runtime.scenario.conditions import effective_conditions, ignored_by_model, summary_line
from runtime.scenario.disturbances import PAPER_FOLLOWER_PI, PAPER_LEADER_PI
from runtime.scenario.spec import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_a_scenario_without_disturbance_tables_gets_the_papers_pi_and_says_so(tmp_path):
    text = Path(load_scenario("line-circle").source).read_text()
    kept = text[: text.index("[disturbance.leader]")] + text[text.index("[delta]") :]
    (tmp_path / "bare.toml").write_text(kept)
    sc = load_scenario(tmp_path / "bare.toml")
    cond = effective_conditions(sc)  # the code's defaults, not the file's
    assert cond["disturbance"]["1"] == {
        "amplitude": list(PAPER_LEADER_PI.amplitude),
        "omega": PAPER_LEADER_PI.omega,
        "phase": 0.0,
    }
    assert cond["disturbance"]["1"]["amplitude"] == [0.5, 0.5, 0.5]
    assert cond["disturbance"]["1"]["omega"] == pytest.approx(2 * math.pi)
    assert cond["disturbance"]["2"]["amplitude"] == list(PAPER_FOLLOWER_PI.amplitude)
    assert cond["imperfections"]["ideal"] is True
    line = summary_line(sc, model_facts("paper"))
    assert "leader 0.5 sin(2π t), followers 0.2 sin(π t)" in line
    assert f"model paper (sha256 {load_model('paper').sha256[:12]})" in line


def test_the_degraded_scenario_states_its_imperfections():
    cond = effective_conditions(load_scenario("line-circle-degraded"))
    assert cond["imperfections"]["ideal"] is False
    assert any(v["delay"] > 0 for v in cond["imperfections"]["communication"].values())


def test_what_a_model_ignores():
    sc = load_scenario("line-circle")
    paper = model_facts("paper")
    assert ignored_by_model(sc, paper) == []
    none = dataclasses.replace(paper, name="nodist", disturbance="none")
    (message,) = ignored_by_model(sc, none)
    assert "robot(s) 1, 2, 3" in message and 'disturbance = "none"' in message
    rigid = dataclasses.replace(paper, name="rigid", parameter_variation=False)
    (message,) = ignored_by_model(sc, rigid)
    assert "parameter_variation = false" in message and "[-0.15, 0.15]" in message
    quiet = dataclasses.replace(
        sc,
        leader=dataclasses.replace(sc.leader, disturbance=dataclasses.replace(
            sc.leader.disturbance, amplitude=(0.0, 0.0, 0.0))),
        followers=tuple(
            dataclasses.replace(f, disturbance=dataclasses.replace(
                f.disturbance, amplitude=(0.0, 0.0, 0.0))) for f in sc.followers
        ),
    )  # fmt: skip
    assert ignored_by_model(quiet, none) == []


@pytest.mark.timeout(300)
def test_simulate_names_the_model_and_warns_once(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FORMATION_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "derive" / "models" / "paper.toml").read_text()
    (tmp_path / "nodist.toml").write_text(
        text.replace('name = "paper"', 'name = "nodist"').replace(
            'disturbance = "additive"', 'disturbance = "none"'
        )
    )
    argv = ["simulate", "line-circle", "--model", "nodist.toml", "--duration", "0.02",
            "--no-figures"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr()
    err = printed.err
    assert err.count("warning:") == 1 and 'has disturbance = "none": it is ignored' in err
    assert printed.out.startswith("line-circle on model nodist (sha256 ")
    out = tmp_path / "results" / "line-circle-nodist"  # the scenario's stem and the model
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["model"]["name"] == "nodist" and metrics["model"]["disturbance"] == "none"
    assert len(metrics["model"]["source_sha256"]) == 64
    assert metrics["conditions"]["disturbance"]["1"]["amplitude"] == [0.5, 0.5, 0.5]
    assert metrics["metric_definitions"]["peak_l"].endswith("over the second half [m]")
    assert metrics["metric_definitions"]["peak_l_all"].endswith("over the whole run [m]")
    # a second run says what it replaced; the scenario's own model has a folder of its own
    assert main(argv) == 0
    assert "replaced the results of `formation simulate line-circle --model nodist.toml" in (
        capsys.readouterr().err
    )
    assert main(["simulate", "line-circle", "--duration", "0.02", "--no-figures",
                 "--controller", "smc"]) == 0  # fmt: skip
    assert "replaced" not in capsys.readouterr().err
    assert (tmp_path / "results" / "line-circle" / "metrics.json").is_file()


def test_two_scenario_files_of_one_name_get_two_folders(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    text = Path(load_scenario("line-circle").source).read_text()
    for stem in ("mine", "theirs"):
        (tmp_path / f"{stem}.toml").write_text(text)  # both named line-circle
        assert main([
            "simulate", f"{stem}.toml", "--duration", "0.01", "--no-figures", "--controller",
            "smc",
        ]) == 0  # fmt: skip
    assert (tmp_path / "results" / "mine" / "metrics.json").is_file()
    assert (tmp_path / "results" / "theirs" / "metrics.json").is_file()
    assert "replaced" not in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_steps_show_each_step_and_its_clock_on_a_terminal_only():
    screen = _Terminal()
    steps = Steps("audit", screen)
    steps.step("deriving eq. (7)")
    time.sleep(1.2)
    steps.step("Remark 4")
    steps.close()
    text = screen.getvalue()
    assert "audit: deriving eq. (7) ... 1 s" in text
    assert "audit: Remark 4 ... 0 s" in text and text.endswith("\r\033[K")
    piped = io.StringIO()
    quiet = Steps("audit", piped)
    quiet.step("deriving")
    quiet.close()
    assert piped.getvalue() == ""
