"""io: the only module that touches xarray and netCDF.

One run -> one Dataset -> one NetCDF file. Dims: ``time`` (output samples,
in t/T), ``station`` (heart arclength), ``point`` (boundary points), ``xy``,
``pulse`` (complete periods), ``snap`` (optional field snapshots), ``x``,
``y`` (grid), ``tracer``. The whole scene is stored as YAML in the global
attribute ``scene``; writes are atomic (temporary file, then rename).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .grid import Grid
from .scene import scene_from_yaml

_LONG = {
    "u_section": ("1", "section-averaged counterclockwise velocity / U (U = d/T)"),
    "u_mean": ("1", "u_section averaged over complete periods"),
    "u_pulse": ("1", "u_section averaged over each complete period"),
    "gap": ("1", "heart-wall gap / d at each heart station"),
    "gap_min": ("1", "minimum heart-wall gap / d"),
    "tether": ("1", "max rigid-wall drift from its targets / d"),
    "X": ("m", "boundary point positions"),
    "vorticity": ("1/s", "vorticity"),
    "pressure": ("Pa", "pressure (zero mean)"),
    "tracers": ("m", "passive tracer positions"),
    "boundary_snap": ("m", "boundary point positions at snapshot times"),
}


def _attrs(name):
    units, long = _LONG.get(name, ("", name))
    return {"units": units, "long_name": long}


def to_dataset(record) -> xr.Dataset:
    """Build the run Dataset from a :class:`~sweepib.simulation.RunRecord`."""
    scene = record.scene
    series = {k: np.asarray(v) for k, v in record.series.items()}
    t = series.pop("t", np.zeros(0))
    coords = {"time": ("time", t, {"units": "1", "long_name": "t / T"})}
    data = {}
    for name, arr in series.items():
        if name == "X":
            data[name] = (("time", "point", "xy"), arr, _attrs(name))
        elif name == "gap":
            data[name] = (("time", "station"), arr, _attrs(name))
            data["gap_min"] = (("time",), arr.min(axis=1) if arr.size else arr.reshape(0),
                               _attrs("gap_min"))
        elif arr.ndim == 1:
            data[name] = (("time",), arr, _attrs(name))
        else:
            dims = ("time",) + tuple(f"{name}_dim{i}" for i in range(1, arr.ndim))
            data[name] = (dims, arr, _attrs(name))
    extra_coords = record.attrs.pop("_coords", {})
    for name, (dims, arr, at) in extra_coords.items():
        coords[name] = (dims, arr, at)
    for name, value in record.summary.items():
        value = np.asarray(value)
        if name == "u_pulse":
            data[name] = (("pulse",), value, _attrs(name))
            coords["pulse"] = ("pulse", np.arange(len(value)), {"long_name": "period index"})
        elif isinstance(value, np.ndarray) and value.ndim == 0:
            data[name] = ((), value, _attrs(name))
        else:
            dims = getattr(record, "summary_dims", {}).get(name)
            data[name] = (dims or tuple(f"{name}_dim{i}" for i in range(value.ndim)), value, _attrs(name))
    snaps = {k: np.asarray(v) for k, v in record.snapshots.items()}
    if snaps:
        coords["snap_time"] = ("snap", snaps.pop("t"), {"units": "1", "long_name": "t / T of snapshot"})
        g = Grid.from_spec(scene.grid)
        x, y = g.coords()
        if "vorticity" in snaps or "pressure" in snaps:
            coords["x"] = ("x", x, {"units": "m"})
            coords["y"] = ("y", y, {"units": "m"})
        for name, arr in snaps.items():
            if name in ("vorticity", "pressure"):
                data[name] = (("snap", "y", "x"), arr, _attrs(name))
            elif name == "tracers":
                data[name] = (("snap", "tracer", "xy"), arr, _attrs(name))
            else:
                data[name] = (("snap", "point", "xy"), arr, _attrs(name))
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
    """Write atomically: to a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    enc = {name: {"zlib": True, "complevel": 1} for name, v in ds.data_vars.items() if v.ndim >= 2}
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=enc)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def read(path) -> xr.Dataset:
    """Open a run or cube file fully into memory (the file is closed)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


def scene_from_dataset(ds: xr.Dataset):
    """Rebuild the Scene that produced a run dataset."""
    return scene_from_yaml(ds.attrs["scene"])
