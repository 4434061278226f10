"""Gathering: a sweep's job files read into one labelled cube
(``<results>/<name>.nc``), rerunnable alone; and the upkeep of finished job
files (moved to a new digest, re-summarised with the current diagnostics)."""
from __future__ import annotations

import logging
import os
from pathlib import Path

import yaml

from ..errors import SceneError
from ..scene.presets import error_table
from . import bands
from .cube import add_nonlinearity, build_cube, finished_cells
from .layout import Layout, job_status, set_aside
from .planner import expand
from .sweepfile import Job, Sweep, load_sweep

log = logging.getLogger(__name__)


def rehash(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
           results: str | os.PathLike = "results") -> int:
    """Rename job files whose stored scene now has another digest.

    A digest hashes the fully resolved scene, so a new scene key (with its
    default) changes every digest although the runs are the same. Each job
    file keeps its scene; this rebuilds it with the current code and, when
    it is one of the sweep's jobs under a new digest, moves the file there.
    Returns the number of files moved.
    """
    from .. import io
    from ..scene import scene_from_yaml

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    wanted = {job.digest for job in expand(sweep, results=results)}
    layout = Layout(Path(results).resolve(), sweep.name)
    moved = 0
    for path in sorted(layout.jobs.glob("*.nc")) if layout.jobs.exists() else []:
        if path.stem in wanted:
            continue
        attrs = io.read_attrs(path)
        if not attrs or "scene" not in attrs:
            continue
        digest = scene_from_yaml(attrs["scene"]).digest()
        target = layout.job_file(digest)
        if digest in wanted and not target.exists():
            os.replace(path, target)
            moved += 1
            log.info("job file %s -> %s (scene keys changed, same scene)", path.name, target.name)
    return moved


def resummarize(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
                results: str | os.PathLike = "results") -> int:
    """Recompute the per-run signatures of finished job files from their
    stored series (u_section, gap, u_centre) with the current diagnostics,
    so a better diagnostic needs no new simulation. Returns files updated."""
    from .. import io
    from ..analysis.summary import scales, summarize

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    layout = Layout(Path(results).resolve(), sweep.name)
    n = 0
    for job in expand(sweep, results=results):
        path = layout.job_file(job.digest)
        if job_status(path) != "ok":
            continue
        ds = io.read(path)
        if not {"u_section", "gap", "u_centre"} <= set(ds.data_vars):
            continue
        new = summarize(ds.time.values, ds.u_section.values, ds.gap.values, ds.u_centre.values,
                        **scales(job.scene))
        io.write(io.replace_summary(ds, new), path)
        n += 1
    return n


def job_attrs(path: Path) -> dict | None:
    """A job file's global attributes, or None if there is no readable file."""
    from .. import io
    return io.read_attrs(path) if path.exists() else None


def recorded_preset(results: str | os.PathLike, name: str) -> str | None:
    """The preset of the last run of sweep ``name`` under ``results`` (from
    its ``plan.yaml``): ``"none"`` for no preset, None if it never ran."""
    plan = Path(results) / name / "plan.yaml"
    if not plan.exists():
        return None
    return (yaml.safe_load(plan.read_text()) or {}).get("preset") or "none"


def _resolved_values(sweep: Sweep, jobs: list[Job]) -> list[list[tuple]]:
    """Axis values as the scenes hold them (``wo: [1, 2]`` becomes 1.0, 2.0)."""
    out = []
    for n, axis in enumerate(sweep.axes):
        vals = []
        for i, raw in enumerate(axis.values):
            job = next((j for j in jobs if j.index[n] == i), None)
            if job is None or not axis.keys or axis.relative:
                vals.append(raw)
                continue
            d = job.scene.to_dict()
            vals.append(tuple(d[k.split(".")[0]].get(k.split(".")[1], r) for k, r in zip(axis.keys, raw)))
        out.append(vals)
    return out


def job_source(layout: Layout, digest: str, kept: dict):
    """A job's result file, or its cell of the last gathered cube if the file is gone."""
    path = layout.job_file(digest)
    return kept[digest] if not path.exists() and digest in kept else path


def gather(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
           results: str | os.PathLike = "results", force: bool = False) -> Path:
    """Read a sweep's job files into ``<results>/<name>.nc`` and return its path.

    The cube has one dimension per sweep axis (``mechanism``, ``wo`` ...):
    scalars of every job (``u_mean``) on those dims, per-period values with
    ``pulse`` (``u_pulse``), time series with ``time`` (t/T, aligned across
    jobs), plus ``status``, ``reason``, ``scene`` (its YAML), ``job`` (the
    digest: the job file is ``<results>/<name>/jobs/<job>.nc``),
    ``wall_time``, ``setup_time``, ``job_time``. Jobs not run yet are NaN
    with status ``missing``, excluded points ``excluded``. A job whose file
    is gone (a clone keeps the cube, not the jobs folder) keeps its cell of
    the cube being replaced, if that cube holds it
    (:func:`sweepib.study.cube.finished_cells`). The per-run signatures
    (:data:`sweepib.analysis.summary.SUMMARY_VARIABLES`: ``u_peak``,
    ``backflow_fraction`` ... per pulse, ``wave_speed``, ``bidirectional``,
    ``peak_to_wave`` ...) are always there (NaN where not measured); a
    ``time.frequency`` axis adds ``nonlinearity`` of u_mean(f)
    (:func:`sweepib.study.cube.add_nonlinearity`).

    A job file that cannot be read (truncated, empty) is set aside
    (renamed ``<digest>.nc.unreadable``, never deleted) and its cell is
    ``missing``, so the next ``run_sweep`` runs it again. Refuses
    (:class:`CubeShrink`) to replace a cube gathered from another sweep file
    with the same ``name:`` by one that lacks some of its cells, unless
    ``force``.
    """
    from .. import io

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    layout = Layout(Path(results).resolve(), sweep.name)
    jobs, kept = expand(sweep, results=results), finished_cells(layout.cube)
    for job in jobs:
        path = layout.job_file(job.digest)
        why = io.unreadable(path) if path.exists() else None
        if why is not None:
            set_aside(path, why)
            kept.pop(job.digest, None)
    check_shrink(sweep, jobs, layout, kept, force)
    return gather_jobs(sweep, jobs, layout, kept)


class CubeShrink(SceneError):
    """A gather would drop finished cells of a cube another sweep file made."""

    def __init__(self, cube: Path, other: str, dropped: int, total: int, source: str):
        self.cube, self.other, self.dropped = cube, other, dropped
        super().__init__(f"{source}: gathering would drop {dropped} of the {total} finished cells of {cube}, "
                         f"which sweep file {other} made: two sweep files with the same `name:` share one "
                         "cube (and one jobs folder); give this one its own name, or gather with force")


def sweep_file(sweep: Sweep) -> str:
    """The sweep file's absolute path (``<inline sweep>`` for a mapping)."""
    return sweep.source if sweep.source.startswith("<") else str(Path(sweep.source).resolve())


def _same_file(a: str, b: str) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return a == b


def check_shrink(sweep: Sweep, jobs: list[Job], layout: Layout, kept: dict, force: bool) -> None:
    """Refuse (:class:`CubeShrink`) to gather ``jobs`` over a cube whose
    finished cells ``kept`` include some that are not among them, when that
    cube came from another sweep file, unless ``force``; a cube of the same
    sweep file (its values or preset changed) or of an inline sweep only
    gets a warning."""
    from .. import io

    dropped = set(kept) - {j.digest for j in jobs}
    if not dropped:
        return
    attrs = io.read_attrs(layout.cube) or {}
    other = str(attrs.get("sweep_source", "?"))
    theirs, ours = str(attrs.get("sweep_file", other)), sweep_file(sweep)
    files = not theirs.startswith("<") and not ours.startswith("<")   # (an inline sweep has no file to compare)
    if not force and files and not _same_file(theirs, ours):
        raise CubeShrink(layout.cube, other, len(dropped), len(kept), sweep.source)
    log.warning("%s: gathering drops %d of the %d finished cells of %s (not in this sweep%s)", sweep.name,
                len(dropped), len(kept), layout.cube, f"; they came from {other}" if other != sweep.source else "")





def _axis_attrs(axis) -> dict:
    """CF ``units`` and ``long_name`` of a sweep axis's coordinate."""
    if not axis.keys:
        return {"long_name": f"{axis.name} (a label of the sweep's scenes)"}
    if axis.relative:
        return {"units": "1", "long_name": f"relative perturbation of {axis.keys[0]} (value times 1 + it)"}
    attrs = bands.coordinate_attrs(axis.keys[0])
    if axis.name == "level":
        attrs["long_name"] = f"grid level: {attrs['long_name']} ({axis.keys[0]})"
    return attrs


def gather_jobs(sweep: Sweep, jobs: list[Job], layout: Layout, kept: dict) -> Path:
    """:func:`gather` with the jobs expanded and ``kept``, the cells of the
    cube being replaced, already read (``run_sweep`` has both)."""
    from .. import io

    values = _resolved_values(sweep, jobs)
    dims = [(a.name, [v[0] for v in values[n]], {**_axis_attrs(a), "scene_key": ", ".join(a.keys) if a.keys
                                                  else "(base scene)", "sweep_entry": a.source})
            for n, a in enumerate(sweep.axes)]
    extra = [(key.split(".")[1] if key.split(".")[1] not in sweep.dims() else key.replace(".", "_"),
              a.name, [v[j] for v in values[n]], {**bands.coordinate_attrs(key), "scene_key": key})
             for n, a in enumerate(sweep.axes) for j, key in enumerate(a.keys) if j > 0]
    cells = [(job.index, job.digest, job_source(layout, job.digest, kept)) for job in jobs]
    from_cube = sum(not isinstance(p, Path) for _, _, p in cells)
    if from_cube:
        log.info("%s: %d of %d jobs taken from %s (their job files are not here)",
                 sweep.name, from_cube, len(jobs), layout.cube)
    missing = sum(isinstance(p, Path) and not p.exists() for _, _, p in cells)
    if missing:
        log.warning("%s: %d of %d jobs have no result yet (status 'missing')", sweep.name, missing, len(jobs))
    attrs = {
        "title": f"sweepib sweep {sweep.name}", "sweep_name": sweep.name, "sweep": sweep.text,
        "sweep_source": sweep.source, "sweep_file": sweep_file(sweep), "preset": sweep.preset or "none",
        "preset_overrides": yaml.safe_dump(sweep.preset_overrides, sort_keys=False),
        "jobs_folder": str(layout.jobs), "n_jobs": len(jobs),
    }
    cube = build_cube(dims, extra, cells, attrs)
    if sweep.convergence is not None:
        cube = bands.converged(cube, sweep.convergence, bands.level_sizes(jobs, sweep.dims()),
                               bands.cell_mechanisms(jobs, sweep.dims()))
    else:
        cube = bands.table_bands(cube, error_table(sweep.preset), {j.index: j.scene for j in jobs})
    for axis in sweep.axes:   # frequency sweeps: how far u_mean(f) is from linear
        if axis.keys and axis.keys[0] == "time.frequency":
            cube = add_nonlinearity(cube, axis.name)
    io.write(cube, layout.cube)
    counts = {}
    for s in cube.status.values.ravel():
        counts[str(s)] = counts.get(str(s), 0) + 1
    log.info("gathered %s: %s", layout.cube, ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    return layout.cube
