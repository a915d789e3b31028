"""Scenario files (§4.1-4.3) and their validation; disturbances (eq. 30, 31)."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from runtime.base.errors import InputFileError
from runtime.control.leader import Signal
from runtime.scenario import disturbances as dist
from runtime.scenario.spec import SCENARIO_DIR, load_scenario, parse_scenario, scenario_names
from tests.oracles import plant as oracle_plant

PI = math.pi

MINIMAL = """
[leader]
pose = [0.0, 0.0, 0.0]
v = 0.5
w = 0.0

[[followers]]
id = 2
pose = [0.0, 0.3, 0.0]
desired = [0.2, { pi = 0.5 }]
"""


def write(tmp_path, text, name="user.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(tmp_path, text) -> InputFileError:
    path = write(tmp_path, text)
    with pytest.raises(InputFileError) as ei:
        load_scenario(path)
    assert ei.value.path == str(path)
    return ei.value


# ----------------------------------------------------------------- the paper's scenarios


def test_shipped_scenarios():
    paper = ["line-circle", "line-sine", "pentagon-line", "triangle-circle"]
    robotarium = ["robotarium-line-circle", "robotarium-triangle"]
    assert scenario_names() == sorted([*paper, *robotarium, "line-circle-degraded", "ll-triangle"])
    for name in paper:
        s = load_scenario(name)
        assert s.name == name
        assert s.model == "paper" and s.radius == 0.05
        assert s.duration == 20.0 and s.dt == 1e-3 and s.controller_period == 1e-3
        assert s.controller_every == 1 and s.n_steps == 20000
        assert s.leader.id == 1 and all(f.leader == 1 for f in s.followers)
        assert s.leader.disturbance == dist.PAPER_LEADER_PI
        assert all(f.disturbance == dist.PAPER_FOLLOWER_PI for f in s.followers)
        assert s.delta.low == -0.15 and s.delta.high == 0.15


def test_line_circle_values_section_4_1():
    s = load_scenario("line-circle")
    assert s.section == "4.1"
    np.testing.assert_allclose(s.initial_poses(), [[0.5, 0, PI / 2], [0.8, -0.4, 0], [1, 0.5, PI]])
    np.testing.assert_allclose(s.desired(), [[0.13, PI / 2], [0.26, PI / 2]])
    assert s.leader.reference.v == Signal.constant(0.5)
    assert s.leader.reference.w == Signal.constant(1.0)
    assert s.leader.reference.pose0 == s.leader.pose
    assert s.followers[0].paper_x0 == pytest.approx((0.5, 0.8 * PI))
    assert s.followers[1].paper_x0 == pytest.approx((0.707, 0.75 * PI))


def test_triangle_circle_values_section_4_2():
    s = load_scenario("triangle-circle")
    base = load_scenario("line-circle")
    np.testing.assert_allclose(s.initial_poses(), base.initial_poses())
    np.testing.assert_allclose(s.desired(), [[0.13, PI / 4], [0.26, PI / 2]])
    assert s.leader.reference == base.leader.reference


def test_line_sine_values_section_4_2():
    s = load_scenario("line-sine")
    np.testing.assert_allclose(
        s.initial_poses(), [[0, 0, 0], [1, -1, 0.75 * PI], [-1, 1, 0.25 * PI]]
    )
    np.testing.assert_allclose(s.desired(), [[0.4, PI / 2], [0.4, -PI / 2]])
    assert s.leader.reference.v == Signal.constant(1.0)
    w = s.leader.reference.w
    assert w.value(0.7) == pytest.approx(math.sin(0.7))  # w_1^d = sin t


def test_pentagon_line_values_section_4_3():
    s = load_scenario("pentagon-line")
    assert s.robot_ids == (1, 2, 3, 4, 5)
    np.testing.assert_allclose(
        s.initial_poses(), [[0, 0, 0], [0, 0.3, 0], [0, 0.6, 0], [0, -0.3, 0], [0, -0.6, 0]]
    )
    np.testing.assert_allclose(
        s.desired(), [[0.2, 0.8 * PI], [0.32, PI], [0.32, -0.8 * PI], [0.2, -0.6 * PI]]
    )
    assert s.leader.reference.w == Signal.constant(0.0)
    # the printed desired states are a regular pentagon of side 0.2 (leader at a vertex,
    # tilted by 18 degrees): consecutive points L, 2, 3, 4, 5 are 0.2 apart
    pts = [(0.0, 0.0)] + [(l * math.cos(p), l * math.sin(p)) for l, p in s.desired()]
    sides = [math.dist(pts[j], pts[(j + 1) % 5]) for j in range(5)]
    np.testing.assert_allclose(sides, 0.2, atol=4e-3)


def test_indices_and_disturbance_order():
    s = load_scenario("pentagon-line")
    np.testing.assert_array_equal(s.leader_indices(), [0, 0, 0, 0])
    pis = s.disturbances()
    assert len(pis) == 5 and pis[0] == dist.PAPER_LEADER_PI


# ----------------------------------------------------------------- eq. 30, 31


def test_paper_disturbances_eq_31():
    t = 0.3
    np.testing.assert_allclose(dist.PAPER_LEADER_PI.value(t), [0.5 * math.sin(2 * PI * t)] * 3)
    np.testing.assert_allclose(dist.PAPER_FOLLOWER_PI.value(t), [0.2 * math.sin(PI * t)] * 3)
    assert dist.PAPER_LEADER_PI.value(np.linspace(0, 1, 7)).shape == (7, 3)
    s = load_scenario("line-circle")
    p = oracle_plant.external_disturbance(t, s.disturbances())
    np.testing.assert_allclose(
        p, [[0.5 * math.sin(2 * PI * t)] * 3] + [[0.2 * math.sin(PI * t)] * 3] * 2
    )
    amp, om, ph = dist.disturbance_arrays(s.disturbances())
    assert amp.shape == (3, 3) and om.tolist() == [2 * PI, PI, PI] and ph.tolist() == [0, 0, 0]


def test_delta_draws_eq_30():
    spec = dist.DeltaSpec(seed=7)
    d = dist.draw_delta(spec, [1, 2, 3])
    assert d.shape == (3, 2)
    assert np.all(d > -0.15) and np.all(d < 0.15)
    # reproducible, per robot: independent of order and of the other robots
    np.testing.assert_array_equal(d, dist.draw_delta(spec, [1, 2, 3]))
    np.testing.assert_array_equal(dist.draw_delta(spec, [3, 1])[0], d[2])
    np.testing.assert_array_equal(dist.draw_delta(spec, [1, 2, 3, 4, 5])[:3], d)
    assert not np.array_equal(d, dist.draw_delta(dist.DeltaSpec(seed=8), [1, 2, 3]))
    # fixed values replace the draw of that robot only
    f = dist.draw_delta(spec, [1, 2, 3], fixed={2: (0.1, -0.1)})
    np.testing.assert_array_equal(f[1], [0.1, -0.1])
    np.testing.assert_array_equal(f[[0, 2]], d[[0, 2]])
    # statistics: uniform on (-0.15, 0.15)
    many = dist.draw_delta(spec, list(range(1, 2001)))
    assert abs(many.mean()) < 0.01 and many.min() > -0.15 and many.max() < 0.15
    assert many.std() == pytest.approx(0.3 / math.sqrt(12), rel=0.05)
    m = oracle_plant.delta_matrix(d)
    assert m.shape == (3, 2, 2) and m[1, 0, 0] == d[1, 0] and m[1, 1, 1] == d[1, 1]
    assert m[1, 0, 1] == 0.0
    np.testing.assert_array_equal(oracle_plant.delta_matrix(d[0]), np.diag(d[0]))
    with pytest.raises(ValueError):
        dist.DeltaSpec(low=0.2, high=0.1)
    with pytest.raises(ValueError):
        dist.ExternalDisturbance((1.0, 2.0), 1.0)


def test_same_delta_for_every_controller():
    s = load_scenario("line-circle")
    np.testing.assert_array_equal(s.draw_delta(), s.draw_delta())


# ----------------------------------------------------------------- user files


def test_minimal_user_file_with_defaults(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL))
    assert s.name == "user" and s.model == "paper" and s.radius == 0.05
    assert s.duration == 20.0 and s.followers[0].leader == 1
    assert s.followers[0].desired == pytest.approx((0.2, PI / 2))
    assert s.delta == dist.DeltaSpec()
    assert s.controller.variant == "ra-smc"


def test_user_file_with_many_followers_and_overrides(tmp_path):
    followers = "".join(
        f"""
[[followers]]
id = {n}
pose = [{-0.3 * n}, 0.0, 0.0]
desired = [{0.2 * n}, {{ pi = 1.0 }}]
leader = {n - 1 if n > 2 else 1}
"""
        for n in range(2, 10)
    )
    text = f"""
name = "convoy"
duration = 5
dt = 0.001
controller_period = 0.005

[leader]
id = 1
pose = [0.0, 0.0, 0.0]
v = {{ offset = 0.5, amplitude = 0.1, omega = {{ pi = 0.5 }}, phase = {{ pi = 0.25 }} }}
w = 0.0
delta = [0.0, 0.0]
disturbance = {{ amplitude = [0.1, 0.0, 0.0] }}

[disturbance.follower]
amplitude = 0.0

[delta]
seed = 3

[controller]
variant = "ra-smc-sat"
boundary = 0.1

[fuzzy]
widths = 0.5

[leader_controller]
k_v = 10
feedforward = false
{followers}
"""
    s = load_scenario(write(tmp_path, text))
    assert s.name == "convoy" and len(s.followers) == 8
    assert s.controller_every == 5 and s.n_steps == 5000
    assert s.leader.reference.v.phase == pytest.approx(PI / 4)
    assert s.leader.reference.v.omega == pytest.approx(PI / 2)
    assert s.leader.disturbance == dist.ExternalDisturbance((0.1, 0.0, 0.0), 2 * PI)
    assert s.followers[0].disturbance.amplitude == (0.0, 0.0, 0.0)
    assert s.followers[3].leader == 4
    np.testing.assert_array_equal(s.leader_indices(), [0, 1, 2, 3, 4, 5, 6, 7])
    assert s.draw_delta()[0].tolist() == [0.0, 0.0]
    assert s.controller.variant == "ra-smc-sat" and s.controller.boundary == 0.1
    assert np.all(s.fuzzy.width_array() == 0.5)
    assert s.leader_controller.k_v == 10.0 and not s.leader_controller.feedforward


def test_bare_name_and_path(tmp_path):
    a = load_scenario("line-circle")
    b = load_scenario(SCENARIO_DIR / "line-circle.toml")
    c = load_scenario(str(SCENARIO_DIR / "line-circle.toml"))
    assert a.leader == b.leader == c.leader and a.followers == b.followers
    with pytest.raises(InputFileError, match="available: line-circle"):
        load_scenario("no-such-scenario")
    with pytest.raises(InputFileError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")


# ----------------------------------------------------------------- bad files


def test_toml_syntax_error_names_file_and_line(tmp_path):
    e = error_of(tmp_path, "name = 'x'\n[leader]\npose = [0.0, 0.0\n")
    assert "line 3 (end of file)" in e.problem and "Unclosed array" in e.problem
    assert e.line == 3
    e = error_of(tmp_path, "name = 'x'\nduration = = 2\n[leader]\n")
    assert "line 2, column" in e.problem and e.line == 2 and e.key == "<syntax>"
    assert str(e).startswith(str(tmp_path / "user.toml"))


@pytest.mark.parametrize(
    ("edit", "key", "fragment"),
    [
        (("v = 0.5", "v = 0.5\nspeed = 2"), "leader.speed", "unknown key; allowed here: id, pose"),
        (("[leader]", "colour = 1\n[leader]"), "colour", "unknown key; allowed here: name"),
        (("w = 0.0\n", ""), "leader.w", "required key is missing"),
        (("desired = [0.2, { pi = 0.5 }]", ""), "followers[0].desired", "required"),
        (("desired = [0.2, { pi = 0.5 }]", "desired = [0.2]"), "followers[0].desired", "list of 2"),
        (
            ("desired = [0.2, { pi = 0.5 }]", 'desired = [0.2, "pi/2"]'),
            "followers[0].desired[1]",
            "{pi = k}",
        ),
        (
            ("desired = [0.2, { pi = 0.5 }]", "desired = [0.2, { tau = 0.5 }]"),
            "followers[0].desired[1]",
            "tau",
        ),
        (
            ("desired = [0.2, { pi = 0.5 }]", 'desired = [0.2, { pi = "half" }]'),
            "followers[0].desired[1].pi",
            "expected a number",
        ),
        (("desired = [0.2,", "desired = [0.01,"), "followers[0].desired[0]", "radius"),
        (("id = 2", "id = 1"), "followers[0].id", "already used by leader.id"),
        (("id = 2", "id = 2.0"), "followers[0].id", "expected an integer"),
        (("id = 2", "id = 2\nleader = 7"), "followers[0].leader", "no robot number 7"),
        (("id = 2", "id = 2\nleader = 2"), "followers[0].leader", "itself"),
        (("pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0]"), "leader.pose", "pose [x, y, theta]"),
        (("pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0, true]"), "leader.pose[2]", "boolean"),
        (("v = 0.5", 'v = "0.5"'), "leader.v", "constant"),
        (("v = 0.5", "v = { amplitude = 1.0 }"), "leader.v.omega", "required"),
        (("v = 0.5", "v = { amplitude = 1.0, omega = 1, freq = 2 }"), "leader.v.freq", "unknown"),
        (("[leader]", "dt = -1.0\n[leader]"), "dt", "> 0"),
        (
            ("[leader]", "dt = 0.002\ncontroller_period = 0.003\n[leader]"),
            "controller_period",
            "multiple",
        ),
        (("[leader]", "model = ''\n[leader]"), "model", "a path to a model file"),
        (("[leader]", "[delta]\nseed = -1\n[leader]"), "delta.seed", ">= 0"),
        (("[leader]", "[delta]\nlow = -1.5\n[leader]"), "delta.low", "> -1"),
        (("[leader]", "[delta]\nlow = 0.2\nhigh = 0.1\n[leader]"), "delta.high", ">= delta.low"),
        (("[leader]", "[delta]\nsd = 1\n[leader]"), "delta.sd", "unknown"),
        (
            ("[leader]", "[disturbance.robot]\namplitude = 1\n[leader]"),
            "disturbance.robot",
            "unknown",
        ),
        (
            ("[leader]", "[disturbance.leader]\namplitude = [1, 2]\n[leader]"),
            "disturbance.leader.amplitude",
            "list of 3",
        ),
        (("[leader]", "[controller]\nvariant = 'pid'\n[leader]"), "controller.variant", "ra-smc"),
        (("[leader]", "[controller]\nlamda = 1\n[leader]"), "controller.lamda", "unknown"),
        (("[leader]", "[fuzzy]\nwidths = 'x'\n[leader]"), "fuzzy.widths", "list of numbers"),
        (("[leader]", "[leader_controller]\nk0 = 0\n[leader]"), "leader_controller.k0", "> 0"),
        (
            ("[leader]", "[leader_controller]\ngain = 1\n[leader]"),
            "leader_controller.gain",
            "unknown",
        ),
        (
            ("[leader]", "[leader_controller]\nfeedforward = 1\n[leader]"),
            "leader_controller.feedforward",
            "true or false",
        ),
        (("v = 0.5", "v = 0.5\ndelta = [0.1, -2.0]"), "leader.delta", "> -1"),
    ],
)
def test_bad_files(tmp_path, edit, key, fragment):
    old, new = edit
    assert old in MINIMAL
    e = error_of(tmp_path, MINIMAL.replace(old, new, 1))
    assert e.key == key, e
    assert fragment in e.problem, e
    assert key in str(e) and str(tmp_path / "user.toml") in str(e)


def test_missing_sections_and_wrong_table_types(tmp_path):
    assert error_of(tmp_path, 'name = "x"\n').key == "leader"
    e = error_of(tmp_path, MINIMAL.split("[[followers]]")[0])
    assert e.key == "followers" and "required" in e.problem
    e = error_of(tmp_path, "followers = []\n" + MINIMAL.split("[[followers]]")[0])
    assert e.key == "followers" and "one or more" in e.problem
    e = error_of(tmp_path, "leader = 3\nfollowers = 2\n")
    assert e.key == "leader" and "expected a table" in e.problem


def test_cycle_in_leader_chain(tmp_path):
    text = MINIMAL.replace("id = 2", "id = 2\nleader = 3") + textwrap.dedent(
        """
        [[followers]]
        id = 3
        leader = 2
        pose = [0.0, -0.3, 0.0]
        desired = [0.2, 0.0]
        """
    )
    e = error_of(tmp_path, text)
    assert e.key == "followers[0].leader" and "cycle" in e.problem


def test_second_follower_error_is_indexed(tmp_path):
    text = MINIMAL + textwrap.dedent(
        """
        [[followers]]
        id = 3
        pose = [0.0, -0.3, 0.0]
        desired = [0.2, 0.0, 1.0]
        """
    )
    assert error_of(tmp_path, text).key == "followers[1].desired"


def test_parse_scenario_from_string():
    s = parse_scenario(MINIMAL, source="inline")
    assert s.name == "inline" and s.source == "inline"
    with pytest.raises(InputFileError, match="inline"):
        parse_scenario("[leader\n", source="inline")


def test_runtime_modules_stay_light():
    """The runtime's leaf modules load neither SymPy nor Jinja2 nor pyplot
    (docs/ARCHITECTURE.md)."""
    import subprocess
    import sys

    mods = (
        "control.fuzzy control.sliding_mode control.leader scenario.spec"
        " scenario.disturbances results.metrics results.figures"
    ).split()
    code = "import sys\n" + "".join(f"import runtime.{m}\n" for m in mods)
    code += "print(sorted(m for m in ('sympy', 'jinja2', 'matplotlib.pyplot') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
