"""The Ciona-sized heart (sweeps/scenes/ciona.yaml) on a grid ladder: 256^2, 384^2, 512^2.

    .venv/bin/python -m validation.ciona [--grids 256 384 512] [--periods 3]   # runs what is not kept
    .venv/bin/python -m validation.ciona --analyse-only                        # the page from the kept data

Each grid runs the scene as shipped (``dt: auto``) through ``sweepib.simulate`` for ``--periods``
beats (boundary positions not written); the first beat is that run's first per-period mean
(``u_pulse[0]``). The run files go to results/bench/ciona/ (not kept); the per-run series and numbers
the page needs are gathered into results/bench/ciona.nc. Page: docs/studies/ciona.md.
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np
import xarray as xr

import sweepib
from sweepib import io
from validation.lib.fits import order_of
from validation.lib.pages import BENCH, DOCS, SWEEP_SCENES, fmt, opening, write_page
from validation.lib.probing import git_version

SCENE = SWEEP_SCENES / "ciona.yaml"
RUNS = BENCH / "ciona"
DATA = BENCH / "ciona.nc"
PAGE = DOCS / "ciona.md"
MARKER = "<!-- ciona-tables:end -->"
COMMAND = "python -m validation.ciona"
GRIDS = (256, 384, 512)
SCALARS = ("status", "reason", "dt", "steps", "wall_time", "u_mean", "u_first", "u_min", "u_max", "min_gap",
           "max_tether_drift", "k_eff", "periods_run", "complete_periods", "k_target", "drift_first")


def run_file(nx: int, periods: float):
    return RUNS / f"ciona-{nx}-{periods:g}T.nc"


def run(nx: int, periods: float) -> None:
    RUNS.mkdir(parents=True, exist_ok=True)
    sc = sweepib.load_scene(SCENE, **{"grid.nx": nx, "grid.ny": nx, "time.periods": periods,
                                      "outputs.boundary": False})
    out = run_file(nx, periods)
    ckpt = out.with_suffix(".ckpt")   # a long run resumes where it stopped
    ds = sweepib.simulate(sc if not ckpt.exists() else None, output=out, checkpoint=ckpt,
                          checkpoint_seconds=600.0, resume=ckpt if ckpt.exists() else None)
    ckpt.unlink(missing_ok=True)
    print(f"ciona {nx}^2 {periods:g} T: {ds.attrs['status']} u_mean {float(ds.u_mean):.4g} "
          f"dt {ds.attrs['dt']:.3g} wall {ds.attrs['wall_time']:.0f} s", file=sys.stderr, flush=True)


def row(path) -> dict:
    ds = io.read(path)
    a = ds.attrs
    u = ds.u_section.values
    pulses = ds.u_pulse.values if "u_pulse" in ds else np.array([])
    r = dict(status=a["status"], reason=a["reason"], dt=float(a["dt"]), steps=int(a["steps"]),
             wall_time=float(a["wall_time"]), u_mean=float(ds.u_mean),
             u_first=float(pulses[0]) if pulses.size else math.nan,
             u_min=float(np.nanmin(u)), u_max=float(np.nanmax(u)), min_gap=float(a["min_gap"]),
             max_tether_drift=float(a["max_tether_drift"]), k_eff=float(a["k_eff"]),
             periods_run=float(ds.time.values[-1]) if ds.sizes.get("time") else 0.0,
             complete_periods=int(a["complete_periods"]),
             k_target=float(sweepib.scene_from_dataset(ds).structure.k_target),
             drift_first=float(ds.tether.where(ds.time <= 1.0).max()))
    series = (ds.time.values.astype(float), u.astype(float), ds.gap.min("station").values.astype(float))
    ds.close()
    return r, series


def _kept_rows(skip) -> list:
    """(name, row, series) of the kept cube's runs whose run files are not here (a clone keeps the cube)."""
    if not DATA.exists():
        return []
    with xr.open_dataset(DATA) as ds:
        return [(str(n), {k: ds[k].values[i].item() for k in SCALARS},
                 tuple(ds[v].values[i][np.isfinite(ds["t"].values[i])] for v in ("t", "u_section", "gap")))
                for i, n in enumerate(ds.run.values) if str(n) not in skip]


def gather() -> None:
    files = list(RUNS.glob("ciona-*.nc"))
    if not files:
        return
    found = [(p.stem, *row(p)) for p in files]
    order = lambda name: (float(name.split("-")[2][:-1]), int(name.split("-")[1]), name)
    found = sorted(found + _kept_rows({p.stem for p in files}), key=lambda r: order(r[0]))
    names = [r[0] for r in found]
    rows, series = [r[1] for r in found], [r[2] for r in found]
    n_t = max(len(s[0]) for s in series)
    pad = lambda a: np.concatenate([a, np.full(n_t - len(a), np.nan)])
    ds = xr.Dataset({k: ("run", [r[k] for r in rows]) for k in SCALARS}, coords={"run": names})
    ds["nx"] = ("run", [int(n.split("-")[1]) for n in names])
    ds["periods"] = ("run", [float(n.split("-")[2][:-1]) for n in names])
    ds["t"] = (("run", "sample"), np.array([pad(s[0]) for s in series]), {"units": "T"})
    ds["u_section"] = (("run", "sample"), np.array([pad(s[1]) for s in series]), {"units": "U"})
    ds["gap"] = (("run", "sample"), np.array([pad(s[2]) for s in series]), {"units": "d"})
    ds.attrs.update(git=git_version())
    tmp = DATA.with_suffix(".tmp.nc")
    ds.to_netcdf(tmp)
    tmp.replace(DATA)


def page() -> str:
    if not DATA.exists():
        return "\n".join(opening("The Ciona-sized heart on a grid ladder", "No runs kept yet.",
                                 f"{COMMAND} --analyse-only")) + "\n"
    ds = xr.open_dataset(DATA)
    shipped = sweepib.load_scene(SCENE).structure.k_target   # the ladder: the scene's own tethers
    ok = [i for i in range(ds.sizes["run"]) if ds.status.values[i] == "ok" and ds.k_target.values[i] == shipped]
    first = [i for i in ok if ds.periods.values[i] >= 1]
    lines = opening("The Ciona-sized heart on a grid ladder", _headline(ds, ok), f"{COMMAND} --analyse-only")
    lines += [f"Runs: `{COMMAND} --grids 256 384 512 --periods 3` (or `--periods 1`: the first beat alone), "
              "`sweeps/scenes/ciona.yaml` as shipped (`dt: auto`) but for the grid and `outputs.boundary: false`. "
              "The first beat is the first period of each run.", "",
              "| run | k_target (N/m³) | status | dt (s) | steps | wall (s) | u/U first beat | u/U mean | "
              "u_section range (U) | peak contraction | rigid-wall drift / d, first beat | all beats |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, name in enumerate(ds.run.values):
        lines.append(f"| {name} | {ds.k_target.values[i]:.4g} | {ds.status.values[i]} {ds.reason.values[i]} | "
                     f"{ds.dt.values[i]:.3g} | "
                     f"{int(ds.steps.values[i])} | {ds.wall_time.values[i]:.0f} | {fmt(float(ds.u_first.values[i]), '{:.4f}')} | "
                     f"{fmt(float(ds.u_mean.values[i]), '{:.4f}')} | {ds.u_min.values[i]:.3f} to {ds.u_max.values[i]:.3f} | "
                     f"{1 - ds.min_gap.values[i]:.3f} | {ds.drift_first.values[i]:.4f} | "
                     f"{ds.max_tether_drift.values[i]:.4f} |")
    lines += ["", "Observed order (three grids, `validation.lib.fits.order_of`):", ""]
    for label, var, runs in (("first beat", "u_first", first),
                             ("3 beats", "u_mean", [i for i in ok if ds.periods.values[i] >= 3])):
        by_nx = {int(ds.nx.values[i]): float(ds[var].values[i]) for i in runs}
        if all(n in by_nx for n in GRIDS):
            u = [by_nx[n] for n in GRIDS]
            p, lim, steps, why = _ladder(u)
            lines.append(f"- {label}: u/U {', '.join(f'{x:.4f}' for x in u)} on "
                         f"{', '.join(f'{n}²' for n in GRIDS)} (changes {steps[0]:+.1f} %, {steps[1]:+.1f} %): "
                         f"order {fmt(p, '{:.2f}')}, limit {fmt(lim, '{:.4f}')}"
                         + (f": no order, the changes {why} (the ladder is not in its asymptotic range)" if why else ""))
        else:
            have = ", ".join(f"{n}²" for n in sorted(by_nx)) or "none"
            lines.append(f"- {label}: not all three grids run (have: {have}); no order yet")
    ds.close()
    return "\n".join(lines) + "\n\n"


def _ladder(u):
    """(observed order, limit, the two refinements' changes in %, why there is no order or '') of u on GRIDS."""
    p, lim = order_of(u, [1.0 / n for n in GRIDS])
    steps = [100 * (u[k + 1] - u[k]) / u[k] for k in range(2)]
    why = "" if math.isfinite(p) else ("change sign" if steps[0] * steps[1] < 0 else "grow with refinement")
    return p, lim, steps, why


def _headline(ds, ok) -> str:
    if not ok:
        return "No run finished ok."
    grids = sorted({int(ds.nx.values[i]) for i in ok})
    drift = max(float(ds.max_tether_drift.values[i]) for i in ok)
    gaps = [1 - float(ds.min_gap.values[i]) for i in ok]
    text = (f"With dt: auto the Ciona-sized heart runs ok on {', '.join(f'{n}²' for n in grids)}: peak contraction "
            f"{min(gaps):.3f}-{max(gaps):.3f} (muscle rest length 0.251 d), rigid walls within {100 * drift:.2f} % of d")
    beats = {int(ds.nx.values[i]): float(ds.u_mean.values[i]) for i in ok if ds.periods.values[i] >= 3}
    if all(n in beats for n in GRIDS):
        u = [beats[n] for n in GRIDS]
        _, _, steps, why = _ladder(u)
        text += (f"; u/U over 3 beats {', '.join(f'{x:.3f}' for x in u)} on {', '.join(f'{n}²' for n in GRIDS)}, "
                 f"changes {steps[0]:+.1f} % and {steps[1]:+.1f} %")
        if why:
            text += ": no observed order, the ladder is not in its asymptotic range at these grids"
    return text + "."


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", nargs="+", type=int, default=list(GRIDS))
    ap.add_argument("--periods", type=float, default=3.0)
    ap.add_argument("--analyse-only", action="store_true")
    args = ap.parse_args(argv)
    if not args.analyse_only:
        for nx in args.grids:
            if not run_file(nx, args.periods).exists():
                run(nx, args.periods)
            gather()
    write_page(PAGE, page(), MARKER)
    return 0


if __name__ == "__main__":
    sys.exit(main())
