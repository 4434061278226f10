"""The planner: a sweep expanded into validated jobs, one per point of its cube
(base scene < preset < ``set`` < grid/zip values), excluded points left out."""
from __future__ import annotations

import copy
import itertools
import math
import os

from ..errors import SceneError
from ..scene import apply_overrides, read_scene_dict, scene_from_dict
from ..scene.load import deep_merge
from .sweepfile import Job, Sweep, format_value, load_sweep, sweep_error

def _scene_dict(sweep: Sweep, label, spec) -> dict:
    where = "scene" if label is None else f"scenes.{sweep.axes[0].name}.{label}"
    try:
        if isinstance(spec, str):
            return read_scene_dict(_found(sweep, spec))
        spec = copy.deepcopy(spec)
        base = spec.pop("base", None)
        if base is not None and not isinstance(base, str):
            raise SceneError(f"base: expected the path of a scene file, got {base!r}")
        return deep_merge(read_scene_dict(_found(sweep, base)), spec) if base else spec
    except SceneError as exc:
        raise sweep_error(sweep.source, f"{where}: {exc}") from None


def _found(sweep: Sweep, rel: str):
    """``rel`` resolved from the sweep file's folder; a SceneError saying where it looked if absent."""
    path = sweep.root / rel
    if not path.exists():
        raise SceneError(f"{rel!r} not found (looked for {path.resolve()}; relative paths in a sweep "
                         "file start from its folder)")
    return path


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def _matches(rule: dict, point: dict) -> bool:
    """``point`` maps coordinate names and dotted keys to one job's values."""
    return all(any(_same(point[k], v) for v in vals) for k, vals in rule.items())


def _points(sweep: Sweep):
    """Every point of the cube: (index, coords, point, overrides by source,
    relative perturbations by key)."""
    for index in itertools.product(*(range(len(a)) for a in sweep.axes)):
        coords, point, over, rel = {}, {}, {}, {}
        for axis, i in zip(sweep.axes, index):
            vals = axis.values[i]
            coords[axis.name] = vals[0]
            point[axis.name] = vals[0]
            for key, v in zip(axis.keys, vals):
                point[key] = v
                if axis.relative:
                    rel[key] = v
                else:
                    over[key] = (v, f"{axis.source}.{key}")
        yield index, coords, point, over, rel


def _perturbed(data: dict, rel: dict) -> dict:
    """``data`` with each key of ``rel`` times 1 + its perturbation (0: unchanged)."""
    rel = {k: e for k, e in rel.items() if e != 0}
    if not rel:
        return data
    scene = scene_from_dict(data)
    return apply_overrides(data, {k: getattr(getattr(scene, k.split(".")[0]), k.split(".")[1]) * (1 + e)
                                  for k, e in rel.items()})


def _unwanted_member(sweep: Sweep, index: tuple, rel: dict, mechanism: str) -> bool:
    """A preset's members run on the coarsest level, for its member mechanisms only."""
    conv = sweep.convergence
    if conv is None or not any(rel.values()):
        return False
    level = sweep.dims().index("level")
    return index[level] != 0 or mechanism not in conv.member_mechanisms


def expand(sweep: Sweep | str | os.PathLike | dict, preset: str | None = None,
           results: str | os.PathLike | None = None) -> list[Job]:
    """Build and validate every job of a sweep.

    Raises :class:`SceneError` naming the sweep entry if any job's scene is
    invalid, before anything runs. Excluded points are left out.
    Each job runs single-threaded (``solver.fft_threads = 1``) unless the
    sweep sets ``solver.fft_threads`` itself. Under a preset with adaptive
    members, a cell has the members its finished ones in ``results`` call
    for (:func:`_adaptive_members`; without ``results``, the first round).
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    bases = {label: _scene_dict(sweep, label, spec) for label, spec in sweep.scenes.items()}
    scene_axis = sweep.axes[0].name if sweep.axes and sweep.axes[0].source == "scenes" else None
    forced = {} if "solver.fft_threads" in sweep.set or any(
        "solver.fft_threads" in a.keys for a in sweep.axes) else {"solver.fft_threads": 1}
    jobs = []
    for index, coords, point, over, rel in _points(sweep):
        if any(_matches(rule, point) for rule in sweep.exclude):
            continue
        label = coords[scene_axis] if scene_axis else None
        layers = [sweep.preset_overrides, sweep.set, {k: v for k, (v, _) in over.items()}, forced]
        where = {k: f"preset {sweep.preset}: {k}" for k in sweep.preset_overrides}
        where.update({k: f"set.{k}" for k in sweep.set})
        where.update({k: w for k, (_, w) in over.items()})
        data = bases[label]
        try:
            for layer in layers:
                data = apply_overrides(data, layer)
            scene = scene_from_dict(_perturbed(data, rel))
        except SceneError as exc:
            msg = str(exc)
            key = msg.split(":", 1)[0].strip()
            entry = where.get(key) or ", ".join(w for k, w in where.items() if k.split(".")[0] == key)
            if not entry:
                entry = "scene" if label is None else f"scenes.{scene_axis}.{label}"
            job = ", ".join(f"{k}={format_value(v)}" for k, v in coords.items())
            raise sweep_error(sweep.source, f"{entry} (job {job or 'the only one'}): {msg}") from None
        if _unwanted_member(sweep, index, rel, scene.mechanism.name):
            continue
        jobs.append(Job(scene=scene, coords=coords, index=index, digest=scene.digest()))
    jobs = _adaptive_members(sweep, jobs, results)
    if sweep.exclude and len(jobs) == 0:
        raise sweep_error(sweep.source, "exclude: every job is excluded")
    for i, rule in enumerate(sweep.exclude):
        if not any(_matches(rule, p) for _, _, p, _, _ in _points(sweep)):
            raise sweep_error(sweep.source, f"exclude[{i}]: {rule} matches no job (a typo in a value?)")
    return jobs


def _adaptive_members(sweep: Sweep, jobs: list[Job], results) -> list[Job]:
    """``jobs`` without the members their cells do not need yet: a cell's
    members in order, as many as :func:`~sweepib.analysis.uncertainty.members_needed`
    gives for the u_mean of those finished in ``results`` (job files, else
    the last cube's cells)."""
    conv = sweep.convergence
    if conv is None or not conv.members_first or "member" not in sweep.dims():
        return jobs
    from ..analysis.uncertainty import members_needed
    at = sweep.dims().index("member")
    cells: dict = {}
    for job in jobs:
        cells.setdefault(job.index[:at] + job.index[at + 1:], []).append(job)
    value = _member_values(sweep, results)
    keep = set()
    for members in cells.values():
        members.sort(key=lambda j: j.index[at])
        n = members_needed([value(j.digest) for j in members], first=conv.members_first,
                           add=conv.members_add, tolerance=conv.members_tolerance, most=len(members))
        keep.update(id(j) for j in members[:n])
    return [j for j in jobs if id(j) in keep]


def _member_values(sweep: Sweep, results):
    """digest -> u_mean of a finished job (NaN if it did not finish ok), None if not run."""
    if results is None:
        return lambda digest: None
    from pathlib import Path

    from .. import io
    from .cube import finished_cells
    from .layout import FINISHED, Layout, job_status
    layout = Layout(Path(results).resolve(), sweep.name)
    kept = finished_cells(layout.cube)

    def value(digest):
        path = layout.job_file(digest)
        status = job_status(path)
        if status == "ok":
            with io.read(path) as ds:
                return float(ds.u_mean)
        if status in FINISHED:
            return math.nan
        cell = kept.get(digest)
        if cell is None or cell.attrs.get("status") not in FINISHED:
            return None
        return float(cell.u_mean) if cell.attrs["status"] == "ok" else math.nan
    return value
