"""report: the whole study as one page, ``results/report/index.html`` + ``report.md``.

:func:`build_report` runs (or only gathers, ``run=False``) the Womersley and
frequency sweeps through the sweep engine, which skips finished jobs, plus
one run per mechanism at Wo = 1 that saves vorticity and tracer snapshots
(itself a small sweep, ``<out>/runs/``, so a rerun is free)
(:mod:`.inputs`); then adds the sections (:mod:`.sections`: the paper's
signatures as verdicts, flow over a beat, mean flow against Wo and
frequency, snapshots, kymographs, run settings, the preset's error budget
from its ``error_budget`` data, compute time) to a page and renders it
(:mod:`.page`): HTML with the PNGs embedded as base64 (self-contained; the
PNGs are also written alongside) and Markdown linking the PNGs.
"""
from __future__ import annotations

import logging
from pathlib import Path

from .inputs import gather_study
from ...files import atomic_write_text
from .page import Page, render_html, render_markdown
from .sections import SECTIONS, compute_time

log = logging.getLogger(__name__)


def build_report(wo="sweeps/wo.yaml", freq="sweeps/freq.yaml", *, preset: str | None = None,
                 results="results", out=None, run: bool = True, n_jobs: int = 2, backend: str = "loky",
                 scheduler: str | None = None, progress: bool = True, embed: bool = True,
                 calibrated=None, hearts=None) -> dict:
    """Run what is missing, then write ``<out>/index.html`` and ``<out>/report.md``.

    Parameters
    ----------
    wo : path or mapping
        The Womersley sweep (a ``mechanism`` x ``wo`` cube).
    freq : path, mapping or None
        The frequency sweep (``conduction`` x ``frequency``); None: no
        frequency section ("not swept").
    preset : str, optional
        Overrides the sweep files' ``preset:`` (``quick``, ``standard``,
        ``paper``, ``none`` or a YAML file).
    results : path
        Results folder of the sweeps (``<results>/wo.nc`` ...).
    out : path
        Report folder (default ``<results>/report``); the snapshot runs are
        cached in ``<out>/runs/``.
    run : bool
        Run unfinished jobs (default); False only gathers what exists.
    n_jobs, backend, scheduler, progress
        As for :func:`sweepib.study.executors.run_sweep`.
    embed : bool
        Embed the PNGs in the HTML as base64 (they are written alongside
        either way).
    calibrated : path, mapping or None
        The neuromechanical Wo sweep over ``k_muscle`` (``auto``, ``calibrate``:
        sweeps/wo_calibrated.yaml); None: no such section.
    hearts : path, mapping or None
        Other hearts, one run per ``mechanism`` label (sweeps/hearts.yaml: the
        Ciona-sized heart), each on its own grid with the file's own preset,
        shown as extra rows of the signature tables; None: none.

    Returns
    -------
    dict with ``html``, ``markdown`` (paths), ``figures`` (list of paths),
    ``compute_time`` (s).
    """
    out = Path(out) if out is not None else Path(results) / "report"
    out.mkdir(parents=True, exist_ok=True)
    study = gather_study(wo, freq, preset=preset, results=results, out=out, run=run, n_jobs=n_jobs,
                         backend=backend, scheduler=scheduler, progress=progress, calibrated=calibrated,
                         hearts=hearts)
    page = Page()
    for section in SECTIONS:
        section(page, study)
    html_path, md_path = out / "index.html", out / "report.md"
    atomic_write_text(html_path, render_html(page, f"sweepib report (preset {study.preset_stem})", embed=embed))
    atomic_write_text(md_path, render_markdown(page))
    figures = [b[1] for b in page.blocks if b[0] == "figure"]
    compute = compute_time(study)
    log.info("report: %s, %s (%d figures, %.0f s of compute)", html_path, md_path, len(figures), compute)
    return {"html": html_path, "markdown": md_path, "figures": figures, "compute_time": compute}
