"""Tire parameters (SPEC §2): the flexible-ring group and the rigid-ring group."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from . import _tirering
from ._fit import fit_tir
from .errors import as_real, parameter_error
from .tir import rigid_ring_from_tir

#: Magnitudes (SI) a non-zero Tire field may have: beyond them products of fields
#: overflow or underflow in the modal sums, and no tire is that far off.
MAGNITUDE = (1e-9, 1e12)

#: Field name -> (unit, description), in declaration order: derived from the core's
#: one field table (``_tirering.TIRE_FIELDS``: name, description, unit, may_be_zero).
FIELD_DOCS: dict[str, tuple[str, str]] = {
    name: (unit, doc) for name, doc, unit, _ in _tirering.TIRE_FIELDS
}


@dataclass(frozen=True)
class Tire:
    """Parameters of one tire, SI units (see ``FIELD_DOCS`` for each unit).

    Validated on construction by the core: every value finite; ``c_u, c_v, zeta_*,
    EI, p0, k_u, k_v`` may be zero, all others must be > 0; ``h0 < R`` and ``h < R``.
    Use :meth:`paper_205_55r16` for the paper's tire and :meth:`replace` to vary it.
    """

    b: float
    h: float
    rho: float
    R: float
    p0: float
    EI: float
    k_u: float
    k_v: float
    c_u: float
    c_v: float
    h0: float
    k_tread_n: float
    k_tread_t: float
    m_b: float
    k_bx: float
    k_bz: float
    k_bt: float
    I_b: float
    zeta_bx: float
    zeta_bz: float
    zeta_bt: float
    R_c: float
    k_tread_y: float = 1.0e7
    k_by: float = 6.9 * (2 * math.pi * 41.5) ** 2
    k_bgamma: float = 0.70656 / 2 * (2 * math.pi * 53.5) ** 2
    k_bpsi: float = 0.70656 / 2 * (2 * math.pi * 53.5) ** 2
    I_bx: float = 0.70656 / 2
    I_bz: float = 0.70656 / 2
    zeta_by: float = 0.04
    zeta_bgamma: float = 0.04
    zeta_bpsi: float = 0.04
    rim_half_width: float = 0.0825
    name: str = "custom"
    metadata: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise parameter_error("name", self.name, "a string")
        if not isinstance(self.metadata, Mapping):
            raise parameter_error("metadata", type(self.metadata).__name__, "a mapping")
        for f in fields(self):
            if f.name in ("name", "metadata"):
                continue
            value = as_real(getattr(self, f.name))
            if value is None:
                raise parameter_error(f.name, getattr(self, f.name), "a real number")
            object.__setattr__(self, f.name, value)
        _tirering.validate_tire(self)
        lo, hi = MAGNITUDE
        for key in FIELD_DOCS:
            v = abs(getattr(self, key))
            if v != 0.0 and not lo <= v <= hi:
                raise parameter_error(
                    key, getattr(self, key), f"0 or {lo:g} <= |value| <= {hi:g} (SI units)"
                )

    @classmethod
    def paper_205_55r16(cls) -> Tire:
        """The paper's 205/55R16 tire (SPEC §2; k'_E = k_Es/h0, k'_G = k_Gs/h0)."""
        values: dict[str, Any] = dict(_tirering.paper_tire())
        return cls(**values, name="paper 205/55R16")

    @classmethod
    def from_tir(cls, path: str | Path, base: Tire | None = None, *, fit: bool = True) -> Tire:
        """A whole tire from an MF-Tyre/MF-Swift ``.tir`` file (SPEC §8, §11).

        ``fit=True``: the rigid-ring group from the file; b = WIDTH, p0 = NOMPRES,
        R + h0 = UNLOADED_RADIUS; the flexible ring of ``base`` (default: the paper's
        tire), scaled to that size, fitted to the file's MF 6.1 load-deflection curve,
        vertical stiffness, contact length and rolling radius. ``metadata["fit"]`` says
        what was fitted and how well; :func:`tirering.fit.fit_tir` returns the whole
        :class:`~tirering.fit.FitResult` (residual and identifiability tables). Cached
        per file and modification time.

        ``fit=False``: the rigid-ring group from the file on the flexible ring of
        ``base``, untouched. UNLOADED_RADIUS, WIDTH, NOMPRES, FNOMIN and
        VERTICAL_STIFFNESS are kept in ``metadata``; see
        :func:`tirering.fit.vertical_stiffness_report` to compare stiffnesses."""
        p = _existing(path, (".tir",))
        base = base if base is not None else cls.paper_205_55r16()
        if not isinstance(base, Tire):
            raise parameter_error("base", base, "a tirering.Tire (e.g. Tire.paper_205_55r16())")
        if fit:
            return fit_tir(p, base).tire
        params, meta = rigid_ring_from_tir(p)
        name = f"{base.name} + rigid ring of {p.name}"
        return dataclasses.replace(base, name=name, metadata=meta, **params)

    @classmethod
    def from_file(cls, path: str | Path) -> Tire:
        """A tire from a file, by its suffix: ``.toml`` (:meth:`from_toml`) or ``.tir``
        (:meth:`from_tir`). Any other suffix, or a missing file, is a ParameterError."""
        p = _existing(path, (".toml", ".tir"))
        return cls.from_toml(p) if p.suffix.lower() == ".toml" else cls.from_tir(p)

    def replace(self, **changes: Any) -> Tire:
        """A copy with some fields changed (validated like a new tire)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            name = sorted(unknown)[0]
            raise parameter_error(name, changes[name], f"one of the Tire fields {list(FIELD_DOCS)}")
        return dataclasses.replace(self, **changes)

    @property
    def rho_a(self) -> float:
        """Mass per unit circumferential length rho b h (kg/m)."""
        return self.rho * self.b * self.h

    @property
    def free_radius(self) -> float:
        """Unloaded outer radius R + h0 (m)."""
        return self.R + self.h0

    def to_dict(self) -> dict[str, Any]:
        """Field name -> value, including ``name`` and ``metadata``."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["metadata"] = dict(self.metadata)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Tire:
        """Build from a mapping with every field (``name`` optional); unknown keys are errors."""
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise parameter_error(key, data[key], f"one of the Tire fields {list(FIELD_DOCS)}")
        for key in FIELD_DOCS:
            if key not in data:
                raise parameter_error(key, None, "present (every Tire field is required)")
        return cls(**dict(data))

    def to_toml(self, path: str | Path | None = None) -> str:
        """TOML text with a ``[tire]`` table (floats as ``repr``, so :meth:`from_toml`
        gives back exactly this tire and its metadata); also written to ``path`` if given.
        Metadata values may be strings, booleans, integers, floats and (nested)
        tables of those."""
        lines = ["[tire]", f"name = {_toml_string(self.name)}"]
        for key, (unit, doc) in FIELD_DOCS.items():
            value = getattr(self, key)
            lines.append(f"{key} = {value!r}  # {unit}: {doc}")
        if self.metadata:
            _toml_table(lines, "tire.metadata", self.metadata)
        text = "\n".join(lines) + "\n"
        if path is not None:
            try:
                Path(path).write_text(text, encoding="utf-8")
            except OSError as e:
                raise parameter_error(
                    "path", str(path), f"a writable file ({e.strerror})"
                ) from None
        return text

    @classmethod
    def from_toml(cls, source: str | Path) -> Tire:
        """Read a tire from a TOML file path or TOML text with a ``[tire]`` table."""
        if isinstance(source, Path) or _is_path(source):
            text = _existing(source, (".toml",)).read_text(encoding="utf-8")
        else:
            text = str(source)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise parameter_error("source", str(source)[:80], f"valid TOML ({e})") from None
        if not isinstance(data.get("tire"), dict):
            raise parameter_error("tire", None, "a [tire] table in the TOML document")
        return cls.from_dict(data["tire"])


def _existing(path: str | Path, suffixes: tuple[str, ...]) -> Path:
    """``path`` as a Path if it names an existing file with one of ``suffixes``."""
    p = Path(path)
    allowed = "an existing file ending in " + " or ".join(suffixes)
    if p.suffix.lower() not in suffixes or not p.is_file():
        raise parameter_error("path", str(path), allowed)
    return p


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: object) -> str:
    if not isinstance(key, str):
        raise parameter_error("metadata", key, "string keys")
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_value(key: str, value: object) -> str:
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # 'inf' and 'nan' are TOML too
    raise parameter_error(f"metadata.{key}", value, "a string, bool, int, float or table")


def _toml_table(lines: list[str], name: str, table: Mapping[str, Any]) -> None:
    """Append ``[name]`` with the scalars of ``table``, then its sub-tables."""
    lines += ["", f"[{name}]"]
    subtables = []
    for key, value in table.items():
        if isinstance(value, Mapping):
            subtables.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(str(key), value)}")
    for key, value in subtables:
        _toml_table(lines, f"{name}.{_toml_key(key)}", value)


def _is_path(source: str) -> bool:
    return "\n" not in source and "=" not in source and "[" not in source


def _toml_string(s: str) -> str:
    """A TOML basic string (JSON's escapes are all valid TOML escapes)."""
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")
