"""plot: PNG figures of sweep cubes and single runs (matplotlib, Agg).

:func:`plot_file` looks at what a NetCDF file holds and writes, next to it:

- a cube (``results/wo.nc``): ``<stem>_u_mean.png`` (u_mean against the
  swept number, Wo on a log axis, one line per mechanism / conduction mode;
  open markers = the job did not finish ``ok``) and ``<stem>_u_section.png``
  (u/U against t/T of every job: one line per swept value, or with two
  sweep dims one panel per value of the swept number, e.g. Wo, with a line
  per mechanism); every title says what the jobs share (mechanism, Wo, f,
  preset);
- a run (``results/run.nc``): ``<stem>_trace.png`` (u/U against t/T above the
  heart-wall gap kymograph, with the FHN potential ``v(time, fhn_node)``
  beside it when the run has one) and, if the run saved fields,
  ``<stem>_snapshots.png`` (vorticity, boundary and tracers at T/4, T/2,
  3T/4 and T of the last complete period).

Figures are built on :class:`matplotlib.figure.Figure` directly, so plotting
never changes the pyplot backend of the caller.
"""
from __future__ import annotations

import itertools
import math
import warnings
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

_X_PREFERENCE = ("wo", "frequency")


def plot_file(path, out_dir=None) -> list[Path]:
    """Plot a cube or a run file; return the PNG paths written (a cube's
    u_section figure shows every swept value)."""
    from . import io

    path = Path(path)
    ds = io.read(path)
    out = Path(out_dir) if out_dir else path.parent
    out.mkdir(parents=True, exist_ok=True)
    prefix = out / path.stem
    if is_cube(ds):
        return plot_cube(ds, prefix, every_value=True)
    if "u_section" not in ds or "time" not in ds.u_section.dims:
        from .errors import SceneError
        raise SceneError(f"{path}: neither a sweep cube nor a run file (no u_section(time))")
    return plot_run(ds, prefix)


def is_cube(ds) -> bool:
    return "sweep_name" in ds.attrs and "job" in ds.data_vars


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


# ---------------------------------------------------------------------------
# Cubes
# ---------------------------------------------------------------------------

def _sweep_dims(ds) -> list[str]:
    return [d for d in ds.u_mean.dims]


def _x_dim(ds) -> str | None:
    dims = _sweep_dims(ds)
    for d in _X_PREFERENCE:
        if d in dims:
            return d
    for d in dims:
        if np.issubdtype(ds[d].dtype, np.number):
            return d
    return None


def _lines(ds, x: str | None):
    """(label, selection dict) per line: every combination of the other dims."""
    others = [d for d in _sweep_dims(ds) if d != x]
    for combo in itertools.product(*(ds[d].values.tolist() for d in others)):
        sel = dict(zip(others, combo))
        label = ", ".join(f"{v}" if isinstance(v, str) else f"{d}={v:g}" for d, v in sel.items())
        yield label or ds.attrs.get("sweep_name", ""), sel


def _axis_label(ds, d: str) -> str:
    return {"wo": "Womersley number Wo", "frequency": "frequency f (Hz)"}.get(d, ds[d].attrs.get("scene_key", d))


def fixed_title(ds) -> str:
    """What a cube's jobs share, for its figures' titles: the sweep, its
    mechanism, Wo and f unless swept (from the jobs' scenes), its preset."""
    import yaml

    dims = _sweep_dims(ds)
    preset = Path(str(ds.attrs.get("preset", "none"))).stem   # a preset given as a file: its name
    shared = {}
    if "scene" in ds:
        scenes = [yaml.safe_load(t) for t in np.unique(ds.scene.values.astype(str)) if t]
        picks = {"mechanism": lambda d: d["mechanism"]["name"], "wo": lambda d: d["fluid"]["wo"],
                 "frequency": lambda d: d["time"]["frequency"]}
        for name, get in picks.items():
            try:
                vals = {get(d) for d in scenes}
            except (KeyError, TypeError):
                continue
            if name not in dims and len(vals) == 1 and None not in vals:
                shared[name] = vals.pop()
    parts = [shared["mechanism"]] if "mechanism" in shared else []
    parts += [f"Wo = {shared['wo']:g}"] if "wo" in shared else []
    parts += [f"f = {shared['frequency']:g} Hz"] if "frequency" in shared else []
    return f"{ds.attrs.get('sweep_name', '')}: " + ", ".join(parts + [f"preset {preset}"])


def _value_text(d: str, v) -> str:
    return f"{v}" if isinstance(v, str) else f"{d} = {v:g}"


def plot_cube(ds, prefix: Path, every_value: bool = False) -> list[Path]:
    """u_mean against the swept number, and u/U(t/T): with ``every_value``
    one line per swept value (one dim), or small multiples, one panel per
    value of the swept number (two or more dims); else one line per other
    dim at the swept number nearest 1."""
    prefix = Path(prefix)
    x = _x_dim(ds)
    title = fixed_title(ds)
    written = [_save(_u_mean_figure(ds, x, title), prefix.with_name(prefix.name + "_u_mean.png"))]
    if "u_section" in ds and "time" in ds.u_section.dims:
        fig = section_figure(ds, title) if every_value else _section_near_one(ds, x, title)
        written.append(_save(fig, prefix.with_name(prefix.name + "_u_section.png")))
    return written


def _u_mean_figure(ds, x, title) -> Figure:
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    if x is None:  # nothing numeric to put on the x axis: one bar per job
        labels = [lab for lab, _ in _lines(ds, None)]
        values = [float(ds.u_mean.sel(sel)) for _, sel in _lines(ds, None)]
        errors = [float(band_of(ds, sel)) for _, sel in _lines(ds, None)]
        ax.bar(range(len(values)), values, yerr=errors, capsize=3)
        ax.set_xticks(range(len(values)), labels, rotation=30, ha="right")
    else:
        xv = ds[x].values.astype(float)
        for i, (label, sel) in enumerate(_lines(ds, x)):
            u = ds.u_mean.sel(sel).values.astype(float)
            ok = ds.status.sel(sel).values == "ok"
            color = f"C{i % 10}"
            ax.plot(xv, np.where(ok, u, np.nan), "-o", color=color, label=label)
            ax.errorbar(xv, np.where(ok, u, np.nan), yerr=band_of(ds, sel), fmt="none", color=color, capsize=3)
            if (~ok).any():
                ax.plot(xv[~ok], u[~ok], "o", mfc="none", color=color)
        if x == "wo" or (xv.min() > 0 and xv.max() / xv.min() > 20):
            ax.set_xscale("log")
            ax.minorticks_off()
        ax.set_xticks(xv, [f"{v:g}" for v in xv])
        ax.set_xlabel(_axis_label(ds, x))
        if (ds.status.values != "ok").any():
            ax.plot([], [], "o", mfc="none", color="0.4", label="not ok (diverged / failed / missing)")
        ax.legend(fontsize="small")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_ylabel("mean flow u/U (diameters per beat)" + _band_label(ds))
    ax.set_title(title)
    return fig


def band_of(ds, sel):
    """The 95 % band of u_mean at ``sel`` (zeros where the cube has none: no bar drawn)."""
    if "u_mean_error" not in ds:
        return np.zeros(np.shape(ds.u_mean.sel(sel).values))
    return np.nan_to_num(ds.u_mean_error.sel(sel).values.astype(float), nan=0.0)


def _band_label(ds) -> str:
    if "u_mean_error" not in ds or not np.isfinite(ds.u_mean_error.values.astype(float)).any():
        return ""
    return "\n(bars: 95 % band, u_mean_error)"


def calibration_figure(ds, path: Path) -> Path:
    """u_mean against Wo, one curve per ``k_muscle`` choice (``auto``, ``calibrate``), above the peak
    contraction each run reached (its largest per-beat peak; a bar to the smallest), with the
    target +- 0.02 shaded. ``ds``: a cube with dims ``k_muscle`` and ``wo`` (sweeps/wo_calibrated.yaml)."""
    fig = Figure(figsize=(6.4, 6.4), layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True)
    wo = ds.wo.values.astype(float)
    other = {d: ds[d].values[0] for d in ds.u_mean.dims if d not in ("k_muscle", "wo")}
    for i, k in enumerate(ds.k_muscle.values.tolist()):
        c = ds.sel(k_muscle=k, **other)
        ok = c.status.values == "ok"
        u = np.where(ok, c.u_mean.values.astype(float), np.nan)
        ax.plot(wo, u, "-o", color=f"C{i}", label=f"k_muscle: {k}")
        ax.errorbar(wo, u, yerr=band_of(ds, {"k_muscle": k, **other}), fmt="none", color=f"C{i}", capsize=3)
        peaks = c.contraction_pulse.values.astype(float)
        with warnings.catch_warnings():   # (a job without beats: NaN)
            warnings.simplefilter("ignore", RuntimeWarning)
            hi, lo = np.nanmax(peaks, axis=-1), np.nanmin(peaks, axis=-1)
        hi, lo = np.where(ok, hi, np.nan), np.where(ok, lo, np.nan)
        bx.errorbar(wo * (1 + 0.04 * (i - 0.5)), hi, yerr=[hi - lo, np.zeros_like(hi)], fmt="o", color=f"C{i}",
                    capsize=2, label=f"k_muscle: {k}")
    target = float(ds.attrs.get("contraction_target", 0.8))
    bx.axhspan(target - 0.02, target + 0.02, color="0.85", label=f"target {target:g} ± 0.02")
    ax.set_xscale("log")
    ax.minorticks_off()
    bx.set_xticks(wo, [f"{v:g}" for v in wo])
    bx.set_xlabel("Womersley number Wo")
    ax.set_ylabel("mean flow u/U" + _band_label(ds))
    bx.set_ylabel("peak contraction per beat")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.legend(fontsize="small")
    bx.legend(fontsize="small")
    ax.set_title(fixed_title(ds))
    return _save(fig, Path(path))


def _section_near_one(ds, x, title) -> Figure:
    """u/U(t/T) at the swept number nearest 1, one line per other dim."""
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    at = {}
    if x is not None:
        xv = ds[x].values.astype(float)
        at = {x: ds[x].values[int(np.argmin(np.abs(np.log(xv / 1.0)) if xv.min() > 0
                                           else np.abs(xv - 1.0)))]}
    for i, (label, sel) in enumerate(_lines(ds, x)):
        ax.plot(ds.time.values, ds.u_section.sel({**sel, **at}).values, color=f"C{i % 10}", label=label, lw=1.2)
    _section_axes(ax)
    ax.set_title(f"{title}" + (f" at {x} = {float(at[x]):g}" if at else ""))
    ax.legend(fontsize="small")
    return fig


def _section_axes(ax) -> None:
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("t / T")
    ax.set_ylabel("u / U")


def section_figure(ds, title: str | None = None) -> Figure:
    """u/U(t/T) of every job: one panel per value of the swept number (the
    first sweep dim with one dim), each with one line per combination of
    the other dims (one line per swept value with one dim)."""
    dims = _sweep_dims(ds)
    x = _x_dim(ds) or dims[0]
    panel_dim = x if len(dims) > 1 else None
    line_dims = [d for d in dims if d != panel_dim]
    panels = ds[panel_dim].values.tolist() if panel_dim else [None]
    ncol = min(len(panels), 3)
    nrow = -(-len(panels) // ncol)
    fig = Figure(figsize=(4.2 * ncol + 1.6, 3.2 * nrow + 0.6), layout="constrained")
    axes = [fig.add_subplot(nrow, ncol, k + 1) for k in range(len(panels))]
    combos = list(itertools.product(*(ds[d].values.tolist() for d in line_dims)))
    for ax, pv in zip(axes, panels):
        for i, combo in enumerate(combos):
            sel = dict(zip(line_dims, combo), **({panel_dim: pv} if panel_dim else {}))
            if str(ds.status.sel(sel).values) == "excluded":
                continue
            label = ", ".join(_value_text(d, v) for d, v in zip(line_dims, combo))
            ok = str(ds.status.sel(sel).values) == "ok"
            ax.plot(ds.time.values, ds.u_section.sel(sel).values, color=f"C{i % 10}", lw=1.2,
                    ls="-" if ok else ":", label=label + ("" if ok else f" ({ds.status.sel(sel).values})"))
        _section_axes(ax)
        if panel_dim:
            ax.set_title(_value_text(panel_dim, pv), fontsize="medium")
    axes[0].legend(fontsize="small")
    fig.suptitle(title or fixed_title(ds))
    return fig


# ---------------------------------------------------------------------------
# Runs
# ---------------------------------------------------------------------------

def _space_time(ax, fig, t, field, label, cmap, **kw):
    s = np.linspace(0.0, 1.0, field.shape[1])
    m = ax.pcolormesh(t, s, field.T, shading="nearest", cmap=cmap, **kw)
    ax.set_xlabel("t / T")
    ax.set_ylabel("s / L (inflow -> outflow)")
    fig.colorbar(m, ax=ax, label=label)


def plot_run(ds, prefix: Path) -> list[Path]:
    """u/U trace + gap kymograph (+ FHN space-time), and field snapshots."""
    prefix = Path(prefix)
    t = ds.time.values
    has_v = "v" in ds and ds.v.dims == ("time", "fhn_node")
    fig = Figure(figsize=(11 if has_v else 6.4, 6.4), layout="constrained")
    grid = fig.add_gridspec(2, 2 if has_v else 1, height_ratios=(1, 1.3))
    ax = fig.add_subplot(grid[0, :])
    ax.plot(t, ds.u_section.values, lw=1.2)
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_ylabel("u / U")
    ax.set_xlabel("t / T")
    status = ds.attrs.get("status", "?")
    ax.set_title(f"{ds.attrs.get('mechanism', '')}, Wo = {ds.attrs.get('wo', math.nan):.3g}, "
                 f"f = {ds.attrs.get('frequency', math.nan):.3g} Hz, {ds.attrs.get('grid', '')}: "
                 f"u_mean = {float(ds.u_mean):.3g} ({status})")
    if "gap" in ds:
        _space_time(fig.add_subplot(grid[1, 0]), fig, t, ds.gap.values, "gap / d", "viridis",
                    vmin=0, vmax=max(1.0, float(np.nanmax(ds.gap.values))))
    if has_v:
        axv = fig.add_subplot(grid[1, 1])
        _space_time(axv, fig, t, ds.v.values, "FHN potential v", "magma")
        axv.set_title("action potential")
    written = [_save(fig, prefix.with_name(prefix.name + "_trace.png"))]

    if "snap" in ds.dims:
        written.append(_save(_snapshots(ds), prefix.with_name(prefix.name + "_snapshots.png")))
    return written


def _pick_snapshots(ts: np.ndarray) -> list[int]:
    """Indices nearest T/4, T/2, 3T/4, T of the last complete period."""
    last = max(1.0, math.floor(float(ts.max()) + 1e-9))
    want = [last - 1 + q for q in (0.25, 0.5, 0.75, 1.0)]
    picks = []
    for w in want:
        i = int(np.argmin(np.abs(ts - w)))
        if i not in picks:
            picks.append(i)
    return picks


def _snapshots(ds) -> Figure:
    ts = ds.snap_time.values
    picks = _pick_snapshots(ts)
    fig = Figure(figsize=(3.4 * len(picks), 3.2), layout="constrained")
    axes = [fig.add_subplot(1, len(picks), k + 1) for k in range(len(picks))]
    mm = 1e3
    vort = "vorticity" in ds
    if vort:
        w = ds.vorticity.values[picks]
        lim = float(np.nanpercentile(np.abs(w), 99.5)) or 1.0
    for ax, i, k in zip(axes, picks, range(len(picks))):
        if vort:
            m = ax.pcolormesh(ds.x.values * mm, ds.y.values * mm, ds.vorticity.values[i], shading="nearest",
                              cmap="RdBu_r", vmin=-lim, vmax=lim)
        if "boundary_snap" in ds:
            X = ds.boundary_snap.values[i]
            ax.plot(X[:, 0] * mm, X[:, 1] * mm, ".", ms=0.5, color="k")
        if "tracers" in ds:
            P = ds.tracers.values[i]
            ax.scatter(P[:, 0] * mm, P[:, 1] * mm, s=1.5, color="tab:green", lw=0, zorder=3)
        ax.set_aspect("equal")
        ax.set_title(f"t/T = {ts[i]:.3g}")
        ax.set_xlabel("x (mm)")
        if k == 0:
            ax.set_ylabel("y (mm)")
    if vort:
        fig.colorbar(m, ax=axes, label="vorticity (1/s)", shrink=0.8)
    return fig
