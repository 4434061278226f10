"""The command line on bad input and in bad places (issue 41) and a user's
first sweep (issue 46): exit codes, one-line errors without tracebacks, dry
runs, resolved jobs, Ctrl-C, unreadable job files, cubes shared by name.
Scenes are tiny (64^2, a few hundredths of a period)."""
import os
import pickle
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import sweepib
from sweepib import cli, io
from sweepib.errors import SceneError
from sweepib.mechanisms.neuromechanical import NeuromechanicalParams
from sweepib.study.executors import run_job, run_sweep
from sweepib.study.layout import Layout
from sweepib.study.planner import expand

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "sweeps" / "scenes"
TINY = {"grid.nx": 64, "grid.ny": 64, "time.periods": 0.02, "solver.fft_planner": "FFTW_ESTIMATE"}
TINY_SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]


def one_error(capsys, argv, *needles) -> str:
    """Run the CLI, expect exit 2 and one error line naming every needle."""
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sweepib: error: ") and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def sweep_file(path, **over):
    data = {"name": "pm", "scene": str(SCENES / "peristalsis.yaml"), "preset": "none", "set": dict(TINY),
            "grid": {"fluid.wo": [1, 2]}}
    data.update(over)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


# ---------------------------------------------------------------------------
# bad input: exit 2, one line
# ---------------------------------------------------------------------------

def test_an_empty_scene_file_is_refused_naming_the_file(tmp_path, capsys):
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    one_error(capsys, ["run", str(empty)], str(empty), "base:", "mechanism")
    only_grid = tmp_path / "grid.yaml"
    only_grid.write_text("grid: {nx: 64}\n")
    one_error(capsys, ["show", str(only_grid)], str(only_grid), "base:", "mechanism")


def test_a_folder_or_non_utf8_scene_file_is_a_clear_error(tmp_path, capsys):
    one_error(capsys, ["run", str(tmp_path)], str(tmp_path), "folder")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("mechanism: {name: p\xe9ristalsis}\n".encode("latin-1"))
    one_error(capsys, ["run", str(bad)], str(bad), "not UTF-8")
    one_error(capsys, ["sweep", str(bad)], str(bad), "not UTF-8")


def test_a_corrupt_checkpoint_is_not_a_sweepib_checkpoint(tmp_path, capsys):
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(os.urandom(200))
    one_error(capsys, ["run", "--resume", str(junk)], str(junk), "not a sweepib checkpoint")
    other = tmp_path / "other.ckpt"
    other.write_bytes(pickle.dumps({"sweepib_version": "0.0.1", "step": 3}))
    one_error(capsys, ["run", "--resume", str(other)], "not a sweepib checkpoint", "0.0.1")


def test_plot_of_a_file_that_is_not_netcdf(tmp_path, capsys):
    fake = tmp_path / "fake.nc"
    fake.write_text("not netcdf\n")
    one_error(capsys, ["plot", str(fake)], str(fake), "not a NetCDF file")
    one_error(capsys, ["plot", str(tmp_path / "none.nc")], "does not exist")


def test_an_unwritable_output_fails_before_the_first_step(tmp_path):
    """The default scene (256^2, 8 periods) would run for an hour: the
    refusal has to come before it starts."""
    (tmp_path / "afile").write_text("")
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "sweepib", "run", str(SCENES / "peristalsis.yaml"), "-q",
                          "-o", str(tmp_path / "afile" / "run.nc")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert "-o/--output" in res.stderr and "afile is a file" in res.stderr
    assert time.monotonic() - t0 < 60


def test_a_failed_final_write_keeps_the_state_and_resume_writes_it(tmp_path, capsys, monkeypatch):
    out, ref = tmp_path / "run.nc", tmp_path / "ref.nc"
    argv = ["run", str(SCENES / "impedance.yaml"), *TINY_SET, "-q"]
    assert cli.main(argv + ["-o", str(ref)]) == 0
    real_write = io.write

    def full_disk(ds, path):   # the disk fills up during the run (no physics replaced)
        if Path(path) == out:
            raise OSError(28, "No space left on device")
        return real_write(ds, path)

    monkeypatch.setattr(io, "write", full_disk)
    assert cli.main(argv + ["-o", str(out)]) == 2
    err = capsys.readouterr().err
    kept = out.with_suffix(".ckpt")
    assert "No space left on device" in err and str(kept) in err and kept.exists() and not out.exists()
    monkeypatch.setattr(io, "write", real_write)
    assert cli.main(["run", "--resume", str(kept), "-q", "-o", str(out)]) == 0
    np.testing.assert_array_equal(io.read(out).u_section.values, io.read(ref).u_section.values)


def test_a_diverged_run_writes_its_file_and_exits_3(tmp_path, capsys):
    out = tmp_path / "bad.nc"
    rc = cli.main(["run", str(SCENES / "peristalsis.yaml"), *TINY_SET, "--set", "time.periods=0.2",
                   "--set", "time.dt=1e-3", "-q", "-o", str(out)])
    assert rc == cli.EXIT_NOT_OK == 3
    assert io.read(out).attrs["status"] == "diverged"
    assert "exit status 3" in capsys.readouterr().out


def test_a_sweep_with_a_diverged_job_says_so_and_exits_0_unless_strict(tmp_path, capsys):
    f = sweep_file(tmp_path / "dv.yaml", name="dv", grid={"time.dt": ["auto", 1e-3]},
                   set={**TINY, "time.periods": 0.2})
    argv = ["sweep", str(f), "--jobs", "1", "-q", "--results", str(tmp_path / "res")]
    assert cli.main(argv) == 0
    assert "1 of 2 jobs did not finish ok" in capsys.readouterr().out
    assert cli.main(argv + ["--strict"]) == 3     # (nothing reruns: the jobs are recorded)
    assert "1 of 2 jobs did not finish ok" in capsys.readouterr().out


def test_library_errors_name_parameters_and_the_cli_names_its_flags(tmp_path, capsys):
    f = sweep_file(tmp_path / "s.yaml")
    for kw, param in (({"n_jobs": 0}, "n_jobs"), ({"backend": "mpi"}, "backend"),
                      ({"scheduler": "tcp://x:1"}, "scheduler")):
        with pytest.raises(SceneError) as e:
            run_sweep(f, results=tmp_path, **kw)
        assert str(e.value).startswith(param) and "--" not in str(e.value)
    one_error(capsys, ["sweep", str(f), "--scheduler", "tcp://x:1", "--results", str(tmp_path)], "--scheduler")
    with pytest.raises(SystemExit) as e:
        cli.main(["sweep", str(f), "--jobs", "0"])
    assert e.value.code == 2 and "--jobs" in capsys.readouterr().err
    one_error(capsys, ["show", str(SCENES / "peristalsis.yaml"), "--set", "fluid.wo"], "--set")


# ---------------------------------------------------------------------------
# ranges, relative paths
# ---------------------------------------------------------------------------

def test_the_first_message_states_the_effective_range(capsys):
    w = NeuromechanicalParams().patch_width
    lo, hi = f"{w / 2:g}", f"{1 - w / 2:g}"
    for value in (0.99, 1.5, 0.005):
        err = one_error(capsys, ["show", str(SCENES / "neuromechanical.yaml"), "--set",
                                 f"mechanism.pacemaker={value}"], "mechanism.pacemaker", f"({lo}, {hi})")
        assert "inflow" in err
    err = one_error(capsys, ["show", str(SCENES / "neuromechanical.yaml"), "--set", "mechanism.pacemaker=0.97",
                             "--set", "mechanism.patch_width=0.1"], "(0.05, 0.95)")
    one_error(capsys, ["show", str(SCENES / "impedance.yaml"), "--set", "mechanism.center=0.97"],
              "mechanism.center", "(0.05, 0.95)")
    assert cli.main(["show", str(SCENES / "neuromechanical.yaml"), "--set", f"mechanism.pacemaker={hi}"]) == 2
    assert cli.main(["show", str(SCENES / "neuromechanical.yaml"), "--set", "mechanism.pacemaker=0.98"]) == 0


def test_missing_relative_paths_say_where_they_were_looked_for(tmp_path, capsys):
    (tmp_path / "sub").mkdir()
    scene = tmp_path / "sub" / "s.yaml"
    scene.write_text("base: base.yaml\n")
    one_error(capsys, ["show", str(scene)], "base: 'base.yaml' not found", str(tmp_path / "sub" / "base.yaml"))
    f = sweep_file(tmp_path / "sub" / "sw.yaml", scene="scenes/p.yaml")
    one_error(capsys, ["sweep", str(f), "--dry-run"], str(tmp_path / "sub" / "scenes" / "p.yaml"),
              "start from its folder")


# ---------------------------------------------------------------------------
# seeing a sweep before it runs
# ---------------------------------------------------------------------------

def test_show_takes_a_preset_and_shows_a_sweeps_resolved_jobs(tmp_path, capsys):
    assert cli.main(["show", str(SCENES / "peristalsis.yaml"), "--preset", "quick"]) == 0
    quick = sweepib.scene_from_dict(yaml.safe_load(capsys.readouterr().out))
    assert quick.grid.nx == sweepib.scene.presets.load_preset("quick")["grid.nx"]
    f = sweep_file(tmp_path / "s.yaml")
    assert cli.main(["show", str(f)]) == 0
    docs = [d for d in yaml.safe_load_all(capsys.readouterr().out) if d]
    jobs = expand(f)
    assert [sweepib.scene_from_dict(d) for d in docs] == [j.scene for j in jobs]
    f = sweep_file(tmp_path / "q.yaml", set={"time.periods": 0.02})   # (the preset sets the grid)
    assert cli.main(["show", str(f), "--preset", "quick"]) == 0
    docs = [d for d in yaml.safe_load_all(capsys.readouterr().out) if d]
    assert [sweepib.scene_from_dict(d).digest() for d in docs] == [j.digest for j in expand(f, preset="quick")]


def test_dry_run_lists_jobs_digests_and_what_is_finished(tmp_path, capsys):
    f = sweep_file(tmp_path / "s.yaml")
    results = tmp_path / "res"
    a, b = expand(f)
    run_job(a, Layout(results.resolve(), "pm"))
    before = sorted(p.name for p in results.rglob("*"))
    assert cli.main(["sweep", str(f), "--dry-run", "--results", str(results)]) == 0
    out = capsys.readouterr().out
    assert "2 jobs" in out and "1 finished, 1 to run" in out
    row = {line.split()[1]: line for line in out.splitlines()[1:]}
    assert row[a.digest].rstrip().endswith("ok") and row[b.digest].rstrip().endswith("to run")
    assert a.label() in row[a.digest]
    assert sorted(p.name for p in results.rglob("*")) == before      # nothing ran, nothing written


# ---------------------------------------------------------------------------
# job files: logs appended, unreadable ones set aside and rerun
# ---------------------------------------------------------------------------

def test_a_rerun_appends_to_the_job_log(tmp_path):
    job, _ = expand(sweep_file(tmp_path / "s.yaml"))
    layout = Layout(tmp_path, "pm")
    run_job(job, layout)
    run_job(job, layout)
    log = layout.log_file(job.digest).read_text()
    assert len(re.findall(rf"job {job.digest} ", log)) == 2


def test_unreadable_job_files_are_set_aside_and_rerun_to_the_same_cube(tmp_path, capsys):
    f = sweep_file(tmp_path / "s.yaml")
    results = tmp_path / "res"
    argv = ["sweep", str(f), "--jobs", "1", "-q", "--results", str(results)]
    assert cli.main(argv) == 0
    capsys.readouterr()
    ref = io.read(results / "pm.nc")
    a, b = expand(f)
    layout = Layout(results.resolve(), "pm")
    data = layout.job_file(a.digest).read_bytes()
    layout.job_file(a.digest).write_bytes(data[:len(data) // 2])    # a copy cut short
    layout.job_file(b.digest).write_bytes(b"")                       # a full disk
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "ran 2" in out
    for job, size in ((a, len(data) // 2), (b, 0)):
        aside = layout.job_file(job.digest).with_name(f"{job.digest}.nc.unreadable")
        assert f"set aside: {aside}" in out and aside.stat().st_size == size
    got = io.read(results / "pm.nc")
    for name in ("u_mean", "u_section", "u_pulse", "status", "job", "steps"):
        np.testing.assert_array_equal(got[name].values, ref[name].values, err_msg=name)
    # a gather alone sets an unreadable file aside too, and its cell is missing until the sweep reruns it
    layout.job_file(a.digest).write_bytes(b"\0" * 100)
    assert cli.main(["gather", str(f), "--results", str(results)]) == 0
    assert layout.job_file(a.digest).with_name(f"{a.digest}.nc.unreadable.1").exists()
    assert str(io.read(results / "pm.nc").status.sel(wo=1.0).values) == "missing"


# ---------------------------------------------------------------------------
# two sweep files, one name
# ---------------------------------------------------------------------------

def test_a_gather_that_would_shrink_another_files_cube_needs_force(tmp_path, capsys, caplog):
    results = tmp_path / "res"
    big = sweep_file(tmp_path / "big.yaml")
    small = sweep_file(tmp_path / "small.yaml", grid={"fluid.wo": [1]})
    assert cli.main(["sweep", str(big), "--jobs", "1", "-q", "--results", str(results)]) == 0
    capsys.readouterr()
    one_error(capsys, ["gather", str(small), "--results", str(results)], "drop 1 of the 2", str(big),
              "--force", "name")
    assert io.read(results / "pm.nc").sizes["wo"] == 2
    assert cli.main(["gather", str(small), "--results", str(results), "--force"]) == 0
    assert io.read(results / "pm.nc").sizes["wo"] == 1
    # the same file with fewer values is the user's own choice: a warning, not a refusal
    assert cli.main(["sweep", str(big), "--jobs", "1", "-q", "--results", str(results), "--force"]) == 0
    sweep_file(big, grid={"fluid.wo": [2]})
    assert cli.main(["gather", str(big), "--results", str(results)]) == 0
    assert "drops 1 of the 2 finished cells" in caplog.text


# ---------------------------------------------------------------------------
# Ctrl-C
# ---------------------------------------------------------------------------

def test_ctrl_c_exits_130_without_traceback_and_the_log_says_when(tmp_path):
    # 2.5 periods: a loop of about 10 s on an idle core, so the signal 2.5 s after the log appears lands in it
    f = sweep_file(tmp_path / "s.yaml", set={**TINY, "time.periods": 2.5}, grid={"fluid.wo": [1]})
    logs = tmp_path / "results" / "pm" / "logs"
    cmd = [sys.executable, "-m", "sweepib", "sweep", str(f), "--jobs", "1", "-q"]
    # its own group, so Ctrl-C reaches the workers too; SIGINT's default action restored, for a suite started
    # in the background (a non-interactive shell's `cmd &` ignores SIGINT, and the child would inherit that)
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not list(logs.glob("*.log")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(2.5)   # past the set-up (about 1 s), into the time loop
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "rerun the same command to resume" in err, err
    log, = logs.glob("*.log")
    text = log.read_text()
    t = re.search(r"run interrupted at t/T=([0-9.e+-]+) \(step (\d+) of (\d+)\): interrupted", text)
    assert t and 0 < float(t.group(1)) < 2.5 and 0 < int(t.group(2)) < int(t.group(3)), text
    # the rerun appends to the same log
    sweepib_job_lines = len(re.findall(r" job [0-9a-f]{16} ", text))
    subprocess.run(cmd + ["--no-gather"], cwd=tmp_path, capture_output=True, timeout=300)
    again = log.read_text()
    assert again.startswith(text) and len(re.findall(r" job [0-9a-f]{16} ", again)) == sweepib_job_lines + 1
