"""Every public function of the API reference documents every parameter (numpydoc).

Like python-control's docstring test: the modules are those ``docs/api.rst`` documents
(``.. automodule::``); in each, every public function, every public method of a public class
and every class's constructor must list each of its parameters in a numpydoc
``Parameters`` section (a dataclass's fields may be its ``Attributes``). ``self``, ``cls``,
``*args`` and ``**kwargs`` are exempt.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

API = Path(__file__).resolve().parents[1] / "docs" / "api.rst"
MODULES = re.findall(r"^\.\. automodule:: (\S+)", API.read_text(), flags=re.MULTILINE)


def _names(section: list[Any]) -> set[str]:
    out: set[str] = set()
    for item in section:
        out |= {n.strip().lstrip("*") for n in item.name.split(",")}
    return out


def _params(func: Callable[..., Any]) -> list[str]:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return [n for n, p in sig.parameters.items() if n not in ("self", "cls") and p.kind not in skip]


def _public(module: Any) -> Iterator[tuple[str, Any]]:
    for name, obj in vars(module).items():
        if not name.startswith("_") and getattr(obj, "__module__", None) == module.__name__:
            yield name, obj


def _missing_in_function(func: Callable[..., Any]) -> list[str]:
    params = _params(func)
    if not params:
        return []
    documented = _names(FunctionDoc(func)["Parameters"]) if func.__doc__ else set()
    return [p for p in params if p not in documented]


def _missing_in_class(cls: type) -> list[str]:
    if cls.__init__ is object.__init__:
        return []
    params = _params(cls)
    documented: set[str] = set()
    for base in cls.__mro__:  # an inherited constructor is documented where it is defined
        if base is object or not base.__doc__ or not base.__module__.startswith("ohmdrive"):
            continue
        doc = ClassDoc(base)
        documented |= _names(doc["Parameters"])
        if dataclasses.is_dataclass(base):
            documented |= _names(doc["Attributes"])
    return [p for p in params if p not in documented]


def _cases() -> Iterator[tuple[str, Callable[[], list[str]]]]:
    for mod_name in MODULES:
        module = importlib.import_module(mod_name)
        for name, obj in _public(module):
            if inspect.isfunction(obj):
                yield f"{mod_name}.{name}", lambda f=obj: _missing_in_function(f)
            elif inspect.isclass(obj):
                yield f"{mod_name}.{name}", lambda c=obj: _missing_in_class(c)
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield (f"{mod_name}.{name}.{meth_name}",
                           lambda f=meth: _missing_in_function(f))


CASES = dict(_cases())


def test_the_reference_has_modules() -> None:
    assert len(MODULES) >= 15 and "ohmdrive.scenario" in MODULES


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_parameter_is_documented(name: str) -> None:
    missing = CASES[name]()
    assert not missing, f"{name}: parameters without documentation: {', '.join(missing)}"


def test_the_check_finds_an_undocumented_parameter() -> None:
    def documented(a: int, b: int) -> int:
        """Add.

        Parameters
        ----------
        a
            One.
        b
            Two.
        """
        return a + b

    def undocumented(a: int, b: int) -> int:
        """Add.

        Parameters
        ----------
        a
            One.
        """
        return a + b

    assert _missing_in_function(documented) == []
    assert _missing_in_function(undocumented) == ["b"]
