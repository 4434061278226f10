"""The report's sections, one function each: ``section(page, study)`` adds
its headings, paragraphs, tables and figures to the page from the gathered
:class:`~sweepib.study.report.inputs.Study` (the signatures are
:mod:`.claims`)."""
from __future__ import annotations

import datetime
import math

import numpy as np

from ... import __version__
from .claims import signature_tables
from .fmt import NA, combos, distinct, finite, g, pct, pm
from .inputs import SNAPSHOT_FIELDS


def compute_time(study) -> float:
    """Sum of the job wall times of every cube (s)."""
    return float(sum(np.nansum(np.asarray(c.job_time.values, dtype=float)) for _, c in study.cubes()))


def header(page, study) -> None:
    page.h(1, "sweepib: pumping mechanisms of a valveless tubular heart")
    page.p(f"Preset `{study.preset_stem}`; sweepib {__version__}; written "
           f"{datetime.datetime.now().isoformat(timespec='seconds')}. Flow is u/U, the section-averaged "
           "velocity in a rigid part of the loop in tube diameters per beat (U = d/T; positive = "
           f"counterclockwise). Total compute time {compute_time(study):.0f} s (sum of job wall times). "
           f"Error budget of the preset: {_budget_summary(study)}.")


def signatures(page, study) -> None:
    signature_tables(page, study)


def flow_over_beat(page, study) -> None:
    page.h(2, f"Flow over one beat at Wo = {study.w1:g}")
    fig = study.figures.get("wo_t")
    if fig is not None:
        page.figure(fig, f"u/U against t/T at Wo = {study.w1:g} for the three mechanisms "
                         f"(`{study.wo_sweep.source}`, preset `{study.preset}`).")
    else:
        page.p("No time series in the Womersley cube (no job has a result yet).")


def _per_wo_table(page, cube, other, cell, caption) -> None:
    wos = cube.wo.values.tolist()
    page.table(["mechanism"] + [f"Wo = {w:g}" for w in wos],
               [[m] + [cell(cube.sel(mechanism=m, wo=w, **other)) for w in wos]
                for m in cube.mechanism.values.tolist()], caption=caption)


def mean_vs_wo(page, study) -> None:
    cube, other = study.wo_cube, study.other
    page.h(2, "Mean flow against Womersley number")
    page.figure(study.figures["wo_mean"], "u_mean (mean over complete periods) against Wo; open markers: "
                                          "jobs not ok.")
    _per_wo_table(page, cube, other, lambda c: pm(c) if str(c.status.values) == "ok" else str(c.status.values),
                  "u_mean (u/U) ± its 95 % band (u_mean_error; how each was obtained: u_mean_error_method in "
                  "the cube, docs/guide/errors.md); a status instead of a number when the job did not finish ok.")
    if "lumen_change" in cube:
        _per_wo_table(page, cube, other, lambda c: pct(c.lumen_change), (
            "Change of the loop's lumen area over each run. The flow conserves it, so a loss is fluid leaking "
            "through the immersed walls; where it is large, u_mean is a start-up value that longer runs do not "
            "keep (under the delta coupling, neuromechanical pumping at high Wo lost 12-17 %: docs/studies/settling.md); "
            "`solver.coupling: divergence_free`, which the neuromechanical scene uses, keeps the lumen "
            "(docs/studies/coupling.md)."))


def calibrated_vs_wo(page, study) -> None:
    """Neuromechanical u_mean against Wo with k_muscle auto and calibrate (only when that sweep is given)."""
    cube = study.cal_cube
    if cube is None:
        return
    page.h(2, "Neuromechanical flow against Wo: k_muscle auto and calibrate")
    page.figure(study.figures["calibrated"], "Top: u_mean against Wo with `k_muscle: auto` (the law fitted for "
                "contraction 0.80 at Wo = 1, held at every Wo) and `k_muscle: calibrate` (found for each Wo so the "
                "first beat contracts 0.80 ± 0.02). Bottom: the peak contraction each run reached, marker at its "
                f"largest beat, bar down to its smallest (`{study.cal_sweep.source}`; docs/studies/calibrate_wo.md).")
    other = {d: cube[d].values[0] for d in cube.u_mean.dims if d not in ("k_muscle", "wo")}
    rows = []
    for k in cube.k_muscle.values.tolist():
        c = cube.sel(k_muscle=k, **other)
        kv = c["run_k_muscle"] if "run_k_muscle" in c else None
        cells = []
        for w in cube.wo.values.tolist():
            x = c.sel(wo=w)
            if str(x.status.values) != "ok":
                cells.append(str(x.status.values))
                continue
            peaks = [v for v in np.asarray(x.contraction_pulse.values, dtype=float) if finite(v)]
            cells.append(f"{pm(x)} (c {min(peaks):.2f}–{max(peaks):.2f}"
                         + (f", k {float(kv.sel(wo=w)):.3g}" if kv is not None else "") + ")")
        rows.append([str(k)] + cells)
    page.table(["k_muscle"] + [f"Wo = {w:g}" for w in cube.wo.values.tolist()], rows,
               caption="u_mean (u/U), the peak contraction of its beats (smallest–largest) and the k_muscle used "
                       "(N/m^3); a status instead where the job did not finish ok (a calibration that failed "
                       "says why in “Jobs that did not finish ok”).")


def mean_vs_frequency(page, study) -> None:
    page.h(2, "Mean flow against beat frequency")
    fq = study.fq_cube
    if fq is None:
        page.p("Not swept (no frequency sweep given).")
        return
    figs, fdim = study.figures["freq"], fq.attrs.get("nonlinearity_dim", "frequency")
    page.figure(figs[0], f"u_mean against frequency, both conduction modes (`{study.fq_sweep.source}`, "
                         f"{', '.join(sorted(study.fq_mechanisms))}).")
    if len(figs) > 1:
        page.figure(figs[1], "u/U against t/T at f = 1 Hz, both conduction modes.")
    others = [d for d in fq.u_mean.dims if d != fdim]
    freqs = fq[fdim].values.tolist()
    rows = []
    for sel in combos(fq, others):
        c = fq.sel(sel)
        label = ", ".join(str(v) for v in sel.values()) or fq.attrs.get("sweep_name", "")
        cells = [pm(c.sel({fdim: f})) if str(c.status.sel({fdim: f}).values) == "ok"
                 else str(c.status.sel({fdim: f}).values) for f in freqs]
        if "nonlinearity" in c:
            cells += [g(c[v].sel(fit=k), 2) for v in ("nonlinearity", "nonlinearity_speed")
                      for k in ("origin", "affine")]
        else:
            cells += [NA] * 4
        rows.append([label] + cells)
    page.table([" × ".join(others) or "sweep"] + [f"f = {f:g} Hz" for f in freqs]
               + ["r₀ of u/U (through 0)", "r₁ of u/U (affine)", "r₀ of speed u_mean·U", "r₁ of speed u_mean·U"],
               rows, caption="u_mean (u/U) per frequency, and the relative residuals of linear fits of u_mean "
                             "(diameters per beat) and of the dimensional mean speed u_mean·U (U = d f).")


def snapshots(page, study) -> None:
    page.h(2, f"Snapshots at Wo = {study.w1:g}")
    page.p("Vorticity (colour), boundary points (black) and passive tracers (green) at T/4, T/2, 3T/4 and T "
           "of the last complete period of one run per mechanism (the Womersley sweep's settings, cached in "
           f"`{study.runs_shown}`).")
    runs = study.figures["runs"]
    for mech in study.runs_cube.mechanism.values.tolist():
        if "snapshots" in runs.get(mech, {}):
            page.figure(runs[mech]["snapshots"], f"{mech}: snapshots.")
        else:
            page.p(f"{mech}: no snapshots (run status {study.runs_cube.status.sel(mechanism=mech).item()}).")


def contraction(page, study) -> None:
    page.h(2, "Contraction: action potential and wall kymograph")
    page.p("Top: u/U against t/T. Bottom: the heart-wall gap / d along the heart section (s/L, inflow to "
           "outflow) against t/T, and for neuromechanical pumping the FitzHugh–Nagumo potential v on the "
           "same axes beside it.")
    runs = study.figures["runs"]
    for mech in sorted(runs, key=lambda m: m != "neuromechanical"):
        if "trace" in runs[mech]:
            page.figure(runs[mech]["trace"], f"{mech}: u/U, wall kymograph" + (
                " and FHN space–time diagram" if mech == "neuromechanical" else "") + ".")


def _sweep_settings(sweep, cube) -> dict:
    from ..planner import expand

    jobs = expand(sweep)
    sc = [j.scene for j in jobs]
    dt_var = cube["run_dt"] if "run_dt" in cube else cube["dt"] if "dt" in cube.data_vars else None
    dts = [float(v) for v in np.asarray(dt_var.values).ravel() if finite(v)] if dt_var is not None else []
    axes = "; ".join(f"{a.name}: " + ", ".join(str(v[0]) for v in a.values) for a in sweep.axes)
    counts: dict = {}
    for s in np.asarray(cube.status.values).ravel():
        counts[str(s)] = counts.get(str(s), 0) + 1
    return {
        "sweep file": sweep.source,
        "preset": sweep.preset or "none",
        "grid (nx × ny, h)": distinct([f"{s.grid.nx} × {s.grid.ny}, h = {1e6 * s.grid.lx / s.grid.nx:.3g} µm"
                                       for s in sc]),
        "boundary spacing ds / h": distinct([float(s.structure.ds_factor) for s in sc]),
        "periods simulated": distinct([float(s.time.periods) for s in sc]),
        "time step (s)": (distinct(sorted(set(dts))) + " (measured)") if dts else distinct([str(s.time.dt) for s in sc]),
        "time scheme": distinct([s.time.scheme for s in sc]),
        "swept": axes or "nothing",
        "fixed (set:)": ", ".join(f"{k} = {v}" for k, v in sweep.set.items()) or "nothing",
        "jobs": f"{len(jobs)}: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())),
    }


def run_settings(page, study) -> None:
    page.h(2, "Run settings")
    settings = [("Womersley sweep", study.wo_sweep, study.wo_cube)]
    if study.fq_sweep is not None:
        settings.append(("frequency sweep", study.fq_sweep, study.fq_cube))
    settings.append(("snapshot runs", study.snap_sweep, study.runs_cube))
    cols = [_sweep_settings(s, c) for _, s, c in settings]
    cols[-1]["preset"] = f"{study.preset} (as the Womersley sweep)"
    cols[-1]["sweep file"] = (f"derived from {study.wo_sweep.source} "
                              f"(+ outputs.fields = {', '.join(SNAPSHOT_FIELDS)})")
    page.table(["setting"] + [name for name, *_ in settings], [[key] + [col[key] for col in cols] for key in cols[0]])
    overrides = ", ".join(f"{k} = {v}" for k, v in study.wo_sweep.preset_overrides.items()) or "none"
    page.p(f"Preset `{study.preset}` sets: {overrides}.")


def _budget_summary(study) -> str:
    errors = study.errors
    if study.preset == "none":
        return "no preset (the scenes as written): not measured"
    if not errors.measured:
        return "not measured (the preset's `error_budget` holds no number)"
    n = len(errors.relative) + len(errors.absolute)
    return f"measured at {n} (mechanism, Wo) cells: see “Error budget of the preset”"


def error_budget(page, study) -> None:
    errors = study.errors
    page.h(2, "Error budget of the preset")
    n = len(errors.relative) + len(errors.absolute)
    page.p(f"Preset `{study.preset_stem}`: " + (f"u_mean error measured at {n} (mechanism, Wo) cells" if n
                                                else _budget_summary(study))
           + ". The numbers are the preset file's `error_budget` (data, read by "
           "`sweepib.scene.presets.error_table`)" + (f"; source: {errors.source}." if errors.source else "."))
    mechs = study.mechanisms
    wos = study.wo_cube.wo.values.tolist()
    if errors.measured:
        def cell(mech, wo):
            hit = errors.error(mech, wo)
            if hit is None:
                return "not measured"
            kind, value = hit
            return pct(value) if kind == "relative" else f"{value:+.4f} U"
        page.table(["mechanism"] + [f"Wo = {w:g}" for w in wos], [[m] + [cell(m, w) for w in wos] for m in mechs],
                   caption="u_mean of this preset against the reference run of each cell: relative "
                           "(u − u_ref) / u_ref, or in U where the flow is near zero.")
    notes = [[m, errors.notes[m]] for m in mechs if m in errors.notes]
    if notes:
        page.table(["mechanism", "what the numbers do not say"], notes)


def _time_row(name, cube) -> list:
    jt = np.asarray(cube.job_time.values, dtype=float)
    wt = np.asarray(cube.wall_time.values, dtype=float)
    n_run = int(np.isfinite(jt).sum())
    return [name, str(n_run), f"{np.nansum(jt):.1f}" if n_run else "0", f"{np.nansum(wt):.1f}" if n_run else "0",
            f"{np.nanmax(jt):.1f}" if n_run else NA]


def compute(page, study) -> None:
    page.h(2, "Compute time")
    rows = [_time_row(name, c) for name, c in study.cubes()]
    rows.append(["total", str(sum(int(r[1]) for r in rows)), f"{compute_time(study):.1f}",
                 f"{sum(float(r[3]) for r in rows):.1f}",
                 g(max((float(r[4]) for r in rows if r[4] != NA), default=math.nan))])
    page.table(["sweep", "jobs with a result", "compute time (s, sum of job wall times)",
                "time loops (s)", "longest job (s)"], rows,
               caption="Wall times measured in each job's worker; jobs run in parallel, so the elapsed time is "
                       "shorter. A job reused from another sweep counts in each.")


def problems(page, study) -> None:
    rows = []
    for name, c in study.cubes():
        dims = list(c.status.dims)
        for idx in np.ndindex(*c.status.shape):
            st = str(c.status.values[idx])
            if st not in ("ok", "excluded"):
                where = ", ".join(f"{d}={c[d].values[i]}" for d, i in zip(dims, idx))
                rows.append([name, where, st, str(c.reason.values[idx]) or "–"])
    if rows:
        page.h(2, "Jobs that did not finish ok")
        page.table(["sweep", "job", "status", "reason"], rows)


#: The page, in order.
SECTIONS = (header, signatures, flow_over_beat, mean_vs_wo, calibrated_vs_wo, mean_vs_frequency, snapshots,
            contraction, run_settings, error_budget, compute, problems)
