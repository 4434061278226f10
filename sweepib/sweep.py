"""Sweep: a grid of scenes run as independent jobs, gathered into one cube.

Pure orchestration in three steps, each its own function:

- :func:`expand` turns a sweep file into a list of :class:`Job` (a
  validated Scene, its coordinates and its digest);
- :func:`run_job` runs one job and writes ``<results>/<sweep>/jobs/<digest>.nc``
  (atomically; a diverged or crashed run is recorded, not raised);
- :func:`gather` reads the job files into ``<results>/<sweep>.nc`` (via
  :mod:`sweepib.io`), and can be rerun alone.

:func:`run_sweep` ties them together with joblib (``loky`` processes on
this machine, or ``dask`` on a dask.distributed cluster), skips jobs whose
file already exists (so a killed sweep resumes where it stopped) and shows
one tqdm bar.

Sweep file (YAML)::

    name: wo                       # optional; default: the file's stem
    scenes:                        # one base scene per label (or `scene: path-or-mapping`)
      mechanism:                   #   the label becomes the coordinate `mechanism`
        peristalsis: scenes/peristalsis.yaml
        impedance: scenes/impedance.yaml
    preset: standard               # resolution level (sweepib/presets/*.yaml); --preset wins
    set: {time.frequency: 1.0}     # fixed overrides for every job
    grid:                          # Cartesian product; coordinate = last part of the key
      fluid.wo: [0.3, 1, 4]
    zip:                           # each group varies together along one coordinate (nx)
      - {grid.nx: [96, 128], grid.ny: [96, 128]}
    exclude:                       # drop combinations (every key of a rule must match)
      - {mechanism: impedance, fluid.wo: 4}

Overrides apply in the order base scene < preset < ``set`` < grid/zip.
Paths are relative to the sweep file.
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import fcntl
import itertools
import logging
import math
import os
import re
import shutil
import time as _time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from .errors import SceneError
from .scene import Scene, apply_overrides, read_scene_dict, scene_from_dict

log = logging.getLogger(__name__)

#: Thread-count variables forced to 1 in every job (one job per core).
THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: Statuses that mean "this job has run"; ``interrupted`` or no file means "run it".
FINISHED = ("ok", "diverged", "failed")
RETRYABLE = ("diverged", "failed")
_TOP_KEYS = ("name", "description", "scene", "scenes", "preset", "set", "grid", "zip", "exclude")
_KEY_RE = re.compile(r"^[a-z_][a-z0-9_]*\.[a-z_][a-z0-9_]*$")


# ---------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Axis:
    """One dimension of the cube.

    ``keys`` are the dotted scene keys set along it (several for a ``zip``
    group; none for the ``scenes`` axis, whose values are labels).
    ``values[i][j]`` is the value of ``keys[j]`` at position i.
    """

    name: str
    keys: tuple
    values: tuple
    source: str  # "grid", "zip[0]", "scenes"

    @property
    def labels(self) -> list:
        return [v[0] for v in self.values]

    def __len__(self):
        return len(self.values)


@dataclass(frozen=True)
class Sweep:
    """A parsed, structurally validated sweep file (scenes not yet built)."""

    name: str
    source: str                 # file path or "<inline>", used in messages
    root: Path                  # folder that relative paths start from
    text: str                   # the sweep file as YAML (stored in the cube)
    scenes: dict                # label -> path (str) or inline mapping; one entry if no scenes axis
    axes: tuple                 # Axis, in cube order
    set: dict
    exclude: tuple
    preset: str | None
    preset_overrides: dict

    def dims(self) -> list[str]:
        return [a.name for a in self.axes]

    def shape(self) -> tuple:
        return tuple(len(a) for a in self.axes)


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a validated scene at a point of the cube."""

    scene: Scene
    coords: dict   # dim -> value (the first key's value on zip axes)
    index: tuple   # position in the cube
    digest: str    # hash of the fully resolved scene: the job's identity

    def label(self) -> str:
        return ", ".join(f"{k}={_fmt(v)}" for k, v in self.coords.items())


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _err(src: str, msg: str) -> SceneError:
    return SceneError(f"{src}: {msg}")


def _check_key(src: str, where: str, key) -> str:
    if not isinstance(key, str) or not _KEY_RE.match(key):
        raise _err(src, f"{where}: {key!r} is not a dotted scene key 'section.key' (e.g. fluid.wo)")
    return key


def _as_list(src: str, where: str, values) -> list:
    if not isinstance(values, list) or not values:
        raise _err(src, f"{where}: expected a non-empty list of values, got {values!r}")
    for v in values:
        if isinstance(v, (dict, list)):
            raise _err(src, f"{where}: values must be scalars, got {v!r}")
    if len({repr(v) for v in values}) != len(values):
        raise _err(src, f"{where}: repeated values in {values!r}")
    return values


def known_presets() -> list[str]:
    folder = resources.files("sweepib") / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_preset(name: str | None) -> dict:
    """Dotted overrides of a preset: a name under ``sweepib/presets/``, a
    path to a YAML file, or ``None`` / ``"none"`` for no preset."""
    if name is None or name == "none":
        return {}
    if name.endswith((".yaml", ".yml")) or os.sep in name:
        path = Path(name)
        if not path.exists():
            raise SceneError(f"preset {name!r}: file does not exist")
        text = path.read_text()
    else:
        res = resources.files("sweepib") / "presets" / f"{name}.yaml"
        if not res.is_file():
            raise SceneError(f"preset {name!r}: unknown; known presets: {known_presets() + ['none']}")
        text = res.read_text()
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise SceneError(f"preset {name!r}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise SceneError(f"preset {name!r}: expected a mapping of dotted scene keys")
    for key, value in data.items():
        _check_key(f"preset {name!r}", "key", key)
        if isinstance(value, dict):
            raise SceneError(f"preset {name!r}: {key}: expected a scalar, got {value!r}")
    return data


def load_sweep(sweep: str | os.PathLike | dict, preset: str | None = None) -> Sweep:
    """Parse and check a sweep file (or an inline mapping).

    Only the sweep's own structure is checked here; the scenes are built
    (and validated) by :func:`expand`. ``preset`` overrides the file's
    ``preset:`` (``"none"`` for no preset).
    """
    if isinstance(sweep, dict):
        data, src, root, default_name = copy.deepcopy(sweep), "<inline sweep>", Path.cwd(), "sweep"
    else:
        path = Path(sweep)
        if not path.exists():
            raise SceneError(f"sweep file {str(path)!r} does not exist")
        src, root, default_name = str(path), path.resolve().parent, path.stem
        try:
            data = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise SceneError(f"{src}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise _err(src, "a sweep file must be a mapping")
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        raise _err(src, f"{unknown[0]}: unknown sweep entry; known: {list(_TOP_KEYS)}")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not re.match(r"^[A-Za-z0-9_.-]+$", name):
        raise _err(src, f"name: {name!r} must be a plain file name (letters, digits, _ . -)")

    # base scene(s)
    if ("scene" in data) == ("scenes" in data):
        raise _err(src, "give exactly one of 'scene' (one base scene) and 'scenes' (a labelled axis of them)")
    axes = []
    if "scene" in data:
        scene = data["scene"]
        if not isinstance(scene, (str, dict)):
            raise _err(src, f"scene: expected a path or a mapping, got {scene!r}")
        scenes = {None: scene}
    else:
        block = data["scenes"]
        if not isinstance(block, dict) or len(block) != 1:
            raise _err(src, "scenes: expected one axis name mapping labels to scenes, "
                            "e.g. {mechanism: {peristalsis: scenes/peristalsis.yaml}}")
        (axis_name, labelled), = block.items()
        if not isinstance(labelled, dict) or not labelled:
            raise _err(src, f"scenes.{axis_name}: expected a mapping label -> scene path or mapping")
        for label, scene in labelled.items():
            if not isinstance(scene, (str, dict)):
                raise _err(src, f"scenes.{axis_name}.{label}: expected a path or a mapping, got {scene!r}")
        scenes = {str(k): v for k, v in labelled.items()}
        axes.append(Axis(str(axis_name), (), tuple((k,) for k in scenes), "scenes"))

    # fixed overrides
    fixed = data.get("set") or {}
    if not isinstance(fixed, dict):
        raise _err(src, f"set: expected a mapping of dotted scene keys, got {fixed!r}")
    for key, value in fixed.items():
        _check_key(src, "set", key)
        if isinstance(value, dict):
            raise _err(src, f"set.{key}: expected a scalar or list, got {value!r}")
    seen = {k: f"set.{k}" for k in fixed}

    def claim(key, where):
        if key in seen:
            raise _err(src, f"{where}: {key} is already set by {seen[key]}")
        seen[key] = where

    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        raise _err(src, f"grid: expected a mapping of dotted scene keys to value lists, got {grid!r}")
    for key, values in grid.items():
        _check_key(src, "grid", key)
        claim(key, f"grid.{key}")
        values = _as_list(src, f"grid.{key}", values)
        axes.append(Axis(key.split(".")[1], (key,), tuple((v,) for v in values), "grid"))

    groups = data.get("zip") or []
    if not isinstance(groups, list):
        raise _err(src, f"zip: expected a list of mappings, got {groups!r}")
    for i, group in enumerate(groups):
        where = f"zip[{i}]"
        if not isinstance(group, dict) or not group:
            raise _err(src, f"{where}: expected a mapping of dotted keys to equally long lists")
        lists = []
        for key, values in group.items():
            _check_key(src, where, key)
            claim(key, f"{where}.{key}")
            lists.append(_as_list(src, f"{where}.{key}", values))
        lengths = {len(v) for v in lists}
        if len(lengths) != 1:
            raise _err(src, f"{where}: lists have different lengths "
                            f"{dict(zip(group, (len(v) for v in lists)))}")
        keys = tuple(group)
        axes.append(Axis(keys[0].split(".")[1], keys, tuple(zip(*lists)), where))

    names = [a.name for a in axes]
    for a in axes:
        if names.count(a.name) > 1:
            clash = [b.source + (f".{b.keys[0]}" if b.keys else "") for b in axes if b.name == a.name]
            raise _err(src, f"coordinate name {a.name!r} is used by {clash}; "
                            "sweep two keys with the same last part in separate sweeps")

    # exclusion rules: keys are coordinate names or dotted keys of an axis
    rules = data.get("exclude") or []
    if not isinstance(rules, list):
        raise _err(src, f"exclude: expected a list of mappings, got {rules!r}")
    key_to_dim = {k: a.name for a in axes for k in a.keys}
    for a in axes:
        key_to_dim[a.name] = a.name
    norm = []
    for i, rule in enumerate(rules):
        if not isinstance(rule, dict) or not rule:
            raise _err(src, f"exclude[{i}]: expected a mapping coordinate -> value(s)")
        r = {}
        for key, values in rule.items():
            if key not in key_to_dim:
                raise _err(src, f"exclude[{i}].{key}: not a swept coordinate; known: {sorted(key_to_dim)}")
            r[key] = values if isinstance(values, list) else [values]
        norm.append(r)

    preset_name = data.get("preset") if preset is None else preset
    if preset_name is not None and not isinstance(preset_name, str):
        raise _err(src, f"preset: expected a name, got {preset_name!r}")
    overrides = load_preset(preset_name)
    text = yaml.safe_dump(data, sort_keys=False)
    return Sweep(name=name, source=src, root=root, text=text, scenes=scenes, axes=tuple(axes),
                 set=dict(fixed), exclude=tuple(norm),
                 preset=None if preset_name in (None, "none") else preset_name,
                 preset_overrides=overrides)


# ---------------------------------------------------------------------------
# Expansion
# ---------------------------------------------------------------------------

def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def _scene_dict(sweep: Sweep, label, spec) -> dict:
    where = "scene" if label is None else f"scenes.{sweep.axes[0].name}.{label}"
    try:
        if isinstance(spec, str):
            return read_scene_dict(sweep.root / spec)
        spec = copy.deepcopy(spec)
        base = spec.pop("base", None)
        return _merge(read_scene_dict(sweep.root / base), spec) if base else spec
    except SceneError as exc:
        raise _err(sweep.source, f"{where}: {exc}") from None


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) \
            and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def _matches(rule: dict, point: dict) -> bool:
    """``point`` maps coordinate names and dotted keys to one job's values."""
    return all(any(_same(point[k], v) for v in vals) for k, vals in rule.items())


def _points(sweep: Sweep):
    """Every point of the cube: (index, coords, point, overrides by source)."""
    for index in itertools.product(*(range(len(a)) for a in sweep.axes)):
        coords, point, over = {}, {}, {}
        for axis, i in zip(sweep.axes, index):
            vals = axis.values[i]
            coords[axis.name] = vals[0]
            point[axis.name] = vals[0]
            for key, v in zip(axis.keys, vals):
                point[key] = v
                over[key] = (v, f"{axis.source}.{key}")
        yield index, coords, point, over


def expand(sweep: Sweep | str | os.PathLike | dict, preset: str | None = None) -> list[Job]:
    """Build and validate every job of a sweep.

    Raises :class:`SceneError` naming the sweep entry if any job's scene is
    invalid, before anything runs. Excluded points are left out.
    Each job runs single-threaded (``solver.fft_threads = 1``) unless the
    sweep sets ``solver.fft_threads`` itself.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    bases = {label: _scene_dict(sweep, label, spec) for label, spec in sweep.scenes.items()}
    scene_axis = sweep.axes[0].name if sweep.axes and sweep.axes[0].source == "scenes" else None
    forced = {} if "solver.fft_threads" in sweep.set or any(
        "solver.fft_threads" in a.keys for a in sweep.axes) else {"solver.fft_threads": 1}
    jobs = []
    for index, coords, point, over in _points(sweep):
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
            scene = scene_from_dict(data)
        except SceneError as exc:
            msg = str(exc)
            key = msg.split(":", 1)[0].strip()
            entry = where.get(key) or ", ".join(w for k, w in where.items() if k.split(".")[0] == key)
            if not entry:
                entry = "scene" if label is None else f"scenes.{scene_axis}.{label}"
            job = ", ".join(f"{k}={_fmt(v)}" for k, v in coords.items())
            raise _err(sweep.source, f"{entry} (job {job or 'the only one'}): {msg}") from None
        jobs.append(Job(scene=scene, coords=coords, index=index, digest=scene.digest()))
    if sweep.exclude and len(jobs) == 0:
        raise _err(sweep.source, "exclude: every job is excluded")
    for i, rule in enumerate(sweep.exclude):
        if not any(_matches(rule, p) for _, _, p, _ in _points(sweep)):
            raise _err(sweep.source, f"exclude[{i}]: {rule} matches no job (a typo in a value?)")
    return jobs


# ---------------------------------------------------------------------------
# Running one job
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Layout:
    """Where a sweep's files live under the results folder."""

    results: Path
    name: str

    @property
    def folder(self) -> Path:
        return self.results / self.name

    @property
    def jobs(self) -> Path:
        return self.folder / "jobs"

    @property
    def logs(self) -> Path:
        return self.folder / "logs"

    @property
    def cube(self) -> Path:
        return self.results / f"{self.name}.nc"

    def job_file(self, digest: str) -> Path:
        return self.jobs / f"{digest}.nc"

    def log_file(self, digest: str) -> Path:
        return self.logs / f"{digest}.log"


def job_status(path: Path) -> str | None:
    """Status recorded in a job file, or None if there is no readable file."""
    from . import io
    if not path.exists():
        return None
    attrs = io.read_attrs(path)
    return None if attrs is None else attrs.get("status")


@contextlib.contextmanager
def _job_logging(path: Path):
    """Send this process's sweepib log records and warnings to ``path`` only."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    loggers = [logging.getLogger("sweepib"), logging.getLogger("py.warnings")]
    saved = [(lg.level, lg.propagate) for lg in loggers]
    for lg in loggers:
        lg.addHandler(handler)
        lg.setLevel(logging.INFO)
        lg.propagate = False
    logging.captureWarnings(True)
    try:
        yield
    finally:
        logging.captureWarnings(False)
        for lg, (level, prop) in zip(loggers, saved):
            lg.removeHandler(handler)
            lg.setLevel(level)
            lg.propagate = prop
        handler.close()


def run_job(job: Job, layout: Layout) -> dict:
    """Run one job and write its NetCDF; never raises for a failed run.

    Returns ``{"digest", "status", "reason", "job_time"}``. A run that
    crashes is written as a stub with ``status = "failed"`` and the error as
    its ``reason``; its traceback goes to the job's log.
    """
    for var in THREAD_VARS:
        os.environ[var] = "1"
    t0 = _time.perf_counter()
    out = layout.job_file(job.digest)
    with _job_logging(layout.log_file(job.digest)):
        jlog = logging.getLogger("sweepib.sweep.job")
        jlog.info("job %s (%s) of sweep %s, pid %d", job.digest, job.label(), layout.name, os.getpid())
        from . import io, simulate
        try:
            ds = simulate(job.scene, progress=False)
        except Exception as exc:  # a crash is a result of the sweep, not its end
            jlog.exception("run failed")
            ds = io.failed_dataset(job.scene, f"{type(exc).__name__}: {exc}")
        elapsed = _time.perf_counter() - t0
        loop = float(ds.attrs.get("wall_time", math.nan))
        ds.attrs.update(job_sweep=layout.name, job_time=elapsed,
                        startup_time=elapsed - loop if math.isfinite(loop) else elapsed,
                        **{f"coord_{k}": v if isinstance(v, (int, float, str)) and not isinstance(v, bool)
                           else str(v) for k, v in job.coords.items()})
        io.write(ds, out)
        status, reason = ds.attrs["status"], ds.attrs.get("reason", "")
        jlog.info("status=%s%s u_mean=%s steps=%s loop=%.2fs start-up=%.2fs total=%.2fs",
                  status, f" ({reason})" if reason else "", _fmt(float(ds.u_mean)) if "u_mean" in ds else "-",
                  ds.attrs.get("steps", "-"), loop, ds.attrs["startup_time"], _time.perf_counter() - t0)
    return {"digest": job.digest, "status": status, "reason": reason, "job_time": elapsed}


# ---------------------------------------------------------------------------
# Running a sweep
# ---------------------------------------------------------------------------

@dataclass
class SweepReport:
    name: str
    jobs: int
    ran: int = 0
    skipped: int = 0
    reused: int = 0
    statuses: dict = dataclasses.field(default_factory=dict)   # digest -> status
    problems: list = dataclasses.field(default_factory=list)   # (label, status, reason)
    cube: Path | None = None

    def counts(self) -> dict:
        out = {}
        for s in self.statuses.values():
            out[s] = out.get(s, 0) + 1
        return out

    def summary(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in sorted(self.counts().items()))
        text = (f"{self.name}: {self.jobs} jobs ({counts}); ran {self.ran}, "
                f"skipped {self.skipped} finished" + (f", reused {self.reused} from other sweeps"
                                                      if self.reused else ""))
        if self.cube is not None:
            text += f" -> {self.cube}"
        return text


@contextlib.contextmanager
def _lock(layout: Layout):
    """One sweep process per results folder (released by the kernel if killed)."""
    layout.folder.mkdir(parents=True, exist_ok=True)
    fh = open(layout.folder / ".lock", "w")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise SceneError(f"{layout.folder}: another sweep process is using this folder") from None
    try:
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _reuse(layout: Layout, digest: str, allowed) -> bool:
    """Link a finished job file of another sweep (same scene, same digest)."""
    for other in sorted(layout.results.glob(f"*/jobs/{digest}.nc")):
        if other.parent == layout.jobs or job_status(other) not in allowed:
            continue
        target = layout.job_file(digest)
        tmp = target.with_name(f".{target.name}.{os.getpid()}.link.tmp")
        try:
            os.link(other, tmp)
        except OSError:
            shutil.copy2(other, tmp)
        os.replace(tmp, target)
        log.info("job %s: reusing %s", digest, other)
        return True
    return False


def rehash(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
           results: str | os.PathLike = "results") -> int:
    """Rename job files whose stored scene now has another digest.

    A digest hashes the fully resolved scene, so a new scene key (with its
    default) changes every digest although the runs are the same. Each job
    file keeps its scene; this rebuilds it with the current code and, when
    it is one of the sweep's jobs under a new digest, moves the file there.
    Returns the number of files moved.
    """
    from . import io
    from .scene import scene_from_yaml

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    wanted = {job.digest for job in expand(sweep)}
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
    from . import io
    from .diagnostics import summarize

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    layout = Layout(Path(results).resolve(), sweep.name)
    n = 0
    for job in expand(sweep):
        path = layout.job_file(job.digest)
        if job_status(path) != "ok":
            continue
        ds = io.read(path)
        if not {"u_section", "gap", "u_centre"} <= set(ds.data_vars):
            continue
        new = summarize(job.scene, ds.time.values, ds.u_section.values, ds.gap.values, ds.u_centre.values)
        io.write(io.replace_summary(ds, new), path)
        n += 1
    return n


def _write_plan(sweep: Sweep, jobs: list[Job], layout: Layout) -> None:
    layout.folder.mkdir(parents=True, exist_ok=True)
    (layout.folder / "sweep.yaml").write_text(sweep.text)
    plan = {"sweep": sweep.name, "preset": sweep.preset, "dims": sweep.dims(),
            "jobs": [{"digest": j.digest, **j.coords} for j in jobs]}
    tmp = layout.folder / ".plan.yaml.tmp"
    tmp.write_text(yaml.safe_dump(plan, sort_keys=False))
    os.replace(tmp, layout.folder / "plan.yaml")


def _execute(todo: list[Job], layout: Layout, n_jobs: int, backend: str, scheduler: str | None):
    """Yield run_job results as jobs finish (in completion order)."""
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(run_job)(job, layout) for job in todo)
    if backend == "loky":
        with parallel_config(backend="loky", inner_max_num_threads=1):
            yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(tasks)
    elif backend == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SceneError("--backend dask needs dask.distributed: pip install 'sweepib[dask]'") from None
        with contextlib.ExitStack() as stack:
            if scheduler:
                try:
                    client = stack.enter_context(Client(scheduler, timeout="30s"))
                except (OSError, TimeoutError) as exc:
                    raise SceneError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
            else:
                cluster = stack.enter_context(LocalCluster(
                    n_workers=n_jobs, threads_per_worker=1, processes=True, dashboard_address=None))
                client = stack.enter_context(Client(cluster))
            log.info("dask cluster %s: %d workers", client.scheduler.address,
                     len(client.scheduler_info().get("workers", {})))
            with parallel_config(backend="dask", wait_for_workers_timeout=60):
                yield from Parallel(n_jobs=-1 if scheduler else n_jobs,
                                    return_as="generator_unordered")(tasks)
    else:
        raise SceneError(f"--backend: {backend!r} is not allowed; give one of ['loky', 'dask']")


def run_sweep(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
              results: str | os.PathLike = "results", n_jobs: int = 2, backend: str = "loky",
              scheduler: str | None = None, retry_failed: bool = False, gather_cube: bool = True,
              progress: bool = True) -> SweepReport:
    """Run every unfinished job of a sweep, then (by default) gather it.

    Parameters
    ----------
    sweep : Sweep, path or mapping
    preset : str, optional
        Overrides the sweep file's ``preset:``.
    results : path
        Results folder: jobs go to ``<results>/<name>/jobs/``, the cube to
        ``<results>/<name>.nc``.
    n_jobs : int
        Worker processes (loky or a local dask cluster), each single-threaded.
    backend : ``"loky"`` or ``"dask"``
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a dask.distributed scheduler (else a local
        cluster is started). Workers must see the same results folder.
    retry_failed : bool
        Rerun jobs recorded as diverged or failed.
    """
    from tqdm import tqdm

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    if n_jobs < 1:
        raise SceneError(f"--jobs: {n_jobs} must be >= 1")
    if backend not in ("loky", "dask"):
        raise SceneError(f"--backend: {backend!r} is not allowed; give one of ['loky', 'dask']")
    if scheduler and backend != "dask":
        raise SceneError("--scheduler needs --backend dask")
    jobs = expand(sweep)
    layout = Layout(Path(results).resolve(), sweep.name)
    report = SweepReport(sweep.name, len(jobs))
    with _lock(layout):
        _write_plan(sweep, jobs, layout)
        layout.jobs.mkdir(parents=True, exist_ok=True)
        for stale in layout.jobs.glob(".*.tmp"):  # left by a killed run (we hold the lock)
            stale.unlink(missing_ok=True)
        allowed = ("ok",) if retry_failed else FINISHED
        todo, seen = [], set()
        for job in jobs:
            status = job_status(layout.job_file(job.digest))
            if status not in allowed and _reuse(layout, job.digest, allowed):
                status = job_status(layout.job_file(job.digest))
                report.reused += 1
            if status in allowed:
                report.statuses[job.digest] = status
                report.skipped += 1
            elif job.digest not in seen:  # identical scenes inside one sweep run once
                seen.add(job.digest)
                todo.append(job)
        report.skipped -= report.reused
        if report.skipped or report.reused:
            log.info("%s: %d of %d jobs already finished", sweep.name, len(jobs) - len(todo), len(jobs))
        bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=sweep.name, unit="job",
                   disable=not progress, dynamic_ncols=True, smoothing=0)
        failed = sum(st != "ok" for st in report.statuses.values())   # recorded earlier
        workers = n_jobs if backend == "loky" or not scheduler else None

        def postfix():
            left = len(todo) - report.ran
            running = min(left, workers) if workers else left
            bar.set_postfix_str(f"failed={failed} running={running}")

        try:
            postfix()
            for res in _execute(todo, layout, n_jobs, backend, scheduler):
                report.ran += 1
                report.statuses[res["digest"]] = res["status"]
                if res["status"] != "ok":
                    failed += 1
                bar.update(1)
                postfix()
        finally:
            bar.close()
        for job in jobs:
            report.statuses.setdefault(job.digest, "missing")
            status = report.statuses[job.digest]
            if status != "ok":
                reason = (_job_attrs(layout.job_file(job.digest)) or {}).get("reason", "")
                report.problems.append((job.label(), status, reason))
        if gather_cube:
            report.cube = gather(sweep, results=results)
    return report


def _job_attrs(path: Path) -> dict | None:
    from . import io
    return io.read_attrs(path) if path.exists() else None


# ---------------------------------------------------------------------------
# Gathering
# ---------------------------------------------------------------------------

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
            if job is None or not axis.keys:
                vals.append(raw)
                continue
            d = job.scene.to_dict()
            vals.append(tuple(d[k.split(".")[0]].get(k.split(".")[1], r) for k, r in zip(axis.keys, raw)))
        out.append(vals)
    return out


def gather(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
           results: str | os.PathLike = "results") -> Path:
    """Read a sweep's job files into ``<results>/<name>.nc`` and return its path.

    The cube has one dimension per sweep axis (``mechanism``, ``wo`` ...):
    scalars of every job (``u_mean``) on those dims, per-period values with
    ``pulse`` (``u_pulse``), time series with ``time`` (t/T, aligned across
    jobs), plus ``status``, ``reason``, ``job`` (the digest: the job file is
    ``<results>/<name>/jobs/<job>.nc``), ``wall_time``, ``setup_time``,
    ``job_time``. Jobs not run yet are NaN with status ``missing``,
    excluded points ``excluded``. The per-run signatures
    (:data:`sweepib.diagnostics.SUMMARY_VARIABLES`: ``u_peak``,
    ``backflow_fraction`` ... per pulse, ``wave_speed``, ``bidirectional``,
    ``peak_to_wave`` ...) are always there (NaN where not measured); a
    ``time.frequency`` axis adds ``nonlinearity`` of u_mean(f)
    (:func:`sweepib.io.add_nonlinearity`).
    """
    from . import io

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    jobs = expand(sweep)
    layout = Layout(Path(results).resolve(), sweep.name)
    values = _resolved_values(sweep, jobs)
    dims = [(a.name, [v[0] for v in values[n]],
             {"scene_key": ", ".join(a.keys) if a.keys else "(base scene)", "sweep_entry": a.source})
            for n, a in enumerate(sweep.axes)]
    extra = [(key.split(".")[1] if key.split(".")[1] not in sweep.dims() else key.replace(".", "_"),
              a.name, [v[j] for v in values[n]], {"scene_key": key})
             for n, a in enumerate(sweep.axes) for j, key in enumerate(a.keys) if j > 0]
    cells = [(job.index, job.digest, layout.job_file(job.digest)) for job in jobs]
    missing = sum(not p.exists() for _, _, p in cells)
    if missing:
        log.warning("%s: %d of %d jobs have no result yet (status 'missing')", sweep.name, missing, len(jobs))
    attrs = {
        "title": f"sweepib sweep {sweep.name}", "sweep_name": sweep.name, "sweep": sweep.text,
        "sweep_source": sweep.source, "preset": sweep.preset or "none",
        "preset_overrides": yaml.safe_dump(sweep.preset_overrides, sort_keys=False),
        "jobs_folder": str(layout.jobs), "n_jobs": len(jobs),
    }
    cube = io.build_cube(dims, extra, cells, attrs)
    for axis in sweep.axes:   # frequency sweeps: how far u_mean(f) is from linear
        if axis.keys and axis.keys[0] == "time.frequency":
            cube = io.add_nonlinearity(cube, axis.name)
    io.write(cube, layout.cube)
    counts = {}
    for s in cube.status.values.ravel():
        counts[str(s)] = counts.get(str(s), 0) + 1
    log.info("gathered %s: %s", layout.cube, ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    return layout.cube
