"""Sweep: the jobs of a plan run independently and gathered into one cube.

- :func:`sweepib.plan.expand` turns a sweep file into a list of jobs;
- :func:`run_job` runs one job and writes ``<results>/<sweep>/jobs/<digest>.nc``
  (atomically; a diverged or crashed run is recorded, not raised);
- :func:`gather` reads the job files into ``<results>/<sweep>.nc`` (via
  :mod:`sweepib.io`), and can be rerun alone.

:func:`run_sweep` ties them together with joblib (``loky`` processes on
this machine, or ``dask`` on a dask.distributed cluster), skips jobs whose
file already exists (so a killed sweep resumes where it stopped), and shows
one tqdm bar. A running job writes a restart file every few minutes
(``<digest>.ckpt`` beside its job file), so a job killed mid-run continues
from there, bit for bit, when the sweep is rerun. The sweep file format is described in :mod:`sweepib.plan`.
"""
from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import logging
import math
import os
import shutil
import time as _time
from dataclasses import dataclass
from pathlib import Path

import yaml

from .errors import SceneError
from .plan import Job, Sweep, _fmt, expand, load_sweep

log = logging.getLogger(__name__)

#: Thread-count variables forced to 1 in every job (one job per core).
THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: Statuses that mean "this job has run"; ``interrupted`` or no file means "run it".
FINISHED = ("ok", "diverged", "failed")
RETRYABLE = ("diverged", "failed")
#: Default loop wall time between a job's restart files.
CHECKPOINT_SECONDS = 600.0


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

    def checkpoint_file(self, digest: str) -> Path:
        return self.jobs / f"{digest}.ckpt"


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


def _restart_state(path: Path, job: Job, jlog) -> dict | None:
    """The contents of ``path`` if it is a restart file of this job's scene
    (read once: the run continues from them), else None."""
    if not path.exists():
        return None
    from .scene import scene_from_yaml
    from .simulation import Simulation
    try:
        state = Simulation.read_checkpoint(path)
        if scene_from_yaml(state["scene"]).digest() == job.digest:
            jlog.info("resuming from %s at step %d", path.name, state["step"])
            return state
        jlog.warning("ignoring %s: it is of another scene", path.name)
    except Exception as exc:   # unreadable: start again, losing only that run's progress
        jlog.warning("ignoring unreadable restart file %s (%s)", path.name, exc)
    return None


def run_job(job: Job, layout: Layout, checkpoint_seconds: float = CHECKPOINT_SECONDS) -> dict:
    """Run one job and write its NetCDF; never raises for a failed run.

    Returns ``{"digest", "status", "reason", "job_time"}``. A run that
    crashes is written as a stub with ``status = "failed"`` and the error as
    its ``reason``; its traceback goes to the job's log. Every
    ``checkpoint_seconds`` of loop time (0: never) the job writes a restart
    file, which a later call continues and removes once the job file exists.
    """
    for var in THREAD_VARS:
        os.environ[var] = "1"
    t0 = _time.perf_counter()
    out = layout.job_file(job.digest)
    ckpt = layout.checkpoint_file(job.digest)
    with _job_logging(layout.log_file(job.digest)):
        jlog = logging.getLogger("sweepib.sweep.job")
        jlog.info("job %s (%s) of sweep %s, pid %d", job.digest, job.label(), layout.name, os.getpid())
        from . import io, simulate
        try:
            state = _restart_state(ckpt, job, jlog)
            ds = simulate(job.scene, progress=False, checkpoint=ckpt, checkpoint_seconds=checkpoint_seconds,
                          resume=None if state is None else ckpt, resume_state=state)
        except Exception as exc:  # a crash is a result of the sweep, not its end
            jlog.exception("run failed")
            ds = io.failed_dataset(job.scene, f"{type(exc).__name__}: {exc}")
        elapsed = _time.perf_counter() - t0
        # this worker's part of the loop (a resumed run's wall_time includes the earlier ones)
        loop = float(ds.attrs.get("wall_time", math.nan)) - float(ds.attrs.get("wall_before_restart", 0.0))
        ds.attrs.update(job_sweep=layout.name, job_time=elapsed,
                        startup_time=elapsed - loop if math.isfinite(loop) else elapsed,
                        **{f"coord_{k}": v if isinstance(v, (int, float, str)) and not isinstance(v, bool)
                           else str(v) for k, v in job.coords.items()})
        io.write(ds, out)
        ckpt.unlink(missing_ok=True)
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


def _execute(todo: list[Job], layout: Layout, n_jobs: int, backend: str, scheduler: str | None,
             checkpoint_seconds: float):
    """Yield run_job results as jobs finish (in completion order)."""
    from joblib import Parallel, delayed, parallel_config

    tasks = (delayed(run_job)(job, layout, checkpoint_seconds) for job in todo)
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
              progress: bool = True, checkpoint_seconds: float = CHECKPOINT_SECONDS) -> SweepReport:
    """Run every unfinished job of a sweep, then (by default) gather it.

    Finished job files hashed before a scene key was added are first moved
    to their current digest (:func:`rehash`), so they are not rerun.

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
    checkpoint_seconds : float
        Loop wall time between a running job's restart files (0: none); a
        job killed mid-run continues from its last one when rerun.
    """
    from tqdm import tqdm

    from . import io

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    if n_jobs < 1:
        raise SceneError(f"--jobs: {n_jobs} must be >= 1")
    if backend not in ("loky", "dask"):
        raise SceneError(f"--backend: {backend!r} is not allowed; give one of ['loky', 'dask']")
    if scheduler and backend != "dask":
        raise SceneError("--scheduler needs --backend dask")
    if not checkpoint_seconds >= 0:
        raise SceneError(f"--checkpoint-minutes: {checkpoint_seconds / 60:g} must be >= 0 (0: no restart files)")
    jobs = expand(sweep)
    layout = Layout(Path(results).resolve(), sweep.name)
    report = SweepReport(sweep.name, len(jobs))
    with _lock(layout):
        _write_plan(sweep, jobs, layout)
        layout.jobs.mkdir(parents=True, exist_ok=True)
        for stale in layout.jobs.glob(".*.tmp"):  # left by a killed run (we hold the lock)
            stale.unlink(missing_ok=True)
        if rehash(sweep, results=results):   # a new scene key must not rerun finished jobs
            log.info("%s: job files moved to the digests of the current scene keys", sweep.name)
        allowed = ("ok",) if retry_failed else FINISHED
        kept = io.finished_cells(layout.cube)   # jobs gathered before whose files are gone
        todo, seen = [], set()
        for job in jobs:
            status = job_status(layout.job_file(job.digest))
            if status not in allowed and _reuse(layout, job.digest, allowed):
                status = job_status(layout.job_file(job.digest))
                report.reused += 1
            if status is None and job.digest in kept:
                status = kept[job.digest].attrs["status"]
            if status in allowed:
                report.statuses[job.digest] = status
                report.skipped += 1
                layout.checkpoint_file(job.digest).unlink(missing_ok=True)   # killed after its job file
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
            for res in _execute(todo, layout, n_jobs, backend, scheduler, checkpoint_seconds):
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
                source = _job_source(layout, job.digest, kept)
                reason = (source.attrs if not isinstance(source, Path) else _job_attrs(source) or {}).get("reason", "")
                report.problems.append((job.label(), status, reason))
        if gather_cube:   # the cube is unchanged since `kept` was read: we hold the lock
            report.cube = _gather(sweep, jobs, layout, kept)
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


def _job_source(layout: Layout, digest: str, kept: dict):
    """A job's result file, or its cell of the last gathered cube if the file is gone."""
    path = layout.job_file(digest)
    return kept[digest] if not path.exists() and digest in kept else path


def gather(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
           results: str | os.PathLike = "results") -> Path:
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
    (:func:`sweepib.io.finished_cells`). The per-run signatures
    (:data:`sweepib.diagnostics.SUMMARY_VARIABLES`: ``u_peak``,
    ``backflow_fraction`` ... per pulse, ``wave_speed``, ``bidirectional``,
    ``peak_to_wave`` ...) are always there (NaN where not measured); a
    ``time.frequency`` axis adds ``nonlinearity`` of u_mean(f)
    (:func:`sweepib.io.add_nonlinearity`).
    """
    from . import io

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    layout = Layout(Path(results).resolve(), sweep.name)
    return _gather(sweep, expand(sweep), layout, io.finished_cells(layout.cube))


def _gather(sweep: Sweep, jobs: list[Job], layout: Layout, kept: dict) -> Path:
    """:func:`gather` with the jobs expanded and ``kept``, the cells of the
    cube being replaced, already read (``run_sweep`` has both)."""
    from . import io

    values = _resolved_values(sweep, jobs)
    dims = [(a.name, [v[0] for v in values[n]],
             {"scene_key": ", ".join(a.keys) if a.keys else "(base scene)", "sweep_entry": a.source})
            for n, a in enumerate(sweep.axes)]
    extra = [(key.split(".")[1] if key.split(".")[1] not in sweep.dims() else key.replace(".", "_"),
              a.name, [v[j] for v in values[n]], {"scene_key": key})
             for n, a in enumerate(sweep.axes) for j, key in enumerate(a.keys) if j > 0]
    cells = [(job.index, job.digest, _job_source(layout, job.digest, kept)) for job in jobs]
    from_cube = sum(not isinstance(p, Path) for _, _, p in cells)
    if from_cube:
        log.info("%s: %d of %d jobs taken from %s (their job files are not here)",
                 sweep.name, from_cube, len(jobs), layout.cube)
    missing = sum(isinstance(p, Path) and not p.exists() for _, _, p in cells)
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
