"""Configuration files (model files, scenarios): safe TOML reading and typed access.

Every configuration file of the project is TOML data, never code: it is read as
bytes, decoded as UTF-8, parsed with :mod:`tomllib` and validated key by key
into the frozen dataclass of its concept. Every problem is one
:class:`~runtime.base.errors.InputFileError` naming the file and the dotted key
(``followers[1].desired``, 0-based indices; ``<file>`` for the file itself,
``<syntax>`` for TOML syntax).

:func:`read_toml` reads a file, :func:`parse_toml` parses text; both reject
tables and arrays nested deeper than :data:`MAX_DEPTH`. :class:`Table` wraps
one TOML table with its file and dotted key: constructing it checks the type,
rejects unknown keys and requires the required ones, and its accessors
(:meth:`~Table.number`, :meth:`~Table.integer`, :meth:`~Table.boolean`,
:meth:`~Table.string`, :meth:`~Table.choice`, :meth:`~Table.vector`,
:meth:`~Table.rows`, :meth:`~Table.table`, :meth:`~Table.tables`) return
checked Python values. Strings are matched with :func:`re.fullmatch` (a
trailing newline is a mismatch); numbers are finite and within their bounds.

With ``pi_multiples`` (scenario files), wherever a real number is expected the
table ``{pi = k}`` means ``k * pi``.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeGuard, TypeVar, cast

from runtime.base.errors import InputFileError
from runtime.base.special_files import SpecialFileError, read_regular_bytes

T = TypeVar("T")

__all__ = ["MAX_DEPTH", "REQUIRED", "Table", "describe", "parse_toml", "read_toml"]

#: Deepest nesting of tables and arrays a configuration file may have.
MAX_DEPTH = 32

_PI_REAL = "a number or {pi = k} (k times pi)"


class _Required:
    """Marker default: the key must be present."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: Default of an accessor whose key must be present.
REQUIRED: object = _Required()


def read_toml(path: str | Path) -> tuple[str, dict]:
    """The text and the parsed data of the TOML file ``path``.

    Unreadable files, text that is not UTF-8, TOML syntax errors and nesting
    deeper than :data:`MAX_DEPTH` are one-line :class:`InputFileError`\\ s.
    """
    path = Path(path)
    try:
        raw = read_regular_bytes(path)
    except SpecialFileError as exc:
        raise InputFileError(path, "<file>", f"cannot read: {exc}") from None
    except OSError as exc:
        raise InputFileError(path, "<file>", f"cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(
            path, "<file>", f"not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None
    return text, parse_toml(text, path)


def parse_toml(text: str, source: str | Path = "<string>") -> dict:
    """Parse TOML ``text``; ``source`` names it in errors (see :func:`read_toml`).

    A syntax error is reported with its line (and column when tomllib knows it);
    the error's ``line`` attribute holds the line number.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        if m:
            line, where = int(m.group(1)), f"line {m.group(1)}, column {m.group(2)}"
        else:  # "(at end of document)"
            line = max(1, len(text.splitlines()))
            where = f"line {line} (end of file)"
        reason = re.sub(r"\s*\(at [^)]*\)", "", msg) or "syntax error"
        raise InputFileError(
            source, "<syntax>", f"not valid TOML at {where}: {reason}", line=line
        ) from None
    except RecursionError:
        raise _too_deep(source) from None
    if _depth(data) > MAX_DEPTH:
        raise _too_deep(source)
    return data


def _too_deep(source: object) -> InputFileError:
    return InputFileError(
        source, "<syntax>", f"tables or arrays nested deeper than {MAX_DEPTH} levels"
    )


def _depth(data: object) -> int:
    """Nesting depth of tables and arrays (the top table is 1), without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        value, level = stack.pop()
        children: Iterable[Any]
        if isinstance(value, dict):
            children = value.values()
        elif isinstance(value, list):
            children = value
        else:
            continue
        deepest = max(deepest, level)
        if deepest > MAX_DEPTH:
            return deepest
        stack.extend((child, level + 1) for child in children)
    return deepest


def describe(value: object) -> str:
    """A short description of a TOML value for error messages (``the string 'x'``)."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _float(value: int | float, source: object, key: str) -> float:
    """``value`` as a float; an integer beyond the largest double is one error line."""
    try:
        return float(value)
    except OverflowError:
        digits = len(str(abs(int(value))))
        raise InputFileError(
            source, key, f"expected a finite number, got an integer of {digits} digits"
        ) from None


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _bounds(above: float | None, at_least: float | None, at_most: float | None) -> str:
    parts = []
    if above is not None:
        parts.append(f"> {above:g}")
    if at_least is not None:
        parts.append(f">= {at_least:g}")
    if at_most is not None:
        parts.append(f"<= {at_most:g}")
    return " and ".join(parts)


class Table:
    """One TOML table of ``source`` at the dotted key ``path`` (``""`` for the top).

    Construction checks that ``data`` is a table, that every key is in
    ``allowed`` and that every key of ``required`` is present. The accessors
    take a key of this table and a default (:data:`REQUIRED` when the key must
    be present, already checked at construction when listed in ``required``).
    """

    def __init__(
        self,
        data: object,
        source: object,
        path: str = "",
        *,
        allowed: Sequence[str],
        required: Sequence[str] = (),
        pi_multiples: bool = False,
    ) -> None:
        self.source = str(source)
        self.path = path
        self.pi_multiples = pi_multiples
        if not isinstance(data, Mapping):
            raise self.error(None, f"expected a table, got {describe(data)}")
        for key in data:
            if key not in allowed:
                raise self.error(key, f"unknown key; allowed here: {', '.join(allowed)}")
        for key in required:
            if key not in data:
                raise self.error(key, "required key is missing")
        self.data = data

    # ----------------------------------------------------------------- keys and errors

    def key(self, name: str | None) -> str:
        """The dotted key of ``name`` in this table (the table's own key for ``None``)."""
        if name is None:
            return self.path or "<top>"
        if name.startswith("["):
            return f"{self.path}{name}"
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, problem: str) -> InputFileError:
        """The :class:`InputFileError` of ``problem`` at key ``name`` of this table."""
        return InputFileError(self.source, self.key(name), problem)

    def __contains__(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: object = REQUIRED) -> object:
        """The unchecked value of ``name`` (``default`` when absent)."""
        if name in self.data:
            return self.data[name]
        if default is REQUIRED:
            raise self.error(name, "required key is missing")
        return default

    # ----------------------------------------------------------------- scalars

    def number(
        self,
        name: str,
        default: object = REQUIRED,
        *,
        above: float | None = None,
        at_least: float | None = None,
        at_most: float | None = None,
        what: str | None = None,
    ) -> float:
        """A finite real number within the bounds (``> above``, ``>= at_least``, ``<= at_most``)."""
        return self._number(self.raw(name, default), self.key(name), above, at_least, at_most, what)

    def integer(self, name: str, default: object = REQUIRED, *, minimum: int | None = None) -> int:
        """An integer (a TOML integer, not a float or a boolean) ``>= minimum``."""
        value, key = self.raw(name, default), self.key(name)
        if not isinstance(value, int) or isinstance(value, bool):
            raise InputFileError(self.source, key, f"expected an integer, got {describe(value)}")
        if minimum is not None and value < minimum:
            raise InputFileError(self.source, key, f"expected an integer >= {minimum}, got {value}")
        return value

    def boolean(self, name: str, default: object = REQUIRED) -> bool:
        """``true`` or ``false``."""
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {describe(value)}")
        return value

    def string(
        self,
        name: str,
        default: object = REQUIRED,
        *,
        pattern: re.Pattern[str] | None = None,
        what: str = "a string",
    ) -> str:
        """A string; with ``pattern``, one the pattern matches in full (:func:`re.fullmatch`)."""
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"expected {what}, got {describe(value)}")
        if pattern is not None and pattern.fullmatch(value) is None:
            raise self.error(name, f"expected {what}, got {value!r}")
        return value

    def choice(self, name: str, options: Sequence[T], default: object = REQUIRED) -> T:
        """One of ``options`` (compared by value and type: ``true`` is not ``1``)."""
        value = self.raw(name, default)
        if not any(type(value) is type(o) and value == o for o in options):
            allowed = ", ".join(repr(o) for o in options)
            raise self.error(name, f"expected one of {allowed}, got {describe(value)}")
        return cast(T, value)

    # ----------------------------------------------------------------- vectors

    def vector(
        self,
        name: str,
        n: int,
        default: object = REQUIRED,
        *,
        what: str = "",
        broadcast: bool = False,
        above: float | None = None,
        at_least: float | None = None,
        at_most: float | None = None,
    ) -> tuple[float, ...]:
        """``n`` real numbers (a list; with ``broadcast`` one number also, repeated ``n`` times).

        Every entry is checked as by :meth:`number`; errors name ``key[j]``. An
        absent key gives ``default`` as it is.
        """
        if name not in self.data and default is not REQUIRED:
            return default  # type: ignore[return-value]
        value, key = self.raw(name), self.key(name)
        bounds = (above, at_least, at_most)
        if broadcast and not isinstance(value, list):
            return (self._number(value, key, *bounds, None),) * n
        if not isinstance(value, list) or len(value) != n:
            head = f"{what}: a list" if what else "a list"
            alt = " (or one number for all)" if broadcast else ""
            raise InputFileError(
                self.source, key, f"expected {head} of {n} values{alt}, got {describe(value)}"
            )
        return tuple(self._number(x, f"{key}[{j}]", *bounds, None) for j, x in enumerate(value))

    def rows(
        self,
        name: str,
        n_rows: int,
        default: object = REQUIRED,
        *,
        what: str = "",
        above: float | None = None,
    ) -> tuple[tuple[float, ...], ...]:
        """A table of vectors: ``n_rows`` lists of real numbers of one common length.

        One list of numbers stands for every row. Entries are checked as by
        :meth:`number`; errors name ``key[i][j]`` (``key[j]`` for a single list).
        An absent key gives ``default`` as it is. ``what`` is appended to the expected
        form in errors (e.g. which input each row belongs to).
        """
        if name not in self.data and default is not REQUIRED:
            return default  # type: ignore[return-value]
        value, key = self.raw(name), self.key(name)
        expected = f"a list of numbers or a list of {n_rows} lists of numbers{what}"
        if not isinstance(value, list) or not value:
            raise InputFileError(self.source, key, f"expected {expected}")
        if not any(isinstance(x, list) for x in value):
            row = tuple(
                self._number(x, f"{key}[{j}]", above, None, None, None) for j, x in enumerate(value)
            )
            return (row,) * n_rows
        if len(value) != n_rows or not all(isinstance(r, list) and r for r in value):
            raise InputFileError(self.source, key, f"expected {expected}")
        if len({len(r) for r in value}) != 1:
            raise InputFileError(self.source, key, "every row needs the same number of entries")
        return tuple(
            tuple(
                self._number(x, f"{key}[{i}][{j}]", above, None, None, None)
                for j, x in enumerate(r)
            )
            for i, r in enumerate(value)
        )

    # ----------------------------------------------------------------- sub-tables

    def table(
        self,
        name: str,
        *,
        allowed: Sequence[str],
        required: Sequence[str] = (),
        default: object = None,
    ) -> Table:
        """The sub-table ``name`` (an empty table when absent and ``default`` is None)."""
        value = self.raw(name, {} if default is None else default)
        return Table(
            value,
            self.source,
            self.key(name),
            allowed=allowed,
            required=required,
            pi_multiples=self.pi_multiples,
        )

    def tables(
        self, name: str, *, allowed: Sequence[str], required: Sequence[str] = ()
    ) -> list[Table]:
        """The non-empty array of tables ``[[name]]``; errors name ``name[j].key``."""
        value = self.raw(name)
        if not isinstance(value, list) or not value:
            raise self.error(name, f"expected one or more [[{name}]] tables, got {describe(value)}")
        return [
            Table(
                item,
                self.source,
                self.key(f"{name}[{j}]"),
                allowed=allowed,
                required=required,
                pi_multiples=self.pi_multiples,
            )
            for j, item in enumerate(value)
        ]

    # ----------------------------------------------------------------- values

    def _number(
        self,
        value: object,
        key: str,
        above: float | None,
        at_least: float | None,
        at_most: float | None,
        what: str | None,
    ) -> float:
        kind = what or (_PI_REAL if self.pi_multiples else "a number")
        if _is_number(value):
            x = _float(value, self.source, key)
        elif self.pi_multiples and isinstance(value, dict):
            if set(value) != {"pi"}:
                bad = ", ".join(sorted(set(value) - {"pi"})) or "nothing"
                raise InputFileError(self.source, key, f"expected {kind}; the table has {bad}")
            k = value["pi"]
            if not _is_number(k):
                raise InputFileError(
                    self.source, f"{key}.pi", f"expected a number, got {describe(k)}"
                )
            x = _float(k, self.source, f"{key}.pi") * math.pi
        else:
            raise InputFileError(self.source, key, f"expected {kind}, got {describe(value)}")
        if not math.isfinite(x):
            raise InputFileError(self.source, key, f"expected a finite number, got {x!r}")
        if (
            (above is not None and not x > above)
            or (at_least is not None and not x >= at_least)
            or (at_most is not None and not x <= at_most)
        ):
            raise InputFileError(
                self.source, key, f"expected {kind} {_bounds(above, at_least, at_most)}, got {x!r}"
            )
        return x
