"""Code-generation machinery on toy FunctionSpecs: determinism, C builds, ctypes, manifest.

The toy model has a rotation matrix, an atan2 bearing with a sqrt norm, and a
2x3 matrix with a structural zero, integer powers of signed differences and
subexpressions shared between outputs -- enough to exercise every path of
derive/codegen and runtime/ccode/compiler without the formation model itself.
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from derive.codegen import artifacts as artifacts_module
from derive.codegen.artifacts import write_artifacts
from derive.codegen.functions import build_functions
from derive.codegen.manifest import sha256_hex
from derive.function_spec import Arg, FunctionSpec, Output
from runtime.base.errors import FormationError
from runtime.base.names import SpecError, c_identifier
from runtime.ccode import compiler as c_build
from runtime.ccode.c_polish import c_real_literal, make_float, silence_unused_parameters
from runtime.ccode.reals import model_flags

MODEL = "toy-ll"
PREFIX = "formation_toy_ll"
SOURCE_TEXT = "# toy model file\nname = 'toy-ll'\n"
TOL = {"double": dict(rtol=1e-12, atol=1e-12), "float": dict(rtol=1e-5, atol=1e-5)}

th = sp.Symbol("theta")
x, y = sp.symbols("x y")
xl, yl, tl, xf, yf, tf = sp.symbols("x_l y_l theta_l x_f y_f theta_f")


def toy_specs() -> list[FunctionSpec]:
    dx, dy = xf - xl, yf - yl
    d2 = dx**2 + dy**2
    rot = sp.Matrix([[sp.cos(th), -sp.sin(th)], [sp.sin(th), sp.cos(th)]])
    t = sp.Matrix(
        [
            [sp.cos(tl) * dx + sp.sin(tl) * dy, 0, sp.atan2(sp.sin(tf - tl), sp.cos(tf - tl))],
            [dx**3 - dy**-2 / (1 + d2), sp.sqrt(d2) ** 3, sp.exp(-d2) * sp.Abs(dx)],
        ]
    )
    return [
        FunctionSpec(
            "rotation",
            (Arg("theta", (th,), "heading angle theta (eq. 1)"),),
            (Output("R", rot, "rotation matrix R(theta) (eq. 2)"),),
            "Rotation of the robot frame (eq. 2).",
        ),
        FunctionSpec(
            "polar",
            (Arg("p", (x, y), "relative position [x, y]"),),
            (
                Output("l", sp.Matrix([sp.sqrt(x**2 + y**2)]), "distance l (eq. 5)"),
                Output("psi", sp.Matrix([sp.atan2(y, x)]), "bearing psi (eq. 5) | radians"),
            ),
            "Distance and bearing of the follower (eq. 5).",
        ),
        FunctionSpec(
            "relative",
            (
                Arg("q_l", (xl, yl, tl), "leader pose (eq. 3)"),
                Arg("q_f", (xf, yf, tf), "follower pose (eq. 3)"),
            ),
            (
                Output("T", t, "a 2x3 test matrix with a structural zero"),
                Output("d", sp.Matrix([sp.sqrt(d2), d2]), "distance and its square"),
            ),
            "Relative terms sharing subexpressions between outputs (eq. 7).",
        ),
    ]


def toy_points() -> dict[str, list[dict[str, list[float]]]]:
    return {
        "rotation": [{"theta": [0.3]}, {"theta": [-2.5]}, {"theta": [3.0]}],
        "polar": [{"p": [1.0, 2.0]}, {"p": [-0.5, 0.25]}, {"p": [-1.5, -0.1]}],
        "relative": [
            {"q_l": [0.0, 0.0, 0.1], "q_f": [-1.0, 0.5, 0.3]},
            {"q_l": [1.0, -2.0, -3.0], "q_f": [-0.7, -1.5, 3.0]},
        ],
    }


def generate(out_dir: Path, real: str) -> Path:
    specs = toy_specs()
    return write_artifacts(
        specs,
        build_functions(specs),
        out_dir,
        model_name=MODEL,
        model_source_text=SOURCE_TEXT,
        test_points=toy_points(),
        real=real,
        model_source="tests/toy.toml",
    )


def tree_bytes(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module", params=["double", "float"])
def generated(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate(tmp_path_factory.mktemp(request.param) / MODEL, request.param)


def real_of(folder: Path) -> str:
    return json.loads((folder / "manifest.json").read_text())["real"]


needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not on PATH")


# -- CasADi Functions ----------------------------------------------------------------


def test_build_functions_names_and_values() -> None:
    specs = toy_specs()
    functions = build_functions(specs)
    assert list(functions) == ["rotation", "polar", "relative"]
    rel = functions["relative"]
    assert rel.name_in() == ["q_l", "q_f"] and rel.name_out() == ["T", "d"]
    assert rel.size_out(0) == (2, 3) and rel.sparsity_out(0).is_dense()
    ql, qf = np.array([1.0, -2.0, -3.0]), np.array([-0.7, -1.5, 3.0])
    got = rel(q_l=ql, q_f=qf)
    ref = sp.lambdify((xl, yl, tl, xf, yf, tf), specs[2].outputs[0].expr)(*ql, *qf)
    np.testing.assert_allclose(np.array(got["T"]), ref, rtol=1e-14)


def test_shared_subexpressions_are_computed_once() -> None:
    import casadi as ca

    rel = build_functions(toy_specs())["relative"]
    ops = [rel.instruction_id(k) for k in range(rel.n_instructions())]
    assert ops.count(ca.OP_EXP) == 1
    assert ops.count(ca.OP_SQRT) == 1  # sqrt(d2) is shared by T[1,1] and d[0]


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda s: [s[0], s[0]], "duplicate function name 'rotation'"),
        (lambda s: [FunctionSpec("2bad", s[0].inputs, s[0].outputs, "")], "not a C identifier"),
        (lambda s: [FunctionSpec("int", s[0].inputs, s[0].outputs, "")], "reserved"),
        (
            lambda s: [FunctionSpec("f", s[0].inputs, (Output("theta", sp.Matrix([th]), ""),), "")],
            "function 'f': 'theta' names both an input and an output",
        ),
        (
            lambda s: [FunctionSpec("f", s[0].inputs, (Output("o", sp.Matrix([th + x]), ""),), "")],
            "undeclared symbols x",
        ),
        (lambda s: [FunctionSpec("f", (), s[0].outputs, "")], "at least one input"),
    ],
)
def test_invalid_specs_raise(mutate: object, message: str) -> None:
    with pytest.raises(SpecError, match=re.escape(message)):
        build_functions(mutate(toy_specs()))  # type: ignore[operator]


def test_c_identifier() -> None:
    assert c_identifier("l-l") == "l_l"
    assert c_identifier("paper") == "paper"
    assert c_identifier("3 robots") == "m_3_robots"


# -- generated folder ------------------------------------------------------------------


@pytest.mark.parametrize("real", ["double", "float"])
def test_output_is_byte_identical_across_runs(tmp_path: Path, real: str) -> None:
    first = tree_bytes(generate(tmp_path / "a" / MODEL, real))
    second = tree_bytes(generate(tmp_path / "b" / MODEL, real))
    assert first == second
    # regenerating in place gives the same bytes too
    assert tree_bytes(generate(tmp_path / "a" / MODEL, real)) == first


@pytest.mark.slow
def test_output_is_identical_across_processes(tmp_path: Path) -> None:
    """Other hash seeds (set iteration order in SymPy) give the same bytes."""
    script = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from pathlib import Path; import test_codegen_machinery as t;"
        "t.generate(Path(sys.argv[2]), 'float')"
    )
    trees = []
    for seed in ("0", "12345"):
        out = tmp_path / seed / MODEL
        env = {**os.environ, "PYTHONHASHSEED": seed}
        subprocess.run(
            [sys.executable, "-c", script, str(Path(__file__).parent), str(out)],
            check=True,
            env=env,
            cwd=Path(__file__).parents[2],
        )
        trees.append(tree_bytes(out))
    assert trees[0] == trees[1]
    assert trees[0] == tree_bytes(generate(tmp_path / "here" / MODEL, "float"))


def test_layout(generated: Path) -> None:
    assert sorted(tree_bytes(generated)) == [
        "API.md",
        "c/CMakeLists.txt",
        "c/Makefile",
        f"c/{PREFIX}.c",
        f"c/{PREFIX}.h",
        f"c/{PREFIX}_casadi.c",
        f"c/{PREFIX}_casadi.h",
        "c/selftest.c",
        "casadi/polar.casadi",
        "casadi/relative.casadi",
        "casadi/rotation.casadi",
        "manifest.json",
    ]


def test_every_text_file_has_a_banner(generated: Path) -> None:
    template_of = {
        f"c/{PREFIX}.h": "templates/derive/formation_MODEL.h.jinja",
        f"c/{PREFIX}.c": "templates/derive/formation_MODEL.c.jinja",
        "c/selftest.c": "templates/derive/selftest.c.jinja",
        "c/Makefile": "templates/derive/Makefile.jinja",
        "c/CMakeLists.txt": "templates/derive/CMakeLists.txt.jinja",
        "API.md": "templates/derive/API.md.jinja",
        f"c/{PREFIX}_casadi.c": "casadi.CodeGenerator",
        f"c/{PREFIX}_casadi.h": "casadi.CodeGenerator",
    }
    for name, tool in template_of.items():
        head = "\n".join((generated / name).read_text().splitlines()[:4])
        assert head.startswith(("/* generated by", "# generated by", "<!-- generated by")), name
        assert f"model '{MODEL}' (tests/toy.toml)" in head, name
        assert tool in head, name
        assert "DO NOT EDIT BY HAND" in head, name
    notice = json.loads((generated / "manifest.json").read_text())["_generated"]
    assert "DO NOT EDIT BY HAND" in notice and MODEL in notice


def test_manifest(generated: Path) -> None:
    text = (generated / "manifest.json").read_text()
    manifest = json.loads(text)
    assert text.endswith("}\n")
    assert text == json.dumps(manifest, sort_keys=True, indent=2, ensure_ascii=False) + "\n"
    assert manifest["model"] == {"name": MODEL, "source_sha256": sha256_hex(SOURCE_TEXT)}
    assert set(manifest["tools"]) == {"casadi", "sympy", "jinja2", "python"}
    assert re.fullmatch(r"3\.\d+", manifest["tools"]["python"])
    files = {k: v for k, v in tree_bytes(generated).items() if k != "manifest.json"}
    assert manifest["files"] == {k: sha256_hex(v) for k, v in files.items()}
    rel = manifest["functions"]["relative"]
    assert rel["inputs"] == [{"name": "q_l", "shape": [3, 1]}, {"name": "q_f", "shape": [3, 1]}]
    assert rel["outputs"] == [{"name": "T", "shape": [2, 3]}, {"name": "d", "shape": [2, 1]}]
    assert rel["c_function"] == f"{PREFIX}_relative"
    assert not re.search(r"20\d\d-\d\d-\d\d|timestamp|date", text)


def test_casadi_files_load_and_evaluate(generated: Path) -> None:
    import casadi as ca

    f = ca.Function.load(str(generated / "casadi" / "polar.casadi"))
    assert f.name_in() == ["p"] and f.name_out() == ["l", "psi"]
    out = f(p=[3.0, -4.0])
    assert float(out["l"]) == 5.0
    assert float(out["psi"]) == pytest.approx(np.arctan2(-4.0, 3.0), rel=1e-15)


def test_api_md_documents_every_function(generated: Path) -> None:
    text = (generated / "API.md").read_text()
    for spec in toy_specs():
        assert f"## {spec.name}" in text
        assert spec.doc in text
        for a in spec.inputs:
            assert f"| `{a.name}` | {a.size} |" in text
        for o in spec.outputs:
            assert f"| `{o.name}` | {o.shape[0]}x{o.shape[1]} |" in text
    assert "bearing psi (eq. 5) \\| radians" in text  # table cells are escaped
    assert f"int {PREFIX}_relative(const formation_real q_l[3]" in text


def test_header_api(generated: Path) -> None:
    header = (generated / "c" / f"{PREFIX}.h").read_text()
    assert (
        f"int {PREFIX}_relative(const formation_real q_l[3], const formation_real q_f[3], "
        "formation_real T[6], formation_real d[2]);"
    ) in header
    assert "#define FORMATION_TOY_LL_RELATIVE_T_ROWS 2" in header
    assert f"typedef {real_of(generated)} formation_real;" in header
    wrappers = (generated / "c" / f"{PREFIX}.c").read_text()
    assert "malloc" not in wrappers
    assert f"{PREFIX}_casadi_relative_SZ_W" in wrappers


# -- failure handling ------------------------------------------------------------------


def test_failure_leaves_existing_folder_untouched(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = generate(tmp_path / MODEL, "double")
    before = tree_bytes(out)

    def broken(**_: object) -> str:
        raise RuntimeError("disk full")

    monkeypatch.setattr(artifacts_module, "manifest_text", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        generate(out, "float")  # fails after every other file was written
    assert tree_bytes(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [MODEL]  # no temporary folder left


def test_invalid_test_points_leave_folder_untouched(tmp_path: Path) -> None:
    out = generate(tmp_path / MODEL, "double")
    before = tree_bytes(out)
    specs = toy_specs()
    points = toy_points()
    del points["polar"]
    with pytest.raises(SpecError, match="function 'polar' has no test points"):
        write_artifacts(
            specs,
            build_functions(specs),
            out,
            model_name=MODEL,
            model_source_text=SOURCE_TEXT,
            test_points=points,
        )
    points = toy_points()
    points["polar"][0] = {"p": [1.0]}
    with pytest.raises(SpecError, match="input 'p' has 1 values, needs 2"):
        write_artifacts(
            specs,
            build_functions(specs),
            out,
            model_name=MODEL,
            model_source_text=SOURCE_TEXT,
            test_points=points,
        )
    assert tree_bytes(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [MODEL]


# -- C builds -----------------------------------------------------------------------


@needs_gcc
def test_selftest_compiles_with_werror_and_passes(generated: Path, tmp_path: Path) -> None:
    real = real_of(generated)
    result = c_build.compile_and_run_selftest(generated / "c", real=real, build_dir=tmp_path)
    assert f"selftest {PREFIX} ({real}): 3 functions, 8 points OK" in result.stdout


@needs_gcc
def test_selftest_reports_a_mismatch(generated: Path, tmp_path: Path) -> None:
    c_dir = tmp_path / "c"
    shutil.copytree(generated / "c", c_dir)
    selftest = c_dir / "selftest.c"
    text = selftest.read_text()
    want = re.search(r"want_l\[3\]\[1\] = \{\n    \{([^}]*)\}", text)
    assert want is not None
    text = text[: want.start(1)] + c_real_literal(7.0, real_of(generated)) + text[want.end(1) :]
    selftest.write_text(text)
    with pytest.raises(FormationError, match="MISMATCH polar output l point 0"):
        c_build.compile_and_run_selftest(c_dir, real=real_of(generated), build_dir=tmp_path)


@needs_gcc
def test_compile_error_is_one_clear_line(generated: Path, tmp_path: Path) -> None:
    c_dir = tmp_path / "c"
    shutil.copytree(generated / "c", c_dir)
    wrapper = c_dir / f"{PREFIX}.c"
    wrapper.write_text(wrapper.read_text() + "\nstatic int unused_thing;\n")
    with pytest.raises(c_build.CompileError) as info:
        c_build.compile_and_run_selftest(c_dir, real=real_of(generated), build_dir=tmp_path)
    message = str(info.value)
    assert "\n" not in message
    assert f"{PREFIX}.c:" in message and "unused_thing" in message and "error" in message


def test_missing_compiler_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "")
    with pytest.raises(FormationError, match=r"^C compiler 'gcc' not found on PATH$"):
        c_build.find_compiler("gcc")


def _load_shared(generated: Path, tmp_path: Path) -> ctypes.CDLL:
    so = c_build.compile_shared(
        generated / "c", tmp_path / f"lib{PREFIX}.so", real=real_of(generated)
    )
    return ctypes.CDLL(str(so))


@needs_gcc
def test_ctypes_calls_match_lambdify(generated: Path, tmp_path: Path) -> None:
    real = real_of(generated)
    dtype = np.float64 if real == "double" else np.float32
    ctype = ctypes.c_double if real == "double" else ctypes.c_float
    lib = _load_shared(generated, tmp_path)
    rng = np.random.default_rng(7)
    for spec in toy_specs():
        fn = getattr(lib, f"{PREFIX}_{spec.name}")
        fn.restype = ctypes.c_int
        symbols = [s for a in spec.inputs for s in a.symbols]
        refs = [sp.lambdify(symbols, o.expr, modules="numpy") for o in spec.outputs]
        for _ in range(20):
            inputs = [rng.uniform(-2, 2, a.size).astype(dtype) for a in spec.inputs]
            outputs = [np.zeros(o.shape[0] * o.shape[1], dtype=dtype) for o in spec.outputs]
            args = [arr.ctypes.data_as(ctypes.POINTER(ctype)) for arr in inputs + outputs]
            assert fn(*args) == 0
            flat = np.concatenate(inputs).astype(np.float64)  # the very inputs C saw
            for out, arr, ref in zip(spec.outputs, outputs, refs, strict=True):
                want = np.asarray(ref(*flat), dtype=np.float64).reshape(out.shape)
                got = arr.astype(np.float64).reshape(out.shape, order="F")  # column-major
                np.testing.assert_allclose(got, want, **TOL[real], err_msg=spec.name)


@needs_gcc
def test_float_build_computes_in_float(generated: Path, tmp_path: Path) -> None:
    real = real_of(generated)
    lib = _load_shared(generated, tmp_path)
    real_size = getattr(lib, f"{PREFIX}_casadi_casadi_real_size")
    assert real_size() == (4 if real == "float" else 8)
    if shutil.which("nm") is None:
        pytest.skip("nm not on PATH")
    undefined = subprocess.run(
        ["nm", "-u", str(tmp_path / f"lib{PREFIX}.so")], capture_output=True, text=True, check=True
    ).stdout
    called = set(re.findall(r"\b([a-z0-9]+)(?:@\S+)?$", undefined, re.MULTILINE))
    double_math = {"sin", "cos", "sincos", "atan2", "sqrt", "exp", "fabs", "pow", "atan"}
    float_math = {name + "f" for name in double_math}
    if real == "float":
        assert called & float_math and not called & double_math, called
    else:
        assert called & double_math and not called & float_math, called


@needs_gcc
def test_two_models_link_into_one_library(tmp_path: Path) -> None:
    specs = toy_specs()
    functions = build_functions(specs)
    dirs = []
    for model in ("l-l", "paper"):
        out = write_artifacts(
            specs,
            functions,
            tmp_path / model,
            model_name=model,
            model_source_text=SOURCE_TEXT,
            test_points=toy_points(),
        )
        dirs.append(out / "c")
    sources = [str(s) for d in dirs for s in c_build.library_sources(d)]
    cmd = [c_build.find_compiler(), *model_flags("double"), "-shared", "-fPIC"]
    cmd += [f"-I{d}" for d in dirs] + sources + ["-o", str(tmp_path / "both.so"), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True)
    lib = ctypes.CDLL(str(tmp_path / "both.so"))
    assert lib.formation_l_l_rotation and lib.formation_paper_rotation


@pytest.mark.skipif(
    shutil.which("make") is None or shutil.which("gcc") is None, reason="make or gcc missing"
)
def test_makefile_builds_library_and_runs_check(generated: Path, tmp_path: Path) -> None:
    c_dir = tmp_path / "c"
    shutil.copytree(generated / "c", c_dir)
    proc = subprocess.run(["make", "-s", "check"], cwd=c_dir, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "points OK" in proc.stdout
    assert (c_dir / f"lib{PREFIX}.a").is_file()


@pytest.mark.skipif(
    shutil.which("cmake") is None or shutil.which("gcc") is None, reason="cmake or gcc missing"
)
def test_cmake_builds_library_and_selftest(generated: Path, tmp_path: Path) -> None:
    build = tmp_path / "build"
    env = {**os.environ, "CC": "gcc"}
    for cmd in (
        ["cmake", "-S", str(generated / "c"), "-B", str(build), "-DCMAKE_C_FLAGS=-Werror"],
        ["cmake", "--build", str(build)],
        ["ctest", "--test-dir", str(build), "--output-on-failure"],
    ):
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        assert proc.returncode == 0, proc.stdout + proc.stderr


# -- C post-processing ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "real", "text"),
    [
        (0.1, "double", "0.1"),
        (2.0, "double", "2.0"),
        (1e-300, "double", "1e-300"),
        (0.1, "float", "0.1f"),
        (2.0, "float", "2.0f"),
        (1 / 3, "float", "0.33333334f"),
        (-1e20, "float", "-1e+20f"),
    ],
)
def test_c_real_literal(value: float, real: str, text: str) -> None:
    assert c_real_literal(value, real) == text


@pytest.mark.parametrize("value", [float("inf"), float("nan"), 1e39, 1e-50])
def test_c_real_literal_rejects_what_float_cannot_hold(value: float) -> None:
    with pytest.raises(FormationError):
        c_real_literal(value, "float")


def test_make_float_rewrites_code_only() -> None:
    source = (
        "/* CasADi 3.8.2: sin(x) stays in comments */\n"
        "casadi_real casadi_fabs(casadi_real x) { return fabs(x); }\n"
        'static const char* s = "1.5 and pow(";\n'
        "a1=sin(a0); a2=1.0000000000000001e-01; a3=(1./a2); a4=pow (a0,a2); a5=a[2];\n"
    )
    out = make_float(source)
    assert out.splitlines()[0] == "/* CasADi 3.8.2: sin(x) stays in comments */"
    assert "casadi_fabs(casadi_real x) { return fabsf(x); }" in out
    assert '"1.5 and pow("' in out
    assert "a1=sinf(a0); a2=0.1f; a3=(1.0f/a2); a4=powf (a0,a2); a5=a[2];" in out
    assert make_float(out) == out  # idempotent: nothing is suffixed twice


def test_make_float_refuses_leftover_double() -> None:
    with pytest.raises(FormationError, match="the type double"):
        make_float("double x = (double) y;\n")


def test_silence_unused_parameters() -> None:
    source = (
        "static int f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, int mem) {\n"
        "  casadi_real a0, a1;\n"
        "  a0=arg[0][0];\n"
        "  res[0][0]=a0;\n"
        "  return 0;\n"
        "}\n"
        "void f_release(int mem) {\n"
        "}\n"
    )
    out = silence_unused_parameters(source)
    assert "  casadi_real a0, a1;\n  (void)iw;\n  (void)mem;\n  a0=arg[0][0];" in out
    assert "void f_release(int mem) {\n  (void)mem;\n}\n" in out
    assert "(void)arg" not in out and "(void)res" not in out


# -- extra files and folder swap ----------------------------------------------------


def test_extra_files_are_written_and_hashed(tmp_path: Path) -> None:
    specs = toy_specs()
    report = "<!-- generated by the report; do not edit -->\n# Report\n"
    out = write_artifacts(
        specs,
        build_functions(specs),
        tmp_path / MODEL,
        model_name=MODEL,
        model_source_text=SOURCE_TEXT,
        test_points=toy_points(),
        extra_files={"REPORT.md": report},
    )
    assert (out / "REPORT.md").read_text() == report
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["files"]["REPORT.md"] == sha256_hex(report)


@pytest.mark.parametrize(
    "name", ["../escape.md", "/abs.md", "API.md", "c/extra.c", "manifest.json"]
)
def test_extra_files_cannot_escape_or_replace(tmp_path: Path, name: str) -> None:
    specs = toy_specs()
    with pytest.raises(SpecError, match="extra file"):
        write_artifacts(
            specs,
            build_functions(specs),
            tmp_path / MODEL,
            model_name=MODEL,
            model_source_text=SOURCE_TEXT,
            test_points=toy_points(),
            extra_files={name: "x\n"},
        )
    assert not (tmp_path / MODEL).exists()


def test_generated_folder_has_normal_permissions(generated: Path) -> None:
    umask = os.umask(0o022)
    os.umask(umask)
    # as a plain mkdir would make it, not mkdtemp's private 0700
    assert generated.stat().st_mode & 0o777 == 0o777 & ~umask


def test_target_that_is_a_file_is_refused(tmp_path: Path) -> None:
    target = tmp_path / MODEL
    target.write_text("not a folder\n")
    with pytest.raises(FormationError, match="is not a folder"):
        generate(target, "double")
    assert target.read_text() == "not a folder\n"
