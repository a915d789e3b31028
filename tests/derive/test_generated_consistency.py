"""The generated functions of the real models: SymPy vs CasADi vs compiled C, double and float.

For every FunctionSpec of the paper, l-l and kinematic models
(:func:`derive.functions.function_specs` of the derived model), three
implementations are evaluated at the same inputs:

- **SymPy**: ``lambdify`` (NumPy) of the spec's outputs over its input symbols;
- **CasADi**: the checked-in ``generated/<m>/casadi/<name>.casadi``;
- **C**: the checked-in ``generated/<m>/c`` compiled into a shared object and
  called through the plain wrapper API of ``formation_<m>.h`` with ctypes
  (outputs column-major).

The float variant is generated once per module into a temporary folder
(``build_model_artifacts(..., real='float')``) and compiled with the float flags.

States are drawn by Hypothesis and include the near-singular and extreme
cases: the follower's castor 1.0001 r .. 1.1 r from a reference robot's
centre, bearings phi at (and 1e-12 .. 1e-3 from) multiples of pi/2, the two
reference robots of the l-l scheme nearly collinear with the castor (G close
to singular), rates up to |dq| = 1e3 (slipping), headings up to +-60 rad
(outside (-pi, pi]) and positions up to 5 m from the origin.

Tolerance. An entry b_e of an output O agrees with the reference a_e when

    |a_e - b_e| <= max(rtol * S, 4 E_e),    S = max(1, max |a|, max |b|) over O,

- ``S`` scales by the *output's* magnitude rather than entry by entry: the
  entries are sums of products (G's entries cross zero at phi = +-pi/2), so an
  entry near zero has no meaningful relative error. The floor 1 makes the
  comparison absolute below unit size (SI units). ``rtol`` is 1e-10 in double,
  1e-4 in float.
- ``E_e`` is a first-order running error bound (Wilkinson) of the entry's SymPy
  expression DAG, evaluated at the state (:class:`RunningError`): every
  operation adds ``u |result|`` (u = 2^-53 in double, 2^-24 in float), every sum
  ``u sum |terms|``, and the bounds propagate through products, powers, sin, cos
  and atan2 by their derivatives. A plain relative tolerance is not enough at
  the extreme states: F is a sum of rate products ~|dq|^2 / l that cancel to
  a much smaller value at large slipping rates (observed 3e-9 S in double),
  the differences p_i - p_k cancel for positions far from the origin, and
  G^-1 of the l-l scheme divides by e_i x e_j, which cancels near
  collinearity (observed 5e-6 S in double). E accounts for each of these from
  the expression itself; SymPy and CasADi evaluate the same DAG (CasADi only
  shares subexpressions), so each is within E and their difference within 2 E.
  A targeted Hypothesis search (400 states per function, maximising
  |a - b| / bound) reached 0.04 of the bound, in double and in float; the
  factor 4 covers evaluation orders that differ from the SymPy tree's.
- float is compared with the double CasADi function evaluated at the
  *float-rounded* inputs (the float code never sees the double inputs). Where
  ``4 E >= S`` float cannot resolve the output at all, it is skipped (the
  double comparison still covers it): in a sample of 200 states per function,
  l-l G^-1 in about half of them (within ~1e-6 rad of collinearity the
  condition exceeds 1/u), l-l formation_accel in 4 %, and single states of
  F, dpsi and d at the largest slipping rates.
- angles (psi, phi) are compared modulo 2 pi (the wrap may put one at -pi and
  the other at +pi) and must lie in [-pi, pi].

Exactly singular states (the castor exactly collinear with both reference
robots of the l-l scheme, |sin| < 1e-10) are excluded: G^-1 is infinite
there and every implementation returns inf/nan.

Further checks: formation_accel agrees with finite differences of l and psi
along an RK4 simulation of robot_dynamics (eq. 3); G_inv G = I; det G of the
generated formation_terms is Remark 4's closed form; every checked-in C
folder builds with strict warnings and passes its self-test, in double and
(generated) float.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from derive.function_spec import FunctionSpec
from derive.functions import function_specs
from derive.generate import build_model_artifacts
from derive.model_file import ModelSpec, load_model
from runtime.base.names import c_identifier
from runtime.base.paths import generated_dir
from runtime.ccode import compiler as c_build
from runtime.ccode.reals import model_flags, strict_flags

if TYPE_CHECKING:
    from conftest import Derivations

MODELS = ("paper", "l-l", "kinematic")


def paper_default(cases: Iterable[object]) -> list[object]:
    """``cases`` (model names or (model, function) pairs) with the paper model's in the
    default run and the other models' behind ``slow`` (``make bench``): the same
    checks, on l-l and kinematic, of C built in double and float."""
    out: list[object] = []
    for case in cases:
        values = case if isinstance(case, tuple) else (case,)
        out.append(case if values[0] == "paper" else pytest.param(*values, marks=pytest.mark.slow))
    return out


ANGLE_OUTPUTS = ("psi", "phi")
U = {"double": 2.0**-53, "float": 2.0**-24}
RTOL = {"double": 1e-10, "float": 1e-4}
ERROR_FACTOR = 4.0
DTYPE = {"double": np.float64, "float": np.float32}
CTYPE = {"double": ctypes.c_double, "float": ctypes.c_float}

HYPOTHESIS = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


# --- a running error bound of a SymPy expression ----------------------------------------


class RunningError:
    """First-order running error bound (Wilkinson) of SymPy expressions over given symbols.

    The expressions' DAG is flattened once into operations; :meth:`__call__` evaluates
    every node's value v and error bound e at a point, with unit roundoff u:

    - inputs exact (e = 0), non-integer constants e = u |v|;
    - sum of n terms: e = sum e_i + (n - 1) u sum |v_i|;
    - product of n factors: e = sum_i e_i prod_{j != i} |v_j| + (n - 1) u |v|;
    - power b^p (p rational): e = |p| |b|^(p-1) e_b + 3 u |v| (sqrt and a division);
    - sin, cos: e = |derivative| e_x + u |v|; atan2(y, x): (|x| e_y + |y| e_x) / (x^2 + y^2)
      + 2 u |v|.

    Any other node type raises, so a new kind of node in the specs is noticed here.
    """

    def __init__(self, exprs: Sequence[sp.Expr], symbols: Sequence[sp.Symbol]) -> None:
        position = {s: n for n, s in enumerate(symbols)}
        index: dict[sp.Basic, int] = {}
        self.ops: list[tuple[str, float, tuple[int, ...]]] = []

        def visit(node: sp.Basic) -> int:
            if node in index:
                return index[node]
            kids = tuple(visit(a) for a in node.args) if not node.is_Atom else ()
            if isinstance(node, sp.Symbol):
                op = ("input", float(position[node]), ())
            elif node.is_Number or node is sp.pi:
                op = ("const", float(node), ())
            elif isinstance(node, sp.Add):
                op = ("add", 0.0, kids)
            elif isinstance(node, sp.Mul):
                op = ("mul", 0.0, kids)
            elif isinstance(node, sp.Pow) and node.exp.is_Rational:
                op = ("pow", float(node.exp), kids[:1])
            elif isinstance(node, sp.sin | sp.cos | sp.atan2):
                op = (type(node).__name__, 0.0, kids)
            else:
                raise TypeError(f"no error model for {type(node).__name__}: {node}")
            self.ops.append(op)
            index[node] = len(self.ops) - 1
            return index[node]

        self.roots = [visit(sp.sympify(e)) for e in exprs]

    def __call__(self, x: Sequence[float], u: float) -> np.ndarray:
        """The error bounds of the expressions at ``x`` (inf/nan where undefined)."""
        v: list[float] = []
        e: list[float] = []
        for kind, p, kids in self.ops:
            if kind == "input":
                val, err = float(x[int(p)]), 0.0
            elif kind == "const":
                val, err = p, 0.0 if p.is_integer() else u * abs(p)
            elif kind == "add":
                val = math.fsum(v[k] for k in kids)
                err = sum(e[k] for k in kids) + (len(kids) - 1) * u * sum(abs(v[k]) for k in kids)
            elif kind == "mul":
                vals = [v[k] for k in kids]
                val = math.prod(vals)
                err = (len(kids) - 1) * u * abs(val)
                for n, k in enumerate(kids):
                    if e[k]:
                        err += e[k] * abs(math.prod(vals[:n] + vals[n + 1 :]))
            elif kind == "pow":
                b, eb = v[kids[0]], e[kids[0]]
                if b < 0 and not p.is_integer() or b == 0 and p < 0:
                    val, err = math.nan, math.nan
                else:
                    val = b**p
                    err = (abs(p) * abs(b) ** (p - 1) * eb if eb else 0.0) + 3 * u * abs(val)
            elif kind == "sin":
                a = v[kids[0]]
                val, err = math.sin(a), abs(math.cos(a)) * e[kids[0]] + u * abs(math.sin(a))
            elif kind == "cos":
                a = v[kids[0]]
                val, err = math.cos(a), abs(math.sin(a)) * e[kids[0]] + u * abs(math.cos(a))
            else:  # atan2
                y, xx = v[kids[0]], v[kids[1]]
                val = math.atan2(y, xx)
                den = xx * xx + y * y
                err = (abs(xx) * e[kids[0]] + abs(y) * e[kids[1]]) / den if den else math.inf
                err += 2 * u * abs(val)
            v.append(val)
            e.append(err)
        return np.array([e[r] for r in self.roots])


# --- the three implementations -----------------------------------------------------------


class CLibrary:
    """The plain C API of ``formation_<model>.h`` in a shared object, called with ctypes."""

    def __init__(self, so: Path, model: str, real: str) -> None:
        self.lib = ctypes.CDLL(str(so))
        self.prefix = f"formation_{c_identifier(model)}"
        self.real = real
        self._fns: dict[str, ctypes._CFuncPtr] = {}

    def __call__(self, spec: FunctionSpec, inputs: dict[str, np.ndarray]) -> list[np.ndarray]:
        dtype = DTYPE[self.real]
        ptr = ctypes.POINTER(CTYPE[self.real])
        fn = self._fns.get(spec.name)
        if fn is None:
            fn = getattr(self.lib, f"{self.prefix}_{spec.name}")
            fn.argtypes = [ptr] * (len(spec.inputs) + len(spec.outputs))
            fn.restype = ctypes.c_int
            self._fns[spec.name] = fn
        args = [np.ascontiguousarray(inputs[a.name], dtype=dtype) for a in spec.inputs]
        for a, arg in zip(args, spec.inputs, strict=True):
            assert a.shape == (arg.size,), arg.name
        outs = [np.full(o.shape[0] * o.shape[1], np.nan, dtype=dtype) for o in spec.outputs]
        rc = fn(*(a.ctypes.data_as(ptr) for a in (*args, *outs)))
        finite = all(np.all(np.isfinite(o)) for o in outs)
        # the wrapper's documented codes: 0 success, 2 an output is not finite (singular state)
        assert rc == (0 if finite else 2), f"{self.prefix}_{spec.name} returned {rc}"
        return [o.reshape(out.shape, order="F") for o, out in zip(outs, spec.outputs, strict=True)]


@dataclass
class Generated:
    """One model: its specs, and each spec as SymPy, CasADi, C double and C float."""

    name: str
    spec: ModelSpec
    specs: dict[str, FunctionSpec]
    lambdified: dict[str, Callable]
    casadi: dict[str, ca.Function]
    running_error: dict[str, RunningError]  # every output's entries, column-major
    c_double: CLibrary
    c_float: CLibrary
    float_dir: Path
    leaders: tuple[str, ...] = field(default=())

    def sympy(self, name: str, inputs: dict[str, np.ndarray]) -> list[np.ndarray]:
        x = stacked(self.specs[name], inputs)
        return [np.array(o, dtype=float) for o in self.lambdified[name](*x)]

    def ca(self, name: str, inputs: dict[str, np.ndarray]) -> list[np.ndarray]:
        spec = self.specs[name]
        res = self.casadi[name](*(np.asarray(inputs[a.name], float) for a in spec.inputs))
        res = res if isinstance(res, tuple | list) else [res]
        return [
            np.array(r, dtype=float).reshape(o.shape)
            for r, o in zip(res, spec.outputs, strict=True)
        ]

    def error_bound(self, name: str, inputs: dict[str, np.ndarray], real: str) -> list[np.ndarray]:
        """E per output (shaped like it): the running error bound at ``inputs``."""
        spec = self.specs[name]
        bounds = self.running_error[name](stacked(spec, inputs), U[real])
        sizes = np.cumsum([0, *(o.shape[0] * o.shape[1] for o in spec.outputs)])
        return [
            bounds[a:b].reshape(o.shape, order="F")
            for a, b, o in zip(sizes[:-1], sizes[1:], spec.outputs, strict=True)
        ]


def stacked(spec: FunctionSpec, inputs: dict[str, np.ndarray]) -> np.ndarray:
    return np.concatenate([np.asarray(inputs[a.name], float).reshape(-1) for a in spec.inputs])


class Models:
    """The models under test, each built on first use (derived once per module)."""

    def __init__(self, tmp: Path, derivations: Derivations) -> None:
        self.tmp = tmp
        self.derivations = derivations
        self._built: dict[str, Generated] = {}

    def __getitem__(self, name: str) -> Generated:
        if name not in self._built:
            self._built[name] = self._build(name)
        return self._built[name]

    def _build(self, name: str) -> Generated:
        model = self.derivations.model(name)
        spec = model.spec
        specs = {s.name: s for s in function_specs(model, self.derivations.remark4(name))}
        lambdified, running_error = {}, {}
        for n, s in specs.items():
            symbols = [x for a in s.inputs for x in a.symbols]
            lambdified[n] = sp.lambdify(symbols, [o.expr for o in s.outputs], modules="numpy")
            running_error[n] = RunningError([e for o in s.outputs for e in o.expr.T], symbols)
        casadi_dir = generated_dir(name) / "casadi"
        functions = {n: ca.Function.load(str(casadi_dir / f"{n}.casadi")) for n in specs}
        build = self.tmp / name
        so_double = c_build.compile_shared(
            generated_dir(name) / "c", build / "double" / "libformation.so", real="double"
        )
        float_dir = build / "generated-float"
        build_model_artifacts(spec, float_dir, real="float", compile_c=False)
        so_float = c_build.compile_shared(
            float_dir / "c", build / "float" / "libformation.so", real="float"
        )
        return Generated(
            name=name,
            spec=spec,
            specs=specs,
            lambdified=lambdified,
            casadi=functions,
            running_error=running_error,
            c_double=CLibrary(so_double, name, "double"),
            c_float=CLibrary(so_float, name, "float"),
            float_dir=float_dir,
            leaders=tuple(m.label for m in model.leaders),
        )


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory, derivations: Derivations) -> Models:
    return Models(tmp_path_factory.mktemp("generated-consistency"), derivations)


# --- states, near-singular ones included -------------------------------------------------

TINY = st.sampled_from([0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3])
COLLINEAR_OFFSET = st.sampled_from([1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3])


def _near_quarter_turn(kmax: int) -> st.SearchStrategy[float]:
    return st.builds(lambda k, eps: k * math.pi / 2 + eps, st.integers(-kmax, kmax), TINY)


ANGLES = st.one_of(
    st.floats(-math.pi, math.pi),
    st.floats(-60.0, 60.0),  # headings outside (-pi, pi]
    _near_quarter_turn(38),  # multiples of pi/2 up to +-60 rad, and just off them
)
BEARINGS = st.one_of(st.floats(-math.pi, math.pi), _near_quarter_turn(4))
SEPARATION = st.one_of(st.floats(1.0001, 1.1), st.floats(1.1, 60.0))  # l / r
RADIUS = st.one_of(st.just(0.05), st.floats(0.01, 0.5))


def _vec(lo: float, hi: float, n: int) -> st.SearchStrategy[list[float]]:
    return st.lists(st.floats(lo, hi), min_size=n, max_size=n)


@st.composite
def scenes(draw: st.DrawFn, leaders: Sequence[str]) -> dict[str, np.ndarray]:
    """Poses, rates, inputs and uncertainties of the follower k and its reference robots.

    The follower's castor ``c_k = p_k + r [cos, sin](theta_k)`` is placed first; each
    reference robot m sits at ``c_k - l_m [cos, sin](theta_k + phi_m)``, so ``l_m`` and the
    bearing ``phi_m`` of the castor seen from m (in k's frame) are drawn directly.
    """
    r = draw(RADIUS)
    th_k = draw(ANGLES)
    p_k = np.array(draw(_vec(-5.0, 5.0, 2)))
    c_k = p_k + r * np.array([math.cos(th_k), math.sin(th_k)])
    v: dict[str, np.ndarray] = {"r": np.array([r]), "q_k": np.array([*p_k, th_k])}
    phis: list[float] = []
    for m in leaders:
        l_m = r * draw(SEPARATION)
        if phis and draw(st.booleans()):  # nearly collinear with the first: G near singular
            phi = phis[0] + draw(st.sampled_from([0.0, math.pi])) + draw(COLLINEAR_OFFSET)
        else:
            phi = draw(BEARINGS)
        phis.append(phi)
        p_m = c_k - l_m * np.array([math.cos(th_k + phi), math.sin(th_k + phi)])
        v[f"q_{m}"] = np.array([*p_m, draw(ANGLES)])
    if len(phis) == 2:  # exactly collinear (as drawn, and as rounded): G^-1 = inf
        e_i, e_j = v["q_i"][:2] - c_k, v["q_j"][:2] - c_k
        cross = e_i[0] * e_j[1] - e_i[1] * e_j[0]
        assume(abs(math.sin(phis[0] - phis[1])) > 1e-10)
        assume(abs(cross) > 1e-10 * np.linalg.norm(e_i) * np.linalg.norm(e_j))
    for m in (*leaders, "k"):
        scale = draw(st.sampled_from([2.0, 1e3]))
        v[f"dq_{m}"] = np.array(draw(_vec(-scale, scale, 3)))
        v[f"u_{m}"] = np.array(draw(_vec(-5.0, 5.0, 2)))
        v[f"Delta_{m}"] = np.array(draw(_vec(-0.5, 0.5, 2)))
        v[f"pi_{m}"] = np.array(draw(_vec(-5.0, 5.0, 3)))
    for key in ("q", "dq", "u", "Delta", "pi"):  # the single-robot plant: robot k
        v[key] = v[f"{key}_k"]
    return v


# --- comparison --------------------------------------------------------------------------


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def mismatch(
    out: str, want: np.ndarray, got: np.ndarray, real: str, bound_e: np.ndarray, scale: float
) -> str | None:
    """None if ``got`` agrees with ``want`` (see the module docstring), else a message."""
    diff = np.asarray(got, float) - np.asarray(want, float)
    if out in ANGLE_OUTPUTS:
        diff = wrap(diff)
    running = np.where(np.isfinite(bound_e), ERROR_FACTOR * np.asarray(bound_e, float), 0.0)
    bound = np.maximum(RTOL[real] * scale, running)
    bad = ~(np.abs(diff) <= bound)
    if not bad.any():
        return None
    return (
        f"{out} ({real}): |diff| {np.abs(diff)[bad]} > bound {bound[bad]} (S {scale:.3g})"
        f"\nwant {want.ravel()}\ngot  {got.ravel()}"
    )


def function_cases() -> list[tuple[str, str]]:
    cases = []
    for m in MODELS:
        spec = load_model(m)
        rate = "formation_accel" if spec.order == 2 else "formation_rate"
        plant = "robot_dynamics" if spec.order == 2 else "robot_kinematics"
        for f in sorted(
            ("G_inv", rate, "formation_terms", "relative_state", plant, "uncertainty_d")
        ):
            cases.append((m, f))
    return cases


CASES = function_cases()


@pytest.mark.parametrize("m", paper_default(MODELS))
def test_the_cases_cover_every_generated_function(models: Models, m: str) -> None:
    assert sorted(models[m].specs) == sorted(f for mm, f in CASES if mm == m)
    files = sorted(p.stem for p in (generated_dir(m) / "casadi").glob("*.casadi"))
    assert files == sorted(models[m].specs)


@pytest.mark.parametrize(("model", "function"), paper_default(CASES))
@HYPOTHESIS
@given(data=st.data())
def test_sympy_casadi_and_c_agree_in_double(
    models: Models, model: str, function: str, data: st.DataObject
) -> None:
    g = models[model]
    v = data.draw(scenes(g.leaders), label="state")
    spec = g.specs[function]
    a, b, c = g.sympy(function, v), g.ca(function, v), g.c_double(spec, v)
    bounds = g.error_bound(function, v, "double")
    problems = []
    for k, out in enumerate(spec.outputs):
        assert np.all(np.isfinite(b[k])), f"{out.name} not finite: {b[k]}"
        scale = max(1.0, *(float(np.abs(z[k]).max()) for z in (a, b, c)))
        for what, want, got in (("SymPy/CasADi", a, b), ("SymPy/C", a, c), ("CasADi/C", b, c)):
            msg = mismatch(out.name, want[k], got[k], "double", bounds[k], scale)
            if msg:
                problems.append(f"{what} {msg}")
        if out.name in ANGLE_OUTPUTS:
            for z in (a, b, c):
                assert -np.pi <= float(z[k][0, 0]) <= np.pi, f"{out.name} = {z[k]} not wrapped"
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize(("model", "function"), paper_default(CASES))
@HYPOTHESIS
@given(data=st.data())
def test_float_c_agrees_with_double_to_float_precision(
    models: Models, model: str, function: str, data: st.DataObject
) -> None:
    g = models[model]
    v = data.draw(scenes(g.leaders), label="state")
    spec = g.specs[function]
    # the float code sees float inputs: the reference is evaluated at the same rounded values
    vf = {a.name: np.asarray(v[a.name], np.float32).astype(float) for a in spec.inputs}
    want, got = g.ca(function, vf), g.c_float(spec, vf)
    bounds = g.error_bound(function, vf, "float")
    problems = []
    for k, out in enumerate(spec.outputs):
        scale = max(1.0, float(np.abs(want[k]).max()))
        if not np.all(ERROR_FACTOR * bounds[k] < scale):  # also when E or want is inf/nan
            continue  # float cannot resolve this output here (see the module docstring)
        assert np.all(np.isfinite(got[k])), f"{out.name} not finite in float: {got[k]}"
        msg = mismatch(out.name, want[k], got[k], "float", bounds[k], scale)
        if msg:
            problems.append(msg)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("model", paper_default(["paper", "kinematic"]))
def test_psi_and_phi_lie_in_the_documented_half_open_range(models: Models, model: str) -> None:
    """Leader and follower in column, both heading theta = pi (west), 1 m apart.

    atan2 gives -pi there (a rounding of pi); the generated code (not the SymPy
    definition, whose lambdify is plain atan2) maps it to pi as documented.
    """
    g = models[model]
    r = 0.05
    v = {
        "q_i": np.array([-1.0, 0.0, np.pi]),
        "q_k": np.array([r, 0.0, np.pi]),
        "dq_i": np.zeros(3),
        "dq_k": np.zeros(3),
        "r": np.array([r]),
    }
    spec = g.specs["relative_state"]
    for out in g.ca("relative_state", v), g.c_double(spec, v):
        for k, o in enumerate(spec.outputs):
            if o.name in ANGLE_OUTPUTS:
                assert -np.pi < out[k].item() <= np.pi, f"{o.name} = {out[k].item()!r}"


def test_the_comparison_catches_small_errors_and_wraps_angles() -> None:
    want = np.array([[0.3, -2.0], [1e-9, 4.0]])
    tiny = np.full((2, 2), 1e-15)
    assert mismatch("G", want, want * (1 + 1e-12), "double", tiny, 4.0) is None
    assert mismatch("G", want, want + [[0, 0], [1e-9, 0]], "double", tiny, 4.0) is not None
    assert mismatch("G", want, want + [[0, 0], [1e-9, 0]], "double", tiny * 1e6, 4.0) is None
    assert mismatch("G", want, want * (1 + 3e-5), "float", tiny, 4.0) is None
    assert mismatch("G", want, want * (1 + 1e-3), "float", tiny, 4.0) is not None
    one = np.array([[0.0]])
    assert mismatch("psi", np.array([[np.pi]]), np.array([[-np.pi]]), "double", one, 1) is None
    assert mismatch("l", np.array([[np.pi]]), np.array([[-np.pi]]), "double", one, 1) is not None


def test_running_error_bound_of_a_cancellation() -> None:
    """(x + 1) - x: exact value 1, the bound is a few u |x| -- the size of the terms."""
    x = sp.Symbol("x")
    expr = sp.Add(x + 1, -x, evaluate=False)
    (bound,) = RunningError([expr, sp.sqrt(x) * sp.sin(x)], [x])([1e8], 2.0**-53)[:1]
    assert 1e8 * 2.0**-53 <= bound <= 5e8 * 2.0**-53
    with pytest.raises(TypeError, match="no error model for exp"):
        RunningError([sp.exp(x)], [x])


# --- G_inv G = I and Remark 4's det G ----------------------------------------------------


def _G(g: Generated, v: dict[str, np.ndarray], impl: str) -> tuple[np.ndarray, np.ndarray]:
    terms, inv = g.specs["formation_terms"], g.specs["G_inv"]
    if impl == "casadi":
        return g.ca("formation_terms", v)[0], g.ca("G_inv", v)[0]
    lib = g.c_double if impl == "c-double" else g.c_float
    return lib(terms, v)[0].astype(float), lib(inv, v)[0].astype(float)


@pytest.mark.parametrize("model", paper_default(MODELS))
@HYPOTHESIS
@given(data=st.data())
def test_G_inv_times_G_is_identity(models: Models, model: str, data: st.DataObject) -> None:
    """G_inv (closed form, Remark 4) times G (formation_terms) is I: CasADi, C double, C float.

    G and G_inv are computed separately, within E_G and E_Ginv of the exact values
    (running error bounds, as above), so entrywise
    ``|G_inv G - I| <= 4 (E_Ginv |G| + |G_inv| E_G) + 2 u_double |G_inv| |G|``
    (the last term for the product here). A targeted Hypothesis search (400 states per
    model) reached 0.03 of this bound. Float is skipped where the bound reaches 1.
    """
    g = models[model]
    v = data.draw(scenes(g.leaders), label="state")
    for impl, real in (("casadi", "double"), ("c-double", "double"), ("c-float", "float")):
        w = (
            v
            if real == "double"
            else {k: np.asarray(x, np.float32).astype(float) for k, x in v.items()}
        )
        G, G_inv = _G(g, w, impl)
        e_G = g.error_bound("formation_terms", w, real)[0]
        e_inv = g.error_bound("G_inv", w, real)[0]
        bound = ERROR_FACTOR * (e_inv @ np.abs(G) + np.abs(G_inv) @ e_G) + 2 * U["double"] * np.abs(
            G_inv
        ) @ np.abs(G)
        if real == "float" and not np.all(bound < 1):
            continue
        err = np.abs(G_inv @ G - np.eye(2))
        assert np.all(err <= bound), f"{impl}: |G_inv G - I| = {err} > {bound}"


def _random_states(g: Generated, n: int, seed: int) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        r = rng.uniform(0.02, 0.3)
        v = {"r": np.array([r])}
        for m in (*g.leaders, "k"):
            v[f"q_{m}"] = np.array([*rng.uniform(-2, 2, 2), rng.uniform(-20, 20)])
            v[f"dq_{m}"] = rng.normal(size=3) * 10
            v[f"pi_{m}"] = rng.normal(size=3)
        states.append(v)
    return states


@pytest.mark.parametrize("model", paper_default(MODELS))
def test_det_G_is_remark_4s_closed_form(models: Models, model: str) -> None:
    """det G of the generated formation_terms equals r/l (l-psi) or r (e_i x e_j)/(l_i l_j) (l-l).

    e_m = p_m - (p_k + r [cos, sin](theta_k)) computed here, from the poses. The 2x2
    determinant cancels when the l-l castor is nearly collinear: the error is relative
    to |G11 G22| + |G12 G21| (observed <= 1e-15 of it in double, 4e-7 in float, at
    200 seeded states: positions uniform in +-2 m, headings in +-20 rad, r 0.02-0.3 m).
    """
    g = models[model]
    for v in _random_states(g, 200, seed=4):
        for impl, real in (("casadi", "double"), ("c-double", "double"), ("c-float", "float")):
            w = (
                v
                if real == "double"
                else {k: np.asarray(x, np.float32).astype(float) for k, x in v.items()}
            )
            r, th_k = w["r"][0], w["q_k"][2]
            castor = w["q_k"][:2] + r * np.array([np.cos(th_k), np.sin(th_k)])
            e = {m: w[f"q_{m}"][:2] - castor for m in g.leaders}
            if g.spec.scheme == "l-psi":
                closed = r / np.linalg.norm(e["i"])
            else:
                cross = e["i"][0] * e["j"][1] - e["i"][1] * e["j"][0]
                closed = r * cross / (np.linalg.norm(e["i"]) * np.linalg.norm(e["j"]))
            G = _G(g, w, impl)[0]
            det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
            size = abs(G[0, 0] * G[1, 1]) + abs(G[0, 1] * G[1, 0])
            tol = {"double": 1e-13, "float": 1e-5}[real] * size  # 25-100x the observed
            assert abs(det - closed) <= tol, f"{impl}: det G {det!r} vs closed form {closed!r}"


# --- formation_accel against a simulation of two (three) robots under eq. (3) ----------

DT = 1e-3  # RK4 step (s)
STEPS_PER_H = 10
H = DT * STEPS_PER_H  # finite-difference step (s)
CHECK_STEPS = (300, 450, 600, 750, 900)
N_STEPS = 1000
# 8th-order central differences on 9 points (offsets -4..4)
W1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
W2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
SIM_RTOL = 1e-6


class Smooth:
    """``c + sum_m a_m sin(w_m t + phase_m)`` per component, seeded; shape (dim,)."""

    def __init__(self, rng: np.random.Generator, dim: int, amplitude: float) -> None:
        self.a = rng.uniform(-amplitude, amplitude, (dim, 3))
        self.w = rng.uniform(0.5, 3.0, (dim, 3))
        self.phase = rng.uniform(-np.pi, np.pi, (dim, 3))
        self.c = rng.uniform(-amplitude, amplitude, dim) / 2

    def __call__(self, t: float) -> np.ndarray:
        return (self.a * np.sin(self.w * t + self.phase)).sum(axis=1) + self.c


def _outputs(poses: dict[str, np.ndarray], r: float, scheme: str) -> np.ndarray:
    """T over time from poses (N, 3): [l, psi] (eq. 4-6, psi unwrapped) or [l_ik, l_jk]."""
    k = poses["k"]
    castor = k[:, :2] + r * np.stack([np.cos(k[:, 2]), np.sin(k[:, 2])], axis=1)
    if scheme == "l-l":
        return np.stack([np.linalg.norm(poses[m][:, :2] - castor, axis=1) for m in "ij"], 1)
    i = poses["i"]
    rel = castor - i[:, :2]  # leader centre -> follower castor
    h = np.stack([np.cos(i[:, 2]), np.sin(i[:, 2])], axis=1)
    psi = np.arctan2(h[:, 0] * rel[:, 1] - h[:, 1] * rel[:, 0], (h * rel).sum(axis=1))
    return np.stack([np.linalg.norm(rel, axis=1), np.unwrap(psi)], axis=1)


@pytest.mark.parametrize("model", paper_default(MODELS))
def test_formation_rate_matches_a_simulation_of_the_generated_plant(
    models: Models, model: str
) -> None:
    """formation_accel (formation_rate for order 1) vs finite differences of a simulation.

    The robots are integrated with a fixed-step RK4 (dt = 1e-3 s) of the generated
    robot_dynamics (eq. 3; robot_kinematics for order 1, itself checked against eq. (3)
    below), with smooth inputs u(t), disturbances pi(t), constant Delta and slipping
    initial rates. l and psi are computed here from the poses and differentiated with
    8th-order central differences (h = 1e-2 s, on the RK4 grid). Error budget: RK4's
    global error is dt^4 E(t) with E smooth, so its second difference is ~dt^4 E'' ~
    1e-12; round-off in the states (~1e-15) is amplified by sum|W2| / h^2 = 6e4 to
    ~1e-10; the stencil's truncation h^8 T^(10) / 3150 is ~1e-15 for frequencies
    <= 3 rad/s. Observed <= 9e-12 relative to the signal (the largest |T''| per row over
    the checked instants); we accept 1e-6 (to stay independent of the seed and the
    trajectory), and a wrong term gives ~1e-1.
    """
    g = models[model]
    order = g.spec.order
    plant = g.casadi["robot_dynamics" if order == 2 else "robot_kinematics"]
    labels = (*g.leaders, "k")
    n = len(labels)
    rng = np.random.default_rng(3)
    r = 0.05
    poses0 = {"i": (0.3, 0.2, 0.4), "j": (0.6, -0.7, -0.5), "k": (-0.6, -0.4, 1.2)}
    u = [Smooth(rng, 2, 1.0) for _ in labels]
    pi = [Smooth(rng, 3, 0.5) for _ in labels]
    delta = rng.uniform(-0.15, 0.15, (2, n))
    plant_n = plant.map(n)

    def inputs(t: float) -> tuple[np.ndarray, np.ndarray]:
        return (np.stack([f(t) for f in u], axis=1), np.stack([f(t) for f in pi], axis=1))

    def rhs(t: float, s: np.ndarray) -> np.ndarray:  # s: (6, n) or (3, n)
        ut, pit = inputs(t)
        if order == 2:
            qdot, ddq = plant_n(s[:3], s[3:], ut, delta, pit)
            return np.vstack([np.array(qdot), np.array(ddq)])
        return np.array(plant_n(s, ut, delta, pit))

    q0 = np.array([poses0[m] for m in labels]).T
    s = np.vstack([q0, rng.uniform(-0.5, 0.5, (3, n))]) if order == 2 else q0
    traj = [s]
    for step in range(N_STEPS):
        t = step * DT
        k1 = rhs(t, s)
        k2 = rhs(t + DT / 2, s + DT / 2 * k1)
        k3 = rhs(t + DT / 2, s + DT / 2 * k2)
        k4 = rhs(t + DT, s + DT * k3)
        s = s + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        traj.append(s)
    traj = np.array(traj)  # (N + 1, 6 or 3, n)
    T = _outputs({m: traj[:, :3, c] for c, m in enumerate(labels)}, r, g.spec.scheme)
    assert T[:, 0].min() > 0.3 and (g.spec.scheme == "l-psi" or T[:, 1].min() > 0.3)

    rate = g.casadi["formation_accel" if order == 2 else "formation_rate"]
    weights = W2 / H**2 if order == 2 else W1 / H
    numeric, generated = [], []
    for step in CHECK_STEPS:
        idx = step + STEPS_PER_H * np.arange(-4, 5)
        numeric.append(weights @ T[idx])
        st_ = traj[step]
        ut, pit = inputs(step * DT)
        args = {}
        for c, m in enumerate(labels):
            args[f"q_{m}"] = st_[:3, c]
            if order == 2:
                args[f"dq_{m}"] = st_[3:, c]
            args[f"u_{m}"], args[f"Delta_{m}"], args[f"pi_{m}"] = ut[:, c], delta[:, c], pit[:, c]
        args["r"] = r
        generated.append(np.array(rate(**args)[rate.name_out(0)]).ravel())
    numeric, generated = np.array(numeric), np.array(generated)
    scale = np.abs(numeric).max(axis=0)
    assert scale.min() > 0.05, f"no signal to compare: {scale}"
    err = np.abs(numeric - generated).max(axis=0) / scale
    assert err.max() < SIM_RTOL, f"relative error per row {err}"


@pytest.mark.parametrize("model", paper_default(MODELS))
def test_generated_plant_is_eq_3(models: Models, model: str) -> None:
    """robot_dynamics / robot_kinematics equal eq. (3) / eq. (1) written out here."""
    g = models[model]
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, dq, u = rng.normal(size=3) * 5, rng.normal(size=3) * 5, rng.normal(size=2)
        delta, pi = rng.uniform(-0.5, 0.5, 2), rng.normal(size=3)
        B = np.array([[np.cos(q[2]), 0.0], [np.sin(q[2]), 0.0], [0.0, 1.0]])
        forced = B @ ((1 + delta) * u) + pi
        if g.spec.order == 2:
            qdot, ddq = g.casadi["robot_dynamics"](q, dq, u, delta, pi)
            want = np.array([-dq[1] * dq[2], dq[0] * dq[2], 0.0]) + forced
            np.testing.assert_allclose(np.array(qdot).ravel(), dq, rtol=0, atol=0)
            np.testing.assert_allclose(np.array(ddq).ravel(), want, rtol=1e-14, atol=1e-13)
        else:
            qdot = g.casadi["robot_kinematics"](q, u, delta, pi)
            np.testing.assert_allclose(np.array(qdot).ravel(), forced, rtol=1e-14, atol=1e-14)


# --- the checked-in C builds with strict warnings; the float variant too -----------------


def test_model_flags_are_casadis() -> None:
    assert model_flags("double") == ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
    assert model_flags("float")[5:] == ["-Wdouble-promotion", "-Wfloat-conversion"]
    assert (
        strict_flags("double")
        == strict_flags("float")
        == [*model_flags("double"), "-Wdouble-promotion", "-Wconversion", "-Wvla"]
    )


@pytest.mark.parametrize("model", paper_default(MODELS))
def test_checked_in_c_builds_strictly_and_passes_its_selftest(model: str, tmp_path: Path) -> None:
    result = c_build.compile_and_run_selftest(
        generated_dir(model) / "c", real="double", build_dir=tmp_path
    )
    assert result.executable.is_file()


@pytest.mark.parametrize("model", paper_default(MODELS))
def test_float_variant_builds_with_double_promotion_warnings_and_passes(
    models: Models, model: str, tmp_path: Path
) -> None:
    float_dir = models[model].float_dir
    header = (float_dir / "c" / f"formation_{c_identifier(model)}.h").read_text()
    assert "typedef float formation_real;" in header
    result = c_build.compile_and_run_selftest(float_dir / "c", real="float", build_dir=tmp_path)
    assert result.executable.is_file()
