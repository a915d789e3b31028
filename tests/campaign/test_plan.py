"""The campaign's parts without a cluster: campaign-file checks, dotted keys, TOML text,
seeds, draws and the summary's statistics against independent computations."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import InputFileError
from runtime.campaign.overrides import KeyProblem, set_key
from runtime.campaign.plan import draw_seed, draws, grid_points, make_draw, run_seed
from runtime.campaign.spec import load_campaign
from runtime.campaign.summary import succeeded, summarise, wilson, win_rate
from runtime.campaign.toml_text import dumps
from runtime.scenario.spec import load_scenario, parse_scenario

BASE = """
scenario = "line-circle"
controllers = ["ra-smc", "smc"]
draws = 3
seed = 11
duration = 2.0
"""


def _load(tmp_path: Path, text: str):
    path = tmp_path / "c.toml"
    path.write_text(text)
    return load_campaign(path), path


def test_toml_text_round_trips_a_scenario():
    data = tomllib.loads(Path(load_scenario("line-circle").source).read_text())
    data["odd key"] = ['a "quoted"\n string', 1e-300, -0.0, math.inf, True]
    assert tomllib.loads(dumps(data)) == data


def test_set_key_writes_tables_lists_and_refuses_what_is_not_there():
    data = {"followers": [{"pose": [0, 0, 0]}], "v": 1}
    set_key(data, "followers[0].pose[2]", 0.5)
    set_key(data, "communication.delay", 0.01)
    assert data["followers"][0]["pose"] == [0, 0, 0.5]
    assert data["communication"] == {"delay": 0.01}
    for key, problem in (
        ("followers[3].pose", "has 1 entries"),
        ("v.x", "is not a table"),
        ("v[0]", "is not a list"),
        ("a..b", "no dotted key"),
    ):
        with pytest.raises(KeyProblem, match=problem):
            set_key(data, key, 1.0)


def test_seeds_are_the_spawn_tree_of_the_root_seed():
    """SeedSequence(seed, spawn_key=(g, d)) is SeedSequence(seed).spawn(G)[g].spawn(D)[d]."""
    tree = np.random.SeedSequence(11).spawn(3)[2].spawn(5)[4]
    assert np.array_equal(draw_seed(11, 2, 4).generate_state(4), tree.generate_state(4))


def test_draws_depend_on_grid_point_and_draw_only(tmp_path):
    text = (
        BASE + '[vary]\n"leader.v" = { low = 0.4, high = 0.6 }\n[grid]\n"duration" = [1.0, 2.0]\n'
    )
    campaign, _ = _load(tmp_path, text)
    plan = list(draws(campaign))
    assert [(d.point, d.draw) for d in plan] == [(g, d) for g in (0, 1) for d in range(3)]
    again, _ = _load(tmp_path, text.replace("draws = 3", "draws = 5"))
    by = {(d.point, d.draw): d for d in draws(again)}
    for d in plan:  # more draws keep the first ones
        assert by[d.point, d.draw].scenario_text == d.scenario_text
    first = plan[0]
    s = parse_scenario(first.scenario_text)
    assert s.duration == 1.0 and s.delta.seed == first.seed
    assert s.leader.reference.v.offset == first.values["leader.v"]
    assert 0.4 <= first.values["leader.v"] <= 0.6
    assert len({d.seed for d in plan}) == len(plan)
    assert grid_points(campaign) == [{"duration": 1.0}, {"duration": 2.0}]


def test_delta_range_on_the_grid_sets_the_eq30_range(tmp_path):
    campaign, _ = _load(tmp_path, BASE + '[grid]\n"delta" = [0.05, { low = -0.2, high = 0.1 }]\n')
    a, b = (parse_scenario(d.scenario_text) for d in list(draws(campaign))[::3])
    assert (a.delta.low, a.delta.high) == (-0.05, 0.05)
    assert (b.delta.low, b.delta.high) == (-0.2, 0.1)
    assert np.all(np.abs(a.draw_delta()) < 0.05)


@pytest.mark.parametrize(
    "extra, key, words",
    [
        ('[vary]\n"controller.kapa" = { low = 1, high = 2 }\n', "vary.controller.kapa", "unknown"),
        ('[grid]\n"radius" = [-1.0]\n', "grid.radius", "> 0, got -1.0"),
        ('[set]\n"followers[5].pose" = [0, 0, 0]\n', "set.followers[5].pose", "2 entries"),
        ('[grid]\n"delta" = [2.0]\n', "grid.delta[0]", "[0, 1)"),
        ('compare = ["rms_q"]\n', "compare[0]", "no metric"),
        ("[success]\nrms_q = 1.0\n", "success.rms_q", "unknown key"),
    ],
)
def test_campaign_mistakes_name_the_file_and_key(tmp_path, extra, key, words):
    with pytest.raises(InputFileError) as info:
        _load(tmp_path, BASE + extra)
    assert info.value.key == key and words in info.value.problem
    assert info.value.path.endswith("c.toml") and "\n" not in str(info.value)


def test_an_unknown_controller_is_named(tmp_path):
    with pytest.raises(InputFileError, match="controllers\\[1\\]"):
        _load(tmp_path, BASE.replace('"smc"]', '"lqr"]'))


def test_win_rate_and_interval_against_a_direct_count():
    a = [1.0, 2.0, 3.0, math.inf, 5.0, 1.0]
    b = [2.0, 1.0, 4.0, math.inf, math.inf, 1.0]
    # wins: 1, 0, 1, tie, 1, tie -> (3 + 2 * 0.5) / 6
    rate, (lo, hi) = win_rate(a, b)
    assert rate == pytest.approx(4 / 6)
    assert (lo, hi) == wilson(4.0, 6)
    # every draw won is still an interval: the Wilson interval of 8 of 8, 67.6-100 %
    rate, (lo, hi) = win_rate([1.0] * 8, [2.0] * 8)
    assert rate == 1.0 and lo == pytest.approx(0.6756, abs=1e-4) and hi == 1.0


def test_wilson_interval_of_a_textbook_case():
    # 8 of 10: Wilson 95 % interval (0.4902, 0.9433)
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)


def test_success_needs_completion_and_every_bound():
    row = {"completed": True, "error": None, "peak_l": 0.01, "peak_psi": 0.05}
    bounds = {"peak_l": 0.02, "peak_psi": 0.1}
    assert succeeded(row, bounds)
    assert not succeeded(row | {"peak_psi": 0.2}, bounds)
    assert not succeeded(row | {"peak_l": math.nan}, bounds)
    assert not succeeded(row | {"completed": False}, bounds)
    assert not succeeded(row | {"error": "x"}, bounds)


@pytest.mark.parametrize(
    ("n", "workers", "sizes"),
    [
        (0, 2, []),
        (5, 2, [1] * 5),  # fewer draws than 8 tasks per worker: a draw per task
        (200, 2, [12] * 16 + [8]),  # 200 // 16 = 12 per task
        (10_000, 2, [32] * 312 + [16]),  # at most MAX_CHUNK
        (100, 1, [12] * 8 + [4]),
    ],
)
def test_chunks_group_consecutive_draws(n, workers, sizes):
    from runtime.campaign.execute import MAX_CHUNK, chunks

    got = chunks(list(range(n)), workers)  # type: ignore[arg-type]
    assert [len(c) for c in got] == sizes
    assert [x for c in got for x in c] == list(range(n))  # every draw once, in order
    assert all(len(c) <= MAX_CHUNK for c in got)


def test_two_draws_of_a_campaign_never_share_a_seed(tmp_path):
    """Draws 22683 and 31650 of seed 7 once shared delta.seed 11837980 (a 31-bit hash of
    (g, d)): with no other [vary] value their scenario texts, run keys and rows were one."""
    campaign, _ = _load(tmp_path, BASE.replace("seed = 11", "seed = 7"))
    a, b = (make_draw(campaign, 0, {}, d) for d in (22683, 31650))
    assert a.seed != b.seed and a.scenario_text != b.scenario_text
    assert parse_scenario(a.scenario_text).delta.seed == a.seed


def test_run_seeds_are_one_to_one_in_63_bits():
    """run_seed(s, g, d) = (a (g 2^31 + d) + b) mod 2^63 with a odd: distinct pairs,
    distinct seeds (checked on a block and on pairs that differ only in high bits)."""
    pairs = [(g, d) for g in range(4) for d in range(5000)]
    pairs += [(2**32 - 1, 2**31 - 1), (0, 2**31 - 1), (2**32 - 1, 0), (1, 0), (0, 1)]
    seeds = [run_seed(7, g, d) for g, d in pairs]
    assert len(set(seeds)) == len(set(pairs)) and all(0 <= s < 2**63 for s in seeds)
    key = np.random.SeedSequence(7).generate_state(2, np.uint64)
    assert run_seed(7, 3, 5) == ((int(key[0]) | 1) * (3 * 2**31 + 5) + int(key[1])) % 2**63
    assert run_seed(8, 3, 5) != run_seed(7, 3, 5)
    with pytest.raises(ValueError):
        run_seed(7, 0, 2**31)


def _row(draw: int, controller: str, rms_l: float | None) -> dict:
    done = rms_l is not None
    return {"point": 0, "draw": draw, "controller": controller, "completed": done,
            "error": None, "rms_l": rms_l, "rms_psi": rms_l}  # fmt: skip


def test_a_draw_where_both_runs_failed_is_counted_apart_not_half_a_win(tmp_path):
    """ra-smc wins draws 0 and 2; in draw 1 both runs failed: the win rate is 2 of 2
    (not 2.5 of 3), and draw 1 is named among the failures."""
    campaign, _ = _load(tmp_path, BASE)
    rows = [
        _row(0, "ra-smc", 0.1), _row(0, "smc", 0.2),
        _row(1, "ra-smc", None), _row(1, "smc", None),
        _row(2, "ra-smc", 0.3), _row(2, "smc", 0.4),
    ]  # fmt: skip
    summary = summarise(campaign, rows)
    for block in (summary["points"][0], summary["overall"]):
        pair = next(p for p in block["paired"] if p["metric"] == "rms_l")
        assert (pair["a"], pair["b"]) == ("ra-smc", "smc")
        assert (pair["draws"], pair["compared"], pair["win_rate"]) == (3, 2, 1.0)
        assert (pair["both_failed"], pair["both_failed_draws"]) == (1, ["g0-d1"])
