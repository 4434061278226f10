"""Report: a study of tiny sweeps (64^2, a fraction of a period) rendered to
index.html + report.md, opened in headless Chromium: every image loads and
every table cell is filled. Chromium (Debian's package) is installed with
apt-get when missing, so the test always runs."""
import itertools
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from sweepib import cli, io

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "sweeps" / "scenes"
TINY = {"grid.nx": 64, "grid.ny": 64, "solver.fft_planner": "FFTW_ESTIMATE"}
VERDICTS = ("holds", "does not hold", "not measurable")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync")

# Appended to a copy of the page: on load, count broken images and empty cells.
CHECK_JS = """<script>
window.addEventListener("load", function () {
  var imgs = Array.from(document.images);
  var cells = Array.from(document.querySelectorAll("td, th"));
  var r = {images: imgs.length,
           broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).map(function (i) { return i.alt; }),
           cells: cells.length,
           empty: cells.filter(function (c) { return c.textContent.trim() === ""; }).length};
  var pre = document.createElement("pre");
  pre.id = "sweepib-check";
  pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""


@pytest.fixture(scope="session")
def chromium():
    exe = shutil.which("chromium")
    if exe is None:   # CI runs as root on Debian: install the distribution's package
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-q"], check=False, env=env, capture_output=True, timeout=900)
        proc = subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], env=env,
                              capture_output=True, text=True, timeout=1800)
        exe = shutil.which("chromium")
        assert exe, f"apt-get install chromium failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return exe


def check_page(chromium, page: Path, tmp_path: Path) -> dict:
    """Open a copy of ``page`` (same folder) in headless Chromium; return the check."""
    probe = page.with_name("_check_" + page.name)
    probe.write_text(page.read_text().replace("</body>", CHECK_JS + "</body>"))
    try:
        proc = subprocess.run([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'chromium-profile'}",
                               "--virtual-time-budget=10000", "--dump-dom", probe.resolve().as_uri()],
                              capture_output=True, text=True, timeout=120)
    finally:
        probe.unlink()
    m = re.search(r'<pre id="sweepib-check">(.*?)</pre>', proc.stdout, flags=re.S)
    assert m, f"no check result from chromium (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def md_table(md: str, heading: str) -> tuple[list, list]:
    """Header and rows of the first Markdown table after ``heading``."""
    lines = md.split(heading, 1)[1].splitlines()
    table = [ln for ln in itertools.dropwhile(lambda ln: not ln.startswith("|"), lines)]
    table = list(itertools.takewhile(lambda ln: ln.startswith("|"), table))
    cells = [[c.strip() for c in re.split(r"(?<!\\)\|", ln.strip())[1:-1]] for ln in table]
    return cells[0], cells[2:]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Tiny sweep files and the report built from them (sweeps run first)."""
    root = tmp_path_factory.mktemp("study")
    wo = {"name": "wo", "preset": "none", "set": {**TINY, "time.periods": 0.26, "time.frequency": 1.0},
          "scenes": {"mechanism": {m: str(SCENES / f"{m}.yaml")
                                   for m in ("peristalsis", "impedance", "neuromechanical")}},
          "grid": {"fluid.wo": [1, 4]}}
    freq = {"name": "freq", "preset": "none", "scene": str(SCENES / "neuromechanical.yaml"),
            "set": {**TINY, "time.periods": 0.05, "fluid.mu": 7.889324551327367e-06},
            "grid": {"mechanism.conduction": ["coupled", "constant"], "time.frequency": [0.5, 1.0, 2.0]}}
    # the Ciona-sized heart on a coarse grid, for a few hundred steps: its row, not its numbers
    hearts = {"name": "hearts", "preset": "none", "scenes": {"mechanism": {"ciona": str(SCENES / "ciona.yaml")}},
              "set": {"grid.nx": 96, "grid.ny": 96, "time.periods": 0.02, "solver.fft_planner": "FFTW_ESTIMATE"}}
    (root / "hearts.yaml").write_text(yaml.safe_dump(hearts, sort_keys=False))
    (root / "wo.yaml").write_text(yaml.safe_dump(wo, sort_keys=False))
    (root / "freq.yaml").write_text(yaml.safe_dump(freq, sort_keys=False))
    argv = ["report", "--wo", str(root / "wo.yaml"), "--freq", str(root / "freq.yaml"), "--hearts", str(root / "hearts.yaml"),
            "--results", str(root / "results"), "--jobs", "2", "-q"]
    assert cli.main(argv) == 0
    return root, argv


def test_cubes_hold_signatures_and_nonlinearity(study):
    root, _ = study
    wo = io.read(root / "results" / "wo.nc")
    for name in ("u_peak", "u_min", "backflow_fraction", "backflow_volume", "u_centre_peak"):
        assert wo[name].dims == ("mechanism", "wo", "pulse"), name
    for name in ("wave_speed", "wave_speed_inflow", "wave_speed_outflow", "bidirectional", "peak_to_wave",
                 "lumen_change", "u_final", "u_drift"):
        assert wo[name].dims == ("mechanism", "wo"), name
    assert np.isfinite(wo.lumen_change.values).all()
    assert "Change of the loop's lumen area" in (root / "results" / "report" / "report.md").read_text()
    fq = io.read(root / "results" / "freq.nc")
    assert fq.nonlinearity.dims == ("conduction", "fit")
    assert np.isfinite(fq.nonlinearity.values).all() and (fq.nonlinearity_points == 3).all()
    runs = io.read(root / "results" / "report" / "runs.nc")
    assert list(runs.mechanism.values) == ["peristalsis", "impedance", "neuromechanical"]
    assert (runs.status == "ok").all()
    job = io.read(root / "results" / "report" / "runs" / "jobs" / f"{runs.job.values[0]}.nc")
    assert job.attrs["wo"] == pytest.approx(1.0)
    assert {"vorticity", "tracers", "boundary_snap"} <= set(job.data_vars)
    np.testing.assert_allclose(job.snap_time.values[:1], [0.25])


def test_report_renders_in_chromium(study, chromium, tmp_path):
    root, _ = study
    out = root / "results" / "report"
    html = out / "index.html"
    text = html.read_text()
    check = check_page(chromium, html, tmp_path)
    assert check["broken"] == [] and check["images"] >= 8, check   # 4 cube plots, 3 traces, >= 1 snapshot
    assert check["cells"] > 50 and check["empty"] == 0, check
    assert "data:image/png;base64," in text and 'src="http' not in text   # self-contained
    for needle in ("Signatures per mechanism", "peak-to-wave", "bidirectional", "back-flow",
                   "not swept", "FHN space–time", "Error budget", "not measured", "Compute time"):
        assert needle in text, needle
    md = (out / "report.md").read_text()
    for png in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (out / png).read_bytes()[:4] == b"\x89PNG", png
    assert "| peristalsis |" in md and "| neuromechanical |" in md
    # every signature cell is a verdict with its number or its reason (here: runs shorter than a period)
    header, rows = md_table(md, "## Signatures per mechanism and Womersley number")
    assert len(rows) == 3 * 2 + 1 and rows[-1][:2] == ["ciona", "1.3"]
    for row in rows:
        for h, cell in zip(header, row):
            if h.startswith(("peak flow", "bidirectional")):
                verdict, _, why = cell.partition(": ")
                assert verdict in VERDICTS and why, cell
    header, rows = md_table(md, "## Signatures per mechanism\n")
    assert [r[0] for r in rows] == ["peristalsis", "impedance", "neuromechanical", "ciona (other heart, Wo = 1.3)"]
    assert all(c.startswith(VERDICTS + ("mixed",)) for r in rows for c in r[2:5]), rows
    # the checker itself sees a broken image and an empty cell
    bad = out / "bad.html"
    bad.write_text(text.replace("<tbody>", '<tbody><tr><td> </td></tr>', 1)
                   .replace("<figure>", '<figure><img src="missing.png" alt="missing">', 1))
    check = check_page(chromium, bad, tmp_path)
    assert check["broken"] == ["missing"] and check["empty"] == 1, check


def test_rerun_is_free(study, capsys):
    """Every job (sweeps and snapshot runs) is cached: a rerun runs nothing new."""
    root, argv = study
    before = {p: p.stat().st_mtime_ns for p in (root / "results").rglob("jobs/*.nc")}
    assert cli.main(argv) == 0
    after = {p: p.stat().st_mtime_ns for p in (root / "results").rglob("jobs/*.nc")}
    assert before == after and len(before) == 6 + 6 + 1 + 3


# ---------------------------------------------------------------------------
# the signature tables, on a cube whose every kind of cell is known
# ---------------------------------------------------------------------------


def _signature_cube():
    import xarray as xr

    from sweepib.analysis.fronts import peristaltic_wave_speed
    from sweepib.study.planner import expand

    mechs, wos = ["peristalsis", "impedance", "neuromechanical"], [1.0, 4.0]
    shape = (3, 2)
    peri, = expand({"scene": str(SCENES / "peristalsis.yaml"), "preset": "quick"})
    exact = peristaltic_wave_speed(2.5e-4, 0.2 * 2.5e-4, 1.0, 0.1, 0.1)
    v = np.array([[exact, exact], [np.nan, 6e-4], [3e-4, 3e-4]])
    scalar = {
        "u_mean": np.ones(shape), "wave_speed": v,
        "wave_reason": np.array([[0, 0], [3, 0], [0, 0]], float),
        "wave_speed_inflow": np.array([[np.nan, np.nan], [np.nan, np.nan], [-2.7e-4, -2.7e-4]]),
        "wave_speed_outflow": np.where(np.isfinite(v), v, np.nan),
        "wave_origin": np.array([[0.1, 0.1], [0.2, 0.6], [0.2, 0.2]]),
        "bidirectional": np.array([[0, 0], [0, 0], [1, 1]], float),
        "peak_to_wave": np.array([[2.5, 4.0], [np.nan, 0.3], [9.0, 7.0]]),
        "peak_to_wave_section": np.array([[0.4, 0.8], [np.nan, 0.01], [0.5, 2.0]]),
    }
    data = {k: (("mechanism", "wo"), a) for k, a in scalar.items()}
    per_pulse = np.ones(shape + (2,))
    per_pulse[2, 1] = np.nan   # neuromechanical at Wo 4: shorter than a period
    for name in ("u_pulse", "u_centre_peak", "backflow_fraction", "backflow_volume", "u_min"):
        data[name] = (("mechanism", "wo", "pulse"), per_pulse)
    status = np.full(shape, "ok", dtype=object)
    status[1, 0] = "ok"
    status[2, 0] = "diverged"
    data["status"] = (("mechanism", "wo"), status.astype(str))
    scenes = np.full(shape, "", dtype=object)
    scenes[0, :] = peri.scene.to_yaml()
    data["scene"] = (("mechanism", "wo"), scenes.astype(str))
    return xr.Dataset(data, coords={"mechanism": mechs, "wo": wos, "pulse": [0, 1]}), exact


def test_every_signature_cell_is_a_verdict_with_its_number_or_reason():
    from types import SimpleNamespace

    from sweepib.analysis.fronts import NO_FRONT_REASONS
    from sweepib.study.report.claims import signature_tables
    from sweepib.study.report.page import Page

    cube, exact = _signature_cube()
    study = SimpleNamespace(wo_cube=cube, hearts_cube=None, other={}, w1=1.0, mechanisms=cube.mechanism.values.tolist(),
                            fq_cube=None, fq_mechanisms={"neuromechanical"})
    page = Page()
    signature_tables(page, study)
    (_, head1, summary, _), (_, head2, detail, _) = [b for b in page.blocks if b[0] == "table"]
    assert len(summary) == 3 and len(detail) == 6
    rows = {(r[0], float(r[1])): dict(zip(head2, r)) for r in detail}
    claims = [h for h in head2 if h.startswith(("peak flow", "bidirectional"))]
    for row in rows.values():
        for h in claims:
            verdict, _, rest = row[h].partition(": ")
            assert verdict in VERDICTS and rest, row[h]
    peak, bidir, wave = claims[0], claims[1], "contraction wave speed"
    p1 = rows[("peristalsis", 1.0)]
    assert p1[peak].startswith("holds: 2.5 ") and "section-mean 0.4" in p1[peak]
    assert p1[bidir].startswith("does not hold: fronts from s/L = 0.1: outflow")
    assert f"prescribed {exact * 1e3:.4g} mm/s: +0.00 %" in p1[wave]
    i1 = rows[("impedance", 1.0)]
    assert i1[wave] == f"n/a: {NO_FRONT_REASONS[3]}"
    assert i1[peak].startswith("not measurable: no wave speed") and i1[bidir].startswith("not measurable")
    assert rows[("impedance", 4.0)][peak].startswith("does not hold: 0.3 ")
    assert rows[("neuromechanical", 1.0)][peak] == "not measurable: job diverged"
    assert rows[("neuromechanical", 4.0)][bidir] == "not measurable: run shorter than one period"
    by_mech = {r[0]: dict(zip(head1, r)) for r in summary}
    assert by_mech["neuromechanical"]["nonlinear frequency–flow relation"].startswith("not measurable")
    assert by_mech["peristalsis"]["nonlinear frequency–flow relation"] == "not measurable: not swept (no frequency sweep)"
    assert by_mech["peristalsis"][head1[3]] == "holds at Wo 1, 4 (2 of 2), ratio 2.5 – 4"
    assert by_mech["peristalsis"][head1[4]] == "does not hold at Wo 1, 4 (2 of 2), fronts from s/L = 0.1"
    assert by_mech["impedance"][head1[4]] == ("does not hold at Wo 4 (1 of 2), fronts from s/L = 0.6; "
                                              "not measurable at Wo 1 (1 of 2)")


@pytest.mark.parametrize("u, verdict", [
    (lambda f: 0.2 + f ** 2, "holds"),          # the affine fit misses this parabola by r1 = 0.13
    (lambda f: 0.2 + 0.5 * f, "does not hold"),  # exactly affine: r1 = 0
])
def test_nonlinear_verdict_reads_the_affine_residual(u, verdict):
    from types import SimpleNamespace

    import xarray as xr

    from sweepib.analysis.signatures import nonlinearity
    from sweepib.study.report.claims import NONLINEAR_RESIDUAL, nonlinear

    f = np.array([0.3, 0.5, 0.8, 1.0, 1.3, 1.6, 1.9, 2.2])
    fit = nonlinearity(f, u(f))
    assert (fit.affine_residual > NONLINEAR_RESIDUAL) == (verdict == "holds")
    fq = xr.Dataset({"u_mean": (("conduction", "frequency"), u(f)[None, :]),
                     "status": (("conduction", "frequency"), np.full((1, f.size), "ok")),
                     "nonlinearity": (("conduction", "fit"), [[fit.origin_residual, fit.affine_residual]])},
                    coords={"conduction": ["coupled"], "frequency": f, "fit": ["origin", "affine"]})
    got, text = nonlinear("neuromechanical", SimpleNamespace(fq_cube=fq, fq_mechanisms={"neuromechanical"}))
    assert got == verdict and text.startswith(f"{verdict}: coupled: r₁ = {fit.affine_residual:.2g}")
    assert "8 frequency values; u_mean > 0 at all: yes" in text


def test_calibrated_section_shows_both_curves_with_their_contractions(tmp_path):
    """The k_muscle auto / calibrate section: one row per choice, each cell u_mean with the range of
    its beats' peak contraction and the k_muscle used, a status where the job did not finish ok."""
    from types import SimpleNamespace

    import numpy as np
    import xarray as xr

    from sweepib.plot import calibration_figure
    from sweepib.study.report.page import Page, render_markdown
    from sweepib.study.report.sections import calibrated_vs_wo

    dims = ("mechanism", "k_muscle", "wo")
    cube = xr.Dataset(
        {"u_mean": (dims, [[[0.11, 0.8], [0.2, np.nan]]]),
         "status": (dims, np.array([[["ok", "ok"], ["ok", "failed"]]])),
         "run_k_muscle": (dims, [[[5780.0, 5780.0], [17790.0, np.nan]]]),
         "contraction_pulse": (dims + ("pulse",), [[[[0.70, 0.66], [0.81, 0.80]], [[0.81, 0.79], [np.nan] * 2]]])},
        coords={"mechanism": ["neuromechanical"], "k_muscle": ["auto", "calibrate"], "wo": [0.3, 1.0]})
    png = calibration_figure(cube, tmp_path / "cal.png")
    study = SimpleNamespace(cal_cube=cube, cal_sweep=SimpleNamespace(source="sweeps/wo_calibrated.yaml"),
                            figures={"calibrated": png})
    page = Page()
    calibrated_vs_wo(page, study)
    md = render_markdown(page)
    assert png.stat().st_size > 0
    assert "| auto | 0.11 (c 0.66–0.70, k 5.78e+03) | 0.8 (c 0.80–0.81, k 5.78e+03) |" in md
    assert "| calibrate | 0.2 (c 0.79–0.81, k 1.78e+04) | failed |" in md
    empty = Page()
    calibrated_vs_wo(empty, SimpleNamespace(cal_cube=None))
    assert empty.blocks == []
