"""Every public name of tirering has a docstring, and every float parameter of a public
function says its unit.

Public names: ``tirering.__all__`` and, for every module of the package, its
``__all__`` or else the functions and classes it defines without a leading underscore;
for a public class also its public methods and properties defined in tirering. A float
parameter (annotated ``float``, ``float | None``, ...) says its unit when its name
carries one (``speed_kmh``, ``angle_deg``, ``amplitude_mm``), when the docstring
names the parameter and a unit follows within the same sentence (an SI symbol: m, N,
N/m, kg, s, rad, Hz, ...; ``deg``, ``km/h``, ``%``; or a word for a plain number:
fraction, ratio, relative, dimensionless, factor), when the docstring refers to another
function (``as :func:`simulate```) that gives it, or when the parameter is one of the
shared options whose checker in :mod:`tirering.units` (``units.window``,
``units.node_spacing`` ...) documents it, once for every function.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import typing
from collections.abc import Callable, Iterator
from types import ModuleType

import pytest

import tirering
from tirering import units

#: Unit tokens accepted after a parameter's name in its docstring.
UNITS = (
    r"m|mm|N|kN|N\s?m|N/m|N/m\^?2|N/m²|kg|g|s|rad|rad/s|Hz|deg|km/h|m/s|kg\s?m\^?2|kg m²"
    r"|Pa|kPa|bar|N\s?s/m|N\s?m/rad|%|1"
)
UNIT = re.compile(rf"(?<![\w/])({UNITS})(?![\w/])")
PLAIN = re.compile(
    r"fraction|ratio|relative|dimensionless|factor|[Pp]ercent|per unit|SI|units?\b|"
    r"same unit|of the signal|in N|in m\b|a probability|quantile",
)
#: A parameter name that carries its unit.
NAMED_UNIT = re.compile(r"_(kmh|deg|mm|m|kg|g|n|hz|s|rad|pct|percent)$")


def _modules() -> list[ModuleType]:
    mods = [tirering]
    for info in pkgutil.walk_packages(tirering.__path__, "tirering."):
        if info.name.rsplit(".", 1)[-1].startswith("_"):
            continue
        mods.append(importlib.import_module(info.name))
    return mods


def _public(module: ModuleType) -> Iterator[tuple[str, object]]:
    names = getattr(module, "__all__", None)
    if names is None:
        names = [
            n
            for n, obj in vars(module).items()
            if not n.startswith("_")
            and (inspect.isfunction(obj) or inspect.isclass(obj))
            and getattr(obj, "__module__", "") == module.__name__
        ]
    for n in names:
        yield f"{module.__name__}.{n}", getattr(module, n)


def public_objects() -> dict[str, object]:
    """Every public function, class, method and property of tirering by its name."""
    found: dict[str, object] = {}
    for module in _modules():
        for name, obj in _public(module):
            if not (inspect.isfunction(obj) or inspect.isclass(obj) or inspect.isbuiltin(obj)):
                continue  # constants: documented by the #: comment above them
            found.setdefault(name, obj)
            if inspect.isclass(obj) and obj.__module__.startswith("tirering"):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, staticmethod | classmethod):
                        member = member.__func__
                    if inspect.isfunction(member) or isinstance(member, property):
                        found.setdefault(f"{name}.{attr}", member)
    return found


OBJECTS = public_objects()


def _doc(obj: object) -> str:
    return inspect.getdoc(obj) or ""


def _is_float(annotation: object) -> bool:
    if annotation is float:
        return True
    if isinstance(annotation, str):
        return bool(re.fullmatch(r"float(\s*\|\s*None)?|None\s*\|\s*float", annotation))
    return float in typing.get_args(annotation) and all(
        a in (float, type(None)) for a in typing.get_args(annotation)
    )


def says_unit(name: str, doc: str, seen: frozenset[str] = frozenset()) -> bool:
    """The docstring gives the unit of parameter ``name`` (itself, through a function
    it refers to, or through the shared option's checker in tirering.units)."""
    if NAMED_UNIT.search(name):
        return True
    for m in re.finditer(rf"(?<![\w.]){re.escape(name)}(?!\w)", doc):
        sentence = re.split(r"(?<=[.;])\s", doc[m.end() : m.end() + 160], maxsplit=1)[0]
        if UNIT.search(sentence) or PLAIN.search(sentence):
            return True
    for ref in re.findall(r":(?:func|meth):`~?([\w.]+)`", doc):
        target = _lookup(ref)
        if target is not None and ref not in seen and name in _parameters(target):
            if says_unit(name, _doc(target), seen | {ref}):
                return True
    checker = getattr(units, name, None)
    return callable(checker) and bool(UNIT.search(_doc(checker)) or PLAIN.search(_doc(checker)))


def _lookup(ref: str) -> object | None:
    """The public object a docstring reference names (``simulate``, ``Tire.from_tir``)."""
    for name, obj in OBJECTS.items():
        if name == ref or name.endswith("." + ref):
            return obj
    return None


def _parameters(obj: object) -> list[str]:
    try:
        return list(inspect.signature(obj).parameters)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []


def float_parameters(obj: Callable[..., object]) -> list[str]:
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p.name for p in sig.parameters.values() if _is_float(p.annotation)]


def test_the_walk_finds_the_api():
    assert {
        "tirering.solve_contact",
        "tirering.montecarlo.run",
        "tirering.casefile.read_case",
    } <= set(OBJECTS)
    assert "tirering.plot.exceedance_plot" in OBJECTS
    assert "tirering.Tire.from_tir" in OBJECTS


def test_the_unit_check_can_fail():
    assert says_unit("load", "Solve at ``load`` (N).")
    assert says_unit("speed_kmh", "")
    assert not says_unit("load", "Solve at the given load.")
    assert not says_unit("radius", "The ``radius`` of the drum. In m it is 0.4.")
    assert float_parameters(lambda x, y: None) == []

    def f(a: float, b: int, c: float | None = None) -> None: ...

    assert float_parameters(f) == ["a", "c"]


MISSING = sorted(n for n, obj in OBJECTS.items() if not _doc(obj).strip())


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_public_name_has_a_docstring(name):
    assert _doc(OBJECTS[name]).strip(), f"{name} has no docstring"


CALLABLES = sorted(
    n for n, obj in OBJECTS.items() if inspect.isfunction(obj) and float_parameters(obj)
)


@pytest.mark.parametrize("name", CALLABLES)
def test_float_parameters_say_their_unit(name):
    obj = OBJECTS[name]
    doc = _doc(obj)
    missing = [p for p in float_parameters(obj) if not says_unit(p, doc)]
    assert not missing, f"{name}: no unit for float parameter(s) {missing} in its docstring"
