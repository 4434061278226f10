"""u_mean_error in gathered cubes: a one-grid preset's band read from its
YAML table, and a preset with ``converge:`` expanding each cell into grid
levels and perturbed members and gathering their band (the estimators
themselves are checked against known solutions in test_uncertainty.py)."""
from pathlib import Path

import numpy as np
import pytest
import yaml

from sweepib import io
from sweepib.analysis.uncertainty import combine, gci, member_halfwidth
from sweepib.errors import SceneError
from sweepib.study.executors import run_sweep
from sweepib.study.planner import expand
from sweepib.study.sweepfile import load_sweep

SCENES = Path(__file__).resolve().parents[1] / "sweeps" / "scenes"
TINY = {"time.periods": 0.05, "grid.ly": 3.125e-4, "solver.fft_planner": "FFTW_ESTIMATE"}   # quick's box


def _preset(tmp_path, data, name="p.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def _sweep(preset, mechanisms, wo, **set_):
    return {"name": "bands", "scenes": {"mechanism": {m: str(SCENES / f"{m}.yaml") for m in mechanisms}},
            "preset": preset, "set": {**TINY, **set_}, "grid": {"fluid.wo": list(wo)}}


def test_a_one_grid_preset_fills_u_mean_error_from_its_table(tmp_path):
    preset = _preset(tmp_path, {"grid.nx": 64, "grid.ny": 40, "error_budget": {
        "source": "a test table", "frequency": 1.0,
        "relative": {"peristalsis": {1: 0.1}}, "absolute": {"impedance": {1: -0.002}}}})
    sweep = _sweep(preset, ("peristalsis", "impedance"), (1, 2))
    cube = io.read(run_sweep(sweep, results=tmp_path / "r", n_jobs=2, progress=False).cube)
    u, err = cube.u_mean, cube.u_mean_error
    assert float(err.sel(mechanism="peristalsis", wo=1)) == pytest.approx(0.1 * abs(float(u.sel(mechanism="peristalsis", wo=1))))
    assert float(err.sel(mechanism="impedance", wo=1)) == pytest.approx(0.002)
    assert np.isnan(err.sel(wo=2)).all()
    assert all("no measured error" in str(m) for m in cube.u_mean_error_method.sel(wo=2).values)
    assert "table" in str(cube.u_mean_error_method.sel(mechanism="peristalsis", wo=1).values)
    # CF: the link, the units, the conventions, the coordinates' units and names
    assert cube.u_mean.attrs["ancillary_variables"] == "u_mean_error u_mean_error_method"
    assert err.attrs["units"] == "1" and "95 %" in err.attrs["long_name"]
    assert cube.attrs["Conventions"].startswith("CF-")
    assert cube.wo.attrs["long_name"] == "Womersley number" and cube.wo.attrs["units"] == "1"
    assert cube.time.attrs["units"] == "1" and "long_name" in cube.mechanism.attrs


def test_the_table_holds_only_at_its_frequency(tmp_path):
    preset = _preset(tmp_path, {"grid.nx": 64, "grid.ny": 40,
                                "error_budget": {"relative": {"peristalsis": {1: 0.1}}}})
    sweep = _sweep(preset, ("peristalsis",), (1,), **{"time.frequency": 2.0})
    cube = io.read(run_sweep(sweep, results=tmp_path / "r", n_jobs=1, progress=False).cube)
    assert np.isnan(cube.u_mean_error).all() and "2 Hz" in str(cube.u_mean_error_method.values.ravel()[0])


def test_a_run_file_carries_its_presets_band_or_says_where_a_band_comes_from(tmp_path, capsys):
    from sweepib import cli
    preset = _preset(tmp_path, {"grid.nx": 64, "grid.ny": 40, "error_budget": {
        "frequency": 1.0, "relative": {"peristalsis": {1: 0.1}}}})
    tiny = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]
    out = tmp_path / "run.nc"
    assert cli.main(["run", str(SCENES / "peristalsis.yaml"), "--preset", preset, *tiny, "-q", "-o", str(out)]) == 0
    ds = io.read(out)
    assert float(ds.u_mean_error) == pytest.approx(0.1 * abs(float(ds.u_mean)))
    assert str(ds.u_mean_error_method.values).startswith("table") and "±" in capsys.readouterr().out
    assert ds.u_mean.attrs["ancillary_variables"] == "u_mean_error u_mean_error_method"
    assert cli.main(["run", str(SCENES / "peristalsis.yaml"), "--set", "grid.nx=64", "--set", "grid.ny=40", *tiny,
                     "-q", "-o", str(out)]) == 0
    ds = io.read(out)
    assert np.isnan(ds.u_mean_error) and "--preset" in str(ds.u_mean_error_method.values)


CONVERGE = {"converge": {"levels": {"grid.nx": [64, 72, 80], "grid.ny": [40, 45, 50]}, "order": 1.0,
                         "members": {"key": "fluid.rho", "relative": [0.0, 1e-10, 2e-10],
                                     "mechanisms": ["impedance"]}}}


def test_a_converge_preset_expands_cells_into_levels_and_members(tmp_path):
    sweep = load_sweep(_sweep(_preset(tmp_path, CONVERGE), ("peristalsis", "impedance"), (1,)))
    assert sweep.dims() == ["mechanism", "wo", "level", "member"]
    jobs = expand(sweep)
    got = sorted((j.coords["mechanism"], j.coords["level"], j.coords["member"]) for j in jobs)
    assert got == sorted([("peristalsis", n, 0.0) for n in (64, 72, 80)] + [("impedance", n, 0.0) for n in (64, 72, 80)]
                         + [("impedance", 64, 1e-10), ("impedance", 64, 2e-10)])
    rho = {j.coords["member"]: j.scene.fluid.rho for j in jobs if j.coords["mechanism"] == "impedance"}
    assert rho[1e-10] == rho[0.0] * (1 + 1e-10) and rho[2e-10] == rho[0.0] * (1 + 2e-10)
    assert {j.scene.grid.nx for j in jobs} == {64, 72, 80}


def test_a_converge_preset_gathers_the_finest_value_its_levels_and_the_band(tmp_path):
    sweep = _sweep(_preset(tmp_path, CONVERGE), ("peristalsis", "impedance"), (1,))
    results = tmp_path / "r"
    cube = io.read(run_sweep(sweep, results=results, n_jobs=2, progress=False).cube)
    assert "level" not in cube.u_mean.dims and "member" not in cube.u_mean.dims
    assert list(cube.u_mean_level.level.values) == [64, 72, 80]
    jobs = expand(sweep)
    for mech in ("peristalsis", "impedance"):
        mine = [j for j in jobs if j.coords["mechanism"] == mech]
        # each value read from its own job file, not from the cube
        u = {(j.coords["level"], j.coords["member"]): float(io.read(results / "bands" / "jobs" / f"{j.digest}.nc").u_mean)
             for j in mine}
        levels = [u[(n, 0.0)] for n in (64, 72, 80)]
        band = gci([j.scene.grid.h for j in mine if j.coords["member"] == 0.0], levels)
        cell = cube.sel(mechanism=mech, wo=1)
        assert float(cell.u_mean) == levels[-1]
        np.testing.assert_array_equal(cell.u_mean_level.values, levels)
        expected = band.error
        if mech == "impedance":
            w = member_halfwidth([u[(64, e)] for e in (0.0, 1e-10, 2e-10)])
            assert float(cell.u_mean_error_members) == pytest.approx(w)
            expected = combine(band.error, w)
        else:
            assert np.isnan(cell.u_mean_error_members)
        assert float(cell.u_mean_error) == pytest.approx(expected)
        assert str(cell.u_mean_error_method.values).startswith(band.kind)
    assert cube.level.attrs["long_name"].startswith("grid level") and cube.h_level.attrs["units"] == "m"
    assert "member" in cube.u_mean_member.dims and list(cube.member.values) == [0.0, 1e-10, 2e-10]
    assert cube.u_mean.attrs["ancillary_variables"].startswith("u_mean_error")


def _adaptive(tolerance):
    return {"converge": {"levels": {"grid.nx": [64, 72], "grid.ny": [40, 45]}, "order": 1.0,
                         "members": {"key": "fluid.rho", "relative": [0.0, 1e-10, 2e-10, 3e-10, 4e-10],
                                     "mechanisms": ["impedance"], "first": 3, "add": 1, "tolerance": tolerance}}}


def test_adaptive_members_are_added_in_rounds_until_their_band_is_within_tolerance(tmp_path):
    """A tolerance no scatter meets runs every member, one round at a time
    after the first three; a loose one stops at the first three and the
    cube's member dim keeps the others as not run."""
    tight = _sweep(_preset(tmp_path, _adaptive(1e-30), "tight.yaml"), ("impedance",), (1,))
    assert len(expand(tight)) == 2 + 2   # without results: the levels and the first three members
    results = tmp_path / "r"
    cube = io.read(run_sweep(tight, results=results, n_jobs=2, progress=False).cube)
    members = cube.u_mean_member.sel(mechanism="impedance", wo=1).values
    assert np.isfinite(members).all() and member_halfwidth(members[:4]) > 0
    assert int(cube.members_used.sel(mechanism="impedance", wo=1)) == 5
    assert len(list((results / "bands" / "jobs").glob("*.nc"))) == 2 + 4
    assert len(expand(tight, results=results)) == 2 + 4

    loose = _sweep(_preset(tmp_path, _adaptive(0.5), "loose.yaml"), ("impedance",), (1,))
    cube = io.read(run_sweep(loose, results=tmp_path / "l", n_jobs=2, progress=False).cube)
    cell = cube.sel(mechanism="impedance", wo=1)
    assert int(cell.members_used) == 3 and np.isnan(cell.u_mean_member.values[3:]).all()
    assert float(cell.u_mean_error_members) == pytest.approx(member_halfwidth(cell.u_mean_member.values[:3]))


def test_each_period_gets_its_band_as_the_mean_does():
    """u_pulse_error on a hand-made cube of known levels and members: per
    period the GCI of the levels combined with the members' half-width; a
    period the finest level lacks has none; a cell without members has the GCI alone."""
    import xarray as xr
    from sweepib.study.bands import _pulse_bands

    h = [3.0, 2.0, 1.0]
    pulses = np.array([[1.30, 1.20, 1.15], [2.0, 1.9, np.nan]])          # (pulse, level)
    members = np.array([[1.30, 1.32, 1.27], [2.0, 2.1, 1.95]])            # (pulse, member) at level 0
    u = np.full((2, 3, 3, 2), np.nan)                                    # (mechanism, level, member, pulse)
    u[:, :, 0, :] = pulses.T
    u[0, 0, :, :] = members.T
    status = np.full((2, 3, 3), "excluded", dtype=object)
    status[:, :, 0] = "ok"
    status[0, 0, :] = "ok"
    cube = xr.Dataset({"u_pulse": (("mechanism", "level", "member", "pulse"), u),
                       "status": (("mechanism", "level", "member"), status)},
                      coords={"mechanism": ["a", "b"], "level": [1, 2, 3], "member": [0.0, 1e-10, 2e-10]})
    got = _pulse_bands(cube, h, 1.0, ["mechanism"])
    assert got[0, 0] == pytest.approx(combine(gci(h, pulses[0]).error, member_halfwidth(members[0])))
    assert got[1, 0] == pytest.approx(gci(h, pulses[0]).error)
    assert np.isnan(got[:, 1]).all()


@pytest.mark.parametrize("bad, message", [
    ({"levels": {"grid.nx": [32]}, "order": 1}, r"converge.levels.grid.nx: expected a list of at least 2"),
    ({"levels": {"grid.nx": [32, 48], "grid.ny": [32, 40, 48]}, "order": 1}, r"different lengths"),
    ({"levels": {"grid.nx": [32, 48]}}, r"converge.order: expected a finite number"),
    ({"levels": {"grid.nx": [32, 48]}, "order": 1, "members": {"key": "fluid.rho", "relative": [0, 0.1, 0.2],
                                                               "mechanisms": ["impedance"]}}, r"below 1e-3"),
    ({"levels": {"grid.nx": [32, 48]}, "order": 1, "members": {"key": "fluid.rho", "relative": [0, 1e-10, 2e-10],
                                                               "mechanisms": ["pump"]}}, r"members.mechanisms"),
    ({"level": {}}, r"converge.level: unknown key"),
    (_adaptive(0.05)["converge"] | {"members": {**_adaptive(0.05)["converge"]["members"], "first": 2}},
     r"converge.members.first: 2 is out of range; allowed an integer in \[3, 5\]"),
    (_adaptive(0.05)["converge"] | {"members": {**_adaptive(0.05)["converge"]["members"], "tolerance": 0}},
     r"converge.members.tolerance: 0.0 is out of range; allowed \(0, 1\)"),
])
def test_a_bad_converge_block_names_its_key(tmp_path, bad, message):
    with pytest.raises(SceneError, match=message):
        load_sweep(_sweep(_preset(tmp_path, {"converge": bad}), ("peristalsis",), (1,)))


def test_a_sweep_may_not_set_what_the_ladder_sets(tmp_path):
    with pytest.raises(SceneError, match=r"set.grid.nx: grid.nx is also set by preset .*converge"):
        load_sweep(_sweep(_preset(tmp_path, CONVERGE), ("peristalsis",), (1,), **{"grid.nx": 96}))


@pytest.mark.filterwarnings("error::UserWarning")   # (a leaked per-level variable: duplicate dims)
def test_a_clone_without_job_files_keeps_the_finest_cells_and_says_what_the_band_lacks(tmp_path):
    """A clone keeps the cube, not the jobs folder. The converged cube holds
    the finest level's cells only, so a gather from the cube alone keeps
    those, turns the coarser levels missing and says the band has one level;
    nothing from the band variables leaks into the kept cells."""
    import shutil
    sweep = _sweep(_preset(tmp_path, CONVERGE), ("peristalsis",), (1,))
    results = tmp_path / "r"
    first = io.read(run_sweep(sweep, results=results, n_jobs=2, progress=False).cube)
    shutil.rmtree(results / "bands" / "jobs")
    from sweepib.study.gather import gather
    again = io.read(gather(sweep, results=results))
    assert again.u_mean.item() == first.u_mean.item()          # the finest level's cell is kept
    assert list(again.status_level.values.ravel()) == ["missing", "missing", "ok"]
    assert np.isfinite(first.u_mean_error.item()) and np.isnan(again.u_mean_error.item())
    assert again.u_mean_error_method.item().startswith("one level")
    assert set(again.u_mean_level.dims) == {"mechanism", "wo", "level"}


def test_a_converge_note_reaches_its_mechanisms_cells_only(tmp_path):
    conv = {"converge": {**CONVERGE["converge"], "notes": {"peristalsis": "no grid limit here"}}}
    sweep = _sweep(_preset(tmp_path, conv), ("peristalsis", "impedance"), (1,))
    cube = io.read(run_sweep(sweep, results=tmp_path / "r", n_jobs=2, progress=False).cube)
    assert str(cube.u_mean_error_method.sel(mechanism="peristalsis", wo=1).values).endswith("; no grid limit here")
    assert "no grid limit" not in str(cube.u_mean_error_method.sel(mechanism="impedance", wo=1).values)
