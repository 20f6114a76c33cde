"""Worked fits of docs/tire.md: lab-style measurements of a tire that is not the paper's,
and the shared MF 6.1 property file. Prints the residual and identifiability tables and
writes the model-vs-target figures ``docs/fig_fit_lab.png`` and ``docs/fig_fit_mf61.png``.

Run: ``python benches/fit_examples.py [OUT_DIR]`` (default: docs/).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

import tirering as tr
from tirering.plot import _FIT_PANELS, fit_curves, fit_load_grid

ROOT = Path(__file__).resolve().parents[1]
MF61 = ROOT / "tests" / "data" / "MagicFormula61_Parameters.tir"


def lab_targets(seed: int = 1) -> tuple[tr.Tire, pd.DataFrame]:
    """Lab-style data of a 'measured' tire (the paper's with five fields changed by
    15-40 %): a load-deflection test on the uniformity machine's fixed spindle
    (deflection at 2..6 kN, tangent stiffness at 4 kN), footprints (contact length),
    a rolling-radius run and a modal test of the free tire (ring modes n = 1..6),
    each with 1 % (modes 0.5 %) Gaussian measurement noise."""
    paper = tr.Tire.paper_205_55r16()
    truth = paper.replace(EI=2.8, k_u=5.0e5, k_v=2.3e5, k_tread_n=3.3e7, h0=0.0105)
    truth = truth.replace(R=paper.free_radius - truth.h0, name="lab tire")
    rng = np.random.default_rng(seed)
    rows = [{"quantity": "free_radius", "value": truth.free_radius}]
    for load in (2000.0, 3000.0, 4000.0, 5000.0, 6000.0):
        s = tr.static_state(truth, load, 0.0)
        rows.append({"quantity": "deflection", "value": s["deflection"], "load": load})
        if load in (2000.0, 4000.0, 6000.0):
            rows.append({"quantity": "contact_length", "value": s["contact_length"], "load": load})
        if load == 4000.0:
            rows.append(
                {
                    "quantity": "vertical_stiffness",
                    "value": s["tangent_vertical_stiffness"],
                    "load": load,
                }
            )
            rows.append(
                {"quantity": "effective_radius", "value": s["effective_radius"], "load": load}
            )
    f = tr.natural_frequencies(truth, n_max=6).f_rot_fwd.to_numpy()
    rows += [
        {"quantity": "frequency", "value": f[n], "n": n, "sd": 0.005 * f[n]} for n in range(1, 7)
    ]
    df = pd.DataFrame(rows)
    noisy = df.quantity != "free_radius"
    rel = np.where(df.quantity == "frequency", 0.005, 0.01)
    df.loc[noisy, "value"] *= 1 + rel[noisy] * rng.standard_normal(int(noisy.sum()))
    return truth, df


def model_curves(result: tr.fit.FitResult, loads: np.ndarray) -> pd.DataFrame:
    """The fitted tire's coupled static state at each load, for :func:`fit_curves`."""
    keys = [key for key, _, _ in _FIT_PANELS.values()]
    states = [tr.static_state(result.tire, float(f), 0.0) for f in loads]
    return pd.DataFrame({"load": loads, **{k: [getattr(s, k) for s in states] for k in keys}})


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    truth, targets = lab_targets()
    lab = tr.fit_tire(targets, start=tr.Tire.paper_205_55r16())
    print("== lab-style targets, start: the paper's tire")
    print(lab.report())
    ident = lab.identifiability.set_index("parameter")
    ident["truth"] = [getattr(truth, p) for p in ident.index]
    ident["error"] = ident.value / ident.truth - 1
    print(ident[["value", "truth", "error", "rel_se", "determined"]].to_string())
    model = model_curves(lab, fit_load_grid(lab))
    fit_curves(lab, model, title="lab-style targets: fitted ring vs measurements").savefig(
        out / "fig_fit_lab.png", dpi=120
    )

    mf = tr.fit_tir(MF61)
    print("\n== MF 6.1 file", MF61.name)
    print(mf.report())
    fz0 = mf.tire.metadata["FNOMIN"]
    reference = pd.DataFrame(
        tr.fit.mf61_targets(MF61, np.linspace(0.2, 1.6, 15), stiffness_at_every_load=True)
    )
    loads = np.linspace(0.2, 1.6, 12) * fz0
    fit_curves(
        mf, model_curves(mf, loads), reference=reference, title=f"{MF61.name}: ring vs MF 6.1"
    ).savefig(out / "fig_fit_mf61.png", dpi=120)
    print(f"wrote {out / 'fig_fit_lab.png'} and {out / 'fig_fit_mf61.png'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs")
