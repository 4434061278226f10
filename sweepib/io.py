"""io: one run's file, and NetCDF reading and writing.

One run -> one Dataset -> one NetCDF file (a sweep's cube is assembled by
:mod:`sweepib.study.cube`). Dims: ``time`` (output samples,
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


#: per-period dims, padded with NaN to the longest job in a cube
RAGGED = ("pulse", "beat")


def small_vars(path) -> xr.Dataset:
    """A run file's scalars, time series and per-period values (not X, gap ...): what a gather reads."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        keep = [n for n, v in ds.data_vars.items()
                if v.dims == () or (v.ndim == 1 and v.dims[0] in ("time",) + RAGGED)]
        return ds[keep].load()


def unreadable(path) -> str | None:
    """Why the run file ``path`` cannot be gathered (truncated, empty, not
    NetCDF, no ``status``), or None if it can: what a gather reads of it is
    read in full."""
    try:
        attrs = small_vars(path).attrs
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return None if "status" in attrs else "no status attribute"


def scene_from_dataset(ds: xr.Dataset):
    """Rebuild the Scene that produced a run dataset."""
    return scene_from_yaml(ds.attrs["scene"])


# ---------------------------------------------------------------------------
# Sweep cubes (used by sweepib.study.executors, which does not import xarray)
# ---------------------------------------------------------------------------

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
