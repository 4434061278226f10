"""What the report is built from: the Womersley and frequency cubes (run or
only gathered), one snapshot run per mechanism at Wo = 1, the figures
:mod:`sweepib.plot` draws of them, and the preset's error table, gathered
once into a :class:`Study` that every section reads."""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import SceneError
from ...scene.presets import ErrorTable, error_table
from .fmt import nearest

log = logging.getLogger(__name__)

#: Snapshot fields of the per-mechanism runs.
SNAPSHOT_FIELDS = ("vorticity", "tracers")


@dataclass
class Study:
    """The gathered inputs of a report (cubes are xarray Datasets)."""

    wo_sweep: object
    fq_sweep: object | None
    snap_sweep: object
    wo_cube: object
    fq_cube: object | None
    runs_cube: object
    runs_shown: Path
    errors: ErrorTable
    figures: dict = field(default_factory=dict)   # wo_mean, wo_t, freq (list), runs {mech: {trace, snapshots}}, calibrated
    cal_sweep: object | None = None   # the neuromechanical Wo sweep with k_muscle auto and calibrate
    cal_cube: object | None = None
    hearts_sweep: object | None = None   # other hearts, one run each (sweeps/hearts.yaml)
    hearts_cube: object | None = None

    @property
    def preset(self) -> str:
        return self.wo_sweep.preset or "none"

    @property
    def preset_stem(self) -> str:
        return Path(self.preset).stem

    @property
    def w1(self) -> float:
        """The swept Wo nearest 1, where the one-Wo columns are read."""
        return nearest(self.wo_cube.wo.values.tolist())

    @property
    def other(self) -> dict:
        """First value of every swept dim but mechanism and wo."""
        return {d: self.wo_cube[d].values[0] for d in self.wo_cube.u_mean.dims if d not in ("mechanism", "wo")}

    @property
    def mechanisms(self) -> list:
        return self.wo_cube.mechanism.values.tolist()

    @property
    def fq_mechanisms(self) -> set:
        from ..planner import expand
        return {j.scene.mechanism.name for j in expand(self.fq_sweep)} if self.fq_sweep is not None else set()

    def cubes(self) -> list:
        """(name, cube) of every cube the study has."""
        named = [("Womersley sweep", self.wo_cube), ("frequency sweep", self.fq_cube),
                 ("k_muscle auto and calibrate", self.cal_cube), ("other hearts", self.hearts_cube),
                 ("snapshot runs", self.runs_cube)]
        return [(n, c) for n, c in named if c is not None]


def snapshot_sweep(wo_sweep, wo: float = 1.0) -> dict:
    """A sweep (mapping) of one run per mechanism of ``wo_sweep`` at Wo = ``wo``
    that saves vorticity and tracers at every quarter period.

    Each run is the ``wo_sweep`` job nearest ``wo`` (first value of any other
    axis), with Wo set to ``wo`` and the snapshot outputs added, so it has
    the sweep's preset and fixed settings.
    """
    from ..planner import expand

    by_mech: dict = {}
    for job in expand(wo_sweep):
        by_mech.setdefault(job.coords.get("mechanism", job.scene.mechanism.name), []).append(job)
    scenes = {}
    for label, group in by_mech.items():
        if "wo" in group[0].coords:
            target = nearest([j.coords["wo"] for j in group], wo)
            group = [j for j in group if j.coords["wo"] == target]
        d = group[0].scene.to_dict()
        if d["fluid"].get("mu") is None:
            d["fluid"]["wo"] = float(wo)
        d["outputs"].update(fields=list(SNAPSHOT_FIELDS), snapshots_per_period=4)
        scenes[str(label)] = d
    return {"name": "runs", "description": f"one run per mechanism at Wo = {wo:g} with snapshots",
            "scenes": {"mechanism": scenes}, "preset": "none"}


def _cube(sweep, *, results, run, n_jobs, backend, scheduler, progress):
    """The sweep's cube (a Dataset): its unfinished jobs run first when ``run``."""
    from ... import io
    from ..executors import run_sweep
    from ..gather import gather

    if run:
        rep = run_sweep(sweep, results=results, n_jobs=n_jobs, backend=backend, scheduler=scheduler,
                        progress=progress)
        log.info("%s", rep.summary())
        return io.read(rep.cube)
    return io.read(gather(sweep, results=results))


def _run_figures(runs_cube, jobs: Path, out: Path) -> dict:
    """Trace and snapshot figures of each snapshot run that has series."""
    from ... import io
    from ...plot import plot_run

    figs = {}
    for mech in runs_cube.mechanism.values.tolist():
        path = jobs / f"{runs_cube.job.sel(mechanism=mech).item()}.nc"
        if runs_cube.status.sel(mechanism=mech).item() in ("missing", "excluded") or not path.exists():
            continue
        run = io.read(path)
        if "time" not in run.dims:   # a crashed run has no series to draw
            continue
        figs[mech] = dict(zip(("trace", "snapshots"), plot_run(run, out / f"run_{mech}")))
    return figs


def gather_study(wo, freq, *, preset, results, out: Path, calibrated=None, hearts=None, **run_kw) -> Study:
    """Run (``run_kw["run"]``) or only gather what the report needs, and draw it.

    ``wo``, ``freq``: sweep files or mappings (``freq`` None: no frequency
    sweep); ``calibrated``: the Wo sweep over ``k_muscle`` (auto, calibrate), or None;
    ``hearts``: a sweep of other hearts, one run per ``mechanism`` label, run
    with its own preset (not ``preset``), or None; ``run_kw``: ``run``,
    ``n_jobs``, ``backend``, ``scheduler``, ``progress`` as for
    :func:`sweepib.study.executors.run_sweep`.
    """
    from ...plot import calibration_figure, plot_cube
    from ..layout import Layout
    from ..sweepfile import load_sweep

    wo_sweep = load_sweep(wo, preset)
    fq_sweep = load_sweep(freq, preset) if freq is not None else None
    if "mechanism" not in wo_sweep.dims() or "wo" not in wo_sweep.dims():
        raise SceneError(f"{wo_sweep.source}: the report needs a mechanism x wo sweep, "
                         f"got dims {wo_sweep.dims()}")
    wo_cube = _cube(wo_sweep, results=results, **run_kw)
    fq_cube = _cube(fq_sweep, results=results, **run_kw) if fq_sweep is not None else None
    snap_sweep = load_sweep(snapshot_sweep(wo_sweep))
    runs_cube = _cube(snap_sweep, results=out, **run_kw)
    cal_sweep = load_sweep(calibrated, preset) if calibrated is not None else None
    if cal_sweep is not None and not {"k_muscle", "wo"} <= set(cal_sweep.dims()):
        raise SceneError(f"{cal_sweep.source}: the calibration figure needs a k_muscle x wo sweep, "
                         f"got dims {cal_sweep.dims()}")
    cal_cube = _cube(cal_sweep, results=results, **run_kw) if cal_sweep is not None else None
    hearts_sweep = load_sweep(hearts) if hearts is not None else None
    if hearts_sweep is not None and hearts_sweep.dims() != ["mechanism"]:
        raise SceneError(f"{hearts_sweep.source}: the other hearts need one run per `scenes: mechanism:` label "
                         f"and no other axis, got dims {hearts_sweep.dims()}")
    hearts_cube = _cube(hearts_sweep, results=results, **run_kw) if hearts_sweep is not None else None
    study = Study(wo_sweep=wo_sweep, fq_sweep=fq_sweep, snap_sweep=snap_sweep, wo_cube=wo_cube,
                  fq_cube=fq_cube, runs_cube=runs_cube, runs_shown=out / snap_sweep.name / "jobs",
                  errors=error_table(wo_sweep.preset), cal_sweep=cal_sweep, cal_cube=cal_cube,
                  hearts_sweep=hearts_sweep, hearts_cube=hearts_cube)
    # figures (sweepib.plot draws them; the report only places them)
    wo_mean, wo_t = (plot_cube(wo_cube, out / "wo") + [None])[:2]
    study.figures = {"wo_mean": wo_mean, "wo_t": wo_t,
                     "freq": plot_cube(fq_cube, out / "freq") if fq_cube is not None else [],
                     "runs": _run_figures(runs_cube, Layout(out.resolve(), snap_sweep.name).jobs, out),
                     "calibrated": calibration_figure(cal_cube, out / "wo_calibrated.png") if cal_cube is not None else None}
    return study
