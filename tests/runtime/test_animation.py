"""The animation (runtime/results/animation.py), its HTML player block (runtime/base/markup.py), the
figure labels of chains (runtime/results/figures.py) and ``formation animate``."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from runtime.base import markup
from runtime.cli import main
from runtime.results import animation, figures
from tests.runtime.test_metrics import synthetic_log


def test_frames_are_evenly_spaced_and_bounded_for_any_duration():
    for duration, n in ((2.0, 2001), (3600.0, 360_001)):
        t = np.linspace(0.0, duration, n)
        idx = animation.frame_indices(t, fps=20, max_frames=200)
        assert idx[0] == 0 and idx[-1] == n - 1
        assert np.all(np.diff(idx) > 0)
        assert len(idx) == min(200, math.floor(duration * 20) + 1)
        gaps = np.diff(t[idx])
        assert gaps.max() - gaps.min() <= 2 * (t[1] - t[0]) + 1e-12  # even in time
    # a short log: one frame per sample at most
    assert animation.frame_indices(np.array([0.0, 0.1, 0.2]), fps=1000).tolist() == [0, 1, 2]


@pytest.mark.parametrize("bad", [{"max_frames": 1}, {"fps": 0}])
def test_frame_indices_refuse_nonsense(bad):
    with pytest.raises(animation.FormationError):
        animation.frame_indices(np.linspace(0, 1, 11), **bad)


def test_the_players_frames_are_the_decimated_poses():
    log = synthetic_log(n_t=4001, duration=40.0)
    data = animation.animation_frames(log, max_frames=50)
    assert len(data["t"]) == len(data["q"]) == 50
    idx = animation.frame_indices(log.t, fps=50 / 40.0, max_frames=50)
    assert np.allclose(data["q"], log.q[idx], atol=0.5 * 10**-animation.DIGITS)
    assert data["leader_index"] == [0, 0] and data["robot_ids"] == [1, 2, 3]
    x0, x1, y0, y1 = data["bounds"]
    assert x0 < log.q[..., 0].min() and x1 > log.q[..., 0].max()
    assert y0 < log.q[..., 1].min() and y1 > log.q[..., 1].max()
    # the size does not grow with the run's length
    longer = synthetic_log(n_t=40001, duration=400.0)
    a = len(json.dumps(data))
    b = len(json.dumps(animation.animation_frames(longer, max_frames=50)))
    assert b < 1.2 * a


@pytest.mark.parametrize(
    "suffix, magic", [(".gif", b"GIF89a"), pytest.param(".mp4", b"ftyp", marks=pytest.mark.slow)]
)
def test_write_animation(tmp_path, suffix, magic):
    log = synthetic_log(n_t=201, duration=2.0)
    path = animation.write_animation(log, tmp_path / f"a{suffix}", fps=10, max_frames=8)
    head = path.read_bytes()[:12]
    assert magic in head
    again = animation.write_animation(log, tmp_path / f"again{suffix}", fps=10, max_frames=8)
    assert again.read_bytes() == path.read_bytes()  # the same log, the same file
    long = synthetic_log(n_t=4001, duration=40.0)
    other = animation.write_animation(long, tmp_path / f"b{suffix}", fps=10, max_frames=8)
    assert other.stat().st_size < 3 * path.stat().st_size  # bounded by the frames, not t
    with pytest.raises(animation.FormationError, match="not '.avi'"):
        animation.write_animation(log, tmp_path / "a.avi")


def test_the_html_player_and_the_markdown_link(tmp_path):
    log = synthetic_log()
    frames = animation.animation_frames(log, max_frames=20)
    video = tmp_path / "x_animation.mp4"
    blocks = [
        markup.Heading("line-circle (§4.1)", 3),
        markup.Animation(frames, "moving", video),
        markup.Animation(frames, "again"),
    ]
    page = markup.to_html(blocks, "t")
    assert page.count('<canvas class="formation-animation"') == 2
    assert page.count("<script>") == 1 and markup.PLAYER_JS in page
    assert '<h3 id="line-circle">' in page
    start = page.index('data-frames="') + len('data-frames="')
    import html

    attr = page[start : page.index('"', start)]
    assert json.loads(html.unescape(attr)) == json.loads(json.dumps(frames))
    md = markup.to_markdown(blocks, tmp_path)
    assert "[moving (MP4)](x_animation.mp4)" in md
    assert "*again: animated in report.html*" in md
    assert "<script>" not in markup.to_html(blocks[:1], "t")


def test_chain_subscripts_name_each_followers_own_leader():
    log = synthetic_log(n_f=3)
    chain = dataclasses.replace(log, leader_index=np.array([0, 1, 1]))  # 3 and 4 follow 2
    assert [figures._pair(chain, f) for f in range(3)] == ["12", "23", "24"]
    far = dataclasses.replace(chain, robot_ids=np.array([1, 12, 3, 4]),
                              follower_ids=np.array([12, 3, 4]))  # fmt: skip
    assert [figures._pair(far, f) for f in range(3)] == ["1,12", "12,3", "12,4"]


def test_styles_keep_both_ra_smc_lines_visible():
    wide, dashed = figures.CONTROLLER_STYLES["ra-smc"], figures.CONTROLLER_STYLES["ra-smc-sat"]
    assert dashed["zorder"] > wide["zorder"] and dashed["lw"] < wide["lw"]
    assert dashed["ls"] != "-" and wide["ls"] == "-"


def test_formation_animate_cli(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    log = synthetic_log(n_t=101, duration=1.0)
    npz = log.to_npz(tmp_path / "log-ra-smc.npz")
    assert main(["animate", str(npz), "--out", "a.gif", "--max-frames", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["bytes"] == (tmp_path / "a.gif").stat().st_size > 0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    # from the results folder; the existing file is kept without --force
    assert main(["animate", str(tmp_path), "--out", "a.gif", "--max-frames", "4"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "formation animate: error: a.gif exists; replace it with --force"
    assert main(["animate", str(tmp_path), "--out", "a.gif", "--max-frames", "4", "--force"]) == 0
    capsys.readouterr()
    for argv, says in (
        (["animate", "nope.npz"], "nope.npz: no such log file"),
        (["animate", str(npz), "--out", "a.avi"], "expected a .mp4 or .gif file"),
        (["animate", str(npz), "--fps", "0"], "--fps must be >= 1"),
        (["animate", str(tmp_path), "--controller", "smc"], "no log-smc.npz"),
        (["animate", "no-such-scenario"], "no-such-scenario"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and says in err, err
