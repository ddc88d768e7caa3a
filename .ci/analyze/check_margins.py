"""Margins of `pmsm analyze` against python-control's on the same frequency-response data.

Each argument is a `margins/` directory: freqresp.csv (omega, re, im, mag_db, phase_deg, thd:
the loop transfer L at the plant input) and margins.json (ours). The FRD is built with
`control.frd(L, omega, smooth=True)` (a spline between the points, which python-control's
crossover search needs); its `stability_margins` must agree with ours: gain margin within
3 %, phase margin within 1 degree, crossover frequencies within 3 %. Exits 1 on any
disagreement or if a margin exists in one and not the other.
"""
import csv
import json
import math
import sys

import control
import numpy as np

REL, PM_DEG = 0.03, 1.0


def load(d):
    with open(f"{d}/freqresp.csv") as f:
        rows = list(csv.DictReader(f))
    w = np.array([float(r["omega"]) for r in rows])
    h = np.array([complex(float(r["re"]), float(r["im"])) for r in rows])
    with open(f"{d}/margins.json") as f:
        ours = json.load(f)["margins"]
    return w, h, ours


def present(x):
    return x is not None and math.isfinite(x) and x > 0 and not math.isinf(x)


def main(dirs):
    failed = False
    for d in dirs:
        w, h, ours = load(d)
        sys_frd = control.frd(h, w, smooth=True)
        gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys_frd)
        theirs = {
            "gain_margin": gm,
            "phase_margin": pm,
            "phase_crossover": wpc,
            "gain_crossover": wgc,
        }
        print(f"{d}: python-control {control.__version__}")
        for key, tol, rel in [
            ("gain_margin", REL, True),
            ("phase_crossover", REL, True),
            ("phase_margin", PM_DEG, False),
            ("gain_crossover", REL, True),
        ]:
            a, b = ours.get(key), theirs[key]
            a_ok, b_ok = present(a), present(b)
            if a_ok != b_ok:
                ok = False
            elif not a_ok:
                ok = True
            else:
                ok = abs(a / b - 1) <= tol if rel else abs(a - b) <= tol
            failed |= not ok
            print(f"  {key:16} ours {a!s:>22}  python-control {b!s:>22}  {'ok' if ok else 'DIFFERENT'}")
    if failed:
        print("MARGINS DISAGREE with python-control", file=sys.stderr)
        sys.exit(1)
    print("margins agree with python-control")


if __name__ == "__main__":
    main(sys.argv[1:])
