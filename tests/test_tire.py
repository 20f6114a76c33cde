"""Tire parameter object: paper values, replace, dict/TOML round trip."""

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import tirering as tr


def test_paper_values(tire):
    assert tire.k_tread_n == pytest.approx(3.3e5 / 0.0125)
    assert tire.k_tread_t == pytest.approx(3.93e5 / 0.0125)
    assert tire.I_b == pytest.approx(6.9 * 0.32**2)
    assert tire.rho_a == pytest.approx(1600 * 0.172 * 0.018)


def test_frozen_and_replace(tire):
    with pytest.raises(dataclasses.FrozenInstanceError):
        tire.k_u = 1.0  # type: ignore[misc]
    t2 = tire.replace(c_u=0.0)
    assert t2.c_u == 0.0 and tire.c_u == 200.0


def test_dict_and_toml_round_trip(tire, tmp_path):
    assert tr.Tire.from_dict(tire.to_dict()) == tire
    text = tire.to_toml()
    assert tr.Tire.from_toml(text) == tire
    path = tmp_path / "tire.toml"
    path.write_text(text)
    assert tr.Tire.from_toml(path) == tire
    assert tr.Tire.from_toml(str(path)) == tire


def test_toml_missing_field(tire):
    d = tire.to_dict()
    del d["k_u"]
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_dict(d)
    assert info.value.parameter == "k_u"


def _random_tire(tire, rng):
    """The paper's tire with every float field perturbed to a full-precision value."""
    changes = {k: getattr(tire, k) * (1.0 + 0.2 * rng.uniform(-1, 1)) for k in tr.FIELD_DOCS}
    changes["zeta_bt"] = 0.0
    return tire.replace(**changes, name='odd "name" \\ with\nnewline, tab\t, é, \x7f')


def test_toml_round_trip_is_exact_with_metadata(tire, tmp_path):
    rng = np.random.default_rng(7)
    meta = {
        "FNOMIN": 6752.0,
        "count": 3,
        "flag": True,
        "tiny": 5e-324,
        "third": 1.0 / 3.0,
        "source": "C:\\tires\\my file.tir",
        "key with space": "x",
        "fit": {"max_rel_error": 0.0123, "free": "EI, k_u", "nested": {"a": -0.0}},
    }
    for _ in range(5):
        t = dataclasses.replace(_random_tire(tire, rng), metadata=meta)
        path = tmp_path / "t.toml"
        text = t.to_toml(path)
        assert path.read_text(encoding="utf-8") == text
        for back in (tr.Tire.from_toml(path), tr.Tire.from_toml(text), tr.Tire.from_file(path)):
            assert back == t and back.name == t.name
            for k in tr.FIELD_DOCS:  # bit for bit, not approximately
                assert getattr(back, k).hex() == getattr(t, k).hex()
            assert back.metadata == meta
            assert type(back.metadata["count"]) is int
            assert math.copysign(1.0, back.metadata["fit"]["nested"]["a"]) == -1.0


def test_to_toml_without_path_returns_text_only(tire, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = tire.to_toml()
    assert text.startswith("[tire]\n") and list(tmp_path.iterdir()) == []


def test_from_file_dispatches_on_suffix(tire, tmp_path):
    tir = Path(__file__).parent / "data" / "small_rigid_ring.tir"
    assert tr.Tire.from_file(tir) == tr.Tire.from_tir(tir)
    upper = tmp_path / "TIRE.TOML"
    tire.to_toml(upper)
    assert tr.Tire.from_file(upper) == tire


@pytest.mark.parametrize("name", ["missing.toml", "missing.tir", "tire.json", "tire"])
def test_from_file_bad_path(tmp_path, name):
    path = tmp_path / name
    if name in ("tire.json", "tire"):
        path.write_text("[tire]\n")
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_file(path)
    assert info.value.parameter == "path"
    assert ".toml" in info.value.allowed and ".tir" in info.value.allowed


def test_from_toml_errors(tmp_path):
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_toml(tmp_path / "nope.toml")
    assert info.value.parameter == "path"
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_toml("[tire]\nb = = 1\n")
    assert info.value.parameter == "source"
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_toml("[other]\nb = 1.0\n")
    assert info.value.parameter == "tire"
    with pytest.raises(tr.ParameterError) as info:
        dataclasses.replace(tr.Tire.paper_205_55r16(), metadata={"x": [1, 2]}).to_toml()
    assert info.value.parameter == "metadata.x"


def _imports(path: Path, lazy: bool) -> set[str]:
    """Sibling modules of the package imported in ``path`` at module level (and, with
    ``lazy``, also inside functions), except under ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for b in node.body for n in ast.walk(b)}
        if not lazy and isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            skip |= {id(n) for n in ast.walk(node)}
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and id(node) not in skip:
            if node.module:
                out.add(node.module.split(".")[0])
            else:
                out |= {a.name for a in node.names}
    return out


def test_no_import_cycle_through_the_tire_modules():
    """tire.py -> tir.py -> rolling.py -> tire.py was a cycle (issue #7), and tire.py
    -> _fit.py -> units.py -> tire.py another (issue #18, held open by a lazy import):
    the .tir reader is a parser, Tire knows nothing of fitting (``Tire.from_tir``
    delegates to the fitter tirering.fit installs). Imports inside functions count."""
    pkg = Path(tr.__file__).parent
    graph = {p.stem: _imports(p, lazy=True) for p in pkg.glob("*.py")}
    assert "rolling" in graph["fit"] and "tire" in graph["units"]  # real imports seen

    def reach(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for m in graph.get(todo.pop(), ()):
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return seen

    for module in ("tire", "tir", "_fit", "fit"):
        assert module not in reach(module), f"{module} imports itself through {reach(module)}"
    assert reach("tir") <= {"errors", "_tirering"}
    assert reach("tire") <= {"errors", "tir", "_tirering"}


def test_from_tir_delegates_to_the_fit(monkeypatch):
    """Tire.from_tir(fit=True) calls the fitter tirering.fit installed, with the path
    and the base tire, and returns its tire."""
    from tirering import tire as tire_module

    calls = []
    paper = tr.Tire.paper_205_55r16()
    monkeypatch.setattr(tire_module, "_tir_fitter", lambda p, b: calls.append((p, b)) or paper)
    path = Path(__file__).parent / "data" / "small_rigid_ring.tir"
    assert tr.Tire.from_tir(path) is paper
    assert calls == [(path, paper)]


def test_toml_without_an_optional_field_reads_as_the_default(tire):
    """A tire file written before ``tread_softening`` existed reads as the linear tread."""
    text = "\n".join(
        line for line in tire.to_toml().splitlines() if not line.startswith("tread_softening")
    )
    assert tr.Tire.from_toml(text) == tire and tire.tread_softening == 0.0


@pytest.mark.parametrize(
    "changes, parameter, hint",
    [
        ({"R": 316.0}, "R", "mm"),
        ({"b": 205.0}, "b", "mm"),
        ({"R_c": 203.2}, "R_c", "mm"),
        ({"p0": 2.4e11}, "p0", "Pa"),
        ({"name": 5}, "name", "string"),
        ({"metadata": 5}, "metadata", "mapping"),
    ],
)
def test_tire_fields_in_another_unit_or_type_are_refused(changes, parameter, hint):
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.paper_205_55r16().replace(**changes)
    assert info.value.parameter == parameter and hint in str(info.value)


def test_tire_field_units_are_si_lengths_where_they_are_lengths():
    """The field table is the one source of units: every length field says m."""
    units = {name: unit for name, (unit, _doc) in tr.tire.FIELD_DOCS.items()}
    assert {k for k, u in units.items() if u == "m"} == {
        "b",
        "h",
        "R",
        "h0",
        "R_c",
        "rim_half_width",
    }


def test_to_toml_into_an_unwritable_place_is_a_parameter_error(tmp_path):
    tire = tr.Tire.paper_205_55r16()
    for bad in (tmp_path, tmp_path / "no" / "such" / "x.toml"):
        with pytest.raises(tr.ParameterError) as info:
            tire.to_toml(bad)
        assert info.value.parameter == "path"


def test_from_tir_base_must_be_a_tire():
    path = Path(__file__).parent / "data" / "small_rigid_ring.tir"
    with pytest.raises(tr.ParameterError) as info:
        tr.Tire.from_tir(path, base="paper", fit=False)
    assert info.value.parameter == "base"
