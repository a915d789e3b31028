"""The C simulation backend: the whole closed loop of a scenario in C.

The C is the exported follower controller (``fsmc_controller.{h,c}`` and the
model's ``relative_state`` / ``G_inv`` of eq. 4-7, rendered from ``templates/fsmc/`` by
:mod:`runtime.fsmc.render` for :func:`canonical_scenario`),
CasADi's C of :func:`runtime.team.step.team_plant_function` (leader tracker, the input
bounds, the true d of eq. 8, RK4 of eq. 3) and the loop of
``templates/csim/driver.c.jinja``, which senses, passes the messages over the links,
steps ``fsmc_step`` for every follower and then the plant.

Run-time parameters. One library serves every run of a model, a team topology (its
size and each follower's leader), a fuzzy grid size and the plant's structure (T, dt,
the leader's reference and tracker): everything else is passed when a run starts, in
the struct ``fsim_params`` (:class:`SimParams`)::

    double T, speed_limit, radius;  long long log_every;
    int n_robots, n_followers, variant, adaptation, psi_input, reserved;
                                 /* FSMC_VARIANT_*, FSMC_ADAPT_*, FSMC_PSI_*, 0 */
    double gains[11];            /* lambda[2] kappa[2] eta[2] Gamma[2] boundary sigma bound */
    const double *centres, *widths;   /* [m][K] memberships of eq. 12 */
    const int *leader;                /* [F] each follower's leader (robot index) */
    const double *desired;            /* [F][2] x^d = [l^d, psi^d] */
    const double *robot;              /* [N][9] runtime.team.layout.ROBOT_ROWS: Delta (eq. 30),
                                         pi's amplitudes, omega, phase (eq. 31), bounds */
    const int *delay;                 /* [F] link delay in periods, -1: an ideal link */
    const int *leader_j;              /* [F] an l-l follower's robot j, -1: l-psi */
    const double *centres_ll, *widths_ll;  /* [m][K] the l-l FIS's memberships */

(gains and memberships go into ``fsmc_config`` before ``fsmc_init``), and per chunk of
periods the initial state, the measurement noise ``[count][N][6]`` and the arrivals of
the messages ``[count][F]`` (:mod:`runtime.scenario.imperfections`; NULL when unused).

Two schemes in one library. A team with l-l followers (``leader = [i, j]``,
:mod:`runtime.team.step`) gets a second controller: ``fsmc_controller.{h,c}`` rendered for
its l-l model into ``ll/``, compiled as its own translation unit ``csim_ll.c`` (the
loop's template ``templates/csim/driver.c.jinja`` rendered for its unit ``"ll"``), which
renames the controller's external functions ``fsim_ll_fsmc_*`` and gives the loop
``fsim_ll_init`` and ``fsim_ll_step`` on double arrays; its types and static functions
never meet the l-psi controller's.

The library is compiled on first use and called through
:mod:`ctypes` in chunks of periods of about :data:`CHUNK_SECONDS` each on one context
(the controllers' states), so Ctrl-C stops a run between two chunks and the run
keeps its log up to there, as in the Python backend.

Same numbers as the Python backend. The Python backend's controller
(:func:`runtime.control.sliding_mode.controller_step_function`) evaluates every sum in the
order of the template, and the plant is the same CasADi Function (for a small team its
SX expansion, straight-line C); with IEEE double and no fused multiply-add
(``-ffp-contract=off``, and ``-mno-fma`` on x86-64: :data:`CFLAGS`) the two backends
agree bit for bit (tested to 1e-9 on every scenario over the whole horizon).

Cache. A library is kept in a folder named by the SHA-256 of what determines its C
(the generator's sources and templates, the model and the fuzzy grid's size, the
serialised model and plant Functions, the CasADi version), of the compiler command and of the
CPU (the library is built with ``-march=native``), under
``$FORMATION_CACHE`` (default ``~/.cache/formation-smc``). A hit renders and
compiles nothing and loads neither Jinja2 nor SymPy; a miss renders the C with
:mod:`runtime.export` (Jinja2, no SymPy) and compiles it with
:mod:`runtime.ccode.compiler` in a staging folder, then renames it into place, so a
half-built entry is never seen. Every entry holds ``entry.json``: the SHA-256 of its
library and the layout it is built for (model, team size, followers, leader indices,
fuzzy grid size, variants, the robots' parameter rows), which the library also
returns (``formation_sim_layout``).
Both are checked before the library is loaded and before its first call; a
corrupt, foreign or half-built entry is rebuilt (one line on stderr), and a cache
that cannot be written gives way to a private temporary one (one line on stderr).
"""

from __future__ import annotations

import atexit
import ctypes
import dataclasses
import hashlib
import json
import math
import os
import platform
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from runtime.base.errors import FormationError
from runtime.base.key_sources import INSTALLED, Tree, key_sources, sources_digest
from runtime.base.owned_dir import file_sha256
from runtime.base.paths import user_cache_dir
from runtime.base.special_files import read_regular_bytes
from runtime.ccode.build_dirs import clean_stale, release, staging_dir
from runtime.ccode.cache_verify import EntryProblem, entry_mac, library_problem, load_verified
from runtime.ccode.casadi_c import CASADI_VERSION
from runtime.ccode.compiler import find_compiler, run_compiler
from runtime.control.fuzzy import PSI_INPUTS, FuzzyConfig
from runtime.control.leader import Reference, Signal
from runtime.control.sliding_mode import ADAPTATION_LAWS, VARIANTS, ControllerConfig
from runtime.fsmc.codes import SIM_CODES, SimCode
from runtime.model.functions import ModelFunctions, SchemeFunctions
from runtime.scenario.disturbances import NO_PI
from runtime.scenario.spec import FollowerSpec, LeaderSpec, Scenario
from runtime.sim.plan import RunPlan
from runtime.sim.recording import Ending, Recording
from runtime.team.layout import NORM_LANES, ROBOT_ROWS, team_layout
from runtime.team.log import LOG_NAMES
from runtime.team.step import ll_sin_gamma
from runtime.team.stops import (
    CLOSE,
    INTERRUPTED,
    NONFINITE,
    SEEN_CLOSE,
    SINGULAR,
    SPEED,
    Problem,
)

#: Entries of ``fsim_params.gains`` (:func:`gains_of`).
N_GAINS = 11

#: The module whose code builds the library's C (the controller's rendering and defaults,
#: the fuzzy grid and the variants of eq. 11-21, the driver's templates): with every
#: module it imports and every template they render (:func:`generator_sources`), hashed
#: into the cache key.
KEY_ROOTS = ("runtime.sim.csim",)
#: Where the sources are read: the installed packages (a test points it at a copy).
SOURCE_TREE: Tree = INSTALLED


def generator_sources() -> tuple[Path, ...]:
    """The files behind the library's cache key: :data:`KEY_ROOTS`, what they import and
    what they render, read off the code (:func:`runtime.base.key_sources.key_sources`)."""
    return key_sources(KEY_ROOTS, SOURCE_TREE)


#: ``-ffp-contract=off`` and, on x86-64, ``-mno-fma``: CasADi's virtual machine never fuses a
#: multiply and an add, and GCC 12's SLP vectoriser forms ``vfmaddsub`` from straight-line
#: code even under ``-ffp-contract=off`` (seen in the expanded plant: one X_next in 3000 off
#: by an ulp); without FMA instructions there is nothing to fuse.
CFLAGS = (
    "-O3", "-march=native", *(("-mno-fma",) if platform.machine() in ("x86_64", "AMD64") else ()),
    "-std=c99", "-fPIC", "-shared", "-ffp-contract=off",
)  # fmt: skip
#: The model functions a library's controller is rendered from: the paper's l-psi models of
#: order 2, or a first-order model (:mod:`runtime.model.functions`).
ControllerFunctions = ModelFunctions | SchemeFunctions
PLANT = "team_plant"


@dataclasses.dataclass(frozen=True)
class Extension:
    """What a plant outside eq. (3) adds to a library (the MuJoCo plant's
    :mod:`runtime.sim.plants.mujoco_c`): ``files`` added or replacing the rendered ones,
    ``appended`` text appended to rendered files, ``flags`` for the compiler's command
    (include folders, libraries), ``key`` everything else its C depends on (hashed into
    :func:`cache_key`)."""

    files: tuple[tuple[str, str], ...] = ()
    appended: tuple[tuple[str, str], ...] = ()
    flags: tuple[str, ...] = ()
    key: str = ""

    def apply(self, files: dict[str, str]) -> dict[str, str]:
        out = files | dict(self.files)
        for name, tail in self.appended:
            out[name] = out[name] + tail
        return out


LIBRARY = "libformation_sim.so"
ENTRY = "entry.json"
#: Wall-clock seconds of one C call: the longest Ctrl-C waits for a run to stop.
CHUNK_SECONDS = 0.02
_loaded: dict[str, ctypes.CDLL] = {}
#: :func:`cache_key` of the Function objects seen in this process (:func:`_memo_key`).
_keys: dict[tuple, str] = {}
KEYS_KEPT = 32


def cache_dir() -> Path:
    """Where compiled libraries are kept: :func:`runtime.base.paths.user_cache_dir`."""
    return user_cache_dir()


def _cpu_tag() -> str:
    """The CPU the library is built for (``-march=native``): a shared cache folder must
    not hand one machine's library to another."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
            lines = [ln for ln in handle if ln.startswith(("model name", "flags", "Features"))]
        return "".join(sorted(set(lines)))
    except OSError:
        return f"{platform.machine()} {platform.processor()}"


def _controller_key(scenario: Scenario, model: str) -> str:
    """What the controller's C takes from the scenario: the model, the fuzzy grid's
    size (eq. 9-12) and the levels kept per input (``[fuzzy] truncate``); gains,
    memberships, period and radius come at run time."""
    fz = scenario.fuzzy
    return repr((model, fz.n_inputs, fz.n_levels, fz.n_kept))


def layout_of(scenario: Scenario, model: str, ll_model: str | None = None) -> dict:
    """The layout a library is built for: model, team size, followers, each follower's
    leader (robot index), the fuzzy grid's size (eq. 9-12) and the controller variants;
    with l-l followers also the l-l model, each follower's robot j (-1: l-psi) and the l-l
    FIS's grid size."""
    lay = team_layout(scenario)
    extra = {}
    if ll_model is not None:
        fz = scenario.fuzzy_ll
        extra = {
            "model_ll": ll_model,
            "leader_j": [int(j) for j in scenario.second_leader_indices()],
            "fuzzy_ll": {"n_inputs": fz.n_inputs, "n_levels": fz.n_levels},
        }
    return extra | {
        "model": model,
        "n_robots": lay.n_robots,
        "n_followers": lay.n_followers,
        "leader_index": list(lay.leader_index),
        "fuzzy": {"n_inputs": scenario.fuzzy.n_inputs, "n_levels": scenario.fuzzy.n_levels},
        "variants": list(VARIANTS),
        "robot_rows": list(ROBOT_ROWS),
    }


def canonical_scenario(scenario: Scenario) -> Scenario:
    """The scenario the library's controller C is rendered for: nothing of ``scenario``
    but its fuzzy grid's size, so every run of one team shares the library
    (``fsmc_default_config`` is overwritten by the run's parameters); the levels kept per
    input (``truncate``) are compiled in."""
    m, k = scenario.fuzzy.n_inputs, scenario.fuzzy.n_levels
    paper = FuzzyConfig(truncate=scenario.fuzzy.truncate)
    if (paper.n_inputs, paper.n_levels) == (m, k):
        fz = paper
    else:
        row = tuple(float(x) for x in np.linspace(-1.0, 1.0, k))
        fz = FuzzyConfig(
            centres=(row,) * m, widths=((1.0,) * k,) * m, truncate=scenario.fuzzy.truncate
        )
    still = Reference((0.0, 0.0, 0.0), Signal.constant(0.0), Signal.constant(0.0))
    return Scenario(
        name="c-backend",
        title="the C simulation backend's library (gains set at run time)",
        leader=LeaderSpec(1, (0.0, 0.0, 0.0), still, NO_PI),
        followers=(FollowerSpec(2, (-0.5, 0.0, 0.0), (0.5, 0.0), 1, NO_PI),),
        fuzzy=fz,
    )


def cache_key(
    scenario: Scenario,
    funcs: ControllerFunctions,
    plant: ca.Function,
    cc: str,
    ll: SchemeFunctions | None = None,
    extension: Extension | None = None,
) -> str:
    """The SHA-256 (24 hex digits) of everything the library's C and build depend on."""
    h = hashlib.sha256()
    if extension is not None:
        for part in (extension.key, *extension.flags, *(n + t for n, t in extension.files)):
            h.update(part.encode() + b"\0")
    if ll is not None:  # the l-l followers' controller
        fz = scenario.fuzzy_ll
        key = repr((ll.name, fz.n_inputs, fz.n_levels, fz.n_kept))
        for part in (key, ll.relative_state.serialize(),
                     ll.G_inv.serialize(), ll.uncertainty_d.serialize()):  # fmt: skip
            h.update(part.encode() + b"\0")
    h.update(sources_digest(KEY_ROOTS, SOURCE_TREE).encode() + b"\0")
    for part in (
        CASADI_VERSION,
        cc,
        *CFLAGS,
        _cpu_tag(),
        _controller_key(scenario, funcs.name),
        funcs.relative_state.serialize(),
        funcs.G_inv.serialize(),
        plant.serialize(),
    ):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:24]


def casadi_sources(fn: ca.Function) -> dict[str, str]:
    """CasADi's C of ``fn`` in double, with its header: ``{"<name>.c": ..., "<name>.h": ...}``
    (the team plant of :func:`sources`, the MuJoCo plant's Functions of
    :mod:`runtime.sim.plants.mujoco_c`)."""
    name = fn.name()
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": True, "casadi_real": "double"})
        gen.add(fn)
        gen.generate(str(Path(tmp)) + os.sep)
        return {
            f"{name}.{e}": (Path(tmp) / f"{name}.{e}").read_text(encoding="utf-8")
            for e in ("c", "h")
        }


def sources(
    scenario: Scenario,
    funcs: ControllerFunctions,
    plant: ca.Function,
    ll: SchemeFunctions | None = None,
) -> dict[str, str]:
    """``{file name: text}`` of the library: controller, model C, plant C, loop; with ``ll``
    (a team with l-l followers) the l-l controller too, in ``ll/`` with its own header, behind
    ``csim_ll.c`` (the loop's template for its unit ``"ll"``: a translation unit of its
    own, its external functions renamed ``fsim_ll_fsmc_*``)."""
    from runtime.base.banner import banner, template_label
    from runtime.base.templating import render
    from runtime.fsmc.defaults import controller_defaults
    from runtime.fsmc.model import controller_model
    from runtime.fsmc.render import controller_files

    command = "formation simulate --backend c"
    files = controller_files(
        controller_model(funcs),
        controller_defaults(canonical_scenario(scenario)),
        "double",
        command=command,
    )
    files |= casadi_sources(plant)
    template = "csim/driver.c.jinja"
    if ll is not None:
        ll_scenario = canonical_scenario(dataclasses.replace(scenario, fuzzy=scenario.fuzzy_ll))
        ll_files = controller_files(
            controller_model(ll), controller_defaults(ll_scenario), "double", command=command
        )
        files |= {f"ll/{name}": text for name, text in ll_files.items()}
        files["csim_ll.c"] = render(
            template,
            banner=banner("c", f"model {ll.name!r}, unit ll", template_label(template)),
            unit="ll",
            model=ll.name,
            norm_lanes=NORM_LANES,
        )
    text = json.dumps(layout_of(scenario, funcs.name, ll.name if ll else None), sort_keys=True)
    files["csim_driver.c"] = render(
        template,
        banner=banner("c", f"model {funcs.name!r}", template_label(template)),
        unit="loop",
        plant_header=f"{PLANT}.h",
        sim_codes=SIM_CODES,
        robot_rows=len(ROBOT_ROWS),
        layout=text.replace("\\", "\\\\").replace('"', '\\"'),
        ll=ll is not None,
        norm_lanes=NORM_LANES,
    )
    return files


def _say(message: str) -> None:
    print(f"formation: {message}", file=sys.stderr)


def entry_problem(folder: Path, want: dict) -> str | None:
    """What is wrong with the cache entry ``folder`` for layout ``want`` (None: sound)."""
    record = _record(folder)
    if isinstance(record, str):
        return record
    if record.get("layout") != want:
        return "built for another layout"
    return library_problem(record, folder / LIBRARY)


def _record(folder: Path) -> dict | str:
    """The entry's ``entry.json``, or what is wrong with it."""
    if not folder.is_dir():
        return "not a folder"
    try:
        record = json.loads(read_regular_bytes(folder / ENTRY, 1 << 20))
    except FileNotFoundError:
        return f"half-built (no {ENTRY})"
    except (OSError, ValueError):
        return f"corrupt (unreadable {ENTRY})"
    return record if isinstance(record, dict) else f"corrupt (unreadable {ENTRY})"


_private: list[Path] = []


def _private_cache() -> Path:
    """A temporary cache of this process alone (removed at exit)."""
    if not _private:
        _private.append(Path(tempfile.mkdtemp(prefix="formation-cache-")))
        atexit.register(shutil.rmtree, _private[0], True)
    return _private[0]


def _sources_stamp() -> tuple:
    """Path, size and modification time of every generator source (a change of any of
    them is a change of :func:`cache_key`)."""
    stamp = []
    for path in generator_sources():
        st = os.stat(path)
        stamp.append((str(path), st.st_size, st.st_mtime_ns))
    return tuple(stamp)


def _memo_key(
    scenario: Scenario,
    funcs: ControllerFunctions,
    plant: ca.Function,
    cc: str,
    ll: SchemeFunctions | None,
    extension: Extension | None = None,
) -> str:
    """:func:`cache_key`, computed once per process for the same Function objects (keys by
    identity), controller grid, compiler and unchanged generator sources (the draws of a
    campaign share their plant, :func:`runtime.sim.simulate.plant_of`)."""
    fz = scenario.fuzzy_ll
    memo = (
        funcs, plant, ll, _controller_key(scenario, funcs.name), cc,
        None if ll is None else (fz.n_inputs, fz.n_levels), _sources_stamp(), extension,
    )  # fmt: skip
    if memo not in _keys:
        if len(_keys) >= KEYS_KEPT:
            _keys.pop(next(iter(_keys)))
        _keys[memo] = cache_key(scenario, funcs, plant, cc, ll, extension)
    return _keys[memo]


def library(
    scenario: Scenario,
    funcs: ControllerFunctions,
    plant: ca.Function,
    ll: SchemeFunctions | None = None,
    extension: Extension | None = None,
) -> ctypes.CDLL:
    """The compiled library for this scenario's controller and plant (``ll``: the l-l
    followers' model; ``extension``: what a plant outside eq. 3 adds): cached or built
    now, its checksum and layout verified before it is loaded and before it is used."""
    cc = find_compiler(os.environ.get("CC", "gcc"))
    key = _memo_key(scenario, funcs, plant, cc, ll, extension)
    if key in _loaded:
        return _loaded[key]
    want = layout_of(scenario, funcs.name, ll.name if ll else None)
    folder = cache_dir() / key
    problem = entry_problem(folder, want) if os.path.lexists(folder) else "absent"
    for _ in range(2):
        if problem is not None:
            if problem != "absent":
                _say(f"the C backend's cache entry {folder} is {problem}; rebuilding it")
            files = sources(scenario, funcs, plant, ll)
            if extension is not None:
                files = extension.apply(files)
            flags = () if extension is None else extension.flags
            folder = _build_entry(files, cc, folder, want, flags)
        record = _record(folder)
        try:
            if isinstance(record, str) or record.get("layout") != want:
                raise EntryProblem(record if isinstance(record, str) else "of another layout")
            lib = load_verified(record, folder / LIBRARY)  # the bytes checked are loaded
        except EntryProblem as exc:
            problem = str(exc)
            continue
        try:
            fn = lib.formation_sim_layout
            fn.restype = ctypes.c_char_p
            built = json.loads(fn().decode())
        except (AttributeError, ValueError):
            built = None
        if built == want:
            _loaded[key] = lib
            return lib
        _unload(lib)  # else dlopen of the same path hands back this library
        problem = "a library of another layout"
    raise FormationError(f"internal: the C backend's library in {folder} is not the one built")


def _unload(lib: ctypes.CDLL) -> None:
    import _ctypes

    _ctypes.dlclose(lib._handle)


def _build_entry(
    files: dict[str, str], cc: str, folder: Path, want: dict, flags: tuple[str, ...] = ()
) -> Path:
    """Build the entry ``folder`` (replacing what is there); in a private temporary cache
    when the cache cannot be written. Returns the entry's folder."""
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(folder.parent)
        staged = staging_dir(folder.parent)
    except OSError as exc:
        private = _private_cache() / folder.name
        _say(
            f"cannot write the C backend's cache {folder.parent} "
            f"({exc.strerror or exc}); using a private temporary cache {private.parent}"
        )
        if entry_problem(private, want) is None:
            return private
        staged = staging_dir(private.parent)
        folder = private
    try:
        _build(files, cc, staged, folder, want, flags)
    except OSError as exc:
        raise FormationError(
            f"cannot write the C backend's cache {folder.parent}: {exc.strerror or exc}"
        ) from None
    return folder


def _build(
    files: dict[str, str],
    cc: str,
    staged: Path,
    folder: Path,
    want: dict,
    flags: tuple[str, ...] = (),
) -> None:
    """Compile ``files`` in the staging folder ``staged``, record the library's SHA-256
    and layout, then rename it into place as ``folder`` (replacing a broken entry)."""
    try:
        for name, text in files.items():
            (staged / name).parent.mkdir(parents=True, exist_ok=True)
            (staged / name).write_text(text, encoding="utf-8")
        units = [
            "csim_driver.c",
            *(
                n
                for n in sorted(files)
                if n.endswith(".c")
                and n != "csim_driver.c"
                and Path(n).name != "fsmc_controller.c"  # included by its unit
            ),
        ]
        cmd = [
            cc,
            *CFLAGS,
            "-I",
            str(staged),
            *(str(staged / u) for u in units),
            "-o",
            str(staged / LIBRARY),
            "-lm",
            *flags,
        ]
        run_compiler(cmd, f"{cc}: compiling the C backend")
        sha = file_sha256(staged / LIBRARY)
        record = {"library": LIBRARY, "sha256": sha, "layout": want, "mac": entry_mac(sha, want)}
        (staged / ENTRY).write_text(
            json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8"
        )
        if os.path.lexists(folder):  # a broken entry: out of the way first
            stale = Path(tempfile.mkdtemp(dir=folder.parent, prefix=".stale-"))
            os.replace(folder, stale / "entry")
            shutil.rmtree(stale, ignore_errors=True)
        release(staged)
        try:
            os.replace(staged, folder)  # atomic: a half-built cache entry is never seen
        except OSError:
            if entry_problem(folder, want) is not None:  # not another process's good entry
                raise
    finally:
        release(staged)
        if staged.exists():
            shutil.rmtree(staged, ignore_errors=True)


_DBL = ctypes.POINTER(ctypes.c_double)
_INT = ctypes.POINTER(ctypes.c_int)


class SimParams(ctypes.Structure):
    """``fsim_params`` of ``templates/csim/driver.c.jinja``: the run-time parameters of a
    run (module docstring)."""

    _fields_ = [
        ("T", ctypes.c_double),
        ("speed_limit", ctypes.c_double),
        ("radius", ctypes.c_double),
        ("log_every", ctypes.c_longlong),
        ("n_robots", ctypes.c_int),
        ("n_followers", ctypes.c_int),
        ("variant", ctypes.c_int),
        ("adaptation", ctypes.c_int),
        ("psi_input", ctypes.c_int),
        ("reserved", ctypes.c_int),
        ("gains", ctypes.c_double * N_GAINS),
        ("centres", _DBL),
        ("widths", _DBL),
        ("leader", _INT),
        ("desired", _DBL),
        ("robot", _DBL),
        ("delay", _INT),
        ("leader_j", _INT),
        ("centres_ll", _DBL),
        ("widths_ll", _DBL),
    ]


def gains_of(cfg: ControllerConfig) -> tuple[float, ...]:
    """``fsim_params.gains``: lambda, kappa, eta, Gamma (two each), boundary, sigma, bound."""
    return (*cfg.lam, *cfg.kappa, *cfg.eta, *cfg.gamma, cfg.boundary, cfg.sigma, cfg.bound)


def _functions(lib: ctypes.CDLL) -> tuple:
    open_, steps, close = lib.formation_sim_open, lib.formation_sim_steps, lib.formation_sim_close
    open_.restype = ctypes.c_void_p
    open_.argtypes = [ctypes.POINTER(SimParams), _INT]
    steps.restype = ctypes.c_int
    steps.argtypes = [
        ctypes.c_void_p,
        ctypes.c_longlong,
        ctypes.c_longlong,
        _DBL,
        _DBL,
        ctypes.POINTER(_DBL),
        _DBL,
        ctypes.POINTER(ctypes.c_ubyte),
        ctypes.POINTER(ctypes.c_longlong),
        _INT,
        ctypes.POINTER(ctypes.c_double),
    ]
    close.restype = None
    close.argtypes = [ctypes.c_void_p]
    return open_, steps, close


def run(
    plan: RunPlan,
    rec: Recording,
    *,
    lib: ctypes.CDLL | None = None,
    plant_stop: Callable[[int], Ending | None] | None = None,
) -> Ending:
    """The plan's run in C, in chunks of periods; fills ``rec.store`` like the Python
    backend, polls ``rec`` for Ctrl-C between chunks (the problem ``"interrupted"`` with
    the log of the periods run) and returns how the run ended. ``lib`` is a library of
    :func:`library` with another plant (default: the plan's team plant), ``plant_stop``
    (given the periods the loop ran) that plant's own ending, which comes before the
    loop's codes."""
    scenario, variant = plan.scenario, plan.variant
    funcs: ControllerFunctions = plan.paper if plan.paper is not None else plan.models.lpsi
    if lib is None:
        lib = library(scenario, funcs, plan.team_plant(), plan.models.ll)
    open_, steps, close = _functions(lib)
    lay = plan.layout
    n_periods, every, P = plan.n_periods, plan.log_every, plan.robot_parameters
    buffers = [rec.store[n].T for n in LOG_NAMES]  # period-major, written in place
    if not all(b.flags.c_contiguous and b.dtype == np.float64 for b in buffers):
        raise FormationError("internal: the C backend needs period-major float64 log arrays")
    X = np.asfortranarray(plan.X0, dtype=float).copy(order="F")
    ref = np.array(scenario.leader.pose, dtype=float)
    cfg = plan.controller
    # every array the context points to stays alive in this frame until close
    keep = {
        "leader": np.array(lay.leader_index, dtype=np.intc),
        "desired": np.ascontiguousarray(scenario.desired(), dtype=float),
        "centres": np.ascontiguousarray(scenario.fuzzy.centre_array(), dtype=float),
        "widths": np.ascontiguousarray(scenario.fuzzy.width_array(), dtype=float),
        "robot": np.asfortranarray(P, dtype=float),
        "delay": np.array(
            [k if linked else -1 for k, linked in zip(lay.delays, lay.linked, strict=True)],
            dtype=np.intc,
        ),
        "leader_j": np.array(scenario.second_leader_indices(), dtype=np.intc),
        "centres_ll": np.ascontiguousarray(scenario.fuzzy_ll.centre_array(), dtype=float),
        "widths_ll": np.ascontiguousarray(scenario.fuzzy_ll.width_array(), dtype=float),
    }
    params = SimParams(
        T=scenario.controller_period,
        speed_limit=math.inf if scenario.speed_limit is None else float(scenario.speed_limit),
        radius=scenario.radius,
        log_every=every,
        n_robots=lay.n_robots,
        n_followers=lay.n_followers,
        variant=VARIANTS.index(variant),
        adaptation=ADAPTATION_LAWS.index(cfg.adaptation),
        psi_input=PSI_INPUTS.index(scenario.fuzzy.psi_input),
        gains=(ctypes.c_double * N_GAINS)(*gains_of(cfg)),
        **{
            name: keep[name].ctypes.data_as(_INT if keep[name].dtype == np.intc else _DBL)
            for name in keep
        },
    )
    streams = scenario.streams()
    ptrs = (_DBL * len(buffers))(*(b.ctypes.data_as(_DBL) for b in buffers))
    done, who, l_bad = ctypes.c_longlong(0), ctypes.c_int(-1), ctypes.c_double(0.0)
    opened = ctypes.c_int(0)
    ctx = open_(ctypes.byref(params), ctypes.byref(opened))
    if not ctx:
        raise FormationError(_sim_code(opened.value).error or "the C backend could not start")
    code, chunk = 0, 16
    x_ptr, ref_ptr = X.ctypes.data_as(_DBL), ref.ctypes.data_as(_DBL)
    try:
        while code == 0 and done.value < n_periods:
            k = min(chunk, n_periods - done.value)
            noise = streams.noise(done.value, k) if streams.noisy else None
            arrive = streams.arrivals(done.value, k).astype(np.ubyte) if streams.linked else None
            start = time.perf_counter()
            code = steps(
                ctx,
                done.value,
                k,
                x_ptr,
                ref_ptr,
                ptrs,
                None if noise is None else noise.ctypes.data_as(_DBL),
                None if arrive is None else arrive.ctypes.data_as(ctypes.POINTER(ctypes.c_ubyte)),
                ctypes.byref(done),
                ctypes.byref(who),
                ctypes.byref(l_bad),
            )
            seconds = time.perf_counter() - start
            if seconds < CHUNK_SECONDS / 2:  # aim at CHUNK_SECONDS per call
                chunk *= 2
            elif seconds > CHUNK_SECONDS and chunk > 1:
                chunk //= 2
            rec.update(done.value)
            if code == 0 and done.value < n_periods and rec.poll():
                return Ending(done.value, Problem(done.value, INTERRUPTED, None))
    finally:
        close(ctx)
    ended = None if plant_stop is None else plant_stop(done.value)
    if ended is not None:
        return ended
    sim = _sim_code(code)
    if sim.error is not None:
        raise FormationError(sim.error)
    if sim.stop in (CLOSE, SEEN_CLOSE):
        return Ending(done.value, Problem(done.value, sim.stop, who.value, l_bad.value))
    if sim.stop == SPEED:
        return Ending(done.value, Problem(done.value, SPEED, who.value, speed=l_bad.value))
    if sim.stop == SINGULAR:  # sin gamma_k of the state the controller refused, as team.py
        sg = ll_sin_gamma(X.reshape(-1, 1, order="F"), scenario)
        return Ending(
            done.value,
            Problem(done.value, SINGULAR, who.value, sin_gamma=float(sg[who.value, 0])),
        )
    if sim.stop == NONFINITE:
        return Ending(
            done.value, Problem(done.value, NONFINITE, who.value if who.value >= 0 else None)
        )
    if not np.all(np.isfinite(X)):
        return Ending(done.value, Problem(done.value, NONFINITE, None))
    return Ending(done.value)


def _sim_code(value: int) -> SimCode:
    """The :data:`~runtime.fsmc.codes.SIM_CODES` entry of a code the C loop returned."""
    sim = next((c for c in SIM_CODES if c.value == value), None)
    if sim is None:
        raise FormationError(f"the C backend's loop returned the unknown code {value}")
    return sim
