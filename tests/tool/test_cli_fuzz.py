"""Fuzz test of the ``formation`` command line (hypothesis), see docs/fuzzing.md.

Every example runs :func:`runtime.cli.main` in-process, in a fresh temporary
folder, on generated input: mutated model files (derive/models/*.toml),
mutated scenario files (runtime/scenarios/line-circle.toml), random bytes as
files, and random argument vectors of every sub-command. Each run must

- return an exit code in {0, 1, 2} (argparse's ``SystemExit(2)`` counts);
- let no exception but ``SystemExit`` escape (an escaping exception is a
  traceback for the user, and fails the example);
- print at most a few lines on stderr, none of them a traceback;
- change no file outside its temporary folder (the repository's tracked files
  and ``generated/`` are compared, by mtime and size, before and after).

Profiles: ``FORMATION_FUZZ=ci`` (default: a few hundred examples, derandomized,
under a minute) and ``FORMATION_FUZZ=long`` (more than 10^4 examples, random,
marked ``slow``). Inputs that hit a known crash (:data:`KNOWN`) are filtered out
of the fuzzing with ``assume``; each known crash is pinned by a regression test
marked ``xfail(strict=True)`` at the end of this file.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
import re
import shutil
import signal
import subprocess
import tempfile
import tomllib
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

import derive.check
import derive.generate
import runtime.cli.check
from derive.model_file import MODELS_DIR
from runtime.base.paths import GENERATED_DIR, REPO_ROOT
from runtime.cli import main
from runtime.scenario.spec import SCENARIO_DIR

PROFILE = os.environ.get("FORMATION_FUZZ", "ci")
LONG = PROFILE == "long"
pytestmark = [pytest.mark.slow] if LONG else []

_COMMON = dict(
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=list(HealthCheck),
)
settings.register_profile("ci", derandomize=True, **_COMMON)
settings.register_profile("long", **_COMMON)
if PROFILE not in ("ci", "long"):
    raise ValueError(f"FORMATION_FUZZ must be 'ci' or 'long', got {PROFILE!r}")


#: scales the long profile's example counts (``FORMATION_FUZZ_SCALE=3``: three times as many)
SCALE = float(os.environ.get("FORMATION_FUZZ_SCALE", "1"))


def fuzz(ci: int, long: int) -> settings:
    """The profile's settings with ``ci`` or ``long`` (times :data:`SCALE`) examples."""
    n = max(1, round(long * SCALE)) if LONG else ci
    return settings(settings.get_profile(PROFILE), max_examples=n)


#: seconds one example may run before it counts as a hang (a failure)
HANG_SECONDS = 120 if LONG else 60
#: stderr lines allowed outside an argparse usage block
MAX_ERR_LINES = 5
#: plant steps (duration / dt) above which a valid run is too costly to fuzz
MAX_PLANT_STEPS = 2000

BASE_MODELS = {p.stem: p.read_text(encoding="utf-8") for p in sorted(MODELS_DIR.glob("*.toml"))}
BASE_SCENARIO_TEXT = (SCENARIO_DIR / "line-circle.toml").read_text(encoding="utf-8")
BASE_SCENARIO = tomllib.loads(BASE_SCENARIO_TEXT)


# --------------------------------------------------------------------------- TOML writer


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _toml_str(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(k: str) -> str:
    return k if _BARE.fullmatch(k) else _toml_str(k)


def toml_value(v: object) -> str:
    """``v`` as an inline TOML value (inline tables and arrays only)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_dumps(data: dict) -> str:
    """A TOML document of top-level ``key = inline value`` lines."""
    return "".join(f"{_toml_key(k)} = {toml_value(v)}\n" for k, v in data.items())


def test_toml_writer_round_trips():
    data = {"a b": [1, -0.0, 5e-324, 2**70, {"pi": 0.5}], "s": 'x"\\\n\x00é', "t": {}}
    back = tomllib.loads(toml_dumps(data))
    assert back == data
    assert math.copysign(1.0, back["a b"][1]) == -1.0
    assert math.isnan(tomllib.loads(toml_dumps({"n": math.nan}))["n"])


# --------------------------------------------------------------------------- strategies

EXTREME_NUMBERS = (
    0, -0.0, 0.0, 1, -1, 2, 3, 99, 0.5, 1e-3, 0.13, 1e308, -1e308, 5e-324, -5e-324, 1e-300,
    1e12, -1e12, 2**63, 2**63 - 1, 2**64, -(2**63) - 1, 10**30, 10**400, math.inf, -math.inf,
    math.nan,
)  # fmt: skip
NAN_LIKE = (
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-0",
    "0x10",
    "",
    " ",
    "r",
    "paper",
    "paper\n",
    "line-circle",
    "none",
    "additive",
    "l-l",
    "l-psi",
    "true",
    "ra-smc",
)
weird_text = st.text(
    st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12
) | st.sampled_from(("\n", "a\nb", "x\x00y", "\u202e", "名前", "é" * 40, "a" * 300, "\t"))
weird_scalar = (
    st.sampled_from(EXTREME_NUMBERS)
    | st.sampled_from(NAN_LIKE)
    | weird_text
    | st.booleans()
    | st.integers()
    | st.floats()
)
weird_value = st.recursive(
    weird_scalar,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(("pi", "x", "amplitude", "omega", "id")), inner, max_size=3
        )
    ),
    max_leaves=6,
) | st.sampled_from(({"pi": 0.5}, {"pi": 1e308}, {"pi": "x"}, {"pi": 10**400}, [], {}, [[]]))
weird_value = weird_value.map(copy.deepcopy)  # pool values are mutated later
weird_key = st.sampled_from(("", " ", "name\n", "ID", "id ", "x", "pose", "v", "w")) | weird_text
DEEP = 150  # deep, within tomllib's recursion limit (past it: test_known_deep_nesting)


def _paths(obj: object, prefix: tuple = ()) -> list[tuple]:
    out = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.append((*prefix, k))
            out += _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for j, v in enumerate(obj):
            out.append((*prefix, j))
            out += _paths(v, (*prefix, j))
    return out


def _parent(data: object, path: tuple) -> object:
    for p in path[:-1]:
        data = data[p]
    return data


def _nest(value: object, depth: int, kind: str) -> object:
    for _ in range(depth):
        value = [value] if kind == "list" else {"x": value}
    return value


@st.composite
def mutated_data(draw: st.DrawFn, base: dict, extra_ops: tuple[str, ...] = ()) -> dict:
    """``base`` with 1-3 mutations: dropped, renamed, duplicated, retyped, nested keys."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(data)
        op = draw(
            st.sampled_from(("drop", "rename", "set", "set", "dup", "wrap", "add", *extra_ops))
        )
        if op in extra_ops:
            data = draw(SCENARIO_OPS[op](data))
            continue
        if not paths:
            data[draw(weird_key)] = draw(weird_value)
            continue
        path = draw(st.sampled_from(paths))
        parent = _parent(data, path)
        key = path[-1]
        if op == "drop":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(weird_key)] = parent.pop(key)
        elif op == "set":
            parent[key] = draw(weird_value)
        elif op == "dup":
            if isinstance(parent, dict):
                parent[f"{key}{draw(st.sampled_from(('', '_2', ' ', '.x')))}"] = copy.deepcopy(
                    parent[key]
                )
            else:
                parent.append(copy.deepcopy(parent[key]))
        elif op == "wrap":
            depth = draw(st.sampled_from((1, 2, 30, DEEP)))
            parent[key] = _nest(parent[key], depth, draw(st.sampled_from(("list", "table"))))
        elif op == "add" and isinstance(parent, dict):
            parent[draw(weird_key)] = draw(weird_value)
    return data


def _followers_shape(data: dict) -> st.SearchStrategy:
    f0 = copy.deepcopy(BASE_SCENARIO["followers"][0])
    shapes = st.sampled_from((
        [], {}, [1, 2], [{}], [[]], "followers", [f0], f0,
        [dict(f0, id=k, desired=[0.13 * k, 1.0]) for k in range(2, 7)],
    ))  # fmt: skip
    return shapes.map(lambda s: {**data, "followers": copy.deepcopy(s)})


def _ids(data: dict) -> st.SearchStrategy:
    """Robot numbers and leader references: pointing nowhere, duplicated, above 2**63."""
    numbers = st.sampled_from((0, -1, 1, 2, 3, 99, 2**63 - 1, 2**63, 2**64, 10**30))

    @st.composite
    def go(draw: st.DrawFn) -> dict:
        d = copy.deepcopy(data)
        fs = d.get("followers")
        targets = [("leader", "id")] if isinstance(d.get("leader"), dict) else []
        if isinstance(fs, list):
            for j, f in enumerate(fs):
                if isinstance(f, dict):
                    targets += [("followers", j, "id"), ("followers", j, "leader")]
        if not targets:
            return d
        path = draw(st.sampled_from(targets))
        parent = _parent(d, path)
        parent[path[-1]] = draw(numbers)
        return d

    return go()


SCENARIO_OPS = {"followers": _followers_shape, "ids": _ids}


@st.composite
def text_mutation(draw: st.DrawFn, text: str) -> str:
    """Line-level edits of a TOML text: a dropped, duplicated or truncated line."""
    lines = text.splitlines(keepends=True)
    op = draw(st.sampled_from(("none", "none", "drop", "dup", "truncate", "insert")))
    if not lines or op == "none":
        return text
    j = draw(st.integers(0, len(lines) - 1))
    if op == "drop":
        del lines[j]
    elif op == "dup":
        lines.insert(j, lines[j])
    elif op == "truncate":
        return text[: draw(st.integers(0, len(text)))]
    else:
        lines.insert(
            j,
            draw(
                st.sampled_from(
                    ("[robot]\n", "name = 1\n", "[[followers]]\n", "\x00\n", "x = \n", "[leader]\n")
                )
            ),
        )
    return "".join(lines)


@st.composite
def model_texts(draw: st.DrawFn) -> str:
    base = draw(st.sampled_from(sorted(BASE_MODELS)))
    data = draw(mutated_data(tomllib.loads(BASE_MODELS[base])))
    return draw(text_mutation(toml_dumps(data)))


@st.composite
def scenario_texts(draw: st.DrawFn) -> str:
    data = draw(mutated_data(BASE_SCENARIO, extra_ops=("followers", "ids")))
    return draw(text_mutation(toml_dumps(data)))


random_files = st.one_of(
    st.binary(max_size=300),
    st.sampled_from(
        (
            b"\xff\xfe\x00n\x00a",
            b'name = "\xe9"\n',
            b"\x00" * 10,
            b'name = "p',
            b"[[followers]]\nid = 2\x00\n",
            b'\xef\xbb\xbfname = "x"\n',
        )
    ),
    st.sampled_from(sorted(BASE_MODELS.values()) + [BASE_SCENARIO_TEXT]).flatmap(
        lambda t: st.integers(0, len(t.encode())).map(lambda n: t.encode()[:n])
    ),
)

DURATION_BAD = (
    "inf",
    "-inf",
    "nan",
    "-1",
    "1e12",
    "0",
    "-0",
    "1e-300",
    "5e-324",
    "abc",
    "",
    "1e309",
)
DURATION_OK = ("0.05", "0.01", "0.002", "1e-3", "0.0015")
DT = ("1e-3", "5e-4", "2.5e-4", "2e-3", "3e-4", "1e-300", "0", "-1", "nan", "inf", "x", "1e-3x")
SEEDS = ("0", "1", "7", "-1", str(2**70), str(2**63), "1.5", "x", "-0", "")
OUTS = (
    ".",
    "..",
    "afile",
    "afile/sub",
    "new\nline",
    "out",
    "out/deeper/still",
    "ü/x",
    "a" * 300,
    "",
    "-",
    "sub dir",
    "adir",
)
SCENARIO_ARGS = (
    "line-circle",
    "line-sine",
    "triangle-circle",
    "pentagon-line",
    "file.toml",
    "file.toml",
    "file.toml",
    "nonexistent",
    "nonexistent.toml",
    "",
    "afile",
    "adir",
    ".",
    "line-circle\n",
    "LINE-CIRCLE",
    "../cwd/file.toml",
)
MODEL_ARGS = (
    "paper",
    "l-l",
    "kinematic",
    "model.toml",
    "model.toml",
    "model.toml",
    "bogus",
    "bogus.toml",
    "",
    "afile",
    "adir",
    ".",
    "paper\n",
    "../paper",
    "derive/models",
)


def _flags(draw: st.DrawFn, options: dict[str, st.SearchStrategy]) -> list[str]:
    chosen = draw(st.lists(st.sampled_from(sorted(options)), unique=True, max_size=len(options)))
    argv: list[str] = []
    for flag in chosen:
        value = draw(options[flag])
        argv += [flag] if value is None else [flag, value]
    if draw(st.integers(0, 9)) == 0:
        argv.append(draw(st.sampled_from(("--bogus", "-x", "extra", "--", "--help"))))
    return argv


def _duration(draw: st.DrawFn) -> str:
    """Small durations, or (one example in four) a value meant to test its validation."""
    if draw(st.integers(0, 3)) == 0:
        return draw(st.sampled_from(DURATION_BAD + DURATION_OK))
    return draw(st.sampled_from(DURATION_OK))


@st.composite
def simulate_argv(draw: st.DrawFn) -> list[str]:
    c_every = 5 if LONG else 40
    argv = [
        "simulate",
        draw(st.sampled_from(SCENARIO_ARGS)),
        "--duration",
        _duration(draw),
        "--no-figures",
    ]
    argv += _flags(draw, {
        "--controller": st.sampled_from(("all", "ra-smc", "smc", "ra-smc-sat", "bogus", "")),
        "--dt": st.sampled_from(DT),
        "--seed": st.sampled_from(SEEDS),
        "--out": st.sampled_from(OUTS),
        "--log-every": st.sampled_from(("1", "2", "7", "0", "-1", "1e3", "x", str(2**70))),
        "--json": st.none(),
    })  # fmt: skip
    if draw(st.integers(0, c_every - 1)) == 0:
        argv += ["--backend", "c"]
    elif draw(st.integers(0, 9)) == 0:
        argv += ["--backend", draw(st.sampled_from(("python", "C", "fortran", "")))]
    return argv


@st.composite
def export_argv(draw: st.DrawFn) -> list[str]:
    argv = ["export-c", "--out", draw(st.sampled_from(OUTS))]
    argv += _flags(draw, {
        "--model": st.sampled_from(("paper", "l-l", "kinematic", "bogus", "", "../paper",
                                    "paper\n")),
        "--scenario": st.sampled_from(SCENARIO_ARGS),
        "--real": st.sampled_from(("double", "float", "long double", "")),
        "--json": st.none(),
    })  # fmt: skip
    if draw(st.integers(0, 19 if LONG else 60)) != 0:
        argv.append("--no-verify")
    return argv


@st.composite
def check_argv(draw: st.DrawFn) -> list[str]:
    argv = ["check"]
    argv += _flags(draw, {
        "--model": st.sampled_from(MODEL_ARGS),
        "--json": st.none(),
        "--strict": st.none(),
        "--report": st.sampled_from(("r.md", "afile", "adir", "afile/r.md", ".", "", "x/y/r.md",
                                     "new\nline.md")),
    })  # fmt: skip
    return argv


@st.composite
def generate_argv(draw: st.DrawFn) -> list[str]:
    argv = ["generate", "--out", draw(st.sampled_from(OUTS))]
    argv += _flags(draw, {
        "--model": st.sampled_from(MODEL_ARGS),
        "--real": st.sampled_from(("double", "float", "half")),
        "--json": st.none(),
    })  # fmt: skip
    if draw(st.integers(0, 9 if LONG else 30)) != 0:
        argv.append("--no-compile")
    return argv


@st.composite
def reproduce_argv(draw: st.DrawFn) -> list[str]:
    argv = ["reproduce", "--duration", _duration(draw)]
    argv += _flags(draw, {
        "--out": st.sampled_from(OUTS),
        "--seed": st.sampled_from(SEEDS),
        "--json": st.none(),
    })  # fmt: skip
    return argv


# --------------------------------------------------------------------------- the harness


def _snapshot() -> dict[str, tuple[int, int] | None]:
    """mtime and size of every tracked file, of everything under generated/, and the
    names at the top of the repository (a stray output folder shows there)."""
    out: dict[str, tuple[int, int] | None] = {}
    for rel in TRACKED:
        try:
            st_ = os.stat(REPO_ROOT / rel)
            out[rel] = (st_.st_mtime_ns, st_.st_size)
        except FileNotFoundError:
            out[rel] = None
    for p in GENERATED_DIR.rglob("*"):
        st_ = p.lstat()
        out[str(p.relative_to(REPO_ROOT))] = (st_.st_mtime_ns, st_.st_size)
    for p in (REPO_ROOT, MODELS_DIR, SCENARIO_DIR):
        out[f"<listing {p.name}>"] = (hash(tuple(sorted(os.listdir(p)))), 0)
    return out


TRACKED = subprocess.run(
    ["git", "ls-files", "-z"], cwd=REPO_ROOT, capture_output=True, text=True, check=True
).stdout.split("\0")[:-1]


class Hang(Exception):
    """An example that ran longer than :data:`HANG_SECONDS`."""


def _alarm(signum: int, frame: object) -> None:
    raise Hang(f"the command ran longer than {HANG_SECONDS} s")


def run_cli(argv: list[str], files: dict[str, bytes] | None = None) -> tuple[int, str, str]:
    """Run ``main(argv)`` in a fresh folder holding ``files``; assert the invariants."""
    before = _snapshot()
    with tempfile.TemporaryDirectory(prefix="formation-fuzz-") as tmp:
        cwd = Path(tmp) / "top" / "cwd"  # so that ".." stays inside tmp
        cwd.mkdir(parents=True)
        (cwd / "afile").write_text("not a folder\n")
        (cwd / "adir").mkdir()
        (cwd / "adir" / "keep.txt").write_text("user data\n")
        for name, data in (files or {}).items():
            (cwd / name).write_bytes(data)
        out, err = io.StringIO(), io.StringIO()
        old = os.getcwd()
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(HANG_SECONDS)
        os.chdir(cwd)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main(argv)
                except SystemExit as exc:
                    code = 0 if exc.code is None else exc.code
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)
            os.chdir(old)
    stderr = err.getvalue()
    with contextlib.suppress(Exception):  # outside a hypothesis test (the pinned tests)
        event(f"{argv[0] if argv else '-'} exit {code}")
    assert isinstance(code, int) and not isinstance(code, bool), f"exit code {code!r}"
    assert code in (0, 1, 2), f"exit code {code}; stderr: {stderr[-500:]}"
    assert "Traceback" not in stderr, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    own = [ln for ln in lines if not ln.startswith(("usage:", " "))]
    assert len(own) <= MAX_ERR_LINES, f"{len(own)} lines on stderr:\n{stderr[-2000:]}"
    after = _snapshot()
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    assert not changed, f"files outside the run's folder changed: {changed[:10]}"
    return code, out.getvalue(), stderr


# --------------------------------------------------------------------------- known crashes

#: Crashes this fuzzer found, each pinned by a regression test below (one-line errors now).
KNOWN = {
    "non-utf8-model": "a model file that is not UTF-8 (UnicodeDecodeError in load_model)",
    "deep-nesting": "TOML nested hundreds deep (RecursionError in tomllib)",
    "castor-1e308": "castor_offset = 1e308 (overflow in the derivation)",
    "duration-inf": "--duration inf (OverflowError: round(inf))",
    "duration-huge": "duration 1e12 (a log of 10^15 periods is allocated)",
    "dt-tiny": "dt 1e-300 (10^297 plant steps per period)",
    "out-dot": "--out . / --out .. (the folder swap renames the working folder)",
    "out-parent": "--out under a file or an unwritable folder (OSError from mkdir)",
    "name-newline": "a name with a trailing newline ('$' matches before it)",
    "int-above-float": "an integer above 1.8e308 where a real is expected (OverflowError: int "
    "too large to convert to float in the configuration validator)",
}


def _number(v: object, default: float) -> float:
    if isinstance(v, dict) and isinstance(v.get("pi"), int | float):
        v = v["pi"] * math.pi if not isinstance(v["pi"], bool) else default
    if isinstance(v, int | float) and not isinstance(v, bool):
        try:
            return float(v)
        except OverflowError:
            return math.inf
    return default


def _too_costly(argv: list[str], doc: dict | None) -> bool:
    """A valid simulation of more than :data:`MAX_PLANT_STEPS` plant steps (no crash, slow)."""
    if argv[0] not in ("simulate", "reproduce"):
        return False
    opts = dict(zip(argv, [*argv[1:], None], strict=True))
    try:
        duration = float(opts.get("--duration") or "nan")
    except ValueError:
        return False
    if not math.isfinite(duration) or duration <= 0:
        return False
    doc = doc or {}
    try:
        dt = float(opts["--dt"]) if "--dt" in opts else _number(doc.get("dt"), 1e-3)
    except ValueError:
        return False
    return dt > 0 and duration / dt > MAX_PLANT_STEPS


def _doc(data: bytes) -> dict | None:
    try:
        return tomllib.loads(data.decode("utf-8"))
    except Exception:  # noqa: BLE001 - a broken file simply has no values to look at
        return None


# --------------------------------------------------------------------------- derivation memo

_MEMO: dict[tuple, object] = {}
_real_run_check = derive.check.run_check


def _memo_run_check(spec, **options):  # noqa: ANN001, ANN003, ANN202
    """``run_check`` computed once per set of assumptions (it depends on nothing else; the
    options only report progress); the result carries the caller's spec (its name, text
    and file)."""
    key = (spec.scheme, spec.order, spec.castor_offset, spec.parameter_variation, spec.disturbance)
    if key not in _MEMO:
        _MEMO[key] = _real_run_check(spec, **options)
    result = _MEMO[key]
    return replace(result, spec=spec, model=replace(result.model, spec=spec))


@pytest.fixture(scope="module", autouse=True)
def _isolated(tmp_path_factory: pytest.TempPathFactory):
    """One C-backend cache for the module, and the derivation memo."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FORMATION_CACHE", str(tmp_path_factory.mktemp("cache")))
        mp.setenv("MPLBACKEND", "Agg")
        for module in (derive.check, derive.generate, runtime.cli.check):
            mp.setattr(module, "run_check", _memo_run_check)
        yield


# --------------------------------------------------------------------------- the fuzz tests


@fuzz(ci=40, long=2000)
@given(
    text=model_texts(), command=st.sampled_from(("check", "check", "generate")), json=st.booleans()
)
def test_model_files(text: str, command: str, json: bool):
    data = text.encode("utf-8")
    argv = [command, "--model", "model.toml"]
    if command == "generate":
        argv += ["--out", "gen", "--no-compile"]
    argv += ["--json"] if json else []
    run_cli(argv, {"model.toml": data})


@fuzz(ci=80, long=3000)
@given(text=scenario_texts(), extra=simulate_argv())
def test_scenario_files(text: str, extra: list[str]):
    data = text.encode("utf-8")
    argv = ["simulate", "file.toml", *extra[2:]]
    doc = _doc(data)
    assume(not _too_costly(argv, doc))
    run_cli(argv, {"file.toml": data})


@fuzz(ci=40, long=2600)
@given(argv=simulate_argv())
def test_simulate_arguments(argv: list[str]):
    data = BASE_SCENARIO_TEXT.encode()
    doc = BASE_SCENARIO if argv[1] != "pentagon-line" else None
    assume(not _too_costly(argv, doc))
    run_cli(argv, {"file.toml": data})


@fuzz(ci=15, long=800)
@given(argv=export_argv(), text=scenario_texts())
def test_export_c_arguments(argv: list[str], text: str):
    data = text.encode("utf-8")
    run_cli(argv, {"file.toml": data})


@fuzz(ci=6, long=150)
@given(argv=st.one_of(check_argv(), generate_argv()), text=model_texts())
def test_check_generate_arguments(argv: list[str], text: str):
    data = text.encode("utf-8")
    run_cli(argv, {"model.toml": data})


@fuzz(ci=6, long=30)
@given(argv=reproduce_argv())
def test_reproduce_arguments(argv: list[str]):
    assume(not _too_costly(argv, BASE_SCENARIO))
    if not LONG:  # a valid reproduce runs four scenarios and their figures (~20 s)
        assume(_fails_early(argv))
    run_cli(argv)


def _fails_early(argv: list[str]) -> bool:
    opts = dict(zip(argv, [*argv[1:], None], strict=True))
    try:
        d = float(opts["--duration"])
    except (TypeError, ValueError):
        return True
    seed = opts.get("--seed")
    return (
        not d > 0
        or (seed is not None and not re.fullmatch(r"\d+", seed))
        or (opts.get("--out") in ("afile", "adir"))
    )


@fuzz(ci=30, long=1500)
@given(data=random_files, command=st.sampled_from(("check", "simulate", "export-c")))
def test_random_bytes_as_files(data: bytes, command: str):
    argv = {
        "check": ["check", "--model", "f.toml"],
        "simulate": ["simulate", "f.toml", "--duration", "0.01", "--no-figures"],
        "export-c": ["export-c", "--scenario", "f.toml", "--out", "exp", "--no-verify"],
    }[command]
    assume(not _too_costly(argv, _doc(data)))
    run_cli(argv, {"f.toml": data})


# --------------------------------------------------------------------------- pinned crashes

PAPER_MODEL = BASE_MODELS["paper"]


def _paper_with(old: str, new: str) -> bytes:
    assert old in PAPER_MODEL
    return PAPER_MODEL.replace(old, new).encode()


@given(argv=st.just(["check", "--model", "model.toml"]))
@example(argv=["check", "--model", "model.toml"])
@settings(max_examples=1, database=None, deadline=None)
def test_known_non_utf8_model(argv: list[str]):
    run_cli(argv, {"model.toml": b'name = "p\xe9per"\nscheme = "l-psi"\norder = 2\n'})


def _pinned(key: str, argv: list[str], files: dict[str, bytes] | None = None):  # noqa: ANN202
    """A regression test of one known crash: ``main(argv)`` must end as a one-line error."""

    def test() -> None:
        code, _, err = run_cli(argv, files)
        assert code == 2 and err.startswith(f"formation {argv[0]}: error: "), err

    test.__name__ = test.__qualname__ = f"test_known_{key.replace('-', '_')}"
    return test


test_known_deep_nesting = _pinned(
    "deep-nesting",
    ["check", "--model", "model.toml"],
    {"model.toml": _paper_with('castor_offset = "r"', "castor_offset = " + "[" * 800 + "]" * 800)},
)
test_known_castor_1e308 = _pinned(
    "castor-1e308",
    ["check", "--model", "model.toml"],
    {"model.toml": _paper_with('castor_offset = "r"', "castor_offset = 1e308")},
)
test_known_duration_inf = _pinned(
    "duration-inf", ["simulate", "line-circle", "--duration", "inf", "--no-figures"]
)
test_known_duration_huge = _pinned(
    "duration-huge", ["simulate", "line-circle", "--duration", "1e12", "--no-figures"]
)
test_known_out_dot = _pinned(
    "out-dot", ["generate", "--model", "kinematic", "--out", ".", "--no-compile"]
)
test_known_out_parent = _pinned("out-parent", ["export-c", "--out", "afile/sub", "--no-verify"])
test_known_name_newline = _pinned(
    "name-newline",
    ["generate", "--model", "model.toml", "--out", "gen", "--no-compile"],
    {"model.toml": BASE_MODELS["kinematic"].replace('"kinematic"', '"k\\n"', 1).encode()},
)


def test_known_dt_tiny(tmp_path: Path):
    """In a subprocess with 2 GB of address space and 8 s: refused in one line, before the
    run could exhaust either."""
    import resource
    import sys

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    code = "import sys; from runtime.cli import main; sys.exit(main(sys.argv[1:]))"
    argv = [
        "simulate",
        "line-circle",
        "--duration",
        "0.05",
        "--dt",
        "1e-300",
        "--no-figures",
        "--out",
        str(tmp_path / "out"),
    ]
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code, *argv],
            capture_output=True,
            text=True,
            timeout=8,
            preexec_fn=limit,
            cwd=tmp_path,
        )
    except subprocess.TimeoutExpired:
        pytest.fail("simulate --dt 1e-300 ran longer than 8 s")
    assert proc.returncode == 2, proc.stderr[-500:]
    assert proc.stderr.startswith("formation simulate: error: "), proc.stderr[-500:]
    assert len(proc.stderr.splitlines()) == 1


# Found by this fuzzer in the configuration validator.


def test_castor_offset_huge_integer():
    code, _, err = run_cli(
        ["check", "--model", "model.toml"],
        {"model.toml": _paper_with('castor_offset = "r"', "castor_offset = 1" + "0" * 400)},
    )
    assert code == 2 and "robot.castor_offset" in err, err


# Found by this fuzzer and fixed here.


@pytest.mark.parametrize(
    "command",
    [
        ["export-c", "--no-verify"],
        ["reproduce", "--duration", "0.05"],
        ["simulate", "line-circle", "--no-figures"],
    ],
)
def test_out_name_too_long(command: list[str]):
    code, _, err = run_cli([*command, "--out", "a" * 300])
    assert code == 2, err
    assert err.startswith(f"formation {command[0]}: error: --out a") and (
        "the folder name is 300 bytes; at most 215 here" in err
    ), err
    assert err.count("\n") == 1


def test_owned_dir_name_too_long(tmp_path: Path):
    """Every output folder goes through owned_dir: a name with no room for its private
    siblings is refused before anything is written."""
    from runtime.base.errors import FormationError
    from runtime.base.owned_dir import owned_dir

    with pytest.raises(FormationError, match="the folder name is 230 bytes"):
        with owned_dir(tmp_path / ("a" * 230), command="test"):
            pass
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("number", [2**31, 2**63, 2**64, 10**30])
def test_robot_number_above_int(number: int):
    """Robot numbers reach the C backend as C ints and the logs as int64: above 2**31 - 1
    they are one line naming the key."""
    text = BASE_SCENARIO_TEXT.replace("id = 2", f"id = {number}")
    code, _, err = run_cli(
        [
            "simulate",
            "file.toml",
            "--duration",
            "0.01",
            "--no-figures",
            "--controller",
            "smc",
            "--json",
        ],
        {"file.toml": text.encode()},
    )
    assert code == 2 and "followers[0].id" in err and "go up to 2147483647" in err, err


@pytest.mark.parametrize(
    "line", ["duration = 1" + "0" * 400, "duration = {pi = 1" + "0" * 400 + "}"]
)
def test_scenario_real_huge_integer(line: str):
    text = BASE_SCENARIO_TEXT.replace("duration = 20.0", line)
    code, _, err = run_cli(["simulate", "file.toml", "--no-figures"], {"file.toml": text.encode()})
    assert code == 2 and ("'duration'" in err or "'duration.pi'" in err), err
    assert "an integer of 401 digits" in err and err.count("\n") == 1


@pytest.mark.skipif(shutil.which("gcc") is None, reason="the C backend needs gcc")
def test_log_every_beyond_long_long_c_backend():
    """ctypes wraps 2**70 to 0 in a C long long: the C driver computed ``n % 0`` (SIGFPE)."""
    import json

    argv = [
        "simulate",
        "line-circle",
        "--backend",
        "c",
        "--log-every",
        str(2**70),
        "--duration",
        "0.01",
        "--controller",
        "smc",
        "--no-figures",
        "--json",
    ]
    code, out, err = run_cli(argv)
    assert code == 0, err
    run = json.loads(out)["runs"]["smc"]
    assert run["completed"] and run["simulated_time"] == 0.0  # period 0 only is kept
