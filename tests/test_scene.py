"""Scenes: YAML round trip, overrides, and one test per validation rule."""
import subprocess
import sys
from pathlib import Path

import pytest

import sweepib
from sweepib import cli
from sweepib.scene import Scene, load_scene, scene_from_dict, scene_from_yaml

SCENES = Path(__file__).resolve().parents[1] / "sweeps" / "scenes"


@pytest.mark.parametrize("name", ["peristalsis", "impedance"])
def test_scene_files_load_and_round_trip(name):
    sc = load_scene(SCENES / f"{name}.yaml")
    assert sc.mechanism.name == name
    again = scene_from_yaml(sc.to_yaml())
    assert again == sc
    assert again.digest() == sc.digest()


def test_overrides_and_viscosity_from_wo():
    sc = load_scene(SCENES / "peristalsis.yaml", **{"fluid.wo": 2.0, "grid.nx": 128, "grid.ny": 128})
    assert sc.grid.nx == 128 and sc.fluid.wo == 2.0
    d, f, rho = sc.structure.diameter, sc.time.frequency, sc.fluid.rho
    assert sc.mu == pytest.approx(rho * d * d * 2 * 3.141592653589793 * f / 4.0)
    assert sc.wo == pytest.approx(2.0)
    sc2 = sc.replace(**{"fluid.mu": sc.mu})
    assert sc2.fluid.wo is None and sc2.wo == pytest.approx(2.0)
    assert sc2.digest() != sc.digest()


BAD = [
    ("grid.nx=0", "grid.nx"),
    ("grid.lx=-1", "grid.lx"),
    ("fluid.mu=-1e-6", "fluid.mu"),
    ("fluid.wo=0", "fluid.wo"),
    ("fluid.wo=150", "fluid.wo"),
    ("time.frequency=0", "time.frequency"),
    ("time.periods=-1", "time.periods"),
    ("time.dt=fast", "time.dt"),
    ("time.dt=-1e-5", "time.dt"),
    ("structure.ds_factor=1.5", "structure.ds_factor"),
    ("structure.contraction=0.99", "structure.contraction"),
    ("structure.bogus=1", "structure.bogus"),
    ("mechanism.name=bogus", "mechanism.name"),
    ("mechanism.wave=sideways", "mechanism.wave"),
    ("outputs.fields=[vorticity,bogus]", "outputs.fields"),
    ("grid.nx=abc", "grid.nx"),
    ("nosuchsection.x=1", "nosuchsection"),
]


@pytest.mark.parametrize("override,field", BAD)
def test_cli_rejects_bad_values(override, field, capsys):
    rc = cli.main(["show", str(SCENES / "peristalsis.yaml"), "--set", override])
    err = capsys.readouterr().err
    assert rc == 2
    assert field in err and "error" in err


def test_cli_rejects_too_few_cells_across_tube(capsys):
    rc = cli.main(["show", str(SCENES / "peristalsis.yaml"), "--set", "grid.nx=40", "--set", "grid.ny=40"])
    err = capsys.readouterr().err
    assert rc == 2 and "cells across the tube" in err and "grid.nx" in err


def test_cli_rejects_box_too_small(capsys):
    rc = cli.main(["show", str(SCENES / "peristalsis.yaml"), "--set", "grid.lx=3e-4", "--set", "grid.nx=160"])
    err = capsys.readouterr().err
    assert rc == 2 and "grid" in err


def test_cli_rejects_mu_and_wo_together(capsys, tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("mechanism: {name: peristalsis}\nfluid: {mu: 1.0e-5, wo: 2.0}\n")
    assert cli.main(["show", str(p)]) == 2
    assert "fluid.mu / fluid.wo" in capsys.readouterr().err


def test_missing_file_and_bad_yaml(capsys, tmp_path):
    assert cli.main(["show", str(tmp_path / "nope.yaml")]) == 2
    p = tmp_path / "bad.yaml"
    p.write_text("grid: [unclosed\n")
    assert cli.main(["show", str(p)]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "not valid YAML" in err


def test_user_error_has_no_traceback():
    r = subprocess.run([sys.executable, "-m", "sweepib", "run", str(SCENES / "peristalsis.yaml"),
                        "--set", "fluid.wo=0"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "fluid.wo" in r.stderr


def test_python_api_load_scene_keywords():
    sc = sweepib.load_scene(SCENES / "impedance.yaml", fluid__wo=4)
    assert sc.fluid.wo == 4
    with pytest.raises(sweepib.SceneError, match="mechanism.center"):
        scene_from_dict({"mechanism": {"name": "impedance", "center": 0.02}})
    assert isinstance(Scene(), Scene)


def test_kept_results_keep_their_digest():
    """A key of digest version 2 (``since=2``: ``structure.wall_offset``,
    ``solver.delta_kernel``, ``grid.shift_y``, ...) leaves the digest of a
    scene at its default unchanged, so a reference run kept before the key
    existed still names its scene; set away from its default, it enters."""
    import xarray as xr

    ref = SCENES.parents[1] / "results" / "reference" / "neuromechanical_auto_600_wo1.nc"
    with xr.open_dataset(ref) as ds:
        yaml_text, digest = ds.attrs["scene"], ds.attrs["scene_digest"]
    sc = scene_from_yaml(yaml_text)
    assert sc.digest() == digest
    assert sc.replace(**{"structure.wall_offset": 0.5}).digest() != digest
    assert sc.replace(**{"solver.delta_kernel": "three_point"}).digest() != digest
    assert sc.replace(**{"grid.shift_y": 0.25}).digest() != digest
