"""`make sweep-…` timed from a fresh clone of HEAD: the cost a newcomer pays.

The clone is of what has landed (HEAD, not the work tree), in a temporary
folder; `make venv` is timed first (the package and its dependencies; pip's
wheel cache is not cleared), then the sweep (every job afresh, an empty numba
cache). The sweep's cube is kept with the times, the commit, the start and the
load average before it as attributes named ``PREFIX_…``. Used by
validation.goal (`standard`) and validation.uncertainty (`converged`).
"""
from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

from sweepib import io
from validation.lib.pages import ROOT


def timed(cmd, cwd) -> tuple[float, float]:
    """Run ``cmd`` in ``cwd``; its wall and CPU seconds (children included). A failure stops the benchmark."""
    cpu0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.monotonic()
    run = subprocess.run(cmd, cwd=cwd)
    wall, cpu1 = time.monotonic() - t0, resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed with exit status {run.returncode}")
    return wall, (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)


def timed_sweep(target: str, preset: str, jobs: int, cube: Path, prefix: str) -> None:
    """Clone HEAD, time `make venv` and `make TARGET PRESET=… JOBS=…` there, keep its cube at ``cube``."""
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.strip()
    load = os.getloadavg()[0]
    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    with tempfile.TemporaryDirectory(prefix=f"sweepib-{prefix}-") as tmp:
        clone = Path(tmp) / "sweepib"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        env_wall, _ = timed(["make", "venv"], clone)
        wall, cpu = timed(["make", target, f"PRESET={preset}", f"JOBS={jobs}"], clone)
        out = io.read(clone / "results" / f"{target.removeprefix('sweep-')}.nc").load()
    out.attrs.update({f"{prefix}_commit": commit, f"{prefix}_jobs": jobs, f"{prefix}_started": started,
                      f"{prefix}_load_before": round(load, 2), f"{prefix}_venv_wall_s": round(env_wall, 1),
                      f"{prefix}_sweep_wall_s": round(wall, 1), f"{prefix}_sweep_cpu_s": round(cpu, 1)})
    io.write(out, cube)
