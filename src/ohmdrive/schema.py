"""Typed reading of one TOML table: the one mechanism behind every input check.

A :class:`Table` hands out values by key with their type and range checked, and at the end
(:meth:`Table.done`) refuses any key that was not asked for, so a mistyped key fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import MISSING, fields
from typing import Any, TypeVar

from ohmdrive.errors import ScenarioError

T = TypeVar("T")


class _Required:
    """The default that makes a key required (shown as ``REQUIRED`` in the API docs)."""

    def __repr__(self) -> str:
        return "REQUIRED"


_MISSING: Any = _Required()


def _describe(value: object) -> str:
    return f"{type(value).__name__} {value!r}"


class Table:
    """A view of one table of the scenario file, addressed by dotted ``prefix``.

    Parameters
    ----------
    data
        The table's parsed TOML value (anything else is refused as not a table).
    prefix
        Dotted key of the table in the file (``""`` at the root).
    """

    def __init__(self, data: object, prefix: str) -> None:
        if not isinstance(data, Mapping):
            raise ScenarioError(f"must be a table, got {_describe(data)}", key=prefix)
        self.data: Mapping[str, Any] = data
        self.prefix = prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """Full dotted key of ``name``.

        Parameters
        ----------
        name
            Key of the value in this table.
        """
        return f"{self.prefix}.{name}" if self.prefix else name

    def has(self, name: str) -> bool:
        """Whether the table sets ``name``.

        Parameters
        ----------
        name
            Key of the value in this table.
        """
        return name in self.data

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        """The untyped value of ``name`` (marked as used); the caller checks its type.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Value when the key is absent (no default: the key is required).
        """
        return self._raw(name, default)

    def _raw(self, name: str, default: Any) -> Any:
        self.used.add(name)
        if name in self.data:
            return self.data[name]
        if default is _MISSING:
            raise ScenarioError("is required", key=self.key(name))
        return default

    def number(self, name: str, default: float = _MISSING, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        """A finite float (an integer is accepted); optional sign checks.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Value when the key is absent (no default: the key is required).
        positive
            Require a value > 0.
        nonnegative
            Require a value >= 0.
        """
        value = self._raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ScenarioError(f"must be a number, got {_describe(value)}", key=self.key(name))
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"must be finite, got {value}", key=self.key(name))
        if positive and value <= 0:
            raise ScenarioError(f"must be > 0, got {value}", key=self.key(name))
        if nonnegative and value < 0:
            raise ScenarioError(f"must be >= 0, got {value}", key=self.key(name))
        return value

    def integer(self, name: str, default: int = _MISSING, *, minimum: int | None = None) -> int:
        """An integer, optionally at least ``minimum``.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Value when the key is absent (no default: the key is required).
        minimum
            Smallest value accepted (None: any).
        """
        value = self._raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"must be an integer, got {_describe(value)}", key=self.key(name))
        if minimum is not None and value < minimum:
            raise ScenarioError(f"must be >= {minimum}, got {value}", key=self.key(name))
        return value

    def boolean(self, name: str, default: bool = _MISSING) -> bool:
        """A TOML boolean.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Value when the key is absent (no default: the key is required).
        """
        value = self._raw(name, default)
        if not isinstance(value, bool):
            raise ScenarioError(f"must be true or false, got {_describe(value)}",
                                key=self.key(name))
        return value

    def string(self, name: str, default: str = _MISSING) -> str:
        """A string.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Value when the key is absent (no default: the key is required).
        """
        value = self._raw(name, default)
        if not isinstance(value, str):
            raise ScenarioError(f"must be a string, got {_describe(value)}", key=self.key(name))
        return value

    def choice(self, name: str, choices: Iterable[str], default: str = _MISSING) -> str:
        """A string from ``choices``.

        Parameters
        ----------
        name
            Key of the value in this table.
        choices
            The accepted strings.
        default
            Value when the key is absent (no default: the key is required).
        """
        options = tuple(choices)
        value = self.string(name, default)
        if value not in options:
            raise ScenarioError(f"must be one of {', '.join(map(repr, options))}, got {value!r}",
                                key=self.key(name))
        return value

    def numbers(self, name: str) -> tuple[float, ...]:
        """A non-empty array of finite numbers.

        Parameters
        ----------
        name
            Key of the value in this table.
        """
        value = self._raw(name, _MISSING)
        if not isinstance(value, list) or not value:
            raise ScenarioError(f"must be a non-empty array of numbers, got {_describe(value)}",
                                key=self.key(name))
        sub = Table({str(i): v for i, v in enumerate(value)}, self.key(name))
        return tuple(sub.number(str(i)) for i in range(len(value)))

    def table(self, name: str, default: Mapping[str, Any] | None = _MISSING) -> Table:
        """A sub-table.

        Parameters
        ----------
        name
            Key of the value in this table.
        default
            Contents when the key is absent (no default: the table is required).
        """
        value = self._raw(name, default)
        return Table({} if value is None else value, self.key(name))

    def done(self, allowed_extra: Iterable[str] = ()) -> None:
        """Refuse keys nobody asked for (``allowed_extra`` are known but unused here).

        Parameters
        ----------
        allowed_extra
            Keys known elsewhere but not read here.
        """
        extra = set(allowed_extra)
        for name in self.data:
            if name not in self.used and name not in extra:
                raise ScenarioError("unknown key", key=self.key(name))


def build(factory: Callable[..., T], prefix: str, **kwargs: Any) -> T:
    """Call a validating constructor, prefixing the key of any :class:`ScenarioError`.

    Parameters
    ----------
    factory
        The validating constructor.
    prefix
        Dotted key of the table, prefixed to the error's key.
    """
    try:
        return factory(**kwargs)
    except ScenarioError as exc:
        raise exc.under(prefix) from None


def read_fields(cls: type[Any], table: Table, skip: Iterable[str] = ()) -> dict[str, Any]:
    """Read the fields of dataclass ``cls`` that ``table`` sets, typed by their annotation.

    ``int`` fields must be integers, ``float`` fields finite numbers, ``bool`` booleans and
    anything else a string (the class's own ``__post_init__`` checks ranges and choices).
    A field without a default must be present.

    Parameters
    ----------
    cls
        The dataclass.
    table
        The table to read.
    skip
        Fields not to read (the caller handles them).
    """
    out: dict[str, Any] = {}
    omitted = set(skip)
    for f in fields(cls):
        if f.name in omitted or not f.init:
            continue
        required = f.default is MISSING and f.default_factory is MISSING
        if not required and not table.has(f.name):
            continue
        kind = str(f.type)
        if kind == "int":
            out[f.name] = table.integer(f.name)
        elif kind == "float":
            out[f.name] = table.number(f.name)
        elif kind == "bool":
            out[f.name] = table.boolean(f.name)
        else:
            out[f.name] = table.string(f.name)
    return out
