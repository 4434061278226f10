"""The issue's goal, measured in one command: `make sweep-wo` at `standard`, timed from a fresh clone,
and each of its u_mean against the finest kept run of the same scene.

The run clones the repository's HEAD (what has landed, not the work tree)
into a temporary folder, times `make venv` (the package and its
dependencies; pip's wheel cache is not cleared) and then `make sweep-wo`
(3 mechanisms x 7 Wo, 2 jobs at a time, every job run afresh with an empty
numba cache), and keeps the sweep's cube as results/bench/goal-wo.nc with
the times, the commit and the load average before it as attributes (part
``timing``, about 13 minutes on this 2-core machine: a timing, run it
alone). Part ``roundoff`` runs the same sweep with FFTW's measured plans
instead of the default shipped ones (sweep `goal-roundoff`, another 9
minutes): the same arithmetic in another order (measured plans differ from
process to process, docs/studies/planner.md), so what moves is roundoff, grown by
the flow.

The page compares every cell of that cube with the finest run kept in
results/ for the same mechanism and Wo as `standard` runs it (kernel,
coupling, beams), over the same periods where that run has 4 and over the
first two otherwise (a 2-period reference is compared with the mean of the
cube's first two periods). A cell is within the goal when it is within 5 %
of max(|reference|, 0.1 U): impedance pumps almost no net flow, and a
per cent of nothing is no measure. A cell whose perturbed runs (part
``ensemble``) spread by more than 5 % is outside, whatever its one run's
error. A reference that is itself not converged
is named so, with the page that shows it, and its cell makes no claim, but
where the reference falls with the grid and `standard` lies above it: a
miss there only widens with refinement.

    .venv/bin/python -m validation.goal [--parts timing roundoff ensemble] [--jobs 2]   # about an hour, alone
    .venv/bin/python -m validation.goal --analyse-only

Part ``ensemble`` (sweep `goal-ensemble`, about 40 minutes) reruns
neuromechanical pumping at every Wo of `make sweep-wo` with the fluid's
density times 1 + eps for a few eps of 1e-10, on `standard`'s grid, and at
Wo 2 and 8 one grid finer: how far a perturbation far below any error of the
model moves the 4-period mean, and whether refinement calms it.

Writes docs/studies/goal.md (tables above the marker), results/bench/goal-wo.nc,
results/bench/goal-roundoff.nc and results/bench/goal-ensemble.nc.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from sweepib import io, load_scene
from sweepib.study.executors import run_sweep
from validation.lib.fresh import timed_sweep
from validation.lib.pages import BENCH, DOCS, ROOT, SWEEP_SCENES, fmt, kept_cube, opening, parts_parser, write_page
from validation.lib.references import NEUROMECHANICAL_AUTO_600, PERISTALSIS_600
from validation.lib.runs import SMALL_FLOW, ok_placements, pulses   # SMALL_FLOW: the 5 % are taken of it below
from validation.wo8_limit import limit_without_beams

# what the kept runs show (the page's headline): restate it when the study is rerun
HEADLINE = '`make sweep-wo` at `standard` takes 5.8 min on 2 cores from a fresh clone, within the 20 minutes, but only 4 of its 21 cells are within 5 % of their reference.'

OUT = BENCH
CUBE = OUT / "goal-wo.nc"
MARKER = "<!-- goal-tables:end -->"
BUDGET_MIN = 20.0       # the goal: `make sweep-wo` within 20 minutes ...
BUDGET_ERR = 0.05       # ... with every u_mean within 5 % of the reference


def run(jobs: int) -> None:
    """Clone HEAD, time `make venv` and `make sweep-wo` there, keep the cube with the times."""
    timed_sweep("sweep-wo", "standard", jobs, CUBE, "goal")


# The finest kept run of each cell's scene as `standard` runs it: {(mechanism, Wo): (where, periods, label, note,
# claim)}. ``where`` is a cube under results/bench/ and the selection of one run in it, a run file, or a number a
# benchmark keeps (peristalsis at 600^2 under the cosine kernel, which converges to the 3-point kernel's limit:
# docs/studies/wall_offset.md). ``claim`` says what the comparison can decide: BOTH where the reference is converged,
# MISS where it is not but falls with the grid (a miss from above only grows), NONE else.
BOTH, MISS, NONE = "both", "miss", "none"
MID_REF, MID_512 = "placement-mid-ref.nc", "placement-mid-512.nc"


# The note of a cell whose ladder still falls, filled in by :func:`analyse`: ``{fall}``, the reference against the
# next grid down, each in its own box (the placement means fall too, docs/studies/placement.md), and ``{limit}``, the
# wave's 4-period limit without the walls' beams from the runs docs/studies/wo8_limit.md fits.
FALLING = ("still falling, away from `standard` ({fall:+.1f} % against 384 x 240, each in its own box); "
           "without the walls' beams the wave's limit is about {limit:.2f} U (docs/studies/wo8_limit.md)")


SCATTER = "no finer grid; beats scatter by up to ±30 % about a 4-period mean (docs/studies/placement.md)"
REFS = {
    ("peristalsis", 0.3): (PERISTALSIS_600[0.3][0], 2, "600², full box", "", BOTH),
    ("peristalsis", 0.5): ((MID_REF, {"mechanism": "peristalsis", "wo": 0.5}), 4, "384 x 240", "", BOTH),
    ("peristalsis", 1.0): (PERISTALSIS_600[1.0][0], 2, "600², full box", "", BOTH),
    ("peristalsis", 2.0): ((MID_512, {"mechanism": "peristalsis", "wo": 2.0}), 4, "512 x 320", "", BOTH),
    ("peristalsis", 4.0): (("placement-wo4-512.nc", {"mechanism": "peristalsis", "wo": 4.0}), 4, "512 x 320",
                           FALLING, MISS),
    ("peristalsis", 8.0): ((MID_512, {"mechanism": "peristalsis", "wo": 8.0}), 4, "512 x 320",
                           FALLING, MISS),
    ("peristalsis", 16.0): (PERISTALSIS_600[16.0][0], 2, "600², full box", "2 periods are a start-up here; the settled "
                            "flow has no converged grid (docs/studies/kernel.md)", BOTH),
    ("impedance", 0.3): (None, 2, "none kept", "no run finer than 128 x 80 kept; at Wo ≤ 1 every grid kept pumps "
                         "within 0.005 U of zero (docs/studies/placement.md)", NONE),
    ("impedance", 0.5): (("placement-mid-others.nc", {"mechanism": "impedance", "wo": 0.5, "nx": 256,
                                                      "shift_y": 0.0}), 4, "256 x 160", "", BOTH),
    ("impedance", 1.0): (("kernel-impedance.nc", {"delta_kernel": "three_point", "wo": 1.0, "nx": 256}), 2,
                         "256 x 160", "", BOTH),
    ("impedance", 2.0): ((MID_REF, {"mechanism": "impedance", "wo": 2.0}), 4, "384 x 240", "", BOTH),
    ("impedance", 4.0): ((MID_REF, {"mechanism": "impedance", "wo": 4.0}), 4, "384 x 240", "", BOTH),
    ("impedance", 8.0): ((MID_REF, {"mechanism": "impedance", "wo": 8.0}), 4, "384 x 240", "", BOTH),
    ("impedance", 16.0): (("kernel-impedance.nc", {"delta_kernel": "three_point", "wo": 16.0, "nx": 256}), 2,
                          "256 x 160", "", BOTH),
    ("neuromechanical", 0.3): (("contraction-law-wo03.nc", {"nx": 512}), 2, "512 x 320",
                               "its contraction (0.50-0.52) still falls with the grid (docs/studies/contraction.md)", NONE),
    ("neuromechanical", 0.5): ((MID_REF, {"mechanism": "neuromechanical", "wo": 0.5}), 4, "384 x 240", "", BOTH),
    ("neuromechanical", 1.0): (NEUROMECHANICAL_AUTO_600, 2, "600², full box", "", BOTH),
    ("neuromechanical", 2.0): ((MID_512, {"mechanism": "neuromechanical", "wo": 2.0}), 4, "512 x 320", "", BOTH),
    ("neuromechanical", 4.0): ((MID_REF, {"mechanism": "neuromechanical", "wo": 4.0}), 4, "384 x 240", SCATTER, NONE),
    ("neuromechanical", 8.0): ((MID_REF, {"mechanism": "neuromechanical", "wo": 8.0}), 4, "384 x 240", SCATTER, NONE),
    ("neuromechanical", 16.0): (None, 4, "none kept", "the flow scatters by ±15 % per beat (docs/studies/coupling.md)", NONE),
}

MID_WO = (0.5, 2.0, 4.0, 8.0)
# `standard`'s grid with the box moved by fractions of a cell (grid.shift_y, docs/studies/placement.md): {cell: (cube, sel)}
PLACED = {("peristalsis", 0.3): ("placement-wo03.nc", {"nx": 128}),
          ("peristalsis", 1.0): ("placement-wo1.nc", {"nx": 128}),
          ("peristalsis", 16.0): ("placement-wo16.nc", {"nx": 128}),
          ("neuromechanical", 1.0): ("placement-neuromechanical.nc", {"nx": 128}),
          **{("peristalsis", wo): ("placement-mid.nc", {"nx": 128, "wo": wo}) for wo in MID_WO},
          **{(m, wo): ("placement-mid-others.nc", {"mechanism": m, "nx": 128, "wo": wo})
             for m in ("impedance", "neuromechanical") for wo in MID_WO}}


def reference_flow(where) -> float:
    """u_mean of a reference: a kept number, a run file, or one run of a kept cube."""
    if where is None:
        return np.nan
    if isinstance(where, float):
        return where
    if isinstance(where, Path):
        return float(io.read(where).u_mean)
    cube, sel = where
    return float(io.read(OUT / cube).sel(**sel).u_mean.squeeze())


def compared(run, periods: int) -> float:
    """``run``'s u/U over its first ``periods`` periods (all of them: its u_mean)."""
    per = pulses(run)
    return float(run.u_mean) if periods >= len(per) else float(per[:periods].mean())


def error_cell(u, ref) -> tuple[str, bool]:
    """The error as a cell (per cent, or U where the flow is small) and whether it is within the goal."""
    if not np.isfinite(u) or not np.isfinite(ref):
        return "–", False
    scale = max(abs(ref), SMALL_FLOW)
    text = f"{100 * (u - ref) / ref:+.1f} %" if abs(ref) >= SMALL_FLOW else f"{u - ref:+.4f} U"
    return text, abs(u - ref) <= BUDGET_ERR * scale


def placements_cell(cell, periods, ref) -> str:
    """The error's range over the placements of `standard`'s grid kept for ``cell``, and how many."""
    if cell not in PLACED or not np.isfinite(ref):
        return "–"
    cube, sel = PLACED[cell]
    us = [compared(x, periods) for x in ok_placements(io.read(OUT / cube).sel(**sel).squeeze())]
    lo, hi = error_cell(min(us), ref)[0], error_cell(max(us), ref)[0]
    return f"{lo.rsplit(' ', 1)[0]} … {hi} ({len(us)})"


def plans_cell(u, u0) -> str:
    """How far ``u`` is from ``u0`` (per cent, or U where the flow is small), to two digits however small."""
    return f"{100 * (u - u0) / u0:+.2g} %" if abs(u0) >= SMALL_FLOW else f"{u - u0:+.1e} U"


def spread(runs) -> float:
    """(max - min) / mean of the perturbed runs' 4-period means."""
    u = runs.u_mean.values
    return float((np.nanmax(u) - np.nanmin(u)) / np.nanmean(u))


def analyse(cube, roundoff, ensemble=None) -> str:
    """The page's tables: the goal run's time, then each cell against its reference and against the same run
    under other FFT plans (``roundoff``). A cell whose perturbed runs on its own grid (``ensemble``) spread by
    more than the budget is not within it, whatever its one run's error: that run is one draw of many."""
    a = cube.attrs
    ok = int((cube.status == "ok").sum())
    wall, cpu = a["goal_sweep_wall_s"], a["goal_sweep_cpu_s"]
    page = [*opening('The goal: `make sweep-wo` at `standard` in 20 minutes, every u_mean within 5 %', HEADLINE,
                     '.venv/bin/python -m validation.goal --analyse-only'),
            "Command: `.venv/bin/python -m validation.goal` (`make bench-goal`; the method is in its docstring). "
            "Cube: `results/bench/goal-wo.nc`.", "",
            "## Time", "",
            f"Measured at commit {a['goal_commit'][:7]} in a fresh clone, load average {a['goal_load_before']} "
            "before it:", "",
            "| step | wall | CPU | within 20 min |", "|---|---|---|---|",
            f"| `make venv` | {a['goal_venv_wall_s'] / 60:.1f} min | – | – |",
            f"| `make sweep-wo` ({ok} of {cube.status.size} jobs ok, {a['goal_jobs']} at a time) | "
            f"{wall / 60:.1f} min | {cpu / 60:.1f} min | "
            f"{'yes' if wall <= 60 * BUDGET_MIN and ok == cube.status.size else 'no'} |", "",
            "## Accuracy", "",
            "Each cell against the finest run kept for its scene as `standard` runs it (the same box unless "
            "the reference says full box; 2-period references against the cube's first two periods). Within "
            f"the goal: |u_mean − reference| ≤ {100 * BUDGET_ERR:g} % of max(|reference|, {SMALL_FLOW:g} U).", "",
            "The last column is the same run under FFTW's measured plans, planned afresh, instead of the default shipped ones "
            "(sweep `goal-roundoff`, the same periods compared; measured plans differ from process to process, "
            "docs/studies/planner.md): a difference of roundoff alone, grown by the flow.", "",
            "`over placements` is the error's range over the runs of the same grid with the box moved by "
            "fractions of a cell (`grid.shift_y`, docs/studies/placement.md; how many in brackets): within one sweep "
            "all runs share a placement, so this range, not the one cell, is `standard`'s error at that Wo.", "",
            f"A cell whose perturbed runs (below) spread by more than {100 * BUDGET_ERR:g} % is not within the "
            "goal, whatever its one run's error: that run is one draw of many.", "",
            "| mechanism | Wo | `standard` u/U | periods compared | reference | its u/U | error | within 5 % | "
            "over placements | about the reference | other FFT plans |", "|" + "---|" * 11]
    counts = {"yes": 0, "no": 0, "no claim": 0}
    for mech in cube.mechanism.values:
        for wo in cube.wo.values:
            cell = (str(mech), float(wo))
            where, periods, label, note, claim = REFS[cell]
            run = cube.sel(mechanism=mech, wo=wo)
            u, ref = compared(run, periods), reference_flow(where)
            if claim == MISS:   # the ladder still falls: how far from the next grid down, and to where
                coarser = reference_flow((MID_REF, {"mechanism": str(mech), "wo": float(wo)}))
                note = note.format(fall=100 * (ref / coarser - 1), limit=limit_without_beams(float(wo)))
            text, within = error_cell(u, ref)
            other = roundoff.sel(mechanism=mech, wo=wo)
            moved = plans_cell(compared(other, periods), u) if str(other.status.values) == "ok" else "–"
            sure_miss = claim == MISS and not within and u > ref   # above a reference that falls further
            verdict = ("yes" if within else "no") if claim == BOTH or sure_miss else "no claim"
            members = own_grid_members(ensemble, cube, mech, wo)
            scatter = 0.0 if members is None else spread(members)
            if verdict == "yes" and scatter > BUDGET_ERR:
                verdict, shown = "no", f"no: perturbed runs spread {100 * scatter:.0f} %"
            else:
                shown = verdict
            counts[verdict] += 1
            page.append(f"| {mech} | {wo:g} | {fmt(u, '{:.4f}')} | {periods} | {label} | {fmt(ref, '{:.4f}')} | "
                        f"{text} | {shown} | {placements_cell(cell, periods, ref)} | {note or '–'} | {moved} |")
    page += ["", f"Within 5 %: {counts['yes']} of {cube.status.size} cells; outside: {counts['no']}; no claim "
             f"(the reference has not converged): {counts['no claim']}.", ""]
    return "\n".join(page)


def roundoff_sweep() -> dict:
    """`make sweep-wo`'s sweep as it is, with FFTW's measured plans instead of the default shipped ones:
    the same arithmetic in another order, so its runs differ from the goal's by roundoff alone."""
    spec = yaml.safe_load((ROOT / "sweeps" / "wo.yaml").read_text())
    scenes = {m: str(ROOT / "sweeps" / path) for m, path in spec["scenes"]["mechanism"].items()}
    return {**spec, "name": "goal-roundoff", "scenes": {"mechanism": scenes},
            "set": {**spec["set"], "solver.fft_planner": "FFTW_MEASURE"}}


# the fluid's density times 1 + eps: a perturbation far below any error of the model or the grid, which the
# beats of neuromechanical pumping may still grow. Every Wo of `make sweep-wo` on `standard`'s grid; Wo 2 and 8,
# where other FFT plans moved it, also one grid finer, to see whether refinement calms it
ENSEMBLE_EPS = (0.0, 1e-10, 2e-10, 3e-10)
ENSEMBLE_FINE_WO = (2.0, 8.0)


def ensemble_sweep() -> dict:
    scene = str(SWEEP_SCENES / "neuromechanical.yaml")
    rho = load_scene(scene).fluid.rho
    spec = yaml.safe_load((ROOT / "sweeps" / "wo.yaml").read_text())   # `make sweep-wo`'s Wo and settings
    wos = spec["grid"]["fluid.wo"]
    return {"name": "goal-ensemble", "scenes": {"mechanism": {"neuromechanical": scene}}, "preset": spec["preset"],
            "set": spec["set"],
            "grid": {"fluid.wo": wos, "fluid.rho": [rho * (1 + e) for e in ENSEMBLE_EPS]},
            "zip": [{"grid.nx": [128, 256], "grid.ny": [80, 160]}],
            "exclude": [{"nx": 256, "wo": wo} for wo in wos if wo not in ENSEMBLE_FINE_WO]}


def own_grid_members(ensemble, cube, mech, wo):
    """The perturbed runs of one cell on the goal sweep's own grid, or None if there are none."""
    if ensemble is None or str(mech) not in ensemble.mechanism.values or float(wo) not in ensemble.wo.values:
        return None
    nx = yaml.safe_load(cube.attrs["preset_overrides"])["grid.nx"]
    if nx not in ensemble.nx.values:
        return None
    runs = ensemble.sel(mechanism=mech, wo=wo, nx=nx)
    return runs if bool((runs.status == "ok").all()) else None


def ensemble_table(cube) -> list[str]:
    """Per Wo and grid: each member's 4-period mean, their spread, and each member's largest beat contraction."""
    page = ["", "## Perturbed runs: neuromechanical pumping, the fluid's density times 1 + ε", "",
            f"ε = {', '.join(f'{e:g}' for e in ENSEMBLE_EPS)} (sweep `goal-ensemble`, `standard` otherwise; "
            "128 x 80 is `standard`'s grid, ε = 0 its run). The spread is (max − min) / mean of the 4-period "
            "means.", "",
            "| Wo | grid | 4-period u/U, by ε | spread | largest beat contraction, by ε |", "|---|---|---|---|---|"]
    for wo in cube.wo.values:
        for nx in cube.nx.values:
            runs = cube.sel(wo=wo, nx=nx).squeeze()
            if not (runs.status == "ok").any():
                continue
            u, c = runs.u_mean.values, np.nanmax(runs.contraction_pulse.values, axis=-1)
            page.append(f"| {wo:g} | {nx} x {int(runs.ny)} | {', '.join(f'{x:.3f}' for x in u)} | "
                        f"{100 * spread(runs):.1f} % | "
                        f"{', '.join(f'{x:.2f}' for x in c)} |")
    return page


PARTS = ("timing", "roundoff", "ensemble")


def main():
    args = parts_parser(__doc__, PARTS).parse_args()
    if not args.analyse_only and "timing" in args.parts:
        run(args.jobs)
    if not args.analyse_only and "roundoff" in args.parts:
        run_sweep(roundoff_sweep(), results=OUT, n_jobs=args.jobs)
    if not args.analyse_only and "ensemble" in args.parts:
        run_sweep(ensemble_sweep(), results=OUT, n_jobs=args.jobs)
    ensemble = kept_cube(ensemble_sweep(), OUT)
    ensemble = io.read(ensemble) if ensemble.exists() else None
    page = analyse(io.read(CUBE), io.read(kept_cube(roundoff_sweep(), OUT)), ensemble)
    if ensemble is not None:
        page += "\n".join(ensemble_table(ensemble) + [""])
    write_page(DOCS / "goal.md", page, MARKER)
    print(page)


if __name__ == "__main__":
    main()
