"""Command line: thin wrappers over the library.

Exit status: 0 done; 2 bad input (a scene, sweep or preset that does not
validate, a missing, unreadable or wrong-kind file, an output that cannot be
written), one ``sweepib: error:`` line, no traceback; 3 ``run``: the run did
not finish ok (diverged or failed: its file is still written, with
``status`` and ``reason``), ``sweep --strict``: some job did not; 130
interrupted (Ctrl-C); 1 anything else (a bug: its traceback is kept).
"""
from __future__ import annotations

import argparse
import logging
import math
import re
import sys
from pathlib import Path

from .errors import SceneError

log = logging.getLogger("sweepib")

#: Library parameters (as error messages name them) -> the flags that set them.
FLAGS = {"n_jobs": "--jobs", "backend": "--backend", "scheduler": "--scheduler", "output": "-o/--output",
         "override": "--set", "force": "--force"}
#: Exit status of a run (or, with --strict, a sweep) that did not finish ok.
EXIT_NOT_OK = 3
EXIT_INTERRUPTED = 130


def _scene_of(args):
    """The scene file + ``--preset`` + ``--set`` overrides, validated."""
    from .scene import apply_overrides, parse_set_options, read_scene_dict, scene_from_dict
    from .scene.presets import convergence, load_preset

    preset = getattr(args, "preset", None)
    if convergence(preset) is not None:
        raise SceneError(f"--preset {preset}: it expands each cell of a sweep into grid levels and members "
                         "(its converge:); use it with `sweepib sweep`, or give one run a one-grid preset")
    data = apply_overrides(read_scene_dict(args.scene), load_preset(preset))
    return scene_from_dict(apply_overrides(data, parse_set_options(args.set)))


def _cmd_run(args) -> int:
    from . import io, simulate

    if args.resume:
        if not Path(args.resume).exists():
            raise SceneError(f"--resume: checkpoint {args.resume!r} does not exist")
        scene, stem = None, Path(args.resume).stem
    elif args.scene:
        scene, stem = _scene_of(args), Path(args.scene).stem
    else:
        raise SceneError("run: give a scene file or --resume CHECKPOINT")
    out = Path(args.output) if args.output else Path("results") / f"{stem}.nc"
    ckpt = Path(args.checkpoint) if args.checkpoint else out.with_suffix(".ckpt")
    try:
        ds = simulate(scene, output=out, progress=not args.quiet, checkpoint_every=args.checkpoint_every,
                      checkpoint=ckpt, resume=args.resume)
    except io.UnwrittenOutput as exc:
        print(f"sweepib: error: {_flagged(exc)}" + (f"\n  sweepib run --resume {exc.kept} -o OTHER.nc writes it"
                                                   if exc.kept else ""), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        again = (f"resume from its last restart file: sweepib run --resume {ckpt}" if ckpt.exists()
                 else "rerun the same command to start it again")
        print(f"sweepib: interrupted; the partial run is in {out} (status interrupted); {again}", file=sys.stderr)
        return EXIT_INTERRUPTED
    from .scene.presets import error_table
    from .study.bands import run_band
    # the preset's measured band, where its table has the cell (a resumed run does not know its preset)
    ds = run_band(ds, scene, error_table(None if scene is None else args.preset))
    io.write(ds, out)
    a = ds.attrs
    band = float(ds.u_mean_error) if "u_mean_error" in ds else math.nan
    msg = (f"{out}: status={a['status']} u_mean={float(ds.u_mean):.4g}"
           + (f" ± {band:.2g}" if math.isfinite(band) else "") + " "
           f"min_gap={a.get('min_gap', math.nan):.3g} steps={a.get('steps', 0)} dt={a.get('dt', math.nan):.3g}s "
           f"wall={a['wall_time']:.1f}s")
    if "calibration_status" in a:
        msg += (f"\n  k_muscle calibrated: {a['calibration_status']}, {a['calibration_k_muscle']:.4g} N/m^3, "
                f"first-beat contraction {a['calibration_contraction']:.3f}, {a['calibration_runs']} runs"
                + (" (cached)" if a["calibration_cached"] else f", {a['calibration_wall']:.0f} s"))
    if a["status"] != "ok":
        msg += (f"\n  reason: {a['reason']} at t/T={a['fail_time']:.4g} ({a['fail_where']})"
                f"\n  exit status {EXIT_NOT_OK}: the run did not finish ok")
    print(msg)
    return EXIT_NOT_OK if a["status"] != "ok" else 0


def _is_sweep_file(path) -> bool:
    from .scene.load import read_yaml_file
    data = read_yaml_file(path, "scene or sweep file")
    return isinstance(data, dict) and ("scene" in data or "scenes" in data)


def _cmd_show(args) -> int:
    if not _is_sweep_file(args.scene):
        print(_scene_of(args).to_yaml(), end="")
        return 0
    from .study.planner import expand
    from .study.sweepfile import load_sweep

    if args.set:
        raise SceneError(f"{args.scene}: --set applies to scene files; a sweep file sets keys in `set:`")
    sweep = load_sweep(args.scene, preset=args.preset)
    jobs = expand(sweep)
    print(f"# sweep {sweep.name} ({sweep.source}): {len(jobs)} jobs over {sweep.dims() or 'no dims'} "
          f"{list(sweep.shape())}, preset {sweep.preset or 'none'}")
    for job in jobs:
        print(f"--- # job {job.label() or 'the only one'} ({job.digest})")
        print(job.scene.to_yaml(), end="")
    return 0


def _load_sweep(args):
    from .study.sweepfile import load_sweep
    return load_sweep(args.sweep, preset=args.preset)


def _cmd_dry_run(args) -> int:
    from .study.executors import plan
    from .study.layout import FINISHED, Layout

    sweep = _load_sweep(args)
    jobs, states, _ = plan(sweep, results=args.results, retry_failed=args.retry_failed)
    done = ("ok",) if args.retry_failed else FINISHED
    runs = [st for st in states if st.status not in done]
    cube = Layout(Path(args.results), sweep.name).cube
    print(f"{sweep.name}: {len(jobs)} jobs (preset {sweep.preset or 'none'}), {len(jobs) - len(runs)} finished, "
          f"{len(runs)} to run -> {cube} (dry run: nothing runs)")
    conv = sweep.convergence
    if conv is not None and conv.members_first:
        print(f"  members are added in rounds (up to {len(conv.members)} a cell while their band exceeds "
              f"{conv.members_tolerance:g} x max(|u_mean|, 0.1)): these are the ones called for so far")
    width = max((len(st.job.label()) for st in states), default=0)
    for st in states:
        what = st.status if st in runs and st.status else ("to run" if st in runs else st.status)
        if st.source == "cube":
            what += " (in the cube; its job file is gone)"
        if st.set_aside:
            what = f"to run (job file {st.set_aside.name} cannot be read: it will be set aside)"
        print(f"  {st.job.label() or 'the only job':<{width}}  {st.job.digest}  {what}")
    return 0


def _cmd_sweep(args) -> int:
    from .study.executors import run_sweep

    if args.dry_run:
        return _cmd_dry_run(args)
    report = run_sweep(_load_sweep(args), results=args.results, n_jobs=args.jobs, backend=args.backend,
                       scheduler=args.scheduler, retry_failed=args.retry_failed,
                       gather_cube=not args.no_gather, progress=not args.quiet,
                       checkpoint_seconds=60.0 * args.checkpoint_minutes, force=args.force)
    print(report.summary())
    for label, path in report.set_aside:
        print(f"  set aside: {path} (the job file of {label} could not be read; the job ran again)")
    for label, status, reason in report.problems:
        print(f"  {status}: {label}" + (f": {reason}" if reason else ""))
    if report.problems:
        print(f"  {len(report.problems)} of {report.jobs} jobs did not finish ok"
              + (f" (exit status {EXIT_NOT_OK}: --strict)" if args.strict else " (exit status 0; --strict: 3)"))
    return EXIT_NOT_OK if args.strict and report.problems else 0


def _cmd_gather(args) -> int:
    from .study.sweepfile import load_sweep
    from .study.gather import gather, recorded_preset

    sweep = _load_sweep(args)
    if args.preset is None:  # gather what the last `sweepib sweep` ran, not the file's default
        last = recorded_preset(args.results, sweep.name)
        if last is not None and last != (sweep.preset or "none"):
            log.info("gathering preset %r (the last run's; --preset to choose)", last)
            sweep = load_sweep(args.sweep, preset=last)
    if args.rehash:
        from .study.gather import rehash
        log.info("rehash: %d job files moved to their current digest", rehash(sweep, results=args.results))
    if args.resummarize:
        from .study.gather import resummarize
        log.info("resummarize: %d job files updated", resummarize(sweep, results=args.results))
    print(gather(sweep, results=args.results, force=args.force))
    return 0


def _cmd_plot(args) -> int:
    from .plot import plot_file

    for path in plot_file(args.file, out_dir=args.out_dir):
        print(path)
    return 0


def _cmd_report(args) -> int:
    from .study.report import build_report

    res = build_report(args.wo, None if args.freq == "none" else args.freq, preset=args.preset,
                       results=args.results, out=args.out, run=not args.no_run, n_jobs=args.jobs,
                       backend=args.backend, scheduler=args.scheduler, progress=not args.quiet,
                       calibrated=None if args.calibrated == "none" else args.calibrated,
                       hearts=None if args.hearts == "none" else args.hearts)
    print(res["html"])
    print(res["markdown"])
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .study.executors import CHECKPOINT_SECONDS

    p = argparse.ArgumentParser(prog="sweepib", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one scene and write its NetCDF")
    r.add_argument("scene", nargs="?", help="scene YAML file (omit with --resume)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set fluid.wo=2 (repeatable)")
    r.add_argument("--preset", help="resolution preset applied under --set (quick, standard, paper, or a YAML "
                                    "file); its measured error table gives the file's u_mean_error")
    r.add_argument("-o", "--output", help="output NetCDF (default results/<scene>.nc)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    r.add_argument("--strict", action="store_true", help=argparse.SUPPRESS)   # the default now: exit 3 if not ok
    r.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                   help="write a restart file every N steps (default: never)")
    r.add_argument("--checkpoint", metavar="PATH", help="restart file (default: OUTPUT with .ckpt)")
    r.add_argument("--resume", metavar="CHECKPOINT", help="continue a run from its restart file")
    r.set_defaults(func=_cmd_run)

    s = sub.add_parser("show", help="print the fully resolved scene as YAML (a sweep file: every job's)")
    s.add_argument("scene", help="scene YAML file, or a sweep file")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scene key")
    s.add_argument("--preset", help="resolution preset applied under --set (a sweep file: instead of its "
                                    "`preset:`)")
    s.set_defaults(func=_cmd_show)

    def sweep_args(q):
        q.add_argument("sweep", help="sweep YAML file (e.g. sweeps/wo.yaml)")
        q.add_argument("--preset", help="resolution preset: quick, standard, converged, paper, none, or a YAML file "
                                        "(default: the sweep file's `preset:`)")
        q.add_argument("--results", default="results", help="results folder (default: results)")

    w = sub.add_parser("sweep", help="run every unfinished job of a sweep, then gather the cube")
    sweep_args(w)
    w.add_argument("-j", "--jobs", type=_positive, default=2, help="worker processes, one thread each (default 2)")
    w.add_argument("--backend", choices=("loky", "dask"), default="loky",
                   help="loky: processes on this machine; dask: a dask.distributed cluster")
    w.add_argument("--scheduler", metavar="ADDR",
                   help="dask scheduler address tcp://HOST:PORT (default with --backend dask: a local cluster)")
    w.add_argument("--retry-failed", action="store_true", help="rerun jobs recorded as diverged or failed")
    w.add_argument("--no-gather", action="store_true", help="do not build results/<sweep>.nc afterwards")
    w.add_argument("--dry-run", action="store_true",
                   help="list the jobs, their digests and which are finished; run nothing")
    w.add_argument("--strict", action="store_true", help=f"exit {EXIT_NOT_OK} if any job did not finish ok")
    w.add_argument("--force", action="store_true",
                   help="gather even if that drops cells made by another sweep file with the same name")
    w.add_argument("--checkpoint-minutes", type=_minutes, default=CHECKPOINT_SECONDS / 60, metavar="M",
                   help="a running job writes a restart file every M minutes, continued if the sweep is "
                        f"killed and rerun (default {CHECKPOINT_SECONDS / 60:g}; 0: none)")
    w.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=_cmd_sweep)

    g = sub.add_parser("gather", help="(re)build results/<sweep>.nc from the finished jobs "
                                      "(default preset: the last run's)")
    sweep_args(g)
    g.add_argument("--rehash", action="store_true",
                   help="first move job files whose scene gained new keys to their current digest")
    g.add_argument("--resummarize", action="store_true",
                   help="recompute the per-run signatures from the stored series first")
    g.add_argument("--force", action="store_true",
                   help="gather even if that drops cells made by another sweep file with the same name")
    g.set_defaults(func=_cmd_gather)

    pl = sub.add_parser("plot", help="plot a sweep cube or a run file as PNGs next to it")
    pl.add_argument("file", help="a cube (results/wo.nc) or a run (results/run.nc)")
    pl.add_argument("-o", "--out-dir", help="folder for the PNGs (default: next to the file)")
    pl.set_defaults(func=_cmd_plot)
    _report_parser(sub)
    return p


def _report_parser(sub) -> None:
    rp = sub.add_parser("report", help="run what is missing of the study, then write "
                                       "results/report/index.html and report.md")
    rp.add_argument("--preset", help="resolution preset for every sweep (default: the sweep files' `preset:`)")
    rp.add_argument("--wo", default="sweeps/wo.yaml", help="Womersley sweep (default sweeps/wo.yaml)")
    rp.add_argument("--freq", default="sweeps/freq.yaml",
                    help="frequency sweep (default sweeps/freq.yaml; 'none' for no frequency section)")
    rp.add_argument("--calibrated", default="none",
                    help="the neuromechanical Wo sweep with k_muscle auto and calibrate, e.g. "
                         "sweeps/wo_calibrated.yaml: both curves and their contractions (default: none)")
    rp.add_argument("--hearts", default="none",
                    help="other hearts, one run each on its own grid, as extra rows of the signature tables "
                         "(sweeps/hearts.yaml: the Ciona-sized heart; default none)")
    rp.add_argument("--results", default="results", help="results folder of the sweeps (default: results)")
    rp.add_argument("-o", "--out", help="report folder (default: RESULTS/report)")
    rp.add_argument("-j", "--jobs", type=_positive, default=2, help="worker processes, one thread each (default 2)")
    rp.add_argument("--backend", choices=("loky", "dask"), default="loky")
    rp.add_argument("--scheduler", metavar="ADDR", help="dask scheduler address (with --backend dask)")
    rp.add_argument("--no-run", action="store_true", help="only gather what has run (missing jobs stay missing)")
    rp.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    rp.set_defaults(func=_cmd_report)


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return n


def _minutes(text: str) -> float:
    try:
        m = float(text)
    except ValueError:
        m = float("nan")
    if not m >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a number of minutes >= 0 (0: no restart files)")
    return m


def _flagged(exc: Exception) -> str:
    """An error message with the library parameter it starts with (or the
    one it says to pass) named as the flag that sets it."""
    msg = re.sub(r"\s*[\r\n]+\s*", " ", str(exc))   # one line (YAML's own messages span several)
    for param, flag in FLAGS.items():
        for sep in (":", " "):
            if msg.startswith(param + sep):
                msg = flag + msg[len(param):]
        msg = msg.replace(f"pass {param}", f"pass {flag}").replace(f"with {param}", f"with {flag}")
    return msg


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except SceneError as exc:
        print(f"sweepib: error: {_flagged(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:   # a file or folder the command cannot read or write
        print(f"sweepib: error: {_flagged(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sweepib: interrupted; rerun the same command to resume (finished jobs are kept, running jobs "
              "continue from their last restart file)", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
