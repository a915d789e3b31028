"""Model files: validation errors name the key and the file; nothing in a file is executed."""

from __future__ import annotations

import json
import secrets
from pathlib import Path

import pytest

from derive.check import run_check
from derive.model_file import available_models, load_model, parse_model
from runtime import cli
from runtime.base.errors import FormationError, InputFileError

PV = "uncertainty.parameter_variation"
GOOD = """\
name = "variant"
scheme = "l-psi"
order = 2

[robot]
castor_offset = "r"

[uncertainty]
parameter_variation = true
disturbance = "additive"
"""


def write(tmp_path: Path, text: str, name: str = "model.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def replaced(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new)


def load_error(tmp_path: Path, text: str) -> FormationError:
    path = write(tmp_path, text)
    with pytest.raises(FormationError) as info:
        load_model(str(path))
    assert str(path) in str(info.value), "the error must name the file"
    return info.value


def test_the_template_is_valid(tmp_path):
    spec = load_model(str(write(tmp_path, GOOD)))
    assert (spec.name, spec.scheme, spec.order, spec.castor_offset) == ("variant", "l-psi", 2, None)
    assert spec.parameter_variation is True and spec.disturbance == "additive"
    assert spec.n_leaders == 1


def test_shipped_models_load():
    assert available_models() == ["kinematic", "l-l", "paper", "paper-damped"]
    specs = {n: load_model(n) for n in available_models()}
    assert (specs["paper"].scheme, specs["paper"].order) == ("l-psi", 2)
    assert (specs["l-l"].scheme, specs["l-l"].n_leaders) == ("l-l", 2)
    assert specs["kinematic"].order == 1


def test_unknown_top_level_key(tmp_path):
    err = load_error(tmp_path, "radius = 0.05\n" + GOOD)
    assert isinstance(err, InputFileError)
    assert err.key == "radius"
    assert "'radius'" in str(err) and "unknown key" in str(err)


def test_unknown_key_in_robot_table(tmp_path):
    err = load_error(tmp_path, replaced("[robot]\n", "[robot]\nradius = 0.05\n"))
    assert isinstance(err, InputFileError)
    assert err.key == "robot.radius"
    assert "robot.radius" in str(err) and "castor_offset" in str(err)  # says what is allowed


def test_unknown_table(tmp_path):
    err = load_error(tmp_path, GOOD + "\n[controller]\ngain = 1\n")
    assert isinstance(err, InputFileError) and err.key == "controller"


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("order = 2", 'order = "2"', "order"),
        ("order = 2", "order = true", "order"),
        ("order = 2", "order = 3", "order"),
        ("parameter_variation = true", 'parameter_variation = "yes"', PV),
        ("parameter_variation = true", "parameter_variation = 1", PV),
        ('scheme = "l-psi"', 'scheme = "l-phi"', "scheme"),
        ('scheme = "l-psi"', "scheme = 1", "scheme"),
        ('disturbance = "additive"', 'disturbance = "multiplicative"', "uncertainty.disturbance"),
        ('castor_offset = "r"', 'castor_offset = "0.1"', "robot.castor_offset"),
        ('castor_offset = "r"', "castor_offset = -0.1", "robot.castor_offset"),
        ('castor_offset = "r"', "castor_offset = nan", "robot.castor_offset"),
        ('castor_offset = "r"', "castor_offset = inf", "robot.castor_offset"),
        ('castor_offset = "r"', "castor_offset = true", "robot.castor_offset"),
        ('name = "variant"', 'name = "../escape"', "name"),
        ('name = "variant"', 'name = ""', "name"),
    ],
)
def test_bad_values_name_the_key(tmp_path, old, new, key):
    err = load_error(tmp_path, replaced(old, new))
    assert isinstance(err, InputFileError)
    assert err.key == key
    assert repr(key) in str(err)


@pytest.mark.parametrize("key", ["name", "scheme", "order"])
def test_missing_required_key(tmp_path, key):
    lines = [ln for ln in GOOD.splitlines() if not ln.startswith(f"{key} =")]
    err = load_error(tmp_path, "\n".join(lines) + "\n")
    assert isinstance(err, InputFileError) and err.key == key and "missing" in str(err)


def test_robot_must_be_a_table(tmp_path):
    text = 'robot = "big"\n' + GOOD.split("[robot]")[0]
    err = load_error(tmp_path, text)
    assert isinstance(err, InputFileError) and err.key == "robot"


def test_float_order_is_a_wrong_type(tmp_path):
    err = load_error(tmp_path, replaced("order = 2", "order = 2.0"))
    assert isinstance(err, InputFileError) and err.key == "order"


def test_toml_syntax_error_names_the_file(tmp_path):
    err = load_error(tmp_path, replaced("order = 2", "order = = 2"))
    assert "not valid TOML" in str(err)
    assert "line 3" in str(err)  # tomllib's position is kept


def test_missing_file_and_unknown_name():
    with pytest.raises(FormationError, match="not found"):
        load_model("/nonexistent/dir/model.toml")
    with pytest.raises(FormationError, match=r"unknown model 'nosuch'.*kinematic, l-l, paper"):
        load_model("nosuch")


# --- nothing is executed ----------------------------------------------------------------


def _marker() -> Path:
    p = Path(f"/tmp/pwned_{secrets.token_hex(8)}")
    assert not p.exists()
    return p


@pytest.mark.parametrize(
    "old, template, key",
    [
        (
            'castor_offset = "r"',
            "castor_offset = \"__import__('os').system('touch {m}')\"",
            "robot.castor_offset",
        ),
        ('scheme = "l-psi"', "scheme = \"__import__('os').system('touch {m}')\"", "scheme"),
        (
            'disturbance = "additive"',
            "disturbance = \"__import__('os').system('touch {m}')\"",
            "uncertainty.disturbance",
        ),
        ('name = "variant"', "name = \"x; import os; os.system('touch {m}')\"", "name"),
    ],
)
def test_code_in_a_value_is_rejected_not_run(tmp_path, old, template, key):
    marker = _marker()
    err = load_error(tmp_path, replaced(old, template.format(m=marker)))
    assert isinstance(err, InputFileError) and err.key == key
    assert not marker.exists()


def test_code_in_a_value_through_the_cli(tmp_path, capsys):
    marker = _marker()
    text = replaced('name = "variant"', 'name = "x; import os"').replace(
        'castor_offset = "r"', f"castor_offset = \"__import__('os').system('touch {marker}')\""
    )
    path = write(tmp_path, text)
    rc = cli.main(["check", "--model", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert str(path) in err and "'name'" in err
    assert not marker.exists()


def test_description_is_inert_text(tmp_path):
    """Free text is kept verbatim and never interpreted."""
    marker = _marker()
    text = f"description = \"__import__('os').system('touch {marker}')\"\n" + GOOD
    spec = parse_model(text, tmp_path / "d.toml")
    assert spec.description.startswith("__import__(")
    assert not marker.exists()


# --- castor offset 0: G is singular -----------------------------------------------------


@pytest.fixture(scope="module")
def zero_offset_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("zero") / "zero-offset.toml"
    p.write_text(
        replaced('name = "variant"', 'name = "zero-offset"').replace(
            'castor_offset = "r"', "castor_offset = 0"
        ),
        encoding="utf-8",
    )
    return p


def test_zero_castor_offset_is_reported_singular(zero_offset_file):
    spec = load_model(str(zero_offset_file))
    assert spec.castor_offset == 0.0
    result = run_check(spec)
    assert result.model.residual_zero is True
    assert result.remark4.singular_everywhere is True
    assert result.remark4.paper_claim_holds is False
    # the second column of G (beta_k) is identically zero: beta_k does not reach l, psi
    assert all(e == 0 for e in result.model.G[:, 1])
    data = json.loads(json.dumps(result.to_json()))
    assert data["remark4"]["singular"] is True
    assert data["remark4"]["holds"] is False
    assert data["remark4"]["det_G"] == "0"
    assert any("singular" in c for c in data["remark4"]["conditions"])


def test_generate_refuses_a_singular_model(zero_offset_file, capsys):
    generated = Path(__file__).resolve().parents[2] / "generated" / "zero-offset"
    existed = generated.exists()
    rc = cli.main(["generate", "--model", str(zero_offset_file)])
    err = capsys.readouterr().err
    assert rc != 0
    assert "singular" in err.lower()
    assert existed or not generated.exists(), "a refused model must not leave generated files"
