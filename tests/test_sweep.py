"""Sweeps: expansion and hashing, strict validation, job files, resume after
SIGKILL, failure isolation, gathering into a labelled cube, the Dask backend,
and the analysis page's code. Scenes are tiny (64^2, a few hundredths of a
period) and never use the neuromechanical mechanism."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import sweepib
from sweepib import cli, io
from sweepib.errors import SceneError
from sweepib.study.planner import expand
from sweepib.scene.presets import known_presets, load_preset
from sweepib.study.sweepfile import load_sweep
from sweepib.scene import scene_from_yaml
from sweepib.run.simulation import Simulation
from sweepib.study.layout import Layout
from sweepib.study.cube import add_nonlinearity
from sweepib.study.gather import gather
from sweepib.study.executors import run_job, run_sweep

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "sweeps" / "scenes"
TINY = {"grid.nx": 64, "grid.ny": 64, "time.periods": 0.05, "solver.fft_planner": "FFTW_ESTIMATE"}


def tiny_sweep(name="wo", periods=0.05, mechanisms=("peristalsis", "impedance"), wo=(1, 2), **extra):
    """A mechanism x wo sweep of tiny scenes (as a mapping, like a sweep file)."""
    swept = {k for group in extra.get("zip", []) for k in group} | set(extra.get("grid", {}))
    fixed = {k: v for k, v in {**TINY, "time.periods": periods}.items() if k not in swept}
    return {"name": name,
            "scenes": {"mechanism": {m: str(SCENES / f"{m}.yaml") for m in mechanisms}},
            "preset": "none", "set": fixed, "grid": {"fluid.wo": list(wo)}, **extra}


def write_sweep(path, data):
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def nc_files(folder):
    return sorted(p.name for p in Path(folder).glob("*.nc"))


# ---------------------------------------------------------------------------
# Planner
# ---------------------------------------------------------------------------

def test_expand_is_a_cartesian_product_with_zip_and_exclude():
    sw = tiny_sweep(wo=(0.5, 1, 2),
                    zip=[{"time.frequency": [0.5, 2.0], "time.periods": [0.05, 0.1]}],
                    exclude=[{"mechanism": "impedance", "fluid.wo": [0.5, 2]}])
    sweep = load_sweep(sw)
    assert sweep.dims() == ["mechanism", "wo", "frequency"] and sweep.shape() == (2, 3, 2)
    jobs = expand(sweep)
    assert len(jobs) == 2 * 3 * 2 - 2 * 2
    by = {(j.coords["mechanism"], j.coords["wo"], j.coords["frequency"]): j for j in jobs}
    j = by[("impedance", 1, 2.0)]
    assert j.scene.mechanism.name == "impedance"
    assert j.scene.fluid.wo == 1.0 and j.scene.time.frequency == 2.0 and j.scene.time.periods == 0.1
    assert j.scene.grid.nx == 64 and j.scene.solver.fft_threads == 1
    assert j.index == (1, 1, 1)
    assert ("impedance", 0.5, 0.5) not in by
    assert all(job.digest == job.scene.digest() for job in jobs)
    assert len({job.digest for job in jobs}) == len(jobs)


def test_identical_scenes_share_a_digest_across_sweeps():
    a = expand(tiny_sweep(name="a", wo=(1, 2)))
    b = expand(tiny_sweep(name="b", mechanisms=("peristalsis",), wo=(2, 4)))[:1]
    b2 = expand({"scene": str(SCENES / "peristalsis.yaml"), "preset": "none",
                 "set": {**TINY, "fluid.wo": 2}})
    digests = {(j.coords["mechanism"], j.coords["wo"]): j.digest for j in a}
    assert b[0].digest == b2[0].digest == digests[("peristalsis", 2)]
    assert digests[("peristalsis", 1)] != digests[("peristalsis", 2)]


def test_overrides_layer_base_preset_set_grid(tmp_path):
    preset = tmp_path / "mine.yaml"
    preset.write_text("grid.nx: 96\ngrid.ny: 96\ntime.periods: 3\n")
    sw = {"scene": str(SCENES / "peristalsis.yaml"), "preset": str(preset), "set": {"time.periods": 0.5}}
    job, = expand(sw)
    assert (job.scene.grid.nx, job.scene.time.periods) == (96, 0.5)      # set wins over the preset
    jobs = expand({**sw, "zip": [{"grid.nx": [64, 128], "grid.ny": [64, 128]}]})
    assert [(j.scene.grid.nx, j.scene.grid.ny) for j in jobs] == [(64, 64), (128, 128)]
    # grid x zip is a product: the non-square cells fail, naming both entries
    with pytest.raises(SceneError, match=r"grid.grid.nx, zip\[0\].grid.ny \(job nx=64, ny=128\): grid: cells"):
        expand({**sw, "grid": {"grid.nx": [64, 128]}, "zip": [{"grid.ny": [64, 128]}]})
    # --preset overrides the file's preset
    job, = expand(load_sweep({**sw, "set": {}}, preset="quick"))
    quick = yaml.safe_load((Path(sweepib.__file__).parent / "presets" / "quick.yaml").read_text())
    assert (job.scene.grid.nx, job.scene.time.periods) == (quick["grid.nx"], quick["time.periods"])


@pytest.mark.parametrize("patch, message", [
    ({"grid": {"fluid.wo": [1, 200]}}, r"grid.fluid.wo \(job mechanism=peristalsis, wo=200\): fluid.wo: 200 is out of range"),
    ({"grid": {"fluid.woo": [1]}}, r"grid.fluid.woo .*unknown key"),
    ({"grid": {"fluid.wo": 2}}, r"grid.fluid.wo: expected a non-empty list"),
    ({"grid": {"wo": [1]}}, r"grid: 'wo' is not a dotted scene key"),
    ({"gird": {}}, r"gird: unknown sweep entry"),
    ({"zip": [{"time.frequency": [1, 2], "time.periods": [1]}]}, r"zip\[0\]: lists have different lengths"),
    ({"zip": [{"fluid.wo": [1, 2]}]}, r"zip\[0\].fluid.wo: fluid.wo is already set by grid.fluid.wo"),
    ({"exclude": [{"wo": 3}]}, r"exclude\[0\]: .* matches no job"),
    ({"exclude": [{"mu": 3}]}, r"exclude\[0\].mu: not a swept coordinate"),
    ({"preset": "fastest"}, r"preset 'fastest': unknown; known presets"),
    ({"set": {**TINY, "time.dt": -1}}, r"set.time.dt .*out of range"),
    ({"scenes": {"mechanism": {"neuromech": "nowhere.yaml"}}}, r"scenes.mechanism.neuromech: 'nowhere.yaml' not found \(looked for .*nowhere.yaml; relative paths "
                                                                      r"in a sweep file start from its folder\)"),
])
def test_bad_sweeps_fail_before_any_job_naming_the_entry(patch, message):
    with pytest.raises(SceneError, match=message):
        expand(tiny_sweep(**patch))


def test_cli_reports_a_bad_sweep_in_one_line_with_status_2(tmp_path, capsys):
    f = write_sweep(tmp_path / "bad.yaml", {**tiny_sweep(), "grid": {"fluid.wo": [1, 200]}})
    assert cli.main(["sweep", str(f), "--results", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "grid.fluid.wo" in err and "Traceback" not in err
    assert not (tmp_path / "results").exists()   # nothing started


def test_presets_are_commented_yaml_data():
    assert {"quick", "standard", "paper"} <= set(known_presets())
    for name in ("quick", "standard", "paper"):
        over = load_preset(name)
        assert over and all(re.match(r"^\w+\.\w+$", k) for k in over)
        text = (ROOT / "sweepib" / "presets" / f"{name}.yaml").read_text()
        assert text.lstrip().startswith("#")   # each preset says what it costs and why
        job, = expand({"scene": str(SCENES / "peristalsis.yaml"), "preset": name})
        assert job.scene.grid.nx == over["grid.nx"] and job.scene.time.periods == over["time.periods"]
    paper = load_preset("paper")
    assert expand({"scene": str(SCENES / "peristalsis.yaml"), "preset": "paper"})[0].scene.time.dt == paper["time.dt"]


def test_guide_sweep_example_is_valid(monkeypatch):
    text = (ROOT / "docs" / "guide" / "sweeps.md").read_text().split("## The sweep file", 1)[1]
    example = yaml.safe_load(re.search(r"```yaml\n(.*?)```", text, flags=re.S).group(1))
    monkeypatch.chdir(ROOT / "sweeps")   # its paths are relative to sweeps/
    sweep = load_sweep(example)
    assert sweep.dims() == ["mechanism", "wo", "nx"]
    assert len(expand(sweep)) == 2 * 7 * 2 - 2


def _has_neuromechanical():
    from sweepib.mechanisms import MECHANISMS
    return "neuromechanical" in MECHANISMS and (SCENES / "neuromechanical.yaml").exists()


def test_paper_sweep_files_parse():
    wo, freq = load_sweep(ROOT / "sweeps" / "wo.yaml"), load_sweep(ROOT / "sweeps" / "freq.yaml")
    assert (wo.name, wo.dims(), wo.shape(), wo.preset) == ("wo", ["mechanism", "wo"], (3, 7), "standard")
    assert [a.labels for a in wo.axes] == [["peristalsis", "impedance", "neuromechanical"],
                                          [0.3, 0.5, 1, 2, 4, 8, 16]]
    assert (freq.dims(), freq.shape()) == (["conduction", "frequency"], (2, 8))
    assert freq.set["fluid.mu"] == pytest.approx(1025 * 3.5e-5 ** 2 * 2 * np.pi, rel=1e-12)
    if not _has_neuromechanical():
        pytest.skip("neuromechanical mechanism not available yet")
    jobs = expand(freq)
    assert len(jobs) == 16 and len(expand(wo)) == 21
    j = next(j for j in jobs if j.coords == {"conduction": "constant", "frequency": 2.2})
    assert j.scene.mechanism.params.conduction == "constant"
    assert j.scene.wo == pytest.approx(np.sqrt(2.2), rel=1e-9)   # fixed mu: Wo ~ sqrt(f)


# ---------------------------------------------------------------------------
# Running and gathering
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    """A gathered 2 x 2 (mechanism x wo) sweep named like the paper's."""
    results = tmp_path_factory.mktemp("results")
    report = run_sweep(tiny_sweep(), results=results, n_jobs=2, progress=False)
    return report, results


def test_each_job_writes_its_file_and_log(cube):
    report, results = cube
    assert report.ran == 4 and report.counts() == {"ok": 4}
    jobs = expand(tiny_sweep())
    assert nc_files(results / "wo" / "jobs") == sorted(f"{j.digest}.nc" for j in jobs)
    assert len(list((results / "wo" / "logs").glob("*.log"))) == 4
    log = (results / "wo" / "logs" / f"{jobs[0].digest}.log").read_text()
    assert "status=ok" in log and "mechanism=peristalsis, wo=1" in log
    j = io.read(results / "wo" / "jobs" / f"{jobs[0].digest}.nc")
    assert sweepib.scene_from_dataset(j) == jobs[0].scene
    assert j.attrs["job_time"] > j.attrs["wall_time"] > 0
    assert not list((results / "wo" / "jobs").glob(".*tmp"))


def test_gather_builds_the_documented_cube(cube):
    report, results = cube
    assert report.cube == results / "wo.nc"
    ds = io.read(results / "wo.nc")
    assert ds.u_mean.dims == ("mechanism", "wo")
    assert list(ds.mechanism.values) == ["peristalsis", "impedance"]
    assert ds.wo.values.tolist() == [1.0, 2.0] and ds.wo.attrs["scene_key"] == "fluid.wo"
    assert ds.u_section.dims == ("mechanism", "wo", "time")
    assert ds.u_pulse.dims == ("mechanism", "wo", "pulse")
    assert ds.time.values[0] == 0 and ds.time.values[-1] == pytest.approx(0.05)
    assert ds.time.attrs["long_name"] == "t / T"
    for name in ("status", "reason", "job", "wall_time", "setup_time", "job_time", "fft_plans"):
        assert ds[name].dims == ("mechanism", "wo")
    assert (ds.status == "ok").all() and (ds.wall_time > 0).all() and (ds.fft_plans == "FFTW_ESTIMATE").all()
    assert yaml.safe_load(ds.attrs["sweep"])["grid"] == {"fluid.wo": [1, 2]}
    one = io.read(results / "wo" / "jobs" / f"{str(ds.job.sel(mechanism='impedance', wo=2).values)}.nc")
    assert float(ds.u_mean.sel(mechanism="impedance", wo=2)) == float(one.u_mean)
    np.testing.assert_array_equal(ds.u_section.sel(mechanism="impedance", wo=2).values, one.u_section.values)


def test_rerun_skips_finished_jobs_and_gather_reruns_alone(cube, capsys):
    _, results = cube
    before = (results / "wo.nc").stat().st_mtime_ns
    again = run_sweep(tiny_sweep(), results=results, progress=False, gather_cube=False)
    assert (again.ran, again.skipped) == (0, 4)
    # the file now says `preset: quick`, but gather picks the preset of the last run (none)
    f = write_sweep(results / "wo.yaml", {**tiny_sweep(), "preset": "quick"})
    assert cli.main(["gather", str(f), "--results", str(results)]) == 0
    assert capsys.readouterr().out.strip() == str(results / "wo.nc")
    assert (results / "wo.nc").stat().st_mtime_ns >= before
    assert (io.read(results / "wo.nc").status == "ok").all()


def test_other_sweeps_reuse_identical_scenes(cube):
    _, results = cube
    rep = run_sweep(tiny_sweep(name="overlap", mechanisms=("peristalsis",), wo=(2, 4)), results=results,
                    n_jobs=1, progress=False, gather_cube=False)
    assert (rep.ran, rep.reused) == (1, 1)


def test_failure_is_recorded_and_the_sweep_goes_on(tmp_path):
    sw = {**tiny_sweep(name="fail", mechanisms=("peristalsis",), wo=(1,)),
          "grid": {"time.dt": ["auto", 1e-3]}}   # 1e-3 s is far above the stability limit
    rep = run_sweep(sw, results=tmp_path, n_jobs=2, progress=False)
    assert rep.counts() == {"ok": 1, "diverged": 1}
    (label, status, reason), = rep.problems
    assert status == "diverged" and "dt=0.001" in label and reason
    ds = io.read(rep.cube)
    assert ds.status.sel(dt="auto").item() == "ok" and ds.status.sel(dt="0.001").item() == "diverged"
    assert ds.reason.sel(dt="0.001").item() != ""
    assert np.isnan(ds.u_section.sel(dt="0.001").values).any()   # stopped early: NaN after the stop
    # rerunning leaves recorded failures alone; --retry-failed reruns them
    assert run_sweep(sw, results=tmp_path, progress=False, gather_cube=False).ran == 0
    assert run_sweep(sw, results=tmp_path, progress=False, retry_failed=True, gather_cube=False).ran == 1
    # without the job files the diverged cell (reason, truncated series, swept dt) survives a regather
    shutil.copy2(rep.cube, tmp_path / "before.nc")
    shutil.rmtree(tmp_path / "fail" / "jobs")
    same_cube(gather(sw, results=tmp_path), tmp_path / "before.nc")
    again = run_sweep(sw, results=tmp_path, progress=False)
    assert again.ran == 0 and again.counts() == {"ok": 1, "diverged": 1} and again.problems == rep.problems


def same_cube(a, b):
    """Cubes equal in every variable and coordinate, with their attributes
    (the global ones name the sweep's source and jobs folder)."""
    a, b = io.read(a), io.read(b)
    a.attrs, b.attrs = {}, {}
    xr.testing.assert_identical(a, b)


def test_a_clone_without_the_jobs_folder_keeps_the_cube(cube, tmp_path):
    """The repository keeps cubes, not jobs folders: regathering (as a
    benchmark's --analyse-only does) or extending the sweep must keep every
    cell of the cube whose job file is gone, and rerun only what is new."""
    _, reference = cube
    gone = tmp_path / "results"
    (gone / "wo" / "jobs").mkdir(parents=True)
    shutil.copy2(reference / "wo.nc", gone / "wo.nc")
    first = expand(tiny_sweep())[0]
    shutil.copy2(reference / "wo" / "jobs" / f"{first.digest}.nc", gone / "wo" / "jobs")  # one job file left
    same_cube(gather(tiny_sweep(), results=gone), reference / "wo.nc")
    grown = run_sweep(tiny_sweep(wo=(1, 2, 3), mechanisms=("peristalsis",)), results=gone, n_jobs=1,
                      progress=False)
    assert (grown.ran, grown.skipped) == (1, 2) and grown.counts() == {"ok": 3}
    ds, ref = io.read(grown.cube), io.read(reference / "wo.nc")
    xr.testing.assert_identical(ds.u_section.sel(wo=[1, 2]), ref.u_section.sel(mechanism=["peristalsis"]))
    # the cube now lacks impedance: a cell is kept only while the cube holds it
    assert (io.read(gather(tiny_sweep(), results=gone)).status.sel(mechanism="impedance") == "missing").all()
    # a scene that changed (new digest) is not answered by the old cell
    changed = io.read(gather(tiny_sweep(periods=0.06, mechanisms=("peristalsis",)), results=gone))
    assert (changed.status == "missing").all()


def test_a_cube_cell_is_found_by_its_scene_after_a_digest_change(cube, tmp_path):
    """Cubes keep each job's scene, so a cell gathered under another digest
    (as a new scene key makes: same run, new hash) is re-keyed by the digest
    its scene has now; a cube without scenes can only match the old digest."""
    _, reference = cube
    (tmp_path / "wo").mkdir()
    ref = io.read(reference / "wo.nc")
    assert ref.scene.dims == ("mechanism", "wo")
    at = dict(mechanism="impedance", wo=2)
    assert scene_from_yaml(str(ref.scene.sel(**at).values)).digest() == str(ref.job.sel(**at).values)
    stale = ref.copy(deep=True)
    stale["job"] = stale.job.astype(object)
    stale["job"].loc[at] = "0123456789abcdef"    # gathered under an older digest
    io.write(stale, tmp_path / "wo.nc")
    same_cube(gather(tiny_sweep(), results=tmp_path), reference / "wo.nc")
    io.write(stale.drop_vars("scene"), tmp_path / "wo.nc")
    again = io.read(gather(tiny_sweep(), results=tmp_path))
    assert str(again.status.sel(**at).values) == "missing" and (again.status == "ok").sum() == 3


def test_a_crashing_job_is_written_as_failed(tmp_path, monkeypatch):
    job, = expand({"scene": str(SCENES / "peristalsis.yaml"), "preset": "none", "set": TINY})

    def boom(scene, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(sweepib, "simulate", boom)
    res = run_job(job, Layout(tmp_path, "crash"))
    assert (res["status"], res["reason"]) == ("failed", "RuntimeError: boom")
    ds = io.read(tmp_path / "crash" / "jobs" / f"{job.digest}.nc")
    assert ds.attrs["status"] == "failed" and sweepib.scene_from_dataset(ds) == job.scene
    assert "Traceback" in (tmp_path / "crash" / "logs" / f"{job.digest}.log").read_text()


def test_killed_sweep_resumes_to_identical_results(cube, tmp_path):
    """SIGKILL a real `sweepib sweep` mid-run, rerun it: it runs only what is
    missing and ends with the same cube as the uninterrupted fixture run."""
    _, reference = cube
    f = write_sweep(tmp_path / "wo.yaml", tiny_sweep())
    jobs_dir = tmp_path / "results" / "wo" / "jobs"
    cmd = [sys.executable, "-m", "sweepib", "sweep", str(f), "--jobs", "2", "-q"]
    with open(tmp_path / "first.log", "w") as out:
        proc = subprocess.Popen(cmd + ["--no-gather"], cwd=tmp_path, stdout=out, stderr=out,
                                start_new_session=True)   # own process group: kill the workers too
        deadline = time.monotonic() + 120
        while not nc_files(jobs_dir) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = nc_files(jobs_dir)
    assert 0 < len(done) < 4, (tmp_path / "first.log").read_text()
    second = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert f"ran {4 - len(done)}, skipped {len(done)} finished" in second.stdout
    assert set(done) <= set(nc_files(jobs_dir)) and len(nc_files(jobs_dir)) == 4
    a, b = io.read(tmp_path / "results" / "wo.nc"), io.read(reference / "wo.nc")
    for name in ("u_mean", "u_section", "u_pulse", "gap_min", "status", "job", "steps"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_a_job_killed_mid_run_continues_from_its_restart_file(cube, tmp_path):
    """A job's restart file (as a job killed after writing it leaves behind)
    is continued by the next run_job, which then gives the uninterrupted
    result and removes it; a restart file of another scene is ignored."""
    _, reference = cube
    a, b = expand(tiny_sweep())[:2]
    layout = Layout(tmp_path, "wo")
    ckpt = layout.checkpoint_file(a.digest)
    sim = Simulation(a.scene, checkpoint_every=300, checkpoint_path=ckpt)
    assert sim.n_steps > 400
    sim.n_steps = 400      # stop as a killed job would, after its restart file at step 300
    sim.run()
    assert run_job(a, layout)["status"] == "ok" and not ckpt.exists()
    assert "resuming from" in layout.log_file(a.digest).read_text()
    got, want = io.read(layout.job_file(a.digest)), io.read(reference / "wo" / "jobs" / f"{a.digest}.nc")
    assert got.attrs["restarted_at_step"] == 300 and want.attrs["restarted_at_step"] == 0
    # start-up is this worker's time outside its own part of the loop (the loop time before the restart is not its)
    assert 0 <= got.attrs["startup_time"] < got.attrs["job_time"]
    for name in ("u_section", "gap", "tether", "u_mean"):
        np.testing.assert_array_equal(got[name].values, want[name].values, err_msg=name)

    stale = layout.checkpoint_file(b.digest)
    os.replace(layout.job_file(a.digest), tmp_path / "a.nc")
    sim = Simulation(a.scene, checkpoint_every=300, checkpoint_path=stale)
    sim.n_steps = 400
    sim.run()              # a restart file of job a under job b's name
    assert run_job(b, layout)["status"] == "ok" and not stale.exists()
    assert "of another scene" in layout.log_file(b.digest).read_text()
    assert io.read(layout.job_file(b.digest)).attrs["restarted_at_step"] == 0


def test_dask_local_cluster_runs_the_same_jobs(cube, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    _, results = cube
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rep = run_sweep(tiny_sweep(), results=tmp_path, backend="dask", scheduler=cluster.scheduler_address,
                        progress=False)
    assert rep.ran == 4 and rep.counts() == {"ok": 4}
    a, b = io.read(rep.cube), io.read(results / "wo.nc")
    for name in ("u_mean", "u_section", "job"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


def test_backend_options_are_checked(tmp_path):
    # the library names its parameters; the CLI names its flags (tests/test_cli.py)
    with pytest.raises(SceneError, match="^scheduler: a scheduler address needs the dask backend"):
        run_sweep(tiny_sweep(), results=tmp_path, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(SceneError, match="^n_jobs"):
        run_sweep(tiny_sweep(), results=tmp_path, n_jobs=0)


# ---------------------------------------------------------------------------
# The paper's signatures in the cube
# ---------------------------------------------------------------------------

PER_PULSE = ("u_pulse", "u_peak", "u_min", "backflow_fraction", "backflow_volume",
             "contraction_pulse", "u_centre_peak")
PER_RUN = ("u_mean", "wave_speed", "wave_speed_inflow", "wave_speed_outflow", "wave_origin",
           "bidirectional", "peak_to_wave")


def test_cube_carries_the_signatures_on_the_sweep_dims(tmp_path):
    """One job with a complete period (measured) and one shorter (NaN, same dims)."""
    sw = tiny_sweep(name="sig", mechanisms=("peristalsis",), wo=(1,),
                    zip=[{"time.periods": [1.0, 0.05]}])
    ds = io.read(run_sweep(sw, results=tmp_path, progress=False).cube)
    assert (ds.status == "ok").all()
    for name in PER_PULSE:
        assert ds[name].dims == ("mechanism", "wo", "periods", "pulse"), name
        full, short = ds[name].isel(mechanism=0, wo=0)
        assert np.isfinite(full.values[0]) and np.isnan(short.values).all(), name
    for name in PER_RUN:
        assert ds[name].dims == ("mechanism", "wo", "periods"), name
    full = ds.isel(mechanism=0, wo=0, periods=0)
    assert float(full.u_min[0]) <= float(full.u_pulse[0]) <= float(full.u_peak[0])
    assert 0 <= float(full.backflow_fraction[0]) <= 1
    # the prescribed wave: one front from the inflow end toward the outflow end
    assert float(full.wave_speed) > 0 and float(full.wave_speed_outflow) > 0
    assert int(full.bidirectional) == 0 and float(full.peak_to_wave) > 0
    assert np.isnan(ds.wave_speed.isel(mechanism=0, wo=0, periods=1))
    assert ds.u_peak.attrs["long_name"] and ds.wave_speed.attrs["units"] == "m/s"


def test_frequency_sweeps_gather_the_nonlinearity_of_u_mean(tmp_path):
    sw = tiny_sweep(name="fq", wo=(1,), grid={"time.frequency": [0.5, 1.0, 2.0]})
    sw["set"]["fluid.wo"] = 1
    ds = io.read(run_sweep(sw, results=tmp_path, progress=False).cube)
    assert ds.attrs["nonlinearity_dim"] == "frequency"
    assert list(ds.fit.values) == ["origin", "affine"]
    for name in ("nonlinearity", "nonlinearity_speed", "nonlinearity_slope", "nonlinearity_intercept"):
        assert ds[name].dims == ("mechanism", "fit"), name
        assert np.isfinite(ds[name].values).all(), name
    assert (ds.nonlinearity_points == 3).all()
    assert "nonlinearity" not in io.read(run_sweep(tiny_sweep(), results=tmp_path, progress=False).cube)


def test_nonlinearity_of_known_curves():
    """u = 2 f is linear through the origin, u = 1 + f only affinely; a diverged
    job is left out; u = 3 is constant u/U, so the speed u U is linear in f."""
    import xarray as xr

    f = np.array([0.5, 1.0, 1.5, 2.0])
    u = np.array([2 * f, 1 + f, np.full(4, 3.0)])
    status = np.full(u.shape, "ok", dtype=object)
    u[0, 2], status[0, 2] = 99.0, "diverged"
    cube = xr.Dataset({"u_mean": (("conduction", "frequency"), u),
                       "status": (("conduction", "frequency"), status.astype(str))},
                      coords={"conduction": ["a", "b", "c"],
                              "frequency": ("frequency", f, {"scene_key": "time.frequency"})})
    out = add_nonlinearity(cube)
    r = out.nonlinearity
    assert float(r.sel(conduction="a", fit="origin")) < 1e-12 and float(r.sel(conduction="b", fit="affine")) < 1e-12
    assert float(r.sel(conduction="b", fit="origin")) > 0.05
    assert float(out.nonlinearity_slope.sel(conduction="a", fit="origin")) == pytest.approx(2.0)
    assert float(out.nonlinearity_intercept.sel(conduction="b", fit="affine")) == pytest.approx(1.0)
    assert list(out.nonlinearity_points.values) == [3, 4, 4]
    assert float(out.nonlinearity_speed.sel(conduction="c", fit="origin")) < 1e-12
    assert out.nonlinearity_slope.attrs["units"] == "1/Hz"


# ---------------------------------------------------------------------------
# docs/analysis.md
# ---------------------------------------------------------------------------

def test_analysis_doc_code_runs_on_tiny_cubes(cube, tmp_path, monkeypatch):
    """Every ```python block of docs/analysis.md, in order, on a tiny wo.nc
    and a freq.nc of the same shape (conduction x frequency)."""
    _, results = cube
    shutil.copytree(results, tmp_path / "results", dirs_exist_ok=True)
    wo = io.read(results / "wo.nc")
    freq = wo.rename(mechanism="conduction", wo="frequency").assign_coords(
        conduction=["coupled", "constant"], frequency=[0.5, 1.0])
    freq.attrs["sweep_name"] = "freq"
    io.write(add_nonlinearity(freq), tmp_path / "results" / "freq.nc")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    text = (ROOT / "docs" / "analysis.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    namespace = {}
    for code in blocks:
        exec(compile(code, "docs/analysis.md", "exec"), namespace)


def test_rehash_moves_job_files_to_their_current_digest(tmp_path):
    from sweepib.study.gather import rehash
    sw = {"name": "rh", "scene": str(SCENES / "peristalsis.yaml"),
          "set": {"grid.nx": 64, "grid.ny": 64, "time.periods": 0.02, "solver.fft_planner": "FFTW_ESTIMATE"}}
    run_sweep(sw, results=tmp_path, n_jobs=1, progress=False, gather_cube=False)
    job, = expand(sw)
    f = Layout(tmp_path.resolve(), "rh").job_file(job.digest)
    stale = f.with_name("0123456789abcdef.nc")     # as if an older scene schema had hashed it
    f.rename(stale)
    assert rehash(sw, results=tmp_path) == 1
    assert f.exists() and not stale.exists()
    assert rehash(sw, results=tmp_path) == 0
    f.rename(stale)                                 # and a sweep does it before it plans
    assert run_sweep(sw, results=tmp_path, n_jobs=1, progress=False, gather_cube=False).ran == 0
    assert f.exists() and not stale.exists()


def test_resummarize_recomputes_signatures_from_stored_series(tmp_path):
    from sweepib.study.gather import resummarize
    sw = {"name": "rs", "scene": str(SCENES / "peristalsis.yaml"),
          "set": {"grid.nx": 64, "grid.ny": 64, "time.periods": 1, "outputs.boundary": False,
                  "solver.fft_planner": "FFTW_ESTIMATE"}}
    run_sweep(sw, results=tmp_path, n_jobs=1, progress=False, gather_cube=False)
    job, = expand(sw)
    path = Layout(tmp_path.resolve(), "rs").job_file(job.digest)
    ds = io.read(path)
    good = float(ds.u_peak[0])
    io.write(io.replace_summary(ds, {"u_peak": [good + 100.0]}), path)   # a stale summary
    assert float(io.read(path).u_peak[0]) == good + 100.0
    assert resummarize(sw, results=tmp_path) == 1
    assert float(io.read(path).u_peak[0]) == pytest.approx(good)
