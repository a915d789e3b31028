"""The C simulation backend (``formation simulate --backend c``) against the Python backend.

The C backend compiles the exported controller (templates/fsmc/controller.c.jinja),
CasADi's C of the team plant and the loop of templates/csim/driver.c.jinja; the
Python backend evaluates the team step (the same plant Function, the controller
with the template's order of operations) in CasADi's virtual machine. Both compute
period n's time as n*T, so the logs must agree to 1e-9 (in practice bit for bit)
on every paper scenario over the whole 20 s, stop at the same period for the same
reason, and reuse the compiled library from the cache.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from runtime.base.errors import FormationError
from runtime.base.key_sources import INSTALLED, Tree
from runtime.base.paths import REPO_ROOT
from runtime.cli import main
from runtime.control.leader import Signal
from runtime.scenario.spec import SCENARIO_DIR, load_scenario
from runtime.sim import csim
from runtime.sim.simulate import simulate, with_overrides
from runtime.team.log import SimulationLog

KEYS = ("q", "dq", "l", "psi", "s", "u", "d", "d_hat", "theta_norm", "u_leader", "v_perp")


@pytest.fixture(scope="module")
def funcs(paper_functions):
    return paper_functions


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    """A fresh cache for this module: the first run in it really compiles."""
    mp = pytest.MonkeyPatch()
    folder = tmp_path_factory.mktemp("formation-cache")
    mp.setenv("FORMATION_CACHE", str(folder))
    yield folder
    mp.undo()


def _short(name: str, duration: float):
    return dataclasses.replace(load_scenario(name), duration=duration)


def _max_rel(a: SimulationLog, b: SimulationLog) -> float:
    worst = 0.0
    for k in KEYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        worst = max(worst, float(np.max(np.abs(x - y)) / (1.0 + np.max(np.abs(y)))))
    return worst


CASES = [
    ("line-circle", "ra-smc"),
    ("line-circle", "smc"),
    ("line-circle", "ra-smc-sat"),
    ("triangle-circle", "ra-smc"),
    ("line-sine", "ra-smc"),
    ("pentagon-line", "ra-smc"),
    ("line-circle", "ra-smc-ff"),
    ("pentagon-line", "ra-smc-ff"),  # follower 3 crosses psi = +-pi (the FIS's psi input)
]


#: line-circle with R-A SMC by default; the other scenarios and variants in ``make bench``
#: (each a 20 s run in both backends).
EQUALITY_CASES = [CASES[0], *(pytest.param(*c, marks=pytest.mark.slow) for c in CASES[1:])]


@pytest.mark.parametrize(("name", "variant"), EQUALITY_CASES)
def test_c_backend_equals_python_backend(funcs, paper_run, name, variant):
    """The whole 20 s of the paper's scenario (§4), 20 000 periods: with the sign law a
    difference of one rounding grows by orders of magnitude over that horizon, so 1e-9
    holds only because both backends do the same operations in the same order."""
    sc = load_scenario(name)
    assert sc.duration == 20.0
    py = paper_run(name, variant)
    c = simulate(sc, variant, funcs, progress=False, backend="c")
    assert py.completed and c.completed
    assert c.log.t.size == 20000
    assert _max_rel(py.log, c.log) <= 1e-9
    assert np.array_equal(py.log.t, c.log.t)
    if variant != "smc":
        assert np.max(np.abs(c.log.d_hat)) > 0.1  # the fuzzy part really ran


def test_ra_smc_ff_and_the_shifted_psi_input_match_the_python_backend(funcs):
    """One second of line-circle under ra-smc-ff, bit for bit: the generated d_0 = L u_i + F
    (eq. 7-8) in both backends, and the FIS's psi input moved by a turn (follower 2 starts
    with psi - psi^d < -pi, so its input is psi + 2 pi for the first periods)."""
    from runtime.sim.simulate import with_overrides

    sc = with_overrides(load_scenario("line-circle"), duration=1.0)
    py = simulate(sc, "ra-smc-ff", funcs, progress=False)
    c = simulate(sc, "ra-smc-ff", funcs, progress=False, backend="c")
    assert py.completed and c.completed
    e = py.log.psi[:, 0] - py.log.desired[0, 1]
    assert (e < -np.pi).sum() > 100  # the shifted input is exercised
    for k in KEYS:
        assert np.array_equal(getattr(py.log, k), getattr(c.log, k)), k


def test_c_backend_compiles_the_exported_controller(funcs):
    """The controller in the library is the file formation export-c writes for the
    backend's canonical scenario (the team's fuzzy grid, every value set at run time),
    byte for byte apart from the banner's command line; no value of the scenario reaches
    the library's C."""
    from runtime.export.render import export_files
    from runtime.fsmc.defaults import controller_defaults
    from runtime.fsmc.model import load_controller_model
    from runtime.team.step import team_plant_function

    sc = load_scenario("triangle-circle")
    ours = csim.sources(sc, funcs, team_plant_function(sc, funcs))
    canonical = csim.canonical_scenario(sc)
    exported = export_files(
        load_controller_model("paper"), controller_defaults(canonical), "double"
    )

    def body(text: str) -> str:
        return text[text.index("*/") :]  # after the banner

    for name in ("fsmc_controller.c", "fsmc_controller.h", "fsmc_paper_casadi.c"):
        assert body(ours[name]) == body(exported[name]), name
    assert '#include "fsmc_controller.c"' in ours["csim_driver.c"]
    assert "fsmc_step(&c->ctrl[f]" in ours["csim_driver.c"]
    other = dataclasses.replace(
        sc, name="other", radius=0.04, controller=dataclasses.replace(sc.controller, eta=(1, 1))
    )
    assert csim.sources(other, funcs, team_plant_function(other, funcs)) == ours


def _single(tmp_path: Path, name: str, pose: list, desired: list, extra: str = "") -> Path:
    """A leader at rest at the origin and follower 7 (3 s)."""
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\nduration = 3.0\n[leader]\npose = [0.0, 0.0, 0.0]\nv = 0.0\n'
        f"w = 0.0\n[[followers]]\nid = 7\npose = {pose}\ndesired = {desired}\n{extra}"
    )
    return path


def _singular(tmp_path: Path) -> Path:
    """The sole SMC undershoots l^d = 0.052 m through l = r."""
    return _single(tmp_path, "singular", [0.3, 0.0, 3.14159], [0.052, 0.5])


@pytest.mark.parametrize(
    "gains", ["kappa = [1e300, 1e300]", pytest.param("eta = 1e300", marks=pytest.mark.slow)]
)
def test_non_finite_stop_matches_the_python_backend(funcs, tmp_path, gains):
    path = _single(tmp_path, "absurd", [0.6, 0.0, 0.0], [0.3, 0.5], f"[controller]\n{gains}\n")
    sc = load_scenario(path)
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    assert py.stop is not None and c.stop is not None and "non-finite" in c.stop.reason
    assert (c.stop.time, c.stop.follower) == (py.stop.time, py.stop.follower)
    assert c.log.t.size == py.log.t.size and _max_rel(py.log, c.log) <= 1e-9


def test_the_library_is_cached_by_content(funcs, cache):
    sc = _short("line-circle", 0.2)
    # a library loaded by an earlier test (from another cache folder) would serve this run
    # from memory and leave no entry here: start with none loaded
    csim._loaded.clear()
    simulate(sc, "smc", funcs, progress=False, backend="c")
    entries = sorted(p.name for p in Path(cache).iterdir())
    csim._loaded.clear()  # forget the loaded handle: the cache on disk must serve
    simulate(sc, "smc", funcs, progress=False, backend="c")
    assert sorted(p.name for p in Path(cache).iterdir()) == entries
    # another radius, other gains, another seed: the same entry (set at run time)
    gains = dataclasses.replace(sc.controller, kappa=(3.0, 9.0))
    other = dataclasses.replace(sc, radius=0.04, controller=gains)
    simulate(with_overrides(other, seed=9), "smc", funcs, progress=False, backend="c")
    assert sorted(p.name for p in Path(cache).iterdir()) == entries
    # another leader's reference (a constant of the plant's C) is another entry
    still = dataclasses.replace(sc.leader.reference, v=Signal.constant(0.2))
    moved = dataclasses.replace(sc, leader=dataclasses.replace(sc.leader, reference=still))
    simulate(moved, "smc", funcs, progress=False, backend="c")
    assert len(list(Path(cache).iterdir())) == len(entries) + 1


def test_singular_stop_matches_the_python_backend(funcs, tmp_path):
    sc = load_scenario(_singular(tmp_path))
    py = simulate(sc, "smc", funcs, progress=False)
    c = simulate(sc, "smc", funcs, progress=False, backend="c")
    assert py.stop is not None and c.stop is not None
    assert (c.stop.time, c.stop.follower, c.stop.reason) == (
        py.stop.time,
        py.stop.follower,
        py.stop.reason,
    )
    assert "singular" in c.stop.reason and c.stop.follower == 7
    assert c.log.t.size == py.log.t.size and _max_rel(py.log, c.log) <= 1e-9
    assert np.all(np.isfinite(c.log.u))


def test_cli_backend_c_writes_the_same_metrics(tmp_path, capsys):
    outs = {}
    for backend in ("python", "c"):
        out = tmp_path / backend
        rc = main(
            [
                "simulate",
                "line-circle",
                "--controller",
                "ra-smc",
                "--duration",
                "0.5",
                "--backend",
                backend,
                "--no-figures",
                "--json",
                "--out",
                str(out),
            ]
        )
        assert rc == 0
        outs[backend] = json.loads(capsys.readouterr().out)["metrics"]
    for a, b in zip(outs["python"], outs["c"], strict=True):
        for k, v in a.items():
            if isinstance(v, float):
                assert abs(v - b[k]) <= 1e-9 * (1 + abs(v)), k


def test_missing_compiler_is_a_clear_error(funcs, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    csim._loaded.clear()
    sc = _short("line-circle", 0.1)
    sc = dataclasses.replace(sc, controller_period=2e-3)  # not in the cache yet
    with pytest.raises(FormationError, match="C compiler"):
        simulate(sc, "smc", funcs, progress=False, backend="c")


def test_failing_compiler_is_a_readable_cli_error(tmp_path, monkeypatch, capsys, cache):
    """A compiler that fails: one line naming it and its error, exit 1, nothing cached."""
    cc = tmp_path / "bad-cc"
    cc.write_text(
        "#!/bin/sh\necho 'In file included from x.c:1:' >&2\n"
        "echo 'x.c:2:3: error: no such luck' >&2\nexit 1\n"
    )
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    before = sorted(p.name for p in Path(cache).iterdir())
    rc = main(
        [
            "simulate",
            "line-circle",
            "--duration",
            "0.1",
            "--controller",
            "smc",
            "--backend",
            "c",
            "--no-figures",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert rc != 0 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "compiling the C backend failed" in err and "error: no such luck" in err
    assert str(cc) in err
    assert sorted(p.name for p in Path(cache).iterdir()) == before  # no half-built entry


@pytest.mark.parametrize("every", [7, pytest.param(100, marks=pytest.mark.slow)])
def test_decimated_log_and_stop_match_the_python_backend(funcs, tmp_path, every):
    """--log-every K keeps periods 0, K, 2K, ... in both backends, also up to a stop."""
    sc = _short("pentagon-line", 2.0)
    py = simulate(sc, "ra-smc", funcs, progress=False, log_every=every)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c", log_every=every)
    assert c.log.t.size == py.log.t.size == -(-2000 // every)
    assert _max_rel(py.log, c.log) <= 1e-9 and np.array_equal(py.log.t, c.log.t)
    sc = load_scenario(_singular(tmp_path))
    py = simulate(sc, "smc", funcs, progress=False, log_every=every)
    c = simulate(sc, "smc", funcs, progress=False, backend="c", log_every=every)
    assert py.stop is not None and c.stop == py.stop
    assert c.log.t.size == py.log.t.size and _max_rel(py.log, c.log) <= 1e-9


def test_other_fuzzy_grids_match_too(funcs, tmp_path):
    """The template is generic in the levels per input: 3 levels (81 rules), 5 s."""
    text = (
        (SCENARIO_DIR / "line-circle.toml")
        .read_text()
        .replace('name = "line-circle"', 'name = "line-circle-k3"')
    )
    path = tmp_path / "k3.toml"
    path.write_text(text + "\n[fuzzy]\ncentres = [-1.0, 0.0, 1.0]\nwidths = 0.7\n")
    sc = dataclasses.replace(load_scenario(path), duration=5.0)
    assert sc.fuzzy.n_rules == 81
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    assert py.completed and c.completed and _max_rel(py.log, c.log) <= 1e-9
    assert np.max(np.abs(c.log.d_hat)) > 0.1


def _source_tree(root: Path) -> Tree:
    """A copy of every source of the library's key, at the same project paths under
    ``root``: the tree it is read from."""
    for path in csim.generator_sources():
        target = root / INSTALLED.label(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(path.read_bytes())
    return Tree((("runtime", root / "runtime"), ("derive", root / "derive")), root / "templates")


#: (file, text, replacement): constants of the controller's C, each in another source.
EDITS = [
    (
        "runtime/control/fuzzy.py",
        'LEVEL_NAMES: tuple[str, ...] = ("NB", "NS", "ZO", "PS", "PB")',
        'LEVEL_NAMES: tuple[str, ...] = ("NB", "NS", "Z0", "PS", "PB")',
    ),
    (
        "runtime/control/sliding_mode.py",
        'VARIANTS: tuple[str, ...] = ("ra-smc", "smc", "ra-smc-sat", "ra-smc-ff")',
        'VARIANTS: tuple[str, ...] = ("smc", "ra-smc", "ra-smc-sat", "ra-smc-ff")',
    ),
    ("runtime/fsmc/codes.py", 'Code("FSMC_ERR_NULL", 1,', 'Code("FSMC_ERR_NULL", 11,'),
    (
        "templates/fsmc/controller.c.jinja",
        "#define FSMC_MAGIC 0x46534D43u",
        "#define FSMC_MAGIC 0x46534D44u",
    ),
]


@pytest.mark.parametrize(("name", "text", "edit"), EDITS, ids=[e[0] for e in EDITS])
def test_cache_key_follows_the_generator_sources(funcs, tmp_path, monkeypatch, name, text, edit):
    """The key of a copy of the sources is the key of the tree; changing a constant that
    reaches the C in one of them (the fuzzy levels, the order of the variants, a code,
    the template) gives a new key; a module the library's code does not import does not
    count."""
    import casadi as ca

    sc = load_scenario("line-circle")
    x = ca.SX.sym("x")
    plant = ca.Function("plant", [x], [2 * x])
    key = csim.cache_key(sc, funcs, plant, "gcc")
    monkeypatch.setattr(csim, "SOURCE_TREE", _source_tree(tmp_path))
    assert csim.cache_key(sc, funcs, plant, "gcc") == key
    (tmp_path / "runtime" / "results").mkdir()
    (tmp_path / "runtime" / "results" / "metrics.py").write_text("# not imported by the C's code\n")
    assert csim.cache_key(sc, funcs, plant, "gcc") == key
    path = tmp_path / name  # (copied again: the edit must count even if it were no source)
    path.parent.mkdir(parents=True, exist_ok=True)
    original = (REPO_ROOT / name).read_text()
    path.write_text(original)
    assert original.count(text) == 1
    path.write_text(original.replace(text, edit))
    changed = csim.cache_key(sc, funcs, plant, "gcc")
    assert changed != key
    path.write_text(original)
    assert csim.cache_key(sc, funcs, plant, "gcc") == key


def _truncated(k: int, duration: float, **controller):
    sc = _short("line-circle", duration)
    cc = dataclasses.replace(sc.controller, **controller)
    return dataclasses.replace(sc, controller=cc, fuzzy=dataclasses.replace(sc.fuzzy, truncate=k))


@pytest.mark.parametrize(
    "k, controller",
    [
        (3, {}),
        pytest.param(2, {"adaptation": "sigma", "sigma": 0.5}, marks=pytest.mark.slow),
        pytest.param(1, {"adaptation": "projection", "bound": 2.0}, marks=pytest.mark.slow),
    ],
)
def test_the_truncated_compensator_matches_the_python_backend(funcs, k, controller):
    """``[fuzzy] truncate`` (docs/truncation.md): the C's pass over the kept rules alone
    gives the Python backend's numbers, whose basis is 0 off them (1 s)."""
    sc = _truncated(k, 1.0, **controller)
    py = simulate(sc, "ra-smc", funcs, progress=False)
    c = simulate(sc, "ra-smc", funcs, progress=False, backend="c")
    assert py.completed and c.completed and _max_rel(py.log, c.log) == 0.0
    full = simulate(_short("line-circle", 1.0), "ra-smc", funcs, progress=False)
    assert np.max(np.abs(c.log.d_hat - full.log.d_hat)) > 1e-3  # truncation changed d_hat
