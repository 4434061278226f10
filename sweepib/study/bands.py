"""Error bands in a gathered cube: ``u_mean_error`` beside ``u_mean``, from a
preset's measured error table (one-grid presets) or from each cell's own
grid ladder and perturbed members (a preset with ``converge:``), and the
CF metadata that lets other tools read the cube.

The estimators are :mod:`sweepib.analysis.uncertainty`; the guide's
docs/guide/errors.md says what a band means and how each is obtained.
"""
from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import xarray as xr

from ..analysis.uncertainty import combine, gci, member_halfwidth
from ..scene.presets import Convergence, ErrorTable

CONVENTIONS = "CF-1.8"

#: What a gather adds to a cube here: not job values (a rebuild of the cube from
#: its own cells, sweepib.study.cube.finished_cells, leaves them out and forms them again).
BAND_VARIABLES = ("u_mean_error", "u_mean_error_method", "u_mean_error_grid", "u_mean_error_members",
                  "u_mean_extrapolated", "u_mean_order", "u_mean_level", "status_level", "job_level", "h_level",
                  "u_mean_member", "members_used", "u_pulse_error")

ERROR_ATTRS = {"units": "1", "long_name": "95 % error band of u_mean: half-width, u/U"}
_METHOD = {"long_name": "how u_mean_error was obtained"}


def _key_doc(key: str) -> str:
    """The schema's doc of a dotted scene key ('' if none is found)."""
    from ..scene.load import field_classes
    section, name = key.split(".", 1)
    for cls in (cls for where, _, cls in field_classes() if where == section):
        for f in fields(cls):
            if f.name == name and f.metadata.get("doc"):
                return str(f.metadata["doc"])
    return ""


_UNITS = ("Hz", "m", "s", "Pa", "Pa s", "m/s", "N/m", "N/m^3", "kg/m^3", "N m^2")


def coordinate_attrs(key: str) -> dict:
    """``units`` and ``long_name`` of a coordinate set along a scene key, from
    the schema's doc (a doc ending in ", <unit>" gives the unit)."""
    doc = _key_doc(key)
    head, _, tail = doc.rpartition(", ")
    if head and tail.strip() in _UNITS:
        return {"units": tail.strip(), "long_name": head}
    return {"units": "1", "long_name": doc or key}


def _link(cube: xr.Dataset) -> xr.Dataset:
    """CF: u_mean names its error variables; the file states its conventions."""
    cube["u_mean"].attrs["ancillary_variables"] = " ".join(
        v for v in ("u_mean_error", "u_mean_error_method") if v in cube)
    cube.attrs["Conventions"] = CONVENTIONS
    return cube


def table_cell(table: ErrorTable, scene, u: float, status: str) -> tuple[float, str]:
    """One run's table band and how it was obtained: |error| x |u| (relative)
    or |error| (absolute, U) of the table's cell at the scene's mechanism, Wo
    and frequency; NaN, saying why, where the table has no such cell or the
    run is not ok."""
    if status != "ok":
        return math.nan, "no band: the job did not finish ok"
    cell = table.error(scene.mechanism.name, scene.wo, scene.time.frequency)
    if cell is None:
        note = table.notes.get(scene.mechanism.name)
        return math.nan, (f"no band: preset {table.preset} has no measured error at {scene.mechanism.name}, "
                          f"Wo {scene.wo:g}, {scene.time.frequency:g} Hz" + (f" ({note})" if note else ""))
    kind, value = cell
    return (abs(value) * abs(u) if kind == "relative" else abs(value),
            f"table: preset {table.preset}'s measured error at this (mechanism, Wo), {kind} "
            f"{value:+g}; not a per-run estimate" + (f" ({table.source})" if table.source else ""))


_TABLE_COMMENT = "the preset's measured u_mean error table (its YAML's error_budget)"


def table_bands(cube: xr.Dataset, table: ErrorTable, scenes: dict) -> xr.Dataset:
    """``u_mean_error`` of a one-grid preset (:func:`table_cell` of each job).

    ``scenes``: position in the cube (a tuple of indices) -> the job's Scene.
    """
    dims = list(cube.status.dims)
    err = np.full(cube.status.shape, np.nan)
    how = np.full(cube.status.shape, "", dtype=object)
    for index, scene in scenes.items():
        err[index], how[index] = table_cell(table, scene, float(cube.u_mean.values[index]),
                                            str(cube.status.values[index]))
    cube["u_mean_error"] = (dims, err, dict(ERROR_ATTRS, comment=_TABLE_COMMENT))
    cube["u_mean_error_method"] = (dims, how.astype(str), _METHOD)
    return _link(cube)


def run_band(ds: xr.Dataset, scene, table: ErrorTable) -> xr.Dataset:
    """A run file's ``u_mean_error`` from the table of the preset it ran
    under (an empty table for none: NaN, and the method says where a band
    comes from; ``scene`` is then not needed and may be None)."""
    if table.measured:
        err, how = table_cell(table, scene, float(ds.u_mean), str(ds.attrs.get("status")))
    else:
        err, how = math.nan, ("no band: a run's band is its preset's measured error table (sweepib run "
                              "--preset quick or standard) or a converged sweep's (docs/guide/errors.md)")
    ds["u_mean_error"] = ((), err, dict(ERROR_ATTRS, comment=_TABLE_COMMENT))
    ds["u_mean_error_method"] = ((), how, _METHOD)
    return _link(ds)


def cell_band(h, u_levels, u_members, order: float):
    """One cell's band: ``(Band of its ladder, the members' half-width, their
    quadrature sum)``; ``u_members`` None (no members): NaN and the ladder's alone."""
    band = gci(h, u_levels, order=order)
    if u_members is None:
        return band, math.nan, band.error
    w = member_halfwidth(u_members)
    return band, w, combine(band.error, w)


def converged(cube: xr.Dataset, conv: Convergence, h: list[float], mechanisms: dict) -> xr.Dataset:
    """A cube with ``level`` (and ``member``) dims reduced to the cells' best
    estimate and band.

    Every variable is the finest level's, member 0 (the cell's own run);
    ``u_mean_level`` (level) and ``status_level`` keep each level's u_mean
    and status, ``u_mean_member`` (member) the coarsest level's members;
    ``u_mean_error`` combines in quadrature the three-level GCI
    (``u_mean_error_grid``) and the members' prediction half-width
    (``u_mean_error_members``, where there are members);
    ``u_mean_extrapolated`` and ``u_mean_order`` are the Richardson value and
    the order used. ``h``: the cell size of each level; ``mechanisms``:
    position of a cell (the reduced cube's dims) -> its mechanism, for the
    preset's ``notes``.
    """
    has_members = "member" in cube.dims
    base = cube.isel(member=0) if has_members else cube
    finest = base.isel(level=-1)
    levels_u, levels_status = base.u_mean, base.status
    swept = [c for c in cube.coords if {"level", "member"} & set(cube[c].dims)]
    out = finest.drop_vars([c for c in swept if c in finest.coords])
    dims = list(out.status.dims)
    shape = out.status.shape
    grid_err, order, extrap = (np.full(shape, np.nan) for _ in range(3))
    member_err, total = np.full(shape, np.nan), np.full(shape, np.nan)
    u_best = np.full(shape, np.nan)
    used = np.zeros(shape, int)
    how = np.full(shape, "", dtype=object)
    member_u, ran = _coarsest_members(cube, "u_mean", dims)
    for index in np.ndindex(*shape):
        sel = dict(zip(dims, index))
        st = levels_status.isel(sel).values
        u = levels_u.isel(sel).values.astype(float)
        ok = np.array([str(s) == "ok" for s in st])
        if not ok.any():
            how[index] = "no band: no level finished ok"
            continue
        if not ok[-1]:
            how[index] = f"no band: the finest level is {st[-1]}"
            continue
        mine = member_u[index] if ran is not None and ran[index] > 1 else None
        if mine is not None:
            used[index] = ran[index]
        band, member_err[index], total[index] = cell_band(h, np.where(ok, u, np.nan), mine, conv.order)
        u_best[index], grid_err[index], order[index], extrap[index] = band.value, band.error, band.order, \
            band.extrapolated
        parts = [band.kind]
        if mine is not None:
            parts.append(f"members: {int(np.isfinite(mine).sum())} on the coarsest level, prediction half-width")
        note = conv.notes.get(mechanisms.get(index, ""))
        how[index] = "; ".join(parts + ([note] if note else []))
    out["u_mean"] = (dims, u_best, dict(cube.u_mean.attrs, long_name="u_mean of the finest level (the estimate "
                                                                      "u_mean_error is around)"))
    out["u_mean_error"] = (dims, total, dict(ERROR_ATTRS, comment="quadrature sum of u_mean_error_grid and "
                                                                  "u_mean_error_members"))
    out["u_mean_error_grid"] = (dims, grid_err, {"units": "1", "long_name": "95 % grid error of u_mean: Grid "
                                                 "Convergence Index of the levels"})
    out["u_mean_error_members"] = (dims, member_err, {"units": "1", "long_name": "95 % half-width of one "
                                   "run's u_mean against the perturbed members' mean"})
    out["u_mean_extrapolated"] = (dims, extrap, {"units": "1", "long_name": "Richardson-extrapolated u_mean"})
    out["u_mean_order"] = (dims, order, {"units": "1", "long_name": "order of convergence the band used "
                                         "(observed from three levels, or the preset's measured order)"})
    out["u_mean_error_method"] = (dims, how.astype(str), _METHOD)
    if "u_pulse" in cube and "pulse" in cube.dims:
        out["u_pulse_error"] = (dims + ["pulse"], _pulse_bands(cube, h, conv.order, dims),
                                dict(ERROR_ATTRS, long_name="95 % error band of u_pulse: half-width, u/U",
                                     comment="each period's band formed as u_mean_error's"))
        out["u_pulse"].attrs["ancillary_variables"] = "u_pulse_error"
    out = _per_run(out, cube, dims, h, used)
    out.attrs["converge"] = _converge_text(conv)
    return _link(out)


def _per_run(out: xr.Dataset, cube: xr.Dataset, dims: list[str], h, used) -> xr.Dataset:
    """``out`` with the runs behind each cell: every level's u_mean, status,
    job and cell size (dim ``level``), and the members' u_mean and count (dim ``member``)."""
    has_members = "member" in cube.dims
    base = cube.isel(member=0) if has_members else cube
    out = out.assign_coords(level=("level", cube.level.values, dict(cube.level.attrs)))
    out["u_mean_level"] = (dims + ["level"], base.u_mean.transpose(*dims, "level").values,
                           {"units": "1", "long_name": "u_mean of each grid level"})
    out["status_level"] = (dims + ["level"], base.status.transpose(*dims, "level").values.astype(str),
                           {"long_name": "job status of each grid level"})
    out["h_level"] = ("level", np.asarray(h, float), {"units": "m", "long_name": "cell size of each level"})
    out["job_level"] = (dims + ["level"], base.job.transpose(*dims, "level").values.astype(str),
                        {"long_name": "job digest of each grid level"})
    if has_members:
        out = out.assign_coords(member=("member", cube.member.values, dict(cube.member.attrs)))
        out["u_mean_member"] = (dims + ["member"], cube.u_mean.isel(level=0).transpose(*dims, "member").values,
                                {"units": "1", "long_name": "u_mean of each perturbed member, coarsest level"})
        out["members_used"] = (dims, used, {"units": "1", "long_name": "members run on the coarsest level (0: "
                                            "none; adaptive members stop once their band is within tolerance)"})
    return out


def _converge_text(conv: Convergence) -> str:
    """The cube's ``converge`` attribute: what each cell ran, in one line."""
    return (f"preset {conv.preset}: levels {dict(conv.levels)}, order {conv.order:g}"
            + (f", members {conv.member_key} x (1 + {list(conv.members)}) for "
               f"{list(conv.member_mechanisms)}" if conv.member_key else "")
            + (f", {conv.members_first} first, {conv.members_add} more at a time while their "
               f"half-width exceeds {conv.members_tolerance:g} x max(|u_mean|, 0.1)" if conv.members_first else "")
            + (f"; {conv.source}" if conv.source else ""))


def _pulse_bands(cube: xr.Dataset, h, order: float, dims: list[str]) -> np.ndarray:
    """Each cell's and period's band of u_pulse (dims + pulse), as :func:`converged`
    forms u_mean's: the GCI of the levels' u_pulse that period, in quadrature
    with the members' half-width; NaN where the finest level has no value."""
    base = cube.isel(member=0) if "member" in cube.dims else cube
    levels = base.u_pulse.where(base.status == "ok").transpose(*dims, "level", "pulse").values.astype(float)
    members, ran = _coarsest_members(cube, "u_pulse", dims)
    out = np.full(levels.shape[:-2] + levels.shape[-1:], np.nan)
    for index in np.ndindex(*levels.shape[:-2]):
        for k in range(levels.shape[-1]):
            u = levels[index][:, k]
            if not np.isfinite(u[-1]):
                continue
            mine = members[index][:, k] if ran is not None and ran[index] > 1 else None
            out[index + (k,)] = cell_band(h, u, mine, order)[2]
    return out


def _coarsest_members(cube: xr.Dataset, var: str, dims: list[str]):
    """``var`` of each cell's members on the coarsest level (dims, member, then
    var's own dims; NaN where a member is not ok) and how many members each
    cell ran (dims); ``(None, None)`` without a member dim."""
    if "member" not in cube.dims:
        return None, None
    first = cube.isel(level=0)
    values = first[var].where(first.status == "ok").transpose(*dims, "member", ...).values.astype(float)
    return values, (first.status != "excluded").sum("member").transpose(*dims).values


def cell_mechanisms(jobs, dims: list[str]) -> dict:
    """Position in the reduced cube (no level, member dims) -> the cell's mechanism."""
    keep = [i for i, d in enumerate(dims) if d not in ("level", "member")]
    return {tuple(job.index[i] for i in keep): job.scene.mechanism.name for job in jobs}


def level_sizes(jobs, dims: list[str]) -> list[float]:
    """The cell size of each level, from the jobs' scenes (the level axis's position)."""
    at = dims.index("level")
    h = {}
    for job in jobs:
        h.setdefault(job.index[at], job.scene.grid.h)
    return [h[i] for i in sorted(h)]
