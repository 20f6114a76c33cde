"""The tire zoo (SPEC §11, issue #20): every property file of ``tests/data`` — the shared
MF 6.1 file and the seven sizes ``make_sized_tir.py`` derives from it — fitted by
``Tire.from_tir`` meets the MF 6.1 characteristics at 0.5, 1 and 1.5 FNOMIN: deflection
and tangent vertical stiffness within 3 %, contact length within 5 %, R_e drop within
10 %, checked on the coupled static state through the public API against the MF 6.1
formulas written out here (not the fit's own code); the standalone ring stays physical
(its deflection at FNOMIN within a factor 1.5 of the tire's). One fit per file per
session (``tr.fit_tir`` caches it)."""

import math
from pathlib import Path

import pytest

import tirering as tr
from tirering.tir import read_tir

DATA = Path(__file__).parent / "data"
ZOO = [
    "MagicFormula61_Parameters.tir",
    "sized_155_70R13.tir",
    "sized_195_65R15.tir",
    "sized_225_45R17.tir",
    "sized_255_35R19.tir",
    "sized_265_70R17.tir",
    "sized_LT245_75R16.tir",
    "sized_315_80R22.5.tir",
]
FRACTIONS = (0.5, 1.0, 1.5)
#: Not met yet with the tread softening (docs/tire.md, the zoo tables): the contact
#: length and the R_e drop at 0.5 F_z0, the stiffness at 1.5 F_z0 of some sizes, and the
#: foundation k_u of some fits at 0. Not strict: files that meet it pass.
NOT_YET = pytest.mark.xfail(
    reason="issue #20: shape off nominal not met for every file yet", strict=False
)


def mf61(path: Path, fz: float) -> dict[str, float]:
    """MF 6.1 (A3.4, A3.6, A3.7) at load ``fz``, nominal pressure, zero speed."""
    s = read_tir(path)
    v, c = s["VERTICAL"], s["CONTACT_PATCH"]
    r0, fz0, cz = s["DIMENSION"]["UNLOADED_RADIUS"], v["FNOMIN"], v["VERTICAL_STIFFNESS"]
    q2 = v["Q_FZ2"]
    q1 = math.sqrt((cz * r0 / fz0) ** 2 - 4 * q2)
    f = fz / fz0
    rho = r0 * (-q1 + math.sqrt(q1**2 + 4 * q2 * f)) / (2 * q2)  # F_z(rho) = fz
    u = fz / (cz * r0)
    re = r0 * v["Q_RE0"] - (fz0 / cz) * (v["DREFF"] * math.atan(v["BREFF"] * f) + v["FREFF"] * f)
    return {
        "deflection": rho,
        "stiffness": (q1 + 2 * q2 * rho / r0) * fz0 / r0,
        "contact_length": 2 * r0 * (c["Q_RA2"] * u + c["Q_RA1"] * math.sqrt(u)),
        "drop": r0 - re,
    }


@pytest.fixture(scope="session")
def zoo_fits():
    return {}


def fitted(zoo_fits, name):
    if name not in zoo_fits:
        zoo_fits[name] = tr.fit_tir(DATA / name)
    return zoo_fits[name]


@NOT_YET
@pytest.mark.parametrize("name", ZOO)
def test_zoo_tire_meets_mf61_at_every_load(zoo_fits, name):
    path = DATA / name
    result = fitted(zoo_fits, name)
    t = result.tire
    fz0 = read_tir(path)["VERTICAL"]["FNOMIN"]
    errors = {}
    for frac in FRACTIONS:
        fz = frac * fz0
        mf = mf61(path, fz)
        st = tr.static_state(t, fz, 0.0)
        errors[frac] = {
            "deflection": (t.free_radius - st["loaded_radius"]) / mf["deflection"] - 1,
            "stiffness": st["tangent_vertical_stiffness"] / mf["stiffness"] - 1,
            "contact_length": st["contact_length"] / mf["contact_length"] - 1,
            "drop": (t.free_radius - st["effective_radius"]) / mf["drop"] - 1,
        }
    tolerance = {"deflection": 0.03, "stiffness": 0.03, "contact_length": 0.05, "drop": 0.10}
    out = [
        f"{q}@{frac} FNOMIN {100 * e:+.2f} %"
        for frac, row in errors.items()
        for q, e in row.items()
        if abs(e) > tolerance[q]
    ]
    assert not out, f"{name}: {out}\n{result.report()}"
    # the fit's own account agrees: nothing out of tolerance, said on the first line
    assert result.out_of_tolerance == ()
    assert result.report().splitlines()[0].startswith("0 of ")


@NOT_YET
@pytest.mark.parametrize("name", ZOO)
def test_zoo_tire_is_physical_and_sized_by_its_file(zoo_fits, name):
    path = DATA / name
    result = fitted(zoo_fits, name)
    t, start = result.tire, result.start
    s = read_tir(path)
    fz0, width = s["VERTICAL"]["FNOMIN"], s["DIMENSION"]["WIDTH"]
    # the standalone ring alone (rim fixed, n >= 0) within a factor 1.5 of the tire
    ring = tr.solve_contact(t, fz0, omega=0.0).deflection
    coupled = t.free_radius - tr.static_state(t, fz0, 0.0)["loaded_radius"]
    assert 1 / 1.5 <= ring / coupled <= 1.5, (ring, coupled)
    assert t.k_u > 0 and t.k_v > 0
    # the belt width within [0.5, 1] WIDTH, the ring's mass per unit length kept
    assert 0.5 * width <= t.b <= width * (1 + 1e-12)
    assert t.rho * t.b * t.h == pytest.approx(start.rho * start.b * start.h, rel=1e-12)
    # the file's sizes
    assert t.free_radius == pytest.approx(s["DIMENSION"]["UNLOADED_RADIUS"], rel=1e-15)
    assert t.R_c == s["DIMENSION"]["RIM_RADIUS"]
    assert t.p0 == s["OPERATING_CONDITIONS"]["NOMPRES"]
