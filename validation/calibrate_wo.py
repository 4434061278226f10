"""Neuromechanical pumping across Wo with `k_muscle: calibrate` against `auto` (issue 43).

`auto` takes k_muscle from the grid by the law fitted for a peak contraction
of 0.80 at Wo = 1 (docs/studies/contraction.md) and holds it at every Wo;
`calibrate` finds, for each scene, the k_muscle whose first beat contracts
0.80 +- 0.02 (sweepib.run.calibration). This runs the neuromechanical Wo
sweep of sweeps/wo.yaml both ways at the `standard` preset (sweep
`calibrate-wo`) and, at 256 x 160 (same box, 4 periods), at Wo 0.3, 1 and 8
(sweep `calibrate-wo-fine`), and writes docs/studies/calibrate_wo.md: the
calibration's cost, its k_muscle and achieved contraction at each Wo, the
contraction of every beat of the runs, and u_mean both ways.

    .venv/bin/python -m validation.calibrate_wo [--jobs 1] [--parts standard fine] [--analyse-only]

Jobs under results/bench/calibrate-wo/ and calibrate-wo-fine/ (resumable), the
calibrations cached in results/bench/_calibration/, cubes results/bench/calibrate-wo*.nc.
"""
from __future__ import annotations

import math

import numpy as np

from sweepib import io
from sweepib.run.calibration import K_SPAN, MAX_RUNS
from sweepib.study.executors import run_sweep
from validation.lib.pages import BENCH, DOCS, SWEEP_SCENES, fmt, kept_cube, opening, parts_parser, write_page

# what the kept runs show (the page's headline): restate it when the study is rerun
HEADLINE = ("At `standard`, `calibrate` brings the first beat within 0.80 ± 0.02 at Wo 0.3-8 (0.781-0.811; `auto`: "
            "0.699-0.916) with k_muscle from 3.1x the law's 5780 N/m^3 at Wo 0.3 down to its bound, 1/30, at Wo 8, and "
            "ends `bound` at Wo 16 (0.853 at 1/30); its u_mean rises from 0.135 U to 1.86 U at Wo 2 and falls to 0.042 U "
            "at Wo 8 (`auto`: 0.112 U to 3.76 U); at 256 x 160 it converges at Wo 1 only (Wo 0.3 `unstable`, Wo 8 "
            "`budget`); `auto` stays the default.")

OUT = BENCH
SCENE = str(SWEEP_SCENES / "neuromechanical.yaml")
WOS = [0.3, 0.5, 1, 2, 4, 8, 16]
FINE_WOS = [0.3, 1, 8]
TARGET, TOLERANCE = 0.8, 0.02
MARKER = "<!-- calibrate-wo-tables:end -->"


def sweep(name="calibrate-wo", wos=WOS, grid=None) -> dict:
    """The neuromechanical Wo sweep of sweeps/wo.yaml at the `standard` preset, both ways
    (``grid``: (nx, ny) instead of the preset's)."""
    extra = {"grid.nx": grid[0], "grid.ny": grid[1]} if grid else {}
    return {"name": name, "scenes": {"mechanism": {"neuromechanical": SCENE}}, "preset": "standard",
            "set": {"time.frequency": 1.0, **extra},
            "grid": {"mechanism.k_muscle": ["calibrate", "auto"], "fluid.wo": list(wos)}}


PARTS = {"standard": sweep(), "fine": sweep("calibrate-wo-fine", FINE_WOS, (256, 160))}


def _cell(cube, k, wo):
    return cube.sel(mechanism="neuromechanical", k_muscle=k, wo=wo)


def _num(x, name):
    return float(x[name]) if name in x else math.nan


def table(cube, title) -> list[str]:
    wos = cube.wo.values.tolist()
    lines = [title, "",
             "| Wo | k_muscle auto | contraction per beat, auto | u_mean auto | k_muscle calibrated | first-beat "
             "contraction (calibration) | runs | calibration wall (s) | contraction per beat, calibrated | "
             "u_mean calibrated | calibrated against auto | job wall, calibrated (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for w in wos:
        a, c = _cell(cube, "auto", w), _cell(cube, "calibrate", w)
        ok_a, ok_c = str(a.status.values) == "ok", str(c.status.values) == "ok"
        beats = lambda x, ok: (", ".join(f"{v:.3f}" for v in x.contraction_pulse.values if np.isfinite(v))
                               if ok else str(x.status.values))
        rel = float(c.u_mean) / float(a.u_mean) - 1 if ok_a and ok_c else math.nan
        k_c = _num(c, "run_k_muscle")
        if not ok_c and math.isnan(k_c):
            k_c = math.nan
        lines.append(
            f"| {w:g} | {fmt(_num(a, 'run_k_muscle'), '{:.4g}')} | {beats(a, ok_a)} | "
            f"{fmt(float(a.u_mean), '{:.3f}') if ok_a else a.status.values} | {fmt(k_c, '{:.4g}')} | "
            f"{fmt(_num(c, 'calibration_contraction'), '{:.3f}')} | {fmt(_num(c, 'calibration_runs'), '{:.0f}')} | "
            f"{fmt(_num(c, 'calibration_wall'), '{:.0f}')} | {beats(c, ok_c)} | "
            f"{fmt(float(c.u_mean), '{:.3f}') if ok_c else (str(c.reason.values) or str(c.status.values))} | {fmt(rel, '{:+.1%}')} | "
            f"{fmt(float(c.job_time), '{:.0f}')} |")
    return lines


def main():
    ap = parts_parser(__doc__, PARTS)
    args = ap.parse_args()
    if not args.analyse_only:
        for part in args.parts:
            rep = run_sweep(PARTS[part], results=OUT, n_jobs=args.jobs, progress=False)
            print(rep.summary())
    std = io.read(kept_cube(PARTS["standard"], OUT))
    lines = opening("Neuromechanical pumping across Wo at the requested contraction: `k_muscle: calibrate` "
                    "against `auto`", HEADLINE, ".venv/bin/python -m validation.calibrate_wo --analyse-only")
    lines += table(std, "`standard` (128 x 80), sweep `calibrate-wo`.")
    fine_nc = OUT / f"{PARTS['fine']['name']}.nc"
    if (OUT / PARTS["fine"]["name"]).exists() or fine_nc.exists():
        fine = io.read(kept_cube(PARTS["fine"], OUT))
        lines += ["", *table(fine, "256 x 160 (the same box, 4 periods), sweep `calibrate-wo-fine`.")]
    lines += ["", "## Method", "",
              "Command: `.venv/bin/python -m validation.calibrate_wo` (jobs under `results/bench/calibrate-wo/` "
              "and `calibrate-wo-fine/`, calibrations cached in `results/bench/_calibration/`, cubes "
              "`results/bench/calibrate-wo*.nc`). The neuromechanical scene of `sweeps/wo.yaml` at 1 Hz, "
              "preset `standard` (128 x 80, cropped box, 4 periods, divergence-free coupling), `k_muscle: auto` "
              f"and `k_muscle: calibrate` (first beat within ± {TOLERANCE:g} of {TARGET:g}, at most {MAX_RUNS} "
              f"one-beat runs, k_muscle within auto / {K_SPAN:g} ... auto x {K_SPAN:g}; "
              "`sweepib.run.calibration`). A beat's contraction is 1 - (the smallest gap over the heart in that "
              "period) / d; a failed calibration makes no run, and its row gives the calibration's status and "
              "nearest try."]
    page = DOCS / "calibrate_wo.md"
    write_page(page, "\n".join(lines) + "\n\n", MARKER)
    print(page)


if __name__ == "__main__":
    main()
