"""Every command the tool prints for pasting into a shell is quoted (issue item 15):
a campaign named ``rb$(touch X)``, a path with spaces or quotes, run nothing when pasted."""

from __future__ import annotations

import argparse
import shlex
import subprocess
from pathlib import Path

from runtime.base.paths import REPO_ROOT
from runtime.campaign.plan import draws
from runtime.campaign.report import write_worst
from runtime.campaign.spec import load_campaign
from tests.attack._helpers import write
from tests.attack.test_path_components import CAMPAIGN

EVIL = "rb$(touch PWNED)`touch PWNED2` 'q'"


def _campaign(tmp_path: Path):
    folder = tmp_path / "my $(touch PWNED) campaigns"
    return load_campaign(write(folder / f"{EVIL}.toml", CAMPAIGN.format(name=repr(EVIL))))


def _pasted(tmp_path: Path, line: str) -> list[str]:
    """What a shell makes of ``line``: the words it would run (through ``printf``)."""
    res = subprocess.run(
        ["sh", "-c", f"printf '%s\\n' {line.split(' ', 1)[1]}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert not list(tmp_path.glob("PWNED*")), "pasting the line ran a command"
    return [line.split(" ", 1)[0], *res.stdout.splitlines()]


def test_the_reports_re_run_line_is_quoted(tmp_path) -> None:
    campaign = _campaign(tmp_path)
    plan = {i: d for i, d in enumerate(draws(campaign))}
    rows = [
        {"controller": c, "point": 0, "draw": d, "completed": True, "peak_l": 0.1 * d}
        for c in campaign.controllers
        for d in range(campaign.draws)
    ]
    shown = tmp_path / f"results/campaign-{campaign.name}"
    (tmp_path / "staging").mkdir()
    listed = write_worst(campaign, rows, plan, tmp_path / "staging", shown)
    assert listed
    for item in listed:
        words = _pasted(tmp_path, item["command"])
        assert words[:2] == ["formation", "simulate"] and words[2].startswith(str(shown))
        assert shlex.split(item["command"]) == words


def test_the_campaigns_resume_hint_is_quoted(tmp_path) -> None:
    from runtime.campaign.execute import BATCH
    from runtime.cli.campaign import resume_command

    campaign_file = tmp_path / "my $(touch PWNED) campaigns" / f"{EVIL}.toml"
    args = argparse.Namespace(
        campaign=str(campaign_file), out=tmp_path / "out `touch PWNED`", backend="c",
        workers=2, scheduler=None, batch=BATCH,
    )  # fmt: skip
    line = resume_command(args)
    words = _pasted(tmp_path, line)
    assert words == [
        "formation", "campaign", str(campaign_file), "--out", str(args.out),
        "--backend", "c", "--workers", "2",
    ]  # fmt: skip


def test_a_generated_folders_recorded_command_is_quoted(tmp_path) -> None:
    from derive.codegen.manifest import generate_command

    model = str(tmp_path / "my model; touch PWNED.toml")
    line = generate_command(model, "float")
    assert _pasted(tmp_path, line) == ["formation", "generate", "--model", model, "--real", "float"]


def test_the_pil_firmwares_recorded_command_is_quoted(tmp_path) -> None:
    """The firmware's files name the command that made them: a scenario file of the
    user's is named by its path, quoted; a shipped one by its name."""
    from runtime.pil.backend import rerun_command
    from runtime.scenario.spec import load_scenario
    from tests.attack._helpers import SCENARIO

    shipped = rerun_command(load_scenario("line-circle"), "mps2-an386", "float")
    assert (
        shipped == "formation simulate line-circle --backend pil --target mps2-an386 --real float"
    )
    mine = write(tmp_path / "my $(touch PWNED) runs" / "line-circle.toml", SCENARIO.read_text())
    line = rerun_command(load_scenario(str(mine)), "mps2-an386", "double")
    words = _pasted(tmp_path, line)
    assert words == [
        "formation", "simulate", str(mine), "--backend", "pil", "--target", "mps2-an386",
        "--real", "double",
    ]  # fmt: skip


def test_the_viewer_line_of_export_mjcf_and_generates_refusal_are_quoted(tmp_path, capsys) -> None:
    from tests.attack._helpers import cli, one_line

    folder = tmp_path / "my `touch PWNED` scenes"
    folder.mkdir()
    rc, out, _ = cli(capsys, "export-mjcf", "line-circle", "--out", folder / "t.xml")
    assert rc == 0
    line = out.strip().split("open it with ", 1)[1]
    assert _pasted(tmp_path, line) == ["python", "-m", "mujoco.viewer", f"--mjcf={folder}/t.xml"]
    model = write(
        folder / "paper.toml", (REPO_ROOT / "derive/models/paper.toml").read_text() + "#\n"
    )
    rc, _, err = cli(capsys, "generate", "--model", model)
    assert rc == 2
    text = one_line(err)  # ...; `formation simulate SCENARIO --model PATH` also uses it ...
    line = text[text.index("`formation simulate") + 1 : text.rindex("` also uses it")]
    assert _pasted(tmp_path, line) == ["formation", "simulate", "SCENARIO", "--model", str(model)]
