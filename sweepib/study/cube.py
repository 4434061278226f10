"""The cube: job files (or the cells of an earlier cube) assembled into one
labelled Dataset on the sweep's dims (:func:`build_cube`), the cells a
gathered cube keeps for a clone without job files (:func:`finished_cells`),
and the frequency sweeps' nonlinearity of u_mean (:func:`add_nonlinearity`).
One run's file is :mod:`sweepib.io`'s."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from ..analysis.summary import SUMMARY_VARIABLES
from ..errors import SceneError
from ..io import RAGGED, read, small_vars
from ..scene import scene_from_yaml

#: Run attributes copied into a cube as variables on the sweep dims.
CUBE_ATTRS = {
    "wall_time": ("s", "time-stepping wall time of the job"),
    "setup_time": ("s", "model set-up time (FFTW plans, structure)"),
    "startup_time": ("s", "job wall time outside the time loop (imports, set-up, numba cache load)"),
    "job_time": ("s", "wall time of the whole job in its worker"),
    "dt": ("s", "time step"),
    "steps": ("1", "time steps taken"),
    "min_gap": ("1", "minimum heart-wall gap / d over the run"),
    "max_tether_drift": ("1", "max rigid-wall drift / d over the run"),
    "max_drive_lag": ("1", "max distance of the driven heart-wall points from their moving targets / d "
                           "over the run (NaN: no driven walls)"),
    "lumen_change": ("1", "change of the loop's lumen area over the run, relative (leakage through the walls)"),
}
#: Job attributes a cube holds only where some job has them (cubes gathered before them stay as they were).
OPTIONAL_CUBE_ATTRS = {
    "k_muscle": ("N/m^3", "muscle stiffness used ('auto' or 'calibrate' resolved; NaN: no muscles)"),
    "calibration_contraction": ("1", "first-beat peak contraction the k_muscle calibration reached (NaN: not calibrated)"),
    "calibration_runs": ("1", "one-beat runs the k_muscle calibration made (NaN: not calibrated)"),
    "calibration_wall": ("s", "wall time of those runs, when the calibration was made (NaN: not calibrated)"),
}


def finished_cells(path) -> dict[str, xr.Dataset]:
    """The run cells of a gathered cube (status not ``missing`` or
    ``excluded``) by job digest, each as the small Dataset its job file gave
    (:func:`small_vars`), so :func:`build_cube` can rebuild the cube where
    the job files are gone: a clone keeps the cubes, not the jobs folders.
    Samples and periods no variable of the cell has are dropped. A cell that
    kept its scene is keyed by that scene's digest under the current code
    (as :func:`sweepib.study.executors.rehash` does for job files, so a new scene key
    does not orphan it), else by the digest it was gathered under."""
    if not Path(path).exists():
        return {}
    cube = read(path)
    sweep_dims = cube.status.dims
    undo = {f"run_{c}": c for c in cube.coords}          # build_cube's renaming of swept names
    from .bands import BAND_VARIABLES
    own = ("status", "reason", "job", "scene", "fft_plans", *CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS, *BAND_VARIABLES)
    names = [n for n, v in cube.data_vars.items() if v.dims[:len(sweep_dims)] == sweep_dims
             and len(v.dims) - len(sweep_dims) <= 1 and undo.get(n, n) not in own
             and set(v.dims[len(sweep_dims):]) <= {"time", *RAGGED}
             and np.issubdtype(v.dtype, np.number)]   # (an analysis's own labels are not job values)
    cells = {}
    for index in np.ndindex(cube.status.shape):
        at = dict(zip(sweep_dims, index))
        status = str(cube.status[at].values)
        if status in ("missing", "excluded"):
            continue
        cell = cube[names].isel(at, drop=True)
        cell = cell.drop_vars([c for c in cell.coords if c not in cell.dims])
        for dim in [d for d in ("time", *RAGGED) if d in cell.dims]:
            has = np.zeros(cell.sizes[dim], bool)
            for v in cell.data_vars.values():
                if v.dims == (dim,):
                    has |= np.isfinite(v.values)
            last = has.nonzero()[0].max() + 1 if has.any() else 0
            cell = cell.isel({dim: np.flatnonzero(has) if dim == "time" else slice(0, last)})
        cell = cell.rename({n: undo[n] for n in cell.data_vars if n in undo})
        cell.attrs = {"status": status, "reason": str(cube.reason[at].values)}
        if "fft_plans" in cube and str(cube.fft_plans[at].values):
            cell.attrs["fft_plans"] = str(cube.fft_plans[at].values)
        digest = str(cube.job[at].values)
        if "scene" in cube and str(cube.scene[at].values):
            cell.attrs["scene"] = str(cube.scene[at].values)
            try:
                digest = scene_from_yaml(cell.attrs["scene"]).digest()
            except SceneError:   # a scene the current code no longer reads: keep its old digest
                pass
        for k in (*CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS):
            var = f"run_{k}" if f"run_{k}" in cube else k
            x = float(cube[var][at]) if var in cube.data_vars else np.nan   # (older cubes lack some)
            if np.isfinite(x):
                cell.attrs[k] = x
        cells[digest] = cell
    return cells


def build_cube(dims, extra, cells, attrs) -> xr.Dataset:
    """Assemble job results into one labelled Dataset.

    Parameters
    ----------
    dims : list of (name, values, attrs)
        The sweep axes in order; the cube's leading dims.
    extra : list of (name, dim, values, attrs)
        Non-dimension coordinates (the other keys of ``zip`` groups).
    cells : list of (index, digest, source)
        One per job: its position in the cube and its result file (which
        may not exist yet: status ``missing``), or a cell of an earlier cube
        (:func:`finished_cells`). Points of the cube without a cell were
        excluded (status ``excluded``).
    attrs : dict
        Global attributes (the sweep file ...).

    Every scalar of the job files becomes a variable on ``dims``, every
    ``time`` series a variable on ``dims + (time,)`` with the time axis (t/T)
    aligned across jobs (NaN where a job has no sample, e.g. after it
    diverged), ``pulse`` / ``beat`` values are padded with NaN.
    """
    names = [d for d, _, _ in dims]
    shape = tuple(len(v) for _, v, _ in dims)
    book, found, var_attrs = _read_cells(cells, shape)
    coords = {d: (d, np.asarray(v), a) for d, v, a in dims}
    for name, dim, values, a in extra:
        coords[name] = (dim, np.asarray(values), a)
    data = _stack(found, var_attrs, names, shape, coords)
    for k, (units, long) in CUBE_ATTRS.items():
        data[k] = (names, book[k], {"units": units, "long_name": long})
    for k, (units, long) in OPTIONAL_CUBE_ATTRS.items():
        if np.isfinite(book[k].astype(float)).any():
            data[k] = (names, book[k], {"units": units, "long_name": long})
    data["status"] = (names, book["status"].astype(str), {
        "long_name": "job status: ok, diverged, failed, interrupted, missing (not run), excluded"})
    data["reason"] = (names, book["reason"].astype(str), {"long_name": "why the job did not finish ok"})
    data["job"] = (names, book["job"].astype(str), {"long_name": "job digest: the job file is <jobs_folder>/<job>.nc"})
    if any(book["scene"].ravel()):   # (cubes gathered before cubes kept them have none)
        data["scene"] = (names, book["scene"].astype(str), {"long_name": "the job's resolved scene (YAML), as "
                                                                         "its job file holds it"})
    if any(book["fft_plans"].ravel()):    # (jobs run before runs recorded their plans have none)
        data["fft_plans"] = (names, book["fft_plans"].astype(str), {
            "long_name": "the job's FFT plans: shipped <hash of sweepib/fftw_wisdom.txt>, or the FFTW planner"})
    # a run attribute named like a swept key (``dt``) keeps the run's value as ``run_dt``
    data = {(f"run_{k}" if k in coords else k): v for k, v in data.items()}
    attrs = dict(attrs, sweepib_version=__version__)
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _read_cells(cells, shape):
    """Per cell: the bookkeeping (status, reason, job, scene, fft_plans and
    :data:`CUBE_ATTRS`, each an array of ``shape``) and every variable
    (name -> {index: DataArray}, with the first attrs seen)."""
    book = {k: np.full(shape, "", dtype=object) for k in ("reason", "job", "scene", "fft_plans")}
    book["status"] = np.full(shape, "excluded", dtype=object)
    book.update({k: np.full(shape, np.nan) for k in (*CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS)})
    found: dict[str, dict] = {}
    var_attrs: dict[str, dict] = {}
    for index, dig, path in cells:
        book["job"][index] = dig
        if isinstance(path, xr.Dataset):
            ds = path
        elif not Path(path).exists():
            book["status"][index] = "missing"
            continue
        else:
            ds = small_vars(path)
        book["status"][index] = ds.attrs.get("status", "unknown")
        for k in ("reason", "scene", "fft_plans"):
            book[k][index] = ds.attrs.get(k, "")
        for k in (*CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS):
            if k in ds.attrs:
                book[k][index] = float(ds.attrs[k])
        for name, v in ds.data_vars.items():
            found.setdefault(name, {})[index] = v
            var_attrs.setdefault(name, dict(v.attrs))
    return book, found, var_attrs


def _stack(found, var_attrs, names, shape, coords) -> dict:
    """The cells' variables as arrays on the sweep dims (+ ``time``, aligned
    across jobs, or a per-period dim padded with NaN); adds those dims to
    ``coords``. Every summary variable is there, NaN where no job has it."""
    data = {}
    times = [np.round(v["time"].values, 9) for per in found.values() for v in per.values() if v.dims == ("time",)]
    t_all = np.unique(np.concatenate(times)) if times else np.zeros(0)
    if len(t_all):
        coords["time"] = ("time", t_all, {"units": "1", "long_name": "t / T"})
    ragged_len = {}
    for name, per in found.items():
        d0 = next(iter(per.values())).dims
        if d0 == ():
            arr = np.full(shape, np.nan)
            for index, v in per.items():
                arr[index] = float(v)
            data[name] = (names, arr, var_attrs[name])
        elif d0 == ("time",):
            arr = np.full(shape + (len(t_all),), np.nan)
            for index, v in per.items():
                pos = np.searchsorted(t_all, np.round(v["time"].values, 9))
                arr[index + (pos,)] = v.values
            data[name] = (names + ["time"], arr, var_attrs[name])
        else:
            dim = d0[0]
            n = max(v.size for v in per.values())
            ragged_len[dim] = max(ragged_len.get(dim, 0), n)
            arr = np.full(shape + (n,), np.nan)
            for index, v in per.items():
                arr[index + (slice(0, v.size),)] = v.values
            data[name] = (names + [dim], arr, var_attrs[name])
    # the paper's signatures are always in a cube (NaN where no job measured them,
    # e.g. runs shorter than one period), so analyses need not test for them
    for name, (vdims, units, long) in SUMMARY_VARIABLES.items():
        if name in data:
            continue
        for dim in vdims:
            ragged_len.setdefault(dim, 0)
        arr = np.full(shape + tuple(ragged_len[d] for d in vdims), np.nan)
        data[name] = (names + list(vdims), arr, {"units": units, "long_name": long})
    for dim, n in ragged_len.items():   # pad every per-period variable to a common length
        coords[dim] = (dim, np.arange(n), {"long_name": "period index" if dim == "pulse" else f"{dim} index"})
        for name, (dd, arr, a) in list(data.items()):
            if dd[-1] == dim and arr.shape[-1] < n:
                pad = np.full(arr.shape[:-1] + (n - arr.shape[-1],), np.nan)
                data[name] = (dd, np.concatenate([arr, pad], axis=-1), a)
    return data


#: Fits of :func:`add_nonlinearity`, in the order of its ``fit`` coordinate.
NONLINEARITY_FITS = ("origin", "affine")


def add_nonlinearity(cube: xr.Dataset, dim: str = "frequency") -> xr.Dataset:
    """Add how far ``u_mean`` is from linear in the swept number ``dim``.

    For every combination of the cube's other sweep dims (e.g. each
    ``conduction`` mode) the ``ok`` jobs' ``u_mean`` against ``dim`` is fitted
    through the origin (u = b f) and affinely (u = a + b f)
    (:func:`sweepib.analysis.signatures.nonlinearity`).

    Adds, on the other dims plus ``fit`` (``origin``, ``affine``):

    - ``nonlinearity``: relative residual RMS(u - fit) / RMS(u) of u_mean (u/U);
      0 = exactly linear;
    - ``nonlinearity_speed``: the same for the dimensional mean speed
      u_mean U (U = d f, so u_mean f up to the constant d);
    - ``nonlinearity_slope``, ``nonlinearity_intercept``: the u_mean fits
      (intercept 0 for ``origin``);

    and ``nonlinearity_points`` (the number of ok jobs used) on the other dims.
    """
    from ..analysis.signatures import nonlinearity

    u = cube.u_mean.where(cube.status == "ok")
    others = [d for d in u.dims if d != dim]
    u = u.transpose(*others, dim)
    f = cube[dim].values.astype(float)
    shape = u.shape[:-1]
    res, speed, slope, icpt = (np.full(shape + (2,), np.nan) for _ in range(4))
    points = np.zeros(shape, dtype=int)
    for idx in np.ndindex(*shape):
        y = u.values[idx].astype(float)
        fit, fit_speed = nonlinearity(f, y), nonlinearity(f, y * f)
        res[idx] = fit.origin_residual, fit.affine_residual
        speed[idx] = fit_speed.origin_residual, fit_speed.affine_residual
        slope[idx] = fit.origin_slope, fit.affine_slope
        icpt[idx] = 0.0 if np.isfinite(fit.origin_slope) else np.nan, fit.affine_intercept
        points[idx] = fit.n
    fdims = others + ["fit"]
    what = f"u_mean against {dim}"
    out = cube.assign_coords(fit=("fit", list(NONLINEARITY_FITS), {
        "long_name": "fitted model: origin (u = b f) or affine (u = a + b f)"}))
    out["nonlinearity"] = (fdims, res, {"units": "1", "long_name": f"relative residual of a linear fit of {what}"})
    out["nonlinearity_speed"] = (fdims, speed, {
        "units": "1", "long_name": f"relative residual of a linear fit of u_mean U (m/s) against {dim}"})
    per = "Hz" if cube[dim].attrs.get("scene_key") == "time.frequency" else dim
    out["nonlinearity_slope"] = (fdims, slope, {"units": f"1/{per}",
                                                "long_name": f"slope of the fit of {what}"})
    out["nonlinearity_intercept"] = (fdims, icpt, {"units": "1", "long_name": f"intercept of the fit of {what}"})
    out["nonlinearity_points"] = (others, points, {"long_name": "ok jobs in the fit"})
    out.attrs["nonlinearity_dim"] = dim
    return out
