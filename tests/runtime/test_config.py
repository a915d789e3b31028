"""runtime.base.config: the one validator of model and scenario files, message by message."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from derive.model_file import load_model
from runtime import cli
from runtime.base.config import MAX_DEPTH, Table, parse_toml, read_toml
from runtime.base.errors import InputFileError
from runtime.control.fuzzy import FuzzyConfig
from runtime.control.leader import LeaderConfig
from runtime.control.sliding_mode import ControllerConfig
from runtime.scenario.spec import load_scenario

MODEL = """\
name = "variant"
scheme = "l-psi"
order = 2

[robot]
castor_offset = "r"
"""

SCENARIO = """\
[leader]
pose = [0.0, 0.0, 0.0]
v = 0.5
w = 0.0

[[followers]]
id = 2
pose = [0.0, 0.3, 0.0]
desired = [0.2, { pi = 0.5 }]
"""


def write(tmp_path: Path, text: str | bytes, name: str = "f.toml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def message(call, *args, **kwargs) -> str:  # noqa: ANN001, ANN003
    with pytest.raises(InputFileError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text, "one line"
    return text


# ----------------------------------------------------------------- reading files


def test_non_utf8_file_is_one_line_naming_the_file(tmp_path):
    path = write(tmp_path, b'name = "caf\xe9"\n')
    expected = f"{path}: key '<file>': not UTF-8 text (invalid continuation byte at byte 11)"
    assert message(read_toml, path) == expected
    assert message(load_model, str(path)) == expected
    assert message(load_scenario, path) == expected


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    expected = f"{path}: key '<file>': cannot read: No such file or directory"
    assert message(read_toml, path) == expected


def test_syntax_error_names_file_and_line(tmp_path):
    path = write(tmp_path, 'name = "x"\norder = = 2\n')
    with pytest.raises(InputFileError) as info:
        read_toml(path)
    assert str(info.value) == (
        f"{path}: key '<syntax>': not valid TOML at line 2, column 9: Invalid value"
    )
    assert info.value.line == 2 and info.value.key == "<syntax>"


def test_3000_nested_arrays_are_one_line_not_recursion_error(tmp_path):
    path = write(tmp_path, "a = " + "[" * 3000 + "]" * 3000 + "\n")
    expected = f"{path}: key '<syntax>': tables or arrays nested deeper than 32 levels"
    assert message(read_toml, path) == expected
    assert message(load_model, str(path)) == expected
    assert message(load_scenario, path) == expected


def test_3000_nested_inline_tables_and_dotted_keys(tmp_path):
    inline = write(tmp_path, "a = " + "{b = " * 3000 + "1" + "}" * 3000 + "\n", "inline.toml")
    dotted = write(tmp_path, "a" + ".a" * 3000 + " = 1\n", "dotted.toml")
    for path in (inline, dotted):
        assert message(read_toml, path) == (
            f"{path}: key '<syntax>': tables or arrays nested deeper than 32 levels"
        )


def test_nesting_limit_is_exact():
    # the top table is level 1: a value of MAX_DEPTH - 1 nested arrays reaches MAX_DEPTH
    ok = "a = " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)
    data = parse_toml(ok, "ok.toml")
    depth, value = 1, data["a"]
    while isinstance(value, list):
        depth, value = depth + 1, value[0] if value else None
    assert depth == MAX_DEPTH
    too_deep = "a = " + "[" * MAX_DEPTH + "]" * MAX_DEPTH
    assert message(parse_toml, too_deep, "deep.toml") == (
        "deep.toml: key '<syntax>': tables or arrays nested deeper than 32 levels"
    )


def test_deep_file_through_the_cli_is_one_line(tmp_path, capsys):
    path = write(tmp_path, "a = " + "[" * 3000 + "]" * 3000 + "\n")
    assert cli.main(["check", "--model", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"formation check: error: {path}: key '<syntax>': "
        "tables or arrays nested deeper than 32 levels\n"
    )


# ----------------------------------------------------------------- model files


def test_trailing_newline_in_a_name_is_rejected_by_the_full_match(tmp_path):
    path = write(tmp_path, MODEL.replace('name = "variant"', 'name = "paper\\n"'))
    assert message(load_model, str(path)) == (
        f"{path}: key 'name': expected a string of letters, digits, '-' or '_', got 'paper\\n'"
    )
    # a $-anchored match would have taken it: the regex itself accepts "paper"
    assert re.match(r"^[A-Za-z][A-Za-z0-9_-]*$", "paper\n")
    spath = write(tmp_path, 'model = "paper\\n"\n' + SCENARIO, "s.toml")
    assert message(load_scenario, spath) == (
        f"{spath}: key 'model': expected a shipped model's name or a path to a model file "
        "(relative to this file), got 'paper\\n'"
    )
    npath = write(tmp_path, 'name = "line-circle\\n"\n' + SCENARIO, "n.toml")
    assert message(load_scenario, npath) == (
        f"{npath}: key 'name': expected letters, digits, '-', '_' or '.', got 'line-circle\\n'"
    )


def test_unknown_key_names_the_allowed_ones(tmp_path):
    path = write(tmp_path, MODEL + "radius = 0.05\n")
    assert message(load_model, str(path)) == (
        f"{path}: key 'robot.radius': unknown key; allowed here: castor_offset, lateral_damping"
    )
    spath = write(tmp_path, SCENARIO + "speed = 1\n", "s.toml")
    assert message(load_scenario, spath) == (
        f"{spath}: key 'followers[0].speed': unknown key; allowed here: "
        "id, pose, desired, leader, disturbance, delta, paper_x0, sensing, communication, "
        "actuators"
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_numbers(tmp_path, value):
    path = write(tmp_path, MODEL.replace('castor_offset = "r"', f"castor_offset = {value}"))
    got = repr(float(value))
    assert message(load_model, str(path)) == (
        f"{path}: key 'robot.castor_offset': expected a finite number, got {got}"
    )
    spath = write(tmp_path, f"radius = {value}\n" + SCENARIO, "s.toml")
    assert message(load_scenario, spath) == (
        f"{spath}: key 'radius': expected a finite number, got {got}"
    )


def test_huge_castor_offset_is_refused_with_its_bound(tmp_path):
    path = write(tmp_path, MODEL.replace('castor_offset = "r"', "castor_offset = 1e308"))
    assert message(load_model, str(path)) == (
        f"{path}: key 'robot.castor_offset': expected a number in metres >= 0 and <= 10, got 1e+308"
    )
    ok = write(tmp_path, MODEL.replace('castor_offset = "r"', "castor_offset = 10"), "ok.toml")
    assert load_model(str(ok)).castor_offset == 10.0


# ----------------------------------------------------------------- the accessors


def table(data: dict, **kw) -> Table:  # noqa: ANN003
    return Table(data, "t.toml", "sec", allowed=tuple(data) + ("absent",), **kw)


def test_number_bounds_and_pi_multiples():
    t = table({"a": 2, "b": {"pi": 0.5}, "c": -1.0, "d": True})
    assert t.number("a", above=0.0, at_most=2.0) == 2.0
    assert t.number("absent", 0.25) == 0.25
    assert message(t.number, "a", above=0.0, at_most=1.5) == (
        "t.toml: key 'sec.a': expected a number > 0 and <= 1.5, got 2.0"
    )
    assert message(t.number, "b") == "t.toml: key 'sec.b': expected a number, got a table"
    assert table({"b": {"pi": 0.5}}, pi_multiples=True).number("b") == 0.5 * math.pi
    assert message(table({"b": {"pi": "x"}}, pi_multiples=True).number, "b") == (
        "t.toml: key 'sec.b.pi': expected a number, got the string 'x'"
    )
    assert message(t.number, "c", at_least=0.0) == (
        "t.toml: key 'sec.c': expected a number >= 0, got -1.0"
    )
    assert message(t.number, "d") == "t.toml: key 'sec.d': expected a number, got a boolean"
    assert message(t.number, "absent") == "t.toml: key 'sec.absent': required key is missing"


def test_integer_boolean_string_choice():
    t = table({"i": 2.0, "j": 0, "b": 1, "s": 3, "c": True, "o": 2})
    assert message(t.integer, "i") == (
        "t.toml: key 'sec.i': expected an integer, got the number 2.0"
    )
    assert message(t.integer, "j", minimum=1) == (
        "t.toml: key 'sec.j': expected an integer >= 1, got 0"
    )
    assert message(t.boolean, "b") == (
        "t.toml: key 'sec.b': expected true or false, got the number 1"
    )
    assert message(t.string, "s") == "t.toml: key 'sec.s': expected a string, got the number 3"
    # true == 1 in Python, but a boolean is not the integer 1
    assert message(t.choice, "c", (1, 2)) == (
        "t.toml: key 'sec.c': expected one of 1, 2, got a boolean"
    )
    assert t.choice("o", (1, 2)) == 2


def test_vectors_and_rows_name_each_entry():
    t = table({"v": [1.0, "x"], "w": [1.0], "s": 3, "r": [[1.0, 2.0], [3.0]], "q": [[1], [2, 3]]})
    assert message(t.vector, "v", 2) == (
        "t.toml: key 'sec.v[1]': expected a number, got the string 'x'"
    )
    assert message(t.vector, "w", 2) == (
        "t.toml: key 'sec.w': expected a list of 2 values, got a list of 1"
    )
    assert t.vector("s", 3, broadcast=True) == (3.0, 3.0, 3.0)
    assert t.vector("absent", 2, (0.5, 0.5)) == (0.5, 0.5)
    assert message(t.rows, "r", 2) == (
        "t.toml: key 'sec.r': every row needs the same number of entries"
    )
    assert message(t.rows, "q", 3) == (
        "t.toml: key 'sec.q': expected a list of numbers or a list of 3 lists of numbers"
    )
    assert message(table({"r": [[1, 2], [3, "y"]]}).rows, "r", 2) == (
        "t.toml: key 'sec.r[1][1]': expected a number, got the string 'y'"
    )
    assert table({"r": [1, 2]}).rows("r", 3) == ((1.0, 2.0),) * 3


def test_tables_and_sub_tables():
    top = Table({"f": [{"x": 1}, {"y": 2}]}, "t.toml", allowed=("f", "g"))
    first, second = top.tables("f", allowed=("x", "y"))
    assert first.key("x") == "f[0].x" and second.key("y") == "f[1].y"
    with pytest.raises(InputFileError) as info:
        top.tables("f", allowed=("x",))
    assert str(info.value) == "t.toml: key 'f[1].y': unknown key; allowed here: x"
    with pytest.raises(InputFileError) as info:
        top.tables("f", allowed=("x", "y"), required=("x",))
    assert str(info.value) == "t.toml: key 'f[1].x': required key is missing"
    assert top.table("g", allowed=("z",)).data == {}
    with pytest.raises(InputFileError) as info:
        Table({"g": 3}, "t.toml", allowed=("g",)).table("g", allowed=())
    assert str(info.value) == "t.toml: key 'g': expected a table, got the number 3"


def test_config_tables_of_the_controllers(tmp_path):
    assert message(ControllerConfig.from_mapping, {"eta": [1.0, math.inf]}) == (
        "<mapping>: key 'controller.eta[1]': expected a finite number, got inf"
    )
    assert message(LeaderConfig.from_mapping, {"k0": 0}) == (
        "<mapping>: key 'leader_controller.k0': "
        "expected a number or {pi = k} (k times pi) > 0, got 0.0"
    )
    assert message(FuzzyConfig.from_mapping, {"centres": [[0.0, 1.0]] * 3}) == (
        "<mapping>: key 'fuzzy.centres': expected a list of numbers or a list of 4 lists of "
        "numbers (one per input ('l', 'psi', 'dl', 'dpsi'))"
    )
    spath = write(tmp_path, SCENARIO + "[controller]\nkappa = [1.0, -2.0]\n", "s.toml")
    assert message(load_scenario, spath) == (
        f"{spath}: key 'controller.kappa[1]': "
        "expected a number or {pi = k} (k times pi) > 0, got -2.0"
    )
    assert message(load_scenario, write(tmp_path, "controller = 1\n" + SCENARIO, "c.toml")) == (
        f"{tmp_path / 'c.toml'}: key 'controller': expected a table, got the number 1"
    )
