"""What a second thread buys one run, and why the grid kernels stay serial: steps and floors side by side.

`solver.fft_threads: 2` runs FFTW on both cores; the grid kernels (stage
rhs, Fourier solve) and the point work stay serial. Each fresh process
builds, for one grid, the peristalsis scene of validation/scenes/ (delta
coupling, the shipped plans) on 1 thread, on 2 threads, and on 2 threads
with row-parallel copies of the stage-rhs and Fourier-solve kernels
(``parallel=True`` over their rows, compiled here, uncached), plus a model
of each thread count whose plans time the floor (the floor spoils its
model's buffers), and times pairs in turn (`step_cost.interleaved`: 7
rounds, the median of the per-round ratios). Processes alternate between
numba's OpenMP layer with its default wait policy, with
``OMP_WAIT_POLICY=PASSIVE`` (idle threads sleep instead of spinning), and
numba's ``workqueue`` layer, ``ROUNDS`` of each.

    .venv/bin/python -m benchmarks.threads [--grids 256 512]   # about 8 min, a timing: run it alone
    .venv/bin/python -m benchmarks.threads --analyse-only

Writes docs/studies/threads.md (tables above the marker) and results/bench/threads.nc.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np
import xarray as xr

from validation.lib.pages import BENCH, DOCS, ROOT, opening, write_page

# what the kept runs show (the page's headline): restate it when the study is rerun
HEADLINE = 'FFTW on 2 threads takes a step to 0.68–0.83x the 1-thread one, and row-parallel grid kernels beside it make steps 6.5–29x slower, so the grid kernels are serial.'

NC = BENCH / "threads.nc"
PAGE = DOCS / "threads.md"
MARKER = "<!-- threads-tables:end -->"
ROUNDS = 3
# numba's threading setting per process: {name: environment}
POLICIES = {"omp": {}, "omp, PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"},
            "workqueue": {"NUMBA_THREADING_LAYER": "workqueue"}}
# (name, what is timed against what): each a ratio timed in turn in one process
PAIRS = (("step 1 / floor 1", "step1", "floor1"), ("step 2 / floor 2", "step2", "floor2"),
         ("step 2 / step 1", "step2", "step1"), ("floor 2 / floor 1", "floor2", "floor1"),
         ("parallel kernels / serial, 2 threads", "parallel2", "step2"),
         ("stage rhs alone, parallel / serial", "rhs_parallel", "rhs_serial"))


def child(n: int) -> dict:
    """One process's measurements at n^2: {pair: (ms of the first, ms of the second, ratio)}."""
    from numba import njit

    from sweepib.kernels import fluid as kf
    from benchmarks.step_cost import floor_call, interleaved, warm_model

    rhs_parallel, solve_parallel = (njit(parallel=True)(f) for f in (kf._stage_rhs, kf._spectral_solve))

    def model(threads, parallel=False):
        m = warm_model("peristalsis", n, threads, over={"solver.fft_planner": "shipped"})
        if parallel:
            m.fluid.forcing_mode.kernel, m.fluid._stage_rhs = solve_parallel, rhs_parallel
        return m

    m = model(2)
    fl = m.fluid

    def stage2_rhs(kernel):   # the second stage's rhs, as the step calls it
        return lambda: kernel(fl.u_half, fl.u, fl.rho, m.grid.h, fl.advection, fl.rho / m.dt, 0.5 * fl.mu, fl._rhs)

    calls = {"step1": model(1).step, "step2": model(2).step, "parallel2": model(2, parallel=True).step,
             "floor1": floor_call(model(1).fluid), "floor2": floor_call(model(2).fluid),
             "rhs_serial": stage2_rhs(kf.stage_rhs), "rhs_parallel": stage2_rhs(rhs_parallel)}
    out = {}
    for name, a, b in PAIRS:
        ta, tb, r = interleaved(calls[a], calls[b])
        out[name] = (1e3 * ta, 1e3 * tb, r)
    return out


def measure(grids) -> xr.Dataset:
    ratio = np.full((len(grids), len(POLICIES), ROUNDS, len(PAIRS)), np.nan)
    first, second = ratio.copy(), ratio.copy()
    for k in range(ROUNDS):
        for i, n in enumerate(grids):
            for j, (policy, setting) in enumerate(POLICIES.items()):
                env = {key: v for key, v in os.environ.items()
                       if key not in ("OMP_WAIT_POLICY", "NUMBA_THREADING_LAYER")}
                env.update(setting, NUMBA_NUM_THREADS="2")
                run = subprocess.run([sys.executable, "-m", "benchmarks.threads", "--child", str(n)], env=env, cwd=ROOT,
                                     capture_output=True, text=True, check=True)
                res = json.loads(run.stdout.strip().splitlines()[-1])
                for p, (name, *_) in enumerate(PAIRS):
                    first[i, j, k, p], second[i, j, k, p], ratio[i, j, k, p] = res[name]
                print(f"{n}^2 {policy}: " + ", ".join(f"{name} {res[name][2]:.2f}" for name, *_ in PAIRS),
                      flush=True)
    dims = ("grid", "policy", "round", "pair")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    return xr.Dataset({"first_ms": (dims, first), "second_ms": (dims, second), "ratio": (dims, ratio)},
                      coords={"grid": list(grids), "policy": list(POLICIES), "round": np.arange(ROUNDS),
                              "pair": [name for name, *_ in PAIRS]}, attrs={"commit": commit})


def tables(ds: xr.Dataset) -> str:
    lines = [*opening('Two threads for one run', HEADLINE,
                     '.venv/bin/python -m benchmarks.threads --analyse-only'),
             "Measured by `benchmarks/threads.py` (`results/bench/threads.nc`): peristalsis (validation/scenes/, "
             "delta coupling, the shipped plans), full box, code of " + ds.attrs["commit"] + ". Each cell is the median over "
             f"{ds.sizes['round']} fresh processes of a ratio timed in turn within the process, with the range "
             "over them in brackets; `step 2` is a run with `solver.fft_threads: 2` (FFTW on 2 threads, the "
             "grid kernels serial), `parallel kernels` the same with row-parallel stage-rhs and Fourier-solve "
             "kernels on numba's 2 threads, `stage rhs alone` the second stage's rhs kernel called by itself. "
             "`numba threads`: numba's OpenMP layer, with its default wait policy (idle threads spin a while) or "
             "OMP_WAIT_POLICY=PASSIVE (they sleep), or its workqueue layer.", ""]
    head = "| grid | numba threads | " + " | ".join(ds.pair.values) + " | step 1 (ms) | step 2 (ms) |"
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for n in ds.grid.values:
        for policy in ds.policy.values:
            x = ds.sel(grid=n, policy=policy)
            cells = [f"{float(r.median()):.2f} ({float(r.min()):.2f}–{float(r.max()):.2f})"
                     for r in (x.ratio.sel(pair=p) for p in ds.pair.values)]
            steps = [float(x.first_ms.sel(pair=p).median()) for p in ("step 1 / floor 1", "step 2 / floor 2")]
            lines.append(f"| {int(n)}² | {policy} | " + " | ".join(cells) + f" | {steps[0]:.3f} | {steps[1]:.3f} |")
    return "\n".join(lines) + "\n\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", nargs="+", type=int, default=[256, 512])
    ap.add_argument("--analyse-only", action="store_true")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child)))
        return
    if not args.analyse_only:
        measure(args.grids).to_netcdf(NC)
    write_page(PAGE, tables(xr.load_dataset(NC)), MARKER)
    print(PAGE.read_text())


if __name__ == "__main__":
    main()
