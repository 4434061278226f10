"""Executors: the jobs of a sweep run independently, then gathered into one cube.

- :func:`sweepib.study.planner.expand` turns a sweep file into a list of jobs;
- :func:`run_job` runs one job and writes ``<results>/<sweep>/jobs/<digest>.nc``
  (atomically; a diverged or crashed run is recorded, not raised);
- :func:`~sweepib.study.gather.gather` reads the job files into
  ``<results>/<sweep>.nc`` (via :mod:`sweepib.io`), and can be rerun alone.

:func:`run_sweep` ties them together with joblib (``loky`` processes on
this machine, or ``dask`` on a dask.distributed cluster), skips jobs whose
file already exists (so a killed sweep resumes where it stopped), and shows
one tqdm bar. A running job writes a restart file every few minutes
(``<digest>.ckpt`` beside its job file), so a job killed mid-run continues
from there, bit for bit, when the sweep is rerun. The sweep file format is described in
:mod:`sweepib.study.sweepfile`.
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

from ..errors import SceneError
from ..files import atomic_write_text
from .cube import finished_cells
from .gather import check_shrink, gather_jobs, job_attrs, job_source, rehash
from .layout import FINISHED, Layout, job_status, set_aside
from .planner import expand
from .sweepfile import Job, Sweep, format_value, load_sweep

log = logging.getLogger(__name__)

#: Thread-count variables forced to 1 in every job (one job per core).
THREAD_VARS = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")
#: Default loop wall time between a job's restart files.
CHECKPOINT_SECONDS = 600.0


@contextlib.contextmanager
def _job_logging(path: Path):
    """Send this process's sweepib log records and warnings to ``path`` only
    (appended: each attempt at a job starts with its own ``job ...`` line)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, mode="a")   # a rerun appends: the interrupted attempt stays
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
    from .. import io
    from ..scene import scene_from_yaml
    try:
        state = io.read_checkpoint(path)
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
        jlog = logging.getLogger("sweepib.study.executors.job")
        jlog.info("job %s (%s) of sweep %s, pid %d", job.digest, job.label(), layout.name, os.getpid())
        from .. import io
        from .. import simulate
        try:
            state = _restart_state(ckpt, job, jlog)
            ds = simulate(job.scene, progress=False, checkpoint=ckpt, checkpoint_seconds=checkpoint_seconds,
                          resume=None if state is None else ckpt, resume_state=state,
                          calibration_cache=layout.calibration)
        except KeyboardInterrupt:
            jlog.warning("job interrupted: rerunning the sweep continues it%s",
                         " from its restart file" if ckpt.exists() else "")
            raise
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
                  status, f" ({reason})" if reason else "", format_value(float(ds.u_mean)) if "u_mean" in ds else "-",
                  ds.attrs.get("steps", "-"), loop, ds.attrs["startup_time"], _time.perf_counter() - t0)
    return {"digest": job.digest, "status": status, "reason": reason, "job_time": elapsed}


@dataclass
class SweepReport:
    name: str
    jobs: int
    ran: int = 0
    skipped: int = 0
    reused: int = 0
    statuses: dict = dataclasses.field(default_factory=dict)   # digest -> status
    problems: list = dataclasses.field(default_factory=list)   # (label, status, reason)
    set_aside: list = dataclasses.field(default_factory=list)  # (label, path) of unreadable job files moved away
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


def _write_plan(sweep: Sweep, jobs: list[Job], layout: Layout) -> None:
    layout.folder.mkdir(parents=True, exist_ok=True)
    (layout.folder / "sweep.yaml").write_text(sweep.text)
    plan = {"sweep": sweep.name, "preset": sweep.preset, "dims": sweep.dims(),
            "jobs": [{"digest": j.digest, **j.coords} for j in jobs]}
    atomic_write_text(layout.folder / "plan.yaml", yaml.safe_dump(plan, sort_keys=False))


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
            raise SceneError("backend: 'dask' needs dask.distributed: pip install 'sweepib[dask]'") from None
        with contextlib.ExitStack() as stack:
            if scheduler:
                try:
                    client = stack.enter_context(Client(scheduler, timeout="30s"))
                except (OSError, TimeoutError) as exc:
                    raise SceneError(f"scheduler: cannot connect to {scheduler} ({exc})") from None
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
        raise SceneError(f"backend: {backend!r} is not allowed; give one of ['loky', 'dask']")


@dataclass
class JobState:
    """Where one job of a sweep stands before it runs (:func:`plan`)."""

    job: Job
    status: str | None        # ok / diverged / failed (finished), interrupted, or None (not run)
    source: str               # "file", "cube" (its job file is gone), "reused" (another sweep's), ""
    set_aside: Path | None = None   # an unreadable job file moved out of the way


def plan(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
         results: str | os.PathLike = "results", retry_failed: bool = False, act: bool = False,
         jobs: list[Job] | None = None):
    """Every job of a sweep with what is already known of it, without running
    anything: ``(jobs, states, kept)``, ``states[i]`` a :class:`JobState`,
    ``kept`` the cells of the last cube (:func:`sweepib.study.cube.finished_cells`).

    With ``act`` (what :func:`run_sweep` does, holding the sweep's lock),
    unreadable job files are set aside (:func:`set_aside`) and finished job
    files of other sweeps with the same scene are linked in; without it, they
    are only reported. ``jobs``: the sweep's, if already expanded.
    """
    from .. import io

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    jobs = expand(sweep, results=results) if jobs is None else jobs
    layout = Layout(Path(results).resolve(), sweep.name)
    allowed = ("ok",) if retry_failed else FINISHED
    kept = finished_cells(layout.cube)   # jobs gathered before whose files are gone
    states = []
    for job in jobs:
        path, aside, source = layout.job_file(job.digest), None, "file"
        why = io.unreadable(path) if path.exists() else None
        if why is not None:
            aside = set_aside(path, why) if act else path
            kept.pop(job.digest, None)   # run it again rather than trust an older cell
        status = job_status(path) if why is None else None
        if status not in allowed and act and _reuse(layout, job.digest, allowed):
            status, source = job_status(path), "reused"
        if status is None and job.digest in kept:
            status, source = kept[job.digest].attrs["status"], "cube"
        states.append(JobState(job, status, source if status else "", aside))
    return jobs, states, kept


def run_sweep(sweep: Sweep | str | os.PathLike | dict, *, preset: str | None = None,
              results: str | os.PathLike = "results", n_jobs: int = 2, backend: str = "loky",
              scheduler: str | None = None, retry_failed: bool = False, gather_cube: bool = True,
              progress: bool = True, checkpoint_seconds: float = CHECKPOINT_SECONDS,
              force: bool = False) -> SweepReport:
    """Run every unfinished job of a sweep, then (by default) gather it.

    Finished job files hashed before a scene key was added are first moved
    to their current digest (:func:`rehash`), so they are not rerun; job
    files that cannot be read (truncated, empty) are set aside and rerun.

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
    force : bool
        Gather even if the cube of another sweep file with the same name
        would lose cells (:func:`sweepib.study.gather.check_shrink`).
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep, preset)
    _check_options(n_jobs, backend, scheduler, checkpoint_seconds)
    jobs = expand(sweep, results=results)   # every scene validated before anything is written
    layout = Layout(Path(results).resolve(), sweep.name)
    with _lock(layout):
        layout.jobs.mkdir(parents=True, exist_ok=True)
        for stale in layout.jobs.glob(".*.tmp"):  # left by a killed run (we hold the lock)
            stale.unlink(missing_ok=True)
        if rehash(sweep, results=results):   # a new scene key must not rerun finished jobs
            log.info("%s: job files moved to the digests of the current scene keys", sweep.name)
        jobs, states, kept = plan(sweep, results=results, retry_failed=retry_failed, act=True, jobs=jobs)
        if gather_cube:
            check_shrink(sweep, jobs, layout, kept, force)
        _write_plan(sweep, jobs, layout)
        report = SweepReport(sweep.name, len(jobs))
        report.set_aside = [(st.job.label(), st.set_aside) for st in states if st.set_aside]
        todo = _todo(states, report, layout, retry_failed)
        if report.skipped or report.reused:
            log.info("%s: %d of %d jobs already finished", sweep.name, len(jobs) - len(todo), len(jobs))
        _run_todo(todo, report, layout, n_jobs, backend, scheduler, checkpoint_seconds, progress)
        while more := _more_members(sweep, jobs, results):   # adaptive members: another round
            log.info("%s: %d more members for the cells whose members' band is still wide", sweep.name, len(more))
            jobs += more
            report.jobs = len(jobs)
            _, states, _ = plan(sweep, results=results, retry_failed=retry_failed, act=True, jobs=more)
            _run_todo(_todo(states, report, layout, retry_failed), report, layout, n_jobs, backend, scheduler,
                      checkpoint_seconds, progress)
            _write_plan(sweep, jobs, layout)
        for job in jobs:
            report.statuses.setdefault(job.digest, "missing")
            status = report.statuses[job.digest]
            if status != "ok":
                source = job_source(layout, job.digest, kept)
                reason = (source.attrs if not isinstance(source, Path) else job_attrs(source) or {}).get("reason", "")
                report.problems.append((job.label(), status, reason))
        if gather_cube:   # the cube is unchanged since `kept` was read: we hold the lock
            report.cube = gather_jobs(sweep, jobs, layout, kept)
    return report


def _todo(states, report: SweepReport, layout: Layout, retry_failed: bool) -> list[Job]:
    """The jobs of ``states`` to run (each scene once); the finished ones are recorded in ``report``."""
    todo, seen = [], set()
    for st in states:
        if st.status is not None and (st.status == "ok" or not retry_failed and st.status in FINISHED):
            report.statuses[st.job.digest] = st.status
            report.skipped += st.source != "reused"
            report.reused += st.source == "reused"
            layout.checkpoint_file(st.job.digest).unlink(missing_ok=True)   # killed after its job file
        elif st.job.digest not in seen:  # identical scenes inside one sweep run once
            seen.add(st.job.digest)
            todo.append(st.job)
    return todo


def _more_members(sweep: Sweep, jobs: list[Job], results) -> list[Job]:
    """The members the finished ones now call for that ``jobs`` lacks (adaptive members; else none)."""
    conv = sweep.convergence
    if conv is None or not conv.members_first:
        return []
    have = {j.digest for j in jobs}
    return [j for j in expand(sweep, results=results) if j.digest not in have]


def _check_options(n_jobs, backend, scheduler, checkpoint_seconds) -> None:
    if not isinstance(n_jobs, int) or n_jobs < 1:
        raise SceneError(f"n_jobs: {n_jobs!r} must be an integer >= 1")
    if backend not in ("loky", "dask"):
        raise SceneError(f"backend: {backend!r} is not allowed; give one of ['loky', 'dask']")
    if scheduler and backend != "dask":
        raise SceneError("scheduler: a scheduler address needs the dask backend")
    if not checkpoint_seconds >= 0:
        raise SceneError(f"checkpoint_seconds: {checkpoint_seconds:g} must be >= 0 (0: no restart files)")


def _run_todo(todo, report, layout, n_jobs, backend, scheduler, checkpoint_seconds, progress) -> None:
    """Run ``todo`` under one tqdm bar, recording each result in ``report``."""
    from tqdm import tqdm

    n = report.jobs
    bar = tqdm(total=n, initial=n - len(todo), desc=report.name, unit="job",
               disable=not progress, dynamic_ncols=True, smoothing=0)
    failed = sum(st != "ok" for st in report.statuses.values())   # recorded earlier
    workers = n_jobs if backend == "loky" or not scheduler else None
    ran = report.ran   # (an earlier round's)

    def postfix():
        left = len(todo) - (report.ran - ran)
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
