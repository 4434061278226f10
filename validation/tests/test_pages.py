"""The studies' pages match the data kept in the repository (``make check-docs``).

A clone holds the gathered cubes (results/bench/*.nc) and the pages made
from them (docs/studies/), not the jobs folders the studies ran in. Rebuilding
the pages there (``--analyse-only``, ``--render``) must give back the committed
pages and cubes unchanged: nothing is rerun, no cell turns ``missing``, and a
page whose tables drifted from its data (or from the analysis code) fails here.
"""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from sweepib import io

ROOT = Path(__file__).resolve().parents[2]
PAGES = ["accuracy", "coupling", "skips", "settling", "stability", "contraction", "wall_offset", "fused_solve",
         "kernel", "stability_defaults", "stability_long", "placement", "wo8_ladder", "stability_steep", "wo8_limit",
         "planner", "threads", "goal", "calibrate_wo", "muscle_limit", "ciona", "uncertainty"]
KEPT = [f"docs/studies/{p}.md" for p in PAGES] + ["results/reference/README.md"]
# (module, flag): every page above comes from one of these
ANALYSES = [("validation.accuracy", "--analyse-only"), ("validation.coupling", "--analyse-only"),
            ("validation.settling", "--analyse-only"), ("validation.stability", "--render"),
            ("validation.contraction", "--analyse-only"), ("validation.wall_offset", "--analyse-only"),
            ("benchmarks.fused_solve", "--analyse-only"), ("validation.kernel", "--analyse-only"),
            ("validation.stability_defaults", "--render"), ("validation.stability_long", "--analyse-only"),
            ("validation.placement", "--analyse-only"), ("validation.wo8_ladder", "--analyse-only"),
            ("validation.stability_steep", "--analyse-only"), ("validation.wo8_limit", "--analyse-only"),
            ("benchmarks.planner", "--analyse-only"), ("benchmarks.threads", "--analyse-only"),
            ("validation.goal", "--analyse-only"), ("validation.calibrate_wo", "--analyse-only"),
            ("validation.muscle_limit", "--analyse-only"), ("validation.ciona", "--analyse-only"),
            ("validation.uncertainty", "--analyse-only")]


def tracked_files():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.fail(f"git ls-files failed: {out.stderr}")
    return [f for f in out.stdout.splitlines() if (ROOT / f).is_file()]


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """The tracked files alone, as a clone has them, after both analyses."""
    dest = tmp_path_factory.mktemp("clone")
    for f in tracked_files():
        (dest / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, dest / f)
    for module, flag in ANALYSES:
        run = subprocess.run([sys.executable, "-m", module, flag], cwd=dest,
                             capture_output=True, text=True, timeout=300,
                             env={"PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg", "HOME": str(dest)})
        assert run.returncode == 0, run.stderr[-3000:]
    return dest


@pytest.mark.parametrize("page", KEPT)
def test_pages_rebuild_unchanged_from_the_kept_cubes(clone, page):
    assert (clone / page).read_text() == (ROOT / page).read_text(), page


def test_kept_cubes_survive_the_rebuild(clone):
    cubes = [ROOT / f for f in tracked_files() if f.startswith("results/bench/") and f.endswith(".nc")]
    assert len(cubes) > 10
    for nc in cubes:
        a, b = io.read(nc), io.read(clone / nc.relative_to(ROOT))
        a.attrs, b.attrs = {}, {}   # (they name the folder the cube was gathered in)
        xr.testing.assert_identical(a, b)


def test_the_engines_k_muscle_law_is_the_fit_on_the_contraction_page(clone):
    """k_muscle: auto uses the law docs/studies/contraction.md fits to the kept runs (as it prints it)."""
    from sweepib.mechanisms.neuromechanical import H_REF, K_AMP, K_INF, K_POW
    fit = re.search(r"k_muscle = (\d+) \+ (\d+) \(nx / 256\)\^-([\d.]+) N/m\^3 for the full 5e-4 m box",
                    (clone / "docs/studies/contraction.md").read_text())
    assert fit, "no fitted law on the rebuilt page"
    assert tuple(map(float, fit.groups())) == (K_INF, K_AMP, K_POW)
    assert H_REF == 5e-4 / 256
