"""io: the only module that touches xarray and netCDF.

One run -> one Dataset -> one NetCDF file. Dims: ``time`` (output samples,
in t/T), ``station`` (heart arclength), ``point`` (boundary points), ``xy``,
``pulse`` (complete periods), ``snap`` (optional field snapshots), ``x``,
``y`` (grid), ``tracer``. The whole scene is stored as YAML in the global
attribute ``scene``; writes are atomic (temporary file, then rename).
"""
from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .analysis.summary import OUTPUT_VARIABLES, SUMMARY_VARIABLES
from .errors import SceneError
from .files import atomic_write, atomic_write_bytes
from .core.grid import Grid
from .scene import scene_from_yaml

class UnwrittenOutput(SceneError):
    """A finished run whose file could not be written; ``kept`` is the restart
    file that holds its state (None if none could be written either)."""

    def __init__(self, output, error: OSError, kept):
        self.output, self.error, self.kept = Path(output), error, kept
        where = f"its state is kept in {kept}" if kept else "no restart file could be written either"
        super().__init__(f"output {str(output)!r}: the run finished but could not be written "
                         f"({error.strerror or error}); {where}")


def _attrs(name, variables):
    _, units, long = variables.get(name, ((), "", name))
    return {"units": units, "long_name": long}


def _dims(name, ndim, variables, leading=()):
    if name in variables:
        return variables[name][0]
    return tuple(leading) + tuple(f"{name}_dim{i}" for i in range(len(leading), ndim))


def to_dataset(record) -> xr.Dataset:
    """Build the run Dataset from a :class:`~sweepib.run.simulation.RunRecord`."""
    scene = record.scene
    series = {k: np.asarray(v) for k, v in record.series.items()}
    t = series.pop("t", np.zeros(0))
    coords = {"time": ("time", t, {"units": "1", "long_name": "t / T"})}
    data = {}
    var = {**OUTPUT_VARIABLES, **SUMMARY_VARIABLES, **record.variables}
    if "gap" in series:
        gap = series["gap"]
        series["gap_min"] = gap.min(axis=1) if gap.size else gap.reshape(0)
    for name, arr in series.items():   # an unregistered series still runs along time
        data[name] = (_dims(name, arr.ndim, var, ("time",)), arr, _attrs(name, var))
    for name, (dims, arr, at) in record.coords.items():
        coords[name] = (dims, arr, at)
    for name, value in record.summary.items():
        value = np.asarray(value)
        if name == "u_pulse":
            coords["pulse"] = ("pulse", np.arange(len(value)), {"long_name": "period index"})
        data[name] = (_dims(name, value.ndim, var), value, _attrs(name, var))
    snaps = {k: np.asarray(v) for k, v in record.snapshots.items()}
    if snaps:
        coords["snap_time"] = ("snap", snaps.pop("t"), {"units": "1", "long_name": "t / T of snapshot"})
        if "vorticity" in snaps or "pressure" in snaps:
            x, y = Grid.from_spec(scene.grid).coords()
            coords["x"] = ("x", x, {"units": "m"})
            coords["y"] = ("y", y, {"units": "m"})
        for name, arr in snaps.items():
            data[name] = (_dims(name, arr.ndim, var), arr, _attrs(name, var))
    attrs = {k: v for k, v in record.attrs.items()}
    g = scene.grid
    attrs.update(
        scene=scene.to_yaml(), scene_digest=scene.digest(), sweepib_version=__version__,
        mechanism=scene.mechanism.name, grid=f"{g.nx}x{g.ny}", h=g.lx / g.nx,
        wo=scene.wo, mu=scene.mu, frequency=scene.time.frequency, period=scene.period,
        U=scene.U, diameter=scene.structure.diameter,
    )
    attrs = {k: (int(v) if isinstance(v, (bool, np.bool_)) else v) for k, v in attrs.items()}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a run or cube file atomically (:func:`sweepib.files.atomic_write`)."""
    enc = {name: {"zlib": True, "complevel": 1} for name, v in ds.data_vars.items() if v.ndim >= 2}
    return atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4", encoding=enc))


#: ``state["format"]`` of every restart file this version writes.
CHECKPOINT_FORMAT = "sweepib checkpoint"
_CHECKPOINT_KEYS = ("scene", "step", "X", "u", "record")


def write_checkpoint(state: dict, path: str | os.PathLike) -> Path:
    """Write a run's restart state (:func:`sweepib.run.checkpoint.state_of`) atomically."""
    state = dict(state, format=CHECKPOINT_FORMAT, sweepib_version=__version__)
    return atomic_write_bytes(path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def read_checkpoint(path: str | os.PathLike) -> dict:
    """The state a restart file holds (``state["scene"]`` is its scene's YAML).

    Raises :class:`SceneError` if ``path`` is missing or is not a restart
    file this version can continue (saying which version wrote it, if it
    says)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: checkpoint " + ("is a folder" if path.is_dir() else "does not exist"))
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except Exception as exc:   # unpickling garbage raises almost anything
        raise SceneError(f"{path}: not a sweepib checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(state, dict) or not all(k in state for k in _CHECKPOINT_KEYS):
        ver = state.get("sweepib_version") if isinstance(state, dict) else None
        raise SceneError(f"{path}: not a sweepib checkpoint"
                         + (f" this version ({__version__}) can continue (written by sweepib {ver})" if ver else
                            f" (it lacks {[k for k in _CHECKPOINT_KEYS if not isinstance(state, dict) or k not in state]})"))
    return state


def replace_summary(ds: xr.Dataset, summary: dict) -> xr.Dataset:
    """A copy of a run dataset with its summary variables set to new values
    (same dims as stored; a variable the file does not hold yet is added),
    with the current units and long names."""
    out = ds.copy()
    for name, value in summary.items():
        if name in out.data_vars:
            out[name] = (out[name].dims, np.asarray(value, dtype=out[name].dtype),
                         {**out[name].attrs, **_attrs(name, SUMMARY_VARIABLES)})
        else:
            value = np.asarray(value)
            out[name] = (_dims(name, value.ndim, SUMMARY_VARIABLES), value, _attrs(name, SUMMARY_VARIABLES))
    return out


def read(path) -> xr.Dataset:
    """Open a run or cube file fully into memory (the file is closed).

    Raises :class:`SceneError` if ``path`` is missing or not a NetCDF file."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{path}: " + ("is a folder, not a NetCDF file" if path.is_dir() else "does not exist"))
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        raise SceneError(f"{path}: not a NetCDF file sweepib can read ({type(exc).__name__}: {exc})") from None


def unreadable(path) -> str | None:
    """Why the run file ``path`` cannot be gathered (truncated, empty, not
    NetCDF, no ``status``), or None if it can: what a gather reads of it is
    read in full."""
    try:
        attrs = _small_vars(path).attrs
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return None if "status" in attrs else "no status attribute"


def scene_from_dataset(ds: xr.Dataset):
    """Rebuild the Scene that produced a run dataset."""
    return scene_from_yaml(ds.attrs["scene"])


# ---------------------------------------------------------------------------
# Sweep cubes (used by sweepib.study.executors, which does not import xarray)
# ---------------------------------------------------------------------------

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
_RAGGED = ("pulse", "beat")  # per-period dims, padded with NaN to the longest job


def read_attrs(path) -> dict | None:
    """Global attributes of a NetCDF file, or None if it cannot be read."""
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return dict(ds.attrs)
    except (OSError, ValueError, RuntimeError):
        return None


def failed_dataset(scene, reason: str) -> xr.Dataset:
    """A stub result for a run that crashed before it produced a record."""
    attrs = dict(status="failed", reason=reason, fail_time=np.nan, fail_where="", wall_time=np.nan,
                 setup_time=np.nan, scene=scene.to_yaml(), scene_digest=scene.digest(),
                 sweepib_version=__version__, mechanism=scene.mechanism.name)
    return xr.Dataset({"u_mean": ((), np.nan, _attrs("u_mean", SUMMARY_VARIABLES))}, attrs=attrs)


def _small_vars(path) -> xr.Dataset:
    """A job file's scalars, time series and per-period values (not X, gap ...)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        keep = [n for n, v in ds.data_vars.items()
                if v.dims == () or (v.ndim == 1 and v.dims[0] in ("time",) + _RAGGED)]
        return ds[keep].load()


def finished_cells(path) -> dict[str, xr.Dataset]:
    """The run cells of a gathered cube (status not ``missing`` or
    ``excluded``) by job digest, each as the small Dataset its job file gave
    (:func:`_small_vars`), so :func:`build_cube` can rebuild the cube where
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
    from .study.bands import BAND_VARIABLES
    own = ("status", "reason", "job", "scene", "fft_plans", *CUBE_ATTRS, *OPTIONAL_CUBE_ATTRS, *BAND_VARIABLES)
    names = [n for n, v in cube.data_vars.items() if v.dims[:len(sweep_dims)] == sweep_dims
             and len(v.dims) - len(sweep_dims) <= 1 and undo.get(n, n) not in own
             and set(v.dims[len(sweep_dims):]) <= {"time", *_RAGGED}
             and np.issubdtype(v.dtype, np.number)]   # (an analysis's own labels are not job values)
    cells = {}
    for index in np.ndindex(cube.status.shape):
        at = dict(zip(sweep_dims, index))
        status = str(cube.status[at].values)
        if status in ("missing", "excluded"):
            continue
        cell = cube[names].isel(at, drop=True)
        cell = cell.drop_vars([c for c in cell.coords if c not in cell.dims])
        for dim in [d for d in ("time", *_RAGGED) if d in cell.dims]:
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
            ds = _small_vars(path)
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
    from .analysis.signatures import nonlinearity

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
